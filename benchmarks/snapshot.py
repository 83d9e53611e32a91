"""Results of the main entry points on fixed tasks, saved and compared: the check that a refactor
changed no number.

    python benchmarks/snapshot.py --save before.json
    python benchmarks/snapshot.py --compare before.json [--rtol 1e-12]

It runs ``design`` on the design benchmark's tasks (all four topologies, bench_design.BASELINE_TASKS),
with limits and with the gear ratio free, ``design_task_set`` on knee_tasks, a 3 × 3 map, the PEA/SEA
threshold at 6 rad/s and ``select`` on one catalogue family, and keeps every number of their JSON
(``to_dict``) except wall-clock times. ``--compare`` prints the largest relative difference per entry
point and exits 1 when one exceeds ``--rtol`` (or when a key or string differs). It reports; it is not
a test (about two minutes).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import warnings
from pathlib import Path

from _common import load_module

HERE = Path(__file__).resolve().parent
#: Keys whose values are timings or host-dependent, not results.
SKIPPED_KEYS = {"wall_s", "cell_cpu_s", "screen_s", "design_s", "elapsed_s", "created", "version", "spring_opt_version"}


def _results() -> dict:
    import spring_opt as so

    bench = load_module("bench_design", HERE / "bench_design.py")
    out = {}
    for offset, amplitude, freq in bench.BASELINE_TASKS:
        task = so.Trajectory.sinusoid(offset_rad=math.radians(offset), amplitude_rad=math.radians(amplitude),
                                      freq_rad_s=freq)
        out[f"design {offset:g} {amplitude:g} {freq:g}"] = so.design(task).to_dict()
    task = so.Trajectory.sinusoid(offset_rad=math.radians(30), amplitude_rad=math.radians(15), freq_rad_s=6.0)
    out["design gear"] = so.design(task, topologies=("pea", "sea"), bounds=so.Bounds(gear_ratio=(20.0, 400.0))).to_dict()
    out["design limits"] = so.design(task, limits=so.Limits(motor_speed_rad_s=800.0, voltage_V=20.0)).to_dict()
    gait = so.load_trajectory_file("gait_knee")
    out["design gait"] = so.design(gait.trajectory, topologies=("pea", "sea", "rigid")).to_dict()
    out["design task set"] = so.design_task_set(so.load_task_set("knee_tasks")).to_dict()
    with tempfile.TemporaryDirectory() as tmp:
        so.topology_map([math.radians(o) for o in (0, 25, 50)], [3, 6.5, 10], amplitudes_rad=[math.radians(15)],
                        out_dir=tmp, workers=1, progress=False)
        out["map"] = json.loads((Path(tmp) / "map.json").read_text())
        out["map.csv"] = (Path(tmp) / "map.csv").read_text()
    out["threshold"] = so.pea_sea_threshold(6.0).to_dict()
    out["select"] = so.select(task, family="EC 45 flat", top=5).to_dict()
    return json.loads(json.dumps(out, default=str))


def _differences(a, b, path="") -> tuple[float, list[str]]:
    """Largest relative difference of the numbers in two JSON trees, and what differs otherwise."""
    if isinstance(a, dict) and isinstance(b, dict):
        worst, other = 0.0, []
        if set(a) - SKIPPED_KEYS != set(b) - SKIPPED_KEYS:
            other.append(f"{path}: keys {sorted(set(a) ^ set(b))}")
        for key in (set(a) & set(b)) - SKIPPED_KEYS:
            w, o = _differences(a[key], b[key], f"{path}.{key}")
            worst, other = max(worst, w), other + o
        return worst, other
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return 0.0, [f"{path}: length {len(a)} != {len(b)}"]
        worst, other = 0.0, []
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            w, o = _differences(x, y, f"{path}[{i}]")
            worst, other = max(worst, w), other + o
        return worst, other
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if a == b or (math.isnan(a) and math.isnan(b)):
            return 0.0, []
        return abs(a - b) / max(abs(a), abs(b), 1e-300), []
    return 0.0, ([] if a == b else [f"{path}: {a!r} != {b!r}"])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--save", type=Path)
    group.add_argument("--compare", type=Path)
    parser.add_argument("--rtol", type=float, default=1e-12)
    args = parser.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        results = _results()
    if args.save:
        args.save.write_text(json.dumps(results, indent=1))
        print(f"saved {len(results)} entry points to {args.save}")
        return 0
    before = json.loads(args.compare.read_text())
    failed = False
    for name in sorted(set(before) | set(results)):
        if name not in before or name not in results:
            print(f"{name:28s} missing on one side")
            failed = True
            continue
        if isinstance(results[name], str):  # map.csv: compare its cells as numbers
            worst, other = _differences(_csv_values(before[name]), _csv_values(results[name]))
        else:
            worst, other = _differences(before[name], results[name])
        bad = worst > args.rtol or bool(other)
        failed |= bad
        print(f"{name:28s} max rel diff {worst:.2e}  {'DIFFERS' if bad else 'same'}")
        for line in other[:5]:
            print(f"    {line}")
    return 1 if failed else 0


def _csv_values(text: str) -> list:
    def cell(value):
        try:
            return float(value)
        except ValueError:
            return value

    return [[cell(v) for v in line.split(",")] for line in text.splitlines()]


if __name__ == "__main__":
    sys.exit(main())

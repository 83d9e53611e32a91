"""The tables docs/simulate.md quotes: closed loop against inverse dynamics.

    python benchmarks/simulate_tables.py

Prints markdown: the operating points at the default bandwidth (closed loop beside the inverse model
in both readings of the link reversals), the trend with the bandwidth, the SEA's energy and tracking
against the bandwidth (bandwidth.bandwidth_sweep), the SEA's energy balance, the smoothing width, the
sensor options, and the run time of one call.

    python benchmarks/simulate_tables.py --only sweep [--plot sweep.png]

prints only the bandwidth-sweep tables (and draws the SEA k_s = 4, 0°, 7 rad/s one).
This is a report, not a test: it never fails.
"""

from __future__ import annotations

import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

import spring_opt as so
from spring_opt.closed_loop.bandwidth import bandwidth_sweep
from spring_opt.closed_loop.simulate import Sensors, simulate
from spring_opt.model.natural import no_load_angle
from spring_opt.tasks.trajectory_fit import builtin_trajectory_path, load_trajectory_file

deg = math.radians
P = so.load_problem()
NO_LINK_COULOMB = P.replace(T_c_l2_Nm=0.0)
PEA_PAPER = so.Design.from_values("pea", k_p=4.5, theta_nl_rad=no_load_angle(P, 4.5, deg(10)))
SEA_PAPER = so.Design.from_values("sea", k_s=4.0)


def task(offset, freq, amplitude=15.0):
    return so.Trajectory.sinusoid(deg(offset), deg(amplitude), freq)


TWO_HARMONICS = load_trajectory_file(builtin_trajectory_path("two_harmonics")).trajectory


CASES = [
    ("PEA k_p=4.5, θ_nl=19.67° (eq. 7), 10°, 5 rad/s", PEA_PAPER, task(10, 5), P),
    ("PEA k_p=6, θ_nl=17.3°, 10°, 7 rad/s", so.Design.from_values("pea", k_p=6.0, theta_nl_rad=deg(17.3)), task(10, 7), P),
    ("PEA k_p=4.5, θ_nl=10° (detuned), 30°, 4 rad/s", so.Design.from_values("pea", k_p=4.5, theta_nl_rad=deg(10)),
     task(30, 4), P),
    ("rigid, 20°, 9 rad/s, θ_a=10°", so.Design.from_values("rigid"), task(20, 9, 10), P),
    ("SEA k_s=4, 0°, 7 rad/s", SEA_PAPER, task(0, 7), P),
    ("SEA k_s=4, 30°, 5 rad/s", SEA_PAPER, task(30, 5), P),
    ("SEA k_s=25, 10°, 12 rad/s, θ_a=20°", so.Design.from_values("sea", k_s=25.0), task(10, 12, 20), P),
    ("SPEA k_s=4, k_p=3, θ_nl=28.6°, 30°, 5 rad/s",
     so.Design.from_values("spea", k_s=4.0, k_p=3.0, theta_nl_rad=deg(28.6)), task(30, 5), P),
    ("SEA k_s=1.37, 0°, 6 rad/s (quasi_static optimum)", so.Design.from_values("sea", k_s=1.37), task(0, 6), P),
    ("SEA k_s=2.04, 30°, 6 rad/s (quasi_static optimum)", so.Design.from_values("sea", k_s=2.04), task(30, 6), P),
    ("SEA k_s=3.18, 50°, 6 rad/s (quasi_static optimum)", so.Design.from_values("sea", k_s=3.18), task(50, 6), P),
    ("SEA k_s=4, 0°, 7 rad/s, T_c,l2 = 0", SEA_PAPER, task(0, 7), NO_LINK_COULOMB),
    ("SEA k_s=4, 30°, 5 rad/s, T_c,l2 = 0", SEA_PAPER, task(30, 5), NO_LINK_COULOMB),
    ("SEA k_s=25, 10°, 12 rad/s, θ_a=20°, T_c,l2 = 0", so.Design.from_values("sea", k_s=25.0), task(10, 12, 20), NO_LINK_COULOMB),
    ("SPEA (as above), 30°, 5 rad/s, T_c,l2 = 0",
     so.Design.from_values("spea", k_s=4.0, k_p=3.0, theta_nl_rad=deg(28.6)), task(30, 5), NO_LINK_COULOMB),
]


def operating_points():
    print("| case | ω_c [rad/s] | tracking RMS [deg] | closed loop [J] | inverse quasi_static [J] | "
          "closed loop vs quasi_static | inverse paper [J] | closed loop vs paper |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for label, design, trajectory, problem in CASES:
        s = simulate(design, trajectory, problem=problem)
        qs, paper = (s.inverse_readings[r].metrics["energy_elec_J"] for r in ("quasi_static", "paper"))
        if qs == paper:
            cells = f"{qs:.4f} | {100 * s.energy_relative_to('quasi_static'):+.2f} % | = quasi_static | |"
        else:
            cells = (f"{qs:.4f} | **{100 * s.energy_relative_to('quasi_static'):+.2f} %** | {paper:.4f} | "
                     f"{100 * s.energy_relative_to('paper'):+.2f} % |")
        print(f"| {label} | {s.bandwidth_rad_s:g} | {math.degrees(s.tracking_rms_rad):.3f} | "
              f"{s.metrics['energy_elec_J']:.4f} | {cells}")


def bandwidth_trend():
    rows = [("PEA paper, 10°, 5 rad/s", PEA_PAPER, task(10, 5), P),
            ("SEA paper, 0°, 7 rad/s", SEA_PAPER, task(0, 7), P),
            ("SEA paper, 0°, 7 rad/s, T_c,l2 = 0", SEA_PAPER, task(0, 7), NO_LINK_COULOMB)]
    widths = (10.0, 20.0, 30.0, 40.0, 56.0, 80.0, 120.0)
    print("| case | " + " | ".join(f"ω_c = {w:g}" for w in widths) + " |")
    print("|---|" + "---:|" * len(widths))
    for label, design, trajectory, problem in rows:
        cells = []
        for w in widths:
            s = simulate(design, trajectory, problem=problem, bandwidth_rad_s=w, periods=2, startup_periods=3)
            cells.append(f"{math.degrees(s.tracking_rms_rad):.3f}° / {100 * s.energy_relative_to_inverse:+.1f} %")
        print(f"| {label} | " + " | ".join(cells) + " |")


SWEEPS = [("SEA k_s=4, 0°, 7 rad/s", SEA_PAPER, task(0, 7)),
          ("SEA k_s=4, 30°, 5 rad/s", SEA_PAPER, task(30, 5)),
          ("SEA k_s=3.18, 50°, 6 rad/s (quasi_static optimum)", so.Design.from_values("sea", k_s=3.18), task(50, 6)),
          ("SPEA k_s=4, k_p=3, θ_nl=28.6°, 30°, 5 rad/s", CASES[7][1], task(30, 5)),
          ("SEA k_s=4, two_harmonics trajectory (6 rad/s)", SEA_PAPER, TWO_HARMONICS),
          ("SEA k_s=25, two_harmonics trajectory (6 rad/s)", CASES[6][1], TWO_HARMONICS)]


def sweep_tables():
    """SEA energy and tracking against ω_c / ω (2 .. 16), beside both inverse readings."""
    for label, design, trajectory in SWEEPS:
        sweep = bandwidth_sweep(design, trajectory, problem=P)
        print(f"\n{label}: inverse quasi_static {sweep.inverse_J['quasi_static']:.4f} J, "
              f"paper {sweep.inverse_J['paper']:.4f} J\n")
        print("| ω_c/ω | ω_c [rad/s] | tracking RMS / peak [deg] | amplitude moved [deg] | closed loop [J] | "
              "vs quasi_static | vs paper | quasi_static at the amplitude moved [J] | closed loop vs it | "
              "motor speed peak [rad/s] | voltage peak [V] |")
        print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for row in sweep.rows():
            moved = row["moved_inverse_J"]
            below = row["relative_to_quasi_static"] < -0.03
            vs_qs = f"{100 * row['relative_to_quasi_static']:+.1f} %"
            print(f"| {row['ratio']:g} | {row['bandwidth_rad_s']:g} | {row['tracking_rms_deg']:.3f} / "
                  f"{row['tracking_peak_deg']:.3f} | {row['amplitude_deg']:.2f} | {row['energy_elec_J']:.4f} | "
                  f"{f'**{vs_qs}**' if below else vs_qs} | {100 * row['relative_to_paper']:+.1f} % | {moved:.4f} | "
                  f"{100 * (row['energy_elec_J'] / moved - 1):+.1f} % | {row['motor_speed_peak_rad_s']:.0f} | "
                  f"{row['voltage_peak_V']:.1f} |")


def deficit_without_reversal():
    """The same low-bandwidth deficit where no reversal step exists (PEA; SEA without T_c,l2)."""
    print("| case | ω_c/ω | tracking RMS [deg] | amplitude moved [deg] | closed loop vs inverse | "
          "vs inverse of the range moved |")
    print("|---|---:|---:|---:|---:|---:|")
    for label, design, trajectory, problem, ratios in (
            ("PEA paper, 10°, 5 rad/s", PEA_PAPER, task(10, 5), P, (2.0, 4.0, 8.0)),
            ("SEA k_s=4, 0°, 7 rad/s, T_c,l2 = 0", SEA_PAPER, task(0, 7), NO_LINK_COULOMB, (2.0, 4.0, 8.0)),
            ("SEA k_s=4, two_harmonics, T_c,l2 = 0", SEA_PAPER, TWO_HARMONICS, NO_LINK_COULOMB, (4.0, 6.0, 8.0))):
        sweep = bandwidth_sweep(design, trajectory, problem=problem, ratios=ratios)
        for row in sweep.rows():
            print(f"| {label} | {row['ratio']:g} | {row['tracking_rms_deg']:.3f} | {row['amplitude_deg']:.2f} | "
                  f"{100 * row['relative_to_quasi_static']:+.1f} % | "
                  f"{100 * (row['energy_elec_J'] / row['moved_inverse_J'] - 1):+.1f} % |")


def plot_sweep(path: Path):
    from spring_opt.plots import plot_bandwidth_sweep

    plot_bandwidth_sweep(bandwidth_sweep(SEA_PAPER, task(0, 7), problem=P), str(path))
    print(f"written {path}")


def sea_balance():
    print("| term [J] per period | inverse paper | inverse quasi_static | closed loop ω_c = 30 | "
          "closed loop ω_c = 56 (default) |")
    print("|---|---:|---:|---:|---:|")
    # the inverse model's terms: docs/model.md, energy balance over one period (N = 256)
    inverse = {"copper_J": 3.5625e-02, "motor_viscous_J": 4.1995e-03, "gearbox_loss_J": 4.6400e-02,
               "gearbox_shaft_friction_J": 2.2617e-02, "link_friction_J": 2.0397e-01}
    runs = [simulate(SEA_PAPER, task(0, 7), problem=P, bandwidth_rad_s=w, periods=2, startup_periods=3) for w in (30.0, 56.0)]
    for key, label in (("copper_J", "copper ∫R I²"), ("motor_viscous_J", "motor viscous"),
                       ("gearbox_loss_J", "gearbox ∫(C − 1) P_mech"),
                       ("gearbox_shaft_friction_J", "gearbox-shaft friction"), ("link_friction_J", "link friction")):
        print(f"| {label} | {inverse[key]:.4f} | {inverse[key]:.4f} | "
              + " | ".join(f"{r.balance_J[key]:.4f}" for r in runs) + " |")
    print("| paper's term c_s T_c,l2 ∫sign θ̇ d(load) | -0.1147 | -0.1147 | – | – |")
    reversal = runs[0].inverse_readings["quasi_static"].metrics["energy_reversal_J"]
    print(f"| reversal energy Σ E_r (spring's work 0.1147, shaft friction 0.0107, gearbox loss 0.0487) | – | "
          f"{reversal:.4f} | – | – |")
    print("| inductance, stored energy, residual | -0.0000 | -0.0000 | " + " | ".join(
        f"{r.balance_J['inductance_J'] + r.balance_J['stored_change_J'] + r.balance_J['residual_J']:.1e}" for r in runs) + " |")
    print(f"| net electrical energy | {runs[0].inverse_readings['paper'].metrics['energy_elec_J']:.4f} | "
          f"{runs[0].inverse_readings['quasi_static'].metrics['energy_elec_J']:.4f} | " + " | ".join(
              f"{r.metrics['energy_elec_J']:.4f}" for r in runs) + " |")
    print("| motor speed peak [rad/s] | 37.7 | 37.7 | " + " | ".join(
        f"{r.metrics['motor_speed_peak_rad_s']:.1f}" for r in runs) + " |")


def smoothing():
    print("| case | " + " | ".join(f"w = {w:g}" for w in (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)) + " |")
    print("|---|" + "---:|" * 5)
    for label, design, trajectory in (("PEA paper", PEA_PAPER, task(10, 5)), ("SEA paper", SEA_PAPER, task(0, 7))):
        values = [simulate(design, trajectory, problem=P, speed_width_rad_s=w, periods=2, startup_periods=3)
                  for w in (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)]
        ref = values[-1].metrics["energy_elec_J"]
        print(f"| {label} | " + " | ".join(
            f"{v.metrics['energy_elec_J']:.6f} ({(v.metrics['energy_elec_J'] - ref) / ref:+.0e}, {v.wall_s:.2f} s)"
            for v in values) + " |")


def sensors():
    options = [("continuous, exact", Sensors()), ("2 kHz, exact angles", Sensors(2000.0)),
               ("2 kHz, 1000 cpt", Sensors(2000.0, 1000)), ("2 kHz, 1000 cpt, 1 ms filter", Sensors(2000.0, 1000, 1e-3)),
               ("2 kHz, 2000 cpt", Sensors(2000.0, 2000)), ("2 kHz, 2000 cpt, 3 ms filter", Sensors(2000.0, 2000, 3e-3)),
               ("2 kHz, 2^20 cpt", Sensors(2000.0, 2**20))]
    print("| sensors | PEA paper (ω_c 40): tracking, energy vs inverse, current RMS "
          "| SEA paper (ω_c 30): tracking, energy vs inverse, current RMS |")
    print("|---|---|---|")
    for label, sensor in options:
        cells = []
        for design, trajectory, w in ((PEA_PAPER, task(10, 5), None), (SEA_PAPER, task(0, 7), 30.0)):
            s = simulate(design, trajectory, problem=P, sensors=sensor, bandwidth_rad_s=w, periods=3)
            cells.append(f"{math.degrees(s.tracking_rms_rad):.3f}°, {100 * s.energy_relative_to_inverse:+.3g} %, "
                         f"{s.metrics['current_rms_A']:.3g} A")
        print(f"| {label} | " + " | ".join(cells) + " |")


def run_time(repeat: int = 5):
    print("| call | median [s] | min [s] |")
    print("|---|---:|---:|")
    so.evaluate(SEA_PAPER, task(0, 7))  # warm the inverse model's cache, as a second call in a process
    for label, design, trajectory, sensor in (("PEA paper, continuous", PEA_PAPER, task(10, 5), Sensors()),
                                              ("SEA paper, continuous", SEA_PAPER, task(0, 7), Sensors()),
                                              ("PEA paper, 2 kHz", PEA_PAPER, task(10, 5), Sensors(2000.0)),
                                              ("SEA paper, 2 kHz", SEA_PAPER, task(0, 7), Sensors(2000.0))):
        times = []
        for _ in range(repeat):
            started = time.perf_counter()
            simulate(design, trajectory, problem=P, sensors=sensor)
            times.append(time.perf_counter() - started)
        print(f"| simulate(): {label}, 5 + 10 periods | {statistics.median(times):.2f} | {min(times):.2f} |")
    times = []
    for _ in range(3):
        started = time.perf_counter()
        bandwidth_sweep(SEA_PAPER, task(0, 7), problem=P)
        times.append(time.perf_counter() - started)
    print(f"| bandwidth_sweep(): SEA paper, 7 bandwidths 2ω .. 16ω, 5 + 10 periods each | "
          f"{statistics.median(times):.2f} | {min(times):.2f} |")
    exe = Path(sys.executable).parent / "spring-opt"
    times = []
    for _ in range(3):
        started = time.perf_counter()
        subprocess.run([str(exe), "simulate", "--topology", "sea", "--ks", "4", "--offset", "0", "--freq", "7",
                        "--json"], check=True, capture_output=True)
        times.append(time.perf_counter() - started)
    print(f"| cold `spring-opt simulate --topology sea --ks 4 --offset 0 --freq 7 --json` | "
          f"{statistics.median(times):.2f} | {min(times):.2f} |")


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=["sweep"], help="print only the bandwidth-sweep tables")
    parser.add_argument("--plot", type=Path, metavar="FILE", help="also draw the SEA k_s=4, 0°, 7 rad/s sweep")
    args = parser.parse_args()
    if args.plot:
        plot_sweep(args.plot)
    sections = (("Operating points, default bandwidth 8ω", operating_points),
                ("Tracking RMS / energy against inverse dynamics, by bandwidth", bandwidth_trend),
                ("SEA energy and tracking against the bandwidth ω_c / ω", sweep_tables),
                ("The low-bandwidth deficit without a reversal step", deficit_without_reversal),
                ("SEA k_s = 4, 0°, 7 rad/s: energy balance", sea_balance),
                ("Smoothing width w [rad/s]: energy_elec_J (relative to w = 1e-5, wall)", smoothing),
                ("Sensors", sensors), ("Run time", run_time))
    for title, fn in sections:
        if args.only == "sweep" and fn not in (sweep_tables, deficit_without_reversal):
            continue
        print(f"\n### {title}\n")
        fn()

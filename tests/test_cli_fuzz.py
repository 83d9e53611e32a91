"""About 200 random flag combinations, values drawn from inside and outside the accepted ranges
(docs/inputs.md), with a seeded generator: never a traceback, exit 0 or 2, one `error:` line and an
empty stdout on 2, finite numbers (and JSON that parses, with --json) on 0."""

import json
import math
import random
import re

import pytest
from cli_runner import run

CASES = 200
SEED = 20261215

#: Flag -> (accepted values, edges included; values outside, not finite or not numbers).
VALUES = {
    "--offset": (["0", "30", "-180", "180", "-45.5"], ["181", "1e6", "nan", "-inf", "x"]),
    "--freq": (["7", "0.01", "100", "2.5"], ["0", "-1", "1e9", "1e-6", "nan", "inf", "seven", ""]),
    "--amplitude": (["15", "0", "180", "3"], ["-5", "200", "nan"]),
    "--kp": (["6", "0", "1e4", "0.5"], ["1e5", "-1", "nan", "1e300"]),
    "--ks": (["4", "0.01", "1e4", "40"], ["0", "1e-300", "inf", "-2"]),
    "--theta-nl": (["17", "-360", "360", "0"], ["1e4", "nan"]),
    "--problem": (["beckerle2017"], ["nonesuch", "/nonexistent/p.toml"]),
}
#: The design values each topology takes (the others are unwanted).
TAKES = {"pea": {"--kp", "--theta-nl"}, "sea": {"--ks"}, "spea": {"--kp", "--theta-nl", "--ks"}, "rigid": set()}


def value(rng: random.Random, flag: str) -> str:
    accepted, refused = VALUES[flag]
    return rng.choice(accepted if rng.random() < 0.85 else refused)


def case(rng: random.Random) -> list[str]:
    """One command line: evaluate, natural or a rigid-only design, each flag present or not (the
    design values mostly as the topology wants them)."""
    command = rng.choices(["evaluate", "natural", "design"], weights=[6, 3, 1])[0]
    args = [command]
    takes = {"--kp", "--theta-nl", "--ks"}
    if command == "evaluate":
        topology = rng.choice([*TAKES, "vsa"]) if rng.random() < 0.05 else rng.choice(list(TAKES))
        args += ["--topology", topology]
        takes = TAKES.get(topology, set())
    elif command == "design":
        args += ["--topology", "rigid"]  # no optimiser run: the cheap end of design
        takes = set()
    for flag in VALUES:
        if command == "natural" and flag == "--amplitude":
            continue
        if flag in ("--offset", "--freq"):
            present = rng.random() < 0.95
        elif flag in ("--kp", "--theta-nl", "--ks"):
            present = rng.random() < (0.95 if flag in takes else 0.05)
        else:
            present = rng.random() < 0.3
        if present:
            args += [flag, value(rng, flag)]
    if rng.random() < 0.5:
        args.append("--json")
    if rng.random() < 0.03:
        args.append(rng.choice(["--hz", "--plot", "--bogus=1"]))
    return args


RNG = random.Random(SEED)
COMMANDS = [case(RNG) for _ in range(CASES)]


def finite_numbers(value) -> bool:
    if isinstance(value, dict):
        return all(finite_numbers(v) for v in value.values())
    if isinstance(value, list):
        return all(finite_numbers(v) for v in value)
    return not isinstance(value, float) or math.isfinite(value)


def test_the_cases_reach_both_outcomes():
    codes = [run(args).exit_code for args in COMMANDS[:40]]
    assert 0 in codes and 2 in codes  # the mix is not all refusals (nor all accepted)


@pytest.mark.parametrize("args", COMMANDS, ids=[f"{i}" for i in range(CASES)])
def test_random_flags(args):
    result = run(args)  # an exception would escape here: no traceback is ever the answer
    assert result.exit_code in (0, 2), (result.exit_code, result.stderr)
    assert "Traceback" not in result.stderr
    if result.exit_code == 2:
        assert result.stdout == ""
        lines = result.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
        return
    if "--json" in args:
        assert finite_numbers(json.loads(result.stdout))
    else:
        assert not re.search(r"\b(nan|inf)\b", result.stdout, re.IGNORECASE), result.stdout

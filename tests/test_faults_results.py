"""Issue 24, rows E1-E6: results that mislead. Each row's command now says what happened: a warning or
a field in JSON where the result stands, one `error:` line where there is no result."""

import json

import pytest
from cli_runner import run

# --- E1: a closed loop that does not follow its task ----------------------------------------------------

@pytest.mark.parametrize("design, freq, follows", [
    (["--topology", "rigid"], "0.1", False),                       # the link sticks (static friction)
    (["--topology", "pea", "--kp", "6", "--theta-nl", "17"], "0.1", False),
    (["--topology", "rigid"], "6", True),
    (["--topology", "sea", "--ks", "4"], "7", True),
], ids=["rigid-slow", "pea-slow", "rigid", "sea"])
def test_e1_tracking_beyond_a_fifth_of_the_amplitude_is_flagged(design, freq, follows):
    from spring_opt.closed_loop.simulate import TRACKING_LIMIT

    result = run(["simulate", *design, "--offset", "30", "--freq", freq, "--json"])
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    # the flag is the stated rule on the reported numbers: RMS error against 20 % of the 15° amplitude
    assert out["tracking_ok"] is (out["tracking_rms_deg"] <= TRACKING_LIMIT * 15.0)
    assert out["tracking_ok"] is follows
    warned = [line for line in result.stderr.splitlines() if "does not follow the task" in line]
    assert len(warned) == (0 if follows else 1), result.stderr
    if not follows:
        assert warned[0].startswith("warning: ") and "20 % of the amplitude" in warned[0]
        assert out["tracking_rms_deg"] > 10  # the 11.4° RMS on a 15° task: the link barely moves

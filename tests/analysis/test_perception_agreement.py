"""The perception agreement tool (issue 11, acceptance 3): one round's start compared, and bad input."""

import pytest

from analysis.tools import perception_agreement


def test_one_round_start_is_compared():
    res = perception_agreement.run(rounds=1, steps=0, progress=lambda *_: None)
    assert res["comparisons"] == 1 and res["failed_rounds"] == 0
    for name in ("perceived", "sensed"):
        r = res[name]
        assert 0.0 <= r["state"] <= r["obstacle_sectors"] <= 1.0 and 0.0 <= r["goal_sector"] <= 1.0
        # Every differing sector has its causes counted: an extra sector at least once, a missed one too.
        extra = sum(v for k, v in r["causes"].items() if k.startswith("extra"))
        missed = sum(v for k, v in r["causes"].items() if k.startswith("missed"))
        assert extra >= (r["extra_bits"] > 0) and missed >= (r["missed_bits"] > 0)


@pytest.mark.parametrize("argv, message", [(["--rounds", "0"], "--rounds must be at least 1"),
                                           (["--steps", "-1"], "--steps must be at least 0"),
                                           (["--preset", "foggy"], "unknown --preset 'foggy'")])
def test_bad_input_is_one_line_and_status_2(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        perception_agreement.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1

"""Smoke test of the physics benchmark (`python -m analysis.benchmarks.physics`) with a tiny budget."""

from __future__ import annotations

import pytest

from analysis.benchmarks import physics


def test_benchmark_prints_rates_and_options(capsys):
    assert physics.main(["--steps", "100", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    print(out)
    for text in (
        "with contacts:",
        "without contacts:",
        "ratio without / with contacts:",
        "mjINT_IMPLICITFAST",
    ):
        assert text in out
    assert "warnings 0" in out


def test_benchmark_rejects_tiny_budgets(capsys):
    with pytest.raises(SystemExit) as err:
        physics.main(["--steps", "10"])
    assert err.value.code == 2
    assert "--steps must be at least 50, got 10" in capsys.readouterr().err

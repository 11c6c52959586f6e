"""NoiseParameterEstimator (paper Section III.C) on synthetic random walks."""

from __future__ import annotations

import numpy as np
import pytest

from sqkf.errors import ConfigError
from sqkf.noise import NoiseParameterEstimator


def test_recovers_known_drift_and_variance() -> None:
    """A window of n values gives n−1 i.i.d. increments d ~ N(μ, σ²). Standard errors: mean σ/√(n−1),
    variance σ²·√(2/(n−1)) (normal increments). With n = 2001 and μ = 0.05, σ = 0.2 these are 0.0045 and
    0.0013; we allow 4 standard errors (two-sided p ≈ 6e-5 per check, fixed seed)."""
    mu, sigma, n = 0.05, 0.2, 2001
    rng = np.random.default_rng(7)
    b = np.cumsum(rng.normal(mu, sigma, size=3 * n))
    est = NoiseParameterEstimator(window=n)
    for v in b:
        m, s2 = est.push(float(v))
    se_mu = sigma / np.sqrt(n - 1)
    se_var = sigma**2 * np.sqrt(2 / (n - 1))
    assert abs(m - mu) < 4 * se_mu
    assert abs(s2 - sigma**2) < 4 * se_var


def test_exact_paper_formula_and_warm_up() -> None:
    rng = np.random.default_rng(0)
    b = np.cumsum(rng.normal(0.3, 1.0, size=700))
    est = NoiseParameterEstimator(window=201, mu0=0.0, sigma_w2_0=0.1)
    for t, v in enumerate(b):
        m, s2 = est.push(float(v))
        if t < 200:  # warm-up: n = 201 values needed
            assert (m, s2) == (0.0, 0.1)
            assert not est.warmed_up
        else:
            d = np.diff(b[t - 200: t + 1])  # the last n = 201 values, n − 1 = 200 increments
            mu = d.sum() / 200
            assert m == pytest.approx(mu, rel=1e-10)
            assert s2 == pytest.approx(((d - mu) ** 2).sum() / 200, rel=1e-10)


def test_variance_floor() -> None:
    est = NoiseParameterEstimator(window=201, sigma_w2_min=1e-8)
    for t in range(300):
        m, s2 = est.push(0.5 * t)  # constant increments: sample variance 0
    assert m == pytest.approx(0.5)
    assert s2 == 1e-8


@pytest.mark.parametrize("window", [200, 10, 250.5])
def test_window_must_exceed_200(window: float) -> None:
    with pytest.raises(ConfigError, match=r"window must be an integer > 200 \(paper Section III.C\), got "):
        NoiseParameterEstimator(window=window)

"""SQKF's reward filter keyed by each robot's own Q-table index (key mode ``index``; beyond the paper).

**What changes against the paper's filter** (paper Section III; `sqkf.kalman`). The model is the paper's,
g_t = r(key_t) + b_t with b_{t+1} = b_t + z_t, z_t ~ N(μ_b, σ_w²), μ_b and σ_w² re-estimated online (μ_b as
in Section III.C; σ_w² by default from the revisits, see below), and two things differ:

- **the key** of robot i (at sequence position i) is its Q-table index (s, a^1..a^i), flattened as the entry
  of Q_i: e = ((s·m_1 + k_1)·m_2 + k_2)… with k_j the index of a^j in Λ of the robot at position j. The last
  robot's key fixes the whole joint action; the first robot's key averages over the later robots' choices.
- **an observation noise** v_t ~ N(0, Σ₂), g_t = r(key_t) + b_t + v_t, Σ₂ > 0: the part of g that the key
  does not determine (the later robots' actions, the continuous pose inside a discrete state). With the
  paper's Σ₂ = 0 the filter believes every g exactly and b absorbs each step's deviation from x(key). Σ₂ is
  estimated online (below), so the gain on a key falls as the key is seen again and x(key) becomes a
  precision-weighted mean of g − b over the key's visits.

**Covariance structure: keys conditionally independent given b.** The number of keys (|S|·m_1·…·m_i,
491,520 at position 3 with |S| = 4,096 and m = 6, 5, 4) rules out a dense covariance. The filter keeps, per
key j, its mean x_j, its variance P_j and its covariance with b, c_j = P(j, b); and the mean m_b and variance
p_b of b. The covariance between two keys is *implied*: P(i, j) = c_i c_j / p_b for i ≠ j, that is, the
joint Gaussian in which the keys are independent given b (a star-shaped graphical model with b at its centre).
The full matrix

    P = [[D + c cᵀ/p_b, c], [cᵀ, p_b]],   D = diag(P_j − c_j²/p_b) ≥ 0,

is positive semi-definite whenever P_j ≥ c_j²/p_b, which every step below keeps.

*Update* (exact). The observation y = r(k) + b + v involves one key k and b. In the star model every other key
j is independent of (r(k), v) given b, so it stays independent of y given b: the posterior is again a star,
and the Kalman update computed on the full P is exactly representable. With C = e_k + e_b:

    v_b = c_k + p_b,  v_k = P_k + c_k,  v_j = c_j c_k/p_b + c_j = c_j v_b/p_b   (j ≠ k)
    S = P_k + 2 c_k + p_b + Σ₂,  ν = g − x_k − m_b
    m_b ← m_b + v_b ν/S,  p_b ← p_b − v_b²/S
    x_k ← x_k + v_k ν/S,  P_k ← P_k − v_k²/S,  c_k ← c_k − v_k v_b/S
    x_j ← x_j + c_j γ,  P_j ← P_j − c_j² η,  c_j ← c_j φ   with γ = v_b ν/(p_b S), η = v_b²/(p_b² S),
                                                            φ = 1 − v_b²/(p_b S) = p_b(new)/p_b(old).

*Predict*. m_b ← m_b + μ_b and p_b ← p_b + σ_w², the paper's B·u and Σ₁; the observed key's variance also
grows by σ_r² (``sigma_r2``, default 0: the paper's A = I with no noise on r), so that a key's estimate can
follow the later robots while their policies change. The exact predict leaves every x_j, P_j and c_j as it
is, but it makes b less certain, so the key-key covariances c_i c_j/p_b that the star implies shrink while the
exact ones stay. This is the one approximation: after each predict the joint is projected back onto the star
family by keeping each key's marginal (x_j, P_j) and its joint with b (c_j) exactly, the moment-matching
(minimum KL(exact‖star)) projection onto a tree-structured Gaussian. With σ_w² = 0 nothing is projected and
the filter *is* the full (K+1)-dimensional filter (`tests/sqkf/test_index_filter.py` checks both against a
dense filter). In words: r(j)'s dependence on the b of its visit is kept exactly through the scalar b (a key
seen while b was high is corrected when the filter later learns how high b was), and only the smoothing of
past b values that a full filter would also apply to its old keys is given up.

*Cost.* The update of every other key is a scaling of c_j by a common factor φ and additions of c_j γ and
c_j² η with common γ, η, so the filter keeps them lazily: per key (x_j, u_j, P_j, G_j, H_j) at its last
observation, with running F = Π φ, G = Σ F γ and H = Σ F² η, from which x_j = x_j + u_j (G − G_j),
P_j = P_j − u_j² (H − H_j) and c_j = u_j F. A step costs O(1); when F falls below 1e-4 every key observed so
far whose coupling has not died out is brought up to date and F, G, H restart; a key whose correlation with b
fell below 1e-12 is decoupled there (c_j = 0). A key is rebased only a few times after its last observation,
so the rebases cost O(1) per step on average.

**Online noise estimation**, from the *revisits*: an observation of key k at step t whose previous
observation g' was at t − h with h <= h_max (``max_gap``, 50 steps) gives d = g − g'. Under the model
d = b_t − b_{t−h} + v_t − v_{t−h} (+ any change of r(k) itself), so:

- the drift: E[d] = μ_b·h, so over the last ``revisit_window`` (2,000) revisits μ̂ = Σd / Σh (used only to
  take the drift out of the two estimates below; the filter's μ_b is the paper's, see below).
- Σ₂ (``estimate_sigma_v2``, default on): E[d²] = 2Σ₂ + σ_w²·h + μ_b²·h², so over the same revisits
  Σ₂ = max(Σ₂_min, ½(mean d² − μ̂²·mean h² − σ_w²·mean h)). Until the window is full Σ₂ stays at Σ₂₀
  (``sigma_v2``).
- σ_w² (``drift_estimate="revisits"``, the default): two consecutive revisits of *different* keys j, k whose
  intervals overlap by o steps share the increments of b over the overlap and nothing else (v, and each key's
  own change, are independent across keys), so E[d_j d_k] = σ_w²·o + μ_b²·h_j h_k and
  σ_w² = max(σ_w²_min, (Σ d_j d_k − μ̂²·Σ h_j h_k) / Σ o) over the last ``revisit_window`` such pairs; until
  then the warm-up value (the constructor's ``sigma_w2``; `INDEX_DEFAULTS`: the floor, see "Where b starts").
  μ_b with ``estimate_mu_b``: the paper's Section III.C estimate (mean of the last n − 1 increments of m_b;
  `sqkf.noise.NoiseParameterEstimator`); `INDEX_DEFAULTS` hold it at 0 instead (below).
- ``drift_estimate="paper"``: μ_b and σ_w² both as Section III.C says, the mean and variance of the increments
  of m_b. It is kept for comparison; here it feeds on itself. When the rewards of a key move by themselves (in
  the planar world the pose inside a discrete state changes from step to step and the later robots change
  their policies), the filter moves m_b to explain part of each deviation, the increments of m_b are read
  back as σ_w², and a larger σ_w² makes m_b follow the next deviation more closely. Measured (2,000 planar
  rounds, seeds 0–2, no reward noise, where b = 0), at the end: σ_w² 3.2–7.4, Σ₂ at its floor and m_b +8.0 to
  +9.5, against σ_w² at its floor, Σ₂ 1.4–2.3 and |m_b| < 0.7 with ``revisits``; after 10,000 rounds (seeds
  0–9, with the drift taken out of the revisit estimates) ``revisits`` with the paper's start of b ends with
  σ_w² at its floor, Σ₂ 0.96–2.02 and |m_b| <= 0.55 at every position, with the defaults' start (b known, μ_b
  held; below) σ_w² at its floor, Σ₂ 1.26–2.26 and |m_b| <= 0.16. A wandering
  m_b is not harmless: r_i = x(key) carries −m_b, a reward offset that changes what the episodic Q-learner
  prefers (a negative offset is a time penalty).
  `tests/sqkf/test_index_filter.py` shows both on synthetic rewards.
- An innovation-based Σ₂ (Mehra 1970: mean ν² − mean C P̂ Cᵀ) was tried first and diverged together with the
  paper's σ_w² estimate (Σ₂ to its floor and b following g, or σ_w² to its floor and Σ₂ growing without bound,
  on synthetic rewards with σ_w² = 0.1 and Σ₂ = 0.09): the lag-0 innovation variance cannot tell b's walk from
  observation noise, the revisits can.

**Where b starts** (`INDEX_DEFAULTS`; beyond the paper, whose P = I and σ0² = 0.1 the constructor keeps as its
defaults). The keys' prior x_j ~ N(0, P_0) makes the common level of the rewards indistinguishable from b, so
whatever b takes early stays in every r_i as the offset −m_b. With the paper's start (p_b = 1, σ_w² = 0.1 until
``revisit_window`` revisit pairs are in) b follows g through the warm-up and keeps the early rounds' level;
the III.C μ_b then feeds on itself too: μ_b is the mean of m_b's increments, which contain μ_b, so it
integrates the filter's own corrections and m_b keeps moving (at the end of 10,000 planar rounds still by
0.02–0.04 per 250 steps, |m_b| up to 0.34, r_i − g +0.14 to +0.38 on average at the later two positions;
validation seeds 100–104). The defaults therefore start b known at 0
(``b_prior_variance`` = ``warmup_sigma_w2`` = 1e-8, the floor of σ_w²) and hold μ_b at 0
(``estimate_mu_b=False``; every noise condition of `analysis.compare` has a zero-mean walk): b moves once the
revisit pairs measure σ_w² > its floor, and tracks a walk then (a test: σ_w² 0.076 against the world's 0.1).
Measured on seeds 100–104 (10,000 planar rounds, no reward noise; the evaluation seeds 0–9 were not used to
choose): greedy success 0.730 with the paper's start, 0.736 with μ_b held alone, 0.764 with b known at the
start, 0.784 with both (|m_b| <= 0.13 at the end); threshold-keep 0.702, 0.742, 0.798, 0.786. A vague key
prior (P_0 = 100) instead collapsed on two of the five seeds (greedy 0.21 and 0.38, |m_b| up to 1.6).
Confirmed once on the evaluation seeds 0–9 (`sqkf compare --rounds 10000 --seeds 10 --variants 'sqkf[index]'
'sqkf[state]' sequential_q`, docs/results/index_10k/): greedy 0.777 ± 0.033 (was 0.736 ± 0.038; paired
+0.041 ± 0.044, p = 0.062, 8 of 10 seeds higher), threshold-keep 0.760 ± 0.031 (unchanged, 0.760), training
0.799 ± 0.013 (0.756); against sequential Q −0.013 ± 0.044 (p = 0.52; was −0.054, p = 0.033). At the end
r_i − g averages −0.08 to +0.16 per robot (was −0.02 to +0.39). With the eq. (4) random walk (σ_w² = 0.1,
`--conditions random_walk`, 5 seeds) b is still tracked (σ_w² estimated 0.038–0.112 at the end): greedy
0.544 ± 0.119 (was 0.506 ± 0.084; paired +0.038 ± 0.159, p = 0.54), sequential Q 0.698 ± 0.092.

Each sequence position has its own filter (its own b), as each robot has its own filter in the paper. Without
reward noise (the planar world's default) b should stay near a constant and the filter reduces to a running,
noise-weighted mean of g per Q-table index; with the planar reward noise on (``--planar.reward-noise-std``) it
tracks and removes the drift b as the paper's filter does.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numba import njit

from sqkf._validate import non_negative, positive
from sqkf.errors import ConfigError
from sqkf.local_reward import LocalRewardModel
from sqkf.noise import MIN_WINDOW, NoiseParameterEstimator

#: How μ_b and σ_w² are re-estimated (`IndexKalmanRewardEstimator`'s ``drift_estimate``).
DRIFT_ESTIMATES = ("paper", "revisits")

#: The key mode's name (`analysis.config.KEY_MODES`, `SQKFLearner`'s ``key_mode``).
INDEX_KEY = "index"

#: F below which the coupled keys are brought up to date and the lazy accumulators restart. A key last
#: observed at F₀ carries u = c/F₀ ≤ c/REBASE_BELOW, and G, H keep their increments F·γ, F²·η to a relative
#: 1e-16 only while F is not tiny: at 1e-4 the rounding of x_j stays below 1e-11·|c_j| and of P_j below
#: 1e-8·c_j²·H.
REBASE_BELOW = 1e-4
#: A key whose squared correlation with b falls below this at a rebase is decoupled (c_j = 0).
DECOUPLE_BELOW = 1e-24

# Slots of the scalar state `_s` shared with the kernel: m_b, p_b, F, G, H, μ_b, σ_w², Σ₂, σ_r², the number of
# keys seen, the number of coupled keys, the number of rebases, the step count and the longest revisit gap
# that enters the Σ₂ estimate.
_MB, _PB, _F, _G, _H, _MU, _SW2, _SV2, _SR2, _NT, _NC, _NR, _T, _HMAX = range(14)
_N_SCALARS = 14


def _finite(check: Callable[[str, Any], float], name: str, value: Any) -> float:
    """`check(name, value)` (a `sqkf._validate` range check), also refusing what is not a finite number."""
    try:
        v = check(name, value)
    except ConfigError:
        raise
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(v):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    return v


def _integer(name: str, value: Any, lowest: int, accepted: str) -> int:
    """`value` as an int if it is an integer >= `lowest` (not a bool), else ConfigError naming `accepted`."""
    try:
        ok = not isinstance(value, bool) and int(value) == value and value >= lowest
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ConfigError(f"{name} must be {accepted}, got {value!r}")
    return int(value)


@njit(cache=True)
def _rebase(x: np.ndarray, u: np.ndarray, p: np.ndarray, g0: np.ndarray, h0: np.ndarray, s: np.ndarray,
            coupled: np.ndarray, flag: np.ndarray) -> None:  # pragma: no cover - compiled
    """Bring every coupled key up to date, decouple those whose coupling died out, restart F = 1, G = H = 0."""
    f, g, h, pb = s[_F], s[_G], s[_H], s[_PB]
    kept = 0
    for i in range(int(s[_NC])):
        j = coupled[i]
        uj = u[j]
        x[j] += uj * (g - g0[j])
        p[j] -= uj * uj * (h - h0[j])
        c = uj * f
        g0[j] = 0.0
        h0[j] = 0.0
        if c * c < DECOUPLE_BELOW * p[j] * pb:
            u[j] = 0.0
            flag[j] = False
        else:
            u[j] = c
            coupled[kept] = j
            kept += 1
    s[_NC] = kept
    s[_NR] += 1.0
    s[_F] = 1.0
    s[_G] = 0.0
    s[_H] = 0.0


@njit(cache=True)
def _index_step(k: int, y: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, g0: np.ndarray, h0: np.ndarray,
                last_t: np.ndarray, last_g: np.ndarray, s: np.ndarray, touched: np.ndarray, coupled: np.ndarray,
                flag: np.ndarray, out: np.ndarray) -> float:  # pragma: no cover - compiled
    """One predict/update of the star filter (module docstring) for key k and reward y; returns x(k) after.

    Writes (h, d, 1.0) into out (3,) when key k was last observed h <= h_max steps ago with reward g' (d =
    y − g'), else (0, 0, 0.0); records this step as key k's last observation.
    """
    mb = s[_MB] + s[_MU]  # predict
    pb = s[_PB] + s[_SW2]
    f = s[_F]
    uk = u[k]
    ck = uk * f  # key k brought up to date
    xk = x[k] + uk * (s[_G] - g0[k])
    pk = p[k] - uk * uk * (s[_H] - h0[k]) + s[_SR2]
    big_s = pk + 2.0 * ck + pb + s[_SV2]
    nu = y - xk - mb
    vb = ck + pb
    vk = pk + ck
    # The other keys, lazily: x_j += c_j γ, P_j −= c_j² η, c_j ← c_j φ, with c_j = u_j F before this step.
    gamma = vb * nu / (pb * big_s)
    eta = vb * vb / (pb * pb * big_s)
    phi = 1.0 - vb * vb / (pb * big_s)
    s[_G] += f * gamma
    s[_H] += f * f * eta
    f *= phi
    s[_F] = f
    xk += vk * nu / big_s
    pk -= vk * vk / big_s
    ck -= vk * vb / big_s
    s[_MB] = mb + vb * nu / big_s
    s[_PB] = pb - vb * vb / big_s
    x[k] = xk
    p[k] = pk
    u[k] = ck / f
    g0[k] = s[_G]
    h0[k] = s[_H]
    if not flag[k]:
        flag[k] = True
        coupled[int(s[_NC])] = k
        s[_NC] += 1.0
    t = s[_T]
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    if last_t[k] < 0.0:
        touched[int(s[_NT])] = k
        s[_NT] += 1.0
    elif t - last_t[k] <= s[_HMAX]:
        out[0] = t - last_t[k]
        out[1] = y - last_g[k]
        out[2] = 1.0
    last_t[k] = t
    last_g[k] = y
    s[_T] = t + 1.0
    if f < REBASE_BELOW:
        _rebase(x, u, p, g0, h0, s, coupled, flag)
    return xk


class IndexKalmanRewardEstimator:
    """Estimates r(key) from g = r(key) + b + v with keys independent given b (see the module docstring).

    State: per key x_j, P_j, c_j = P(j, b) (kept lazily); m_b, p_b. Start: x = 0, m_b = 0, P_j = `prior_variance`,
    c_j = 0, p_b = `b_prior_variance` (both 1 by default: P = I, as the paper's filter starts); μ_b = `mu_b`,
    σ_w² = `sigma_w2`, Σ₂ = `sigma_v2`.

    Args:
        n_keys: K, the number of keys (the entries of the position's Q-table).
        sigma_w2: σ_w² [reward² per step] of b's random walk, held during the warm-up (paper: 0.1).
        mu_b: μ_b [reward per step], b's drift, held during the warm-up (paper: 0).
        estimate_noise: Re-estimate μ_b and σ_w² online (default True), as `drift_estimate` says.
        drift_estimate: How: ``paper`` (Section III.C: mean and variance of the increments of m_b) or
            ``revisits`` (μ_b as the paper, σ_w² from the covariance of the revisit differences of two keys).
        window: n > 200: the warm-up of the noise estimates and the window of both.
        sigma_w2_min: Floor of the estimated σ_w² [reward² per step].
        sigma_v2: Σ₂₀ [reward²], the observation-noise variance held until n revisits were seen, > 0.
        sigma_v2_min: Floor of the estimated Σ₂ [reward²], > 0 (keeps S > 0 and the update well defined).
        estimate_sigma_v2: Re-estimate Σ₂ online from the revisits (default True); False holds Σ₂₀.
        revisit_window: The number of revisits the Σ₂ estimate averages over, >= 2.
        max_gap: h_max [steps], the longest gap between two observations of a key that enters the Σ₂
            estimate, >= 1.
        sigma_r2: σ_r² [reward² per visit], added to the observed key's variance before each update, >= 0.
        prior_variance: P_j at the start [reward²], > 0 (the paper's P = I: 1).
        b_prior_variance: p_b at the start [reward²], > 0 (the paper's P = I: 1; `INDEX_DEFAULTS`: b starts
            known at 0).
        estimate_mu_b: Re-estimate μ_b as Section III.C says (default True, the paper's); False holds μ_b at
            `mu_b` (`INDEX_DEFAULTS`: the III.C estimate feeds on itself, see the module docstring).

    Raises:
        ConfigError: an argument out of range.
    """

    def __init__(self, n_keys: int, *, sigma_w2: float = 0.1, mu_b: float = 0.0, estimate_noise: bool = True,
                 drift_estimate: str = "revisits", window: int = 250, sigma_w2_min: float = 1e-8,
                 sigma_v2: float = 1.0, sigma_v2_min: float = 1e-4, estimate_sigma_v2: bool = True,
                 revisit_window: int = 2000, max_gap: int = 50, sigma_r2: float = 0.0,
                 prior_variance: float = 1.0, b_prior_variance: float = 1.0, estimate_mu_b: bool = True) -> None:
        self.n_keys = _integer("n_keys", n_keys, 1, "an integer >= 1")
        self.prior_variance = _finite(positive, "prior_variance", prior_variance)
        self.b_prior_variance = _finite(positive, "b_prior_variance", b_prior_variance)
        if not isinstance(estimate_mu_b, (bool, np.bool_)):
            raise ConfigError(f"estimate_mu_b must be True or False, got {estimate_mu_b!r}")
        self.window = _integer("window", window, MIN_WINDOW, "an integer > 200 (paper Section III.C)")
        sigma_w2 = _finite(non_negative, "sigma_w2", sigma_w2)
        self.sigma_v2_min = _finite(positive, "sigma_v2_min", sigma_v2_min)
        sigma_v2 = _finite(positive, "sigma_v2", sigma_v2)
        mu_b = _finite(lambda name, v: float(v), "mu_b", mu_b)
        sigma_r2 = _finite(non_negative, "sigma_r2", sigma_r2)
        self.estimate_sigma_v2 = bool(estimate_sigma_v2)
        max_gap = _integer("max_gap", max_gap, 1, "an integer >= 1 [steps]")
        self.revisit_window = _integer("revisit_window", revisit_window, 2, "an integer >= 2")
        if drift_estimate not in DRIFT_ESTIMATES:
            raise ConfigError(f"drift_estimate must be one of {list(DRIFT_ESTIMATES)}, got {drift_estimate!r}")
        self.drift_estimate = drift_estimate if estimate_noise else "held"
        self.estimate_mu_b = bool(estimate_mu_b) and self.drift_estimate != "held"
        self.sigma_w2_min = _finite(non_negative, "sigma_w2_min", sigma_w2_min)
        # The III.C estimator runs where it feeds μ_b or (``paper``) σ_w².
        self.noise = (NoiseParameterEstimator(self.window, mu_b, sigma_w2, self.sigma_w2_min)
                      if self.estimate_mu_b or self.drift_estimate == "paper" else None)
        self._s = np.zeros(_N_SCALARS)
        self._s[[_PB, _F, _MU, _SW2, _SV2, _SR2, _HMAX]] = (self.b_prior_variance, 1.0, mu_b, sigma_w2, sigma_v2,
                                                           sigma_r2, max_gap)
        self._reset_keys()
        self._out = np.zeros(3)
        self._ring = np.zeros((self.revisit_window, 3))  # (h, d, d²) of the last revisits
        self._sums = np.zeros(5)  # Σh, Σh², Σd, Σd², Σh·d² over the ring
        self._prev = np.array([-1.0, 0.0, 0.0, 0.0])  # the last revisit: key, start, end [steps], d
        self._pair_ring = np.zeros((self.revisit_window, 3))  # (d_j·d_k, overlap, h_j·h_k) of cross-key pairs
        self._pair_sums = np.zeros(3)
        self.n_pairs = 0
        self.n_revisits = 0
        self.n_steps = 0

    def _reset_keys(self) -> None:
        """Every key at its start: x = 0, P = 1, no coupling with b, not seen."""
        k = self.n_keys
        self._x = np.zeros(k)
        self._u = np.zeros(k)
        self._p = np.full(k, self.prior_variance)
        self._g0 = np.zeros(k)
        self._h0 = np.zeros(k)
        self._last_t = np.full(k, -1.0)  # step of the key's last observation (−1: never)
        self._last_g = np.zeros(k)  # g at the key's last observation
        self._touched = np.zeros(k, dtype=np.int64)  # keys seen, in the order of their first observation
        self._flag = np.zeros(k, dtype=np.bool_)  # coupled with b (u ≠ 0 possible)
        self._coupled = np.zeros(k, dtype=np.int64)

    # ----------------------------------------------------------------------------------------------------
    def update(self, key: int, g: float) -> float:
        """Feed one (key, g); return x(key) after the update, the robot's local reward r_i.

        Raises:
            ConfigError: key not an integer in 0..K−1, or g not a finite number.
        """
        k = key if type(key) is int else self._key(key)
        if not 0 <= k < self.n_keys:
            raise ConfigError(f"key must be an integer in [0, {self.n_keys}), got {key!r}")
        try:
            g = float(g)
        except (TypeError, ValueError):
            raise ConfigError(f"the global reward g must be a finite number, got {g!r}") from None
        if g - g != 0.0:
            raise ConfigError(f"the global reward g must be finite, got {g!r}")
        out = self._out
        r = _index_step(k, g, self._x, self._u, self._p, self._g0, self._h0, self._last_t, self._last_g,
                        self._s, self._touched, self._coupled, self._flag, out)
        if out[2] > 0.0 and (self.estimate_sigma_v2 or self.drift_estimate == "revisits"):
            self._observe(k, out[0], out[1])
        if self.noise is not None:
            mu, sigma_w2 = self.noise.push(self._s[_MB])
            if self.estimate_mu_b:
                self._s[_MU] = mu
            if self.drift_estimate == "paper":
                self._s[_SW2] = sigma_w2
        self.n_steps += 1
        return r

    def _key(self, key: Any) -> int:
        """`key` as an int (any integer type); ConfigError for anything else (a float key is not rounded)."""
        try:
            return operator.index(key)
        except TypeError:
            raise ConfigError(f"key must be an integer in [0, {self.n_keys}), got {key!r}") from None

    def _keys(self, keys: Any) -> np.ndarray:
        """`keys` as an int64 array of keys in [0, K); ConfigError otherwise (negative keys do not wrap)."""
        out = np.asarray(keys)
        if out.size == 0 and out.ndim == 1:
            return np.zeros(0, dtype=np.int64)
        if out.dtype.kind not in "iu" or out.ndim != 1 or out.min() < 0 or out.max() >= self.n_keys:
            raise ConfigError(f"keys must be integers in [0, {self.n_keys}), got {keys!r}")
        return out.astype(np.int64)

    def _observe(self, key: int, h: float, d: float) -> None:
        """Slide the windows of revisits (gap h, difference d) and of cross-key pairs; re-estimate once full."""
        n = self.revisit_window
        t = self.n_revisits
        ring, sums = self._ring, self._sums
        pos = t % n
        d2 = d * d
        if t >= n:
            h_old, d_old, d2_old = ring[pos]
            sums -= (h_old, h_old * h_old, d_old, d2_old, h_old * d2_old)
        ring[pos] = h, d, d2
        sums += (h, h * h, d, d2, h * d2)
        self.n_revisits = t + 1
        end = self._s[_T] - 1.0  # this step
        prev_key, prev_start, prev_end, prev_d = self._prev
        overlap = min(prev_end, end) - max(prev_start, end - h)
        if prev_key != key and prev_key >= 0 and overlap > 0.0:
            self._push_pair(prev_d * d, overlap, (prev_end - prev_start) * h)
        self._prev[:] = key, end - h, end, d
        if t + 1 < n:
            return
        if (t + 1) % n == 0:  # re-sum so that rounding cannot accumulate
            hs, ds, d2s = ring.T
            sums[:] = hs.sum(), hs @ hs, ds.sum(), d2s.sum(), hs @ d2s
        s = self._s
        mu2 = (sums[2] / sums[0]) ** 2  # μ̂² (E[d] = μ_b h; every h >= 1)
        if self.drift_estimate == "revisits":
            if self.n_pairs >= n:  # E[d_j d_k] = σ_w² o + μ_b² h_j h_k
                pairs = self._pair_sums
                s[_SW2] = max(self.sigma_w2_min, (pairs[0] - mu2 * pairs[2]) / pairs[1])
        if self.estimate_sigma_v2:  # E[d²] = 2Σ₂ + σ_w² h + μ_b² h²
            s[_SV2] = max(self.sigma_v2_min, 0.5 * (sums[3] - mu2 * sums[1] - s[_SW2] * sums[0]) / n)

    def _push_pair(self, product: float, overlap: float, gaps: float) -> None:
        """One pair of consecutive revisits of two keys whose intervals overlap: d_j·d_k, the overlap, h_j·h_k."""
        n = self.revisit_window
        t = self.n_pairs
        ring, sums = self._pair_ring, self._pair_sums
        pos = t % n
        if t >= n:
            sums -= ring[pos]
        ring[pos] = product, overlap, gaps
        sums += ring[pos]
        self.n_pairs = t + 1
        if self.n_pairs % n == 0:
            sums[:] = ring.sum(axis=0)

    # ----------------------------------------------------------------------------------------------------
    def _current(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, P, c) of `keys` brought up to date (nothing is stored)."""
        s, u = self._s, self._u[keys]
        x = self._x[keys] + u * (s[_G] - self._g0[keys])
        p = self._p[keys] - u * u * (s[_H] - self._h0[keys])
        return x, p, u * s[_F]

    def reward(self, key: int) -> float:
        """x(key), the current estimate of r(key).

        Raises:
            ConfigError: key not an integer in 0..K−1.
        """
        k = self._key(key)
        if not 0 <= k < self.n_keys:
            raise ConfigError(f"key must be an integer in [0, {self.n_keys}), got {key!r}")
        return float(self._current(np.array([k]))[0][0])

    @property
    def x(self) -> np.ndarray:
        """(r(1) .. r(K), b), shape (K+1,)."""
        return np.append(self._current(np.arange(self.n_keys))[0], self._s[_MB])

    def covariance(self, keys: Sequence[int]) -> np.ndarray:
        """The (len(keys)+1)² covariance of (r(keys), b) the filter holds (key-key terms c_i c_j / p_b).

        Raises:
            ConfigError: a key not an integer in 0..K−1.
        """
        keys = self._keys(list(keys) if not isinstance(keys, np.ndarray) else keys)
        _, p, c = self._current(keys)
        pb = self._s[_PB]
        out = np.empty((keys.size + 1, keys.size + 1))
        out[:-1, :-1] = np.outer(c, c) / pb
        out[np.arange(keys.size), np.arange(keys.size)] = p
        out[:-1, -1] = out[-1, :-1] = c
        out[-1, -1] = pb
        return out

    @property
    def b(self) -> float:
        """m_b, the current estimate of b."""
        return float(self._s[_MB])

    @property
    def mu_b(self) -> float:
        """μ_b in use [reward per step]."""
        return float(self._s[_MU])

    @property
    def sigma_w2(self) -> float:
        """σ_w² in use [reward² per step]."""
        return float(self._s[_SW2])

    @property
    def sigma_v2(self) -> float:
        """Σ₂ in use [reward²]."""
        return float(self._s[_SV2])

    @property
    def n_rebases(self) -> int:
        """Restarts of the lazy accumulators so far."""
        return int(self._s[_NR])

    @property
    def n_seen(self) -> int:
        """Keys observed at least once."""
        return int(self._s[_NT])

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit for bit; the per-key arrays only at the keys observed so far."""
        keys = self._touched[:self.n_seen].copy()
        out: dict[str, Any] = {"key_mode": INDEX_KEY, "n_keys": self.n_keys, "keys": keys,
                               "coupled": self._coupled[:int(self._s[_NC])].copy(),
                               "x": self._x[keys], "u": self._u[keys], "p": self._p[keys], "g0": self._g0[keys],
                               "h0": self._h0[keys], "last_t": self._last_t[keys], "last_g": self._last_g[keys],
                               "scalars": self._s.copy(), "ring": self._ring.copy(),
                               "sums": self._sums.copy(), "n_revisits": self.n_revisits, "n_steps": self.n_steps,
                               "prev": self._prev.copy(), "pair_ring": self._pair_ring.copy(),
                               "pair_sums": self._pair_sums.copy(), "n_pairs": self.n_pairs}
        out.update({f"setting/{k}": v for k, v in self._settings().items()})
        if self.noise is not None:
            out.update({f"noise/{k}": v for k, v in self.noise.state_dict().items()})
        return out

    def _settings(self) -> dict[str, Any]:
        """The constructor's settings that the state's numbers depend on (recorded in `state_dict`; the noise
        estimator's window only where the Section III.C estimator runs, estimate_mu_b only where the drift is
        estimated)."""
        out = {"drift_estimate": self.drift_estimate, "estimate_sigma_v2": self.estimate_sigma_v2,
               "revisit_window": self.revisit_window, "max_gap": int(self._s[_HMAX]),
               "sigma_r2": float(self._s[_SR2]), "prior_variance": self.prior_variance,
               "b_prior_variance": self.b_prior_variance, "sigma_v2_min": self.sigma_v2_min,
               "sigma_w2_min": self.sigma_w2_min}
        if self.drift_estimate != "held":
            out["estimate_mu_b"] = self.estimate_mu_b
        if self.noise is not None:
            out["window"] = self.window
        return out

    def _check_settings(self, state: dict[str, Any]) -> None:
        """ConfigError naming the first setting in which `state` differs from this filter."""
        scalars = np.asarray(state["scalars"], dtype=float)
        if scalars.shape != self._s.shape:
            raise ConfigError(f"the index filter state holds {scalars.size} scalars, this filter {self._s.size}")
        if np.shape(state["pair_ring"])[1:] != self._pair_ring.shape[1:]:
            raise ConfigError("the index filter state was written before the revisit estimates took the drift "
                              "out (its pairs lack h_j·h_k); it cannot be continued by this version")
        # States written before the settings were recorded: what their arrays and scalars still tell.
        saved = {"revisit_window": len(state["ring"]), "max_gap": int(scalars[_HMAX]), "sigma_r2": float(scalars[_SR2])}
        saved.update({k[len("setting/"):]: v for k, v in state.items() if k.startswith("setting/")})
        has_noise = any(k.startswith("noise/") for k in state)
        # States written before b's start and μ_b's estimate were settings: p_b = 1, μ_b as Section III.C.
        saved.setdefault("b_prior_variance", 1.0)
        if saved.get("drift_estimate", "revisits" if has_noise else "held") != "held":
            saved.setdefault("estimate_mu_b", True)
        if "drift_estimate" not in saved and has_noise != (self.drift_estimate != "held"):
            raise ConfigError(f"the index filter state was made with estimate_noise={has_noise}, this filter has "
                              f"estimate_noise={not has_noise}; build the learner with the state's settings")
        for name, mine in self._settings().items():
            theirs = saved.get(name, mine)
            if theirs != mine:
                hint = " ('held': estimate_noise=False)" if "held" in (theirs, mine) else ""
                raise ConfigError(f"the index filter state was made with {name}={theirs!r}, this filter has "
                                  f"{name}={mine!r}{hint}; build the learner with the state's settings")

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a state made by `state_dict`.

        Raises:
            ConfigError: the state is of another filter or key count, or was made with other settings (the
                windows, max_gap, sigma_r2, the noise estimates, the prior variances of r and b or the floors).
        """
        if str(state.get("key_mode", "")) != INDEX_KEY or "keys" not in state:
            raise ConfigError(f"the filter state is not of the {INDEX_KEY!r} key's filter (key mode "
                              f"{state.get('key_mode', 'state or state_action')!r}); build the learner with that key")
        if int(state["n_keys"]) != self.n_keys:
            raise ConfigError(f"the index filter state has {int(state['n_keys'])} keys, this filter {self.n_keys}")
        self._check_settings(state)
        keys = np.asarray(state["keys"], dtype=np.int64)
        coupled = np.asarray(state["coupled"], dtype=np.int64)
        self._reset_keys()
        for name in ("x", "u", "p", "g0", "h0", "last_t", "last_g"):
            getattr(self, f"_{name}")[keys] = state[name]
        self._touched[:keys.size] = keys
        self._flag[coupled] = True
        self._coupled[:coupled.size] = coupled
        self._s[:] = state["scalars"]
        self._ring[:] = state["ring"]
        self._sums[:] = state["sums"]
        self.n_revisits = int(state["n_revisits"])
        self.n_steps = int(state["n_steps"])
        self._prev[:] = state["prev"]
        self._pair_ring[:] = state["pair_ring"]
        self._pair_sums[:] = state["pair_sums"]
        self.n_pairs = int(state["n_pairs"])
        if self.noise is not None:
            self.noise.load_state_dict({k[len("noise/"):]: v for k, v in state.items() if k.startswith("noise/")})


#: The index filter's own parameters with their defaults (beyond the paper's; see `IndexKalmanRewardEstimator`).
#: b starts known (``b_prior_variance``, ``warmup_sigma_w2`` at the floor of σ_w²) and μ_b is held at 0
#: (``estimate_mu_b``): b moves only once the revisits measure a drift (module docstring, "Where b starts").
#: ``warmup_sigma_w2`` [reward² per step] replaces the learner's ``sigma_w2`` (the paper's σ0² = 0.1) as the
#: σ_w² held until the revisit estimate of σ_w² is in.
INDEX_DEFAULTS: dict[str, Any] = {"drift_estimate": "revisits", "sigma_v2": 1.0, "sigma_v2_min": 1e-4,
                                  "revisit_window": 2000, "max_gap": 50, "sigma_r2": 0.0,
                                  "prior_variance": 1.0, "b_prior_variance": 1e-8, "warmup_sigma_w2": 1e-8,
                                  "estimate_mu_b": False}


class IndexLocalReward(LocalRewardModel):
    """r_i = x(s, a^1..a^i) of the filter of robot i's sequence position (key mode ``index``).

    Args:
        n_states: |S|.
        action_set_sizes: m_i per robot, world order.
        sequence: Returns the current sequence (sequence[pos] = world index of the robot at position pos); the
            filters belong to the positions, as the Q-tables do.
        **filter_params: Passed to every `IndexKalmanRewardEstimator`.
    """

    key_mode = INDEX_KEY

    def __init__(self, n_states: int, action_set_sizes: Sequence[int], sequence: Callable[[], Sequence[int]],
                 **filter_params: Any) -> None:
        self._m = [int(m) for m in action_set_sizes]
        self._sequence = sequence
        self._n_states = int(n_states)
        self._by_position: list[IndexKalmanRewardEstimator] | None = None
        self._params = filter_params
        IndexKalmanRewardEstimator(1, **filter_params)  # validate now, before a learner is built around it

    def _build(self, seq: Sequence[int]) -> list[IndexKalmanRewardEstimator]:
        size, out = self._n_states, []
        for robot in seq:
            size *= self._m[robot]
            out.append(IndexKalmanRewardEstimator(size, **self._params))
        return out

    @property
    def position_filters(self) -> list[IndexKalmanRewardEstimator]:
        """The filters by sequence position."""
        if self._by_position is None:
            self._by_position = self._build(self._sequence())
        return self._by_position

    @property
    def filters(self) -> list[IndexKalmanRewardEstimator]:
        """The filters in world robot order (robot i's filter is that of its current position)."""
        by_pos = self.position_filters
        out: list[IndexKalmanRewardEstimator] = [None] * len(by_pos)  # type: ignore[list-item]
        for pos, robot in enumerate(self._sequence()):
            out[robot] = by_pos[pos]
        return out

    def local_rewards(self, state: int, action_indices: Sequence[int], g: float) -> list[float]:
        filters = self.position_filters
        m = self._m
        r = [0.0] * len(m)
        e = state
        for pos, robot in enumerate(self._sequence()):
            e = e * m[robot] + action_indices[robot]
            r[robot] = filters[pos].update(e, g)
        return r

    def state_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"key_mode": INDEX_KEY}
        for pos, f in enumerate(self.position_filters):
            out.update({f"position{pos}/{k}": v for k, v in f.state_dict().items()})
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore the filters.

        Raises:
            ConfigError: the state was written with another key mode.
        """
        saved = str(state.get("key_mode", "state or state_action"))
        if saved != INDEX_KEY:
            raise ConfigError(f"the learner state was written with key_mode {saved!r}; build the learner with "
                              f"key_mode={saved!r} to continue it (this one has {INDEX_KEY!r})")
        for pos, f in enumerate(self.position_filters):
            p = f"position{pos}/"
            f.load_state_dict({k[len(p):]: v for k, v in state.items() if k.startswith(p)})


def index_reward_model(learner: Any, index_params: dict[str, Any]) -> IndexLocalReward:
    """The ``index`` key's reward model for an `SQKFLearner`: its filter parameters (estimate_noise, window,
    sigma_w2_min) and `index_params` over `INDEX_DEFAULTS`; records the latter in ``learner.params``.

    The σ_w² held until it is estimated is ``warmup_sigma_w2`` of `INDEX_DEFAULTS` / `index_params`, not the
    learner's ``sigma_w2`` (the paper's σ0², which the ``state`` and ``state_action`` filters use).

    Raises:
        ConfigError: ``max_active_keys`` set (the key window of the exact filter; this filter keeps no dense
            covariance), an unknown name in `index_params` or a ``warmup_sigma_w2`` that is not a finite
            number >= 0.
    """
    params = dict(learner._kalman)
    params.pop("key_mode")
    params.pop("mu_b")
    if params.pop("max_active_keys", 0):
        raise ConfigError("max_active_keys (kalman_keys) applies to the exact filter of the state and "
                          "state_action keys; the index key's filter keeps no dense covariance: leave it at 0")
    unknown = sorted(set(index_params) - set(INDEX_DEFAULTS))
    if unknown:
        raise ConfigError(f"unknown index_params {unknown}; accepted: {sorted(INDEX_DEFAULTS)}")
    own = {**INDEX_DEFAULTS, **index_params}
    learner.params.update({"observation_noise": "estimated", **own})
    params["sigma_w2"] = _finite(non_negative, "warmup_sigma_w2", own.pop("warmup_sigma_w2"))
    return IndexLocalReward(learner.spec.n_states, learner._m, lambda: learner.order.sequence, **params, **own)

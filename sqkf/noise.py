"""Online estimation of the reward-noise parameters μ_b and σ_w² (paper Section III.C)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sqkf._validate import non_negative
from sqkf.errors import ConfigError
from sqkf.kalman_kernels import (
    NOISE_COUNT,
    NOISE_FIELDS,
    NOISE_MIN,
    NOISE_MU,
    NOISE_SUM_D,
    NOISE_SUM_D2,
    NOISE_SW2,
    NOISE_WINDOW,
    noise_push,
)

#: Smallest accepted window: the paper asks for n > 200 warm-up steps.
MIN_WINDOW = 201


class NoiseParameterEstimator:
    """Sliding-window estimate of the drift μ_b and variance σ_w² of the random walk b_t.

    The filter feeds in its estimate of b, x(|S|+1), after every step. For the first `window` steps (the
    warm-up, n > 200 in the paper) the parameters stay at μ0 and σ0². From then on, at every step, the last
    n = `window` b-estimates give n−1 increments d_k and, exactly as the paper's formulas read::

        μ_b  = (1/(n−1)) Σ d_k
        σ_w² = (1/(n−1)) Σ (d_k − μ_b)²

    The sums are kept as running sums over a ring buffer, so a step is O(1); they are recomputed from the
    buffer every `window` steps so that rounding cannot accumulate.

    σ_w² is floored at `sigma_w2_min` (default 1e-8). Why: the innovation variance is S = C P Cᵀ + σ_w² ≥ σ_w²
    because P is positive semi-definite, so the floor keeps S away from zero; with σ_w² = 0 (b estimates that
    never move, e.g. constant rewards) S can reach exactly 0 and the gain would be 0/0.

    Args:
        window: n, the number of b-estimates in the window; n > 200.
        mu0: μ0 [reward units per step], held during the warm-up.
        sigma_w2_0: σ0² [reward units² per step], held during the warm-up.
        sigma_w2_min: Floor on the estimated σ_w².
        compiled: Update the ring buffer and the running sums in the compiled `noise_push` (default); False
            runs the same operations in Python, the reference it is tested against bit for bit.
    """

    def __init__(self, window: int = 250, mu0: float = 0.0, sigma_w2_0: float = 0.1,
                 sigma_w2_min: float = 1e-8, compiled: bool = True) -> None:
        if int(window) != window or window < MIN_WINDOW:
            raise ConfigError(f"window must be an integer > 200 (paper Section III.C), got {window!r}")
        self.window = int(window)
        self.mu0 = float(mu0)
        self.sigma_w2_0 = non_negative("sigma_w2_0", sigma_w2_0)
        self.sigma_w2_min = non_negative("sigma_w2_min", sigma_w2_min)
        self.compiled = bool(compiled)
        # Ring buffer of the last n b-estimates: an array for the kernel, floats (fast to index) otherwise.
        self._buf: list[float] | np.ndarray = np.zeros(self.window) if self.compiled else [0.0] * self.window
        # The running sums, the estimates and the count live in one array (layout `NOISE_FIELDS` of
        # `sqkf.kalman_kernels`), so that a kernel can push, count and estimate in one call.
        self._st = np.zeros(NOISE_FIELDS)
        self._st[NOISE_WINDOW] = self.window
        self._st[NOISE_MIN] = self.sigma_w2_min
        self.mu = self.mu0
        self.sigma_w2 = self.sigma_w2_0

    # The fields of `_st` by name (counts below 2**53 are exact in a float64).
    mu = property(lambda self: self._st.item(NOISE_MU), lambda self, v: self._st.__setitem__(NOISE_MU, v),
                  doc="μ_b in use [reward per step]: μ0 during the warm-up, then the window's estimate.")
    sigma_w2 = property(lambda self: self._st.item(NOISE_SW2),
                        lambda self, v: self._st.__setitem__(NOISE_SW2, v),
                        doc="σ_w² in use [reward² per step]: σ0² during the warm-up, then the window's estimate.")
    _count = property(lambda self: int(self._st.item(NOISE_COUNT)),
                      lambda self, v: self._st.__setitem__(NOISE_COUNT, v))

    @property
    def warmed_up(self) -> bool:
        """True once the window is full and the parameters are estimates."""
        return self._count >= self.window

    @property
    def _sum_d(self) -> float:
        return self._st.item(NOISE_SUM_D)

    @_sum_d.setter
    def _sum_d(self, value: float) -> None:
        self._st[NOISE_SUM_D] = value

    @property
    def _sum_d2(self) -> float:
        return self._st.item(NOISE_SUM_D2)

    @_sum_d2.setter
    def _sum_d2(self, value: float) -> None:
        self._st[NOISE_SUM_D2] = value

    @property
    def count(self) -> int:
        """b-estimates pushed so far."""
        return self._count

    @property
    def buffer(self) -> np.ndarray:
        """The compiled path's ring buffer (window,), for a kernel that calls `noise_push` itself."""
        if not self.compiled:
            raise ConfigError("only a compiled NoiseParameterEstimator exposes its buffer to kernels")
        return self._buf  # type: ignore[return-value]

    @property
    def sums(self) -> np.ndarray:
        """The running Σ d_k and Σ d_k², shape (2,), for a kernel that calls `noise_push` itself (a view)."""
        return self._st[NOISE_SUM_D:NOISE_SUM_D2 + 1]

    @property
    def fields(self) -> np.ndarray:
        """The whole state array (`sqkf.kalman_kernels.NOISE_FIELDS` layout), for `filter_step` (a live view)."""
        return self._st

    def advance(self) -> tuple[float, float]:
        """Count one b-estimate that a kernel already recorded with `noise_push` on `buffer` and `sums` at
        `count`; return the parameters (μ_b, σ_w²) for the next step (as `push` does)."""
        self._count += 1
        return self._estimate(self._count)

    def push(self, b: float) -> tuple[float, float]:
        """Record one b-estimate and return the parameters (μ_b, σ_w²) for the next step."""
        if self.compiled:
            noise_push(self._buf, self.sums, self._count, float(b))  # type: ignore[arg-type]
            return self.advance()
        n = self.window
        buf = self._buf
        c = self._count
        pos = c % n
        if c >= 1:
            d_new = b - buf[(c - 1) % n]
            self._sum_d += d_new
            self._sum_d2 += d_new * d_new
        if c >= n:
            # The oldest value leaves the window, taking its increment to the next-oldest value with it.
            d_old = buf[(c - n + 1) % n] - buf[pos]
            self._sum_d -= d_old
            self._sum_d2 -= d_old * d_old
        buf[pos] = float(b)
        c += 1
        self._count = c
        return self._estimate(c)

    def _estimate(self, c: int) -> tuple[float, float]:
        """(μ_b, σ_w²) after the c-th push: the warm-up values, or the window's estimates."""
        n = self.window
        if c >= n:
            if c % n == 0:
                self._resync()
            m = n - 1
            mu = self._sum_d / m
            var = (self._sum_d2 - m * mu * mu) / m
            self.mu = mu
            self.sigma_w2 = var if var > self.sigma_w2_min else self.sigma_w2_min
        return self.mu, self.sigma_w2

    def history(self) -> np.ndarray:
        """The b-estimates inside the window, oldest first, shape (min(count, n),)."""
        n = self.window
        c = self._count
        buf = np.array(self._buf, dtype=float)  # a copy: the compiled path's buffer is live
        if c < n:
            return buf[:c]
        return np.roll(buf, -(c % n))

    def _resync(self) -> None:
        d = np.diff(self.history())
        self._sum_d = float(d.sum())
        self._sum_d2 = float(d @ d)

    def state_dict(self) -> dict[str, Any]:
        return {"history": self.history(), "count": self._count, "mu": self.mu, "sigma_w2": self.sigma_w2,
                "sum_d": self._sum_d, "sum_d2": self._sum_d2}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        hist = np.asarray(state["history"], dtype=float)
        count = int(state["count"])
        n = self.window
        if len(hist) != min(count, n):
            raise ConfigError(f"noise history holds {len(hist)} values for count {count} and window {n}")
        buf = np.zeros(n)
        if count < n:
            buf[:count] = hist
        else:
            buf[:] = np.roll(hist, count % n)
        if self.compiled:
            self._buf[:] = buf  # in place: a filter's kernel holds this array
        else:
            self._buf = buf.tolist()
        self._count = count
        self._resync()
        # The running sums are restored as they were, so that a resumed run continues bit for bit.
        self._sum_d = float(state.get("sum_d", self._sum_d))
        self._sum_d2 = float(state.get("sum_d2", self._sum_d2))
        self.mu = float(state["mu"])
        self.sigma_w2 = float(state["sigma_w2"])

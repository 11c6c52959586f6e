"""Kalman-filter reward estimation, fast exact path (paper Section III, models (5) and (6))."""

from __future__ import annotations

import ctypes
import math
from typing import Any

import numpy as np

from sqkf._validate import non_negative, positive_int
from sqkf.blas import GEMV_ONE_THREAD_BELOW as _GEMV_ONE_THREAD_BELOW
from sqkf.blas import blas_function, thread_limiter
from sqkf.errors import ConfigError
from sqkf.kalman_kernels import (
    FILTER_DEGENERATE,
    FILTER_FIELDS,
    FILTER_FOLD_EVERY,
    FILTER_MU_B,
    FILTER_RTOL,
    FILTER_STEPS,
    FILTER_SW2,
    FILTER_T,
    FOLD_DUE,
    NOISE_FIELDS,
    RESYNC_DUE,
    filter_step,
)
from sqkf.noise import NoiseParameterEstimator

#: An innovation variance S = C P̂ Cᵀ at or below this fraction of P̂(key,key) + P̂(b,b) counts as zero.
DEGENERATE_S_RTOL = 1e-12

_INITIAL_CAPACITY = 8

#: Pending rank-1 updates folded into the stored covariance at once (one BLAS-3 `dsyrk`). Measured here at
#: ~560 and ~2,600 active keys, one thread: 16 to 64 cost about the same at 560 keys, 32–64 are best at
#: 2,600; per update the filter then costs about 1/5 of the per-step `dsyr` on the capacity-sized array.
FOLD_EVERY = 32


_dsyrk = blas_function("dsyrk", 10)
_dgemv = blas_function("dgemv", 11)
_set_threads_local = thread_limiter(_dgemv)


def _syrk_lower_minus(c: np.ndarray, a: np.ndarray, n: int, k: int) -> None:
    """c[:n, :n] −= a[:n, :k] a[:n, :k]ᵀ on the lower triangle, in place (both Fortran-ordered float64)."""
    if n == 0 or k == 0:
        return
    if not (c.flags.f_contiguous and a.flags.f_contiguous and c.dtype == a.dtype == np.float64
            and n <= c.shape[0] == c.shape[1] and n <= a.shape[0] and k <= a.shape[1]):
        raise ValueError("_syrk_lower_minus needs Fortran-ordered float64 arrays that hold the block")
    byref = ctypes.byref
    _dsyrk(ctypes.c_char_p(b"L"), ctypes.c_char_p(b"N"), byref(ctypes.c_int(n)), byref(ctypes.c_int(k)),
           byref(ctypes.c_double(-1.0)), ctypes.c_void_p(a.ctypes.data), byref(ctypes.c_int(a.shape[0])),
           byref(ctypes.c_double(1.0)), ctypes.c_void_p(c.ctypes.data), byref(ctypes.c_int(c.shape[0])))


class KalmanRewardEstimator:
    """Estimates the local reward r(key) from the global reward g = r(key) + b (paper models (5)/(6)).

    State x = (r(1) .. r(K), b), length K+1, with x0 = 0, P0 = I, A = I and Σ₂ = 0. Each `update(key, g)`:

    - predict: x̂ = x + B·u with u = (0..0, μ_b), P̂ = P + Σ₁ with Σ₁ = σ_w² in the last entry only;
    - update with C = e_key + e_b: S = C P̂ Cᵀ, K = P̂Cᵀ/S, x = x̂ + K(g − C x̂), P = (I − KC)P̂;
    - return x(key), the r_i that the learner uses.

    **Why the fast path is exact.** With v = P̂Cᵀ the update is P = P̂ − v vᵀ/S, a rank-1 change. A key j
    that has never been observed has row and column e_j in P (P0 = I, and the predict step only touches b),
    so v_j = P̂(j,key) + P̂(j,b) = 0 whenever j ≠ key; its row, column and x_j therefore never change until
    the key is observed. The filter keeps a dense covariance only over b and the keys seen so far (b in slot
    0), grown by amortised doubling; unused slots hold identity rows, and because v is 0 there the rank-1
    update leaves them unchanged. Results equal the full (K+1)-dimensional filter up to rounding;
    `tests/sqkf/test_sqkf_kalman.py` checks this.

    **Deferred rank-1 updates.** The covariance is kept as P = P_base − W Wᵀ, where the columns of W are the
    last t ≤ `FOLD_EVERY` update vectors w = v/√S. A step only needs columns `key` and b of P̂, which it
    rebuilds as P_base[:, j] − W (W[j, :])ᵀ in O(n·t); it then appends w to W. When t reaches `FOLD_EVERY`
    the pending updates are folded into P_base with one BLAS-3 `dsyrk` on the lower triangle of the active
    n×n block only (Fortran order; called through scipy's `cython_blas` table, which takes the leading
    dimension), so the block is streamed once per `FOLD_EVERY` steps instead of once per step. The fold
    schedule depends only on the number of non-degenerate updates, and `state_dict` stores P_base and W as
    they are, so a reloaded filter continues bit for bit. Rounding differs from a per-step rank-1 update by
    the order of the subtractions only.

    **Compiled step.** By default (``compiled=True``) each step runs in one compiled call
    (`sqkf.kalman_kernels.filter_step`: the predict and update of `kalman_step`, the step counters and the
    noise window's push and estimate, and every `FOLD_EVERY` updates the fold, the same `dsyrk` call), on the
    filter's scalar state kept in one array (`mu_b`, `sigma_w2`, `n_steps` and `n_degenerate` read it); the
    noise window's periodic re-summation stays numpy called from here (`finish_step`). The numpy path
    (``compiled=False``) is its reference: both perform the same float operations and reach the same BLAS
    routines, so they agree bit for bit (`tests/sqkf/test_sqkf_compiled.py`). A learner may run the kernel
    itself, inside a larger compiled step (`prepare_step`, `kernel_arrays`, `finish_step`; SQKF's ``state``
    key does, `sqkf.sequential_kernels.learn_state_key`). The filter's cost per step is still O(n²) in the n
    keys seen (the fold streams the n×n block: about n²/2 multiply-adds per update), which the compiled step
    does not change; it removes the per-step Python and numpy call overhead around it. Measured over the
    2,000 rounds of `sqkf bench planar` (about 78,000 steps, up to 935 keys, CPU time): about 10 µs of the
    state key's ~15 µs filter step is the fold.

    **Zero innovation variance.** If S ≤ `DEGENERATE_S_RTOL`·(P̂(key,key) + P̂(b,b)) (e.g. the same key observed
    twice with σ_w² = 0), C x̂ is already known without error: the observation carries no information about
    any direction the filter is uncertain in, and the gain 0/0 is undefined. The update is skipped
    (x = x̂, P = P̂) and counted in `n_degenerate`, whatever the residual g − C x̂ is: with Σ₂ = 0 a nonzero
    residual contradicts the model, and the filter keeps its estimate rather than divide by zero.
    `ReferenceKalmanRewardEstimator` follows the same rule.

    **Key window (approximate, off by default).** With ``max_active_keys`` = N > 0 the dense block holds at
    most N keys. When a key outside it is observed and the block is full, the least recently observed key
    leaves it: its estimate x(key) and its variance P(key, key) are kept, its covariances with b and every
    other key are set to 0 (a block-diagonal covariance, still positive semi-definite), and the returning key
    re-enters with its kept estimate and variance and no correlations. Until the block overflows the filter
    is the exact one (same code, same bits); afterwards it forgets the couplings of keys not seen lately, so
    an evicted key no longer moves with the keys it was correlated with. A step then costs O(N²) instead of
    O(n²) in the n keys seen. This is our approximation, not the paper's filter; see
    `analysis.benchmarks.learners` for its speed and its distance from the exact estimate.

    Args:
        n_keys: K, the number of keys (|S| in `state` key mode, |S|·m_i in `state_action` mode).
        sigma_w2: σ_w² [reward² per step], fixed, or the warm-up value when `estimate_noise` is True.
        mu_b: μ_b [reward per step], the drift of b, fixed or the warm-up value.
        estimate_noise: Re-estimate μ_b and σ_w² online (paper Section III.C) with a
            `NoiseParameterEstimator`.
        window: n of the noise estimator (> 200).
        sigma_w2_min: Floor of the online σ_w² estimate.
        compiled: Run each step's arithmetic in the compiled kernel (`sqkf.kalman_kernels`, default); False
            runs the same operations in numpy, the reference that the kernel is tested against bit for bit.
        max_active_keys: N of the key window above (an approximation); 0 (default) keeps every key seen: the
            exact filter.
    """

    def __init__(self, n_keys: int, *, sigma_w2: float = 0.1, mu_b: float = 0.0, estimate_noise: bool = False,
                 window: int = 250, sigma_w2_min: float = 1e-8, compiled: bool = True,
                 max_active_keys: int = 0) -> None:
        self.n_keys = positive_int("n_keys", n_keys)
        if isinstance(max_active_keys, bool) or not isinstance(max_active_keys, (int, np.integer)) \
                or max_active_keys < 0:
            raise ConfigError(f"max_active_keys must be an integer >= 0 (0: every key, the exact filter), "
                              f"got {max_active_keys!r}")
        self.max_active_keys = int(max_active_keys)
        self._cap_limit = self.n_keys + 1 if not self.max_active_keys else min(self.n_keys, self.max_active_keys) + 1
        self._parked: dict[int, tuple[float, float]] = {}  # key → (x, variance) of keys evicted from the block
        self._clock = 0  # observations so far, for the least-recently-observed order of the key window
        self._last_seen = np.zeros(self._cap_limit, dtype=np.int64)  # per slot: the clock at its last observation
        # The scalar state (μ_b, σ_w², pending count, step counters) in one array that `filter_step` updates.
        self._fs = np.zeros(FILTER_FIELDS)
        self._fs[FILTER_RTOL] = DEGENERATE_S_RTOL
        self._fs[FILTER_FOLD_EVERY] = FOLD_EVERY
        self.sigma_w2 = non_negative("sigma_w2", sigma_w2)
        self.mu_b = float(mu_b)
        self.compiled = bool(compiled)
        self.noise = (NoiseParameterEstimator(window, self.mu_b, self.sigma_w2, sigma_w2_min, compiled=compiled)
                      if estimate_noise else None)
        # What `filter_step` reads of the noise window: its buffer and state array, or empty stand-ins.
        self._nbuf = self.noise.buffer if self.noise is not None and self.compiled else np.zeros(0)
        self._nst = self.noise.fields if self.noise is not None else np.zeros(NOISE_FIELDS)
        self.n_steps = 0
        self.n_degenerate = 0
        self._slot = [0] * self.n_keys  # slot of each key in the compact arrays; 0 = not seen yet
        self._keys: list[int] = []  # key of slot 1, 2, ...
        self._t = 0  # pending updates: columns of W
        self._fold_every = FOLD_EVERY
        self._alloc(min(_INITIAL_CAPACITY, self._cap_limit))

    # The scalar state by name (`_fs`; counts below 2**53 are exact in a float64).
    mu_b = property(lambda self: self._fs.item(FILTER_MU_B), lambda self, v: self._fs.__setitem__(FILTER_MU_B, v),
                    doc="μ_b in use [reward per step].")
    sigma_w2 = property(lambda self: self._fs.item(FILTER_SW2), lambda self, v: self._fs.__setitem__(FILTER_SW2, v),
                        doc="σ_w² in use [reward² per step].")
    n_steps = property(lambda self: int(self._fs.item(FILTER_STEPS)),
                       lambda self, v: self._fs.__setitem__(FILTER_STEPS, v), doc="Updates run so far.")
    n_degenerate = property(lambda self: int(self._fs.item(FILTER_DEGENERATE)),
                            lambda self, v: self._fs.__setitem__(FILTER_DEGENERATE, v),
                            doc="Updates skipped for a zero innovation variance.")
    _t = property(lambda self: int(self._fs.item(FILTER_T)), lambda self, v: self._fs.__setitem__(FILTER_T, v))

    # ----------------------------------------------------------------------------------------------------
    def _alloc(self, cap: int) -> None:
        P = np.asfortranarray(np.eye(cap))
        x = np.zeros(cap)
        W = np.zeros((cap, self._fold_every), order="F")
        old = getattr(self, "_P", None)
        if old is not None:
            n = self.n_active
            P[:n, :n] = old[:n, :n]
            x[:n] = self._x[:n]
            W[:n] = self._W[:n]
        self._P = P  # (cap, cap) P_base; only the lower triangle of the active block is kept up to date
        self._W = W  # (cap, fold_every) pending update vectors; rows outside the active block stay 0
        self._P_flat = P.reshape(-1, order="F")  # views for `filter_step`
        self._W_flat = W.reshape(-1, order="F")
        self._x = x  # (cap,), slot 0 is b
        # Scratch of the compiled path (`filter_step`): v = P̂Cᵀ, W c, c and the BLAS α, β, in one array.
        self._work = np.zeros(2 * cap + self._fold_every + 2)
        #: The array arguments of `filter_step` (P_flat, W_flat, x, work, fs, noise_buf, ns), rebuilt when the
        #: block grows, for a caller that runs the kernel itself (see `prepare_step`).
        self.kernel_arrays = (self._P_flat, self._W_flat, x, self._work, self._fs, self._nbuf, self._nst)
        self._v = np.zeros(cap)  # scratch for P̂Cᵀ (reference path)
        self._cap = cap
        # Fixed dgemv arguments for v −= W[:n, :t] c (m = n and n = t are set per call).
        self._gemv_m = ctypes.c_int(0)
        self._gemv_n = ctypes.c_int(0)
        self._gemv_scalars = (ctypes.c_double(-1.0), ctypes.c_int(cap), ctypes.c_int(1), ctypes.c_double(1.0))
        self._c = np.zeros(self._fold_every)  # scratch for c = W[j, :t] + W[b, :t]
        alpha, lda, one, beta = self._gemv_scalars
        byref = ctypes.byref
        self._gemv_args = (ctypes.c_char_p(b"N"), byref(self._gemv_m), byref(self._gemv_n), byref(alpha),
                           ctypes.c_void_p(W.ctypes.data), byref(lda), ctypes.c_void_p(self._c.ctypes.data),
                           byref(one), byref(beta), ctypes.c_void_p(self._v.ctypes.data), byref(one))

    @property
    def n_active(self) -> int:
        """1 + the number of keys seen so far (the size of the dense block)."""
        return 1 + len(self._keys)

    def _add_key(self, key: int) -> int:
        if not 0 <= key < self.n_keys:
            raise ConfigError(f"key must lie in [0, {self.n_keys}), got {key}")
        slot = self.n_active
        if slot >= self._cap_limit:  # the key window is full: the least recently observed key leaves
            return self._replace_key(key)
        if slot >= self._cap:
            self._alloc(min(2 * self._cap, self._cap_limit))
        self._keys.append(key)
        self._slot[key] = slot
        if self._parked:
            self._enter(key, slot)
        return slot

    def _replace_key(self, key: int) -> int:
        """Move the least recently observed key out of the block (key window) and `key` into its slot."""
        n = self.n_active
        slot = int(np.argmin(self._last_seen[1:n])) + 1
        old = self._keys[slot - 1]
        t = self._t
        w = self._W[slot, :t]
        self._parked[old] = (self._x.item(slot), self._P.item(slot, slot) - float(w @ w))
        self._slot[old] = 0
        self._P[slot, :] = 0.0  # no covariance with b or any other key (both triangles)
        self._P[:, slot] = 0.0
        self._W[slot, :] = 0.0
        self._P[slot, slot] = 1.0
        self._x[slot] = 0.0
        self._keys[slot - 1] = key
        self._slot[key] = slot
        self._enter(key, slot)
        return slot

    def _enter(self, key: int, slot: int) -> None:
        """A key returning to the block takes its kept estimate and variance (a new key keeps x0, P0)."""
        kept = self._parked.pop(key, None)
        if kept is not None:
            self._x[slot], self._P[slot, slot] = kept

    def _fold(self) -> None:
        """P_base −= W Wᵀ over the active block; W becomes empty."""
        t = self._t
        if t:
            n = self.n_active
            if _set_threads_local is not None:
                threads = _set_threads_local(1)
                _syrk_lower_minus(self._P, self._W, n, t)
                _set_threads_local(threads)
            else:
                _syrk_lower_minus(self._P, self._W, n, t)
            self._W[:n, :t] = 0.0
            self._t = 0

    # ----------------------------------------------------------------------------------------------------
    def update(self, key: int, g: float) -> float:
        """Run one predict and update with the observation g of key `key`; return x(key)."""
        j = self._slot[key] if 0 <= key < self.n_keys else 0
        if j == 0 or self.max_active_keys:
            j = self.prepare_step(key)[0]
        n = len(self._keys) + 1
        if self.compiled:
            flags = filter_step(self._P_flat, self._W_flat, self._x, self._work, self._fs, self._nbuf, self._nst, j, n,
                                float(g))
            if flags:
                self.finish_step(flags)
            return self._x.item(j)
        self._step_reference(j, n, g)
        self.n_steps += 1
        x = self._x
        if self.noise is not None:
            self.mu_b, self.sigma_w2 = self.noise.push(x.item(0))
        return x.item(j)

    def prepare_step(self, key: int) -> tuple[int, int]:
        """(slot of `key` in the dense block, active block size) for a step that observes `key` now: a key not
        seen yet is added (the key window's least recently observed key leaving a full block), and the key
        window's clock counts the observation. A caller that runs `filter_step` itself (on `kernel_arrays`)
        calls it before each step and `finish_step` on the flags the kernel returns; `update` does the same.

        Raises:
            ConfigError: `key` outside [0, n_keys).
        """
        j = self._slot[key] if 0 <= key < self.n_keys else 0
        if j == 0:
            j = self._add_key(key)
        if self.max_active_keys:
            self._clock += 1
            self._last_seen[j] = self._clock
        return j, len(self._keys) + 1

    def _step_reference(self, j: int, n: int, g: float) -> None:
        """Predict and update in numpy (the reference of `kalman_step`)."""
        P = self._P
        x = self._x
        t = self._t
        # Predict (A = I): only b moves. Σ₁ adds to P_base directly (P = P_base − W Wᵀ).
        x[0] += self.mu_b
        P[0, 0] += self.sigma_w2
        # v = P̂ Cᵀ = P̂[:, key] + P̂[:, b]; only the lower triangle is stored, so column j is P[j:, j] below the
        # diagonal and row P[j, :j] above it.
        v = self._v[:n]
        np.add(P[:j, 0], P[j, :j], out=v[:j])  # rows 0..j−1: P[i, b] + P[j, i]
        np.add(P[j:n, 0], P[j:n, j], out=v[j:])  # rows j..n−1: P[i, b] + P[i, j]
        pj0 = P.item(j, 0)
        if t:
            W = self._W
            wj = W[j, :t]
            w0 = W[0, :t]
            c = np.add(wj, w0, out=self._c[:t])
            if n * t < _GEMV_ONE_THREAD_BELOW:
                v -= W[:n, :t] @ c  # numpy's BLAS; OpenBLAS does not thread a gemv this small
            else:
                # v −= W[:n, :t] c, in place, by dgemv with the leading dimension of W, on one thread.
                self._gemv_m.value = n
                self._gemv_n.value = t
                if _set_threads_local is not None:
                    threads = _set_threads_local(1)
                    _dgemv(*self._gemv_args)
                    _set_threads_local(threads)
                else:
                    _dgemv(*self._gemv_args)
            pj0 -= float(np.dot(wj, w0))
        S = v.item(j) + v.item(0)
        # P̂(j,j) + P̂(b,b) = S − 2 P̂(j,b)
        if S <= DEGENERATE_S_RTOL * (S - 2.0 * pj0):
            self.n_degenerate += 1
        else:
            resid = g - x.item(j) - x.item(0)
            x[:n] += (resid / S) * v
            np.multiply(v, 1.0 / math.sqrt(S), out=self._W[:n, t])
            t += 1
            self._t = t
            if t == self._fold_every:
                self._fold()

    def finish_step(self, flags: int) -> None:
        """What `filter_step` leaves to Python, by the flags it returned: the fold of the pending updates and the
        noise window's periodic re-summation (with the estimate that follows it)."""
        if flags & FOLD_DUE:
            self._fold()
        if flags & RESYNC_DUE:
            noise = self.noise
            self.mu_b, self.sigma_w2 = noise._estimate(noise.count)  # the kernel has counted the push

    # ----------------------------------------------------------------------------------------------------
    def reward(self, key: int) -> float:
        """x(key), the current local-reward estimate (0 for a key never seen)."""
        j = self._slot[key]
        if j:
            return float(self._x[j])
        return self._parked[key][0] if key in self._parked else 0.0

    @property
    def b(self) -> float:
        """x(K+1), the current estimate of the noise b."""
        return float(self._x[0])

    @property
    def seen_keys(self) -> np.ndarray:
        """Keys observed so far, in the order first seen, shape (n_active − 1,)."""
        return np.asarray(self._keys, dtype=np.int64)

    def compact_covariance(self) -> np.ndarray:
        """The dense block of P over (b, seen keys...) as a symmetric copy, shape (n_active, n_active).

        Includes the pending updates (P = P_base − W Wᵀ) without folding them into the stored state.
        """
        n = self.n_active
        L = np.tril(self._P[:n, :n])
        if self._t:
            Wn = self._W[:n, : self._t]
            L -= np.tril(Wn @ Wn.T)
        return L + np.tril(L, -1).T

    def _base_covariance(self) -> np.ndarray:
        """P_base over the active block as a symmetric copy."""
        n = self.n_active
        L = np.tril(self._P[:n, :n])
        return L + np.tril(L, -1).T

    @property
    def x(self) -> np.ndarray:
        """The full state (r(1) .. r(K), b), shape (K+1,)."""
        out = np.zeros(self.n_keys + 1)
        n = self.n_active
        out[self._keys] = self._x[1:n]
        for key, (value, _) in self._parked.items():
            out[key] = value
        out[-1] = self._x[0]
        return out

    @property
    def P(self) -> np.ndarray:
        """The full covariance, built on demand, shape (K+1, K+1). Meant for tests and small K."""
        idx = np.asarray([self.n_keys] + self._keys, dtype=np.int64)
        out = np.eye(self.n_keys + 1)
        out[np.ix_(idx, idx)] = self.compact_covariance()
        for key, (_, var) in self._parked.items():
            out[key, key] = var
        return out

    # ----------------------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """The filter state. ``P`` is P_base and ``pending`` the pending update vectors W (n_active, t), so that
        the covariance is ``P − pending @ pending.T``; they are stored apart so that a reloaded filter folds on
        the same schedule and continues bit for bit. Nothing is folded in place."""
        out: dict[str, Any] = {
            "keys": self.seen_keys,
            "x": self._x[: self.n_active].copy(),
            "P": self._base_covariance(),
            "pending": self._W[: self.n_active, : self._t].copy(),
            "mu_b": self.mu_b,
            "sigma_w2": self.sigma_w2,
            "n_steps": self.n_steps,
            "n_degenerate": self.n_degenerate,
        }
        if self.max_active_keys:
            parked = sorted(self._parked)
            out.update({"window/parked_keys": np.asarray(parked, dtype=np.int64),
                        "window/parked_x": np.asarray([self._parked[k][0] for k in parked], dtype=float),
                        "window/parked_var": np.asarray([self._parked[k][1] for k in parked], dtype=float),
                        "window/last_seen": self._last_seen[: self.n_active].copy(), "window/clock": self._clock})
        if self.noise is not None:
            out.update({f"noise/{k}": v for k, v in self.noise.state_dict().items()})
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        keys = [int(k) for k in np.asarray(state["keys"]).tolist()]
        n = 1 + len(keys)
        if any(not 0 <= k < self.n_keys for k in keys) or len(set(keys)) != len(keys):
            raise ConfigError(f"filter state holds keys outside [0, {self.n_keys}) or repeated keys")
        if n > self._cap_limit:
            raise ConfigError(f"filter state holds {n - 1} keys in its block, more than max_active_keys = "
                              f"{self.max_active_keys}")
        cap = min(_INITIAL_CAPACITY, self._cap_limit)
        while cap < n:
            cap = min(2 * cap, self._cap_limit)
        self._P = None
        self._keys = []
        self._t = 0
        self._alloc(cap)
        self._slot = [0] * self.n_keys
        for i, k in enumerate(keys):
            self._slot[k] = i + 1
        self._keys = keys
        self._P[:n, :n] = np.asarray(state["P"], dtype=float)
        pending = np.asarray(state.get("pending", np.zeros((n, 0))), dtype=float)
        if pending.ndim != 2 or pending.shape[0] != n or pending.shape[1] >= self._fold_every:
            raise ConfigError(f"filter state holds pending updates of shape {pending.shape}, expected ({n}, t) "
                              f"with t < {self._fold_every}")
        self._t = pending.shape[1]
        self._W[:n, : self._t] = pending
        self._x[:n] = np.asarray(state["x"], dtype=float)
        self.mu_b = float(state["mu_b"])
        self.sigma_w2 = float(state["sigma_w2"])
        self.n_steps = int(state["n_steps"])
        self.n_degenerate = int(state["n_degenerate"])
        self._parked = {}
        self._last_seen[:] = 0
        self._clock = 0
        if self.max_active_keys and "window/clock" in state:
            self._parked = {int(k): (float(v), float(var)) for k, v, var in zip(
                np.asarray(state["window/parked_keys"]).tolist(), np.asarray(state["window/parked_x"]).tolist(),
                np.asarray(state["window/parked_var"]).tolist())}
            self._last_seen[:n] = np.asarray(state["window/last_seen"], dtype=np.int64)
            self._clock = int(state["window/clock"])
        if self.noise is not None:
            p = "noise/"
            self.noise.load_state_dict({k[len(p):]: v for k, v in state.items() if k.startswith(p)})

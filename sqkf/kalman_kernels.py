"""The Kalman reward filter's per-step arithmetic, compiled (numba, cached next to the sources).

`KalmanRewardEstimator.update` and `NoiseParameterEstimator.push` call these kernels unless they were built
with ``compiled=False``; the un-compiled methods stay as the reference, and the kernels repeat their float
operations one for one, so both give bit-identical results (`tests/sqkf/test_sqkf_compiled.py`):

- elementwise sums, products, quotients and square roots are single IEEE operations in both (numba does not
  contract a product and a sum into a fused multiply-add unless asked to, and it is not asked here);
- the product W[:n, :t] c goes to the same BLAS ``dgemv`` that numpy's ``@`` reaches (scipy's table, through
  numba's ``numba_xxgemv`` helper), with the same α and β: α = 1, β = 0 into scratch and then a subtraction
  below `_GEMV_ONE_THREAD_BELOW` matrix entries, α = −1, β = 1 in place above it;
- the one exception is the dot product W[key, :t]·W[b, :t] behind P̂(key, b), which numpy hands to a strided
  BLAS ``ddot``; the kernel sums it in the order of OpenBLAS's strided loop (pairs of products in two partial
  sums). It enters only the zero-innovation test S ≤ rtol·(S − 2 P̂(key, b)), so a last-bit difference could
  only change whether an S within rounding of that threshold counts as zero.

The fold of the pending updates (one BLAS-3 ``dsyrk`` every `FOLD_EVERY` updates) runs inside `filter_step`
(`fold_pending`, the same dsyrk of scipy's table with the same arguments as the numpy path's fold); the noise
window's periodic re-summation stays in Python: it runs once per `window` steps.
"""

from __future__ import annotations

import ctypes
import math

import llvmlite.binding as llvm
import numpy as np
from numba import cfunc, njit, types

from sqkf.blas import GEMV_ONE_THREAD_BELOW, blas_function, thread_limiter

#: numba's own wrapper of the BLAS dgemv in scipy's ``cython_blas`` table: y = α A x + β y, A column-major
#: with leading dimension lda, unit strides. Pointers are passed as integers (``array.ctypes.data``).
_xxgemv = types.ExternalFunction(
    "numba_xxgemv",
    types.intc(types.int8, types.int8, types.intp, types.intp, types.intp, types.intp, types.intp, types.intp,
               types.intp, types.intp))



@cfunc(types.intc(types.intc))
def _keep_threads(n: int) -> int:  # pragma: no cover - runs only where OpenBLAS has no per-thread setting
    return 1


#: OpenBLAS's ``openblas_set_num_threads_local`` (returns the previous count), or a no-op where there is none,
#: registered under a fixed symbol name so that the cached kernels find it in every process.
_setter = thread_limiter(blas_function("dgemv", 11))
llvm.add_symbol("sqkf_blas_set_threads_local",
                ctypes.cast(_setter, ctypes.c_void_p).value if _setter is not None else _keep_threads.address)
_set_threads_local = types.ExternalFunction("sqkf_blas_set_threads_local", types.intc(types.intc))

_KIND_D = np.int8(ord("d"))
_TRANS_N = np.int8(ord("n"))

#: The BLAS dsyrk of scipy's ``cython_blas`` table (the one `sqkf.kalman` folds with from Python), registered
#: under a fixed symbol name so that the cached kernels find it in every process; Fortran calling convention,
#: every argument a pointer (passed as an integer address).
llvm.add_symbol("sqkf_blas_dsyrk", ctypes.cast(blas_function("dsyrk", 10), ctypes.c_void_p).value)
_dsyrk = types.ExternalFunction("sqkf_blas_dsyrk", types.void(*([types.intp] * 10)))

#: Kernel status codes.
UPDATED = 0
DEGENERATE = 1

#: Fields of a `NoiseParameterEstimator`'s state array (float64; the count is exact below 2**53).
NOISE_SUM_D, NOISE_SUM_D2, NOISE_MU, NOISE_SW2, NOISE_COUNT, NOISE_WINDOW, NOISE_MIN = range(7)
NOISE_FIELDS = 7

#: Fields of a `KalmanRewardEstimator`'s scalar state array (float64; counts exact below 2**53).
FILTER_MU_B, FILTER_SW2, FILTER_T, FILTER_STEPS, FILTER_DEGENERATE, FILTER_RTOL, FILTER_FOLD_EVERY = range(7)
FILTER_FIELDS = 7

#: Flags that `filter_step` returns: what the caller still has to do after the step.
FOLD_DUE = 1  # the pending updates reached FOLD_EVERY: fold them
RESYNC_DUE = 2  # the noise window is due for its periodic re-summation and estimate (`NoiseParameterEstimator`)


@njit(cache=True)
def _strided_dot(W: np.ndarray, j: int, t: int) -> float:
    """W[j, :t]·W[0, :t] summed as OpenBLAS's strided ``ddot`` loop sums it."""
    temp1 = 0.0
    temp2 = 0.0
    i = 0
    n1 = t & -4
    while i < n1:
        m1 = W[0, i] * W[j, i]
        m2 = W[0, i + 1] * W[j, i + 1]
        m3 = W[0, i + 2] * W[j, i + 2]
        m4 = W[0, i + 3] * W[j, i + 3]
        temp1 += m1 + m3
        temp2 += m2 + m4
        i += 4
    while i < t:
        temp1 += W[0, i] * W[j, i]
        i += 1
    return temp1 + temp2


@njit(cache=True)
def kalman_step(P: np.ndarray, W: np.ndarray, x: np.ndarray, v: np.ndarray, c: np.ndarray, tmp: np.ndarray,
                scalars: np.ndarray, j: int, n: int, t: int, mu_b: float, sigma_w2: float, g: float,
                rtol: float, noise_buf: np.ndarray, noise_sums: np.ndarray, noise_count: int) -> int:
    """One predict and update of the filter in its compact layout (see `KalmanRewardEstimator`), in place;
    then the new b-estimate x[0] goes to the noise window (`noise_push`) unless `noise_count` is −1.

    Args:
        P: (cap, cap) P_base, Fortran order; lower triangle of the active block.
        W: (cap, fold_every) pending update vectors, Fortran order.
        x: (cap,) state; slot 0 is b.
        v: (cap,) scratch for P̂Cᵀ. c: (fold_every,) scratch. tmp: (cap,) scratch.
        scalars: (2,) float64 holding the BLAS α and β (written here).
        j: Slot of the observed key (≥ 1). n: Active block size. t: Pending updates (columns of W).
        mu_b: μ_b [reward per step]. sigma_w2: σ_w² [reward² per step]. g: Global reward.
        rtol: `DEGENERATE_S_RTOL`.
        noise_buf, noise_sums, noise_count: See `noise_push`; `noise_count` −1 when there is no noise window.

    Returns:
        `UPDATED` (the new column is W[:n, t]) or `DEGENERATE` (S counted as zero; nothing but the predict
        changed).
    """
    x[0] += mu_b
    P[0, 0] += sigma_w2
    for i in range(j):
        v[i] = P[i, 0] + P[j, i]
    for i in range(j, n):
        v[i] = P[i, 0] + P[i, j]
    pj0 = P[j, 0]
    if t:
        for k in range(t):
            c[k] = W[j, k] + W[0, k]
        if n * t >= GEMV_ONE_THREAD_BELOW:  # in place, on one thread (see `sqkf.blas.thread_limiter`)
            scalars[0] = -1.0
            scalars[1] = 1.0
            threads = _set_threads_local(1)
            _xxgemv(_KIND_D, _TRANS_N, n, t, scalars.ctypes.data, W.ctypes.data, W.shape[0], c.ctypes.data,
                    scalars[1:].ctypes.data, v.ctypes.data)
            _set_threads_local(threads)
        else:
            scalars[0] = 1.0
            scalars[1] = 0.0
            _xxgemv(_KIND_D, _TRANS_N, n, t, scalars.ctypes.data, W.ctypes.data, W.shape[0], c.ctypes.data,
                    scalars[1:].ctypes.data, tmp.ctypes.data)
            for i in range(n):
                v[i] -= tmp[i]
        pj0 -= _strided_dot(W, j, t)
    S = v[j] + v[0]
    status = DEGENERATE
    if not S <= rtol * (S - 2.0 * pj0):
        status = UPDATED
        resid = g - x[j] - x[0]
        gain = resid / S
        for i in range(n):
            x[i] += gain * v[i]
        scale = 1.0 / math.sqrt(S)
        for i in range(n):
            W[i, t] = v[i] * scale
    if noise_count >= 0:
        noise_push(noise_buf, noise_sums, noise_count, x[0])
    return status


@njit(cache=True)
def fold_pending(P: np.ndarray, W: np.ndarray, n: int, t: int) -> None:
    """P_base −= W Wᵀ on the lower triangle of the active n×n block (the `t` pending columns of W), then those
    columns are zeroed: the fold of `KalmanRewardEstimator`, the same dsyrk call (α = −1, β = 1, leading
    dimensions those of P and W) on one thread, so both fold the same bits.

    Args:
        P: (cap, cap) P_base, Fortran order (a transposed view of the C-ordered flat buffer).
        W: (cap, fold_every) pending update vectors, Fortran order.
        n: Active block size. t: Pending columns (> 0).
    """
    ints = np.empty(4, dtype=np.int32)  # n, k, lda, ldc
    ints[0] = n
    ints[1] = t
    ints[2] = W.shape[0]
    ints[3] = P.shape[0]
    scal = np.empty(2)  # α, β
    scal[0] = -1.0
    scal[1] = 1.0
    chars = np.empty(2, dtype=np.uint8)
    chars[0] = 76  # 'L'
    chars[1] = 78  # 'N'
    threads = _set_threads_local(1)
    _dsyrk(chars.ctypes.data, chars[1:].ctypes.data, ints.ctypes.data, ints[1:].ctypes.data, scal.ctypes.data,
           W.ctypes.data, ints[2:].ctypes.data, scal[1:].ctypes.data, P.ctypes.data, ints[3:].ctypes.data)
    _set_threads_local(threads)
    for k in range(t):
        for i in range(n):
            W[i, k] = 0.0


@njit(cache=True)
def noise_push(buf: np.ndarray, sums: np.ndarray, count: int, b: float) -> None:
    """Record b in the ring buffer and update Σd, Σd² (`sums`, shape (2,)) as `NoiseParameterEstimator.push`.

    Args:
        buf: (window,) ring buffer of b-estimates.
        sums: (2,) running Σ d_k and Σ d_k² over the increments inside the window, updated in place.
        count: b-estimates pushed before this one.
        b: The new b-estimate.
    """
    n = buf.shape[0]
    pos = count % n
    if count >= 1:
        d_new = b - buf[(count - 1) % n]
        sums[0] += d_new
        sums[1] += d_new * d_new
    if count >= n:
        d_old = buf[(count - n + 1) % n] - buf[pos]
        sums[0] -= d_old
        sums[1] -= d_old * d_old
    buf[pos] = b


@njit(cache=True)
def filter_step(P_flat: np.ndarray, W_flat: np.ndarray, x: np.ndarray, work: np.ndarray, fs: np.ndarray,
                noise_buf: np.ndarray, ns: np.ndarray, j: int, n: int, g: float) -> int:
    """One whole step of `KalmanRewardEstimator.update` in one call: `kalman_step`, the step counters and,
    with a noise window, the push of x(b) and the window's estimate of (μ_b, σ_w²) for the next step.

    It repeats the float operations of the Python steps it replaces one for one (the estimate as
    `NoiseParameterEstimator._estimate`: μ = Σd / m, σ² = (Σd² − m·μ·μ) / m with m = n − 1, floored), so
    the results are those of `kalman_step` followed by `NoiseParameterEstimator.advance`.

    Args:
        P_flat, W_flat: P and W of `kalman_step` as the flat (column-major) views of their Fortran-ordered
            arrays: a 1-D array argument costs a numba call about a quarter of what a 2-D one does.
        x: See `kalman_step`.
        work: (2·cap + fold_every + 2,) scratch: v (cap), tmp (cap), c (fold_every), the BLAS α and β.
        fs: (`FILTER_FIELDS`,) the filter's scalar state (μ_b, σ_w², pending count t, steps, degenerate
            steps, rtol, fold_every), updated in place.
        noise_buf: (window,) the noise window's ring buffer, or (0,) without a noise window.
        ns: (`NOISE_FIELDS`,) the noise window's state array (unused without one).
        j: Slot of the observed key (≥ 1). n: Active block size. g: Global reward.

    When the pending updates reach ``fold_every`` the step folds them (`fold_pending`), as the numpy path's
    `KalmanRewardEstimator._fold` does after its step; `FOLD_DUE` is then no longer returned.

    Returns:
        0, or `RESYNC_DUE` for what the caller must still do: the estimate (and the filter's μ_b, σ_w²) are
        left for the caller, which re-sums the window first.
    """
    cap = x.shape[0]
    fold_every = int(fs[FILTER_FOLD_EVERY])
    P = P_flat.reshape((cap, cap)).T  # Fortran order: P[i, k] = P_flat[k·cap + i]
    W = W_flat.reshape((fold_every, cap)).T
    v = work[:cap]
    tmp = work[cap:2 * cap]
    c = work[2 * cap:2 * cap + fold_every]
    scalars = work[2 * cap + fold_every:2 * cap + fold_every + 2]
    t = int(fs[FILTER_T])
    has_noise = noise_buf.shape[0] > 0
    count = int(ns[NOISE_COUNT]) if has_noise else -1
    status = kalman_step(P, W, x, v, c, tmp, scalars, j, n, t, fs[FILTER_MU_B], fs[FILTER_SW2], g, fs[FILTER_RTOL],
                         noise_buf, ns[NOISE_SUM_D:NOISE_SUM_D2 + 1], count)
    fs[FILTER_STEPS] += 1.0
    flags = 0
    if status == DEGENERATE:
        fs[FILTER_DEGENERATE] += 1.0
    else:
        t += 1
        fs[FILTER_T] = t
        if t == fold_every:  # fold here, as `KalmanRewardEstimator._fold` would after the step
            fold_pending(P, W, n, t)
            fs[FILTER_T] = 0
    if has_noise:
        count += 1
        ns[NOISE_COUNT] = count
        window = int(ns[NOISE_WINDOW])
        if count >= window:
            if count % window == 0:
                return flags | RESYNC_DUE
            m = window - 1
            mu = ns[NOISE_SUM_D] / m
            var = (ns[NOISE_SUM_D2] - m * mu * mu) / m
            ns[NOISE_MU] = mu
            ns[NOISE_SW2] = var if var > ns[NOISE_MIN] else ns[NOISE_MIN]
        fs[FILTER_MU_B] = ns[NOISE_MU]
        fs[FILTER_SW2] = ns[NOISE_SW2]
    return flags

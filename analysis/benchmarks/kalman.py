"""Benchmark: the fast exact Kalman reward estimator against filterpy's KalmanFilter at |S|+1 = 2049.

Run with ``python -m analysis.benchmarks.kalman``. Both filters see the same observations; the benchmark
reports the time of one filter step (predict + update) for each, their ratio, and the largest
norm-relative difference of x and P. Two cases:

- ``few_keys``: fresh filters, so only the keys of the timed observations have been seen (the fast path's
  dense block is tiny);
- ``all_keys``: the worst case for the fast path: the filter has first observed every one of the |S| keys
  (its dense block is the full (|S|+1)²), and filterpy starts from the same x and P.

filterpy's update is O(n³) (Joseph form, full matrix products), so only a few of its steps are timed.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from sqkf.kalman import KalmanRewardEstimator
from sqkf.kalman_reference import ReferenceKalmanRewardEstimator


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def _time_fast(f: KalmanRewardEstimator, keys: list[int], gs: list[float]) -> float:
    t0 = time.perf_counter()
    for k, g in zip(keys, gs):
        f.update(k, g)
    return (time.perf_counter() - t0) / len(keys)


def _case(fast: KalmanRewardEstimator, ref: ReferenceKalmanRewardEstimator, rng: np.random.Generator,
          n_states: int, n_ref_steps: int, n_fast_steps: int, key_pool: int) -> dict[str, Any]:
    keys = rng.integers(key_pool, size=n_ref_steps).tolist()
    gs = rng.normal(size=n_ref_steps).tolist()
    # Compare on the same observations; time filterpy here.
    t_fast_cmp = _time_fast(fast, keys, gs)
    t0 = time.perf_counter()
    for k, g in zip(keys, gs):
        ref.update(k, g)
    t_ref = (time.perf_counter() - t0) / n_ref_steps
    dx = _rel(fast.x, ref.x)
    dP = _rel(fast.P, ref.P)
    # A longer fast run for a steady per-step time, on keys from the same pool.
    more_keys = rng.integers(key_pool, size=n_fast_steps).tolist()
    more_g = rng.normal(size=n_fast_steps).tolist()
    t_fast = _time_fast(fast, more_keys, more_g)
    return {"fast_s_per_step": t_fast, "fast_s_per_step_compared_steps": t_fast_cmp,
            "filterpy_s_per_step": t_ref, "speedup": t_ref / t_fast, "max_rel_diff_x": dx,
            "max_rel_diff_P": dP, "dense_block": fast.n_active, "n_filterpy_steps": n_ref_steps}


def run(n_states: int = 2048, n_steps: int = 8, seed: int = 0, n_fast_steps: int = 2000) -> dict[str, Any]:
    """Time both filters; `n_steps` filterpy steps per case (each ~0.5–2 s at n_states = 2048).

    Returns:
        {"n_states", "few_keys": {...}, "all_keys": {...}} with per-step times [s], speedups and the
        norm-relative differences ‖Δx‖/‖x‖ and ‖ΔP‖/‖P‖ after the compared steps.
    """
    rng = np.random.default_rng(seed)
    out: dict[str, Any] = {"n_states": n_states}
    # Few keys: fresh filters, keys from a pool of 16.
    fast = KalmanRewardEstimator(n_states)
    ref = ReferenceKalmanRewardEstimator(n_states)
    out["few_keys"] = _case(fast, ref, rng, n_states, n_steps, n_fast_steps, key_pool=16)
    # All keys seen: observe every key once, then start filterpy from the same state.
    fast = KalmanRewardEstimator(n_states)
    for k in rng.permutation(n_states).tolist():
        fast.update(k, float(rng.normal()))
    ref = ReferenceKalmanRewardEstimator(n_states)
    ref.set_state(fast.x, fast.P)
    out["all_keys"] = _case(fast, ref, rng, n_states, n_steps, max(200, n_fast_steps // 10),
                            key_pool=n_states)
    return out


def main(quick: bool = False) -> None:
    t0 = time.perf_counter()
    res = run(n_steps=2 if quick else 8)
    n = res["n_states"]
    print(f"Kalman reward estimator, |S| = {n} (state dimension {n + 1}), one step = predict + update")
    for case in ("few_keys", "all_keys"):
        r = res[case]
        print(f"  {case:9s} dense block {r['dense_block']:5d}: "
              f"fast {r['fast_s_per_step'] * 1e6:9.1f} us/step, "
              f"filterpy {r['filterpy_s_per_step'] * 1e3:8.1f} ms/step ({r['n_filterpy_steps']} steps), "
              f"speedup {r['speedup']:9.0f}x, max rel diff x {r['max_rel_diff_x']:.1e}, "
              f"P {r['max_rel_diff_P']:.1e}")
    worst = min(res[c]["speedup"] for c in ("few_keys", "all_keys"))
    print(f"  goal >= 200x in both cases: {'met' if worst >= 200 else 'MISSED'} (worst case x{worst:.0f})")
    print(f"  total benchmark time {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()

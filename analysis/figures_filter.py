"""The filter's figure from a recorded round: each robot's learned-from reward r_i against its ground-truth
difference reward d_i = g(all) − g(all but i) (planar world), and the online noise estimates μ_b and σ_w²
of each Kalman filter over time (paper Section III.C).

Reads the ``/filter`` and ``/reward`` channels of :mod:`analysis.io.planar_recording`. A run directory's
``trace.npz`` (r_i and d_i over the last training steps, no noise estimates) is drawn by
:func:`analysis.figures.filter_trace`.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from analysis.figures import plt, save_exact
from analysis.io.recording import RecordingError, read_json


class FilterRecord(NamedTuple):
    """The filter's channels of one recorded round.

    Attributes:
        t: (K,) time of each learning step [s].
        robot_names: Robot names in world order.
        estimated: (K, n) the reward r_i each robot learned from.
        difference: (K, n) the difference reward d_i (NaN where the world gives none).
        global_reward: (K,) g.
        filter_labels: One label per Kalman filter (the robots it serves).
        b: (K, f) each filter's estimate of the noise b.
        mu_b: (K, f) each filter's noise-drift mean μ_b.
        sigma_w2: (K, f) each filter's noise-increment variance σ_w².
    """

    t: np.ndarray
    robot_names: tuple[str, ...]
    estimated: np.ndarray
    difference: np.ndarray
    global_reward: np.ndarray
    filter_labels: tuple[str, ...]
    b: np.ndarray
    mu_b: np.ndarray
    sigma_w2: np.ndarray


def _num(v: object) -> float:
    return float("nan") if v is None else float(v)  # JSON writes NaN as null


def load_filter(path: str | Path) -> FilterRecord:
    """Read ``/filter`` and ``/reward`` of a recording into arrays.

    Raises:
        RecordingError: The file is missing, not MCAP, incomplete, or has no ``/filter`` channel (the round
            was recorded without learning) or fewer rewards than filter steps.
    """
    t, filt = read_json(path, "/filter")
    t_r, rewards = read_json(path, "/reward")
    by_time = {round(float(tr), 9): r for tr, r in zip(t_r, rewards)}
    missing = [float(x) for x in t if round(float(x), 9) not in by_time]
    if missing:
        raise RecordingError(f"{str(path)!r} has /filter messages without a /reward at the same time "
                             f"(first at t = {missing[0]:.3f} s)")
    matched = [by_time[round(float(x), 9)] for x in t]
    names = tuple(filt[0]["local_rewards"])
    est = np.array([[_num(m["local_rewards"][n]) for n in names] for m in filt])
    diff = np.array([[_num(r.get("difference_rewards", {}).get(n)) for n in names] for r in matched])
    g = np.array([_num(r["g"]) for r in matched])
    labels = tuple(",".join(f["robots"]) for f in filt[0]["filters"])

    def column(key: str) -> np.ndarray:
        return np.array([[_num(f[key]) for f in m["filters"]] for m in filt]).reshape(len(filt), len(labels))

    return FilterRecord(t, names, est, diff, g, labels, column("b"), column("mu_b"), column("sigma_w2"))


def filter_estimates(rec: FilterRecord, path: str | Path, title: str = "",
                     size_px: tuple[int, int] = (1200, 1080)) -> plt.Figure:
    """One panel per robot (g, d_i, r_i against time) and two panels of μ_b and σ_w² per filter.

    Returns:
        The (closed) figure; lines carry gids ``estimated_<robot>``, ``difference_<robot>``,
        ``mu_b_<k>`` and ``sigma_w2_<k>`` (k: filter index).
    """
    n = len(rec.robot_names)
    fig, axes = plt.subplots(n + 2, 1, figsize=(size_px[0] / 120, size_px[1] / 120), dpi=120, sharex=True,
                             layout="constrained")
    for i, name in enumerate(rec.robot_names):
        ax = axes[i]
        ax.plot(rec.t, rec.global_reward, color="0.7", lw=0.8, label="global reward g")
        ax.plot(rec.t, rec.difference[:, i], lw=1.0, label="difference reward d_i", gid=f"difference_{name}")
        ax.plot(rec.t, rec.estimated[:, i], lw=1.0, label="filter estimate r_i", gid=f"estimated_{name}")
        err = np.nanmean(np.abs(rec.estimated[:, i] - rec.difference[:, i])) if np.isfinite(
            rec.difference[:, i]).any() else float("nan")
        ax.set_title(f"mean |r_i - d_i| = {err:.3f}", fontsize=8, loc="right")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=3, loc="upper left")
    for ax, key, label in ((axes[n], "mu_b", "μ_b"), (axes[n + 1], "sigma_w2", "σ_w²")):
        values = getattr(rec, key)
        for k, robots in enumerate(rec.filter_labels):
            ax.plot(rec.t, values[:, k], lw=1.1, label=f"filter of {robots}", gid=f"{key}_{k}")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[n].legend(fontsize=7, loc="upper left")
    axes[-1].set_xlabel("simulation time [s]")
    fig.suptitle(title or "Kalman-filtered local reward and online noise estimates", fontsize=10)
    save_exact(fig, path)
    return fig

"""Figures: learning curves, compare curves with 95% intervals, and the filter's estimate against the
difference reward. Headless (Agg backend)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sqkf.atomic import atomic_open  # noqa: E402


def rolling_mean(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over `window` rounds (shorter at the start), shape like `x` along the last axis."""
    x = np.asarray(x, dtype=float)
    c = np.cumsum(x, axis=-1)
    out = np.empty_like(c)
    w = min(window, x.shape[-1])
    out[..., :w] = c[..., :w] / np.arange(1, w + 1)
    out[..., w:] = (c[..., w:] - c[..., :-w]) / w
    return out


def _save(fig: plt.Figure, path: str | Path) -> None:
    with atomic_open(path, "wb") as f:
        fig.savefig(f, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)


def save_exact(fig: plt.Figure, path: str | Path) -> None:
    """Write `fig` as a PNG of exactly its size in pixels (figsize × dpi; no tight cropping), atomically."""
    with atomic_open(path, "wb") as f:
        fig.savefig(f, format="png", dpi=fig.dpi)
    plt.close(fig)


def learning_curve(metrics: Mapping[str, np.ndarray], path: str | Path, title: str = "", window: int = 100) -> None:
    """Steps per round, success rate and filter error against round, each a trailing mean."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    rounds = np.arange(1, len(metrics["steps"]) + 1)
    for ax, key, label in zip(axes, ("steps", "success", "filter_error"),
                              ("decision steps per round", "success rate", "mean |r_i - d_i|")):
        ax.plot(rounds, rolling_mean(metrics[key], window), lw=1.2)
        ax.set_xlabel("round")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{title} (trailing mean over {window} rounds)")
    _save(fig, path)


#: Range of the bounded metrics, to which the drawn intervals are cut.
_BOUNDS = {"success": (0.0, 1.0), "filter_error": (0.0, np.inf), "steps": (0.0, np.inf)}


def compare_curves(curves: Mapping[str, np.ndarray], path: str | Path, window: int = 200,
                   keys: Sequence[str] = ("steps", "success")) -> plt.Figure:
    """Mean over seeds with a 95% t-interval, per learner variant.

    Args:
        curves: variant -> array (n_metrics, n_seeds, n_rounds) ordered as `keys`.

    The interval is cut to the metric's range (a success rate's to [0, 1]).

    Returns:
        The (closed) figure; each mean line carries its variant as label.
    """
    from scipy import stats

    labels = {"steps": "decision steps per round", "success": "success rate",
              "filter_error": "mean |r_i - d_i|"}
    fig, axes = plt.subplots(1, len(keys), figsize=(6.5 * len(keys), 4.2))
    axes = np.atleast_1d(axes)
    for variant, data in curves.items():
        for ax, k in zip(axes, range(len(keys))):
            smoothed = rolling_mean(data[k], window)  # (seeds, rounds)
            n_seeds = smoothed.shape[0]
            mean = smoothed.mean(axis=0)
            rounds = np.arange(1, mean.size + 1)
            (line,) = ax.plot(rounds, mean, lw=1.3, label=variant)
            if n_seeds > 1:
                half = stats.t.ppf(0.975, n_seeds - 1) * smoothed.std(axis=0, ddof=1) / np.sqrt(n_seeds)
                lo, hi = _BOUNDS.get(keys[k], (-np.inf, np.inf))  # a rate's interval stays in [0, 1]
                ax.fill_between(rounds, np.clip(mean - half, lo, hi), np.clip(mean + half, lo, hi),
                                color=line.get_color(), alpha=0.2, lw=0)
    for ax, key in zip(axes, keys):
        ax.set_xlabel("round")
        ax.set_ylabel(labels.get(key, key))
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    n_seeds = next(iter(curves.values())).shape[1]
    fig.suptitle(f"mean over {n_seeds} seeds with 95% interval (trailing mean over {window} rounds)")
    _save(fig, path)
    return fig


def filter_trace(trace: Mapping[str, np.ndarray], path: str | Path, robot_names: Sequence[str] = (),
                 title: str = "", max_steps: int = 300) -> None:
    """The reward each robot learned from against its difference reward g(all) - g(all but i)."""
    est, diff, g = trace["estimated"], trace["difference"], trace["global_reward"]
    est, diff, g = est[-max_steps:], diff[-max_steps:], g[-max_steps:]
    n = est.shape[1]
    first = int(trace.get("first_step", 0)) + max(0, len(trace["global_reward"]) - max_steps)
    steps = np.arange(first, first + len(g))
    fig, axes = plt.subplots(n, 1, figsize=(11, 2.4 * n), sharex=True, squeeze=False)
    for i in range(n):
        ax = axes[i, 0]
        ax.plot(steps, g, color="0.7", lw=0.8, label="global reward g")
        ax.plot(steps, diff[:, i], lw=1.0, label="difference reward d_i")
        ax.plot(steps, est[:, i], lw=1.0, label="learned-from reward r_i")
        err = np.mean(np.abs(est[:, i] - diff[:, i]))
        name = robot_names[i] if i < len(robot_names) else f"robot {i}"
        ax.set_ylabel(name)
        ax.set_title(f"mean |r_i - d_i| = {err:.3f}", fontsize=9, loc="right")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, ncol=3, loc="upper left")
    axes[-1, 0].set_xlabel("decision step")
    fig.suptitle(title)
    _save(fig, path)


def planar_rollout(rollout, task, path: str | Path, title: str = "", every: int = 1) -> None:
    """Top view of one planar round: arena, obstacles with their sensing discs, goal, and the box at each step
    with arrows at the pushing locations in use."""
    from matplotlib.patches import Circle, Polygon

    half = task.arena_size / 2
    a, b = task.box_length / 2, task.box_width / 2
    fig, ax = plt.subplots(figsize=(6.2, 6.2))
    ax.add_patch(Polygon([(-half, -half), (half, -half), (half, half), (-half, half)], closed=True, fill=False,
                         lw=2, color="0.2"))
    for ox, oy, r in rollout.layout.discs:
        ax.add_patch(Circle((ox, oy), r, color="0.35"))
        ax.add_patch(Circle((ox, oy), r + task.sensing_radius, fill=False, ls=":", color="0.6", lw=0.8))
    gx, gy = rollout.layout.goal
    ax.add_patch(Circle((gx, gy), task.goal_radius, color="tab:green", alpha=0.35))
    ax.plot(gx, gy, marker="*", color="tab:green", ms=14)
    locations = task.pushing_locations
    n = len(rollout.poses)
    cmap = plt.get_cmap("viridis")
    for k in range(0, n, every):
        x, y, yaw = rollout.poses[k]
        c, s = np.cos(yaw), np.sin(yaw)
        corners = [(x + c * px - s * py, y + s * px + c * py) for px, py in ((-a, -b), (a, -b), (a, b), (-a, b))]
        color = cmap(k / max(1, n - 1))
        ax.add_patch(Polygon(corners, closed=True, fill=k in (0, n - 1), alpha=0.5 if k in (0, n - 1) else 0.8,
                             ec=color, fc=color, lw=0.8))
        if k < len(rollout.actions) and (k % max(1, 3 * every) == 0):
            for action in rollout.actions[k]:
                loc = locations[action]
                (cx, cy), (nx, ny) = loc.contact, loc.normal
                wx, wy = x + c * cx - s * cy, y + s * cx + c * cy
                dx, dy = c * nx - s * ny, s * nx + c * ny
                ax.annotate("", xy=(wx, wy), xytext=(wx - 0.35 * dx, wy - 0.35 * dy),
                            arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 1.2})
    ax.plot([p[0] for p in rollout.poses], [p[1] for p in rollout.poses], color="0.3", lw=0.8, ls="--")
    ax.set_xlim(-half - 0.2, half + 0.2)
    ax.set_ylim(-half - 0.2, half + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    outcome = "goal reached" if rollout.success else "not reached"
    ax.set_title(f"{title} ({len(rollout.actions)} steps, {outcome})", fontsize=10)
    _save(fig, path)


def odometry_paths(box_path: np.ndarray, true_paths: np.ndarray, est_paths: np.ndarray,
                   robot_names: Sequence[str], goal, obstacles, path: str | Path, title: str = "") -> None:
    """Top view of a MuJoCo run: the box's path, each robot's true path and its dead-reckoned estimate.

    Args:
        box_path: (T, 2) box centre [m].
        true_paths, est_paths: (T, n_robots, 2) true and dead-reckoned robot positions [m].
    """
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(6.5, 6.0))
    for ox, oy, r in obstacles:
        ax.add_patch(Circle((ox, oy), r, color="0.4"))
    ax.plot(*goal, marker="*", color="tab:green", ms=14, label="goal")
    ax.plot(box_path[:, 0], box_path[:, 1], color="tab:brown", lw=2.5, label="box centre")
    for i, name in enumerate(robot_names):
        (line,) = ax.plot(true_paths[:, i, 0], true_paths[:, i, 1], lw=1.3, label=f"{name} true")
        ax.plot(est_paths[:, i, 0], est_paths[:, i, 1], lw=1.0, ls="--", color=line.get_color(),
                label=f"{name} dead reckoning")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(title, fontsize=9)
    _save(fig, path)

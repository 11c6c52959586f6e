"""Learning curves of every learner with a 95% interval over seeds, read from a ``sqkf compare`` folder.

A compare folder holds one run directory per (variant, seed) under ``runs/``, named
``{world}__{variant}__{seed}``, each with its ``metrics.csv`` (see :mod:`analysis.compare`). The condition
``none`` sits in the compare folder itself, any other condition in ``OUT/<condition>/``: pass that folder.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from analysis.figures import compare_curves, plt
from sqkf.errors import ConfigError

METRIC_KEYS = ("steps", "success", "filter_error")


def load_compare(compare_dir: str | Path) -> dict[str, np.ndarray]:
    """variant -> (3, n_seeds, n_rounds) metrics (steps, success, filter error) of a compare folder's runs.

    Only complete runs (``summary.json`` says so) count; seeds are sorted.

    Raises:
        ConfigError: No ``runs/`` folder, no complete run, or runs of one variant with different lengths.
    """
    from analysis.compare import read_metrics

    runs = Path(compare_dir) / "runs"
    if not runs.is_dir():
        raise ConfigError(f"{str(compare_dir)!r} has no runs/ folder; pass the --out folder of `sqkf compare`")
    found: dict[str, list[tuple[int, Path]]] = {}
    for rd in sorted(runs.iterdir()):
        parts = rd.name.split("__")
        summary = rd / "summary.json"
        if len(parts) != 3 or not parts[2].isdigit() or not summary.is_file():
            continue
        if not json.loads(summary.read_text()).get("complete"):
            continue
        found.setdefault(parts[1], []).append((int(parts[2]), rd))
    if not found:
        raise ConfigError(f"no complete run under {str(runs)!r}; run `sqkf compare --out {compare_dir}` first")
    curves = {}
    for variant, seeds in found.items():
        metrics = [read_metrics(rd) for _, rd in sorted(seeds)]
        lengths = {len(m["steps"]) for m in metrics}
        if len(lengths) != 1:
            raise ConfigError(f"the runs of {variant} have different numbers of rounds {sorted(lengths)}")
        curves[variant] = np.stack([np.stack([m[k] for m in metrics]) for k in METRIC_KEYS])
    return curves


def learning_curves(compare_dir: str | Path, path: str | Path, window: int = 200) -> plt.Figure:
    """Draw :func:`load_compare`'s curves (trailing mean over `window` rounds, mean and 95% t-interval)."""
    if window < 1:
        raise ConfigError(f"window must be >= 1 round, got {window}")
    return compare_curves(load_compare(compare_dir), path, window=window, keys=METRIC_KEYS)

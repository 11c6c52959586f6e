"""Atomic run checkpoints: learner state, the run's generator state, metrics so far, in one `.npz`.

Nested dicts of arrays and JSON scalars are flattened to ``a/b/c`` keys. Arrays go into the archive as they
are; everything else goes into one JSON header. No pickle is ever used, so a checkpoint is portable and safe
to load.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from sqkf.atomic import atomic_open
from sqkf.errors import ConfigError

_HEADER = "__header__"


def _flatten(tree: dict[str, Any], prefix: str, arrays: dict[str, np.ndarray], scalars: dict[str, Any]) -> None:
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            _flatten(value, name + "/", arrays, scalars)
            if not value:
                scalars[name] = {}
        elif isinstance(value, np.ndarray):
            arrays[name] = value
        elif isinstance(value, np.generic):
            scalars[name] = value.item()
        else:
            scalars[name] = value


def _insert(tree: dict[str, Any], name: str, value: Any) -> None:
    *parents, leaf = name.split("/")
    for p in parents:
        tree = tree.setdefault(p, {})
    tree[leaf] = value


def flat(tree: dict[str, Any]) -> dict[str, Any]:
    """Nested dicts back to one level of ``a/b/c`` keys (the form learners' state dicts use)."""
    arrays: dict[str, Any] = {}
    scalars: dict[str, Any] = {}
    _flatten(tree, "", arrays, scalars)
    return {**scalars, **arrays}


def save_checkpoint(path: str | Path, tree: dict[str, Any]) -> None:
    """Write `tree` (nested dicts of arrays and JSON scalars) atomically to `path`."""
    arrays: dict[str, np.ndarray] = {}
    scalars: dict[str, Any] = {}
    _flatten(tree, "", arrays, scalars)
    header = np.frombuffer(json.dumps(scalars).encode(), dtype=np.uint8)
    with atomic_open(path, "wb") as f:
        np.savez(f, **{_HEADER: header}, **arrays)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read what `save_checkpoint` wrote; a corrupt file raises `ConfigError`."""
    if Path(path).is_file() and not zipfile.is_zipfile(path):
        raise ConfigError(f"checkpoint {str(path)!r} is corrupt: it is not an .npz archive")
    try:
        with np.load(path, allow_pickle=False) as archive:
            scalars = json.loads(archive[_HEADER].tobytes().decode())
            tree: dict[str, Any] = {}
            for name in archive.files:
                if name != _HEADER:
                    _insert(tree, name, archive[name])
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise ConfigError(f"checkpoint {str(path)!r} is corrupt or unreadable: {exc}") from None
    for name, value in scalars.items():
        _insert(tree, name, value)
    return tree

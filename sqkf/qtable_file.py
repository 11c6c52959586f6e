"""Portable Q-table files: `.npz` arrays plus a JSON header, written atomically, never pickled."""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from sqkf.atomic import atomic_open
from sqkf.errors import QTableFileError
from sqkf.learner import Learner
from sqkf.spec import TaskSpec

#: Bumped whenever the layout of the file changes.
FORMAT_VERSION = 1
_HEADER_KEY = "header_json"


class QTableFile(NamedTuple):
    """A loaded Q-table file.

    Attributes:
        tables: One array per robot in world order (one joint table for team learners).
        header: The JSON header: format_version, learner, robot_order, state_encoding,
            state_encoding_version, n_states, action_sets, omega, robot_names, parameters, metadata.
            For the sequential learners, ``parameters["bootstrap"]`` says which index tuples entered the max
            of eq. (2) (`sqkf.sequential.BOOTSTRAPS`); files written before that option existed lack it and
            were trained with ``all_tuples``.
    """

    tables: list[np.ndarray]
    header: dict[str, Any]


def _header(learner: Learner, metadata: dict[str, Any] | None) -> dict[str, Any]:
    spec = learner.spec
    seq = getattr(learner, "sequence", None)
    return {
        "format_version": FORMAT_VERSION,
        "learner": learner.name,
        "robot_order": list(seq) if seq is not None else list(range(spec.n_robots)),
        "state_encoding": spec.state_encoding,
        "state_encoding_version": spec.state_encoding_version,
        "n_states": spec.n_states,
        "action_sets": [list(s) for s in spec.action_sets],
        "omega": sorted(spec.omega),
        "robot_names": list(spec.robot_names),
        "parameters": dict(getattr(learner, "params", {})),
        "metadata": dict(metadata or {}),
    }


def save_q_tables(path: str | os.PathLike[str], learner: Learner,
                  metadata: dict[str, Any] | None = None) -> Path:
    """Write the learner's Q-tables and a JSON header to `path` (an `.npz`) atomically.

    The file is written to a temporary file in the same directory, flushed and fsynced, then moved over
    `path` with `os.replace`; if anything fails, the temporary file is removed and a previous file at
    `path` is left as it was. `metadata` must be JSON-serialisable.
    """
    path = Path(path)
    try:
        header = json.dumps(_header(learner, metadata), sort_keys=True)
    except TypeError as exc:
        raise QTableFileError(f"metadata for {path} is not JSON-serialisable: {exc}") from None
    arrays = {f"q_table_{i}": np.ascontiguousarray(t, dtype=np.float64)
              for i, t in enumerate(learner.q_tables())}
    arrays[_HEADER_KEY] = np.frombuffer(header.encode("utf-8"), dtype=np.uint8)
    with atomic_open(path, "wb") as f:
        np.savez(f, **arrays)
    return path


def load_q_tables(path: str | os.PathLike[str], expected: TaskSpec | None = None,
                  learner: str | None = None) -> QTableFile:
    """Read a file written by `save_q_tables`.

    Args:
        path: The `.npz` file.
        expected: If given, the header must match its n_states, action_sets, omega, state_encoding and
            state_encoding_version.
        learner: If given, the header's learner name must equal it.

    Raises:
        QTableFileError: The file is missing, corrupt, of another format version, or does not match.
    """
    path = Path(path)
    if path.is_file() and not zipfile.is_zipfile(path):
        raise QTableFileError(f"Q-table file {path} is corrupt: it is not an .npz archive")
    try:
        with np.load(path, allow_pickle=False) as z:
            if _HEADER_KEY not in z.files:
                raise QTableFileError(f"{path} is not a Q-table file: it has no header")
            header = json.loads(z[_HEADER_KEY].tobytes().decode("utf-8"))
            names = sorted((f for f in z.files if f.startswith("q_table_")), key=lambda f: int(f[8:]))
            tables = [np.array(z[f]) for f in names]
    except QTableFileError:
        raise
    except FileNotFoundError:
        raise QTableFileError(f"Q-table file {path} does not exist") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError, UnicodeDecodeError) as exc:
        raise QTableFileError(f"Q-table file {path} is corrupt or unreadable: {exc}") from None
    if not isinstance(header, dict) or header.get("format_version") != FORMAT_VERSION:
        got = header.get("format_version") if isinstance(header, dict) else None
        raise QTableFileError(
            f"{path} has format version {got!r}; this library reads version {FORMAT_VERSION}")
    if learner is not None and header.get("learner") != learner:
        raise QTableFileError(
            f"{path} holds tables of learner {header.get('learner')!r}, expected {learner!r}")
    if expected is not None:
        want = {
            "n_states": expected.n_states,
            "action_sets": [list(s) for s in expected.action_sets],
            "omega": sorted(expected.omega),
            "state_encoding": expected.state_encoding,
            "state_encoding_version": expected.state_encoding_version,
        }
        for k, v in want.items():
            if header.get(k) != v:
                raise QTableFileError(
                    f"{path} does not match the task: {k} is {header.get(k)!r} in the file, expected {v!r}")
    if not tables:
        raise QTableFileError(f"{path} holds no Q-tables")
    if any(t.ndim < 2 or t.shape[0] != header.get("n_states") for t in tables):
        raise QTableFileError(
            f"{path} holds tables whose first axis is not n_states = {header.get('n_states')}")
    return QTableFile(tables, header)

"""Q-table files (atomic, no pickle, checked metadata) and the deployment policies."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

import sqkf.qtable_file as qtf
from sqkf.errors import QTableFileError
from sqkf.learner import Decision
from sqkf.policy import GreedyPolicy, ThresholdKeepPolicy
from sqkf.qtable_file import load_q_tables, save_q_tables
from sqkf.registry import make_learner
from sqkf.spec import TaskSpec

SPEC = TaskSpec(n_states=4, action_sets=((0, 1, 2, 3),) * 3, state_encoding="test", state_encoding_version=2)


def trained(name: str = "sqkf"):
    L = make_learner(name, SPEC, np.random.default_rng(1), **({"window": 201} if name == "sqkf" else {}))
    s = 0
    for t in range(100):
        d = L.act(s)
        L.learn(s, d.actions, float(d.actions[0] - d.actions[-1]) + 0.1 * t, (s + 1) % 4, False)
        s = (s + 1) % 4
    return L


@pytest.mark.parametrize("name", ["sqkf", "sequential_q", "independent_q", "independent_q_chang", "team_q"])
def test_round_trip(tmp_path: Path, name: str) -> None:
    L = trained(name)
    path = save_q_tables(tmp_path / "q.npz", L, {"rounds": 100})
    f = load_q_tables(path, expected=SPEC, learner=name)
    assert len(f.tables) == len(L.q_tables())
    for a, b in zip(f.tables, L.q_tables()):
        np.testing.assert_array_equal(a, b)
    h = f.header
    assert h["learner"] == name and h["format_version"] == qtf.FORMAT_VERSION
    assert h["state_encoding"] == "test" and h["state_encoding_version"] == 2
    assert h["action_sets"] == [[0, 1, 2, 3]] * 3 and h["omega"] == []
    assert h["metadata"] == {"rounds": 100} and h["parameters"]["epsilon"] == 0.2
    if name in ("sqkf", "sequential_q"):
        assert h["robot_order"] == L.sequence
    policy = GreedyPolicy.from_file(str(path), SPEC)
    d = policy.act(2)
    assert len(set(d.actions)) == 3 and d.conflicts == 0
    with np.load(path, allow_pickle=False) as z:  # loads without pickle
        assert all(z[k].dtype != object for k in z.files)


def test_greedy_policy_picks_argmax_within_delta() -> None:
    L = trained("sequential_q")
    seq = L.sequence
    tables = [np.zeros_like(t) for t in L.q_tables()]
    tables[seq[0]][1] = [0, 0, 3, 0]  # first robot takes 2
    tables[seq[1]][1, 2] = [0, 0, 9, 1]  # 2 is taken: second robot takes 3
    policy = GreedyPolicy(SPEC, tables, "sequential_q", seq)
    d = policy.act(1)
    assert d.actions[seq[0]] == 2 and d.actions[seq[1]] == 3
    assert d.actions[seq[2]] in (0, 1)


def test_threshold_keep_policy() -> None:
    class Counter(GreedyPolicy):
        def __init__(self) -> None:
            self.calls = 0

        def act(self, state: int) -> Decision:
            self.calls += 1
            return Decision((state, self.calls), 0)

    base = Counter()
    p = ThresholdKeepPolicy(base, threshold=0.5)
    assert p.act(0) == Decision((0, 1), 0)  # first step: choose
    assert p.act(1, last_reward=0.9) == Decision((0, 1), 0)  # good reward: keep the previous joint action
    assert p.act(1, last_reward=0.5) == Decision((0, 1), 0)  # at the threshold: keep
    assert p.act(2, last_reward=0.2) == Decision((2, 2), 0)  # below: choose anew
    p.reset()
    assert p.act(3, last_reward=1.0) == Decision((3, 3), 0)


def test_corrupt_file(tmp_path: Path) -> None:
    path = save_q_tables(tmp_path / "q.npz", trained())
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(QTableFileError, match=r"q.npz is corrupt"):
        load_q_tables(path)
    path.write_bytes(b"not a zip file at all")
    with pytest.raises(QTableFileError, match=r"is corrupt: it is not an .npz archive"):
        load_q_tables(path)
    with pytest.raises(QTableFileError, match=r"missing.npz does not exist"):
        load_q_tables(tmp_path / "missing.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(QTableFileError, match=r"is not a Q-table file: it has no header"):
        load_q_tables(tmp_path / "other.npz")
    header = np.frombuffer(json.dumps({"format_version": 9}).encode(), np.uint8)
    np.savez(tmp_path / "v9.npz", header_json=header)
    with pytest.raises(QTableFileError, match=r"has format version 9; this library reads version 1"):
        load_q_tables(tmp_path / "v9.npz")


def test_mismatched_metadata(tmp_path: Path) -> None:
    path = save_q_tables(tmp_path / "q.npz", trained())
    other_enc = TaskSpec(n_states=4, action_sets=SPEC.action_sets, state_encoding="test",
                         state_encoding_version=3)
    msg = r"does not match the task: state_encoding_version is 2 in the file, expected 3"
    with pytest.raises(QTableFileError, match=msg):
        load_q_tables(path, expected=other_enc)
    other_states = TaskSpec(n_states=5, action_sets=SPEC.action_sets, state_encoding="test",
                            state_encoding_version=2)
    with pytest.raises(QTableFileError, match=r"n_states is 4 in the file, expected 5"):
        load_q_tables(path, expected=other_states)
    other_omega = TaskSpec(n_states=4, action_sets=SPEC.action_sets, omega=frozenset({1}),
                           state_encoding="test", state_encoding_version=2)
    with pytest.raises(QTableFileError, match=r"omega is \[\] in the file, expected \[1\]"):
        load_q_tables(path, expected=other_omega)
    with pytest.raises(QTableFileError, match=r"holds tables of learner 'sqkf', expected 'team_q'"):
        load_q_tables(path, learner="team_q")


def test_failed_save_leaves_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = save_q_tables(tmp_path / "q.npz", trained(), {"version": "old"})
    before = path.read_bytes()

    def failing_savez(f, **arrays):
        f.write(b"PK\x03\x04 partial")  # half an archive, then the disk fills up
        raise OSError("No space left on device")

    monkeypatch.setattr(qtf.np, "savez", failing_savez)
    with pytest.raises(OSError, match="No space left on device"):
        save_q_tables(path, trained("team_q"), {"version": "new"})
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert load_q_tables(path).header["metadata"] == {"version": "old"}
    assert os.listdir(tmp_path) == ["q.npz"]  # the temporary file was removed


def test_unserialisable_metadata(tmp_path: Path) -> None:
    with pytest.raises(QTableFileError, match="metadata for .* is not JSON-serialisable"):
        save_q_tables(tmp_path / "q.npz", trained(), {"x": object()})
    assert not (tmp_path / "q.npz").exists()


@pytest.mark.parametrize("bootstrap", ["reachable", "all_tuples"])
def test_file_records_the_bootstrap(tmp_path: Path, bootstrap: str) -> None:
    L = make_learner("sequential_q", SPEC, np.random.default_rng(0), bootstrap=bootstrap)
    path = save_q_tables(tmp_path / "q.npz", L)
    assert load_q_tables(path, expected=SPEC).header["parameters"]["bootstrap"] == bootstrap
    # A file written before the option existed (no bootstrap in its parameters) still loads.
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(arrays["header_json"].tobytes())
    del header["parameters"]["bootstrap"]
    arrays["header_json"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(tmp_path / "old.npz", **arrays)
    old = load_q_tables(tmp_path / "old.npz", expected=SPEC, learner="sequential_q")
    assert "bootstrap" not in old.header["parameters"]
    np.testing.assert_array_equal(old.tables[0], L.q_tables()[0])

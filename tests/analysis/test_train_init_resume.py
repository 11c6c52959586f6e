"""A fine-tuning run (`--init-qtables`) killed before its first checkpoint resumes from the given tables."""

import dataclasses
import json

import numpy as np

from analysis.config import TrainConfig
from analysis.train import train
from sqkf import load_q_tables


def test_resume_without_checkpoint_starts_from_the_init_tables(tmp_path):
    base = TrainConfig(rounds=20, seed=4, trace_steps=10)
    train(base, tmp_path / "base", progress=False, write_figures=False)
    tuned = dataclasses.replace(base, rounds=3, seed=5, init_qtables=str(tmp_path / "base"))
    train(tuned, tmp_path / "whole", progress=False, write_figures=False)
    killed = tmp_path / "killed"  # what a run killed before its first checkpoint leaves: its config alone
    killed.mkdir()
    (killed / "config.json").write_text(json.dumps(tuned.to_dict(), indent=2) + "\n")
    train(tuned, killed, resume=True, progress=False, write_figures=False)
    whole = load_q_tables(tmp_path / "whole" / "qtables.npz").tables
    resumed = load_q_tables(killed / "qtables.npz").tables
    fresh = load_q_tables(tmp_path / "base" / "qtables.npz").tables
    assert all(np.array_equal(a, b) for a, b in zip(whole, resumed))
    assert any(np.any(a != 0) for a in fresh), "the base run learned something to start from"

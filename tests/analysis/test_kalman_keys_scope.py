"""The Kalman key window (``kalman_keys``) is refused where no exact filter has keys, and ``compare`` applies it
to the exact-filter SQKF variants only."""

import dataclasses
import json

import pytest

from analysis.compare import compare
from analysis.config import TrainConfig
from sqkf.errors import ConfigError


@pytest.mark.parametrize("learner", ["sequential_q", "independent_q", "independent_q_chang", "team_q",
                                     "sqkf_credit"])
def test_a_learner_without_the_exact_filter_refuses_a_key_window(learner):
    with pytest.raises(ConfigError, match=f"learner {learner} has none"):
        TrainConfig(learner=learner, kalman_keys=32)


def test_compare_gives_the_window_to_the_exact_filters_only(tmp_path):
    base = dataclasses.replace(TrainConfig(), rounds=2, checkpoint_every=0, trace_steps=0, eval_every=0,
                               kalman_keys=16)
    compare(base, 1, tmp_path / "c", jobs=1, variants=["sqkf[state]", "sqkf[index]", "sequential_q"],
            progress=False, eval_layouts=2)
    saved = {p.parent.name: json.loads(p.read_text()) for p in (tmp_path / "c").rglob("config.json")}
    keys = {name.split("__")[1]: cfg["kalman_keys"] for name, cfg in saved.items()}
    assert keys == {"sqkf[state]": 16, "sqkf[index]": 0, "sequential_q": 0}

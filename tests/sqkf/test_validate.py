"""The shared argument checks refuse non-numbers, bools, NaN and ±inf with one ConfigError line."""

import math

import numpy as np
import pytest

from sqkf import SQKFLearner
from sqkf._validate import non_negative, open_unit, positive, positive_int
from sqkf.boltzmann import TemperatureSchedule
from sqkf.errors import ConfigError
from sqkf.kalman import KalmanRewardEstimator
from sqkf.spec import TaskSpec

BAD = [math.inf, -math.inf, math.nan, "0.5", None, True, [1.0], 1 + 0j]


@pytest.mark.parametrize("check", [open_unit, positive, non_negative, positive_int])
@pytest.mark.parametrize("value", BAD)
def test_every_check_refuses_what_is_not_a_finite_real(check, value):
    with pytest.raises(ConfigError) as err:
        check("alpha", value)
    message = str(err.value)
    assert message.startswith("alpha must be") and "\n" not in message


@pytest.mark.parametrize(("check", "good", "expected"), [
    (open_unit, np.float32(0.25), 0.25), (positive, 3, 3.0), (non_negative, 0, 0.0),
    (positive_int, np.int64(4), 4), (positive_int, 2.0, 2)])
def test_finite_numbers_in_range_pass_as_python_numbers(check, good, expected):
    out = check("x", good)
    assert out == expected and type(out) is type(expected)


@pytest.mark.parametrize(("check", "value"), [(open_unit, 1.0), (open_unit, 0.0), (positive, 0.0),
                                              (non_negative, -1e-9), (positive_int, 0), (positive_int, 1.5)])
def test_out_of_range_values_are_refused(check, value):
    with pytest.raises(ConfigError):
        check("x", value)


def test_public_constructors_refuse_an_infinite_variance_or_temperature():
    with pytest.raises(ConfigError, match="sigma_w2 must be finite, got inf"):
        KalmanRewardEstimator(4, sigma_w2=math.inf)
    with pytest.raises(ConfigError, match="tau0 must be finite, got inf"):
        TemperatureSchedule(tau0=math.inf)
    with pytest.raises(ConfigError, match="tau_min must be a finite number"):
        TemperatureSchedule(tau_min="0.1")


def test_a_learner_refuses_a_string_learning_rate():
    spec = TaskSpec(n_states=3, action_sets=((0, 1, 2),) * 2)
    with pytest.raises(ConfigError, match="epsilon must be a finite number"):
        SQKFLearner(spec, np.random.default_rng(0), epsilon="0.2")

"""sqkf: Sequential Q-learning with Kalman-filtered rewards (Wang & de Silva, 2010), and its baselines.

numpy and scipy, and numba for the per-step kernels (`sequential_kernels`, `independent_kernels`,
`kalman_kernels`, and `draw_kernels`, whose uniforms are the run generator's own), which repeat the
un-compiled reference paths (``compiled=False``) bit for bit; filterpy is imported lazily by the reference
filter.
"""

from sqkf.availability import available_actions
from sqkf.boltzmann import TemperatureSchedule, boltzmann_probabilities
from sqkf.errors import ConfigError, NoAvailableActionError, QTableFileError, SQKFError
from sqkf.independent import ChangFilterQLearner, IndependentQLearner
from sqkf.kalman import KalmanRewardEstimator
from sqkf.kalman_reference import ReferenceKalmanRewardEstimator
from sqkf.learner import Decision, Learner, LearnInfo
from sqkf.local_reward import GlobalReward, KalmanLocalReward, LocalRewardModel
from sqkf.noise import NoiseParameterEstimator
from sqkf.order import RobotOrder
from sqkf.policy import GreedyPolicy, ThresholdKeepPolicy
from sqkf.qtable_file import QTableFile, load_q_tables, save_q_tables
from sqkf.registry import LEARNERS, make_learner
from sqkf.sequential import SequentialQLearner, SQKFLearner
from sqkf.spec import TaskSpec
from sqkf.table_size import TableSize, independent_entries, sequential_entries, team_entries
from sqkf.team import TeamQLearner, valid_joint_actions

__all__ = [
    "LEARNERS",
    "ChangFilterQLearner",
    "ConfigError",
    "Decision",
    "GlobalReward",
    "GreedyPolicy",
    "IndependentQLearner",
    "KalmanLocalReward",
    "KalmanRewardEstimator",
    "LearnInfo",
    "Learner",
    "LocalRewardModel",
    "NoAvailableActionError",
    "NoiseParameterEstimator",
    "QTableFile",
    "QTableFileError",
    "ReferenceKalmanRewardEstimator",
    "RobotOrder",
    "SQKFError",
    "SQKFLearner",
    "SequentialQLearner",
    "TableSize",
    "TaskSpec",
    "TeamQLearner",
    "TemperatureSchedule",
    "ThresholdKeepPolicy",
    "available_actions",
    "boltzmann_probabilities",
    "independent_entries",
    "load_q_tables",
    "make_learner",
    "save_q_tables",
    "sequential_entries",
    "team_entries",
    "valid_joint_actions",
]

"""PettingZoo interfaces over any decision-level world: simultaneous choice and the paper's sequential choice.

Both environments wrap a :class:`~tasks.interface.DecisionWorld` (the planar world, or any other world that
implements the interface). The robots are the agents, named by ``world.spec.robot_names``; the pushing
locations are the discrete actions.

========================  ========================================================================================
action space              ``Discrete(m)``, m = ``spec.n_actions`` (6 pushing locations for box pushing)
observation space         ``Dict(observation=MultiDiscrete(...), action_mask=MultiBinary(m))`` (int64 / int8)
reward                    the global reward g of the step, the same for every robot (a team reward)
termination / truncation  the world's: the box reached the goal / the step cap or a stall
info (after a step)       ``requested_action``, ``executed_action``, ``conflicts`` (robots moved this step),
                          ``reward_terms``, ``difference_reward`` (g(all) − g(all but i), NaN where the world
                          cannot compute it; for analysis, a learner that uses it is no longer the paper's)
========================  ========================================================================================

:class:`DecisionParallelEnv` (``ParallelEnv``): all robots choose at once. The observation is ``[s]``, the
discrete state; the mask holds the robot's own action set Λ_i. **Conflict rule**: robots are served in the
world's robot order (robot 0 first); a robot whose location is not in Ω and was already taken by a robot
served before it is moved to the first location of its Λ_i still free. Each move counts as one conflict
(``info["conflicts"]``, the step's total), as in the single-agent Q-learning baseline.

:class:`DecisionAECEnv` (``AECEnv``): the robots choose one after another in a fixed order (paper Section II).
The observation is ``[s, c_0, .., c_{n−1}]``: the state and the location each robot (world order) has chosen so
far in this step, m for "not yet". The acting robot's mask is Δ_i = Λ_i − (Λ_i ∩ (Ψ − Ψ∩Ω)): its action set
without the locations the robots before it took, so the masked policy never meets a conflict. The world steps
when the last robot of the order has chosen; every robot then receives g.

**Seeding.** ``reset(seed=k)`` makes a new ``numpy.random.Generator`` (``default_rng(k)``), from which the
world draws the layout and its noise and the AEC env draws its order (``rng.permutation(n)``) unless an
``order`` was given. ``reset()`` without a seed goes on with the same generator (and order); the first reset
without any seed uses a generator seeded from the OS. Same seed, same actions: same episode.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv

from sqkf.errors import ConfigError, NoAvailableActionError
from tasks.interface import DecisionWorld, StepResult


class _Robots:
    """What both environments share: agents, spaces, masks, seeding and the per-step infos."""

    def __init__(self, world: DecisionWorld, with_choices: bool) -> None:
        if not isinstance(world, DecisionWorld):
            raise ConfigError(f"world must be a DecisionWorld, got {type(world).__name__}")
        self.world = world
        spec = self.spec = world.spec
        self.n = spec.n_robots
        self.m = spec.n_actions
        self.names = list(spec.robot_names)
        self.index = {name: i for i, name in enumerate(self.names)}
        self.omega = frozenset(spec.omega)
        self.own_masks = [np.isin(np.arange(self.m), actions).astype(np.int8) for actions in spec.action_sets]
        nvec = [spec.n_states] + ([self.m + 1] * self.n if with_choices else [])
        self.action_spaces = {a: spaces.Discrete(self.m) for a in self.names}
        self.observation_spaces = {a: spaces.Dict({"observation": spaces.MultiDiscrete(np.array(nvec)),
                                                   "action_mask": spaces.MultiBinary(self.m)})
                                   for a in self.names}
        self.rng: np.random.Generator | None = None

    def reseed(self, seed: int | None) -> bool:
        """Make the generator for `seed`; True when a new one was made."""
        if seed is not None:
            if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
                raise ConfigError(f"seed must be a non-negative integer or None, got {seed!r}")
            self.rng = np.random.default_rng(int(seed))
            return True
        if self.rng is None:
            self.rng = np.random.default_rng()
            return True
        return False

    def action_of(self, agent: str, action: Any) -> int:
        """`action` as an int in the robot's Λ_i, or ConfigError."""
        if isinstance(action, np.ndarray) and action.shape == ():
            action = action.item()
        if not isinstance(action, (int, np.integer)) or isinstance(action, bool):
            raise ConfigError(f"the action of {agent} must be an integer pushing location, got {action!r}")
        a = int(action)
        if not (0 <= a < self.m and self.own_masks[self.index[agent]][a]):
            raise ConfigError(f"action {a} is not in the action set of {agent}; accepted: "
                              f"{list(self.spec.action_sets[self.index[agent]])}")
        return a

    def step_infos(self, result: StepResult, requested: Sequence[int], executed: Sequence[int],
                   conflicts: int) -> dict[str, dict[str, Any]]:
        info = result.info
        terms = {k: float(v) for k, v in info.get("reward_terms", {}).items()}
        diffs = np.asarray(info.get("difference_rewards", np.full(self.n, np.nan)), dtype=float)
        world_actions = info.get("actions", executed)
        return {a: {"requested_action": int(requested[i]), "executed_action": int(world_actions[i]),
                    "conflicts": int(conflicts), "reward_terms": dict(terms),
                    "difference_reward": float(diffs[i])} for i, a in enumerate(self.names)}


class _DecisionSpaces:
    """What both wrappers share: the agents' spaces from their `_Robots`, and nothing to render or release."""

    _r: _Robots

    def observation_space(self, agent: str) -> spaces.Space:
        return self._r.observation_spaces[agent]

    def render(self) -> None:
        """Nothing to draw at the decision level (``sqkf video`` renders episodes)."""
        return None

    def close(self) -> None:
        """Nothing to release."""

    def action_space(self, agent: str) -> spaces.Space:
        return self._r.action_spaces[agent]


class DecisionParallelEnv(_DecisionSpaces, ParallelEnv):
    """All robots choose a pushing location at once; conflicts are resolved by the rule in the module doc.

    Args:
        world: Any :class:`~tasks.interface.DecisionWorld`, e.g. ``PlanarWorld()``.
    """

    metadata = {"name": "sqkf_box_pushing_parallel_v0", "render_modes": []}
    render_mode = None

    def __init__(self, world: DecisionWorld) -> None:
        self._r = _Robots(world, with_choices=False)
        self.possible_agents = list(self._r.names)
        self.agents: list[str] = []
        self._state: int | None = None

    def _observations(self) -> dict[str, dict[str, np.ndarray]]:
        s = np.array([self._state], dtype=np.int64)
        return {a: {"observation": s.copy(), "action_mask": self._r.own_masks[i].copy()}
                for i, a in enumerate(self.possible_agents)}

    def state(self) -> np.ndarray:
        """The discrete world state, shape (1,)."""
        if self._state is None:
            raise RuntimeError("call reset() first: no round has started")
        return np.array([self._state], dtype=np.int64)

    def reset(self, seed: int | None = None, options: Mapping[str, Any] | None = None):
        """Start a round (a new generator for `seed`; `options` are not used); return (observations, infos)."""
        self._r.reseed(seed)
        self._state = int(self._r.world.reset(self._r.rng))
        self.agents = list(self.possible_agents)
        return self._observations(), {a: {} for a in self.agents}

    def resolve(self, requested: Sequence[int]) -> tuple[list[int], int]:
        """The executed joint action and the number of conflicts under the module's conflict rule."""
        taken: set[int] = set()
        executed, conflicts = [], 0
        for i, a in enumerate(requested):
            if a in taken:
                free = [b for b in self._r.spec.action_sets[i] if b not in taken]
                if not free:
                    raise NoAvailableActionError(f"no free location for {self.possible_agents[i]}: all of "
                                                 f"{list(self._r.spec.action_sets[i])} were taken")
                a = free[0]
                conflicts += 1
            executed.append(a)
            if a not in self._r.omega:
                taken.add(a)
        return executed, conflicts

    def step(self, actions: Mapping[str, Any]):
        """One decision step from one location per live agent; return (obs, rewards, terminations, truncations,
        infos). An action outside the agent's Λ_i raises ConfigError."""
        if not self.agents:
            raise RuntimeError("call reset() before step(): the round has not started or has ended")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ConfigError(f"step() needs one action per live agent; missing: {missing}")
        requested = [self._r.action_of(a, actions[a]) for a in self.possible_agents]
        executed, conflicts = self.resolve(requested)
        result = self._r.world.step(tuple(executed))
        self._state = int(result.state)
        agents = self.possible_agents
        rewards = {a: float(result.reward) for a in agents}
        terminations = {a: bool(result.terminated) for a in agents}
        truncations = {a: bool(result.truncated) for a in agents}
        infos = self._r.step_infos(result, requested, executed, conflicts)
        observations = self._observations()
        if result.terminated or result.truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos


class DecisionAECEnv(_DecisionSpaces, AECEnv):
    """The robots choose one after another (paper Section II); each sees the earlier robots' choices.

    Args:
        world: Any :class:`~tasks.interface.DecisionWorld`.
        order: The choosing order as world robot indices (a permutation of 0..n−1); None draws it from the
            generator at each seeded reset, as the paper draws its order once per run.
    """

    metadata = {"name": "sqkf_box_pushing_aec_v0", "render_modes": [], "is_parallelizable": False}
    render_mode = None

    def __init__(self, world: DecisionWorld, order: Sequence[int] | None = None) -> None:
        super().__init__()
        self._r = _Robots(world, with_choices=True)
        if order is not None:
            order = [int(i) for i in order]
            if sorted(order) != list(range(self._r.n)):
                raise ConfigError(f"order must be a permutation of 0..{self._r.n - 1}, got {order}")
        self._fixed_order = order
        self.order: list[int] = list(order) if order is not None else list(range(self._r.n))
        self.possible_agents = [self._r.names[i] for i in self.order]
        self.agents = []
        self._state = 0
        self._choices: list[int | None] = [None] * self._r.n
        self._pos = 0

    def available_mask(self, agent: str) -> np.ndarray:
        """Δ_i as a mask (m,): the agent's Λ_i without the locations other robots took so far in this step."""
        i = self._r.index[agent]
        mask = self._r.own_masks[i].copy()
        for j, c in enumerate(self._choices):
            if j != i and c is not None and c not in self._r.omega:
                mask[c] = 0
        return mask

    def observe(self, agent: str) -> dict[str, np.ndarray]:
        """``observation`` [s, c_0, .., c_{n−1}] (int64, m = not chosen yet) and ``action_mask`` Δ_i (int8)."""
        m = self._r.m
        obs = np.array([self._state] + [m if c is None else c for c in self._choices], dtype=np.int64)
        return {"observation": obs, "action_mask": self.available_mask(agent)}

    def state(self) -> np.ndarray:
        """[s, c_0, .., c_{n−1}] as in the observation."""
        return self.observe(self.possible_agents[0])["observation"]

    def reset(self, seed: int | None = None, options: Mapping[str, Any] | None = None) -> None:
        """Start a round; a new generator (and, without a fixed order, a new order) for `seed`."""
        if self._r.reseed(seed) and self._fixed_order is None:
            self.order = [int(i) for i in self._r.rng.permutation(self._r.n)]
            self.possible_agents = [self._r.names[i] for i in self.order]
        self._state = int(self._r.world.reset(self._r.rng))
        self.agents = list(self.possible_agents)
        self.rewards = {a: 0.0 for a in self.agents}
        self._cumulative_rewards = {a: 0.0 for a in self.agents}
        self.terminations = {a: False for a in self.agents}
        self.truncations = {a: False for a in self.agents}
        self.infos = {a: {} for a in self.agents}
        self._choices = [None] * self._r.n
        self._pos = 0
        self.agent_selection = self.agents[0]

    def step(self, action: Any) -> None:
        """The selected agent takes location `action` (None once it is done); the last of the order steps the
        world. A location outside Δ_i raises ConfigError."""
        agent = self.agent_selection
        if self.terminations.get(agent) or self.truncations.get(agent):
            self._was_dead_step(action)
            return
        if not self.agents:
            raise RuntimeError("call reset() before step(): the round has not started or has ended")
        a = self._r.action_of(agent, action)
        if not self.available_mask(agent)[a]:
            taken = sorted({c for c in self._choices if c is not None} - self._r.omega)
            raise ConfigError(f"location {a} was already taken by an earlier robot ({taken}); {agent} may "
                              f"choose from {np.flatnonzero(self.available_mask(agent)).tolist()}")
        self._cumulative_rewards[agent] = 0.0
        self._choices[self._r.index[agent]] = a
        if self._pos == len(self.order) - 1:
            joint = [int(c) for c in self._choices]
            result = self._r.world.step(tuple(joint))
            self._state = int(result.state)
            infos = self._r.step_infos(result, joint, joint, 0)
            for name in self.agents:
                self.rewards[name] = float(result.reward)
                self.terminations[name] = bool(result.terminated)
                self.truncations[name] = bool(result.truncated)
                self.infos[name] = infos[name]
            self._choices = [None] * self._r.n
            self._pos = 0
        else:
            self._clear_rewards()
            self._pos += 1
        self.agent_selection = self.possible_agents[self._pos]
        self._accumulate_rewards()

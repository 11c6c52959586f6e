"""Builds the composer environment of the MuJoCo world."""

from __future__ import annotations

import dataclasses
import functools
import math
import operator

import dm_env
import mujoco
import numpy as np
from dm_control import composer
from dm_control.composer import environment as composer_environment
from dm_control.composer.observation import observable as observable_lib
from dm_control.composer.observation import updater as updater_lib
from dm_control.rl import control

from sqkf.errors import ConfigError
from tasks.mujoco.config import MujocoTaskConfig
from tasks.mujoco.task import BoxPushing

__all__ = ["make_task", "make_env", "as_random_state", "BoxPushingEnvironment"]


class _ScheduledUpdater(updater_lib.Updater):
    """dm_control's observation updater with a fast path for periodic observables.

    An observable without delay, buffer or aggregator whose update interval is 1 or a whole number of
    control steps only ever shows the value taken at the end of a control step (for interval 1, that is
    also all dm_control's scheduler evaluates, since the buffer keeps one value). Such observables are
    evaluated there directly, every ``period`` control steps, in dm_control's order, and their latest value
    kept, without the schedule deques and buffers. Every other observable (one a user configures with a
    delay, a buffer or an odd interval) goes through dm_control's own schedule. The updater also remembers
    the earliest step at which anything is due, so that the substeps before it cost nothing.

    An observable marked ``fresh_values`` (the task's own: each evaluation returns a new float64 array that
    nothing writes to later), without a corruptor or with one marked the same, is kept without the copy that
    dm_control makes of every value; one kept across control steps is still copied whenever it is read.
    An observable that names the attribute it reads (``reading = (object, attribute name)``, the robots'
    readings) and is evaluated at every control step is read when the observation is assembled, right after
    the control step ends, which is when it would have been evaluated.

    Values live in one list with a slot per enabled observable; which slots are due at a control step
    depends only on the control step count modulo the periods' least common multiple, so the due lists are
    made once per episode, and the observation dicts are assembled from precomputed names and slots.
    """

    #: Longest cycle of due lists precomputed; longer cycles check each observable's period every step.
    _MAX_CYCLE = 64

    def reset(self, physics, random_state):
        super().reset(physics, random_state)
        n = self._physics_steps_per_control_step
        self._values: list = []  # latest value per slot (periodic observables)
        self._scheduled: list[tuple[int, object]] = []  # (slot, enabled) on dm_control's schedule
        periodic: list[tuple[int, object, object, int]] = []  # (slot, callable, dtype, period) in order
        direct: dict[int, tuple] = {}  # per readings object: (readings, [(slot, attr, dtype)])
        slots = {}
        for slot, enabled in enumerate(self._enabled_list):
            slots[id(enabled)] = slot
            interval = enabled.update_interval
            fast = (isinstance(interval, (int, np.integer)) and (interval == 1 or interval % n == 0)
                    and enabled.delay == updater_lib.DEFAULT_DELAY and enabled.buffer_size == 1
                    and enabled.observable.aggregator is None and n > 1 and self._strip_singleton_buffer_dim)
            if fast:
                obs = enabled.observable
                fn = enabled.observation_callable
                corruptor = getattr(obs, "corruptor", None)
                if (getattr(obs, "fresh_values", False) and enabled.buffer.dtype == np.float64
                        and (corruptor is None or getattr(corruptor, "fresh_values", False))):
                    if isinstance(obs, observable_lib.Generic) and obs.corruptor is None:
                        fn = functools.partial(obs._raw_callable, physics)  # dm_control's lambda, one call less
                    dtype = None  # a new array at every evaluation: no copy
                else:
                    dtype = enabled.buffer.dtype
                period = max(1, int(interval) // n)
                reading = getattr(obs, "reading", None)
                if reading is not None and period == 1 and corruptor is None:
                    # Evaluated at the end of every control step, right before the observation is read: the
                    # observation reads the attribute itself.
                    readings, attr = reading
                    direct.setdefault(id(readings), (readings, []))[1].append((slot, attr, dtype))
                    self._values.append(None)
                    continue
                self._values.append(enabled.buffer.read(self._step_counter))
                periodic.append((slot, fn, dtype, period))
            else:
                self._values.append(None)
                self._scheduled.append((slot, enabled))
        self._periodic = periodic
        # Per readings object: its slots, one getter of all its attributes, and the slots to copy when read.
        self._direct = [(readings, [slot for slot, _, _ in entries], operator.attrgetter(*(a for _, a, _ in entries)),
                         [(slot, dtype) for slot, _, dtype in entries if dtype is not None])
                        for readings, entries in direct.values()]
        # Values re-evaluated at every control step are fresh arrays each time and need no copy when read.
        self._copy_on_read = [slot for slot, _, _, period in periodic if period > 1]
        cycle = math.lcm(*(period for *_, period in periodic)) if periodic else 1
        self._cycle = cycle if cycle <= self._MAX_CYCLE else None
        if self._cycle is not None:
            self._due = [[(slot, fn, dtype) for slot, fn, dtype, period in periodic if k % period == 0]
                         for k in range(cycle)]
        dicts = self._enabled_structure if self._is_nested else [self._enabled_structure]
        self._layout = [(type(d), tuple(d), _getter([slots[id(e)] for e in d.values()])) for d in dicts]
        self._control_end = self._step_counter
        self._control_count = 0
        self.next_due = 0

    def _refresh_next_due(self) -> None:
        if self._scheduled:
            due = [e.update_schedule[0][0] for _, e in self._scheduled if e.update_schedule]
        else:
            due = []
        if self._periodic and self._control_end > self._step_counter:
            due.append(self._control_end)
        self.next_due = min(due, default=math.inf)

    def prepare_for_next_control_step(self):
        if self._enabled_structure is None:
            raise RuntimeError("`reset` must be called before `before_step`.")
        n = self._physics_steps_per_control_step
        self._control_end = self._step_counter + n
        for _, enabled in self._scheduled:  # dm_control's scheduling, unchanged
            if (enabled.update_interval == updater_lib.DEFAULT_UPDATE_INTERVAL
                    and enabled.delay == updater_lib.DEFAULT_DELAY and enabled.buffer_size < n):
                for i in reversed(range(enabled.buffer_size)):
                    enabled.update_schedule.append((self._step_counter + n - i, updater_lib.DEFAULT_DELAY))
            else:
                last = enabled.update_schedule[-1][0] if enabled.update_schedule else self._step_counter
                max_step = self._step_counter + 2 * n
                while last < max_step:
                    step = last + updater_lib._call_if_callable(enabled.update_interval)
                    enabled.update_schedule.append((step, updater_lib._call_if_callable(enabled.delay)))
                    last = step
                enabled.buffer.drop_unobserved_upcoming_items(enabled.update_schedule, n)
        self._refresh_next_due()

    def update(self):
        if self._enabled_structure is None:
            raise RuntimeError("`reset` must be called before `after_substep`.")
        self._step_counter += 1
        counter = self._step_counter
        if counter < self.next_due:
            return
        for _, enabled in self._scheduled:
            if enabled.update_schedule and enabled.update_schedule[0][0] == counter:
                timestamp, delay = enabled.update_schedule.popleft()
                enabled.buffer.insert(timestamp, delay, enabled.observation_callable())
        if counter == self._control_end:
            self._control_count += 1
            k, values = self._control_count, self._values
            if self._cycle is not None:
                for slot, fn, dtype in self._due[k % self._cycle]:
                    values[slot] = fn() if dtype is None else np.array(fn(), dtype=dtype)
            else:
                for slot, fn, dtype, period in self._periodic:
                    if k % period == 0:
                        values[slot] = fn() if dtype is None else np.array(fn(), dtype=dtype)
        self._refresh_next_due()

    def advance(self, n: int) -> None:
        """Count ``n`` physics steps at which nothing is due."""
        self._step_counter += n

    @property
    def step_counter(self) -> int:
        return self._step_counter

    def get_observation(self):
        if self._enabled_structure is None:
            raise RuntimeError("`reset` must be called before `observation`.")
        values = list(self._values)
        for readings, slots, get, copies in self._direct:
            read = get(readings)
            if len(slots) == 1:
                read = (read,)
            for slot, value in zip(slots, read):
                values[slot] = value
            for slot, dtype in copies:
                values[slot] = np.array(values[slot], dtype=dtype)
        for slot in self._copy_on_read:  # kept across control steps: a fresh array per evaluation
            values[slot] = values[slot].copy()
        for slot, enabled in self._scheduled:
            value = enabled.buffer.read(self._step_counter)
            aggregator = enabled.observable.aggregator
            values[slot] = aggregator(value) if aggregator else value
        if self._is_nested:
            return type(self._enabled_structure)(
                kind(zip(names, get(values))) for kind, names, get in self._layout)
        kind, names, get = self._layout[0]
        return kind(zip(names, get(values)))


def _getter(slots: list[int]):
    """A callable picking ``slots`` from a list, as a tuple (also for zero or one slot)."""
    if len(slots) > 1:
        return operator.itemgetter(*slots)
    return lambda values: tuple(values[s] for s in slots)


class BoxPushingEnvironment(composer.Environment):
    """``composer.Environment`` that steps the physics of a control step in one call when it can.

    When no substep hook is set (the task has none) and no observable is due before the last substep,
    ``physics.step(n)`` runs the n substeps in one call. With dm_control's legacy stepping that is the same
    sequence of ``mj_step2``/``mj_step1`` calls as n separate substeps, so trajectories are bit-identical;
    the physics-warning check then runs once per control step instead of once per substep (``_step_physics``).
    """

    _warnings_of = None

    def _make_observation_updater(self):
        pad = self._delayed_observation_padding == composer_environment.ObservationPadding.INITIAL_VALUE
        return _ScheduledUpdater(self._task.observables, self._task.physics_steps_per_control_step,
                                 self._strip_singleton_obs_buffer_dim, pad)

    def _substeps_are_trivial(self) -> bool:
        hooks = self._hooks
        task = type(self._task)
        return (
            composer_environment._callable_is_trivial(task.before_substep)
            and composer_environment._callable_is_trivial(task.after_substep)
            and not hooks._before_substep.entity_hooks and not hooks._before_substep.extra_hooks
            and not hooks._after_substep.entity_hooks and not hooks._after_substep.extra_hooks
        )

    def _step_physics(self, n: int) -> None:
        """``physics.step(n)``: the same ``mj_step2``, ``mj_step``, ``mj_step1`` calls, with the check for new
        MuJoCo warnings made by comparing the warning counters' bytes; when they changed, dm_control's own
        check runs on the change (and raises ``PhysicsError`` or logs, as configured)."""
        physics = self._physics
        m, d = physics.model.ptr, physics.data.ptr
        if not physics.legacy_step or m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            physics.step(n)
            return
        if self._warnings_of is not d:
            self._warnings_of = d
            self._warnings = physics.data.warning.number  # a view of the counters
        warnings = self._warnings
        before = warnings.tobytes()
        mujoco.mj_step2(m, d)
        if n > 1:
            mujoco.mj_step(m, d, n - 1)
        mujoco.mj_step1(m, d)
        if warnings.tobytes() != before:
            after = warnings.copy()
            warnings[:] = np.frombuffer(before, dtype=warnings.dtype)
            with physics.check_invalid_state():
                warnings[:] = after

    def step(self, action):
        if self._reset_next_step:
            self._reset_next_step = False
            return self.reset()
        updater = self._observation_updater
        self._hooks.before_step(self._physics_proxy, action, self._random_state)
        updater.prepare_for_next_control_step()
        n = self._n_sub_steps
        batch = (self._overridden_n_sub_steps is None and self._substeps_are_trivial()
                 and updater.next_due >= updater.step_counter + n)
        try:
            if batch:
                self._step_physics(n)
                updater.advance(n - 1)
            else:
                for i in range(n):
                    self._substep(action)
                    if i < n - 1:
                        updater.update()
            physics_is_divergent = False
        except control.PhysicsError as e:
            if not self._raise_exception_on_physics_error:
                composer_environment.logging.warning(e)
                physics_is_divergent = True
            else:
                raise
        self._hooks.after_step(self._physics_proxy, self._random_state)
        updater.update()
        if not physics_is_divergent:
            reward = self._task.get_reward(self._physics_proxy)
            discount = self._task.get_discount(self._physics_proxy)
            terminating = (self._task.should_terminate_episode(self._physics_proxy)
                           or self._physics.time() >= self._time_limit)
        else:
            reward = [np.float64(0.0) for _ in self._task.robots]
            discount = np.float64(0.0)
            terminating = True
        obs = updater.get_observation()
        if not terminating:
            return dm_env.TimeStep(dm_env.StepType.MID, reward, discount, obs)
        self._reset_next_step = True
        return dm_env.TimeStep(dm_env.StepType.LAST, reward, discount, obs)


def as_random_state(seed) -> np.random.RandomState:
    """An explicit ``RandomState`` from an int seed, a ``RandomState`` or a ``numpy.random.Generator``."""
    if isinstance(seed, np.random.RandomState):
        return seed
    if isinstance(seed, np.random.Generator):
        return np.random.RandomState(int(seed.integers(2**32, dtype=np.uint64)))
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0:
        return np.random.RandomState(int(seed))
    raise ConfigError(
        f"seed must be an integer >= 0, a numpy RandomState or a numpy Generator, got {seed!r}")


def make_task(preset=None, config: MujocoTaskConfig | None = None, model_paths=None, layout_seed=None,
              **overrides) -> BoxPushing:
    """The composer task; ``preset`` (a noise preset name) and ``overrides`` replace fields of ``config``;
    ``layout_seed`` (an int >= 0 or None) selects the layout stream (``BoxPushing``)."""
    config = config or MujocoTaskConfig()
    if preset is not None:
        overrides["noise"] = preset
    if overrides:
        names = {f.name for f in dataclasses.fields(MujocoTaskConfig)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ConfigError(f"unknown MuJoCo world option(s) {unknown}; accepted: {', '.join(sorted(names))}")
        config = dataclasses.replace(config, **overrides)
    return BoxPushing(config, model_paths=model_paths, layout_seed=layout_seed)


def make_env(preset="realistic", seed=0, config: MujocoTaskConfig | None = None, model_paths=None,
             **overrides) -> BoxPushingEnvironment:
    """The MuJoCo world as a dm_env environment with per-robot action, observation and reward lists.

    Args:
        preset: Sensor noise preset, one of ``tasks.mujoco.preset_names()`` ("perfect", "realistic", "noisy"),
            or a ``SensorNoise``.
        seed: Int seed, ``numpy.random.RandomState`` or ``numpy.random.Generator``: the only randomness source.
            An int seed k also gives the layouts of the planar world's seed k (``tasks.layout.LayoutStream``);
            with a random state or generator, the layout seed is drawn from it first.
        config: Base configuration (default ``MujocoTaskConfig()``).
        model_paths: Optional MJCF file per model name, replacing the files in ``models/``.
        **overrides: Fields of ``MujocoTaskConfig`` to replace (e.g. ``localization="ground_truth"``).
    """
    random_state = as_random_state(seed)
    layout_seed = int(seed) if isinstance(seed, (int, np.integer)) else int(random_state.randint(2**31))
    task = make_task(preset=preset, config=config, model_paths=model_paths, layout_seed=layout_seed, **overrides)
    return BoxPushingEnvironment(
        task,
        time_limit=task.config.time_limit,
        random_state=random_state,
        strip_singleton_obs_buffer_dim=True,
        recompile_mjcf_every_episode=False,
    )

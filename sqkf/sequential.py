"""Sequential Q-learning (paper Section II) and SQKF, sequential Q-learning with Kalman rewards."""

from __future__ import annotations

import math
from bisect import bisect_right
from itertools import accumulate
from typing import Any

import numpy as np

from sqkf.draw_kernels import generator_draw
from sqkf.errors import ConfigError, NoAvailableActionError
from sqkf.index_filter import INDEX_KEY, index_reward_model
from sqkf.learner import Decision, LearnInfo
from sqkf.local_reward import KEY_MODES, KalmanLocalReward, LocalRewardModel
from sqkf.order import RobotOrder
from sqkf.sequential_kernels import (
    choose_sequential,
    layout,
    learn_choose_state_key,
    learn_state_key,
    update_sequential,
)
from sqkf.spec import TaskSpec
from sqkf.tabular import DEFAULT_EPSILON, DEFAULT_MU, KalmanMixin, TabularQLearner

#: How eq. (2)'s max over the index tuple is taken (see `SequentialQLearner`).
BOOTSTRAPS = ("reachable", "all_tuples")


class SequentialQLearner(TabularQLearner):
    """Robots choose one after another; robot i sees a^1..a^{i−1} and never takes what they took (Δ_i).

    The robot at sequence position i (1-based) keeps a dense table Q_i of shape (|S|, m_1, .., m_i), indexed
    by the state and the action *indices* (into each robot's own Λ) of the robots at positions 1..i. It
    chooses by Boltzmann over Q_i(s, a^1..a^{i−1}, ·) restricted to Δ_i and learns with eq. (2) from r_i.
    This class learns from g directly (r_i = g): the "sequential Q without the filter" ablation.
    `SQKFLearner` adds the Kalman reward estimate.

    **The max of eq. (2).** The paper writes Q_i ← (1−ε)Q_i + ε(r_i + μ·max over (a^1..a^i) of Q_i(s', ·)),
    the max over the whole index tuple. Our reading (``bootstrap="reachable"``, the default): the max runs
    only over the tuples that sequential choice can produce, those in which every a^k lies in Δ_k given
    a^1..a^{k−1} (with Ω empty: no location taken twice; a location in Ω may repeat). The dense table also
    holds the other tuples; they are never chosen, stay at 0, and with the whole-tuple max they would floor
    the bootstrap of positions 2..n at 0, a value no joint action can earn. Team Q's max likewise runs over
    the valid joint actions only. ``bootstrap="all_tuples"`` is the max as printed, over every entry of
    Q_i[s']. The choice is recorded in the parameters of Q-table files and in `state_dict`.

    Order: ``fixed`` draws the sequence once from the rng (`rng.permutation`) at construction.
    ``adaptive`` (see `RobotOrder`) re-sorts the robots by recent mean r_i; the tables then belong to the
    sequence *positions*, and a robot that moves to position i takes over position i's table, so the
    option needs all action sets equal (ConfigError otherwise).

    Args:
        spec, rng: See `Learner`.
        epsilon, mu, tau0, tau_decay, tau_min: See `TabularQLearner` (defaults ε = 0.2, μ = 0.9).
        order: ``fixed`` or ``adaptive``.
        reorder_every: Steps between re-sorts for ``adaptive``.
        bootstrap: ``reachable`` (default) or ``all_tuples``: which index tuples enter the max of eq. (2).
        compiled: Run the per-step arithmetic in the compiled kernels of `sqkf.sequential_kernels` (default);
            False runs the same operations in Python, the reference they are tested against bit for bit.
    """

    name = "sequential_q"

    def __init__(self, spec: TaskSpec, rng: np.random.Generator, *, epsilon: float = DEFAULT_EPSILON,
                 mu: float = DEFAULT_MU, tau0: float = 0.99, tau_decay: float = 0.999, tau_min: float = 0.01,
                 order: str = "fixed", reorder_every: int = 500, bootstrap: str = "reachable",
                 compiled: bool = True) -> None:
        if bootstrap not in BOOTSTRAPS:
            raise ConfigError(f"bootstrap must be one of {list(BOOTSTRAPS)}, got {bootstrap!r}")
        self.bootstrap = bootstrap
        self.compiled = bool(compiled)
        super().__init__(spec, rng, epsilon=epsilon, mu=mu, tau0=tau0, tau_decay=tau_decay, tau_min=tau_min)
        self.order = RobotOrder(spec.n_robots, rng, order, reorder_every)
        if order == "adaptive" and len(set(spec.action_sets)) > 1:
            raise ConfigError("order 'adaptive' needs all robots to have the same action set; "
                              "use order 'fixed' for heterogeneous action sets")
        self.params.update({"order": order, "reorder_every": int(reorder_every), "bootstrap": bootstrap})
        seq = self.order.sequence
        # All positions' tables are views of one flat buffer (the compiled kernels' layout).
        shapes, shape = [], [spec.n_states]
        for robot in seq:
            shape.append(self._m[robot])
            shapes.append(tuple(shape))
        sizes = [math.prod(sh) for sh in shapes]
        self._q = np.zeros(sum(sizes))
        offs = [sum(sizes[:pos]) for pos in range(len(sizes))]
        self._tables: list[np.ndarray] = [  # by sequence position
            self._q[o:o + z].reshape(sh) for o, z, sh in zip(offs, sizes, shapes)]
        self._offsets = offs
        self._omega_set = set(spec.omega)
        self._ai = np.zeros(self.n_robots, dtype=np.int64)
        self._r = np.zeros(self.n_robots)
        self._out = np.zeros(self.n_robots, dtype=np.int64)
        self._decisions: dict[int, Decision] = {}  # by the code of the joint action `choose_sequential` returns
        self._weights = np.zeros(max(self._m))
        self._n_states = spec.n_states
        self._fast_seq: list[int] | None = None  # the sequence the per-position layout below was built for
        self._dirty = True  # the running maxima (and the reference's mirrors) must be rebuilt from the tables

    # ----------------------------------------------------------------------------------------------------
    # The numpy tables are the truth. Each step also keeps `_mx[pos, s]`, the max of eq. (2) over Q_pos[s]
    # (over the tuples that `bootstrap` admits), up to date incrementally; the reference path works on plain
    # Python mirrors: `_flat[pos]`, the table at position pos flattened in C order (entry index
    # e = ((s·m1 + k1)·m2 + k2)…), and `_max[pos]`, a list copy of `_mx[pos]`. Every update writes the
    # numpy table too. Both are rebuilt from the tables after `q_tables()` (whose arrays a caller may edit) and
    # after `load_state_dict`.
    def _sync(self) -> None:
        seq = self.order.sequence
        if seq is not self._fast_seq:
            self._build_sequence_tables(seq)
        if self._dirty:
            self._mx = np.zeros((len(self._tables), self.spec.n_states))
            self._mx_flat = self._mx.reshape(-1)  # the kernels' view
            for pos, t in enumerate(self._tables):
                mask = self._reach_np[pos]
                if mask.any():
                    self._mx[pos] = t.reshape(t.shape[0], -1)[:, mask].max(axis=1)
            self._row = [t[0].size for t in self._tables]  # entries per state at each position
            if not self.compiled:
                self._flat = [t.ravel().tolist() for t in self._tables]
                self._flat_np = [t.reshape(-1) for t in self._tables]  # views: writes go to the tables
                self._max = [row.tolist() for row in self._mx]
            self._dirty = False
        if not self.compiled:
            self._plan = [(pos, robot, self._m[robot], self._action_sets[robot], self._flat[pos], self._avail[pos])
                          for pos, robot in enumerate(seq)]
            self._learn_plan = [(robot, self._m[robot], self._flat[pos], self._flat_np[pos], self._max[pos],
                                 self._row[pos], self._reach[pos]) for pos, robot in enumerate(seq)]

    def _build_sequence_tables(self, seq: list[int]) -> None:
        """Per position: Δ for every combination of earlier choices, and which index tuples enter the max.

        `_avail[pos][c]` is None when all of Λ is available, else the available indices into Λ (empty when
        none is), where c = ((k1·m2 + k2)·m3 + …) codes the action indices chosen at positions 1..pos−1.
        `_reach[pos][code]` is True where the index tuple with code ((k1·m2 + k2)·m3 + …)·m_pos + k_pos enters
        the max of eq. (2): every tuple for ``all_tuples``; for ``reachable``, those whose every index lies in
        Δ given the earlier ones. The compiled kernels read the same from one int64 array (`sequential_kernels`).
        """
        omega = self._omega_set
        avail: list[list[list[int] | None]] = []
        reach: list[list[bool]] = []
        combos: list[list[int]] = [[]]  # earlier actions (not indices) per code c
        prefix_ok = [True]  # whether the earlier indices per code c are themselves reachable
        for robot in seq:
            aset = self._action_sets[robot]
            row: list[list[int] | None] = []
            ok_row: list[bool] = []
            for chosen, fine in zip(combos, prefix_ok):
                blocked = {a for a in chosen if a not in omega}
                ok = [k for k, a in enumerate(aset) if a not in blocked]
                row.append(None if len(ok) == len(aset) else ok)
                okset = set(ok)
                ok_row += [fine and k in okset for k in range(len(aset))]
            avail.append(row)
            reach.append(ok_row if self.bootstrap == "reachable" else [True] * len(ok_row))
            combos = [chosen + [a] for chosen in combos for a in aset]
            prefix_ok = ok_row
        self._avail = avail
        self._reach = reach
        self._reach_np = [np.asarray(r, dtype=bool) for r in reach]
        m = [self._m[robot] for robot in seq]
        flat_avail = [[list(range(m[pos])) if ok is None else ok for ok in row] for pos, row in enumerate(avail)]
        self._lay = layout(seq, m, self._offsets, flat_avail, reach, list(self._action_sets))
        self._fast_seq = seq
        self._decisions = {}  # the codes are of this sequence's index tuples
        self._dirty = True  # the maxima depend on the layout

    def _no_action(self, pos: int, robot: int, actions: list[int]) -> NoAvailableActionError:
        blocked = sorted({actions[r] for r in self.order.sequence[:pos]} - self._omega_set)
        return NoAvailableActionError(
            f"no action available for robot {robot} at sequence position {pos}: all of "
            f"{list(self._action_sets[robot])} were taken by earlier robots ({blocked}) and are not in Omega"
        )

    def _check_state(self, name: str, state: int) -> None:
        if not 0 <= state < self.spec.n_states:
            raise ConfigError(f"{name} must lie in [0, {self.spec.n_states}), got {state!r}")

    # ----------------------------------------------------------------------------------------------------
    @property
    def sequence(self) -> list[int]:
        """sequence[pos] = world index of the robot choosing at position pos."""
        return list(self.order.sequence)

    def act(self, state: int) -> Decision:
        if not 0 <= state < self._n_states:
            self._check_state("state", state)
        if self._dirty or self.order.sequence is not self._fast_seq:
            self._sync()
        if not self.compiled:
            return self._act_reference(state)
        rng = self.rng
        if rng is not self._draw_rng:  # the kernel draws from rng itself (`sqkf.draw_kernels.GeneratorDraws`)
            self._draw = generator_draw(rng)
            self._draw_rng = rng
        out = self._out
        fn, st = self._draw
        code = choose_sequential(state, self.temperature.tau, fn, st, self._q, self._lay, self._weights, out)
        decision = self._decisions.get(code)
        return decision if decision is not None else self._new_decision(code, out)

    def _new_decision(self, code: int, out: np.ndarray) -> Decision:
        """The decision a choice kernel encoded as `code` (its actions in `out`), cached; a negative code is the
        robot, -1 - code, that found no available action."""
        if code < 0:
            bad = -1 - code
            raise self._no_action(bad, self.order.sequence[bad], out.tolist())
        decision = self._decisions[code] = Decision(tuple(out.tolist()), 0)
        return decision

    def _act_reference(self, state: int) -> Decision:
        tau = self.temperature.tau
        rand = self.rng.random
        exp = math.exp
        actions = [0] * self.n_robots
        e = state  # flat index of the entry chosen at the previous position (the state at the start)
        c = 0  # code of the indices chosen so far
        for pos, robot, m, aset, fl, avail in self._plan:
            off = e * m
            q = fl[off:off + m]
            ok = avail[c]
            if ok is not None:
                if not ok:
                    raise self._no_action(pos, robot, actions)
                q = [q[k] for k in ok]
            # Eq. (1) with τ: invert the CDF at one uniform draw (as `boltzmann_index` does).
            top = max(q)
            cum = list(accumulate([exp((v - top) / tau) for v in q]))
            k = bisect_right(cum, rand() * cum[-1])
            if k == len(cum):
                k -= 1
            if ok is not None:
                k = ok[k]
            e = off + k
            c = c * m + k
            actions[robot] = aset[k]
        return Decision(tuple(actions), 0)

    def learn(self, state: int, actions: tuple[int, ...], reward: float, next_state: int,
              terminal: bool) -> LearnInfo:
        ai = self._indices(actions)
        if not (0 <= state < self._n_states and 0 <= next_state < self._n_states):
            self._check_state("state", state)
            self._check_state("next_state", next_state)
        r = self.reward_model.local_rewards(state, ai, reward)
        if self._dirty or self.order.sequence is not self._fast_seq:
            self._sync()
        if self.compiled:
            a, rr = self._ai, self._r
            for i in range(self.n_robots):
                a[i] = ai[i]
                rr[i] = r[i]
            update_sequential(state, next_state, 1 if terminal else 0, a, rr, self.epsilon, self.mu, self._q,
                              self._mx_flat, self._lay)
            local = rr.copy()
        else:
            self._learn_reference(state, ai, r, next_state, terminal)
            local = np.asarray(r)
        self.temperature.step()
        self.steps += 1
        self.order.observe(r)
        return LearnInfo(local)

    def _learn_reference(self, state: int, ai: list[int], r: list[float], next_state: int, terminal: bool) -> None:
        eps = self.epsilon
        keep = 1.0 - eps
        mu = self.mu
        e = state
        for pos, (robot, m, fl, fl_np, mx, row, reach) in enumerate(self._learn_plan):
            e = e * m + ai[robot]
            boot = 0.0 if terminal else mu * mx[next_state]
            old = fl[e]
            new = keep * old + eps * (r[robot] + boot)
            fl[e] = new
            fl_np[e] = new
            lo = state * row
            if reach[e - lo]:
                # Keep the max over Q_pos[s] up to date; it can fall only if the max entry fell.
                cur = mx[state]
                if new >= cur:
                    mx[state] = new
                elif old == cur:
                    mx[state] = max((v for v, ok in zip(fl[lo:lo + row], reach) if ok), default=0.0)
            self._mx[pos, state] = mx[state]

    def q_tables(self) -> list[np.ndarray]:
        """The learner's own tables (not copies), world robot order.

        Edits made through them before the next `act`/`learn` are seen: that step re-reads the tables. Edits
        made later, after a step has run, are not; call `q_tables()` again before editing.
        """
        self._dirty = True  # the caller may edit the arrays; re-read them before the next step
        out: list[np.ndarray] = [None] * self.n_robots  # type: ignore[list-item]
        for pos, robot in enumerate(self.order.sequence):
            out[robot] = self._tables[pos]
        return out

    def _own_tables(self) -> list[np.ndarray]:
        return self._tables

    def q_table_entries(self) -> list[int]:
        out = [0] * self.n_robots
        for pos, robot in enumerate(self.order.sequence):
            out[robot] = int(self._tables[pos].size)
        return out

    def state_dict(self) -> dict[str, Any]:
        out = super().state_dict()
        out.update({f"order/{k}": v for k, v in self.order.state_dict().items()})
        out["bootstrap"] = self.bootstrap
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        # States written before the option existed took the max over every tuple.
        saved = str(state.get("bootstrap", "all_tuples"))
        if saved != self.bootstrap:
            raise ConfigError(f"the learner state was written with bootstrap {saved!r}; build the learner with "
                              f"bootstrap={saved!r} to continue it (this one has {self.bootstrap!r})")
        super().load_state_dict(state)
        self.order.load_state_dict({k[len("order/"):]: v for k, v in state.items() if k.startswith("order/")})
        self._dirty = True


class SQKFLearner(KalmanMixin, SequentialQLearner):
    """SQKF: sequential Q-learning that learns from the Kalman estimate r_i = x(key) (paper Sections II–III).

    In the ``state`` key mode one filter is shared by all robots (their inputs are identical; see
    `KalmanLocalReward`).

    Args:
        key_mode: ``state`` (paper, key = s), ``state_action`` (key = (s, a_i)) or ``index`` (beyond the
            paper, see `index_params`).
        sigma_w2: σ0², the warm-up (or fixed) noise variance, default 0.1 (the ``index`` key's filters use
            ``index_params["warmup_sigma_w2"]`` instead, `sqkf.index_filter.INDEX_DEFAULTS`).
        estimate_noise: Online μ_b/σ_w² estimation (paper III.C), default True.
        window: n of the noise estimator, > 200, default 250.
        sigma_w2_min: Floor of the estimated σ_w², default 1e-8.
        max_active_keys: 0 (default): the exact filter. N > 0: each filter keeps the covariance of at most N
            keys (`KalmanRewardEstimator`'s key window, an approximation beyond the paper, for the
            ``state_action`` key's speed); recorded in the parameters only when set.
        index_params: Only with ``key_mode="index"`` (beyond the paper: key = robot i's Q-table index
            (s, a^1..a^i), observation noise estimated online; `sqkf.index_filter`): its filter's own
            parameters (`sqkf.index_filter.INDEX_DEFAULTS`), recorded in the parameters.
        **kwargs: See `SequentialQLearner`.
    """

    name = "sqkf"

    def __init__(self, spec: TaskSpec, rng: np.random.Generator, *, key_mode: str = "state",
                 sigma_w2: float = 0.1, estimate_noise: bool = True, window: int = 250,
                 sigma_w2_min: float = 1e-8, max_active_keys: int = 0, index_params: dict[str, Any] | None = None,
                 **kwargs: Any) -> None:
        self._kalman = {"key_mode": key_mode, "sigma_w2": float(sigma_w2), "mu_b": 0.0,
                        "estimate_noise": bool(estimate_noise), "window": int(window),
                        "sigma_w2_min": float(sigma_w2_min)}
        if max_active_keys:
            self._kalman["max_active_keys"] = max_active_keys
        self._index_params = dict(index_params or {})
        super().__init__(spec, rng, **kwargs)
        self.params.update(self._kalman)
        model = self.reward_model
        # The paper's state key, compiled: one shared filter, whose step runs in the same kernel call as eq. (2).
        self._state_filter = (model.filters[0] if self.compiled and type(model) is KalmanLocalReward
                              and model.key_mode == "state" else None)
        self._ai_arrays: dict[tuple[int, ...], np.ndarray] = {}  # joint action → its indices, validated once
        # `learn_act`'s one kernel call is `learn` then `act` of this class: a subclass that overrides either
        # gets the two calls (its own methods) instead.
        cls = type(self)
        self._fused_learn_act = cls.learn is SQKFLearner.learn and cls.act is SequentialQLearner.act

    def _kernel_step_args(self, state: int, actions: tuple[int, ...], next_state: int) -> np.ndarray:
        """The action-index array of `actions` for the compiled step, after the checks `learn` makes."""
        key = actions if type(actions) is tuple else tuple(actions)
        ai = self._ai_arrays.get(key)
        if ai is None:
            ai = self._ai_arrays[key] = np.asarray(self._indices(key), dtype=np.int64)
        if not (0 <= state < self._n_states and 0 <= next_state < self._n_states):
            self._check_state("state", state)
            self._check_state("next_state", next_state)
        if self._dirty or self.order.sequence is not self._fast_seq:
            self._sync()
        return ai

    def learn(self, state: int, actions: tuple[int, ...], reward: float, next_state: int,
              terminal: bool) -> LearnInfo:
        f = self._state_filter
        if f is None:
            return super().learn(state, actions, reward, next_state, terminal)
        # `SequentialQLearner.learn` with `KalmanLocalReward.local_rewards` in one kernel call
        # (`learn_state_key`): the same checks, float operations and order, so the same bits.
        ai = self._kernel_step_args(state, actions, next_state)
        j, n = f.prepare_step(state)
        r = self._r
        flags = learn_state_key(state, next_state, 1 if terminal else 0, ai, float(reward), self.epsilon, self.mu,
                                self._q, self._mx_flat, self._lay, r, *f.kernel_arrays, j, n)
        if flags:
            f.finish_step(flags)
        self.temperature.step()
        self.steps += 1
        local = r.copy()
        if self.order.kind != "fixed":
            self.order.observe(local.tolist())
        return LearnInfo(local)

    def learn_act(self, state: int, actions: tuple[int, ...], reward: float, next_state: int
                  ) -> tuple[np.ndarray, Decision]:
        f = self._state_filter
        # An adaptive order may re-sort the robots after learning; a subclass may override `learn` or `act`.
        if f is None or self.order.kind != "fixed" or not self._fused_learn_act:
            return super().learn_act(state, actions, reward, next_state)
        # `learn` (not terminal) and `act(next_state)` in one kernel call (`learn_choose_state_key`): the same
        # checks, float operations, draws and order, so the same bits. τ steps before the choice, as it does
        # between the two calls.
        ai = self._kernel_step_args(state, actions, next_state)
        rng = self.rng
        if rng is not self._draw_rng:
            self._draw = generator_draw(rng)
            self._draw_rng = rng
        fn, st = self._draw
        j, n = f.prepare_step(state)
        r = self._r
        out = self._out
        temperature = self.temperature
        tau = temperature.step()
        flags, code = learn_choose_state_key(state, next_state, ai, float(reward), self.epsilon, self.mu, self._q,
                                             self._mx_flat, self._lay, r, *f.kernel_arrays, j, n, tau, fn, st,
                                             self._weights, out)
        if flags:
            f.finish_step(flags)
        self.steps += 1
        decision = self._decisions.get(code)
        return r.copy(), (decision if decision is not None else self._new_decision(code, out))

    def _build_reward_model(self) -> LocalRewardModel:
        if self._kalman["key_mode"] not in (*KEY_MODES, INDEX_KEY):
            raise ConfigError(f"key_mode must be one of {[*KEY_MODES, INDEX_KEY]}, got {self._kalman['key_mode']!r}")
        if self._kalman["key_mode"] == INDEX_KEY:
            return index_reward_model(self, self._index_params)
        if self._index_params:
            raise ConfigError(f"index_params apply to key_mode {INDEX_KEY!r} only, got key_mode "
                              f"{self._kalman['key_mode']!r}")
        return super()._build_reward_model()

    def state_dict(self) -> dict[str, Any]:
        out = super().state_dict()
        out["key_mode"] = self._kalman["key_mode"]
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        saved = state.get("key_mode")  # states written before it was recorded lack it
        if saved is not None and str(saved) != self._kalman["key_mode"]:
            raise ConfigError(f"the learner state was written with key_mode {str(saved)!r}; build the learner "
                              f"with key_mode={str(saved)!r} to continue it (this one has "
                              f"{self._kalman['key_mode']!r})")
        super().load_state_dict(state)

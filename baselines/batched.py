"""Many seeds of a tabular learner in one pass: the learners of :mod:`baselines.tabular` run
for N seeds in lockstep on the native batched vector env (:mod:`rl_envs.vector`), every
table one array over all seeds (``(A, N·S)``: action ``a`` of state ``s`` of seed ``i`` at
``[a, i·S + s]``) and array updates (no Python loop over the seeds at a step; Monte Carlo
learners back up an ended episode seed by seed).

    from baselines.batched import batched_learn
    results = batched_learn("RLBasics/CliffRoom-v0", "q-learning", range(64), steps=100_000)
    results[3].Q        # what q_learning(gym.make(...), rng=default_rng(3), ...) ends with

Seed ``i`` gets exactly what the single learner gets with ``rng=np.random.default_rng(i)``
on ``gym.make(env_id)`` (what ``compare --seed i`` runs): the same random streams, the same
updates in the same floating-point order, so equal tables, visits, episode counts and
callback snapshots (tests/test_batched.py checks every learner on every tabular env, bit for
bit). How:

* The learner's random numbers. A single run draws ``rng.random()`` (ε tests, policy
  samples), ``rng.integers(n)`` (random and tie-breaking choices; none when ``n == 1``) and
  once ``rng.integers(2**63)`` (the env's seed). :class:`_Draws` computes those numbers for
  all seeds at once from blocks of each generator's raw 64-bit outputs, the way numpy turns
  raw outputs into them (``random``: the top 53 bits; ``integers(n)``: Lemire's method on 32
  bits, the two halves of a raw output used in turn, rejection included), each seed moving
  through its own stream only when its own run would draw.
* The env's random numbers. Copy ``i`` of the vector env is seeded with seed ``i``'s first
  draw, as the single env is, and draws what the single env draws (rl_envs.vector).
* Episodes end at different times per seed. The vector env resets an ended copy on the
  next step (``NEXT_STEP``), a step in which that seed takes no env step: every seed keeps
  its own step count ``t`` (its ε schedule, its budget, its evaluation steps) and the batch
  steps until every seed has taken ``steps``; a seed that is done is masked out. Monte Carlo
  ES restarts ended copies in the states it draws (``reset(options={"reset_mask": ...,
  "state": ...})``). Monte Carlo learners keep one episode buffer per seed and back up a
  seed's episode when it ends with the single learners' own rule
  (:func:`baselines.tabular._mc_backup`).

:func:`batched_runs` is the ``compare`` of many seeds: one :class:`Comparison` per seed,
equal to ``compare(env_id, algo=algo, seed=s, ...)`` except its wall time; the seeds share one
truth, which judges a greedy policy it has judged before from its cache
(``TabularTruth._greedy_cache``).
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from baselines.kernels import KERNELS, have_numba, kernel_learn
from baselines.tabular import (
    TabularResult,
    _learned,
    _mc_backup,
    _mc_control_settings,
    _policy,
    _positive,
    _Schedule,
    _usable,
    mc_control,
    mc_prediction,
    n_step_td,
    q_learning,
    sarsa,
    td0_prediction,
)
from baselines.truth import Learned
from rl_envs.checks import check_bool, check_gamma, check_seed, check_size
from rl_envs.envs.base import TabularEnv, check_range
from rl_envs.vector import TabularVectorEnv

__all__ = ["BATCHED", "ENGINES", "BatchedCallback", "batched_learn", "batched_runs"]

#: Called with (seed's index in ``seeds``, its steps taken, what it knows now) where the
#: single learner's callback would be called.
BatchedCallback = Callable[[int, int, Learned], None]

#: The learners that run batched, by ``compare``'s name: the single learner each equals and
#: the keywords its name fixes.
BATCHED: dict[str, tuple[Callable[..., TabularResult], dict[str, Any]]] = {
    "mc": (mc_prediction, {}),
    "mc-every-visit": (mc_prediction, {"first_visit": False}),
    "mc-es": (mc_control, {"exploring_starts": True}),
    "mc-control": (mc_control, {}),
    "td0": (td0_prediction, {}),
    "n-step-td": (n_step_td, {}),
    "sarsa": (sarsa, {}),
    "q-learning": (q_learning, {}),
    "q-learning-f": (q_learning, {"kappa": 1.0}),
}

#: Up to this many actions, ε-greedy choices look their sets up in tables of 2^A entries.
_CODED_MAX_A = 10
#: Seeds one batch runs at most (checked before anything is built).
MAX_SEEDS = 100_000
#: The (N, S, A) tables a batch keeps (visits, Q or returns, a policy, a snapshot), at 8
#: bytes a number: the estimate :data:`MAX_BATCH_BYTES` bounds before any is allocated.
TABLES_PER_SEED = 4
MAX_BATCH_BYTES = 4 * 2**30
_M32 = np.uint64(0xFFFFFFFF)
_U32, _U11 = np.uint64(32), np.uint64(11)
_TWO53 = float(2**53)


# ---------------------------------------------------------------------------- random numbers
class _Draws:
    """What ``rng.random()``, ``rng.integers(n)`` and ``rng.integers(2**63)`` of N numpy
    Generators would return, for many of them at once.

    Each generator's raw 64-bit outputs are read in blocks (``bit_generator.random_raw``);
    a row moves through its own block only where the caller says its run draws (``live``,
    ``need``). numpy's rules (numpy/random/src/distributions): ``random()`` is the top 53
    bits of one raw output times 2^-53; ``integers(n)`` for ``2 <= n < 2^32`` multiplies a
    32-bit number by ``n`` and keeps the top 32 bits, redrawing while the low 32 bits fall
    under ``(2^32 - n) mod n`` (Lemire), where a 32-bit number is the low half of a fresh
    raw output, its high half kept for the next one (PCG64's ``has_uint32``);
    ``integers(1)`` draws nothing; ``integers(2**63)`` is a raw output shifted right by one.
    """

    def __init__(self, rngs: Sequence[np.random.Generator], block: int = 2048) -> None:
        states = []
        for r in rngs:
            if not isinstance(r.bit_generator, np.random.PCG64):
                raise TypeError(
                    f"the batched learners reproduce PCG64 (np.random.default_rng), not "
                    f"{type(r.bit_generator).__name__}"
                )
            states.append(r.bit_generator.state)
        self.bitgens = [r.bit_generator for r in rngs]
        self.n = len(self.bitgens)
        self.has32 = np.array([bool(s["has_uint32"]) for s in states])
        self.u32 = np.array([int(s["uinteger"]) for s in states], np.uint64)
        self.block = block
        self.buf = np.zeros((self.n, block), np.uint64)
        self.flat = self.buf.reshape(-1)
        self.start = np.arange(self.n) * block
        self.cur = self.start + block  # each row's next raw output, as a flat index
        self.ahead = block  # an upper bound on how far into its block any row is
        self.few = 12  # at most this many rows drawing integers: one at a time

    def _room(self, k: int) -> None:
        """Make sure every row has ``k`` unread raw outputs."""
        if self.ahead + k <= self.block:
            return
        for i, gen in enumerate(self.bitgens):
            p = int(self.cur[i] - self.start[i])
            if p:
                self.buf[i, : self.block - p] = self.buf[i, p:]
                self.buf[i, self.block - p :] = gen.random_raw(p)
        self.cur = self.start.copy()
        self.ahead = 0

    def raw(self, live: NDArray[np.bool_]) -> NDArray[np.uint64]:
        """Each row's next raw output; rows in ``live`` use it up."""
        self._room(1)
        x = self.flat.take(self.cur)
        self.cur += live
        self.ahead += 1
        return x

    def below(self, n: NDArray[np.uint64], need: NDArray[np.bool_]) -> NDArray[np.uint64]:
        """``rng.integers(n)`` for the rows in ``need`` (their ``n >= 2``, a uint64 array);
        elsewhere some number in ``0..n-1`` (0 where ``n == 1``), drawn from nothing."""
        self._room(1)
        rows = np.flatnonzero(need)
        if rows.size <= self.few:
            self.ahead += 1
            return self._below_few(n, rows)
        h = self.has32
        fresh = need > h  # needs a 32-bit number and has none kept: a fresh raw output
        x = self.flat.take(self.cur)
        v = np.where(h, self.u32, x & _M32)
        self.u32 = np.where(fresh, x >> _U32, self.u32)
        self.has32 = h ^ need
        self.cur += fresh
        self.ahead += 1
        m = v * n
        if ((m & _M32) < n).any():  # only then can it fall under the threshold, < n
            m = self._reject(m, n, need & ((m & _M32) < n))
        return m >> _U32

    def _below_few(self, n: NDArray[np.uint64], rows: NDArray[np.intp]) -> NDArray[np.uint64]:
        """:meth:`below` one row at a time: cheaper when few rows draw."""
        out = np.zeros(self.n, np.uint64)
        for i in rows.tolist():
            k = int(n[i])
            prod = self._next32(i, first=True) * k
            if prod & 0xFFFFFFFF < k:  # only then can it fall under the threshold, < k
                threshold = (2**32 - k) % k
                while prod & 0xFFFFFFFF < threshold:
                    prod = self._next32(i) * k
            out[i] = prod >> 32
        return out

    def _reject(self, m: NDArray[np.uint64], n: NDArray[np.uint64], rows: NDArray) -> NDArray:
        """Lemire's rejection step for the (rare) rows whose product may be biased."""
        m = m.copy()
        for i in np.flatnonzero(rows):
            k = int(n[i])
            threshold = (2**32 - k) % k
            prod = int(m[i])
            while prod & 0xFFFFFFFF < threshold:
                prod = self._next32(i) * k
            m[i] = prod
        return m

    def _next32(self, i: int, first: bool = False) -> int:
        """Row ``i``'s next 32-bit number (``first``: its first of this call, for which
        :meth:`below` has made room)."""
        if self.has32[i]:
            self.has32[i] = False
            return int(self.u32[i])
        if not first:
            self._room(1)
            self.ahead += 1
        x = int(self.flat[self.cur[i]])
        self.cur[i] += 1
        self.has32[i] = True
        self.u32[i] = x >> 32
        return x & 0xFFFFFFFF

    def random(self, live: NDArray[np.bool_]) -> NDArray[np.float64]:
        """``rng.random()`` of every row (used up by the rows in ``live``)."""
        return (self.raw(live) >> _U11) * (1.0 / _TWO53)

    def below_eps(self, eps: float | NDArray, live: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """``rng.random() < eps``, exactly: ``random()`` is ``j · 2^-53`` for the top 53 bits
        ``j`` of a raw output ``x``, so it is below ``eps`` where ``j < eps · 2^53``, that is
        where ``x < ceil(eps · 2^53) · 2^11`` (one comparison of the raw outputs)."""
        x = self.raw(live)
        if isinstance(eps, np.ndarray):
            return (x >> _U11) < eps * _TWO53
        bound = math.ceil(eps * _TWO53) << 11
        if bound >= 2**64:
            return np.ones(self.n, bool)
        return x < np.uint64(bound)

    def seed63(self) -> list[int]:
        """``rng.integers(2**63)`` of every row (the env seed of a learner's first reset)."""
        return [int(x) for x in self.raw(np.ones(self.n, bool)) >> np.uint64(1)]

    def choose(self, cand: NDArray[np.bool_], live: NDArray[np.bool_]) -> NDArray[np.int64]:
        """One of each row's True columns, as ``cols[rng.integers(cols.size)]`` picks one of
        ``cols = np.flatnonzero(cand[i])`` (no draw where there is one)."""
        n = cand.sum(axis=1, dtype=np.uint64)
        k = self.below(n, live & (n > 1))
        return (cand.cumsum(axis=1, dtype=np.uint64) > k[:, None]).argmax(axis=1)


class _Greedy:
    """ε-greedy choices of N runs over ``(A, N)`` values, by sets coded as bits: with few
    actions the set of a row (its ties at the maximum, or its available actions when it
    explores) is a number below 2^A, and its size and its k-th member are table look-ups."""

    def __init__(self, A: int, action_mask: NDArray[np.bool_], draws: _Draws) -> None:
        self.A = A
        self.draws = draws
        codes = np.arange(2**A)
        bits = (codes[:, None] >> np.arange(A)) & 1  # (codes, A)
        # a set c is looked up at c·A: kth[c·A + k] is its k-th action, size[c·A] its size
        kth = np.zeros((2**A, A), np.int64)
        size = np.zeros((2**A, A), np.uint64)
        for c in range(2**A):
            members = np.flatnonzero(bits[c])
            kth[c, : members.size] = members
            size[c] = members.size
        self.kth, self.size = kth.reshape(-1), size.reshape(-1)
        self.weights = (A << np.arange(A)).astype(np.uint64)  # A · 2^a
        self.state_code = action_mask.astype(np.uint64) @ self.weights  # available, per state
        self.all_code = np.uint64(A * (2**A - 1))
        self.masked = not action_mask.all()

    def __call__(
        self,
        values: NDArray[np.float64],
        t: NDArray[np.int64],
        available: NDArray[np.bool_] | None,
        eps: float | NDArray,
        live: NDArray[np.bool_],
    ) -> NDArray[np.int64]:
        """``_Run.epsilon_greedy`` of the runs in ``live``, in states ``t``, over ``values``
        ``(A, N)`` (``available``: ``(A, N)``, or None where every action is)."""
        explore = self.draws.below_eps(eps, live)
        if available is not None:
            values = np.where(available, values, -np.inf)
        ties = self.weights @ (values == values.max(axis=0))
        code = np.where(explore, self.state_code[t] if self.masked else self.all_code, ties)
        n = self.size[code]
        k = self.draws.below(n, live & (n > 1))
        return self.kth[code + k]


# ---------------------------------------------------------------------------- lockstep
class _Lockstep:
    """The vector env, the random numbers, the step counts and the budget of N runs (the
    batched :class:`baselines.tabular._Run`)."""

    def __init__(
        self,
        env_id: str,
        seeds: Sequence[int],
        steps: int,
        gamma: float | None,
        callback: BatchedCallback | None,
        eval_freq: int | None,
        env_kwargs: dict[str, Any] | None,
    ) -> None:
        seeds = _check_seeds(seeds)
        self.n = len(seeds)
        # the tables' size from one env, before the vector env's per-copy arrays exist
        single = gym.make(env_id, **(env_kwargs or {})).unwrapped
        if not isinstance(single, TabularEnv):
            raise TypeError(
                f"the batched learners need an RLBasics tabular env (a native vector env), "
                f"got {type(single).__name__} for {env_id}"
            )
        self.S = int(single.observation_space.n)
        self.A = int(single.action_space.n)
        check_size(
            f"{self.n:,} seeds in lockstep on {env_id}",
            TABLES_PER_SEED * 8 * self.n * self.S * self.A,
            MAX_BATCH_BYTES,
            way_past="run fewer seeds at once",
        )
        self.envs = self.env = gym.make_vec(
            env_id, num_envs=self.n, vectorization_mode="vector_entry_point", **(env_kwargs or {})
        )
        if not isinstance(self.envs, TabularVectorEnv):
            raise TypeError(
                f"the batched learners need an RLBasics tabular env (a native vector env), "
                f"got {type(self.envs).__name__} for {env_id}"
            )
        base = self.envs
        self.budget = _positive("steps", steps)
        self.gamma = check_gamma(base.gamma if gamma is None else gamma)
        self.callback = callback
        self.eval_freq = self.budget if eval_freq is None else _positive("eval_freq", eval_freq)
        self.draws = _Draws([np.random.default_rng(s) for s in seeds])
        self.rows = np.arange(self.n)
        self.t = np.zeros(self.n, np.int64)
        self.live = np.ones(self.n, bool)  # has steps left
        self.ended = np.zeros(self.n, bool)  # its copy resets at the next env step
        self.episodes = np.zeros(self.n, np.int64)
        # tables are (A, N·S): action a of state s of run i at [a, i·S + s], so that the
        # values of every run's state are one take along axis 1 and reduce along axis 0
        self.NS = self.n * self.S
        self.rowS = self.rows * self.S
        self.VT = np.zeros((self.A, self.NS), np.int64)  # visits
        self._visits = self.VT.reshape(-1)
        self.calls = 0  # env steps of the batch: no run has taken more
        self.all_live = True
        self.masked = base.tables.masked
        self.action_mask = base.tables.action_mask  # what the env's info["action_mask"] holds
        self.next_eval = np.full(self.n, self.eval_freq, np.int64)
        # the single env's start state draws no number when given one (exploring starts)
        self.model = base.model

    @property
    def running(self) -> bool:
        return bool(self.live.any())

    def close(self) -> None:
        self.envs.close()

    def available(self, info: dict[str, Any]) -> NDArray[np.bool_] | None:
        return info["action_mask"] if self.masked else None

    def reset(self, starts: NDArray[np.int64] | None = None) -> tuple[NDArray, Any]:
        """The first reset of every run: its env seed drawn from its generator."""
        options = None if starts is None else {"state": starts}
        obs, info = self.envs.reset(seed=self.draws.seed63(), options=options)
        return obs, self.available(info)

    def restart(self, rows: NDArray[np.bool_], starts: NDArray[np.int64]) -> tuple[NDArray, Any]:
        """Reset the copies ``rows`` into ``starts`` now (exploring starts: no env draw)."""
        obs, info = self.envs.reset(options={"reset_mask": rows, "state": starts})
        self.ended &= ~rows
        return obs, self.available(info)

    @property
    def visits(self) -> NDArray[np.int64]:
        """``(N, S, A)``: every run's visit counts (a view)."""
        return _runs(self.VT, self.n, self.S)

    def step(self, s: NDArray, a: NDArray) -> tuple[NDArray, ...]:
        """One env step of every copy. Returns what the single ``_Run.step`` returns per run,
        batched (``truncated`` includes the budget), then ``go``: the runs that took a step
        (the rest reset, or are done), ``end``: those whose episode ended, and ``here``: the
        flat index of each run's ``(s, a)`` in its ``(A, N·S)`` tables."""
        go = ~self.ended if self.all_live else self.live & ~self.ended
        # the vector env's own one-pass step, without the checks of actions made here
        obs, r, terminated, truncated, _ = self.envs.advance(a, probs=False)
        here = a * self.NS + (self.rowS + s)
        count = self._visits.take(here) + go
        self._visits[here] = count
        self.count = count  # the visits of each run's (s, a), this one included
        self.t += go
        self.calls += 1
        if self.calls >= self.budget:  # runs may be taking their last steps
            done = self.t >= self.budget
            truncated = truncated | done
            self.live = ~done
            self.all_live = False
        # the env resets these on the next step (it ignores the budget: those runs are done)
        self.ended = terminated | truncated
        end = self.ended if self.all_live else go & self.ended  # (a resetting copy ends not)
        self.episodes += end
        available = self.action_mask.take(obs, axis=0) if self.masked else None
        return obs, r, terminated, truncated, available, go, end, here

    def table(self, T: NDArray, i: int) -> NDArray:
        """Run ``i``'s ``(S, A)`` table of an ``(A, N·S)`` one."""
        return T[:, i * self.S : (i + 1) * self.S].T

    def report(self, read: Callable[[int], Learned], go: NDArray[np.bool_] | None) -> None:
        """The callback for the runs whose step count reached an evaluation step (``go``
        None: every run, forced: at step 0 and at the end)."""
        if self.callback is None:
            return
        if go is None:
            for i in range(self.n):
                self.callback(i, int(self.t[i]), read(i))
            return
        hit = go & (self.t == self.next_eval)
        if hit.any():
            for i in np.flatnonzero(hit):
                self.callback(int(i), int(self.t[i]), read(int(i)))
            self.next_eval[hit] += self.eval_freq

    def results(self, algo: str, Q=None, V=None, policy=None) -> list[TabularResult]:
        """One result per run (``Q``: ``(N, S, A)``, ``V``: ``(N, S)``)."""
        return [
            TabularResult(
                algo,
                None if Q is None else Q[i].copy(),
                None if V is None else V[i].copy(),
                None if policy is None else policy.copy(),
                self.visits[i].copy(),
                int(self.t[i]),
                int(self.episodes[i]),
            )
            for i in range(self.n)
        ]

    def epsilon_greedy(
        self,
        values: NDArray[np.float64],
        available: NDArray[np.bool_] | None,
        eps: float | NDArray,
        live: NDArray[np.bool_],
    ) -> NDArray[np.int64]:
        """``_Run.epsilon_greedy`` of every run in ``live`` (``values``: ``(N, A)``)."""
        explore = self.draws.below_eps(eps, live)
        masked = values if available is None else np.where(available, values, -np.inf)
        ties = masked == masked.max(axis=1, keepdims=True)
        if available is None:
            cand = ties | explore[:, None]
        else:
            cand = np.where(explore[:, None], available, ties)
        return self.draws.choose(cand, live)


def _check_seeds(seeds: Sequence[int]) -> list[int]:
    n = len(seeds)
    if not n:
        raise ValueError("seeds must name at least one seed")
    if n > MAX_SEEDS:
        raise ValueError(f"seeds: {n:,} seeds in one batch, more than {MAX_SEEDS:,}: split them")
    return [check_seed(f"seeds[{i}]", s) for i, s in enumerate(seeds)]  # a seed twice: twins


def _eps(sched: _Schedule, t: NDArray[np.int64]) -> float | NDArray[np.float64]:
    """``_Schedule.eps`` of every run's step count (a number while ε does not decay)."""
    if sched.epsilon_final == sched.epsilon:
        return sched.eps(0)
    frac = np.minimum(1.0, t / sched.decay_steps)
    return sched.epsilon + frac * (sched.epsilon_final - sched.epsilon)


# ---------------------------------------------------------------------------- TD control
def _runs(T: NDArray, n: int, S: int) -> NDArray:
    """``(N, S, A)`` view of an ``(A, N·S)`` table."""
    return T.reshape(T.shape[0], n, S).transpose(1, 2, 0)


def _chooser(run: _Lockstep) -> Callable[..., NDArray[np.int64]]:
    """ε-greedy over ``(A, N)`` values: by coded sets (:class:`_Greedy`) for up to 10
    actions, else :meth:`_Lockstep.epsilon_greedy` on the transposed values."""
    if run.A <= _CODED_MAX_A:
        return _Greedy(run.A, run.model.action_mask, run.draws)

    def choose(values, t, available, eps, live):
        return run.epsilon_greedy(values.T, None if available is None else available.T, eps, live)

    return choose


def _step_sizes(sched: _Schedule, budget: int) -> NDArray[np.float64]:
    """``sched.step_size(n - 1)`` for n = 0..budget: the step size of an entry's n-th update
    (its n-th visit), as a table (the same numbers: ``alpha / (1 + decay·(n − 1))``)."""
    return sched.step_size(np.arange(budget + 1) - 1)


def _sarsa(
    run: _Lockstep,
    *,
    alpha: float,
    alpha_decay: float,
    epsilon: float,
    epsilon_final: float | None,
    epsilon_decay_steps: int | None,
) -> list[TabularResult]:
    sched = _Schedule(alpha, alpha_decay, epsilon, epsilon_final, epsilon_decay_steps)
    g, NS, rowS = run.gamma, run.NS, run.rowS
    QT = np.zeros((run.A, NS))
    flat = QT.reshape(-1)
    lr = _step_sizes(sched, run.budget)
    greedy = _chooser(run)

    def read(i: int) -> Learned:
        return _learned(run.table(QT, i), None, None)

    run.report(read, None)
    s, available = run.reset()
    avail = None if available is None else available.T
    a = greedy(QT.take(rowS + s, axis=1), s, avail, _eps(sched, run.t), run.live)
    while run.running:
        t, r, terminated, _, available, go, _, here = run.step(s, a)
        rt = rowS + t
        avail = None if available is None else available.T
        # every run with steps left picks its next action now: a stepping run its A', a
        # resetting one the first action of its new episode (the single learner's order)
        a_next = greedy(QT.take(rt, axis=1), t, avail, _eps(sched, run.t), go | run.live)
        target = np.where(terminated, r, r + g * flat.take(a_next * NS + rt))
        q = flat.take(here)
        flat[here] = np.where(go, q + lr.take(run.count) * (target - q), q)
        if run.callback is not None:
            run.report(read, go)
        s, a = t, a_next
    run.report(read, None)
    return run.results("sarsa", Q=_runs(QT, run.n, run.S))


def _q_learning(
    run: _Lockstep,
    *,
    alpha: float,
    alpha_decay: float,
    epsilon: float,
    epsilon_final: float | None,
    epsilon_decay_steps: int | None,
    kappa: float | None,
) -> list[TabularResult]:
    sched = _Schedule(alpha, alpha_decay, epsilon, epsilon_final, epsilon_decay_steps)
    if kappa is not None:
        kappa = check_range("kappa", kappa, 0.0, math.inf)
    g, NS, rowS, VT = run.gamma, run.NS, run.rowS, run.VT
    QT = np.zeros((run.A, NS))
    flat = QT.reshape(-1)
    lr = _step_sizes(sched, run.budget)
    greedy = _chooser(run)

    def f(rs: NDArray[np.int64]) -> NDArray[np.float64]:  # Géron's f(Q, N), or Q
        if kappa is None:
            return QT.take(rs, axis=1)
        return QT.take(rs, axis=1) + kappa / (1.0 + VT.take(rs, axis=1))

    def read(i: int) -> Learned:
        return _learned(run.table(QT, i), None, None)

    run.report(read, None)
    s, available = run.reset()
    rs = rowS + s
    choosing = run.live.copy()  # the runs that pick an action before the next step
    while run.running:
        avail = None if available is None else available.T
        a = greedy(f(rs), s, avail, _eps(sched, run.t), choosing)
        t, r, terminated, _, available, go, _, here = run.step(s, a)
        rt = rowS + t
        best = f(rt)
        if available is not None:
            best = np.where(available.T, best, -np.inf)
        target = np.where(terminated, r, r + g * best.max(axis=0))
        q = flat.take(here)
        flat[here] = np.where(go, q + lr.take(run.count) * (target - q), q)
        if run.callback is not None:
            run.report(read, go)
        choosing = ~run.ended if run.all_live else run.live & ~run.ended
        s, rs = t, rt
    run.report(read, None)
    return run.results("q-learning" if kappa is None else "q-learning-f", Q=_runs(QT, run.n, run.S))


# ---------------------------------------------------------------------------- TD prediction
def _n_step_td(
    run: _Lockstep,
    policy: Any,
    *,
    n: int,
    alpha: float,
    alpha_decay: float,
    algo: str,
) -> list[TabularResult]:
    n = _positive("n", n)
    pi = _policy(run, policy)
    lr = _Schedule(alpha, alpha_decay, 0.0, None, None)
    g, N, S = run.gamma, run.n, run.S
    cum, total = _sampling_rows(pi)
    V = np.zeros((N, S))
    flat = V.reshape(-1)
    updates = np.zeros(N * S, np.int64)
    base = run.rows * S
    # the window of each run: its last n (S_τ, R_τ+1) in a ring, entry τ at τ mod n
    ring_s = np.zeros((N, n), np.int64)
    ring_r = np.zeros((N, n))
    length = np.zeros(N, np.int64)  # steps of the current episode
    waiting = np.zeros(N, np.int64)  # entries of the window not yet updated
    rows = run.rows

    def backup(x: NDArray, G: NDArray, which: NDArray[np.bool_]) -> None:
        idx = base + x
        step = lr.step_size(updates[idx])
        flat[idx] += np.where(which, step * (G - flat[idx]), 0.0)
        updates[idx] += which

    def read(i: int) -> Learned:
        return _learned(None, V[i], pi)

    run.report(read, None)
    s, _ = run.reset()
    while run.running:
        a = _sample_rows(run, cum, total, s)
        t, r, terminated, _, _, go, end, _ = run.step(s, a)
        slot = length % n
        ring_s[rows, slot] = np.where(go, s, ring_s[rows, slot])
        ring_r[rows, slot] = np.where(go, r, ring_r[rows, slot])
        length += go
        waiting = np.minimum(waiting + go, n)
        tail = np.where(terminated, 0.0, flat[base + t])
        full = go & (waiting == n) & ~end
        if full.any():  # one update: the oldest entry, with the n-step return
            G = tail
            for k in range(n - 1, -1, -1):
                G = ring_r[rows, (length - n + k) % n] + g * G
            backup(ring_s[rows, (length - n) % n], G, full)
            waiting -= full
        if end.any():  # the episode is over: every waiting entry, oldest first
            Gs = [tail]
            for k in range(n - 1, -1, -1):
                has = end & (k < waiting)
                G = ring_r[rows, (length - waiting + k) % n] + g * Gs[-1]
                Gs.append(np.where(has, G, Gs[-1]))
            for k in range(n):
                has = end & (k < waiting)
                if not has.any():
                    break
                backup(ring_s[rows, (length - waiting + k) % n], Gs[n - k], has)
            waiting[end] = 0
            length[end] = 0
        run.report(read, go)
        s = t
    run.report(read, None)
    return run.results(algo, V=V, policy=pi)


def _sampling_rows(pi: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """``np.cumsum(pi[s])`` and ``pi[s].sum()`` of every state, computed as ``_Run.sample``
    computes them for one row (so equal to the last bit)."""
    cum = np.array([np.cumsum(row) for row in pi])
    total = np.array([row.sum() for row in pi])
    return cum, total


def _sample_rows(run: _Lockstep, cum: NDArray, total: NDArray, s: NDArray) -> NDArray:
    """Each run's action in its state ``s[i]`` under the fixed policy of
    :func:`_sampling_rows`: one uniform per run that steps, as ``_Run.sample`` draws it."""
    u = run.draws.random(run.live & ~run.ended)
    return (cum[s] <= (u * total[s])[:, None]).sum(axis=1)


# ---------------------------------------------------------------------------- Monte Carlo
class _Episodes:
    """One episode buffer per run: its keys (states or state-action pairs) and rewards."""

    def __init__(self, n: int, cap: int) -> None:
        self.s = np.zeros((n, cap), np.int64)
        self.a = np.zeros((n, cap), np.int64)
        self.r = np.zeros((n, cap))
        self.length = np.zeros(n, np.int64)
        self.rows = np.arange(n)

    def add(self, s: NDArray, a: NDArray, r: NDArray, go: NDArray[np.bool_]) -> None:
        if self.length.max() >= self.s.shape[1]:
            self.s, self.a, self.r = (np.concatenate([x, np.zeros_like(x)], axis=1)
                                      for x in (self.s, self.a, self.r))  # fmt: skip
        at = self.length
        self.s[self.rows, at] = s
        self.a[self.rows, at] = a
        self.r[self.rows, at] = r
        self.length = at + go

    def take(self, i: int) -> tuple[list, list, list]:
        k = int(self.length[i])
        self.length[i] = 0
        return self.s[i, :k].tolist(), self.a[i, :k].tolist(), self.r[i, :k].tolist()


def _mc_prediction(
    run: _Lockstep,
    policy: Any,
    *,
    first_visit: bool,
    alpha: float | None,
    tail_tol: float,
) -> list[TabularResult]:
    first_visit = check_bool("first_visit", first_visit)
    pi = _policy(run, policy)
    if alpha is not None:
        alpha = check_range("alpha", alpha, 0.0, 1.0, open_low=True)
    tail_tol = check_range("tail_tol", tail_tol, 0.0, 1.0, open_low=True)
    cum, total = _sampling_rows(pi)
    V, counts = np.zeros((run.n, run.S)), np.zeros((run.n, run.S))
    episodes = _Episodes(run.n, _episode_cap(run))

    def read(i: int) -> Learned:
        return _learned(None, V[i], pi)

    run.report(read, None)
    s, _ = run.reset()
    while run.running:
        a = _sample_rows(run, cum, total, s)
        t, r, terminated, truncated, _, go, end, _ = run.step(s, a)
        episodes.add(s, a, r, go)
        run.report(read, go)  # before this step's episode is backed up, as the single run
        for i in np.flatnonzero(end):
            states, _, rewards = episodes.take(i)
            cut = bool(truncated[i] and not terminated[i])
            usable = _usable(run.gamma, tail_tol, len(states), cut)
            _mc_backup(V[i], counts[i], states, rewards, run.gamma, usable, first_visit, alpha)
        s = t
    run.report(read, None)
    return run.results("mc" if first_visit else "mc-every-visit", V=V, policy=pi)


def _mc_control(
    run: _Lockstep,
    *,
    exploring_starts: bool,
    epsilon: float,
    first_visit: bool,
    tail_tol: float,
) -> list[TabularResult]:
    exploring_starts, epsilon, first_visit, tail_tol = _mc_control_settings(
        exploring_starts, epsilon, first_visit, tail_tol
    )
    QT, CT = np.zeros((run.A, run.NS)), np.zeros((run.A, run.NS))  # Q and its counts
    episodes = _Episodes(run.n, _episode_cap(run))
    rowS = run.rowS
    everyone = np.ones(run.n, bool)
    greedy = _chooser(run)

    def read(i: int) -> Learned:
        return _learned(run.table(QT, i), None, None)

    def pick(t: NDArray, available: NDArray | None, live: NDArray[np.bool_]) -> NDArray:
        avail = None if available is None else available.T
        return greedy(QT.take(rowS + t, axis=1), t, avail, epsilon, live)

    run.report(read, None)
    if exploring_starts:
        starts = np.flatnonzero(~run.model.terminal)
        n_starts = np.full(run.n, starts.size, np.uint64)
        first = starts[run.draws.below(n_starts, everyone & (n_starts > 1))]
        s, available = run.reset(first)
        a = _random_action(run, available, everyone)
    else:
        s, available = run.reset()
        a = pick(s, available, everyone)
    while run.running:
        t, r, terminated, truncated, available, go, end, _ = run.step(s, a)
        episodes.add(s, a, r, go)
        run.report(read, go)
        for i in np.flatnonzero(end):
            states, actions, rewards = episodes.take(i)
            pairs = list(zip(states, actions, strict=True))
            cut = bool(truncated[i] and not terminated[i])
            usable = _usable(run.gamma, tail_tol, len(pairs), cut)
            Q, N = run.table(QT, i), run.table(CT, i)  # views: the backup writes into QT
            _mc_backup(Q, N, pairs, rewards, run.gamma, usable, first_visit, None, average=False)
        new = end & run.live  # runs that start an episode (the rest go on or are done)
        go_on = go & ~end
        if exploring_starts:
            a = pick(t, available, go_on)
            if new.any():  # restarted now, in a state drawn as the single run draws it
                start = starts[run.draws.below(n_starts, new & (n_starts > 1))]
                t, available_new = run.restart(new, start)
                if available is not None:
                    available = np.where(new[:, None], available_new, available)
                a = np.where(new, _random_action(run, available, new), a)
        else:
            # a run whose episode ended resets on the next env step: it picks then
            a = pick(t, available, go_on | (run.live & ~go))
        s = t
    run.report(read, None)
    return run.results("mc-es" if exploring_starts else "mc-control", Q=_runs(QT, run.n, run.S))


def _random_action(
    run: _Lockstep, available: NDArray[np.bool_] | None, live: NDArray[np.bool_]
) -> NDArray[np.int64]:
    """``_Run.random_action`` of the runs in ``live``."""
    cand = np.ones((run.n, run.A), bool) if available is None else available
    return run.draws.choose(cand, live)


def _episode_cap(run: _Lockstep) -> int:
    limit = run.envs.max_episode_steps
    return min(run.budget, limit if limit is not None else 1024) + 1


# ---------------------------------------------------------------------------- entry points
def _bind(algo: str, steps: int, hyperparams: dict[str, Any]) -> dict[str, Any]:
    """``hyperparams`` bound to the single learner's signature, its defaults filled in."""
    if algo not in BATCHED:
        raise ValueError(f"algo must be one of {list(BATCHED)} to run batched, got {algo!r}")
    single, fixed = BATCHED[algo]
    named = (set(hyperparams) & set(fixed)) - {"kappa"}  # the name sets these
    if named:
        raise TypeError(f"{algo} sets {sorted(named)} itself; leave {sorted(named)} out")
    given = {**fixed, **hyperparams}
    try:
        bound = inspect.signature(single).bind(None, steps=steps, rng=None, **given)
    except TypeError as exc:
        raise TypeError(f"{algo}: {exc}") from None
    bound.apply_defaults()
    kwargs = dict(bound.arguments)
    for k in ("env", "steps", "rng", "gamma", "callback", "eval_freq", "_algo"):
        kwargs.pop(k, None)
    return kwargs


#: How a batch runs: ``"auto"`` (a numba kernel where numba is installed and the learner
#: has one, else lockstep), ``"numba"`` (a kernel, or an error) or ``"numpy"`` (lockstep).
ENGINES = ("auto", "numba", "numpy")


def _engine(engine: str, algo: str) -> str:
    """The engine ``engine`` resolves to for ``algo``: ``"numba"`` or ``"numpy"``."""
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {list(ENGINES)}, got {engine!r}")
    if engine == "numpy":
        return "numpy"
    if engine == "numba":
        if algo not in KERNELS:
            raise ValueError(
                f"engine='numba': {algo} has no kernel; the kernels are {list(KERNELS)} "
                "(engine='auto' runs the others in lockstep)"
            )
        if not have_numba():
            raise ModuleNotFoundError(
                "engine='numba' needs numba: pip install 'rlbasics[baselines]' (or engine='numpy')"
            )
        return "numba"
    return "numba" if algo in KERNELS and have_numba() else "numpy"


def batched_learn(
    env_id: str,
    algo: str,
    seeds: Sequence[int],
    *,
    steps: int,
    gamma: float | None = None,
    callback: BatchedCallback | None = None,
    eval_freq: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    engine: str = "auto",
    **hyperparams: Any,
) -> list[TabularResult]:
    """``LEARNERS[algo](gym.make(env_id, **env_kwargs), steps=steps,
    rng=np.random.default_rng(seed), ...)`` for every seed, in one pass: one result per seed,
    in order, equal to the single run's.

    Args:
        env_id: an RLBasics tabular env (one with a native vector env).
        algo: a key of :data:`BATCHED` (every tabular learner but ``afterstate-td``).
        seeds: the seeds, each as ``compare --seed`` takes it.
        steps, gamma, eval_freq, hyperparams: as the single learner takes them.
        callback: called with (index of the seed, steps, :class:`Learned`) where the single
            learner's callback would be called with (steps, :class:`Learned`).
        env_kwargs: what the envs are made with.
        engine: one of :data:`ENGINES`: the same results either way (tested), the kernels
            (:mod:`baselines.kernels`) 10–100× faster at 64 seeds.
    """
    kwargs = _bind(algo, steps, hyperparams)
    if _engine(engine, algo) == "numba":
        seeds = _check_seeds(seeds)
        budget = _positive("steps", steps)
        every = budget if eval_freq is None else _positive("eval_freq", eval_freq)
        env = gym.make(env_id, **(env_kwargs or {}))
        S, A = int(env.observation_space.n), int(env.action_space.n)
        env.close()
        check_size(  # the results hold a Q and a visits table per seed
            f"{len(seeds):,} seeds on {env_id}",
            2 * 8 * len(seeds) * S * A,
            MAX_BATCH_BYTES,
            way_past="run fewer seeds at once",
        )
        return kernel_learn(
            env_id, algo, seeds, steps=budget, gamma=gamma, callback=callback,
            eval_freq=every, env_kwargs=env_kwargs, **kwargs,
        )  # fmt: skip
    run = _Lockstep(env_id, seeds, steps, gamma, callback, eval_freq, env_kwargs)
    try:
        if algo in ("sarsa",):
            return _sarsa(run, **kwargs)
        if algo in ("q-learning", "q-learning-f"):
            return _q_learning(run, **kwargs)
        if algo in ("td0", "n-step-td"):
            n = kwargs.pop("n", 1)
            return _n_step_td(run, kwargs.pop("policy"), n=n, algo=algo, **kwargs)
        if algo in ("mc", "mc-every-visit"):
            return _mc_prediction(run, kwargs.pop("policy"), **kwargs)
        return _mc_control(run, **kwargs)
    finally:
        run.close()


def batched_runs(
    env_id: str,
    algo: str,
    seeds: Sequence[int],
    *,
    timesteps: int | None = None,
    hyperparams: dict[str, Any] | None = None,
    eval_freq: int | None = None,
    tasks: int | None = None,
    gamma: float | None = None,
    env_kwargs: dict[str, Any] | None = None,
    progress: Callable[[int, int], None] | None = None,
    engine: str = "auto",
) -> list[Any]:
    """``[compare(env_id, algo=algo, seed=s, timesteps=..., ...) for s in seeds]`` in one
    pass: one :class:`~baselines.comparison.Comparison` per seed, equal to compare's (its
    ``wall_seconds`` is the batch's, shared out evenly). ``progress(steps, budget)`` is
    called at each exact evaluation with the most steps any seed has taken (a bar's hook:
    ``rlbasics compare --seeds``)."""
    from baselines.plan import plan_run
    from baselines.training import TrainingRun, _result
    from baselines.truth import curve_row, truth_for

    plan = plan_run(
        env_id,
        algo=algo,
        timesteps=timesteps,
        hyperparams=hyperparams,
        eval_freq=eval_freq,
        tasks=tasks,
        gamma=gamma,
        env_kwargs=env_kwargs,
    )
    seeds = _check_seeds(seeds)
    start = time.perf_counter()
    env = gym.make(plan.env_id, **plan.env_kwargs)
    try:
        truth = truth_for(env, gamma=plan.gamma)
    finally:
        env.close()
    entry = {k: v for k, v in plan.entry.items() if k != "n_timesteps"}
    histories: list[list[dict[str, Any]]] = [[] for _ in seeds]
    last: list[Any] = [None] * len(seeds)

    def evaluate(i: int, step: int, learned: Learned) -> None:
        judgement = truth.judge(learned)
        history = histories[i]
        if history and history[-1]["timesteps"] == step:
            history.pop()
        history.append(curve_row(truth, judgement, step))
        last[i] = judgement
        if progress is not None:
            progress(step, plan.budget)

    agents = batched_learn(
        plan.env_id,
        algo,
        seeds,
        steps=plan.budget,
        gamma=truth.gamma,
        callback=evaluate,
        eval_freq=plan.eval_freq,
        env_kwargs=plan.env_kwargs,
        engine=engine,
        **entry,
    )
    share = (time.perf_counter() - start) / len(seeds)
    out = []
    for i, (seed, agent) in enumerate(zip(seeds, agents, strict=True)):
        run = TrainingRun(plan.env_id, algo, plan.budget, seed, plan.entry, plan.eval_freq,
                          False, 0, None, plan.env_kwargs)  # fmt: skip
        result = _result(
            run,
            truth,
            judgement=last[i],
            curve=histories[i],
            timesteps_trained=agent.steps,
            started=time.perf_counter() - share,
            report=truth.report(last[i]),
        )
        out.append(result)
    return out

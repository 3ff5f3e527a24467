"""Compiled tabular control: Q-learning (with Géron's exploration function), SARSA, Monte
Carlo control and Monte Carlo ES as numba kernels, one seed at a time, each equal bit for bit
to its single learner.

:func:`baselines.batched.batched_learn` runs these when numba is installed (it comes with
the ``baselines`` extra) and the learner has a kernel (:data:`KERNELS`); otherwise the seeds
run in lockstep on the vector env. A kernel replays what the single learner does, in its order:

* the learner's draws come from the same ``np.random.Generator`` (numba implements numpy's
  ``random()`` and ``integers(0, n)`` on the generator's own bit generator, so the numbers
  are numpy's and the generator's state moves as numpy's would); the env's seed is the
  learner's first ``integers(2**63)``, drawn here in Python;
* the env's draws come from a generator seeded as ``Env.reset(seed=...)`` seeds
  ``np_random``, and sample the env's own :class:`~rl_envs.envs.sampling.SamplingTables`
  (the single env's step: one ``random()`` per reset and per step, the successor the
  number of cumulative probabilities ``<= u``); the registration's time limit truncates;
* the updates are the same floating-point operations in the same order.

A kernel stops at every evaluation step so the callback sees the tables the single learner
would show it (tests/test_batched.py checks tables, visits, steps, episodes and every
callback snapshot on every tabular env against the single learners).
"""

from __future__ import annotations

import functools
import importlib.util
import math
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from baselines.tabular import TabularResult, _learned, _mc_control_settings, _Schedule
from rl_envs.checks import check_gamma
from rl_envs.envs.base import TabularEnv, check_range

__all__ = ["KERNELS", "have_numba", "kernel_learn"]

#: The learners with a kernel, by ``compare``'s name.
KERNELS = ("q-learning", "q-learning-f", "sarsa", "mc-control", "mc-es")

# where both kernels' saved loop states (``st``, see kernels_jit) keep the steps taken and
# the episodes ended; the MC kernel's last entry says the run is over
_T, _EPISODES, _MC_DONE = 4, 5, 9


def have_numba() -> bool:
    """Whether numba can be imported (without importing it)."""
    return importlib.util.find_spec("numba") is not None


@functools.cache
def _compiled(name: str) -> Callable[..., Any]:
    """A kernel of :mod:`baselines.kernels_jit` (numba is imported there, on first use)."""
    from baselines import kernels_jit

    return getattr(kernels_jit, name)


def _tables(env_id: str, env_kwargs: dict[str, Any] | None) -> tuple[TabularEnv, int, float]:
    env = gym.make(env_id, **(env_kwargs or {}))
    base = env.unwrapped
    if not isinstance(base, TabularEnv):
        raise TypeError(f"the kernels need an RLBasics tabular env, got {type(base).__name__}")
    limit = env.spec.max_episode_steps if env.spec is not None else None
    env.close()
    return base, 0 if limit is None else int(limit), base.gamma


def kernel_learn(
    env_id: str,
    algo: str,
    seeds: Sequence[int],
    *,
    steps: int,
    gamma: float | None,
    callback: Callable[[int, int, Any], None] | None,
    eval_freq: int | None,
    env_kwargs: dict[str, Any] | None,
    **kwargs: Any,
) -> list[TabularResult]:
    """What :func:`~baselines.batched.batched_learn` returns for a learner of
    :data:`KERNELS` (its arguments already checked and bound there: ``kwargs`` are the
    single learner's own)."""
    if algo not in KERNELS:
        raise ValueError(f"algo must be one of {list(KERNELS)} to run as a kernel, got {algo!r}")
    if algo in ("mc-control", "mc-es"):
        return _mc_learn(
            env_id, algo, seeds, steps, gamma, callback, eval_freq, env_kwargs, **kwargs
        )
    return _td_learn(env_id, algo, seeds, steps, gamma, callback, eval_freq, env_kwargs, **kwargs)


def _td_learn(
    env_id: str,
    algo: str,
    seeds: Sequence[int],
    steps: int,
    gamma: float | None,
    callback: Callable[[int, int, Any], None] | None,
    eval_freq: int | None,
    env_kwargs: dict[str, Any] | None,
    *,
    alpha: float,
    alpha_decay: float,
    epsilon: float,
    epsilon_final: float | None,
    epsilon_decay_steps: int | None,
    kappa: float | None = None,
) -> list[TabularResult]:
    sched = _Schedule(alpha, alpha_decay, epsilon, epsilon_final, epsilon_decay_steps)
    if kappa is not None:
        kappa = check_range("kappa", kappa, 0.0, math.inf)
    base, max_steps, env_gamma = _tables(env_id, env_kwargs)
    g = check_gamma(env_gamma if gamma is None else gamma)
    tb = base.tables
    S, A = tb.cdf.shape[:2]
    every = steps if eval_freq is None else eval_freq
    kernel = _compiled("td_control")
    out = []
    for i, seed in enumerate(seeds):
        rng = np.random.default_rng(seed)
        Q = np.zeros((S, A))
        N = np.zeros((S, A), np.int64)
        if callback is not None:
            callback(i, 0, _learned(Q, None, None))
        env_rng = np.random.default_rng(int(rng.integers(2**63)))  # Env.reset(seed=...)
        st = np.array([1, 0, 0, 0, 0, 0], np.int64)
        while st[_T] < steps:
            stop = min(steps, (int(st[_T]) // every + 1) * every)
            kernel(
                algo == "sarsa", tb.cdf, tb.next_state, tb.reward, tb.terminal,
                tb.action_mask, tb.init_cdf, tb.init_states, max_steps, g, sched.alpha,
                sched.alpha_decay, sched.epsilon, sched.epsilon_final, float(sched.decay_steps),
                -1.0 if kappa is None else kappa, steps, stop, rng, env_rng, Q, N, st,
            )  # fmt: skip
            if callback is not None and st[_T] % every == 0:
                callback(i, int(st[_T]), _learned(Q, None, None))
        if callback is not None:
            callback(i, int(st[_T]), _learned(Q, None, None))
        name = "q-learning-f" if kappa is not None else algo
        out.append(TabularResult(name, Q, None, None, N, int(st[_T]), int(st[_EPISODES])))
    return out


def _mc_learn(
    env_id: str,
    algo: str,
    seeds: Sequence[int],
    steps: int,
    gamma: float | None,
    callback: Callable[[int, int, Any], None] | None,
    eval_freq: int | None,
    env_kwargs: dict[str, Any] | None,
    *,
    exploring_starts: bool,
    epsilon: float,
    first_visit: bool,
    tail_tol: float,
) -> list[TabularResult]:
    """Monte Carlo control (``mc_control``) and Monte Carlo ES, as kernels."""
    exploring_starts, epsilon, first_visit, tail_tol = _mc_control_settings(
        exploring_starts, epsilon, first_visit, tail_tol
    )
    base, max_steps, env_gamma = _tables(env_id, env_kwargs)
    g = check_gamma(env_gamma if gamma is None else gamma)
    # _usable's cases: 0 every step usable, 1 none of a cut episode (γ = 1), 2 all but
    # the last `missing` - 1 steps
    tail_mode = 1 if g == 1.0 else 0 if g == 0.0 else 2
    missing = math.ceil(math.log(tail_tol) / math.log(g)) if tail_mode == 2 else 0
    tb = base.tables
    S, A = tb.cdf.shape[:2]
    starts = np.flatnonzero(~base.model.terminal)
    cap = steps if max_steps == 0 else min(steps, max_steps)  # the longest episode
    every = steps if eval_freq is None else eval_freq
    kernel = _compiled("mc_control")
    out = []
    for i, seed in enumerate(seeds):
        rng = np.random.default_rng(seed)
        Q, counts = np.zeros((S, A)), np.zeros((S, A))
        visits = np.zeros((S, A), np.int64)
        if callback is not None:
            callback(i, 0, _learned(Q, None, None))
        given = int(starts[rng.integers(starts.size)]) if exploring_starts else -1
        env_rng = np.random.default_rng(int(rng.integers(2**63)))  # Env.reset(seed=...)
        ep_s, ep_a = np.zeros(cap, np.int64), np.zeros(cap, np.int64)
        ep_r, first = np.zeros(cap), np.full((S, A), -1, np.int64)
        st = np.array([0, 0, 0, 0, 0, 0, 0, 0, given, 0], np.int64)
        while not st[_MC_DONE]:
            taken = int(st[_T])
            stop = min(steps, (taken // every + 1) * every)
            kernel(
                exploring_starts, tb.cdf, tb.next_state, tb.reward, tb.terminal,
                tb.action_mask, tb.init_cdf, tb.init_states, starts, max_steps, g, epsilon,
                first_visit, tail_mode, missing, steps, stop, rng, env_rng, Q, counts, visits,
                ep_s, ep_a, ep_r, first, st,
            )  # fmt: skip
            if callback is not None and st[_T] > taken and st[_T] % every == 0:
                callback(i, int(st[_T]), _learned(Q, None, None))
        if callback is not None:
            callback(i, int(st[_T]), _learned(Q, None, None))
        out.append(TabularResult(algo, Q, None, None, visits, int(st[_T]), int(st[_EPISODES])))
    return out

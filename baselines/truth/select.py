"""Which truth judges an env: the kind of system, decided once, and the public judge."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike

from baselines.truth.bandit import BanditTaskTruth
from baselines.truth.core import Learned, Truth
from baselines.truth.lq import LQTruth
from baselines.truth.rollout import RolloutTruth
from baselines.truth.tabular import TabularTruth, is_toy_text
from rl_envs.envs.bandit import KArmedBanditEnv
from rl_envs.envs.base import TabularEnv
from rl_envs.envs.linear_quadratic import LinearQuadraticEnv
from rl_envs.solvers import policy_matrix

#: The truth of each kind of system, by :attr:`Truth.kind`; ``"rollout"`` judges a learner on
#: an env without an exact model by seeded evaluation episodes (``compare --algo reinforce``
#: on CartPole): :func:`kind_of` never returns it, the planner chooses it.
TRUTHS: dict[str, type[Truth]] = {
    t.kind: t for t in (TabularTruth, BanditTaskTruth, LQTruth, RolloutTruth)
}


def kind_of(env: Any) -> str | None:
    """Which kind of system ``env`` (wrapped or not) is, by :data:`TRUTHS`' keys: an RLBasics
    tabular env or a gymnasium toy_text env is ``"tabular"``, the k-armed bandit
    ``"bandit"``, the LQ system ``"lq"``; None if it has no exact truth. The one place the
    kind is decided."""
    base = getattr(env, "unwrapped", env)
    if isinstance(base, TabularEnv) or is_toy_text(base):
        return "tabular"
    if isinstance(base, KArmedBanditEnv):
        return "bandit"
    if isinstance(base, LinearQuadraticEnv):
        return "lq"
    return None


def truth_for(env: Any, gamma: float | None = None) -> Truth:
    """The exact truth of an env (one class per kind of system, :data:`TRUTHS`). A bandit's
    truth is that of its current task; :func:`~baselines.compare.compare` draws several
    tasks and judges each. ``gamma`` (tabular envs only): the discount, default the env's
    textbook one (required for a gymnasium toy_text env)."""
    base = getattr(env, "unwrapped", env)
    kind = kind_of(base)
    if kind is not None and TRUTHS[kind].gamma_fixed and gamma is not None:
        raise ValueError(f"gamma is fixed for {type(base).__name__} (γ = {base.gamma})")
    if kind == "bandit":
        return BanditTaskTruth(base.q_star, gamma=base.gamma)
    if kind == "lq":
        return LQTruth.from_env(env)
    return TabularTruth.from_env(env, gamma=gamma)


def judge(
    env: Any,
    *,
    Q: ArrayLike | None = None,
    V: ArrayLike | None = None,
    probs: ArrayLike | None = None,
    evaluates: ArrayLike | None = None,
    gamma: float | None = None,
) -> dict[str, Any]:
    """Judge your own learner's tables exactly: the metrics ``rlbasics compare --json``
    reports, with the verdict ``reached_optimum`` (a bool) among them.

        from baselines import judge
        judge("RLBasics/GridWorld-v0", Q=my_q_table)["normalized_score"]

    Args:
        env: an env id (``"RLBasics/GridWorld-v0"``) or an env (wrapped or not). A bandit
            is judged on its current task (``env.unwrapped.q_star``): pass the env you
            trained on, or one made with ``q_star=[...]``. A gymnasium toy_text env
            (``"FrozenLake-v1"``) is judged on the exact model of its ``P`` table, under
            the ``gamma`` you give.
        Q: ``(S, A)`` action values (bandit: ``(k,)``); the greedy choice is the set of
            actions at the maximum (exact ties), see :func:`~baselines.truth.core.greedy_actions`.
        V: ``(S,)`` state values: with ``Q`` or ``probs`` judged against what they
            estimate (``V*``; the exact value of ``probs``); with ``evaluates``, a
            prediction of that policy's ``v_π``.
        probs: ``(S, A)`` the learner's action distribution (an actor).
        evaluates: ``(S,)`` actions or ``(S, A)`` probabilities: the fixed policy whose
            values ``V`` estimates (prediction learners: TD(0), Monte Carlo).
        gamma: the discount (default: the env's own; required for a toy_text env).

    Raises:
        ValueError: nothing to judge, or arrays of the wrong shape.
        TypeError: a system with no tabular truth (the LQ system is judged from a control
            law: :class:`LQTruth` with :class:`LearnedControl`).
    """
    made = isinstance(env, str)
    env = gym.make(env) if made else env
    try:
        kind = kind_of(env)
        _check_what_is_judged(env.unwrapped, kind, Q, V, probs, evaluates, gamma)
        tabular = kind == "tabular"
        truth = TabularTruth.from_env(env, gamma=gamma) if tabular else truth_for(env)
        if not tabular and np.ptp(truth.q_star) == 0.0:
            raise ValueError(
                "every arm of this bandit has the same true value: nothing to judge (a "
                "bandit made from its id has no task until reset: pass the env you "
                "trained on, or gym.make(id, q_star=[...]))"
            )
        if not tabular and V is not None and probs is None:
            raise ValueError("a bandit's V is judged as the critic of probs; pass probs")
        shape = (truth.model.n_states, truth.model.n_actions) if tabular else (1, truth.q_star.size)
        arrays = {
            name: _shaped(name, value, shape, flat=not tabular)
            for name, value in (("Q", Q), ("V", V), ("probs", probs))
        }
        if evaluates is not None:
            evaluates = policy_matrix(truth.model, evaluates)
        return dict(truth.judge(Learned(**arrays, evaluates=evaluates)).metrics)
    finally:
        if made:
            env.close()


def _check_what_is_judged(
    base: Any,
    kind: str | None,
    Q: ArrayLike | None,
    V: ArrayLike | None,
    probs: ArrayLike | None,
    evaluates: ArrayLike | None,
    gamma: float | None,
) -> None:
    """:func:`judge`'s arguments against the kind of system: something to judge, and
    only what that kind can judge."""
    if kind == "lq":
        raise TypeError(
            "the LQ system is judged from a control law u(x): use "
            "LQTruth.from_env(env).judge(LearnedControl(x, u))"
        )
    if Q is None and probs is None and (V is None or evaluates is None):
        raise ValueError(
            "judge needs Q (action values) or probs (a policy), or V with evaluates (a "
            "prediction of the policy evaluates)"
        )
    if evaluates is not None and (Q is not None or probs is not None):
        raise ValueError("evaluates is for a prediction (V alone); drop Q and probs")
    if kind != "bandit":  # tabular, or no truth at all (truth_for names that)
        return
    if evaluates is not None:
        raise ValueError("evaluates is for tabular envs (a bandit has no state to predict)")
    if gamma is not None:
        raise ValueError(f"gamma is fixed for {type(base).__name__} (γ = {base.gamma})")


def _shaped(
    name: str, value: ArrayLike | None, shape: tuple[int, int], *, flat: bool
) -> np.ndarray | None:
    """``value`` as floats of the shape ``name`` has (``V``: one per state), or a
    ValueError; ``flat``: a bandit's single row may come as ``(k,)``."""
    if value is None:
        return None
    value = np.asarray(value, dtype=float)
    want = shape[:1] if name == "V" else shape
    if value.shape != want and not (flat and value.size == int(np.prod(want))):
        raise ValueError(f"{name} must have shape {want}, got {value.shape}")
    return value

"""Géron's Figure 18-9, generalised: how fast Q-value iteration, Q-learning and DQN approach q*.

Géron plots Q(s0, a0) against iterations for 50 sweeps of Q-value iteration and 10,000
steps of Q-learning on his three-state MDP. Here every curve is the *exact* error
``max |Q̂ − q*|`` over the available state-action pairs (q* from
:func:`~rl_envs.solvers.value_iteration`), so the exact solution is the zero line, and DQN
(Stable-Baselines3, the shipped hyperparameters) is a third curve on the same env.

    rlbasics figure 18-9 --env RLBasics/ThreeStateMDP-v0 --out figures/
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from baselines.tabular import q_learning
from baselines.truth import Learned, TabularTruth, is_toy_text, kind_of
from rl_envs.checks import check_choice, check_gamma, check_int, check_seed
from rl_envs.solvers import action_values


@dataclass(frozen=True)
class ErrorCurve:
    """One learner's exact error: ``x`` (sweeps or env steps) and ``error`` (max |Q̂ − q*|)."""

    label: str
    x: list[int]
    error: list[float]
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ErrorCurves:
    env_id: str
    gamma: float
    Q_star: np.ndarray
    sweeps: ErrorCurve
    learners: list[ErrorCurve]
    env_kwargs: dict[str, Any] = field(default_factory=dict)


def _q_error(truth: TabularTruth, Q: np.ndarray) -> float:
    return float(truth.judge(Learned(Q=Q)).metrics["q_error_max"])


def error_curves(
    env_id: str = "RLBasics/ThreeStateMDP-v0",
    *,
    sweeps: int = 50,
    steps: int = 10_000,
    seed: int = 0,
    dqn: bool = True,
    dqn_steps: int | None = None,
    points: int = 100,
    gamma: float | None = None,
    env_kwargs: dict[str, Any] | None = None,
) -> ErrorCurves:
    """The three curves on ``env_id``.

    Q-learning runs as Géron's does: a purely random exploration policy (ε = 1), step size
    0.05 decaying with decay 0.005 (here per visit of the pair; Géron decays per step), for
    ``steps`` steps. DQN trains through :func:`~baselines.compare.compare` for ``dqn_steps``
    (default: the shipped budget) and its curve is that run's exact ``q_error_max``.
    ``gamma``: the discount (default: the env's textbook one; required for a gymnasium
    toy_text env such as ``FrozenLake-v1``, whose exact model is read off its ``P`` table).
    ``env_kwargs``: what the env (and DQN's) is made with, e.g. your own ``desc``.
    """
    from baselines.plan import make_env, plan_run, resolve_env_id

    env_id = resolve_env_id(env_id)
    sweeps, steps = check_int("sweeps", sweeps, low=1), check_int("steps", steps, low=1)
    seed, points = check_seed("seed", seed), check_int("points", points, low=1)
    dqn = check_choice("dqn", dqn, (True, False))
    gamma = None if gamma is None else check_gamma(gamma)
    env = make_env(env_id, env_kwargs)  # a bad keyword argument: "env_kwargs: ..."
    env_kwargs = dict(env_kwargs or {})
    if kind_of(env) != "tabular":
        env.close()
        raise ValueError(
            f"figure 18-9 needs a tabular env (an RLBasics one, or a gymnasium toy_text env "
            f"such as FrozenLake-v1 with a gamma); {env_id} is a {type(env.unwrapped).__name__}"
        )
    if is_toy_text(env) and gamma is None:
        env.close()
        raise ValueError(f"{env_id} has no textbook gamma: give one (--gamma G, gamma=G)")
    truth = TabularTruth.from_env(env, gamma=gamma)
    if dqn:  # DQN's settings too, before anything runs
        plan_run(env_id, algo="dqn", timesteps=dqn_steps, gamma=gamma, env_kwargs=env_kwargs)
    Q_star = truth.solution.Q
    Q = np.where(np.isfinite(Q_star), 0.0, -np.inf)  # Géron's Q_0
    sweep_err = [_q_error(truth, Q)]
    for _ in range(sweeps):  # Equation 18-3, one sweep: Q <- r + γ P max_a' Q
        Q = action_values(truth.model, Q.max(axis=1), gamma=truth.gamma)
        sweep_err.append(_q_error(truth, Q))
    sweeps_curve = ErrorCurve("Q-value iteration (exact model)", list(range(sweeps + 1)), sweep_err)

    xs: list[int] = []
    errs: list[float] = []

    def record(t: int, learned: Learned) -> None:
        xs.append(t)
        errs.append(_q_error(truth, learned.Q))

    params = {"epsilon": 1.0, "alpha": 0.05, "alpha_decay": 0.005}
    q_learning(
        env,
        steps=steps,
        rng=np.random.default_rng(seed),
        gamma=truth.gamma,
        callback=record,
        eval_freq=max(1, steps // points),
        **params,
    )
    learners = [ErrorCurve("Q-learning (Géron's settings)", xs, errs, params)]
    if dqn:
        from baselines.compare import compare

        result = compare(
            env_id, algo="dqn", timesteps=dqn_steps, seed=seed, gamma=gamma, env_kwargs=env_kwargs
        )
        learners.append(
            ErrorCurve(
                "DQN (SB3, shipped hyperparameters)",
                [row["timesteps"] for row in result.curve],
                [row["q_error_max"] for row in result.curve],
                result.hyperparams,
            )
        )
    env.close()
    return ErrorCurves(env_id, truth.gamma, Q_star, sweeps_curve, learners, env_kwargs)

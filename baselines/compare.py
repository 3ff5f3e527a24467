"""``compare``: train a learner on an RLBasics env and hold what it learned against the truth.

    from baselines import compare
    result = compare("RLBasics/GridWorld-v0", algo="dqn", seed=0)
    print(result.report)
    result.metrics["policy_agreement"], result.metrics["normalized_score"]

Every number is exact: values of learned policies come from policy evaluation on the
env's model, never from rollouts. The one path: :func:`~baselines.plan.plan_run` checks
and resolves the call, a trainer of :mod:`baselines.training` learns, is judged by the
env's truth (:func:`~baselines.truth.truth_for`) and saves its model, and with ``out`` the
report, the learning curve and the figures its truth names are written here — the only
step above the figures.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym

from baselines.algos import ALGOS, SB3_NAMES, TORCH_NAMES
from baselines.comparison import REQUIRED_KEYS, Comparison
from baselines.files import atomic_write, check_writable, to_json
from baselines.plan import BANDIT_TASKS, RunPlan, hyperparameter_names, plan_run, resolve_env_id
from baselines.tabular import LEARNERS
from baselines.training import (
    TrainingRun,
    bandit_tasks,
    train_bandit,
    train_reinforce,
    train_sb3,
    train_tabular,
)
from baselines.truth import RolloutTruth, Truth, truth_for
from baselines.values import MAX_BUFFER_SIZE, check_sb3_values
from rl_envs.checks import check_seed

__all__ = [
    "ALGOS",
    "BANDIT_TASKS",
    "MAX_BUFFER_SIZE",
    "REQUIRED_KEYS",
    "SB3_NAMES",
    "Comparison",
    "RunPlan",
    "atomic_write",
    "bandit_tasks",
    "check_sb3_values",
    "check_writable",
    "compare",
    "hyperparameter_names",
    "plan_run",
    "resolve_env_id",
    "truth_for",
]


def _write_outputs(result: Comparison, truth: Truth, out: Path) -> None:
    """The report, the figures the run's truth names (:meth:`~baselines.truth.Truth.figures`),
    the learning curve, and ``result.json`` last (its presence marks a finished run); the
    trainer saved the model."""
    from baselines import plots  # matplotlib: only when figures are written

    figures: dict[str, tuple[str, Callable[[Path], None]]] = {
        "values": (
            "values.png",
            lambda p: plots.values_figure(truth, result.judgement, p, plots.run_title(result)),
        ),
        "control": ("control.png", lambda p: plots.control_figure(result, p)),
        "online": ("online.png", lambda p: plots.bandit_online_figure(result, p)),
    }
    atomic_write(out / "report.txt", lambda p: p.write_text(result.report + "\n"))
    for name in truth.figures():
        file, draw = figures[name]
        atomic_write(out / file, draw)
    atomic_write(out / "curve.png", lambda p: plots.curve_figure(result, p))
    text = to_json(result.to_dict(), indent=2)  # NaN and ±inf as null: JSON has neither
    atomic_write(out / "result.json", lambda p: p.write_text(text + "\n"))  # last: complete


def compare(
    env_id: str,
    *,
    algo: str = "dqn",
    timesteps: int | None = None,
    seed: int = 0,
    out: str | Path | None = None,
    hyperparams: str | Path | dict[str, Any] | None = None,
    eval_freq: int | None = None,
    progress_bar: bool = False,
    verbose: int = 0,
    tasks: int | None = None,
    gamma: float | None = None,
    env_kwargs: dict[str, Any] | None = None,
) -> Comparison:
    """Train ``algo`` on ``env_id`` and judge it against the env's exact solution.

    On a bandit (``RLBasics/KArmedBandit-v0``) the agent learns ``tasks`` independent
    tasks, a fresh agent on each fixed task for ``timesteps`` pulls (γ = 0: a pull's value
    is its reward); the metrics are averaged over the tasks, and the pulls it made while
    learning are set beside ε-greedy (ε = 0.1) and UCB (c = 2) on the same tasks.

    Args:
        env_id: a registered id with an exact truth (``rlbasics envs``); for
            ``algo="reinforce"`` any env with Discrete actions: one without an exact model
            (``CartPole-v1``) is judged by the mean returns of 100 seeded evaluation
            episodes (``return_greedy``, ``return_stochastic``; ``return_max`` the most an
            episode earns, where known: its time limit on CartPole).
        algo: one of :data:`ALGOS`.
        timesteps: training budget in environment steps; default the hyperparameter
            file's ``n_timesteps`` (REINFORCE: the most its updates can take; it stops after
            ``n_iterations`` updates or on the first update past the budget).
        seed: seeds the agent and the environments (bandit: the tasks too).
        out: a directory for ``result.json`` (written last), ``report.txt``, ``curve.png``,
            the figures the env's truth names (``values.png`` on grid envs, ``control.png``
            for the LQ system, ``online.png`` for a bandit), the model (``model.zip`` for
            SB3, ``model.npz`` for a tabular learner, ``model.pt`` for REINFORCE's network's
            state dict) and SB3's ``progress.csv`` (bandit:
            the zip and the CSV in ``task-<i>/`` per task); checked for writability first.
            Non-finite metrics are written as null (JSON has no NaN or Infinity).
        hyperparams: an rl-zoo3 YAML file to read the entry from, a dict of overrides
            applied on top of the shipped entry, or ``"defaults"``: SB3's defaults (only γ
            set to the env's) with the shipped entry's budget.
        eval_freq: steps between exact evaluations (default: 1/50 of the budget).
        progress_bar: draw a tqdm bar on stderr.
        verbose: SB3's verbosity (1: its log table on stdout).
        tasks: bandits only: how many tasks (default :data:`BANDIT_TASKS`).
        gamma: the discount the learner trains with and the exact truth uses (default: the
            env's textbook gamma; required for gymnasium's toy_text envs, which have none,
            e.g. ``FrozenLake-v1``); it replaces the hyperparameters' own ``gamma``.
            Bandits and the LQ system have a fixed one.
        env_kwargs: keyword arguments every env of the run is made with
            (``gym.make(env_id, **env_kwargs)``: the learner's, SB3's and the one the
            exact truth is solved on), e.g. ``{"desc": ["S..+", "...-"]}`` for your own
            map; checked by making the env once before anything trains. A bandit's tasks
            are drawn by compare (``q_star`` is refused).
    """
    seed = check_seed("seed", seed)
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
    env_id, entry, budget = plan.env_id, plan.entry, plan.budget
    if out is not None:
        out = check_writable(out)
        # result.json is written last and marks a finished run: never leave a stale one
        (out / "result.json").unlink(missing_ok=True)
    run = TrainingRun(
        env_id, algo, budget, seed, entry, plan.eval_freq, progress_bar, verbose, out,
        plan.env_kwargs,
    )  # fmt: skip
    env = gym.make(env_id, **plan.env_kwargs)
    try:
        if algo in LEARNERS:
            result, truth = train_tabular(run, truth_for(env, gamma=plan.gamma))
        elif algo in TORCH_NAMES and plan.kind == "rollout":
            rollout = RolloutTruth(env_id, entry["gamma"], seed, env_kwargs=plan.env_kwargs)
            result, truth = train_reinforce(run, rollout)
        elif algo in TORCH_NAMES:
            result, truth = train_reinforce(run, truth_for(env, gamma=plan.gamma))
        elif plan.kind == "bandit":
            result, truth = train_bandit(run, env.unwrapped, plan.tasks)
        else:
            result, truth = train_sb3(run, truth_for(env, gamma=plan.gamma))
    finally:
        env.close()
    if out is not None:
        _write_outputs(result, truth, out)
    return result

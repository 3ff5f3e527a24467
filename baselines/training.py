"""The trainers behind ``compare``: an SB3 agent, a tabular learner, or SB3 on bandit tasks,
each judged exactly while it learns, each result built by one function (:func:`_result`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from baselines.comparison import Comparison
from baselines.files import atomic_write
from baselines.tabular import LEARNERS, TabularResult
from baselines.truth import (
    BanditTaskTruth,
    Judgement,
    Learned,
    Truth,
    aggregate,
    curve_row,
    first_optimal,
    mean_curve,
    optimal_since,
    testbed_table,
)
from rl_envs.envs.bandit import KArmedBanditEnv

__all__ = [
    "TrainingRun",
    "bandit_tasks",
    "sb3_training_returns",
    "train_bandit",
    "train_reinforce",
    "train_sb3",
    "train_tabular",
]


@dataclass(frozen=True)
class TrainingRun:
    """What one ``compare`` call asked for, after validation (:class:`~baselines.plan.RunPlan`
    plus the seed and where the outputs go); ``env_kwargs``: what every env of the run is
    made with."""

    env_id: str
    algo: str
    budget: int
    seed: int
    entry: dict[str, Any]
    eval_freq: int
    progress_bar: bool
    verbose: int
    out: Path | None
    env_kwargs: dict[str, Any] = field(default_factory=dict)


def _train_one(
    run: TrainingRun,
    truth: Truth,
    *,
    seed: int,
    log_dir: Path | None,
    bar: Any = None,
    online: bool = False,
    **env_kwargs: Any,
) -> tuple[Any, Any, Any]:
    """Train one agent with the truth callback (and, if ``online``, the callback that
    records every step's reward; None otherwise); its envs are made with the run's
    ``env_kwargs`` and then ``env_kwargs`` (a bandit task's ``q_star``)."""
    from baselines.sb3 import (
        GroundTruthCallback,
        OnlineCallback,
        ProgressCallback,
        make_agent,
        reward_scale,
    )

    scale = reward_scale(run.entry)  # learned values are judged in the env's own units
    agent = make_agent(
        run.algo,
        run.env_id,
        gamma=truth.gamma,
        seed=seed,
        hyperparams=run.entry,
        log_dir=log_dir,
        verbose=run.verbose,
        env_kwargs={**run.env_kwargs, **env_kwargs} or None,
    )
    truth_cb = GroundTruthCallback(truth, eval_freq=run.eval_freq, value_scale=scale)
    online_cb = OnlineCallback(value_scale=scale) if online else None
    callbacks = [truth_cb] if online_cb is None else [truth_cb, online_cb]
    if run.progress_bar:
        callbacks.append(ProgressCallback(run.budget, truth_cb, bar=bar))
    try:
        agent.learn(total_timesteps=run.budget, callback=callbacks)
    finally:
        agent.logger.close()  # SB3 leaves its progress.csv open otherwise
    return agent, truth_cb, online_cb


def _result(
    run: TrainingRun,
    truth: Truth,
    *,
    judgement: Judgement,
    curve: list[dict[str, Any]],
    timesteps_trained: int,
    started: float,
    report: str,
) -> Comparison:
    """The one place a :class:`Comparison` is built: its optimal-since and first-optimal
    steps read off the curve (a row is optimal when its verdict held; a bandit's row, when
    it held on every task)."""
    steps = [r["timesteps"] for r in curve]
    flags = [r["optimal"] == 1 for r in curve]
    return Comparison(
        env_id=run.env_id,
        algo=run.algo,
        timesteps=run.budget,
        seed=run.seed,
        hyperparams=run.entry,
        metrics=judgement.metrics,
        curve=curve,
        steps_to_optimal=optimal_since(steps, flags),
        first_optimal=first_optimal(steps, flags),
        timesteps_trained=int(timesteps_trained),
        wall_seconds=time.perf_counter() - started,
        report=report,
        judgement=judgement,
        gamma=truth.gamma,
        kind=truth.kind,
        env_kwargs=dict(run.env_kwargs),
    )


def train_sb3(run: TrainingRun, truth: Truth) -> tuple[Comparison, Truth]:
    """One SB3 agent, judged exactly every ``eval_freq`` steps (saved as ``model.zip`` in
    ``run.out``)."""
    start = time.perf_counter()
    agent, truth_cb, _ = _train_one(run, truth, seed=run.seed, log_dir=run.out)
    result = _result(
        run,
        truth,
        judgement=truth_cb.last,
        curve=truth_cb.history,
        timesteps_trained=agent.num_timesteps,
        started=start,
        report=truth.report(truth_cb.last),
    )
    if run.out is not None:
        atomic_write(run.out / "model.zip", lambda p: agent.save(p))
    agent.get_env().close()
    return result, truth


def train_tabular(run: TrainingRun, truth: Truth) -> tuple[Comparison, Truth]:
    """One of the lectures' tabular learners, judged exactly every ``eval_freq`` steps (its
    tables saved as ``model.npz`` in ``run.out``)."""
    kwargs = {k: v for k, v in run.entry.items() if k != "n_timesteps"}  # checked by plan_run
    start = time.perf_counter()
    history: list[dict[str, Any]] = []
    last: list[Judgement] = []
    bar = None
    if run.progress_bar:
        from baselines.sb3 import progress_bar

        bar = progress_bar(run.budget, desc=run.algo)

    def evaluate(step: int, learned: Any) -> None:
        judgement = truth.judge(learned)
        row = curve_row(truth, judgement, step)
        if history and history[-1]["timesteps"] == step:
            history.pop()
        history.append(row)
        last[:] = [judgement]
        if bar is not None:
            bar.update(step - bar.n)

    env = gym.make(run.env_id, **run.env_kwargs)
    try:
        agent = LEARNERS[run.algo](
            env,
            steps=run.budget,
            rng=np.random.default_rng(run.seed),
            gamma=truth.gamma,
            callback=evaluate,
            eval_freq=run.eval_freq,
            **kwargs,
        )
    finally:
        env.close()
        if bar is not None:
            bar.close()
    result = _result(
        run,
        truth,
        judgement=last[0],
        curve=history,
        timesteps_trained=agent.steps,
        started=start,
        report=truth.report(last[0]),
    )
    if run.out is not None:
        _save_tables(agent, run.out / "model.npz")
    return result, truth


def train_reinforce(run: TrainingRun, truth: Truth) -> tuple[Comparison, Truth]:
    """Géron's REINFORCE (:mod:`baselines.reinforce`) for ``n_iterations`` updates or
    ``run.budget`` steps, whichever ends first (a run ends on a whole update). On a tabular
    env its policy is judged exactly every ``eval_freq`` steps (at the end of an update),
    like PPO's actor; on an env without a model (``truth.kind == "rollout"``) the curve is
    each update's mean training return, and the trained policy is judged at the end by
    seeded evaluation episodes. The network is saved as ``model.pt`` in ``run.out``."""
    import torch

    from baselines import reinforce

    hp = reinforce.Hyperparams.from_entry(run.entry)  # checked by plan_run
    start = time.perf_counter()
    tabular = truth.kind == "tabular"
    history: list[dict[str, Any]] = []
    last: list[Judgement] = []
    judged = [-1]
    bar = None
    if run.progress_bar:
        from baselines.sb3 import progress_bar

        bar = progress_bar(run.budget, desc=run.algo)

    def learned(policy: reinforce.ReinforcePolicy) -> Learned:
        mask = truth.model.action_mask  # the policy samples the available actions only
        return Learned(probs=policy.probs(np.arange(truth.n_states), mask))

    def evaluate(state: reinforce.ReinforceRun) -> None:
        if tabular and (state.steps - judged[0] >= run.eval_freq or state.iterations == 0):
            judgement = truth.judge(learned(state.policy))
            history.append(curve_row(truth, judgement, state.steps))
            last[:] = [judgement]
            judged[0] = state.steps
        elif not tabular and state.curve:
            history.append({**state.curve[-1], "optimal": None})  # no verdict per update
        if bar is not None:
            bar.update(min(state.steps, run.budget) - bar.n)

    env = gym.make(run.env_id, **run.env_kwargs)
    try:
        trained = reinforce.train_reinforce(
            env, hp, seed=run.seed, budget=run.budget, callback=evaluate
        )
    finally:
        env.close()
    if tabular and judged[0] != trained.steps:  # the trained policy is always judged
        judgement = truth.judge(learned(trained.policy))
        history.append(curve_row(truth, judgement, trained.steps))
        last[:] = [judgement]
    if bar is not None:
        if bar.n < bar.total:  # the updates ran out before the budget: the run is complete
            bar.total = bar.n
            bar.refresh()
        bar.close()
    if not tabular:
        last[:] = [truth.judge(trained.policy)]
    else:
        for key in ("value_error_max", "value_error_mean"):  # an actor without a critic
            last[0].metrics.setdefault(key, None)
    result = _result(
        run,
        truth,
        judgement=last[0],
        curve=history,
        timesteps_trained=trained.steps,
        started=start,
        report=truth.report(last[0]),
    )
    if run.out is not None:
        state = trained.policy.network.state_dict()
        atomic_write(run.out / "model.pt", lambda p: torch.save(state, p))
    return result, truth


def sb3_training_returns(
    algo: str,
    env_id: str,
    steps: int,
    *,
    seed: int,
    gamma: float = 0.99,
    window: int = 10,
    env_kwargs: dict[str, Any] | None = None,
) -> tuple[list[int], list[float]]:
    """An SB3 learner with SB3's defaults (only ``gamma`` set) trained ``steps`` steps on
    ``env_id``, read as REINFORCE's curve is: the mean return of each ``window``
    consecutive training episodes (SB3's Monitor records each), at the step the last of them
    ended, episodes that ended after ``steps`` left out (PPO rounds its budget up to whole
    rollouts). For ``rlbasics figure reinforce``: PPO beside REINFORCE on the same budget."""
    from stable_baselines3.common.callbacks import BaseCallback

    from baselines.sb3 import make_agent

    finished: list[tuple[int, float]] = []

    class Episodes(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    finished.append((self.num_timesteps, float(info["episode"]["r"])))
            return True

    agent = make_agent(
        algo, env_id, gamma=gamma, seed=seed, hyperparams={}, env_kwargs=env_kwargs or None
    )
    try:
        agent.learn(total_timesteps=steps, callback=Episodes())
    finally:
        agent.logger.close()
        agent.get_env().close()
    finished = [(t, r) for t, r in finished if t <= steps]  # PPO rounds up to whole rollouts
    x, y = [], []
    for i in range(window, len(finished) + 1, window):
        x.append(finished[i - 1][0])
        y.append(float(np.mean([r for _, r in finished[i - window : i]])))
    return x, y


def _save_tables(agent: TabularResult, path: Path) -> None:
    arrays = {k: getattr(agent, k) for k in ("Q", "V", "policy", "visits")}
    atomic_write(path, lambda p: np.savez(p, **{k: v for k, v in arrays.items() if v is not None}))


def bandit_tasks(env: KArmedBanditEnv, tasks: int, seed: int) -> np.ndarray:
    """``tasks`` independent q* vectors (tasks, k) from the env's N(q_mean, q_std²); task i
    from ``SeedSequence([seed, i])``, so the tasks of a seed never depend on their count."""
    rows = []
    for i in range(tasks):
        rng = np.random.default_rng(np.random.SeedSequence([seed, i]))
        rows.append(env.q_mean + env.q_std * rng.standard_normal(env.k))
    return np.array(rows)


def train_bandit(
    run: TrainingRun, env: KArmedBanditEnv, tasks: int
) -> tuple[Comparison, BanditTaskTruth]:
    """A fresh SB3 agent on each of ``tasks`` fixed tasks; the metrics aggregated over them,
    the pulls made while learning set beside ε-greedy and UCB on the same tasks."""
    from baselines.bandits import run_testbed
    from baselines.sb3 import progress_bar

    start = time.perf_counter()
    q_star = bandit_tasks(env, tasks, run.seed)
    bar = progress_bar(tasks * run.budget, desc=f"{tasks} tasks") if run.progress_bar else None
    judgements, histories, rewards, optimal, reports = [], [], [], [], []
    for i, q in enumerate(q_star):
        truth = BanditTaskTruth(q, gamma=env.gamma)
        log_dir = None if run.out is None else run.out / f"task-{i}"
        agent, truth_cb, online = _train_one(
            run,
            truth,
            seed=int(np.random.SeedSequence([run.seed, i, 1]).generate_state(1)[0]),
            log_dir=log_dir,
            bar=bar,
            online=True,
            q_star=q.tolist(),
        )
        if log_dir is not None:
            atomic_write(log_dir / "model.zip", lambda p, agent=agent: agent.save(p))
        judgements.append(truth_cb.last)
        histories.append(truth_cb.history)
        rewards.append(online.rewards)
        optimal.append(online.optimal)
        reports.append(f"task {i}\n{truth.report(truth_cb.last)}")
        if i < tasks - 1:
            agent.get_env().close()
    if bar is not None:
        bar.close()
    metrics = aggregate(judgements)
    n_envs = int(run.entry.get("n_envs", 1))
    online_reward = np.mean(rewards, axis=0)  # per vector step, averaged over tasks
    online_optimal = np.mean(optimal, axis=0)
    pulls = online_reward.size * n_envs
    metrics.update(
        average_reward=float(online_reward.mean()),
        optimal_action=float(online_optimal.mean()),
        best_average_reward=float(q_star.max(axis=1).mean()),
        tasks=tasks,
        wrong_tasks=[i for i, j in enumerate(judgements) if j.metrics["policy_agreement"] < 1],
    )
    arrays: dict[str, np.ndarray] = {
        "q_star": q_star,
        "online_reward": online_reward,
        "online_optimal": online_optimal,
        "pulls": n_envs * np.arange(1, online_reward.size + 1),
    }
    # the chapter-2 methods on the same tasks, for as many pulls
    for name, method, params in (
        ("epsilon_greedy", "epsilon-greedy", {"epsilon": 0.1}),
        ("ucb", "ucb", {"c": 2.0}),
    ):
        r = run_testbed(
            method, runs=tasks, steps=pulls, seed=run.seed, q_star=q_star, k=env.k,
            reward_std=env.reward_std, **params,
        )  # fmt: skip
        metrics[f"average_reward_{name}"] = float(r.average_reward.mean())
        metrics[f"optimal_action_{name}"] = float(r.optimal_action.mean())
        arrays[f"{name}_reward"] = r.average_reward
        arrays[f"{name}_optimal"] = r.optimal_action
    curve = mean_curve(histories)
    result = _result(
        run,
        truth,  # the last task's: its kind and gamma are every task's
        judgement=Judgement(metrics=metrics, arrays=arrays),
        curve=curve,
        timesteps_trained=agent.num_timesteps,
        started=start,
        report=testbed_table(metrics) + "\n\n" + "\n\n".join(reports),
    )
    agent.get_env().close()
    return result, truth  # the last task's (each task's agent is in task-<i>/)

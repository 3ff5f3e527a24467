"""``compare``: train a learner on an RLBasics env and hold what it learned against the truth.

    from baselines import compare
    result = compare("RLBasics/GridWorld-v0", algo="dqn", seed=0)
    print(result.report)
    result.metrics["policy_agreement"], result.metrics["normalized_score"]

Every number is exact: values of learned policies come from policy evaluation on the
env's model, never from rollouts.
"""

from __future__ import annotations

import functools
import importlib
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import rl_envs
from baselines.files import atomic_write, check_writable
from baselines.tabular import LEARNERS, TabularResult, learner_params
from baselines.truth import (
    BanditTaskTruth,
    Judgement,
    LQTruth,
    TabularTruth,
    Truth,
    aggregate,
    curve_row,
    first_optimal,
    is_toy_text,
    optimal_since,
    truth_for,
)
from rl_envs.checks import check_bool, check_choice, check_gamma, check_int, check_real, check_seed
from rl_envs.envs.bandit import KArmedBanditEnv
from rl_envs.envs.base import TabularEnv
from rl_envs.envs.linear_quadratic import LinearQuadraticEnv

#: Keys every ``--json`` result has (sweeps and acceptance checks read them).
REQUIRED_KEYS = (
    "env_id",
    "algo",
    "timesteps",
    "seed",
    "policy_agreement",
    "value_error_max",
    "value_error_mean",
    "policy_value_gap_max",
    "normalized_score",
    "wall_seconds",
)
#: Stable-Baselines3 learners ``compare`` trains.
SB3_NAMES = ("dqn", "ppo", "a2c")
#: Learners ``compare`` knows, by name: SB3's, then the lectures' tabular learners.
ALGOS = SB3_NAMES + tuple(LEARNERS)


@dataclass
class Comparison:
    """One run: what was trained, and how far it ended from the exact truth.

    Attributes:
        env_id, algo, timesteps, seed: what ran.
        hyperparams: the rl-zoo3 entry used (after overrides).
        metrics: the final :class:`~baselines.truth.Judgement` metrics.
        curve: one metrics row per evaluation during training (``timesteps`` first).
        steps_to_optimal: the evaluated step from which the greedy policy stayed optimal to
            the end (None if it is not optimal at the end).
        first_optimal: the first evaluated step at which it was optimal.
        timesteps_trained: environment steps actually taken (PPO rounds the budget up to
            whole rollouts).
        wall_seconds: training and judging time.
        report: the text grids (exact vs learned).
        judgement: the final judgement, with its arrays.
        gamma: the discount it was trained with and judged under.
    """

    env_id: str
    algo: str
    timesteps: int
    seed: int
    hyperparams: dict[str, Any]
    metrics: dict[str, Any]
    curve: list[dict[str, Any]]
    steps_to_optimal: int | None
    first_optimal: int | None
    timesteps_trained: int
    wall_seconds: float
    report: str
    judgement: Judgement = field(repr=False)
    gamma: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the required keys at the top level, then everything else."""
        return {
            "env_id": self.env_id,
            "algo": self.algo,
            "timesteps": self.timesteps,
            "seed": self.seed,
            "gamma": self.gamma,
            **self.metrics,
            "wall_seconds": self.wall_seconds,
            "steps_to_optimal": self.steps_to_optimal,
            "first_optimal": self.first_optimal,
            "timesteps_trained": self.timesteps_trained,
            "hyperparams": {k: _jsonable(v) for k, v in self.hyperparams.items()},
            "curve": self.curve,
        }

    def summary(self) -> str:
        m = self.metrics
        if "tasks" in m:
            return self._bandit_summary()
        if "theta1" in m:
            return self._control_summary()
        if m["policy_agreement"] is None:
            return self._prediction_summary()
        lines = [
            f"{self.env_id}  {self.algo}  {self.timesteps} steps  seed {self.seed}  "
            f"{self.wall_seconds:.1f} s",
            f"policy agreement      {m['policy_agreement']:.3f}" + _wrong(m["wrong_states"]),
            f"  tied states         {m['tied_states']}   (several actions at the learned "
            "maximum: the greedy policy is uniform over them)",
            f"  on its own path     {m['policy_agreement_on_policy']:.3f}   "
            f"({m['states_on_policy']} non-terminal states the greedy policy reaches)",
            f"normalised score      {m['normalized_score']:.4f}   (greedy policy, exact)",
        ]
        if "normalized_score_stochastic" in m:
            lines.append(
                f"                      {m['normalized_score_stochastic']:.4f}   "
                "(stochastic policy, exact)"
            )
        lines += [
            f"return                {m['return_greedy']:.4f}   optimal {m['return_optimal']:.4f}"
            f"   uniform random {m['return_uniform']:.4f}",
            f"policy value gap max  {m['policy_value_gap_max']:.4g}   (V* − V^greedy)",
            f"value error max/mean  {m['value_error_max']:.4g} / {m['value_error_mean']:.4g}"
            f"   (signed mean {m['value_error_signed_mean']:+.4g}; max on its own path "
            f"{m['value_error_on_policy_max']:.4g})",
        ]
        if "signed_q_error_mean" in m:
            lines.append(
                f"Q̂ − Q* on greedy     {m['signed_q_error_mean']:+.4g}   "
                f"(|Q̂ − Q*| max {m['q_error_max']:.4g})"
            )
        if m.get("improper_states"):
            lines.append(f"never terminates from {m['improper_states']} state(s)")
        if self.steps_to_optimal is not None:
            lines.append(f"optimal policy from step {self.steps_to_optimal} to the end")
        else:
            first = "never" if self.first_optimal is None else f"at step {self.first_optimal}"
            lines.append(f"not optimal at the end (first optimal: {first})")
        return "\n".join(lines)

    def _reached(self) -> str:
        """When the learner first came within 1%, and from when it stayed there."""
        reached = "never" if self.first_optimal is None else f"first at step {self.first_optimal}"
        if self.steps_to_optimal is not None:
            reached += f", from step {self.steps_to_optimal} to the end"
        return reached

    def _prediction_summary(self) -> str:
        m = self.metrics
        return "\n".join(
            [
                f"{self.env_id}  {self.algo}  {self.timesteps} steps  seed {self.seed}  "
                f"{self.wall_seconds:.1f} s",
                f"|V̂ − v_π| max/mean    {m['value_error_max']:.4g} / {m['value_error_mean']:.4g}"
                f"   (signed mean {m['value_error_signed_mean']:+.4g}; v_π exact)",
                f"relative error        {m['value_error_relative']:.4g}   (max error / max |v_π|)",
                f"within 1%             {self._reached()}",
            ]
        )

    def _control_summary(self) -> str:
        m = self.metrics
        return "\n".join(
            [
                f"{self.env_id}  {self.algo}  {self.timesteps} steps  seed {self.seed}  "
                f"{self.wall_seconds:.1f} s",
                f"normalised score      {m['normalized_score']:.4f}   (J*/J, exact)",
                f"return                {m['return_greedy']:.4f}   optimal "
                f"{m['return_optimal']:.4f}   best stationary {m['return_best_stationary']:.4f}",
                f"|u(x) − u*(x)| max    {m['control_error_max']:.4g}   on x0's ±3 std"
                f"   (affine fit residual {m['affine_residual_max']:.2g})",
                f"within 1% of J*       {self._reached()}",
            ]
        )

    def _bandit_summary(self) -> str:
        m = self.metrics
        n, wrong = m["tasks"], m["wrong_tasks"]
        lines = [
            f"{self.env_id}  {self.algo}  {self.timesteps} pulls x {n} tasks  seed {self.seed}  "
            f"{self.wall_seconds:.1f} s",
            f"greedy arm optimal    {n - len(wrong)}/{n} tasks"
            + (f"   wrong in tasks {wrong}" if wrong else ""),
            f"normalised score      {m['normalized_score']:.4f}   (greedy arm, exact, mean)",
        ]
        if "normalized_score_stochastic" in m:
            lines.append(
                f"                      {m['normalized_score_stochastic']:.4f}   (stochastic "
                f"policy; P(optimal arm) {m['optimal_action_probability']:.3f})"
            )
        lines.append(
            f"regret max            {m['policy_value_gap_max']:.4g}   (max q* − q*(greedy))"
        )
        if "q_error_max" in m:
            lines.append(f"|Q̂ − q*| max/mean     {m['q_error_max']:.4g} / {m['q_error_mean']:.4g}")
        if "value_error_max" in m:
            lines.append(
                f"value error max/mean  {m['value_error_max']:.4g} / {m['value_error_mean']:.4g}"
            )
        return "\n".join(lines)


def _wrong(states: list[int], shown: int = 20) -> str:
    if not states:
        return ""
    more = f", ... ({len(states)} in all)" if len(states) > shown else ""
    return f"   wrong in states {', '.join(map(str, states[:shown]))}{more}"


def _jsonable(value: Any) -> Any:
    return value if isinstance(value, str | int | float | bool | list | dict | None) else str(value)


#: Independent tasks ``compare`` trains on for a bandit, unless told otherwise.
BANDIT_TASKS = 20


# ---------------------------------------------------------------------------- files
def _save(result: Comparison, agent: Any, truth: Truth, out: Path) -> None:
    from baselines import plots

    if isinstance(agent, TabularResult):
        arrays = {k: getattr(agent, k) for k in ("Q", "V", "policy", "visits")}
        atomic_write(
            out / "model.npz",
            lambda p: np.savez(p, **{k: v for k, v in arrays.items() if v is not None}),
        )
    elif not isinstance(truth, BanditTaskTruth):  # a bandit's are saved per task, as trained
        atomic_write(out / "model.zip", lambda p: agent.save(p))
    atomic_write(out / "report.txt", lambda p: p.write_text(result.report + "\n"))
    if isinstance(truth, TabularTruth) and truth.env.layout is not None:
        atomic_write(out / "values.png", lambda p: plots.values_figure(truth, result.judgement, p))
    elif isinstance(truth, TabularTruth):
        pass  # states that are not cells of a grid have no value picture; report.txt has it
    elif isinstance(truth, LQTruth):
        atomic_write(out / "control.png", lambda p: plots.control_figure(result, p))
    else:
        atomic_write(out / "online.png", lambda p: plots.bandit_online_figure(result, p))
    atomic_write(out / "curve.png", lambda p: plots.curve_figure(result, p))
    text = json.dumps(result.to_dict(), indent=2)
    atomic_write(out / "result.json", lambda p: p.write_text(text + "\n"))  # last: complete


# ---------------------------------------------------------------------------- compare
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
) -> Comparison:
    """Train ``algo`` on ``env_id`` and judge it against the env's exact solution.

    On a bandit (``RLBasics/KArmedBandit-v0``) the agent learns ``tasks`` independent
    tasks, a fresh agent on each fixed task for ``timesteps`` pulls (γ = 0: a pull's value
    is its reward); the metrics are averaged over the tasks, and the pulls it made while
    learning are set beside ε-greedy (ε = 0.1) and UCB (c = 2) on the same tasks.

    Args:
        env_id: a registered id with an exact truth (``rlbasics envs``).
        algo: one of :data:`ALGOS`.
        timesteps: training budget; default the hyperparameter file's ``n_timesteps``.
        seed: seeds the agent and the environments (bandit: the tasks too).
        out: a directory for the SB3 zip, ``result.json``, ``report.txt``, ``values.png``
            (bandit: ``online.png``), ``curve.png`` and SB3's ``progress.csv`` (bandit: the
            zip and the CSV in ``task-<i>/`` per task); checked for writability first.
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
    )
    env_id, entry, budget = plan.env_id, plan.entry, plan.budget
    if out is not None:
        out = check_writable(out)
        # result.json is written last and marks a finished run: never leave a stale one
        (out / "result.json").unlink(missing_ok=True)
    run = _Run(env_id, algo, budget, seed, entry, plan.eval_freq, progress_bar, verbose, out)
    env = gym.make(env_id)
    if algo in LEARNERS:
        result, agent, truth = _train_tabular(run, truth_for(env, gamma=plan.gamma))
    elif plan.tasks is not None:
        result, agent, truth = _train_bandit(run, env.unwrapped, plan.tasks)
    else:
        result, agent, truth = _train_single(run, truth_for(env, gamma=plan.gamma))
    env.close()
    if out is not None:
        _save(result, agent, truth, out)
    if not isinstance(agent, TabularResult):
        agent.get_env().close()
    return result


@dataclass(frozen=True)
class RunPlan:
    """A ``compare`` call, checked and resolved without training anything.

    Attributes:
        env_id: the registered id (a ``module:`` prefix imported and dropped).
        algo: the learner.
        entry: the hyperparameters after overrides, ``n_timesteps`` set to the budget.
        budget: environment steps (bandit: pulls per task).
        eval_freq: steps between exact evaluations.
        tasks: bandit tasks, None for every other env.
        gamma: the discount asked for (None: the env's own).
    """

    env_id: str
    algo: str
    entry: dict[str, Any]
    budget: int
    eval_freq: int
    tasks: int | None
    gamma: float | None = None


def plan_run(
    env_id: str,
    *,
    algo: str = "dqn",
    timesteps: int | None = None,
    hyperparams: str | Path | dict[str, Any] | None = None,
    eval_freq: int | None = None,
    tasks: int | None = None,
    gamma: float | None = None,
) -> RunPlan:
    """Everything :func:`compare` checks before it trains: the env id, the learner and
    whether it can learn this env, every hyperparameter name and value (a tabular
    learner's by the learner itself, an SB3 learner's by :func:`check_sb3_values`), the
    budget, ``eval_freq``, ``tasks`` and ``gamma``. Raises ValueError naming the argument
    and its allowed values; sweeps call it on every run before starting any."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    env_id = resolve_env_id(env_id)
    if gamma is not None:
        gamma = check_gamma(gamma)
    from baselines.config import load_hyperparams

    yaml_file = isinstance(hyperparams, str | os.PathLike) and hyperparams != "defaults"
    if isinstance(hyperparams, dict):
        entry = {**load_hyperparams(algo, env_id), **hyperparams}
    elif hyperparams == "defaults":
        shipped = load_hyperparams(algo, env_id)
        entry = {"n_timesteps": shipped["n_timesteps"]} if "n_timesteps" in shipped else {}
    else:
        entry = load_hyperparams(algo, env_id, hyperparams)
    env = gym.make(env_id)
    try:
        _check_learnable(env, env_id, algo)
        bandit = isinstance(env.unwrapped, KArmedBanditEnv)
        unknown = sorted(set(entry) - hyperparameter_names(algo))
        if unknown:
            raise ValueError(
                f"{algo} has no hyperparameter(s) {unknown}; it takes "
                f"{sorted(hyperparameter_names(algo) - {'n_timesteps'})}"
            )
        if gamma is not None:
            _check_gamma_settable(env, env_id)
        truth_gamma = getattr(env.unwrapped, "gamma", None) if gamma is None else gamma
        _check_judgeable(env, env_id, truth_gamma)
        if algo in LEARNERS:
            _check_values(env, algo, entry, truth_gamma, yaml_file)
        else:
            if gamma is not None and "gamma" in entry:
                entry["gamma"] = gamma  # the discount asked for replaces the file's
            check_sb3_values(algo, entry, truth_gamma, env_id, yaml_file=yaml_file)
    finally:
        env.close()
    if tasks is not None and not bandit:
        raise ValueError(f"tasks is for bandit envs only; {env_id} is not one")
    if bandit:
        tasks = check_int("tasks", BANDIT_TASKS if tasks is None else tasks, low=1)
    if timesteps is not None:
        budget = check_int("timesteps", timesteps, low=1)
    else:  # rl-zoo3 files write budgets as floats (n_timesteps: !!float 1e5)
        budget = entry.get("n_timesteps", 100_000)
        if not _whole(budget) or budget < 1:
            raise ValueError(f"n_timesteps must be a positive integer, got {budget!r}")
        budget = int(budget)
    entry["n_timesteps"] = budget
    eval_freq = check_int(
        "eval_freq", max(1, budget // 50) if eval_freq is None else eval_freq, low=1
    )
    return RunPlan(env_id, algo, entry, budget, eval_freq, tasks, gamma)


def resolve_env_id(env_id: str) -> str:
    """A registered env id, with gymnasium's ``module:`` prefix imported and dropped, or a
    ValueError listing the RLBasics ids."""
    if not isinstance(env_id, str):
        raise ValueError(f"env_id must be a string, got {env_id!r}")
    if ":" in env_id:  # gymnasium's "module:Namespace/Id-v0": import the module, keep the id
        module, env_id = env_id.split(":", 1)
        try:
            importlib.import_module(module)
        except ImportError as exc:
            raise ValueError(f"cannot import {module!r} for {env_id!r}: {exc}") from None
    if env_id not in gym.registry:
        raise ValueError(f"unknown env id {env_id!r}; known: {', '.join(rl_envs.ENV_IDS)}")
    return env_id


def _check_judgeable(env: gym.Env, env_id: str, gamma: float | None) -> None:
    """Refuse an env with no exact truth, or a gymnasium toy_text env without a gamma
    (its model is exact, its discount is the user's to choose), before any training."""
    base = env.unwrapped
    if isinstance(base, TabularEnv | KArmedBanditEnv | LinearQuadraticEnv):
        return
    if not is_toy_text(base):
        raise TypeError(
            f"{type(base).__name__} has no exact tabular model (env.unwrapped.model); compare "
            "needs an RLBasics env (rlbasics envs) or a gymnasium toy_text env "
            "(FrozenLake, CliffWalking, Taxi)"
        )
    if gamma is None:
        raise ValueError(
            f"{env_id} has no textbook gamma: choose the discount the learner is judged "
            "under with --gamma G (compare(..., gamma=G)), e.g. --gamma 0.99"
        )


def _check_gamma_settable(env: gym.Env, env_id: str) -> None:
    """A gamma can be chosen for a tabular env, not for a bandit (a pull's value is its
    reward) or the LQ system (a finite horizon, undiscounted)."""
    base = env.unwrapped
    if isinstance(base, KArmedBanditEnv | LinearQuadraticEnv):
        raise ValueError(f"gamma is fixed for {env_id} (γ = {base.gamma}); drop --gamma / gamma=")


def _whole(value: Any) -> bool:
    """An integer, or a float with an integer value (YAML's ``!!float 15000``)."""
    try:
        return not isinstance(value, bool) and int(value) == value
    except (TypeError, ValueError, OverflowError):
        return False


def hyperparameter_names(algo: str) -> set[str]:
    """The hyperparameter keys ``algo`` takes: a tabular learner's keyword arguments, or
    an SB3 constructor's plus rl-zoo3's run keys (``policy``, ``n_envs``, ...)."""
    if algo in LEARNERS:
        return learner_params(algo) | {"n_timesteps"}
    if algo not in SB3_NAMES:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    import inspect

    from baselines.sb3 import _RUN_KEYS, SB3_ALGOS

    params = set(inspect.signature(SB3_ALGOS[algo].__init__).parameters)
    return (params - {"self", "env", "policy", "seed", "device", "verbose"}) | _RUN_KEYS


def _schedule(name: str, value: Any, *, optional: bool = False) -> None:
    """A step size or clip range: a number > 0, rl-zoo3's ``"lin_X"`` (X > 0, decaying
    linearly to 0) or a callable schedule (``progress_remaining -> value``)."""
    if (optional and value is None) or callable(value):
        return
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            x = float(value[4:])
        except ValueError:
            x = None
        if x is not None and math.isfinite(x) and x > 0:
            return
    try:
        check_real(name, value, low=0.0, low_open=True)
    except ValueError:
        none = "None, " if optional else ""
        raise ValueError(
            f"{name} must be {none}a finite number > 0, 'lin_X' (X > 0: linear decay from X "
            f"to 0) or a schedule (a callable), got {value!r}"
        ) from None


def _train_freq(name: str, value: Any) -> None:
    """SB3's ``train_freq``: a positive integer (steps), or ``[n, "step" | "episode"]``."""
    if isinstance(value, list | tuple) and len(value) == 2:
        check_int(name, value[0], low=1)
        check_choice(f"{name}'s unit", value[1], ("step", "episode"))
        return
    try:
        check_int(name, value, low=1)
    except ValueError:
        raise ValueError(
            f"{name} must be a positive integer or [n, 'step' | 'episode'], got {value!r}"
        ) from None


def _gamma(name: str, value: Any) -> float:
    return check_gamma(value, name)


def _positive_or_none(name: str, value: Any) -> float | None:
    return None if value is None else check_real(name, value, low=0.0, low_open=True)


_UNIT = functools.partial(check_real, low=0.0, high=1.0)
_NON_NEGATIVE = functools.partial(check_real, low=0.0)
_POSITIVE = functools.partial(check_real, low=0.0, low_open=True)
_COUNT = functools.partial(check_int, low=1)
#: The largest replay buffer a run takes: SB3 allocates the whole buffer when the agent is
#: made, at least 24 bytes a transition (observation, next observation, action, reward,
#: flags), so 10^8 transitions are 2.4–4 GB; a larger ``buffer_size`` is refused before
#: anything is allocated (``1e12`` asked numpy for 7.28 TiB).
MAX_BUFFER_SIZE = 10**8
#: How each SB3 (and rl-zoo3 run) hyperparameter value is checked, before any training:
#: numbers are never strings or booleans, counts are integers (``1e4`` is not one).
_SB3_CHECKS: dict[str, Callable[[str, Any], Any]] = {
    "learning_rate": _schedule,
    "clip_range": _schedule,
    "clip_range_vf": functools.partial(_schedule, optional=True),
    "gamma": _gamma,
    "gae_lambda": _UNIT,
    "tau": _UNIT,
    "exploration_fraction": _UNIT,
    "exploration_initial_eps": _UNIT,
    "exploration_final_eps": _UNIT,
    "ent_coef": _NON_NEGATIVE,
    "vf_coef": _NON_NEGATIVE,
    "max_grad_norm": _POSITIVE,
    "rms_prop_eps": _POSITIVE,
    "target_kl": _positive_or_none,
    "buffer_size": functools.partial(check_int, low=1, high=MAX_BUFFER_SIZE),
    "batch_size": _COUNT,
    "n_epochs": _COUNT,
    "n_steps": _COUNT,
    "target_update_interval": _COUNT,
    "stats_window_size": _COUNT,
    "n_envs": _COUNT,
    "learning_starts": functools.partial(check_int, low=0),
    # -1 means: as many gradient steps as environment steps; an SDE sample per rollout
    "gradient_steps": functools.partial(check_int, low=-1),
    "sde_sample_freq": functools.partial(check_int, low=-1),
    "train_freq": _train_freq,
    "normalize_advantage": check_bool,
    "use_sde": check_bool,
    "use_rms_prop": check_bool,
    "optimize_memory_usage": check_bool,
    "policy": functools.partial(
        check_choice, allowed=("MlpPolicy", "CnnPolicy", "MultiInputPolicy")
    ),
}


def check_sb3_values(
    algo: str,
    entry: dict[str, Any],
    gamma: float | None,
    env_id: str = "the env",
    *,
    yaml_file: bool = False,
) -> None:
    """Every SB3 hyperparameter value of ``entry`` that has a type (numbers, counts,
    switches, schedules), checked before any training: ``learning_rate: abc`` is refused
    here, naming the key, rather than by an assertion deep inside SB3. Also the file's
    ``gamma`` against the one the exact truth uses. (``policy_kwargs`` and ``env_wrapper``
    are parsed, and refused if malformed, when the agent is made.) ``yaml_file``: the entry
    was read from the user's YAML file (a refused ``1e-3`` then says how YAML read it)."""
    for key, value in entry.items():
        check = _SB3_CHECKS.get(key)
        if check is not None:
            try:
                check(key, value)
            except ValueError as exc:
                raise ValueError(f"{exc}{_yaml_hint(value) if yaml_file else ''}") from None
    if gamma is not None and "gamma" in entry and abs(float(entry["gamma"]) - gamma) > 1e-12:
        raise ValueError(
            f"gamma={entry['gamma']} in the hyperparameters for {env_id}, but the exact truth "
            f"uses the env's gamma={gamma} (give --gamma to choose another)"
        )


def _check_values(
    env: gym.Env, algo: str, entry: dict[str, Any], gamma: float | None, yaml_file: bool
) -> None:
    """A tabular learner's hyperparameter values, checked by the learner itself: one step
    on ``env`` (its checks run before its first step), so that ``alpha = -1`` is refused
    before a sweep starts rather than in each of its runs."""
    try:
        LEARNERS[algo](
            env,
            steps=1,
            rng=np.random.default_rng(0),
            gamma=gamma,
            callback=None,
            eval_freq=None,
            **{k: v for k, v in entry.items() if k != "n_timesteps"},
        )
    except (ValueError, TypeError, ArithmeticError) as exc:  # int(inf): OverflowError
        key = str(exc).split(" ", 1)[0]  # the learners' messages start with the argument
        raise ValueError(f"{exc}{_yaml_hint(entry.get(key)) if yaml_file else ''}") from None


def _yaml_hint(value: Any) -> str:
    """A string that reads as a number: YAML 1.1 (PyYAML) takes ``1e-3`` for a string."""
    if not isinstance(value, str):
        return ""
    try:
        float(value)
    except ValueError:
        return ""
    mantissa, e, exponent = value.lower().partition("e")
    dotted = value if "." in mantissa else f"{mantissa}.0{e}{exponent}"
    return f" (YAML reads {value} as a string: write {dotted}, or !!float {value})"


def _check_learnable(env: gym.Env, env_id: str, algo: str) -> None:
    """Refuse a learner that cannot learn ``env`` (before any training starts)."""
    base = env.unwrapped
    if algo in LEARNERS:
        if isinstance(base, KArmedBanditEnv | LinearQuadraticEnv):
            able = [a for a in SB3_NAMES if a != "dqn" or isinstance(base, KArmedBanditEnv)]
            raise ValueError(
                f"{algo} is a tabular learner; {env_id} has no tabular model "
                f"(use {' or '.join(able)} there)"
            )
        if algo == "afterstate-td" and not callable(getattr(base, "afterstate", None)):
            raise ValueError(
                f"afterstate-td needs an env with afterstate(state, action) "
                f"(RLBasics/TicTacToe-v0); {env_id} has none"
            )
    elif algo == "dqn" and not isinstance(env.action_space, gym.spaces.Discrete):
        raise ValueError(
            f"dqn needs Discrete actions; {env_id} has {env.action_space} (use ppo or a2c)"
        )


@dataclass(frozen=True)
class _Run:
    """What one ``compare`` call asked for, after validation."""

    env_id: str
    algo: str
    budget: int
    seed: int
    entry: dict[str, Any]
    eval_freq: int
    progress_bar: bool
    verbose: int
    out: Path | None


def _train_one(
    run: _Run,
    truth: Truth,
    *,
    seed: int,
    log_dir: Path | None,
    bar: Any = None,
    online: bool = False,
    **env_kwargs: Any,
) -> tuple[Any, Any, Any]:
    """Train one agent with the truth callback (and, if ``online``, the callback that
    records every step's reward; None otherwise)."""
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
        env_kwargs=env_kwargs or None,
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


def _train_single(run: _Run, truth: Truth) -> tuple[Comparison, Any, Truth]:
    start = time.perf_counter()
    agent, truth_cb, _ = _train_one(run, truth, seed=run.seed, log_dir=run.out)
    judgement = truth_cb.last
    result = Comparison(
        env_id=run.env_id,
        algo=run.algo,
        timesteps=run.budget,
        seed=run.seed,
        hyperparams=run.entry,
        metrics=judgement.metrics,
        curve=truth_cb.history,
        steps_to_optimal=truth_cb.steps_to_optimal,
        first_optimal=truth_cb.first_optimal,
        timesteps_trained=int(agent.num_timesteps),
        wall_seconds=time.perf_counter() - start,
        report=truth.report(judgement),
        judgement=judgement,
        gamma=truth.gamma,
    )
    return result, agent, truth


def _train_tabular(run: _Run, truth: Truth) -> tuple[Comparison, TabularResult, Truth]:
    """One of the lectures' tabular learners, judged exactly every ``eval_freq`` steps."""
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

    env = gym.make(run.env_id)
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
    judgement = last[0]
    steps = [r["timesteps"] for r in history]
    flags = [r["optimal"] for r in history]
    result = Comparison(
        env_id=run.env_id,
        algo=run.algo,
        timesteps=run.budget,
        seed=run.seed,
        hyperparams=run.entry,
        metrics=judgement.metrics,
        curve=history,
        steps_to_optimal=optimal_since(steps, flags),
        first_optimal=first_optimal(steps, flags),
        timesteps_trained=agent.steps,
        wall_seconds=time.perf_counter() - start,
        report=truth.report(judgement),
        judgement=judgement,
        gamma=truth.gamma,
    )
    return result, agent, truth


def bandit_tasks(env: KArmedBanditEnv, tasks: int, seed: int) -> np.ndarray:
    """``tasks`` independent q* vectors (tasks, k) from the env's N(q_mean, q_std²); task i
    from ``SeedSequence([seed, i])``, so the tasks of a seed never depend on their count."""
    rows = []
    for i in range(tasks):
        rng = np.random.default_rng(np.random.SeedSequence([seed, i]))
        rows.append(env.q_mean + env.q_std * rng.standard_normal(env.k))
    return np.array(rows)


def _train_bandit(run: _Run, env: KArmedBanditEnv, tasks: int) -> tuple[Comparison, Any, Truth]:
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
        r = run_testbed(method, runs=tasks, steps=pulls, seed=run.seed, q_star=q_star, **params)
        metrics[f"average_reward_{name}"] = float(r.average_reward.mean())
        metrics[f"optimal_action_{name}"] = float(r.optimal_action.mean())
        arrays[f"{name}_reward"] = r.average_reward
        arrays[f"{name}_optimal"] = r.optimal_action
    curve = _mean_curve(histories)
    steps, every_task = [r["timesteps"] for r in curve], [r["optimal"] == 1.0 for r in curve]
    judgement = Judgement(metrics=metrics, arrays=arrays)
    result = Comparison(
        env_id=run.env_id,
        algo=run.algo,
        timesteps=run.budget,
        seed=run.seed,
        hyperparams=run.entry,
        metrics=metrics,
        curve=curve,
        steps_to_optimal=optimal_since(steps, every_task),
        first_optimal=first_optimal(steps, every_task),
        timesteps_trained=int(agent.num_timesteps),
        wall_seconds=time.perf_counter() - start,
        report=_bandit_report(metrics) + "\n\n" + "\n\n".join(reports),
        judgement=judgement,
        gamma=env.gamma,
    )
    return result, agent, truth  # the last task's


def _mean_curve(histories: list[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Per evaluation step, the tasks' rows averaged (``optimal``: fraction of tasks)."""
    curve = []
    for rows in zip(*histories, strict=True):
        steps = {row["timesteps"] for row in rows}
        if len(steps) != 1:  # every task has the same budget and evaluation schedule
            raise RuntimeError(f"tasks were evaluated at different steps: {sorted(steps)}")
        keys = [k for k, v in rows[0].items() if isinstance(v, int | float) and k != "timesteps"]
        mean = {k: float(np.mean([float(row[k]) for row in rows])) for k in keys}
        curve.append({"timesteps": rows[0]["timesteps"], **mean})
    return curve


def _bandit_report(m: dict[str, Any]) -> str:
    return "\n".join(
        [
            f"{m['tasks']} tasks; best possible average reward {m['best_average_reward']:.4f} "
            "(mean of max q*, exact)",
            f"{'while learning':22s} {'average reward':>15s} {'% optimal action':>17s}",
            f"{'agent':22s} {m['average_reward']:15.4f} {100 * m['optimal_action']:16.1f}%",
            f"{'ε-greedy ε = 0.1':22s} {m['average_reward_epsilon_greedy']:15.4f} "
            f"{100 * m['optimal_action_epsilon_greedy']:16.1f}%",
            f"{'UCB c = 2':22s} {m['average_reward_ucb']:15.4f} "
            f"{100 * m['optimal_action_ucb']:16.1f}%",
        ]
    )

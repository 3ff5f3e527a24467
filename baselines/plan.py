"""Everything ``compare`` checks before it trains, resolved into a :class:`RunPlan`.

Sweeps call :func:`plan_run` on every run of a file before starting any, so a bad value
is refused at its line rather than in a worker an hour later.
"""

from __future__ import annotations

import importlib
import inspect
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import rl_envs
from baselines.algos import ALGOS, MASKED_NAMES, SB3_NAMES, TORCH_NAMES
from baselines.tabular import LEARNERS, learner_params
from baselines.truth import TRUTHS, is_toy_text, kind_of
from baselines.values import check_sb3_values, yaml_hint
from rl_envs.checks import check_gamma, check_int

__all__ = [
    "BANDIT_TASKS",
    "RunPlan",
    "check_env_kwargs",
    "hyperparameter_names",
    "make_env",
    "plan_run",
    "resolve_env_id",
]

#: Independent tasks ``compare`` trains on for a bandit, unless told otherwise.
BANDIT_TASKS = 20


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
        kind: the kind of system judged (:func:`baselines.truth.kind_of`).
        env_kwargs: the keyword arguments every env of the run is made with
            (``gym.make(env_id, **env_kwargs)``: the learner's, the truth's, SB3's).
    """

    env_id: str
    algo: str
    entry: dict[str, Any]
    budget: int
    eval_freq: int
    tasks: int | None
    gamma: float | None = None
    kind: str = "tabular"
    env_kwargs: dict[str, Any] = field(default_factory=dict)


def plan_run(
    env_id: str,
    *,
    algo: str = "dqn",
    timesteps: int | None = None,
    hyperparams: str | Path | dict[str, Any] | None = None,
    eval_freq: int | None = None,
    tasks: int | None = None,
    gamma: float | None = None,
    env_kwargs: dict[str, Any] | None = None,
) -> RunPlan:
    """Everything :func:`~baselines.compare.compare` checks before it trains: the env id,
    the env keyword arguments (the env is made once with them: :func:`make_env`), the
    learner and whether it can learn this env, every hyperparameter name and value (a
    tabular learner's by the learner itself, an SB3 learner's by
    :func:`~baselines.values.check_sb3_values`), the budget, ``eval_freq``, ``tasks`` and
    ``gamma``. Raises ValueError naming the argument and its allowed values; sweeps call it
    on every run before starting any."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    env_id = resolve_env_id(env_id)
    env_kwargs = check_env_kwargs(env_kwargs)
    if gamma is not None:
        gamma = check_gamma(gamma)
        made = env_kwargs.get("gamma")
        if isinstance(made, int | float) and not isinstance(made, bool) and made != gamma:
            raise ValueError(
                f"gamma={gamma!r} and env_kwargs gamma={made!r} disagree: give the discount "
                "once (env_kwargs gamma makes the env's own discount, which the learner is "
                "then judged under; gamma= / --gamma judges a shipped env under another)"
            )
    from baselines.config import load_hyperparams  # PyYAML: only when a run is planned

    yaml_file = isinstance(hyperparams, str | os.PathLike) and hyperparams != "defaults"
    if isinstance(hyperparams, dict):
        entry = {**load_hyperparams(algo, env_id), **hyperparams}
    elif hyperparams == "defaults":
        shipped = load_hyperparams(algo, env_id)
        entry = {"n_timesteps": shipped["n_timesteps"]} if "n_timesteps" in shipped else {}
    else:
        entry = load_hyperparams(algo, env_id, hyperparams)
    env = make_env(env_id, env_kwargs)
    try:
        kind = kind_of(env)
        if algo in TORCH_NAMES:
            kind = _check_reinforce(env, env_id, kind)
        if kind == "bandit" and "q_star" in env_kwargs:
            raise ValueError(
                "env_kwargs: q_star is compare's own on a bandit (it draws each task's q* "
                "from q_mean and q_std: set those)"
            )
        if kind == "bandit" and env.unwrapped.walk_std != 0:
            raise ValueError(
                f"env_kwargs: walk_std must be 0 for compare, got {env.unwrapped.walk_std!r} "
                "(a walking bandit's q* moves: no one fixed truth to judge against)"
            )
        _check_learnable(env, env_id, algo, kind)
        bandit = kind == "bandit"
        unknown = sorted(set(entry) - hyperparameter_names(algo))
        if unknown:
            raise ValueError(
                f"{algo} has no hyperparameter(s) {unknown}; it takes "
                f"{sorted(hyperparameter_names(algo) - {'n_timesteps'})}"
            )
        if gamma is not None and kind is not None and TRUTHS[kind].gamma_fixed:
            # a bandit's pull is valued by its reward, the LQ system has a finite horizon
            raise ValueError(
                f"gamma is fixed for {env_id} (γ = {env.unwrapped.gamma}); drop --gamma / gamma="
            )
        truth_gamma = getattr(env.unwrapped, "gamma", None) if gamma is None else gamma
        _check_judgeable(env, env_id, truth_gamma, kind)
        if algo in LEARNERS:
            _check_values(env, algo, entry, truth_gamma, yaml_file)
        elif algo in TORCH_NAMES:
            entry = _reinforce_values(entry, gamma, truth_gamma if kind == "tabular" else None)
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
        budget = entry.get("n_timesteps", _default_budget(algo, entry))
        if not _whole(budget) or budget < 1:
            raise ValueError(f"n_timesteps must be a positive integer, got {budget!r}")
        budget = int(budget)
    entry["n_timesteps"] = budget
    eval_freq = check_int(
        "eval_freq", max(1, budget // 50) if eval_freq is None else eval_freq, low=1
    )
    return RunPlan(
        env_id, algo, entry, budget, eval_freq, tasks, gamma, kind or "tabular", env_kwargs
    )


def _default_budget(algo: str, entry: dict[str, Any]) -> int:
    """The steps a run takes unless told: REINFORCE's most (every episode of every update
    cut at ``n_max_steps``: 150 × 10 × 200 = 300,000 for Géron's), else 100,000."""
    if algo in TORCH_NAMES:
        from baselines.reinforce import Hyperparams

        return Hyperparams.from_entry(entry).max_steps
    return 100_000


def _check_reinforce(env: gym.Env, env_id: str, kind: str | None) -> str:
    """REINFORCE's envs: Discrete actions (checked first: the LQ system's are a Box), not a
    bandit (its tasks are SB3's), and judged exactly where there is a model, by seeded
    evaluation episodes (kind ``"rollout"``) where there is none."""
    space = env.action_space
    if not isinstance(space, gym.spaces.Discrete):
        raise ValueError(f"reinforce needs Discrete actions; got {space}")
    if not isinstance(env.observation_space, gym.spaces.Discrete | gym.spaces.Box):
        raise ValueError(
            f"reinforce needs Discrete or Box observations; {env_id} has {env.observation_space}"
        )
    if kind == "bandit":
        raise ValueError(f"reinforce is not judged on a bandit's tasks; use dqn or ppo on {env_id}")
    return "rollout" if kind is None else kind


def _reinforce_values(
    entry: dict[str, Any], gamma: float | None, truth_gamma: float | None
) -> dict[str, Any]:
    """REINFORCE's entry with its discount resolved and every value checked: on an env with
    an exact truth, the discount it is judged under (an entry that sets another one is
    refused, as for SB3); elsewhere ``gamma`` if given, else the entry's, else Géron's 0.95."""
    from baselines.reinforce import Hyperparams

    entry = dict(entry)
    if truth_gamma is not None:
        own = entry.get("gamma")
        if gamma is None and own is not None and own != truth_gamma:
            raise ValueError(
                f"hyperparameters set gamma={own}, but the exact truth uses the env's "
                f"gamma={truth_gamma} (give --gamma / gamma= to judge under another)"
            )
        entry["gamma"] = truth_gamma
    elif gamma is not None:
        entry["gamma"] = gamma
    hp = Hyperparams.from_entry(entry)
    entry["gamma"] = hp.gamma
    return entry


def check_env_kwargs(env_kwargs: dict[str, Any] | None) -> dict[str, Any]:
    """``env_kwargs`` as a new dict (None: ``{}``), or a ValueError if it is no mapping of
    keyword names (identifiers) to values."""
    if env_kwargs is None:
        return {}
    if not isinstance(env_kwargs, dict):
        raise ValueError(
            f"env_kwargs must be a dict of the env's keyword arguments, got {env_kwargs!r}"
        )
    for key in env_kwargs:
        if not isinstance(key, str) or not key.isidentifier():
            raise ValueError(f"env_kwargs: keys must be keyword names, got {key!r}")
    return dict(env_kwargs)


def make_env(env_id: str, env_kwargs: dict[str, Any] | None = None) -> gym.Env:
    """``gym.make(env_id, **env_kwargs)``, with what the env refuses (an argument it does
    not take, a value it cannot use) as a ValueError starting with ``env_kwargs:``, then the
    env's own message, and the arguments the env takes when it took none of these."""
    env_kwargs = check_env_kwargs(env_kwargs)
    try:
        return gym.make(env_id, **env_kwargs)
    except TypeError as exc:  # gymnasium: "...__init__() got an unexpected keyword argument"
        takes = env_parameters(env_id)
        hint = f"; {env_id} takes {', '.join(takes)}" if takes is not None else ""
        raise ValueError(f"env_kwargs: {exc}{hint}") from None
    except (ValueError, LookupError) as exc:  # a bad value (LookupError: FrozenLake's map_name)
        raise ValueError(f"env_kwargs: {exc}") from None


def env_parameters(env_id: str) -> list[str] | None:
    """The keyword arguments of ``env_id``'s class (None if its entry point cannot be read)."""
    try:
        creator = gym.envs.registration.load_env_creator(gym.spec(env_id).entry_point)
        params = inspect.signature(creator).parameters.values()
    except (TypeError, ValueError, ImportError, AttributeError, gym.error.Error):
        return None
    return [p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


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


def _check_judgeable(env: gym.Env, env_id: str, gamma: float | None, kind: str | None) -> None:
    """Refuse an env with no exact truth, or a gymnasium toy_text env without a gamma
    (its model is exact, its discount is the user's to choose), before any training."""
    base = env.unwrapped
    if kind is None:
        raise TypeError(
            f"{type(base).__name__} has no exact tabular model (env.unwrapped.model); compare "
            "needs an RLBasics env (rlbasics envs) or a gymnasium toy_text env "
            "(FrozenLake, CliffWalking, Taxi), or --algo reinforce, which is judged there "
            "by its mean return over seeded evaluation episodes"
        )
    if is_toy_text(base) and gamma is None:
        raise ValueError(
            f"{env_id} has no textbook gamma: choose the discount the learner is judged "
            "under with --gamma G (compare(..., gamma=G)), e.g. --gamma 0.99"
        )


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
    if algo in TORCH_NAMES:
        from baselines.reinforce import hyperparameter_names as reinforce_names

        return reinforce_names()
    if algo not in SB3_NAMES:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    from baselines.sb3 import _RUN_KEYS, algo_class

    params = set(inspect.signature(algo_class(algo).__init__).parameters)
    return (params - {"self", "env", "policy", "seed", "device", "verbose"}) | _RUN_KEYS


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
        raise ValueError(f"{exc}{yaml_hint(entry.get(key)) if yaml_file else ''}") from None


def _check_learnable(env: gym.Env, env_id: str, algo: str, kind: str | None) -> None:
    """Refuse a learner that cannot learn ``env`` (before any training starts)."""
    base = env.unwrapped
    if algo in LEARNERS:
        if kind in ("bandit", "lq"):
            # the LQ system's actions are continuous; neither has action masks
            value_based = ("dqn", "qrdqn")
            able = [
                a
                for a in SB3_NAMES
                if a not in MASKED_NAMES and (a not in value_based or kind == "bandit")
            ]
            raise ValueError(
                f"{algo} is a tabular learner; {env_id} has no tabular model "
                f"(use {' or '.join(able)} there)"
            )
        if algo == "afterstate-td" and not callable(getattr(base, "afterstate", None)):
            raise ValueError(
                f"afterstate-td needs an env with afterstate(state, action) "
                f"(RLBasics/TicTacToe-v0); {env_id} has none"
            )
    elif algo in ("dqn", "qrdqn") and not isinstance(env.action_space, gym.spaces.Discrete):
        raise ValueError(
            f"{algo} needs Discrete actions; {env_id} has {env.action_space} (use ppo or a2c)"
        )
    elif algo in MASKED_NAMES and not callable(getattr(base, "action_masks", None)):
        raise ValueError(
            f"{algo} needs an env that gives its available actions (action_masks(), which "
            f"sb3-contrib reads); {env_id} has none (use ppo there). Every RLBasics tabular "
            "env has one; the action sets depend on the state on "
            f"{', '.join(masked_env_ids())} (all actions available on the others)"
        )


def masked_env_ids() -> list[str]:
    """The RLBasics ids whose models make some action unavailable somewhere (each env made
    once, with its defaults)."""
    ids = []
    for env_id in rl_envs.ENV_IDS:
        env = gym.make(env_id)
        try:
            mask = getattr(getattr(env.unwrapped, "model", None), "action_mask", None)
            if mask is not None and not np.all(mask):
                ids.append(env_id)
        finally:
            env.close()
    return ids

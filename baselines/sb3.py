"""Stable-Baselines3 agents on RLBasics envs: shipped hyperparameters, training, and exact
read-out of what the networks learned.

Hyperparameters live in ``baselines/hyperparams/{dqn,ppo,maskable-ppo,qrdqn}.yml`` in
rl-zoo3's format, keyed by env id, so ``python -m rl_zoo3.train --algo dqn --env
RLBasics/GridWorld-v0 --gym-packages rl_envs -conf baselines/hyperparams/dqn.yml`` trains with
the same settings (rl-zoo3 calls MaskablePPO ``ppo_mask``). sb3-contrib's algorithms are
imported only when one is built (:func:`algo_class`).
"""

from __future__ import annotations

import ast
import importlib
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import A2C, DQN, PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import HumanOutputFormat, Logger, configure

from baselines.config import _UNSUPPORTED, hyperparams_file, load_hyperparams  # noqa: F401
from baselines.truth import (
    Judgement,
    Learned,
    LearnedControl,
    Truth,
    curve_row,
    first_optimal,
    optimal_since,
)
from rl_envs.checks import check_int, check_real

#: The SB3 algorithms ``compare`` can train, by the name users type.
SB3_ALGOS: dict[str, type[BaseAlgorithm]] = {"dqn": DQN, "ppo": PPO, "a2c": A2C}
#: sb3-contrib's algorithms ``compare`` can train: the name users type, the class's name in
#: ``sb3_contrib`` (imported by :func:`algo_class`, when one is built).
CONTRIB_ALGOS: dict[str, str] = {"maskable-ppo": "MaskablePPO", "qrdqn": "QRDQN"}


def algo_class(algo: str) -> type[BaseAlgorithm]:
    """The SB3 or sb3-contrib class of ``algo`` (sb3-contrib imported here, on first use)."""
    if algo in SB3_ALGOS:
        return SB3_ALGOS[algo]
    if algo not in CONTRIB_ALGOS:
        known = list(SB3_ALGOS) + list(CONTRIB_ALGOS)
        raise ValueError(f"algo must be one of {known}, got {algo!r}")
    try:
        contrib = importlib.import_module("sb3_contrib")
    except ImportError:
        raise ValueError(
            f"{algo} needs sb3-contrib: pip install 'rlbasics[baselines]' (or sb3-contrib)"
        ) from None
    return getattr(contrib, CONTRIB_ALGOS[algo])


def _is_contrib(agent: BaseAlgorithm, name: str) -> bool:
    """``agent`` is sb3-contrib's ``name`` (checked without importing sb3-contrib)."""
    contrib = sys.modules.get("sb3_contrib")
    return contrib is not None and isinstance(agent, getattr(contrib, name))


#: rl-zoo3 keys that configure the run rather than the algorithm.
_RUN_KEYS = {"n_timesteps", "policy", "n_envs", "env_wrapper"}


def _wrappers(spec: Any) -> list[tuple[type, dict[str, Any]]]:
    """rl-zoo3's ``env_wrapper``: a dotted class name, a ``{name: kwargs}`` mapping, or a
    list of those, applied in order."""
    items = spec if isinstance(spec, list) else [spec]
    out = []
    for item in items:
        name, kwargs = next(iter(item.items())) if isinstance(item, dict) else (item, {})
        module, _, attr = str(name).rpartition(".")
        try:
            cls = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError, ValueError):
            raise ValueError(f"env_wrapper: cannot import {name!r}") from None
        out.append((cls, dict(kwargs or {})))
    return out


def reward_scale(entry: dict[str, Any]) -> float:
    """The product of the ``ScaleReward`` factors in an entry's ``env_wrapper``."""
    from baselines.wrappers import ScaleReward

    scale = 1.0
    for cls, kwargs in _wrappers(entry.get("env_wrapper") or []):
        if issubclass(cls, ScaleReward):
            scale *= float(kwargs["scale"])
    return scale


class _Wrap:
    """Picklable ``wrapper_class`` for make_vec_env: applies the wrappers in order."""

    def __init__(self, wrappers: list[tuple[type, dict[str, Any]]]) -> None:
        self.wrappers = wrappers

    def __call__(self, env: Any) -> Any:
        for cls, kwargs in self.wrappers:
            env = cls(env, **kwargs)
        return env


def _linear(initial: float) -> Callable[[float], float]:
    # rl-zoo3's "lin_X": X at the start, decaying linearly to 0 (progress_remaining 1 -> 0),
    # and 0 after the end, as SB3's own linear schedules: a budget smaller than one rollout
    # (PPO collects n_steps x n_envs steps whatever the budget) makes progress_remaining
    # negative, and a negative step size climbs the loss until the policy is NaN
    def schedule(progress_remaining: float) -> float:
        return max(progress_remaining, 0.0) * initial

    return schedule


#: Names rl-zoo3 files use inside policy_kwargs, e.g. ``activation_fn=nn.ReLU``.
_TORCH_PREFIXES = {
    "nn": torch.nn,
    "th.nn": torch.nn,
    "torch.nn": torch.nn,
    "th.optim": torch.optim,
    "torch.optim": torch.optim,
}


def _value(node: ast.expr, text: str) -> Any:
    if isinstance(node, ast.Attribute):  # nn.ReLU, th.optim.SGD, ...
        prefix = ast.unparse(node.value)
        module = _TORCH_PREFIXES.get(prefix)
        if module is None or not hasattr(module, node.attr):
            raise ValueError(f"policy_kwargs: unknown name {ast.unparse(node)!r} in {text!r}")
        return getattr(module, node.attr)
    if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "dict" and not node.args:
        return {kw.arg: _value(kw.value, text) for kw in node.keywords}
    return ast.literal_eval(node)


def _policy_kwargs(text: str | dict) -> dict[str, Any]:
    """rl-zoo3 writes policy_kwargs as ``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"``.

    Parsed without ``eval``: literals, nested ``dict(...)``, and torch names under ``nn.``,
    ``th.nn.``, ``th.optim.`` (and ``torch.``) only.
    """
    if isinstance(text, dict):
        return text
    node = ast.parse(str(text), mode="eval").body
    if not (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "dict"):
        raise ValueError(f"policy_kwargs must look like dict(key=value, ...), got {text!r}")
    if node.args:
        raise ValueError(f"policy_kwargs takes keyword arguments only, got {text!r}")
    return _value(node, str(text))


def algo_kwargs(entry: dict[str, Any]) -> dict[str, Any]:
    """An rl-zoo3 entry turned into keyword arguments of the SB3 constructor."""
    kwargs = {k: v for k, v in entry.items() if k not in _RUN_KEYS}
    for key in ("learning_rate", "clip_range"):
        value = kwargs.get(key)
        if isinstance(value, str) and value.startswith("lin_"):
            kwargs[key] = _linear(float(value[4:]))
    if "policy_kwargs" in kwargs:
        kwargs["policy_kwargs"] = _policy_kwargs(kwargs["policy_kwargs"])
    return kwargs


# ---------------------------------------------------------------------------- read-out
def read_tabular(
    agent: BaseAlgorithm,
    n_states: int,
    value_scale: float = 1.0,
    action_mask: np.ndarray | None = None,
) -> Learned:
    """Everything the agent's networks say about every state, exactly (no sampling).

    DQN: ``q_net`` on each state (SB3 one-hot encodes the Discrete observation inside the
    network) gives ``Q``; QR-DQN: the mean of its quantiles (what it acts greedily on).
    Actor-critics (PPO, A2C): the actor's action distribution gives ``probs`` and the critic
    gives ``V``; MaskablePPO's distribution is the one it samples from and predicts with,
    on the available actions of ``action_mask`` (``(n_states, n_actions)`` bool: a masked
    action gets probability exactly 0; a state with no available action, e.g. a final
    tic-tac-toe position, keeps all of them). Values are divided by ``value_scale`` (the
    reward scale the agent trained with) to be in the env's own units.
    """
    obs, _ = agent.policy.obs_to_tensor(np.arange(n_states))
    with torch.no_grad():
        if isinstance(agent, DQN):
            Q = agent.q_net(obs).cpu().numpy().astype(np.float64)
            return Learned(Q=Q / value_scale)
        if _is_contrib(agent, "QRDQN"):
            quantiles = agent.quantile_net(obs)  # (states, quantiles, actions)
            Q = quantiles.mean(dim=1).cpu().numpy().astype(np.float64)
            return Learned(Q=Q / value_scale)
        if _is_contrib(agent, "MaskablePPO"):
            masks = _masks(action_mask, n_states, agent.action_space.n)
            dist = agent.policy.get_distribution(obs, action_masks=masks)
        else:
            dist = agent.policy.get_distribution(obs)
        probs = dist.distribution.probs.cpu().numpy().astype(np.float64)
        values = agent.policy.predict_values(obs).cpu().numpy()[:, 0].astype(np.float64)
        values /= value_scale
    # float32 softmax rows are normalised in float64 so that they are exact distributions
    return Learned(V=values, probs=probs / probs.sum(axis=1, keepdims=True))


def _masks(action_mask: np.ndarray | None, n_states: int, n_actions: int) -> np.ndarray:
    """MaskablePPO's masks for every state: the model's, all true where a state has none."""
    if action_mask is None:
        return np.ones((n_states, n_actions), dtype=bool)
    masks = np.array(action_mask, dtype=bool)  # a writable copy: torch reads it
    if masks.shape != (n_states, n_actions):
        raise ValueError(
            f"action_mask must have shape ({n_states}, {n_actions}), got {masks.shape}"
        )
    masks[~masks.any(axis=1)] = True
    return masks


def read_control(agent: BaseAlgorithm, x: np.ndarray) -> LearnedControl:
    """A continuous actor's mean action (clipped to the action bounds, as ``predict``
    with ``deterministic=True`` acts) and its critic, at the states ``x``."""
    obs, _ = agent.policy.obs_to_tensor(np.asarray(x, dtype=np.float32).reshape(-1, 1))
    with torch.no_grad():
        mean = agent.policy.get_distribution(obs).distribution.mean.cpu().numpy()[:, 0]
        values = agent.policy.predict_values(obs).cpu().numpy()[:, 0]
    space = agent.action_space
    u = np.clip(mean.astype(np.float64), space.low[0], space.high[0])
    return LearnedControl(x=np.asarray(x, dtype=np.float64), u=u, V=values.astype(np.float64))


def read_out(agent: BaseAlgorithm, truth: Truth, value_scale: float = 1.0) -> Any:
    """What ``truth.judge`` takes, read off the agent's networks."""
    if truth.kind == "lq":  # a control law, read on the truth's grid of states
        return read_control(agent, truth.grid)
    model = getattr(truth, "model", None)  # a tabular truth's model carries the action sets
    mask = getattr(model, "action_mask", None)
    return read_tabular(agent, truth.n_states, value_scale, mask)


# ---------------------------------------------------------------------------- training
class GroundTruthCallback(BaseCallback):
    """Judges the agent against the exact truth every ``eval_freq`` environment steps.

    Each evaluation records ``truth/<metric>`` for every numeric metric (value error, policy
    agreement, the exact normalised score, ...) in SB3's logger and dumps it at the current
    timestep, so stdout, CSV and TensorBoard outputs all get a learning curve against the
    exact optimum. The same rows are kept in :attr:`history` (with ``optimal``: greedy
    policy optimal and normalised score >= 0.99). The final evaluation judges the trained
    network (SB3 calls callbacks before its last update, so it runs at training end).

    :attr:`first_optimal` is the first evaluated step with an optimal policy;
    :attr:`steps_to_optimal` the first step from which every later evaluation, the final
    one included, stayed optimal (``None`` if the final policy is not optimal).
    ``value_scale`` divides learned values first (see :func:`read_tabular`).
    """

    def __init__(
        self, truth: Truth, eval_freq: int = 1000, verbose: int = 0, value_scale: float = 1.0
    ) -> None:
        super().__init__(verbose)
        self.truth = truth
        self.eval_freq = check_int("eval_freq", eval_freq, low=1)
        self.value_scale = check_real("value_scale", value_scale, low=0.0, low_open=True)
        self.history: list[dict[str, Any]] = []
        self.last: Judgement | None = None
        self._last_eval = -1

    def evaluate(self) -> Judgement:
        learned = read_out(self.model, self.truth, self.value_scale)
        judgement = self.truth.judge(learned)
        row = curve_row(self.truth, judgement, self.num_timesteps)
        for key, value in row.items():
            if key not in ("timesteps", "optimal"):
                self.logger.record(f"truth/{key}", value)
        self.logger.dump(self.num_timesteps)
        if self.history and self.history[-1]["timesteps"] == row["timesteps"]:
            self.history.pop()  # the same step judged again, after the final update
        self.history.append(row)
        self.last = judgement
        self._last_eval = self.num_timesteps
        return judgement

    @property
    def first_optimal(self) -> int | None:
        return first_optimal(*self._flags())

    @property
    def steps_to_optimal(self) -> int | None:
        return optimal_since(*self._flags())

    def _flags(self) -> tuple[list[int], list[bool]]:
        return [r["timesteps"] for r in self.history], [r["optimal"] for r in self.history]

    def _on_training_start(self) -> None:
        self.evaluate()

    def _on_step(self) -> bool:
        if self.num_timesteps - self._last_eval >= self.eval_freq:
            self.evaluate()
        return True

    def _on_training_end(self) -> None:
        self.evaluate()


class OnlineCallback(BaseCallback):
    """Records what the agent earns while it learns: per vector step, the mean reward over
    the env copies and the fraction of copies whose action was optimal (``info["optimal"]``,
    which the bandit env reports), in the env's own reward units."""

    def __init__(self, value_scale: float = 1.0) -> None:
        super().__init__()
        self.value_scale = float(value_scale)
        self.rewards: list[float] = []
        self.optimal: list[float] = []

    def _on_step(self) -> bool:
        self.rewards.append(float(np.mean(self.locals["rewards"])) / self.value_scale)
        self.optimal.append(float(np.mean([bool(i.get("optimal")) for i in self.locals["infos"]])))
        return True


class ProgressCallback(BaseCallback):
    """A tqdm bar on stderr (stdout stays clean for ``--json``), showing the exact score.

    ``bar``: an open bar to advance instead (several trainings on one bar); it is left open.
    """

    def __init__(
        self, total: int, truth_cb: GroundTruthCallback | None = None, bar: Any = None
    ) -> None:
        super().__init__()
        self.total = total
        self.truth_cb = truth_cb
        self.bar = bar
        self._owns_bar = bar is None

    def _on_training_start(self) -> None:
        if self._owns_bar:
            self.bar = progress_bar(self.total)

    def _on_step(self) -> bool:
        self.bar.update(self.training_env.num_envs)
        if self.truth_cb is not None and self.truth_cb.history:
            self.bar.set_postfix(bar_postfix(self.truth_cb.history[-1]), refresh=False)
        return True

    def _on_training_end(self) -> None:
        if self._owns_bar:
            self.bar.close()


def bar_postfix(row: dict[str, Any]) -> dict[str, str]:
    """The exact score (and policy agreement, where the system has one) of a curve row, for
    a progress bar: metrics a system does not have (the LQ system's agreement, a prediction
    learner's score) are null in its rows and left out."""
    shown = {"score": ("normalized_score", ".3f"), "agree": ("policy_agreement", ".2f")}
    return {
        label: format(row[key], spec)
        for label, (key, spec) in shown.items()
        if row.get(key) is not None
    }


def progress_bar(total: int, desc: str | None = None) -> Any:
    """A tqdm bar on stderr, drawn on a terminal only (disable=None), so logs and CI output
    stay readable."""
    from tqdm import tqdm

    return tqdm(
        total=total, desc=desc, file=sys.stderr, unit="step", dynamic_ncols=True, disable=None
    )


def make_agent(
    algo: str,
    env_id: str,
    *,
    gamma: float,
    seed: int,
    hyperparams: dict[str, Any],
    log_dir: str | Path | None = None,
    verbose: int = 0,
    env_kwargs: dict[str, Any] | None = None,
) -> BaseAlgorithm:
    """An SB3 (or sb3-contrib) agent on a vectorised ``env_id`` with ``hyperparams`` (an
    rl-zoo3 entry). MaskablePPO reads each env copy's ``action_masks()`` through the vector
    env at every step.

    ``gamma`` is the env's textbook discount; an entry that sets another one is rejected,
    since the exact truth it is judged against uses the env's. The logger writes CSV (and
    stdout if ``verbose``) into ``log_dir``, and makes no folder of its own: SB3 otherwise
    makes one in the system temp dir. (torch itself may keep a compile cache there; set
    ``TORCHINDUCTOR_CACHE_DIR`` to move it.) ``env_kwargs`` go to ``gymnasium.make``.
    """
    cls = algo_class(algo)
    entry = dict(hyperparams)
    unsupported = sorted(_UNSUPPORTED & set(entry))
    if unsupported:
        raise ValueError(f"{env_id}: hyperparameter keys {unsupported} are not supported here")
    if "gamma" in entry and abs(float(entry["gamma"]) - gamma) > 1e-12:
        raise ValueError(
            f"hyperparameters for {env_id} set gamma={entry['gamma']}, but the exact truth "
            f"uses the env's gamma={gamma}"
        )
    entry["gamma"] = gamma
    torch.set_num_threads(1)  # fastest for small MLPs on few cores
    wrappers = _wrappers(entry.get("env_wrapper") or [])
    venv = make_vec_env(
        env_id,
        n_envs=int(entry.get("n_envs", 1)),
        seed=seed,
        env_kwargs=env_kwargs,
        wrapper_class=_Wrap(wrappers) if wrappers else None,
    )
    agent = cls(
        entry.get("policy", "MlpPolicy"),
        venv,
        seed=seed,
        device="cpu",
        verbose=verbose,
        **algo_kwargs(entry),
    )
    if log_dir is None:
        outputs = [HumanOutputFormat(sys.stdout)] if verbose else []
        agent.set_logger(Logger(folder=None, output_formats=outputs))
    else:
        formats = (["stdout"] if verbose else []) + ["csv"]
        agent.set_logger(configure(str(log_dir), formats))
    return agent

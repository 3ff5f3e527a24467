"""The result of one ``compare`` run: what was trained, and how far it ended from the truth.

Below the figures and the sweeps (they read it), above the truths (its summary is the
text of its kind's truth, :data:`baselines.truth.TRUTHS`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from baselines.files import jsonable
from baselines.truth import TRUTHS, Judgement

__all__ = ["REQUIRED_KEYS", "Comparison"]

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
        kind: the kind of system judged (:attr:`baselines.truth.Truth.kind`); None (a
            result built by hand) reads it off the metrics.
        env_kwargs: the keyword arguments the env was made with (``{}``: the shipped env).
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
    kind: str | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the required keys at the top level, then everything else;
        ``env_kwargs`` only if the env was made with some (so a shipped env's result has
        the keys it always had)."""
        kwargs = {k: _plain(v) for k, v in self.env_kwargs.items()}
        made = {"env_kwargs": kwargs} if kwargs else {}
        return {
            "env_id": self.env_id,
            "algo": self.algo,
            "timesteps": self.timesteps,
            "seed": self.seed,
            **made,
            "gamma": self.gamma,
            **self.metrics,
            "wall_seconds": self.wall_seconds,
            "steps_to_optimal": self.steps_to_optimal,
            "first_optimal": self.first_optimal,
            "timesteps_trained": self.timesteps_trained,
            "hyperparams": {k: jsonable(v) for k, v in self.hyperparams.items()},
            "curve": self.curve,
        }

    def summary(self) -> str:
        """The text ``rlbasics compare`` prints: written by the truth of this kind."""
        return TRUTHS[self.kind or _kind_of_metrics(self.metrics)].summarize(self)


def _plain(value: Any) -> Any:
    """An env keyword argument as JSON holds it: a tuple or array (a ``desc``) as a list."""
    if hasattr(value, "tolist"):  # a NumPy array or scalar
        value = value.tolist()
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return jsonable(value)


def _kind_of_metrics(metrics: dict[str, Any]) -> str:
    """The kind of a result built by hand without ``kind`` (compare always sets it): read
    off its metrics, as summaries were chosen before results carried their kind."""
    if "tasks" in metrics:
        return "bandit"
    return "lq" if "theta1" in metrics else "tabular"

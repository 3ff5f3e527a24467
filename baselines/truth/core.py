"""What every truth shares: the judgement, the learned estimates, the verdict's rules.

The bottom of :mod:`baselines.truth` (it imports only numpy): the :class:`Truth` protocol
each kind of system implements, the greedy set (exact ties), the normalised score, the
learning-curve row and the two "optimal since" rules every learner is read by.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: The version of the judging rules. A sweep's run ids include it, so rows a store holds
#: from older rules are redone, not reused (2: ties judged as sets, actors' verdicts need
#: their stochastic policy within 1%).
JUDGE = 2


def first_optimal(steps: list[int], optimal: list[bool]) -> int | None:
    """The first evaluated step at which the learner was optimal (None: never)."""
    return next((t for t, ok in zip(steps, optimal, strict=True) if ok), None)


def optimal_since(steps: list[int], optimal: list[bool]) -> int | None:
    """The first evaluated step from which every later evaluation, the last included, was
    optimal (None if the last was not)."""
    since = None
    for t, ok in zip(steps, optimal, strict=True):
        since = (t if since is None else since) if ok else None
    return since


def curve_row(truth: Truth, judgement: Judgement, timesteps: int) -> dict[str, Any]:
    """One learning-curve row: ``timesteps``, every numeric metric, and ``optimal`` (the
    judgement's ``reached_optimum``)."""
    row: dict[str, Any] = {"timesteps": int(timesteps)}
    row.update(
        {
            k: v
            for k, v in judgement.metrics.items()
            if isinstance(v, int | float) and k != "reached_optimum"
        }
    )
    verdict = judgement.metrics.get("reached_optimum")
    row["optimal"] = bool(truth.reached_optimum(judgement) if verdict is None else verdict)
    return row


def greedy_actions(scores: ArrayLike, available: ArrayLike | None = None) -> NDArray[np.bool_]:
    """``(S, A)`` bool: in each state, the *set* of available actions at the learner's maximum.

    Ties are exact: two actions are tied when their scores are equal as float64 numbers (a
    float32 network output is converted first), with no tolerance, because that is the
    learner's own argmax — the tabular learners break ties at random among exactly equal
    values, and a learner whose values differ in the last bit has made a choice. A NaN score
    is never at the maximum (−inf is, where every number is −inf); a state where no available
    score is a number (all NaN) has no preference: every available action is in its set. A
    table that was never updated is therefore the uniform random policy, never action 0.
    """
    scores = np.asarray(scores, dtype=np.float64)
    if scores.ndim == 1:
        scores = scores[None, :]
    available = np.ones(scores.shape, bool) if available is None else np.asarray(available, bool)
    if available.shape != scores.shape:
        raise ValueError(f"scores have shape {scores.shape}, the action mask {available.shape}")
    numbers = available & ~np.isnan(scores)
    masked = np.where(numbers, scores, -np.inf)
    chosen = numbers & (masked == masked.max(axis=1, keepdims=True))
    none = ~chosen.any(axis=1)
    chosen[none] = available[none]
    return chosen


def uniform_over(actions: NDArray[np.bool_]) -> NDArray[np.float64]:
    """``(S, A)`` probabilities uniform over each row's True entries (rows without any are
    uniform over all actions; no solver reads them: they belong to terminal states)."""
    actions = np.asarray(actions, bool)
    counts = actions.sum(axis=1, keepdims=True)
    return np.where(counts > 0, actions / np.maximum(counts, 1), 1.0 / actions.shape[1])


def agreement(chosen: NDArray[np.bool_], optimal: NDArray[np.bool_]) -> NDArray[np.float64]:
    """``(S,)``: the fraction of each state's greedy set that is optimal — the probability
    that the policy uniform over the set picks an optimal action there."""
    return (chosen & optimal).sum(axis=1) / np.maximum(chosen.sum(axis=1), 1)


@dataclass(frozen=True)
class Learned:
    """What a learner exposes about one tabular env, every array indexed by state.

    Attributes:
        Q: ``(S, A)`` learned action values (DQN, Q-learning), or None.
        V: ``(S,)`` learned state values (a critic, TD prediction), or None.
        probs: ``(S, A)`` the learner's own action distribution (PPO), or None; when None
            the learner's policy is greedy in ``Q``.
        evaluates: ``(S, A)`` for a prediction learner (TD(0), Monte Carlo prediction):
            the fixed policy whose values ``V`` estimates; ``V`` is then judged against
            ``v_π`` of that policy, and there is no learned policy to judge.
    """

    Q: NDArray[np.float64] | None = None
    V: NDArray[np.float64] | None = None
    probs: NDArray[np.float64] | None = None
    evaluates: NDArray[np.float64] | None = None


@dataclass(frozen=True)
class Judgement:
    """Metrics (JSON-ready floats and ints) and the arrays they were computed from."""

    metrics: dict[str, Any]
    arrays: dict[str, NDArray] = field(default_factory=dict)


class Truth(Protocol):
    """What :func:`~baselines.compare.compare` needs from a system's exact solution: one
    class per kind of system owns what differs between kinds in judging a learner (the
    metrics, the verdict, the text, which figures), so the writer and the summary never ask
    which kind they hold. (Which learners fit a kind is the planner's question, and how an
    SB3 agent is read out the read-out's: they ask :attr:`kind`, decided once by
    :func:`~baselines.truth.select.kind_of`.)"""

    #: The kind of system: ``"tabular"``, ``"bandit"``, ``"lq"`` or ``"rollout"`` (no exact
    #: model) (:data:`~baselines.truth.select.TRUTHS`' keys).
    kind: ClassVar[str]
    #: Whether the discount is the system's own (a bandit's 0, the LQ system's 1) rather
    #: than the user's to choose.
    gamma_fixed: ClassVar[bool]
    gamma: float

    @property
    def n_states(self) -> int:
        """How many observations a learner is read out on (0 … n_states − 1)."""
        ...

    def judge(self, learned: Any) -> Judgement: ...

    def reached_optimum(self, judgement: Judgement) -> bool: ...

    def report(self, judgement: Judgement) -> str: ...

    def figures(self) -> tuple[str, ...]:
        """The pictures of a judgement ``compare --out`` draws besides the learning curve,
        by name (:mod:`baselines.plots` draws each)."""
        ...

    @staticmethod
    def summarize(run: RunSummary) -> str:
        """The text ``rlbasics compare`` prints for a finished run of this kind."""
        ...


class RunSummary(Protocol):
    """What a summary reads of a finished run (a :class:`~baselines.compare.Comparison`)."""

    env_id: str
    algo: str
    timesteps: int
    seed: int
    wall_seconds: float
    metrics: dict[str, Any]
    steps_to_optimal: int | None
    first_optimal: int | None


def run_header(run: RunSummary, budget: str | None = None) -> str:
    """A summary's first line: what ran, on what budget, and how long it took."""
    budget = f"{run.timesteps} steps" if budget is None else budget
    return f"{run.env_id}  {run.algo}  {budget}  seed {run.seed}  {run.wall_seconds:.1f} s"


def reached(run: RunSummary) -> str:
    """When the learner first came within 1%, and from when it stayed there."""
    text = "never" if run.first_optimal is None else f"first at step {run.first_optimal}"
    if run.steps_to_optimal is not None:
        text += f", from step {run.steps_to_optimal} to the end"
    return text


def normalized_score(J: float, optimal: float, uniform: float) -> float:
    """(J − J(uniform)) / (J* − J(uniform)): 1 for optimal, 0 for uniform random; 1 when
    every policy is as good as random (nothing to learn)."""
    span = optimal - uniform
    if abs(span) < 1e-12:
        return 1.0
    return (J - uniform) / span


def with_verdict(truth: Truth, judgement: Judgement) -> Judgement:
    """``judgement`` with its verdict, ``metrics["reached_optimum"]`` (a bool)."""
    judgement.metrics["reached_optimum"] = bool(truth.reached_optimum(judgement))
    return judgement


def side_by_side(blocks: list[tuple[str, str]], gap: int = 4) -> str:
    """Titled text blocks side by side, ``gap`` spaces apart."""
    columns = [[title, *text.splitlines()] for title, text in blocks]
    widths = [max(len(line) for line in col) for col in columns]
    height = max(len(col) for col in columns)
    lines = []
    for i in range(height):
        cells = [
            (col[i] if i < len(col) else "").ljust(w)
            for col, w in zip(columns, widths, strict=True)
        ]
        lines.append((" " * gap).join(cells).rstrip())
    return "\n".join(lines)

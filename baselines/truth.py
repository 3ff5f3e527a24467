"""Exact truth for judging learners: what an agent learned, held against the exact solution.

A *truth* knows an environment's exact optimum and turns whatever a learner exposes into a
:class:`Judgement`: a flat dict of metrics (the keys ``rlbasics compare --json`` prints)
plus the arrays behind them. :func:`compare <baselines.compare.compare>` only talks to
this interface, so systems with another notion of truth (a bandit's q*, the LQ system's
Riccati solution) plug in with their own ``truth_for`` entry instead of a second code path.

For tabular envs, :class:`TabularTruth` judges *learned estimates* (action values ``Q̂``,
state values ``V̂``, a policy ``π(a|s)``) exactly, by policy evaluation on the model:
there is no Monte Carlo noise in any number it reports.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rl_envs import TabularModel
from rl_envs.checks import check_gamma
from rl_envs.envs.base import TabularEnv
from rl_envs.solvers import (
    ImproperPolicyError,
    Solution,
    improper_states,
    policy_evaluation,
    policy_iteration,
    reachable_states,
)
from rl_envs.text import format_grid, policy_symbols, symbol_grid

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
    """What :func:`~baselines.compare.compare` needs from a system's exact solution."""

    gamma: float

    @property
    def n_states(self) -> int:
        """How many observations a learner is read out on (0 … n_states − 1)."""
        ...

    def judge(self, learned: Any) -> Judgement: ...

    def reached_optimum(self, judgement: Judgement) -> bool: ...

    def report(self, judgement: Judgement) -> str: ...


@dataclass(frozen=True)
class TabularTruth:
    """The exact solution of a tabular env, and exact judging of learned estimates.

    Conventions (also in the README):

    * The learner's *greedy* choice in a state is the set of available actions at its
      largest learned ``Q`` (or ``probs``), exact ties included (:func:`greedy_actions`);
      the greedy policy judged is uniform over that set: what a mask-aware deployment that
      breaks ties at random does. ``policy_agreement`` is the mean, over non-terminal
      states, of the fraction of the set that is optimal; ``tied_states`` counts the states
      whose set has several actions. A learner that never updated its table scores as
      the uniform random policy: ``normalized_score`` 0, never ``reached_optimum``.
    * A *stochastic* policy (``probs``) is evaluated as the environment executes it,
      including any probability it puts on unavailable actions (which then do what the
      model's ``P`` says: the recycling robot's recharge-in-high waits).
    * Under γ = 1 a learned policy that never terminates from some state has no finite
      value; it is then evaluated over the env's time limit (``horizon``), and
      ``improper_states`` counts the states it never leaves the room from.
    * ``value_error_*`` compare a learner's values with what they estimate: ``V*`` for
      value-based learners (from ``Q``), ``V^π`` of the learner's own policy for a critic
      that comes with ``probs`` (an actor-critic's critic evaluates its actor).
    """

    env: TabularEnv
    gamma: float
    horizon: int
    solution: Solution
    return_optimal: float
    return_uniform: float

    @classmethod
    def from_env(cls, env: Any, gamma: float | None = None) -> TabularTruth:
        """The truth of an RLBasics tabular env (under its textbook gamma unless ``gamma``
        is given) or of a gymnasium toy_text env (``FrozenLake-v1``, ``CliffWalking-v1``,
        ``Taxi-v3``: the model :meth:`TabularModel.from_toy_text` reads off its ``P``
        table; ``gamma`` is then required, as such an env has no textbook discount)."""
        base = getattr(env, "unwrapped", env)
        spec = getattr(env, "spec", None) or getattr(base, "spec", None)
        if is_toy_text(base):
            if gamma is None:
                name = getattr(spec, "id", None) or type(base).__name__
                raise ValueError(f"{name} has no textbook gamma: give one (gamma=...)")
            # its states are not cells of an RLBasics layout: the start-state report
            base = TabularEnv(TabularModel.from_toy_text(base), None, gamma=gamma)
        if not isinstance(base, TabularEnv):
            raise TypeError(
                f"{type(base).__name__} has no exact tabular model (env.unwrapped.model); "
                "an exact truth needs an RLBasics tabular env, a gymnasium toy_text env "
                "(FrozenLake, CliffWalking, Taxi) or a system with its own truth"
            )
        horizon = getattr(spec, "max_episode_steps", None) or 1000
        gamma = base.gamma if gamma is None else check_gamma(gamma)
        model = base.model
        sol = policy_iteration(model, gamma=gamma)
        uniform = uniform_over(model.action_mask)  # the policy of a table that never learned
        v_uniform = _evaluate(model, uniform, gamma, horizon)[0]
        return cls(
            env=base,
            gamma=gamma,
            horizon=int(horizon),
            solution=sol,
            return_optimal=float(model.initial @ sol.V),
            return_uniform=float(model.initial @ v_uniform),
        )

    @property
    def model(self) -> TabularModel:
        return self.env.model

    @property
    def n_states(self) -> int:
        return self.model.n_states

    # ------------------------------------------------------------------ judging
    def normalized_score(self, J: float) -> float:
        """(J(π) − J(uniform)) / (J(π*) − J(uniform)): 1 for optimal, 0 for uniform random."""
        span = self.return_optimal - self.return_uniform
        if abs(span) < 1e-12:  # every policy is as good as random: nothing to learn
            return 1.0
        return (J - self.return_uniform) / span

    def judge(self, learned: Learned) -> Judgement:
        """Every metric of ``learned``, exactly; ``metrics["reached_optimum"]`` is the verdict.

        The learner's greedy choice in a state is the set of available actions at its
        maximum (:func:`greedy_actions`); the *greedy policy* evaluated exactly is uniform
        over that set, and ``policy_agreement`` averages, over the non-terminal states, the
        fraction of the set that is optimal. A constant ``Q`` is therefore the uniform random
        policy (``normalized_score`` exactly 0), and ``tied_states`` counts the non-terminal
        states whose set has more than one action.
        """
        if learned.evaluates is not None:
            return self._judge_prediction(learned)
        m, sol = self.model, self.solution
        live = ~m.terminal
        mask = m.action_mask
        if learned.Q is None and learned.probs is None:
            raise ValueError("learned needs Q (a value-based learner) or probs (a policy)")
        scores = np.asarray(learned.Q if learned.probs is None else learned.probs, dtype=float)
        if scores.shape != mask.shape:
            what = "Q" if learned.probs is None else "probs"
            raise ValueError(f"{what} must have shape {mask.shape} (states, actions), got "
                             f"{scores.shape}")  # fmt: skip
        chosen = greedy_actions(scores, mask)  # available actions only
        greedy = uniform_over(chosen)
        V_greedy, improper = _evaluate(m, greedy, self.gamma, self.horizon)
        J_greedy = float(m.initial @ V_greedy)
        agree = agreement(chosen, sol.optimal_actions)
        sizes = chosen.sum(axis=1)
        metrics: dict[str, Any] = {
            "policy_agreement": float(agree[live].mean()),
            "policy_value_gap_max": float(np.max(sol.V[live] - V_greedy[live])),
            "normalized_score": self.normalized_score(J_greedy),
            "return_greedy": J_greedy,
            "return_optimal": self.return_optimal,
            "return_uniform": self.return_uniform,
            "improper_states": improper,
            "tied_states": int((sizes[live] > 1).sum()),
            "wrong_states": [int(s) for s in np.flatnonzero(live & (agree < 1.0))],
        }
        # the states the greedy policy itself reaches from the start: where its values matter
        on = reachable_states(m, greedy) & live
        metrics.update(
            states_on_policy=int(on.sum()),
            policy_agreement_on_policy=float(agree[on].mean()) if on.any() else 1.0,
        )
        arrays: dict[str, NDArray] = {
            "V_star": sol.V,
            "greedy_mask": chosen,
            "greedy_policy": greedy,
            "V_greedy": V_greedy,
        }
        if not mask.all():
            # what the agent itself does (its maximum over all its outputs), as the env
            # executes it
            deployed = uniform_over(greedy_actions(scores))
            V_dep, _ = _evaluate(m, deployed, self.gamma, self.horizon, executed=True)
            metrics["normalized_score_unmasked"] = self.normalized_score(float(m.initial @ V_dep))

        if learned.Q is not None:
            Q = np.where(mask, np.asarray(learned.Q, dtype=float), -np.inf)
            V_hat = Q.max(axis=1)
            pairs = live[:, None] & mask
            q_err = np.abs(Q[pairs] - sol.Q[pairs])
            # Q̂ − Q* on the greedy actions, averaged over each state's set, then the states
            signed = np.where(chosen, Q - np.where(mask, sol.Q, 0.0), 0.0).sum(axis=1)
            signed /= np.maximum(sizes, 1)
            metrics.update(
                q_error_max=float(q_err.max()),
                q_error_mean=float(q_err.mean()),
                signed_q_error_mean=float(signed[live].mean()),
            )
            arrays.update(Q_hat=Q, Q_star=sol.Q)
            target = sol.V
        if learned.probs is not None:
            probs = np.asarray(learned.probs, dtype=float)
            V_pi, improper_pi = _evaluate(m, probs, self.gamma, self.horizon, executed=True)
            J_pi = float(m.initial @ V_pi)
            metrics.update(
                normalized_score_stochastic=self.normalized_score(J_pi),
                return_stochastic=J_pi,
                stochastic_policy_value_gap_max=float(np.max(sol.V[live] - V_pi[live])),
                improper_states_stochastic=improper_pi,
            )
            arrays.update(probs=probs, V_pi=V_pi)
            target = V_pi
        if learned.V is not None or learned.Q is not None:
            V_hat = np.asarray(learned.V, dtype=float) if learned.V is not None else V_hat
            err = (V_hat - target)[live]
            metrics.update(
                value_error_max=float(np.abs(err).max()),
                value_error_mean=float(np.abs(err).mean()),
                value_error_signed_mean=float(err.mean()),
                value_error_vs_optimal_max=float(np.abs(V_hat - sol.V)[live].max()),
                value_error_on_policy_max=float(np.abs(V_hat - target)[on].max(initial=0.0)),
            )
            arrays.update(V_hat=V_hat)
        return _verdict(self, Judgement(metrics=metrics, arrays=arrays))

    def _judge_prediction(self, learned: Learned) -> Judgement:
        """A prediction learner's ``V`` against the exact ``v_π`` of the policy it evaluates.

        ``policy_agreement``, ``normalized_score`` and ``policy_value_gap_max`` are None
        (nothing is controlled); ``value_error_relative`` is the largest error over the
        largest ``|v_π|``.
        """
        m = self.model
        live = ~m.terminal
        V_pi, improper = _evaluate(m, learned.evaluates, self.gamma, self.horizon, executed=True)
        V_hat = np.asarray(learned.V, dtype=float)
        err = (V_hat - V_pi)[live]
        scale = max(float(np.abs(V_pi[live]).max()), 1e-12)
        metrics: dict[str, Any] = {
            "policy_agreement": None,
            "policy_value_gap_max": None,
            "normalized_score": None,
            "value_error_max": float(np.abs(err).max()),
            "value_error_mean": float(np.abs(err).mean()),
            "value_error_signed_mean": float(err.mean()),
            "value_error_relative": float(np.abs(err).max()) / scale,
            "return_evaluated": float(m.initial @ V_pi),
            "improper_states": improper,
        }
        arrays = {"V_pi": V_pi, "V_hat": V_hat, "evaluates": np.asarray(learned.evaluates)}
        return _verdict(self, Judgement(metrics=metrics, arrays=arrays))

    def reached_optimum(self, judgement: Judgement) -> bool:
        """Greedy policy optimal in every state and within 1% of the optimal return; for an
        actor (``probs``) also its own stochastic policy, the one it executes, within 1% (an
        untrained actor's near-uniform probabilities have an argmax too, which on a small
        env can be optimal by chance); for a prediction learner, every value within 1% of
        the largest ``|v_π|``."""
        m = judgement.metrics
        if m["policy_agreement"] is None:
            return m["value_error_relative"] <= 0.01
        stochastic = m.get("normalized_score_stochastic", 1.0)
        return m["policy_agreement"] == 1.0 and min(m["normalized_score"], stochastic) >= 0.99

    # ------------------------------------------------------------------ text
    def report(self, judgement: Judgement) -> str:
        """Text grids: exact vs learned values, then all optimal vs the learned greedy actions."""
        env, a = self.env, judgement.arrays
        if env.layout is None:
            return _start_table(self, judgement)
        if "evaluates" in a:
            return _side_by_side(
                [
                    ("v_π (exact)", format_grid(env.to_grid(a["V_pi"]))),
                    ("V̂ (learned)", format_grid(env.to_grid(a["V_hat"]))),
                ]
            )
        values = [("V* (exact)", format_grid(env.to_grid(a["V_star"])))]
        if "V_hat" in a:
            values.append(("V̂ (learned)", format_grid(env.to_grid(a["V_hat"]))))
        if "V_pi" in a:
            values.append(("V^π (exact, learned π)", format_grid(env.to_grid(a["V_pi"]))))
        policies = [
            ("optimal actions", symbol_grid(policy_symbols(env, self.solution.optimal_actions))),
            ("learned greedy", symbol_grid(policy_symbols(env, a["greedy_mask"]))),
        ]
        return _side_by_side(values) + "\n\n" + _side_by_side(policies)


def _verdict(truth: Truth, judgement: Judgement) -> Judgement:
    """``judgement`` with its verdict, ``metrics["reached_optimum"]`` (a bool)."""
    judgement.metrics["reached_optimum"] = bool(truth.reached_optimum(judgement))
    return judgement


def _start_table(truth: TabularTruth, judgement: Judgement) -> str:
    """For envs whose states are not cells of a grid: the most likely start state, its
    exact and learned action values, and the counts behind the on-policy metrics."""
    m, a, mt = truth.model, judgement.arrays, judgement.metrics
    s = int(np.argmax(m.initial))
    names = m.action_names or tuple(f"a{k}" for k in range(m.n_actions))
    lines = [f"start state {s}:"]
    if "evaluates" in a:
        lines.append(f"  v_π = {a['V_pi'][s]:.6g}   V̂ = {a['V_hat'][s]:.6g}")
        return "\n".join(lines)
    lines.append(f"  {'action':<10} {'q* (exact)':>12} {'Q̂ (learned)':>12}")
    for k in np.flatnonzero(m.action_mask[s]):
        learned = f"{a['Q_hat'][s, k]:12.6g}" if "Q_hat" in a else f"{'':>12}"
        mark = " *" if truth.solution.optimal_actions[s, k] else ""
        mark += " <- greedy" if a["greedy_mask"][s, k] else ""
        lines.append(f"  {names[k]:<10} {truth.solution.Q[s, k]:12.6g} {learned}{mark}")
    lines.append(
        f"greedy policy: agreement {mt['policy_agreement_on_policy']:.1%} on the "
        f"{mt['states_on_policy']} non-terminal states it reaches "
        f"({mt['policy_agreement']:.1%} on all {int((~m.terminal).sum())}; tied in "
        f"{mt['tied_states']}); * = optimal"
    )
    return "\n".join(lines)


def _evaluate(
    model: TabularModel, policy: NDArray, gamma: float, horizon: int, *, executed: bool = False
) -> tuple[NDArray[np.float64], int]:
    """Exact value of ``policy``; over ``horizon`` steps if it never terminates (γ = 1).

    ``executed=True`` evaluates a stochastic policy as the env executes it: probability on
    unavailable actions does what the model's ``P`` says for them.
    """
    if executed and not model.action_mask.all():
        model = TabularModel(P=model.P, R=model.R, terminal=model.terminal, initial=model.initial)
    try:
        return policy_evaluation(model, policy, gamma=gamma), 0
    except ImproperPolicyError:
        stuck = improper_states(model, policy)
        return policy_evaluation(model, policy, gamma=gamma, horizon=horizon), int(stuck.size)


def _side_by_side(blocks: list[tuple[str, str]], gap: int = 4) -> str:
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


# ---------------------------------------------------------------------------- bandits
@dataclass(frozen=True)
class BanditTaskTruth:
    """One bandit task's exact truth: its arms' true values q*(a).

    A bandit is a one-step problem (γ = 0, one observation), so the exact value of a policy
    π is Σ_a π(a) q*(a); the optimum is max_a q*(a) and uniform random earns the mean of q*.
    Learned ``Q`` (one row) is compared arm by arm with q*; a critic ``V`` (PPO) with the
    exact value of its own actor.
    """

    q_star: NDArray[np.float64]
    gamma: float = 0.0
    n_states: int = 1

    @property
    def return_optimal(self) -> float:
        return float(self.q_star.max())

    @property
    def return_uniform(self) -> float:
        return float(self.q_star.mean())

    def normalized_score(self, J: float) -> float:
        """(J − mean q*) / (max q* − mean q*): 1 for the best arm, 0 for uniform random."""
        span = self.return_optimal - self.return_uniform
        return 1.0 if span < 1e-12 else (J - self.return_uniform) / span

    def judge(self, learned: Learned) -> Judgement:
        """The greedy choice is the set of arms at the learner's maximum (exact ties, as in
        :func:`greedy_actions`), played uniformly: ``return_greedy`` is the mean q* over the
        set and ``policy_agreement`` the fraction of the set that is a best arm."""
        q = self.q_star
        if learned.Q is None and learned.probs is None:
            raise ValueError("learned needs Q (a value-based learner) or probs (a policy)")
        scores = np.asarray(learned.Q if learned.probs is None else learned.probs, dtype=float)
        scores = scores.reshape(-1)
        if scores.size != q.size:
            raise ValueError(f"expected {q.size} values (one per arm), got {scores.size}")
        chosen = greedy_actions(scores)[0]
        best = self.return_optimal
        J_greedy = float(q[chosen].mean())
        metrics: dict[str, Any] = {
            "policy_agreement": float((q[chosen] == best).mean()),
            "policy_value_gap_max": best - J_greedy,
            "normalized_score": self.normalized_score(J_greedy),
            "return_greedy": J_greedy,
            "return_optimal": best,
            "return_uniform": self.return_uniform,
            "tied_states": int(chosen.sum() > 1),
        }
        arrays: dict[str, NDArray] = {"q_star": q, "greedy_mask": chosen}
        if learned.Q is not None:
            Q = np.asarray(learned.Q, dtype=float).reshape(-1)
            err = Q - q
            metrics.update(
                q_error_max=float(np.abs(err).max()),
                q_error_mean=float(np.abs(err).mean()),
                signed_q_error_mean=float(err[chosen].mean()),
                value_error_max=abs(float(Q.max()) - best),
                value_error_mean=abs(float(Q.max()) - best),
                value_error_signed_mean=float(Q.max()) - best,
            )
            arrays["Q_hat"] = Q
        if learned.probs is not None:
            probs = np.asarray(learned.probs, dtype=float).reshape(-1)
            J = float(probs @ q)
            metrics.update(
                normalized_score_stochastic=self.normalized_score(J),
                return_stochastic=J,
                optimal_action_probability=float(probs[q == best].sum()),
            )
            arrays["probs"] = probs
            if learned.V is not None:
                err_v = float(np.asarray(learned.V, dtype=float).reshape(-1)[0]) - J
                metrics.update(
                    value_error_max=abs(err_v),
                    value_error_mean=abs(err_v),
                    value_error_signed_mean=err_v,
                )
        return _verdict(self, Judgement(metrics=metrics, arrays=arrays))

    def reached_optimum(self, judgement: Judgement) -> bool:
        """Every arm of the greedy set a best arm; for an actor (``probs``) also its own
        stochastic policy within 1% (normalised score ≥ 0.99)."""
        m = judgement.metrics
        return m["policy_agreement"] == 1.0 and m.get("normalized_score_stochastic", 1.0) >= 0.99

    def report(self, judgement: Judgement) -> str:
        a = judgement.arrays
        rows = [f"{'arm':>4} {'q*':>8}" + (f" {'Q̂':>8}" if "Q_hat" in a else "")
                + (f" {'π':>7}" if "probs" in a else "")]  # fmt: skip
        for arm, value in enumerate(a["q_star"]):
            line = f"{arm:>4} {value:8.3f}"
            if "Q_hat" in a:
                line += f" {a['Q_hat'][arm]:8.3f}"
            if "probs" in a:
                line += f" {a['probs'][arm]:7.3f}"
            marks = ("best" if value == a["q_star"].max() else "") + (
                " greedy" if a["greedy_mask"][arm] else ""
            )
            rows.append(f"{line}  {marks.strip()}".rstrip())
        return "\n".join(rows)


def aggregate(judgements: list[Judgement]) -> dict[str, Any]:
    """Metrics of several independent tasks as one row: ``*_max`` keys take the maximum,
    ``tied_states`` the sum (tasks with a tie), ``reached_optimum`` holds if it holds on
    every task, every other number is the mean over tasks (``policy_agreement``: the mean
    fraction of the greedy set that is a best arm)."""
    first = judgements[0].metrics
    keys = [k for k, v in first.items() if isinstance(v, int | float) and not isinstance(v, bool)]
    out: dict[str, Any] = {}
    for key in keys:
        values = [j.metrics[key] for j in judgements]
        if key == "tied_states":
            out[key] = int(np.sum(values))
        else:
            out[key] = float(np.max(values) if key.endswith("_max") else np.mean(values))
    out["reached_optimum"] = all(j.metrics["reached_optimum"] for j in judgements)
    return out


# ---------------------------------------------------------------------------- LQ system
@dataclass(frozen=True)
class LearnedControl:
    """A continuous control law read off a learner: its mean action ``u`` at the states
    ``x`` (a grid), and its critic ``V`` there if it has one."""

    x: NDArray[np.float64]
    u: NDArray[np.float64]
    V: NDArray[np.float64] | None = None


@dataclass(frozen=True)
class LQTruth:
    """The exact optimum of the LQ system over the env's horizon, and exact judging of a
    learned control law.

    The learned u(x) on ``grid`` is fitted by least squares with an affine law θ1 x + θ2
    (exact when the actor is linear, as the shipped PPO's is; ``affine_residual_max`` says
    how far a nonlinear actor is from it) and that law is evaluated exactly. The score is
    J*/J(θ): 1 at the optimum, 0.99 for 1% more expected cost. J* is the time-varying
    Riccati optimum; ``return_best_stationary`` what a policy blind to t can reach. The
    exact evaluation ignores the env's action bound (±``max_action``): that bound binds the
    optimum with probability ~4e-23 per episode, but for a law that saturates it the number is
    the unclipped linear-Gaussian value (−∞ for an unstable law), not the env's return.
    ``policy_agreement`` and the value errors have no meaning here and are None.
    """

    system: Any
    horizon: int
    gamma: float
    return_optimal: float
    theta_best: NDArray[np.float64]
    return_best_stationary: float
    riccati_gains: NDArray[np.float64]
    grid: NDArray[np.float64]
    n_states: int = 0

    @classmethod
    def from_env(cls, env: Any) -> LQTruth:
        from rl_envs.solvers import lq_best_stationary, lq_solve

        base = env.unwrapped
        sol = lq_solve(base.system, horizon=base.horizon)
        theta, J_best = lq_best_stationary(base.system, horizon=base.horizon)
        spread = 3 * max(base.system.x0_std, 1e-3)  # the states x0 visits, ±3 std
        grid = base.system.x0_mean + np.linspace(-spread, spread, 61)
        return cls(base.system, base.horizon, 1.0, sol.expected_return, theta, J_best,
                   sol.gains, grid)  # fmt: skip

    def judge(self, learned: LearnedControl) -> Judgement:
        from rl_envs.solvers import lq_evaluate

        x, u = np.asarray(learned.x, dtype=float), np.asarray(learned.u, dtype=float)
        design = np.stack([x, np.ones_like(x)], axis=1)
        theta = np.linalg.lstsq(design, u, rcond=None)[0]
        J = lq_evaluate(self.system, theta, horizon=self.horizon)
        u_star = self.riccati_gains[0, 0] * x + self.riccati_gains[0, 1]
        metrics: dict[str, Any] = {
            "policy_agreement": None,
            "value_error_max": None,
            "value_error_mean": None,
            "policy_value_gap_max": float(self.return_optimal - J),
            "normalized_score": float(self.return_optimal / J) if J < 0 else 0.0,
            "return_greedy": float(J),
            "return_optimal": self.return_optimal,
            "return_best_stationary": self.return_best_stationary,
            "theta1": float(theta[0]),
            "theta2": float(theta[1]),
            "theta1_best": float(self.theta_best[0]),
            "theta2_best": float(self.theta_best[1]),
            "control_error_max": float(np.abs(u - u_star).max()),
            "affine_residual_max": float(np.abs(design @ theta - u).max()),
        }
        arrays = {"x": x, "u": u, "u_star": u_star, "theta": theta}
        return _verdict(self, Judgement(metrics=metrics, arrays=arrays))

    def reached_optimum(self, judgement: Judgement) -> bool:
        return judgement.metrics["normalized_score"] >= 0.99

    def report(self, judgement: Judgement) -> str:
        a, m = judgement.arrays, judgement.metrics
        lines = [
            f"control law u(x) = θ1 x + θ2: learned θ = ({m['theta1']:+.5f}, {m['theta2']:+.5f}),"
            f" best stationary θ* = ({m['theta1_best']:+.5f}, {m['theta2_best']:+.5f})",
            f"exact J(θ) = {m['return_greedy']:.4f}   J* = {m['return_optimal']:.4f} (Riccati)"
            f"   best stationary {m['return_best_stationary']:.4f}",
            f"{'x':>8} {'u(x)':>9} {'u*(x)':>9}",
        ]
        for i in range(0, a["x"].size, 10):
            lines.append(f"{a['x'][i]:8.2f} {a['u'][i]:9.4f} {a['u_star'][i]:9.4f}")
        return "\n".join(lines)


# ---------------------------------------------------------------------------- dispatch
def is_toy_text(env: Any) -> bool:
    """Whether ``env`` (unwrapped) is a gymnasium toy_text env with a ``P[s][a]`` table that
    :meth:`TabularModel.from_toy_text` reads (FrozenLake, CliffWalking, Taxi)."""
    base = getattr(env, "unwrapped", env)
    return not isinstance(base, TabularEnv) and isinstance(getattr(base, "P", None), dict)


def truth_for(env: Any, gamma: float | None = None) -> Truth:
    """The exact truth of an env (one entry per kind of system). A bandit's truth is that of
    its current task; :func:`~baselines.compare.compare` draws several tasks and judges each.
    ``gamma`` (tabular envs only): the discount, default the env's textbook one (required
    for a gymnasium toy_text env)."""
    from rl_envs.envs.bandit import KArmedBanditEnv
    from rl_envs.envs.linear_quadratic import LinearQuadraticEnv

    base = getattr(env, "unwrapped", env)
    if isinstance(base, KArmedBanditEnv | LinearQuadraticEnv):
        if gamma is not None:
            raise ValueError(f"gamma is fixed for {type(base).__name__} (γ = {base.gamma})")
        if isinstance(base, KArmedBanditEnv):
            return BanditTaskTruth(base.q_star, gamma=base.gamma)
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
            actions at the maximum (exact ties), see :func:`greedy_actions`.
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
    import gymnasium as gym

    from rl_envs.envs.linear_quadratic import LinearQuadraticEnv

    made = isinstance(env, str)
    env = gym.make(env) if made else env
    try:
        base = env.unwrapped
        if isinstance(base, LinearQuadraticEnv):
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
        tabular = isinstance(base, TabularEnv) or is_toy_text(base)
        if evaluates is not None and not tabular:
            raise ValueError("evaluates is for tabular envs (a bandit has no state to predict)")
        if gamma is not None and not tabular:
            raise ValueError(f"gamma is fixed for {type(base).__name__} (γ = {base.gamma})")
        truth = TabularTruth.from_env(env, gamma=gamma) if tabular else truth_for(env)
        if not tabular:
            if np.ptp(truth.q_star) == 0.0:
                raise ValueError(
                    "every arm of this bandit has the same true value: nothing to judge (a "
                    "bandit made from its id has no task until reset: pass the env you "
                    "trained on, or gym.make(id, q_star=[...]))"
                )
            if V is not None and probs is None:
                raise ValueError("a bandit's V is judged as the critic of probs; pass probs")
        S, A = (truth.model.n_states, truth.model.n_actions) if tabular else (1, base.k)
        arrays = {"Q": Q, "V": V, "probs": probs}
        for name, value in arrays.items():
            if value is None:
                continue
            value = np.asarray(value, dtype=float)
            want = (S,) if name == "V" else (S, A)
            if value.shape != want and not (not tabular and value.size == int(np.prod(want))):
                raise ValueError(f"{name} must have shape {want}, got {value.shape}")
            arrays[name] = value
        if evaluates is not None:
            from rl_envs.solvers import policy_matrix

            evaluates = policy_matrix(truth.model, evaluates)
        learned = Learned(**arrays, evaluates=evaluates)
        return dict(truth.judge(learned).metrics)
    finally:
        if made:
            env.close()

"""The exact truth of a tabular env, and exact judging of learned estimates.

:class:`TabularTruth` judges *learned estimates* (action values ``Q̂``, state values ``V̂``,
a policy ``π(a|s)``) exactly, by policy evaluation on the env's model: there is no Monte
Carlo noise in any number it reports. Gymnasium's toy_text envs (FrozenLake, CliffWalking,
Taxi) are judged on the model read off their ``P`` table.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from baselines.truth.core import (
    Judgement,
    Learned,
    RunSummary,
    agreement,
    greedy_actions,
    normalized_score,
    reached,
    run_header,
    side_by_side,
    uniform_over,
    with_verdict,
)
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

#: Bytes of greedy judgements a :class:`TabularTruth` keeps (its arrays; a larger one is not
#: kept): 4 MiB is some 300 judgements of GridWorld, a few of a 10^5-state room.
GREEDY_CACHE_BYTES = 4 * 2**20


class _BoundedCache:
    """Least recently used entries first, with their sizes: the oldest are dropped while
    the total is over ``limit`` bytes (an entry bigger than that is not kept)."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.entries: OrderedDict[bytes, tuple[Any, int]] = OrderedDict()
        self.nbytes = 0

    def get(self, key: bytes) -> Any:
        """The value kept under ``key`` (now the most recently used), or None."""
        hit = self.entries.get(key)
        if hit is None:
            return None
        self.entries.move_to_end(key)
        return hit[0]

    def put(self, key: bytes, value: Any, size: int) -> None:
        if size > self.limit or key in self.entries:
            return
        self.entries[key] = value, size
        self.nbytes += size
        while self.nbytes > self.limit:
            _, (_, dropped) = self.entries.popitem(last=False)
            self.nbytes -= dropped

    def __len__(self) -> int:
        return len(self.entries)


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

    kind: ClassVar[str] = "tabular"
    gamma_fixed: ClassVar[bool] = False

    env: TabularEnv
    gamma: float
    horizon: int
    solution: Solution
    return_optimal: float
    return_uniform: float
    #: The greedy policy's judgement by its greedy sets (:meth:`_judge_greedy` is a function
    #: of the sets alone): converged runs, and a batch's seeds, repeat the same sets at every
    #: evaluation. Least recently used first, at most :data:`GREEDY_CACHE_BYTES`; not pickled.
    _greedy_cache: _BoundedCache = field(
        default_factory=lambda: _BoundedCache(GREEDY_CACHE_BYTES),
        init=False,
        repr=False,
        compare=False,
    )

    @classmethod
    def from_env(cls, env: Any, gamma: float | None = None) -> TabularTruth:
        """The truth of an RLBasics tabular env (under its textbook gamma unless ``gamma``
        is given) or of a gymnasium toy_text env (``FrozenLake-v1``, ``CliffWalking-v1``
        (``-v0`` before gymnasium 1.2), ``Taxi-v4`` (``Taxi-v3`` before 1.3): the model
        :meth:`TabularModel.from_toy_text` reads off its ``P`` table; ``gamma`` is then
        required, as such an env has no textbook discount)."""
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

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_greedy_cache"] = _BoundedCache(GREEDY_CACHE_BYTES)  # rebuilt where used
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    @property
    def model(self) -> TabularModel:
        return self.env.model

    @property
    def n_states(self) -> int:
        return self.model.n_states

    # ------------------------------------------------------------------ judging
    def normalized_score(self, J: float) -> float:
        """(J(π) − J(uniform)) / (J(π*) − J(uniform)): 1 for optimal, 0 for uniform random."""
        return normalized_score(J, self.return_optimal, self.return_uniform)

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
        scores = self._scores(learned)
        metrics, arrays = self._judge_greedy(scores)
        target = None
        if learned.Q is not None:
            target = self._judge_q(np.asarray(learned.Q, dtype=float), metrics, arrays)
        if learned.probs is not None:
            target = self._judge_probs(np.asarray(learned.probs, dtype=float), metrics, arrays)
        if learned.V is not None or learned.Q is not None:
            V_hat = np.asarray(learned.V, dtype=float) if learned.V is not None else arrays["V_q"]
            self._judge_values(V_hat, target, metrics, arrays)
        arrays.pop("V_q", None)  # working arrays of the steps above, not results
        arrays.pop("on_policy")
        return with_verdict(self, Judgement(metrics=metrics, arrays=arrays))

    def _scores(self, learned: Learned) -> NDArray[np.float64]:
        """What the greedy choice is read from: ``probs`` for an actor, else ``Q``."""
        if learned.Q is None and learned.probs is None:
            raise ValueError("learned needs Q (a value-based learner) or probs (a policy)")
        scores = np.asarray(learned.Q if learned.probs is None else learned.probs, dtype=float)
        shape = self.model.action_mask.shape
        if scores.shape != shape:
            what = "Q" if learned.probs is None else "probs"
            raise ValueError(f"{what} must have shape {shape} (states, actions), got "
                             f"{scores.shape}")  # fmt: skip
        return scores

    def _judge_greedy(self, scores: NDArray[np.float64]) -> tuple[dict[str, Any], dict]:
        """The greedy policy (uniform over each state's set at the maximum), exactly: its
        agreement with the optimal actions, its value, and where it goes from the start.

        A function of the greedy sets alone (on the available actions, and, on an env with
        unavailable actions, on all of them), so judged once per distinct sets and then
        read from :attr:`_greedy_cache` (copies: a caller may change what it is given)."""
        mask = self.model.action_mask
        chosen = greedy_actions(scores, mask)  # available actions only
        key = chosen.tobytes()
        if not mask.all():
            key += greedy_actions(scores).tobytes()
        cache = self._greedy_cache
        hit = cache.get(key)
        if hit is not None:
            metrics, arrays = hit
        else:
            metrics, arrays = self._judge_greedy_sets(chosen, scores)
            cache.put(key, (metrics, arrays), sum(a.nbytes for a in arrays.values()))
        metrics = {k: list(v) if isinstance(v, list) else v for k, v in metrics.items()}
        return metrics, {k: v.copy() for k, v in arrays.items()}

    def _judge_greedy_sets(
        self, chosen: NDArray[np.bool_], scores: NDArray[np.float64]
    ) -> tuple[dict[str, Any], dict]:
        m, sol = self.model, self.solution
        live, mask = ~m.terminal, m.action_mask
        greedy = uniform_over(chosen)
        V_greedy, improper = _evaluate(m, greedy, self.gamma, self.horizon)
        J_greedy = float(m.initial @ V_greedy)
        agree = agreement(chosen, sol.optimal_actions)
        metrics: dict[str, Any] = {
            "policy_agreement": float(agree[live].mean()),
            "policy_value_gap_max": float(np.max(sol.V[live] - V_greedy[live])),
            "normalized_score": self.normalized_score(J_greedy),
            "return_greedy": J_greedy,
            "return_optimal": self.return_optimal,
            "return_uniform": self.return_uniform,
            "improper_states": improper,
            "tied_states": int((chosen.sum(axis=1)[live] > 1).sum()),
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
            "on_policy": on,
        }
        if not mask.all():
            # what the agent itself does (its maximum over all its outputs), as the env
            # executes it
            deployed = uniform_over(greedy_actions(scores))
            V_dep, _ = _evaluate(m, deployed, self.gamma, self.horizon, executed=True)
            metrics["normalized_score_unmasked"] = self.normalized_score(float(m.initial @ V_dep))
        return metrics, arrays

    def _judge_q(self, Q: NDArray[np.float64], metrics: dict[str, Any], arrays: dict) -> NDArray:
        """``Q̂`` against ``Q*`` on the available actions of the non-terminal states (and on
        the greedy sets, signed); returns what ``max_a Q̂`` estimates: ``V*``."""
        m, sol = self.model, self.solution
        live, mask, chosen = ~m.terminal, m.action_mask, arrays["greedy_mask"]
        Q = np.where(mask, Q, -np.inf)
        pairs = live[:, None] & mask
        q_err = np.abs(Q[pairs] - sol.Q[pairs])
        # Q̂ − Q* on the greedy actions, averaged over each state's set, then the states
        signed = np.where(chosen, Q - np.where(mask, sol.Q, 0.0), 0.0).sum(axis=1)
        signed /= np.maximum(chosen.sum(axis=1), 1)
        metrics.update(
            q_error_max=float(q_err.max()),
            q_error_mean=float(q_err.mean()),
            signed_q_error_mean=float(signed[live].mean()),
        )
        arrays.update(Q_hat=Q, Q_star=sol.Q, V_q=Q.max(axis=1))
        return sol.V

    def _judge_probs(
        self, probs: NDArray[np.float64], metrics: dict[str, Any], arrays: dict
    ) -> NDArray:
        """The actor's own stochastic policy, evaluated as the env executes it; returns
        what its critic estimates: ``V^π``."""
        m, sol, live = self.model, self.solution, ~self.model.terminal
        V_pi, improper_pi = _evaluate(m, probs, self.gamma, self.horizon, executed=True)
        J_pi = float(m.initial @ V_pi)
        metrics.update(
            normalized_score_stochastic=self.normalized_score(J_pi),
            return_stochastic=J_pi,
            stochastic_policy_value_gap_max=float(np.max(sol.V[live] - V_pi[live])),
            improper_states_stochastic=improper_pi,
        )
        arrays.update(probs=probs, V_pi=V_pi)
        return V_pi

    def _judge_values(
        self, V_hat: NDArray, target: NDArray, metrics: dict[str, Any], arrays: dict
    ) -> None:
        """Learned state values against what they estimate (``target``), over the
        non-terminal states and over those the greedy policy reaches."""
        live, on = ~self.model.terminal, arrays["on_policy"]
        err = (V_hat - target)[live]
        metrics.update(
            value_error_max=float(np.abs(err).max()),
            value_error_mean=float(np.abs(err).mean()),
            value_error_signed_mean=float(err.mean()),
            value_error_vs_optimal_max=float(np.abs(V_hat - self.solution.V)[live].max()),
            value_error_on_policy_max=float(np.abs(V_hat - target)[on].max(initial=0.0)),
        )
        arrays.update(V_hat=V_hat)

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
        return with_verdict(self, Judgement(metrics=metrics, arrays=arrays))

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
            return side_by_side(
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
        return side_by_side(values) + "\n\n" + side_by_side(policies)

    def figures(self) -> tuple[str, ...]:
        """The value picture, for envs whose states are cells of a grid (the others have
        their start-state table in the report)."""
        return ("values",) if self.env.layout is not None else ()

    @staticmethod
    def summarize(run: RunSummary) -> str:
        """Control: agreement, score, returns, value errors, when optimal; prediction (no
        policy learned): the value errors against ``v_π``."""
        m = run.metrics
        if m["policy_agreement"] is None:
            return "\n".join(
                [
                    run_header(run),
                    f"|V̂ − v_π| max/mean    {m['value_error_max']:.4g} / "
                    f"{m['value_error_mean']:.4g}   (signed mean "
                    f"{m['value_error_signed_mean']:+.4g}; v_π exact)",
                    f"relative error        {m['value_error_relative']:.4g}   (max error / "
                    "max |v_π|)",
                    f"within 1%             {reached(run)}",
                ]
            )
        lines = [
            run_header(run),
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
        ]
        if m.get("value_error_max") is None:  # an actor without a critic (REINFORCE)
            lines.append("value error           none (no learned values: an actor alone)")
        else:
            lines.append(
                f"value error max/mean  {m['value_error_max']:.4g} / "
                f"{m['value_error_mean']:.4g}   (signed mean "
                f"{m['value_error_signed_mean']:+.4g}; max on its own path "
                f"{m['value_error_on_policy_max']:.4g})"
            )
        if "signed_q_error_mean" in m:
            lines.append(
                f"Q̂ − Q* on greedy     {m['signed_q_error_mean']:+.4g}   "
                f"(|Q̂ − Q*| max {m['q_error_max']:.4g})"
            )
        if m.get("improper_states"):
            lines.append(f"never terminates from {m['improper_states']} state(s)")
        if run.steps_to_optimal is not None:
            lines.append(f"optimal policy from step {run.steps_to_optimal} to the end")
        else:
            first = "never" if run.first_optimal is None else f"at step {run.first_optimal}"
            lines.append(f"not optimal at the end (first optimal: {first})")
        return "\n".join(lines)


def _wrong(states: list[int], shown: int = 20) -> str:
    if not states:
        return ""
    more = f", ... ({len(states)} in all)" if len(states) > shown else ""
    return f"   wrong in states {', '.join(map(str, states[:shown]))}{more}"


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


def is_toy_text(env: Any) -> bool:
    """Whether ``env`` (unwrapped) is a gymnasium toy_text env with a ``P[s][a]`` table that
    :meth:`TabularModel.from_toy_text` reads (FrozenLake, CliffWalking, Taxi)."""
    base = getattr(env, "unwrapped", env)
    return not isinstance(base, TabularEnv) and isinstance(getattr(base, "P", None), dict)

"""A bandit task's exact truth: its arms' true values q*, and the tasks taken together.

``compare`` trains a fresh agent on each of several fixed tasks; :func:`aggregate` and
:func:`mean_curve` make one row and one learning curve of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from baselines.truth.core import (
    Judgement,
    Learned,
    RunSummary,
    greedy_actions,
    normalized_score,
    run_header,
    with_verdict,
)


@dataclass(frozen=True)
class BanditTaskTruth:
    """One bandit task's exact truth: its arms' true values q*(a).

    A bandit is a one-step problem (γ = 0, one observation), so the exact value of a policy
    π is Σ_a π(a) q*(a); the optimum is max_a q*(a) and uniform random earns the mean of q*.
    Learned ``Q`` (one row) is compared arm by arm with q*; a critic ``V`` (PPO) with the
    exact value of its own actor.
    """

    kind: ClassVar[str] = "bandit"
    gamma_fixed: ClassVar[bool] = True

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
        return normalized_score(J, self.return_optimal, self.return_uniform)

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
        return with_verdict(self, Judgement(metrics=metrics, arrays=arrays))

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

    def figures(self) -> tuple[str, ...]:
        """The pulls made while learning against ε-greedy and UCB on the same tasks."""
        return ("online",)

    @staticmethod
    def summarize(run: RunSummary) -> str:
        """Over the tasks: how many greedy arms are best, the scores, regret, Q̂ errors."""
        m = run.metrics
        n, wrong = m["tasks"], m["wrong_tasks"]
        lines = [
            run_header(run, f"{run.timesteps} pulls x {n} tasks"),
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


def mean_curve(histories: list[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Per evaluation step, the tasks' learning-curve rows averaged (``optimal``: the
    fraction of tasks whose verdict held)."""
    curve = []
    for rows in zip(*histories, strict=True):
        steps = {row["timesteps"] for row in rows}
        if len(steps) != 1:  # every task has the same budget and evaluation schedule
            raise RuntimeError(f"tasks were evaluated at different steps: {sorted(steps)}")
        keys = [k for k, v in rows[0].items() if isinstance(v, int | float) and k != "timesteps"]
        mean = {k: float(np.mean([float(row[k]) for row in rows])) for k in keys}
        curve.append({"timesteps": rows[0]["timesteps"], **mean})
    return curve


def testbed_table(m: dict[str, Any]) -> str:
    """The pulls made while learning, beside ε-greedy (ε = 0.1) and UCB (c = 2) on the
    same tasks: average reward and % optimal action."""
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

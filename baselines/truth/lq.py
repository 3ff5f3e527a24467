"""The LQ system's exact truth: the Riccati optimum, and exact judging of a control law."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from baselines.truth.core import Judgement, RunSummary, reached, run_header, with_verdict
from rl_envs.lq_system import LQSystem
from rl_envs.solvers import lq_best_stationary, lq_evaluate, lq_solve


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

    kind: ClassVar[str] = "lq"
    gamma_fixed: ClassVar[bool] = True

    system: LQSystem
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
        base = env.unwrapped
        sol = lq_solve(base.system, horizon=base.horizon)
        theta, J_best = lq_best_stationary(base.system, horizon=base.horizon)
        spread = 3 * max(base.system.x0_std, 1e-3)  # the states x0 visits, ±3 std
        grid = base.system.x0_mean + np.linspace(-spread, spread, 61)
        return cls(base.system, base.horizon, 1.0, sol.expected_return, theta, J_best,
                   sol.gains, grid)  # fmt: skip

    def judge(self, learned: LearnedControl) -> Judgement:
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
        return with_verdict(self, Judgement(metrics=metrics, arrays=arrays))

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

    def figures(self) -> tuple[str, ...]:
        """The learned control law against the optimal one."""
        return ("control",)

    @staticmethod
    def summarize(run: RunSummary) -> str:
        """The exact score J*/J, the returns, and how far u(x) is from u*(x)."""
        m = run.metrics
        return "\n".join(
            [
                run_header(run),
                f"normalised score      {m['normalized_score']:.4f}   (J*/J, exact)",
                f"return                {m['return_greedy']:.4f}   optimal "
                f"{m['return_optimal']:.4f}   best stationary {m['return_best_stationary']:.4f}",
                f"|u(x) − u*(x)| max    {m['control_error_max']:.4g}   on x0's ±3 std"
                f"   (affine fit residual {m['affine_residual_max']:.2g})",
                f"within 1% of J*       {reached(run)}",
            ]
        )

"""Exact solutions of the scalar linear-quadratic system (:class:`~rl_envs.lq_system.LQSystem`).

Every quantity is a closed form or a finite recursion over mean and variance; nothing is
sampled. Costs are quadratic in x, so a value function is −(p x² + q x + r) and an affine
policy is u = θ1·x + θ2.

Finite horizon T (``horizon=T``, undiscounted unless ``gamma`` is given too): the backward
Riccati recursion, with V_T = 0 (no terminal cost) and, for t = T−1 … 0,

    θ1_t = −a b p' / (R + b² p'),   θ2_t = −b (p' c + q'/2) / (R + b² p')

where p', q' belong to V_{t+1} (times γ), R = ``action_cost``. Infinite horizon
(``gamma`` < 1): the stationary solution of the same equations, p from the scalar
discounted Riccati equation γ b² p² + (R − γ a² R − γ b² Q) p − Q R = 0 (Q =
``state_cost``) and (q, θ2) from two linear equations.

The action clip. Every function here solves the *unclipped* linear-Gaussian system and
ignores ``system.max_action``; the env (and the learners' rollouts) clip u to ±max_action.
Clipping changes an episode only if some |u_t| > max_action, which under an affine law has
a positive probability (x_t is Gaussian), so the numbers here are the clipped system's up
to the expected cost on that event:

* The optimum. Clipping only removes controls, so ``lq_solve``'s J* is an upper bound on
  the clipped system's optimal return, and the Riccati law attains it up to the event
  that it saturates. For the deck's system (T = 50, ±20) u*_t(x) stays within ±20 for
  −19.9 ≤ x ≤ 19.7, i.e. the clip binds only if |x₀| exceeds 9.8 std (probability
  4.3·10⁻²³; the later states have std ~0.11), and the expected cost it adds is 4.1·10⁻²³:
  J* is the clipped optimum to float precision (tests/test_lq.py pins both).
* A learned law. ``lq_evaluate(system, θ)`` is the exact return of u = θ1·x + θ2 on the
  unclipped system. It is the env's expected return up to the event that some |u_t|
  exceeds max_action, whose probability follows from the Gaussian x_t (at t = 0 for the
  deck's x₀ and θ2 = 0: 5.7·10⁻⁷ for θ1 = −2, 8.6·10⁻⁴ for −3, 0.32 for −10). A near-
  optimal law is judged to float precision; a law that saturates is judged by the value
  the same linear law would have without the bound, e.g. ``-inf`` for θ1 = 10⁸, whose
  clipped episodes have a finite return.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rl_envs.checks import check_gamma, check_int, check_real
from rl_envs.lq_system import LQSystem
from rl_envs.model import readonly

__all__ = ["LQSolution", "lq_best_stationary", "lq_evaluate", "lq_solve"]


@dataclass(frozen=True)
class LQSolution:
    """The optimal affine policy and its value.

    Attributes:
        gains: (T, 2) rows (θ1_t, θ2_t) for a horizon; (2,) for a discount.
        value: (T + 1, 3) rows (p_t, q_t, r_t) with V_t(x) = −(p_t x² + q_t x + r_t) for a
            horizon (the last row is 0); (3,) for a discount.
        expected_return: E[Σ γ^t r_t] from x₀ ~ N(x0_mean, x0_std²) under the optimum
            (negative: a reward, not a cost).
        horizon, gamma: what was solved.
    """

    gains: NDArray[np.float64]
    value: NDArray[np.float64]
    expected_return: float
    horizon: int | None
    gamma: float

    def __post_init__(self) -> None:
        for name in ("gains", "value"):  # read-only for good (see rl_envs.model.readonly)
            object.__setattr__(self, name, readonly(getattr(self, name), np.float64))

    def __reduce__(self) -> tuple:  # pickle and deepcopy rebuild it read-only, via __init__
        fields = (self.gains, self.value, self.expected_return, self.horizon, self.gamma)
        return (self.__class__, fields)

    def action(self, x: ArrayLike, t: int = 0) -> NDArray[np.float64]:
        """u*(x) at step ``t`` (ignored for a discounted solution)."""
        theta = self.gains if self.gains.ndim == 1 else self.gains[t]
        return theta[0] * np.asarray(x, dtype=np.float64) + theta[1]


#: The longest finite horizon the solvers take: its (T, 2) gains and (T + 1, 3) values take
#: 400 MB and the backward recursion (a Python loop) about 10 s; the deck's horizon is 100.
#: A longer one is refused before anything is allocated.
MAX_HORIZON = 10**7


def _check(horizon: int | None, gamma: float | None) -> tuple[int | None, float]:
    if horizon is not None:
        horizon = check_int("horizon", horizon, low=1, high=MAX_HORIZON)
    if gamma is None:
        if horizon is None:
            raise ValueError("give a horizon (finite-horizon problem) or gamma < 1 (discounted)")
        return int(horizon), 1.0
    gamma = check_gamma(gamma)
    if horizon is None and gamma >= 1.0:
        raise ValueError(
            "gamma = 1 without a horizon has no finite value (the noise costs forever); "
            "give horizon=T or gamma < 1"
        )
    return (None if horizon is None else int(horizon)), gamma


def _initial_moments(system: LQSystem) -> tuple[float, float]:
    return system.x0_mean, system.x0_std**2


def _value_at_start(system: LQSystem, p: float, q: float, r: float) -> float:
    m, v = _initial_moments(system)
    return -(p * (m * m + v) + q * m + r)


def lq_solve(
    system: LQSystem, *, horizon: int | None = None, gamma: float | None = None
) -> LQSolution:
    """The optimal policy of ``system``: time-varying over ``horizon`` steps (γ = 1
    unless ``gamma`` is given), or stationary for a discount ``gamma`` < 1 and no horizon."""
    horizon, gamma = _check(horizon, gamma)
    a, b, c = system.a, system.b, system.c
    Qc, Rc, noise = system.state_cost, system.action_cost, (system.a * system.sigma) ** 2
    if horizon is not None:
        gains = np.zeros((horizon, 2))
        value = np.zeros((horizon + 1, 3))
        for t in range(horizon - 1, -1, -1):
            p1, q1, r1 = gamma * value[t + 1]  # γ V_{t+1}
            denom = Rc + b * b * p1
            th1, th2 = -a * b * p1 / denom, -b * (p1 * c + q1 / 2) / denom
            A, C = a + b * th1, c + b * th2  # closed loop: x' = A x + C + noise
            value[t] = (
                Qc + Rc * th1 * th1 + p1 * A * A,
                2 * Rc * th1 * th2 + 2 * p1 * A * C + q1 * A,
                Rc * th2 * th2 + p1 * (C * C + noise) + q1 * C + r1,
            )
            gains[t] = th1, th2
        J = _value_at_start(system, *value[0])
        return LQSolution(gains, value, J, horizon, gamma)

    # stationary: the positive root of γ b² p² + (R − γ a² R − γ b² Q) p − Q R = 0
    qa = gamma * b * b
    qb = Rc - gamma * a * a * Rc - gamma * b * b * Qc
    p = Qc if qa == 0 else (-qb + math.sqrt(qb * qb + 4 * qa * Qc * Rc)) / (2 * qa)
    denom = Rc + gamma * b * b * p
    th1 = -gamma * a * b * p / denom
    A = a + b * th1
    # θ2·denom = −γ b (p c + q/2);  q (1 − γ A) = 2 R θ1 θ2 + 2 γ p A (c + b θ2)
    M = np.array([[denom, gamma * b / 2], [-2 * Rc * th1 - 2 * gamma * p * A * b, 1 - gamma * A]])
    th2, q = np.linalg.solve(M, [-gamma * b * p * c, 2 * gamma * p * A * c])
    C = c + b * th2
    r = (Rc * th2 * th2 + gamma * (p * (C * C + noise) + q * C)) / (1 - gamma)
    return LQSolution(
        np.array([th1, th2]), np.array([p, q, r]), _value_at_start(system, p, q, r), None, gamma
    )


def lq_evaluate(
    system: LQSystem,
    theta: ArrayLike,
    *,
    horizon: int | None = None,
    gamma: float | None = None,
    policy_std: float = 0.0,
) -> float:
    """The exact expected return of the affine policy u_t = θ1·x_t + θ2 + ``policy_std``·η_t
    (η_t ~ N(0, 1)) from x₀ ~ N(x0_mean, x0_std²), on the unclipped system (``max_action``
    is ignored: see the module docstring for when that is the env's return).

    ``theta``: (2,) stationary, or (T, 2) one row per step (``horizon`` = T then). Finite
    horizon: the mean and variance of x_t are propagated forward (the closed loop is
    linear-Gaussian) and the expected costs summed. Infinite horizon (``gamma`` < 1): the
    geometric sums in closed form; a closed loop with γ·(a + b θ1)² ≥ 1 has an infinite
    expected cost and returns ``-inf``.
    """
    theta = np.asarray(theta, dtype=np.float64)
    if theta.ndim == 2 and horizon is None:
        horizon = theta.shape[0]
    horizon, gamma = _check(horizon, gamma)
    if theta.shape not in ((2,), (horizon, 2)) or (theta.ndim == 2 and horizon is None):
        want = "(2,)" if horizon is None else f"(2,) or ({horizon}, 2)"
        raise ValueError(f"theta must have shape {want}, got {theta.shape}")
    if not np.isfinite(theta).all():
        raise ValueError(f"theta must be finite, got {theta}")
    policy_std = check_real("policy_std", policy_std, low=0.0)
    a, b, c = system.a, system.b, system.c
    Qc, Rc = system.state_cost, system.action_cost
    noise = (a * system.sigma) ** 2 + (b * policy_std) ** 2  # variance added per step
    m, v = _initial_moments(system)

    if horizon is None:  # stationary, discounted: V = −(p x² + q x + r)
        th1, th2 = theta
        A, C = a + b * th1, c + b * th2
        if gamma * A * A >= 1.0:
            return -math.inf
        p = (Qc + Rc * th1 * th1) / (1 - gamma * A * A)
        q = (2 * Rc * th1 * th2 + 2 * gamma * p * A * C) / (1 - gamma * A)
        r = (Rc * (th2 * th2 + policy_std**2) + gamma * (p * (C * C + noise) + q * C)) / (1 - gamma)
        return _value_at_start(system, p, q, r)

    gains = np.broadcast_to(theta, (horizon, 2))
    total, discount = 0.0, 1.0
    with np.errstate(over="ignore", invalid="ignore"):
        for th1, th2 in gains:
            second = m * m + v  # E[x²]
            u2 = th1 * th1 * second + 2 * th1 * th2 * m + th2 * th2 + policy_std**2
            total -= discount * (Qc * second + Rc * u2)
            A, C = a + b * th1, c + b * th2
            m, v = A * m + C, A * A * v + noise
            discount *= gamma
    if not math.isfinite(total):  # float overflow of a wildly unstable loop
        return -math.inf
    return float(total)


def lq_best_stationary(
    system: LQSystem, *, horizon: int | None = None, gamma: float | None = None
) -> tuple[NDArray[np.float64], float]:
    """The best *stationary* affine policy θ = (θ1, θ2) and its exact return.

    With a discount and no horizon this is the Riccati solution itself. Over a finite
    horizon the optimum is time-varying, and a learner that does not observe t can only
    reach the best stationary θ: found here by maximising the exact ``lq_evaluate`` (a
    smooth function of two numbers; Nelder-Mead from the Riccati gains of step 0).
    """
    from scipy import optimize

    horizon, gamma = _check(horizon, gamma)
    sol = lq_solve(system, horizon=horizon, gamma=None if horizon and gamma == 1 else gamma)
    if horizon is None:
        return sol.gains.copy(), sol.expected_return
    res = optimize.minimize(
        lambda th: -lq_evaluate(system, th, horizon=horizon, gamma=gamma),
        sol.gains[0],
        method="Nelder-Mead",
        options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000},
    )
    return np.asarray(res.x, dtype=np.float64), float(-res.fun)

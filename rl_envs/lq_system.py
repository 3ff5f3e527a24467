"""The scalar linear-quadratic system of deck 001: its dynamics, written once.

:class:`LQSystem` is the model the LQ env samples (``rl_envs.envs.LinearQuadraticEnv``),
the learners' batched rollouts step (``baselines.lq``) and the exact solvers read
(``rl_envs.solvers.lq_solve``, ``lq_evaluate``). It lives here, below both, so that the
solvers need not import the envs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rl_envs.checks import check_real
from rl_envs.model import check_finite

__all__ = ["LQSystem"]


@dataclass(frozen=True)
class LQSystem:
    """x' = a·(x + σ·ε) + c + b·ū with ε ~ N(0, 1) and ū = clip(u, −``max_action``,
    ``max_action``); cost ``state_cost``·x² + ``action_cost``·ū² per step (reward = −cost);
    x₀ ~ N(``x0_mean``, ``x0_std``²).

    The one place the dynamics are written: the env's ``step`` and the learners' batched
    rollouts both call :meth:`step`. Deck 001 writes the model as x_{t+1} = 1.1·N(x_t, 0.1²)
    + 0.1 + u_t: the noise enters *before* the gain a, so its variance in x' is a²σ².

    The exact solvers (``rl_envs.solvers``) solve the *unclipped* linear-Gaussian system:
    they ignore ``max_action``. Their numbers are the clipped system's wherever the clip
    does not bind; see ``rl_envs.solvers.lq`` for how far that holds.
    """

    a: float = 1.1
    b: float = 1.0
    c: float = 0.1
    sigma: float = 0.1
    state_cost: float = 10.0
    action_cost: float = 1.0
    x0_mean: float = 0.0
    x0_std: float = 2.0
    max_action: float = 20.0

    def __post_init__(self) -> None:
        for name in ("a", "b", "c", "x0_mean"):
            object.__setattr__(self, name, check_finite(name, getattr(self, name)))
        for name in ("sigma", "state_cost", "x0_std"):
            object.__setattr__(self, name, check_real(name, getattr(self, name), low=0.0))
        try:
            check_real("action_cost", self.action_cost, low=0.0, low_open=True)
        except ValueError as exc:
            raise ValueError(f"{exc} (the optimal control is unbounded otherwise)") from None
        object.__setattr__(self, "action_cost", float(self.action_cost))
        if self.b == 0:
            raise ValueError("b must be non-zero: with b = 0 the action has no effect")
        max_action = check_real("max_action", self.max_action, low=0.0, low_open=True)
        object.__setattr__(self, "max_action", max_action)

    def clip(self, u: ArrayLike) -> NDArray[np.float64]:
        """The control the system applies: ``u`` clipped to [−max_action, max_action]."""
        return np.clip(np.asarray(u, dtype=np.float64), -self.max_action, self.max_action)

    def step(
        self, x: ArrayLike, u: ArrayLike, eps: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One step of every (x, u, ε) at once (the arrays broadcast): ``(x', reward)``.

        ū = clip(u), x' = a·(x + σ·ε) + c + b·ū and reward = −(state_cost·x² +
        action_cost·ū²), for standard normal ``eps``. Overflow of an unstable loop gives
        ``inf`` (no warning); callers check.
        """
        x = np.asarray(x, dtype=np.float64)
        u = self.clip(u)
        eps = np.asarray(eps, dtype=np.float64)
        with np.errstate(over="ignore", invalid="ignore"):
            reward = -(self.state_cost * x * x + self.action_cost * u * u)
            x_next = self.a * (x + self.sigma * eps) + self.c + self.b * u
        return x_next, reward

    def initial_state(self, rng: np.random.Generator, size: int | None = None) -> Any:
        """x₀ ~ N(x0_mean, x0_std²): a float, or an array of ``size`` draws."""
        return self.x0_mean + self.x0_std * rng.standard_normal(size)

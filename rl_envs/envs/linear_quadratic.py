"""The scalar linear-quadratic system of deck 001 (TUM, "Reinforce", "Simple ES")."""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import InvalidAction
from numpy.typing import ArrayLike, NDArray

from rl_envs.checks import check_int
from rl_envs.envs.base import check_options, check_render_mode, show
from rl_envs.lq_system import LQSystem

__all__ = ["LQSystem", "LinearQuadraticEnv"]  # LQSystem re-exported: it lives in rl_envs.lq_system


class LinearQuadraticEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """A scalar linear system with quadratic costs: the "control law" example of deck 001.

    ## Description
    The state x evolves as x' = a·(x + σ·ε) + c + b·u with ε ~ N(0, 1), i.e. deck 001's
    x_{t+1} = 1.1·N(x_t, 0.1²) + 0.1 + u_t. Each step costs ``state_cost``·x² +
    ``action_cost``·u² of the state and (clipped) action at that step. An episode lasts
    ``horizon`` steps. The dynamics live in :class:`LQSystem` (``env.unwrapped.system``):
    ``step`` is one call of ``system.step``, the same vectorised step the learners' batched
    rollouts (``baselines.lq``) take, and the exact solvers read the same object:
    ``rl_envs.solvers.lq_solve(system, horizon=T)`` is the optimum.

    ## Action Space
    ``Box(-max_action, max_action, (1,), float32)``: the control u. Actions outside the box
    are clipped to it (by ``LQSystem.step``), as gymnasium's Pendulum does; the reward
    charges the clipped action. The solvers ignore the clip. The default bound, 20, does
    not bind the optimal law u*_t(x) (≈ −1.009·x − 0.101) at any step while −19.9 ≤ x ≤
    19.7, so it binds on an episode of the optimum with probability 4.3·10⁻²³ (|x₀| beyond
    9.8 std at t = 0; the controlled state's std is then ~0.11). Non-finite actions and
    actions of another shape raise :class:`gymnasium.error.InvalidAction`.

    ## Observation Space
    ``Box(-inf, inf, (1,), float32)``: the state x. The state itself is kept in float64; a
    state that overflows float32 (an unstable closed loop) raises ``OverflowError``.

    ## Rewards
    −(``state_cost``·x_t² + ``action_cost``·u_t²) for the state x_t the (clipped) action
    u_t was taken in. There is no terminal cost.

    ## Starting State
    x₀ ~ N(``x0_mean``, ``x0_std``²) = N(0, 2²), drawn with ``self.np_random``.

    ## Episode End
    Terminated after ``horizon`` steps (``terminated=True`` on step ``horizon``, ``False``
    before); never truncated by the env. The horizon is part of the task: the return is the
    finite sum J = E[Σ_{t<T} r_t] that ``lq_solve(system, horizon=T)`` optimises, with no
    value after step T, so a learner must not bootstrap a value there (SB3 bootstraps only
    on truncation). The registration sets no ``max_episode_steps``; one passed to
    ``gym.make`` adds a ``TimeLimit`` that truncates earlier if it is below ``horizon``.
    The time step is not observed, so a learner's policy is stationary; the exact optimum
    (time-varying gains) is an upper bound on what it can reach.

    ## Arguments
    ``a=1.1``, ``b=1``, ``c=0.1``, ``sigma=0.1``, ``state_cost=10``, ``action_cost=1``,
    ``x0_mean=0``, ``x0_std=2``, ``horizon=50``, ``max_action=20``, ``render_mode``
    (``"ansi"``; ``"human"``, the same text printed on every step; or ``"rgb_array"``: the
    state as a dot on the axis [−5, 5], the last control as a bar).

    ## References
    TUM lecture 11 "Reinforcement Learning" (deck 001), sections 3.1 "Connection to
    Optimal Control" and 3.2/3.4 ("Reinforce", "Simple ES"); the Riccati solution of the
    linear-quadratic regulator (Bertsekas, *Dynamic Programming and Optimal Control*,
    section 4.1, with the affine term from c and the noise constant).

    ## Version History
    * v0: initial version. Before release (0.1.0) the horizon changed from truncating the
      episode (``truncated=True``, so SB3 bootstrapped V̂(x_T) and PPO optimised another
      objective than J) to terminating it; the id kept v0 since no release had it.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["ansi", "rgb_array", "human"],
        "render_fps": 10,
    }
    source: ClassVar[str] = "TUM lecture 11 (deck 001), section 3: the scalar LQ system"
    #: A finite-horizon task: returns are undiscounted sums over ``horizon`` steps.
    gamma: ClassVar[float] = 1.0

    def __init__(
        self,
        *,
        a: float = 1.1,
        b: float = 1.0,
        c: float = 0.1,
        sigma: float = 0.1,
        state_cost: float = 10.0,
        action_cost: float = 1.0,
        x0_mean: float = 0.0,
        x0_std: float = 2.0,
        horizon: int = 50,
        max_action: float = 20.0,
        render_mode: str | None = None,
    ) -> None:
        check_render_mode(render_mode, self.metadata)
        self.system = LQSystem(a, b, c, sigma, state_cost, action_cost, x0_mean, x0_std, max_action)
        self.horizon = check_int("horizon", horizon, low=1)
        self.max_action = self.system.max_action
        self.render_mode = render_mode
        self.action_space = spaces.Box(-self.max_action, self.max_action, (1,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float32)
        self._x = 0.0
        self._t = 0
        self._last_u: float | None = None

    @property
    def state(self) -> float:
        """The current state x (float64)."""
        return self._x

    def _obs(self) -> NDArray[np.float32]:
        with np.errstate(over="ignore"):  # checked right below
            obs = np.array([self._x], dtype=np.float32)
        if not np.isfinite(obs).all():
            raise OverflowError(
                f"the state x = {self._x:.4g} does not fit the float32 observation: "
                "the closed loop is unstable"
            )
        return obs

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        check_options(options, ())  # x0 is drawn from N(x0_mean, x0_std²): no options
        super().reset(seed=seed)
        self._x = float(self.system.initial_state(self.np_random))
        self._t = 0
        self._last_u = None
        obs = self._obs()
        if self.render_mode == "human":
            self.render()
        return obs, {}

    def step(
        self, action: ArrayLike
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        try:
            u = np.asarray(action)
            if u.dtype.kind not in "iuf":  # a string, a bool, an object: not a control
                raise TypeError
            u = u.astype(np.float64)
        except (TypeError, ValueError):
            raise InvalidAction(
                f"action must be a number or shape (1,) array, got {action!r}"
            ) from None
        if u.shape not in ((1,), ()):
            raise InvalidAction(f"action must have shape (1,), got shape {u.shape}")
        if not np.isfinite(u).all():
            raise InvalidAction(f"action must be finite, got {action!r}")
        u = u.reshape(-1)[0]
        x, reward = self.system.step(self._x, u, self.np_random.standard_normal())
        self._x = float(x)
        self._t += 1
        self._last_u = float(self.system.clip(u))
        obs = self._obs()
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), self._t >= self.horizon, False, {"t": self._t}

    def render(self) -> str | NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        if self.render_mode in ("ansi", "human"):
            u = "-" if self._last_u is None else f"{self._last_u:+.3f}"
            text = f"t {self._t}/{self.horizon}  x {self._x:+.4f}  last u {u}\n"
            return show(text) if self.render_mode == "human" else text
        h, w = 48, 256
        img = np.full((h, w, 3), 255, dtype=np.uint8)
        mid = w // 2

        def col(v: float) -> int:
            return int(np.clip(mid + v / 5.0 * (mid - 4), 0, w - 1))

        img[h // 2, :] = 160  # the axis, x = 0 in the middle
        img[:, mid] = 160
        if self._last_u is not None:  # the last control, as a bar below the axis
            lo, hi = sorted((mid, col(self._last_u)))
            img[h // 2 + 6 : h // 2 + 12, lo : hi + 1] = (200, 120, 60)
        x = col(self._x)
        img[h // 2 - 6 : h // 2 + 1, max(0, x - 3) : x + 4] = (60, 90, 200)
        return img

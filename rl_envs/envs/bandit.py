"""The k-armed bandit of Sutton & Barto, chapter 2 (the 10-armed testbed)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from rl_envs.checks import check_int, check_real
from rl_envs.envs.base import check_action, check_options, check_render_mode, check_reward, show


def _check_std(name: str, value: float) -> float:
    return check_real(name, value, low=0.0)


#: The most arms a bandit takes (its arrays then take 8 MB each; ``k = 10**12`` would
#: have asked for terabytes).
MAX_ARMS = 10**6


class KArmedBanditEnv(gym.Env[int, int]):
    """A k-armed bandit whose true action values are redrawn at every reset.

    ## Description
    At each reset the true values q*(a) of the k arms are drawn independently from
    N(``q_mean``, ``q_std``²). Pulling arm a pays a reward drawn from N(q*(a),
    ``reward_std``²). An episode is ``steps`` pulls: one task of the 10-armed testbed
    (Sutton & Barto, section 2.3). With ``walk_std`` > 0 the task is non-stationary: after
    every pull each q*(a) takes an independent N(0, ``walk_std``²) step (Exercise 2.5 uses
    ``q_std=0`` and ``walk_std=0.01``).

    The task is non-associative: the observation is always 0. The exact truth of the
    current task is on the unwrapped env: ``q_star`` and ``optimal_action``. Passing
    ``q_star`` fixes the task: every reset then restores those values instead of drawing
    new ones (one task learned over many episodes, as ``rlbasics compare`` trains SB3).

    ## Action Space
    ``Discrete(k)``: the arm to pull.

    ## Observation Space
    ``Discrete(1)``: always 0.

    ## Rewards
    N(q*(a), ``reward_std``²) for pulling arm a.

    ## Starting State
    q* ~ N(``q_mean``, ``q_std``²) per arm, drawn with ``self.np_random``; or the fixed
    ``q_star`` if one was given.

    ## Episode End
    Truncated after ``steps`` pulls; never terminated. ``info["optimal"]`` says whether the
    arm pulled was an optimal one, ``info["regret"]`` is max_a q*(a) − q*(pulled arm), both
    for the values before this pull's random-walk step.

    ## Arguments
    ``k=10``, ``q_mean=0``, ``q_std=1``, ``reward_std=1``, ``steps=1000``, ``walk_std=0``,
    ``q_star=None`` (a fixed task: k finite values), ``render_mode`` (``"ansi"``,
    ``"rgb_array"`` or ``"human"``).

    ## References
    Sutton & Barto (2018), sections 2.1–2.3 (the 10-armed testbed, Figure 2.1) and
    Exercise 2.5. Lecture decks: CS6482 "RL: the basics" (000, "K-armed Bandit") and
    Sutton's slides (003, "n-armed bandit").

    ## Version History
    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["ansi", "rgb_array", "human"],
        "render_fps": 4,
    }
    source: ClassVar[str] = "Sutton & Barto (2018), sections 2.1-2.3, the 10-armed testbed"
    #: A bandit is a one-step problem: a pull's value is its own reward (learners use γ = 0).
    gamma: ClassVar[float] = 0.0

    def __init__(
        self,
        k: int = 10,
        *,
        q_mean: float = 0.0,
        q_std: float = 1.0,
        reward_std: float = 1.0,
        steps: int = 1000,
        walk_std: float = 0.0,
        q_star: Sequence[float] | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.k = check_int("k", k, low=2, high=MAX_ARMS)
        steps = check_int("steps", steps, low=1)
        check_render_mode(render_mode, self.metadata)
        self.q_mean = check_reward("q_mean", q_mean)
        self.q_std = _check_std("q_std", q_std)
        self.reward_std = _check_std("reward_std", reward_std)
        self.walk_std = _check_std("walk_std", walk_std)
        self.steps = steps
        self.render_mode = render_mode
        self.observation_space = spaces.Discrete(1)
        self.action_space = spaces.Discrete(self.k)
        self._fixed: NDArray[np.float64] | None = None
        if q_star is not None:
            want = f"q_star must be {self.k} finite numbers (one per arm), got {q_star!r}"
            try:  # each a number: check_real refuses strings and booleans
                fixed = np.array([check_real("q_star", v) for v in q_star], dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(want) from None
            if fixed.shape != (self.k,):
                raise ValueError(want)
            fixed.flags.writeable = False
            self._fixed = fixed
        self._q = np.full(self.k, self.q_mean) if self._fixed is None else self._fixed.copy()
        self._t = 0

    @property
    def q_star(self) -> NDArray[np.float64]:
        """The true action values of the current task (a copy)."""
        return self._q.copy()

    @property
    def optimal_action(self) -> int:
        """An arm with the largest true value (the lowest index among ties)."""
        return int(np.argmax(self._q))

    @property
    def fixed_q_star(self) -> NDArray[np.float64] | None:
        """The task every reset restores (the ``q_star`` argument, read-only), or ``None``
        when every reset draws a new one."""
        return self._fixed

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        check_options(options, ())  # a bandit's task is drawn, not chosen: no options
        super().reset(seed=seed)
        if self._fixed is None:
            self._q = self.q_mean + self.q_std * self.np_random.standard_normal(self.k)
        else:
            self._q = self._fixed.copy()
        self._t = 0
        if self.render_mode == "human":
            self.render()
        return 0, {}

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        a = check_action(action, self.k)
        q = self._q
        best = q.max()
        reward = float(q[a] + self.reward_std * self.np_random.standard_normal())
        info = {"optimal": bool(q[a] == best), "regret": float(best - q[a])}
        if self.walk_std > 0:
            self._q = q + self.walk_std * self.np_random.standard_normal(self.k)
        self._t += 1
        if self.render_mode == "human":
            self.render()
        return 0, reward, False, self._t >= self.steps, info

    def render(self) -> str | NDArray[np.uint8] | None:
        return self.render_task(self._q, self._t)

    def render_task(self, q_star: ArrayLike, pulls: int) -> str | NDArray[np.uint8] | None:
        """What :meth:`render` shows for the task ``q_star`` (``k`` values) after ``pulls``
        pulls: ``render()`` is ``render_task(self.q_star, pulls made)``; the vector env
        draws each of its copies with it. ``"human"`` prints the ``"ansi"`` text to stdout and
        returns None."""
        q = np.asarray(q_star, dtype=np.float64)
        if q.shape != (self.k,):
            raise ValueError(f"q_star must have shape ({self.k},), got {q.shape}")
        pulls = check_int("pulls", pulls, low=0)
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        best = int(np.argmax(q))
        if self.render_mode in ("ansi", "human"):
            values = " ".join(f"{v:+.2f}" for v in q)
            text = f"pull {pulls}/{self.steps}  q*: {values}  best arm {best}\n"
            return show(text) if self.render_mode == "human" else text
        # one bar per arm around a zero line; the best arm in green
        h, w = 64, 12
        img = np.full((h, w * self.k, 3), 255, dtype=np.uint8)
        scale = (h / 2 - 2) / max(1e-9, np.abs(q).max())
        mid = h // 2
        for a, v in enumerate(q):
            top, bottom = sorted((mid, round(mid - v * scale)))
            colour = (80, 170, 80) if a == best else (90, 120, 200)
            img[top : bottom + 1, a * w + 2 : (a + 1) * w - 2] = colour
        img[mid, :] = 0
        return img

"""Wrappers that shipped hyperparameters may name in rl-zoo3's ``env_wrapper`` key."""

from __future__ import annotations

from typing import SupportsFloat

import gymnasium as gym


class ScaleReward(gym.RewardWrapper):
    """Multiply every reward by ``scale`` (> 0): the optimal policy is unchanged, and every
    value is multiplied by ``scale``. ``compare`` divides learned values by it, so they are
    judged in the env's own units.

    rl-zoo3 form: ``env_wrapper: [{baselines.wrappers.ScaleReward: {scale: 0.25}}]``.
    """

    def __init__(self, env: gym.Env, scale: float) -> None:
        super().__init__(env)
        if not float(scale) > 0:
            raise ValueError(f"scale must be > 0, got {scale!r}")
        self.scale = float(scale)

    def reward(self, reward: SupportsFloat) -> float:
        return self.scale * float(reward)

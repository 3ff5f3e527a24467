"""Wrappers that shipped hyperparameters may name in rl-zoo3's ``env_wrapper`` key."""

from __future__ import annotations

from typing import SupportsFloat

import gymnasium as gym

from rl_envs.checks import check_real


class ScaleReward(gym.RewardWrapper):
    """Multiply every reward by ``scale`` (> 0): the optimal policy is unchanged, and every
    value is multiplied by ``scale``. ``compare`` divides learned values by it, so they are
    judged in the env's own units.

    rl-zoo3 form: ``env_wrapper: [{baselines.wrappers.ScaleReward: {scale: 0.25}}]``.
    """

    def __init__(self, env: gym.Env, scale: float) -> None:
        super().__init__(env)
        self.scale = check_real("scale", scale, low=0.0, low_open=True)

    def reward(self, reward: SupportsFloat) -> float:
        return self.scale * float(reward)

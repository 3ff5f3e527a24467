"""Wrappers that shipped hyperparameters may name in rl-zoo3's ``env_wrapper`` key."""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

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


class ExploringStarts(gym.Wrapper):
    """Begin each episode in a uniformly random non-terminal state of an RLBasics tabular
    env (Sutton & Barto's exploring starts, section 5.3), with probability ``prob``; else
    where the env itself begins. The wrapper asks the env for the state through
    ``reset(options={"state": s})``.

    The optimal policy is the same from every start, so the verdict on a learner is unchanged.
    The exact truth still judges values and returns from the env's own start distribution.
    What changes is the data. States the learner's own play rarely reaches (RobotRoom's
    state 9 once the policy is good) are visited at every start.

    The starts come from the wrapper's own generator, seeded from the ``seed`` of the
    first ``reset`` (a stream apart from the env's). Unseeded, they are not reproducible.
    A ``reset`` that names its own state keeps it.

    rl-zoo3 form: ``env_wrapper: [baselines.wrappers.ExploringStarts]`` (or
    ``{baselines.wrappers.ExploringStarts: {prob: 0.5}}``).
    """

    #: mixed into the seed, so the starts' stream is not the env's own stream
    _STREAM = 0x57A27

    def __init__(self, env: gym.Env, prob: float = 1.0) -> None:
        super().__init__(env)
        self.prob = check_real("prob", prob, low=0.0, high=1.0)
        base = env.unwrapped
        model = getattr(base, "model", None)
        if model is None or "state" not in getattr(base, "reset_options", ()):
            raise TypeError(
                f"ExploringStarts needs an RLBasics tabular env (one that starts in any state "
                f"through reset(options={{'state': s}})), got {type(base).__name__}"
            )
        self.starts = np.flatnonzero(~np.asarray(model.terminal, dtype=bool))
        self._starts_rng: np.random.Generator | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        if seed is not None or self._starts_rng is None:
            entropy = None if seed is None else [int(seed), self._STREAM]
            self._starts_rng = np.random.default_rng(entropy)
        if not (options and "state" in options) and self._starts_rng.random() < self.prob:
            s = int(self.starts[self._starts_rng.integers(self.starts.size)])
            options = {**(options or {}), "state": s}
        return self.env.reset(seed=seed, options=options)

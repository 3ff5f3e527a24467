"""The wrappers shipped hyperparameters may name (rl-zoo3's ``env_wrapper``)."""

import gymnasium as gym
import numpy as np
import pytest

import rl_envs  # noqa: F401  (registers the ids)
from baselines.wrappers import ExploringStarts


def _starts(env, n, seed=0):
    first, _ = env.reset(seed=seed)
    return [first] + [env.reset()[0] for _ in range(n - 1)]


def test_exploring_starts_are_uniform_over_the_non_terminal_states():
    env = ExploringStarts(gym.make("RLBasics/RobotRoom-v0"))
    live = np.flatnonzero(~env.unwrapped.model.terminal)
    n = 9000
    counts = np.bincount(_starts(env, n), minlength=env.unwrapped.model.n_states)
    assert counts[env.unwrapped.model.terminal].sum() == 0
    expected = n / live.size
    sd = np.sqrt(n * (1 / live.size) * (1 - 1 / live.size))
    assert np.all(np.abs(counts[live] - expected) < 5 * sd), counts


def test_prob_mixes_in_the_envs_own_start():
    own = gym.make("RLBasics/RobotRoom-v0").reset(seed=0)[0]  # RobotRoom starts in one state
    never = ExploringStarts(gym.make("RLBasics/RobotRoom-v0"), prob=0.0)
    assert set(_starts(never, 200)) == {own}
    half = ExploringStarts(gym.make("RLBasics/RobotRoom-v0"), prob=0.5)
    starts = np.array(_starts(half, 4000))
    live = (~half.unwrapped.model.terminal).sum()
    # P(own start) = 0.5 + 0.5 / live: the exploring half lands there too
    p = 0.5 + 0.5 / live
    assert abs((starts == own).mean() - p) < 5 * np.sqrt(p * (1 - p) / starts.size)


def test_the_starts_are_reproducible_and_a_stream_of_their_own():
    def seq(seed):
        return _starts(ExploringStarts(gym.make("RLBasics/GridWorld-v0")), 50, seed)

    assert seq(3) == seq(3)
    assert seq(3) != seq(4)
    # not the env's own stream: the wrapper's first draw differs from np_random's
    env = ExploringStarts(gym.make("RLBasics/GridWorld-v0"))
    env.reset(seed=5)
    assert env._starts_rng.random() != np.random.default_rng(5).random()


def test_a_reset_that_names_its_state_keeps_it_and_episodes_run_as_the_envs_own():
    env = ExploringStarts(gym.make("RLBasics/CliffRoom-v0"))
    assert env.reset(seed=0, options={"state": 3})[0] == 3
    wrapped = ExploringStarts(gym.make("RLBasics/RobotRoom-v0"))
    s, info = wrapped.reset(seed=1)
    assert info["prob"] == 1.0  # a chosen start, as reset(options={"state": s}) reports it
    plain = gym.make("RLBasics/RobotRoom-v0")
    plain.reset(seed=1, options={"state": s})  # the same env stream from the same start
    actions = np.random.default_rng(0).integers(0, 4, 300)
    for a in actions:  # then the steps are the env's own: one draw each, the same outcomes
        got, want = wrapped.step(a), plain.step(a)
        assert got[:4] == want[:4]
        if got[2] or got[3]:
            s, _ = wrapped.reset()
            plain.reset(options={"state": s})


def test_exploring_starts_refuse_what_they_cannot_do():
    with pytest.raises(ValueError, match="prob"):
        ExploringStarts(gym.make("RLBasics/RobotRoom-v0"), prob=1.5)
    with pytest.raises(TypeError, match="ExploringStarts needs an RLBasics tabular env"):
        ExploringStarts(gym.make("CartPole-v1"))

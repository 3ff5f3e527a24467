"""The k-armed bandit env (Sutton & Barto, section 2.3): its samples match its q*."""

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import rl_envs  # noqa: F401


def test_q_star_is_redrawn_from_its_normal_at_every_reset():
    env = gym.make("RLBasics/KArmedBandit-v0").unwrapped
    env.reset(seed=0)
    draws = np.array([env.reset() and env.q_star for _ in range(2000)])  # (2000, 10)
    assert draws.shape == (2000, 10)
    # N(0, 1) per arm: mean within 4 standard errors, and a KS test on all draws
    assert np.abs(draws.mean()) < 4 / np.sqrt(draws.size)
    assert stats.kstest(draws.ravel(), "norm").pvalue > 1e-4


def test_rewards_are_normal_around_q_star_and_info_is_exact():
    env = gym.make("RLBasics/KArmedBandit-v0", steps=10**6).unwrapped
    env.reset(seed=1)
    q = env.q_star
    n = 4000
    for a in (0, env.optimal_action):
        rewards = []
        for _ in range(n):
            _, r, terminated, truncated, info = env.step(a)
            rewards.append(r)
            assert info == {
                "optimal": a == int(np.argmax(q)),
                "regret": pytest.approx(q.max() - q[a]),
            }
            assert not terminated and not truncated
        rewards = np.array(rewards)
        assert abs(rewards.mean() - q[a]) < 4 / np.sqrt(n)
        assert stats.kstest(rewards - q[a], "norm").pvalue > 1e-4
    np.testing.assert_array_equal(env.q_star, q)  # stationary: q* never moves


def test_an_episode_is_steps_pulls():
    env = gym.make("RLBasics/KArmedBandit-v0", steps=5)
    env.reset(seed=0)
    ends = [env.step(0)[3] for _ in range(5)]
    assert ends == [False, False, False, False, True]


def test_random_walk_moves_every_arm_by_walk_std():
    env = gym.make("RLBasics/KArmedBandit-v0", q_std=0.0, walk_std=0.01, steps=10**6).unwrapped
    env.reset(seed=2)
    np.testing.assert_array_equal(env.q_star, 0.0)  # Exercise 2.5 starts all arms equal
    steps = []
    for _ in range(3000):
        before = env.q_star
        env.step(0)
        steps.append(env.q_star - before)
    steps = np.array(steps)
    assert steps.std() == pytest.approx(0.01, rel=0.03)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"k": 1}, "k must be an integer in 2..1000000"),
        ({"k": 2.5}, "k must be an integer in 2..1000000"),
        ({"q_std": -1}, "q_std must be a finite number >= 0"),
        ({"reward_std": -0.1}, "reward_std must be a finite number >= 0"),
        ({"walk_std": float("nan")}, "walk_std must be a finite number"),
        ({"steps": 0}, "steps must be a positive integer"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("RLBasics/KArmedBandit-v0", **kwargs)


def test_a_fixed_task_survives_resets():
    env = gym.make("RLBasics/KArmedBandit-v0", q_star=[0.0, 1.0, -1.0], k=3)
    env.reset(seed=0)
    np.testing.assert_array_equal(env.unwrapped.q_star, [0.0, 1.0, -1.0])
    env.reset(seed=1)
    np.testing.assert_array_equal(env.unwrapped.q_star, [0.0, 1.0, -1.0])
    assert env.unwrapped.optimal_action == 1
    with pytest.raises(ValueError, match="q_star must be 3 finite numbers"):
        gym.make("RLBasics/KArmedBandit-v0", k=3, q_star=[0.0, np.nan, 1.0])
    with pytest.raises(ValueError, match="q_star must be 10 finite numbers"):
        gym.make("RLBasics/KArmedBandit-v0", q_star=[0.0, 1.0])

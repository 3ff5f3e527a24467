"""Russell & Norvig (2010) 4x3 world: Figure 17.3 utilities and Figure 17.2 policies.

Figure 17.3 prints the utilities for R(s) = -0.04 and γ = 1 to three decimals.
"""

import itertools

import gymnasium as gym
import numpy as np
import pytest

from rl_envs.envs.grid import DOWN, LEFT, RIGHT, UP
from rl_envs.solvers import policy_evaluation, policy_iteration, value_iteration

NAN = np.nan
#: Figure 17.3, top row first; the wall is NaN, the exits have value 0 here because the
#: book's +1/-1 is paid on the step into them (see RobotRoomEnv's docstring).
FIG_17_3 = [
    [0.812, 0.868, 0.918, 0.0],
    [0.762, NAN, 0.660, 0.0],
    [0.705, 0.655, 0.611, 0.388],
]
#: Figure 17.2(a): the optimal policy for R(s) = -0.04 (None: exit or wall).
FIG_17_2A = [
    [RIGHT, RIGHT, RIGHT, None],
    [UP, None, UP, None],
    [UP, LEFT, LEFT, LEFT],
]


def _solve(step_reward):
    env = gym.make("RLBasics/RobotRoom-v0", step_reward=step_reward).unwrapped
    return env, policy_iteration(env.model, gamma=1.0)


def test_figure_17_3_utilities():
    env, sol = _solve(-0.04)
    np.testing.assert_allclose(env.to_grid(sol.V), FIG_17_3, atol=5e-4 + 1e-9)
    np.testing.assert_allclose(value_iteration(env.model, gamma=1.0).V, sol.V, atol=1e-8)


def test_figure_17_2a_optimal_policy_is_unique():
    env, sol = _solve(-0.04)
    opt = sol.optimal_actions
    for s, (r, c) in enumerate(env.layout.cells):
        expected = FIG_17_2A[r][c]
        if expected is not None:
            assert set(np.flatnonzero(opt[s])) == {expected}, (r, c)


def test_utility_of_start_by_policy_evaluation():
    env, sol = _solve(-0.04)
    V = policy_evaluation(env.model, sol.policy, gamma=1.0)
    assert V[7] == pytest.approx(0.705, abs=5e-4)  # start cell (row 2, col 0)


@pytest.mark.parametrize("step_reward", [-2.0, -1.7])
def test_painful_life_heads_for_the_nearest_exit(step_reward):
    # Figure 17.2(b), R(s) < -1.6284: the robot takes the -1 exit when it is nearest.
    # The deck (000) uses a step reward of -2.
    env, sol = _solve(step_reward)
    cell = {tuple(rc): s for s, rc in enumerate(env.layout.cells.tolist())}
    assert sol.policy[cell[(1, 2)]] == RIGHT  # beside the pit: jump in
    assert sol.policy[cell[(2, 3)]] == UP  # below the pit: jump in
    assert sol.policy[cell[(2, 2)]] == RIGHT


def test_mildly_negative_reward_takes_the_long_safe_way():
    # -0.0221 < R(s) < 0 (Figure 17.2(b)): no risk of the pit at all; from (1, 2) the robot
    # moves left into the wall so that a slip can never take it into -1.
    env, sol = _solve(-0.01)
    cell = {tuple(rc): s for s, rc in enumerate(env.layout.cells.tolist())}
    assert sol.policy[cell[(1, 2)]] == LEFT
    assert sol.policy[cell[(2, 3)]] == DOWN


def _switch_points(lo=-2.0, hi=-0.001, n=1000):
    """Step rewards in [lo, hi) at which the optimal policy changes, located to 1e-6."""

    def policy(r):
        return tuple(_solve(r)[1].policy)

    grid = np.linspace(lo, hi, n)
    points, prev = [], policy(grid[0])
    for a, b in itertools.pairwise(grid):
        if policy(b) != prev:
            while b - a > 1e-6:
                mid = (a + b) / 2
                a, b = (mid, b) if policy(mid) == prev else (a, mid)
            points.append(b)
            prev = policy(b)
    return points


def test_policy_regimes_of_figure_17_2b():
    # Figure 17.2(b) prints four regimes, bounded by -1.6284, -0.4278, -0.0850 and -0.0221,
    # and the solutions manual (Exercise 17.5) counts nine distinct optimal policies for
    # r < 0. Exact policy iteration finds eight switch points in [-2, 0) — nine policies —
    # and reproduces -0.0850 and -0.0221 to the printed digits; the book's -1.6284 and
    # -0.4278 do not match the exact switches at -1.6497 and -0.4526.
    points = _switch_points()
    expected = [-1.6497, -1.5643, -0.7311, -0.4526, -0.0850, -0.0448, -0.0274, -0.0221]
    np.testing.assert_allclose(points, expected, atol=1e-4)

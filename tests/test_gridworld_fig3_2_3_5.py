"""Sutton & Barto (2018) gridworld, Example 3.5 (Figure 3.2) and Example 3.8 (Figure 3.5).

The same tables are printed in deck 000 ("Value Functions", "Bellman's Optimality
Equation"). The book prints one decimal, so values are compared within 0.05.
"""

import gymnasium as gym
import numpy as np
import pytest

from rl_envs.envs.grid import DOWN, LEFT, RIGHT, UP
from rl_envs.solvers import policy_evaluation, policy_iteration, value_iteration

#: Figure 3.2 (right): v_π of the equiprobable random policy, γ = 0.9.
FIG_3_2 = [
    [3.3, 8.8, 4.4, 5.3, 1.5],
    [1.5, 3.0, 2.3, 1.9, 0.5],
    [0.1, 0.7, 0.7, 0.4, -0.4],
    [-1.0, -0.4, -0.4, -0.6, -1.2],
    [-1.9, -1.3, -1.2, -1.4, -2.0],
]
#: Figure 3.5 (middle): v*, γ = 0.9.
FIG_3_5 = [
    [22.0, 24.4, 22.0, 19.4, 17.5],
    [19.8, 22.0, 19.8, 17.8, 16.0],
    [17.8, 19.8, 17.8, 16.0, 14.4],
    [16.0, 17.8, 16.0, 14.4, 13.0],
    [14.4, 16.0, 14.4, 13.0, 11.7],
]


@pytest.fixture
def env():
    return gym.make("RLBasics/GridWorld-v0").unwrapped


@pytest.mark.parametrize("method", ["exact", "iterative"])
def test_figure_3_2_random_policy_values(env, method):
    uniform = np.full((25, 4), 0.25)
    V = policy_evaluation(env.model, uniform, gamma=0.9, method=method)
    np.testing.assert_allclose(env.to_grid(V), FIG_3_2, atol=0.05 + 1e-9)


@pytest.mark.parametrize("solver", [value_iteration, policy_iteration])
def test_figure_3_5_optimal_values(env, solver):
    np.testing.assert_allclose(
        env.to_grid(solver(env.model, gamma=0.9).V), FIG_3_5, atol=0.05 + 1e-9
    )


def test_closed_form_value_of_A(env):
    # From A the optimal policy jumps to A' (+10) and walks straight back up in 4 steps:
    # v*(A) = 10 + 0.9^5 * 10 + ... = 10 / (1 - 0.9^5)
    V = policy_iteration(env.model, gamma=0.9).V
    assert V[1] == pytest.approx(10 / (1 - 0.9**5), abs=1e-10)
    assert V[1] == pytest.approx(24.419, abs=5e-4)
    # every action in B jumps to B' (state 13) with +5: v*(B) = 5 + 0.9 v*(B')
    assert V[3] == pytest.approx(5 + 0.9 * V[13], abs=1e-10)


def test_figure_3_5_optimal_policy(env):
    # Figure 3.5 (right): every cell lists all optimal moves. Spot checks that pin the
    # teleport structure: below A everyone heads up, B is never worth a detour from A's
    # column, and in A and B every action is optimal.
    sol = value_iteration(env.model, gamma=0.9)
    opt = sol.optimal_actions
    assert opt[1].all() and opt[3].all()  # A, B: all actions teleport
    assert set(np.flatnonzero(opt[21])) == {UP}  # A' walks straight back up
    assert set(np.flatnonzero(opt[0])) == {RIGHT}  # top-left steps into A
    assert set(np.flatnonzero(opt[2])) == {LEFT}
    assert set(np.flatnonzero(opt[4])) == {LEFT}  # top-right goes for B
    assert set(np.flatnonzero(opt[24])) == {UP, LEFT}  # bottom-right: both ways tie
    assert DOWN not in np.flatnonzero(opt[6])

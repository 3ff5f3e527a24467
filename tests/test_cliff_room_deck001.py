"""Deck 001 (TUM lecture 11, section 2.2): the 12-position grid world's printed numbers.

The deck's figure is lost; CliffRoomEnv's default room reproduces every number the deck
prints. The deck labels positions x0..x11; in our state numbering (row-major over free
cells) x0 = 10 (start), x1 = 7, x7 = 6, x9 = 8 (red), x10 = 9, x11 = 11 (goal).
The deck's action order is (up, left, down, right); ours is (up, right, down, left).
"""

import gymnasium as gym
import numpy as np
import pytest

from rl_envs.envs.grid import DOWN, LEFT, RIGHT, UP
from rl_envs.solvers import action_values, greedy_policy, policy_evaluation, value_iteration

X0, X1, X7, X9, X10, X11 = 10, 7, 6, 8, 9, 11
DECK_ORDER = [UP, LEFT, DOWN, RIGHT]


@pytest.fixture
def env():
    return gym.make("RLBasics/CliffRoom-v0").unwrapped


@pytest.fixture
def uniform(env):
    return np.full((env.model.n_states, 4), 0.25)


@pytest.mark.parametrize("method", ["exact", "iterative"])
def test_value_of_the_uniform_random_policy(env, uniform, method):
    # "V(x) in PC Memory": x0 -126.5, x1 -122.5, ..., x10 -52, x11 0 (γ = 1)
    V = policy_evaluation(env.model, uniform, gamma=1.0, method=method, theta=1e-12)
    np.testing.assert_allclose(V[[X0, X1, X10, X11]], [-126.5, -122.5, -52.0, 0.0], atol=1e-8)


def test_the_decks_linear_equations_hold(env, uniform):
    # V(x0) = 3/4 (-1 + V(x0)) + 1/4 (-1 + V(x1))
    # V(x10) = 1/4 (-2 + V(x9)) + 1/4 (-1 + V(x7)) + 1/4 (-1 + V(x10)) + 1/4 (-1 + V(x11))
    # (the deck writes 0 for the move into x11; its values need -1, see CliffRoomEnv)
    V = policy_evaluation(env.model, uniform, gamma=1.0)
    assert V[X0] == pytest.approx(0.75 * (-1 + V[X0]) + 0.25 * (-1 + V[X1]))
    assert V[X1] == pytest.approx(0.25 * (-1 + V[X0]) + 0.5 * (-1 + V[X1]) + 0.25 * (-1 + V[3]))
    assert V[X10] == pytest.approx(
        0.25 * (-2 + V[X9]) + 0.25 * (-1 + V[X7]) + 0.25 * (-1 + V[X10]) + 0.25 * (-1 + 0.0)
    )


def test_action_values_of_the_greedy_policy(env, uniform):
    # "Q(x, u) in PC Memory" for π2, greedy with respect to V^π1 (policy improvement)
    m = env.model
    V1 = policy_evaluation(m, uniform, gamma=1.0)
    pi2 = greedy_policy(action_values(m, V1, gamma=1.0))
    Q2 = action_values(m, policy_evaluation(m, pi2, gamma=1.0), gamma=1.0)
    np.testing.assert_allclose(Q2[X0, DECK_ORDER], [-9, -10, -10, -10], atol=1e-9)
    np.testing.assert_allclose(Q2[X1, DECK_ORDER], [-8, -9, -10, -9], atol=1e-9)
    np.testing.assert_allclose(Q2[X10, DECK_ORDER], [-3, -4, -1, -2], atol=1e-9)
    np.testing.assert_allclose(Q2[X11], 0.0)
    # π2 is not yet optimal: it walks through a red cell that the optimum avoids
    V_star = value_iteration(m, gamma=1.0).V
    assert V_star[X0] == -8.0 and Q2[X0].max() == -9.0


def test_q_of_the_random_policy_is_consistent(env, uniform):
    # Q^π1(x, u) = r + V^π1(x'), and V^π1(x) is the average of Q^π1(x, .)
    m = env.model
    V1 = policy_evaluation(m, uniform, gamma=1.0)
    Q1 = action_values(m, V1, gamma=1.0)
    np.testing.assert_allclose(Q1.mean(axis=1), V1, atol=1e-9)
    assert Q1[X0, UP] == pytest.approx(-1 + V1[X1])
    assert Q1[X0, RIGHT] == pytest.approx(-1 + V1[X0])  # a wall: stays and pays


@pytest.mark.parametrize(
    "desc", [["SG"], ["GS"], ["S", "G"], ["S#G", "..."], ["S" + "." * 50 + "G"]]
)
def test_any_rectangular_room(desc):
    env = gym.make("RLBasics/CliffRoom-v0", desc=desc).unwrapped
    V = value_iteration(env.model, gamma=1.0).V
    start = int(np.flatnonzero(env.model.initial)[0])
    hops = {("SG",): 1, ("GS",): 1, ("S", "G"): 1, ("S#G", "..."): 4}.get(tuple(desc), 51)
    assert V[start] == -hops


def test_red_cells_are_avoided_when_a_detour_is_cheap():
    # through the red cell: -2 - 1 = -3; around it: four moves of -1 = -4
    env = gym.make("RLBasics/CliffRoom-v0", desc=["SRG", "..."]).unwrapped
    sol = value_iteration(env.model, gamma=1.0)
    assert sol.V[0] == -3.0 and sol.policy[0] == RIGHT
    env = gym.make("RLBasics/CliffRoom-v0", desc=["SRG", "..."], red_reward=-5).unwrapped
    sol = value_iteration(env.model, gamma=1.0)
    assert sol.V[0] == -4.0 and sol.policy[0] == DOWN

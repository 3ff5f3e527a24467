"""Sutton & Barto (2018) recycling robot: Example 3.3's table, Example 3.9's equations."""

import gymnasium as gym
import numpy as np
import pytest

from rl_envs.envs.recycling_robot import HIGH, LOW, RECHARGE, SEARCH, WAIT
from rl_envs.model import TabularModel
from rl_envs.solvers import policy_iteration, value_iteration

PARAMS = [
    {},
    {"alpha": 0.5, "beta": 0.9, "r_search": 3.0, "r_wait": 0.5},
    {"alpha": 0.1, "beta": 0.1, "r_search": 1.5, "r_wait": 1.0},
    {"alpha": 1.0, "beta": 0.0, "r_search": 2.0, "r_wait": -1.0, "rescue_reward": -10.0},
]


def _env(**kwargs):
    return gym.make("RLBasics/RecyclingRobot-v0", **kwargs).unwrapped


@pytest.mark.parametrize("kw", PARAMS)
@pytest.mark.parametrize("gamma", [0.5, 0.9])
def test_example_3_9_bellman_optimality_equations(kw, gamma):
    # v*(h) = max{ r_s + γ[α v*(h) + (1-α) v*(l)],  r_w + γ v*(h) }
    # v*(l) = max{ β r_s - 3(1-β) + γ[(1-β) v*(h) + β v*(l)],  r_w + γ v*(l),  γ v*(h) }
    p = {"alpha": 0.8, "beta": 0.4, "r_search": 2.0, "r_wait": 1.0, "rescue_reward": -3.0, **kw}
    a, b, rs, rw, rr = (p[k] for k in ("alpha", "beta", "r_search", "r_wait", "rescue_reward"))
    h, low = policy_iteration(_env(**kw).model, gamma=gamma).V
    assert h == pytest.approx(max(rs + gamma * (a * h + (1 - a) * low), rw + gamma * h))
    assert low == pytest.approx(
        max(b * rs + (1 - b) * rr + gamma * ((1 - b) * h + b * low), rw + gamma * low, gamma * h)
    )


def test_example_3_3_transition_table():
    m = _env(alpha=0.7, beta=0.2, r_search=2.5, r_wait=0.5).model
    # (s, a, s', p, r) rows of the book's table
    table = [
        (HIGH, SEARCH, HIGH, 0.7, 2.5),
        (HIGH, SEARCH, LOW, 0.3, 2.5),
        (LOW, SEARCH, HIGH, 0.8, -3.0),
        (LOW, SEARCH, LOW, 0.2, 2.5),
        (HIGH, WAIT, HIGH, 1.0, 0.5),
        (LOW, WAIT, LOW, 1.0, 0.5),
        (LOW, RECHARGE, HIGH, 1.0, 0.0),
    ]
    for s, a, t, p, r in table:
        assert m.P[s, a, t] == pytest.approx(p)
        assert m.R[s, a, t] == r
    assert m.P[HIGH, WAIT, LOW] == 0.0 and m.P[LOW, RECHARGE, LOW] == 0.0
    np.testing.assert_array_equal(m.action_mask, [[True, True, False], [True, True, True]])


def test_default_optimal_policy_searches_high_and_recharges_low():
    sol = value_iteration(_env().model, gamma=0.9)
    assert list(sol.policy) == [SEARCH, RECHARGE]
    assert sol.Q[HIGH, RECHARGE] == -np.inf


@pytest.mark.parametrize("kw", PARAMS)
def test_recharge_in_high_cannot_change_v_star(kw):
    # the masked action duplicates "wait", so the unmasked MDP has the same v*: DQN, which
    # sees all three actions, learns the book's values
    m = _env(**kw).model
    unmasked = TabularModel(P=m.P, R=m.R, terminal=m.terminal, initial=m.initial)
    np.testing.assert_allclose(
        value_iteration(unmasked, gamma=0.9).V, value_iteration(m, gamma=0.9).V, atol=1e-9
    )
    np.testing.assert_array_equal(m.P[HIGH, RECHARGE], m.P[HIGH, WAIT])


def test_action_masks_for_maskable_ppo():
    env = gym.make("RLBasics/RecyclingRobot-v0")
    obs, info = env.reset(seed=0)
    expected = [True, True, True] if obs == LOW else [True, True, False]
    np.testing.assert_array_equal(env.unwrapped.action_masks(), expected)
    np.testing.assert_array_equal(info["action_mask"], env.unwrapped.action_masks())
    # an unmasked agent may still choose recharge in high: it waits
    env.unwrapped.s = HIGH
    obs, reward, *_ = env.step(RECHARGE)
    assert obs == HIGH and reward == 1.0


@pytest.mark.parametrize(("kw", "name"), [({"alpha": 1.2}, "alpha"), ({"beta": -0.1}, "beta")])
def test_probabilities_outside_unit_interval_are_rejected(kw, name):
    with pytest.raises(ValueError, match=rf"{name} must be a finite number in \[0, 1\]"):
        _env(**kw)

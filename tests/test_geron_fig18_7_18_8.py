"""Géron, Hands-On ML, chapter 18: the Markov chain (Figure 18-7) and the MDP (Figure 18-8).

The printed arrays are the output of Géron's 50 sweeps of Q-value iteration (Equation
18-3), shown to 8 decimals.
"""

import gymnasium as gym
import numpy as np
import pytest

import rl_envs  # noqa: F401
from rl_envs.envs import markov_chain_model, three_state_mdp_model
from rl_envs.model import TabularModel
from rl_envs.solvers import (
    ImproperPolicyError,
    absorbing_chain,
    policy_evaluation,
    policy_iteration,
    q_value_iteration,
    value_iteration,
)

inf = np.inf
#: Géron's printed Q-values after 50 sweeps, γ = 0.90 and γ = 0.95.
GERON_Q = {
    0.90: [
        [18.91891892, 17.02702702, 13.62162162],
        [0.0, -inf, -4.87971488],
        [-inf, 50.13365013, -inf],
    ],
    0.95: [
        [21.73304188, 20.63807938, 16.70138772],
        [0.95462106, -inf, 1.01361207],
        [-inf, 53.70728682, -inf],
    ],
}
GERON_POLICY = {0.90: [0, 0, 1], 0.95: [0, 2, 1]}


@pytest.fixture(scope="module")
def model() -> TabularModel:
    return gym.make("RLBasics/ThreeStateMDP-v0").unwrapped.model


@pytest.mark.parametrize("gamma", [0.90, 0.95])
def test_fifty_sweeps_reproduce_the_printed_q_values(model, gamma):
    sol = q_value_iteration(model, gamma=gamma, max_iterations=50, raise_on_max=False)
    np.testing.assert_allclose(sol.Q, GERON_Q[gamma], rtol=0, atol=6e-9)
    assert sol.policy.tolist() == GERON_POLICY[gamma]


def test_exact_fixed_point_gamma_090_is_what_geron_prints(model):
    # 50 sweeps have converged for γ = 0.9 (to 3.4e-9, below the printed 8 decimals plus
    # rounding): Q*(s0, a0) = 7 / 0.37 = 700/37 exactly
    sol = value_iteration(model, gamma=0.9)
    np.testing.assert_allclose(sol.Q, GERON_Q[0.90], rtol=0, atol=1e-8)
    assert sol.Q[0, 0] == pytest.approx(700 / 37, abs=1e-12)
    assert sol.policy.tolist() == [0, 0, 1]


def test_fifty_sweeps_have_not_converged_for_gamma_095(model):
    sol = value_iteration(model, gamma=0.95)
    assert sol.policy.tolist() == [0, 2, 1]  # same decision: go through the fire
    gap = sol.Q[np.isfinite(sol.Q)] - np.array(GERON_Q[0.95])[np.isfinite(sol.Q)]
    np.testing.assert_allclose(gap, 0.16620817, atol=1e-6)  # the same shortfall everywhere
    assert sol.Q[0, 0] == pytest.approx(21.89925005, abs=1e-8)


@pytest.mark.parametrize("gamma", [0.90, 0.95])
def test_solvers_agree(model, gamma):
    vi = value_iteration(model, gamma=gamma)
    pi = policy_iteration(model, gamma=gamma)
    qvi = q_value_iteration(model, gamma=gamma)
    lin = policy_evaluation(model, vi.policy, gamma=gamma)
    for other in (pi.V, qvi.V, lin):
        np.testing.assert_allclose(vi.V, other, atol=1e-8)
    np.testing.assert_allclose(vi.Q, pi.Q, atol=1e-8)


def test_unavailable_actions_are_masked_and_minus_inf(model):
    assert model.action_mask.tolist() == [
        [True, True, True],
        [True, False, True],
        [False, True, False],
    ]
    Q = value_iteration(model, gamma=0.9).Q
    assert np.isneginf(Q[~model.action_mask]).all()
    assert np.isfinite(Q[model.action_mask]).all()


def test_mdp_constants_are_kwargs_and_validated():
    m = three_state_mdp_model(reward_fire=-10.0)
    assert value_iteration(m, gamma=0.9).policy[1] == 2  # a cheaper fire is worth crossing
    with pytest.raises(ValueError, match="reward_fire"):
        three_state_mdp_model(reward_fire=float("nan"))


# ---------------------------------------------------------------- Figure 18-7
def test_markov_chain_steps_and_absorption():
    # t1 = 1 + 0.9 t2, t2 = 1 + t1  =>  t1 = 19, t2 = 20;  t0 = (1 + 0.2 t1) / 0.3 = 16
    a = absorbing_chain(markov_chain_model())
    np.testing.assert_allclose(a.steps, [16.0, 19.0, 20.0, 0.0], atol=1e-12)
    assert a.terminal_states.tolist() == [3]
    np.testing.assert_allclose(a.probabilities, np.ones((4, 1)), atol=1e-12)


def test_markov_chain_steps_equal_undiscounted_value_of_minus_one_per_step():
    m = markov_chain_model()
    V = policy_evaluation(m, np.zeros(4, dtype=int), gamma=1.0)
    np.testing.assert_allclose(-V, absorbing_chain(m).steps, atol=1e-10)


def test_markov_chain_steps_match_simulation():
    m = markov_chain_model()
    rng = np.random.default_rng(0)
    P = m.P[:, 0]
    lengths = []
    for _ in range(4000):
        s, n = 0, 0
        while s != 3:
            s = rng.choice(4, p=P[s])
            n += 1
        lengths.append(n)
    lengths = np.array(lengths)
    se = lengths.std() / np.sqrt(lengths.size)
    assert abs(lengths.mean() - 16.0) < 4 * se


def test_absorption_probabilities_split_between_two_exits():
    # a gambler's-ruin chain 0 <- 1 <-> 2 <-> 3 -> 4: from the middle, P(left) = 1/2
    P = np.zeros((5, 1, 5))
    P[0, 0, 0] = P[4, 0, 4] = 1.0
    for s in (1, 2, 3):
        P[s, 0, s - 1] = P[s, 0, s + 1] = 0.5
    terminal = np.array([True, False, False, False, True])
    m = TabularModel(P=P, R=np.zeros_like(P), terminal=terminal, initial=np.eye(5)[2])
    a = absorbing_chain(m)
    np.testing.assert_allclose(a.probabilities[1:4], [[0.75, 0.25], [0.5, 0.5], [0.25, 0.75]])
    np.testing.assert_allclose(a.steps, [0, 3, 4, 3, 0])  # k (n - k) for n = 4


def test_absorbing_chain_rejects_chains_that_are_never_absorbed():
    P = np.zeros((3, 1, 3))
    P[0, 0, 1] = P[1, 0, 0] = P[2, 0, 2] = 1.0  # 0 <-> 1 forever
    m = TabularModel(
        P=P, R=np.zeros_like(P), terminal=np.array([False, False, True]), initial=np.eye(3)[0]
    )
    with pytest.raises(ImproperPolicyError, match="state\\(s\\) 0, 1"):
        absorbing_chain(m)


def test_absorbing_chain_needs_a_policy_with_several_actions(model):
    with pytest.raises(ValueError, match="policy is required"):
        absorbing_chain(model)

"""Solvers agree with each other: value iteration = policy iteration = exact evaluation of
the greedy policy = iterative evaluation, on the lecture envs and on random MDPs."""

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rl_envs import TabularModel
from rl_envs.solvers import (
    ConvergenceError,
    ImproperPolicyError,
    UnboundedRewardError,
    action_values,
    greedy_policy,
    optimal_actions,
    policy_evaluation,
    policy_iteration,
    q_value_iteration,
    value_iteration,
)


def random_mdp(seed, S, A, *, n_terminal=0, masked=False, episodic=False):
    """A random MDP. ``episodic``: every available action reaches a terminal state with
    probability >= 0.05 and costs something, so every policy is proper under gamma = 1."""
    rng = np.random.default_rng(seed)
    P = rng.dirichlet(np.full(S, 0.5), size=(S, A))
    P[rng.random((S, A, S)) < 0.3] = 0.0
    P[np.arange(S), :, rng.integers(0, S, S)] += 1e-3  # no empty rows
    terminal = np.zeros(S, bool)
    terminal[rng.choice(S, n_terminal, replace=False)] = True
    if episodic:
        P[:, :, terminal] += 0.05 / n_terminal
    P /= P.sum(axis=2, keepdims=True)
    R = rng.normal(size=(S, A, S))
    if episodic:
        R = -np.abs(R) - 0.1
    P[terminal] = 0.0
    P[terminal, :, terminal] = 1.0
    R[terminal] = 0.0
    mask = rng.random((S, A)) < 0.7 if masked else np.ones((S, A), bool)
    mask[np.arange(S), rng.integers(0, A, S)] = True
    start = ~terminal / (~terminal).sum()  # episodes start only in non-terminal states
    return TabularModel(P=P, R=R, terminal=terminal, initial=start, action_mask=mask)


def assert_solvers_agree(m, gamma, atol):
    raw = value_iteration(m, gamma=gamma, tol=1e-12, exact=False)
    vi = value_iteration(m, gamma=gamma, tol=1e-12)
    qvi = q_value_iteration(m, gamma=gamma, tol=1e-12)
    pi = policy_iteration(m, gamma=gamma)
    np.testing.assert_allclose(raw.V, pi.V, atol=atol)
    np.testing.assert_allclose(vi.V, pi.V, atol=atol)
    np.testing.assert_array_equal(vi.policy, pi.policy)  # one tie-break for both
    np.testing.assert_allclose(qvi.Q, pi.Q, atol=atol)
    np.testing.assert_allclose(vi.Q, pi.Q, atol=atol)
    # the greedy policy of either is optimal: its exact value is V*
    for policy in (vi.policy, pi.policy):
        np.testing.assert_allclose(policy_evaluation(m, policy, gamma=gamma), pi.V, atol=atol)
        assert m.action_mask[np.arange(m.n_states), policy][~m.terminal].all()
    np.testing.assert_allclose(
        policy_evaluation(m, vi.policy, gamma=gamma, method="iterative", theta=1e-12),
        pi.V,
        atol=atol,
    )
    # Bellman optimality: V = max over available actions of the one-step lookahead
    Q = action_values(m, pi.V, gamma=gamma)
    np.testing.assert_allclose(Q.max(axis=1), pi.V, atol=atol)
    assert np.isneginf(Q[~m.action_mask & ~m.terminal[:, None]]).all()
    np.testing.assert_allclose(pi.V[m.terminal], 0.0)


def test_solvers_agree_on_lecture_envs(tabular_id):
    env = gym.make(tabular_id).unwrapped
    assert_solvers_agree(env.model, env.gamma, atol=1e-8)


@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.9, 0.99])
def test_solvers_agree_on_lecture_envs_at_other_discounts(tabular_id, gamma):
    assert_solvers_agree(gym.make(tabular_id).unwrapped.model, gamma, atol=1e-7)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    S=st.integers(1, 9),
    A=st.integers(1, 4),
    gamma=st.sampled_from([0.0, 0.3, 0.9, 0.99]),
    masked=st.booleans(),
    n_terminal=st.integers(0, 2),
)
def test_solvers_agree_on_random_mdps(seed, S, A, gamma, masked, n_terminal):
    m = random_mdp(seed, S, A, n_terminal=min(n_terminal, S - 1), masked=masked)
    assert_solvers_agree(m, gamma, atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    S=st.integers(2, 9),
    A=st.integers(1, 4),
    masked=st.booleans(),
    n_terminal=st.integers(1, 2),
)
def test_solvers_agree_on_random_episodic_mdps_undiscounted(seed, S, A, masked, n_terminal):
    m = random_mdp(seed, S, A, n_terminal=min(n_terminal, S - 1), masked=masked, episodic=True)
    assert_solvers_agree(m, 1.0, atol=1e-6)


def test_exact_and_iterative_evaluation_agree_for_the_random_policy(tabular_id):
    env = gym.make(tabular_id).unwrapped
    m = env.model
    uniform = m.action_mask / m.action_mask.sum(axis=1, keepdims=True)
    exact = policy_evaluation(m, uniform, gamma=env.gamma)
    iterative = policy_evaluation(m, uniform, gamma=env.gamma, method="iterative", theta=1e-12)
    np.testing.assert_allclose(exact, iterative, atol=1e-8)


def test_int_and_one_hot_policies_are_the_same():
    m = random_mdp(0, 6, 3)
    policy = np.array([0, 1, 2, 0, 1, 2])
    np.testing.assert_allclose(
        policy_evaluation(m, policy, gamma=0.9), policy_evaluation(m, np.eye(3)[policy], gamma=0.9)
    )


def test_greedy_tie_break_is_lowest_index_and_tolerant():
    Q = np.array([[1.0, 1.0 + 1e-13, 0.0], [-np.inf, 2.0, 2.0], [0.0, -1.0, 5.0]])
    np.testing.assert_array_equal(greedy_policy(Q), [0, 1, 2])
    np.testing.assert_array_equal(
        optimal_actions(Q), [[True, True, False], [False, True, True], [False, False, True]]
    )


def test_value_iteration_reports_iterations_and_tolerance():
    m = gym.make("RLBasics/GridWorld-v0").unwrapped.model
    loose = value_iteration(m, gamma=0.9, tol=1e-2)
    tight = value_iteration(m, gamma=0.9, tol=1e-10)
    assert 1 < loose.iterations < tight.iterations
    # sup-norm change below tol => within tol * gamma / (1 - gamma) of v*
    assert np.abs(loose.V - tight.V).max() <= 1e-2 * 0.9 / 0.1
    with pytest.raises(ConvergenceError, match="max_iterations=5"):
        value_iteration(m, gamma=0.9, max_iterations=5)


def test_q_value_iteration_can_stop_at_a_fixed_iteration_count():
    m = gym.make("RLBasics/GridWorld-v0").unwrapped.model
    sol = q_value_iteration(m, gamma=0.9, max_iterations=3, raise_on_max=False)
    assert sol.iterations == 3
    # three sweeps from zero: the best 3-step return, e.g. 10 from A then nothing better
    assert sol.V[1] == pytest.approx(10.0)


def test_policy_iteration_does_not_cycle_on_ties():
    # two identical actions everywhere: every policy is optimal, PI must stop at once
    P = np.zeros((3, 2, 3))
    P[0, :, 1] = P[1, :, 2] = P[2, :, 0] = 1.0
    m = TabularModel(P=P, R=np.ones_like(P), terminal=np.zeros(3, bool), initial=np.ones(3) / 3)
    sol = policy_iteration(m, gamma=0.9, policy0=np.array([1, 0, 1]))
    assert sol.iterations == 1
    np.testing.assert_allclose(sol.V, 10.0)


def test_masked_actions_are_never_chosen_even_when_better():
    P = np.zeros((2, 2, 2))
    P[:, :, 1] = 1.0
    R = np.zeros_like(P)
    R[0, 1] = 100.0  # action 1 in state 0 would pay a lot, but is unavailable
    mask = np.array([[True, False], [True, True]])
    m = TabularModel(P=P, R=R, terminal=[False, True], initial=[1.0, 0.0], action_mask=mask)
    for sol in (
        value_iteration(m, gamma=1.0),
        policy_iteration(m, gamma=1.0),
        q_value_iteration(m, gamma=1.0),
    ):
        assert sol.policy[0] == 0 and sol.V[0] == 0.0
        assert sol.Q[0, 1] == -np.inf
    with pytest.raises(ValueError, match="action 1 in state 0"):
        policy_evaluation(m, np.array([1, 0]), gamma=0.5)


def test_gamma_one_without_termination_is_a_clear_error():
    m = gym.make("RLBasics/GridWorld-v0").unwrapped.model
    for solver in (value_iteration, policy_iteration, q_value_iteration):
        with pytest.raises(ImproperPolicyError, match="no policy reaches a terminal state"):
            solver(m, gamma=1.0)
    with pytest.raises(ImproperPolicyError, match="the policy never reaches"):
        policy_evaluation(m, np.zeros(25, dtype=int), gamma=1.0)


def test_gamma_one_improper_policy_names_its_states():
    m = gym.make("RLBasics/CliffRoom-v0").unwrapped.model
    always_up = np.zeros(m.n_states, dtype=int)  # bumps forever into the top wall
    for method in ("exact", "iterative"):
        with pytest.raises(ImproperPolicyError, match=r"state\(s\) 0, 1, 2"):
            policy_evaluation(m, always_up, gamma=1.0, method=method)
    # the same policy has a finite value when discounted
    assert np.isfinite(policy_evaluation(m, always_up, gamma=0.9)).all()


def test_unbounded_undiscounted_reward_is_a_clear_error():
    # a positive step reward: the optimal robot never leaves, and V* is infinite; the graph
    # check says so before the first sweep (one sweep allowed), in every solver
    m = gym.make("RLBasics/RobotRoom-v0", step_reward=0.1).unwrapped.model
    for solver in (value_iteration, policy_iteration, q_value_iteration):
        with pytest.raises(UnboundedRewardError, match=r"unbounded: .* state\(s\) 0, 1, 2, 4"):
            solver(m, gamma=1.0, max_iterations=1)


@pytest.mark.parametrize("gamma", [-0.1, 1.0001, float("nan")])
def test_gamma_outside_unit_interval_is_rejected(gamma):
    m = random_mdp(0, 3, 2)
    for call in (
        lambda: value_iteration(m, gamma=gamma),
        lambda: policy_iteration(m, gamma=gamma),
        lambda: q_value_iteration(m, gamma=gamma),
        lambda: policy_evaluation(m, np.zeros(3, int), gamma=gamma),
        lambda: action_values(m, np.zeros(3), gamma=gamma),
    ):
        with pytest.raises(ValueError, match=r"gamma must be a finite number in \[0, 1\]"):
            call()


@pytest.mark.parametrize(
    ("policy", "match"),
    [
        (np.full((3, 2), 0.4), r"policy\[0\] sums to"),
        (np.array([[1.5, -0.5]] * 3), "negative"),
        (np.array([0, 2, 0]), r"policy\[1\] = 2 is not an action"),
        (np.zeros(4, int), "must have shape"),
        (np.zeros(3), "action indices"),
    ],
)
def test_bad_policies_are_rejected(policy, match):
    m = random_mdp(0, 3, 2)
    with pytest.raises((ValueError, TypeError), match=match):
        policy_evaluation(m, policy, gamma=0.9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"tol": 0.0}, r"tol must be a finite number in \(0, "),
        ({"max_iterations": 0}, "max_iterations must be a positive integer"),
        ({"max_iterations": 2.5}, "max_iterations must be a positive integer"),
    ],
)
def test_bad_solver_parameters_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        value_iteration(random_mdp(0, 3, 2), gamma=0.9, **kwargs)


def test_unknown_evaluation_method_is_rejected():
    with pytest.raises(ValueError, match="method must be 'exact' or 'iterative'"):
        policy_evaluation(random_mdp(0, 3, 2), np.zeros(3, int), gamma=0.9, method="mc")


def test_solution_arrays_are_read_only():
    sol = value_iteration(random_mdp(0, 3, 2), gamma=0.9)
    for arr in (sol.V, sol.Q, sol.policy):
        assert not arr.flags.writeable


def _loop_or_exit(loop_reward):
    """State 0: action 0 loops (paying ``loop_reward``), action 1 exits paying -1."""
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = P[0, 1, 1] = 1.0
    P[1, :, 1] = 1.0
    R = np.zeros_like(P)
    R[0, 0, 0], R[0, 1, 1] = loop_reward, -1.0
    return TabularModel(P=P, R=R, terminal=[False, True], initial=[1.0, 0.0])


def test_a_free_loop_that_beats_every_exit_is_a_clear_error():
    # γ = 1: looping forever for free (0) beats exiting (-1); no terminating policy is
    # optimal. Policy iteration used to return the exit's -1 (it evaluates only terminating
    # policies, and the loop only ties with the exit there); now every solver says so
    m = _loop_or_exit(0.0)
    for solver in (value_iteration, policy_iteration, q_value_iteration):
        with pytest.raises(ImproperPolicyError, match="attained only by never terminating"):
            solver(m, gamma=1.0)


def test_a_paying_loop_is_unbounded_in_every_solver():
    for solver in (value_iteration, policy_iteration, q_value_iteration):
        with pytest.raises(UnboundedRewardError, match=r"state\(s\) 0 without terminating"):
            solver(_loop_or_exit(0.5), gamma=1.0)


def test_free_ties_prefer_the_policy_that_terminates():
    # everything costs 0: every policy that reaches the goal is optimal, and the lowest
    # action index ("up" into the wall) never does; the solvers return one that terminates
    env = gym.make("RLBasics/CliffRoom-v0", step_reward=0, red_reward=0).unwrapped
    for solver in (value_iteration, policy_iteration, q_value_iteration):
        sol = solver(env.model, gamma=1.0)
        np.testing.assert_array_equal(sol.V, 0.0)
        np.testing.assert_array_equal(policy_evaluation(env.model, sol.policy, gamma=1.0), 0.0)


def test_value_iteration_decides_ties_on_exact_values():
    # γ = 0.99: the raw iterate is off by up to tol·γ/(1-γ), more than the tie tolerance;
    # the exact final evaluation still finds the tie that policy iteration finds
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = 1.0  # stay and earn 1 per step: 1 / (1 - 0.99) = 100
    P[0, 1, 1] = 1.0  # or move to 1 and earn 1 + 0.99 · 100 there: also 100
    P[1, :, 1] = 1.0
    R = np.ones_like(P)
    m = TabularModel(P=P, R=R, terminal=[False, False], initial=[1.0, 0.0])
    raw = value_iteration(m, gamma=0.99, tol=1e-9, exact=False)
    vi = value_iteration(m, gamma=0.99, tol=1e-9)
    pi = policy_iteration(m, gamma=0.99)
    assert abs(raw.V[0] - 100) > 1e-9
    np.testing.assert_array_equal(vi.optimal_actions, pi.optimal_actions)
    assert vi.optimal_actions[0].all()
    np.testing.assert_allclose(vi.V, 100.0, atol=1e-10)


@pytest.mark.parametrize("policy0", [np.full(3, 1.9), np.eye(2)[[0, 1, 0]], np.zeros(4, int)])
def test_policy_iteration_rejects_a_malformed_start_policy(policy0):
    with pytest.raises(ValueError, match="policy0 must be"):
        policy_iteration(random_mdp(0, 3, 2), gamma=0.9, policy0=policy0)


def test_value_iteration_rejects_non_finite_start_values():
    with pytest.raises(ValueError, match="V0 must be finite"):
        value_iteration(random_mdp(0, 3, 2), gamma=0.9, V0=[0.0, np.nan, 0.0])


def test_finite_horizon_evaluation():
    m = gym.make("RLBasics/CliffRoom-v0").unwrapped.model
    always_up = np.zeros(m.n_states, dtype=int)
    # never terminating: H steps of -1 (bumping into the top wall, or walking up the column)
    np.testing.assert_allclose(policy_evaluation(m, always_up, gamma=1.0, horizon=7)[0], -7.0)
    assert policy_evaluation(m, always_up, gamma=1.0, horizon=0)[0] == 0.0
    # a proper policy's long-horizon value is its infinite-horizon value
    sol = policy_iteration(m, gamma=1.0)
    np.testing.assert_allclose(policy_evaluation(m, sol.policy, gamma=1.0, horizon=50), sol.V)
    with pytest.raises(ValueError, match="horizon must be a non-negative integer"):
        policy_evaluation(m, always_up, gamma=1.0, horizon=-1)


def test_a_nearly_improper_policy_is_an_error_not_noise():
    # "up" with probability 1 - 1e-6: the room is left only after astronomically many steps
    m = gym.make("RLBasics/CliffRoom-v0").unwrapped.model
    pi = np.full((12, 4), 1e-6 / 3)
    pi[:, 0] = 1 - 1e-6
    with pytest.raises(ImproperPolicyError, match="ill-conditioned"):
        policy_evaluation(m, pi, gamma=1.0)
    assert np.all(policy_evaluation(m, pi, gamma=1.0, horizon=200) <= 0)

"""TabularModel: validation, read-only arrays, and exact models of gymnasium's toy_text envs."""

import pickle

import gymnasium as gym
import numpy as np
import pytest

from rl_envs import TabularModel
from rl_envs.solvers import policy_evaluation, policy_iteration, q_value_iteration, value_iteration
from tests.conftest import newest_id, reached_states


def _chain(**overrides):
    """Two states: 0 moves to the terminal 1 with reward -1."""
    P = np.zeros((2, 2, 2))
    P[:, :, 1] = 1.0
    R = np.zeros_like(P)
    R[0] = -1.0
    kwargs = {"P": P, "R": R, "terminal": [False, True], "initial": [1.0, 0.0]}
    kwargs.update(overrides)
    return TabularModel(**kwargs)


def test_a_valid_model_is_read_only_and_copies_its_input():
    P = np.zeros((2, 2, 2))
    P[:, :, 1] = 1.0
    m = _chain(P=P)
    P[0, 0] = [1.0, 0.0]  # the caller's array is not the model's
    assert m.P[0, 0, 1] == 1.0
    for arr in (m.P, m.R, m.terminal, m.initial, m.action_mask, m.reward):
        assert not arr.flags.writeable
    with pytest.raises(AttributeError):
        m.P = P
    np.testing.assert_array_equal(m.reward, [[-1.0, -1.0], [0.0, 0.0]])
    assert m.n_states == 2 and m.n_actions == 2
    assert repr(m) == "TabularModel(S=2, A=2, terminal=1, masked_pairs=0)"


def test_pickle_round_trip_keeps_arrays_read_only():
    m = _chain()
    clone = pickle.loads(pickle.dumps(m))
    assert clone == m and not clone.P.flags.writeable


def _bad_P():
    P = np.zeros((2, 2, 2))
    P[:, :, 1] = 1.0
    return P


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"P": np.ones((2, 2))}, r"P must have shape \(S, A, S\)"),
        ({"P": np.ones((2, 2, 3)) / 3}, r"P must have shape \(S, A, S\)"),
        ({"R": np.zeros((2, 2, 1))}, "R must have the shape of P"),
        ({"terminal": [False]}, r"terminal must have shape \(2,\)"),
        ({"initial": [1.0]}, r"initial must have shape \(2,\)"),
        ({"initial": [0.7, 0.2]}, "initial sums to 0.9, not 1"),
        ({"initial": [1.5, -0.5]}, r"initial\[1\] = -0.5 is not a probability"),
        ({"initial": [np.nan, 1.0]}, r"initial\[0\] = nan is not a probability"),
        ({"action_mask": np.full((2, 2), 0.3)}, "action_mask must be a boolean array"),
        ({"action_mask": np.ones((2, 3), bool)}, r"action_mask must have shape \(2, 2\)"),
        ({"action_mask": [[False, False], [True, True]]}, "non-terminal state 0 no action"),
        ({"state_names": ("a",)}, "state_names must have 2 entries"),
    ],
)
def test_malformed_models_name_the_problem(overrides, match):
    with pytest.raises(ValueError, match=match):
        _chain(**overrides)


def test_row_that_does_not_sum_to_one_names_state_and_action():
    P = _bad_P()
    P[0, 1] = [0.3, 0.6]
    with pytest.raises(ValueError, match=r"P\[0, 1\] sums to 0.9"):
        _chain(P=P)


def test_tiny_rounding_in_a_row_is_accepted():
    P = _bad_P()
    P[0, 1] = [0.1, 0.9 - 1e-12]
    _chain(P=P)


def test_negative_and_non_finite_entries_are_rejected():
    P = _bad_P()
    P[0, 0] = [-0.5, 1.5]
    with pytest.raises(ValueError, match=r"P\[0, 0, 0\] = -0.5 is negative"):
        _chain(P=P)
    P[0, 0] = [np.nan, 1.0]
    with pytest.raises(ValueError, match=r"P\[0, 0, 0\] = nan is not finite"):
        _chain(P=P)
    R = np.zeros((2, 2, 2))
    R[0, 1, 1] = np.inf
    with pytest.raises(ValueError, match=r"R\[0, 1, 1\] = inf is not finite"):
        _chain(R=R)


def test_terminal_states_must_be_absorbing_and_pay_nothing():
    P = _bad_P()
    P[1, 1] = [1.0, 0.0]
    with pytest.raises(ValueError, match=r"terminal state 1 must be absorbing: P\[1, 1, 1\]"):
        _chain(P=P)
    R = np.zeros((2, 2, 2))
    R[1, 0, 1] = 2.0
    with pytest.raises(ValueError, match=r"terminal state 1 must pay no reward: R\[1, 0, 1\]"):
        _chain(R=R)


# ---------------------------------------------------------------------------- toy_text
def _plain_value_iteration(table, S, A, gamma, sweeps):
    """An independent reference: value iteration straight over gymnasium's P dict."""
    V = np.zeros(S)
    for _ in range(sweeps):
        V = np.array(
            [
                max(
                    sum(p * (r + (0.0 if done else gamma * V[t])) for p, t, r, done in table[s][a])
                    for a in range(A)
                )
                for s in range(S)
            ]
        )
    return V


def test_frozen_lake_known_optima():
    m = TabularModel.from_toy_text(gym.make("FrozenLake-v1"))
    assert m.n_states == 16 and m.terminal.sum() == 5  # four holes and the goal
    # infinite horizon, γ = 1: the best success probability from the start is 14/17
    assert policy_iteration(m, gamma=1.0).V[0] == pytest.approx(14 / 17, abs=1e-12)
    assert value_iteration(m, gamma=1.0, tol=1e-13).V[0] == pytest.approx(14 / 17, abs=1e-9)
    # gymnasium's registry notes "optimum = 0.74" for the 100-step limit: 100 sweeps from
    # zero are the finite-horizon optimum
    finite = q_value_iteration(m, gamma=1.0, max_iterations=100, raise_on_max=False)
    assert round(finite.V[0], 2) == 0.74
    m8 = TabularModel.from_toy_text(gym.make("FrozenLake8x8-v1"))
    finite8 = q_value_iteration(m8, gamma=1.0, max_iterations=200, raise_on_max=False)
    assert round(finite8.V[0], 2) == 0.91  # "optimum = 0.91" for 200 steps


@pytest.mark.parametrize(
    ("env_id", "gamma"),
    [
        ("FrozenLake-v1", 0.99),
        ("FrozenLake8x8-v1", 0.95),
        (newest_id("CliffWalking"), 0.9),
        (newest_id("Taxi"), 0.9),
    ],
)
def test_from_toy_text_matches_an_independent_reference(env_id, gamma):
    env = gym.make(env_id)
    m = TabularModel.from_toy_text(env)
    table = env.unwrapped.P
    sweeps = 60
    ours = q_value_iteration(m, gamma=gamma, max_iterations=sweeps, raise_on_max=False).V
    ref = _plain_value_iteration(table, m.n_states, m.n_actions, gamma, sweeps)
    # compare on the non-terminal states an episode can reach: Taxi's table also describes
    # states after delivery, from which a move re-enters a "delivered" state without
    # terminating; no episode gets there
    live = reached_states(m) & ~m.terminal
    assert live.sum() > 0.5 * m.n_states
    np.testing.assert_allclose(ours[live], ref[live], atol=1e-12)


def test_cliff_walking_optimum_is_the_13_step_path():
    m = TabularModel.from_toy_text(gym.make(newest_id("CliffWalking")))
    V = policy_iteration(m, gamma=1.0).V
    start = int(np.flatnonzero(m.initial)[0])
    assert V[start] == -13.0


def test_frozen_lake_monte_carlo_agrees_with_the_model():
    # gymnasium's own sampler, under our optimal policy, wins as often as V* says
    env = gym.make("FrozenLake-v1", max_episode_steps=10_000)
    m = TabularModel.from_toy_text(env)
    sol = policy_iteration(m, gamma=1.0)
    rng_seed, wins, n = 0, 0, 3000
    obs, _ = env.reset(seed=rng_seed)
    for _ in range(n):
        done = False
        while not done:
            obs, r, terminated, truncated, _ = env.step(int(sol.policy[obs]))
            done = terminated or truncated
        wins += r
        obs, _ = env.reset()
    p = 14 / 17
    assert abs(wins / n - p) < 4 * np.sqrt(p * (1 - p) / n)
    assert policy_evaluation(m, sol.policy, gamma=1.0)[0] == pytest.approx(p)


def test_from_toy_text_rejects_envs_without_a_table():
    with pytest.raises(TypeError, match="toy_text env with a dict P"):
        TabularModel.from_toy_text(gym.make("CartPole-v1"))

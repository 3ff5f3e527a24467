"""Sparse models: every solver and the env sampler give the same answers as on the dense
model, ``from_transitions`` merges and validates, and bad sparse input is named."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
import scipy.sparse
from conftest import TABULAR_IDS
from hypothesis import given, settings
from hypothesis import strategies as st
from test_solvers import assert_solvers_agree, random_mdp

from rl_envs import TabularModel
from rl_envs.envs.base import TabularEnv
from rl_envs.solvers import (
    ImproperPolicyError,
    absorbing_chain,
    improper_states,
    policy_evaluation,
    policy_iteration,
    q_value_iteration,
    value_iteration,
)
from rl_envs.solvers.tabular import _proper_policy

#: The lecture envs whose own model is dense (each is compared with its sparse twin).
DENSE_IDS = [i for i in TABULAR_IDS if not gym.make(i).unwrapped.model.is_sparse]


def _uniform(m):
    return m.action_mask / m.action_mask.sum(axis=1, keepdims=True)


@pytest.mark.parametrize("env_id", DENSE_IDS)
def test_solvers_give_the_same_answers_on_the_sparse_model(env_id):
    env = gym.make(env_id).unwrapped
    dense = env.model
    sparse = dense.to_sparse()
    assert sparse.is_sparse and not dense.is_sparse
    assert sparse.nnz == int((dense.P > 0).sum())
    np.testing.assert_array_equal(sparse.reward, dense.reward)
    assert_solvers_agree(sparse, env.gamma, atol=1e-8)
    for solver in (value_iteration, policy_iteration, q_value_iteration):
        d, s = solver(dense, gamma=env.gamma), solver(sparse, gamma=env.gamma)
        np.testing.assert_allclose(s.V, d.V, atol=1e-12)
        np.testing.assert_allclose(s.Q, d.Q, atol=1e-12)
        np.testing.assert_array_equal(s.policy, d.policy)
        assert s.iterations == d.iterations
    for kwargs in ({}, {"method": "iterative"}, {"horizon": 7}):
        np.testing.assert_allclose(
            policy_evaluation(sparse, _uniform(sparse), gamma=env.gamma, **kwargs),
            policy_evaluation(dense, _uniform(dense), gamma=env.gamma, **kwargs),
            atol=1e-9,
        )
    np.testing.assert_array_equal(_proper_policy(sparse), _proper_policy(dense))


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    S=st.integers(2, 9),
    A=st.integers(1, 4),
    masked=st.booleans(),
    n_terminal=st.integers(1, 2),
)
def test_sparse_and_dense_agree_on_random_episodic_mdps_undiscounted(
    seed, S, A, masked, n_terminal
):
    m = random_mdp(seed, S, A, n_terminal=min(n_terminal, S - 1), masked=masked, episodic=True)
    s = m.to_sparse()
    assert_solvers_agree(s, 1.0, atol=1e-6)
    np.testing.assert_allclose(
        policy_iteration(s, gamma=1.0).V, policy_iteration(m, gamma=1.0).V, atol=1e-9
    )
    a, b = absorbing_chain(s, _uniform(s)), absorbing_chain(m, _uniform(m))
    np.testing.assert_allclose(a.steps, b.steps, rtol=1e-9)
    np.testing.assert_allclose(a.probabilities, b.probabilities, atol=1e-12)


def test_the_sparse_model_names_improper_states_under_gamma_one():
    m = gym.make("RLBasics/CliffRoom-v0").unwrapped.model.to_sparse()
    always_up = np.zeros(m.n_states, dtype=int)
    np.testing.assert_array_equal(improper_states(m, always_up)[:3], [0, 1, 2])
    with pytest.raises(ImproperPolicyError, match=r"state\(s\) 0, 1, 2"):
        policy_evaluation(m, always_up, gamma=1.0)
    grid = gym.make("RLBasics/GridWorld-v0").unwrapped.model.to_sparse()
    with pytest.raises(ImproperPolicyError, match="no policy reaches a terminal state"):
        value_iteration(grid, gamma=1.0)


@pytest.mark.parametrize("env_id", DENSE_IDS)
def test_an_env_on_the_sparse_model_samples_exactly_as_on_the_dense_one(env_id):
    env = gym.make(env_id).unwrapped
    twin = TabularEnv(env.model.to_sparse(), env.layout, gamma=env.gamma)
    rng = np.random.default_rng(0)
    actions = rng.integers(0, env.model.n_actions, 2000)
    for e in (env, twin):
        e.reset(seed=3)
    for a in actions:
        got = [e.step(int(a)) for e in (env, twin)]
        assert got[0][:4] == got[1][:4]
        assert got[0][4]["prob"] == got[1][4]["prob"]
        if got[0][2]:
            assert env.reset()[0] == twin.reset()[0]


def test_sparse_arrays_are_read_only_and_pickle():
    m = gym.make("RLBasics/RecyclingRobot-v0").unwrapped.model.to_sparse()
    for arr in (m.P.data, m.P.indices, m.R.data, *m.transitions()):
        assert not arr.flags.writeable
    back = pickle.loads(pickle.dumps(m))
    assert back == m and back.is_sparse and not back.P.data.flags.writeable
    dense = gym.make("RLBasics/RecyclingRobot-v0").unwrapped.model
    assert m.to_dense() == dense
    nxt, prob, rew = m.successors(0, 0)
    np.testing.assert_array_equal(prob, dense.P[0, 0, nxt])
    np.testing.assert_array_equal(rew, dense.R[0, 0, nxt])


def test_from_transitions_merges_repeated_entries_and_chooses_storage():
    # state 0: action 0 reaches 1 twice (0.25 paying 1, 0.25 paying 3) and 0 once
    kwargs = {"terminal": [False, True], "initial": [1.0, 0.0]}
    s, a, t = [0, 0, 0, 1], [0, 0, 0, 0], [1, 1, 0, 1]
    p, r = [0.25, 0.25, 0.5, 1.0], [1.0, 3.0, -1.0, 0.0]
    dense = TabularModel.from_transitions(2, 1, s, a, t, p, r, **kwargs)
    sparse = TabularModel.from_transitions(2, 1, s, a, t, p, r, sparse=True, **kwargs)
    assert not dense.is_sparse and sparse.is_sparse
    assert dense.P[0, 0, 1] == 0.5 and dense.R[0, 0, 1] == 2.0  # probability-weighted mean
    np.testing.assert_array_equal(sparse.reward, dense.reward)
    assert dense.reward[0, 0] == pytest.approx(0.5 * 2.0 - 0.5)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"s": [0, 5]}, r"s\[1\] = 5 is not in 0..1"),
        ({"t": [-1, 1]}, r"t\[0\] = -1 is not in 0..1"),
        ({"prob": [1.5, -0.5]}, r"prob\[1\] = -0.5 is not a probability"),
        ({"prob": [0.5, 1.0]}, r"P\[0, 0\] sums to 0.5, not 1"),
        ({"reward": [0.0]}, "equal lengths"),
    ],
)
def test_from_transitions_rejects_bad_input(change, match):
    args = {"s": [0, 1], "a": [0, 0], "t": [1, 1], "prob": [1.0, 1.0], "reward": [0.0, 0.0]}
    args.update(change)
    with pytest.raises(ValueError, match=match):
        TabularModel.from_transitions(
            2, 1, **args, terminal=[False, True], initial=[1.0, 0.0], sparse=True
        )


def _sparse(rows, cols, vals, shape=(4, 2)):
    return scipy.sparse.csr_array((vals, (rows, cols)), shape=shape)


@pytest.mark.parametrize(
    ("P", "R", "match"),
    [
        (_sparse([0, 1, 2, 3], [1, 1, 1, 1], [1.0] * 4), np.zeros((4, 2)), "R must be sparse"),
        (_sparse([0], [0], [1.0], (3, 2)), _sparse([], [], [], (3, 2)), r"shape \(S\*A, S\)"),
        (
            _sparse([0, 1, 2, 3], [1, 1, 1, 1], [0.5, 1, 1, 1]),
            _sparse([], [], []),
            r"P\[0, 0\] sums to 0.5, not 1",
        ),
        (
            _sparse([0, 0, 1, 2, 3], [0, 1, 1, 1, 1], [-0.5, 1.5, 1, 1, 1]),
            _sparse([], [], []),
            r"P\[0, 0, 0\] = -0.5 is negative",
        ),
        (
            _sparse([0, 1, 2, 3], [1, 1, 0, 1], [1.0] * 4),
            _sparse([], [], []),
            r"terminal state 1 must be absorbing: P\[1, 0, 1\] = 0",
        ),
        (
            _sparse([0, 1, 2, 3], [1, 1, 1, 1], [1.0] * 4),
            _sparse([3], [1], [2.0]),
            r"terminal state 1 must pay no reward: R\[1, 1, 1\] = 2",
        ),
        (
            _sparse([0, 1, 2, 3], [1, 1, 1, 1], [1.0] * 4),
            _sparse([0], [1], [np.nan]),
            r"R\[0, 0, 1\] = nan is not finite",
        ),
    ],
)
def test_bad_sparse_models_are_named(P, R, match):
    with pytest.raises(ValueError, match=match):
        TabularModel(P=P, R=R, terminal=[False, True], initial=[1.0, 0.0])


def test_repeated_sparse_rewards_are_refused_and_repeated_probabilities_add():
    rows, cols = [0, 0, 1, 2, 3], [1, 1, 1, 1, 1]
    P = scipy.sparse.coo_array(([0.5, 0.5, 1, 1, 1], (rows, cols)), shape=(4, 2))
    R = scipy.sparse.coo_array(([1.0, 1.0], ([0, 0], [1, 1])), shape=(4, 2))
    kwargs = {"terminal": [False, True], "initial": [1.0, 0.0]}
    with pytest.raises(ValueError, match=r"repeats an .* use TabularModel\.from_transitions"):
        TabularModel(P=P, R=R, **kwargs)
    m = TabularModel(P=P, R=scipy.sparse.coo_array(([1.0], ([0], [1])), shape=(4, 2)), **kwargs)
    assert m.successors(0, 0)[1].tolist() == [1.0] and m.reward[0, 0] == 1.0


def test_a_nearly_deterministic_policy_keeps_its_small_action_on_a_sparse_model():
    # policy rows may sum to 1 within 1e-9: [1, 5e-10] is stochastic, on both storages
    m = gym.make("RLBasics/RecyclingRobot-v0").unwrapped.model
    pi = np.array([[1.0, 5e-10, 0.0], [1.0, 5e-10, 0.0]])
    np.testing.assert_allclose(
        m.to_sparse().policy_chain(pi).toarray(), m.policy_chain(pi), atol=0, rtol=0
    )


def test_from_transitions_refuses_non_integer_indices():
    with pytest.raises(ValueError, match="s must hold integer indices, got dtype float64"):
        TabularModel.from_transitions(
            2,
            1,
            [0.7, 1.2],
            [0, 0],
            [1, 1],
            [1.0, 1.0],
            [0.0, 0.0],
            terminal=[False, True],
            initial=[1.0, 0.0],
        )

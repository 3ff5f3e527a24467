"""Other libraries' forms of a model: gymnasium toy_text's ``P`` table (``to_toy_text``, the
env's read-only ``P``) and pymdptoolbox's ``(P, R)`` (``to_mdptoolbox``), checked against the
model and the exact solvers; and ``from_toy_text`` on gymnasium's own toy_text envs."""

from __future__ import annotations

import dataclasses
import json
import tracemalloc
import types

import gymnasium as gym
import numpy as np
import pytest
import scipy.sparse

import rl_envs  # noqa: F401  (registers the ids)
from rl_envs.model import TabularModel, toy_text_bytes
from rl_envs.solvers import policy_iteration, value_iteration
from tests.conftest import newest_id, reached_states


def _table_env(table, model: TabularModel) -> types.SimpleNamespace:
    """What ``from_toy_text`` reads of a toy_text env: its table, spaces and start."""
    return types.SimpleNamespace(
        P=table,
        observation_space=gym.spaces.Discrete(model.n_states),
        action_space=gym.spaces.Discrete(model.n_actions),
        initial_state_distrib=model.initial,
    )


def _unmasked(model: TabularModel) -> TabularModel:
    """The model with every action available: what a toy_text table can say."""
    return dataclasses.replace(model, action_mask=None)


def planner_value_iteration(P, gamma: float, tol: float = 1e-12) -> np.ndarray:
    """Value iteration straight over a toy_text table, as bettermdptools'
    ``Planner(env.unwrapped.P).value_iteration`` writes it (every action, ``not done``)."""
    S = len(P)
    V = np.zeros(S)
    for _ in range(100_000):
        Q = np.zeros((S, len(P[0])))
        for s in range(S):
            for a in range(len(P[s])):
                for prob, next_state, reward, done in P[s][a]:
                    Q[s][a] += prob * (reward + gamma * V[next_state] * (not done))
        new = Q.max(axis=1)
        if np.max(np.abs(new - V)) < tol:
            return new
        V = new
    raise AssertionError("value iteration over the table did not converge")


# ---------------------------------------------------------------------------- to_toy_text
def test_round_trip_on_every_tabular_env(tabular_id):
    env = gym.make(tabular_id).unwrapped
    m = env.model
    table = m.to_toy_text()
    back = TabularModel.from_toy_text(_table_env(table, m), sparse=m.is_sparse)
    # P, R (where P > 0), terminal and initial as the model's equality compares them; a
    # table has no action masks, so the round trip has every action available
    assert back == _unmasked(m)
    assert (back == m) == bool(m.action_mask.all())
    # the env itself is read as a toy_text env: its P and initial_state_distrib
    assert TabularModel.from_toy_text(gym.make(tabular_id), sparse=m.is_sparse) == back


def test_masked_actions_keep_their_model_rows():
    env = gym.make("RLBasics/TicTacToe-v0").unwrapped
    m = env.model
    table = m.to_toy_text()
    masked = np.argwhere(~m.action_mask & ~m.terminal[:, None])
    assert len(masked) > 1000  # occupied cells of live positions
    for s, a in masked[::97]:
        nxt, prob, rew = m.successors(int(s), int(a))
        want = [(p, t, r, bool(m.terminal[t])) for t, p, r in zip(nxt, prob, rew, strict=True)]
        assert table[int(s)][int(a)] == want and want  # what env.step does with that action


def test_a_planner_over_the_table_sees_the_actions_a_mask_forbids():
    # one state, two actions: the masked one pays 1, the available one 0. The table lists both
    # (toy_text has no masks), so a planner over it values the state 1, the solvers 0
    P = np.zeros((2, 2, 2))
    P[0, :, 1] = 1.0
    P[1, :, 1] = 1.0
    R = np.zeros((2, 2, 2))
    R[0, 1, 1] = 1.0
    mask = np.array([[True, False], [True, True]])
    m = TabularModel(P=P, R=R, terminal=[False, True], initial=[1.0, 0.0], action_mask=mask)
    table = m.to_toy_text()
    assert table[0][1] == [(1.0, 1, 1.0, True)]
    assert planner_value_iteration(table, 0.9)[0] == 1.0
    assert value_iteration(m, gamma=0.9).V[0] == 0.0


def test_plain_value_iteration_over_the_table_equals_the_solvers(tabular_id):
    env = gym.make(tabular_id).unwrapped
    gamma = env.gamma
    ours = value_iteration(env.model, gamma=gamma).V
    # bettermdptools' documented Planner(env.unwrapped.P) pattern, on the env's own P
    np.testing.assert_allclose(planner_value_iteration(env.unwrapped.P, gamma), ours, atol=1e-9)
    # the solvers maximise over the mask, the table over every action: the shipped envs'
    # unavailable actions are never better, so both agree
    np.testing.assert_allclose(
        value_iteration(_unmasked(env.model), gamma=gamma).V, ours, atol=1e-9
    )


def test_the_table_holds_plain_python_values():
    m = gym.make("RLBasics/GridWorld-v0").unwrapped.model
    table = m.to_toy_text()
    assert type(table) is dict and list(table) == list(range(m.n_states))
    for row in table.values():
        assert type(row) is dict and list(row) == list(range(m.n_actions))
        for outcomes in row.values():
            assert type(outcomes) is list
            for p, t, r, done in outcomes:
                assert (type(p), type(t), type(r), type(done)) == (float, int, float, bool)
    # JSON writes it as it is (keys become strings)
    again = json.loads(json.dumps(table))
    assert again == {
        str(s): {str(a): [list(o) for o in row[a]] for a in row} for s, row in table.items()
    }
    # GridWorld's A teleport: every action in A pays +10 and lands on A'
    assert table[1] == {a: [(1.0, 21, 10.0, False)] for a in range(4)}


def test_terminal_states_get_gymnasiums_absorbing_rows():
    m = gym.make("RLBasics/RobotRoom-v0").unwrapped.model
    table = m.to_toy_text()
    ends = np.flatnonzero(m.terminal)
    assert ends.size == 2
    for s in ends.tolist():
        assert table[s] == {a: [(1.0, s, 0.0, True)] for a in range(m.n_actions)}
    # entering one is terminated=True, with the model's reward
    into = [(s, a, o) for s, row in table.items() for a, os in row.items() for o in os if o[3]]
    # with the step reward −0.04 added to the +1 and −1 of the two exits
    paid = sorted({o[2] for s, a, o in into if not m.terminal[s]})
    assert paid == pytest.approx([-1.04, 0.96], abs=1e-15)


def test_equal_numbers_share_one_float_and_minus_zero_stays_minus_zero():
    P = np.zeros((2, 2, 2))
    P[0, 0] = [0.5, 0.5]
    P[0, 1, 1] = P[1, :, 1] = 1.0
    R = np.zeros((2, 2, 2))
    R[0, 0] = [-0.0, 2.0]
    R[0, 1, 1] = 2.0
    m = TabularModel(P=P, R=R, terminal=[False, True], initial=[1.0, 0.0])
    table = m.to_toy_text()
    (p0, _, r0, _), (p1, _, r1, _) = table[0][0]
    assert p0 is p1 and r1 is table[0][1][0][2]
    assert np.signbit(r0) and r0 == 0.0


def test_a_sparse_room_is_read_without_densifying():
    # 200 x 200 cells: dense (S, A, S) arrays would take 51 GB
    desc = ["S" + "." * 199] + ["." * 200] * 198 + ["." * 199 + "G"]
    m = gym.make("RLBasics/CliffRoom-v0", desc=desc).unwrapped.model
    assert m.is_sparse and m.n_states == 40_000
    table = m.to_toy_text()
    back = TabularModel.from_toy_text(_table_env(table, m), sparse=True)
    assert back == m
    with pytest.raises(ValueError, match="sparse=True"):  # a dense build is refused first
        TabularModel.from_toy_text(_table_env(table, m))
    with pytest.raises(ValueError, match=r"sparse must be one of \[True, False, None\], got 1"):
        TabularModel.from_toy_text(_table_env(table, m), sparse=1)


def test_the_memory_estimate_bounds_the_table():
    desc = ["S" + "." * 49] + ["." * 50] * 48 + ["." * 49 + "G"]
    m = gym.make("RLBasics/CliffRoom-v0", desc=desc).unwrapped.model
    tracemalloc.start()
    try:
        table = m.to_toy_text()
        held, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    estimate = toy_text_bytes(m.n_states, m.n_actions, m.nnz)
    assert len(table) == 2500 and peak <= estimate
    assert held > estimate / 3  # an estimate, not a bound far off


def test_a_table_past_max_bytes_is_refused_before_it_is_built():
    m = gym.make("RLBasics/GridWorld-v0").unwrapped.model
    need = toy_text_bytes(25, 4, m.nnz)
    with pytest.raises(ValueError, match=r"toy_text table of 25 states.*max_bytes="):
        m.to_toy_text(max_bytes=need - 1)
    assert len(m.to_toy_text(max_bytes=need)) == 25
    assert len(m.to_toy_text(max_bytes=None)) == 25


# ---------------------------------------------------------------------------- the env's P
def test_env_P_is_the_table_read_only_and_shared():
    env = gym.make("RLBasics/GridWorld-v0")
    P = env.unwrapped.P
    assert {s: {a: list(o) for a, o in row.items()} for s, row in P.items()} == (
        env.unwrapped.model.to_toy_text()
    )
    assert env.unwrapped.P is P  # built once, kept with the model
    with pytest.raises(TypeError):
        P[0] = {}
    with pytest.raises(TypeError):
        P[0][0] = []
    with pytest.raises(AttributeError):
        P[0][0].append((1.0, 0, 0.0, False))
    with pytest.raises(TypeError):
        P[0][0][0] = (1.0, 0, 0.0, False)
    with pytest.raises(AttributeError):
        env.unwrapped.P = {}
    np.testing.assert_array_equal(env.unwrapped.initial_state_distrib, env.unwrapped.model.initial)


def test_env_P_is_not_pickled_with_the_env():
    import pickle

    env = gym.make("RLBasics/RobotRoom-v0").unwrapped
    before = len(pickle.dumps(env))
    assert len(env.P) == env.model.n_states
    assert len(pickle.dumps(env)) == before


# ---------------------------------------------------------------------------- to_mdptoolbox
def test_to_mdptoolbox_shapes_and_sparse_form():
    m = gym.make("RLBasics/RobotRoom-v0").unwrapped.model
    P, R = m.to_mdptoolbox()
    S, A = m.n_states, m.n_actions
    assert P.shape == (A, S, S) and R.shape == (S, A)
    np.testing.assert_array_equal(P, np.asarray(m.P).transpose(1, 0, 2))
    np.testing.assert_array_equal(R, m.reward)
    assert P.flags.writeable and R.flags.writeable
    Ps, Rs = m.to_sparse().to_mdptoolbox()
    assert len(Ps) == A and all(type(x) is scipy.sparse.csr_matrix for x in Ps)
    np.testing.assert_array_equal(np.stack([x.toarray() for x in Ps]), P)
    np.testing.assert_array_equal(Rs, R)


@pytest.mark.parametrize(("env_id", "gamma"), [("GridWorld-v0", 0.9), ("RecyclingRobot-v0", 0.9)])
def test_pymdptoolbox_agrees_with_the_solvers(env_id, gamma):
    # the bench extra (in test): not in scripts/test-oldest.sh's venv, skipped there
    mdp = pytest.importorskip("mdptoolbox.mdp")
    m = gym.make(f"RLBasics/{env_id}").unwrapped.model
    ours = policy_iteration(m, gamma=gamma)
    # pymdptoolbox knows no masks: the unavailable actions of these envs are never better
    np.testing.assert_allclose(policy_iteration(_unmasked(m), gamma=gamma).V, ours.V, atol=1e-12)
    for P, R in (m.to_mdptoolbox(), m.to_sparse().to_mdptoolbox()):
        pi = mdp.PolicyIteration(P, R, gamma, max_iter=50)
        pi.run()
        # on GridWorld its policy never settles: two actions tie in the corner (24), and the
        # rounding of each evaluation flips it between them every iteration, to max_iter
        assert pi.iter == (50 if env_id == "GridWorld-v0" else 2)
        np.testing.assert_allclose(pi.V, ours.V, atol=1e-9)
        assert ours.optimal_actions[np.arange(m.n_states), list(pi.policy)].all()
        vi = mdp.ValueIteration(P, R, gamma, epsilon=1e-12)
        vi.run()
        assert ours.optimal_actions[np.arange(m.n_states), list(vi.policy)].all()
        gap = np.asarray(vi.V) - ours.V
        if env_id == "GridWorld-v0":
            np.testing.assert_allclose(vi.V, ours.V, atol=1e-9)
        else:
            # pymdptoolbox's ValueIteration stops when the span (max − min) of V − V_prev is
            # small, not its size: here after 19 sweeps, with V off by the same 2.22 in both
            # states. Its policy is optimal; PolicyIteration gives V
            assert vi.iter == 19 and np.ptp(gap) < 1e-9 and gap.min() < -2.2


# ---------------------------------------------------------------------------- gymnasium's envs
TAXI, CLIFF = newest_id("Taxi"), newest_id("CliffWalking")  # Taxi-v4, CliffWalking-v1 on 1.4
TOY_TEXT = [
    pytest.param(TAXI, {}, 0.9, id=TAXI),
    pytest.param(CLIFF, {}, 0.9, id=CLIFF),
    pytest.param(
        "CliffWalkingSlippery-v1",
        {},
        0.9,
        id="CliffWalkingSlippery-v1",
        marks=pytest.mark.skipif(
            "CliffWalkingSlippery-v1" not in gym.registry, reason="gymnasium < 1.2"
        ),
    ),
    pytest.param("FrozenLake-v1", {"map_name": "8x8"}, 0.95, id="FrozenLake-v1-8x8"),
]


@pytest.mark.parametrize(("env_id", "kwargs", "gamma"), TOY_TEXT)
def test_from_toy_text_on_gymnasiums_envs(env_id, kwargs, gamma):
    env = gym.make(env_id, **kwargs)
    m = TabularModel.from_toy_text(env)
    table = env.unwrapped.P
    assert (m.n_states, m.n_actions) == (len(table), len(table[0]))
    live = reached_states(m) & ~m.terminal
    assert live.sum() > 0.5 * m.n_states
    # the exact optimum equals value iteration straight over gymnasium's own table
    np.testing.assert_allclose(
        value_iteration(m, gamma=gamma).V[live],
        planner_value_iteration(table, gamma)[live],
        atol=1e-9,
    )
    # the model's own table reads back as the model, dense and sparse
    back = TabularModel.from_toy_text(_table_env(m.to_toy_text(), m))
    assert back == m
    assert TabularModel.from_toy_text(env, sparse=True) == m.to_sparse()

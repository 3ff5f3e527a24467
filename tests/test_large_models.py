"""Large sparse rooms: the parallel sweep and the iterative exact evaluation give what the
serial sweep and sparse LU give, on a room big enough to be stored sparse."""

import gymnasium as gym
import numpy as np
import pytest
import scipy.sparse.linalg

import rl_envs  # noqa: F401
from rl_envs.envs.cliff_room import cliff_room_model
from rl_envs.solvers import policy_evaluation, policy_iteration, value_iteration
from rl_envs.solvers import tabular as solvers


def random_room(n, seed=0):
    """A connected room: red cells at random, a wall across every fourth row with two gaps."""
    rng = np.random.default_rng(seed)
    grid = np.where(rng.random((n, n)) < 0.1, "R", ".")
    for row in range(2, n - 1, 4):
        grid[row] = "#"
        grid[row, rng.choice(n, 2, replace=False)] = "."
    grid[0, 0], grid[-1, -1] = "S", "G"
    return ["".join(row) for row in grid]


@pytest.fixture(scope="module")
def room():
    return cliff_room_model(random_room(120))  # ~12,000 cells: sparse


def test_a_large_room_is_sparse_and_memory_follows_the_transitions(room):
    assert room.is_sparse and room.nnz == 4 * room.n_states
    stored = room.P.data.nbytes + room.P.indices.nbytes + room.P.indptr.nbytes
    assert stored < 20 * room.nnz  # bytes: float64 + int32 per entry, not S² anything
    assert room.P.indices.dtype == np.int32


@pytest.mark.parametrize("gamma", [0.9, 1.0])
def test_parallel_sweeps_equal_serial_ones(room, gamma, monkeypatch):
    serial = value_iteration(room, gamma=gamma, exact=False)
    monkeypatch.setattr(solvers, "PARALLEL_MIN_NNZ", 1)
    monkeypatch.setattr(solvers, "_threads", lambda: 3)
    parallel = value_iteration(room, gamma=gamma, exact=False)
    assert parallel.iterations == serial.iterations
    np.testing.assert_array_equal(parallel.V, serial.V)
    np.testing.assert_array_equal(parallel.policy, serial.policy)


def _no_factorising(*args, **kwargs):
    raise AssertionError("the iterative solve fell back to sparse LU")


@pytest.mark.parametrize("threads", [1, 3])
@pytest.mark.parametrize("gamma", [0.9, 0.99, 1.0])
def test_iterative_exact_evaluation_equals_sparse_lu(room, gamma, threads, monkeypatch):
    policy = value_iteration(room, gamma=gamma, exact=False).policy
    stochastic = np.full((room.n_states, 4), 0.25)
    for pol in (policy, stochastic) if gamma < 1 else (policy,):
        direct = policy_evaluation(room, pol, gamma=gamma)
        monkeypatch.setattr(solvers, "DIRECT_SOLVE_MAX", 100)
        monkeypatch.setattr(solvers, "PARALLEL_MIN_NNZ", 1)
        monkeypatch.setattr(solvers, "_threads", lambda: threads)
        monkeypatch.setattr(scipy.sparse.linalg, "spsolve", _no_factorising)
        iterative = policy_evaluation(room, pol, gamma=gamma)
        monkeypatch.undo()
        scale = np.abs(direct).max()
        np.testing.assert_allclose(iterative, direct, atol=1e-9 * scale)


def test_value_iteration_policy_iteration_and_evaluation_agree_on_a_large_room(room):
    vi = value_iteration(room, gamma=1.0)
    pi = policy_iteration(room, gamma=1.0)
    np.testing.assert_allclose(vi.V, pi.V, atol=1e-9)
    np.testing.assert_allclose(policy_evaluation(room, vi.policy, gamma=1.0), vi.V, atol=1e-9)
    # a shortest path: -1 per move, -2 into red cells; the start is far from the goal
    assert vi.V[np.flatnonzero(room.initial)[0]] < -200


def test_the_env_on_a_large_room_steps_and_reports_its_model():
    env = gym.make("RLBasics/CliffRoom-v0", desc=random_room(120))
    s, _ = env.reset(seed=0)
    for a in np.random.default_rng(0).integers(0, 4, 100):
        t, r, terminated, _, _ = env.step(int(a))
        succ, prob, rew = env.unwrapped.model.successors(s, int(a))
        assert succ.tolist() == [t] and prob.tolist() == [1.0] and rew.tolist() == [r]
        s = env.reset()[0] if terminated else t


def test_a_300x300_room_value_iteration_equals_dijkstra():
    """γ = 1 with deterministic moves: -V* is the shortest-path cost to the goal, which
    scipy's Dijkstra computes independently on the room's graph (edge cost = the cell
    entered: 1, or 2 for red)."""
    import scipy.sparse
    import scipy.sparse.csgraph

    rng = np.random.default_rng(1)
    grid = np.where(rng.random((300, 300)) < 0.1, "R", ".")
    grid[rng.random((300, 300)) < 0.05] = "#"  # with seed 1 every cell still reaches G
    grid[0, 0], grid[-1, -1] = "S", "G"
    m = cliff_room_model(["".join(row) for row in grid])
    sol = value_iteration(m, gamma=1.0)
    indptr, nxt, _, rew = m.transitions()
    src = np.repeat(np.arange(m.n_states * 4), np.diff(indptr)) // 4
    move = (nxt != src) & ~m.terminal[src]
    graph = scipy.sparse.csr_array(
        (-rew[move], (nxt[move], src[move])), shape=(m.n_states, m.n_states)
    )  # reversed edges t -> s, so one search from the goal gives every s's distance
    goal = int(np.flatnonzero(m.terminal)[0])
    dist = scipy.sparse.csgraph.dijkstra(graph, indices=goal)
    np.testing.assert_allclose(sol.V, -dist, atol=1e-9)


@pytest.mark.slow
def test_a_million_cell_room_through_gym_make():
    side = 1000
    desc = ["S" + "." * (side - 1)] + ["." * side] * (side - 2) + ["." * (side - 1) + "G"]
    env = gym.make("RLBasics/CliffRoom-v0", desc=desc)
    m = env.unwrapped.model
    assert m.n_states == 10**6 and m.is_sparse and m.nnz == 4 * 10**6
    s, _ = env.reset(seed=0)
    assert env.step(1)[0] == s + 1  # right
    sol = value_iteration(m, gamma=0.9, exact=False)
    # an open room costing -1 per move: from distance d, V* = -(1 - 0.9^d) / 0.1
    d = 2 * (side - 1)
    assert sol.V[0] == pytest.approx(-(1 - 0.9**d) / 0.1, abs=1e-8)
    v = policy_evaluation(m, sol.policy, gamma=0.9)
    np.testing.assert_allclose(v, sol.V, atol=1e-8)

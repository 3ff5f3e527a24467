"""Hostile input to models and solvers (issue 16): a model cannot be changed through any of
its attributes, a room's build is sized before memory is spent and peaks at most 3x the
finished model, solvers refuse tolerances that cannot give their documented accuracy, a
``desc`` may be a list of lists, and a start distribution cannot put mass on a terminal state.
"""

from __future__ import annotations

import dataclasses
import pickle
import time
import tracemalloc

import gymnasium as gym
import numpy as np
import pytest
import scipy.sparse

import rl_envs  # noqa: F401
from rl_envs.envs import grid
from rl_envs.envs.cliff_room import cliff_room_model
from rl_envs.envs.grid import BUILD_PEAK_FACTOR, MAX_BUILD_BYTES, GridLayout, model_bytes
from rl_envs.envs.gridworld import gridworld_model
from rl_envs.envs.robot_room import robot_room_model
from rl_envs.model import ReadOnlyArray, ReadOnlyCSR, TabularModel, readonly
from rl_envs.solvers import (
    policy_evaluation,
    policy_iteration,
    q_value_iteration,
    value_iteration,
)
from rl_envs.solvers.markov import absorbing_chain
from rl_envs.solvers.tabular import TOL_MAX_FRACTION


def room(side: int, seed: int = 0, red: str = "R") -> list[str]:
    rng = np.random.default_rng(seed)
    g = np.where(rng.random((side, side)) < 0.1, red, ".")
    g[rng.random((side, side)) < 0.1] = "#"
    return ["".join(r) for r in g]


def cliff(side: int, seed: int = 0) -> list[str]:
    rows = [list(r) for r in room(side, seed)]
    rows[0][0], rows[-1][-1] = "S", "G"
    return ["".join(r) for r in rows]


def robot(side: int, seed: int = 0) -> list[str]:
    rows = [list(r) for r in room(side, seed, red="+")]
    rows[-1][0], rows[0][-1], rows[1][-1] = "S", "+", "-"
    return ["".join(r) for r in rows]


DENSE = gridworld_model()
SPARSE = cliff_room_model(cliff(24))  # 2·S·A·S·8 bytes > DENSE_AUTO_BYTES: stored sparse


def snapshot(m: TabularModel) -> list[bytes]:
    arrays = [m.terminal, m.initial, m.action_mask, m.reward, *m.transitions()]
    if m.is_sparse:
        arrays += [M.data for M in (m.P, m.R)] + [m.P.indices, m.P.indptr, m.R.indices]
    else:
        arrays += [m.P, m.R]
    return [np.asarray(a).tobytes() + str((a.dtype, a.shape)).encode() for a in arrays]


def model_arrays(m: TabularModel) -> dict[str, np.ndarray]:
    out = {
        "terminal": m.terminal,
        "initial": m.initial,
        "action_mask": m.action_mask,
        "reward": m.reward,
    }
    out.update({f"transitions()[{i}]": x for i, x in enumerate(m.transitions())})
    if m.is_sparse:
        for name in ("P", "R"):
            for part in ("data", "indices", "indptr"):
                out[f"{name}.{part}"] = getattr(getattr(m, name), part)
    else:
        out.update(P=m.P, R=m.R)
    return out


# ---------------------------------------------------------------------------- immutability
@pytest.mark.parametrize("m", [DENSE, SPARSE], ids=["dense", "sparse"])
def test_no_array_of_a_model_can_be_written_or_made_writable(m):
    before = snapshot(m)
    for name, arr in model_arrays(m).items():
        assert isinstance(arr, ReadOnlyArray), name
        index = (0,) * arr.ndim
        with pytest.raises(ValueError, match="read-only"):
            arr[index] = arr[index]
        with pytest.raises(ValueError, match="read-only"):
            arr += arr.dtype.type(1)
        with pytest.raises(ValueError, match="read-only"):
            np.multiply(arr, 2, out=arr)
        with pytest.raises(ValueError, match="cannot set WRITEABLE flag"):
            arr.setflags(write=True)
        base, depth = arr.base, 0
        while isinstance(base, np.ndarray):  # every array it is a view of is locked too
            with pytest.raises(ValueError, match="cannot set WRITEABLE flag"):
                base.setflags(write=True)
            base, depth = base.base, depth + 1
        assert isinstance(base, bytes), name  # immutable memory at the bottom
        for attr, value in (("shape", (arr.size,)), ("dtype", np.uint8), ("strides", None)):
            with pytest.raises(AttributeError, match="cannot be set"):
                setattr(arr, attr, value)
    assert snapshot(m) == before


@pytest.mark.filterwarnings("ignore::scipy.sparse.SparseEfficiencyWarning")
def test_a_sparse_models_matrices_cannot_be_reassigned_or_written():
    m = cliff_room_model(cliff(24))
    before = snapshot(m)
    for M in (m.P, m.R):
        assert isinstance(M, ReadOnlyCSR)
        for attr in ("data", "indices", "indptr", "_shape", "maxprint"):
            with pytest.raises(AttributeError, match="read-only"):
                setattr(M, attr, getattr(M, attr) if attr != "_shape" else (3, 3))
            with pytest.raises(AttributeError, match="read-only"):
                delattr(M, attr)
        with pytest.raises(AttributeError, match="read-only"):
            M.data = M.data * 0.5  # the example
        with pytest.raises(ValueError, match="read-only"):
            M *= 2
        with pytest.raises((ValueError, AttributeError)):
            M[0, 0] = 0.5
        with pytest.raises((ValueError, AttributeError)):
            M[0, 5] = 0.5  # a new entry: a change of structure
        with pytest.raises((ValueError, AttributeError)):
            M.resize((2, 2))
        M.sort_indices()  # already canonical: nothing to do, nothing changes
        M.sum_duplicates()
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.P = m.P.copy()  # type: ignore[misc]
    assert snapshot(m) == before
    np.testing.assert_allclose(m.P.sum(axis=1), 1.0)


@pytest.mark.parametrize("m", [DENSE, SPARSE], ids=["dense", "sparse"])
def test_reading_a_model_still_works_and_results_are_ordinary_arrays(m):
    V = np.arange(m.n_states, dtype=float)
    q = m.expect_next(V)
    assert type(q) is np.ndarray and q.flags.writeable
    copy = m.P.copy()
    if m.is_sparse:
        assert type(copy) is scipy.sparse.csr_array and copy.data.flags.writeable
        for M in (m.P[[0, 2]], m.P.T, m.P.tocsc(), m.P * 2.0, m.P @ m.P[: m.n_states].T):
            assert not isinstance(M, ReadOnlyCSR)
        assert m.P.tocsr() is m.P
        np.testing.assert_array_equal((m.P @ V).reshape(q.shape), q)
    else:
        assert type(copy) is np.ndarray and copy.flags.writeable
        assert type(m.P[[0, 1]]) is np.ndarray and type(m.P * 2) is np.ndarray
        assert type(m.terminal[np.array([0, 1])]) is np.ndarray
        assert type(m.action_mask[0].copy()) is np.ndarray
        view = np.asarray(m.P)
        assert type(view) is np.ndarray and not view.flags.writeable
        with pytest.raises(ValueError, match="cannot set WRITEABLE flag"):
            view.setflags(write=True)
        assert type(m.P.sum(axis=2)) is np.ndarray
    copy *= 2  # the copy is the user's own
    pi = np.full((m.n_states, m.n_actions), 1 / m.n_actions)
    assert m.policy_chain(pi).shape == (m.n_states, m.n_states)
    # pickling rebuilds a validated, read-only model equal to the original
    back = pickle.loads(pickle.dumps(m))
    assert back == m and snapshot(back) == snapshot(m)
    assert all(isinstance(a, ReadOnlyArray) for a in model_arrays(back).values())
    gamma = 0.9
    np.testing.assert_array_equal(
        value_iteration(back, gamma=gamma).V, value_iteration(m, gamma=gamma).V
    )


def test_a_read_only_array_is_shared_not_copied():
    x = readonly(np.arange(5.0))
    assert readonly(x) is x and readonly(x, np.float64) is x
    same = TabularModel(P=SPARSE.P, R=SPARSE.R, terminal=SPARSE.terminal, initial=SPARSE.initial)
    assert same.P.data is SPARSE.P.data and same.terminal is SPARSE.terminal
    again = dataclasses.replace(DENSE, state_names=None)
    assert again.P is DENSE.P
    # a writable input is copied: changing it later does not change the model
    P = np.asarray(DENSE.P).copy()
    m = TabularModel(P=P, R=np.zeros_like(P), terminal=DENSE.terminal, initial=DENSE.initial)
    P[0, 0] = 0.0
    np.testing.assert_array_equal(m.P, DENSE.P)


def test_solutions_layouts_and_absorption_results_are_read_only_too():
    sol = policy_iteration(SPARSE, gamma=1.0)
    layout = GridLayout.parse(cliff(6), allowed=".#SGR")
    ab = absorbing_chain(SPARSE, sol.policy)
    for arr in (sol.V, sol.Q, sol.policy, layout.state_of, layout.cells, layout.chars, ab.steps):
        with pytest.raises(ValueError, match="cannot set WRITEABLE flag"):
            arr.setflags(write=True)
        with pytest.raises(AttributeError):
            arr.shape = (arr.size,)


def test_results_stay_read_only_through_pickle_and_deepcopy():
    """Before: a pickled or deep-copied Solution, GridLayout or LQSolution came back with
    ordinary, writable arrays (the dataclass copied them one by one)."""
    import copy

    from rl_envs.lq_system import LQSystem
    from rl_envs.solvers.lq import lq_solve

    sol = policy_iteration(SPARSE, gamma=1.0)
    objects = {
        "Solution": (sol, ("V", "Q", "policy")),
        "GridLayout": (GridLayout.parse(cliff(6), allowed=".#SGR"), ("state_of", "cells")),
        "Absorption": (absorbing_chain(SPARSE, sol.policy), ("steps", "probabilities")),
        "LQSolution": (lq_solve(LQSystem(), horizon=5), ("gains", "value")),
        "an env's layout": (gym.make("RLBasics/CliffRoom-v0").unwrapped, ("layout",)),
    }
    for what, (obj, names) in objects.items():
        for how in (lambda o: pickle.loads(pickle.dumps(o)), copy.deepcopy):
            twin = how(obj)
            for name in names:
                arr = getattr(twin, name)
                arrays = [arr.state_of, arr.cells] if isinstance(arr, GridLayout) else [arr]
                for a in arrays:
                    with pytest.raises(ValueError, match=r"read-only"):
                        a.flat[0] = 1
                    with pytest.raises(ValueError, match="cannot set WRITEABLE flag"):
                        a.setflags(write=True)
                np.testing.assert_array_equal(
                    arrays[0], getattr(obj, name).state_of if what == "an env's layout"
                    else getattr(obj, name), err_msg=what,
                )  # fmt: skip


def test_the_envs_sampling_tables_still_cache_on_the_frozen_model():
    env = gym.make("RLBasics/CliffRoom-v0").unwrapped
    env.reset(seed=0)
    env.step(0)
    tables = env.model.__dict__["_sampling_tables"]
    env2 = gym.make("RLBasics/CliffRoom-v0").unwrapped
    assert env2._tables is not None and tables is env.model.__dict__["_sampling_tables"]


# ---------------------------------------------------------------------------- size and memory
def test_a_huge_desc_is_refused_before_memory_is_spent():
    desc = ["S" + "." * 2999] + ["." * 3000] * 2998 + ["." * 2999 + "G"]  # 9·10^6 cells
    tracemalloc.start()
    start = time.perf_counter()
    try:
        with pytest.raises(ValueError, match=r"more than max_bytes=4,294,967,296") as info:
            cliff_room_model(desc)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert time.perf_counter() - start < 5.0
    assert peak < 2**20  # no array of the room was made
    msg = str(info.value)
    assert "3000 x 3000 cells (9,000,000 states" in msg and "MAX_BUILD_BYTES" in msg
    assert "max_bytes=None" in msg
    with pytest.raises(ValueError, match="max_bytes"):
        gym.make("RLBasics/RobotRoom-v0", desc=[r.replace("G", "+") for r in desc])


def test_max_bytes_is_the_documented_bound_and_can_be_raised():
    desc = cliff(40)
    S = sum(len(r) - r.count("#") for r in desc)
    need = BUILD_PEAK_FACTOR * model_bytes(S, 4, 1)
    assert MAX_BUILD_BYTES == 4 * 2**30 and grid.MAX_BUILD_BYTES == MAX_BUILD_BYTES
    with pytest.raises(ValueError, match=f"more than max_bytes={need - 1:,}"):
        cliff_room_model(desc, max_bytes=need - 1)
    assert cliff_room_model(desc, max_bytes=need) == cliff_room_model(desc, max_bytes=None)
    env = gym.make("RLBasics/CliffRoom-v0", desc=desc, max_bytes=need).unwrapped
    assert env.model == cliff_room_model(desc)
    for builder in (gridworld_model, robot_room_model):
        with pytest.raises(ValueError, match="more than max_bytes=100 "):
            builder(max_bytes=100)
    for bad in (0, -1, 1.5e9, "4GB", True):
        with pytest.raises(ValueError, match="max_bytes must be a positive integer"):
            cliff_room_model(desc, max_bytes=bad)


@pytest.mark.parametrize(
    ("build", "desc", "outcomes"),
    [(cliff_room_model, cliff(120), 1), (robot_room_model, robot(120), 3)],
    ids=["cliff_room", "robot_room"],
)
def test_a_builds_peak_memory_is_at_most_three_times_the_model(build, desc, outcomes):
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        m = build(desc)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert m.is_sparse
    arrays = model_arrays(m)
    owners = {
        id(a.base.base if isinstance(a.base, np.ndarray) else a.base): a for a in arrays.values()
    }
    held = sum(a.nbytes for a in owners.values())
    # the estimate the size check uses is an upper bound, and a close one
    estimate = model_bytes(m.n_states, 4, outcomes)
    assert held <= estimate <= 1.15 * held
    assert peak - before <= BUILD_PEAK_FACTOR * held  # was 6.5x (cliff) and 8.8x (robot)


def _flattened(t, p, r):
    s, a, _ = np.indices(t.shape)
    return s.ravel(), a.ravel(), t.ravel(), np.broadcast_to(p, t.shape).ravel(), r.ravel()


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("K", [1, 3, 6])
def test_the_successor_table_gives_the_bits_of_from_transitions(seed, K):
    rng = np.random.default_rng(seed)
    S, A = 7, 3
    t = rng.integers(0, 3 if seed % 2 else S, (S, A, K))  # many repeated successors
    p = rng.dirichlet(np.ones(K), (S, A))
    p[rng.random((S, A, K)) < 0.2] = 0.0
    p /= np.where(p.sum(axis=2, keepdims=True) > 0, p.sum(axis=2, keepdims=True), 1.0)
    p[p.sum(axis=2) == 0, 0] = 1.0
    r = rng.normal(size=(S, A, K))
    terminal = np.zeros(S, bool)
    terminal[[1, 4]] = True
    initial = ~terminal / (~terminal).sum()
    # the table's terminal rows made absorbing by hand, for from_transitions
    t2, p2, r2 = t.copy(), p.copy(), r.copy()
    t2[terminal], p2[terminal], r2[terminal] = np.nonzero(terminal)[0][:, None, None], 0.0, 0.0
    p2[terminal, :, 0] = 1.0
    for sparse in (False, True):
        table = TabularModel.from_successor_table(
            t, p, r, terminal=terminal, initial=initial, sparse=sparse, absorbing_terminals=True
        )
        flat = TabularModel.from_transitions(
            S, A, *_flattened(t2, p2, r2), terminal=terminal, initial=initial, sparse=sparse
        )
        assert snapshot(table) == snapshot(flat)


def test_the_successor_table_refuses_bad_input():
    ok = {"terminal": [False, True], "initial": [1.0, 0.0]}
    t = np.array([[[1]], [[1]]])
    with pytest.raises(ValueError, match=r"next_state\[0, 0, 0\] = 2 is not in 0..1"):
        TabularModel.from_successor_table(t + 1, 1.0, 0.0, **ok)
    with pytest.raises(ValueError, match="next_state must hold integer indices"):
        TabularModel.from_successor_table(t * 1.0, 1.0, 0.0, **ok)
    with pytest.raises(ValueError, match=r"prob\[1, 0, 0\] = nan is not a probability"):
        TabularModel.from_successor_table(t, [[[1.0]], [[np.nan]]], 0.0, **ok)
    with pytest.raises(ValueError, match="must broadcast to next_state's shape"):
        TabularModel.from_successor_table(t, np.ones(3), 0.0, **ok)
    with pytest.raises(ValueError, match=r"shape \(S, A, K\)"):
        TabularModel.from_successor_table(t[0], 1.0, 0.0, **ok)


# ---------------------------------------------------------------------------- tolerances
SOLVES = {
    "value_iteration": lambda m, x: value_iteration(m, gamma=0.9, tol=x),
    "q_value_iteration": lambda m, x: q_value_iteration(m, gamma=0.9, tol=x),
    "policy_evaluation": lambda m, x: policy_evaluation(
        m, np.zeros(m.n_states, int), gamma=0.9, method="iterative", theta=x
    ),
}


@pytest.mark.parametrize("solve", SOLVES.values(), ids=SOLVES.keys())
@pytest.mark.parametrize("tol", [np.inf, np.nan, 10, 0.0, -1, "1e-3", True, 0.0101])
def test_tolerances_that_cannot_give_the_documented_accuracy_are_refused(solve, tol):
    # GridWorld's largest reward is 10: the bound is 1e-3 * 10 = 0.01 (tol=inf, 10 stopped
    # after one sweep with V(A) = 10 and 39.5 instead of v*(A) = 24.419)
    name = "theta" if solve is SOLVES["policy_evaluation"] else "tol"
    with pytest.raises(ValueError, match=rf"{name} must be a finite number in \(0, 0.01\]") as info:
        solve(DENSE, tol)
    # the reward-scale reason only where it is the reason: a finite number above the bound
    too_large = type(tol) in (int, float) and np.isfinite(tol) and tol > 0.01
    assert ("x this model's largest |r(s, a)|, 10" in str(info.value)) == too_large


def test_the_largest_tolerance_allowed_keeps_its_guarantee():
    tol = TOL_MAX_FRACTION * 10.0
    exact = policy_iteration(DENSE, gamma=0.9).V
    raw = value_iteration(DENSE, gamma=0.9, tol=tol, exact=False)
    assert raw.iterations > 1
    assert np.abs(raw.V - exact).max() <= tol * 0.9 / 0.1
    # a model that pays nothing has V = 0 exactly, whatever the positive tolerance
    P = np.asarray(DENSE.P)
    free = TabularModel(P=P, R=np.zeros_like(P), terminal=DENSE.terminal, initial=DENSE.initial)
    assert not value_iteration(free, gamma=0.9, tol=5.0).V.any()
    # rewards of 1e-9: the default tolerance (1e-10) is still allowed, a looser one is not
    tiny = TabularModel(
        P=P, R=np.asarray(DENSE.R) * 1e-10, terminal=DENSE.terminal, initial=DENSE.initial
    )
    assert value_iteration(tiny, gamma=0.9, exact=False).iterations > 1
    with pytest.raises(ValueError, match=r"tol must be a finite number in \(0, 1e-10\]"):
        value_iteration(tiny, gamma=0.9, tol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"max_iterations": 10.0}, "max_iterations must be a positive integer, got 10.0"),
        ({"max_iterations": True}, "max_iterations must be a positive integer"),
        ({"gamma": "0.9"}, r"gamma must be a finite number in \[0, 1\], got '0.9'"),
        ({"gamma": np.nan}, r"gamma must be a finite number in \[0, 1\], got nan"),
    ],
)
def test_solver_arguments_go_through_the_shared_checks(kwargs, match):
    kw = {"gamma": 0.9, **kwargs}
    with pytest.raises(ValueError, match=match):
        value_iteration(DENSE, **kw)
    with pytest.raises(ValueError, match=match):
        policy_iteration(DENSE, **kw)
    with pytest.raises(ValueError, match=r"horizon must be a non-negative integer, got 2.0"):
        policy_evaluation(DENSE, np.zeros(25, int), gamma=0.9, horizon=2.0)


# ---------------------------------------------------------------------------- desc forms
def test_a_desc_may_be_a_list_of_lists_or_a_char_array():
    strings = ["S.#.", "..RG"]
    lists = [list(row) for row in strings]
    for desc in (lists, tuple(tuple(r) for r in strings), np.array(lists)):
        assert cliff_room_model(desc) == cliff_room_model(strings)
        env = gym.make("RLBasics/CliffRoom-v0", desc=desc, render_mode="ansi").unwrapped
        assert env.layout.desc == tuple(strings)
        env.reset(seed=0)
        assert env.render() == "x.#.\n..RG\n"
    assert robot_room_model([list(r) for r in ("...+", ".#.-", "S...")]) == robot_room_model()


@pytest.mark.parametrize(
    ("desc", "match"),
    [
        ([], "desc must be a non-empty list of row strings"),
        ("S..G", "desc must be a non-empty list of row strings"),
        (None, "desc must be a non-empty list of row strings"),
        ([["S", ".."], [".", "G"]], r"desc\[0\] must be a string of cells or a list of one-"),
        ([b"S.", b".G"], r"desc\[0\] must be a string of cells .* got b'S.'"),
        (["S.", 12], r"desc\[1\] must be a string of cells .* got 12"),
        ([["S", 1], [".", "G"]], r"desc\[0\] must be a string of cells"),
        (
            [["S", "."], ["G"]],
            r"desc must be rectangular with non-empty rows; row lengths \[1, 2\]",
        ),
        ([["S", "x"], [".", "G"]], r"desc has unknown character\(s\) \['x'\]"),
        (np.array([[1, 2], [3, 4]]), r"desc\[0\] must be a string of cells"),
    ],
)
def test_malformed_descs_keep_clear_errors(desc, match):
    with pytest.raises(ValueError, match=match):
        cliff_room_model(desc)


# ---------------------------------------------------------------------------- start states
def test_a_start_distribution_on_a_terminal_state_is_refused():
    P = np.zeros((3, 1, 3))
    P[0, 0, 1] = P[1, 0, 1] = P[2, 0, 2] = 1.0
    terminal = np.array([False, True, True])
    with pytest.raises(
        ValueError, match=r"initial puts probability on terminal state\(s\) 1, 2 \(initial\[1\]"
    ):
        TabularModel(P=P, R=np.zeros_like(P), terminal=terminal, initial=[0.5, 0.25, 0.25])
    with pytest.raises(ValueError, match=r"terminal state\(s\) 1 "):
        TabularModel.from_transitions(
            3,
            1,
            [0, 1, 2],
            [0, 0, 0],
            [1, 1, 2],
            [1.0, 1.0, 1.0],
            [0.0, 0.0, 0.0],
            terminal=terminal,
            initial=[0.0, 1.0, 0.0],
        )
    ok = TabularModel(P=P, R=np.zeros_like(P), terminal=terminal, initial=[1.0, 0.0, 0.0])
    assert ok.initial[0] == 1.0


def test_freeze_refuses_parts_that_are_not_canonical():
    """Before: freeze marked any parts sorted and duplicate-free: indices [1, 0, 1] in one row
    became a model whose transitions() listed next states 1, 0, 1 (not ascending)."""
    with pytest.raises(ValueError, match=r"strictly increasing .* row 0 has \[1, 0, 1\]"):
        ReadOnlyCSR.freeze(np.ones(4), np.array([1, 0, 1, 1]), np.array([0, 3, 4]), (2, 2))
    with pytest.raises(ValueError, match=r"row 1 has \[0, 0\]"):
        ReadOnlyCSR.freeze(np.ones(3), np.array([1, 0, 0]), np.array([0, 1, 3]), (2, 2))
    with pytest.raises(ValueError, match="indptr must start at 0 and end at len"):
        ReadOnlyCSR.freeze(np.ones(2), np.array([0, 1]), np.array([0, 1]), (2, 2))
    # canonical parts, empty rows included, are taken as they are
    m = ReadOnlyCSR.freeze(np.ones(2), np.array([1, 0]), np.array([0, 0, 1, 2]), (3, 2))
    assert m.toarray().tolist() == [[0, 0], [0, 1], [1, 0]]

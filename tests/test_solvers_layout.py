"""The solvers' shape (issue 17): modules in one-way layers over the model, one breadth-first
search, the names every caller imports still where they were, the size thresholds and the
loop search still taking effect when set on ``rl_envs.solvers.tabular`` (where tests and
benchmarks set them), and the γ = 1 messages word for word as before the split."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.csgraph
import scipy.sparse.linalg
from test_solvers import random_mdp

import rl_envs.solvers
from rl_envs import TabularModel
from rl_envs.solvers import (
    ImproperPolicyError,
    absorbing_chain,
    graph,
    linear,
    policy_evaluation,
    policy_iteration,
    q_value_iteration,
    tabular,
    value_iteration,
)

SOLVERS_DIR = Path(rl_envs.solvers.__file__).resolve().parent

#: Where each solvers module stands: it may import only modules of the model layer and
#: solvers modules of a lower rank (so no cycle, no arrow back up).
RANK = {"graph": 0, "linear": 0, "lq": 0, "tabular": 1, "markov": 2, "__init__": 3}
MODEL_LAYER = {"rl_envs.model", "rl_envs.checks", "rl_envs.lq_system"}


# ---------------------------------------------------------------------------- imports
def rl_envs_imports(path: Path) -> list[tuple[int, str]]:
    """Every ``rl_envs`` module that ``path`` (a module of rl_envs/solvers) imports, anywhere
    in it (inside functions too), with its line; ``from rl_envs.solvers import graph``
    counts as ``rl_envs.solvers.graph``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("rl_envs")]
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:  # relative: from the package rl_envs.solvers
                module = ".".join(filter(None, ["rl_envs.solvers", module]))
            if module in ("rl_envs", "rl_envs.solvers"):
                found += [(node.lineno, f"{module}.{a.name}") for a in node.names]
            elif module.startswith("rl_envs"):
                found.append((node.lineno, module))
    return found


def wrong_arrows(path: Path) -> list[str]:
    """The imports of ``path`` that leave its layer: anything of rl_envs above the model
    layer but a solvers module of lower rank."""
    rank = RANK.get(path.stem)
    if rank is None:
        return [f"{path.name}: not placed in RANK"]
    bad = []
    for line, module in rl_envs_imports(path):
        if module in MODEL_LAYER:
            continue
        inner = module.removeprefix("rl_envs.solvers.")
        if module.startswith("rl_envs.solvers.") and RANK.get(inner, rank) < rank:
            continue
        bad.append(f"{path.name}:{line} imports {module}")
    return bad


def test_the_arrow_finder_finds_wrong_arrows(tmp_path):
    code = tmp_path / "graph.py"
    code.write_text(
        "from rl_envs.model import Sparse\n"
        "from rl_envs.envs.gridworld import gridworld_model\n"
        "from rl_envs.solvers import tabular\n"
        "def f():\n"
        "    from .linear import pool\n"
        "    import rl_envs.vector\n"
    )
    assert wrong_arrows(code) == [
        "graph.py:2 imports rl_envs.envs.gridworld",
        "graph.py:3 imports rl_envs.solvers.tabular",
        "graph.py:5 imports rl_envs.solvers.linear",
        "graph.py:6 imports rl_envs.vector",
    ]
    code.rename(tmp_path / "new.py")
    assert wrong_arrows(tmp_path / "new.py") == ["new.py: not placed in RANK"]


def test_solvers_import_only_the_model_layer_and_lower_solvers():
    files = sorted(SOLVERS_DIR.glob("*.py"))
    assert {f.stem for f in files} == set(RANK)
    assert [arrow for f in files for arrow in wrong_arrows(f)] == []


@pytest.mark.parametrize(
    "module", ["rl_envs.solvers", "rl_envs.solvers.graph", "rl_envs.solvers.linear"]
)
def test_importing_the_solvers_imports_no_env(module):
    code = f"import sys, {module}; print(sorted(m for m in sys.modules if m.startswith('rl_envs')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = eval(out.stdout)  # a printed list of module names
    assert module in loaded
    assert [m for m in loaded if m.startswith("rl_envs.envs") or m == "rl_envs.vector"] == []


def test_one_breadth_first_search():
    """Every graph search of the solvers is scipy's csgraph, called in one place."""
    searches = {
        "breadth_first_order",
        "breadth_first_tree",
        "depth_first_order",
        "shortest_path",
        "dijkstra",
        "bellman_ford",
        "johnson",
    }
    calls, csgraph = [], []
    for path in sorted(SOLVERS_DIR.glob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.Attribute) and node.attr in searches:
                    calls.append(f"{path.name}:{fn.name}")
                if isinstance(node, ast.Attribute) and node.attr == "csgraph":
                    csgraph.append(path.name)
    assert calls == ["graph.py:_search"]
    assert set(csgraph) == {"graph.py"}


# ---------------------------------------------------------------------------- names
#: Every name that the tests, README.md, benchmarks/, baselines/ and rl_envs/ import from
#: ``rl_envs.solvers`` or read off ``rl_envs.solvers.tabular`` (grep of issue 17).
FROM_SOLVERS = [*rl_envs.solvers.__all__, "lq", "markov", "tabular"]
FROM_TABULAR = [
    *tabular.__all__,
    "TIE_ATOL",
    "TOL_MAX_FRACTION",
    "DEFAULT_TOL",
    "DIRECT_SOLVE_MAX",
    "PARALLEL_MIN_NNZ",
    "_proper_policy",
    "_end_components",
    "_loop_lp",
    "_threads",
]


def test_every_name_callers_import_is_still_there():
    assert len(rl_envs.solvers.__all__) == 21
    for name in FROM_SOLVERS:
        assert hasattr(rl_envs.solvers, name), name
    for name in FROM_TABULAR:
        assert hasattr(tabular, name), name
    for name in tabular.__all__:  # one object, two addresses
        assert getattr(rl_envs.solvers, name) is getattr(tabular, name)
    assert tabular._proper_policy is graph.proper_policy
    assert tabular._end_components is graph.end_components
    assert tabular._loop_lp is graph.loop_lp
    assert tabular._threads is linear.threads


# ---------------------------------------------------------------------------- knobs on tabular
def spy(monkeypatch, module, name, calls):
    real = getattr(module, name)

    def wrapper(*args, **kwargs):
        calls.append(name)
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapper)


def test_thresholds_set_on_tabular_reach_the_sweeps_and_the_solves(monkeypatch):
    """tests/test_large_models.py and benchmarks/bench_scale.py set PARALLEL_MIN_NNZ,
    DIRECT_SOLVE_MAX and _threads on rl_envs.solvers.tabular: the sweeps must read them
    there (else "parallel equals serial" compares serial with serial)."""
    m = random_mdp(0, 40, 3, n_terminal=2, episodic=True).to_sparse()
    blocks = []
    real = linear.row_blocks
    record = lambda M, n, group, scale: blocks.append(n) or real(M, n, group, scale)  # noqa: E731
    monkeypatch.setattr(tabular, "row_blocks", record)  # value iteration's sweep
    monkeypatch.setattr(linear, "row_blocks", record)  # the iterative exact evaluation
    monkeypatch.setattr(tabular, "_threads", lambda: 3)
    value_iteration(m, gamma=0.9)
    assert blocks == []  # 40 x 3 pairs with a few successors: below PARALLEL_MIN_NNZ
    monkeypatch.setattr(tabular, "PARALLEL_MIN_NNZ", 1)
    sol = value_iteration(m, gamma=0.9)
    assert blocks == [3]
    blocks.clear()
    monkeypatch.setattr(tabular, "DIRECT_SOLVE_MAX", 10)
    factorised = []
    spy(monkeypatch, scipy.sparse.linalg, "spsolve", factorised)
    V = policy_evaluation(m, sol.policy, gamma=0.9)
    assert blocks == [3] and factorised == []
    np.testing.assert_allclose(V, sol.V, atol=1e-9)
    monkeypatch.setattr(tabular, "DIRECT_SOLVE_MAX", 50_000)
    policy_evaluation(m, sol.policy, gamma=0.9)
    assert blocks == [3] and factorised == ["spsolve"]


def test_the_loop_search_is_looked_up_on_tabular(monkeypatch):
    """tests/test_undiscounted.py forbids tabular._end_components and tabular._loop_lp to
    show the graph check is free on the lecture rooms: that shows something only if the
    solvers call them through tabular. A two-state cycle paying +1 then -1 (gain 0, rewards
    of both signs) needs both; exits paying 3 make the way out worth more than the loop."""
    P, R = np.zeros((3, 2, 3)), np.zeros((3, 2, 3))
    P[0, 0, 1] = P[1, 0, 0] = P[0, 1, 2] = P[1, 1, 2] = P[2, :, 2] = 1.0
    R[0, 0, 1], R[1, 0, 0], R[0, 1, 2], R[1, 1, 2] = 1.0, -1.0, 3.0, 3.0
    m = TabularModel(P=P, R=R, terminal=[False, False, True], initial=[0.5, 0.5, 0.0])
    for solver in (value_iteration, q_value_iteration, policy_iteration):
        calls = []
        spy(monkeypatch, tabular, "_end_components", calls)
        spy(monkeypatch, tabular, "_loop_lp", calls)
        np.testing.assert_allclose(solver(m, gamma=1.0).V, [4.0, 3.0, 0.0], atol=1e-9)
        assert "_end_components" in calls and "_loop_lp" in calls, solver.__name__
        monkeypatch.undo()


# ---------------------------------------------------------------------------- the search
def edges(n, pairs):
    src, dst = np.array(pairs, dtype=np.int64).reshape(-1, 2).T
    return scipy.sparse.csr_array((np.ones(src.size, bool), (src, dst)), shape=(n, n))


def test_depths_and_reached_on_a_small_graph():
    # 0 -> 1 -> 2 -> 3, a short cut 0 -> 3, 4 -> 0 (only 4 reaches 4), 5 alone, 3 -> 3
    g = edges(6, [(0, 1), (1, 2), (2, 3), (0, 3), (4, 0), (3, 3)])
    np.testing.assert_array_equal(graph.depths(g, np.array([0])), [0, 1, 2, 1, -1, -1])
    np.testing.assert_array_equal(graph.depths(g, np.array([0, 4])), [0, 1, 2, 1, 0, -1])
    np.testing.assert_array_equal(graph.depths(g, np.array([2])), [-1, -1, 0, 1, -1, -1])
    np.testing.assert_array_equal(graph.depths(g, np.array([], np.int64)), [-1] * 6)
    np.testing.assert_array_equal(graph.reached(g, np.array([1])), [0, 1, 1, 1, 0, 0])
    np.testing.assert_array_equal(graph.reached(g, np.array([5, 4])), [1, 1, 1, 1, 1, 1])
    assert not graph.reached(g, np.array([], np.int64)).any()


@pytest.mark.parametrize("seed", range(8))
def test_depths_equal_scipys_shortest_paths(seed):
    """On random graphs, and on a path of 3,000 nodes (12 rounds of pointer doubling), the
    depths are the unweighted shortest distances from the nearest seed."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 400))
    g = edges(n, rng.integers(0, n, size=(int(rng.integers(0, 3 * n)), 2)))
    if seed == 0:
        n = 3000
        g = edges(n, [(i, i + 1) for i in range(n - 1)])
    seeds = np.array([0]) if seed == 0 else rng.choice(n, int(rng.integers(1, 4)), replace=False)
    want = scipy.sparse.csgraph.dijkstra(g, indices=seeds, unweighted=True, min_only=True)
    got = graph.depths(g, seeds)
    np.testing.assert_array_equal(np.where(got < 0, np.inf, got), want)
    np.testing.assert_array_equal(graph.reached(g, seeds), np.isfinite(want))
    if seed == 0:
        assert got[-1] == n - 1


@pytest.mark.parametrize("seed", range(6))
def test_the_model_graphs_are_its_moves(seed):
    """action_graph has an edge s -> t exactly where an allowed action moves s to t, and
    chain_graph exactly where P_pi > 0 (both ways round)."""
    m = random_mdp(seed, 12, 3, n_terminal=2, masked=True)
    allowed = m.action_mask & (np.random.default_rng(seed).random(m.action_mask.shape) < 0.5)
    moves = (np.asarray(m.P) > 0) & allowed[:, :, None]
    for reverse in (False, True):
        dense = graph.action_graph(m, allowed, reverse=reverse).toarray()
        np.testing.assert_array_equal(dense, (moves.any(axis=1).T if reverse else moves.any(1)))
    pi = m.action_mask / m.action_mask.sum(axis=1, keepdims=True)
    P_pi = m.policy_chain(pi)
    np.testing.assert_array_equal(graph.chain_graph(P_pi).toarray(), P_pi > 0)
    np.testing.assert_array_equal(graph.chain_graph(P_pi, reverse=True).toarray(), P_pi.T > 0)


def test_a_proper_policy_steps_closer_to_the_terminal_states():
    # 0 - 1 - 2 - 3 (terminal) on a line: action 0 moves left, action 1 right, action 2 jumps
    # from 0 to 2; the fewest steps to 3 are 3, 2, 1, and the policy takes the jump at 0
    P = np.zeros((4, 3, 4))
    for s in range(3):
        P[s, 0, max(s - 1, 0)] = P[s, 1, s + 1] = 1.0
        P[s, 2, 2 if s == 0 else s] = 1.0
    P[3, :, 3] = 1.0
    R = -1.0 * (P > 0)
    R[3] = 0.0
    m = TabularModel(P=P, R=R, terminal=[0, 0, 0, 1], initial=[1, 0, 0, 0])
    np.testing.assert_array_equal(graph.proper_policy(m), [2, 1, 1, 0])
    allowed = np.array([[1, 1, 0], [1, 1, 1], [1, 1, 1], [1, 1, 1]], bool)
    np.testing.assert_array_equal(graph.proper_policy(m, allowed), [1, 1, 1, 0])


# ---------------------------------------------------------------------------- messages
def corridor(n=13, stuck=False):
    """States 0..n-2 on a line, n-1 terminal, every step -1. Action 0 stays put, action 1
    moves right (with ``stuck``, it also stays put: no way out)."""
    P = np.zeros((n, 2, n))
    for s in range(n - 1):
        P[s, 0, s] = 1.0
        P[s, 1, s if stuck else s + 1] = 1.0
    R = -1.0 * (P > 0)
    P[n - 1, :, n - 1], R[n - 1] = 1.0, 0.0
    terminal = np.arange(n) == n - 1
    return TabularModel(P=P, R=R, terminal=terminal, initial=~terminal / (~terminal).sum())


#: The messages of the code before the split, word for word.
FIRST_TEN = "0, 1, 2, 3, 4, 5, 6, 7, 8, 9, ..."
IMPROPER = (
    "with gamma=1 the policy never reaches a terminal state from state(s) {}, so the "
    "undiscounted value is not finite. Use gamma < 1, or a policy that terminates."
)
STUCK = (
    "with gamma=1 no policy reaches a terminal state from state(s) {}, so the undiscounted "
    "value is not finite. Use gamma < 1 for a continuing task."
)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: policy_evaluation(corridor(), np.zeros(13, int), gamma=1.0),
            IMPROPER.format(FIRST_TEN),
        ),
        (
            lambda: policy_evaluation(corridor(4), np.zeros(4, int), gamma=1.0),
            IMPROPER.format("0, 1, 2"),
        ),
        (lambda: value_iteration(corridor(stuck=True), gamma=1.0), STUCK.format(FIRST_TEN)),
        (lambda: q_value_iteration(corridor(stuck=True), gamma=1.0), STUCK.format(FIRST_TEN)),
        (lambda: policy_iteration(corridor(stuck=True), gamma=1.0), STUCK.format(FIRST_TEN)),
        (
            lambda: absorbing_chain(corridor(4), np.zeros(4, int)),
            "the chain is never absorbed from state(s) 0, 1, 2: no terminal state is reachable "
            "from there, so the expected number of steps is infinite",
        ),
    ],
)
def test_undiscounted_messages_are_unchanged(call, message):
    with pytest.raises(ImproperPolicyError, match=f"^{re.escape(message)}$"):
        call()

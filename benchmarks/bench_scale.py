"""Exact solvers on large rooms: ours vs pymdptoolbox and a plain scipy loop, and how the
cost grows with the number of states.

    python benchmarks/bench_scale.py                 # S = 10^2 ... 10^6 (about 2 minutes)
    python benchmarks/bench_scale.py --max-side 316  # up to 10^5

Rooms are CliffRoom ``desc`` grids (10% red cells at random; deterministic moves, so 4
transitions per state), built by the env's model builder. Every comparison runs in this
process on the same model and the same number of value-iteration sweeps (ours stops at
tol = 1e-10; the baselines run exactly as many sweeps and must end at the same V).
pymdptoolbox (``pip install pymdptoolbox``, the ``bench`` extra) is timed on its ``run()``
loop only: its constructor's input check and iteration bound loop over states in Python,
which we time separately at 10^4 states. Without pymdptoolbox its cells show a dash.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse

from rl_envs.envs.cliff_room import cliff_room_model
from rl_envs.model import TabularModel
from rl_envs.solvers import policy_evaluation, value_iteration
from rl_envs.solvers import tabular as solvers

GAMMA = 0.9


def room(side: int, seed: int = 0) -> list[str]:
    """A ``side`` x ``side`` room (S = side² states), 10% red cells, start and goal in
    opposite corners."""
    rng = np.random.default_rng(seed)
    grid = np.where(rng.random((side, side)) < 0.1, "R", ".")
    grid[0, 0], grid[-1, -1] = "S", "G"
    return ["".join(r) for r in grid]


def timed(fn, repeats: int = 1):
    best, out = float("inf"), None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


def plain_scipy_vi(m: TabularModel, sweeps: int) -> np.ndarray:
    """The straightforward loop: one stacked CSR product and ``Q.max(axis=1)`` per sweep."""
    V = np.zeros(m.n_states)
    r = m.reward
    for _ in range(sweeps):
        V = (r + GAMMA * (m.P @ V).reshape(m.n_states, m.n_actions)).max(axis=1)
    return V


def pymdptoolbox_vi(m: TabularModel, sweeps: int):
    """pymdptoolbox's ValueIteration.run() for exactly ``sweeps`` sweeps, or None."""
    try:
        from mdptoolbox import mdp
    except ImportError:
        return None
    A = m.n_actions
    vi = object.__new__(mdp.ValueIteration)  # skip the O(S^2) Python-loop constructor
    vi.S, vi.A, vi.discount = m.n_states, A, GAMMA
    vi.P = tuple(scipy.sparse.csr_matrix(m.P[a::A]) for a in range(A))
    vi.R = tuple(np.ascontiguousarray(m.reward[:, a]) for a in range(A))
    vi.max_iter, vi.thresh, vi.iter, vi.verbose = sweeps, -1.0, 0, False
    vi.V = np.zeros(m.n_states)
    start = time.perf_counter()
    vi.run()
    return time.perf_counter() - start, np.array(vi.V)


def serial(fn):
    saved = solvers.PARALLEL_MIN_NNZ
    solvers.PARALLEL_MIN_NNZ = float("inf")
    try:
        return fn()
    finally:
        solvers.PARALLEL_MIN_NNZ = saved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-side", type=int, default=1000)
    args = parser.parse_args()
    sides = [s for s in (10, 32, 100, 316, 1000) if s <= args.max_side]
    print(f"γ = {GAMMA}, value iteration to tol 1e-10; {solvers._threads()} threads\n")
    print(
        "| S | build (incl. validation) | VI sweeps | VI ours | VI ours, 1 thread "
        "| plain scipy loop | pymdptoolbox run() | VI + exact check (default) "
        "| exact policy evaluation | model MB |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for side in sides:
        desc = room(side)
        t_build, m = timed(lambda desc=desc: cliff_room_model(desc))
        repeats = 3 if m.n_states < 200_000 else 1
        t_vi, sol = timed(lambda m=m: value_iteration(m, gamma=GAMMA, exact=False), repeats)
        k = sol.iterations
        t_serial, _ = timed(
            lambda m=m: serial(lambda: value_iteration(m, gamma=GAMMA, exact=False)), repeats
        )
        t_plain, V_plain = timed(lambda m=m, k=k: plain_scipy_vi(m, k), repeats)
        assert np.allclose(V_plain, sol.V, atol=1e-9)
        pmt = pymdptoolbox_vi(m.to_sparse(), k)
        if pmt is not None:
            assert np.allclose(pmt[1], sol.V, atol=1e-9), "pymdptoolbox ended elsewhere"
        t_exact, _ = timed(lambda m=m: value_iteration(m, gamma=GAMMA), 1)
        t_pe, _ = timed(lambda m=m, p=sol.policy: policy_evaluation(m, p, gamma=GAMMA), 1)
        mb = sum(x.nbytes for x in m.transitions()) / 2**20
        if m.is_sparse:
            mb += (m.P.data.nbytes + m.P.indices.nbytes + m.P.indptr.nbytes) / 2**20
        else:
            mb += (m.P.nbytes + m.R.nbytes) / 2**20
        pmt_cell = "—" if pmt is None else f"{pmt[0]:.3g} s ({pmt[0] / t_vi:.2f}x ours)"
        print(
            f"| {m.n_states:,} | {t_build:.3g} s | {k} | {t_vi:.3g} s | {t_serial:.3g} s "
            f"| {t_plain:.3g} s ({t_plain / t_vi:.2f}x ours) | {pmt_cell} | {t_exact:.3g} s "
            f"| {t_pe:.3g} s | {mb:.0f} |",
            flush=True,
        )
    print()
    for side in sorted({min(100, sides[-1]), sides[-1]}):
        check_inputs(room(side), pymdptoolbox=side == 100)


def check_inputs(desc: list[str], pymdptoolbox: bool) -> None:
    """Validation against solving: ``TabularModel(...)`` on the model's own arrays (every
    check, and the copies) vs value iteration; at 10^4 states also pymdptoolbox's
    ``util.check``."""
    m = cliff_room_model(desc)
    t_model, _ = timed(lambda: TabularModel(P=m.P, R=m.R, terminal=m.terminal, initial=m.initial))
    t_vi, _ = timed(lambda: value_iteration(m, gamma=GAMMA, exact=False), 3)
    print(
        f"validation at S = {m.n_states:,}: TabularModel(...) {t_model * 1e3:.1f} ms, "
        f"value iteration {t_vi * 1e3:.1f} ms ({t_model / t_vi:.2f}x the solve)"
    )
    try:
        from mdptoolbox import util
    except ImportError:
        return
    if not pymdptoolbox:
        return
    A = m.n_actions
    P = [scipy.sparse.csr_matrix(m.P[a::A]) for a in range(A)]
    t_check, _ = timed(lambda: util.check(P, m.reward))
    print(
        f"pymdptoolbox util.check: {t_check:.3g} s ({t_check / t_vi:.0f}x our solve, "
        f"{t_check / t_model:.0f}x our validation)"
    )


if __name__ == "__main__":
    main()

"""Linear Bellman systems ``(I − γ P_π) x = b``, and the threads that share a large sweep.

:func:`solve_live` solves the system of a policy's chain on its non-terminal states: by LU
for a dense chain, by sparse LU for a small sparse one, and for a large sparse one
iteratively (:func:`solve_large`), in row blocks shared out over one process-wide thread
pool (:func:`pool`, :func:`row_blocks`); value iteration's parallel sweep uses the same
blocks and pool. The size thresholds are the caller's (:mod:`rl_envs.solvers.tabular` owns
``DIRECT_SOLVE_MAX`` and ``PARALLEL_MIN_NNZ``): this module decides nothing on its own.
"""

from __future__ import annotations

import itertools
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from numpy.typing import NDArray

from rl_envs.model import Sparse

__all__ = ["pool", "row_blocks", "solve_large", "solve_live", "threads"]

_POOL: tuple[int, ThreadPoolExecutor] | None = None


def threads() -> int:
    """The threads a parallel sweep uses: the cores this process may run on, at most 8."""
    affinity = getattr(os, "sched_getaffinity", None)
    return max(1, min(8, len(affinity(0)) if affinity else (os.cpu_count() or 1)))


def pool() -> ThreadPoolExecutor:
    """One pool per process (a pool inherited through fork has no threads)."""
    global _POOL
    if _POOL is None or _POOL[0] != os.getpid():
        _POOL = (os.getpid(), ThreadPoolExecutor(threads(), thread_name_prefix="rl_envs-sweep"))
    return _POOL[1]


def row_blocks(M: Sparse, n: int, group: int, scale: float) -> list[tuple[int, int, Sparse]]:
    """``M`` cut into at most ``n`` blocks of whole groups of ``group`` rows (a state's
    actions), where the numbers of entries balance, each block's entries times ``scale``:
    ``(first group, end group, block)``, one per thread of a parallel sweep."""
    G, indptr = M.shape[0] // group, M.indptr
    cuts = np.searchsorted(indptr[::group], np.linspace(0, indptr[-1], n + 1)[1:-1])
    bounds = [0, *sorted({int(c) for c in cuts} - {0, G}), G]
    blocks = []
    for lo, hi in itertools.pairwise(bounds):
        i0, i1 = indptr[lo * group], indptr[hi * group]
        data = M.data[i0:i1] * scale
        ptr = indptr[lo * group : hi * group + 1] - i0
        shape = ((hi - lo) * group, M.shape[1])
        blocks.append((lo, hi, Sparse((data, M.indices[i0:i1], ptr), shape=shape)))
    return blocks


def solve_large(
    P_pi: Sparse, live: NDArray[np.bool_], gamma: float, b: NDArray[np.float64], *, n_threads: int
) -> NDArray[np.float64] | None:
    """``(I - γ P_π) x = b`` on a large sparse chain without factorising it (a sparse LU of a
    10^6-state grid takes ~20 s): all S unknowns, terminal rows zeroed (their x is 0).

    First the fixed-point iteration ``x ← b + γ P_π x``, one product per sweep (in
    ``n_threads`` row blocks), until a sweep changes x by at most 1e-13 of its largest entry
    (for γ < 1 the error is then at most γ/(1−γ) times that; for a proper policy under γ = 1
    the iteration converges too, and a deterministic one reaches its fixed point exactly). If
    that takes over 2,000 sweeps, GMRES from there to a relative residual of 1e-12. ``None``
    if neither gets there (the caller factorises)."""
    S = live.size
    keep = np.repeat(live, np.diff(P_pi.indptr)).astype(np.float64)
    M = Sparse((P_pi.data * keep, P_pi.indices, P_pi.indptr), shape=P_pi.shape)
    rhs = np.zeros(S)
    rhs[live] = b
    x, x_new, tmp = rhs.copy(), np.empty(S), np.empty(S)
    blocks = row_blocks(M, n_threads, 1, gamma)  # rows of γM, one block per thread

    def sweep(lo: int, hi: int, gM: Sparse) -> float:
        np.add(gM @ x, rhs[lo:hi], out=x_new[lo:hi])
        np.subtract(x_new[lo:hi], x[lo:hi], out=tmp[lo:hi])
        np.abs(tmp[lo:hi], out=tmp[lo:hi])
        return float(tmp[lo:hi].max())

    scale = 1.0
    for k in range(2000):
        if len(blocks) == 1:
            change = sweep(*blocks[0])
        else:
            change = max(pool().map(lambda block: sweep(*block), blocks))
        x, x_new = x_new, x
        if k % 8 == 0:  # the largest |x|, refreshed every 8 sweeps (it moves slowly)
            scale = max(1.0, float(np.max(np.abs(x))))
        if change <= 1e-13 * scale:
            return x[live]
    system = scipy.sparse.identity(S, format="csr") - gamma * M
    x, info = scipy.sparse.linalg.gmres(system, rhs, x0=x, rtol=1e-12, atol=0.0, restart=50)
    if info == 0 and np.abs(system @ x - rhs).max() <= 1e-9 * max(1.0, np.abs(b).max()):
        return x[live]
    return None


def solve_live(
    P_pi: NDArray[np.float64] | Sparse,
    live: NDArray[np.bool_],
    gamma: float,
    b: NDArray[np.float64],
    *,
    direct_max: int,
    n_threads: int,
) -> NDArray[np.float64]:
    """Solve ``(I - γ P_π[live, live]) x = b``: LU for a dense chain, sparse LU for a sparse
    one with at most ``direct_max`` unknowns, :func:`solve_large` (on ``n_threads``) for a
    larger one, and sparse LU if that does not get there. scipy's warnings of a singular or
    ill-conditioned system are the caller's to catch."""
    n = int(live.sum())
    if isinstance(P_pi, np.ndarray):
        return scipy.linalg.solve(np.eye(n) - gamma * P_pi[np.ix_(live, live)], b)
    if n > direct_max:
        x = solve_large(P_pi, live, gamma, b, n_threads=n_threads)
        if x is not None:
            return x
    idx = np.flatnonzero(live)
    sub = P_pi[idx][:, idx]
    system = scipy.sparse.identity(n, format="csc") - gamma * sub.tocsc()
    return np.atleast_1d(scipy.sparse.linalg.spsolve(system, b))

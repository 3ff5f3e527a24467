"""Exact dynamic programming on a :class:`~rl_envs.model.TabularModel`.

Pure functions: a model and keyword parameters in, arrays or a frozen :class:`Solution` out.
No loop runs over states; every sweep is one array expression, in the notation of Sutton &
Barto (2018), chapter 4:

    q(s, a) = r(s, a) + γ Σ_t P(t | s, a) v(t)          (action_values)
    v_π     = r_π + γ P_π v_π                            (policy_evaluation)
    v_{k+1}(s) = max_{a ∈ A(s)} q_k(s, a)               (value_iteration)

Unavailable actions (``model.action_mask``) never enter a max, an argmax or a policy; in
returned ``Q`` arrays they are ``-inf``. Terminal states have value 0, and so have all their
actions.

γ = 1 is allowed for episodic models (the stochastic-shortest-path setting). A policy that
never reaches a terminal state from some state has no finite undiscounted value; asking for
it raises :class:`ImproperPolicyError` naming the states, instead of returning the garbage of
a singular solve or iterating forever.
"""

from __future__ import annotations

import itertools
import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.csgraph
import scipy.sparse.linalg
from numpy.typing import ArrayLike, NDArray

from rl_envs.model import ROW_SUM_ATOL, Sparse, TabularModel

__all__ = [
    "ConvergenceError",
    "ImproperPolicyError",
    "Solution",
    "action_values",
    "greedy_policy",
    "improper_states",
    "optimal_actions",
    "policy_evaluation",
    "policy_iteration",
    "policy_matrix",
    "q_value_iteration",
    "reachable_states",
    "value_iteration",
]

#: Two action values closer than this are a tie (greedy policies and optimal-action sets).
TIE_ATOL = 1e-9


class ImproperPolicyError(ValueError):
    """Under γ = 1, a policy does not reach a terminal state from some states."""


class ConvergenceError(RuntimeError):
    """An iterative solver reached ``max_iterations`` without meeting its tolerance."""


@dataclass(frozen=True)
class Solution:
    """Result of a control solver.

    Attributes:
        V: ``(S,)`` optimal state values.
        Q: ``(S, A)`` optimal action values; ``-inf`` for unavailable actions.
        policy: ``(S,)`` a deterministic optimal policy: the lowest action index among ties,
            except that under γ = 1 a tie that terminates is preferred to one that loops.
        iterations: sweeps (value iteration) or improvement steps (policy iteration).
        gamma: the discount the solution is for.
    """

    V: NDArray[np.float64]
    Q: NDArray[np.float64]
    policy: NDArray[np.int64]
    iterations: int
    gamma: float

    def __post_init__(self) -> None:
        for arr in (self.V, self.Q, self.policy):
            arr.setflags(write=False)

    @property
    def optimal_actions(self) -> NDArray[np.bool_]:
        """``(S, A)`` bool: every action within :data:`TIE_ATOL` of the best."""
        return optimal_actions(self.Q)


# ---------------------------------------------------------------------------- checks
def _check_gamma(gamma: float) -> float:
    gamma = float(gamma)
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    return gamma


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not value > 0:
        raise ValueError(f"{name} must be > 0, got {value}")
    return value


def _check_iterations(max_iterations: int) -> int:
    if int(max_iterations) != max_iterations or max_iterations < 1:
        raise ValueError(f"max_iterations must be a positive integer, got {max_iterations!r}")
    return int(max_iterations)


def policy_matrix(model: TabularModel, policy: ArrayLike) -> NDArray[np.float64]:
    """Return ``policy`` as an ``(S, A)`` matrix of probabilities, validated against ``model``.

    ``policy`` is either ``(S,)`` action indices or ``(S, A)`` probabilities. Rows must be
    distributions that put no probability on unavailable actions; rows of terminal states
    are not checked (no action is taken there).
    """
    S, A = model.n_states, model.n_actions
    pol = np.asarray(policy)
    live = ~model.terminal
    if pol.shape == (S,):
        if not np.issubdtype(pol.dtype, np.integer):
            raise TypeError(f"a policy of shape ({S},) must hold action indices, got {pol.dtype}")
        bad = live & ((pol < 0) | (pol >= A))
        if bad.any():
            s = int(np.flatnonzero(bad)[0])
            raise ValueError(f"policy[{s}] = {pol[s]} is not an action in 0..{A - 1}")
        pol = np.where(live, pol, 0)
        pi = np.zeros((S, A))
        pi[np.arange(S), pol] = 1.0
    elif pol.shape == (S, A):
        pi = pol.astype(np.float64)
        if not np.isfinite(pi[live]).all() or (pi[live] < 0).any():
            s = int(np.flatnonzero(live & ((pi < 0) | ~np.isfinite(pi)).any(1))[0])
            raise ValueError(f"policy[{s}] = {pi[s]} has a negative or non-finite probability")
        sums = pi.sum(axis=1)
        bad = live & (np.abs(sums - 1.0) > ROW_SUM_ATOL)
        if bad.any():
            s = int(np.flatnonzero(bad)[0])
            raise ValueError(f"policy[{s}] sums to {float(sums[s]):.12g}, not 1")
    else:
        raise ValueError(f"policy must have shape ({S},) or ({S}, {A}), got {pol.shape}")
    off = live[:, None] & ~model.action_mask & (pi > 0)
    if off.any():
        s, a = (int(i) for i in np.argwhere(off)[0])
        raise ValueError(f"policy takes action {a} in state {s}, where it is not available")
    pi[model.terminal] = model.action_mask[model.terminal] / np.maximum(
        model.action_mask[model.terminal].sum(1, keepdims=True), 1
    )
    return pi


def _improper_states(
    P_pi: NDArray[np.float64] | Sparse, terminal: NDArray[np.bool_]
) -> NDArray[np.intp]:
    """States from which the chain ``P_pi`` never reaches a terminal state.

    A finite chain is absorbed with probability 1 from ``s`` iff a terminal state is reachable
    from every state reachable from ``s``; we check the simpler necessary-and-sufficient
    condition on the whole chain: every state can reach a terminal one. One breadth-first
    search on the reversed graph, from a virtual node linked to all terminal states.
    """
    S = P_pi.shape[0]
    rows, cols = P_pi.nonzero()  # a dense (S, S) array or a sparse one: entries are >= 0
    # reversed edges t -> s, plus virtual node S -> every terminal state
    src = np.concatenate([cols, np.full(int(terminal.sum()), S)])
    dst = np.concatenate([rows, np.flatnonzero(terminal)])
    graph = scipy.sparse.csr_array((np.ones(src.size), (src, dst)), shape=(S + 1, S + 1))
    reached = scipy.sparse.csgraph.breadth_first_order(graph, S, return_predecessors=False)
    ok = np.zeros(S + 1, bool)
    ok[reached] = True
    return np.flatnonzero(~ok[:S])


def improper_states(model: TabularModel, policy: ArrayLike) -> NDArray[np.intp]:
    """States from which ``policy`` never reaches a terminal state (empty if it is proper)."""
    pi = policy_matrix(model, policy)
    return _improper_states(model.policy_chain(pi), model.terminal)


def _chain(model: TabularModel, policy: NDArray[np.int64]) -> NDArray[np.float64] | Sparse:
    """``P_π`` of a deterministic policy given as ``(S,)`` action indices."""
    pi = np.zeros((model.n_states, model.n_actions))
    pi[np.arange(model.n_states), policy] = 1.0
    return model.policy_chain(pi)


#: Sparse Bellman systems with more unknowns than this are solved iteratively (see
#: :func:`_solve_large`; sparse LU if that does not get there), smaller ones by sparse LU.
DIRECT_SOLVE_MAX = 50_000


def _solve_large(
    P_pi: Sparse, live: NDArray[np.bool_], gamma: float, b: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """``(I - γ P_π) x = b`` on a large sparse chain without factorising it (a sparse LU of a
    10^6-state grid takes ~20 s): all S unknowns, terminal rows zeroed (their x is 0).

    First the fixed-point iteration ``x ← b + γ P_π x``, one product per sweep, until a sweep
    changes x by at most 1e-13 of its largest entry (for γ < 1 the error is then at most
    γ/(1−γ) times that; for a proper policy under γ = 1 the iteration converges too, and a
    deterministic one reaches its fixed point exactly). If that takes over 2,000 sweeps,
    GMRES from there to a relative residual of 1e-12. ``None`` if neither gets there (the
    caller factorises)."""
    S = live.size
    keep = np.repeat(live, np.diff(P_pi.indptr)).astype(np.float64)
    M = Sparse((P_pi.data * keep, P_pi.indices, P_pi.indptr), shape=P_pi.shape)
    rhs = np.zeros(S)
    rhs[live] = b
    x, x_new, tmp = rhs.copy(), np.empty(S), np.empty(S)
    # row blocks of γM, one per thread, when the chain is large enough to gain from it
    blocks = _scaled_row_blocks(M, _threads() if M.nnz >= PARALLEL_MIN_NNZ else 1, 1, gamma)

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
            change = max(_pool().map(lambda block: sweep(*block), blocks))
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


def _solve_live(
    P_pi: NDArray[np.float64] | Sparse, live: NDArray[np.bool_], gamma: float, b: NDArray
) -> NDArray[np.float64]:
    """Solve ``(I - γ P_π[live, live]) x = b``: LU for a dense chain, sparse LU for a
    small sparse one, iteratively for a large one."""
    n = int(live.sum())
    if isinstance(P_pi, np.ndarray):
        return scipy.linalg.solve(np.eye(n) - gamma * P_pi[np.ix_(live, live)], b)
    if n > DIRECT_SOLVE_MAX:
        x = _solve_large(P_pi, live, gamma, b)
        if x is not None:
            return x
    idx = np.flatnonzero(live)
    sub = P_pi[idx][:, idx]
    system = scipy.sparse.identity(n, format="csc") - gamma * sub.tocsc()
    return np.atleast_1d(scipy.sparse.linalg.spsolve(system, b))


def reachable_states(model: TabularModel, policy: ArrayLike) -> NDArray[np.bool_]:
    """``(S,)`` bool: the states that ``policy`` visits with positive probability from the
    start distribution ``model.initial`` (the start states included).

    On a model with one start state (tic-tac-toe, the 4x3 room) these are the states whose
    values decide how well the policy does; elsewhere a learner may be wrong for free.
    """
    P_pi = model.policy_chain(policy_matrix(model, policy))
    S = model.n_states
    starts = np.flatnonzero(model.initial > 0)
    rows, cols = P_pi.nonzero()
    # edges of the chain, plus a virtual node S linked to every start state
    src = np.concatenate([rows, np.full(starts.size, S)])
    dst = np.concatenate([cols, starts])
    graph = scipy.sparse.csr_array((np.ones(src.size), (src, dst)), shape=(S + 1, S + 1))
    seen = np.zeros(S + 1, bool)
    seen[scipy.sparse.csgraph.breadth_first_order(graph, S, return_predecessors=False)] = True
    return seen[:S]


def _raise_improper(states: NDArray[np.intp], who: str) -> None:
    shown = ", ".join(str(s) for s in states[:10]) + (", ..." if states.size > 10 else "")
    if who == "policy":
        what = "the policy never reaches a terminal state"
        fix = "Use gamma < 1, or a policy that terminates."
    else:
        what = "no policy reaches a terminal state"
        fix = "Use gamma < 1 for a continuing task."
    raise ImproperPolicyError(
        f"with gamma=1 {what} from state(s) {shown}, so the undiscounted value is not finite. {fix}"
    )


# ---------------------------------------------------------------------------- building blocks
def action_values(model: TabularModel, V: ArrayLike, *, gamma: float) -> NDArray[np.float64]:
    """One-step lookahead ``q(s, a) = r(s, a) + γ Σ_t P[s, a, t] V[t]``; ``-inf`` where masked."""
    gamma = _check_gamma(gamma)
    V = np.asarray(V, dtype=np.float64)
    if V.shape != (model.n_states,):
        raise ValueError(f"V must have shape ({model.n_states},), got {V.shape}")
    Q = model.reward + gamma * model.expect_next(V)
    Q[~model.action_mask] = -np.inf
    Q[model.terminal] = 0.0
    return Q


def optimal_actions(Q: ArrayLike, *, atol: float = TIE_ATOL) -> NDArray[np.bool_]:
    """``(S, A)`` bool: the actions whose value is within ``atol`` of the best in their state."""
    Q = np.asarray(Q, dtype=np.float64)
    best = Q.max(axis=1, keepdims=True)
    return np.isfinite(Q) & (best - atol <= Q)


def greedy_policy(Q: ArrayLike, *, atol: float = TIE_ATOL) -> NDArray[np.int64]:
    """Deterministic greedy policy: the lowest-index action within ``atol`` of the best.

    The tolerance makes the tie-break deterministic across floating-point noise (two
    actions that are exactly tied in theory may differ in the last bit).
    """
    return np.argmax(optimal_actions(Q, atol=atol), axis=1).astype(np.int64)


def _backup(
    model: TabularModel, V: NDArray[np.float64], gamma: float, masked_reward: NDArray[np.float64]
) -> NDArray[np.float64]:
    # masked_reward carries -inf on unavailable actions, so max/argmax ignore them
    return masked_reward + gamma * model.expect_next(V)


def _row_max(Q: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """``out = Q.max(axis=1)`` for a short last axis, a column at a time (numpy's reduction
    over an axis of length 4 is several times slower than 3 element-wise maxima)."""
    np.copyto(out, Q[:, 0])
    for a in range(1, Q.shape[1]):
        np.maximum(out, Q[:, a], out=out)


class _Sweeper:
    """One value-iteration sweep ``out = max_a [r + γ P V]``, returning ``max |out − V|``.

    A large sparse model is swept in row blocks, one per thread (scipy's sparse product and
    numpy's element-wise loops release the GIL, so the blocks run in parallel), each with
    its rows of γP made once per solve and its own scratch buffer."""

    def __init__(self, model: TabularModel, gamma: float, masked_reward: NDArray) -> None:
        self.model, self.gamma, self.r = model, gamma, masked_reward
        self.blocks = None
        if model.is_sparse and model.nnz >= PARALLEL_MIN_NNZ and _threads() > 1:
            self.blocks = _scaled_row_blocks(model.P, _threads(), model.n_actions, gamma)
            self.scratch = np.empty(model.n_states)

    def _block(self, lo: int, hi: int, gP: Sparse, V: NDArray, out: NDArray) -> float:
        q = (gP @ V).reshape(hi - lo, self.model.n_actions)
        q += self.r[lo:hi]
        o, tmp = out[lo:hi], self.scratch[lo:hi]
        _row_max(q, o)
        np.subtract(o, V[lo:hi], out=tmp)
        np.abs(tmp, out=tmp)
        return float(tmp.max(initial=0.0))

    def __call__(self, V: NDArray[np.float64], out: NDArray[np.float64]) -> float:
        if self.blocks is None:
            _row_max(_backup(self.model, V, self.gamma, self.r), out)
            return float(np.max(np.abs(out - V), initial=0.0))
        return max(_pool().map(lambda b: self._block(*b, V, out), self.blocks))


def _scaled_row_blocks(
    M: Sparse, n: int, group: int, scale: float
) -> list[tuple[int, int, Sparse]]:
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


#: A sparse model with at least this many transitions is swept in parallel row blocks.
PARALLEL_MIN_NNZ = 200_000
_POOL: tuple[int, ThreadPoolExecutor] | None = None


def _threads() -> int:
    affinity = getattr(os, "sched_getaffinity", None)
    return max(1, min(8, len(affinity(0)) if affinity else (os.cpu_count() or 1)))


def _pool() -> ThreadPoolExecutor:
    """One pool per process (a pool inherited through fork has no threads)."""
    global _POOL
    if _POOL is None or _POOL[0] != os.getpid():
        _POOL = (os.getpid(), ThreadPoolExecutor(_threads(), thread_name_prefix="rl_envs-sweep"))
    return _POOL[1]


def _masked_reward(model: TabularModel) -> NDArray[np.float64]:
    r = np.where(model.action_mask, model.reward, -np.inf)
    r[model.terminal] = 0.0  # terminal rows: value 0 whatever the mask says
    return r


# ---------------------------------------------------------------------------- prediction
def policy_evaluation(
    model: TabularModel,
    policy: ArrayLike,
    *,
    gamma: float,
    method: str = "exact",
    theta: float = 1e-10,
    max_iterations: int = 100_000,
    horizon: int | None = None,
) -> NDArray[np.float64]:
    """State values ``v_π`` of ``policy`` (``(S,)`` actions or ``(S, A)`` probabilities).

    ``method="exact"`` solves the linear Bellman system ``(I - γ P_π) v = r_π`` on the
    non-terminal states (terminal values are 0): by LU for dense and small sparse models;
    for sparse models with more than :data:`DIRECT_SOLVE_MAX` non-terminal states by
    iteration to a relative accuracy of about 1e-12 (a sparse LU of a 10^6-state grid
    would take ~20 s; see :func:`_solve_large`). ``method="iterative"`` repeats the
    synchronous backup ``v ← r_π + γ P_π v`` from ``v = 0`` until the largest change is
    below ``theta`` (Sutton & Barto, section 4.1), raising :class:`ConvergenceError` after
    ``max_iterations`` sweeps.

    ``horizon=H`` gives instead the exact expected return of the first ``H`` steps,
    ``Σ_{k<H} (γ P_π)^k r_π`` (the value an episode truncated after ``H`` steps collects);
    it is finite for every policy, including one that never terminates under γ = 1.

    Raises:
        ImproperPolicyError: ``gamma == 1``, no ``horizon``, and the policy does not
            terminate from every state.
    """
    gamma = _check_gamma(gamma)
    pi = policy_matrix(model, policy)
    P_pi = model.policy_chain(pi)
    r_pi = np.einsum("sa,sa->s", model.reward, pi)
    live = ~model.terminal
    if horizon is not None:
        if int(horizon) != horizon or horizon < 0:
            raise ValueError(f"horizon must be a non-negative integer, got {horizon!r}")
        r_pi[model.terminal] = 0.0
        V = np.zeros(model.n_states)
        for _ in range(int(horizon)):
            V = r_pi + gamma * (P_pi @ V)
        return V
    if gamma == 1.0:
        improper = _improper_states(P_pi, model.terminal)
        if improper.size:
            _raise_improper(improper, "policy")
    V = np.zeros(model.n_states)
    if method == "exact":
        with warnings.catch_warnings():
            warnings.simplefilter("error", scipy.linalg.LinAlgWarning)
            warnings.simplefilter("error", scipy.sparse.linalg.MatrixRankWarning)
            try:
                V[live] = _solve_live(P_pi, live, gamma, r_pi[live])
            except (
                scipy.linalg.LinAlgWarning,
                scipy.sparse.linalg.MatrixRankWarning,
                np.linalg.LinAlgError,
            ) as exc:
                # e.g. γ = 1 and a policy that terminates only after ~1e15 steps: double
                # precision cannot represent its value; say so instead of returning noise
                raise ImproperPolicyError(
                    f"the policy's Bellman system is too ill-conditioned to solve ({exc}): "
                    "it (nearly) never terminates under this discount"
                ) from None
        return V
    if method != "iterative":
        raise ValueError(f"method must be 'exact' or 'iterative', got {method!r}")
    theta = _check_positive("theta", theta)
    max_iterations = _check_iterations(max_iterations)
    r_pi[model.terminal] = 0.0
    for _ in range(max_iterations):
        V_new = r_pi + gamma * (P_pi @ V)
        delta = np.max(np.abs(V_new - V))
        V = V_new
        if delta < theta:
            return V
    raise ConvergenceError(
        f"iterative policy evaluation did not reach theta={theta} in "
        f"max_iterations={max_iterations} sweeps (last change {delta:.3g})"
    )


# ---------------------------------------------------------------------------- control
def _no_policy_terminates(model: TabularModel) -> NDArray[np.intp]:
    """States from which no policy can reach a terminal state (γ = 1 has no finite optimum)."""
    P_any = model.policy_chain(
        model.action_mask / model.action_mask.sum(1, keepdims=True).clip(min=1)
    )
    return _improper_states(P_any, model.terminal)


def value_iteration(
    model: TabularModel,
    *,
    gamma: float,
    tol: float = 1e-10,
    max_iterations: int = 100_000,
    V0: ArrayLike | None = None,
    exact: bool = True,
) -> Solution:
    """Optimal values by value iteration (Sutton & Barto, section 4.4).

    Synchronous sweeps ``v ← max_a [r + γ P v]`` from ``V0`` (zeros) until the largest change
    in a sweep is below ``tol``; the iterate is then within ``tol·γ/(1-γ)`` of v*.
    ``iterations`` reports the sweeps done.

    With ``exact=True`` (the default) the greedy policy of the last iterate is then evaluated
    exactly; when one improvement step confirms it optimal (no action better by more than
    :data:`TIE_ATOL`), ``V`` and ``Q`` are its exact values, so ties between actions are
    decided on exact numbers rather than on an iterate that is off by up to
    ``tol·γ/(1-γ)``. ``exact=False`` returns the raw iterate.

    With γ = 1 the iteration converges when every improper policy has value -∞ (each step
    costs something); if it does not converge in ``max_iterations`` sweeps, or some state can
    never reach a terminal one, a clear error says so. Among tied optimal actions the
    returned policy is one that terminates (a reward-free loop can tie with the way out).
    """
    gamma = _check_gamma(gamma)
    tol = _check_positive("tol", tol)
    max_iterations = _check_iterations(max_iterations)
    if gamma == 1.0:
        stuck = _no_policy_terminates(model)
        if stuck.size:
            _raise_improper(stuck, "any")
    r = _masked_reward(model)
    V = np.zeros(model.n_states) if V0 is None else np.array(V0, dtype=np.float64)
    if V.shape != (model.n_states,):
        raise ValueError(f"V0 must have shape ({model.n_states},), got {V.shape}")
    if not np.isfinite(V).all():
        raise ValueError("V0 must be finite")
    V[model.terminal] = 0.0
    V_new = np.empty_like(V)
    sweep = _Sweeper(model, gamma, r)
    for k in range(1, max_iterations + 1):
        delta = sweep(V, V_new)
        V, V_new = V_new, V
        if delta < tol:
            return _finish(model, _backup(model, V, gamma, r), gamma, k, exact=exact)
    hint = (
        " With gamma=1 this means some policy collects unbounded reward without terminating."
        if gamma == 1.0
        else ""
    )
    raise ConvergenceError(
        f"value iteration did not reach tol={tol} in max_iterations={max_iterations} sweeps "
        f"(last change {delta:.3g}).{hint}"
    )


def q_value_iteration(
    model: TabularModel,
    *,
    gamma: float,
    tol: float = 1e-10,
    max_iterations: int = 100_000,
    raise_on_max: bool = True,
) -> Solution:
    """Q-value iteration ``Q ← r + γ P max_a' Q`` (Géron, chapter 18), on action values.

    Same fixed point as :func:`value_iteration`. With ``raise_on_max=False`` it stops quietly
    after ``max_iterations`` sweeps and returns the (possibly unconverged) iterate, which is
    how a fixed-iteration-count lecture example is reproduced; compare ``iterations`` with
    ``max_iterations`` to know whether the tolerance was met.
    """
    gamma = _check_gamma(gamma)
    tol = _check_positive("tol", tol)
    max_iterations = _check_iterations(max_iterations)
    if gamma == 1.0:
        stuck = _no_policy_terminates(model)
        if stuck.size:
            _raise_improper(stuck, "any")
    r = _masked_reward(model)
    available = np.isfinite(r)
    Q = np.where(available, 0.0, -np.inf)
    for k in range(1, max_iterations + 1):
        Q_new = _backup(model, Q.max(axis=1), gamma, r)
        delta = np.max(np.abs(Q_new[available] - Q[available]))
        Q = Q_new
        if delta < tol:
            return _finish(model, Q, gamma, k, exact=False)
    if raise_on_max:
        raise ConvergenceError(
            f"Q-value iteration did not reach tol={tol} in max_iterations={max_iterations}"
            f" sweeps (last change {delta:.3g})"
        )
    return Solution(
        V=Q.max(axis=1), Q=Q, policy=greedy_policy(Q), iterations=max_iterations, gamma=gamma
    )


def _proper_policy(
    model: TabularModel, allowed: NDArray[np.bool_] | None = None
) -> NDArray[np.int64]:
    """A deterministic policy that terminates from every state (exists unless stuck states).

    ``d(s)`` = fewest steps with which some policy can reach a terminal state with positive
    probability; choosing in each state an action that can move to a state with smaller ``d``
    gives a policy under which a terminal state is reachable from everywhere. Computed by
    relaxation, one array expression per layer. ``allowed`` (``(S, A)`` bool) restricts the
    actions further, e.g. to the optimal ones.
    """
    S, A = model.n_states, model.n_actions
    allowed = model.action_mask if allowed is None else allowed & model.action_mask
    indptr, nxt, _, _ = model.transitions()
    rows = np.repeat(np.arange(S * A), np.diff(indptr))
    ok = allowed.ravel()[rows]
    # d = breadth-first distance to the terminal states over the edges s -> t of allowed
    # actions (reversed, from a virtual node S linked to every terminal state)
    src = np.concatenate([nxt[ok], np.full(int(model.terminal.sum()), S)])
    dst = np.concatenate([rows[ok] // A, np.flatnonzero(model.terminal)])
    graph = scipy.sparse.csr_array((np.ones(src.size), (src, dst)), shape=(S + 1, S + 1))
    d = scipy.sparse.csgraph.shortest_path(graph, indices=S, unweighted=True)[:S]
    via = np.minimum.reduceat(d[nxt], indptr[:-1]).reshape(S, A)  # every row has an entry
    return np.argmin(np.where(allowed, via, np.inf), axis=1).astype(np.int64)


def _terminating_greedy(
    model: TabularModel, Q: NDArray[np.float64], gamma: float
) -> NDArray[np.int64]:
    """The greedy policy (lowest index among ties); under γ = 1, in states where that policy
    would never terminate, a tied optimal action that does."""
    policy = greedy_policy(Q)
    if gamma < 1.0:
        return policy
    stuck = _improper_states(_chain(model, policy), model.terminal)
    if not stuck.size:
        return policy
    way_out = _proper_policy(model, optimal_actions(Q))
    policy[stuck] = way_out[stuck]
    still = _improper_states(_chain(model, policy), model.terminal)
    if still.size:
        shown = ", ".join(str(s) for s in still[:10])
        raise ImproperPolicyError(
            f"with gamma=1 the optimal values are attained only by never terminating from "
            f"state(s) {shown} (a loop without cost is as good as every way out). "
            "Use gamma < 1, or make every step cost something."
        )
    return policy


def _finish(
    model: TabularModel, Q: NDArray[np.float64], gamma: float, iterations: int, *, exact: bool
) -> Solution:
    policy = _terminating_greedy(model, Q, gamma)
    V = Q.max(axis=1)
    if exact:
        V_pi = policy_evaluation(model, policy, gamma=gamma)
        Q_pi = action_values(model, V_pi, gamma=gamma)
        if np.all(Q_pi.max(axis=1) <= V_pi + TIE_ATOL):  # no improving action: optimal
            V, Q = V_pi, Q_pi
            policy = _terminating_greedy(model, Q, gamma)
    return Solution(V=V, Q=Q, policy=policy, iterations=iterations, gamma=gamma)


def policy_iteration(
    model: TabularModel,
    *,
    gamma: float,
    policy0: ArrayLike | None = None,
    max_iterations: int = 10_000,
) -> Solution:
    """Optimal policy by policy iteration (Sutton & Barto, section 4.3), exact evaluation.

    Improvement keeps the current action whenever it is within :data:`TIE_ATOL` of the best,
    so the iteration cannot cycle between equally good policies; it stops when the policy is
    stable. The start policy is ``policy0``, or the first available action in each state
    (γ < 1) or a policy known to terminate (γ = 1, where an improper start has no value).
    """
    gamma = _check_gamma(gamma)
    max_iterations = _check_iterations(max_iterations)
    if gamma == 1.0:
        stuck = _no_policy_terminates(model)
        if stuck.size:
            _raise_improper(stuck, "any")
    if policy0 is not None:
        policy = np.asarray(policy0)
        if policy.shape != (model.n_states,) or not np.issubdtype(policy.dtype, np.integer):
            raise ValueError(
                f"policy0 must be ({model.n_states},) action indices, got shape "
                f"{policy.shape} of {policy.dtype}"
            )
        policy_matrix(model, policy)  # validates range and mask
        policy = policy.astype(np.int64)
    elif gamma == 1.0:
        policy = _proper_policy(model)
    else:
        policy = np.argmax(model.action_mask, axis=1).astype(np.int64)
    rows = np.arange(model.n_states)
    for k in range(1, max_iterations + 1):
        try:
            V = policy_evaluation(model, policy, gamma=gamma)
        except ImproperPolicyError as exc:
            raise ImproperPolicyError(
                f"policy iteration improved its way to a policy that never terminates: {exc} "
                "With gamma=1 the optimum is then unbounded (a loop that pays) or not "
                "attained by terminating."
            ) from None
        Q = action_values(model, V, gamma=gamma)
        keep = Q[rows, policy] >= Q.max(axis=1) - TIE_ATOL
        new = np.where(keep, policy, greedy_policy(Q))
        if np.array_equal(new, policy):
            # report the same tie-break as value iteration; any tie is optimal
            policy = _terminating_greedy(model, Q, gamma)
            return Solution(V=V, Q=Q, policy=policy, iterations=k, gamma=gamma)
        policy = new
    raise ConvergenceError(f"policy iteration did not stabilise in {max_iterations} steps")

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

Under γ = 1 the control solvers (:func:`value_iteration`, :func:`q_value_iteration`,
:func:`policy_iteration`) give the same answer or raise the same error. Terms: an *end
component* is a set of non-terminal states, with some of their actions, that a policy can
keep to forever (each of the actions stays inside with probability 1, and every state of it
reaches every other); a policy that keeps to it earns on average its *gain*
``g = Σ_s π(s) r_μ(s)`` per step (``π`` the stationary distribution). Once per solve, on the
model's graph and before the first sweep:

1. a state from which no policy terminates: :class:`ImproperPolicyError`;
2. an end component where some policy has ``g > 0``: :class:`UnboundedRewardError` (``V*``
   is ``+∞``). Found from the maximal end components, with a small linear program over
   state-action frequencies only for a component whose rewards have both signs; a model
   where every action that cannot terminate costs something skips all of it.

Otherwise every loop has ``g ≤ 0``, and one of negative gain is worth ``-∞``. The solvers
return ``V̂``, the best values of policies that terminate from every state (proper
policies), with a policy that attains them and terminates, unless a loop of zero gain beats
``V̂``: staying in it forever from ``s`` is worth ``V̂(s) − π·V̂`` (the Cesàro limit of its
expected partial sums), which beats ``V̂(s)`` iff ``π·V̂ < 0``. For a reward-free loop
(bumping into a wall for free) ``V̂`` is constant on it and the rule reads "``V̂ < 0`` there";
zero-gain loops whose rewards are not all 0 (``+1`` then ``−1``) are judged by the same rule
on their Cesàro value. Then:

3. the undiscounted optimum is attained only by never terminating: :class:`ImproperPolicyError`
   naming the loop's states (checked on ``V̂`` once it is known). A loop that ties with
   ``V̂`` is not an error.

Rewards and gains within :data:`TIE_ATOL` times ``max(1, max |r|)`` of 0 count as 0, and so
does ``π·V̂`` within :data:`TIE_ATOL` times ``max(1, max |V̂|)``.

The graph searches (which states terminate, end components) are :mod:`rl_envs.solvers.graph`,
the linear solves and the sweep threads :mod:`rl_envs.solvers.linear`; this module decides
what they mean for a solve, and keeps the size thresholds (:data:`DIRECT_SOLVE_MAX`,
:data:`PARALLEL_MIN_NNZ`) that they are given.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse.linalg
from numpy.typing import ArrayLike, NDArray

from rl_envs.checks import check_gamma, check_int, check_real
from rl_envs.model import ROW_SUM_ATOL, Sparse, TabularModel, readonly

# The graph and pool functions a solve calls are looked up here, under these names (as are
# the thresholds below, passed down on each call): setting one on this module, as the tests
# and benchmarks/bench_scale.py do, reaches every solve.
from rl_envs.solvers.graph import end_components as _end_components
from rl_envs.solvers.graph import loop_lp as _loop_lp
from rl_envs.solvers.graph import never_terminating, stuck_states, visited
from rl_envs.solvers.graph import paying_short_cycles as _paying_short_cycles
from rl_envs.solvers.graph import proper_policy as _proper_policy
from rl_envs.solvers.linear import pool, row_blocks, solve_live
from rl_envs.solvers.linear import threads as _threads

__all__ = [
    "ConvergenceError",
    "ImproperPolicyError",
    "Solution",
    "UnboundedRewardError",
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
#: Sparse Bellman systems with more unknowns than this are solved iteratively (see
#: :func:`~rl_envs.solvers.linear.solve_large`; sparse LU if that does not get there),
#: smaller ones by sparse LU.
DIRECT_SOLVE_MAX = 50_000
#: A sparse model or chain with at least this many transitions is swept in parallel row
#: blocks, one per thread (:func:`~rl_envs.solvers.linear.threads`).
PARALLEL_MIN_NNZ = 200_000


class ImproperPolicyError(ValueError):
    """Under γ = 1, a policy does not reach a terminal state from some states, or the
    undiscounted optimum is attained only by never terminating."""


class UnboundedRewardError(ImproperPolicyError):
    """Under γ = 1, a policy can collect positive average reward forever without terminating,
    so the optimal values are ``+∞``."""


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
        for name in ("V", "Q", "policy"):  # read-only for good (see rl_envs.model.readonly)
            object.__setattr__(self, name, readonly(getattr(self, name)))

    def __reduce__(self) -> tuple:  # pickle and deepcopy rebuild it read-only, via __init__
        return (self.__class__, (self.V, self.Q, self.policy, self.iterations, self.gamma))

    @property
    def optimal_actions(self) -> NDArray[np.bool_]:
        """``(S, A)`` bool: every action within :data:`TIE_ATOL` of the best."""
        return optimal_actions(self.Q)


# ---------------------------------------------------------------------------- checks
#: A stopping tolerance (``tol``, ``theta``) may be at most this fraction of the model's
#: reward scale ``max |r(s, a)|`` (over the available actions of non-terminal states).
TOL_MAX_FRACTION = 1e-3
#: The solvers' default stopping tolerance, accepted whatever the reward scale.
DEFAULT_TOL = 1e-10


def _check_tolerance(name: str, value: object, model: TabularModel) -> float:
    """A stopping tolerance: a finite number in ``(0, max(TOL_MAX_FRACTION · max |r(s, a)|,
    DEFAULT_TOL)]``.

    The first sweep from zero changes the values by ``max |r|``, so a tolerance at or above
    it stops there, whatever the answer; below the bound, the guarantee of a sweep whose
    change is below ``tol`` (within ``tol·γ/(1-γ)`` of the fixed point for γ < 1) is within
    0.1% of ``max |r|/(1-γ)``, the largest any value can be. The default is always allowed
    (a model whose rewards are all below 1e-7 would otherwise refuse it), and a model that
    pays nothing anywhere (every value 0) takes any positive tolerance."""
    pays = model.action_mask & ~model.terminal[:, None]
    scale = float(np.abs(model.reward[pays]).max(initial=0.0))
    high = max(TOL_MAX_FRACTION * scale, DEFAULT_TOL) if scale > 0 else np.inf
    try:
        return check_real(name, value, low=0.0, high=high, low_open=True)
    except ValueError as exc:
        too_large = isinstance(value, (int, float, np.number)) and not isinstance(value, bool)
        if not np.isfinite(high) or not (too_large and np.isfinite(value) and value > high):
            raise  # not a number, not finite or not positive: the checker's message says it
        raise ValueError(
            f"{exc} (at most {TOL_MAX_FRACTION:g} x this model's largest |r(s, a)|, {scale:g}: "
            "a larger tolerance can stop the sweeps before the values mean anything)"
        ) from None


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


def improper_states(model: TabularModel, policy: ArrayLike) -> NDArray[np.intp]:
    """States from which ``policy`` never reaches a terminal state (empty if it is proper)."""
    pi = policy_matrix(model, policy)
    return never_terminating(model.policy_chain(pi), model.terminal)


def _chain(model: TabularModel, policy: NDArray[np.int64]) -> NDArray[np.float64] | Sparse:
    """``P_π`` of a deterministic policy given as ``(S,)`` action indices."""
    pi = np.zeros((model.n_states, model.n_actions))
    pi[np.arange(model.n_states), policy] = 1.0
    return model.policy_chain(pi)


def reachable_states(model: TabularModel, policy: ArrayLike) -> NDArray[np.bool_]:
    """``(S,)`` bool: the states that ``policy`` visits with positive probability from the
    start distribution ``model.initial`` (the start states included).

    On a model with one start state (tic-tac-toe, the 4x3 room) these are the states whose
    values decide how well the policy does; elsewhere a learner may be wrong for free.
    """
    return visited(model.policy_chain(policy_matrix(model, policy)), model.initial)


def _shown(states: NDArray[np.intp]) -> str:
    return ", ".join(str(s) for s in states[:10]) + (", ..." if states.size > 10 else "")


def _raise_improper(states: NDArray[np.intp], who: str) -> None:
    if who == "policy":
        what = "the policy never reaches a terminal state"
        fix = "Use gamma < 1, or a policy that terminates."
    else:
        what = "no policy reaches a terminal state"
        fix = "Use gamma < 1 for a continuing task."
    raise ImproperPolicyError(
        f"with gamma=1 {what} from state(s) {_shown(states)}, so the undiscounted value is not "
        f"finite. {fix}"
    )


# ---------------------------------------------------------------------------- building blocks
def action_values(model: TabularModel, V: ArrayLike, *, gamma: float) -> NDArray[np.float64]:
    """One-step lookahead ``q(s, a) = r(s, a) + γ Σ_t P[s, a, t] V[t]``; ``-inf`` where masked."""
    gamma = check_gamma(gamma)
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
        n_threads = _n_threads(model.nnz) if model.is_sparse else 1
        if n_threads > 1:
            self.blocks = row_blocks(model.P, n_threads, model.n_actions, gamma)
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
        return max(pool().map(lambda b: self._block(*b, V, out), self.blocks))


def _n_threads(nnz: int) -> int:
    """The row blocks of a sparse product with ``nnz`` entries: one per thread from
    :data:`PARALLEL_MIN_NNZ` entries on, else one."""
    return _threads() if nnz >= PARALLEL_MIN_NNZ else 1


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
    theta: float = DEFAULT_TOL,
    max_iterations: int = 100_000,
    horizon: int | None = None,
) -> NDArray[np.float64]:
    """State values ``v_π`` of ``policy`` (``(S,)`` actions or ``(S, A)`` probabilities).

    ``method="exact"`` solves the linear Bellman system ``(I - γ P_π) v = r_π`` on the
    non-terminal states (terminal values are 0): by LU for dense and small sparse models;
    for sparse models with more than :data:`DIRECT_SOLVE_MAX` non-terminal states by
    iteration to a relative accuracy of about 1e-12 (a sparse LU of a 10^6-state grid
    would take ~20 s; see :func:`~rl_envs.solvers.linear.solve_large`).
    ``method="iterative"`` repeats the synchronous backup ``v ← r_π + γ P_π v`` from
    ``v = 0`` until the largest change is below ``theta`` (Sutton & Barto, section 4.1),
    raising :class:`ConvergenceError` after ``max_iterations`` sweeps; ``theta`` is bounded
    as ``tol`` in :func:`value_iteration`.

    ``horizon=H`` gives instead the exact expected return of the first ``H`` steps,
    ``Σ_{k<H} (γ P_π)^k r_π`` (the value an episode truncated after ``H`` steps collects);
    it is finite for every policy, including one that never terminates under γ = 1.

    Raises:
        ImproperPolicyError: ``gamma == 1``, no ``horizon``, and the policy does not
            terminate from every state.
    """
    gamma = check_gamma(gamma)
    pi = policy_matrix(model, policy)
    P_pi = model.policy_chain(pi)
    r_pi = np.einsum("sa,sa->s", model.reward, pi)
    if horizon is not None:
        horizon = check_int("horizon", horizon, low=0)
        r_pi[model.terminal] = 0.0
        V = np.zeros(model.n_states)
        for _ in range(horizon):
            V = r_pi + gamma * (P_pi @ V)
        return V
    if gamma == 1.0:
        improper = never_terminating(P_pi, model.terminal)
        if improper.size:
            _raise_improper(improper, "policy")
    if method == "exact":
        return _exact_values(model, P_pi, r_pi, gamma)
    if method != "iterative":
        raise ValueError(f"method must be 'exact' or 'iterative', got {method!r}")
    theta = _check_tolerance("theta", theta, model)
    max_iterations = check_int("max_iterations", max_iterations, low=1)
    r_pi[model.terminal] = 0.0
    V = np.zeros(model.n_states)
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


def _exact_values(
    model: TabularModel, P_pi: NDArray[np.float64] | Sparse, r_pi: NDArray, gamma: float
) -> NDArray[np.float64]:
    """``v`` with ``(I - γ P_π) v = r_π`` on the non-terminal states, 0 on the terminal ones."""
    live = ~model.terminal
    n_threads = 1 if isinstance(P_pi, np.ndarray) else _n_threads(P_pi.nnz)
    V = np.zeros(model.n_states)
    with warnings.catch_warnings():
        warnings.simplefilter("error", scipy.linalg.LinAlgWarning)
        warnings.simplefilter("error", scipy.sparse.linalg.MatrixRankWarning)
        try:
            V[live] = solve_live(
                P_pi, live, gamma, r_pi[live], direct_max=DIRECT_SOLVE_MAX, n_threads=n_threads
            )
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


# ---------------------------------------------------------------------------- γ = 1: loops
def _reward_atol(model: TabularModel) -> float:
    """Expected rewards and gains within this of 0 count as 0."""
    r = model.reward[model.action_mask]
    return TIE_ATOL * max(1.0, float(np.abs(r).max(initial=0.0)))


def _check_undiscounted(model: TabularModel) -> bool:
    """The graph checks of a γ = 1 control problem, made once before the first sweep.

    Raises :class:`ImproperPolicyError` if some state cannot reach a terminal state under
    any policy, and :class:`UnboundedRewardError` if some end component has a policy of
    positive gain. Returns whether an end component has a policy of gain 0 (a loop that
    can beat terminating; see :func:`_check_loops`).

    A component with no negative reward and a positive one has positive gain (the uniform
    policy over its actions visits all of them), and so has one with a paying deterministic
    cycle of one or two steps (:func:`_paying_short_cycles`); one with no positive reward
    has gain 0 only through an end component of its reward-free actions; only one with
    rewards of both signs and no short paying cycle needs a linear program
    (:func:`_loop_lp`). Models where every action costs something (the lecture rooms with a
    step cost) return after the search for stuck states and one comparison per pair, those
    where every action that cannot terminate does after one pass over the transitions.
    """
    stuck = stuck_states(model)
    if stuck.size:
        _raise_improper(stuck, "any")
    S, A = model.n_states, model.n_actions
    r, atol = model.reward, _reward_atol(model)
    loopable = model.action_mask & ~model.terminal[:, None]
    if not (loopable & (r >= -atol)).any():
        return False  # every step costs something: every loop's gain is negative
    indptr, nxt, _, _ = model.transitions()
    # a pair that can enter a terminal state belongs to no loop
    loopable &= ~np.logical_or.reduceat(model.terminal[nxt], indptr[:-1]).reshape(S, A)
    if not (loopable & (r >= -atol)).any():
        return False  # every action that cannot terminate costs something: the same
    keep, comp = _end_components(model, loopable)
    if not keep.any():
        return False
    positive, gains = _positive_gains(model, keep, comp, atol)
    if positive.any():
        states = np.flatnonzero(positive[comp] & (comp >= 0))
        best = max(gains.values(), default=None)
        paid = f" (gain {best:.6g} per step)" if best is not None and best > atol else ""
        raise UnboundedRewardError(
            f"with gamma=1 the optimum is unbounded: a policy can stay forever in state(s) "
            f"{_shown(states)} without terminating and collect a positive average reward"
            f"{paid}, so V* is +inf there and in every state that can reach them. Use gamma < 1, "
            "or make staying there cost something."
        )
    if any(g >= -atol for g in gains.values()):
        return True
    free = keep & (np.abs(r) <= atol)
    return bool(free.any() and _end_components(model, free)[0].any())


def _positive_gains(
    model: TabularModel, keep: NDArray[np.bool_], comp: NDArray[np.int64], atol: float
) -> tuple[NDArray[np.bool_], dict[int, float]]:
    """Which end components (``keep``, ``comp`` of :func:`_end_components`) some policy can
    keep to with a gain above ``atol``, and by label the best gains that took a linear
    program (sought only where no component is positive without one)."""
    S, A = model.n_states, model.n_actions
    r = model.reward
    n = int(comp.max()) + 1
    label = np.broadcast_to(comp[:, None], (S, A))[keep]
    has_pos = np.bincount(label[r[keep] > atol], minlength=n) > 0
    has_neg = np.bincount(label[r[keep] < 0], minlength=n) > 0
    positive = has_pos & ~has_neg
    positive[comp[_paying_short_cycles(model, keep, atol)]] = True
    gains: dict[int, float] = {}
    if not positive.any():
        for c in np.flatnonzero(has_pos & has_neg):
            gains[int(c)] = -_loop_lp(model, keep, comp, int(c), -r)
            positive[c] = gains[int(c)] > atol
    return positive, gains


def _check_loops(model: TabularModel, V: NDArray[np.float64], Q: NDArray[np.float64]) -> None:
    """Under γ = 1, raise :class:`ImproperPolicyError` where a loop of zero gain beats ``V``,
    the best terminating values.

    Such a loop uses only actions that are optimal for ``V`` (for a recurrent class ``C`` of
    gain 0, ``Σ_C π (V − q) = −g = 0`` with every term ``≥ 0``), and every end component of
    optimal actions has gain 0; staying in one forever from ``s`` is worth (Cesàro)
    ``V(s) − π·V``. So: the end components of the optimal actions, and in each the least
    ``π·V`` over the policies that keep to it — ``V`` itself where ``V`` is constant on the
    component (a reward-free loop), no need to look where ``V ≥ 0``, a linear program
    (:func:`_loop_lp`) otherwise. An error if it is below 0.
    """
    keep, comp = _end_components(model, optimal_actions(Q))
    looped = comp >= 0
    atol = TIE_ATOL * max(1.0, float(np.abs(V[looped]).max(initial=0.0)))
    if not (looped & (V + atol < 0)).any():
        return
    n = int(comp.max()) + 1
    lo, hi = np.full(n, np.inf), np.full(n, -np.inf)
    np.minimum.at(lo, comp[looped], V[looped])
    np.maximum.at(hi, comp[looped], V[looped])
    worst = np.where(hi - lo <= atol, lo, 0.0)  # least π·V where V is constant
    for c in np.flatnonzero((lo < -atol) & (hi - lo > atol)):
        worst[c] = _loop_lp(model, keep, comp, int(c), np.broadcast_to(V[:, None], Q.shape))
    bad = worst < -atol
    if bad.any():
        states = np.flatnonzero(looped & bad[np.maximum(comp, 0)])
        s = int(states[0])
        raise ImproperPolicyError(
            f"with gamma=1 the optimal values are attained only by never terminating from "
            f"state(s) {_shown(states)}: a policy can loop there forever with zero average "
            f"reward, which from state {s} is worth {V[s] - worst[comp[s]]:.6g}, more than "
            f"the best way out ({V[s]:.6g}). Use gamma < 1, or make every step cost something."
        )


def value_iteration(
    model: TabularModel,
    *,
    gamma: float,
    tol: float = DEFAULT_TOL,
    max_iterations: int = 100_000,
    V0: ArrayLike | None = None,
    exact: bool = True,
) -> Solution:
    """Optimal values by value iteration (Sutton & Barto, section 4.4).

    Synchronous sweeps ``v ← max_a [r + γ P v]`` from ``V0`` (zeros) until the largest change
    in a sweep is below ``tol``; for γ < 1 the iterate is then within ``tol·γ/(1-γ)`` of v*.
    ``iterations`` reports the sweeps done. ``tol`` (default :data:`DEFAULT_TOL` = 1e-10,
    always allowed) must be a finite number in ``(0, TOL_MAX_FRACTION · max |r(s, a)|]``
    (:data:`TOL_MAX_FRACTION` = 1e-3; the largest ``|r|`` over available actions of
    non-terminal states): a larger one could stop after the first sweep, and this bound
    keeps the guarantee within 0.1% of ``max |r|/(1-γ)``.

    With ``exact=True`` (the default) the greedy policy of the last iterate is then evaluated
    exactly; when one improvement step confirms it optimal (no action better by more than
    :data:`TIE_ATOL`), ``V`` and ``Q`` are its exact values, so ties between actions are
    decided on exact numbers rather than on an iterate that is off by up to
    ``tol·γ/(1-γ)``. ``exact=False`` returns the raw iterate.

    With γ = 1 the model's graph is checked first (see the module docstring): a state that
    cannot terminate, or a loop of positive average reward, is an error before any sweep.
    Where every loop costs something on every step, the iteration converges from any start
    to the unique fixed point. Where a loop of zero average reward exists, Bellman's
    equation has more solutions (on a free loop ``v = max(v, best exit)`` holds for every
    ``v`` above the exit's value; from zeros the iteration can settle on the loop's value or
    oscillate), so the sweeps start from ``min(V0, v_μ)`` instead, ``v_μ`` the exact values of
    a policy that terminates (:func:`_proper_policy`). From ``v_μ`` itself the iterates rise
    monotonically (``T v_μ ≥ v_μ``, ``T`` monotone); from ``min(V0, v_μ)`` they are squeezed
    between the iterates of an optimal proper policy's evaluation and ``T^k v_μ``, both of
    which converge to the best terminating values ``V̂ = T V̂`` (Bertsekas & Yu 2016,
    "Stochastic shortest path problems under weak conditions"), so the limit is ``V̂``. A
    loop that beats ``V̂`` is then the same :class:`ImproperPolicyError` as in
    :func:`policy_iteration`. Among tied optimal actions
    the returned policy is one that terminates (a reward-free loop can tie with the way out).

    Raises:
        ImproperPolicyError: γ = 1 and no finite optimum attained by terminating.
        UnboundedRewardError: γ = 1 and a loop of positive average reward.
        ConvergenceError: ``max_iterations`` sweeps without meeting ``tol``.
    """
    gamma = check_gamma(gamma)
    tol = _check_tolerance("tol", tol, model)
    max_iterations = check_int("max_iterations", max_iterations, low=1)
    V = _start_values(model, V0)
    loops = gamma == 1.0 and _check_undiscounted(model)
    if loops:
        np.minimum(V, _terminating_values(model), out=V)
    r = _masked_reward(model)
    V[model.terminal] = 0.0
    V_new = np.empty_like(V)
    sweep = _Sweeper(model, gamma, r)
    for k in range(1, max_iterations + 1):
        delta = sweep(V, V_new)
        V, V_new = V_new, V
        if delta < tol:
            Q = _backup(model, V, gamma, r)
            return _finish(model, Q, gamma, k, exact=exact, loops=loops)
    raise ConvergenceError(
        f"value iteration did not reach tol={tol} in max_iterations={max_iterations} sweeps "
        f"(last change {delta:.3g})"
    )


def _start_values(model: TabularModel, V0: ArrayLike | None) -> NDArray[np.float64]:
    """A fresh copy of ``V0`` (zeros if ``None``), checked to be ``(S,)`` and finite."""
    V = np.zeros(model.n_states) if V0 is None else np.array(V0, dtype=np.float64)
    if V.shape != (model.n_states,):
        raise ValueError(f"V0 must have shape ({model.n_states},), got {V.shape}")
    if not np.isfinite(V).all():
        raise ValueError("V0 must be finite")
    return V


def q_value_iteration(
    model: TabularModel,
    *,
    gamma: float,
    tol: float = DEFAULT_TOL,
    max_iterations: int = 100_000,
    raise_on_max: bool = True,
) -> Solution:
    """Q-value iteration ``Q ← r + γ P max_a' Q`` (Géron, chapter 18), on action values.

    Same fixed point as :func:`value_iteration`, with the same bound on ``tol``, the same
    graph checks and errors under γ = 1, and the same start: ``Q = 0``, except under γ = 1
    on a model with a loop of zero average reward, where it is ``q`` of a terminating
    policy's values (see :func:`value_iteration`). ``V`` and ``Q`` are the raw iterate (its
    ties are decided on it); the γ = 1 loop check uses the exact values of its greedy policy.

    With ``raise_on_max=False`` it stops quietly after ``max_iterations`` sweeps and returns
    the (possibly unconverged) iterate, which is how a fixed-iteration-count lecture example
    is reproduced; compare ``iterations`` with ``max_iterations`` to know whether the
    tolerance was met. That run always starts from ``Q = 0``, so that ``k`` sweeps give the
    best expected return of ``k`` steps (under γ = 1, that of an episode truncated after
    ``k`` steps: FrozenLake's 0.74 for 100), and an unconverged iterate gets no loop check.
    """
    gamma = check_gamma(gamma)
    tol = _check_tolerance("tol", tol, model)
    max_iterations = check_int("max_iterations", max_iterations, low=1)
    loops = gamma == 1.0 and _check_undiscounted(model)
    r = _masked_reward(model)
    available = np.isfinite(r)
    if loops and raise_on_max:
        Q = _backup(model, _terminating_values(model), gamma, r)
    else:
        Q = np.where(available, 0.0, -np.inf)
    for k in range(1, max_iterations + 1):
        Q_new = _backup(model, Q.max(axis=1), gamma, r)
        delta = np.max(np.abs(Q_new[available] - Q[available]))
        Q = Q_new
        if delta < tol:
            return _finish(model, Q, gamma, k, exact=False, loops=loops)
    if raise_on_max:
        raise ConvergenceError(
            f"Q-value iteration did not reach tol={tol} in max_iterations={max_iterations}"
            f" sweeps (last change {delta:.3g})"
        )
    return Solution(
        V=Q.max(axis=1), Q=Q, policy=greedy_policy(Q), iterations=max_iterations, gamma=gamma
    )


def _terminating_values(model: TabularModel) -> NDArray[np.float64]:
    """``v_μ`` under γ = 1 of the terminating policy :func:`_proper_policy`: a start below
    the best terminating values."""
    return policy_evaluation(model, _proper_policy(model), gamma=1.0)


def _terminating_greedy(
    model: TabularModel, Q: NDArray[np.float64], gamma: float
) -> NDArray[np.int64]:
    """The greedy policy (lowest index among ties); under γ = 1, in states where that policy
    would never terminate, a tied optimal action that does."""
    policy = greedy_policy(Q)
    if gamma < 1.0:
        return policy
    stuck = never_terminating(_chain(model, policy), model.terminal)
    if not stuck.size:
        return policy
    way_out = _proper_policy(model, optimal_actions(Q))
    policy[stuck] = way_out[stuck]
    still = never_terminating(_chain(model, policy), model.terminal)
    if still.size:
        shown = ", ".join(str(s) for s in still[:10])
        raise ImproperPolicyError(
            f"with gamma=1 the optimal values are attained only by never terminating from "
            f"state(s) {shown} (a loop without cost is as good as every way out). "
            "Use gamma < 1, or make every step cost something."
        )
    return policy


def _finish(
    model: TabularModel,
    Q: NDArray[np.float64],
    gamma: float,
    iterations: int,
    *,
    exact: bool,
    loops: bool,
) -> Solution:
    """The solution of a converged iterate ``Q``: with ``exact``, the exact values of its
    greedy policy when one improvement step confirms that policy optimal. The loop check
    (``loops``, γ = 1) is made on those exact values even when ``Q`` itself is returned: an
    iterate that is still rising slowly towards ``V̂`` can be off by more than
    :data:`TIE_ATOL`, and would hide the optimal actions of a loop."""
    V = Q.max(axis=1)
    V_check, Q_check = V, Q
    if exact or loops:
        policy = _terminating_greedy(model, Q, gamma)
        V_pi = policy_evaluation(model, policy, gamma=gamma)
        Q_pi = action_values(model, V_pi, gamma=gamma)
        if np.all(Q_pi.max(axis=1) <= V_pi + TIE_ATOL):  # no improving action: optimal
            V_check, Q_check = V_pi, Q_pi
            if exact:
                V, Q = V_pi, Q_pi
    if loops:
        _check_loops(model, V_check, Q_check)
    policy = _terminating_greedy(model, Q, gamma)
    return Solution(V=V, Q=Q, policy=policy, iterations=iterations, gamma=gamma)


def _start_policy(
    model: TabularModel, policy0: ArrayLike | None, gamma: float
) -> NDArray[np.int64]:
    """``policy0`` checked to be ``(S,)`` available actions, or else the first available
    action in each state (γ < 1) or a policy that terminates (γ = 1)."""
    if policy0 is None:
        if gamma == 1.0:
            return _proper_policy(model)
        return np.argmax(model.action_mask, axis=1).astype(np.int64)
    policy = np.asarray(policy0)
    if policy.shape != (model.n_states,) or not np.issubdtype(policy.dtype, np.integer):
        raise ValueError(
            f"policy0 must be ({model.n_states},) action indices, got shape "
            f"{policy.shape} of {policy.dtype}"
        )
    policy_matrix(model, policy)  # validates range and mask
    return policy.astype(np.int64)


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

    With γ = 1 the model's graph is checked first, once, as in :func:`value_iteration` (a
    state that cannot terminate, or a loop of positive average reward, is an error before
    the first evaluation). Then every policy it evaluates terminates (an improvement that
    closed a loop would give that loop positive gain), so it stops at the best terminating
    values ``V̂``; if a loop of zero average reward beats them, it raises the same
    :class:`ImproperPolicyError` as value iteration.

    Raises:
        ImproperPolicyError: γ = 1 and no finite optimum attained by terminating, or an
            improper ``policy0``.
        UnboundedRewardError: γ = 1 and a loop of positive average reward.
    """
    gamma = check_gamma(gamma)
    max_iterations = check_int("max_iterations", max_iterations, low=1)
    loops = gamma == 1.0 and _check_undiscounted(model)
    policy = _start_policy(model, policy0, gamma)
    rows = np.arange(model.n_states)
    for k in range(1, max_iterations + 1):
        try:
            V = policy_evaluation(model, policy, gamma=gamma)
        except ImproperPolicyError as exc:
            if k == 1 and policy0 is not None:
                raise ImproperPolicyError(f"policy0 cannot start policy iteration: {exc}") from None
            # not expected after the graph check (only from gains within the tolerance of 0)
            raise ImproperPolicyError(
                f"policy iteration improved its way to a policy that never terminates: {exc}"
            ) from None
        Q = action_values(model, V, gamma=gamma)
        keep = Q[rows, policy] >= Q.max(axis=1) - TIE_ATOL
        new = np.where(keep, policy, greedy_policy(Q))
        if np.array_equal(new, policy):
            if loops:
                _check_loops(model, V, Q)
            # report the same tie-break as value iteration; any tie is optimal
            policy = _terminating_greedy(model, Q, gamma)
            return Solution(V=V, Q=Q, policy=policy, iterations=k, gamma=gamma)
        policy = new
    raise ConvergenceError(f"policy iteration did not stabilise in {max_iterations} steps")

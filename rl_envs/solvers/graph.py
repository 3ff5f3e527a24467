"""The graph of a model: one breadth-first search, and what the solvers read off it.

A directed graph here is an ``(n, n)`` :data:`~rl_envs.model.Sparse` array whose stored
entries are its edges ``u -> v`` (their values are ignored). :func:`reached` and
:func:`depths` are the one search, from a set of seed nodes at once; on it:

- :func:`never_terminating`: the states from which a chain ``P_π`` never reaches a terminal
  state (the chain is absorbed from ``s`` with probability 1 iff every state it reaches from
  ``s`` can reach a terminal one, so: the states that cannot reach one);
- :func:`visited`: the states a chain visits with positive probability from its start;
- :func:`stuck_states`: the states from which no policy can reach a terminal state;
- :func:`proper_policy`: a deterministic policy that terminates from every state that can.

And the loops a policy can keep to forever under γ = 1: :func:`end_components`,
:func:`paying_short_cycles` and :func:`loop_lp` (the least average cost of staying in one).
These are building blocks of :mod:`rl_envs.solvers.tabular`, which decides what they mean
for a solve and raises its errors; none of them raises on a model's account.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph
from numpy.typing import NDArray

from rl_envs.model import Sparse, TabularModel

__all__ = [
    "action_graph",
    "chain_graph",
    "depths",
    "end_components",
    "loop_lp",
    "never_terminating",
    "paying_short_cycles",
    "proper_policy",
    "reached",
    "stuck_states",
    "visited",
]


# ---------------------------------------------------------------------------- the search
def _search(
    graph: Sparse, seeds: NDArray[np.intp], *, parents: bool
) -> tuple[NDArray[np.int32], NDArray[np.int32] | None]:
    """scipy's breadth-first search of ``graph`` plus a virtual node ``n`` with an edge to
    every seed, from that node (one search instead of one per seed): the nodes in the order
    reached (``n`` first) and, with ``parents``, each node's parent in the search tree."""
    n = graph.shape[0]
    ptr = np.append(graph.indptr, graph.indptr[-1] + seeds.size)
    indices = np.concatenate([graph.indices, seeds.astype(graph.indices.dtype, copy=False)])
    # float64 entries: the search takes them as they are (bool ones would be copied first)
    rooted = Sparse((np.ones(ptr[-1]), indices, ptr), shape=(n + 1, n + 1))
    found = scipy.sparse.csgraph.breadth_first_order(
        rooted, n, directed=True, return_predecessors=parents
    )
    return found if parents else (found, None)


def reached(graph: Sparse, seeds: NDArray[np.intp]) -> NDArray[np.bool_]:
    """``(n,)`` bool: the nodes of ``graph`` that some path leads to from a node of ``seeds``
    (the seeds included)."""
    n = graph.shape[0]
    seen = np.zeros(n + 1, bool)
    seen[_search(graph, seeds, parents=False)[0]] = True
    return seen[:n]


def depths(graph: Sparse, seeds: NDArray[np.intp]) -> NDArray[np.int64]:
    """``(n,)`` the fewest edges of a path from a node of ``seeds`` to each node (0 for the
    seeds), ``-1`` where no path leads.

    Read off the search tree: a node's depth is one more than its parent's, summed up the
    tree by pointer doubling (each round doubles the span every node has summed over), so
    ``log2`` of the greatest depth rounds of array operations."""
    n = graph.shape[0]
    order, parent = _search(graph, seeds, parents=True)
    below = order[1:]  # every node reached but the virtual root n
    up = np.full(n + 1, n, np.intp)  # a node's ancestor 2^k levels up (or the root)
    up[below] = parent[below]
    depth = np.zeros(n + 1, np.int64)  # the number of levels from a node to `up`
    depth[below] = 1
    while True:
        upper = up[up]
        if np.array_equal(upper, up):
            break
        depth += depth[up]
        up = upper
    return depth[:n] - 1  # the seeds are one level below the root; never reached: 0 - 1


# ---------------------------------------------------------------------------- graphs of a model
def chain_graph(P_pi: NDArray[np.float64] | Sparse, *, reverse: bool = False) -> Sparse:
    """The graph of a Markov chain ``P_π`` (dense or sparse ``(S, S)``): an edge ``s -> t``
    wherever ``P_π[s, t] > 0`` (``t -> s`` with ``reverse``)."""
    S = P_pi.shape[0]
    if isinstance(P_pi, np.ndarray):  # np.nonzero lists the entries row by row: CSR as it is
        rows, cols = (P_pi.T if reverse else P_pi).nonzero()  # entries >= 0: nonzero is > 0
        ptr = np.zeros(S + 1, np.int64)
        np.cumsum(np.bincount(rows, minlength=S), out=ptr[1:])
        return Sparse((np.ones(cols.size), cols, ptr), shape=(S, S))
    rows, cols = P_pi.nonzero()
    src, dst = (cols, rows) if reverse else (rows, cols)
    return Sparse((np.ones(src.size), (src, dst)), shape=(S, S))


def action_graph(
    model: TabularModel, allowed: NDArray[np.bool_], *, reverse: bool = False
) -> Sparse:
    """The graph of the moves ``s -> t`` with ``P[s, a, t] > 0`` for an ``allowed[s, a]``
    (``t -> s`` with ``reverse``), read off :meth:`~rl_envs.model.TabularModel.transitions`,
    which lists them state by state, so the forward graph needs no sort."""
    S, A = model.n_states, model.n_actions
    indptr, nxt, _, _ = model.transitions()
    if allowed.all():
        ptr, to = indptr[::A], nxt
    else:
        ok = np.repeat(allowed.ravel(), np.diff(indptr))
        ptr = np.zeros(S + 1, np.int64)
        # every pair has a successor, so no state's run of transitions is empty
        np.cumsum(np.add.reduceat(ok.astype(np.int64), indptr[:-1:A]), out=ptr[1:])
        to = nxt[ok]
    forward = Sparse((np.ones(to.size, bool), to, ptr), shape=(S, S))
    return Sparse(forward.T) if reverse else forward


# ---------------------------------------------------------------------------- what reaches what
def never_terminating(
    P_pi: NDArray[np.float64] | Sparse, terminal: NDArray[np.bool_]
) -> NDArray[np.intp]:
    """States from which the chain ``P_π`` never reaches a terminal state: those that cannot
    reach one (backwards from the terminal states)."""
    ok = reached(chain_graph(P_pi, reverse=True), np.flatnonzero(terminal))
    return np.flatnonzero(~ok)


def visited(P_pi: NDArray[np.float64] | Sparse, initial: NDArray[np.float64]) -> NDArray[np.bool_]:
    """``(S,)`` bool: the states the chain ``P_π`` visits with positive probability from the
    start distribution ``initial`` (the start states included)."""
    return reached(chain_graph(P_pi), np.flatnonzero(initial > 0))


def stuck_states(model: TabularModel) -> NDArray[np.intp]:
    """States from which no policy can reach a terminal state: backwards from the terminal
    states along the moves of the available actions."""
    back = action_graph(model, model.action_mask, reverse=True)
    return np.flatnonzero(~reached(back, np.flatnonzero(model.terminal)))


def proper_policy(
    model: TabularModel, allowed: NDArray[np.bool_] | None = None
) -> NDArray[np.int64]:
    """A deterministic policy that terminates from every state (exists unless stuck states).

    ``d(s)`` = fewest steps with which some policy can reach a terminal state with positive
    probability (:func:`depths` backwards from the terminal states); choosing in each state
    the lowest-index action that can move to a state with smaller ``d`` gives a policy under
    which a terminal state is reachable from everywhere. ``allowed`` (``(S, A)`` bool)
    restricts the actions further, e.g. to the optimal ones.
    """
    S, A = model.n_states, model.n_actions
    allowed = model.action_mask if allowed is None else allowed & model.action_mask
    indptr, nxt, _, _ = model.transitions()
    depth = depths(action_graph(model, allowed, reverse=True), np.flatnonzero(model.terminal))
    d = np.where(depth < 0, np.inf, depth)
    via = np.minimum.reduceat(d[nxt], indptr[:-1]).reshape(S, A)  # every row has an entry
    return np.argmin(np.where(allowed, via, np.inf), axis=1).astype(np.int64)


# ---------------------------------------------------------------------------- loops (γ = 1)
def end_components(
    model: TabularModel, allowed: NDArray[np.bool_]
) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
    """The maximal end components of the sub-model of the ``allowed`` ``(S, A)`` pairs.

    An end component is a set of non-terminal states with some of their actions that a
    policy can keep to forever: every action of it stays inside with probability 1, and every
    state of it reaches every other through its actions. Computed as in de Alfaro (1997):
    take the strongly connected components of the graph of the remaining pairs, drop every
    pair with a successor in another component, then every pair with a successor left
    without pairs, and repeat until nothing is dropped. The second kind of drop spreads
    backwards layer by layer from the states just left without pairs, touching only the
    transitions into them (a random walk between two exits peels one state per layer from
    each end), so all of it costs one pass over the transitions, plus one per component
    search.

    Returns ``(keep, comp)``: ``keep[s, a]`` whether ``(s, a)`` belongs to an end component,
    ``comp[s]`` the label of the component of ``s``, ``-1`` where ``s`` is in none.
    """
    S, A = model.n_states, model.n_actions
    indptr, nxt, _, _ = model.transitions()
    pair = np.repeat(np.arange(S * A), np.diff(indptr))  # the pair of every transition
    src = pair // A
    into = np.argsort(nxt, kind="stable")  # the transitions, grouped by successor
    into_ptr = np.zeros(S + 1, np.int64)
    np.cumsum(np.bincount(nxt, minlength=S), out=into_ptr[1:])
    keep = (allowed & ~model.terminal[:, None]).ravel()
    n_kept = np.bincount(np.flatnonzero(keep) // A, minlength=S)

    def drop(pairs: NDArray[np.int64]) -> None:
        while pairs.size:
            keep[pairs] = False
            states = pairs // A
            np.subtract.at(n_kept, states, 1)
            dead = np.unique(states[n_kept[states] == 0])
            # every transition into a state left without pairs: its pair goes next
            n_in = into_ptr[dead + 1] - into_ptr[dead]
            first = np.repeat(into_ptr[dead] - (np.cumsum(n_in) - n_in), n_in)
            hit = np.unique(pair[into[first + np.arange(int(n_in.sum()))]])
            pairs = hit[keep[hit]]

    drop(np.flatnonzero(keep & ~np.logical_and.reduceat((n_kept > 0)[nxt], indptr[:-1])))
    while True:
        e = keep[pair]
        graph = Sparse((np.ones(int(e.sum())), (src[e], nxt[e])), shape=(S, S))
        _, comp = scipy.sparse.csgraph.connected_components(
            graph, directed=True, connection="strong"
        )
        # every row has an entry; kept pairs never lead to a state without pairs
        inside = np.logical_and.reduceat(comp[nxt] == comp[src], indptr[:-1])
        leaving = np.flatnonzero(keep & ~inside)
        if not leaving.size:
            break
        drop(leaving)
    keep = keep.reshape(S, A)
    return keep, np.where(keep.any(axis=1), comp, -1).astype(np.int64)


def paying_short_cycles(
    model: TabularModel, keep: NDArray[np.bool_], atol: float
) -> NDArray[np.intp]:
    """States on a deterministic cycle of one or two kept pairs that pays more than ``atol``
    in total: a loop of positive gain found without a linear program (a room's paying cell
    next to a wall, or two paying cells side by side)."""
    S, A = model.n_states, model.n_actions
    indptr, nxt, _, _ = model.transitions()
    s, a = np.nonzero(keep & (np.diff(indptr) == 1).reshape(S, A))
    t, w = nxt[indptr[s * A + a]], model.reward[s, a]
    # the best reward of each deterministic move s -> t, then the best way straight back
    edge = s * S + t
    order = np.lexsort((-w, edge))
    edges, first = np.unique(edge[order], return_index=True)
    best = w[order][first]
    if not edges.size:
        return np.zeros(0, np.intp)
    back = np.searchsorted(edges, t * S + s).clip(max=edges.size - 1)
    two = (edges[back] == t * S + s) & (w + best[back] > atol)
    return np.unique(s[((s == t) & (w > atol)) | two])


def loop_lp(
    model: TabularModel,
    keep: NDArray[np.bool_],
    comp: NDArray[np.int64],
    label: int,
    cost: NDArray[np.float64],
) -> float:
    """``min Σ x(s, a) cost(s, a)`` over the stationary state-action frequencies ``x`` of the
    policies that keep to end component ``label`` (of :func:`end_components`): ``x ≥ 0`` on
    its pairs, ``Σ x = 1``, and in each of its states the frequency of leaving equals that of
    entering. The minimum is attained by a deterministic policy's recurrent class."""
    import scipy.optimize  # only models with loops of mixed rewards need it

    S, A = model.n_states, model.n_actions
    indptr, nxt, prob, _ = model.transitions()
    states = np.flatnonzero(comp == label)
    pairs = np.flatnonzero((keep & (comp == label)[:, None]).ravel())
    local = np.full(S, -1, np.int64)
    local[states] = np.arange(states.size)
    counts = indptr[pairs + 1] - indptr[pairs]
    col = np.repeat(np.arange(pairs.size), counts)
    entry = np.arange(int(counts.sum())) + np.repeat(
        indptr[pairs] - (np.cumsum(counts) - counts), counts
    )
    n, m = states.size, pairs.size
    rows = np.concatenate([local[pairs // A], local[nxt[entry]], np.full(m, n)])
    cols = np.concatenate([np.arange(m), col, np.arange(m)])
    vals = np.concatenate([np.ones(m), -prob[entry], np.ones(m)])
    A_eq = scipy.sparse.csr_array((vals, (rows, cols)), shape=(n + 1, m))
    b_eq = np.zeros(n + 1)
    b_eq[n] = 1.0
    res = scipy.optimize.linprog(
        cost.ravel()[pairs], A_eq=A_eq, b_eq=b_eq, bounds=(0, None), method="highs"
    )
    if res.status != 0:  # the program is feasible and bounded: a failure is the solver's
        raise RuntimeError(f"the end component's linear program failed: {res.message}")
    return float(res.fun)

"""The one core type: a finite MDP as arrays.

Every tabular environment in :mod:`rl_envs` is a thin sampler over a :class:`TabularModel`,
and every exact solver in :mod:`rl_envs.solvers` reads one. Letters used throughout:
``s`` state, ``a`` action, ``t`` successor state (s').
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse
from numpy.typing import ArrayLike, NDArray

from rl_envs.checks import check_real

#: Rows of ``P`` must sum to one within this tolerance.
ROW_SUM_ATOL = 1e-9
#: :meth:`TabularModel.from_transitions` builds a dense model when its ``P`` and ``R``
#: together take at most this many bytes (a 4-action room of up to 256 cells), and a
#: sparse one otherwise: a dense sweep costs S²·A, a sparse one the number of transitions.
DENSE_AUTO_BYTES = 4 * 2**20

Sparse = scipy.sparse.csr_array


def check_finite(name: str, value: float) -> float:
    """``value`` as a float, or a ValueError naming ``name`` if it is not a finite number
    (the one check of every constant a model or an env is built from; see
    :func:`rl_envs.checks.check_real`: strings and booleans are refused, not converted)."""
    return check_real(name, value)


def _readonly(x: ArrayLike, dtype: type) -> NDArray:
    arr = np.array(x, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


def _first(mask: NDArray[np.bool_]) -> tuple[int, ...]:
    return tuple(int(i) for i in np.argwhere(mask)[0])


def _pair(row: int, A: int) -> str:
    s, a = divmod(int(row), A)
    return f"{s}, {a}"


def _dense_pair(P_in: ArrayLike, R_in: ArrayLike) -> tuple[NDArray, NDArray, int, int]:
    """Validate and copy a dense ``(P, R)``; return them with ``S`` and ``A``."""
    if scipy.sparse.issparse(R_in):
        raise ValueError("R must be dense like P (or give both sparse), got a sparse R")
    P = _readonly(P_in, np.float64)
    if P.ndim != 3 or P.shape[0] != P.shape[2] or 0 in P.shape:
        raise ValueError(f"P must have shape (S, A, S) with S, A >= 1, got {P.shape}")
    S, A, _ = P.shape
    R = _readonly(R_in, np.float64)
    if R.shape != P.shape:
        raise ValueError(f"R must have the shape of P {P.shape}, got {R.shape}")
    if not np.isfinite(P).all():
        s, a, t = _first(~np.isfinite(P))
        raise ValueError(f"P[{s}, {a}, {t}] = {P[s, a, t]} is not finite")
    if (P < 0).any():
        s, a, t = _first(P < 0)
        raise ValueError(f"P[{s}, {a}, {t}] = {P[s, a, t]} is negative")
    row_sums = P.sum(axis=2)
    bad = np.abs(row_sums - 1.0) > ROW_SUM_ATOL
    if bad.any():
        s, a = _first(bad)
        raise ValueError(
            f"P[{s}, {a}] sums to {float(row_sums[s, a]):.12g}, not 1 (tolerance {ROW_SUM_ATOL})"
        )
    if not np.isfinite(R).all():
        s, a, t = _first(~np.isfinite(R))
        raise ValueError(f"R[{s}, {a}, {t}] = {R[s, a, t]} is not finite")
    return P, R, S, A


def _canonical(M: Any, name: str, shape: tuple[int, ...] | None = None) -> Sparse:
    M = Sparse(M, dtype=np.float64, copy=True)
    if shape is not None and M.shape != shape:
        raise ValueError(f"{name} must have the shape of P {shape}, got {M.shape}")
    M.sum_duplicates()  # sorted indices, one entry per (row, column)
    return M


def _has_repeats(M: Any) -> bool:
    """Whether a sparse matrix lists some (row, column) more than once."""
    if M.format == "csr" and M.has_canonical_format:
        return False
    coo = scipy.sparse.coo_array(M)
    keys = coo.row.astype(np.int64) * M.shape[1] + coo.col
    return np.unique(keys).size != keys.size


def _row_ids(M: Sparse) -> NDArray[np.int64]:
    return np.repeat(np.arange(M.shape[0], dtype=np.int64), np.diff(M.indptr))


def _on_pattern(P: Sparse, M: Sparse) -> NDArray[np.float64]:
    """The entries of ``M`` at the positions of ``P``'s entries (0 where ``M`` has none)."""
    cols = P.shape[1]
    want = _row_ids(P) * cols + P.indices
    have = _row_ids(M) * cols + M.indices  # sorted: both matrices are canonical
    out = np.zeros(want.size)
    if have.size:
        i = np.searchsorted(have, want).clip(max=have.size - 1)
        found = have[i] == want
        out[found] = M.data[i[found]]
    return out


def _sparse_pair(P_in: Any, R_in: Any) -> tuple[Sparse, Sparse, int, int]:
    """Validate and copy a sparse ``(P, R)`` of shape ``(S·A, S)``; ``R`` is stored on
    ``P``'s pattern (entries where ``P = 0`` do not matter and are dropped). Indices are
    int32 when they fit (half the memory traffic of a sweep)."""
    if not scipy.sparse.issparse(R_in):
        raise ValueError("R must be sparse like P, of shape (S*A, S); got a dense R")
    P = _canonical(P_in, "P")
    if P.ndim != 2 or 0 in P.shape or P.shape[0] % P.shape[1]:
        raise ValueError(f"a sparse P must have shape (S*A, S) with S, A >= 1, got {P.shape}")
    S = P.shape[1]
    A = P.shape[0] // S
    if _has_repeats(R_in):
        raise ValueError(
            "a sparse R repeats an (s·A + a, t) entry, and repeated rewards cannot be merged "
            "without their probabilities: use TabularModel.from_transitions, which averages "
            "them by probability"
        )
    R = _canonical(R_in, "R", P.shape)
    rows = _row_ids(P)
    for bad, what in ((~np.isfinite(P.data), "is not finite"), (P.data < 0, "is negative")):
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"P[{_pair(rows[i], A)}, {P.indices[i]}] = {P.data[i]} {what}")
    if not np.isfinite(R.data).all():
        i = int(np.flatnonzero(~np.isfinite(R.data))[0])
        raise ValueError(
            f"R[{_pair(_row_ids(R)[i], A)}, {R.indices[i]}] = {R.data[i]} is not finite"
        )
    same_pattern = np.array_equal(R.indptr, P.indptr) and np.array_equal(R.indices, P.indices)
    reward = R.data if same_pattern else _on_pattern(P, R)
    keep = P.data != 0.0
    data, indices, rows, reward = P.data[keep], P.indices[keep], rows[keep], reward[keep]
    sums = np.bincount(rows, weights=data, minlength=P.shape[0])
    bad = np.abs(sums - 1.0) > ROW_SUM_ATOL
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"P[{_pair(row, A)}] sums to {float(sums[row]):.12g}, not 1 (tolerance {ROW_SUM_ATOL})"
        )
    counts = np.bincount(rows, minlength=P.shape[0])
    small = max(P.shape[0], data.size) < 2**31 - 1
    idx_type = np.int32 if small else np.int64
    indptr = np.zeros(P.shape[0] + 1, idx_type)
    np.cumsum(counts, out=indptr[1:])
    indices = indices.astype(idx_type)
    P = Sparse((data, indices, indptr), shape=P.shape)
    R = Sparse((reward, indices, indptr), shape=P.shape)
    for arr in (P.data, P.indices, P.indptr, R.data):
        arr.setflags(write=False)
    return P, R, S, A


def _flat(P: Any, R: Any, S: int, A: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``(indptr, next_state, prob, reward)`` over rows ``s·A + a``, entries with ``P > 0``."""
    if scipy.sparse.issparse(P):
        out = (P.indptr.astype(np.int64), P.indices.astype(np.int64), P.data, R.data)
    else:
        P2 = P.reshape(S * A, S)
        rows, nxt = np.nonzero(P2)
        indptr = np.zeros(S * A + 1, np.int64)
        np.cumsum(np.bincount(rows, minlength=S * A), out=indptr[1:])
        out = (indptr, nxt.astype(np.int64), P2[rows, nxt], R.reshape(S * A, S)[rows, nxt])
    for arr in out:
        arr.setflags(write=False)
    return out


def _check_terminal_rows(flat: tuple, terminal: NDArray[np.bool_], A: int) -> None:
    """Every row of a terminal state must stay put with probability 1 and pay nothing."""
    indptr, nxt, prob, rew = flat
    rows = np.repeat(np.arange(indptr.size - 1), np.diff(indptr))
    s_of = rows // A
    stay = terminal[s_of] & (nxt == s_of)
    kept = np.bincount(rows[stay], weights=prob[stay], minlength=indptr.size - 1)
    term_rows = np.flatnonzero(np.repeat(terminal, A))
    leaks = term_rows[np.abs(kept[term_rows] - 1.0) > ROW_SUM_ATOL]
    if leaks.size:
        s, a = divmod(int(leaks[0]), A)
        raise ValueError(
            f"terminal state {s} must be absorbing: P[{s}, {a}, {s}] = {kept[leaks[0]]}, not 1"
        )
    paid = stay & (rew != 0.0)
    if paid.any():
        i = int(np.flatnonzero(paid)[0])
        s, a = divmod(int(rows[i]), A)
        raise ValueError(f"terminal state {s} must pay no reward: R[{s}, {a}, {s}] = {rew[i]}")


@dataclass(frozen=True)
class TabularModel:
    """Finite MDP with ``S`` states and ``A`` actions, stored dense or sparse.

    Attributes:
        P: transition probabilities. Dense: an ``(S, A, S)`` array, ``P[s, a]`` a
            distribution over ``t``. Sparse (for models whose rows have few successors): a
            ``scipy.sparse`` matrix of shape ``(S·A, S)`` whose row ``s·A + a`` is
            ``P[s, a]`` (stored as a read-only :class:`scipy.sparse.csr_array`).
        R: reward received on the transition ``s -a-> t``, in the layout of ``P`` (only its
            entries where ``P > 0`` matter; a sparse ``R`` is stored on ``P``'s pattern).
            Rewards are per transition because some models' rewards depend on the successor
            (the recycling robot's rescue); solvers use the expectation
            ``r(s, a) = sum_t P R``.
        terminal: ``(S,)`` bool; entering a terminal state ends the episode. A terminal state
            must be absorbing with zero reward (``P[s, a, s] == 1``, ``R[s, a, s] == 0``), so
            its value is 0 and ``P`` stays stochastic.
        initial: ``(S,)`` start-state distribution.
        action_mask: ``(S, A)`` bool; ``action_mask[s, a]`` is true when ``a`` belongs to the
            action set A(s). Solvers maximise only over available actions. ``P[s, a]`` must
            still be a distribution for unavailable actions: it is what an environment does
            when an agent that ignores the mask takes that action. Defaults to all true.
        state_names, action_names: optional labels used by renderers and the CLI.

    All arrays are copied and made read-only on construction; the model is validated and
    every error names the offending state and action. Solvers and environments never index
    ``P`` themselves: they go through :meth:`expect_next`, :meth:`policy_chain` and
    :meth:`transitions`, which is why a sparse model works wherever a dense one does.

    The discount ``gamma`` is part of the objective, not of the model: solvers take it as a
    keyword argument.
    """

    P: NDArray[np.float64] | Sparse
    R: NDArray[np.float64] | Sparse
    terminal: NDArray[np.bool_]
    initial: NDArray[np.float64]
    action_mask: NDArray[np.bool_] = field(default=None)  # type: ignore[assignment]
    state_names: tuple[str, ...] | None = None
    action_names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if scipy.sparse.issparse(self.P):
            P, R, S, A = _sparse_pair(self.P, self.R)
        else:
            P, R, S, A = _dense_pair(self.P, self.R)
        terminal = _readonly(self.terminal, np.bool_)
        if terminal.shape != (S,):
            raise ValueError(f"terminal must have shape ({S},), got {terminal.shape}")
        initial = _readonly(self.initial, np.float64)
        if initial.shape != (S,):
            raise ValueError(f"initial must have shape ({S},), got {initial.shape}")
        mask = np.ones((S, A), bool) if self.action_mask is None else self.action_mask
        if np.asarray(mask).dtype != np.bool_:
            raise ValueError(
                f"action_mask must be a boolean array, got dtype {np.asarray(mask).dtype}"
            )
        mask = _readonly(mask, np.bool_)
        if mask.shape != (S, A):
            raise ValueError(f"action_mask must have shape ({S}, {A}), got {mask.shape}")
        bad_start = ~np.isfinite(initial) | (initial < 0)
        if bad_start.any():
            s = int(np.flatnonzero(bad_start)[0])
            raise ValueError(f"initial[{s}] = {initial[s]} is not a probability")
        if abs(initial.sum() - 1.0) > ROW_SUM_ATOL:
            raise ValueError(f"initial sums to {float(initial.sum()):.12g}, not 1")
        empty = ~mask.any(axis=1) & ~terminal
        if empty.any():
            raise ValueError(f"action_mask leaves non-terminal state {_first(empty)[0]} no action")
        for name, labels, n in (
            ("state_names", self.state_names, S),
            ("action_names", self.action_names, A),
        ):
            if labels is not None and len(labels) != n:
                raise ValueError(f"{name} must have {n} entries, got {len(labels)}")
            if labels is not None:
                object.__setattr__(self, name, tuple(str(x) for x in labels))

        for name, value in (
            ("P", P),
            ("R", R),
            ("terminal", terminal),
            ("initial", initial),
            ("action_mask", mask),
        ):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_n_actions", A)
        flat = _flat(P, R, S, A)
        _check_terminal_rows(flat, terminal, A)
        object.__setattr__(self, "_flat", flat)
        indptr, _, prob, rew = flat
        reward = np.add.reduceat(prob * rew, indptr[:-1]).reshape(S, A)
        reward.setflags(write=False)
        object.__setattr__(self, "_reward", reward)

    # ------------------------------------------------------------------ properties
    @property
    def n_states(self) -> int:
        return self.P.shape[-1]

    @property
    def n_actions(self) -> int:
        return self._n_actions  # type: ignore[attr-defined]

    @property
    def is_sparse(self) -> bool:
        return scipy.sparse.issparse(self.P)

    @property
    def reward(self) -> NDArray[np.float64]:
        """``(S, A)`` expected immediate reward ``r(s, a) = sum_t P[s, a, t] R[s, a, t]``."""
        return self._reward  # type: ignore[attr-defined]

    @property
    def nnz(self) -> int:
        """Number of ``(s, a, t)`` with ``P[s, a, t] > 0``."""
        return int(self._flat[0][-1])  # type: ignore[attr-defined]

    # ------------------------------------------------------------------ the model's algebra
    def expect_next(self, V: ArrayLike) -> NDArray[np.float64]:
        """``(S, A)`` array ``Σ_t P[s, a, t] V[t]`` for ``V`` of shape ``(S,)``."""
        V = np.asarray(V, dtype=np.float64)
        if self.is_sparse:
            return (self.P @ V).reshape(self.n_states, self.n_actions)
        return self.P @ V

    def policy_chain(self, pi: ArrayLike) -> NDArray[np.float64] | Sparse:
        """The Markov chain ``P_π[s, t] = Σ_a π[s, a] P[s, a, t]`` of an ``(S, A)`` policy.

        Dense ``(S, S)`` for a dense model, a sparse ``csr_array`` for a sparse one (both
        support ``@``, ``.nonzero()`` and indexing by rows and columns).
        """
        pi = np.asarray(pi, dtype=np.float64)
        S, A = self.n_states, self.n_actions
        if pi.shape != (S, A):
            raise ValueError(f"pi must have shape ({S}, {A}), got {pi.shape}")
        if not self.is_sparse:
            return np.einsum("sat,sa->st", self.P, pi)
        choice = np.argmax(pi, axis=1)
        one_hot = (pi[np.arange(S), choice] == 1.0) & (np.count_nonzero(pi, axis=1) == 1)
        if np.all(one_hot | self.terminal):
            # deterministic (terminal rows are the same self-loop for every action): a row
            # selection, far cheaper than the weighted sum
            return Sparse(self.P[np.arange(S) * A + choice])
        weights = Sparse(
            (pi.ravel(), (np.repeat(np.arange(S), A), np.arange(S * A))), shape=(S, S * A)
        )
        chain = Sparse(weights @ self.P)
        chain.eliminate_zeros()
        return chain

    def transitions(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray, NDArray]:
        """The successors of every pair as read-only CSR arrays over rows ``s·A + a``:
        ``(indptr, next_state, prob, reward)``, only entries with ``P > 0``, ascending
        ``next_state`` within a row. Row ``s·A + a`` is
        ``slice(indptr[s·A + a], indptr[s·A + a + 1])``."""
        return self._flat  # type: ignore[attr-defined]

    def successors(
        self, s: int, a: int
    ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
        """``(next_states, probs, rewards)`` of the pair ``(s, a)``, where ``P > 0``."""
        if not (0 <= s < self.n_states and 0 <= a < self.n_actions):
            raise ValueError(
                f"(s, a) must be in 0..{self.n_states - 1} x 0..{self.n_actions - 1}, "
                f"got ({s}, {a})"
            )
        indptr, nxt, prob, rew = self._flat  # type: ignore[attr-defined]
        row = slice(indptr[s * self.n_actions + a], indptr[s * self.n_actions + a + 1])
        return nxt[row], prob[row], rew[row]

    def to_sparse(self) -> TabularModel:
        """The same model with a sparse ``P`` and ``R`` (``self`` if already sparse)."""
        if self.is_sparse:
            return self
        S, A = self.n_states, self.n_actions
        indptr, nxt, prob, rew = self._flat  # type: ignore[attr-defined]
        shape = (S * A, S)
        return dataclasses.replace(
            self,
            P=Sparse((prob, nxt, indptr), shape=shape),
            R=Sparse((rew, nxt, indptr), shape=shape),
        )

    def to_dense(self) -> TabularModel:
        """The same model with dense ``(S, A, S)`` arrays (``self`` if already dense)."""
        if not self.is_sparse:
            return self
        S, A = self.n_states, self.n_actions
        return dataclasses.replace(
            self, P=self.P.toarray().reshape(S, A, S), R=self.R.toarray().reshape(S, A, S)
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TabularModel):
            return NotImplemented
        if self.is_sparse != other.is_sparse or self.P.shape != other.P.shape:
            return False
        if self.is_sparse:
            same = all(
                np.array_equal(x, y)
                for x, y in zip(self.transitions(), other.transitions(), strict=True)
            )
        else:
            same = np.array_equal(self.P, other.P) and np.array_equal(self.R, other.R)
        return (
            same
            and np.array_equal(self.terminal, other.terminal)
            and np.array_equal(self.initial, other.initial)
            and np.array_equal(self.action_mask, other.action_mask)
        )

    __hash__ = None  # type: ignore[assignment]

    def __reduce__(self) -> tuple:
        # rebuild through __init__ so an unpickled model is validated and read-only again
        return (
            self.__class__,
            (
                self.P,
                self.R,
                self.terminal,
                self.initial,
                self.action_mask,
                self.state_names,
                self.action_names,
            ),
        )

    def __repr__(self) -> str:
        masked = int((~self.action_mask).sum())
        kind = f", sparse nnz={self.nnz}" if self.is_sparse else ""
        return (
            f"TabularModel(S={self.n_states}, A={self.n_actions}, "
            f"terminal={int(self.terminal.sum())}, masked_pairs={masked}{kind})"
        )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_transitions(
        cls,
        n_states: int,
        n_actions: int,
        s: ArrayLike,
        a: ArrayLike,
        t: ArrayLike,
        prob: ArrayLike,
        reward: ArrayLike,
        *,
        terminal: ArrayLike,
        initial: ArrayLike,
        action_mask: ArrayLike | None = None,
        state_names: tuple[str, ...] | None = None,
        action_names: tuple[str, ...] | None = None,
        sparse: bool | None = None,
    ) -> TabularModel:
        """Build a model from a list of transitions ``(s[i], a[i], t[i], prob[i], reward[i])``.

        Repeated ``(s, a, t)`` entries are merged: probabilities add and rewards are averaged
        by probability. ``sparse=None`` chooses dense storage when ``P`` and ``R`` take at
        most :data:`DENSE_AUTO_BYTES` together, sparse otherwise. This is how models too large
        for ``(S, A, S)`` arrays are built, without a Python loop per transition.
        """
        S, A = int(n_states), int(n_actions)
        if S < 1 or A < 1:
            raise ValueError(f"n_states and n_actions must be >= 1, got {S} and {A}")
        cols = [np.asarray(x).ravel() for x in (s, a, t, prob, reward)]
        if len({c.size for c in cols}) != 1:
            sizes = [c.size for c in cols]
            raise ValueError(f"s, a, t, prob, reward must have equal lengths, got {sizes}")
        if cols[0].size == 0:
            raise ValueError("s, a, t, prob, reward are empty: a model needs its transitions")
        for name, c in zip(("s", "a", "t"), cols[:3], strict=True):
            if c.dtype.kind not in "iu":
                raise ValueError(f"{name} must hold integer indices, got dtype {c.dtype}")
        s_, a_, t_ = (c.astype(np.int64) for c in cols[:3])
        p_, r_ = (c.astype(np.float64) for c in cols[3:])
        for name, idx, n in (("s", s_, S), ("a", a_, A), ("t", t_, S)):
            bad = (idx < 0) | (idx >= n)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise ValueError(f"{name}[{i}] = {idx[i]} is not in 0..{n - 1}")
        neg = ~(p_ >= 0)
        if neg.any():
            i = int(np.flatnonzero(neg)[0])
            raise ValueError(f"prob[{i}] = {p_[i]} is not a probability")
        shape = (S * A, S)
        # one stable sort by (row, successor); repeats are merged by summing over runs
        key = (s_ * A + a_) * S + t_
        order = np.argsort(key, kind="stable")
        key = key[order]
        first = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        prob_sum = np.add.reduceat(p_[order], first)
        mass = np.add.reduceat((p_ * r_)[order], first)
        key, keep = key[first], prob_sum > 0
        key, prob_sum, mass = key[keep], prob_sum[keep], mass[keep]
        counts = np.bincount(key // S, minlength=S * A)
        indptr = np.zeros(S * A + 1, np.int64)
        np.cumsum(counts, out=indptr[1:])
        P = Sparse((prob_sum, key % S, indptr), shape=shape)
        R = Sparse((mass / prob_sum, key % S, indptr), shape=shape)
        if sparse is None:
            sparse = 2 * S * A * S * 8 > DENSE_AUTO_BYTES
        if not sparse:
            P = P.toarray().reshape(S, A, S)
            R = R.toarray().reshape(S, A, S)
        return cls(
            P=P,
            R=R,
            terminal=terminal,
            initial=initial,
            action_mask=action_mask,
            state_names=state_names,
            action_names=action_names,
        )

    @classmethod
    def from_toy_text(cls, env: Any) -> TabularModel:
        """Build the exact model of a gymnasium toy_text env from its ``P`` dictionary.

        ``env`` is an environment (wrapped or not) whose unwrapped instance has gymnasium's
        ``P[s][a] = [(prob, next_state, reward, terminated), ...]`` table, as
        ``FrozenLake-v1``, ``CliffWalking-v1`` and ``Taxi-v3`` do. Duplicate entries for the
        same successor (FrozenLake lists a slip into a wall once per direction) are merged:
        their probabilities add, and their rewards are averaged by probability.

        A successor is terminal when the table says ``terminated`` for it; such states get
        the absorbing zero-reward rows this model requires, whatever the table lists for
        them (gymnasium's tables let a hole keep "transitioning" to itself). Taxi's table also
        lets a "delivered" state be entered by a move, without terminating, from states
        after delivery that no episode reaches; in this model that entry terminates too, so
        only those unreachable states' values differ from a per-transition reading. The
        start distribution is ``env.unwrapped.initial_state_distrib`` when present.
        """
        base = getattr(env, "unwrapped", env)
        table: Mapping[int, Mapping[int, list]] = getattr(base, "P", None)  # type: ignore[assignment]
        if not isinstance(table, Mapping):
            raise TypeError(
                f"env must be a gymnasium toy_text env with a dict P[s][a]; got {type(base)!r}"
            )
        S = base.observation_space.n
        A = base.action_space.n
        entries = [
            (s, a, float(p), int(t), float(r), bool(done))
            for s, row in table.items()
            for a, outcomes in row.items()
            for p, t, r, done in outcomes
        ]
        s_, a_, p_, t_, r_, d_ = (np.array(col) for col in zip(*entries, strict=True))
        P = np.zeros((S, A, S))
        mass = np.zeros((S, A, S))
        np.add.at(P, (s_, a_, t_), p_)
        np.add.at(mass, (s_, a_, t_), p_ * r_)
        R = np.divide(mass, P, out=np.zeros_like(P), where=P > 0)
        terminal = np.zeros(S, bool)
        terminal[t_[d_ & (p_ > 0)]] = True
        # the tables also describe moves out of terminal cells, which no episode reaches
        P[terminal] = 0.0
        P[terminal, :, terminal] = 1.0
        R[terminal] = 0.0
        initial = getattr(base, "initial_state_distrib", None)
        if initial is None:
            initial = np.full(S, 1.0 / S)
        return cls(P=P, R=R, terminal=terminal, initial=initial)

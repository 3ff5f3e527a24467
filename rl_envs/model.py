"""The one core type: a finite MDP as arrays.

Every tabular environment in :mod:`rl_envs` is a thin sampler over a :class:`TabularModel`,
and every exact solver in :mod:`rl_envs.solvers` reads one. Letters used throughout:
``s`` state, ``a`` action, ``t`` successor state (s').
"""

from __future__ import annotations

import dataclasses
import gc
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar

import numpy as np
import scipy.sparse
from numpy.typing import ArrayLike, NDArray

from rl_envs.checks import check_choice, check_int, check_real, check_size

#: Rows of ``P`` must sum to one within this tolerance.
ROW_SUM_ATOL = 1e-9
#: :meth:`TabularModel.from_transitions` builds a dense model when its ``P`` and ``R``
#: together take at most this many bytes (a 4-action room of up to 256 cells), and a
#: sparse one otherwise: a dense sweep costs S²·A, a sparse one the number of transitions.
DENSE_AUTO_BYTES = 4 * 2**20
#: :meth:`TabularModel.to_toy_text` refuses, before building anything, a table it estimates
#: to take more than this many bytes of Python objects (:func:`toy_text_bytes`; 2 GiB: the
#: table of a 10^6-cell room, 4·10^6 transitions, takes about 1 GiB and is built).
MAX_TOY_TEXT_BYTES = 2 * 2**30
#: :meth:`TabularModel.from_toy_text` refuses to build dense ``(S, A, S)`` arrays ``P`` and
#: ``R`` larger than this together (1 GiB); ``sparse=True`` builds such a table sparse.
MAX_DENSE_BYTES = 2**30

Sparse = scipy.sparse.csr_array
_T = TypeVar("_T")
#: What a model keeps besides its fields (names :meth:`TabularModel.derived` may not take).
_OWN_ATTRIBUTES = frozenset({"_n_actions", "_flat", "_reward"})


class ReadOnlyArray(np.ndarray):
    """A NumPy array that cannot be changed: what every array of a :class:`TabularModel`
    (and of a solver's result) is.

    Its memory is an immutable ``bytes`` object, so neither item assignment, in-place
    arithmetic, ``out=`` nor ``setflags(write=True)`` (on the array or on any of its
    ``base`` arrays) can write it; and its attributes (``shape``, ``dtype``, ...) cannot
    be reassigned. Views of it (slices, ``reshape``, ``.T``) are read-only arrays too.
    Arithmetic, reductions, ``@``, fancy indexing (``arr[[0, 2]]``), :meth:`copy` and
    pickling return ordinary, writable :class:`numpy.ndarray` results (a few methods that
    make new memory, e.g. ``astype``, ``argsort``, ``take``, ``flatten``, return it under this
    class's name: such a result is writable, not locked, and behaves as an ordinary array).
    ``np.asarray(arr)``
    is a plain read-only view (its memory as locked as ``arr``'s, and free of this class's
    Python-level indexing overhead, about 1 µs, in a hot loop). Make one with
    :func:`readonly`.
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if not self.flags.writeable:  # (a writable copy made by a numpy function is free)
            raise AttributeError(f"a read-only model array's {name!r} cannot be set")
        super().__setattr__(name, value)

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"a read-only model array's {name!r} cannot be deleted")

    def __array_wrap__(self, arr: Any, context: Any = None, return_scalar: bool = False) -> Any:
        arr = arr.view(np.ndarray)
        return arr[()] if return_scalar else arr

    def __getitem__(self, key: Any) -> Any:
        out = super().__getitem__(key)
        # a fancy-indexed copy is new, writable memory: an ordinary array
        if type(out) is ReadOnlyArray and out.flags.writeable:
            return out.view(np.ndarray)
        return out

    def copy(self, order: Literal["C", "F", "A", "K"] = "C") -> NDArray:  # type: ignore[override]
        return np.array(self, order=order, copy=True)

    def __copy__(self) -> NDArray:
        return self.copy()

    def __deepcopy__(self, memo: Any) -> NDArray:
        return self.copy()

    def __reduce__(self) -> Any:
        return self.view(np.ndarray).__reduce__()  # unpickles as an ordinary array


def _is_readonly(arr: Any) -> bool:
    """Whether ``arr`` is a :class:`ReadOnlyArray` (its memory an immutable ``bytes``)."""
    if not isinstance(arr, ReadOnlyArray):
        return False
    base = arr
    while isinstance(base, np.ndarray):
        base = base.base
    return isinstance(base, bytes)


def readonly(x: ArrayLike, dtype: Any = None) -> ReadOnlyArray:
    """``x`` as a :class:`ReadOnlyArray` of ``dtype``: ``x`` itself when it already is one
    (it cannot change, so it is shared), else a copy whose memory is an immutable ``bytes``
    object (one copy: the finished array takes no more memory than ``x``)."""
    if _is_readonly(x) and (dtype is None or x.dtype == dtype):  # type: ignore[union-attr]
        return x  # type: ignore[return-value]
    arr = np.asarray(x, dtype=dtype)
    if arr.dtype.hasobject:
        raise ValueError(f"a model array must hold numbers, got dtype {arr.dtype}")
    flat = np.frombuffer(arr.tobytes(), dtype=arr.dtype)
    return flat.reshape(arr.shape).view(ReadOnlyArray)


def _check_canonical(indices: NDArray, indptr: NDArray) -> None:
    """Refuse CSR parts whose column indices are not strictly increasing within each row
    (what a matrix that claims sorted, duplicate-free rows must have: one O(nnz) pass)."""
    if indptr.ndim != 1 or indptr.size < 1 or indptr[0] != 0 or indptr[-1] != indices.size:
        raise ValueError("indptr must start at 0 and end at len(indices)")
    if np.any(np.diff(indptr) < 0):
        raise ValueError("indptr must be non-decreasing")
    step = np.diff(indices)
    new_row = np.zeros(step.size, dtype=bool)
    starts = indptr[1:-1]
    new_row[starts[(starts > 0) & (starts < indices.size)] - 1] = True
    bad = np.flatnonzero((step <= 0) & ~new_row)
    if bad.size:
        row = int(np.searchsorted(indptr, bad[0] + 1, side="right")) - 1
        raise ValueError(
            f"CSR parts must have strictly increasing column indices in every row (sorted, no "
            f"duplicates); row {row} has {indices[indptr[row] : indptr[row + 1]].tolist()[:10]}"
        )


class ReadOnlyCSR(scipy.sparse.csr_array):
    """A :class:`scipy.sparse.csr_array` whose parts cannot be changed: the sparse ``P`` and
    ``R`` of a :class:`TabularModel`.

    ``data``, ``indices`` and ``indptr`` are :class:`ReadOnlyArray`, and no attribute
    (``data``, ``indices``, ``indptr``, ``_shape``, ...) can be reassigned or deleted, so
    neither in-place arithmetic (``P *= 2``) nor ``P[s, t] = x`` nor ``P.data = ...`` gets
    through. Reading works as on any ``csr_array`` (``P @ V``, slicing, ``.T``,
    ``.tocsc()``, ``.toarray()``), and every operation that builds a new matrix returns an
    ordinary ``csr_array``. ``.tocsr()`` returns the matrix itself, and ``.copy()`` and
    pickling give ordinary, writable ``csr_array`` copies.
    """

    def __new__(cls, *args: Any, **kwargs: Any) -> Any:
        # scipy builds the results of operations with ``self.__class__(...)``: plain ones
        return scipy.sparse.csr_array(*args, **kwargs)

    @classmethod
    def freeze(
        cls, data: ArrayLike, indices: ArrayLike, indptr: ArrayLike, shape: tuple[int, int]
    ) -> ReadOnlyCSR:
        """The matrix of canonical CSR parts (sorted, unique column indices in every row),
        each made a :class:`ReadOnlyArray` (shared when it already is one)."""
        obj = scipy.sparse.csr_array.__new__(cls)
        parts = (readonly(data), readonly(indices), readonly(indptr))
        _check_canonical(np.asarray(parts[1]), np.asarray(parts[2]))
        scipy.sparse.csr_array.__init__(obj, parts, shape=shape, copy=False)
        for name, part in zip(("data", "indices", "indptr"), parts, strict=True):
            now = getattr(obj, name)
            if now is part:
                continue
            same = (
                now.dtype == part.dtype
                and now.shape == part.shape
                and now.__array_interface__["data"][0] == part.__array_interface__["data"][0]
            )
            # scipy keeps a plain view of the part (np.asarray), or converted it: a copy
            object.__setattr__(obj, name, part if same else readonly(now))
        object.__setattr__(obj, "_has_sorted_indices", True)
        object.__setattr__(obj, "_has_canonical_format", True)
        object.__setattr__(obj, "_locked", True)
        return obj

    def __setattr__(self, name: str, value: Any) -> None:
        if self.__dict__.get("_locked"):
            raise AttributeError(f"a model's sparse matrix is read-only: {name!r} cannot be set")
        super().__setattr__(name, value)

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"a model's sparse matrix is read-only: {name!r} cannot be deleted")

    def __reduce__(self) -> Any:
        return (
            _csr,
            (np.asarray(self.data), np.asarray(self.indices), np.asarray(self.indptr), self.shape),
        )


def _csr(data: NDArray, indices: NDArray, indptr: NDArray, shape: tuple[int, int]) -> Sparse:
    return Sparse((data, indices, indptr), shape=shape)


def check_finite(name: str, value: float) -> float:
    """``value`` as a float, or a ValueError naming ``name`` if it is not a finite number
    (the one check of every constant a model or an env is built from; see
    :func:`rl_envs.checks.check_real`: strings and booleans are refused, not converted)."""
    return check_real(name, value)


def _readonly(x: ArrayLike, dtype: type) -> ReadOnlyArray:
    return readonly(x, dtype)


def _terminal_mask(terminal: ArrayLike, S: int) -> NDArray[np.bool_]:
    mask = np.asarray(terminal, dtype=np.bool_)
    if mask.shape != (S,):
        raise ValueError(f"terminal must have shape ({S},), got {mask.shape}")
    return mask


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
    """``M`` as a canonical float ``csr_array``: a model's own :class:`ReadOnlyCSR` is shared
    (it cannot change), anything else copied."""
    if not isinstance(M, ReadOnlyCSR) or M.dtype != np.float64:
        M = Sparse(M, dtype=np.float64, copy=True)
        M.sum_duplicates()  # sorted indices, one entry per (row, column)
    if shape is not None and M.shape != shape:
        raise ValueError(f"{name} must have the shape of P {shape}, got {M.shape}")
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


def _row_of(indptr: NDArray, i: int) -> int:
    """The row of a CSR matrix that holds entry ``i``."""
    return int(np.searchsorted(indptr, i, side="right")) - 1


def _row_sums(data: NDArray, indptr: NDArray) -> NDArray[np.float64]:
    """``Σ`` of every CSR row's entries, in order (0 for an empty row); no per-entry array."""
    sums = np.zeros(indptr.size - 1)
    full = np.flatnonzero(indptr[1:] > indptr[:-1])
    if full.size:
        sums[full] = np.add.reduceat(data, indptr[full])
    return sums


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


def _sparse_pair(P_in: Any, R_in: Any) -> tuple[ReadOnlyCSR, ReadOnlyCSR, int, int]:
    """Validate and copy a sparse ``(P, R)`` of shape ``(S·A, S)``; ``R`` is stored on
    ``P``'s pattern (entries where ``P = 0`` do not matter and are dropped). Indices are
    int32 when they fit (half the memory traffic of a sweep). A :class:`ReadOnlyCSR` is
    validated like any input but shared, not copied; no temporary holds one number per
    entry beyond a boolean."""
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
    for bad, what in ((~np.isfinite(P.data), "is not finite"), (P.data < 0, "is negative")):
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            row = _row_of(P.indptr, i)
            raise ValueError(f"P[{_pair(row, A)}, {P.indices[i]}] = {P.data[i]} {what}")
    if not np.isfinite(R.data).all():
        i = int(np.flatnonzero(~np.isfinite(R.data))[0])
        raise ValueError(
            f"R[{_pair(_row_of(R.indptr, i), A)}, {R.indices[i]}] = {R.data[i]} is not finite"
        )
    same_pattern = (R.indices is P.indices and R.indptr is P.indptr) or (
        np.array_equal(R.indptr, P.indptr) and np.array_equal(R.indices, P.indices)
    )
    reward = R.data if same_pattern else _on_pattern(P, R)
    data, indices, indptr = P.data, P.indices, P.indptr
    zero = data == 0.0
    if zero.any():
        keep = ~zero
        ends = np.r_[0, np.cumsum(keep)]
        data, indices, reward, indptr = data[keep], indices[keep], reward[keep], ends[indptr]
    del zero
    sums = _row_sums(data, indptr)
    bad = np.abs(sums - 1.0) > ROW_SUM_ATOL
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"P[{_pair(row, A)}] sums to {float(sums[row]):.12g}, not 1 (tolerance {ROW_SUM_ATOL})"
        )
    del sums, bad
    small = max(P.shape[0], data.size) < 2**31 - 1
    idx_type = np.int32 if small else np.int64
    indices = readonly(indices, idx_type)
    indptr = readonly(indptr, idx_type)
    return (
        ReadOnlyCSR.freeze(data, indices, indptr, P.shape),
        ReadOnlyCSR.freeze(reward, indices, indptr, P.shape),
        S,
        A,
    )


def _flat(P: Any, R: Any, S: int, A: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``(indptr, next_state, prob, reward)`` over rows ``s·A + a``, entries with ``P > 0``."""
    if scipy.sparse.issparse(P):
        return (readonly(P.indptr, np.int64), readonly(P.indices, np.int64), P.data, R.data)
    P2 = P.reshape(S * A, S)
    rows, nxt = np.nonzero(P2)
    indptr = np.zeros(S * A + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=S * A), out=indptr[1:])
    out = (indptr, nxt.astype(np.int64), P2[rows, nxt], R.reshape(S * A, S)[rows, nxt])
    return tuple(readonly(x) for x in out)  # type: ignore[return-value]


def _check_terminal_rows(flat: tuple, terminal: NDArray[np.bool_], A: int) -> None:
    """Every row of a terminal state must stay put with probability 1 and pay nothing.
    Only the terminal rows' entries are read."""
    indptr, nxt, prob, rew = flat
    term_rows = np.flatnonzero(np.repeat(terminal, A))
    if not term_rows.size:
        return
    counts = indptr[term_rows + 1] - indptr[term_rows]
    local = np.repeat(np.arange(term_rows.size), counts)
    entry = indptr[term_rows][local] + (np.arange(local.size) - np.r_[0, np.cumsum(counts)][local])
    s_of = term_rows[local] // A
    stay = nxt[entry] == s_of
    kept = np.bincount(local[stay], weights=prob[entry][stay], minlength=term_rows.size)
    leaks = np.flatnonzero(np.abs(kept - 1.0) > ROW_SUM_ATOL)
    if leaks.size:
        s, a = divmod(int(term_rows[leaks[0]]), A)
        raise ValueError(
            f"terminal state {s} must be absorbing: P[{s}, {a}, {s}] = {kept[leaks[0]]}, not 1"
        )
    paid = stay & (rew[entry] != 0.0)
    if paid.any():
        i = int(np.flatnonzero(paid)[0])
        s, a = divmod(int(term_rows[local[i]]), A)
        raise ValueError(
            f"terminal state {s} must pay no reward: R[{s}, {a}, {s}] = {rew[entry[i]]}"
        )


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
        initial: ``(S,)`` start-state distribution, zero on terminal states (an episode
            cannot start where it has already ended).
        action_mask: ``(S, A)`` bool; ``action_mask[s, a]`` is true when ``a`` belongs to the
            action set A(s). Solvers maximise only over available actions. ``P[s, a]`` must
            still be a distribution for unavailable actions: it is what an environment does
            when an agent that ignores the mask takes that action. Defaults to all true.
        state_names, action_names: optional labels used by renderers and the CLI.

    The model cannot be changed: every array is copied into immutable memory on
    construction (a :class:`ReadOnlyArray`; a sparse ``P`` and ``R`` are
    :class:`ReadOnlyCSR`), and arrays that already are read-only model arrays (another
    model's, or those :meth:`from_transitions` builds) are shared instead of copied, so no
    model holds two copies of anything. The model is validated and every error names the
    offending state and action; ``initial`` may put probability only on non-terminal
    states. Solvers and environments never index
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
        on_end = np.flatnonzero(terminal & (initial > 0))
        if on_end.size:
            shown = ", ".join(str(s) for s in on_end[:10]) + (", ..." if on_end.size > 10 else "")
            raise ValueError(
                f"initial puts probability on terminal state(s) {shown} (initial[{on_end[0]}] = "
                f"{initial[on_end[0]]}): an episode cannot start where it has already ended; "
                "give start probability only to non-terminal states"
            )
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
        reward = readonly(np.add.reduceat(prob * rew, indptr[:-1]).reshape(S, A))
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
        return np.asarray(self.P) @ V  # a plain view: no ReadOnlyArray wrapping in a hot loop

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
            return np.einsum("sat,sa->st", np.asarray(self.P), pi)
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

    def derived(self, name: str, build: Callable[[TabularModel], _T]) -> _T:
        """``build(self)``, computed on the first call for ``name`` and then kept with the model.

        How the layers above cache what they derive from a model (the env layer's
        :class:`~rl_envs.envs.sampling.SamplingTables`) without anyone else writing into it:
        the model cannot change, so what is derived from it never goes stale. The value is
        no part of the model's value: equality ignores it, and pickling and
        ``dataclasses.replace`` do not carry it (the new model derives its own). ``name``
        must start with ``_`` and must not be one of the model's own attributes.
        """
        if not name.startswith("_") or name in _OWN_ATTRIBUTES:
            raise ValueError(
                f"name must start with '_' and not be one of {sorted(_OWN_ATTRIBUTES)} (the "
                f"model's own), got {name!r}"
            )
        try:
            return self.__dict__[name]
        except KeyError:  # two threads may both build: the first to store it wins
            return self.__dict__.setdefault(name, build(self))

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

    # ------------------------------------------------------------------ other libraries' forms
    def to_toy_text(
        self, *, max_bytes: int | None = MAX_TOY_TEXT_BYTES
    ) -> dict[int, dict[int, list[tuple[float, int, float, bool]]]]:
        """The model as gymnasium toy_text's ``P`` table, the inverse of :meth:`from_toy_text`:
        ``P[s][a] = [(prob, next_state, reward, terminated), ...]``.

        A row lists the successors with ``P[s, a, t] > 0`` in ascending ``t``, with
        ``reward = R[s, a, t]`` and ``terminated = terminal[t]``. A terminal state's rows are
        gymnasium's absorbing ``[(1.0, s, 0.0, True)]``. Every entry is a plain Python
        ``float``, ``int`` or ``bool`` (``json.dumps`` writes the table as it is; a JSON
        object's keys become strings). Toy_text tables have no action masks: an action
        outside ``action_mask[s]`` gets its row all the same, which is what the env does
        when an agent takes it (so a planner over the table, such as bettermdptools'
        ``Planner(P)``, maximises over every action, and its values can differ from the
        solvers' where an unavailable action pays more than the available ones).

        The table takes about :func:`toy_text_bytes` of memory (equal probabilities and
        rewards share one ``float`` object); above ``max_bytes`` (default
        :data:`MAX_TOY_TEXT_BYTES`; ``None``: no bound) it is refused before anything is
        built. A sparse model is read row by row from its CSR arrays, never densified.
        """
        S, A = self.n_states, self.n_actions
        check_size(
            f"the toy_text table of {S:,} states, {A} actions and {self.nnz:,} transitions",
            toy_text_bytes(S, A, self.nnz),
            max_bytes,
            way_past="pass a larger max_bytes= (or max_bytes=None for no bound), or read the "
            "model's arrays (transitions()) instead of a table of Python objects",
        )
        paused = gc.isenabled()
        gc.disable()  # millions of new tuples: the cycle collector would rescan them all
        try:
            return self._toy_text_table()
        finally:
            if paused:
                gc.enable()

    def _toy_text_table(self) -> dict[int, dict[int, list[tuple[float, int, float, bool]]]]:
        S, A = self.n_states, self.n_actions
        indptr, nxt, prob, rew = self._flat  # type: ignore[attr-defined]
        states = list(range(S))  # one int object per state, shared by every entry naming it
        done = [bool(x) for x in self.terminal.tolist()]
        succ = list(map(states.__getitem__, nxt.tolist()))
        entries = list(
            zip(
                _shared_floats(prob),
                succ,
                _shared_floats(rew),
                map(done.__getitem__, succ),
                strict=True,
            )
        )
        del succ
        ptr = indptr.tolist()
        table: dict[int, dict[int, list[tuple[float, int, float, bool]]]] = {}
        row = 0
        for s in states:
            if done[s]:
                stay = (1.0, s, 0.0, True)
                table[s] = {a: [stay] for a in range(A)}
                row += A
                continue
            table[s] = {a: entries[ptr[row + a] : ptr[row + a + 1]] for a in range(A)}
            row += A
        return table

    def to_mdptoolbox(self) -> tuple[NDArray[np.float64] | tuple[Any, ...], NDArray[np.float64]]:
        """``(P, R)`` as pymdptoolbox's ``mdptoolbox.mdp`` solvers take them.

        ``P[a]`` is the ``(S, S)`` transition matrix of action ``a``: an ``(A, S, S)`` array
        for a dense model, a tuple of ``A`` ``scipy.sparse.csr_matrix`` for a sparse one
        (pymdptoolbox's "list of matrices" form; nothing is densified). ``R`` is the
        ``(S, A)`` expected reward :attr:`reward`, ``r(s, a) = Σ_t P[s, a, t] R[s, a, t]``.
        Both are new, writable arrays. pymdptoolbox knows no action masks: every action is
        open to it (see :meth:`to_toy_text`). Terminal states are absorbing and pay nothing,
        so its discounted solvers value them 0, as the model does.
        """
        S, A = self.n_states, self.n_actions
        R = np.array(self.reward, dtype=np.float64)
        if not self.is_sparse:
            return np.ascontiguousarray(np.asarray(self.P).transpose(1, 0, 2)), R
        P = self.P
        per_action = tuple(
            scipy.sparse.csr_matrix(P[np.arange(S) * A + a])
            for a in range(A)  # rows s·A + a
        )
        return per_action, R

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
        S = check_int("n_states", n_states, low=1)
        A = check_int("n_actions", n_actions, low=1)
        cols = [np.asarray(x).ravel() for x in (s, a, t, prob, reward)]
        if len({c.size for c in cols}) != 1:
            sizes = [c.size for c in cols]
            raise ValueError(f"s, a, t, prob, reward must have equal lengths, got {sizes}")
        if cols[0].size == 0:
            raise ValueError("s, a, t, prob, reward are empty: a model needs its transitions")
        for name, c in zip(("s", "a", "t"), cols[:3], strict=True):
            if c.dtype.kind not in "iu":
                raise ValueError(f"{name} must hold integer indices, got dtype {c.dtype}")
        s_, a_, t_ = (c.astype(np.int64, copy=False) for c in cols[:3])
        p_, r_ = (c.astype(np.float64, copy=False) for c in cols[3:])
        for name, idx, n in (("s", s_, S), ("a", a_, A), ("t", t_, S)):
            bad = (idx < 0) | (idx >= n)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise ValueError(f"{name}[{i}] = {idx[i]} is not in 0..{n - 1}")
        neg = ~(p_ >= 0)
        if neg.any():
            i = int(np.flatnonzero(neg)[0])
            raise ValueError(f"prob[{i}] = {p_[i]} is not a probability")
        del neg
        key = (s_ * A + a_) * S + t_
        if key.size == 1 or bool((key[1:] > key[:-1]).all()):
            # already one entry per (s, a, t), in order: nothing to sort or merge
            prob_sum, mass = p_, p_ * r_
        else:
            # one stable sort by (row, successor); repeats are merged by summing over runs
            order = np.argsort(key, kind="stable")
            key = key[order]
            first = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
            prob_sum = np.add.reduceat(p_[order], first)
            mass = np.add.reduceat((p_ * r_)[order], first)
            del order
            key = key[first]
        keep = prob_sum > 0
        if not keep.all():
            key, prob_sum, mass = key[keep], prob_sum[keep], mass[keep]
        del keep
        counts = np.bincount(key // S, minlength=S * A)
        parts = [key % S, prob_sum, mass]
        del key, prob_sum, mass, s_, a_, t_, p_, r_, cols  # _from_csr frees each part early
        return cls._from_csr(
            (S, A),
            counts,
            parts,
            terminal=terminal,
            initial=initial,
            action_mask=action_mask,
            state_names=state_names,
            action_names=action_names,
            sparse=sparse,
        )

    @classmethod
    def from_successor_table(
        cls,
        next_state: ArrayLike,
        prob: ArrayLike,
        reward: ArrayLike,
        *,
        terminal: ArrayLike,
        initial: ArrayLike,
        action_mask: ArrayLike | None = None,
        state_names: tuple[str, ...] | None = None,
        action_names: tuple[str, ...] | None = None,
        sparse: bool | None = None,
        absorbing_terminals: bool = False,
    ) -> TabularModel:
        """Build a model from ``K`` candidate successors of every pair: ``next_state[s, a, k]``
        (an ``(S, A, K)`` integer array) with probability ``prob[s, a, k]`` and reward
        ``reward[s, a, k]`` (both broadcast to that shape).

        The model is the one :meth:`from_transitions` builds from the flattened table, the
        same to the last bit: a pair's equal successors add their probabilities (in the order
        of ``k``) and average their rewards by probability, and candidates of probability 0
        are dropped. It is built row by row, without sorting all transitions: a room's grid
        builders use it, and the build holds a few copies of the table at most.

        ``absorbing_terminals=True`` replaces the rows of the terminal states, whatever the
        table says for them, with the absorbing, reward-free self-loops a model requires
        (as :meth:`from_toy_text` does).
        """
        t_in, p_in, r_in = _successor_table(next_state, prob, reward)
        S, A, K = t_in.shape
        rows = S * A
        idx_type = np.int32 if S < 2**31 - 1 else np.int64
        t = t_in.reshape(rows, K).astype(idx_type)  # the work copies, sorted in place
        p = p_in.reshape(rows, K).copy()
        m = p * r_in.reshape(rows, K)
        if absorbing_terminals:
            ends = np.flatnonzero(np.repeat(_terminal_mask(terminal, S), A))
            t[ends] = (ends // A)[:, None]
            p[ends], m[ends] = 0.0, 0.0
            p[ends, 0] = 1.0
        if K > 1:
            # a stable sort of every row by successor: adjacent exchanges for a few
            # outcomes (no (S·A, K) index array), np.argsort for more
            if K <= 4:
                for sweep in range(K - 1):
                    for j in range(K - 1 - sweep):
                        swap = np.flatnonzero(t[:, j] > t[:, j + 1])
                        for arr in (t, p, m):
                            arr[swap, j], arr[swap, j + 1] = arr[swap, j + 1], arr[swap, j]
            else:
                order = np.argsort(t, axis=1, kind="stable")
                t, p, m = (np.take_along_axis(x, order, axis=1) for x in (t, p, m))
                del order
            # runs of equal successors merge as in from_transitions: the same np.add.reduceat
            # over the same runs in the same order, so the same bits
            new_run = np.ones((rows, K), bool)
            np.not_equal(t[:, 1:], t[:, :-1], out=new_run[:, 1:])
            runs = new_run.sum(axis=1)
            first = np.flatnonzero(new_run)
            del new_run
            t = t.ravel()[first]
            p = np.add.reduceat(p.ravel(), first)
            m = np.add.reduceat(m.ravel(), first)
            del first
        else:
            runs = np.full(rows, 1)
            t, p, m = t.ravel(), p.ravel(), m.ravel()
        keep = p > 0
        counts = runs
        if not keep.all():
            dropped = np.flatnonzero(~keep)
            row_of = np.searchsorted(np.cumsum(runs), dropped, side="right")
            counts = runs - np.bincount(row_of, minlength=rows)
            t, p, m = t[keep], p[keep], m[keep]
        parts = [t, p, m]
        del keep, t, p, m  # _from_csr frees each part as soon as it is frozen
        return cls._from_csr(
            (S, A),
            counts,
            parts,
            terminal=terminal,
            initial=initial,
            action_mask=action_mask,
            state_names=state_names,
            action_names=action_names,
            sparse=sparse,
        )

    @classmethod
    def _from_csr(
        cls,
        SA: tuple[int, int],
        counts: NDArray,
        parts: list[NDArray],
        *,
        sparse: bool | None,
        **kwargs: Any,
    ) -> TabularModel:
        """The model of merged CSR rows: ``counts`` entries per row ``s·A + a``, and
        ``parts = [indices, prob, mass]``: their successors, probabilities and ``Σ p·r``
        (the list is emptied, so that each array is freed once it is frozen). The sparse
        matrices are made read-only here, once, and the model shares them."""
        indices, prob, mass = parts
        parts.clear()
        S, A = SA
        shape = (S * A, S)
        small = max(S * A, indices.size) < 2**31 - 1
        idx_type = np.int32 if small else np.int64
        indptr = np.zeros(S * A + 1, idx_type)
        np.cumsum(counts, out=indptr[1:])
        indptr = readonly(indptr)
        indices = readonly(indices, idx_type)
        reward = mass / prob
        del mass
        P = ReadOnlyCSR.freeze(prob, indices, indptr, shape)
        del prob
        R = ReadOnlyCSR.freeze(reward, indices, indptr, shape)
        del reward
        if sparse is None:
            sparse = 2 * S * A * S * 8 > DENSE_AUTO_BYTES
        if not sparse:
            P = P.toarray().reshape(S, A, S)
            R = R.toarray().reshape(S, A, S)
        return cls(P=P, R=R, **kwargs)

    @classmethod
    def from_toy_text(cls, env: Any, *, sparse: bool | None = False) -> TabularModel:
        """Build the exact model of a gymnasium toy_text env from its ``P`` dictionary.

        ``env`` is an environment (wrapped or not) whose unwrapped instance has gymnasium's
        ``P[s][a] = [(prob, next_state, reward, terminated), ...]`` table, as
        ``FrozenLake-v1``, ``CliffWalking-v1``, ``CliffWalkingSlippery-v1`` and ``Taxi-v4``
        (``CliffWalking-v0`` before gymnasium 1.2, ``Taxi-v3`` before 1.3) do, and as every
        RLBasics tabular env does too (:meth:`to_toy_text` is the inverse). Duplicate entries
        for the same successor (FrozenLake lists a slip into a wall once per direction) are
        merged:
        their probabilities add, and their rewards are averaged by probability.

        A successor is terminal when the table says ``terminated`` for it; such states get
        the absorbing zero-reward rows this model requires, whatever the table lists for
        them (gymnasium's tables let a hole keep "transitioning" to itself). Taxi's table also
        lets a "delivered" state be entered by a move, without terminating, from states
        after delivery that no episode reaches; in this model that entry terminates too, so
        only those unreachable states' values differ from a per-transition reading. The
        start distribution is ``env.unwrapped.initial_state_distrib`` when present, else
        uniform over the states. A table has no action masks: every action is available.

        ``sparse=False`` (the default) stores ``P`` and ``R`` dense, ``(S, A, S)``, and refuses
        a table whose dense arrays would take more than :data:`MAX_DENSE_BYTES`;
        ``sparse=True`` stores them sparse, and ``None`` chooses as
        :meth:`from_transitions` does (sparse above :data:`DENSE_AUTO_BYTES`). No
        ``(S, A, S)`` array is made for a sparse model.
        """
        base = getattr(env, "unwrapped", env)
        table: Mapping[int, Mapping[int, list]] = getattr(base, "P", None)  # type: ignore[assignment]
        if not isinstance(table, Mapping):
            raise TypeError(
                f"env must be a gymnasium toy_text env with a dict P[s][a]; got {type(base)!r}"
            )
        sparse = check_choice("sparse", sparse, (True, False, None))
        S = base.observation_space.n
        A = base.action_space.n
        if sparse is False:
            check_size(
                f"a dense model of {S:,} states and {A} actions",
                2 * S * A * S * 8,
                MAX_DENSE_BYTES,
                way_past="pass sparse=True (or sparse=None) to build it sparse",
            )
        entries = [
            (s, a, float(p), int(t), float(r), bool(done))
            for s, row in table.items()
            for a, outcomes in row.items()
            for p, t, r, done in outcomes
        ]
        s_, a_, p_, t_, r_, d_ = (np.array(col) for col in zip(*entries, strict=True))
        del entries
        terminal = np.zeros(S, bool)
        terminal[t_[d_ & (p_ > 0)]] = True
        # the tables also describe moves out of terminal cells, which no episode reaches:
        # those rows become the absorbing, reward-free self-loops of the model
        live = ~terminal[s_]
        ends = np.flatnonzero(terminal)
        end_s = np.repeat(ends, A)
        end_a = np.tile(np.arange(A), ends.size)
        initial = getattr(base, "initial_state_distrib", None)
        if initial is None:
            initial = np.full(S, 1.0 / S)
        return cls.from_transitions(
            S,
            A,
            np.r_[s_[live], end_s].astype(np.int64),
            np.r_[a_[live], end_a].astype(np.int64),
            np.r_[t_[live], end_s].astype(np.int64),
            np.r_[p_[live], np.ones(end_s.size)],
            np.r_[r_[live], np.zeros(end_s.size)],
            terminal=terminal,
            initial=initial,
            sparse=sparse,
        )


def toy_text_bytes(n_states: int, n_actions: int, n_transitions: int) -> int:
    """An upper bound on the bytes of :meth:`TabularModel.to_toy_text`'s table (CPython
    3.10-3.13, 64-bit): per transition a 4-tuple (72) and its list slot (8); per pair a list
    (56) and its place in the state's dict (about 60); per state an int (32), its dict's
    table (about 100) and its place in the outer dict (about 50); and the transient Python
    lists of the CSR arrays the build reads (about 90 per transition)."""
    return n_transitions * 170 + n_states * n_actions * 120 + n_states * 200


def _shared_floats(x: NDArray[np.float64]) -> list[float]:
    """``x`` as a list of Python floats in which equal values (to the bit: 0.0 and -0.0 stay
    apart) are one object: a table of many transitions holds few distinct numbers."""
    bits = np.ascontiguousarray(x, dtype=np.float64).view(np.int64)
    values, inverse = np.unique(bits, return_inverse=True)
    shared = values.view(np.float64).tolist()
    return list(map(shared.__getitem__, inverse.ravel().tolist()))


def _successor_table(
    next_state: ArrayLike, prob: ArrayLike, reward: ArrayLike
) -> tuple[NDArray, NDArray[np.float64], NDArray[np.float64]]:
    """:meth:`TabularModel.from_successor_table`'s arrays, checked: ``next_state`` an
    ``(S, A, K)`` integer array of states, ``prob`` (non-negative) and ``reward`` read-only
    broadcasts to its shape."""
    t_in = np.asarray(next_state)
    if t_in.ndim != 3 or 0 in t_in.shape:
        raise ValueError(
            f"next_state must have shape (S, A, K) with S, A, K >= 1, got {t_in.shape}"
        )
    if t_in.dtype.kind not in "iu":
        raise ValueError(f"next_state must hold integer indices, got dtype {t_in.dtype}")
    S = t_in.shape[0]
    low, high = int(t_in.min()), int(t_in.max())
    if low < 0 or high >= S:
        bad = np.unravel_index(int(np.argmax((t_in < 0) | (t_in >= S))), t_in.shape)
        where = ", ".join(str(int(i)) for i in bad)
        raise ValueError(f"next_state[{where}] = {t_in[bad]} is not in 0..{S - 1}")
    try:
        p_in = np.broadcast_to(np.asarray(prob, np.float64), t_in.shape)
        r_in = np.broadcast_to(np.asarray(reward, np.float64), t_in.shape)
    except ValueError:
        raise ValueError(
            f"prob and reward must broadcast to next_state's shape {t_in.shape}, got "
            f"{np.shape(prob)} and {np.shape(reward)}"
        ) from None
    neg = ~(p_in >= 0)
    if neg.any():
        bad = np.unravel_index(int(np.argmax(neg)), t_in.shape)
        raise ValueError(
            f"prob[{', '.join(str(int(i)) for i in bad)}] = {p_in[bad]} is not a probability"
        )
    return t_in, p_in, r_in

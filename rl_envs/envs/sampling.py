"""The sampling tables: what every tabular env draws from, the single env and the vector env.

A :class:`SamplingTables` is derived from a :class:`~rl_envs.model.TabularModel` alone, once
per model (:meth:`SamplingTables.of` caches it with the model), so the single env
(:class:`~rl_envs.envs.base.TabularEnv`), the batched vector env (:mod:`rl_envs.vector`) and
the solvers all read one model: the dynamics sampled are exactly the dynamics solved.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rl_envs.model import TabularModel, readonly

__all__ = ["ROW_LISTS_MAX", "SamplingTables"]

#: Tables with at most this many ``(s, a, k)`` entries also give their rows as Python lists
#: (:attr:`SamplingTables.row_lists`), which a single env's ``step`` reads faster than numpy
#: arrays.
ROW_LISTS_MAX = 2**20


def _locked(x: NDArray) -> NDArray:
    """``x`` in immutable memory (:func:`~rl_envs.model.readonly`), as a plain ndarray view:
    no write gets through, not even ``setflags(write=True)``, and indexing it costs what
    indexing any ndarray costs (a step indexes these tables)."""
    return np.asarray(readonly(x))


@dataclass(frozen=True, eq=False)
class SamplingTables:
    """What ``reset`` and ``step`` of a tabular env sample from, derived from one model.

    ``step`` in state ``s`` with action ``a`` draws one uniform ``u`` in [0, 1) and takes the
    successor ``k = searchsorted(cdf[s, a], u, side="right")``: state ``next_state[s, a, k]``,
    reward ``reward[s, a, k]``, probability ``prob[s, a, k]``. ``reset`` draws one ``u`` and
    starts in ``init_states[searchsorted(init_cdf, u, side="right")]``. Make them with
    :meth:`of`. Every array is read-only, its memory immutable like the model's (not even
    ``setflags(write=True)`` unlocks it), so every env of the model can share it.

    Attributes:
        cdf: ``(S, A, K)`` float64. Row ``(s, a)`` lists its successors by decreasing
            probability (ties by state index), padded to ``K``, the largest number of
            successors of any row; ``cdf`` is their cumulative probability, exactly 1 from
            the row's last successor on (so rounding never lets a draw ``u < 1`` fall past
            it onto a padding entry).
        next_state: ``(S, A, K)`` int64, the successor ``t`` of each entry (0 on padding).
        prob: ``(S, A, K)`` float64, ``P[s, a, t]`` of each entry (0 on padding).
        reward: ``(S, A, K)`` float64, ``R[s, a, t]`` of each entry (0 on padding).
        counts: ``(S·A,)`` int64, the number of successors of row ``s·A + a``.
        init_states: ``(n,)`` int64, the states with ``model.initial > 0``, ascending.
        init_cdf: ``(n,)`` float64, the cumulative ``model.initial[init_states]``, its last
            entry exactly 1.
        terminal: ``(S,)`` bool, ``model.terminal`` (a plain read-only view, quick to index).
        action_mask: ``(S, A)`` bool, ``model.action_mask`` (a plain read-only view).
        masked: whether some action is unavailable somewhere (``~action_mask`` has a true
            entry): the envs then put ``action_mask`` in their infos.

    Built from the model's CSR transitions (:meth:`~rl_envs.model.TabularModel.transitions`),
    so a sparse model's tables cost memory in proportion to its non-zeros.
    """

    cdf: NDArray[np.float64]
    next_state: NDArray[np.int64]
    prob: NDArray[np.float64]
    reward: NDArray[np.float64]
    counts: NDArray[np.int64]
    init_states: NDArray[np.int64]
    init_cdf: NDArray[np.float64]
    terminal: NDArray[np.bool_]
    action_mask: NDArray[np.bool_]
    masked: bool

    @classmethod
    def of(cls, model: TabularModel) -> SamplingTables:
        """The tables of ``model``, built on the first call and then kept with the model
        (:meth:`~rl_envs.model.TabularModel.derived`): every env of one model shares them."""
        return model.derived("_sampling_tables", cls._build)

    @classmethod
    def _build(cls, model: TabularModel) -> SamplingTables:
        S, A = model.n_states, model.n_actions
        indptr, nxt, prob, rew = model.transitions()
        counts = np.diff(indptr)
        K = int(counts.max())
        rows = np.repeat(np.arange(S * A), counts)
        order = np.lexsort((nxt, -prob, rows))  # grouped by row, as in the CSR
        col = np.arange(rows.size) - indptr[rows]
        shape = (S * A, K)
        nxt_k, prob_k, rew_k = np.zeros(shape, np.int64), np.zeros(shape), np.zeros(shape)
        nxt_k[rows, col] = nxt[order]
        prob_k[rows, col] = prob[order]
        rew_k[rows, col] = rew[order]
        cdf = np.cumsum(prob_k, axis=1)
        cdf[np.arange(K)[None, :] >= (counts - 1)[:, None]] = 1.0
        init = np.flatnonzero(model.initial)
        init_cdf = np.cumsum(model.initial[init])
        init_cdf[-1] = 1.0
        del nxt, prob, rew, order, col, rows
        arrays = [_locked(x.reshape(S, A, K)) for x in (cdf, nxt_k, prob_k, rew_k)]
        return cls(
            *arrays,
            _locked(counts),
            _locked(init),
            _locked(init_cdf),
            terminal=np.asarray(model.terminal),  # the model's memory, without its wrapper
            action_mask=np.asarray(model.action_mask),
            masked=bool((~model.action_mask).any()),
        )

    @property
    def fits_row_lists(self) -> bool:
        """Whether the tables are small enough (at most :data:`ROW_LISTS_MAX` entries) for
        :attr:`row_lists`."""
        return self.cdf.size <= ROW_LISTS_MAX

    @functools.cached_property
    def row_lists(self) -> tuple[list[tuple[list, list, list, list]], list[bool]]:
        """``(rows, terminal)`` as Python lists, built on first use: ``rows[s·A + a]`` is
        ``(cdf, next_state, reward, prob)`` of that row without its padding, and
        ``terminal[t]`` is ``terminal`` as a list. For tables that :attr:`fits_row_lists`."""
        S, A, K = self.cdf.shape
        cols = [
            x.reshape(S * A, K).tolist()
            for x in (self.cdf, self.next_state, self.reward, self.prob)
        ]
        rows = [
            (c[:n], t[:n], r[:n], p[:n])
            for c, t, r, p, n in zip(*cols, self.counts.tolist(), strict=True)
        ]
        return rows, self.terminal.tolist()

"""Native batched vector envs: ``num_envs`` copies of an env stepped with array operations.

Registered as every tabular env's and the bandit's ``vector_entry_point``::

    envs = gymnasium.make_vec("RLBasics/GridWorld-v0", num_envs=64,
                              vectorization_mode="vector_entry_point")

They follow :class:`gymnasium.vector.SyncVectorEnv` exactly: copy ``i`` of ``reset(seed=n)``
is seeded with ``n + i``, each copy draws its random numbers from its own generator in the
same order as the single env does, the time limit of the registration truncates, and
autoreset follows ``metadata["autoreset_mode"]`` (``NEXT_STEP`` by default; ``SAME_STEP``
and ``DISABLED`` through the ``autoreset_mode`` keyword). So for the same seeds and actions
they return what ``make_vec(..., vectorization_mode="sync")`` returns, observations,
rewards, flags and infos alike (the tests check it step by step), only faster: the
per-copy work is a few numpy gathers instead of a Python call per copy.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Sequence
from typing import Any, ClassVar, NamedTuple

import numpy as np
from gymnasium.error import InvalidAction, ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from rl_envs.checks import check_int, check_size
from rl_envs.envs.bandit import KArmedBanditEnv
from rl_envs.envs.base import TabularEnv
from rl_envs.envs.cliff_room import CliffRoomEnv
from rl_envs.envs.gridworld import GridWorldEnv
from rl_envs.envs.recycling_robot import RecyclingRobotEnv
from rl_envs.envs.robot_room import RobotRoomEnv
from rl_envs.envs.sampling import SamplingTables
from rl_envs.envs.three_state_mdp import ThreeStateMDPEnv
from rl_envs.envs.tic_tac_toe import TicTacToeEnv
from rl_envs.model import TabularModel

__all__ = [
    "CliffRoomVectorEnv",
    "GridWorldVectorEnv",
    "KArmedBanditVectorEnv",
    "RecyclingRobotVectorEnv",
    "RobotRoomVectorEnv",
    "TabularVectorEnv",
    "ThreeStateMDPVectorEnv",
    "TicTacToeVectorEnv",
]


#: A vector env refuses, before allocating, more copies than fit in this many bytes (4 GiB:
#: about 1.3 million copies of a tabular env, each holding a block of random numbers and
#: its own generator); raise it to go past.
MAX_VECTOR_BYTES = 4 * 2**30
#: Per copy, besides its block of random numbers: its generator and its state arrays
#: (measured: 3.2 kB a copy of GridWorld after reset, of which 2 kB is the block).
COPY_OVERHEAD_BYTES = 1200


class _Streams:
    """One random stream per copy, drawn in blocks: ``take(rows, n)`` gives each copy in
    ``rows`` its next ``n`` numbers, exactly those ``n`` scalar calls of its own generator
    would return (numpy's generators produce the same stream in blocks as one at a time).

    While every copy has used its block equally far (the usual case: one draw per copy per
    step), ``common`` is that position and :meth:`take_one_each` is a row of ``cols``, the
    blocks stored copy by column so that the next number of every copy is contiguous."""

    def __init__(
        self,
        n: int,
        draw: Callable[[np.random.Generator, int], NDArray],
        block: int,
        bins: int = 0,
    ):
        self.draw = draw
        self.block = block
        self.generators: list[np.random.Generator | None] = [None] * n
        self.cols = np.zeros((block, n))  # cols[j, i]: copy i's j-th number of its block
        self._rows = list(self.cols)  # its rows as views, made once (a view costs 0.15 µs)
        # with bins = B > 0, each number's bucket floor(u·B) too, computed a block at a time
        self.bins = bins
        self.bin_cols = np.zeros((block, n) if bins else (0, n), np.int64)
        self._bin_rows = list(self.bin_cols)
        self.pos = np.full(n, block)
        self.common: int | None = block

    def _split(self) -> None:
        if self.common is not None:
            self.pos[:] = self.common
            self.common = None

    def seed(self, i: int, seed: int | None) -> None:
        """What ``Env.reset(seed=...)`` does to ``np_random``: reseed when a seed is given
        or the copy has no generator yet; the copy's unused block is dropped."""
        if seed is not None or self.generators[i] is None:
            self._split()
            self.generators[i] = seeding.np_random(seed)[0]
            self.pos[i] = self.block

    def _refill(self, i: int, start: int) -> None:
        tail = self.cols[start:, i].copy()  # keep the unused tail, then fresh draws
        gen = self.generators[i]
        if gen is None:
            raise ResetNeeded("call reset() before step()")
        self.cols[: tail.size, i] = tail
        self.cols[tail.size :, i] = self.draw(gen, self.block - tail.size)
        if self.bins:
            self.bin_cols[:, i] = self.cols[:, i] * self.bins  # exact: bins is 2^k

    def take_one_each(self) -> NDArray[np.float64]:
        """The next number of every copy, ``(n,)``."""
        c = self.common
        if c is None:
            return self.take(np.arange(len(self.generators)), 1)[:, 0]
        if c == self.block:  # every copy's block is used up: new blocks, all at once
            if any(g is None for g in self.generators):
                raise ResetNeeded("call reset() before step()")
            self.cols[:] = np.stack([self.draw(g, self.block) for g in self.generators], 1)
            if self.bins:
                self.bin_cols[:] = self.cols * self.bins  # truncated, as floor(u·B) >= 0
            c = 0
        self.common = c + 1
        return self._rows[c]

    def take_one_each_binned(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """:meth:`take_one_each` and the numbers' buckets ``floor(u·bins)``."""
        c = self.common
        if c is not None and c < self.block:
            self.common = c + 1
            return self._rows[c], self._bin_rows[c]
        u = self.take_one_each()
        c = self.common
        if c is None:  # taken copy by copy
            return u, (u * self.bins).astype(np.int64)
        return u, self._bin_rows[c - 1]

    def skip_one_each(self) -> None:
        """Every copy uses up its next number without looking at it."""
        c = self.common
        if c is not None and c < self.block:
            self.common = c + 1
        else:
            self.take_one_each()

    def take(self, rows: NDArray[np.intp], n: int) -> NDArray[np.float64]:
        self._split()
        for i in rows[self.pos[rows] + n > self.block]:
            self._refill(i, self.pos[i])
            self.pos[i] = 0
        start = self.pos[rows]
        self.pos[rows] += n
        out = (
            self.cols[start, rows][:, None]
            if n == 1
            else self.cols[start[:, None] + np.arange(n), rows[:, None]]
        )
        if (self.pos == self.pos[0]).all():
            self.common = int(self.pos[0])
        return out


# the ufuncs' own reductions: ndarray.max()/.any() add a Python wrapper (numpy/_core/_methods)
_max = np.maximum.reduce
_any = np.logical_or.reduce
# 0-d operands: a ufunc converts a Python int operand anew on every call (about 0.5 µs at
# 64 copies, as much as the operation itself)
_ONE = np.array(1, np.int64)
_INT64 = np.dtype(np.int64)  # native int64 (a dtype compares faster by identity)
_MINUS_ONE = np.array(-1, np.int64)


def _largest(a: NDArray[np.int64]) -> int:
    """``a``'s largest element read as unsigned, so that a negative one is huge: by argmax,
    which is a third of a ``maximum.reduce`` at 64 copies."""
    u = a.view(np.uint64)
    return int(u[u.argmax()])


#: The most buckets per row :func:`_buckets` tries, and the most bytes its tables may take.
BUCKETS_MAX = 64
BUCKET_BYTES_MAX = 2**26


def _buckets(
    cdf_rows: NDArray[np.float64],
) -> tuple[int, NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]] | None:
    """``searchsorted(cdf_rows[r], u, "right")`` for many successors in two gathers and one
    comparison, exactly.

    ``[0, 1)`` is cut into ``B`` equal buckets, ``B`` the smallest power of 2 (up to
    :data:`BUCKETS_MAX`) for which no bucket holds more than one of a row's cumulative
    probabilities strictly inside it. For a draw ``u`` in bucket ``b = floor(u·B)`` (exact,
    as ``B`` is a power of 2) of row ``r``, the successor is then ``lo[r, b]`` (those
    cumulative probabilities at most the bucket's left end) plus whether ``u`` reaches the
    one inside the bucket (2.0 where none is). Returns ``(B, r·B, lo as flat indices r·K +
    k, the inner cumulative probabilities)``, or None when no ``B`` works or the tables would
    pass :data:`BUCKET_BYTES_MAX`."""
    R, K = cdf_rows.shape
    inner = cdf_rows[:, :-1]  # the last column is 1.0: never <= u < 1
    B = 4
    while B <= BUCKETS_MAX and R * B * 16 <= BUCKET_BYTES_MAX:
        k_lo = np.empty((R, B), np.int64)
        k_hi = np.empty((R, B), np.int64)
        for b in range(B):  # bucket b is [b/B, (b+1)/B), both ends exact
            k_lo[:, b] = (inner <= b / B).sum(axis=1)
            k_hi[:, b] = (inner < (b + 1) / B).sum(axis=1)
        if (k_hi - k_lo).max() <= 1:
            rows = np.arange(R, dtype=np.int64)[:, None]
            padded = np.concatenate([inner, np.full((R, 1), 2.0)], axis=1)
            cut = np.where(k_hi > k_lo, padded[rows, k_lo], 2.0)
            return (
                B,
                rows[:, 0] * B,
                (rows * K + k_lo).ravel(),
                np.ascontiguousarray(cut.ravel()),
            )
        B *= 2
    return None


def _seeds(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)):
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"seed must be an int, None or a list of {n} seeds, got {len(seeds)}")
    return seeds


def _reset_rows(options: dict[str, Any] | None, n: int) -> tuple[NDArray[np.intp], dict | None]:
    """The copies a reset applies to (``options["reset_mask"]``, as SyncVectorEnv checks
    it) and the options left for each copy."""
    if options is None or "reset_mask" not in options:
        return np.arange(n), options
    options = dict(options)
    mask = options.pop("reset_mask")
    if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,):
        raise ValueError(f"options['reset_mask'] must be a numpy bool array of shape ({n},)")
    if not mask.any():
        raise ValueError("options['reset_mask'] must select at least one copy")
    return np.flatnonzero(mask), options


def _check_actions(actions: Any, n: int, k: int) -> NDArray[np.int64]:
    a = actions if isinstance(actions, np.ndarray) else np.asarray(actions)
    if a.shape != (n,) or a.dtype.kind not in "iu":
        raise InvalidAction(f"actions must be {n} integers in 0..{k - 1}, got {actions!r}")
    a = a.astype(np.int64, copy=False)
    if _max(a.view(np.uint64)) >= k:  # negative actions wrap around to huge ones
        i = int(np.flatnonzero((a < 0) | (a >= k))[0])
        raise InvalidAction(f"actions[{i}] = {a[i]} is not in 0..{k - 1}")
    return a


class _BatchedEnv(VectorEnv, abc.ABC):
    """What the tabular and the bandit vector envs share: spaces, seeding, autoreset."""

    metadata: ClassVar[dict[str, Any]] = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["ansi", "rgb_array"],
    }

    def _setup(
        self,
        single: Any,
        num_envs: int,
        max_episode_steps: int | None,
        autoreset_mode: AutoresetMode | str,
        draw: Callable[[np.random.Generator, int], NDArray],
        most_per_call: int = 1,
        bins: int = 0,
    ) -> None:
        num_envs = check_int("num_envs", num_envs, low=1)
        block = max(256, 2 * most_per_call)
        check_size(  # before any per-copy array or generator exists
            f"{num_envs:,} copies",
            num_envs * (8 * block * (2 if bins else 1) + COPY_OVERHEAD_BYTES),
            MAX_VECTOR_BYTES,
            way_past="use fewer copies (num_envs), or raise rl_envs.vector.MAX_VECTOR_BYTES",
        )
        if max_episode_steps is not None:
            max_episode_steps = check_int("max_episode_steps", max_episode_steps, low=1)
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            allowed = [m.value for m in AutoresetMode]
            raise ValueError(
                f"autoreset_mode must be one of {allowed}, got {autoreset_mode!r}"
            ) from None
        modes = type(self).metadata["render_modes"]
        if single.render_mode is not None and single.render_mode not in modes:
            raise ValueError(
                f"render_mode must be None or one of {modes} for {type(self).__name__}, got "
                f"{single.render_mode!r} (render() returns one frame per copy: print the "
                "'ansi' frames yourself)"
            )
        self.num_envs = int(num_envs)
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.render_mode = single.render_mode
        self.single = single
        self.single_observation_space = single.observation_space
        self.single_action_space = single.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        # a block holds at least the most numbers one call takes (a bandit reset takes k)
        self.streams = _Streams(self.num_envs, draw, block=block, bins=bins)
        self.elapsed = np.zeros(self.num_envs, np.int64)
        self.needs_reset = np.zeros(self.num_envs, bool)  # NEXT_STEP: reset on the next step
        self.done = np.ones(self.num_envs, bool)  # DISABLED: must be reset before a step
        self.ever_reset = False
        self._fast = False  # the one-pass NEXT_STEP step applies (after the first reset)

    @property
    def autoreset_mode(self) -> AutoresetMode:
        return self.metadata["autoreset_mode"]

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray, dict[str, Any]]:
        rows, options = _reset_rows(options, self.num_envs)
        self.ever_reset = True
        self._fast = self.autoreset_mode == AutoresetMode.NEXT_STEP
        seeds = _seeds(seed, self.num_envs)
        for i in rows:
            self.streams.seed(int(i), seeds[i])
        info = self._reset(rows, options)
        self.elapsed[rows] = 0
        self.needs_reset[rows] = False
        self.done[rows] = False
        return self._observation(), _masked(info, rows, self.num_envs)

    def step(
        self, actions: Any
    ) -> tuple[NDArray, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        if not self.ever_reset:
            raise ResetNeeded("call reset() before step()")
        a = _check_actions(actions, self.num_envs, int(self.single_action_space.n))
        n = self.num_envs
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self.done.any():
            i = int(np.flatnonzero(self.done)[0])
            raise RuntimeError(
                f"copy {i} has ended: with autoreset_mode DISABLED, reset it first "
                "(options={'reset_mask': ...})"
            )
        reward = np.zeros(n)
        terminated = np.zeros(n, bool)
        truncated = np.zeros(n, bool)
        next_step = mode == AutoresetMode.NEXT_STEP
        resetting = self.needs_reset.copy() if next_step else np.zeros(n, bool)
        go = np.flatnonzero(~resetting)
        info: dict[str, Any] = {}
        if go.size:
            step_info = self._step(go, a[go], reward, terminated)
            self.elapsed[go] += 1
            if self.max_episode_steps is not None:
                truncated[go] |= self.elapsed[go] >= self.max_episode_steps
            truncated[go] |= self._self_truncated(go)
            info = _masked(step_info, go, n)
        ended = terminated | truncated
        back = np.flatnonzero(resetting)
        if mode == AutoresetMode.SAME_STEP and ended.any():
            back = np.flatnonzero(ended)
            info = {
                "final_obs": _objects(self._observation(), back, n),
                "_final_obs": _mask(back, n),
                "final_info": _select(info, back, n),
                "_final_info": _mask(back, n),
                # an ended copy's own step info is only in final_info; its reset adds its own
                **_select(info, np.flatnonzero(~ended), n),
            }
        if back.size:
            reset_info = self._reset(back, None)
            self.elapsed[back] = 0
            info = _merge(info, _masked(reset_info, back, n), back)
        self.needs_reset = ended if mode == AutoresetMode.NEXT_STEP else np.zeros(n, bool)
        self.done = ended if mode == AutoresetMode.DISABLED else np.zeros(n, bool)
        return self._observation(), reward, terminated, truncated, info

    def render(self) -> tuple[Any, ...] | None:
        """One frame per copy, drawn by a single env of the same kind."""
        if self.render_mode is None:
            return None
        return tuple(self._render_copy(i) for i in range(self.num_envs))

    # ------------------------------------------------------------------ per env kind
    @abc.abstractmethod
    def _reset(self, rows: NDArray[np.intp], options: dict | None) -> dict[str, NDArray]:
        """Reset the copies ``rows`` (one draw each from their streams); their reset infos."""

    @abc.abstractmethod
    def _step(
        self, rows: NDArray[np.intp], a: NDArray, reward: NDArray, terminated: NDArray
    ) -> dict[str, NDArray]:
        """Step the copies ``rows`` with actions ``a``, filling ``reward`` and ``terminated``
        at ``rows``; their step infos."""

    def _self_truncated(self, rows: NDArray[np.intp]) -> NDArray[np.bool_]:
        """Truncation by the env itself (the bandit's pull budget), beyond the time limit."""
        return np.zeros(rows.size, bool)

    @abc.abstractmethod
    def _observation(self) -> NDArray:
        """The observations of all copies (a fresh array)."""

    @abc.abstractmethod
    def _render_copy(self, i: int) -> Any:
        """Copy ``i`` drawn by the single env."""


def _mask(rows: NDArray[np.intp], n: int) -> NDArray[np.bool_]:
    out = np.zeros(n, bool)
    out[rows] = True
    return out


def _objects(obs: NDArray, rows: NDArray[np.intp], n: int) -> NDArray[np.object_]:
    out = np.full(n, None, dtype=object)
    for i in rows:
        out[i] = obs[i].item() if obs.ndim == 1 else obs[i].copy()
    return out


def _masked(values: dict[str, NDArray], rows: NDArray[np.intp], n: int) -> dict[str, NDArray]:
    """Per-copy values of ``rows`` as SyncVectorEnv batches infos: a full-length array per
    key (zeros elsewhere) and a ``_key`` mask of the copies that have it."""
    out: dict[str, NDArray] = {}
    for key, v in values.items():
        full = np.zeros((n, *v.shape[1:]), dtype=v.dtype)
        full[rows] = v
        out[key] = full
        out[f"_{key}"] = _mask(rows, n)
    return out


def _select(info: dict[str, NDArray], rows: NDArray[np.intp], n: int) -> dict[str, NDArray]:
    """The part of a batched info that belongs to ``rows`` (zeros and False elsewhere; a key
    none of them has is left out, as SyncVectorEnv never creates it)."""
    out: dict[str, NDArray] = {}
    for key, v in info.items():
        if key.startswith("_"):
            continue
        has = info[f"_{key}"] & _mask(rows, n)
        if not has.any():
            continue
        full = np.zeros_like(v)
        full[has] = v[has]
        out[key] = full
        out[f"_{key}"] = has
    return out


def _merge(info: dict[str, Any], extra: dict[str, NDArray], rows: NDArray[np.intp]) -> dict:
    """Add ``extra`` (batched over ``rows``) to ``info``: later values win, as SyncVectorEnv's
    ``_add_info`` overwrites a key's entry for the copy it adds."""
    out = dict(info)
    for key, v in extra.items():
        if key.startswith("_"):
            continue
        if key in out:
            out[key] = out[key].copy()
            out[key][rows] = v[rows]
            out[f"_{key}"] = out[f"_{key}"] | extra[f"_{key}"]
        else:
            out[key] = v
            out[f"_{key}"] = extra[f"_{key}"]
    return out


class _StepTables(NamedTuple):
    """The vector env's flat copies of a model's sampling tables, indexed by
    ``(s·A + a)·K + k``, and what its one-pass step reads besides."""

    reset_row: int | None  # S·A when the start distribution fits in a row, else None
    redirect: bool  # the one-pass step without a branch on resets applies
    starts_live: bool  # no start state is terminal
    cdf_rows: NDArray[np.float64]  # (rows, K)
    cdf_cols: list[NDArray[np.float64]] | None  # K = 2: the cdf's first column
    buckets: tuple[int, NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]] | None  # K > 2
    next_flat: NDArray[np.int64]
    rew_flat: NDArray[np.float64]
    prob_flat: NDArray[np.float64]
    base_flat: NDArray[np.int64]  # the successor's row base t·A
    term_flat: NDArray[np.bool_]  # whether the successor is terminal
    ends: bool  # some transition terminates
    row_k: NDArray[np.int64]  # row·K

    @classmethod
    def build(cls, model: TabularModel) -> _StepTables:
        tb = SamplingTables.of(model)
        S, A, K = tb.cdf.shape
        starts = tb.init_states
        # When the start distribution fits in K entries it becomes A more rows from S·A on,
        # identical, so that a copy whose row base is S·A resets whatever its action (same
        # order and cumulative sums as the single env's reset)
        reset_row = S * A if starts.size <= K else None
        tables = [tb.cdf, tb.next_state, tb.reward, tb.prob]
        if reset_row is not None:
            pad = K - starts.size
            extra = [
                np.r_[tb.init_cdf, np.ones(pad)],
                np.r_[starts, np.zeros(pad, np.int64)],
                np.zeros(K),
                np.r_[model.initial[starts], np.zeros(pad)],
            ]
            tables = [
                np.concatenate([t.reshape(S * A, K), np.broadcast_to(e, (A, K))])
                for t, e in zip(tables, extra, strict=True)
            ]
        cdf_rows = tables[0].reshape(-1, K)
        next_flat, rew_flat, prob_flat = (t.ravel() for t in tables[1:])
        # The one-pass step without a branch on resets: each copy keeps the row base of its
        # next step (s·A, or S·A when it must reset), gathered per outcome like the state,
        # and the rows' K-fold offsets and terminal flags are gathered too. When a start
        # may be terminal, or the starts do not fit in a row, resets take their own branch.
        starts_live = not tb.terminal[starts].any()
        term_flat = tb.terminal[next_flat]
        # Two successors per row: the cdf's first column (the second is 1.0). More: the
        # draw's bucket, the streams keeping each draw's bucket too (see _buckets), or
        # failing that the whole rows.
        out = cls(
            reset_row=reset_row,
            redirect=reset_row is not None and starts_live,
            starts_live=starts_live,
            cdf_rows=cdf_rows,
            cdf_cols=[np.ascontiguousarray(cdf_rows[:, 0])] if K == 2 else None,
            buckets=_buckets(cdf_rows) if K > 2 else None,
            next_flat=next_flat,
            rew_flat=rew_flat,
            prob_flat=prob_flat,
            base_flat=next_flat * A,
            term_flat=term_flat,
            ends=bool(term_flat.any()),
            row_k=np.arange(cdf_rows.shape[0], dtype=np.int64) * K,
        )
        for x in out:  # shared by every vector env of the model: read-only
            for arr in x if isinstance(x, list | tuple) else [x]:
                if isinstance(arr, np.ndarray):
                    arr.setflags(write=False)
        return out


class TabularVectorEnv(_BatchedEnv):
    """``num_envs`` copies of a :class:`~rl_envs.envs.base.TabularEnv`, sampling the same
    model with the same cumulative tables as the single env (so a copy's trajectory is the
    single env's for the same seed).

    Arguments: ``num_envs``, ``max_episode_steps`` (the registration's time limit, passed by
    ``make_vec``), ``autoreset_mode`` (``"NextStep"``, ``"SameStep"`` or ``"Disabled"``),
    ``render_mode``, and the env's own keyword arguments.

    Attributes: ``model`` and ``gamma`` (the single env's), ``tables`` (its
    :class:`~rl_envs.envs.sampling.SamplingTables`, ``SamplingTables.of(model)``), ``s``
    (``(num_envs,)``: every copy's state) and ``single`` (the single env the copies are
    drawn by).
    """

    env_class: ClassVar[type[TabularEnv]]

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        single = self.env_class(render_mode=render_mode, **kwargs)
        self.model = single.model
        self.gamma = single.gamma
        self.tables = tb = single.tables  # = SamplingTables.of(self.model): the single env's
        self._terminal = tb.terminal
        self._A, self._K = tb.cdf.shape[1:]
        # built once per model (and bucket bounds), like the single env's SamplingTables
        key = f"_vector_step_tables_{BUCKETS_MAX}_{BUCKET_BYTES_MAX}"
        st = self.model.derived(key, _StepTables.build)
        self._reset_row, self._redirect, self._starts_live = (
            st.reset_row,
            st.redirect,
            st.starts_live,
        )
        self._cdf_rows, self._cdf_cols, self._buckets = st.cdf_rows, st.cdf_cols, st.buckets
        self._next_flat, self._rew_flat, self._prob_flat = st.next_flat, st.rew_flat, st.prob_flat
        self._base_flat, self._term_flat, self._ends = st.base_flat, st.term_flat, st.ends
        self._row_k = st.row_k
        self._reset_base = np.array(-1 if st.reset_row is None else st.reset_row)
        bins = self._buckets[0] if self._buckets is not None else 0
        self._setup(
            single, num_envs, max_episode_steps, autoreset_mode, lambda g, k: g.random(k), bins=bins
        )
        self.s = np.full(self.num_envs, single.s, np.int64)
        self._base = np.zeros(self.num_envs, np.int64)
        self._limit = np.array(self.max_episode_steps or 0, np.int64)  # 0-d: see _ONE
        self._shape = (self.num_envs,)
        # every copy has every info key: one read-only all-true "_key" mask serves them all
        self._everyone = np.ones(self.num_envs, bool)
        self._everyone.setflags(write=False)

    def step(
        self, actions: Any
    ) -> tuple[NDArray, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """NEXT_STEP (the default) in one pass over all copies: each copy makes its one draw,
        a step for most, a reset for those that ended last step; the other modes take the
        general path of the base class."""
        if not self._fast:
            return super().step(actions)
        a = actions
        if type(a) is not np.ndarray or a.dtype is not _INT64 or a.shape != self._shape:
            a = _check_actions(a, self.num_envs, self._A)
        elif _largest(a) >= self._A:
            _check_actions(a, self.num_envs, self._A)  # raises, naming the copy
        if self._redirect:
            t, reward, terminated, truncated, prob = self._advance_redirect(a, True)
        else:
            t, reward, terminated, truncated, prob = self.advance(a)
        info = {"prob": prob, "_prob": self._everyone}
        if self.tables.masked:
            info["action_mask"] = self.tables.action_mask.take(t, axis=0)
            info["_action_mask"] = self._everyone
        return t.copy(), reward, terminated, truncated, info

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray, dict[str, Any]]:
        out = super().reset(seed=seed, options=options)
        if self._redirect:  # every copy's row base, after the copies reset (or not); a
            # copy still waiting for its autoreset keeps elapsed −1 (see _advance_redirect)
            self._base = np.where(self.needs_reset, self._reset_row, self.s * self._A)
        return out

    def advance(
        self, a: NDArray[np.int64], *, probs: bool = True
    ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], Any]:
        """:meth:`step`'s one pass without its checks and its info: ``a`` must be valid
        (``int64``, ``(num_envs,)``, in ``0..A-1``: unchecked) and the mode ``NEXT_STEP``
        after a reset. Returns the states (the env's own array: read, do not write),
        rewards, terminated, truncated and the transitions' probabilities (None unless
        ``probs``). For drivers in this process that make their own valid actions (the
        batched learners of baselines.batched)."""
        if self._redirect:
            return self._advance_redirect(a, probs)
        back = self.needs_reset
        resets = _any(back)
        row = self.s * self._A + a
        if resets and self._reset_row is not None:
            row = np.where(back, self._reset_row, row)
        if self._K == 1 and (self._reset_row is not None or not resets):
            self.streams.skip_one_each()  # one successor per row: the draw decides nothing
        else:
            u = self.streams.take_one_each()
        if self._K == 1:
            idx = row
        else:  # k = how many cumulative probabilities are <= u (searchsorted, "right")
            if self._cdf_cols is not None:  # a few successors: one gather per column
                k = (self._cdf_cols[0][row] <= u).view(np.int8)
                for col in self._cdf_cols[1:]:
                    k = k + (col[row] <= u).view(np.int8)
            else:
                k = (self._cdf_rows.take(row, axis=0) > u[:, None]).argmax(axis=1)
            idx = row * self._K + k
        t = self._next_flat[idx]
        reward = self._rew_flat[idx]
        prob = self._prob_flat[idx] if probs else None
        terminated = self._terminal[t]
        if resets:
            if self._reset_row is None:  # these copies reset instead of the step above
                tb = self.tables
                start = tb.init_states[np.searchsorted(tb.init_cdf, u[back], "right")]
                t[back], reward[back] = start, 0.0
                if probs:
                    prob[back] = self.model.initial[start]
                terminated = self._terminal[t]
            if not self._starts_live:  # a start in a terminal state does not end a reset
                terminated &= ~back
            self.elapsed[back] = -1
        self.elapsed += 1
        if self.max_episode_steps is None:
            truncated = np.zeros(self.num_envs, bool)
        else:
            truncated = self.elapsed >= self.max_episode_steps
        self.needs_reset = terminated | truncated
        self.s = t
        return t, reward, terminated, truncated, prob

    def _advance_redirect(
        self, a: NDArray[np.int64], probs: bool
    ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], Any]:
        """:meth:`advance` when the resets are rows of the tables: the fewest ufunc calls
        (about 1 µs each at 64 copies; a gather costs a quarter of that). A copy that ends
        is left with ``elapsed`` −1 and the reset rows as its base, so that its next step
        resets it and counts 0."""
        row = self._base + a
        if self._K == 1:
            self.streams.skip_one_each()  # one successor per row: the draw decides nothing
            idx = row
        else:  # + how many cumulative probabilities are <= u (searchsorted, "right")
            if self._buckets is not None:
                u, bins = self.streams.take_one_each_binned()
            else:
                u = self.streams.take_one_each()
            if self._cdf_cols is not None:  # a few successors: one gather per column
                idx = self._row_k[row]
                for col in self._cdf_cols:
                    idx = idx + (col[row] <= u)
            elif self._buckets is not None:
                _, row_b, idx_lo, inner = self._buckets
                key = row_b[row] + bins
                idx = idx_lo[key] + (inner[key] <= u)
            else:
                idx = self._row_k[row]
                idx = idx + (self._cdf_rows.take(row, axis=0) > u[:, None]).argmax(axis=1)
        t = self._next_flat[idx]
        reward = self._rew_flat[idx]
        prob = self._prob_flat[idx] if probs else None
        terminated = self._term_flat[idx]
        base = self._base_flat[idx]
        elapsed = self.elapsed
        elapsed += _ONE
        if self.max_episode_steps is None:
            truncated = np.zeros(self.num_envs, bool)
            ended = terminated.copy()
        else:
            truncated = elapsed >= self._limit
            ended = terminated | truncated if self._ends else truncated.copy()
        np.copyto(base, self._reset_base, where=ended)  # a third faster than base[ended] =
        np.copyto(elapsed, _MINUS_ONE, where=ended)
        self.needs_reset = ended
        self._base = base
        self.s = t
        return t, reward, terminated, truncated, prob

    def _observation(self) -> NDArray[np.int64]:
        return self.s.copy()

    def _info(self, rows: NDArray[np.intp], prob: NDArray[np.float64]) -> dict[str, NDArray]:
        out = {"prob": prob}
        if self.tables.masked:
            out["action_mask"] = self.tables.action_mask[self.s[rows]]
        return out

    def _reset(self, rows: NDArray[np.intp], options: dict | None) -> dict[str, NDArray]:
        states = None if options is None else options.get("state")
        if isinstance(states, np.ndarray) and states.ndim > 0:
            # one start state per copy (Monte Carlo ES over many seeds): an extension of
            # SyncVectorEnv, which would hand the whole array to every copy
            if states.shape != (self.num_envs,) or states.dtype.kind not in "iu":
                raise ValueError(
                    f"options['state'] must be one state or {self.num_envs} integer states "
                    f"(one per copy), got an array of shape {states.shape} and dtype "
                    f"{states.dtype}"
                )
            for i in rows:  # each validated as the single env validates its own
                self.s[i] = self.single.start_state({**options, "state": int(states[i])})
            return self._info(rows, np.ones(rows.size))
        start = self.single.start_state(options)
        if start is not None:
            self.s[rows] = start
            return self._info(rows, np.ones(rows.size))
        u = self.streams.take(rows, 1)[:, 0]
        i = np.searchsorted(self.tables.init_cdf, u, side="right")
        self.s[rows] = self.tables.init_states[i]
        return self._info(rows, self.model.initial[self.s[rows]])

    def _step(
        self, rows: NDArray[np.intp], a: NDArray, reward: NDArray, terminated: NDArray
    ) -> dict[str, NDArray]:
        tb = self.tables
        s = self.s[rows]
        u = self.streams.take(rows, 1)
        k = (tb.cdf[s, a] <= u).sum(axis=1)  # = searchsorted(cdf row, u, "right")
        t = tb.next_state[s, a, k]
        reward[rows] = tb.reward[s, a, k]
        terminated[rows] = tb.terminal[t]
        self.s[rows] = t
        return self._info(rows, tb.prob[s, a, k])

    def _render_copy(self, i: int) -> Any:
        self.single.s = int(self.s[i])
        return self.single.render()


class KArmedBanditVectorEnv(_BatchedEnv):
    """``num_envs`` copies of :class:`~rl_envs.envs.bandit.KArmedBanditEnv`: one task
    ``q*`` per copy, redrawn at each of its resets, as the single env does."""

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        single = KArmedBanditEnv(render_mode=render_mode, **kwargs)
        self._setup(
            single,
            num_envs,
            max_episode_steps,
            autoreset_mode,
            lambda g, k: g.standard_normal(k),
            most_per_call=single.k,
        )
        self.k = single.k
        self.q = np.tile(single.q_star, (self.num_envs, 1))
        self._best = self.q.max(axis=1)
        # pulls of the current task; always equal to elapsed (both start at 0 on a reset
        # and count every pull), so the fast step truncates on the smaller of the limits
        self.t = np.zeros(self.num_envs, np.int64)
        self._limit = single.steps
        if self.max_episode_steps is not None:
            self._limit = min(self._limit, self.max_episode_steps)
        self._rows = np.arange(self.num_envs) * self.k  # copy i's arms in q.ravel()
        self._everyone = np.ones(self.num_envs, bool)
        self._everyone.setflags(write=False)

    @property
    def q_star(self) -> NDArray[np.float64]:
        """``(num_envs, k)``: the true action values of every copy's task (a copy)."""
        return self.q.copy()

    def step(
        self, actions: Any
    ) -> tuple[NDArray, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """A pull of every copy while no copy is resetting and the tasks stand still (the
        usual step); anything else takes the general path of the base class."""
        b = self.single
        if (
            not self.ever_reset
            or self.autoreset_mode != AutoresetMode.NEXT_STEP
            or b.walk_std > 0
            or self.needs_reset.any()
        ):
            return super().step(actions)
        a = actions
        if type(a) is not np.ndarray or a.dtype != np.int64 or a.shape != (self.num_envs,):
            a = _check_actions(a, self.num_envs, self.k)
        elif _largest(a) >= self.k:
            _check_actions(a, self.num_envs, self.k)  # raises, naming the copy
        chosen = self.q.ravel().take(self._rows + a)
        noise = self.streams.take_one_each()
        reward = chosen + b.reward_std * noise if b.reward_std != 1.0 else chosen + noise
        self.t += 1
        self.elapsed += 1
        truncated = self.t >= self._limit
        self.needs_reset = truncated.copy()
        every = self._everyone
        info = {
            "optimal": chosen == self._best,
            "_optimal": every,
            "regret": self._best - chosen,
            "_regret": every,
        }
        obs, terminated = np.zeros(self.num_envs, np.int64), np.zeros(self.num_envs, bool)
        return obs, reward, terminated, truncated, info

    def _observation(self) -> NDArray[np.int64]:
        return np.zeros(self.num_envs, np.int64)

    def _reset(self, rows: NDArray[np.intp], options: dict | None) -> dict[str, NDArray]:
        b = self.single
        if b.fixed_q_star is None:
            self.q[rows] = b.q_mean + b.q_std * self.streams.take(rows, self.k)
        else:
            self.q[rows] = b.fixed_q_star
        self.t[rows] = 0
        self._best = self.q.max(axis=1)
        return {}

    def _step(
        self, rows: NDArray[np.intp], a: NDArray, reward: NDArray, terminated: NDArray
    ) -> dict[str, NDArray]:
        b = self.single
        q = self.q[rows]
        chosen = q[np.arange(rows.size), a]
        best = q.max(axis=1)
        reward[rows] = chosen + b.reward_std * self.streams.take(rows, 1)[:, 0]
        if b.walk_std > 0:
            self.q[rows] = q + b.walk_std * self.streams.take(rows, self.k)
            self._best = self.q.max(axis=1)
        self.t[rows] += 1
        return {"optimal": chosen == best, "regret": best - chosen}

    def _self_truncated(self, rows: NDArray[np.intp]) -> NDArray[np.bool_]:
        return self.t[rows] >= self.single.steps

    def _render_copy(self, i: int) -> Any:
        return self.single.render_task(self.q[i], int(self.t[i]))


class GridWorldVectorEnv(TabularVectorEnv):
    env_class = GridWorldEnv


class RobotRoomVectorEnv(TabularVectorEnv):
    env_class = RobotRoomEnv


class CliffRoomVectorEnv(TabularVectorEnv):
    env_class = CliffRoomEnv


class RecyclingRobotVectorEnv(TabularVectorEnv):
    env_class = RecyclingRobotEnv


class ThreeStateMDPVectorEnv(TabularVectorEnv):
    env_class = ThreeStateMDPEnv


class TicTacToeVectorEnv(TabularVectorEnv):
    env_class = TicTacToeEnv

"""The one core type: a finite MDP as arrays.

Every tabular environment in :mod:`rl_envs` is a thin sampler over a :class:`TabularModel`,
and every exact solver in :mod:`rl_envs.solvers` reads one. Letters used throughout:
``s`` state, ``a`` action, ``t`` successor state (s').
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Rows of ``P`` must sum to one within this tolerance.
ROW_SUM_ATOL = 1e-9


def _readonly(x: ArrayLike, dtype: type) -> NDArray:
    arr = np.array(x, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


def _first(mask: NDArray[np.bool_]) -> tuple[int, ...]:
    return tuple(int(i) for i in np.argwhere(mask)[0])


@dataclass(frozen=True)
class TabularModel:
    """Finite MDP with ``S`` states and ``A`` actions.

    Attributes:
        P: ``(S, A, S)`` transition probabilities; ``P[s, a]`` is a distribution over ``t``.
        R: ``(S, A, S)`` reward received on the transition ``s -a-> t``. Rewards are per
            transition because some models' rewards depend on the successor (the recycling
            robot's rescue); solvers use the expectation ``r(s, a) = sum_t P R``.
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
    every error names the offending state and action.

    The discount ``gamma`` is part of the objective, not of the model: solvers take it as a
    keyword argument.
    """

    P: NDArray[np.float64]
    R: NDArray[np.float64]
    terminal: NDArray[np.bool_]
    initial: NDArray[np.float64]
    action_mask: NDArray[np.bool_] = field(default=None)  # type: ignore[assignment]
    state_names: tuple[str, ...] | None = None
    action_names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        P = _readonly(self.P, np.float64)
        if P.ndim != 3 or P.shape[0] != P.shape[2] or 0 in P.shape:
            raise ValueError(f"P must have shape (S, A, S) with S, A >= 1, got {P.shape}")
        S, A, _ = P.shape
        R = _readonly(self.R, np.float64)
        if R.shape != P.shape:
            raise ValueError(f"R must have the shape of P {P.shape}, got {R.shape}")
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
                f"P[{s}, {a}] sums to {float(row_sums[s, a]):.12g}, not 1 "
                f"(tolerance {ROW_SUM_ATOL})"
            )
        if not np.isfinite(R).all():
            s, a, t = _first(~np.isfinite(R))
            raise ValueError(f"R[{s}, {a}, {t}] = {R[s, a, t]} is not finite")
        bad_start = ~np.isfinite(initial) | (initial < 0)
        if bad_start.any():
            s = int(np.flatnonzero(bad_start)[0])
            raise ValueError(f"initial[{s}] = {initial[s]} is not a probability")
        if abs(initial.sum() - 1.0) > ROW_SUM_ATOL:
            raise ValueError(f"initial sums to {float(initial.sum()):.12g}, not 1")
        empty = ~mask.any(axis=1) & ~terminal
        if empty.any():
            raise ValueError(f"action_mask leaves non-terminal state {_first(empty)[0]} no action")
        idx = np.flatnonzero(terminal)
        not_absorbing = np.abs(P[idx, :, idx] - 1.0) > ROW_SUM_ATOL  # (n_terminal, A)
        if not_absorbing.any():
            i, a = _first(not_absorbing)
            raise ValueError(
                f"terminal state {idx[i]} must be absorbing: P[{idx[i]}, {a}, {idx[i]}] "
                f"= {P[idx[i], a, idx[i]]}, not 1"
            )
        paid = R[idx, :, idx] != 0.0
        if paid.any():
            i, a = _first(paid)
            raise ValueError(
                f"terminal state {idx[i]} must pay no reward: R[{idx[i]}, {a}, {idx[i]}] "
                f"= {R[idx[i], a, idx[i]]}"
            )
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
        reward = np.einsum("sat,sat->sa", P, R)
        reward.setflags(write=False)
        object.__setattr__(self, "_reward", reward)

    # ------------------------------------------------------------------ properties
    @property
    def n_states(self) -> int:
        return self.P.shape[0]

    @property
    def n_actions(self) -> int:
        return self.P.shape[1]

    @property
    def reward(self) -> NDArray[np.float64]:
        """``(S, A)`` expected immediate reward ``r(s, a) = sum_t P[s, a, t] R[s, a, t]``."""
        return self._reward  # type: ignore[attr-defined]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TabularModel):
            return NotImplemented
        return (
            np.array_equal(self.P, other.P)
            and np.array_equal(self.R, other.R)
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
        return (
            f"TabularModel(S={self.n_states}, A={self.n_actions}, "
            f"terminal={int(self.terminal.sum())}, masked_pairs={masked})"
        )

    # ------------------------------------------------------------------ constructors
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

"""Absorbing Markov chains: expected steps to absorption and absorption probabilities.

A model under a fixed policy is a Markov chain ``P_π``. Order its states as transient
(non-terminal) ``T`` and absorbing (terminal) ``A``; with ``Q = P_π[T, T]`` and
``B = P_π[T, A]`` the fundamental matrix ``N = (I − Q)^{-1}`` gives (Kemeny & Snell 1960,
Grinstead & Snell, *Introduction to Probability*, section 11.2):

    expected steps to absorption   t = N 1
    absorption probabilities       B_abs = N B

computed here by linear solves, not by forming ``N``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from numpy.typing import ArrayLike, NDArray

from rl_envs.model import TabularModel, readonly
from rl_envs.solvers.graph import never_terminating
from rl_envs.solvers.tabular import ImproperPolicyError, policy_matrix

__all__ = ["Absorption", "absorbing_chain"]


@dataclass(frozen=True)
class Absorption:
    """How a chain ends.

    Attributes:
        steps: ``(S,)`` expected number of steps until a terminal state is entered (0 in
            terminal states).
        probabilities: ``(S, n_terminal)``: ``probabilities[s, j]`` is the probability that
            the chain started in ``s`` is absorbed in ``terminal_states[j]``.
        terminal_states: ``(n_terminal,)`` the terminal states, in index order.
    """

    steps: NDArray[np.float64]
    probabilities: NDArray[np.float64]
    terminal_states: NDArray[np.intp]

    def __post_init__(self) -> None:
        for name in ("steps", "probabilities", "terminal_states"):
            object.__setattr__(self, name, readonly(getattr(self, name)))

    def __reduce__(self) -> tuple:  # pickle and deepcopy rebuild it read-only, via __init__
        return (self.__class__, (self.steps, self.probabilities, self.terminal_states))


def absorbing_chain(model: TabularModel, policy: ArrayLike | None = None) -> Absorption:
    """Expected steps to absorption and absorption probabilities of ``model`` under ``policy``.

    ``policy`` is as in :func:`~rl_envs.solvers.policy_evaluation` (``(S,)`` actions or
    ``(S, A)`` probabilities); it may be omitted for a one-action model (a Markov chain).
    If the chain is not absorbed with probability 1 from some state (no terminal state, or a
    closed class of non-terminal states) this raises
    :class:`~rl_envs.solvers.ImproperPolicyError` naming those states, since their expected
    number of steps is infinite.
    """
    if policy is None:
        if model.n_actions != 1:
            raise ValueError(
                f"policy is required for a model with {model.n_actions} actions "
                "(it may be omitted only for a one-action model, a Markov chain)"
            )
        policy = np.zeros(model.n_states, dtype=np.int64)
    pi = policy_matrix(model, policy)
    P_pi = model.policy_chain(pi)
    stuck = never_terminating(P_pi, model.terminal)
    if stuck.size:
        shown = ", ".join(str(s) for s in stuck[:10]) + (", ..." if stuck.size > 10 else "")
        raise ImproperPolicyError(
            f"the chain is never absorbed from state(s) {shown}: no terminal state is reachable "
            "from there, so the expected number of steps is infinite"
        )
    live = np.flatnonzero(~model.terminal)
    ends = np.flatnonzero(model.terminal)
    S = model.n_states
    steps = np.zeros(S)
    probabilities = np.zeros((S, ends.size))
    probabilities[ends, np.arange(ends.size)] = 1.0
    if live.size:
        if model.is_sparse:
            block = P_pi[live]
            rhs = np.column_stack([np.ones(live.size), block[:, ends].toarray()])
            I_minus_Q = scipy.sparse.identity(live.size, format="csc") - block[:, live].tocsc()
            x = scipy.sparse.linalg.splu(I_minus_Q).solve(rhs)
        else:
            rhs = np.column_stack([np.ones(live.size), P_pi[np.ix_(live, ends)]])
            x = scipy.linalg.solve(np.eye(live.size) - P_pi[np.ix_(live, live)], rhs)
        steps[live] = x[:, 0]
        probabilities[live] = x[:, 1:]
    return Absorption(steps=steps, probabilities=probabilities, terminal_states=ends)

"""Géron's three-state MDP (Figure 18-8) and four-state Markov chain (Figure 18-7)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from rl_envs.envs.base import TabularEnv, check_reward
from rl_envs.envs.grid import GridLayout
from rl_envs.model import TabularModel

#: Figure 18-8 as Géron's code writes it: ``T[s][a][s']``, None for an unavailable action.
_T = (
    ((0.7, 0.3, 0.0), (1.0, 0.0, 0.0), (0.8, 0.2, 0.0)),
    ((0.0, 1.0, 0.0), None, (0.0, 0.0, 1.0)),
    (None, (0.8, 0.1, 0.1), None),
)
#: Available actions per state (Géron's ``possible_actions``).
POSSIBLE_ACTIONS = ((0, 1, 2), (0, 2), (1,))
#: Figure 18-7: ``P[s][s']``; s3 is terminal.
MARKOV_CHAIN = (
    (0.7, 0.2, 0.0, 0.1),
    (0.0, 0.0, 0.9, 0.1),
    (0.0, 1.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, 1.0),
)


def three_state_mdp_model(
    *, reward_s0: float = 10.0, reward_fire: float = -50.0, reward_s2: float = 40.0
) -> TabularModel:
    """The exact model of Géron's Figure 18-8.

    s0: a0 stays with probability 0.7 and pays ``reward_s0`` (+10) when it does, else goes
    to s1; a1 stays (nothing); a2 stays with probability 0.8, else goes to s1. s1: a0 stays
    put; a2 goes "through the fire" to s2 (``reward_fire``, −50). s2: a1 goes back to s0
    with probability 0.8 (``reward_s2``, +40), to s1 or stays with 0.1 each.

    The action sets are A(s0) = {a0, a1, a2}, A(s1) = {a0, a2}, A(s2) = {a1}
    (``action_mask``). An unavailable action does what an available one of the same state
    does (s1's a1 stays put like a0; s2's a0 and a2 do what a1 does), so an agent that
    ignores the mask can still act; a duplicate of an available action cannot change v*.
    """
    rewards = {
        "reward_s0": check_reward("reward_s0", reward_s0),
        "reward_fire": check_reward("reward_fire", reward_fire),
        "reward_s2": check_reward("reward_s2", reward_s2),
    }
    stand_in = {1: {1: 0}, 2: {0: 1, 2: 1}}  # unavailable action -> the available one it copies
    P = np.zeros((3, 3, 3))
    R = np.zeros((3, 3, 3))
    for s in range(3):
        for a in range(3):
            P[s, a] = _T[s][stand_in.get(s, {}).get(a, a)]
    R[0, 0, 0] = rewards["reward_s0"]
    R[1, 2, 2] = rewards["reward_fire"]
    R[2, :, 0] = rewards["reward_s2"]
    mask = np.zeros((3, 3), bool)
    for s, actions in enumerate(POSSIBLE_ACTIONS):
        mask[s, list(actions)] = True
    return TabularModel(
        P=P,
        R=R,
        terminal=np.zeros(3, bool),
        initial=np.full(3, 1.0 / 3.0),
        action_mask=mask,
        state_names=("s0", "s1", "s2"),
        action_names=("a0", "a1", "a2"),
    )


def markov_chain_model() -> TabularModel:
    """Géron's Figure 18-7 as a one-action model: s3 is terminal, every step rewards −1.

    With the reward −1 per step, ``policy_evaluation(model, policy=0, gamma=1)`` is minus
    the expected number of steps to absorption;
    :func:`~rl_envs.solvers.absorbing_chain` gives those steps and the absorption
    probabilities directly.
    """
    P = np.array(MARKOV_CHAIN, dtype=float)[:, None, :]
    terminal = np.array([False, False, False, True])
    R = np.where(terminal[:, None, None], 0.0, -np.ones_like(P))
    return TabularModel(
        P=P,
        R=R,
        terminal=terminal,
        initial=np.array([1.0, 0.0, 0.0, 0.0]),
        state_names=("s0", "s1", "s2", "s3"),
        action_names=("step",),
    )


class ThreeStateMDPEnv(TabularEnv):
    """Géron's three-state MDP (Hands-On Machine Learning, Figure 18-8).

    ## Description
    Three states and state-dependent action sets. In s0 the agent can collect +10 with
    a0 (it stays with probability 0.7, else drifts to s1); in s1 it can stay put (a0) or
    go through the fire (a2: −50, to s2); s2 has only a1, which returns to s0 with
    probability 0.8 paying +40. The task is continuing and discounted: with γ = 0.90 the
    optimal policy stays put in s1, with γ = 0.95 it goes through the fire.

    Géron runs 50 sweeps of Q-value iteration. For γ = 0.90 the sweeps have converged
    (within 3.4e-9 of the fixed point; Q*(s0, a0) = 700/37 = 18.9189189). For γ = 0.95 they
    have not: his printed Q(s0, a0) = 21.733 is 0.166 below the exact Q*(s0, a0) =
    21.8992500 (same optimal actions). The exact fixed point is what
    :func:`~rl_envs.solvers.value_iteration` returns.

    ## Action Space
    ``Discrete(3)``: a0, a1, a2. Available: A(s0) = {a0, a1, a2}, A(s1) = {a0, a2},
    A(s2) = {a1}, given as ``info["action_mask"]`` and by ``action_masks()``. An unavailable
    action does what an available action of that state does (s1: a1 = a0; s2: a0 = a2 = a1).

    ## Observation Space
    ``Discrete(3)``: the state index.

    ## Rewards
    +10 for s0 -a0-> s0, −50 for s1 -a2-> s2, +40 for s2 -a1-> s0; 0 otherwise.

    ## Starting State
    Uniform over s0, s1, s2, as in every continuing RLBasics task, so that a learner sees
    every state whatever its policy (Géron's Q-learning runs one long random walk from s0
    instead; the start distribution does not change Q*).

    ## Episode End
    Never terminates. ``gymnasium.make`` truncates after 200 steps.

    ## Arguments
    ``reward_s0=10``, ``reward_fire=-50``, ``reward_s2=40``, ``gamma=0.9``, ``render_mode``.

    ## References
    Géron, Hands-On Machine Learning (2nd/3rd ed.), chapter 18, Figures 18-7 to 18-9 and
    Equations 18-3 (Q-value iteration) and 18-5 (Q-learning). Lecture deck 002.

    ## Version History
    * v0: initial version.
    """

    source = "Géron, Hands-On ML, Figure 18-8"
    action_symbols = "012"
    colors: ClassVar[dict[str, tuple[int, int, int]]] = {
        "0": (120, 200, 120),
        "1": (230, 170, 90),
        "2": (120, 160, 230),
    }

    def __init__(
        self,
        *,
        reward_s0: float = 10.0,
        reward_fire: float = -50.0,
        reward_s2: float = 40.0,
        gamma: float = 0.9,
        render_mode: str | None = None,
    ) -> None:
        model = three_state_mdp_model(
            reward_s0=reward_s0, reward_fire=reward_fire, reward_s2=reward_s2
        )
        super().__init__(
            model, GridLayout.parse(["012"], allowed="012"), gamma=gamma, render_mode=render_mode
        )

    def ansi_frame(self) -> str:
        return f"state: s{self.s}\n"

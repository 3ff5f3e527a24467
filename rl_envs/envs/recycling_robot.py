"""Sutton & Barto's recycling robot (Example 3.3)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from rl_envs.envs.base import TabularEnv, check_range, check_reward
from rl_envs.envs.grid import GridLayout
from rl_envs.model import TabularModel

HIGH, LOW = 0, 1
SEARCH, WAIT, RECHARGE = 0, 1, 2


def recycling_robot_model(
    *,
    alpha: float = 0.8,
    beta: float = 0.4,
    r_search: float = 2.0,
    r_wait: float = 1.0,
    rescue_reward: float = -3.0,
) -> TabularModel:
    """The exact model of Example 3.3, with recharge unavailable in ``high``.

    Searching from high keeps the battery high with probability ``alpha``; searching from
    low keeps it low with probability ``beta``, and otherwise the battery runs flat: the
    robot is rescued (``rescue_reward``) and put back to high. Waiting never changes the
    battery; recharging takes low to high with reward 0. The table is the book's
    transition table (Example 3.3) row for row.

    ``recharge`` in ``high`` is not in A(high) and is masked. Its row still has to say what
    happens if an agent that ignores masks takes it: the battery is already full, so the
    robot stays at its base and waits (the same transition and reward as ``wait``). An
    action identical to an available one cannot change v*, for any parameters: the
    maximum in the Bellman optimality equation is over the same numbers.
    """
    alpha = check_range("alpha", alpha, 0.0, 1.0)
    beta = check_range("beta", beta, 0.0, 1.0)
    r_search = check_reward("r_search", r_search)
    r_wait = check_reward("r_wait", r_wait)
    rescue_reward = check_reward("rescue_reward", rescue_reward)
    P = np.zeros((2, 3, 2))
    R = np.zeros((2, 3, 2))
    P[HIGH, SEARCH] = alpha, 1.0 - alpha
    R[HIGH, SEARCH] = r_search, r_search
    P[LOW, SEARCH] = 1.0 - beta, beta
    R[LOW, SEARCH] = rescue_reward, r_search
    P[HIGH, WAIT, HIGH] = P[LOW, WAIT, LOW] = 1.0
    R[HIGH, WAIT, HIGH] = R[LOW, WAIT, LOW] = r_wait
    P[LOW, RECHARGE, HIGH] = 1.0
    P[HIGH, RECHARGE] = P[HIGH, WAIT]
    R[HIGH, RECHARGE] = R[HIGH, WAIT]
    mask = np.ones((2, 3), bool)
    mask[HIGH, RECHARGE] = False
    return TabularModel(
        P=P,
        R=R,
        terminal=np.zeros(2, bool),
        initial=np.full(2, 0.5),
        action_mask=mask,
        state_names=("high", "low"),
        action_names=("search", "wait", "recharge"),
    )


class RecyclingRobotEnv(TabularEnv):
    """The recycling robot MDP (Sutton & Barto, Example 3.3).

    ## Description
    A mobile robot collects empty cans. Its state is its battery level, high or low. In
    each state it can search for cans, wait for someone to bring one, or (only when low)
    recharge. Searching pays ``r_search`` but may run the battery down: from high it stays
    high with probability ``alpha``; from low it stays low with probability ``beta``, and
    otherwise the battery is flat, the robot has to be rescued (``rescue_reward``) and is
    recharged to high. Waiting pays ``r_wait`` and keeps the battery level. The task is
    continuing, discounted with γ = 0.9.

    The book gives no numbers for alpha, beta, r_search and r_wait (only r_search > r_wait
    and the rescue's -3); the defaults 0.8, 0.4, 2, 1 are ours, chosen so that the optimal
    policy searches when high and recharges when low.

    Recharge is not in A(high) = {search, wait}: ``model.action_mask`` marks it, exact
    solvers never choose it, and ``action_masks()`` hands the mask to sb3-contrib's
    MaskablePPO. So that unmasked learners (DQN) can still act, recharge in high does what
    wait does (a full battery cannot be charged); a duplicate of an available action leaves
    v* unchanged, so the exact solution is the book's problem.

    ## Action Space
    ``Discrete(3)``: 0 = search, 1 = wait, 2 = recharge.

    ## Observation Space
    ``Discrete(2)``: 0 = high, 1 = low.

    ## Rewards
    ``r_search`` (2) per search that does not flatten the battery, ``r_wait`` (1) per wait,
    ``rescue_reward`` (-3) when searching flattens it, 0 for recharging.

    ## Starting State
    High or low with probability 1/2 each.

    ## Episode End
    Never terminates. ``gymnasium.make`` truncates after 100 steps.

    ## Arguments
    ``alpha=0.8``, ``beta=0.4``, ``r_search=2``, ``r_wait=1``, ``rescue_reward=-3``,
    ``gamma=0.9``, ``render_mode``.

    ## References
    Sutton & Barto (2018), Example 3.3 (transition table and graph), Example 3.9 (its
    Bellman optimality equations). Lecture deck: Sutton's slides, ch. 3 (003).

    ## Version History
    * v0: initial version.
    """

    source = "Sutton & Barto (2018), Example 3.3 / 3.9"
    action_symbols = "SWR"
    colors: ClassVar[dict[str, tuple[int, int, int]]] = {"H": (120, 200, 120), "L": (230, 170, 90)}

    def __init__(
        self,
        *,
        alpha: float = 0.8,
        beta: float = 0.4,
        r_search: float = 2.0,
        r_wait: float = 1.0,
        rescue_reward: float = -3.0,
        gamma: float = 0.9,
        render_mode: str | None = None,
    ) -> None:
        model = recycling_robot_model(
            alpha=alpha, beta=beta, r_search=r_search, r_wait=r_wait, rescue_reward=rescue_reward
        )
        super().__init__(
            model, GridLayout.parse(["HL"], allowed="HL"), gamma=gamma, render_mode=render_mode
        )

    def ansi_frame(self) -> str:
        return f"battery: {self.model.state_names[self.s]}\n"

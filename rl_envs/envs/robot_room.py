"""Russell & Norvig's 4x3 "robot in a room" with slippery moves."""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from rl_envs.envs.base import TabularEnv, check_range, check_reward
from rl_envs.envs.grid import ARROWS, MAX_BUILD_BYTES, GridLayout
from rl_envs.model import TabularModel

#: Figure 17.1: wall at (row 1, col 1), +1 at (0, 3), -1 at (1, 3), start at (2, 0).
ROBOT_ROOM_DESC = (
    "...+",
    ".#.-",
    "S...",
)
_ALLOWED = ".#S+-"


def robot_room_model(
    desc: Sequence[str] = ROBOT_ROOM_DESC,
    *,
    step_reward: float = -0.04,
    goal_reward: float = 1.0,
    pit_reward: float = -1.0,
    p_intended: float = 0.8,
    max_bytes: int | None = MAX_BUILD_BYTES,
) -> TabularModel:
    """The exact model of the 4x3 world.

    The intended move happens with ``p_intended``; each of the two perpendicular moves with
    ``(1 - p_intended) / 2``. A move into a wall or off the grid stays. Every step pays
    ``step_reward``; the step that enters ``+`` (``-``) additionally pays ``goal_reward``
    (``pit_reward``), and both end the episode.

    ``desc`` is a list of row strings (or of lists of one-character strings). A room whose
    build would need more than ``max_bytes`` of memory (default
    :data:`~rl_envs.envs.grid.MAX_BUILD_BYTES`, 4 GiB; ``None``: no bound) is refused
    before anything is allocated (:meth:`~rl_envs.envs.grid.GridLayout.parse`).
    """
    return _robot_room(
        desc,
        step_reward=step_reward,
        goal_reward=goal_reward,
        pit_reward=pit_reward,
        p_intended=p_intended,
        max_bytes=max_bytes,
    )[0]


def _robot_room(
    desc: Sequence[str],
    *,
    step_reward: float,
    goal_reward: float,
    pit_reward: float,
    p_intended: float,
    max_bytes: int | None,
) -> tuple[TabularModel, GridLayout]:
    """:func:`robot_room_model` and the layout it parsed ``desc`` into (the env keeps both)."""
    p_intended = check_range("p_intended", p_intended, 0.0, 1.0)
    step_reward = check_reward("step_reward", step_reward)
    goal_reward = check_reward("goal_reward", goal_reward)
    pit_reward = check_reward("pit_reward", pit_reward)
    layout = GridLayout.parse(desc, allowed=_ALLOWED, outcomes=3, max_bytes=max_bytes)
    if len(layout.states_with("S")) != 1:
        raise ValueError(
            f"desc must have exactly one start 'S', got {len(layout.states_with('S'))}"
        )
    if len(layout.states_with("+-")) == 0:
        raise ValueError("desc must have at least one terminal cell '+' or '-'")
    S = layout.n_states
    nxt, _ = layout.moves()
    p_side = (1.0 - p_intended) / 2.0
    bonus = np.zeros(S)
    bonus[layout.states_with("+")] = goal_reward
    bonus[layout.states_with("-")] = pit_reward
    # outcome k of action a: the intended move, then the two slips at right angles; two
    # slips may land on the same cell (both into walls: stay), and the model adds them
    turned = [(np.arange(4) + turn) % 4 for turn in (0, 1, -1)]
    t = np.stack([nxt[:, cols] for cols in turned], axis=2)
    del nxt
    model = layout.model(
        t,
        np.array([p_intended, p_side, p_side]),
        step_reward + bonus[t],
        terminal=np.isin(layout.chars, ["+", "-"]),
        initial=(layout.chars == "S").astype(float),
    )
    return model, layout


class RobotRoomEnv(TabularEnv):
    """The 4x3 stochastic world of Russell & Norvig (Figure 17.1).

    ## Description
    A robot moves in a 4x3 room with one inner wall. Each move goes in the intended
    direction with probability 0.8 and at right angles to it with probability 0.1 each; a
    move into a wall or the border leaves the robot where it is. Two exits end the
    episode: +1 (top right) and -1 (below it). Every step costs 0.04, so with γ = 1 the
    exact state values are the utilities of Figure 17.3 (0.812 ... 0.388) and the optimal
    policy is Figure 17.2(a)'s. ``step_reward`` moves the policy through the regimes of
    Figure 17.2(b): at -2 (the deck's second setting) life is so painful that the robot heads
    for the nearest exit, even the -1.

    Russell & Norvig write the reward as R(s) for being in a state, with R = ±1 in the
    exits; here rewards belong to transitions: leaving any non-terminal state pays
    ``step_reward`` and entering an exit pays its ±1 on top. Summed along an episode the two
    are the same, so the values agree exactly.

    Layout ``desc``: ``S`` start, ``.`` cell, ``#`` wall, ``+`` goal exit, ``-`` pit exit.

    ## Action Space
    ``Discrete(4)``: 0 = up, 1 = right, 2 = down, 3 = left.

    ## Observation Space
    ``Discrete(11)``: the 11 free cells numbered row-major from the top-left, skipping the
    wall (state 3 is +1, 6 is -1, 7 is the start).

    ## Rewards
    ``step_reward`` (-0.04) per step, plus ``goal_reward`` (+1) or ``pit_reward`` (-1) on
    the step into an exit.

    ## Starting State
    The start cell (row 2, col 0), as in the book.

    ## Episode End
    Terminates on entering either exit. ``gymnasium.make`` truncates after 100 steps.

    ## Arguments
    ``desc``, ``step_reward=-0.04``, ``goal_reward=1``, ``pit_reward=-1``,
    ``p_intended=0.8``, ``gamma=1.0``, ``render_mode``, ``max_bytes`` (the largest build
    allowed, see :func:`robot_room_model`).

    ## References
    Russell & Norvig, *Artificial Intelligence: A Modern Approach*, 3rd ed. (2010), section
    17.1, Figures 17.1–17.3. Lecture deck: CS6482 "RL: the basics" (000), "Robot in a room".
    The deck calls the world "12 cells" (the wall included) and lists a reward of -0.04 "for
    each step otherwise", as the book does.

    ## Version History
    * v0: initial version.
    """

    source = "Russell & Norvig (2010), section 17.1, Figures 17.1-17.3"
    action_symbols = ARROWS
    colors: ClassVar[dict[str, tuple[int, int, int]]] = {
        ".": (235, 235, 235),
        "S": (220, 220, 160),
        "+": (120, 200, 120),
        "-": (220, 120, 120),
    }

    def __init__(
        self,
        desc: Sequence[str] = ROBOT_ROOM_DESC,
        *,
        step_reward: float = -0.04,
        goal_reward: float = 1.0,
        pit_reward: float = -1.0,
        p_intended: float = 0.8,
        gamma: float = 1.0,
        render_mode: str | None = None,
        max_bytes: int | None = MAX_BUILD_BYTES,
    ) -> None:
        model, layout = _robot_room(
            desc,
            step_reward=step_reward,
            goal_reward=goal_reward,
            pit_reward=pit_reward,
            p_intended=p_intended,
            max_bytes=max_bytes,
        )
        super().__init__(model, layout, gamma=gamma, render_mode=render_mode)

"""Tic-tac-toe against a fixed imperfect opponent (Sutton & Barto, section 1.5; deck 003).

The opponent's policy is fixed, so for the agent the game is an MDP: its states are the
positions where X is to move, plus the final positions. Everything here is computed on all
3^9 codes of a board at once (``code = Σ_i cell_i 3^i``, cell 0 top-left, row-major; 0 empty,
1 X, 2 O): which positions play can reach, who has won, the game-theoretic (minimax) value
of every position, and the exact model.
"""

from __future__ import annotations

import functools
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rl_envs.checks import check_choice, check_int
from rl_envs.envs.base import TabularEnv, check_options, check_range, check_reward
from rl_envs.model import TabularModel

EMPTY, CROSS, NOUGHT = 0, 1, 2
#: The eight lines of three cells.
LINES = np.array(
    [[0, 1, 2], [3, 4, 5], [6, 7, 8], [0, 3, 6], [1, 4, 7], [2, 5, 8], [0, 4, 8], [2, 4, 6]]
)
POW3 = 3 ** np.arange(9)
N_CODES = 3**9
OPPONENTS = ("random", "epsilon-best")
_MARKS = ".XO"


def _all_boards() -> NDArray[np.int64]:
    return (np.arange(N_CODES)[:, None] // POW3) % 3  # (3^9, 9)


def _has_line(boards: NDArray[np.int64], player: int) -> NDArray[np.bool_]:
    return (boards[:, LINES] == player).all(axis=2).any(axis=1)


@functools.cache
def game() -> dict[str, NDArray]:
    """Facts about every board code, computed once.

    Keys (arrays over the 3^9 codes): ``boards`` ``(3^9, 9)``; ``reachable`` (reached by
    legal play from the empty board, X first, stopping at a win or a full board);
    ``x_won``, ``o_won``, ``full``, ``final`` (won or full); ``x_to_move``; ``value``: the
    minimax value for X under perfect play by both sides (+1 X wins, 0 draw, −1 O wins).
    """
    boards = _all_boards()
    n_pieces = (boards != EMPTY).sum(axis=1)
    x_to_move = (boards == CROSS).sum(axis=1) == (boards == NOUGHT).sum(axis=1)
    x_won, o_won = _has_line(boards, CROSS), _has_line(boards, NOUGHT)
    full = n_pieces == 9
    final = x_won | o_won | full
    # breadth-first over plies: the children of the open positions of one ply
    reachable = np.zeros(N_CODES, bool)
    layer = np.array([0])
    for _ in range(10):
        reachable[layer] = True
        open_ = layer[~final[layer]]
        mark = np.where(x_to_move[open_], CROSS, NOUGHT)
        child = open_[:, None] + mark[:, None] * POW3[None, :]
        child = child[boards[open_] == EMPTY]
        layer = np.unique(child)
    # minimax values, from full boards back to the empty one
    value = np.where(x_won, 1, np.where(o_won, -1, 0)).astype(np.int64)
    for k in range(8, -1, -1):
        codes = np.flatnonzero(reachable & (n_pieces == k) & ~final)
        mark = np.where(x_to_move[codes], CROSS, NOUGHT)
        empty = boards[codes] == EMPTY
        child_value = value[codes[:, None] + (mark[:, None] * POW3[None, :]) * empty]
        best_x = np.where(empty, child_value, -2).max(axis=1)
        best_o = np.where(empty, child_value, 2).min(axis=1)
        value[codes] = np.where(x_to_move[codes], best_x, best_o)
    out = {
        "boards": boards,
        "reachable": reachable,
        "x_won": x_won,
        "o_won": o_won,
        "full": full,
        "final": final,
        "x_to_move": x_to_move,
        "value": value,
    }
    for arr in out.values():
        arr.setflags(write=False)
    return out


def opponent_policy(opponent: str = "random", epsilon: float | None = None) -> NDArray:
    """``(3^9, 9)`` probabilities of O's reply in every position where O is to move.

    ``"random"``: uniform over the empty cells. ``"epsilon-best"``: with probability
    ``1 − epsilon`` uniform over the minimax-best replies (those that minimise X's game
    value), with probability ``epsilon`` uniform over all empty cells (default 0.1).
    Rows of positions where O does not move are zero.
    """
    if opponent not in OPPONENTS:
        raise ValueError(f"opponent must be one of {OPPONENTS}, got {opponent!r}")
    if opponent == "random" and epsilon is not None:
        raise ValueError("epsilon applies only to opponent='epsilon-best'")
    g = game()
    o_moves = g["reachable"] & ~g["x_to_move"] & ~g["final"]
    empty = (g["boards"] == EMPTY) & o_moves[:, None]
    uniform = empty / np.maximum(empty.sum(axis=1, keepdims=True), 1)
    if opponent == "random":
        return uniform
    epsilon = check_range("epsilon", 0.1 if epsilon is None else epsilon, 0.0, 1.0)
    child_value = g["value"][np.arange(N_CODES)[:, None] + NOUGHT * POW3[None, :] * empty]
    worst_for_x = np.where(empty, child_value, 2).min(axis=1, keepdims=True)
    best = empty & (child_value == worst_for_x)
    best = best / np.maximum(best.sum(axis=1, keepdims=True), 1)
    return (1.0 - epsilon) * best + epsilon * uniform


@functools.cache
def _states() -> tuple[NDArray[np.int64], NDArray[np.int64], int]:
    """``(codes, state_of, n_live)``: model state -> board code (the forfeit state has
    code -1), board code -> model state (or -1), and the number of non-final states.

    States: the non-final X-to-move positions, then the final positions, each ordered by
    (number of pieces, code); the last state is the forfeit (an illegal move was played).
    """
    g = game()
    n_pieces = (g["boards"] != EMPTY).sum(axis=1)
    live = np.flatnonzero(g["reachable"] & g["x_to_move"] & ~g["final"])
    ends = np.flatnonzero(g["reachable"] & g["final"])
    live = live[np.lexsort((live, n_pieces[live]))]
    ends = ends[np.lexsort((ends, n_pieces[ends]))]
    codes = np.concatenate([live, ends, [-1]])
    state_of = np.full(N_CODES, -1, np.int64)
    state_of[codes[:-1]] = np.arange(codes.size - 1)
    for arr in (codes, state_of):
        arr.setflags(write=False)
    return codes, state_of, live.size


@functools.cache
def tic_tac_toe_model(
    *,
    opponent: str = "random",
    epsilon: float | None = None,
    reward_win: float = 1.0,
    reward_draw: float = 0.0,
    reward_loss: float = 0.0,
) -> TabularModel:
    """The exact model of the game for X against a fixed opponent (sparse, cached).

    Action ``a`` puts X on cell ``a``. If that wins or fills the board the game ends
    there; otherwise the opponent replies (:func:`opponent_policy`) and the game ends if O
    has won. A move onto an occupied cell is illegal and forfeits the game: the episode
    ends in the forfeit state with ``reward_loss``. With the defaults (win 1, draw and loss
    0) and γ = 1 the value of a position is X's probability of winning from it, the table
    of the deck's learner.
    """
    reward_win = check_reward("reward_win", reward_win)
    reward_draw = check_reward("reward_draw", reward_draw)
    reward_loss = check_reward("reward_loss", reward_loss)
    g = game()
    q = opponent_policy(opponent, epsilon)
    codes, state_of, n_live = _states()
    S, A = codes.size, 9
    forfeit = S - 1
    live = codes[:n_live]
    s_live = np.repeat(np.arange(n_live), A)
    a_live = np.tile(np.arange(A), n_live)
    legal = g["boards"][live].ravel() == EMPTY
    # illegal moves: forfeit
    parts = [(s_live[~legal], a_live[~legal], np.full((~legal).sum(), forfeit), 1.0, reward_loss)]
    s_ok, a_ok = s_live[legal], a_live[legal]
    after = live[s_ok] + CROSS * POW3[a_ok]
    ends = g["final"][after]
    r_end = np.where(g["x_won"][after], reward_win, reward_draw)
    parts.append((s_ok[ends], a_ok[ends], state_of[after[ends]], 1.0, r_end[ends]))
    # the opponent's replies
    i, c = np.nonzero(q[after[~ends]] > 0)
    after_open = after[~ends][i]
    reply = after_open + NOUGHT * POW3[c]
    r_reply = np.where(g["o_won"][reply], reward_loss, 0.0)
    parts.append((s_ok[~ends][i], a_ok[~ends][i], state_of[reply], q[after_open, c], r_reply))
    # final positions and the forfeit state absorb
    stay = np.repeat(np.arange(n_live, S), A)
    parts.append((stay, np.tile(np.arange(A), S - n_live), stay, 1.0, 0.0))
    s, a, t, p, r = (
        np.concatenate([np.broadcast_to(part[k], np.shape(part[0])) for part in parts])
        for k in range(5)
    )
    mask = np.ones((S, A), bool)
    mask[:n_live] = legal.reshape(n_live, A)
    initial = np.zeros(S)
    initial[state_of[0]] = 1.0
    return TabularModel.from_transitions(
        S,
        A,
        s,
        a,
        t,
        p,
        r,
        terminal=np.arange(S) >= n_live,
        initial=initial,
        action_mask=mask,
        action_names=tuple(f"cell {k}" for k in range(A)),
        sparse=True,
    )


def board_text(code: int) -> str:
    """Three lines ``X.O`` for a board code; the forfeit state (code −1) says so."""
    if code < 0:
        return "forfeit: X played on an occupied cell\n"
    cells = "".join(_MARKS[v] for v in game()["boards"][code])
    return "\n".join(cells[i : i + 3] for i in (0, 3, 6)) + "\n"


class TicTacToeEnv(TabularEnv):
    """## Description
    The game of tic-tac-toe from the agent's side: the agent plays X and moves first, a
    fixed opponent plays O. Sutton & Barto's introductory example (section 1.5, lecture
    deck 003): against an imperfect opponent, learn a table of winning probabilities.

    The opponent is part of the environment, so the game is a finite MDP whose exact
    :class:`~rl_envs.model.TabularModel` (``env.unwrapped.model``, sparse: 3,382 states) is
    what ``step`` samples. Its solution under γ = 1 is the probability of winning from each
    position under optimal play against this opponent. Play reaches 5,478 positions of the
    board (958 of them final), of which 2,423 are X-to-move positions where the game goes on.

    ## Action Space
    ``Discrete(9)``: the cell to put X on, row-major from the top-left (0 1 2 / 3 4 5 /
    6 7 8). The empty cells are the available actions: ``info["action_mask"]`` and
    ``action_masks()`` (sb3-contrib's MaskablePPO reads it). **An illegal move** (an occupied
    cell) forfeits: the episode terminates in the forfeit state with ``reward_loss``, as
    PettingZoo's tic-tac-toe does. An action outside 0..8 raises
    :class:`gymnasium.error.InvalidAction`.

    ## Observation Space
    ``Discrete(3382)``: the index of the position (X to move, or final, or the forfeit
    state). ``board()`` gives the position as a ``(3, 3)`` array (0 empty, 1 X, 2 O);
    ``state_of(board)`` maps a board back to its index.

    ## Rewards
    ``reward_win`` (1) when X completes a line, ``reward_draw`` (0) when X fills the board
    without a line, ``reward_loss`` (0) when O completes a line or X forfeits; 0 otherwise.
    Sutton & Barto count draws and losses alike as not winning.

    ## Starting State
    The empty board, or ``reset(options={"board": b})`` for any reachable position ``b``
    with X to move (``options={"state": s}`` for a state index; not both).

    ## Episode End
    Terminates when a player completes a line, the board is full, or X forfeits: at most 5
    moves of X. No time limit is needed.

    ## Arguments
    ``opponent="random"`` (uniform over empty cells) or ``"epsilon-best"`` (a minimax-best
    reply, uniform among ties, except with probability ``epsilon``, default 0.1, a uniform
    random one); ``reward_win=1``, ``reward_draw=0``, ``reward_loss=0``; ``gamma=1``;
    ``render_mode`` (``"ansi"``, ``"rgb_array"`` or ``"human"``).

    ## References
    Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), section 1.5
    and Figure 1.1; section 6.8 (afterstates). Lecture deck 003 ("An RL approach to
    tic-tac-toe"). The deck writes the backup as from "the state before our greedy move"
    to "the state after"; following the book's Figure 1.1 the table here holds values of
    positions after our moves (afterstates), see :meth:`afterstate`.

    ## Version History
    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["ansi", "rgb_array", "human"],
        "render_fps": 2,
    }
    source = "Sutton & Barto, section 1.5 (deck 003)"
    action_symbols = "012345678"
    reset_options = ("board", "state")

    def __init__(
        self,
        *,
        opponent: str = "random",
        epsilon: float | None = None,
        reward_win: float = 1.0,
        reward_draw: float = 0.0,
        reward_loss: float = 0.0,
        gamma: float = 1.0,
        render_mode: str | None = None,
    ) -> None:
        # numbers validated here so that the cached builder only sees hashable clean values
        model = tic_tac_toe_model(
            opponent=check_choice("opponent", opponent, OPPONENTS),
            epsilon=None if epsilon is None else check_range("epsilon", epsilon, 0.0, 1.0),
            reward_win=check_reward("reward_win", reward_win),
            reward_draw=check_reward("reward_draw", reward_draw),
            reward_loss=check_reward("reward_loss", reward_loss),
        )
        super().__init__(model, None, gamma=gamma, render_mode=render_mode)
        self._codes, self._state_of, self._n_live = _states()

    # ------------------------------------------------------------------ positions
    def board(self, state: int | None = None) -> NDArray[np.int64]:
        """The ``(3, 3)`` board of ``state`` (default: the current one); 0 empty, 1 X, 2 O.
        The forfeit state has no board of its own: all −1."""
        s = self.s if state is None else check_int("state", state, low=0, high=self._codes.size - 1)
        code = self._codes[s]
        if code < 0:
            return np.full((3, 3), -1, np.int64)
        return game()["boards"][code].reshape(3, 3).copy()

    def state_of(self, board: ArrayLike) -> int:
        """The state index of a ``(3, 3)`` or ``(9,)`` board of 0/1/2 that play can reach."""
        b = np.asarray(board)
        if b.size != 9 or b.dtype == np.bool_ or not np.isin(b, (EMPTY, CROSS, NOUGHT)).all():
            raise ValueError(f"board must be 9 cells of 0 (empty), 1 (X) or 2 (O), got {board!r}")
        code = int(b.ravel().astype(np.int64) @ POW3)
        s = int(self._state_of[code])
        if s < 0:
            g = game()
            why = "X is not to move" if g["reachable"][code] else "no legal game reaches it"
            raise ValueError(f"board {b.ravel().tolist()} is not a position of the agent: {why}")
        return s

    def afterstate(self, state: int, action: int) -> int:
        """The board code (0..3^9−1) of the position right after X plays ``action`` in
        ``state``, before the opponent replies: the states of the deck's value table."""
        try:
            s, a = check_int("state", state), check_int("action", action)
        except ValueError:
            s, a = -1, -1
        if not (0 <= s < self._n_live) or not (0 <= a < 9):
            raise ValueError(
                f"afterstate needs a non-final state in 0..{self._n_live - 1} and an action "
                f"in 0..8, got ({state!r}, {action!r})"
            )
        code = int(self._codes[s])
        if game()["boards"][code, a] != EMPTY:
            raise ValueError(f"cell {a} is occupied in state {s}: not a legal move")
        return code + CROSS * int(POW3[a])

    # ------------------------------------------------------------------ gymnasium API
    def start_state(self, options: dict[str, Any] | None) -> int | None:
        """``options={"board": b}`` starts from a board, ``{"state": s}`` from a state (not
        both: one start, given once)."""
        options = check_options(options, self.reset_options)
        if "board" in options and "state" in options:
            raise ValueError(
                "options takes 'board' or 'state', not both (they name the same start); got "
                f"board={options['board']!r} and state={options['state']!r}"
            )
        if "board" in options:
            s = self.state_of(options["board"])
            if self.model.terminal[s]:
                raise ValueError(
                    f"options['board'] is a final position (the game is over): "
                    f"{np.ravel(options['board']).tolist()}; start from one with X to move"
                )
            return s
        return super().start_state(options)

    def ansi_frame(self) -> str:
        return board_text(int(self._codes[self.s]))

    def rgb_frame(self) -> NDArray[np.uint8]:
        return _draw(self.board())


def _draw(board: NDArray[np.int64], cell: int = 48) -> NDArray[np.uint8]:
    """A ``(3·cell, 3·cell, 3)`` picture: grid lines, X as a cross, O as a ring."""
    img = np.full((3 * cell, 3 * cell, 3), 245, np.uint8)
    img[::cell, :] = img[:, ::cell] = img[-1, :] = img[:, -1] = 40
    yy, xx = np.mgrid[:cell, :cell] - (cell - 1) / 2
    cross = (np.abs(np.abs(yy) - np.abs(xx)) < cell * 0.06) & (np.abs(yy) < cell * 0.32)
    ring = np.abs(np.hypot(yy, xx) - cell * 0.3) < cell * 0.05
    for k, v in enumerate(board.ravel()):
        r, c = divmod(k, 3)
        tile = img[r * cell : (r + 1) * cell, c * cell : (c + 1) * cell]
        if v == CROSS:
            tile[cross] = (200, 50, 50)
        elif v == NOUGHT:
            tile[ring] = (50, 80, 200)
    return img

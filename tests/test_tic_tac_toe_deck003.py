"""Tic-tac-toe (deck 003, Sutton & Barto 1.5): the exact model against a plain game-tree
search written here independently (tuples, recursion, exact fractions), the env's API and
bad input, and the deck's learner judged against the exact winning probabilities."""

import functools
import json
from fractions import Fraction

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import InvalidAction

import rl_envs  # noqa: F401
from baselines import compare
from baselines.tabular import afterstate_td
from baselines.truth import TabularTruth
from rl_envs.cli import main
from rl_envs.envs.tic_tac_toe import game
from rl_envs.solvers import policy_iteration, value_iteration

ENV_ID = "RLBasics/TicTacToe-v0"
ROWS = ((0, 1, 2), (3, 4, 5), (6, 7, 8), (0, 3, 6), (1, 4, 7), (2, 5, 8), (0, 4, 8), (2, 4, 6))


# ---------------------------------------------------------------- a plain game-tree search
def winner(b):
    for i, j, k in ROWS:
        if b[i] != 0 and b[i] == b[j] == b[k]:
            return b[i]
    return 0


def empties(b):
    return [i for i in range(9) if b[i] == 0]


def play(b, i, mark):
    return (*b[:i], mark, *b[i + 1 :])


def over(b):
    return winner(b) != 0 or not empties(b)


def to_move(b):
    return 1 if b.count(1) == b.count(2) else 2


@functools.cache
def minimax(b):
    """The game value for X: +1 X wins, 0 draw, -1 O wins, both playing perfectly."""
    if over(b):
        return {1: 1, 2: -1, 0: 0}[winner(b)]
    children = [minimax(play(b, i, to_move(b))) for i in empties(b)]
    return max(children) if to_move(b) == 1 else min(children)


def opponent(after, epsilon):
    """O's reply distribution as {cell: Fraction}; epsilon None = uniformly random."""
    cells = empties(after)
    uniform = {c: Fraction(1, len(cells)) for c in cells}
    if epsilon is None:
        return uniform
    values = {c: minimax(play(after, c, 2)) for c in cells}
    best = [c for c in cells if values[c] == min(values.values())]
    return {
        c: epsilon * uniform[c] + (1 - epsilon) * (Fraction(1, len(best)) if c in best else 0)
        for c in cells
    }


def expectimax(epsilon):
    """Exact P(X wins) with X maximising it against the fixed opponent: (v, q) functions."""

    @functools.cache
    def q(b, i):
        after = play(b, i, 1)
        if winner(after) == 1:
            return Fraction(1)
        if not empties(after):
            return Fraction(0)
        total = Fraction(0)
        for c, p in opponent(after, epsilon).items():
            reply = play(after, c, 2)
            total += p * (0 if winner(reply) == 2 else v(reply))
        return total

    @functools.cache
    def v(b):
        return max(q(b, i) for i in empties(b))

    return v, q


def positions():
    seen, stack = set(), [(0,) * 9]
    while stack:
        b = stack.pop()
        if b in seen:
            continue
        seen.add(b)
        if not over(b):
            stack.extend(play(b, i, to_move(b)) for i in empties(b))
    return seen


# ---------------------------------------------------------------- the game and the model
def test_positions_match_the_standard_counts_and_a_plain_enumeration():
    plain = positions()
    finals = [b for b in plain if over(b)]
    # 5,478 positions reachable in play, 958 of them final: 626 won by X, 316 by O, 16 drawn
    assert len(plain) == 5478 and len(finals) == 958
    assert sum(winner(b) == 1 for b in finals) == 626
    assert sum(winner(b) == 2 for b in finals) == 316
    g = game()
    codes = {int(np.dot(b, 3 ** np.arange(9))) for b in plain}
    assert codes == set(np.flatnonzero(g["reachable"]).tolist())
    assert int((g["reachable"] & g["final"]).sum()) == 958
    # perfect play from the empty board is a draw
    assert minimax((0,) * 9) == 0 and g["value"][0] == 0
    m = gym.make(ENV_ID).unwrapped.model
    live_x = sum(1 for b in plain if not over(b) and to_move(b) == 1)
    assert live_x == 2423 and m.n_states == 2423 + 958 + 1 and m.is_sparse


@pytest.mark.parametrize(
    ("kwargs", "epsilon"),
    [({}, None), ({"opponent": "epsilon-best", "epsilon": 0.1}, Fraction(1, 10))],
    ids=["random", "epsilon-best-0.1"],
)
def test_exact_solution_equals_a_plain_expectimax_on_every_position(kwargs, epsilon):
    env = gym.make(ENV_ID, **kwargs).unwrapped
    sol = value_iteration(env.model, gamma=1.0)
    pi = policy_iteration(env.model, gamma=1.0)
    np.testing.assert_allclose(sol.V, pi.V, atol=1e-12)
    v, q = expectimax(epsilon)
    live = np.flatnonzero(~env.model.terminal)
    for s in live:
        b = tuple(env.board(s).ravel().tolist())
        assert sol.V[s] == pytest.approx(float(v(b)), abs=1e-12)
        for i in empties(b):
            assert sol.Q[s, i] == pytest.approx(float(q(b, i)), abs=1e-12)
        assert np.isneginf(sol.Q[s, [i for i in range(9) if b[i]]]).all()


def test_pinned_winning_probabilities_from_the_empty_board():
    v, q = expectimax(None)
    empty = (0,) * 9
    # against the random opponent: a corner first wins with 191/192, the centre 95/96,
    # an edge less (computed exactly by the search above)
    assert v(empty) == Fraction(191, 192) and q(empty, 4) == Fraction(95, 96)
    sol = value_iteration(gym.make(ENV_ID).unwrapped.model, gamma=1.0)
    assert sol.V[0] == pytest.approx(191 / 192, abs=1e-12)
    np.testing.assert_array_equal(np.flatnonzero(sol.optimal_actions[0]), [0, 2, 6, 8])
    # a perfect opponent (epsilon 0) never lets X win from the empty board
    perfect = gym.make(ENV_ID, opponent="epsilon-best", epsilon=0.0).unwrapped.model
    assert value_iteration(perfect, gamma=1.0).V[0] == 0.0


def test_rewards_other_than_win_probability():
    # win 1, draw 0.5, loss -1: against a perfect opponent the best is a draw
    env = gym.make(
        ENV_ID, opponent="epsilon-best", epsilon=0.0, reward_draw=0.5, reward_loss=-1.0
    ).unwrapped
    assert value_iteration(env.model, gamma=1.0).V[0] == pytest.approx(0.5)


# ---------------------------------------------------------------- the env
def test_boards_and_state_indices_round_trip():
    env = gym.make(ENV_ID).unwrapped
    for s in range(env.model.n_states - 1):  # the last state is the forfeit
        assert env.state_of(env.board(s)) == s
    assert (env.board(env.model.n_states - 1) == -1).all()


def test_a_game_step_by_step_and_the_illegal_move_forfeits():
    env = gym.make(ENV_ID, render_mode="ansi")
    s, info = env.reset(seed=0)
    assert s == 0 and info["action_mask"].all() and env.render() == "...\n...\n...\n"
    s, r, terminated, truncated, info = env.step(4)
    board = env.unwrapped.board()
    assert board[1, 1] == 1 and (board == 2).sum() == 1 and not terminated
    np.testing.assert_array_equal(info["action_mask"], board.ravel() == 0)
    occupied = int(np.flatnonzero(board.ravel())[0])
    s, r, terminated, truncated, info = env.step(occupied)
    assert terminated and not truncated and r == 0.0
    assert s == env.unwrapped.model.n_states - 1 and "forfeit" in env.render()
    frame = gym.make(ENV_ID, render_mode="rgb_array")
    frame.reset(seed=0)
    frame.step(0)
    img = frame.render()
    assert img.shape == (144, 144, 3) and img.dtype == np.uint8


def test_an_illegal_move_pays_reward_loss():
    env = gym.make(ENV_ID, reward_loss=-1.0)
    env.reset(seed=0, options={"board": [[1, 2, 0], [0, 0, 0], [0, 0, 0]]})
    assert env.step(1)[1:3] == (-1.0, True)


def test_a_win_ends_the_game_with_reward_win():
    env = gym.make(ENV_ID)
    s, _ = env.reset(seed=0, options={"board": [[1, 1, 0], [2, 2, 0], [0, 0, 0]]})
    assert s == env.unwrapped.state_of([1, 1, 0, 2, 2, 0, 0, 0, 0])
    _, r, terminated, _, _ = env.step(2)
    assert (r, terminated) == (1.0, True) and env.unwrapped.board()[0].tolist() == [1, 1, 1]


@pytest.mark.parametrize(
    ("board", "match"),
    [
        ([[1, 0, 0], [0, 0, 0], [0, 0, 0]], "not a position of the agent: X is not to move"),
        ([[1, 1, 1], [2, 2, 0], [0, 0, 0]], r"is a final position \(the game is over\)"),
        ([[1, 1, 1], [0, 0, 0], [0, 0, 0]], "no legal game reaches it"),
        ([[3, 0, 0], [0, 0, 0], [0, 0, 0]], r"board must be 9 cells of 0 \(empty\)"),
        ([1, 2], r"board must be 9 cells"),
    ],
)
def test_an_illegal_board_is_named(board, match):
    env = gym.make(ENV_ID)
    with pytest.raises(ValueError, match=match):
        env.reset(options={"board": board})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"opponent": "perfect"}, r"opponent must be one of \['random', 'epsilon-best'\]"),
        ({"opponent": "epsilon-best", "epsilon": 1.5}, r"epsilon must be a finite number in \["),
        ({"epsilon": 0.2}, "epsilon applies only to opponent='epsilon-best'"),
        ({"reward_win": float("nan")}, "reward_win must be a finite number"),
        ({"gamma": 1.5}, r"gamma must be a finite number in \[0, 1\]"),
    ],
)
def test_bad_arguments_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(ENV_ID, **kwargs)


def test_actions_outside_the_board_and_afterstates_of_illegal_moves():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    with pytest.raises(InvalidAction, match=r"action must be in 0..8, got 9"):
        env.step(9)
    base = env.unwrapped
    assert base.afterstate(0, 4) == 3**4
    env.step(4)
    with pytest.raises(ValueError, match="cell 4 is occupied"):
        base.afterstate(base.s, 4)
    with pytest.raises(ValueError, match="non-final state"):
        base.afterstate(base.model.n_states - 1, 0)


# ---------------------------------------------------------------- the deck's learner
@pytest.mark.parametrize(
    ("kwargs", "tol"),
    [({}, 0.05), ({"opponent": "epsilon-best", "epsilon": 0.1}, 0.15)],
    ids=["random", "epsilon-best-0.1"],
)
def test_the_decks_learner_reaches_the_exact_winning_probability(kwargs, tol):
    env = gym.make(ENV_ID, **kwargs)
    truth = TabularTruth.from_env(env)
    result = afterstate_td(env, steps=100_000, rng=np.random.default_rng(0))
    m = truth.judge(result.learned()).metrics
    # the greedy policy's exact winning probability is the optimum (seed 0), and on the
    # positions it reaches it is optimal and its values are close to the exact ones
    assert m["return_greedy"] == pytest.approx(m["return_optimal"], abs=1e-9)
    assert m["policy_agreement_on_policy"] == 1.0
    assert m["value_error_on_policy_max"] < tol
    # the values it learned are winning probabilities: inside [0, 1] (start value 0.5)
    Q = result.Q[~env.unwrapped.model.terminal]
    assert Q.min() >= 0.0 and Q.max() <= 1.0


def test_the_decks_constant_step_size_gets_close():
    env = gym.make(ENV_ID)
    truth = TabularTruth.from_env(env)
    result = afterstate_td(
        env, steps=100_000, rng=np.random.default_rng(0), alpha_decay=0.0, alpha=0.1
    )
    m = truth.judge(result.learned()).metrics
    assert m["normalized_score"] > 0.95 and m["return_greedy"] > 0.98


def test_exploratory_moves_back_nothing_up():
    # epsilon 1: every move is exploratory, so only the final afterstates learn
    env = gym.make(ENV_ID)
    result = afterstate_td(env, steps=5_000, rng=np.random.default_rng(0), epsilon=1.0)
    first_moves = result.Q[0]  # afterstates of the first move: never final, never backed up
    np.testing.assert_array_equal(first_moves, 0.5)


def test_afterstate_td_needs_afterstates():
    with pytest.raises(TypeError, match="afterstate-td needs an env with afterstate"):
        afterstate_td(gym.make("RLBasics/GridWorld-v0"), steps=10, rng=np.random.default_rng(0))


def test_compare_runs_the_decks_learner(tmp_path, capsys):
    code = main(
        [
            "compare",
            ENV_ID,
            "--algo",
            "afterstate-td",
            "--timesteps",
            "20000",
            "--json",
            "--no-progress",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["return_optimal"] == pytest.approx(191 / 192)
    assert out["states_on_policy"] > 50 and out["normalized_score"] > 0.8
    report = (tmp_path / "report.txt").read_text()
    assert "start state 0:" in report and "cell 4" in report
    assert not (tmp_path / "values.png").exists()  # positions are not cells of a grid
    r = compare(ENV_ID, algo="afterstate-td", timesteps=2000, hyperparams={"epsilon": 0.2})
    assert r.curve[-1]["timesteps"] == 2000


def test_solve_prints_the_first_move(capsys):
    assert (
        main(["solve", ENV_ID, "--kwarg", "opponent=epsilon-best", "--kwarg", "epsilon=0.1"]) == 0
    )
    text = capsys.readouterr().out
    assert "cell 4     0.234755  optimal" in text
    assert main(["solve", ENV_ID, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["V_grid"] is None and out["return"] == pytest.approx(191 / 192)

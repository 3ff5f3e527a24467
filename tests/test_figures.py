"""The figures are fit for a slide (issue 18): what each marks, labels and shares is in its
axes. ``plots._save_figure`` is wrapped so that a test keeps the figure it would close."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rl_envs  # noqa: F401  (registers the envs)
from baselines import plots
from baselines.compare import compare, truth_for
from rl_envs.text import CELL_SEPARATOR, policy_symbols, symbol_grid


@pytest.fixture
def figures(monkeypatch):
    """The figures drawn in the test, kept open (and still saved)."""
    kept = []
    save = plots._save_figure

    def keep(fig, path, **kwargs):
        kept.append(fig)
        fig.savefig(path, format="png")

    monkeypatch.setattr(plots, "_save_figure", keep)
    yield kept
    del save
    for fig in kept:
        plots.plt.close(fig)


def _texts(fig) -> list[str]:
    return [t.get_text() for ax in fig.axes for t in ax.texts]


def _values(env_id, tmp_path, figures, **kwargs):
    result = compare(env_id, algo="q-learning", timesteps=2000, seed=0)
    truth = truth_for(gym.make(env_id, **kwargs))
    plots.values_figure(truth, result.judgement, tmp_path / "values.png")
    return figures[-1], truth, result


def test_gridworld_marks_a_and_b_and_shares_one_labelled_scale(tmp_path, figures):
    fig, _, result = _values("RLBasics/GridWorld-v0", tmp_path, figures)
    heat = [ax for ax in fig.axes if ax.images]
    assert len(heat) == 2
    for ax in heat:
        marks = sorted(t.get_text() for t in ax.texts if (t.get_gid() or "").startswith("marker:"))
        assert marks == ["A", "A′", "B", "B′"]
    # one colour scale for V* and V̂: the min and max over both panels
    a = result.judgement.arrays
    both = np.concatenate([a["V_star"], a["V_hat"]])
    for ax in heat:
        assert ax.images[0].get_clim() == (both.min(), both.max())
    assert a["V_hat"].min() < a["V_star"].min()  # else the test would not tell a shared scale
    bars = [ax for ax in fig.axes if not ax.images]
    assert len(bars) == 1 and bars[0].get_ylabel().startswith("value: V* (exact), V̂ (learned)")


def test_robot_room_shows_exits_as_their_reward_and_marks_start_and_wall(tmp_path, figures):
    fig, *_ = _values("RLBasics/RobotRoom-v0", tmp_path, figures)
    texts = _texts(fig)
    assert sum("\n+1" in t for t in texts) == 2 and sum("\n-1" in t for t in texts) == 2
    assert not any(t.endswith("\n0.00") for t in texts)  # the exits' V = 0 is not shown
    assert texts.count("S") == 2 and texts.count("wall") == 2
    # a pit built with another reward shows that reward
    truth = truth_for(gym.make("RLBasics/RobotRoom-v0", pit_reward=-2.5))
    assert sorted(plots.exit_rewards(truth.env).values()) == [-2.5, 1.0]


def test_cliff_room_marks_start_goal_red_cells_and_walls(tmp_path, figures):
    fig, *_ = _values("RLBasics/CliffRoom-v0", tmp_path, figures)
    texts = _texts(fig)
    assert texts.count("S") == 2 and texts.count("G") == 2
    assert texts.count("red") == 4  # two red cells per panel
    assert texts.count("wall") == 2 * 4


def test_recycling_robot_names_states_and_actions_in_words(tmp_path, figures):
    fig, *_ = _values("RLBasics/RecyclingRobot-v0", tmp_path, figures)
    texts = _texts(fig)
    assert any(t.startswith("high: search\n") for t in texts)
    assert any(t.startswith("low: recharge\n") for t in texts)


def test_tied_arrows_are_separate_cells():
    env = gym.make("RLBasics/GridWorld-v0").unwrapped
    text = symbol_grid(policy_symbols(env, truth_for(env).solution.optimal_actions))
    first = text.splitlines()[0]
    assert first.split(CELL_SEPARATOR) == ["   →", "↑→↓←", "   ←", "↑→↓←", "   ←"]
    # one action per cell: a space between cells, as before
    cliff = gym.make("RLBasics/CliffRoom-v0").unwrapped
    text = symbol_grid(policy_symbols(cliff, truth_for(cliff).solution.optimal_actions))
    assert text.splitlines()[0] == " #  →  →  ↓"

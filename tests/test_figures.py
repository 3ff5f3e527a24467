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


def test_exact_values_figure_is_the_v_star_panel_alone(tmp_path, figures):
    """The env pages' picture: V* with every optimal action, its own scale and γ named;
    Géron's s1 (V* = 0 under γ = 0.9, reached as -0.0) prints as 0.00."""
    truth = truth_for(gym.make("RLBasics/GridWorld-v0"))
    plots.exact_values_figure(truth, tmp_path / "v.png")
    fig = figures[-1]
    (heat,) = [ax for ax in fig.axes if ax.images]
    assert heat.images[0].get_clim() == (truth.solution.V.min(), truth.solution.V.max())
    assert "↑→↓←\n24.42" in _texts(fig)  # A: all four actions tie
    (bar,) = [ax for ax in fig.axes if not ax.images]
    assert bar.get_ylabel() == "V* (exact, γ = 0.9)"
    truth = truth_for(gym.make("RLBasics/ThreeStateMDP-v0"))
    plots.exact_values_figure(truth, tmp_path / "v.png")
    shown = _texts(figures[-1])
    assert "s1: a0\n0.00" in shown and not any("-0.00" in s for s in shown)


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


def test_curve_has_score_agreement_and_labelled_errors_on_their_own_axes(tmp_path, figures):
    result = compare("RLBasics/TicTacToe-v0", algo="q-learning", timesteps=2000, seed=0)
    plots.curve_figure(result, tmp_path / "curve.png")
    score, agreement, errors = figures[-1].axes
    assert score.get_ylabel() == "normalised score\n(exact)"
    assert agreement.get_ylabel().startswith("policy agreement")
    assert [t.get_text() for t in agreement.get_legend().get_texts()] == [
        "all states",
        "on its own path\n(states the greedy policy reaches)",
    ]
    labels = [t.get_text() for t in errors.get_legend().get_texts()]
    assert labels == [
        "max |V̂ − V*|, all states",
        "mean |V̂ − V*|, all states",
        "max |V̂ − V*| on its own path",
    ]
    _assert_legends_outside(figures[-1])


def _assert_legends_outside(fig) -> None:
    """Every legend lies outside every axes of the figure (covers no curve)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert legends, "no legend drawn"
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for ax in fig.axes:
            assert not box.overlaps(ax.get_window_extent(renderer)), legend.get_texts()[0]


def test_the_overlap_check_sees_a_legend_inside(tmp_path):
    fig, ax = plots.plt.subplots()
    ax.plot([0, 1], [0, 1], label="a curve")
    ax.legend()
    with pytest.raises(AssertionError):
        _assert_legends_outside(fig)
    plots.plt.close(fig)


@pytest.mark.slow
def test_lq_control_bandit_online_and_error_curves_legends_sit_outside(tmp_path, figures):
    from baselines.geron import error_curves

    result = compare("RLBasics/LinearQuadratic-v0", algo="ppo", timesteps=2000, seed=0)
    plots.control_figure(result, tmp_path / "control.png")
    top, bottom = figures[-1].axes
    assert (top.get_ylabel(), bottom.get_ylabel()) == ("u(x)", "u(x) − u*(x)")
    a = result.judgement.arrays
    (gap,) = [line for line in bottom.lines if line.get_label().endswith("u(x) − u*(x)")]
    np.testing.assert_allclose(gap.get_ydata(), np.asarray(a["u"]) - a["u_star"], atol=1e-12)
    _assert_legends_outside(figures[-1])
    result = compare("RLBasics/KArmedBandit-v0", algo="dqn", timesteps=100, tasks=2, seed=0)
    plots.bandit_online_figure(result, tmp_path / "online.png")
    _assert_legends_outside(figures[-1])
    data = error_curves(sweeps=5, steps=500, dqn=False, points=5)
    plots.error_curves_figure(data, tmp_path / "errors.png")
    _assert_legends_outside(figures[-1])


def test_bandit_legends_sit_outside_and_figure_2_6_ticks_are_fractions(tmp_path, figures):
    from baselines.bandits import reproduce_figure

    plots.bandit_figure(reproduce_figure("2.5", runs=5, steps=20), tmp_path / "2.5.png")
    _assert_legends_outside(figures[-1])
    plots.bandit_figure(reproduce_figure("2.6", runs=3, steps=10), tmp_path / "2.6.png")
    (ax,) = figures[-1].axes
    assert ax.get_title().endswith("average reward over the first 10 steps")  # the steps run
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert labels == ["1/128", "1/64", "1/32", "1/16", "1/8", "1/4", "1/2", "1", "2", "4"]
    assert list(ax.get_xticks()) == [2.0**e for e in range(-7, 3)]
    _assert_legends_outside(figures[-1])


def test_lq_plots_the_gap_to_u_star_one_colour_per_variant_and_marks_divergence(tmp_path, figures):
    from baselines.lq import run_variants
    from rl_envs.envs import LQSystem
    from rl_envs.solvers import lq_solve

    runs = run_variants("reinforce", iterations=20)
    assert [r.diverged_at for r in runs.values()] == [1, 1, None]  # two diverge, one learns
    optimum = lq_solve(LQSystem(), horizon=50)
    plots.lq_figure(runs, optimum, tmp_path / "lq.png")
    top, bottom = figures[-1].axes
    assert top.get_ylabel().startswith("J*/J") and bottom.get_ylabel() == "u(x) − u*(x)"
    marks = {line.get_gid() for line in top.lines} - {None}
    assert marks == {"diverged:deck: plain", "diverged:reward-to-go + baseline"}
    colour = {}  # a variant's colour in the top panel is its colour in the bottom one
    for line in top.lines:
        colour.setdefault(line.get_label().split("  (")[0], line.get_color())
    learned = [line for line in bottom.lines if line.get_label().startswith("reward-to-go +")]
    assert len(learned) == 1
    name = learned[0].get_label().split(": θ")[0]
    assert learned[0].get_color() == colour[name]
    assert len(set(colour[label] for label in runs)) == 3
    # the gap u(x) − u*(x), not the law u(x) = θ1 x + θ2
    x = learned[0].get_xdata()
    theta = runs[name].thetas[-1]
    np.testing.assert_allclose(
        learned[0].get_ydata(), theta[0] * x + theta[1] - optimum.action(x, 0), rtol=0, atol=1e-12
    )
    assert np.ptp(theta[0] * x + theta[1]) > 1.0  # the law itself would differ
    _assert_legends_outside(figures[-1])


def test_sweep_figures_give_a_group_one_colour_everywhere_and_the_legend_room(tmp_path, figures):
    from baselines.report import Curves, ScoreDistribution

    steps = np.array([0.0, 50.0, 100.0])
    band = (np.array([0.1, 0.5, 0.9]),) * 3
    err = (np.array([1.0, 0.1, 0.01]),) * 3
    runs = {"score": np.zeros((4, 3)), "value_error": np.zeros((4, 3))}
    curves = [  # td0 (no score) first: its colour must not shift sarsa's in the top row
        Curves("E1", "td0", "default", steps, {"value_error": runs["value_error"]},
               {"value_error": err}),
        Curves("E1", "sarsa", "default", steps, runs, {"score": band, "value_error": err}),
        Curves("E2", "q-learning", "default", steps, runs, {"score": band, "value_error": err}),
        Curves("E2", "sarsa", "default", steps, runs, {"score": band, "value_error": err}),
    ]  # fmt: skip
    groups = [("td0", "default"), ("sarsa", "default"), ("q-learning", "default")]
    plots.sweep_curves_figure(curves, tmp_path / "curves.png", groups)
    fig = figures[-1]
    colour: dict[str, set] = {}
    for ax in fig.axes:
        for line in ax.lines:
            if not line.get_label().startswith("_"):
                colour.setdefault(line.get_label(), set()).add(line.get_color())
    assert {k: len(v) for k, v in colour.items()} == {"td0": 1, "sarsa": 1, "q-learning": 1}
    assert len({next(iter(v)) for v in colour.values()}) == 3
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()][:3] == ["td0", "sarsa", "q-learning"]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    right = max(ax.get_window_extent(renderer).x1 for ax in fig.axes)
    assert legend.get_window_extent(renderer).x0 >= right
    assert fig.axes[0].title.get_fontsize() >= 12 and legend.get_texts()[0].get_fontsize() >= 10

    taus = np.linspace(0, 1, 5)
    dist = ScoreDistribution(
        "E1", taus, {("sarsa", "default"): (np.ones(5), np.ones(5), np.ones(5), 4)}
    )
    plots.score_distributions_figure([dist], tmp_path / "scores.png", groups)
    (ax,) = figures[-1].axes
    (line,) = [x for x in ax.lines if x.get_label() == "sarsa"]
    assert line.get_color() == next(iter(colour["sarsa"]))  # as in curves.png
    assert ax.get_legend() is None and len(figures[-1].legends) == 1
    assert ax.get_title() == "E1\nn = 4 runs each"


def test_a_run_on_a_students_map_is_named_on_its_figures(tmp_path, figures):
    kwargs = {"desc": ["S..R", ".#.R", "...G"], "red_reward": -5}
    compare("RLBasics/CliffRoom-v0", algo="q-learning", timesteps=500, env_kwargs=kwargs,
            out=tmp_path / "run")  # fmt: skip
    values, curve = figures
    shown = "RLBasics/CliffRoom-v0 (desc=['S..R', '.#.R', '...G'], red_reward=-5)  q-learning"
    assert values._suptitle.get_text().startswith(shown)
    assert curve.axes[0].get_title().startswith(shown)
    compare("RLBasics/CliffRoom-v0", algo="q-learning", timesteps=500, out=tmp_path / "shipped")
    assert figures[-1].axes[0].get_title() == "RLBasics/CliffRoom-v0  q-learning  seed 0"
    from baselines.geron import error_curves

    data = error_curves("RLBasics/CliffRoom-v0", sweeps=3, steps=200, dqn=False, points=3,
                        env_kwargs=kwargs)  # fmt: skip
    plots.error_curves_figure(data, tmp_path / "errors.png")
    assert figures[-1]._suptitle.get_text().startswith(shown.removesuffix("  q-learning"))

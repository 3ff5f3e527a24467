"""Sutton & Barto Figures 2.2-2.6: the specs, their shapes, and ``rlbasics bandit``."""

import json

import numpy as np
import pytest

from baselines.bandits import FIGURES, expected_max_reward, figure_table, reproduce_figure
from rl_envs.cli import main


def test_every_figure_has_its_book_curves():
    assert list(FIGURES) == ["2.2", "2.3", "2.4", "2.5", "2.6"]
    assert [c.params["epsilon"] for c in FIGURES["2.2"].curves] == [0.0, 0.01, 0.1]
    assert FIGURES["2.5"].env == {"q_mean": 4.0}
    sweep = FIGURES["2.6"].sweeps
    assert sweep["ε-greedy (ε)"][3] == tuple(range(-7, -1))  # 1/128 ... 1/4
    assert sweep["UCB (c)"][3] == tuple(range(-4, 3))  # 1/16 ... 4


def test_optimistic_greedy_and_ucb_spike_at_step_11():
    # Exercises 2.6 and 2.8: at step 11 every arm has been tried once (optimism / the
    # infinite bonus of untried arms forces it), so the greedy choice among ten one-sample
    # estimates is right far more often than at step 10 (a forced untried arm, ~10%)
    data = reproduce_figure("2.3", runs=2000, steps=15)
    r = data.results["optimistic, greedy: Q₁ = 5, ε = 0"]
    se = np.hypot(r.optimal_action_se[9], r.optimal_action_se[10])
    assert r.optimal_action[10] - r.optimal_action[9] > 10 * se
    assert r.optimal_action[9] == pytest.approx(0.1, abs=4 * r.optimal_action_se[9])
    ucb = reproduce_figure("2.4", runs=2000, steps=15).results["UCB c = 2"]
    se = np.hypot(ucb.average_reward_se[9], ucb.average_reward_se[10])
    assert ucb.average_reward[10] - ucb.average_reward[9] > 10 * se


def test_parameter_study_orders_the_methods_as_the_book():
    # Figure 2.6: UCB's best setting beats ε-greedy's best, and every curve is below the
    # exact best average reward
    data = reproduce_figure("2.6", runs=300, steps=500)
    best = {
        family: max(points, key=lambda p: p[1].overall_average_reward[0])[1]
        for family, points in data.sweeps.items()
    }
    ucb, eg = best["UCB (c)"].overall_average_reward, best["ε-greedy (ε)"].overall_average_reward
    assert ucb[0] - eg[0] > 3 * np.hypot(ucb[1], eg[1])
    for points in data.sweeps.values():
        for _, r in points:
            assert r.overall_average_reward[0] < data.best_average_reward
    assert data.best_average_reward == expected_max_reward(10)
    assert "E[max_a q*(a)] = 1.5388" in figure_table(data)


def test_gradient_figure_line_is_shifted_by_the_q_star_mean():
    data = reproduce_figure("2.5", runs=20, steps=20)
    assert data.best_average_reward == pytest.approx(4 + expected_max_reward(10), abs=1e-12)
    assert len(data.results) == 4


def test_cli_writes_the_figure_and_its_numbers(tmp_path, capsys):
    assert main(["bandit", "--figure", "2.2", "--runs", "50", "--steps", "100",
                 "--out", str(tmp_path), "--no-progress"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "Figure 2.2" in out and "ε = 0.01" in out
    png = (tmp_path / "figure-2.2.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    record = json.loads((tmp_path / "figure-2.2.json").read_text())
    assert record["runs"] == 50 and len(record["curves"]) == 3
    assert len(record["curves"]["ε = 0.1"]["average_reward"]) == 100
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figure-2.2.json", "figure-2.2.png"]


def test_cli_draws_the_parameter_study(tmp_path, capsys):
    assert main(["bandit", "--figure", "2.6", "--runs", "20", "--steps", "50",
                 "--out", str(tmp_path), "--no-progress"]) == 0  # fmt: skip
    record = json.loads((tmp_path / "figure-2.6.json").read_text())
    assert [p["value"] for p in record["sweeps"]["UCB (c)"]] == [2.0**e for e in range(-4, 3)]


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--figure", "2.7"], None),  # argparse: invalid choice
        (["--figure", "2.2", "--runs", "0"], "--runs and --steps must be >= 1"),
    ],
)
def test_cli_bad_input(argv, match, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["bandit", *argv, "--out", str(tmp_path)])
    if match is None:
        assert "invalid choice: '2.7'" in capsys.readouterr().err
    else:
        assert match in str(info.value)


def test_unknown_figure_is_named():
    with pytest.raises(ValueError, match=r"figure must be one of \['2.2'"):
        reproduce_figure("3.1")

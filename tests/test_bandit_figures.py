"""Sutton & Barto Figures 2.2-2.6: the specs, their shapes, and ``rlbasics bandit``."""

import itertools
import json

import numpy as np
import pytest

from baselines.bandits import (
    FIGURES,
    expected_max_reward,
    figure_table,
    mean_and_se,
    reproduce_figure,
    run_testbed,
)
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
    # estimates is right far more often than at step 10 (a forced untried arm: 1 in 10).
    # Steps 10 and 11 are of the same runs, so the standard error of their difference is
    # bounded by the sum of theirs (not their hypotenuse)
    data = reproduce_figure("2.3", runs=2000, steps=15)
    r = data.results["optimistic, greedy: Q₁ = 5, ε = 0"]
    se = r.optimal_action_se[9] + r.optimal_action_se[10]
    assert r.optimal_action[10] - r.optimal_action[9] > 10 * se
    assert r.optimal_action[9] == pytest.approx(0.1, abs=4 * r.optimal_action_se[9])
    ucb = reproduce_figure("2.4", runs=2000, steps=15).results["UCB c = 2"]
    se = ucb.average_reward_se[9] + ucb.average_reward_se[10]
    assert ucb.average_reward[10] - ucb.average_reward[9] > 10 * se


def test_gradient_bandit_needs_its_baseline_when_q_star_is_shifted():
    # Figure 2.5 (q* around +4), % optimal action over the last 100 steps: with the baseline
    # α = 0.1 above α = 0.4, both above either without it, and without it α = 0.1 above
    # α = 0.4 (the book: ~85, ~75, ~50, ~30%). The curves meet the same tasks and noise, so
    # each difference's standard error comes from the runs' paired differences
    data = reproduce_figure("2.5", runs=500, steps=1000)
    order = [
        "α = 0.1, with baseline",
        "α = 0.4, with baseline",
        "α = 0.1, without baseline",
        "α = 0.4, without baseline",
    ]
    assert list(data.results) == order
    runs = [data.results[label].run_window_optimal for label in order]
    for better, worse in itertools.pairwise(runs):
        diff, se = mean_and_se(better - worse)
        assert diff > 5 * se
    for r in data.results.values():  # the tasks are drawn around +4, the same for all
        np.testing.assert_array_equal(r.q_star, data.results[order[0]].q_star)
    q = data.results[order[0]].q_star
    assert abs(q.mean() - 4.0) < 4 / np.sqrt(q.size)
    assert data.best_average_reward == pytest.approx(4 + expected_max_reward(10), abs=1e-12)


def test_parameter_study_orders_the_methods_as_the_book():
    # Figure 2.6: UCB's best setting beats ε-greedy's best (paired over the same tasks), and
    # every setting earns less than the best arm of its own tasks, by its standard error
    data = reproduce_figure("2.6", runs=300, steps=500)
    best = {
        family: max(points, key=lambda p: p[1].overall_average_reward[0])[1]
        for family, points in data.sweeps.items()
    }
    diff, se = mean_and_se(
        best["UCB (c)"].run_average_reward - best["ε-greedy (ε)"].run_average_reward
    )
    assert diff > 5 * se
    for points in data.sweeps.values():
        for _, r in points:
            regret, se = mean_and_se(r.q_star.max(axis=1) - r.run_average_reward)
            assert regret > 5 * se
    assert data.best_average_reward == expected_max_reward(10)
    assert "E[max_a q*(a)] = 1.5388" in figure_table(data)


def test_figure_table_errors_come_from_the_runs():
    # the printed ± is std over runs of each run's mean over the last 10% of steps / √runs,
    # recomputed here from every pull of the same testbeds
    data = reproduce_figure("2.2", runs=50, steps=100)
    table = figure_table(data)
    for curve in FIGURES["2.2"].curves:
        r = run_testbed(curve.method, runs=50, steps=100, seed=0, record_pulls=True, **curve.params)
        reward = r.rewards[-10:].mean(axis=0)
        optimal = (r.actions == r.q_star.argmax(axis=1))[-10:].mean(axis=0)
        se = reward.std(ddof=1) / np.sqrt(50), 100 * optimal.std(ddof=1) / np.sqrt(50)
        line = next(row for row in table.splitlines() if row.strip().startswith(curve.label))
        assert f"last 10 steps: reward {reward.mean():.3f} ± {se[0]:.3f}" in line
        assert f"optimal {100 * optimal.mean():5.1f}% ± {se[1]:.1f}" in line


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
        (["--figure", "2.2", "--runs", "0"], "argument --runs: runs must be a positive integer"),
    ],
)
def test_cli_bad_input(argv, match, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["bandit", *argv, "--out", str(tmp_path)])
    assert info.value.code == 2  # argparse: a usage error
    assert ("invalid choice: '2.7'" if match is None else match) in capsys.readouterr().err


def test_unknown_figure_is_named():
    with pytest.raises(ValueError, match=r"figure must be one of \['2.2'"):
        reproduce_figure("3.1")

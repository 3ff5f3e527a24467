"""Géron's Figure 18-9 as exact errors: Q-value iteration vs Q-learning vs DQN."""

import json

import numpy as np

from baselines.geron import error_curves
from rl_envs.cli import main


def test_sweeps_contract_to_the_exact_solution_and_q_learning_approaches_it():
    data = error_curves(dqn=False)
    sweeps = np.array(data.sweeps.error)
    assert sweeps[0] == np.max(np.abs(data.Q_star[np.isfinite(data.Q_star)]))  # Q_0 = 0
    assert (np.diff(sweeps) <= 1e-12).all()  # a γ-contraction in max norm never grows
    assert sweeps[-1] < 1e-8  # 50 sweeps have converged for γ = 0.9 (3.3e-9)
    (ql,) = data.learners
    assert ql.x[0] == 0 and ql.x[-1] == 10_000
    assert ql.error[0] > 50 and ql.error[-1] < 5  # from 50.1 (q* max) to 2.7 (seed 0)


def test_cli_writes_the_figure_with_dqn(tmp_path, capsys):
    code = main(["figure", "18-9", "--dqn-steps", "1500", "--out", str(tmp_path)])
    assert code == 0
    assert "DQN" in capsys.readouterr().out
    table = json.loads((tmp_path / "figure-18-9.json").read_text())
    labels = [c["label"] for c in table["curves"]]
    assert labels[0].startswith("Q-value iteration") and labels[2].startswith("DQN")
    assert table["curves"][2]["x"][-1] == 1500
    assert table["Q_star"][1][1] is None  # unavailable action
    assert (tmp_path / "figure-18-9.png").stat().st_size > 10_000

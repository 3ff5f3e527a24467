"""The ``rlbasics`` command line."""

import json
import subprocess
import sys
from importlib.metadata import entry_points

import gymnasium as gym
import numpy as np
import pytest

import rl_envs
from rl_envs.cli import main
from rl_envs.solvers import value_iteration


def run(capsys, *argv):
    assert main(list(argv)) == 0
    return capsys.readouterr().out


def test_console_script_is_installed():
    scripts = {ep.name: ep.value for ep in entry_points(group="console_scripts")}
    assert scripts["rlbasics"] == "rl_envs.cli:main"


def test_envs_lists_every_id_with_its_source(capsys):
    out = run(capsys, "envs")
    for env_id in rl_envs.ENV_IDS:
        assert env_id in out
    assert "Sutton & Barto" in out and "Russell & Norvig" in out
    listed = json.loads(run(capsys, "envs", "--json"))
    assert [row["id"] for row in listed] == list(rl_envs.ENV_IDS)
    assert all(row["source"] for row in listed)


def test_solve_prints_the_grid_and_all_tied_optimal_actions(capsys):
    out = run(capsys, "solve", "RLBasics/GridWorld-v0")
    assert "24.419" in out and "11.680" in out
    assert "↑→↓←" in out  # in A and B every action is optimal
    assert "↑←" in out  # ties elsewhere are all shown


def test_solve_json_matches_the_solver(capsys):
    data = json.loads(run(capsys, "solve", "RLBasics/RobotRoom-v0", "--json"))
    m = gym.make("RLBasics/RobotRoom-v0").unwrapped.model
    np.testing.assert_allclose(data["V"], value_iteration(m, gamma=1.0).V)
    assert data["gamma"] == 1.0 and data["env_id"] == "RLBasics/RobotRoom-v0"
    assert data["V_grid"][1][1] is None  # the wall
    assert data["optimal_actions"][7] == ["up"]  # the start cell
    assert data["return"] == pytest.approx(0.705, abs=5e-4)


def test_solve_with_gamma_kwargs_and_policy_iteration(capsys):
    data = json.loads(
        run(
            capsys,
            "solve",
            "RLBasics/RobotRoom-v0",
            "-k",
            "step_reward=-2",
            "--gamma",
            "0.9",
            "--method",
            "pi",
            "--json",
        )
    )
    m = gym.make("RLBasics/RobotRoom-v0", step_reward=-2).unwrapped.model
    np.testing.assert_allclose(data["V"], value_iteration(m, gamma=0.9).V, atol=1e-8)
    assert data["method"] == "pi" and data["gamma"] == 0.9


def test_solve_accepts_the_module_prefix(capsys):
    data = json.loads(run(capsys, "solve", "rl_envs:RLBasics/CliffRoom-v0", "--json"))
    assert data["V"][10] == -8.0


def test_masked_actions_are_null_in_json(capsys):
    data = json.loads(run(capsys, "solve", "RLBasics/RecyclingRobot-v0", "--json"))
    assert data["Q"][0][2] is None
    assert data["optimal_actions"] == [["search"], ["recharge"]]


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["solve", "RLBasics/Nope-v0"], "unknown env id"),
        (["solve", "CartPole-v1"], "no tabular model"),
        (["solve", "RLBasics/GridWorld-v0", "--gamma", "1"], "no policy reaches a terminal state"),
        (["solve", "RLBasics/GridWorld-v0", "--gamma", "2"], r"gamma must be in \[0, 1\]"),
        (["solve", "RLBasics/GridWorld-v0", "-k", "nope=1"], "nope"),
        (["solve", "RLBasics/RobotRoom-v0", "-k", "p_intended=2"], "p_intended must be a finite"),
        (["solve", "RLBasics/CliffRoom-v0", "-k", "desc=['SX', '.G']"], "unknown character"),
    ],
)
def test_errors_are_one_clear_line(argv, match):
    with pytest.raises(SystemExit, match=match):
        main(argv)


def test_module_entry_point_runs():
    out = subprocess.run(
        [sys.executable, "-m", "rl_envs.cli", "solve", "RLBasics/CliffRoom-v0"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "-8.000" in out  # V*(x0): eight moves of -1

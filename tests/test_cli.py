"""The ``rlbasics`` command line."""

import json
import re
import subprocess
import sys
from importlib.metadata import entry_points

import gymnasium as gym
import numpy as np
import pytest

import rl_envs
from baselines.bandits import reproduce_figure
from baselines.compare import plan_run
from baselines.lq import run_variants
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


def error_line(capsys, argv):
    """The one line the CLI prints for bad input (argparse: the last line of its usage
    message, exit code 2; the commands: ``rlbasics: ...``, exit code 1), and the exit code."""
    with pytest.raises(SystemExit) as info:
        main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if isinstance(info.value.code, str):
        assert "\n" not in info.value.code
        return 1, info.value.code
    lines = err.strip().splitlines()
    assert lines[-1].startswith(f"rlbasics {argv[0]}: error: "), err
    return info.value.code, lines[-1]


@pytest.mark.parametrize(
    ("argv", "code", "match"),
    [
        # issue 16: tracebacks before (numpy's "expected non-negative integer", gymnasium's
        # NameNotFound), or a message that did not name the argument
        (["bandit", "--figure", "2.2", "--seed", "-1"], 2, r"--seed: seed must be an integer "
         r"in 0\.\.4294967295, got -1$"),
        (["figure", "18-9", "--env", "RLBasics/Nope-v0", "--no-dqn"], 1,
         r"^rlbasics: unknown env id 'RLBasics/Nope-v0'; known: RLBasics/GridWorld-v0"),
        (["solve", "RLBasics/GridWorld-v0", "-k", "gamma=abc"], 1,
         r"gamma must be a finite number in \[0, 1\], got 'abc'$"),
        (["solve", "RLBasics/GridWorld-v0", "-k", "gamma=True"], 1,
         r"gamma must be a finite number in \[0, 1\], got True$"),
        (["solve", "RLBasics/GridWorld-v0", "--gamma", "2"], 2,
         r"--gamma: gamma must be a finite number in \[0, 1\], got 2.0$"),
        (["solve", "RLBasics/GridWorld-v0", "--gamma", "nan"], 2, "--gamma: gamma must be"),
        (["compare", "RLBasics/GridWorld-v0", "--seed", "-1"], 2,
         r"--seed: seed must be an integer in 0\.\.4294967295, got -1$"),
        (["compare", "RLBasics/GridWorld-v0", "--seed", "4294967296"], 2, "--seed: seed must"),
        (["compare", "RLBasics/GridWorld-v0", "--timesteps", "1e3"], 2,
         "--timesteps: timesteps must be a positive integer, got '1e3'$"),
        (["compare", "RLBasics/GridWorld-v0", "--eval-freq", "0"], 2,
         "--eval-freq: eval_freq must be a positive integer, got 0$"),
        (["compare", "RLBasics/KArmedBandit-v0", "--tasks", "0"], 2,
         "--tasks: tasks must be a positive integer, got 0$"),
        (["compare", "FrozenLake-v1", "--algo", "q-learning"], 1,
         "FrozenLake-v1 has no textbook gamma: .* with --gamma G"),
        (["compare", "RLBasics/KArmedBandit-v0", "--gamma", "0.5"], 1,
         r"gamma is fixed for RLBasics/KArmedBandit-v0 \(γ = 0.0\)"),
        (["compare", "RLBasics/GridWorld-v0", "--gamma", "-0.1"], 2, "--gamma: gamma must be"),
        (["bandit", "--figure", "2.2", "--runs", "0"], 2,
         "--runs: runs must be a positive integer, got 0$"),
        (["bandit", "--figure", "2.2", "--steps", "ten"], 2,
         "--steps: steps must be a positive integer, got 'ten'$"),
        (["figure", "18-9", "--sweeps", "0"], 2, "--sweeps: sweeps must be a positive integer"),
        (["figure", "18-9", "--steps", "-5"], 2, "--steps: steps must be a positive integer"),
        (["figure", "18-9", "--dqn-steps", "0"], 2, "--dqn-steps: dqn_steps must be a positive"),
        (["figure", "18-9", "--seed", "-1"], 2, "--seed: seed must be an integer in 0"),
        (["lq", "--method", "es", "--seed", "-1"], 2, "--seed: seed must be an integer in 0"),
        (["lq", "--method", "es", "--iterations", "2.5"], 2,
         "--iterations: iterations must be a positive integer, got '2.5'$"),
        (["sweep", "no-such.toml", "--workers", "0"], 2,
         "--workers: workers must be a positive integer, got 0$"),
        (["report", "no-such-store", "--reps", "0"], 2,
         "--reps: reps must be a positive integer, got 0$"),
        (["report", "no-such-store", "--seed", "-2"], 2, "--seed: seed must be an integer in 0"),
        # found probing the README's commands (tracebacks before: AttributeError from
        # gymnasium's make, ModuleNotFoundError)
        (["solve", "RLBasics/GridWorld-v0", "-k", "render_mode=1"], 1,
         "render_mode must be a string or None, got 1$"),
        (["solve", "nomodule:RLBasics/GridWorld-v0"], 1, "No module named 'nomodule'"),
        (["compare", "nomodule:RLBasics/GridWorld-v0"], 1, "cannot import 'nomodule'"),
        # a toy_text env has an exact model but no textbook gamma (before: "no tabular model
        # to solve"; figure: "compare needs an RLBasics tabular env")
        (["solve", "FrozenLake-v1"], 1, "FrozenLake-v1 has no textbook gamma: give the discount "
         "with --gamma G$"),
        (["figure", "18-9", "--env", "FrozenLake-v1", "--no-dqn"], 1,
         r"FrozenLake-v1 has no textbook gamma: give one \(--gamma G"),
        (["figure", "18-9", "--env", "RLBasics/KArmedBandit-v0", "--no-dqn"], 1,
         "figure 18-9 needs a tabular env .*; RLBasics/KArmedBandit-v0 is a KArmedBanditEnv$"),
        # found in review (before: KeyError, MemoryError from ast.literal_eval tracebacks)
        (["solve", "FrozenLake-v1", "--gamma", "0.9", "-k", "map_name=9x9"], 1,
         "FrozenLake-v1: a keyword argument's value is not one it knows: '9x9'$"),
        (["solve", "RLBasics/GridWorld-v0", "-k", "desc=" + "-" * 100_000 + "1"], 2,
         r"-k/--kwarg: cannot read the value of desc \(100,001 characters\): nested too deeply$"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_naming_the_argument(capsys, tmp_path, argv, code, match):
    if argv[0] in ("bandit", "figure"):
        argv = [*argv, "--out", str(tmp_path)]
    got, line = error_line(capsys, argv)
    assert got == code
    assert re.search(match, line), line


@pytest.mark.parametrize(
    ("argv", "call"),
    [
        (["compare", "RLBasics/GridWorld-v0", "--timesteps", "0"],
         lambda: plan_run("RLBasics/GridWorld-v0", algo="q-learning", timesteps=0)),
        (["compare", "RLBasics/GridWorld-v0", "--eval-freq", "-3"],
         lambda: plan_run("RLBasics/GridWorld-v0", algo="q-learning", eval_freq=-3)),
        (["compare", "RLBasics/GridWorld-v0", "--gamma", "1.5"],
         lambda: plan_run("RLBasics/GridWorld-v0", algo="q-learning", gamma=1.5)),
        (["bandit", "--figure", "2.3", "--seed", "-1"],
         lambda: reproduce_figure("2.3", runs=1, steps=1, seed=-1)),
        (["lq", "--method", "cma", "--seed", "4294967296"],
         lambda: run_variants("cma", iterations=1, seed=2**32)),
    ],
)  # fmt: skip
def test_the_cli_and_the_python_api_refuse_alike(capsys, argv, call):
    """One checker: the CLI's message is the library's (and so a sweep file's) word for word."""
    _, line = error_line(capsys, argv)
    with pytest.raises(ValueError) as info:
        call()
    assert line.endswith(f": {info.value}")


def test_hyperparams_that_are_a_directory_or_missing_say_so(capsys, tmp_path):
    argv = ["compare", "RLBasics/GridWorld-v0", "--algo", "q-learning", "--hyperparams"]
    _, line = error_line(capsys, [*argv, str(tmp_path)])
    assert line == (
        f"rlbasics: hyperparameter file {str(tmp_path)!r} is a directory; give a YAML file in "
        f"it, e.g. {str(tmp_path / 'q-learning.yml')!r}"
    )
    _, line = error_line(capsys, [*argv, f"{tmp_path}/nope/"])
    assert line.startswith(f"rlbasics: hyperparameter directory {str(tmp_path / 'nope')!r} does "
                           "not exist")  # fmt: skip
    _, line = error_line(capsys, [*argv, str(tmp_path / "nope" / "q.yml")])
    assert line == (
        f"rlbasics: hyperparameter file {str(tmp_path / 'nope' / 'q.yml')!r} does not exist "
        f"(the directory {str(tmp_path / 'nope')!r} does not exist)"
    )


def test_a_dqn_hyperparameter_of_the_wrong_type_is_refused_before_training(
    capsys, tmp_path, monkeypatch
):
    """Before: SB3's AssertionError from deep inside its constructor (a traceback)."""

    def no_training(*args, **kwargs):
        raise AssertionError("make_agent must not be reached")

    monkeypatch.setattr("baselines.sb3.make_agent", no_training)
    conf = tmp_path / "dqn.yml"
    conf.write_text("RLBasics/GridWorld-v0:\n  learning_rate: abc\n")
    _, line = error_line(capsys, ["compare", "RLBasics/GridWorld-v0", "--hyperparams", str(conf)])
    assert line.startswith("rlbasics: learning_rate must be a finite number > 0, 'lin_X'")
    assert line.endswith("got 'abc'")


def test_compare_takes_a_gamma_for_frozen_lake(capsys):
    """FrozenLake has an exact model (its P table) but no textbook discount: --gamma gives
    it one, and the judge solves that model under it."""
    from rl_envs.model import TabularModel

    data = json.loads(
        run(capsys, "compare", "FrozenLake-v1", "--algo", "q-learning", "--timesteps", "500",
            "--gamma", "0.99", "--no-progress", "--json")
    )  # fmt: skip
    m = TabularModel.from_toy_text(gym.make("FrozenLake-v1"))
    v_star = value_iteration(m, gamma=0.99).V
    assert data["gamma"] == 0.99 and data["env_id"] == "FrozenLake-v1"
    assert data["return_optimal"] == pytest.approx(v_star[0], abs=1e-9)
    assert data["return_optimal"] == pytest.approx(0.5420, abs=5e-5)  # the known V*(0)


def test_no_traceback_from_the_console_script():
    out = subprocess.run(
        [sys.executable, "-m", "rl_envs.cli", "bandit", "--figure", "2.2", "--seed", "-1"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip().splitlines()[-1] == (
        "rlbasics bandit: error: argument --seed: seed must be an integer in 0..4294967295, got -1"
    )


def test_solve_takes_a_gamma_for_frozen_lake(capsys):
    from rl_envs.model import TabularModel

    data = json.loads(run(capsys, "solve", "FrozenLake-v1", "--gamma", "0.99", "--json"))
    m = TabularModel.from_toy_text(gym.make("FrozenLake-v1"))
    np.testing.assert_allclose(data["V"], value_iteration(m, gamma=0.99).V)
    assert data["gamma"] == 0.99 and data["V_grid"] is None
    assert data["return"] == pytest.approx(0.5420, abs=5e-5)


def test_a_many_line_error_is_printed_as_one_line(capsys, monkeypatch):
    """torch's errors carry whole tensors (before: a thousand lines after "rlbasics: ")."""

    def fails(*args, **kwargs):
        raise RuntimeError("found invalid values:\ntensor([[nan],\n        [nan]])")

    monkeypatch.setattr("baselines.compare", fails)
    code, line = error_line(capsys, ["compare", "RLBasics/GridWorld-v0"])
    assert code == 1
    assert line == "rlbasics: found invalid values: [2 more lines of RuntimeError]"


@pytest.mark.parametrize(
    "argv",
    [
        ["bandit", "--figure", "2.2", "--runs", "2", "--steps", "2", "--no-progress"],
        ["figure", "18-9", "--no-dqn", "--sweeps", "1", "--steps", "10"],
        ["lq", "--method", "es", "--iterations", "1"],
    ],
)
def test_a_full_disk_is_one_line(capsys, monkeypatch, tmp_path, argv):
    """Before: the OSError's traceback (the figures are written after the work is done)."""
    import errno

    def full(path, write):
        raise OSError(errno.ENOSPC, "No space left on device")

    import baselines.files

    monkeypatch.setattr(baselines.files, "atomic_write", full)
    code, line = error_line(capsys, [*argv, "--out", str(tmp_path)])
    assert code == 1 and line.startswith(f"rlbasics: cannot write {tmp_path}/")
    assert line.endswith("No space left on device")


# ------------------------------------------------------------------ compare --seeds
def _without_times(row: dict) -> dict:
    return {k: v for k, v in row.items() if k != "wall_seconds"}


@pytest.mark.parametrize(
    ("env_id", "algo"),
    [
        ("RLBasics/CliffRoom-v0", "q-learning"),  # batched: one lockstep pass
        ("RLBasics/TicTacToe-v0", "afterstate-td"),  # not batched: one run after another
    ],
)
def test_compare_seeds_prints_each_seeds_own_result(capsys, env_id, algo):
    from baselines import compare

    argv = ["compare", env_id, "--algo", algo, "--timesteps", "3000", "--no-progress"]
    rows = json.loads(run(capsys, *argv, "--seeds", "0-1,5", "--json"))
    assert [row["seed"] for row in rows] == [0, 1, 5]
    for row in rows:
        alone = compare(env_id, algo=algo, timesteps=3000, seed=row["seed"])
        assert _without_times(row) == _without_times(json.loads(to_json_text(alone)))
    assert rows[0]["curve"] != rows[1]["curve"]  # the seeds are not one run three times
    table = run(capsys, *argv, "--seeds", "0-1,5")
    reached = sum(row["steps_to_optimal"] is not None for row in rows)
    assert f"optimal to the end in {reached} of 3 seeds" in table
    score = f"{rows[2]['normalized_score']:.4f}"
    assert re.search(rf"^\s+5\s+{re.escape(score)}\s", table, re.M)


def to_json_text(result) -> str:
    from baselines.files import to_json

    return to_json(result.to_dict())


def test_compare_seeds_with_out_writes_a_folder_per_seed(capsys, tmp_path):
    out = run(capsys, "compare", "RLBasics/RecyclingRobot-v0", "--algo", "sarsa",
              "--timesteps", "1000", "--no-progress", "--seeds", "2,4", "--out",
              str(tmp_path / "o"))  # fmt: skip
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["seed-2", "seed-4"]
    for s in (2, 4):
        assert json.loads((tmp_path / "o" / f"seed-{s}" / "result.json").read_text())["seed"] == s
    assert "seed-2/, seed-4/" in out


@pytest.mark.parametrize(
    ("seeds", "match"),
    [
        ("0-3,2", "a seed is named twice"),
        ("3-1", "range '3-1' runs backwards"),
        ("0-100000", "more than 100,000 seeds"),
        ("0-x", "seeds and ranges separated by commas, e.g. 0-99"),
        ("-1", "seeds and ranges separated by commas"),
    ],
)
def test_bad_seeds_are_refused_naming_the_argument(capsys, seeds, match):
    with pytest.raises(SystemExit):
        main(["compare", "RLBasics/GridWorld-v0", "--algo", "q-learning", "--seeds", seeds])
    err = capsys.readouterr().err
    assert "argument --seeds" in err and match in err


def test_seed_and_seeds_exclude_each_other(capsys):
    with pytest.raises(SystemExit):
        main(["compare", "RLBasics/GridWorld-v0", "--seed", "1", "--seeds", "0-2"])
    assert "not allowed with argument --seed" in capsys.readouterr().err

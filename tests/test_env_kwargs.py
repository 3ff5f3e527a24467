"""Env keyword arguments everywhere (issue 18): a student's own map goes through the same
judge as the shipped envs, from Python (``compare(..., env_kwargs=...)``), the command line
(``rlbasics compare -k``) and a sweep file (``env_kwargs`` tables)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import rl_envs  # noqa: F401  (registers the envs)
from baselines.compare import compare
from baselines.plan import plan_run
from baselines.sweep import SweepError, load_sweep, parse_sweep, plan_sweep, run_sweep
from baselines.sweep.spec import RunConfig, _canonical
from rl_envs.cli import main
from rl_envs.solvers import value_iteration

ROOT = Path(__file__).resolve().parents[1]
GRID = "RLBasics/GridWorld-v0"
ROOM = "RLBasics/RobotRoom-v0"
#: A 3x4 GridWorld of one's own: A (row 0) jumps to a (row 2), B to b.
MAP = {"desc": [".A.B", "...b", "a..."], "a_reward": 4.0}
#: A 3x4 robot room of one's own, with a dearer step.
ROOM_MAP = {"desc": ["S..+", ".#..", "...-"], "step_reward": -0.5}


def _optimal_return(env_id: str, kwargs: dict) -> float:
    base = gym.make(env_id, **kwargs).unwrapped
    return float(base.model.initial @ value_iteration(base.model, gamma=base.gamma).V)


def test_compare_judges_against_the_truth_of_the_map_it_was_given():
    result = compare(GRID, algo="q-learning", timesteps=400, seed=0, env_kwargs=MAP)
    mine, shipped = _optimal_return(GRID, MAP), _optimal_return(GRID, {})
    assert abs(mine - shipped) > 1.0  # the test could tell the two truths apart
    assert result.metrics["return_optimal"] == pytest.approx(mine, abs=1e-9)
    row = result.to_dict()
    assert row["env_kwargs"] == MAP and list(row)[:5] == [
        "env_id", "algo", "timesteps", "seed", "env_kwargs"
    ]  # fmt: skip
    assert "env_kwargs" not in compare(GRID, algo="q-learning", timesteps=50).to_dict()


def test_the_tabular_learner_learns_on_the_map_it_was_given():
    # a 12-state map: the learned table has 12 rows, the shipped GridWorld's has 25
    result = compare(ROOM, algo="q-learning", timesteps=3000, seed=0, env_kwargs=ROOM_MAP)
    assert result.metrics["return_optimal"] == pytest.approx(_optimal_return(ROOM, ROOM_MAP))
    assert result.metrics["policy_agreement"] == 1.0  # 3000 steps suffice on this room


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"stp_reward": -2}, r"^env_kwargs: .*'stp_reward'.*; RLBasics/RobotRoom-v0 takes desc, "),
        ({"desc": ["S..+", "..X-"]}, r"^env_kwargs: desc has unknown character\(s\) \['X'\]"),
        ({"desc": ["S..+", "..-"]}, r"^env_kwargs: desc must be rectangular"),
        ({"desc": "S..+"}, r"^env_kwargs: desc must be"),
        ("desc", r"^env_kwargs must be a dict of the env's keyword arguments, got 'desc'"),
        ({1: 2}, r"^env_kwargs: keys must be keyword names, got 1"),
    ],
)
def test_a_bad_env_kwarg_is_refused_before_training_naming_it(kwargs, message):
    with pytest.raises(ValueError, match=message):
        plan_run(ROOM, algo="q-learning", env_kwargs=kwargs)


def test_the_discount_is_given_once():
    """env_kwargs gamma makes the env's own discount, which the run is judged under; gamma=
    judges under another. Both, disagreeing, are refused; agreeing, accepted."""
    made = plan_run(ROOM, algo="q-learning", env_kwargs={"gamma": 0.9})
    assert made.gamma is None and made.env_kwargs == {"gamma": 0.9}
    assert plan_run(ROOM, algo="q-learning", gamma=0.9, env_kwargs={"gamma": 0.9}).gamma == 0.9
    with pytest.raises(ValueError, match=r"^gamma=0.5 and env_kwargs gamma=0.9 disagree"):
        plan_run(ROOM, algo="q-learning", gamma=0.5, env_kwargs={"gamma": 0.9})
    result = compare(ROOM, algo="q-learning", timesteps=100, env_kwargs={"gamma": 0.9})
    assert result.metrics["return_optimal"] == pytest.approx(
        _optimal_return(ROOM, {"gamma": 0.9}), abs=1e-9
    )
    assert abs(_optimal_return(ROOM, {"gamma": 0.9}) - _optimal_return(ROOM, {})) > 0.05
    with pytest.raises(SystemExit, match=r"--gamma 0.5 and -k gamma=0.9 disagree"):
        main(["solve", ROOM, "-k", "gamma=0.9", "--gamma", "0.5"])


def test_a_bandit_draws_its_own_tasks():
    with pytest.raises(ValueError, match=r"^env_kwargs: q_star is compare's own on a bandit"):
        plan_run("RLBasics/KArmedBandit-v0", algo="ppo", env_kwargs={"q_star": [0.0] * 10})


def test_cli_compare_takes_env_kwargs(capsys):
    argv = ["compare", ROOM, "--algo", "q-learning", "--timesteps", "300", "--no-progress"]
    desc = 'desc=["S..+", ".#..", "...-"]'
    assert main([*argv, "-k", desc, "--env-kwarg", "step_reward=-0.5", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert row["env_kwargs"] == ROOM_MAP
    assert row["return_optimal"] == pytest.approx(_optimal_return(ROOM, ROOM_MAP))
    assert main([*argv, "-k", desc]) == 0
    assert "env made with desc=['S..+', '.#..', '...-']" in capsys.readouterr().out


def test_cli_compare_refuses_a_bad_env_kwarg_on_one_line(capsys):
    with pytest.raises(SystemExit) as info:
        main(["compare", GRID, "--algo", "q-learning", "-k", 'desc=["S.."]'])
    assert str(info.value).startswith("rlbasics: env_kwargs: desc has unknown character(s)")
    with pytest.raises(SystemExit) as info:
        main(["compare", GRID, "--algo", "q-learning", "-k", "nope"])
    assert info.value.code == 2
    assert "expected KEY=VALUE, got 'nope'" in capsys.readouterr().err


def test_cli_figure_takes_env_kwargs(tmp_path, capsys):
    argv = ["figure", "18-9", "--env", ROOM, "--no-dqn", "--steps", "200", "--sweeps", "5"]
    assert main([*argv, "-k", 'desc=["S..+", "....", "...-"]', "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("RLBasics/RobotRoom-v0 (desc=['S..+', '....', '...-'])  γ = 1.0")
    table = json.loads((tmp_path / "figure-18-9.json").read_text())
    desc = {"desc": ["S..+", "....", "...-"]}
    assert table["env_kwargs"] == desc
    base = gym.make(ROOM, **desc).unwrapped  # 12 cells, no wall; the shipped room has 11
    Q_star = value_iteration(base.model, gamma=base.gamma).Q
    assert np.array(table["Q_star"]).shape == (12, 4)
    assert np.allclose(np.array(table["Q_star"], dtype=float), Q_star, atol=1e-9)


SWEEP = """\
name = "own-map"
seeds = 1
timesteps = 300

[env_kwargs]
step_reward = -0.5

[[grid]]
envs = ["RLBasics/RobotRoom-v0"]
algos = ["q-learning"]

[grid.env_kwargs]
desc = ["S..+", ".#..", "...-"]

[[grid]]
envs = ["RLBasics/RobotRoom-v0"]
algos = ["q-learning"]
"""


def test_a_sweep_with_env_kwargs_plans_and_runs(tmp_path):
    sweep = parse_sweep(SWEEP)
    mine, top_only = sweep.runs
    assert dict(mine.env_kwargs) == ROOM_MAP  # the grid's table over the top level's
    assert dict(top_only.env_kwargs) == {"step_reward": -0.5}
    assert mine.variant == 'env.desc=["S..+",".#..","...-"], env.step_reward=-0.5, timesteps=300'
    assert mine.run_id != top_only.run_id
    assert [r.run_id for r in plan_sweep(sweep, tmp_path / "s").todo] == [
        r.run_id for r in sweep.runs
    ]
    one = parse_sweep(SWEEP.rsplit("\n[[grid]]", 1)[0])  # the own map's grid only
    assert one.runs == (mine,)
    outcome = run_sweep(one, tmp_path / "s", workers=1, progress=False)
    assert len(outcome.ok) == 1 and not outcome.failed
    (row,) = [json.loads(p.read_text()) for p in (tmp_path / "s" / "results").glob("*.json")]
    assert row["status"] == "ok" and row["env_kwargs"] == ROOM_MAP
    assert row["config"]["env_kwargs"] == ROOM_MAP
    assert row["return_optimal"] == pytest.approx(_optimal_return(ROOM, ROOM_MAP))
    again = run_sweep(one, tmp_path / "s", workers=1, progress=False)  # the row is valid
    assert again.skipped == 1


@pytest.mark.parametrize(
    "old, new, line, message",
    [
        ("step_reward = -0.5", "stp_reward = -0.5", 6, r"'stp_reward'"),
        ('"...-"]', '"..X-"]', 13, r"env_kwargs: desc has unknown character\(s\) \['X'\]"),
        ("step_reward = -0.5", "step_reward = 1979-05-27", 6, r"env_kwargs.step_reward must"),
        ("[env_kwargs]\nstep_reward = -0.5", "env_kwargs = 3", 5, r"env_kwargs must be a table"),
    ],
)
def test_a_bad_env_kwarg_in_a_sweep_file_is_refused_at_its_line(old, new, line, message):
    with pytest.raises(SweepError, match=rf"^s.toml:{line}: .*{message}"):
        parse_sweep(SWEEP.replace(old, new), source="s.toml")


def _old_run_id(cfg: RunConfig) -> str:
    """The run id as it was computed before env_kwargs existed (its config's eight keys)."""
    old = {
        "env_id": cfg.env_id,
        "algo": cfg.algo,
        "seed": cfg.seed,
        "timesteps": cfg.timesteps,
        "eval_freq": cfg.eval_freq,
        "tasks": cfg.tasks,
        "hyperparams": dict(sorted(cfg.hyperparams.items())),
        "plan": dict(cfg.plan),
    }
    digest = hashlib.sha256(_canonical(old).encode()).hexdigest()[:10]
    return f"{cfg.env_id.rsplit('/', 1)[-1]}.{cfg.algo}.seed{cfg.seed}.{digest}"


def test_run_ids_without_env_kwargs_are_unchanged():
    runs = load_sweep(ROOT / "sweeps" / "tabular.toml").runs
    assert runs and all(not r.env_kwargs for r in runs)
    assert [r.run_id for r in runs] == [_old_run_id(r) for r in runs]
    assert all("env_kwargs" not in r.to_dict() for r in runs)


def test_envs_shows_gamma_states_actions_and_kwargs(capsys):
    assert main(["envs"]) == 0
    out = capsys.readouterr().out
    assert "γ = 0.9, 25 states × 4 actions" in out  # GridWorld
    assert "γ = 1.0, 11 states × 4 actions" in out  # RobotRoom: 12 cells, one wall
    assert "10 arms" in out and "continuous" in out
    assert "step_reward=-0.04" in out and "desc=" in out
    assert main(["envs", "--json"]) == 0
    rows = {r["id"]: r for r in json.loads(capsys.readouterr().out)}
    grid = rows[GRID]
    assert (grid["gamma"], grid["states"], grid["actions"]) == (0.9, 25, 4)
    assert grid["kwargs"]["a_reward"] == 10.0 and grid["kwargs"]["desc"][0] == ".A.B."
    assert rows["RLBasics/KArmedBandit-v0"]["arms"] == 10


@pytest.mark.slow
def test_sb3_trains_and_is_judged_on_the_map_it_was_given():
    # 12 cells and no wall: were SB3's env the shipped 11-state room, its one-hot
    # observations could not hold state 11, which the truth asks it about
    desc = {"desc": ["S..+", "....", "...-"]}
    result = compare(ROOM, algo="dqn", timesteps=200, env_kwargs=desc,
                     hyperparams={"learning_starts": 100})  # fmt: skip
    assert result.metrics["return_optimal"] == pytest.approx(_optimal_return(ROOM, desc))
    assert result.to_dict()["env_kwargs"] == desc


@pytest.mark.slow
def test_a_bandit_of_three_arms_is_judged_with_three_arms():
    result = compare(
        "RLBasics/KArmedBandit-v0",
        algo="ppo",
        timesteps=64,
        tasks=2,
        env_kwargs={"k": 3},
        hyperparams={"n_steps": 32, "batch_size": 32},
    )
    arrays = result.judgement.arrays
    assert arrays["q_star"].shape == (2, 3)  # tasks x arms, the ε-greedy baseline's too
    assert result.to_dict()["env_kwargs"] == {"k": 3}


def test_a_walking_bandit_has_no_one_truth():
    with pytest.raises(ValueError, match=r"^env_kwargs: walk_std must be 0 for compare"):
        plan_run("RLBasics/KArmedBandit-v0", algo="ppo", env_kwargs={"walk_std": 0.01})

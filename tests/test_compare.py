"""``compare`` and ``rlbasics compare``: keys, files, callbacks, errors; slow: reaching optima."""

import csv
import json
import os
import tempfile

import numpy as np
import pytest

import baselines
from baselines import REQUIRED_KEYS, compare
from baselines.compare import atomic_write
from rl_envs.cli import main

TINY = {"learning_starts": 50, "buffer_size": 1000, "batch_size": 16}


@pytest.fixture(autouse=True)
def private_tempdir(tmp_path, monkeypatch):
    """Point the system temp dir at a folder of the test's own, and check it stays empty:
    SB3 would make a log folder there if its logger were not configured."""
    systmp = tmp_path / "systmp"
    systmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(systmp))
    yield
    assert os.listdir(systmp) == []


@pytest.mark.parametrize(
    ("env_id", "algo"),
    [
        ("RLBasics/GridWorld-v0", "dqn"),
        ("RLBasics/RecyclingRobot-v0", "ppo"),
        ("RLBasics/CliffRoom-v0", "a2c"),
    ],
)
def test_tiny_budget_returns_every_key(env_id, algo):
    overrides = TINY if algo == "dqn" else {"n_steps": 32, "n_envs": 1}
    if algo == "ppo":
        overrides = {**overrides, "batch_size": 32}
    result = compare(env_id, algo=algo, timesteps=300, seed=1, hyperparams=overrides, eval_freq=100)
    d = result.to_dict()
    for key in REQUIRED_KEYS:
        assert key in d, key
    assert d["env_id"] == env_id and d["algo"] == algo and d["timesteps"] == 300
    assert 0.0 <= d["policy_agreement"] <= 1.0
    assert d["wall_seconds"] > 0
    assert d["curve"][0]["timesteps"] == 0
    assert d["curve"][-1]["timesteps"] >= 300
    json.dumps(d)  # JSON-ready
    assert "V* (exact)" in result.report and "learned greedy" in result.report
    assert "policy agreement" in result.summary()


def test_out_gets_every_artefact_and_the_callback_logs_csv(tmp_path):
    out = tmp_path / "run"
    compare(
        "RLBasics/GridWorld-v0",
        algo="dqn",
        timesteps=400,
        seed=0,
        out=out,
        hyperparams=TINY,
        eval_freq=200,
    )
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "curve.png",
        "model.zip",
        "progress.csv",
        "report.txt",
        "result.json",
        "values.png",
    ]
    data = json.loads((out / "result.json").read_text())
    assert data["timesteps"] == 400
    with open(out / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    assert "truth/normalized_score" in rows[0] and "truth/policy_agreement" in rows[0]
    assert len([r for r in rows if r["truth/policy_agreement"]]) >= 3  # at 0, 200, 400
    assert (out / "values.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from stable_baselines3 import DQN

    DQN.load(out / "model.zip", device="cpu")


def test_atomic_write_leaves_nothing_behind_on_failure(tmp_path):
    tmp_path = tmp_path / "out"
    tmp_path.mkdir()
    target = tmp_path / "result.json"

    def boom(path):
        path.write_text("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, boom)
    assert list(tmp_path.iterdir()) == []
    atomic_write(target, lambda p: p.write_text("whole"))
    assert target.read_text() == "whole" and list(tmp_path.iterdir()) == [target]


def test_unwritable_out_fails_before_training(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")

    def no_training(*args, **kwargs):
        raise AssertionError("training started")

    monkeypatch.setattr("baselines.sb3.make_agent", no_training)
    with pytest.raises(OSError, match="not a writable directory"):
        compare("RLBasics/GridWorld-v0", algo="dqn", out=blocker / "sub")


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"env_id": "RLBasics/Nope-v0"}, ValueError, "unknown env id.*RLBasics/GridWorld-v0"),
        ({"algo": "sac"}, ValueError, r"algo must be one of \['dqn', 'ppo', 'a2c', .*'mc',"),
        ({"env_id": "CartPole-v1"}, TypeError, "no exact tabular model"),
        ({"hyperparams": {"gamma": 0.5}}, ValueError, "the exact truth uses the env's gamma=0.9"),
        ({"timesteps": 0}, ValueError, "timesteps must be a positive integer"),
    ],
)
def test_bad_input(kwargs, error, match):
    kwargs = {"env_id": "RLBasics/GridWorld-v0", "algo": "dqn", **kwargs}
    with pytest.raises(error, match=match):
        compare(kwargs.pop("env_id"), **kwargs)


def test_unsupported_rl_zoo_keys_are_rejected(tmp_path):
    conf = tmp_path / "dqn.yml"
    conf.write_text("RLBasics/GridWorld-v0:\n  normalize: true\n")
    with pytest.raises(ValueError, match=r"\['normalize'\] are not supported"):
        compare("RLBasics/GridWorld-v0", algo="dqn", hyperparams=conf)


def test_cli_json_round_trips(capsys):
    argv = [
        "compare",
        "RLBasics/RecyclingRobot-v0",
        "--algo",
        "dqn",
        "--timesteps",
        "200",
        "--seed",
        "2",
        "--json",
        "--no-progress",
        "--eval-freq",
        "100",
    ]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["seed"] == 2 and data["algo"] == "dqn"
    for key in REQUIRED_KEYS:
        assert key in data


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["compare", "RLBasics/GridWorld-v0", "--algo", "sac"], "unknown algo 'sac'; known: dqn"),
        (["compare", "RLBasics/Nope-v0"], "unknown env id"),
        (["compare", "CartPole-v1"], "no exact tabular model"),
    ],
)
def test_cli_errors(argv, match):
    with pytest.raises(SystemExit, match=match):
        main(argv)


def test_the_callback_is_exported_lazily():
    from stable_baselines3.common.callbacks import BaseCallback

    assert issubclass(baselines.GroundTruthCallback, BaseCallback)


def test_shipped_hyperparameters_use_each_envs_gamma():
    import gymnasium as gym
    import yaml

    from baselines.sb3 import hyperparams_file

    for algo in ("dqn", "ppo"):
        table = yaml.safe_load(hyperparams_file(algo).read_text())
        for env_id, entry in table.items():
            assert entry["gamma"] == gym.make(env_id).unwrapped.gamma, (algo, env_id)


# ---------------------------------------------------------------------------- slow
@pytest.mark.slow
def test_dqn_reaches_the_gridworld_optimum():
    result = compare("RLBasics/GridWorld-v0", algo="dqn", seed=0)
    assert result.metrics["policy_agreement"] == 1.0
    assert result.metrics["normalized_score"] >= 0.99
    assert result.steps_to_optimal is not None


@pytest.mark.slow
def test_ppo_reaches_the_recycling_robot_optimum():
    result = compare("RLBasics/RecyclingRobot-v0", algo="ppo", seed=0)
    assert result.metrics["policy_agreement"] == 1.0
    assert result.metrics["normalized_score"] >= 0.99
    assert result.metrics["normalized_score_stochastic"] >= 0.99
    chosen = result.judgement.arrays["greedy_mask"]
    assert [np.flatnonzero(row).tolist() for row in chosen] == [[0], [2]]


def test_rl_zoo_policy_kwargs_are_parsed_without_eval():
    import torch

    from baselines.sb3 import _policy_kwargs, algo_kwargs

    kw = _policy_kwargs(
        "dict(net_arch=dict(pi=[64], vf=[64]), activation_fn=nn.ReLU, optimizer_class=th.optim.SGD)"
    )
    assert kw == {
        "net_arch": {"pi": [64], "vf": [64]},
        "activation_fn": torch.nn.ReLU,
        "optimizer_class": torch.optim.SGD,
    }
    for bad in ("dict(x=os.system)", "__import__('os')", "dict(1)"):
        with pytest.raises(ValueError):
            _policy_kwargs(bad)
    schedule = algo_kwargs({"learning_rate": "lin_0.01"})["learning_rate"]
    assert schedule(1.0) == pytest.approx(0.01) and schedule(0.5) == pytest.approx(0.005)


def test_a_reward_scaling_wrapper_is_undone_before_judging(tmp_path):
    # train on rewards x 0.25; the learned values are judged in the room's own units
    wrap = {"env_wrapper": [{"baselines.wrappers.ScaleReward": {"scale": 0.25}}]}
    result = compare(
        "RLBasics/RobotRoom-v0",
        algo="dqn",
        timesteps=300,
        seed=0,
        hyperparams={**TINY, **wrap},
        eval_freq=100,
        out=tmp_path,
    )
    from stable_baselines3 import DQN

    from baselines.sb3 import read_tabular

    raw = read_tabular(DQN.load(tmp_path / "model.zip", device="cpu"), 11).Q
    np.testing.assert_allclose(result.judgement.arrays["Q_hat"], raw / 0.25, rtol=1e-6)
    assert result.metrics["return_optimal"] == pytest.approx(0.7053, abs=2e-4)  # Fig 17.3


def test_env_kwargs_are_rejected_as_rl_zoo_does_not_take_them_from_yaml():
    with pytest.raises(ValueError, match="env_kwargs"):
        compare(
            "RLBasics/RobotRoom-v0",
            algo="dqn",
            timesteps=10,
            hyperparams={"env_kwargs": {"step_reward": -1}},
        )


def test_sb3_defaults_keep_only_the_budget():
    result = compare(
        "RLBasics/CliffRoom-v0",
        algo="dqn",
        seed=0,
        hyperparams="defaults",
        timesteps=100,
        eval_freq=50,
    )
    assert result.hyperparams == {"n_timesteps": 100}


def test_a_missing_hyperparameter_file_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        compare("RLBasics/GridWorld-v0", algo="dqn", hyperparams=tmp_path / "nope.yml")


def test_module_prefixed_ids_work():
    result = compare(
        "rl_envs:RLBasics/RecyclingRobot-v0",
        algo="dqn",
        timesteps=100,
        hyperparams=TINY,
        eval_freq=50,
    )
    assert result.env_id == "RLBasics/RecyclingRobot-v0"


def test_steps_to_optimal_is_where_the_policy_stayed_optimal():
    import gymnasium as gym

    from baselines.sb3 import GroundTruthCallback
    from baselines.truth import TabularTruth

    cb = GroundTruthCallback(TabularTruth.from_env(gym.make("RLBasics/RecyclingRobot-v0")))
    flags = [(0, True), (100, False), (200, True), (300, True)]
    cb.history = [{"timesteps": t, "optimal": ok} for t, ok in flags]
    assert cb.first_optimal == 0 and cb.steps_to_optimal == 200
    cb.history.append({"timesteps": 400, "optimal": False})
    assert cb.steps_to_optimal is None and cb.first_optimal == 0


def test_verbose_prints_the_truth_to_stdout_without_out(capsys):
    compare(
        "RLBasics/RecyclingRobot-v0",
        algo="dqn",
        timesteps=100,
        hyperparams=TINY,
        eval_freq=50,
        verbose=1,
    )
    out = capsys.readouterr().out
    assert "truth/" in out and "normalized_score" in out

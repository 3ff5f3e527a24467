"""SB3 on the 10-armed bandit through ``compare``, judged against each task's q*."""

import json
import os
import tempfile

import gymnasium as gym
import numpy as np
import pytest

from baselines import REQUIRED_KEYS, compare
from baselines.compare import bandit_tasks, truth_for
from baselines.truth import BanditTaskTruth, Learned
from rl_envs.cli import main

ENV = "RLBasics/KArmedBandit-v0"


@pytest.fixture(autouse=True)
def private_tempdir(tmp_path, monkeypatch):
    systmp = tmp_path / "systmp"
    systmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(systmp))
    yield
    assert os.listdir(systmp) == []


def test_task_truth_judges_exactly():
    q = np.array([0.0, 2.0, -1.0, 1.0])
    truth = BanditTaskTruth(q)
    perfect = truth.judge(Learned(Q=q[None]))
    assert perfect.metrics["policy_agreement"] == 1.0
    assert perfect.metrics["normalized_score"] == 1.0
    assert perfect.metrics["q_error_max"] == 0.0 and perfect.metrics["value_error_max"] == 0.0
    # greedy on arm 3: exact score (1 - 0.5) / (2 - 0.5), regret 1
    wrong = truth.judge(Learned(Q=np.array([[0.0, 0.5, 0.0, 0.9]])))
    assert wrong.metrics["normalized_score"] == pytest.approx(1 / 3)
    assert wrong.metrics["policy_value_gap_max"] == pytest.approx(1.0)
    assert wrong.metrics["q_error_max"] == pytest.approx(1.5)
    # a uniform actor scores 0; its critic is judged against the actor's exact value 0.5
    uniform = truth.judge(Learned(probs=np.full((1, 4), 0.25), V=np.array([0.7])))
    assert uniform.metrics["normalized_score_stochastic"] == pytest.approx(0.0)
    assert uniform.metrics["value_error_signed_mean"] == pytest.approx(0.2)
    assert uniform.metrics["optimal_action_probability"] == pytest.approx(0.25)
    assert "best" in truth.report(perfect)


def test_truth_for_the_env_is_its_current_task():
    env = gym.make(ENV)
    env.reset(seed=3)
    truth = truth_for(env)
    np.testing.assert_array_equal(truth.q_star, env.unwrapped.q_star)
    assert truth.gamma == 0.0 and truth.n_states == 1


def test_tasks_depend_on_the_seed_not_on_how_many():
    env = gym.make(ENV).unwrapped
    np.testing.assert_array_equal(bandit_tasks(env, 3, seed=0), bandit_tasks(env, 5, seed=0)[:3])
    assert not np.array_equal(bandit_tasks(env, 3, seed=0), bandit_tasks(env, 3, seed=1))


def test_tiny_bandit_run_has_every_key_and_the_baselines_on_the_same_tasks(tmp_path):
    out = tmp_path / "run"
    result = compare(ENV, algo="dqn", timesteps=100, tasks=2, out=out, eval_freq=50)
    d = result.to_dict()
    for key in (*REQUIRED_KEYS, "average_reward", "optimal_action", "average_reward_ucb"):
        assert key in d, key
    assert d["tasks"] == 2 and d["timesteps"] == 100
    # the comparison methods run on exactly these tasks
    from baselines.bandits import run_testbed

    q = bandit_tasks(gym.make(ENV).unwrapped, 2, seed=0)
    eg = run_testbed("epsilon-greedy", runs=2, steps=100, seed=0, q_star=q, epsilon=0.1)
    assert d["average_reward_epsilon_greedy"] == pytest.approx(eg.average_reward.mean())
    assert d["best_average_reward"] == pytest.approx(q.max(axis=1).mean())
    assert [row["timesteps"] for row in d["curve"]] == [0, 50, 100]
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "curve.png", "online.png", "report.txt", "result.json", "task-0", "task-1",
    ]  # fmt: skip
    assert (out / "task-1" / "model.zip").is_file()
    assert json.loads((out / "result.json").read_text())["tasks"] == 2


def test_ppo_online_curve_counts_every_pull():
    result = compare(ENV, algo="ppo", timesteps=40, tasks=1)
    a = result.judgement.arrays
    assert a["pulls"][-1] == result.timesteps_trained == 40
    assert a["online_reward"].shape == a["epsilon_greedy_reward"].shape == (40,)
    assert "normalized_score_stochastic" in result.metrics


def test_bad_input():
    with pytest.raises(ValueError, match="tasks must be a positive integer"):
        compare(ENV, tasks=0, timesteps=10)
    with pytest.raises(ValueError, match="tasks is for bandit envs only"):
        compare("RLBasics/GridWorld-v0", tasks=3, timesteps=10)


def test_cli(capsys, tmp_path):
    argv = ["compare", ENV, "--algo", "dqn", "--timesteps", "60", "--tasks", "2"]
    assert main([*argv, "--no-progress", "--out", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert "ε-greedy ε = 0.1" in out and "UCB c = 2" in out and "greedy arm optimal" in out
    assert "task-<i>/ for 2 tasks" in out


@pytest.mark.slow
@pytest.mark.parametrize(("algo", "agreement"), [("dqn", 0.8), ("ppo", 0.6)])
def test_sb3_learns_the_best_arm(algo, agreement):
    # shipped hyperparameters, 10 tasks of 1000 pulls: measured 10/10 tasks (DQN) and 7/10
    # (PPO) with the best arm greedy, and exact normalised scores above 0.97
    result = compare(ENV, algo=algo, tasks=10, seed=0)
    m = result.metrics
    assert m["policy_agreement"] >= agreement
    assert m["normalized_score"] >= 0.95
    # while learning it earns far more than a uniform random puller (mean q*, about 0)
    assert m["average_reward"] > 0.7 * m["best_average_reward"]

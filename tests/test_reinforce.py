"""Géron's REINFORCE (deck 002; ``compare --algo reinforce``): his returns, the gradient's
sign, one seed one run, the exact optimum on a tabular env, learning on CartPole, and the
learner that does nothing scored as the uniform policy."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest

from baselines import REQUIRED_KEYS, compare
from baselines.reinforce import (
    Hyperparams,
    discount_and_normalize_rewards,
    discount_rewards,
    train_reinforce,
)
from baselines.truth import RolloutTruth
from rl_envs.cli import main

# ---------------------------------------------------------------------------- the returns


def test_discounted_returns_are_gerons_example():
    # handson-ml3, 18_reinforcement_learning.ipynb: [10, 0, -50] at γ = 0.8 -> [-22, -40, -50]
    assert discount_rewards([10, 0, -50], 0.8).tolist() == pytest.approx([-22, -40, -50])


def test_normalisation_is_one_mean_and_std_over_every_step_of_every_episode():
    got = discount_and_normalize_rewards([[10, 0, -50], [10, 20]], 0.8)
    # by hand: returns [-22, -40, -50] and [10 + 0.8 * 20, 20] = [26, 20]; over all 5 steps
    # the mean is -66/5 and the population variance 4788.8/5 = 957.76
    returns = np.array([-22.0, -40.0, -50.0, 26.0, 20.0])
    mean, std = -66 / 5, math.sqrt(957.76)
    assert returns.mean() == pytest.approx(mean) and returns.std() == pytest.approx(std)
    expected = (returns - mean) / std
    assert np.concatenate(got) == pytest.approx(expected, rel=1e-12)
    # Géron's notebook prints these
    assert got[0] == pytest.approx([-0.28435071, -0.86597718, -1.18910299], abs=1e-8)
    assert got[1] == pytest.approx([1.26665318, 1.0727777], abs=1e-8)
    # per-episode normalisation would differ: the second episode alone has mean 23
    assert got[1] != pytest.approx((returns[3:] - 23) / 3)


def test_equal_returns_give_zero_advantages_not_nan():
    got = discount_and_normalize_rewards([[1.0], [1.0], [1.0]], 0.95)
    assert [a.tolist() for a in got] == [[0.0], [0.0], [0.0]]


# ---------------------------------------------------------------------------- the gradient


class OneStep(gym.Env):
    """One state, two actions, one step: action ``good`` earns 1, the other 0."""

    observation_space = gym.spaces.Discrete(1)
    action_space = gym.spaces.Discrete(2)

    def __init__(self, good: int) -> None:
        self.good = good

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return 0, {}

    def step(self, action):
        return 0, float(action == self.good), True, False, {}


@pytest.mark.parametrize("good", [0, 1])
def test_one_update_makes_the_positive_advantage_action_likelier(good):
    """From the uniform policy, one update raises π(good) in every seed, whichever action
    is the good one: the step climbs −Â log π, not the other way."""
    for seed in range(5):
        hp = Hyperparams(n_iterations=1, n_episodes_per_update=10, init="uniform")
        before: list[float] = []

        def record(r, before=before):
            before.append(r.policy.probs([0])[0, good])

        run = train_reinforce(OneStep(good), hp, seed=seed, callback=record)
        assert before[0] == 0.5  # the output layer starts at zero: exactly uniform
        after = run.policy.probs([0])[0, good]
        assert after > 0.5 + 1e-3, (seed, after)


def test_the_same_seed_gives_the_same_run_and_another_seed_another():
    def run(seed):
        r = train_reinforce(gym.make("CartPole-v1"), Hyperparams(n_iterations=3), seed=seed)
        weights = np.concatenate(
            [p.detach().numpy().ravel() for p in r.policy.network.parameters()]
        )
        return r.curve, weights

    curve_a, w_a = run(7)
    curve_b, w_b = run(7)
    curve_c, w_c = run(8)
    assert curve_a == curve_b and np.array_equal(w_a, w_b)
    assert curve_a != curve_c and not np.array_equal(w_a, w_c)


def test_compare_on_cartpole_is_deterministic_per_seed():
    a = compare("CartPole-v1", algo="reinforce", timesteps=600, seed=3)
    b = compare("CartPole-v1", algo="reinforce", timesteps=600, seed=3)
    assert a.curve == b.curve
    for key in ("return_greedy", "return_stochastic", "return_greedy_se"):
        assert a.metrics[key] == b.metrics[key]


# ---------------------------------------------------------------------------- tabular


def test_masked_actions_get_probability_zero_and_the_untrained_policy_is_uniform():
    """ThreeStateMDP makes some actions unavailable: the policy judged puts exactly 0 there.
    The untrained network (output layer zero) is the uniform policy, exactly: score 0."""
    r = compare(
        "RLBasics/ThreeStateMDP-v0",
        algo="reinforce",
        timesteps=400,
        hyperparams={"init": "uniform", "n_iterations": 1},
    )
    model = gym.make("RLBasics/ThreeStateMDP-v0").unwrapped.model
    probs = r.judgement.arrays["probs"]
    assert np.all(probs[~model.action_mask] == 0.0)
    first = r.curve[0]
    assert first["timesteps"] == 0
    assert abs(first["normalized_score"]) < 1e-12
    assert abs(first["normalized_score_stochastic"]) < 1e-12
    assert first["optimal"] is False
    assert r.metrics["value_error_max"] is None  # an actor without a critic


def test_a_learner_that_does_nothing_scores_as_the_uniform_policy():
    """The near-miss: a step size of 1e-12 leaves the uniform policy where it started. Its
    stochastic policy is the uniform one to 1e-9 and it is never judged optimal; its greedy
    choice, read exactly, is whichever action the last bits favour (no tie any more)."""
    r = compare(
        "RLBasics/RecyclingRobot-v0",
        algo="reinforce",
        timesteps=3000,
        hyperparams={"init": "uniform", "learning_rate": 1e-12},
    )
    assert abs(r.metrics["normalized_score_stochastic"]) < 1e-9
    assert not r.metrics["reached_optimum"] and r.steps_to_optimal is None
    assert r.first_optimal is None


@pytest.mark.slow
def test_reinforce_reaches_the_recycling_robots_exact_optimum():
    """The shipped entry (step size 0.05) is optimal from 28k-56k steps in seeds 0-4."""
    r = compare("RLBasics/RecyclingRobot-v0", algo="reinforce", timesteps=60_000, seed=0)
    m = r.metrics
    assert m["reached_optimum"] and m["policy_agreement"] == 1.0
    assert m["normalized_score"] == pytest.approx(1.0) and m["normalized_score_stochastic"] >= 0.99
    assert r.steps_to_optimal is not None and r.steps_to_optimal <= 60_000


# ---------------------------------------------------------------------------- CartPole


class Uniform:
    def probs(self, observations, masks=None):
        return np.full((len(observations), 2), 0.5)


def test_a_learner_that_does_nothing_on_cartpole_plays_as_the_uniform_policy():
    """The near-miss on the no-model path: the stochastic policy of an untrained uniform
    network, judged on the same seeded episodes, earns what the uniform actor earns."""
    r = compare(
        "CartPole-v1",
        algo="reinforce",
        timesteps=300,
        seed=4,
        hyperparams={"init": "uniform", "learning_rate": 1e-12},
    )
    uniform = RolloutTruth("CartPole-v1", 0.95, seed=4).judge(Uniform()).metrics
    assert r.metrics["return_stochastic"] == uniform["return_stochastic"]
    assert r.metrics["return_stochastic"] < 30 and not r.metrics["reached_optimum"]


@pytest.mark.slow
def test_reinforce_learns_on_cartpole_across_seeds():
    """50 updates (about 20k steps) lift the stochastic policy's mean return well above
    the uniform random policy's (about 22), across 5 seeds: the learned mean minus the
    random one is more than 4 standard errors of the seeds' spread plus the random one's."""
    random = RolloutTruth("CartPole-v1", 0.95, seed=0).judge(Uniform()).metrics
    assert 18 < random["return_stochastic"] < 27
    learned = [
        compare("CartPole-v1", algo="reinforce", seed=s, hyperparams={"n_iterations": 50})
        for s in range(5)
    ]
    returns = np.array([r.metrics["return_stochastic"] for r in learned])
    se = math.hypot(returns.std(ddof=1) / math.sqrt(returns.size), random["return_stochastic_se"])
    assert returns.mean() - random["return_stochastic"] > 4 * se, returns
    assert all(r.timesteps_trained < 60_000 for r in learned)


def test_the_uniform_actor_is_judged_with_ties_and_the_same_episodes_per_seed():
    truth = RolloutTruth("CartPole-v1", 0.95, seed=1, episodes=20)
    a, b = truth.judge(Uniform()), truth.judge(Uniform())
    assert np.array_equal(a.arrays["returns_greedy"], b.arrays["returns_greedy"])
    # greedy over an exact tie is the uniform policy, drawn from another stream
    assert a.metrics["return_greedy"] != a.metrics["return_stochastic"]
    assert a.metrics["return_max"] == 500 and a.metrics["reached_optimum"] is False
    capped = RolloutTruth("CartPole-v1", 0.95, env_kwargs={"max_episode_steps": 200})
    assert capped.judge(Uniform()).metrics["return_max"] == 200


# ---------------------------------------------------------------------------- refusals


@pytest.mark.parametrize(
    ("env_id", "kwargs", "error", "match"),
    [
        ("CartPole-v1", {"hyperparams": {"n_iterations": 0}}, ValueError,
         "n_iterations must be a positive integer, got 0"),
        ("CartPole-v1", {"hyperparams": {"n_episodes_per_update": 0}}, ValueError,
         "n_episodes_per_update must be a positive integer, got 0"),
        ("CartPole-v1", {"hyperparams": {"learning_rate": 0}}, ValueError,
         r"learning_rate must be a finite number > 0, got 0"),
        ("CartPole-v1", {"hyperparams": {"learning_rate": -1e-3}}, ValueError,
         r"learning_rate must be a finite number > 0"),
        ("CartPole-v1", {"gamma": 1.5}, ValueError, r"gamma must be a finite number in \[0, 1\]"),
        ("CartPole-v1", {"hyperparams": {"activation": "tanh"}}, ValueError,
         r"activation must be one of \['relu', 'elu'\], got 'tanh'"),
        ("CartPole-v1", {"hyperparams": {"epochs": 3}}, ValueError,
         r"reinforce has no hyperparameter\(s\) \['epochs'\]"),
        ("RLBasics/LinearQuadratic-v0", {}, ValueError,
         r"reinforce needs Discrete actions; got Box\("),
        ("RLBasics/KArmedBandit-v0", {}, ValueError, "reinforce is not judged on a bandit"),
        ("RLBasics/GridWorld-v0", {"hyperparams": {"gamma": 0.5}}, ValueError,
         "the exact truth uses the env's gamma=0.9"),
    ],
)  # fmt: skip
def test_bad_input_is_refused_naming_the_argument(env_id, kwargs, error, match):
    with pytest.raises(error, match=match):
        compare(env_id, algo="reinforce", **kwargs)


@pytest.mark.parametrize("algo", ["q-learning", "dqn"])
def test_other_learners_on_cartpole_are_refused_naming_reinforce(algo):
    with pytest.raises(TypeError, match=r"no exact tabular model.*--algo reinforce"):
        compare("CartPole-v1", algo=algo)


def test_the_shipped_entries_pass_the_checks():
    import yaml

    from baselines.config import hyperparams_file
    from baselines.plan import plan_run

    table = yaml.safe_load(hyperparams_file("reinforce").read_text())
    assert table["CartPole-v1"] == {
        "n_iterations": 150, "n_episodes_per_update": 10, "n_max_steps": 200, "gamma": 0.95,
        "learning_rate": 0.01, "hidden_units": 5, "activation": "relu", "init": "keras",
    }  # fmt: skip
    for env_id in table:
        plan = plan_run(env_id, algo="reinforce")
        assert plan.budget == Hyperparams.from_entry(plan.entry).max_steps
    assert plan_run("CartPole-v1", algo="reinforce").budget == 150 * 10 * 200


# ---------------------------------------------------------------------------- the CLI


def test_cli_json_and_out_on_cartpole(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["compare", "CartPole-v1", "--algo", "reinforce", "--timesteps", "500", "--json",
            "--no-progress", "--out", str(out), "-k", "max_episode_steps=200"]  # fmt: skip
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    for key in (*REQUIRED_KEYS, "return_greedy", "return_stochastic", "return_max"):
        assert key in data
    assert data["return_max"] == 200 and data["timesteps"] == 500
    assert data["timesteps_trained"] >= 500 and data["eval_episodes"] == 100
    assert data["curve"][0]["return_train"] > 0
    assert {p.name for p in out.iterdir()} >= {"result.json", "curve.png", "model.pt"}


def test_iterations_are_for_the_reinforce_figure_only():
    with pytest.raises(SystemExit, match="--iterations is for the reinforce figure"):
        main(["figure", "18-9", "--iterations", "3", "--no-dqn"])


def test_cli_summary_on_a_tabular_env(capsys):
    argv = ["compare", "RLBasics/RecyclingRobot-v0", "--algo", "reinforce", "--timesteps",
            "300", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "(stochastic policy, exact)" in text and "no learned values" in text


def test_importing_the_packages_loads_no_torch():
    """REINFORCE's torch is imported by its module only, when a run plans or trains."""
    import subprocess
    import sys

    code = (
        "import sys, rl_envs, baselines\n"
        "from baselines import compare\n"
        "from baselines.plan import plan_run\n"
        "plan_run('RLBasics/RecyclingRobot-v0', algo='q-learning')\n"
        "print(sorted(m for m in ('torch', 'stable_baselines3', 'numba') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

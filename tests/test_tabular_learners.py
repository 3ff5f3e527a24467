"""The lectures' tabular learners converge to the exact values (fixed seeds, 10^5 steps)."""

import json

import gymnasium as gym
import numpy as np
import pytest

import rl_envs  # noqa: F401
from baselines import compare
from baselines.tabular import (
    LEARNERS,
    PREDICTION,
    _usable,
    learner_params,
    mc_control,
    n_step_td,
    q_learning,
    td0_prediction,
)
from baselines.truth import TabularTruth
from rl_envs.cli import main

rng = np.random.default_rng


def judge(env_id: str, algo: str, steps: int = 100_000, seed: int = 0, **kwargs):
    env = gym.make(env_id)
    result = LEARNERS[algo](env, steps=steps, rng=rng(seed), **kwargs)
    return result, TabularTruth.from_env(env).judge(result.learned()).metrics


@pytest.mark.parametrize("algo", PREDICTION)
@pytest.mark.parametrize("env_id", ["RLBasics/RecyclingRobot-v0", "RLBasics/ThreeStateMDP-v0"])
def test_prediction_learners_reach_v_pi(env_id, algo):
    # the uniform random policy over the available actions; v_π exact by a linear solve
    _, m = judge(env_id, algo)
    assert m["value_error_relative"] < 0.05, m
    assert m["policy_agreement"] is None and m["normalized_score"] is None


def test_td0_reproduces_gridworld_figure_3_2():
    # S&B Figure 3.2 (random policy, γ = 0.9): 8.8 at A, 5.3 at B, 3.3 top-left
    result, m = judge("RLBasics/GridWorld-v0", "td0", steps=200_000, alpha=1.0, alpha_decay=0.05)
    assert m["value_error_max"] < 0.5, m
    V = gym.make("RLBasics/GridWorld-v0").unwrapped.to_grid(result.V)
    np.testing.assert_allclose(V[0, [0, 1, 3]], [3.3, 8.8, 5.3], atol=0.5)


@pytest.mark.parametrize(
    ("env_id", "algo", "kwargs", "v_tol"),
    [
        ("RLBasics/GridWorld-v0", "q-learning", {"epsilon": 1.0}, 0.01),
        ("RLBasics/ThreeStateMDP-v0", "q-learning", {"epsilon": 1.0}, 1.5),
        ("RLBasics/RecyclingRobot-v0", "q-learning", {"epsilon": 1.0}, 0.1),
        ("RLBasics/RecyclingRobot-v0", "q-learning-f", {"kappa": 100.0}, 0.5),  # bonus bias
        ("RLBasics/ThreeStateMDP-v0", "q-learning-f", {"kappa": 10.0}, None),
        (
            "RLBasics/RecyclingRobot-v0",
            "sarsa",
            {"epsilon": 1.0, "epsilon_final": 0.01, "epsilon_decay_steps": 80_000},
            0.5,
        ),
        ("RLBasics/RecyclingRobot-v0", "mc-es", {}, 0.3),
        ("RLBasics/RecyclingRobot-v0", "mc-control", {}, 0.6),
        ("RLBasics/ThreeStateMDP-v0", "mc-control", {"epsilon": 0.3}, None),
    ],
)
def test_control_learners_find_the_optimal_policy(env_id, algo, kwargs, v_tol):
    # max_a Q̂ against v* (SARSA and MC control rarely retry poor actions, so their Q̂ of
    # those stays rough; Q-learning with random behaviour learns all of q*: see below)
    _, m = judge(env_id, algo, **kwargs)
    assert m["normalized_score"] > 0.99, m
    if v_tol is not None:
        assert m["policy_agreement"] == 1.0, m
        assert m["value_error_max"] < v_tol, m


def test_q_learning_with_random_behaviour_is_exact_on_a_deterministic_grid():
    _, m = judge("RLBasics/GridWorld-v0", "q-learning", epsilon=1.0)
    assert m["policy_agreement"] == 1.0
    assert m["q_error_max"] < 0.01


def test_one_step_td_is_td0():
    env = gym.make("RLBasics/GridWorld-v0")
    a = td0_prediction(env, steps=5000, rng=rng(3))
    b = n_step_td(env, n=1, steps=5000, rng=rng(3))
    np.testing.assert_array_equal(a.V, b.V)


def test_same_seed_same_result_and_seeds_differ():
    env = gym.make("RLBasics/ThreeStateMDP-v0")
    a = q_learning(env, steps=3000, rng=rng(1))
    b = q_learning(gym.make("RLBasics/ThreeStateMDP-v0"), steps=3000, rng=rng(1))
    c = q_learning(env, steps=3000, rng=rng(2))
    np.testing.assert_array_equal(a.Q, b.Q)
    assert not np.array_equal(a.Q, c.Q)


def test_learners_respect_the_action_mask():
    result, _ = judge("RLBasics/ThreeStateMDP-v0", "q-learning", steps=5000)
    mask = gym.make("RLBasics/ThreeStateMDP-v0").unwrapped.model.action_mask
    assert (result.visits[~mask] == 0).all()
    assert (result.visits[mask] > 0).all()


def test_exploring_starts_start_everywhere():
    result = mc_control(
        gym.make("RLBasics/RobotRoom-v0"), exploring_starts=True, steps=20_000, rng=rng(0)
    )
    model = gym.make("RLBasics/RobotRoom-v0").unwrapped.model
    assert (result.visits[~model.terminal] > 0).all()


def test_budget_and_callback_schedule():
    seen = []
    result = q_learning(
        gym.make("RLBasics/GridWorld-v0"),
        steps=1000,
        rng=rng(0),
        eval_freq=250,
        callback=lambda t, learned: seen.append(t),
    )
    assert result.steps == 1000 and result.visits.sum() == 1000
    assert seen[0] == 0 and seen[-1] == 1000
    assert sorted(set(seen)) == [0, 250, 500, 750, 1000]
    assert result.episodes == 10  # 100-step time limit


def test_monte_carlo_uses_only_returns_it_can_see():
    # γ = 0.9, tol 1e-3: a return that misses γ^k of weight with k >= 66 is used
    assert _usable(0.9, 1e-3, 100, truncated=True) == 35
    assert _usable(0.9, 1e-3, 100, truncated=False) == 100
    assert _usable(1.0, 1e-3, 100, truncated=True) == 0
    assert 0.9**66 <= 1e-3 < 0.9**65


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("algo", "kwargs", "match"),
    [
        ("td0", {"alpha": 0.0}, "alpha"),
        ("td0", {"alpha": 1.5}, "alpha"),
        ("q-learning", {"epsilon": -0.1}, "epsilon"),
        ("q-learning", {"epsilon": 1.1}, "epsilon"),
        ("q-learning", {"epsilon_final": 0.1}, "epsilon_decay_steps"),
        ("n-step-td", {"n": 0}, "n must be"),
        ("q-learning-f", {"kappa": -1.0}, "kappa"),
        ("mc", {"tail_tol": 0.0}, "tail_tol"),
        ("td0", {"policy": np.ones((25, 4))}, "policy"),
        ("sarsa", {"gamma": 1.5}, "gamma"),
    ],
)
def test_bad_hyperparameters_are_named(algo, kwargs, match):
    with pytest.raises(ValueError, match=match):
        LEARNERS[algo](gym.make("RLBasics/GridWorld-v0"), steps=10, rng=rng(0), **kwargs)


def test_bad_budget_rng_and_env():
    env = gym.make("RLBasics/GridWorld-v0")
    with pytest.raises(ValueError, match="steps"):
        q_learning(env, steps=0, rng=rng(0))
    with pytest.raises(TypeError, match="Generator"):
        q_learning(env, steps=10, rng=0)
    with pytest.raises(TypeError, match="Discrete observation"):
        q_learning(gym.make("RLBasics/LinearQuadratic-v0"), steps=10, rng=rng(0))


def test_reset_into_a_state_is_validated():
    env = gym.make("RLBasics/RobotRoom-v0")
    s, info = env.reset(seed=0, options={"state": 4})
    assert s == 4 and info["prob"] == 1.0
    terminal = int(np.flatnonzero(env.unwrapped.model.terminal)[0])
    for bad in (terminal, -1, 99, "a"):
        with pytest.raises(ValueError, match="options\\['state'\\]"):
            env.reset(options={"state": bad})


def test_learner_params_are_what_compare_accepts():
    assert {"alpha", "epsilon", "kappa"} <= learner_params("q-learning")
    assert "first_visit" not in learner_params("mc-every-visit")
    assert not {"exploring_starts", "epsilon"} & learner_params("mc-es")  # ES is greedy


# ---------------------------------------------------------------- through compare
def test_compare_runs_a_tabular_learner(tmp_path):
    r = compare(
        "RLBasics/GridWorld-v0",
        algo="q-learning",
        timesteps=50_000,
        hyperparams={"epsilon": 1.0},
        out=tmp_path,
    )
    assert r.metrics["policy_agreement"] == 1.0
    assert r.steps_to_optimal is not None and r.curve[-1]["timesteps"] == 50_000
    saved = np.load(tmp_path / "model.npz")
    np.testing.assert_allclose(saved["Q"], r.judgement.arrays["Q_hat"])
    assert {p.name for p in tmp_path.iterdir()} >= {
        "model.npz",
        "result.json",
        "values.png",
        "curve.png",
        "report.txt",
    }


def test_compare_prediction_json(tmp_path, capsys):
    code = main(
        [
            "compare",
            "RLBasics/RecyclingRobot-v0",
            "--algo",
            "td0",
            "--timesteps",
            "20000",
            "--json",
            "--no-progress",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["policy_agreement"] is None and out["value_error_relative"] < 0.05
    assert (tmp_path / "values.png").stat().st_size > 0


def test_compare_rejects_unknown_tabular_hyperparameters_and_non_tabular_envs():
    with pytest.raises(ValueError, match="no hyperparameter\\(s\\) \\['learning_rate'\\]"):
        compare("RLBasics/GridWorld-v0", algo="sarsa", hyperparams={"learning_rate": 0.1})
    with pytest.raises(ValueError, match="tabular learner"):
        compare("RLBasics/LinearQuadratic-v0", algo="q-learning", timesteps=10)

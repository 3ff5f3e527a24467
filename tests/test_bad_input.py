"""Environment arguments: every bad value is a clear error naming the argument."""

import gymnasium as gym
import pytest


@pytest.mark.parametrize(
    ("env_id", "kwargs", "error", "match"),
    [
        ("RLBasics/GridWorld-v0", {"foo": 1}, TypeError, "foo"),
        (
            "RLBasics/RobotRoom-v0",
            {"p_intended": 1.5},
            ValueError,
            r"p_intended must be a finite number in \[0, 1\]",
        ),
        ("RLBasics/RobotRoom-v0", {"p_intended": -0.1}, ValueError, "p_intended"),
        ("RLBasics/RecyclingRobot-v0", {"alpha": 2}, ValueError, "alpha"),
        ("RLBasics/RecyclingRobot-v0", {"beta": -1}, ValueError, "beta"),
        ("RLBasics/GridWorld-v0", {"gamma": 1.1}, ValueError, r"gamma must be in \[0, 1\]"),
        ("RLBasics/CliffRoom-v0", {"gamma": -0.5}, ValueError, "gamma"),
        ("RLBasics/RobotRoom-v0", {"step_reward": float("nan")}, ValueError, "step_reward must"),
        ("RLBasics/CliffRoom-v0", {"red_reward": "a lot"}, ValueError, "red_reward must be"),
        ("RLBasics/GridWorld-v0", {"a_reward": float("inf")}, ValueError, "a_reward must be"),
        ("RLBasics/RecyclingRobot-v0", {"rescue_reward": None}, ValueError, "rescue_reward"),
        # maps
        ("RLBasics/CliffRoom-v0", {"desc": ["...G"]}, ValueError, "exactly one start 'S'"),
        ("RLBasics/CliffRoom-v0", {"desc": ["S..."]}, ValueError, "at least one goal 'G'"),
        ("RLBasics/CliffRoom-v0", {"desc": ["SSG"]}, ValueError, "got 2 'S'"),
        (
            "RLBasics/CliffRoom-v0",
            {"desc": ["S.X", "..G"]},
            ValueError,
            r"unknown character\(s\) \['X'\]",
        ),
        ("RLBasics/CliffRoom-v0", {"desc": ["S..", "G"]}, ValueError, "rectangular"),
        ("RLBasics/CliffRoom-v0", {"desc": []}, ValueError, "non-empty list of row strings"),
        ("RLBasics/CliffRoom-v0", {"desc": "SG"}, ValueError, "non-empty list of row strings"),
        ("RLBasics/CliffRoom-v0", {"desc": [""]}, ValueError, "non-empty rows"),
        ("RLBasics/RobotRoom-v0", {"desc": ["S..."]}, ValueError, "terminal cell"),
        ("RLBasics/RobotRoom-v0", {"desc": ["..+"]}, ValueError, "exactly one start"),
        ("RLBasics/GridWorld-v0", {"desc": [".A..."]}, ValueError, "'A' and its destination 'a'"),
        ("RLBasics/GridWorld-v0", {"desc": ["AAa.a"]}, ValueError, "exactly once"),
        ("RLBasics/GridWorld-v0", {"desc": [".A.B.", ".a.bG"]}, ValueError, "unknown character"),
    ],
)
def test_bad_env_arguments(env_id, kwargs, error, match):
    with pytest.raises(error, match=match):
        gym.make(env_id, **kwargs)


def test_a_wall_only_room_has_no_states():
    with pytest.raises(ValueError, match="exactly one start"):
        gym.make("RLBasics/CliffRoom-v0", desc=["##", "##"])


def test_a_room_too_big_for_a_dense_model_is_built_sparse():
    # 6,400 cells: a dense (S, A, S) P and R would take 2.4 GiB; sparse, 25,600 transitions
    desc = ["S" + "." * 79] + ["." * 80] * 78 + ["." * 79 + "G"]
    m = gym.make("RLBasics/CliffRoom-v0", desc=desc).unwrapped.model
    assert m.is_sparse and m.nnz == 6400 * 4
    small = gym.make("RLBasics/CliffRoom-v0").unwrapped.model
    assert not small.is_sparse


@pytest.mark.parametrize(
    ("env_id", "algo", "hyperparams", "match"),
    [
        ("RLBasics/LinearQuadratic-v0", "dqn", None, r"dqn needs Discrete actions; .* \(use "
         "ppo or a2c\\)"),
        ("RLBasics/LinearQuadratic-v0", "sarsa", None, "no tabular model .*use ppo or a2c"),
        ("RLBasics/KArmedBandit-v0", "q-learning", None, "use dqn or ppo or a2c"),
        ("RLBasics/GridWorld-v0", "afterstate-td", None, "needs an env with afterstate"),
        ("RLBasics/GridWorld-v0", "q-learning", {"alpha": -1.0}, r"alpha must be a finite number"),
        ("RLBasics/GridWorld-v0", "q-learning", {"alfa": 0.1}, r"has no hyperparameter\(s\) "
         r"\['alfa'\]; it takes \['alpha'"),
    ],
)  # fmt: skip
def test_compare_refuses_before_training(env_id, algo, hyperparams, match):
    from baselines.compare import compare, plan_run

    for call in (plan_run, compare):
        with pytest.raises(ValueError, match=match):
            call(env_id, algo=algo, hyperparams=hyperparams)

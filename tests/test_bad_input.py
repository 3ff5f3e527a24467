"""Environment arguments: every bad value is a clear error naming the argument."""

import gymnasium as gym
import numpy as np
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
        (
            "RLBasics/GridWorld-v0",
            {"gamma": 1.1},
            ValueError,
            r"gamma must be a finite number in \[0, 1\], got 1.1",
        ),
        # issue 16: a string or a bool is not a number (before: a '<=' TypeError, or True
        # taken as 1)
        ("RLBasics/GridWorld-v0", {"gamma": "0.9"}, ValueError, r"\[0, 1\], got '0.9'$"),
        ("RLBasics/RobotRoom-v0", {"gamma": True}, ValueError, r"\[0, 1\], got True$"),
        ("RLBasics/TicTacToe-v0", {"gamma": "1"}, ValueError, "gamma must be a finite number"),
        ("RLBasics/RobotRoom-v0", {"step_reward": True}, ValueError, "step_reward must be a"),
        ("RLBasics/KArmedBandit-v0", {"steps": True}, ValueError, "steps must be a positive"),
        ("RLBasics/KArmedBandit-v0", {"k": 10.0}, ValueError, "k must be an integer in 2..1000000"),
        ("RLBasics/KArmedBandit-v0", {"q_std": "1"}, ValueError, "q_std must be a finite number"),
        (
            "RLBasics/KArmedBandit-v0",
            {"k": 2, "q_star": ["1", "2"]},
            ValueError,
            r"q_star must be 2 finite numbers \(one per arm\), got \['1', '2'\]",
        ),
        ("RLBasics/LinearQuadratic-v0", {"max_action": "20"}, ValueError, "max_action must be"),
        ("RLBasics/LinearQuadratic-v0", {"max_action": True}, ValueError, "max_action must be"),
        ("RLBasics/LinearQuadratic-v0", {"horizon": 50.0}, ValueError, "horizon must be a"),
        ("RLBasics/LinearQuadratic-v0", {"x0_std": "2"}, ValueError, "x0_std must be a finite"),
        (
            "RLBasics/TicTacToe-v0",
            {"opponent": ["random"]},  # before: "unhashable type: 'list'" from the cache
            ValueError,
            r"opponent must be one of \['random', 'epsilon-best'\], got \['random'\]",
        ),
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


# ---------------------------------------------------------------------------- reset options
@pytest.mark.parametrize(
    ("env_id", "options", "match"),
    [
        # before: AttributeError: 'str' object has no attribute 'get'
        ("RLBasics/GridWorld-v0", "state", r"options must be None or a dict with the key\(s\) "
         r"'state', got 'state'"),
        ("RLBasics/GridWorld-v0", [("state", 3)], "options must be None or a dict"),
        # before: silently ignored (the episode started from the sampled start)
        ("RLBasics/GridWorld-v0", {"stat": 3}, r"unknown key\(s\) \['stat'\]; it takes the "
         r"key\(s\) 'state'"),
        ("RLBasics/KArmedBandit-v0", {"state": 0}, r"unknown key\(s\) \['state'\]; it takes "
         "no keys"),
        ("RLBasics/LinearQuadratic-v0", {"x0": 1.0}, r"unknown key\(s\) \['x0'\]"),
        # before: True was state 1
        ("RLBasics/GridWorld-v0", {"state": True}, r"options\['state'\] must be an integer "
         "state, got True"),
        ("RLBasics/GridWorld-v0", {"state": 2.0}, r"options\['state'\] must be an integer"),
        # before: the board was used and the state silently ignored
        ("RLBasics/TicTacToe-v0", {"board": [0] * 9, "state": 5}, "options takes 'board' or "
         "'state', not both"),
        ("RLBasics/TicTacToe-v0", {"board": [0] * 9, "state": 0}, "not both"),
        ("RLBasics/TicTacToe-v0", {"boards": [0] * 9}, r"it takes the key\(s\) 'board', "
         "'state'"),
    ],
)  # fmt: skip
def test_bad_reset_options(env_id, options, match):
    env = gym.make(env_id)
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


def test_good_reset_options_still_work():
    env = gym.make("RLBasics/TicTacToe-v0").unwrapped
    assert env.reset(options={"state": 5})[0] == 5
    board = env.board(5)
    assert env.reset(options={"board": board})[0] == 5
    assert env.reset(options={})[0] == env.reset(options=None)[0] == env.state_of([0] * 9)
    assert gym.make("RLBasics/GridWorld-v0").reset(options={"state": 7})[0] == 7


# ---------------------------------------------------------------------------- learners
def _q_learning(**kwargs):
    from baselines.tabular import q_learning

    env = gym.make("RLBasics/GridWorld-v0")
    return q_learning(env, steps=5, rng=np.random.default_rng(0), **kwargs)


def _mc(**kwargs):
    from baselines.tabular import mc_prediction

    env = gym.make("RLBasics/GridWorld-v0")
    return mc_prediction(env, steps=5, rng=np.random.default_rng(0), **kwargs)


def _testbed(**kwargs):
    from baselines.bandits import run_testbed

    return run_testbed(kwargs.pop("method", "epsilon-greedy"), **{"runs": 2, "steps": 2, **kwargs})


def _lq(method="reinforce", **kwargs):
    from baselines import lq

    fn = {"reinforce": lq.reinforce, "es": lq.simple_es, "cma": lq.cma_es}[method]
    return fn(iterations=1, **kwargs)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        # tabular learners (before: 10.0 and "no" accepted, 1.5 truncated to action 1,
        # action 7 an IndexError)
        (lambda: _q_learning(alpha="0.5"), r"alpha must be a finite number in \(0, 1\], got '0.5'"),
        (lambda: _q_learning(epsilon=True), "epsilon must be a finite number"),
        (lambda: _q_learning(epsilon_final=0.1, epsilon_decay_steps=10.0),
         "epsilon_decay_steps must be a positive integer, got 10.0"),
        (lambda: _q_learning(gamma="0.9"), r"gamma must be a finite number in \[0, 1\]"),
        (lambda: _q_learning(kappa="1"), "kappa must be a finite number"),
        (lambda: _mc(first_visit="no"), r"first_visit must be one of \[True, False\], got 'no'"),
        (lambda: _mc(policy=[1.5] * 25), r"policy as \(25,\) actions must hold integers in 0..3"),
        (lambda: _mc(policy=[7] * 25), r"policy as \(25,\) actions must hold integers in 0..3"),
        (lambda: _mc(policy=["0"] * 25), r"policy must be \(25,\) actions or \(25, 4\)"),
        # bandit methods (before: "1" and "5" converted, 2.0 runs accepted, numpy's
        # "expected non-negative integer" for the seed)
        (lambda: _testbed(method="softmax", tau="1"), "tau must be a finite number > 0, got '1'"),
        (lambda: _testbed(initial="5"), "initial must be a finite number, got '5'"),
        (lambda: _testbed(q_mean="5"), "q_mean must be a finite number, got '5'"),
        (lambda: _testbed(runs=2.0), "runs must be a positive integer, got 2.0"),
        (lambda: _testbed(seed=-1), r"seed must be an integer in 0\.\.4294967295, got -1"),
        (lambda: _testbed(k=10.0), "k must be an integer >= 2, got 10.0"),
        # LQ learners (before: "no" and ("0", "0") accepted, numpy's message for the seed)
        (lambda: _lq(normalize="no"), r"normalize must be one of \[True, False\]"),
        (lambda: _lq(seed=-1), r"seed must be an integer in 0\.\.4294967295, got -1"),
        (lambda: _lq(theta0=("0", "0")), "theta0 must be two finite numbers"),
        (lambda: _lq("es", mirrored=1), r"mirrored must be one of \[True, False\], got 1"),
        (lambda: _lq("es", population=50.0), "population must be a positive integer, got 50.0"),
        (lambda: _lq(horizon=50.0), "horizon must be a positive integer, got 50.0"),  # TypeError
        (lambda: _lq("cma", horizon=50.0), "horizon must be a positive integer, got 50.0"),
    ],
)  # fmt: skip
def test_learners_refuse_strings_bools_and_floats_for_counts(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_cma_takes_the_largest_seed():
    """Before: cma's "Seed must be between 0 and 2**32 - 1" (it was given seed + 1)."""
    from baselines.lq import cma_es

    run = cma_es(iterations=1, seed=2**32 - 1)
    assert np.isfinite(run.J).all()


@pytest.mark.parametrize(
    ("algo", "hyperparams", "match"),
    [
        # before: accepted here, then SB3's AssertionError (or TypeError) inside its constructor
        ("dqn", {"learning_rate": "abc"}, r"^learning_rate must be a finite number > 0, 'lin_X'"),
        ("dqn", {"learning_rate": "lin_abc"}, r"^learning_rate must be .* got 'lin_abc'"),
        ("dqn", {"learning_rate": 0}, r"^learning_rate must be"),
        ("dqn", {"buffer_size": 1e4}, r"^buffer_size must be an integer in 1..10+, got 10000.0"),
        ("dqn", {"batch_size": "64"}, r"^batch_size must be a positive integer, got '64'"),
        ("dqn", {"exploration_final_eps": 1.5}, r"^exploration_final_eps must be a finite number "
         r"in \[0, 1\]"),
        ("dqn", {"train_freq": [4, "steps"]}, r"train_freq's unit must be one of \['step', "
         r"'episode'\]"),
        ("dqn", {"train_freq": "4"}, r"^train_freq must be a positive integer or \[n, 'step'"),
        ("dqn", {"learning_starts": -1}, r"^learning_starts must be a non-negative integer"),
        ("dqn", {"policy": "Mlp"}, r"^policy must be one of \['MlpPolicy'"),
        ("ppo", {"clip_range": -0.2}, r"^clip_range must be a finite number > 0"),
        ("ppo", {"n_epochs": True}, r"^n_epochs must be a positive integer, got True"),
        ("ppo", {"ent_coef": "0.01"}, r"^ent_coef must be a finite number >= 0, got '0.01'"),
        ("ppo", {"gae_lambda": 2}, r"^gae_lambda must be a finite number in \[0, 1\]"),
        ("ppo", {"n_envs": 0}, r"^n_envs must be a positive integer, got 0"),
        ("ppo", {"target_kl": 0}, r"^target_kl must be a finite number > 0"),
        ("a2c", {"use_rms_prop": "yes"}, r"^use_rms_prop must be one of \[True, False\]"),
        ("a2c", {"max_grad_norm": "inf"}, r"^max_grad_norm must be a finite number > 0"),
        ("dqn", {"gamma": "0.9"}, r"^gamma must be a finite number in \[0, 1\], got '0.9'"),
        ("dqn", {"gamma": 0.5}, "the exact truth uses the env's gamma=0.9"),
    ],
)  # fmt: skip
def test_sb3_hyperparameter_values_are_checked_before_training(algo, hyperparams, match):
    from baselines.compare import plan_run

    with pytest.raises(ValueError, match=match):
        plan_run("RLBasics/GridWorld-v0", algo=algo, hyperparams=hyperparams)


def test_the_shipped_sb3_hyperparameters_pass_the_checks():
    import yaml

    from baselines.compare import plan_run
    from baselines.config import hyperparams_file

    for algo in ("dqn", "ppo"):
        for env_id in yaml.safe_load(hyperparams_file(algo).read_text()):
            plan_run(env_id, algo=algo)


def test_a_gamma_for_compare():
    from baselines.compare import plan_run

    # an RLBasics env: the chosen gamma replaces the shipped entry's
    assert plan_run("RLBasics/GridWorld-v0", algo="dqn", gamma=0.5).entry["gamma"] == 0.5
    # a toy_text env: required, and then enough
    plan = plan_run("FrozenLake-v1", algo="q-learning", gamma=0.95)
    assert plan.gamma == 0.95
    with pytest.raises(ValueError, match="FrozenLake-v1 has no textbook gamma"):
        plan_run("FrozenLake-v1", algo="dqn")
    with pytest.raises(ValueError, match=r"gamma is fixed for RLBasics/LinearQuadratic-v0"):
        plan_run("RLBasics/LinearQuadratic-v0", algo="ppo", gamma=0.9)
    with pytest.raises(TypeError, match="CartPoleEnv has no exact tabular model"):
        plan_run("CartPole-v1", algo="dqn", gamma=0.9)


def test_judge_takes_a_toy_text_env_with_a_gamma():
    from baselines import judge
    from rl_envs.model import TabularModel
    from rl_envs.solvers import value_iteration

    m = TabularModel.from_toy_text(gym.make("FrozenLake-v1"))
    Q = value_iteration(m, gamma=0.9).Q
    metrics = judge("FrozenLake-v1", Q=np.where(np.isfinite(Q), Q, 0.0), gamma=0.9)
    assert metrics["normalized_score"] == pytest.approx(1.0) and metrics["reached_optimum"]
    with pytest.raises(ValueError, match="FrozenLake-v1 has no textbook gamma"):
        judge("FrozenLake-v1", Q=Q)


def test_figure_refuses_an_unknown_env_by_name():
    """Before: gymnasium's NameNotFound traceback."""
    from baselines.geron import error_curves

    with pytest.raises(ValueError, match="unknown env id 'RLBasics/Nope-v0'; known: RLBasics/"):
        error_curves("RLBasics/Nope-v0", dqn=False)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        # before: 2.7 read as state 2, -1 as the forfeit state, 99999 an IndexError
        (lambda env: env.board(2.7), r"state must be an integer in 0\.\.3381, got 2\.7"),
        (lambda env: env.board(-1), r"state must be an integer in 0\.\.3381, got -1"),
        (lambda env: env.board(99999), r"state must be an integer in 0\.\.3381, got 99999"),
        # before: 0.5 and '0' read as state 0
        (lambda env: env.afterstate(0.5, 0), r"non-final state in 0\.\.2422 .* got \(0\.5, 0\)"),
        (lambda env: env.afterstate("0", 0), r"got \('0', 0\)"),
        # before: True read as X
        (lambda env: env.state_of([True] + [False] * 8), "board must be 9 cells of 0"),
    ],
)
def test_tic_tac_toe_positions_are_checked(call, match):
    env = gym.make("RLBasics/TicTacToe-v0").unwrapped
    with pytest.raises(ValueError, match=match):
        call(env)


def test_an_lq_action_is_a_number_not_a_bool():
    """Before: ``[True]`` was the control u = 1."""
    from gymnasium.error import InvalidAction

    env = gym.make("RLBasics/LinearQuadratic-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(InvalidAction, match=r"action must be a number or shape \(1,\) array"):
        env.step(np.array([True]))
    env.step(np.array([1], dtype=np.int64))  # an integer control is a number


def test_a_linear_schedule_stops_at_zero():
    """rl-zoo3's lin_X past the budget (a budget smaller than one PPO rollout): before, a
    negative step size, which drove PPO's policy to NaN on the LQ system."""
    from baselines.sb3 import _linear

    schedule = _linear(0.03)
    assert schedule(1.0) == 0.03 and schedule(0.5) == 0.015
    assert schedule(0.0) == 0.0 and schedule(-30.25) == 0.0


@pytest.mark.slow
def test_ppo_on_a_budget_smaller_than_one_rollout_stays_finite():
    """``rlbasics lq --method ppo --iterations 64``: one rollout of 8 x 250 steps; before, a
    torch error ("found invalid values: tensor([[nan], ...") printed over 1000 lines."""
    from baselines.compare import compare

    result = compare("RLBasics/LinearQuadratic-v0", algo="ppo", timesteps=64, seed=0)
    assert result.timesteps_trained == 2000
    assert np.isfinite(result.metrics["normalized_score"])


@pytest.mark.parametrize("gamma", ["0.9", True])
def test_judge_refuses_a_gamma_that_is_not_a_number(gamma):
    """Before: ``float(gamma)``, so '0.9' was 0.9 and True was 1."""
    from baselines import judge

    with pytest.raises(ValueError, match=r"gamma must be a finite number in \[0, 1\]"):
        judge("RLBasics/GridWorld-v0", Q=np.zeros((25, 4)), gamma=gamma)


@pytest.mark.parametrize(
    ("algo", "text", "match"),
    [
        ("dqn", "learning_rate: 1e-3", r"got '1e-3' \(YAML reads 1e-3 as a string: write "
         r"1\.0e-3, or !!float 1e-3\)$"),
        ("q-learning", "alpha: 5e-1", r"^alpha must be a finite number in \(0, 1\], got '5e-1' "
         r"\(YAML reads 5e-1 as a string: write 5\.0e-1, or !!float 5e-1\)$"),
    ],
)  # fmt: skip
def test_a_yaml_number_read_as_a_string_says_so(tmp_path, algo, text, match):
    """PyYAML (YAML 1.1) reads 1e-3 as the string '1e-3'."""
    from baselines.compare import plan_run

    conf = tmp_path / "h.yml"
    conf.write_text(f"RLBasics/GridWorld-v0:\n  {text}\n")
    with pytest.raises(ValueError, match=match):
        plan_run("RLBasics/GridWorld-v0", algo=algo, hyperparams=conf)
    with pytest.raises(ValueError, match=r"got '.*'$"):  # not from a YAML file: no hint
        plan_run("RLBasics/GridWorld-v0", algo=algo, hyperparams=dict([text.split(": ")]))


# ---------------------------------------------------------------------------- sizes
def test_a_testbed_too_big_for_the_machine_is_refused_before_memory_is_spent():
    """Before: 10^8 runs started allocating a (1000, 10^8) reward table (~900 GB)."""
    import tracemalloc

    from baselines.bandits import MAX_TESTBED_BYTES, run_testbed, testbed_bytes

    assert testbed_bytes(2000, 1000, 10) < 20 * 2**20  # the book's testbed: 19.5 MB
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match=r"100,000,000 runs x 1,000 steps x 10 arms would "
                           r"need about 909.72 GiB .* bound of 4,294,967,296 bytes"):  # fmt: skip
            run_testbed("epsilon-greedy", runs=10**8, epsilon=0.1)
        assert tracemalloc.get_traced_memory()[1] < 2**20  # nothing big was allocated
    finally:
        tracemalloc.stop()
    # the bound is the documented one and can be lowered or raised
    assert testbed_bytes(10**8, 1000, 10) > MAX_TESTBED_BYTES
    with pytest.raises(ValueError, match="bound of 1,000 bytes"):
        run_testbed("ucb", runs=10, steps=10, max_bytes=1000)
    assert run_testbed("ucb", runs=10, steps=10, max_bytes=None).average_reward.shape == (10,)


def test_the_bandit_command_refuses_a_testbed_too_big_in_one_line(capsys):
    from rl_envs.cli import main

    with pytest.raises(SystemExit, match=r"^rlbasics: Figure 2.2's testbeds of 100,000,000 runs"
                       r" x 1,000 steps would need about 909.72 GiB"):  # fmt: skip
        main(["bandit", "--figure", "2.2", "--runs", "100000000", "--no-progress"])


def test_a_bandit_with_too_many_arms_is_refused():
    """Before: k = 10**12 asked numpy for 7.28 TiB (MemoryError)."""
    with pytest.raises(ValueError, match=r"k must be an integer in 2..1000000, got 10{12}"):
        gym.make("RLBasics/KArmedBandit-v0", k=10**12)


def test_a_vector_env_too_big_for_the_machine_is_refused_before_memory_is_spent():
    """Before: num_envs=10**9 was killed by the kernel's OOM killer (24 GB resident)."""
    import tracemalloc

    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match=r"^1,000,000,000 copies would need about 3,024.94 "
                           r"GiB .* raise rl_envs.vector.MAX_VECTOR_BYTES"):  # fmt: skip
            gym.make_vec("RLBasics/GridWorld-v0", 10**9, vectorization_mode="vector_entry_point")
        assert tracemalloc.get_traced_memory()[1] < 64 * 2**20
    finally:
        tracemalloc.stop()


def test_a_replay_buffer_too_big_for_the_machine_is_refused_before_training():
    """Before: buffer_size = 10**12 reached SB3, which asked numpy for 7.28 TiB."""
    from baselines.compare import MAX_BUFFER_SIZE, plan_run

    with pytest.raises(ValueError, match=r"buffer_size must be an integer in 1..100000000"):
        plan_run("RLBasics/GridWorld-v0", algo="dqn", hyperparams={"buffer_size": 10**12})
    assert MAX_BUFFER_SIZE == 10**8


@pytest.mark.parametrize(
    ("call", "match"),
    [
        # before: float() took strings and booleans, and int() truncated 2.7
        (lambda: _scale_reward("0.5"), r"scale must be a finite number > 0, got '0.5'"),
        (lambda: _scale_reward(float("inf")), r"scale must be a finite number > 0, got inf"),
        (lambda: _lq_evaluate(policy_std="1"), r"policy_std must be a finite number >= 0"),
        (lambda: _lq_evaluate(policy_std=True), r"policy_std must be a finite number >= 0"),
        (lambda: _callback(eval_freq=2.7), r"eval_freq must be a positive integer, got 2.7"),
        (lambda: _callback(eval_freq="5"), r"eval_freq must be a positive integer, got '5'"),
        (lambda: _vector(max_episode_steps=True), r"max_episode_steps must be a positive integer"),
    ],
)
def test_the_last_hand_written_checks_go_through_the_checker(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def _scale_reward(scale):
    from baselines.wrappers import ScaleReward

    return ScaleReward(gym.make("RLBasics/GridWorld-v0"), scale)


def _lq_evaluate(**kwargs):
    from rl_envs.lq_system import LQSystem
    from rl_envs.solvers.lq import lq_evaluate

    return lq_evaluate(LQSystem(), [0.0, 0.0], horizon=5, **kwargs)


def _callback(**kwargs):
    from baselines.sb3 import GroundTruthCallback
    from baselines.truth import truth_for

    return GroundTruthCallback(truth_for(gym.make("RLBasics/GridWorld-v0")), **kwargs)


def _vector(**kwargs):
    return gym.make_vec(
        "RLBasics/GridWorld-v0", 2, vectorization_mode="vector_entry_point", **kwargs
    )

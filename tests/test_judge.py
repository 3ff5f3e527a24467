"""Verdicts that cannot be fooled: ties are sets, a learner that does nothing scores as the
uniform random policy, and the public ``judge`` says what ``compare --json`` says.

Every verdict is tested three ways on every tabular env: against a learner that does nothing
(a constant table: normalised score exactly 0, agreement that of the uniform policy, never
optimal), against the exact answer (score 1, optimal), and against a known near-miss (Q*
with one tie or one flipped action: the loss is exact and known).
"""

import json

import gymnasium as gym
import numpy as np
import pytest

import baselines.tabular
from baselines import compare, greedy_actions, judge
from baselines.tabular import _Run
from baselines.truth import BanditTaskTruth, Learned, TabularTruth
from rl_envs.solvers import policy_evaluation


def _truth(env_id: str) -> TabularTruth:
    return TabularTruth.from_env(gym.make(env_id))


def _uniform_agreement(truth: TabularTruth) -> float:
    """Mean over non-terminal states of (optimal available actions) / (available actions):
    how often a uniformly random action is optimal, written out without the judge."""
    m = truth.model
    live = ~m.terminal
    optimal = truth.solution.optimal_actions & m.action_mask
    return float((optimal.sum(axis=1) / m.action_mask.sum(axis=1))[live].mean())


def _one_optimal_state(truth: TabularTruth) -> tuple[int, int, int]:
    """A non-terminal state with exactly one optimal action and another available one:
    (state, its optimal action, a non-optimal available action)."""
    m, opt = truth.model, truth.solution.optimal_actions
    for s in np.flatnonzero(~m.terminal):
        others = np.flatnonzero(m.action_mask[s] & ~opt[s])
        if opt[s].sum() == 1 and others.size:
            return int(s), int(np.flatnonzero(opt[s])[0]), int(others[0])
    raise AssertionError("no state with a unique optimal action")


# ---------------------------------------------------------------------------- tie sets
def test_greedy_actions_is_the_set_at_the_maximum():
    Q = np.array([[1.0, 3.0, 3.0], [0.0, 0.0, 0.0], [np.nan, 2.0, 1.0], [np.nan] * 3])
    mask = np.array([[True, True, False], [True, True, True], [True, True, True], [True] * 3])
    np.testing.assert_array_equal(
        greedy_actions(Q, mask),
        [[False, True, False], [True, True, True], [False, True, False], [True, True, True]],
    )
    # a number beats NaN even at −inf; an integer mask is a mask
    assert greedy_actions([[np.nan, -np.inf, -np.inf]]).tolist() == [[False, True, True]]
    assert greedy_actions([[1.0, 2.0]], [[1, 0]]).tolist() == [[True, False]]
    # exact ties only: one ulp apart is a choice
    assert greedy_actions([[1.0, np.nextafter(1.0, 2.0)]]).tolist() == [[False, True]]
    with pytest.raises(ValueError, match="shape"):
        greedy_actions(np.zeros((2, 3)), np.ones((3, 2), bool))


# ---------------------------------------------------------------------------- every env
@pytest.mark.parametrize("value", [0.0, -7.5])
def test_a_table_that_never_learned_is_the_uniform_policy(tabular_id, value):
    truth = _truth(tabular_id)
    m = truth.model
    metrics = truth.judge(Learned(Q=np.full((m.n_states, m.n_actions), value))).metrics
    assert metrics["normalized_score"] == 0.0  # exactly: the uniform random policy
    assert metrics["return_greedy"] == truth.return_uniform
    assert metrics["policy_agreement"] == pytest.approx(_uniform_agreement(truth), abs=1e-12)
    assert metrics["policy_agreement"] < 1.0
    assert metrics["reached_optimum"] is False
    live = ~m.terminal
    assert metrics["tied_states"] == int((m.action_mask[live].sum(axis=1) > 1).sum())


def test_uniform_probabilities_are_the_uniform_policy_too(tabular_id):
    truth = _truth(tabular_id)
    m = truth.model
    probs = m.action_mask / m.action_mask.sum(axis=1, keepdims=True)
    metrics = truth.judge(Learned(probs=probs, V=np.zeros(m.n_states))).metrics
    assert metrics["normalized_score"] == 0.0
    assert metrics["normalized_score_stochastic"] == pytest.approx(0.0, abs=1e-12)
    assert metrics["reached_optimum"] is False


def test_the_exact_answer_is_optimal(tabular_id):
    truth = _truth(tabular_id)
    metrics = truth.judge(Learned(Q=np.array(truth.solution.Q))).metrics
    assert metrics["policy_agreement"] == 1.0
    assert metrics["normalized_score"] == pytest.approx(1.0, abs=1e-9)
    assert metrics["q_error_max"] == 0.0 and metrics["wrong_states"] == []
    assert metrics["reached_optimum"] is True


def test_one_tie_with_a_wrong_action_costs_half_a_state(tabular_id):
    truth = _truth(tabular_id)
    m = truth.model
    s, best, wrong = _one_optimal_state(truth)
    Q = np.array(truth.solution.Q)
    exact_ties = truth.judge(Learned(Q=Q)).metrics["tied_states"]
    Q[s, wrong] = Q[s, best]
    metrics = truth.judge(Learned(Q=Q)).metrics
    n_live = int((~m.terminal).sum())
    assert metrics["policy_agreement"] == pytest.approx(1 - 0.5 / n_live, abs=1e-12)
    assert metrics["tied_states"] == exact_ties + 1
    assert metrics["wrong_states"] == [s]
    assert metrics["reached_optimum"] is False
    # the policy judged flips a fair coin between the two in s: its exact value, by hand
    pi = (Q.max(axis=1, keepdims=True) == Q).astype(float)
    assert pi[s].tolist() == [float(a in (best, wrong)) for a in range(m.n_actions)]
    V = policy_evaluation(m, pi / pi.sum(axis=1, keepdims=True), gamma=truth.gamma)
    assert metrics["return_greedy"] == pytest.approx(float(m.initial @ V), abs=1e-9)


def test_a_near_miss_is_not_optimal(tabular_id):
    truth = _truth(tabular_id)
    m = truth.model
    s, best, wrong = _one_optimal_state(truth)
    Q = np.array(truth.solution.Q)
    Q[s, wrong] = Q[s, best] + 1e-9  # the wrong action ahead by a hair
    metrics = truth.judge(Learned(Q=Q)).metrics
    assert metrics["policy_agreement"] == pytest.approx(1 - 1 / int((~m.terminal).sum()))
    assert metrics["wrong_states"] == [s]
    assert metrics["reached_optimum"] is False


# ---------------------------------------------------------------------------- learners
def test_a_learner_that_does_nothing_is_never_optimal_through_compare(monkeypatch):
    """A learner that steps the env but never updates: compare's curve and verdict."""

    def idle(env, *, steps, rng, gamma=None, callback=None, eval_freq=None):
        run = _Run(env, steps, rng, gamma, callback, eval_freq)
        Q = np.zeros((run.S, run.A))
        run.report(lambda: Learned(Q=Q.copy()), force=True)
        while not run.done:
            s, available = run.reset()
            while True:
                t, _, terminated, truncated, available = run.step(s, run.random_action(available))
                run.report(lambda: Learned(Q=Q.copy()))
                if terminated or truncated:
                    break
                s = t
        run.report(lambda: Learned(Q=Q.copy()), force=True)
        return run.result("q-learning", Q=Q)

    monkeypatch.setitem(baselines.tabular.LEARNERS, "q-learning", idle)
    result = compare("RLBasics/ThreeStateMDP-v0", algo="q-learning", timesteps=500)
    assert result.metrics["normalized_score"] == 0.0
    assert result.metrics["reached_optimum"] is False
    assert result.steps_to_optimal is None and result.first_optimal is None
    assert not any(row["optimal"] for row in result.curve)
    assert {row["normalized_score"] for row in result.curve} == {0.0}


# ---------------------------------------------------------------------------- public judge
def test_judge_says_what_compare_json_says(tmp_path):
    result = compare("RLBasics/RecyclingRobot-v0", algo="q-learning", timesteps=3000, out=tmp_path)
    reported = json.loads((tmp_path / "result.json").read_text())
    Q = np.load(tmp_path / "model.npz")["Q"]
    metrics = judge("RLBasics/RecyclingRobot-v0", Q=Q)
    assert set(metrics) <= set(reported)
    for key, value in metrics.items():
        assert reported[key] == pytest.approx(value, nan_ok=True), key
    assert isinstance(metrics["reached_optimum"], bool)
    assert reported["reached_optimum"] == result.metrics["reached_optimum"]


def test_judge_takes_an_env_or_an_id_and_predictions():
    env = gym.make("RLBasics/GridWorld-v0")
    m = env.unwrapped.model
    uniform = np.full((25, 4), 0.25)
    v = policy_evaluation(m, uniform, gamma=0.9)
    exact = judge(env, V=v, evaluates=uniform)
    assert exact["value_error_max"] == pytest.approx(0.0, abs=1e-12)
    assert exact["reached_optimum"] is True and exact["normalized_score"] is None
    assert (
        judge("RLBasics/GridWorld-v0", V=np.zeros(25), evaluates=uniform)["reached_optimum"]
        is False
    )


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({}, ValueError, "needs Q"),
        ({"V": np.zeros(25)}, ValueError, "needs Q"),
        ({"Q": np.zeros((25, 3))}, ValueError, r"shape \(25, 4\)"),
        ({"Q": np.zeros((25, 4)), "evaluates": np.zeros(25, int)}, ValueError, "evaluates"),
        ({"Q": np.zeros((25, 4)), "gamma": 1.5}, ValueError, "gamma"),
        ({"Q": np.zeros((25, 4)), "V": np.zeros(1)}, ValueError, r"V must have shape \(25,\)"),
        ({"probs": np.full((25, 3), 1 / 3)}, ValueError, r"probs must have shape \(25, 4\)"),
    ],
)
def test_judge_refuses_what_it_cannot_judge(kwargs, error, match):
    with pytest.raises(error, match=match):
        judge("RLBasics/GridWorld-v0", **kwargs)


def test_judge_refuses_a_bandit_without_a_task():
    # made from its id, a bandit has no task until reset: every arm equals q_mean
    with pytest.raises(ValueError, match="same true value"):
        judge("RLBasics/KArmedBandit-v0", Q=np.zeros(10))
    env = gym.make("RLBasics/KArmedBandit-v0", k=3, q_star=[0.0, 1.0, 0.5])
    with pytest.raises(ValueError, match="critic of probs"):
        judge(env, Q=np.zeros(3), V=[3.0])


def test_judge_points_the_lq_system_to_its_control_law():
    with pytest.raises(TypeError, match="control law"):
        judge("RLBasics/LinearQuadratic-v0", Q=np.zeros((1, 1)))


# ---------------------------------------------------------------------------- bandit
def test_bandit_ties_are_sets_too():
    q = np.array([0.2, 1.0, -0.5, 1.0])  # two best arms
    truth = BanditTaskTruth(q)
    flat = truth.judge(Learned(Q=np.zeros(4))).metrics
    assert flat["normalized_score"] == 0.0 and flat["policy_agreement"] == 0.5
    assert flat["reached_optimum"] is False and flat["tied_states"] == 1
    one_wrong = truth.judge(Learned(Q=np.array([1.0, 1.0, 0.0, 0.0]))).metrics
    assert one_wrong["policy_agreement"] == 0.5
    assert one_wrong["return_greedy"] == pytest.approx(0.6)
    assert truth.judge(Learned(Q=q)).metrics["reached_optimum"] is True
    env = gym.make("RLBasics/KArmedBandit-v0", k=3, q_star=[0.0, 1.0, 0.5])
    env.reset(seed=0)
    assert judge(env, Q=np.zeros(3))["normalized_score"] == 0.0
    assert judge(env, Q=[0.0, 2.0, 1.0])["reached_optimum"] is True


# ---------------------------------------------------------------------------- SB3 read-out
@pytest.mark.parametrize("env_id", ["RLBasics/RecyclingRobot-v0", "RLBasics/ThreeStateMDP-v0"])
def test_an_untrained_sb3_actor_is_never_optimal(env_id):
    """A fresh actor's near-uniform probabilities still have an argmax, optimal by chance on
    a small env (RecyclingRobot: seeds 0 and 2 of 12); the policy it executes is not."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from baselines.sb3 import read_tabular

    truth = _truth(env_id)
    lucky = 0
    for seed in range(12):
        agent = PPO("MlpPolicy", env_id, n_steps=64, batch_size=64, seed=seed)
        judgement = truth.judge(read_tabular(agent, truth.n_states))
        lucky += judgement.metrics["policy_agreement"] == 1.0
        assert judgement.metrics["reached_optimum"] is False, seed
    assert env_id != "RLBasics/RecyclingRobot-v0" or lucky >= 1  # the case this guards


def test_an_sb3_actor_without_preference_is_the_uniform_policy():
    pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3 import PPO

    from baselines.sb3 import read_tabular

    agent = PPO("MlpPolicy", "RLBasics/GridWorld-v0", n_steps=64, batch_size=64, seed=0)
    with torch.no_grad():  # an actor whose logits are the same for every action
        agent.policy.action_net.weight.zero_()
        agent.policy.action_net.bias.zero_()
    metrics = _truth("RLBasics/GridWorld-v0").judge(read_tabular(agent, 25)).metrics
    assert metrics["normalized_score"] == 0.0
    assert metrics["tied_states"] == 25 and metrics["reached_optimum"] is False


@pytest.mark.parametrize(
    "kwargs",
    [
        {"Q": np.zeros((1, 2)), "gamma": 0.9},  # was AttributeError: no attribute 'gamma'
        {"V": np.zeros(1), "evaluates": [0]},  # was "a bandit has no state to predict"
    ],
)
def test_judge_names_an_env_with_no_exact_model(kwargs):
    """An env with no truth (CartPole) was taken for a bandit by judge's checks."""
    with pytest.raises(TypeError, match=r"^CartPoleEnv has no exact tabular model"):
        judge("CartPole-v1", **kwargs)


def test_a_result_built_by_hand_without_its_kind_summarises_as_its_metrics_say():
    """compare sets a result's kind; one built without it (kind None) is summarised by the
    truth its metrics belong to, as before results carried their kind."""
    from baselines.comparison import Comparison

    lq = {"normalized_score": 0.9, "return_greedy": -57.2, "return_optimal": -51.5,
          "return_best_stationary": -51.6, "control_error_max": 0.1, "affine_residual_max": 0.0,
          "theta1": -1.0}  # fmt: skip
    fields = dict(env_id="RLBasics/LinearQuadratic-v0", algo="ppo", timesteps=10, seed=0,
                  hyperparams={}, curve=[], steps_to_optimal=None, first_optimal=None,
                  timesteps_trained=10, wall_seconds=0.0, report="", judgement=None)  # fmt: skip
    text = Comparison(metrics=lq, **fields).summary()
    assert "normalised score      0.9000   (J*/J, exact)" in text
    assert text == Comparison(metrics=lq, kind="lq", **fields).summary()


def test_a_judgement_read_from_the_cache_equals_a_fresh_one_and_is_a_copy():
    """The truth caches the greedy policy's judgement by its greedy sets: a second judge of
    the same sets (other values, the same maxima) gives what a fresh truth gives, and what
    a caller does to a judgement does not reach the cache."""
    truth = _truth("RLBasics/RobotRoom-v0")
    q = truth.solution.Q.copy()
    first = truth.judge(Learned(Q=q))
    first.arrays["V_greedy"][:] = -99.0  # a caller scribbling on what it was given
    first.metrics["wrong_states"].append(-1)
    top = q.max(axis=1, keepdims=True)
    shifted = np.where(q == top, q + 1e-3, q)  # the same sets at the maximum
    again = truth.judge(Learned(Q=shifted))
    fresh = _truth("RLBasics/RobotRoom-v0").judge(Learned(Q=shifted))
    assert again.metrics == fresh.metrics
    assert all(np.array_equal(again.arrays[k], fresh.arrays[k]) for k in fresh.arrays)
    assert len(truth._greedy_cache) == 1


def test_the_judgement_cache_keeps_the_most_recent_within_its_bytes():
    from baselines.truth.tabular import _BoundedCache

    cache = _BoundedCache(limit=100)
    for k in range(5):
        cache.put(bytes([k]), k, 30)  # 150 bytes offered: the two oldest are dropped
    assert [cache.get(bytes([k])) for k in range(5)] == [None, None, 2, 3, 4]
    assert cache.nbytes == 90 and len(cache) == 3
    cache.get(bytes([2]))  # now the most recently used
    cache.put(b"x", "x", 20)  # 110 bytes: the oldest, 3, goes
    assert cache.get(bytes([3])) is None and cache.get(bytes([2])) == 2
    cache.put(b"big", "big", 101)  # bigger than the bound: not kept, nothing dropped
    assert cache.get(b"big") is None and cache.nbytes == 80

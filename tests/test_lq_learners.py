"""Deck 001's learners on the LQ system, judged by the exact return of every iterate."""

import copy
import json

import gymnasium as gym
import numpy as np
import pytest

from baselines.lq import (
    DECK_POLICY_STD,
    cma_es,
    reinforce,
    rollout,
    rollout_returns,
    simple_es,
)
from rl_envs.cli import main
from rl_envs.envs import LQSystem
from rl_envs.solvers import lq_best_stationary, lq_evaluate, lq_solve

SYSTEM = LQSystem()


def test_batched_rollouts_sample_the_exact_return():
    # the learners' rollouts use the same LQSystem as the env: their mean return agrees
    # with the exact one, with and without exploration noise
    rng = np.random.default_rng(1)
    for std in (0.0, DECK_POLICY_STD):
        r = rollout_returns(SYSTEM, [-0.9, 0.0], 50, rng, 20_000, std)["r"].sum(axis=0)
        exact = lq_evaluate(SYSTEM, [-0.9, 0.0], horizon=50, policy_std=std)
        assert abs(r.mean() - exact) < 4 * r.std() / np.sqrt(r.size)


#: |u| = 15|x| passes the ±20 clip once |x| > 4/3, and the unclipped loop (1.1 − 15) is
#: unstable, so every episode of it saturates
SATURATING = np.array([-15.0, 0.0])


@pytest.mark.parametrize("policy_std", [0.0, DECK_POLICY_STD])
def test_rollouts_are_the_envs_episodes_for_the_same_noise(policy_std):
    env = gym.make("RLBasics/LinearQuadratic-v0").unwrapped
    eta = np.random.default_rng(7).standard_normal((50, 4))
    x0, eps, episodes = [], [], []
    thetas = np.array([SATURATING, (-0.9, -0.1), SATURATING, (0.0, 0.0)])
    for i, theta in enumerate(thetas):
        env.reset(seed=i)
        x0.append(env.state)
        eps.append(copy.deepcopy(env.np_random).standard_normal(50))  # the env's next draws
        steps = []
        for t in range(50):
            u = theta[0] * env.state + theta[1] + policy_std * eta[t, i]
            x = env.state
            _, r, terminated, truncated, _ = env.step(np.array([u]))
            steps.append((x, u, r))
        assert terminated and not truncated
        episodes.append(np.array(steps))
    tr = rollout(SYSTEM, thetas, x0, np.array(eps).T, eta, policy_std)
    want = np.stack(episodes, axis=1)  # (T, n, 3)
    for j, key in enumerate(("x", "u", "r")):
        np.testing.assert_array_equal(tr[key], want[..., j], err_msg=key)
    assert (np.abs(tr["u"][:, 0]) > 20).sum() > 40  # the clip did bind, most of the time
    assert np.isfinite(tr["r"]).all()  # unclipped, x would grow by 13.9 per step


def test_rollout_returns_draw_the_envs_noise_in_its_order():
    # n = 1 without policy noise: default_rng(s) gives the episode of env.reset(seed=s)
    env = gym.make("RLBasics/LinearQuadratic-v0").unwrapped
    for seed in (0, 1):
        env.reset(seed=seed)
        tr = rollout_returns(SYSTEM, SATURATING, 50, np.random.default_rng(seed), 1)
        rewards = [env.step(np.array([-15.0 * env.state]))[1] for _ in range(50)]
        np.testing.assert_array_equal(tr["r"][:, 0], rewards)
        assert (np.abs(tr["u"]) > 20).any()


def test_best_stationary_policy_is_just_below_the_time_varying_optimum():
    theta, J = lq_best_stationary(SYSTEM, horizon=50)
    J_star = lq_solve(SYSTEM, horizon=50).expected_return
    assert J_star > J > J_star * 1.001  # within 0.1%: only the last steps differ
    np.testing.assert_allclose(theta, [-1.008945, -0.100722], atol=1e-5)
    for d in ([1e-3, 0], [0, 1e-3], [-1e-3, 0], [0, -1e-3]):
        assert lq_evaluate(SYSTEM, theta + np.array(d), horizon=50) < J


def test_the_decks_plain_reinforce_diverges_and_the_tweaks_converge():
    plain = reinforce(iterations=20)
    # the first step leaps to θ1 ~ 1e8: the exact (unclipped) return is −∞ from there on,
    # while the clipped rollouts stay finite and the run goes on with a saturating law
    assert plain.diverged_at == 1 and plain.thetas.shape == (21, 2)
    assert abs(plain.thetas[1, 0]) > 1e7 and np.isneginf(plain.J[1:]).all()
    r = rollout_returns(SYSTEM, plain.thetas[-1], 50, np.random.default_rng(0), 100)["r"]
    assert np.isfinite(r).all()
    tuned = reinforce(iterations=200, reward_to_go=True, baseline=True, normalize=True)
    assert tuned.diverged_at is None
    assert tuned.J[-1] >= 1.01 * tuned.J_star
    assert tuned.iterations_to(0.01) is not None
    np.testing.assert_allclose(tuned.thetas[-1], tuned.theta_best, atol=0.05)


def test_simple_es_needs_fitness_shaping():
    assert simple_es(iterations=20).diverged_at is not None
    shaped = simple_es(iterations=200, mirrored=True, fitness_shaping=True)
    assert shaped.J[-1] >= 1.01 * shaped.J_star
    np.testing.assert_allclose(shaped.thetas[-1], shaped.theta_best, atol=0.05)


def test_cma_es_reaches_one_percent():
    run = cma_es(iterations=40)
    assert run.iterations_to(0.01) is not None and run.J[-1] >= 1.01 * run.J_star
    assert run.thetas.shape == (41, 2)


def test_runs_are_deterministic_for_a_seed():
    a = reinforce(iterations=5, reward_to_go=True, baseline=True, normalize=True, seed=3)
    b = reinforce(iterations=5, reward_to_go=True, baseline=True, normalize=True, seed=3)
    np.testing.assert_array_equal(a.thetas, b.thetas)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: reinforce(alpha=0), "alpha must be a finite number > 0"),
        (lambda: reinforce(policy_std=-1), "policy_std must be a finite number > 0"),
        (lambda: reinforce(n_trajectories=0), "n_trajectories must be a positive integer"),
        (lambda: reinforce(iterations=0), "iterations must be a positive integer"),
        (lambda: reinforce(theta0=(1.0,)), "theta0 must be two finite numbers"),
        (lambda: simple_es(population=5, mirrored=True), "population must be even"),
        (lambda: simple_es(sigma=0), "sigma must be a finite number > 0"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_cli(tmp_path, capsys):
    assert main(["lq", "--method", "es", "--iterations", "30", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "J* = -51.5026" in out and "diverged at update" in out
    assert (tmp_path / "lq-es.png").read_bytes()[:4] == b"\x89PNG"
    record = json.loads((tmp_path / "lq-es.json").read_text())
    assert len(record["mirrored + fitness shaping"]["J_curve"]) == 31
    assert main(["lq", "--method", "cma", "--iterations", "5", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["CMA-ES (cma package)"]["J_star"] == pytest.approx(-51.50257, abs=1e-5)


def test_ppo_through_compare_is_judged_exactly(tmp_path):
    from baselines import REQUIRED_KEYS, compare
    from baselines.truth import LearnedControl, LQTruth

    out = tmp_path / "run"
    result = compare("RLBasics/LinearQuadratic-v0", algo="ppo", timesteps=2000, out=out)
    d = json.loads((out / "result.json").read_text())
    for key in REQUIRED_KEYS:
        assert key in d, key
    assert d["policy_agreement"] is None  # no discrete policy to agree with
    assert sorted(p.name for p in out.iterdir()) == [
        "control.png", "curve.png", "model.zip", "progress.csv", "report.txt", "result.json",
    ]  # fmt: skip
    m = result.metrics
    assert m["affine_residual_max"] < 1e-5  # the shipped actor is linear: u(x) is affine
    # the judged return is the exact return of the read-off law
    theta = np.array([m["theta1"], m["theta2"]])
    assert m["return_greedy"] == pytest.approx(lq_evaluate(SYSTEM, theta, horizon=50))
    # the truth itself: the optimal law scores 1, u = 0 scores almost 0
    import gymnasium as gym

    truth = LQTruth.from_env(gym.make("RLBasics/LinearQuadratic-v0"))
    x = truth.grid
    best = truth.judge(LearnedControl(x, truth.theta_best[0] * x + truth.theta_best[1]))
    assert best.metrics["normalized_score"] == pytest.approx(
        truth.return_optimal / truth.return_best_stationary
    )
    assert truth.judge(LearnedControl(x, 0 * x)).metrics["normalized_score"] < 1e-4


def test_cli_ppo_goes_through_compare(capsys):
    assert main(["lq", "--method", "ppo", "--iterations", "2000", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "J*/J, exact" in out and "control law u(x)" in out


@pytest.mark.slow
def test_shipped_ppo_learns_a_near_optimal_control_law():
    # measured with the horizon terminating the episode (no bootstrap at T): seed 0, 200k
    # steps, J*/J = 0.9990, within 1% from step 92,000; seeds 1-4: 0.9872, 0 (θ1 → +0.52,
    # an unstable law, as with the old truncation), 0.9814, 0.9994
    from baselines import compare

    result = compare("RLBasics/LinearQuadratic-v0", algo="ppo", seed=0)
    m = result.metrics
    assert m["normalized_score"] > 0.99, m
    assert result.steps_to_optimal is not None
    assert abs(m["theta1"] - (-1.009)) < 0.25, m  # θ*₁ of the best stationary law

"""The scalar LQ system of deck 001: exact Riccati truth, cross-checked three ways."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import InvalidAction
from scipy import optimize

import rl_envs  # noqa: F401
from rl_envs.envs import LQSystem
from rl_envs.solvers import lq_evaluate, lq_solve

SYSTEM = LQSystem()  # the deck's: a = 1.1, σ = 0.1, c = 0.1, b = 1, x0 ~ N(0, 2²), 10x² + u²


def test_the_env_exposes_the_decks_constants():
    env = gym.make("RLBasics/LinearQuadratic-v0")
    assert env.unwrapped.system == SYSTEM and env.unwrapped.horizon == 50
    s = gym.make("RLBasics/LinearQuadratic-v0", a=0.9, c=0.0, horizon=10).unwrapped
    assert (s.system.a, s.system.c, s.horizon) == (0.9, 0.0, 10)


def test_finite_horizon_optimum_pinned():
    sol = lq_solve(SYSTEM, horizon=50)
    assert sol.gains.shape == (50, 2)
    assert sol.expected_return == pytest.approx(-51.502570, abs=1e-6)
    np.testing.assert_allclose(sol.gains[0], [-1.0091666, -0.1009083], atol=1e-7)
    # the last step has nothing to steer for: u = 0; the one before sees one step ahead
    np.testing.assert_array_equal(sol.gains[-1], [0.0, 0.0])
    np.testing.assert_allclose(sol.gains[-2], [-1.0, -1 / 11], atol=1e-12)  # -a p/(1+p), p=10
    # the gains evaluated forward (mean and variance propagation) give the same return
    assert lq_evaluate(SYSTEM, sol.gains) == pytest.approx(sol.expected_return, rel=1e-12)


def test_riccati_equals_brute_force_over_time_varying_gains():
    sol = lq_solve(SYSTEM, horizon=12)
    res = optimize.minimize(
        lambda th: -lq_evaluate(SYSTEM, th.reshape(12, 2)),
        np.zeros(24),
        method="L-BFGS-B",
        options={"ftol": 1e-15, "gtol": 1e-10, "maxiter": 2000},
    )
    assert -res.fun == pytest.approx(sol.expected_return, rel=1e-9)
    np.testing.assert_allclose(res.x.reshape(12, 2), sol.gains, atol=1e-4)


@pytest.mark.parametrize("gamma", [0.5, 0.9, 0.99])
def test_discounted_gains_equal_brute_force(gamma):
    sol = lq_solve(SYSTEM, gamma=gamma)
    assert sol.gains.shape == (2,) and sol.horizon is None
    res = optimize.minimize(
        lambda th: -lq_evaluate(SYSTEM, th, gamma=gamma),
        [-0.5, 0.0],  # a stable start: u = 0 costs infinitely much when γ a² >= 1
        method="Nelder-Mead",
        options={"xatol": 1e-11, "fatol": 1e-13, "maxiter": 4000},
    )
    np.testing.assert_allclose(res.x, sol.gains, atol=1e-7)
    assert lq_evaluate(SYSTEM, sol.gains, gamma=gamma) == pytest.approx(sol.expected_return)
    # the stationary solution is the long-horizon limit of the backward recursion
    long = lq_solve(SYSTEM, horizon=4000, gamma=gamma)  # 0.99^4000: 1e-17
    np.testing.assert_allclose(long.gains[0], sol.gains, atol=1e-10)
    np.testing.assert_allclose(long.value[0], sol.value, rtol=1e-9)
    assert long.expected_return == pytest.approx(sol.expected_return, rel=1e-9)


def test_discounted_value_function_satisfies_bellman():
    gamma = 0.95
    sol = lq_solve(SYSTEM, gamma=gamma)
    p, q, r = sol.value
    a, b, c, s = SYSTEM.a, SYSTEM.b, SYSTEM.c, SYSTEM.sigma
    for x in (-3.0, 0.0, 1.7):
        u = sol.action(x)
        m = a * x + c + b * u
        expected_next = p * (m * m + (a * s) ** 2) + q * m + r
        cost = 10 * x * x + u * u + gamma * expected_next
        assert cost == pytest.approx(p * x * x + q * x + r, rel=1e-12)


def test_exact_return_matches_monte_carlo_through_the_env():
    # the sampler is the model: returns sampled through gym.make agree with lq_evaluate
    theta, std, n = np.array([-0.8, -0.2]), 0.3, 3000
    env = gym.make("RLBasics/LinearQuadratic-v0")
    rng = np.random.default_rng(0)
    returns = np.empty(n)
    obs, _ = env.reset(seed=0)
    for i in range(n):
        total, done = 0.0, False
        while not done:
            u = theta[0] * obs[0] + theta[1] + std * rng.standard_normal()
            obs, reward, _, done, _ = env.step(np.array([u], dtype=np.float32))
            total += reward
        returns[i] = total
        obs, _ = env.reset()
    exact = lq_evaluate(SYSTEM, theta, horizon=50, policy_std=std)
    se = returns.std(ddof=1) / math.sqrt(n)
    assert abs(returns.mean() - exact) < 4 * se


def test_the_action_bound_never_binds_the_optimum():
    # u*(x) = θ1 x + θ2 stays inside ±20 for |x| <= 10: five standard deviations of x0
    sol = lq_solve(SYSTEM, horizon=50)
    env = gym.make("RLBasics/LinearQuadratic-v0").unwrapped
    x = np.linspace(-10, 10, 101)
    assert np.abs(sol.action(x, 0)).max() < env.max_action


def test_unstable_closed_loops_are_reported():
    # u = 0 with a = 1.1: x grows by 1.1 per step; finite over 50 steps, infinite forever
    assert lq_evaluate(SYSTEM, [0.0, 0.0], horizon=50) == pytest.approx(-3295861.107, rel=1e-9)
    assert lq_evaluate(SYSTEM, [0.0, 0.0], gamma=0.99) == -math.inf
    assert lq_evaluate(SYSTEM, [0.0, 0.0], gamma=0.5) > -math.inf  # γ a² < 1: finite
    assert lq_evaluate(SYSTEM, [1e10, 0.0], horizon=50) == -math.inf  # float overflow
    env = gym.make("RLBasics/LinearQuadratic-v0", horizon=10_000)
    env.reset(seed=0)
    with pytest.raises(OverflowError, match="closed loop is unstable"):
        for _ in range(10_000):
            env.step(np.array([1e18], dtype=np.float32))  # clipped to 20: x grows by 1.1


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"sigma": -0.1}, "sigma must be >= 0"),
        ({"state_cost": -1}, "state_cost must be >= 0"),
        ({"action_cost": 0}, "action_cost must be > 0"),
        ({"b": 0}, "b must be non-zero"),
        ({"a": math.nan}, "a must be a finite number"),
        ({"horizon": 0}, "horizon must be a positive integer"),
        ({"max_action": -1}, "max_action must be a finite number > 0"),
    ],
)
def test_bad_system(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("RLBasics/LinearQuadratic-v0", **kwargs)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: lq_solve(SYSTEM), "give a horizon"),
        (lambda: lq_solve(SYSTEM, gamma=1.0), "gamma = 1 without a horizon"),
        (lambda: lq_solve(SYSTEM, gamma=1.5), r"gamma must be in \[0, 1\]"),
        (lambda: lq_solve(SYSTEM, horizon=0), "horizon must be a positive integer"),
        (lambda: lq_evaluate(SYSTEM, [1.0], horizon=5), r"theta must have shape \(2,\)"),
        (lambda: lq_evaluate(SYSTEM, np.zeros((4, 2)), horizon=5), r"\(5, 2\)"),
        (lambda: lq_evaluate(SYSTEM, [np.nan, 0], horizon=5), "theta must be finite"),
        (lambda: lq_evaluate(SYSTEM, [0, 0], horizon=5, policy_std=-1), "policy_std"),
    ],
)
def test_bad_solver_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("action", [np.array([np.nan]), np.array([np.inf]), np.zeros(2), "u"])
def test_bad_actions(action):
    env = gym.make("RLBasics/LinearQuadratic-v0")
    env.reset(seed=0)
    with pytest.raises(InvalidAction, match="action must"):
        env.step(action)

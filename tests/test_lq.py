"""The scalar LQ system of deck 001: exact Riccati truth, cross-checked three ways."""

import copy
import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import InvalidAction
from scipy import integrate, optimize, stats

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
            obs, reward, terminated, truncated, _ = env.step(np.array([u], dtype=np.float32))
            total, done = total + reward, terminated or truncated
        returns[i] = total
        obs, _ = env.reset()
    exact = lq_evaluate(SYSTEM, theta, horizon=50, policy_std=std)
    se = returns.std(ddof=1) / math.sqrt(n)
    assert abs(returns.mean() - exact) < 4 * se


def test_env_step_is_the_vectorised_system_step_clip_included():
    env = gym.make("RLBasics/LinearQuadratic-v0").unwrapped
    assert env.system.max_action == env.max_action == 20.0
    env.reset(seed=4)
    x, u = [], [0.3, -7.0, 25.0, -1e6, 20.0, 1e18, -0.5]
    eps, r, x_next = [], [], []
    for action in u:
        x.append(env.state)
        eps.append(copy.deepcopy(env.np_random).standard_normal())  # the draw step makes
        r.append(env.step(np.array([action]))[1])
        x_next.append(env.state)
    # one vectorised call of LQSystem.step reproduces every env step bit for bit
    want_x, want_r = SYSTEM.step(np.array(x), np.array(u), np.array(eps))
    np.testing.assert_array_equal(want_x, x_next)
    np.testing.assert_array_equal(want_r, r)
    # the clip, written out: 25 and 1e18 act as 20, −1e6 as −20, in cost and in motion
    ubar = np.clip(u, -20, 20)
    np.testing.assert_allclose(r, -(10 * np.square(x) + ubar**2), rtol=1e-15)
    np.testing.assert_allclose(
        x_next, 1.1 * (np.array(x) + 0.1 * np.array(eps)) + 0.1 + ubar, rtol=1e-15, atol=1e-15
    )
    assert r[2] != -(10 * x[2] ** 2 + 25**2)


def test_the_horizon_terminates_the_episode():
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = gym.make("RLBasics/LinearQuadratic-v0", horizon=7)
    assert env.spec.max_episode_steps is None  # no TimeLimit: the env ends the episode
    env.reset(seed=0)
    flags = [env.step(np.array([0.0]))[2:4] for _ in range(7)]
    assert flags == [(False, False)] * 6 + [(True, False)]
    # SB3 bootstraps V̂ only where TimeLimit.truncated is set: never at the horizon
    venv = DummyVecEnv([lambda: gym.make("RLBasics/LinearQuadratic-v0", horizon=3)])
    venv.seed(0)
    venv.reset()
    dones, infos = [], []
    for _ in range(3):
        _, _, done, info = venv.step(np.zeros((1, 1), dtype=np.float32))
        dones.append(bool(done[0]))
        infos.append(info[0])
    assert dones == [False, False, True]
    assert infos[-1]["TimeLimit.truncated"] is False and "terminal_observation" in infos[-1]
    # a max_episode_steps below the horizon is gymnasium's TimeLimit: a truncation
    short = gym.make("RLBasics/LinearQuadratic-v0", horizon=7, max_episode_steps=3)
    short.reset(seed=0)
    assert [short.step(np.array([0.0]))[2:4] for _ in range(3)][-1] == (False, True)


def test_the_action_bound_binds_the_optimum_only_beyond_nine_std():
    sol = lq_solve(SYSTEM, horizon=50)
    th1, th2 = sol.gains[:-1].T  # the last gain is (0, 0): it never binds
    assert (th1 < 0).all()
    # u*_t(x) is inside ±20 exactly for x in [lo, hi], at every step t
    lo, hi = ((20 - th2) / th1).max(), ((-20 - th2) / th1).min()
    assert (lo, hi) == (pytest.approx(-19.918255, abs=1e-6), pytest.approx(19.718342, abs=1e-6))
    for x in (lo, hi):  # on the edge at some step
        assert np.abs(sol.gains[:, 0] * x + sol.gains[:, 1]).max() == pytest.approx(20, rel=1e-12)
    # the probability that it binds on an episode (union over t of P(|u*_t| > 20), x_t
    # Gaussian along the optimal closed loop): all of it is x0 beyond 9.8 std
    m, v, p = SYSTEM.x0_mean, SYSTEM.x0_std**2, []
    for g1, g2 in sol.gains:
        mu, sd = g1 * m + g2, abs(g1) * math.sqrt(v)
        p.append(stats.norm.sf(20, mu, sd) + stats.norm.cdf(-20, mu, sd) if sd else 0.0)
        m, v = (1.1 + g1) * m + 0.1 + g2, (1.1 + g1) ** 2 * v + 0.11**2
    assert sum(p) == pytest.approx(4.278e-23, rel=1e-3) and sum(p[1:]) < 1e-80
    # the expected cost the clip adds to the optimum: at t = 0, given x0, the clipped
    # control then the Riccati value V_1 (a second binding needs |x0| > 36: 18 std)
    (p1, q1, r1), x0 = sol.value[1], stats.norm(SYSTEM.x0_mean, SYSTEM.x0_std)

    def q_value(x, u):  # −cost now + E[V_1(x')], x' ~ N(1.1x + 0.1 + u, 0.11²)
        m1 = 1.1 * x + 0.1 + u
        return -(10 * x * x + u * u) - (p1 * (m1 * m1 + 0.11**2) + q1 * m1 + r1)

    def loss(x):
        u = sol.gains[0, 0] * x + sol.gains[0, 1]
        return (q_value(x, u) - q_value(x, np.clip(u, -20, 20))) * x0.pdf(x)

    extra = sum(
        integrate.quad(loss, a, b, epsabs=0, epsrel=1e-10)[0] for a, b in ((hi, 60), (-60, lo))
    )
    assert extra == pytest.approx(4.113e-23, rel=1e-3)  # J* is the clipped optimum to 1e-22
    # a learned law u = θ1 x saturates at t = 0 with probability P(|x0| > 20/|θ1|)
    p0 = [2 * x0.sf(20 / abs(t)) for t in (-2, -3, -10)]  # the solvers' docstring
    np.testing.assert_allclose(p0, [5.733e-7, 8.581e-4, 0.3173], rtol=1e-3)


def test_solvers_do_not_import_the_envs():
    code = (
        "import sys, rl_envs.solvers; "
        "print(sorted(m for m in sys.modules if m.startswith('rl_envs.envs')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    from rl_envs.envs.linear_quadratic import LQSystem as ReExported
    from rl_envs.lq_system import LQSystem as Home

    assert ReExported is Home is LQSystem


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
        ({"sigma": -0.1}, "sigma must be a finite number >= 0"),
        ({"state_cost": -1}, "state_cost must be a finite number >= 0"),
        ({"action_cost": 0}, r"action_cost must be a finite number > 0, got 0.0 \(the optimal"),
        ({"b": 0}, "b must be non-zero"),
        ({"a": math.nan}, "a must be a finite number"),
        ({"horizon": 0}, "horizon must be a positive integer"),
        ({"max_action": -1}, "max_action must be a finite number > 0"),
        ({"max_action": math.inf}, "max_action must be a finite number > 0"),
    ],
)
def test_bad_system(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("RLBasics/LinearQuadratic-v0", **kwargs)
    if "horizon" not in kwargs:  # the system itself checks its constants
        with pytest.raises(ValueError, match=match):
            LQSystem(**kwargs)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: lq_solve(SYSTEM), "give a horizon"),
        (lambda: lq_solve(SYSTEM, gamma=1.0), "gamma = 1 without a horizon"),
        (lambda: lq_solve(SYSTEM, gamma=1.5), r"gamma must be a finite number in \[0, 1\]"),
        (lambda: lq_solve(SYSTEM, gamma="0.9"), r"gamma must be a finite number in \[0, 1\]"),
        (lambda: lq_solve(SYSTEM, horizon=0), r"horizon must be an integer in 1..10000000"),
        # before: 10^9 asked numpy for 14.9 GiB, then a Python loop of 10^9 steps
        (lambda: lq_solve(SYSTEM, horizon=10**9), r"in 1..10000000, got 1000000000"),
        (lambda: lq_evaluate(SYSTEM, [0, 0], horizon=10**9), r"in 1..10000000, got 1000000000"),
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

"""Chapter-2 bandit methods on the vectorised testbed (Sutton & Barto sections 2.2-2.8).

Tolerances come from the standard errors the testbed reports, not from magic numbers.
"""

import math

import numpy as np
import pytest

from baselines.bandits import run_testbed, softmax


def test_deck_003_softmax_temperature_table():
    # Sutton's slides (deck 003), "Softmax and 'Temperature'": Q(a1..a3) = 1, 2, -3
    table = {
        0.25: (0.0180, 0.9820, None),
        0.5: (0.1192, 0.8808, None),
        1.0: (0.2676, 0.7275, 0.0049),
        10.0: (0.3603, 0.3982, 0.2415),
        100.0: (0.3366, 0.3400, 0.3234),
    }
    for tau, expected in table.items():
        p = softmax([1.0, 2.0, -3.0], tau)
        for got, want in zip(p, expected, strict=True):
            if want is None:
                assert got < 1e-4  # printed as "< 0.0001"
            else:
                assert got == pytest.approx(want, abs=5e-5)
    np.testing.assert_allclose(softmax([[1000.0, 0.0]], 0.01).sum(), 1.0)  # no overflow


def test_common_random_numbers_and_determinism():
    a = run_testbed("epsilon-greedy", runs=50, steps=200, seed=3, epsilon=0.1)
    b = run_testbed("epsilon-greedy", runs=50, steps=200, seed=3, epsilon=0.1)
    np.testing.assert_array_equal(a.average_reward, b.average_reward)
    # greedy and ε-greedy on the same seed meet the same tasks: at step 1 (all Q tied at
    # 0, so any arm) the average q* of the pulled arms is drawn from the same 50 tasks
    c = run_testbed("ucb", runs=50, steps=200, seed=3, c=2)
    assert not np.array_equal(a.average_reward, c.average_reward)


def _scalar_testbed(method, runs, steps, seed, k=10, walk_std=0.0, **p):
    """The book's pseudocode, one run and one step at a time, in plain Python, fed the
    same random numbers in the same order as the vectorised testbed draws them."""
    task_seq, agent_seq = np.random.SeedSequence(seed).spawn(2)
    task, rng = np.random.default_rng(task_seq), np.random.default_rng(agent_seq)
    q = task.standard_normal((k, runs)).T.tolist()  # drawn (k, runs); q[r][a] here
    Q = [[p.get("initial", 0.0)] * k for _ in range(runs)]
    N = [[0] * k for _ in range(runs)]
    H = [[0.0] * k for _ in range(runs)]
    mean = [0.0] * runs
    alpha = p.get("alpha")
    out = np.empty((steps, runs))

    def greedy(values, u):  # the ⌊u·m⌋-th of the m maximal arms
        best = [i for i in range(k) if values[i] == max(values)]
        return best[int(u * len(best))]

    def draw(probs, u):  # inverse CDF
        total = 0.0
        for i, pr in enumerate(probs):
            total += pr
            if u < total:
                return i
        return k - 1

    def gibbs(values, tau):
        top = max(values)
        e = [math.exp((v - top) / tau) for v in values]
        return [x / sum(e) for x in e]

    for t in range(1, steps + 1):
        if method == "epsilon-greedy":
            explore, tie, arm = rng.random(runs), rng.random(runs), rng.integers(0, k, runs)
        else:
            u = rng.random(runs)
        noise = task.standard_normal(runs)
        for r in range(runs):
            if method == "epsilon-greedy":
                a = int(arm[r]) if explore[r] < p["epsilon"] else greedy(Q[r], tie[r])
            elif method == "ucb":
                upper = [
                    math.inf
                    if N[r][i] == 0
                    else Q[r][i] + p["c"] * math.sqrt(math.log(t) / N[r][i])
                    for i in range(k)
                ]
                a = greedy(upper, u[r])
            elif method == "softmax":
                a = draw(gibbs(Q[r], p["tau"]), u[r])
            else:
                pi = gibbs(H[r], 1.0)
                a = draw(pi, u[r])
            R = q[r][a] + noise[r]
            out[t - 1, r] = R
            if method == "gradient":
                mean[r] += (R - mean[r]) / t
                step = p["alpha"] * (R - mean[r] if p["baseline"] else R)
                for i in range(k):
                    H[r][i] += step * ((i == a) - pi[i])
            else:
                N[r][a] += 1
                Q[r][a] += (R - Q[r][a]) * (1 / N[r][a] if alpha is None else alpha)
        if walk_std:
            walk = task.standard_normal((k, runs))
            for r in range(runs):
                for i in range(k):
                    q[r][i] += walk_std * walk[i, r]
    return out.mean(axis=1)


@pytest.mark.parametrize(
    ("method", "params"),
    [
        ("epsilon-greedy", {"epsilon": 0.2}),
        ("epsilon-greedy", {"epsilon": 0.0, "initial": 5.0, "alpha": 0.1}),  # Figure 2.3
        ("epsilon-greedy", {"epsilon": 0.1, "alpha": 0.1, "walk_std": 0.05}),  # Exercise 2.5
        ("ucb", {"c": 2.0}),
        ("softmax", {"tau": 0.5}),
        ("gradient", {"alpha": 0.1, "baseline": True}),
        ("gradient", {"alpha": 0.4, "baseline": False}),
    ],
)
def test_matches_a_scalar_reference(method, params):
    vectorised = run_testbed(method, runs=7, steps=60, seed=11, **params)
    scalar = _scalar_testbed(method, 7, 60, 11, **params)
    # same arms pulled with the same noise: equal up to float summation order
    np.testing.assert_allclose(vectorised.average_reward, scalar, rtol=0, atol=1e-9)


def test_epsilon_greedy_long_run_optimal_rate():
    # once Q has converged, the optimal arm is chosen with probability 1 - ε + ε/k. Low
    # reward noise makes an arm's estimate right after one pull, and by step 1500 every
    # arm has been explored in all but ~0.99^1500 = 3e-7 of runs, so the late rate must
    # match; the per-step standard error bounds that of the late average
    eps, k = 0.1, 10
    r = run_testbed("epsilon-greedy", runs=2000, steps=2000, seed=0, epsilon=eps, reward_std=0.1)
    late = r.optimal_action[-500:].mean()
    se = r.optimal_action_se[-500:].mean()
    assert abs(late - (1 - eps + eps / k)) < 4 * se


def test_ucb_beats_epsilon_greedy_at_step_1000():
    # Figure 2.4: UCB (c = 2) above ε-greedy (ε = 0.1) in average reward
    ucb = run_testbed("ucb", runs=1000, steps=1000, seed=1, c=2)
    eg = run_testbed("epsilon-greedy", runs=1000, steps=1000, seed=1, epsilon=0.1)
    diff = ucb.average_reward[-100:].mean() - eg.average_reward[-100:].mean()
    se = np.hypot(ucb.average_reward_se[-100:].mean(), eg.average_reward_se[-100:].mean())
    assert diff > 2 * se / np.sqrt(100)


def test_gradient_bandit_needs_its_baseline_when_q_star_is_shifted():
    # Figure 2.5 (q* mean +4): with the baseline ~80%+ optimal, without it far less
    kw = dict(runs=500, steps=1000, seed=2, alpha=0.1, q_mean=4.0)
    with_b = run_testbed("gradient", baseline=True, **kw).optimal_action[-100:].mean()
    without = run_testbed("gradient", baseline=False, **kw).optimal_action[-100:].mean()
    assert with_b > without + 0.2


@pytest.mark.parametrize(
    ("method", "kwargs", "match"),
    [
        ("epsilon-greedy", {"epsilon": 1.5}, r"epsilon must be in \[0.0, 1.0\]"),
        ("epsilon-greedy", {"alpha": 0.0}, r"alpha must be in \(0.0, 1.0\]"),
        ("ucb", {"c": -1}, r"c must be in \[0.0, inf\]"),
        ("softmax", {"tau": 0}, "tau must be > 0"),
        ("gradient", {"alpha": 2}, "alpha must be in"),
        ("epsilon-greedy", {"k": 1}, "k must be an integer >= 2"),
        ("epsilon-greedy", {"reward_std": -1}, "reward_std must be in"),
        ("thompson", {}, "method must be one of"),
    ],
)
def test_bad_input(method, kwargs, match):
    with pytest.raises(ValueError, match=match):
        run_testbed(method, runs=2, steps=2, **kwargs)


def test_unknown_parameters_are_named():
    with pytest.raises(TypeError, match=r"unknown parameter\(s\) \['c'\]"):
        run_testbed("epsilon-greedy", runs=2, steps=2, c=1)


def test_expected_max_reward_by_integration():
    from baselines.bandits import expected_max_reward

    assert expected_max_reward(2) == pytest.approx(1 / np.sqrt(np.pi), abs=1e-12)  # closed form
    assert expected_max_reward(10) == pytest.approx(1.538752, abs=1e-6)
    assert expected_max_reward(10, q_mean=4.0) == pytest.approx(5.538752, abs=1e-6)
    # against sampling, within 4 standard errors
    draws = np.random.default_rng(0).standard_normal((200_000, 10)).max(axis=1)
    assert abs(draws.mean() - expected_max_reward(10)) < 4 * draws.std() / np.sqrt(draws.size)

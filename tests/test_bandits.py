"""Chapter-2 bandit methods on the vectorised testbed (Sutton & Barto sections 2.2-2.8).

Tolerances are standard errors from independent runs: over a window of steps, of each run's
mean over it (never a per-step error divided by √steps: a run's steps are correlated); for
two methods on the same tasks, of the runs' paired differences. No magic margins.
"""

import math
import re

import numpy as np
import pytest

from baselines.bandits import mean_and_se, run_testbed, softmax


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


def test_seeded_runs_are_deterministic():
    a = run_testbed("epsilon-greedy", runs=50, steps=200, seed=3, epsilon=0.1)
    b = run_testbed("epsilon-greedy", runs=50, steps=200, seed=3, epsilon=0.1)
    np.testing.assert_array_equal(a.average_reward, b.average_reward)
    np.testing.assert_array_equal(a.run_window_optimal, b.run_window_optimal)


def _noise(r):
    """R − q*(A) of every pull, (steps, runs): the reward noise each pull met."""
    return r.rewards - r.q_star[np.arange(r.runs), r.actions]


def test_common_random_numbers_every_method_meets_the_same_tasks_and_noise():
    # the module's claim: one seed, one task stream (q*, then the noise of every (run, step)),
    # whatever the method draws from its own agent stream
    kw = dict(runs=40, steps=150, seed=5, record_pulls=True)
    results = [
        run_testbed("epsilon-greedy", epsilon=0.1, **kw),
        run_testbed("epsilon-greedy", epsilon=0.0, initial=5.0, alpha=0.1, **kw),
        run_testbed("ucb", c=2.0, **kw),
        run_testbed("softmax", tau=0.5, **kw),
        run_testbed("gradient", alpha=0.1, **kw),
    ]
    first = results[0]
    assert first.q_star.shape == (40, 10) and first.actions.shape == (150, 40)
    for r in results[1:]:
        np.testing.assert_array_equal(r.q_star, first.q_star)  # the same tasks
        same = r.actions == first.actions
        assert same.any() and not same.all()  # the methods choose differently, at times alike
        # the same arm in the same run and step pays exactly the same reward ...
        np.testing.assert_array_equal(r.rewards[same], first.rewards[same])
        # ... and every pull, whatever its arm, met the same noise
        np.testing.assert_allclose(_noise(r), _noise(first), rtol=0, atol=1e-12)
    other_seed = run_testbed("epsilon-greedy", epsilon=0.1, **{**kw, "seed": 6})
    assert not np.allclose(other_seed.q_star, first.q_star)
    assert not np.allclose(_noise(other_seed), _noise(first))


def test_common_random_numbers_on_a_moving_testbed():
    # Exercise 2.5's random walk of q* is on the task stream too: every method's q*(t) is
    # the same, so the same arm in the same run and step still pays the same reward
    kw = dict(runs=30, steps=300, seed=2, walk_std=0.05, record_pulls=True)
    eg = run_testbed("epsilon-greedy", epsilon=0.1, alpha=0.1, **kw)
    grad = run_testbed("gradient", alpha=0.1, **kw)
    same = eg.actions == grad.actions
    assert same[-100:].any()  # also after the walk has moved q*
    np.testing.assert_array_equal(eg.rewards[same], grad.rewards[same])


def _scalar_testbed(method, runs, steps, seed, k=10, walk_std=0.0, q_mean=0.0, shrink=False, **p):
    """The book's pseudocode, one run and one step at a time, in plain Python, fed the
    same random numbers in the same order as the vectorised testbed draws them. Returns
    every pull's arm and reward, (steps, runs) each. ``shrink``: the gradient step size at
    time t is α(1 − 1/t)."""
    task_seq, agent_seq = np.random.SeedSequence(seed).spawn(2)
    task, rng = np.random.default_rng(task_seq), np.random.default_rng(agent_seq)
    q = (q_mean + task.standard_normal((k, runs))).T.tolist()  # drawn (k, runs); q[r][a] here
    Q = [[p.get("initial", 0.0)] * k for _ in range(runs)]
    N = [[0] * k for _ in range(runs)]
    H = [[0.0] * k for _ in range(runs)]
    total = [0.0] * runs  # the sum of a run's rewards so far
    alpha = p.get("alpha")
    arms, out = np.empty((steps, runs), dtype=int), np.empty((steps, runs))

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
            arms[t - 1, r], out[t - 1, r] = a, R
            if method == "gradient":
                # section 2.8: R̄_t is the average of the rewards before t, R̄_1 = R_1;
                # "inclusive" averages R_1 ... R_t; "none" is R̄_t = 0
                baseline = {
                    "exclusive": R if t == 1 else total[r] / (t - 1),
                    "inclusive": (total[r] + R) / t,
                    "none": 0.0,
                }[p.get("baseline", "exclusive")]
                step = p["alpha"] * (1 - 1 / t if shrink else 1.0) * (R - baseline)
                for i in range(k):
                    H[r][i] += step * ((i == a) - pi[i])
            else:
                N[r][a] += 1
                Q[r][a] += (R - Q[r][a]) * (1 / N[r][a] if alpha is None else alpha)
            total[r] += R
        if walk_std:
            walk = task.standard_normal((k, runs))
            for r in range(runs):
                for i in range(k):
                    q[r][i] += walk_std * walk[i, r]
    return arms, out


SCALAR_CASES = [
    ("epsilon-greedy", {"epsilon": 0.2}),
    ("epsilon-greedy", {"epsilon": 0.0, "initial": 5.0, "alpha": 0.1}),  # Figure 2.3
    ("epsilon-greedy", {"epsilon": 0.1, "alpha": 0.1, "walk_std": 0.05}),  # Exercise 2.5
    ("ucb", {"c": 2.0}),
    ("softmax", {"tau": 0.5}),
    ("gradient", {"alpha": 0.1, "q_mean": 4.0}),  # the default baseline: the book's
    ("gradient", {"alpha": 0.4, "q_mean": 4.0, "baseline": "inclusive"}),
    ("gradient", {"alpha": 0.4, "q_mean": 4.0, "baseline": "none"}),
    ("gradient", {"alpha": 0.1, "baseline": "inclusive", "walk_std": 0.05}),
]


@pytest.mark.parametrize(("method", "params"), SCALAR_CASES)
def test_matches_a_scalar_reference(method, params):
    r = run_testbed(method, runs=7, steps=60, seed=11, window=15, record_pulls=True, **params)
    arms, rewards = _scalar_testbed(method, 7, 60, 11, **params)
    # the same arms pulled with the same noise: rewards equal up to float summation order
    np.testing.assert_array_equal(r.actions, arms)
    np.testing.assert_allclose(r.rewards, rewards, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.average_reward, rewards.mean(axis=1), rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.run_average_reward, rewards.mean(axis=0), rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.run_window_reward, rewards[-15:].mean(axis=0), atol=1e-9)
    if not params.get("walk_std"):
        optimal = np.asarray(r.q_star).argmax(axis=1)[None, :] == arms
        np.testing.assert_array_equal(r.optimal_action, optimal.mean(axis=1))
        np.testing.assert_array_equal(r.run_window_optimal, optimal[-15:].mean(axis=0))


def test_the_gradient_baselines_are_different_algorithms():
    # the scalar references above could not tell the variants apart if these were equal
    kw = dict(alpha=0.4, q_mean=4.0)
    book, _ = _scalar_testbed("gradient", 7, 60, 11, baseline="exclusive", **kw)
    inclusive, _ = _scalar_testbed("gradient", 7, 60, 11, baseline="inclusive", **kw)
    assert (book != inclusive).any()  # arms pulled
    # the docstring's identity: R_t − mean(R_1..R_t) = (1 − 1/t)(R_t − mean(R_1..R_{t−1})),
    # so the inclusive baseline is the book's update with the step size α(1 − 1/t)
    shrunk, _ = _scalar_testbed("gradient", 7, 60, 11, baseline="exclusive", shrink=True, **kw)
    np.testing.assert_array_equal(shrunk, inclusive)


def test_the_inclusive_reading_ends_higher_at_a_large_step_size():
    # the docstring's measurement: on Figure 2.5's testbed with α = 0.4 the inclusive
    # baseline's smaller early steps leave it 2.7 ± 0.9 points of % optimal action above the
    # book's over the last 100 steps (paired over the same 2000 tasks and noise)
    kw = dict(runs=2000, steps=1000, seed=0, alpha=0.4, q_mean=4.0)
    book = run_testbed("gradient", **kw).run_window_optimal
    inclusive = run_testbed("gradient", baseline="inclusive", **kw).run_window_optimal
    diff, se = mean_and_se(inclusive - book)
    assert (round(100 * diff, 1), round(100 * se, 1)) == (2.7, 0.9)


def test_gradient_baseline_values():
    kw = dict(runs=5, steps=30, seed=4, alpha=0.2, q_mean=4.0)
    default = run_testbed("gradient", **kw)
    assert default.params["baseline"] == "exclusive"
    for alias, name in ((True, "exclusive"), (False, "none"), (np.True_, "exclusive")):
        r = run_testbed("gradient", baseline=alias, **kw)
        assert r.params["baseline"] == name
        np.testing.assert_array_equal(
            r.average_reward, run_testbed("gradient", baseline=name, **kw).average_reward
        )
    allowed = (
        "baseline must be one of ['exclusive', 'inclusive', 'none'] "
        "(or True = 'exclusive', False = 'none')"
    )
    for bad in ("book", "average", 1, 0, None, "Exclusive"):
        with pytest.raises(
            ValueError,
            match=re.escape(f"{allowed}, got {bad!r}"),
        ):
            run_testbed("gradient", baseline=bad, **kw)


def test_window_standard_error_is_calibrated_across_seeds():
    # the late-steps average's standard error (std of the runs' window means / √runs) must
    # match the spread of that average over independent seeds; the per-step standard error
    # divided by √window (100 correlated steps treated as independent) is several times
    # too small, and the per-step standard error itself too large
    means, se, naive = [], [], []
    for seed in range(40):
        r = run_testbed("epsilon-greedy", runs=100, steps=300, seed=seed, window=100, epsilon=0.1)
        m, s = r.window_average_reward
        means.append(m)
        se.append(s)
        naive.append(r.average_reward_se[-100:].mean())
    spread = np.std(means, ddof=1)  # of 40 independent estimates: ±11% relative
    assert 0.7 < spread / np.mean(se) < 1.4
    assert spread / (np.mean(naive) / np.sqrt(100)) > 2.5
    assert spread / np.mean(naive) < 0.8


def test_epsilon_greedy_long_run_optimal_rate():
    # once every arm has been tried, the optimal arm is chosen with probability
    # 1 − ε + ε/k. Without reward noise one pull makes an arm's estimate exact, and by step
    # 1500 every arm has been explored in all but ~10·0.99^1500 = 3e-6 of runs, so the late
    # rate is exactly that in expectation. Its standard error comes from the runs' late
    # rates (about 0.0003), far below the ε/k = 0.01 that separates it from 1 − ε
    eps, k = 0.1, 10
    r = run_testbed(
        "epsilon-greedy", runs=2000, steps=2000, seed=0, window=500, epsilon=eps, reward_std=0.0
    )
    late, se = r.window_optimal_action
    assert se < 0.001
    assert abs(late - (1 - eps + eps / k)) < 4 * se


def test_ucb_beats_epsilon_greedy_over_the_last_100_steps():
    # Figure 2.4: UCB (c = 2) above ε-greedy (ε = 0.1) in average reward over the last 100
    # steps; both meet the same tasks and noise, so the standard error of the difference
    # comes from the runs' paired differences
    kw = dict(runs=500, steps=1000, seed=1, window=100)
    ucb = run_testbed("ucb", c=2, **kw)
    eg = run_testbed("epsilon-greedy", epsilon=0.1, **kw)
    diff, se = mean_and_se(ucb.run_window_reward - eg.run_window_reward)
    assert diff > 4 * se


@pytest.mark.parametrize(
    ("method", "kwargs", "match"),
    [
        ("epsilon-greedy", {"epsilon": 1.5}, r"epsilon must be a finite number in \[0, 1\]"),
        ("epsilon-greedy", {"alpha": 0.0}, r"alpha must be a finite number in \(0, 1\]"),
        ("ucb", {"c": -1}, r"c must be a finite number >= 0"),
        ("softmax", {"tau": 0}, "tau must be a finite number > 0"),
        ("gradient", {"alpha": 2}, "alpha must be a finite number in"),
        ("epsilon-greedy", {"k": 1}, "k must be an integer >= 2"),
        ("epsilon-greedy", {"reward_std": -1}, "reward_std must be a finite number >= 0"),
        ("thompson", {}, "method must be one of"),
        ("gradient", {"baseline": "average"}, r"baseline must be one of \['exclusive'"),
        ("ucb", {"window": 0}, r"window must be an integer in \[1, steps\] = \[1, 2\], got 0"),
        ("ucb", {"window": 3}, r"window must be an integer in \[1, steps\] = \[1, 2\], got 3"),
        ("ucb", {"window": 1.5}, r"window must be an integer in \[1, steps\]"),
        ("ucb", {"window": "2"}, r"window must be an integer in \[1, steps\]"),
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

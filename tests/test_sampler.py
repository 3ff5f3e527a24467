"""Sampler = model: ``env.step`` frequencies against ``model.P``, for every env and (s, a).

Tolerance: each (s, a) row with several successors is sampled N = 4000 times and a Pearson
chi-square test must not reject at p < 1e-6 (Bonferroni over a few hundred rows keeps the
suite's false-alarm rate below 1e-3 with fixed seeds anyway); all rows of an env pooled must
not reject at p < 1e-3. ``test_the_tolerance_catches_a_real_bug`` shows that the same
sample size rejects a model whose slip probability is off by 0.05 (0.75/0.125/0.125 instead
of 0.8/0.1/0.1). A model with more than :data:`MAX_ROWS` live ``(s, a)`` rows (tic-tac-toe)
is tested on a seeded random sample of that many rows.
"""

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

N = 4000
MAX_ROWS = 300


def _sample_row(env, s, a, n=N):
    base = env.unwrapped
    nxt = np.empty(n, dtype=np.int64)
    rew = np.empty(n)
    for i in range(n):
        base.s = s
        nxt[i], rew[i], terminated, _, info = base.step(a)
        assert terminated == bool(base.model.terminal[nxt[i]])
    succ, prob, _ = base.model.successors(s, a)
    assert info["prob"] == prob[np.searchsorted(succ, nxt[-1])]
    return nxt, rew


def _chi2(counts, probs):
    support = probs > 0
    assert counts[~support].sum() == 0, "a zero-probability successor was sampled"
    expected = probs[support] * counts.sum()
    stat = float(((counts[support] - expected) ** 2 / expected).sum())
    return stat, int(support.sum()) - 1


def test_step_samples_the_model(tabular_id):
    env = gym.make(tabular_id)
    env.reset(seed=12345)
    m = env.unwrapped.model
    pairs = [(s, a) for s in np.flatnonzero(~m.terminal) for a in range(m.n_actions)]
    if len(pairs) > MAX_ROWS:
        pick = np.random.default_rng(0).choice(len(pairs), MAX_ROWS, replace=False)
        pairs = [pairs[i] for i in np.sort(pick)]
    total, dof = 0.0, 0
    for s, a in pairs:
        succ, prob, rewards = m.successors(s, a)
        n = N if succ.size > 1 else 20
        nxt, rew = _sample_row(env, s, a, n)
        assert np.isin(nxt, succ).all(), "a zero-probability successor was sampled"
        # the reward of each sampled transition is R[s, a, t], exactly
        np.testing.assert_array_equal(rew, rewards[np.searchsorted(succ, nxt)])
        probs = np.zeros(m.n_states)
        probs[succ] = prob
        stat, k = _chi2(np.bincount(nxt, minlength=m.n_states), probs)
        if k:
            p = stats.chi2.sf(stat, k)
            assert p > 1e-6, f"{tabular_id}: (s={s}, a={a}) chi2={stat:.1f}, dof={k}, p={p:.2g}"
            total, dof = total + stat, dof + k
    if dof:
        assert stats.chi2.sf(total, dof) > 1e-3


def test_reset_samples_the_initial_distribution(tabular_id):
    env = gym.make(tabular_id)
    env.reset(seed=99)
    m = env.unwrapped.model
    starts = np.array([env.reset()[0] for _ in range(N)])
    stat, k = _chi2(np.bincount(starts, minlength=m.n_states), m.initial)
    if k:
        assert stats.chi2.sf(stat, k) > 1e-6


def test_the_tolerance_catches_a_real_bug():
    env = gym.make("RLBasics/RobotRoom-v0")
    env.reset(seed=1)
    m = env.unwrapped.model
    s, a = 8, 0  # (row 2, col 1) moving up bumps into the wall: 0.8 stay, 0.1 left/right
    nxt, _ = _sample_row(env, s, a)
    counts = np.bincount(nxt, minlength=m.n_states)
    good = m.P[s, a]
    wrong = np.where(good == 0.8, 0.75, np.where(good > 0, 0.125, 0.0))
    assert stats.chi2.sf(*_chi2(counts, good)) > 1e-6
    assert stats.chi2.sf(*_chi2(counts, wrong)) < 1e-6


@pytest.mark.parametrize("tiny", [1e-17, 1e-12])
def test_cdf_never_lands_on_a_rounding_artifact(tiny):
    # Row 0 has three successors whose probabilities need not add to exactly 1.0 in floating
    # point, and (because row 3 has four) a fourth, zero-probability slot. The largest
    # possible uniform draw must still land on a real successor.
    from rl_envs.envs.base import TabularEnv
    from rl_envs.envs.grid import GridLayout
    from rl_envs.model import TabularModel

    P = np.zeros((4, 1, 4))
    P[0, 0] = [0.1, 0.2, 0.7 - tiny, 0.0]
    P[1, 0, 1] = P[2, 0, 2] = 1.0
    P[3, 0] = 0.25
    m = TabularModel(
        P=P, R=np.zeros_like(P), terminal=[False, True, True, False], initial=[1.0, 0.0, 0.0, 0.0]
    )
    env = TabularEnv(m, GridLayout.parse(["...."], allowed="."), gamma=1.0)
    env.reset(seed=0)
    env.np_random = type("AlmostOne", (), {"random": staticmethod(lambda: 1 - 2**-53)})()
    env.s = 0
    assert env.step(0)[0] in (0, 1, 2)

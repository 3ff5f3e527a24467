"""The sweep report's statistics against direct computations on fixed tables: the IQM is
rliable's (scipy's 25% trimmed mean), and the bootstrap interval is the exact bootstrap
distribution's 2.5% and 97.5% quantiles, found by enumerating every resample."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest
from scipy.stats import trim_mean

from baselines.report import (
    MAX_REPS,
    MIN_REPS,
    format_summary,
    iqm,
    iqm_interval,
    learning_curves,
    summarize,
    write_report,
)
from baselines.sweep import RunConfig, Store

#: Five seeds' scores; enumerating all 5^5 resamples gives the exact bootstrap distribution.
SCORES = [0.2, 0.5, 0.6, 0.9, 1.0]
ERRORS = [0.04, 0.01, 0.3, 0.02, 0.0]


def exact_bootstrap(x: list[float], p: float) -> tuple[float, float, float]:
    """The ``p`` quantile of the IQM over all n^n equally likely resamples, and how far
    the CDF is from ``p`` just below and at it (the margins a Monte Carlo estimate needs
    to land on the same value)."""
    n = len(x)
    resamples = np.sort(np.asarray(x)[np.array(list(itertools.product(range(n), repeat=n)))])
    cut = n // 4
    values, counts = np.unique(np.round(resamples[:, cut : n - cut].mean(axis=1), 12),
                               return_counts=True)  # fmt: skip
    cdf = np.cumsum(counts) / counts.sum()
    i = int(np.searchsorted(cdf, p))
    return float(values[i]), p - (cdf[i - 1] if i else 0.0), cdf[i] - p


@pytest.mark.parametrize("n", range(1, 13))
def test_iqm_is_rliables_trimmed_mean(n):
    x = np.random.default_rng(n).normal(size=n)
    assert iqm(x) == pytest.approx(trim_mean(x, 0.25), abs=1e-14)
    if n % 4 == 0:  # the mean of the middle half, by hand
        assert iqm(x) == pytest.approx(np.sort(x)[n // 4 : 3 * n // 4].mean(), abs=1e-14)


def test_the_interval_is_the_exact_bootstrap_quantiles():
    low, *below = exact_bootstrap(SCORES, 0.025)
    high, *above = exact_bootstrap(SCORES, 0.975)
    # 50,000 resamples estimate a CDF to ±0.0007 (1 sd): these margins put both estimated
    # quantiles on the exact values
    assert min(*below, *above) > 0.004
    point, lo, hi = iqm_interval(SCORES, reps=50_000, seed=0)
    assert point == pytest.approx((0.5 + 0.6 + 0.9) / 3, abs=1e-12)
    assert (lo, hi) == pytest.approx((low, high), abs=1e-12)
    assert (low, high) == pytest.approx((0.3, 0.9 + 0.1 / 1.5), abs=1e-12)
    # reproducible: the same seed, the same interval
    assert iqm_interval(SCORES, reps=2_000, seed=3) == iqm_interval(SCORES, reps=2_000, seed=3)


def test_degenerate_inputs():
    assert iqm_interval([0.7]) == (0.7, 0.7, 0.7)
    # a diverged run counts: the IQM trims one inf in eight, not five in eight
    assert iqm_interval([1, 2, 3, 4, 5, 6, 7, np.inf], reps=200)[0] == pytest.approx(4.5)
    point, low, high = iqm_interval([1, 2, 3] + [np.inf] * 5, reps=200)
    assert point == high == np.inf and not np.isnan(low)
    assert all(np.isnan(iqm_interval([None, np.nan])))
    assert iqm_interval([0.2, np.nan, 0.5, 0.6, 0.9, 1.0], reps=500) == iqm_interval(
        SCORES, reps=500
    )  # a run without the metric is left out


def _curve(score: float, error: float) -> list[dict]:
    """Three evaluations rising linearly to the final values."""
    return [
        {
            "timesteps": t,
            "normalized_score": score * t / 100,
            "value_error_max": error + 1 - t / 100,
        }
        for t in (0, 50, 100)
    ]


def _table() -> pd.DataFrame:
    rows = []
    for i, (score, error) in enumerate(zip(SCORES, ERRORS, strict=True)):
        rows.append(
            {"run_id": f"a{i}", "status": "ok", "env_id": "E", "algo": "q-learning", "seed": i,
             "variant": "default", "normalized_score": score, "value_error_max": error,
             "steps_to_optimal": 80 if score == 1.0 else None, "return_optimal": 17.5,
             "curve": _curve(score, error)}
        )  # fmt: skip
    rows.append(
        {"run_id": "a9", "status": "failed", "env_id": "E", "algo": "q-learning", "seed": 9,
         "variant": "default", "error": "ValueError: boom"}
    )  # fmt: skip
    for i in range(8):  # a second group: 8 seeds, 6 optimal
        rows.append(
            {"run_id": f"b{i}", "status": "ok", "env_id": "E", "algo": "sarsa", "seed": i,
             "variant": "alpha=0.5", "normalized_score": 1.0 if i < 6 else 0.5 + i / 100,
             "value_error_max": 0.1 * i, "steps_to_optimal": 10 * (i + 1) if i < 6 else None,
             "return_optimal": 17.5, "curve": _curve(1.0, 0.1 * i)}
        )  # fmt: skip
    return pd.DataFrame(rows)


def test_summary_matches_a_direct_computation():
    summary = summarize(_table(), reps=50_000, seed=0)
    # sarsa first: groups follow the registry's env order and ALGOS' order
    assert list(summary["algo"]) == ["sarsa", "q-learning"]
    b, a = (summary.iloc[i] for i in range(2))
    assert (a["algo"], a["runs"], a["failed"], a["seeds"]) == ("q-learning", 5, 1, [0, 1, 2, 3, 4])
    assert a["score_iqm"] == pytest.approx(np.mean([0.5, 0.6, 0.9]), abs=1e-12)
    assert (a["score_low"], a["score_high"]) == pytest.approx(
        (exact_bootstrap(SCORES, 0.025)[0], exact_bootstrap(SCORES, 0.975)[0]), abs=1e-12
    )
    assert a["value_error_iqm"] == pytest.approx(np.mean([0.01, 0.02, 0.04]), abs=1e-12)
    assert (a["optimal_runs"], a["optimal_fraction"], a["steps_to_optimal_median"]) == (1, 0.2, 80)
    assert a["return_optimal"] == 17.5
    scores_b = [1.0] * 6 + [0.56, 0.57]
    assert b["score_iqm"] == pytest.approx(trim_mean(scores_b, 0.25), abs=1e-12)
    assert b["value_error_iqm"] == pytest.approx(np.mean([0.2, 0.3, 0.4, 0.5]), abs=1e-12)
    assert b["score_low"] <= b["score_iqm"] <= b["score_high"] == 1.0
    assert (b["optimal_runs"], b["optimal_fraction"], b["steps_to_optimal_median"]) == (
        6, 0.75, 35.0
    )  # fmt: skip
    # steps to optimal over every run, +inf for the two that never stayed optimal: the IQM
    # of 10, 20, ..., 60, inf, inf is the mean of 30, 40, 50, 60
    assert b["steps_to_optimal_iqm"] == 45.0
    assert 10 <= b["steps_to_optimal_low"] <= 45.0 <= b["steps_to_optimal_high"]
    assert a["steps_to_optimal_iqm"] == np.inf  # 4 of 5 never: the middle runs are all inf
    text = format_summary(summary)
    assert "0.6667 [0.3000, 0.9667]" in text
    assert "5+1✗" in text and "1/5" in text and "6/8" in text


def test_runs_of_one_variant_with_different_plans_are_separate_groups():
    table = _table().assign(plan_id="p1")
    table.loc[table["run_id"].isin(["a0", "a1"]), "plan_id"] = "p2"
    summary = summarize(table, reps=200)
    assert list(summary["variant"]) == ["alpha=0.5", "default (plan p2)", "default (plan p1)"]
    assert list(summary["runs"]) == [8, 2, 3]


def test_a_prediction_learner_has_no_optimal_fraction():
    table = _table()
    td = table[table["algo"] == "q-learning"].assign(algo="td0", normalized_score=None,
                                                     steps_to_optimal=None)  # fmt: skip
    (row,) = summarize(td, reps=200).itertuples()
    assert np.isnan(row.score_iqm) and np.isnan(row.optimal_fraction)
    assert row.value_error_iqm == pytest.approx(np.mean([0.01, 0.02, 0.04]))
    (line,) = [x for x in format_summary(summarize(td, reps=200)).splitlines() if "td0" in x]
    assert line.split()[:4] == ["td0", "default", "5+1✗", "—"] and line.split()[-2:] == ["—"] * 2


def test_learning_curves_are_the_iqm_at_every_step():
    (b, a) = learning_curves(_table(), reps=2_000)
    assert (a.algo, b.algo) == ("q-learning", "sarsa")
    np.testing.assert_array_equal(a.steps, [0, 50, 100])
    point, low, high = a.bands["score"]
    direct = [trim_mean([s * t / 100 for s in SCORES], 0.25) for t in (0, 50, 100)]
    np.testing.assert_allclose(point, direct, atol=1e-12)
    assert np.all(low <= point + 1e-12) and np.all(point <= high + 1e-12)
    assert a.runs["value_error"].shape == (5, 3)
    np.testing.assert_allclose(b.bands["score"][0], [0.0, 0.5, 1.0], atol=1e-12)


def stored(row: dict) -> dict:
    """A row of :func:`_table` as a valid store row (:meth:`Store.problem`): its run id the
    digest of a config with its env, algo and seed, its variant the config's (one per
    variant of the table), and compare's other keys."""
    row = {k: v for k, v in row.items() if not (isinstance(v, float) and np.isnan(v))}
    cfg = RunConfig(row["env_id"], row["algo"], int(row["seed"]), hyperparams={"v": row["variant"]})
    row.update(run_id=cfg.run_id, config=cfg.to_dict(), seed=int(row["seed"]), variant=cfg.variant)
    if row["status"] == "ok":
        row.update(timesteps=100, policy_agreement=1.0, value_error_mean=0.0,
                   policy_value_gap_max=0.0, wall_seconds=0.1)  # fmt: skip
    assert Store.problem(f"{cfg.run_id}.json", row) is None
    return row


def test_write_report_from_a_store(tmp_path):
    store = Store(tmp_path / "s")
    rows = [stored(row) for row in _table().to_dict("records")]
    for row in rows:
        store.write(row)
    report = write_report(tmp_path / "s", reps=2_000)
    names = sorted(p.name for p in report.files)
    assert names == ["curves.png", "scores.png", "summary.csv", "summary.txt"]
    assert all(p.stat().st_size > 0 for p in report.files)
    (failed,) = [r["run_id"] for r in rows if r["status"] == "failed"]
    assert f"1 failed runs:\n  {failed}: ValueError: boom" in report.text
    assert "skipped" not in report.text and report.skipped == ()
    csv = pd.read_csv(report.out / "summary.csv")
    assert list(csv["runs"]) == [8, 5]


@pytest.mark.parametrize("reps", [0, 1, MIN_REPS - 1, 2.5e3, "1000", MAX_REPS + 1, 10**10])
def test_too_few_resamples_are_refused(tmp_path, reps):
    """``--reps 1`` printed a "95% CI" of one resample, which need not contain the IQM
    (``0.8739 [0.7853, 0.7853]``): below MIN_REPS (5 resamples in each 2.5% tail) every
    interval is refused, with the reason. Above MAX_REPS too: ``--reps 10000000000`` was a
    numpy _ArrayMemoryError traceback and ``--reps 100000000`` ran for minutes."""
    store = Store(tmp_path / "s")
    for row in _table().to_dict("records"):
        store.write(stored(row))
    expected = (
        rf"reps must be an integer in {MIN_REPS}..{MAX_REPS}, got .*: a 95% percentile interval"
    )
    with pytest.raises(ValueError, match=expected):
        write_report(tmp_path / "s", reps=reps)
    with pytest.raises(ValueError, match=expected):
        iqm_interval(SCORES, reps=reps)


def test_at_the_fewest_resamples_the_interval_held_the_iqm_in_200_samples_one_resample_missed():
    """What MIN_REPS buys, on 200 skewed samples of 2..11 seeds: every interval at MIN_REPS
    resamples contains the IQM, where the "interval" of one resample (what ``--reps 1``
    printed, arch called directly since check_reps now refuses it) misses it in most of
    them (177 of 200 here). A check on these samples, not a theorem for every sample."""
    from arch.bootstrap import IIDBootstrap

    assert MIN_REPS == 200
    rng = np.random.default_rng(0)
    missed_by_one = 0
    for n in range(2, 12):
        for _ in range(20):
            scores = rng.standard_gamma(0.5, size=n)  # skewed, as scores near an optimum
            seed = int(rng.integers(99))
            point, low, high = iqm_interval(scores, reps=MIN_REPS, seed=seed)
            assert low <= point <= high, (scores, point, low, high)
            one = IIDBootstrap(scores[:, None], seed=np.random.default_rng(seed)).conf_int(
                lambda s: np.array([iqm(s)]), reps=1, method="percentile", size=0.95
            )
            missed_by_one += not one[0, 0] <= point <= one[1, 0]
    assert missed_by_one > 100


def test_the_cli_refuses_too_many_resamples_in_one_line(tmp_path, capsys):
    """Before: ``rlbasics report STORE --reps 10000000000`` died of numpy's
    _ArrayMemoryError (a traceback) after reading the store."""
    from rl_envs.cli import main

    store = Store(tmp_path / "s")
    for row in _table().to_dict("records"):
        store.write(stored(row))
    with pytest.raises(SystemExit) as exc:
        main(["report", str(tmp_path / "s"), "--reps", "10000000000", "--no-plots"])
    assert str(exc.value).startswith(
        f"rlbasics: reps must be an integer in {MIN_REPS}..{MAX_REPS}, got 10000000000"
    )
    assert not (tmp_path / "s" / "report").exists()  # refused before anything was written


def test_variants_of_one_env_with_other_optima_get_their_own_heading():
    """A sweep of the shipped map and a student's map (env_kwargs) of one id: the summary
    headlined the first variant's exact optimum above both."""
    table = _table()
    own = table[table["algo"] == "sarsa"].assign(variant="env.step_reward=-0.5",
                                                 return_optimal=-1.02257)  # fmt: skip
    text = format_summary(summarize(pd.concat([table, own]), reps=200))
    headings = [line for line in text.splitlines() if line.startswith("E ")]
    assert headings == ["E   (exact optimal return 17.5)", "E   (exact optimal return -1.02257)"]
    block = text.split(headings[1])[1].split("\n\n")[0]
    assert "env.step_reward=-0.5" in block and "alpha=0.5" not in block


def _own_curve(flags_agreement, scores, stochastic=None):
    return [
        {"timesteps": 10 * i, "policy_agreement_on_policy": agree, "normalized_score": score,
         "normalized_score_stochastic": None if stochastic is None else stochastic[i]}
        for i, (agree, score) in enumerate(zip(flags_agreement, scores, strict=True))
    ]  # fmt: skip


def test_the_verdict_on_its_own_play_holds_from_the_first_step_it_holds_to_the_end():
    from baselines.report import _on_policy_since

    assert _on_policy_since(_own_curve([1.0, 1.0, 1.0], [1.0, 1.0, 1.0])) == 0
    assert _on_policy_since(_own_curve([1.0, 0.9, 1.0, 1.0], [1.0] * 4)) == 20
    assert _on_policy_since(_own_curve([1.0, 1.0, 1.0], [1.0, 0.995, 0.989])) == np.inf
    # an actor: its stochastic score counts too (0.99 is enough, 0.9899 is not)
    assert _on_policy_since(_own_curve([1.0] * 3, [1.0] * 3, [0.5, 0.99, 0.995])) == 10
    assert _on_policy_since(_own_curve([1.0] * 3, [1.0] * 3, [0.99, 0.9899, 1.0])) == 20
    assert _on_policy_since(_own_curve([1.0, 1.0, 0.999], [1.0] * 3)) == np.inf  # near-miss
    assert np.isnan(_on_policy_since([{"timesteps": 0, "normalized_score": 1.0}]))  # LQ-like
    assert np.isnan(_on_policy_since(None))


def test_the_summary_counts_runs_optimal_on_their_own_play():
    rows = [
        {"run_id": f"t{i}", "status": "ok", "env_id": "E", "algo": "dqn", "seed": i,
         "variant": "default", "normalized_score": 1.0, "value_error_max": 0.1,
         "steps_to_optimal": None, "return_optimal": 0.99,
         "curve": _own_curve([1.0, 1.0, 1.0] if i < 3 else [1.0, 1.0, 0.99], [1.0] * 3)
         if i != 1 else _own_curve([0.5, 1.0, 1.0], [1.0] * 3)}
        for i in range(5)
    ]  # fmt: skip
    row = summarize(pd.DataFrame(rows), reps=200).iloc[0]
    assert row["optimal_runs"] == 0  # every state: never
    assert row["optimal_on_policy_runs"] == 3  # seeds 0 and 2 from step 0, seed 1 from 10
    assert row["steps_to_optimal_on_policy_median"] == 0
    # the IQM of 0, 0, 10, inf, inf is the mean of 0, 10, inf
    assert row["steps_to_optimal_on_policy_iqm"] == np.inf


@pytest.mark.parametrize("env_id", ["RLBasics/TicTacToe-v0", "RLBasics/RobotRoom-v0"])
def test_the_verdict_on_its_own_play_against_the_truth(env_id):
    """Judged by the truth itself: a learner that does nothing (constant Q: the uniform
    policy) is never optimal on its own play, Q* always is, and Q* with one reached state's
    best action demoted below another is not."""
    import gymnasium as gym

    from baselines.report import _on_policy_since
    from baselines.truth import Learned, TabularTruth
    from baselines.truth.core import curve_row

    truth = TabularTruth.from_env(gym.make(env_id))

    def since(Q):
        return _on_policy_since([curve_row(truth, truth.judge(Learned(Q=Q)), 0)])

    q_star = truth.solution.Q.copy()
    assert since(np.zeros_like(q_star)) == np.inf
    assert since(q_star) == 0
    start = int(np.flatnonzero(truth.model.initial)[0])  # reached by every policy
    best = np.flatnonzero(truth.model.action_mask[start])
    near_miss = q_star.copy()
    worst = best[np.argmin(q_star[start, best])]
    near_miss[start, q_star[start] == q_star[start, best].max()] = q_star[start, worst] - 1e-9
    assert since(near_miss) == np.inf

"""``rlbasics report``: what a sweep's runs say, with the uncertainty that few seeds leave.

    from baselines.report import write_report
    report = write_report("runs/my-sweep")      # report/summary.csv, scores.png, curves.png
    report.summary                              # one row per env x algo x variant

Per env × algo × variant (runs that differ only in the seed), over its finished seeds:

- the interquartile mean (IQM: the mean of the middle 50% of runs, 25% trimmed from each
  end) of the exact normalised score and of the exact value error ``max |V̂ − V|``, each
  with a 95% percentile-bootstrap confidence interval over the seeds — the point estimate
  and interval rliable recommends over the mean or median (Agarwal et al., "Deep RL at the
  Edge of the Statistical Precipice", NeurIPS 2021), resampled by arch as rliable does;
- the fraction of seeds whose final greedy policy is optimal (the env's own test: every
  state's action optimal and the return within 1% of the optimum; LQ: J within 1% of J*;
  bandit: the best arm on every task), and the median step from which it stayed optimal;
- plots: the run-score distributions (the fraction of runs scoring above τ, with bootstrap
  bands, τ = 1 being the exact optimum) and the learning curves (IQM across seeds of the
  score and the value error at every evaluation, 95% bootstrap bands, the optimum as a line).

Every number is a statistic of exact numbers: each run's score and error come from exact
policy evaluation on the env's model (``compare``), none from rollouts. A prediction
learner (td0, mc) has no policy: its score is blank and its error is ``max |V̂ − v_π|``.

The rows are the store's valid rows (:meth:`~baselines.sweep.Store.problem`): every other
file of ``results/`` is skipped, named with the reason in the report's text, and not
counted; a copy of a row under another name is counted once. An interval needs at least
:data:`MIN_REPS` bootstrap resamples, and at most :data:`MAX_REPS`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rl_envs.checks import check_int, check_seed

#: The two per-run numbers the report aggregates, and what the tables call them.
METRICS = {"normalized_score": "score", "value_error_max": "value_error"}
#: Runs of one group differ only in the seed.
GROUP = ["env_id", "algo", "variant"]
CONFIDENCE = 0.95
#: The fewest bootstrap resamples of an interval: 5 in each 2.5% tail of a 95% interval
#: (``5 / 0.025``), so that each bound is an order statistic with resamples beyond it
#: rather than an extreme resample (with ``reps = 1`` the "interval" is one resample's IQM
#: and need not contain the IQM). Efron & Tibshirani (1993, ch. 19) advise 1000 or more;
#: the default is 10,000.
MIN_REPS = round(5 / ((1 - CONFIDENCE) / 2))
#: The most bootstrap resamples of an interval, refused above before any memory is spent:
#: arch keeps every resample's statistic (8 bytes each, per metric and evaluation step), and
#: each resample is a Python call: 10^6 resamples of one metric of one group of 10 seeds
#: took 43 s here (the default 10^4: under a second). ``--reps 10**10`` was a numpy
#: MemoryError (74.5 GiB asked for); ``10**8`` ran for over an hour's worth of resamples.
MAX_REPS = 10**6


def iqm(scores: Any, axis: int | None = None) -> Any:
    """The interquartile mean: with n runs, the mean of the sorted runs ``k .. n − k − 1``
    where ``k = ⌊n / 4⌋`` — rliable's ``aggregate_iqm`` (scipy's ``trim_mean(x, 0.25)``),
    without scipy's per-call overhead, which would dominate a bootstrap's 10^4 calls. Over
    all values (a float), or along ``axis`` (an array)."""
    x = np.sort(np.asarray(scores, dtype=float), axis=axis)
    n = x.shape[0 if axis is None else axis]
    cut = int(0.25 * n)
    middle = np.take(x, np.arange(cut, n - cut), axis=0 if axis is None else axis)
    return float(middle.mean()) if axis is None else middle.mean(axis=axis)


def bootstrap(scores: np.ndarray, statistic: Any, *, reps: int, seed: int) -> tuple[Any, ...]:
    """``(point, low, high)`` of ``statistic`` (an array of runs along axis 0 → an array)
    and its 95% percentile-bootstrap interval over the runs: arch's ``IIDBootstrap``,
    ``reps`` resamples from ``default_rng(seed)``, the same numbers on every call.

    This is rliable's interval (``get_interval_estimates``, percentile method, runs
    resampled within the one task) computed by the library rliable itself calls; rliable
    1.2's own resampler ignores its ``random_state`` and draws from the global
    ``np.random``, so its intervals change from call to call.
    """
    from arch.bootstrap import IIDBootstrap

    check_reps(reps)
    scores = np.asarray(scores, dtype=float)
    point = np.asarray(statistic(scores), dtype=float)
    if scores.shape[0] < 2:  # one run: nothing to resample; the interval is the point
        return point, point.copy(), point.copy()
    sampler = IIDBootstrap(scores, seed=np.random.default_rng(seed))
    with np.errstate(invalid="ignore"):  # percentiles between two infinite estimates
        interval = sampler.conf_int(statistic, reps=reps, method="percentile", size=CONFIDENCE)
    if np.isposinf(scores).any():  # a diverged run: inf - inf made NaN of an infinite bound
        interval = np.where(np.isnan(interval), np.inf, interval)
    return point, interval[0], interval[1]


def check_reps(reps: Any) -> int:
    """``reps`` if it is an integer in :data:`MIN_REPS` .. :data:`MAX_REPS`, else a
    ValueError saying why."""
    try:
        return check_int("reps", reps, low=MIN_REPS, high=MAX_REPS)
    except ValueError as exc:
        raise ValueError(
            f"{exc}: a 95% percentile interval needs at least {MIN_REPS} bootstrap resamples "
            f"(5 in each 2.5% tail), and more than {MAX_REPS:,} cost memory and minutes for "
            "no visible change"
        ) from None


def iqm_interval(scores: Any, *, reps: int = 10_000, seed: int = 0) -> tuple[float, ...]:
    """``(IQM, low, high)``: the IQM of ``scores`` (one per seed) and its 95% percentile
    bootstrap interval (:func:`bootstrap`); NaNs (a metric a run does not have) are left
    out, and no scores give NaNs."""
    x = np.asarray(scores, dtype=float)
    x = x[~np.isnan(x)]  # ±inf stays: a diverged run counts (and the IQM trims it)
    if x.size == 0:
        return (np.nan, np.nan, np.nan)
    point, low, high = bootstrap(x[:, None], lambda s: np.array([iqm(s)]), reps=reps, seed=seed)
    return float(point[0]), float(low[0]), float(high[0])


def summarize(frame: pd.DataFrame, *, reps: int = 10_000, seed: int = 0) -> pd.DataFrame:
    """One row per env × algo × variant of :func:`~baselines.sweep.load_results`' table:
    ``runs`` (finished), ``failed``, ``seeds``, ``score_iqm``/``_low``/``_high``,
    ``value_error_iqm``/``_low``/``_high``, ``optimal_runs``, ``optimal_fraction``,
    ``steps_to_optimal_median`` (over the runs that stayed optimal),
    ``steps_to_optimal_iqm``/``_low``/``_high`` (over all runs, +inf for a run that never
    stayed optimal), the same on its own play (``optimal_on_policy_runs``,
    ``steps_to_optimal_on_policy_median``/``_iqm``/``_low``/``_high``: an optimal action in
    every state the greedy policy reaches, see :func:`_on_policy_since`) and the env's exact
    ``return_optimal``."""
    if frame.empty:
        raise ValueError("the store has no runs yet")
    rows = []
    for (env_id, algo, variant), group in run_groups(frame):
        ok = group[group["status"] == "ok"]
        row: dict[str, Any] = {
            "env_id": env_id,
            "algo": algo,
            "variant": variant,
            "runs": len(ok),
            "failed": int((group["status"] != "ok").sum()),
            "seeds": sorted(int(s) for s in ok["seed"]),
        }
        for key, name in METRICS.items():
            values = metric_values(ok, key)
            point, low, high = iqm_interval(values, reps=reps, seed=seed)
            row.update({f"{name}_iqm": point, f"{name}_low": low, f"{name}_high": high})
        policy = len(ok) and not np.isnan(metric_values(ok, "normalized_score")).all()
        if policy:
            reached = ok.get("steps_to_optimal", pd.Series(np.nan, ok.index)).notna()
            steps = ok.loc[reached, "steps_to_optimal"]
            row["optimal_runs"] = int(reached.sum())
            row["optimal_fraction"] = float(reached.mean())
            row["steps_to_optimal_median"] = float(np.median(steps)) if len(steps) else np.nan
            # every run counts: one that never stayed optimal took infinitely many steps
            since = metric_values(ok, "steps_to_optimal")
            point, low, high = iqm_interval(
                np.where(reached.to_numpy(), since, np.inf), reps=reps, seed=seed
            )
            row.update(steps_to_optimal_iqm=point, steps_to_optimal_low=low,
                       steps_to_optimal_high=high)  # fmt: skip
            # the verdict on its own play (tic-tac-toe: most positions are never reached)
            own = np.array([_on_policy_since(c) for c in ok.get("curve", [None] * len(ok))])
            if np.isnan(own).all():  # no on-policy agreement (the LQ system's policies)
                own = np.full(0, np.nan)
            row["optimal_on_policy_runs"] = int(np.isfinite(own).sum()) if own.size else np.nan
            row["steps_to_optimal_on_policy_median"] = (
                float(np.median(own[np.isfinite(own)])) if np.isfinite(own).any() else np.nan
            )
            point, low, high = iqm_interval(own, reps=reps, seed=seed)
            row.update(steps_to_optimal_on_policy_iqm=point,
                       steps_to_optimal_on_policy_low=low,
                       steps_to_optimal_on_policy_high=high)  # fmt: skip
        else:  # a prediction learner (or no finished run): no policy to be optimal
            row.update({key: np.nan for key in _OPTIMAL_COLUMNS})
        row["return_optimal"] = _first(ok, "return_optimal")
        rows.append(row)
    return pd.DataFrame(rows)


_OPTIMAL_COLUMNS = (
    "optimal_runs",
    "optimal_fraction",
    "steps_to_optimal_median",
    "steps_to_optimal_iqm",
    "steps_to_optimal_low",
    "steps_to_optimal_high",
    "optimal_on_policy_runs",
    "steps_to_optimal_on_policy_median",
    "steps_to_optimal_on_policy_iqm",
    "steps_to_optimal_on_policy_low",
    "steps_to_optimal_on_policy_high",
)


def _on_policy_since(curve: Any) -> float:
    """The step from which a run's greedy policy stayed optimal on its own play: an optimal
    action in every state it reaches from the start (``policy_agreement_on_policy`` 1) and
    its exact score, and an actor's stochastic score, within 1%. +inf if its last
    evaluation is not; NaN where the curve has no on-policy agreement (no tabular policy)."""
    if not isinstance(curve, list) or not curve:
        return np.nan
    if any(row.get("policy_agreement_on_policy") is None for row in curve):
        return np.nan
    from baselines.truth.core import optimal_since

    flags = []
    for row in curve:
        scores = [row.get("normalized_score"), row.get("normalized_score_stochastic")]
        scores = [x for x in scores if x is not None]
        flags.append(
            row["policy_agreement_on_policy"] == 1.0 and bool(scores) and min(scores) >= 0.99
        )
    since = optimal_since([row["timesteps"] for row in curve], flags)
    return np.inf if since is None else float(since)


def run_groups(frame: pd.DataFrame) -> Iterator[tuple[tuple[str, str, str], pd.DataFrame]]:
    """``((env_id, algo, variant), runs)`` per group: runs that differ only in the seed.
    Envs come in the registry's order (the README's table), algos in ``ALGOS``' order,
    variants by their first run. Runs of one variant whose plans differ (the shipped
    hyperparameters changed between sweeps into one store) are separate groups, their
    variant suffixed with the plan's id."""
    import rl_envs
    from baselines.algos import ALGOS

    def rank(order: tuple[str, ...]) -> Any:
        return lambda column: column.map({v: i for i, v in enumerate(order)}).fillna(len(order))

    if "plan_id" not in frame:
        frame = frame.assign(plan_id="")
    frame = frame.assign(plan_id=frame["plan_id"].fillna(""))
    ordered = frame.sort_values("algo", key=rank(ALGOS), kind="stable")  # then, stably, by env
    ordered = ordered.sort_values("env_id", key=rank(rl_envs.ENV_IDS), kind="stable")
    plans = ordered.groupby(GROUP, sort=False)["plan_id"].nunique()
    for (env_id, algo, variant, plan), group in ordered.groupby([*GROUP, "plan_id"], sort=False):
        if plans[(env_id, algo, variant)] == 1:
            label = variant
        else:  # rows stored before plans were recorded have none
            label = f"{variant} (plan {plan or 'unrecorded'})"
        yield (env_id, algo, label), group


def metric_values(frame: pd.DataFrame, key: str) -> np.ndarray:
    """A metric's column as floats, NaN where a run lacks it (a failed run, None)."""
    if key not in frame:
        return np.full(len(frame), np.nan)
    return pd.to_numeric(frame[key], errors="coerce").to_numpy(dtype=float)


def _first(frame: pd.DataFrame, key: str) -> float:
    values = metric_values(frame, key)
    values = values[np.isfinite(values)]
    return float(values[0]) if values.size else np.nan


@dataclass(frozen=True)
class Curves:
    """One group's learning curves on a common step grid: per metric ``(IQM, low, high)``
    arrays, and the per-run values they summarise (runs × steps)."""

    env_id: str
    algo: str
    variant: str
    steps: np.ndarray
    runs: dict[str, np.ndarray] = field(default_factory=dict)
    bands: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)


def learning_curves(frame: pd.DataFrame, *, reps: int = 2_000, seed: int = 0) -> list[Curves]:
    """Per group, the IQM across seeds of each metric at every evaluation step, with 95%
    pointwise percentile-bootstrap bands (rliable, as for its sample-efficiency curves).
    Runs evaluated at different steps (PPO rounds budgets up to whole rollouts) are
    interpolated onto the first run's steps, up to the shortest run's last step."""
    out = []
    for (env_id, algo, variant), group in run_groups(frame):  # labels as in the summary
        group = group[group["status"] == "ok"]
        curves = [c for c in group.get("curve", []) if isinstance(c, list) and c]
        if not curves:
            continue
        end = min(c[-1]["timesteps"] for c in curves)
        steps = np.array([r["timesteps"] for r in curves[0] if r["timesteps"] <= end], float)
        result = Curves(env_id, algo, variant, steps)
        for key, name in METRICS.items():
            if not all(key in r for c in curves for r in c):
                continue
            table = np.array(
                [
                    np.interp(steps, [r["timesteps"] for r in c], [_float(r[key]) for r in c])
                    for c in curves
                ]
            )
            result.runs[name] = table
            result.bands[name] = bootstrap(
                table[:, None, :], _iqm_per_step, reps=reps, seed=seed
            )  # (runs, tasks, steps), as rliable's sample-efficiency curves
        out.append(result)
    return out


@dataclass(frozen=True)
class ScoreDistribution:
    """One env's run-score distributions (rliable's): per group, the fraction of its runs
    whose exact normalised score is at least τ, with 95% bootstrap bands over the runs."""

    env_id: str
    taus: np.ndarray
    #: ``(algo, variant) -> (fraction, low, high, runs)`` over :attr:`taus`; empty when no
    #: run learned a policy (prediction learners have no score)
    curves: dict[tuple[str, str], tuple[np.ndarray, np.ndarray, np.ndarray, int]]


def score_distributions(
    frame: pd.DataFrame, *, reps: int = 2_000, seed: int = 0
) -> list[ScoreDistribution]:
    """Per env, in the summary's order, each group's score distribution on a grid of τ from
    min(0, the lowest score) (at least −1: below, off the edge) to 1; at τ = 1 (the exact
    optimum) it is the fraction that scored optimally, τ = 0 is uniform random."""
    groups = list(run_groups(frame))  # the summary's groups, labels and order
    out = []
    for env_id in dict.fromkeys(env for (env, _, _), _ in groups):
        scores = {}
        for (env, algo, variant), group in groups:
            x = metric_values(group, "normalized_score")  # NaN for failed runs
            if env == env_id and np.isfinite(x).any():
                scores[(algo, variant)] = x[np.isfinite(x)]
        lowest = min((float(x.min()) for x in scores.values()), default=0.0)
        taus = np.linspace(max(-1.0, min(0.0, lowest)), 1.0, 201)
        curves = {}
        for key, x in scores.items():
            point, low, high = bootstrap(
                x[:, None],
                lambda s, taus=taus: (s[:, 0][:, None] >= taus[None, :] - 1e-9).mean(axis=0),
                reps=reps,
                seed=seed,
            )
            curves[key] = (point, low, high, int(x.size))
        out.append(ScoreDistribution(env_id, taus, curves))
    return out


def _float(value: Any) -> float:
    return np.nan if value is None else float(value)


def _iqm_per_step(scores: np.ndarray) -> np.ndarray:
    """IQM over runs (axis 0) of a (runs, 1, steps) array, at every step."""
    return iqm(scores[:, 0, :], axis=0)


# ---------------------------------------------------------------------------- text
def format_summary(summary: pd.DataFrame) -> str:
    """The summary as a text table, one block per env."""

    def interval(row: pd.Series, name: str, digits: int) -> str:
        if np.isnan(row[f"{name}_iqm"]):
            return "—"
        return (
            f"{row[f'{name}_iqm']:.{digits}f} "
            f"[{row[f'{name}_low']:.{digits}f}, {row[f'{name}_high']:.{digits}f}]"
        )

    lines = []
    for env_id, optimum, block in _env_blocks(summary):
        lines.append(f"{env_id}   (exact optimal return {optimum:.6g})" if optimum else env_id)
        header = (
            f"  {'algo':14s} {'variant':28s} {'runs':>5s}  {'score IQM [95% CI]':24s} "
            f"{'value error IQM [95% CI]':27s} {'optimal':>8s} {'from step':>10s}"
        )
        lines.append(header)
        for _, row in block.iterrows():
            runs = f"{row['runs']}" + (f"+{row['failed']}✗" if row["failed"] else "")
            optimal = (
                "—" if np.isnan(row["optimal_runs"]) else f"{row['optimal_runs']:.0f}/{row['runs']}"
            )
            since = row["steps_to_optimal_median"]
            lines.append(
                f"  {row['algo']:14s} {_short(row['variant'], 28):28s} {runs:>5s}  "
                f"{interval(row, 'score', 4):24s} {interval(row, 'value_error', 4):27s} "
                f"{optimal:>8s} {'—' if not np.isfinite(since) else f'{since:.0f}':>10s}"
            )
        lines.append("")
    lines.append(
        "score: exact normalised score of the final greedy policy (1 optimal, 0 uniform "
        "random); value error: max |V̂ − V| (exact); IQM over seeds with a 95% percentile "
        "bootstrap CI; optimal: seeds whose final greedy policy is optimal (— for prediction "
        "learners: no policy); from step: "
        "median step from which it stayed optimal; ✗: failed runs, not counted"
    )
    return "\n".join(lines)


def _env_blocks(summary: pd.DataFrame) -> Iterator[tuple[str, float | None, pd.DataFrame]]:
    """The summary's rows per env and exact optimum, in the summary's order: variants of one
    id made with other env keyword arguments (their own map) have their own optimum and
    their own heading; ``None`` where no row has one (prediction)."""
    for env_id, block in summary.groupby("env_id", sort=False):
        optima = block["return_optimal"].map(lambda v: f"{v:.12g}" if np.isfinite(v) else "")
        for key, part in block.groupby(optima, sort=False):
            yield env_id, (float(key) if key else None), part


def _short(text: str, width: int) -> str:
    return text if len(text) <= width else text[: width - 1] + "…"


# ---------------------------------------------------------------------------- files
@dataclass(frozen=True)
class Report:
    """What :func:`write_report` made."""

    out: Path
    summary: pd.DataFrame
    text: str
    files: tuple[Path, ...]
    #: ``(file name, why)`` of each file of ``results/`` that is not a valid row
    skipped: tuple[tuple[str, str], ...] = ()


def write_report(
    store: str | Path,
    *,
    out: str | Path | None = None,
    reps: int = 10_000,
    seed: int = 0,
    plots: bool = True,
) -> Report:
    """Summarise a sweep's store into ``out`` (default ``STORE/report``): ``summary.csv``,
    ``summary.txt`` and, unless ``plots`` is False, ``scores.png`` and ``curves.png``.
    Files of ``results/`` that are not valid rows are skipped: the text ends with how many
    and why, per file (:attr:`Report.skipped`)."""
    from baselines.files import atomic_write, check_writable
    from baselines.sweep import Store, rows_frame

    reps = check_reps(reps)
    seed = check_seed("seed", seed)
    store = Path(store)
    rows, skipped = Store(store).existing().scan()
    frame = rows_frame(list(rows.values()))
    note = ""
    if skipped:
        results, quarantine = Store(store).results, Store(store).quarantined
        note = (
            f"skipped {len(skipped)} files of {results} that are not valid rows (not counted; "
            f"the next `rlbasics sweep` into this store moves the row files among them, "
            f"*.json and .*.tmp, into {quarantine} and redoes their runs; it leaves the "
            "others alone):\n" + "\n".join(f"  {name}: {why}" for name, why in skipped)
        )
    if frame.empty:
        raise ValueError(f"{store} has no valid rows yet" + (f"; {note}" if note else ""))
    summary = summarize(frame, reps=reps, seed=seed)
    text = format_summary(summary)
    failed = frame[frame["status"] != "ok"]
    if len(failed):
        text += f"\n\n{len(failed)} failed runs:\n" + "\n".join(
            f"  {r.run_id}: {r.error}" for r in failed.itertuples()
        )
    if note:
        text += "\n\n" + note
    out = check_writable(store / "report" if out is None else out)
    files = [out / "summary.csv", out / "summary.txt"]
    atomic_write(files[0], lambda p: summary.to_csv(p, index=False))
    atomic_write(files[1], lambda p: p.write_text(text + "\n"))
    if plots and (frame["status"] == "ok").any():
        from baselines import plots as figures

        scores = out / "scores.png"
        # every group in the summary's order: one colour per group in both figures
        groups = list(dict.fromkeys(zip(summary["algo"], summary["variant"], strict=True)))
        distributions = score_distributions(frame, reps=2_000, seed=seed)
        atomic_write(scores, lambda p: figures.score_distributions_figure(distributions, p, groups))
        curves = learning_curves(frame, reps=min(reps, 2_000), seed=seed)
        if curves:
            path = out / "curves.png"
            atomic_write(path, lambda p: figures.sweep_curves_figure(curves, p, groups))
            files += [scores, path]
        else:
            files.append(scores)
    return Report(out=out, summary=summary, text=text, files=tuple(files), skipped=tuple(skipped))

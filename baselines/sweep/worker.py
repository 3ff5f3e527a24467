"""One run of a sweep: its config in, its row out, in a pool's worker process or a Ray task
(which import :func:`run_one` by its module path, ``baselines.sweep.worker.run_one``); or
several seeds of one tabular learner on one env in one batched pass (:class:`RunBatch`,
:func:`run_unit`), their rows equal to what :func:`run_one` writes for each."""

from __future__ import annotations

import math
import os
import socket
import time
import traceback
from dataclasses import dataclass
from typing import Any

from baselines.sweep.spec import RunConfig, _canonical, resolve
from baselines.sweep.store import _failed, _header, _now


def run_one(config: dict[str, Any]) -> dict[str, Any]:
    """Run one config (:meth:`RunConfig.to_dict`) and return its row; an exception in the
    run is recorded in the row, not raised. Runs in a worker process or a Ray task."""
    from baselines.compare import compare

    cfg = RunConfig(**config)
    row: dict[str, Any] = {
        **_header(cfg),
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "rlbasics_version": _version(),
        "started_at": _now(),
    }
    start = time.perf_counter()
    try:
        _check_plan(cfg)
        result = compare(
            cfg.env_id,
            algo=cfg.algo,
            timesteps=cfg.timesteps,
            seed=cfg.seed,
            hyperparams=dict(cfg.hyperparams),
            eval_freq=cfg.eval_freq,
            tasks=cfg.tasks,
            env_kwargs=dict(cfg.env_kwargs),
        )
    except Exception as exc:  # recorded in the store; the sweep goes on
        row.update(_failed(cfg, f"{type(exc).__name__}: {exc}", traceback.format_exc()))
    else:
        row.update(status="ok", **result.to_dict())
    row["finished_at"] = _now()
    row["run_seconds"] = time.perf_counter() - start
    return row


def _check_plan(cfg: RunConfig) -> None:
    here = resolve(cfg)
    if cfg.plan and _canonical(here) != _canonical(dict(cfg.plan)):  # (NaN != NaN)
        raise RuntimeError(
            f"{socket.gethostname()} resolves this run differently from the sweep's "
            f"driver (other rlbasics code or hyperparameter files there): the driver "
            f"planned {_canonical(dict(cfg.plan))}, this worker {_canonical(here)}"
        )


@dataclass(frozen=True)
class RunBatch:
    """Runs that differ only in their seed, of a learner that runs batched
    (:data:`baselines.batched.BATCHED`): one task of a backend, one row per run."""

    runs: tuple[RunConfig, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"batch": [cfg.to_dict() for cfg in self.runs]}


def batch_units(todo: list[RunConfig], workers: int = 1) -> list[RunConfig | RunBatch]:
    """``todo`` as the backend's tasks: the runs of a batched learner that differ only in
    their seed go together (split into as many batches as it takes to give every worker
    one, when there are fewer groups than workers); every other run alone. In the order of
    each group's first run."""
    from baselines.batched import BATCHED

    groups: dict[str, list[RunConfig]] = {}
    for cfg in todo:
        key = cfg.run_id if cfg.algo not in BATCHED else _canonical({**cfg.to_dict(), "seed": 0})
        groups.setdefault(key, []).append(cfg)
    batched = sum(len(g) > 1 and g[0].algo in BATCHED for g in groups.values())
    parts = max(1, workers // max(1, batched))
    units: list[RunConfig | RunBatch] = []
    for group in groups.values():
        if len(group) == 1 or group[0].algo not in BATCHED:
            units.extend(group)
            continue
        size = math.ceil(len(group) / min(parts, len(group)))
        for i in range(0, len(group), size):
            chunk = group[i : i + size]
            units.append(chunk[0] if len(chunk) == 1 else RunBatch(tuple(chunk)))
    return units


def run_unit(config: dict[str, Any]) -> dict[str, Any] | list[dict[str, Any]]:
    """:func:`run_one` of a run's config, or :func:`run_batch` of a batch's (a list of rows)."""
    if "batch" in config:
        return run_batch(config["batch"])
    return run_one(config)


def run_batch(configs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of runs that differ only in their seed, from one batched pass
    (:func:`baselines.batched.batched_runs`): each row what :func:`run_one` writes for that
    run, its ``run_seconds`` and ``wall_seconds`` the batch's shared out evenly. If the batch
    cannot run (a plan that differs on this worker, any error), every run is done alone by
    :func:`run_one`, which records its own failure."""
    from baselines.batched import batched_runs

    cfgs = [RunConfig(**c) for c in configs]
    first = cfgs[0]
    started = _now()
    start = time.perf_counter()
    try:
        for cfg in cfgs:
            _check_plan(cfg)
        results = batched_runs(
            first.env_id,
            first.algo,
            [cfg.seed for cfg in cfgs],
            timesteps=first.timesteps,
            hyperparams=dict(first.hyperparams),
            eval_freq=first.eval_freq,
            tasks=first.tasks,
            env_kwargs=dict(first.env_kwargs),
        )
    except Exception:  # each run alone: its own row says what went wrong
        return [run_one(c) for c in configs]
    share = (time.perf_counter() - start) / len(cfgs)
    finished = _now()
    rows = []
    for cfg, result in zip(cfgs, results, strict=True):
        row: dict[str, Any] = {
            **_header(cfg),
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "rlbasics_version": _version(),
            "started_at": started,
        }
        row.update(status="ok", **result.to_dict())
        row["finished_at"] = finished
        row["run_seconds"] = share
        rows.append(row)
    return rows


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("rlbasics")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown"

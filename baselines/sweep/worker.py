"""One run of a sweep: its config in, its row out, in a pool's worker process or a Ray task
(which import :func:`run_one` by its module path, ``baselines.sweep.worker.run_one``)."""

from __future__ import annotations

import os
import socket
import time
import traceback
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
        here = resolve(cfg)
        if cfg.plan and _canonical(here) != _canonical(dict(cfg.plan)):  # (NaN != NaN)
            raise RuntimeError(
                f"{socket.gethostname()} resolves this run differently from the sweep's "
                f"driver (other rlbasics code or hyperparameter files there): the driver "
                f"planned {_canonical(dict(cfg.plan))}, this worker {_canonical(here)}"
            )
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


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("rlbasics")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown"

"""The Ray backend: one Ray task per run on a cluster (or a Ray instance on this machine)."""

from __future__ import annotations

import contextlib
import socket
import sys
from collections.abc import Callable, Iterator
from typing import Any

from baselines.sweep.spec import RunConfig
from baselines.sweep.store import _failed
from baselines.sweep.worker import RunBatch, run_unit


def check_ray_address(address: str, timeout: float = 5.0) -> None:
    """Fail fast, with a clear message, when nothing listens at a Ray address (``ray.init``
    itself retries for a long time)."""
    if address in ("auto", "local"):
        return
    client = address.startswith("ray://")
    rest = address.removeprefix("ray://")
    host, sep, port = rest.rpartition(":")
    if not sep:
        host, port = rest, "10001" if client else "6379"  # Ray's default ports
    if not host or not port.isdigit():
        raise ValueError(
            f"--address must be ray://HOST[:PORT], HOST:PORT, auto or local, got {address!r}"
        )
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        kind = "a Ray Client server (ray start --head serves one on 10001)" if client else (
            "a Ray head's GCS (ray start --head --port=6379)"
        )  # fmt: skip
        raise ConnectionError(
            f"cannot reach the Ray cluster at {address!r}: {exc.strerror or exc}; nothing "
            f"answers on {host}:{port}, where {kind} should listen"
        ) from None


@contextlib.contextmanager
def _ray_session(address: str | None) -> Iterator[None]:
    """``ray.init(address)`` for the block, then ``ray.shutdown()``."""
    try:
        import ray
    except ImportError as exc:
        raise ImportError(
            f"the ray backend needs Ray ({exc.name} is missing): pip install -c "
            "constraints.txt -e '.[ray]'"
        ) from None
    for attempt in range(1, 4):
        try:
            ray.init(address=address, log_to_driver=False)
            break
        except ConnectionAbortedError as exc:
            # Ray Client's proxy sometimes loses the per-driver server it forks ("Starting
            # Ray client server failed", seen here with Ray 2.61 on a fresh head); a new
            # connection gets a new one
            if attempt == 3 or "Starting Ray client server failed" not in str(exc):
                raise
            print(f"rlbasics: Ray Client connection failed, retrying ({exc})", file=sys.stderr)
    try:
        yield
    finally:
        ray.shutdown()


def _run_ray(todo: list[RunConfig | RunBatch], finished: Callable[[dict[str, Any]], None]) -> None:
    """One Ray task per run or batch of runs (1 CPU each), results taken as they finish,
    in the session of :func:`_ray_session`. The cluster's nodes need rlbasics with its
    ``baselines`` extra installed (each row records the version that ran it): shipping the
    code with ``runtime_env`` py_modules breaks Ray Client's per-job server
    (ray-project/ray#31622; seen here with Ray 2.61)."""
    import ray

    task = ray.remote(num_cpus=1)(run_unit)
    pending = {task.remote(cfg.to_dict()): cfg for cfg in todo}
    refs = list(pending)
    try:
        while refs:
            # whatever has finished within a second: one wait per batch, not per run
            ready, refs = ray.wait(refs, num_returns=len(refs), timeout=1.0)
            for ref in ready:
                cfg = pending.pop(ref)
                try:
                    out = ray.get(ref)
                except ray.exceptions.RayError as exc:  # the task, not the run, failed
                    runs = cfg.runs if isinstance(cfg, RunBatch) else [cfg]
                    out = [_failed(c, f"Ray: {type(exc).__name__}: {exc}") for c in runs]
                for row in out if isinstance(out, list) else [out]:
                    finished(row)
    except BaseException:
        for ref in pending:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        raise

"""The local backend: runs in a process pool on this machine, and what it does when a worker
or the driver dies or is interrupted.

* A worker that dies breaks the pool: its runs in flight are retried one at a time, each in
  a pool of its own (:func:`_run_local`).
* Ctrl-C or ``kill`` of the driver only sets :data:`_STOP`; the driver stops its workers at
  the next safe point (:func:`_deferred_interrupts`, :func:`_terminate`).
* ``kill -9`` of the driver (or the OOM killer) ends its workers too: each watches the
  driver (:func:`_watch_driver`).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from baselines.sweep.spec import RunConfig
from baselines.sweep.store import _failed
from baselines.sweep.worker import RunBatch, run_unit

#: A backend's task: one run's config in, its row out; or a batch's, a list of rows out.
Task = Callable[[dict[str, Any]], dict[str, Any] | list[dict[str, Any]]]


def _run_local(
    todo: list[RunConfig | RunBatch],
    workers: int,
    finished: Callable[[dict[str, Any]], None],
    task: Task = run_unit,
) -> None:
    """``task`` on each config (or batch of configs, :func:`~baselines.sweep.worker.
    batch_units`) in a process pool with at most ``workers`` tasks in flight.

    A worker that dies (killed, out of memory, a crash in native code) breaks the pool and
    every task in flight with it. Their runs are then retried one at a time, each in a pool
    of its own (a batch split into its runs): the one that kills its worker again is
    recorded as failed, the others run.
    """
    queue = list(reversed(todo))
    with _deferred_interrupts():
        while queue:
            suspects = _pool_round(queue, workers, finished, task)
            alone = [r for s in suspects for r in (s.runs if isinstance(s, RunBatch) else [s])]
            for cfg in alone:  # alone, a run that breaks the pool is the one that died
                if _pool_round([cfg], 1, finished, task):
                    died = "its worker process died (killed, out of memory or crashed)"
                    finished(_failed(cfg, died))


#: Set by Ctrl-C or ``kill`` while the pool runs; the driver stops at its next safe point.
_STOP = threading.Event()


@contextlib.contextmanager
def _deferred_interrupts() -> Iterator[None]:
    """While the pool runs, Ctrl-C (and ``kill``, which the CLI turns into one) only sets
    :data:`_STOP`; the driver raises KeyboardInterrupt itself between two waits. Raised at
    any bytecode, as Python does by default, it could land inside the executor's locks
    (``submit``, its queue feeder) and leave the driver deadlocked at exit, its worker
    already dead: seen once in four CI runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _STOP.clear()
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, lambda signum, frame: _STOP.set())
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        _STOP.clear()


def _check_stop() -> None:
    if _STOP.is_set():
        raise KeyboardInterrupt


def _pool_round(
    queue: list[RunConfig | RunBatch],
    workers: int,
    finished: Callable[[dict[str, Any]], None],
    task: Task,
) -> list[RunConfig | RunBatch]:
    """Run configs popped from the end of ``queue`` in one pool until the queue is empty
    (returns []) or the pool breaks (returns the runs that were in flight)."""
    _check_stop()
    context = multiprocessing.get_context("spawn")  # no fork of a process holding threads
    # the workers' lifeline: only this process holds its write end, so its death (kill -9,
    # the OOM killer) is an EOF in every worker, which then exits (_watch_driver)
    lifeline, held = context.Pipe(duplex=False)
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(queue)),
        mp_context=context,
        initializer=_watch_driver,
        initargs=(lifeline, os.getpid()),
    )
    try:
        return _pool_loop(pool, queue, workers, finished, task)
    finally:
        held.close()  # workers a broken pool left behind exit now
        lifeline.close()


def _pool_loop(
    pool: ProcessPoolExecutor,
    queue: list[RunConfig | RunBatch],
    workers: int,
    finished: Callable[[dict[str, Any]], None],
    task: Task,
) -> list[RunConfig | RunBatch]:
    running: dict[Future, RunConfig | RunBatch] = {}
    broken: list[RunConfig | RunBatch] = []
    try:
        while queue or running:
            while queue and len(running) < workers and not broken:
                _check_stop()
                future = pool.submit(task, queue[-1].to_dict())  # raises if broken
                running[future] = queue.pop()
            done: set[Future] = set()
            while not done:
                _check_stop()
                done, _ = wait(running, timeout=0.1, return_when=FIRST_COMPLETED)
            for future in done:
                cfg = running.pop(future)
                if isinstance(future.exception(), BrokenProcessPool):
                    broken.append(cfg)
                else:  # run_one records its own errors; a batch gives a row per run
                    out = future.result()
                    for row in out if isinstance(out, list) else [out]:
                        finished(row)
            if broken:
                raise BrokenProcessPool("a worker process died")
    except BrokenProcessPool:
        pool.shutdown(wait=False, cancel_futures=True)
        return broken + list(running.values())
    except BaseException:  # Ctrl-C or kill: stop the workers now, keep what is stored
        _terminate(pool)
        raise
    pool.shutdown()
    return []


#: Linux's prctl option: a signal for this process when the thread that made it exits.
_PR_SET_PDEATHSIG = 1
#: An environment variable that, set (non-empty) in the driver, leaves out the prctl watch
#: in its workers, so that the pipe's watch, the only one on macOS, is tested on Linux.
PIPE_WATCH_ONLY = "RLBASICS_SWEEP_PIPE_WATCH_ONLY"


def _watch_driver(lifeline: Any, driver: int) -> None:
    """A pool worker's initializer: exit at once when the driver (the sweep's process,
    ``driver``) dies, however it dies — ``kill -9`` and the OOM killer included, which run
    no cleanup in the driver. Two watches: on Linux the kernel sends SIGKILL when the
    driver's thread that spawned the worker exits (``prctl(PR_SET_PDEATHSIG)``; the pool
    spawns from the thread that submits, which outlives the pool); everywhere (macOS too)
    a daemon thread blocks on ``lifeline``, a pipe whose write end only the driver holds,
    and exits the worker when it reads EOF (alone if :data:`PIPE_WATCH_ONLY` is set). A
    worker's exit then closes its copy of the resource tracker's pipe, so the tracker,
    which exits when no process holds it, follows."""
    if sys.platform.startswith("linux") and not os.environ.get(PIPE_WATCH_ONLY):
        with contextlib.suppress(Exception):  # no libc prctl: the pipe still watches
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != driver:  # died before the watch was set
        os._exit(1)

    def watch() -> None:
        with contextlib.suppress(EOFError, OSError):
            lifeline.recv()  # nothing is ever sent: this returns at EOF only
        os._exit(1)

    threading.Thread(target=watch, name="rlbasics-driver-watch", daemon=True).start()


def _terminate(pool: ProcessPoolExecutor) -> None:
    # the processes first: shutdown() forgets them, and exit would wait for their runs. A
    # worker that was being spawned when Ctrl-C came is not in the pool's table yet, but it
    # is among this process's children, which exit joins: stop those too, and make sure
    # (SIGKILL after 5 s) that none is left for exit to wait on
    processes = list((getattr(pool, "_processes", None) or {}).values())
    processes += [p for p in multiprocessing.active_children() if p not in processes]
    for process in processes:
        with contextlib.suppress(Exception):
            process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + 5.0
    for process in processes:
        with contextlib.suppress(Exception):
            process.join(max(0.0, deadline - time.monotonic()))
            if process.is_alive():
                process.kill()
                process.join(1.0)

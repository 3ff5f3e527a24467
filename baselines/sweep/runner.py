"""Running a sweep: :func:`plan_sweep` says what a sweep would do in a store (``--dry-run``
prints it); :func:`run_sweep` does it, on a backend (:mod:`baselines.sweep.pool` on this
machine, :mod:`baselines.sweep.ray_backend` on a Ray cluster)."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from baselines.sweep.pool import _run_local
from baselines.sweep.ray_backend import _ray_session, _run_ray, check_ray_address
from baselines.sweep.spec import RunConfig, Sweep, _is_int
from baselines.sweep.store import Store, _check_same_sweep, _write_sweep_file
from baselines.sweep.worker import batch_units

#: Where ``rlbasics sweep`` puts a sweep's store unless told: ``runs/<name>``.
DEFAULT_ROOT = Path("runs")
BACKENDS = ("local", "ray")


@dataclass
class Outcome:
    """What a sweep did: runs finished now, failed now, and skipped (finished before)."""

    store: Path
    total: int
    skipped: int
    ok: list[str] = field(default_factory=list)
    failed: list[dict[str, Any]] = field(default_factory=list)
    #: ``(file name, why)`` of files moved from results/ into quarantine/ first
    quarantined: list[tuple[str, str]] = field(default_factory=list)


def run_sweep(
    sweep: Sweep,
    store: str | Path,
    *,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> Outcome:
    """Run every run of ``sweep`` that ``store`` has not finished; store each row as it ends.

    Args:
        sweep: from :func:`~baselines.sweep.load_sweep`.
        store: the sweep's directory.
        backend: ``"local"`` (a process pool on this machine) or ``"ray"`` (Ray tasks).
        workers: local processes (default: the machine's cores); unused with Ray, which
            schedules one CPU per run.
        address: Ray's address: ``ray://HOST:PORT`` (Ray Client), ``HOST:PORT`` (on a
            cluster node), ``auto``, or None (a Ray instance on this machine for this sweep).
        progress: a tqdm bar on stderr (runs done / total, ETA).

    A KeyboardInterrupt stops the workers and propagates; finished rows stay stored. A
    store belongs to one sweep file (its ``sweep.toml``): the same file (the same TOML data)
    resumes; another file that names every run stored (``seeds = 5`` edited to ``seeds =
    10``) becomes sweep.toml, the old one kept as ``sweep.1.toml`` (``.2``...); any other is
    refused with a RuntimeError before anything runs, since the report would pool both
    files' runs (:func:`plan_sweep`). ``sweep.toml`` is written once the backend is up (a
    Ray address that fails touches nothing). ``*.json`` files and ``.*.tmp`` temporaries of
    ``results/`` that are no valid row are moved into ``quarantine/`` (said on stderr) and
    their runs redone; other entries are left alone. A row that cannot
    be written (a full disk) stops the sweep with an OSError; the stored rows are intact.

    Runs of a batched tabular learner (:data:`baselines.batched.BATCHED`) that differ only
    in their seed run together, in one pass (:func:`~baselines.sweep.worker.batch_units`),
    each row what the run alone would store but for its times.

    The steps: the arguments are checked, then the plan (a refusal costs nothing); the
    backend comes up (Ray, if there is anything to run), then the store is locked and
    planned again, prepared (:func:`_prepare`: quarantine, sweep.toml), and the runs to do
    go to the backend, each row stored as it comes (:func:`_recorder`).
    """
    _check_arguments(backend, workers, address)
    store_ = Store(store)
    plan_sweep(sweep, store_)  # before the backend: a refusal costs nothing
    with contextlib.ExitStack() as stack:
        ray_up = backend == "ray" and bool(plan_sweep(sweep, store_).todo)
        if ray_up:
            stack.enter_context(_ray_session(address))  # the backend up, then the store
        _lock(stack, store_)
        plan = plan_sweep(sweep, store_)  # again, now that no other sweep can write it
        outcome = _prepare(store_, sweep, plan)
        if not plan.todo:
            return outcome
        if backend == "ray" and not ray_up:  # rows went missing since the first look
            stack.enter_context(_ray_session(address))
        finished = stack.enter_context(_recorder(store_, outcome, progress))
        if backend == "local":
            n = workers or os.cpu_count() or 1
            _run_local(batch_units(plan.todo, n), n, finished)
        else:
            _run_ray(batch_units(plan.todo, 1), finished)
    return outcome


def _check_arguments(backend: str, workers: int | None, address: str | None) -> None:
    """:func:`run_sweep`'s arguments, checked before anything is read or started (a Ray
    address: that something listens there, :func:`check_ray_address`)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if workers is not None and (not _is_int(workers) or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if backend == "local" and address is not None:
        raise ValueError("address is for the ray backend; add --backend ray")
    if backend == "ray" and address is not None:
        check_ray_address(address)


def _lock(stack: contextlib.ExitStack, store: Store) -> None:
    """Hold :meth:`Store.lock` (which makes the store's folder) until ``stack`` closes; a
    folder that cannot be made is an OSError naming the store and ``--out``."""
    try:
        stack.enter_context(store.lock())
    except OSError as exc:
        raise OSError(
            exc.errno, f"cannot make the store {store.root} (--out): {exc.strerror or exc}"
        ) from None


def _prepare(store: Store, sweep: Sweep, plan: Plan) -> Outcome:
    """Do what ``plan`` says before any run (the store locked): move the files that are no
    valid row into quarantine (said on stderr) and make ``sweep`` the store's sweep.toml.
    Returns the outcome so far: the runs finished before, the files moved."""
    moved = store.quarantine(plan.move)
    if moved:
        from tqdm import tqdm

        tqdm.write(
            f"rlbasics: moved {len(moved)} files that are not valid rows from "
            f"{store.results} into {store.quarantined} (their runs are redone):\n"
            + "\n".join(f"  {name}: {why}" for name, why in moved),
            file=sys.stderr,
        )
    _write_sweep_file(store, sweep, plan.history)
    done = len(sweep.runs) - len(plan.todo)
    return Outcome(store.root, len(sweep.runs), done, quarantined=moved)


@contextlib.contextmanager
def _recorder(
    store: Store, outcome: Outcome, progress: bool
) -> Iterator[Callable[[dict[str, Any]], None]]:
    """What a backend calls with each row as its run ends: the row is stored, counted in
    ``outcome``, a failure said on stderr, and the progress bar moved; the bar is closed at
    the end of the block."""
    bar = _bar(outcome, progress)

    def finished(row: dict[str, Any]) -> None:
        store.write(row)
        if row["status"] == "ok":
            outcome.ok.append(row["run_id"])
        else:
            outcome.failed.append(row)
            bar.write(f"failed: {row['run_id']}: {row['error']}", file=sys.stderr)
            bar.set_postfix(failed=len(outcome.failed))
        bar.update()

    try:
        yield finished
    finally:
        bar.close()


def _bar(outcome: Outcome, progress: bool) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=outcome.total,
        initial=outcome.skipped,
        desc="runs",
        unit="run",
        file=sys.stderr,
        disable=not progress,
        dynamic_ncols=True,
    )


@dataclass(frozen=True)
class Plan:
    """What :func:`run_sweep` would do in a store now (:func:`plan_sweep`); ``--dry-run``
    prints it."""

    store: Path
    #: the runs of the sweep file without a valid "ok" row, in file order
    todo: list[RunConfig]
    #: ``(file name, why)`` of the files of results/ the sweep moves into quarantine/
    move: list[tuple[str, str]]
    #: ``(name, why)`` of the other entries of results/, which the sweep leaves alone
    ignored: list[tuple[str, str]]
    #: the store's sweep.toml is another file whose stored runs this one's include: it is
    #: kept as ``history`` and this file becomes sweep.toml (None: no change of file)
    history: Path | None = None


def plan_sweep(sweep: Sweep, store: str | Path | Store) -> Plan:
    """What running ``sweep`` into ``store`` would do, read-only: the one plan that both
    :func:`run_sweep` and ``rlbasics sweep --dry-run`` follow. A RuntimeError if the store
    belongs to another sweep file (:func:`~baselines.sweep.store._check_same_sweep`), an
    OSError if it cannot be read."""
    store_ = store if isinstance(store, Store) else Store(store)
    rows, skipped = store_.scan()
    history = _check_same_sweep(store_, sweep, set(rows))
    done = {run_id for run_id, row in rows.items() if row["status"] == "ok"}
    return Plan(
        store=store_.root,
        todo=[run for run in sweep.runs if run.run_id not in done],
        move=[(name, why) for name, why in skipped if store_.movable(name)],
        ignored=[(name, why) for name, why in skipped if not store_.movable(name)],
        history=history,
    )

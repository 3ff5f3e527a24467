"""The store: one sweep's directory on disk (its layout: :mod:`baselines.sweep`).

What a row holds (:func:`_header`, :func:`_failed`) and what a valid row is
(:meth:`Store.problem`) are said here, once; :class:`Store` writes rows whole or not at all,
reads them back (:meth:`Store.scan`, :func:`load_results`), moves the files that are no valid
row into ``quarantine/`` and keeps one sweep at a time out of the store (:meth:`Store.lock`).
The store belongs to one sweep file, its ``sweep.toml`` (:func:`_check_same_sweep`,
:func:`_write_sweep_file`).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
from collections.abc import Iterator, Mapping
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from baselines.files import write_text
from baselines.sweep.spec import RunConfig, Sweep, _canonical, _is_int

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: The metrics of an ok row that may be infinite or NaN: the value errors of a learner whose
#: estimates diverged (``compare`` writes them so; the report counts an infinite one and
#: trims it). Every other metric of ``compare --json`` is finite or null (not applicable),
#: so a NaN or infinite score is no row of this code's: the report would count the run and
#: drop its score.
DIVERGING = frozenset({"value_error_max", "value_error_mean"})


# ---------------------------------------------------------------------------- rows
def _header(cfg: RunConfig) -> dict[str, Any]:
    """What every row of ``cfg`` starts with."""
    return {
        "run_id": cfg.run_id,
        "variant": cfg.variant,
        "plan_id": cfg.plan_id,
        "config": cfg.to_dict(),
    }


def _failed(cfg: RunConfig, error: str, trace: str = "") -> dict[str, Any]:
    """A failed row's fields; the config's keys at the top level too, so that a table of
    rows has env_id, algo and seed in every row."""
    return {
        **_header(cfg),
        "status": "failed",
        "error": error,
        "traceback": trace,
        "env_id": cfg.env_id,
        "algo": cfg.algo,
        "seed": cfg.seed,
        "timesteps": cfg.plan.get("budget", cfg.timesteps),  # as an ok row's: the budget
    }


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


# ---------------------------------------------------------------------------- the store
class Store:
    """One sweep's directory: ``results/<run_id>.json`` per run (see :mod:`baselines.sweep`).

    Rows are written by the process that runs the sweep (never by workers, which may be on
    other machines): to a temporary file, flushed to disk, then renamed, so a row is either
    whole or absent. Every other entry of ``results/`` (:meth:`problem` says why) is left
    out of :meth:`rows` and named by :meth:`scan`; the :meth:`movable` ones (``*.json``
    files, ``.*.tmp`` temporaries) are moved into ``quarantine/`` by :meth:`quarantine`,
    which the sweep calls before it runs: their runs are redone.
    """

    #: Keys and types of every row (ok and failed); ``env_id``, ``algo`` and ``seed`` equal
    #: the config's.
    ROW_KEYS: Mapping[str, type | tuple[type, ...]] = {
        "run_id": str,
        "status": str,
        "variant": str,
        "config": dict,
        "env_id": str,
        "algo": str,
        "seed": int,
    }
    STATUSES = ("ok", "failed")

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.results = self.root / "results"
        self.quarantined = self.root / "quarantine"

    @staticmethod
    def problem(name: str, row: Any) -> str | None:
        """Why ``row`` (parsed from ``results/<name>``) is not a valid row of a store, or
        None if it is. A valid row is a JSON object with :attr:`ROW_KEYS` of their types;
        ``status`` "ok" or "failed"; ``config`` a :class:`RunConfig`'s whose digest is
        ``run_id`` (a row of this code's runs, not edited) and whose env, algo, seed and
        variant (and plan_id, if the row has one) are the row's; in the file
        ``<run_id>.json``. An "ok" row has every key of ``compare --json``
        (:data:`~baselines.compare.REQUIRED_KEYS`, the metrics numbers or null, finite but
        for the value errors: :data:`DIVERGING`), a positive integer ``timesteps``, and
        where present ``steps_to_optimal`` (a number or null), ``return_optimal`` (a finite
        number or null) and ``curve`` (a list of evaluations, each with an integer
        ``timesteps``, its score a finite number or null, its value error a number or
        null): what the report reads. A "failed" row has a string ``error``."""
        why = _shape_problem(row) or _identity_problem(name, row)
        if why is not None:
            return why
        if row["status"] == "failed":
            return None if isinstance(row["error"], str) else "error must be a string"
        return _metrics_problem(row) or _curve_problem(row.get("curve", []))

    def scan(self) -> tuple[dict[str, dict[str, Any]], list[tuple[str, str]]]:
        """``(rows, skipped)``: the valid rows by run id, in run-id order, and ``(file
        name, why)`` for every other entry of ``results/`` (a temporary a killed sweep
        left, unreadable or non-UTF-8 bytes, not JSON, not a valid row: :meth:`problem`;
        a copy of a row under another name is reported as a copy)."""
        rows: dict[str, dict[str, Any]] = {}
        skipped: list[tuple[str, str]] = []
        if not self.results.is_dir():
            return rows, skipped
        copies: list[tuple[str, Any]] = []
        for path in sorted(self.results.iterdir()):
            row, why = self._read(path)
            if why is None:
                rows[row["run_id"]] = row
            elif why.startswith("holds run "):  # a copy under another name: judged below
                copies.append((path.name, row))
            else:
                skipped.append((path.name, why))
        skipped += [(name, _copy_problem(rows, row)) for name, row in copies]
        return dict(sorted(rows.items())), sorted(skipped)

    def _read(self, path: Path) -> tuple[Any, str | None]:
        """An entry of ``results/``, parsed, and why it is no valid row (None if it is)."""
        name = path.name
        if name.startswith(".") and name.endswith(".tmp"):
            return None, "a temporary file of a write that did not finish"
        if not self.movable(name) or not path.is_file():
            kind = "a directory" if path.is_dir() else "not a row file"
            return None, f"{kind}, ignored (rows are files <run_id>.json)"
        try:
            data = path.read_bytes()
            row = json.loads(data.decode("utf-8"))
        except OSError as exc:
            return None, f"cannot read it: {exc.strerror}"
        except UnicodeDecodeError as exc:
            return None, (f"not UTF-8 text (byte 0x{data[exc.start]:02x} at "
                          f"position {exc.start})")  # fmt: skip
        except json.JSONDecodeError as exc:
            return None, "empty" if not data.strip() else f"not JSON ({exc})"
        return row, self.problem(name, row)

    def existing(self) -> Store:
        """This store, if it is one (it has ``results/``), else a FileNotFoundError."""
        if not self.results.is_dir():
            raise FileNotFoundError(f"{self.root} is not a sweep store (it has no results/ folder)")
        return self

    def rows(self) -> list[dict[str, Any]]:
        """Every valid row (:meth:`problem`), in run-id order; other files are left out
        (:meth:`scan` names them)."""
        return list(self.scan()[0].values())

    def finished(self) -> set[str]:
        """Run ids with a valid "ok" row."""
        return {r["run_id"] for r in self.rows() if r["status"] == "ok"}

    def movable(self, name: str) -> bool:
        """Whether an entry of ``results/`` named ``name`` is the sweep's to move into
        quarantine when it is no valid row: a file named ``*.json`` or a temporary of the
        sweep's own writes (``.*.tmp``). Anything else (``.DS_Store``, ``notes.txt``, a
        folder) is not a row file: the report names it as ignored and nothing moves it."""
        path = self.results / name
        named = name.endswith(".json") or (name.startswith(".") and name.endswith(".tmp"))
        return named and path.is_file()

    def quarantine(self, entries: list[tuple[str, str]] | None = None) -> list[tuple[str, str]]:
        """Move ``entries`` (``(file name, why)``; default: every :meth:`movable` file of
        ``results/`` that is not a valid row) into ``quarantine/`` (a name already there
        gets a ``.1``, ``.2``... suffix; nothing is deleted), note why in
        ``quarantine/README.txt``, and return them. Call it with the store locked: a
        temporary is then a killed sweep's, not a live write."""
        if entries is None:
            entries = [(n, why) for n, why in self.scan()[1] if self.movable(n)]
        skipped = list(entries)
        if not skipped:
            return []
        self.quarantined.mkdir(parents=True, exist_ok=True)
        notes = []
        for name, why in skipped:
            target = self.quarantined / name
            k = 0
            while target.exists():
                k += 1
                target = self.quarantined / f"{name}.{k}"
            os.replace(self.results / name, target)
            notes.append(f"{_now()}  results/{name} -> quarantine/{target.name}: {why}\n")
        with open(self.quarantined / "README.txt", "a") as handle:
            handle.writelines(notes)
        return skipped

    def write(self, row: dict[str, Any]) -> Path:
        """Store ``row`` atomically as ``results/<run_id>.json`` (replacing a failed one).
        A failed write (a full disk) leaves no file and raises OSError saying what to do."""
        self.results.mkdir(parents=True, exist_ok=True)
        path = self.results / f"{row['run_id']}.json"
        text = json.dumps(row, allow_nan=True) + "\n"  # one line: the C encoder (10x indent=1)
        try:
            _write_durably(path, text)
        except OSError as exc:
            raise OSError(
                exc.errno,
                f"cannot store the row of {row['run_id']} in {self.results}: "
                f"{exc.strerror or exc}; the sweep stopped; the rows stored before are "
                "intact: make room and run the same command again to do the rest",
            ) from exc
        return path

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the store for one sweep at a time (another one gets a clear error)."""
        import fcntl

        self.root.mkdir(parents=True, exist_ok=True)
        with open(self.root / ".lock", "w") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise RuntimeError(
                    f"another sweep is writing into {self.root} right now; wait for it or "
                    "use another --out"
                ) from None
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)


# ---------------------------------------------------------------------------- valid rows
def _shape_problem(row: Any) -> str | None:
    """What :meth:`Store.problem` asks first: an object with every key, each of its type,
    and a known status."""
    from baselines.comparison import REQUIRED_KEYS

    if not isinstance(row, dict):
        return f"not a row: a JSON {_json_type(row)}, not an object"
    missing = [k for k in Store.ROW_KEYS if k not in row]
    if row.get("status") == "ok":
        missing += [k for k in REQUIRED_KEYS if k not in row and k not in missing]
    elif row.get("status") == "failed" and "error" not in row:
        missing.append("error")
    if missing:
        return f"missing keys: {', '.join(missing)}"
    for key, kind in Store.ROW_KEYS.items():
        if not isinstance(row[key], kind) or isinstance(row[key], bool):
            return f"{key} must be a JSON {_json_type(kind())}, got {row[key]!r}"
    if row["status"] not in Store.STATUSES:
        return f"status must be 'ok' or 'failed', got {row['status']!r}"
    return None


def _identity_problem(name: str, row: dict[str, Any]) -> str | None:
    """Whether the row is its config's (the run id its digest; env, algo, seed, variant and
    plan_id its own), in its file: a row this code wrote, not edited."""
    try:
        cfg = RunConfig(**row["config"])
        run_id = cfg.run_id
    except (TypeError, ValueError) as exc:
        return f"config is not a run's config ({exc})"
    if row["run_id"] != run_id:
        return (
            f"run_id {row['run_id']!r} is not its config's ({run_id}): not a run this "
            "code wrote, or edited"
        )
    for key in ("env_id", "algo", "seed", "variant"):  # what the report groups by
        if row[key] != getattr(cfg, key):
            return f"{key} {row[key]!r} is not its config's ({getattr(cfg, key)!r})"
    if "plan_id" in row and row["plan_id"] != cfg.plan_id:
        return f"plan_id {row['plan_id']!r} is not its config's ({cfg.plan_id!r})"
    if name != f"{run_id}.json":
        return f"holds run {run_id}, whose file is {run_id}.json"
    return None


def _metrics_problem(row: dict[str, Any]) -> str | None:
    """An ok row's numbers as the report reads them: the metrics (finite but for
    :data:`DIVERGING`), the budget, the steps to the optimum."""
    from baselines.comparison import REQUIRED_KEYS

    metrics = [k for k in REQUIRED_KEYS if k not in ("env_id", "algo", "seed", "timesteps")]
    for key in [*metrics, "return_optimal"]:
        if key in row and not _number_or_null(row[key]):
            return f"{key} must be a number or null, got {row[key]!r}"
        if key in row and key not in DIVERGING and not _finite_or_null(row[key]):
            return f"{key} must be a finite number or null (compare's is), got {row[key]!r}"
    if not _is_int(row["timesteps"]) or row["timesteps"] < 1:
        return f"timesteps must be a positive integer, got {row['timesteps']!r}"
    if "steps_to_optimal" in row and not _number_or_null(row["steps_to_optimal"]):
        return f"steps_to_optimal must be a number or null, got {row['steps_to_optimal']!r}"
    return None


def _curve_problem(curve: Any) -> str | None:
    """An ok row's learning curve as the report reads it."""
    if not isinstance(curve, list):
        return f"curve must be a list of evaluations, got {_json_type(curve)}"
    for point in curve:
        if not (isinstance(point, dict) and _is_int(point.get("timesteps"))):
            return f"curve: an evaluation without an integer timesteps: {point!r:.80}"
        for key in ("normalized_score", "value_error_max"):
            if key in point and not _number_or_null(point[key]):
                return f"curve: {key} must be a number or null, got {point[key]!r:.80}"
            if key not in DIVERGING and key in point and not _finite_or_null(point[key]):
                return f"curve: {key} must be a finite number or null, got {point[key]!r:.80}"
    return None


def _copy_problem(rows: dict[str, dict[str, Any]], row: dict[str, Any]) -> str:
    """Why a valid row under another name than its run id's is skipped, given the valid
    rows ``rows`` of their own names."""
    run_id = row["run_id"]
    if run_id not in rows:
        return f"holds run {run_id} under another name ({run_id}.json is missing or bad)"
    if _canonical(rows[run_id]) == _canonical(row):
        return f"a copy of {run_id}.json (counted once, as {run_id}.json)"
    return (
        f"holds run {run_id}, like {run_id}.json, but differs from it: only "
        f"{run_id}.json, the file the sweep wrote, is counted"
    )


def _json_type(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "boolean"
    kinds = {dict: "object", list: "list", str: "string", int: "integer", float: "number"}
    return kinds.get(type(value), type(value).__name__)


def _number_or_null(value: Any) -> bool:
    return value is None or (isinstance(value, (int, float)) and not isinstance(value, bool))


def _finite_or_null(value: Any) -> bool:
    return value is None or math.isfinite(value)


# ---------------------------------------------------------------------------- files
def _write_durably(path: Path, text: str) -> None:
    """The store's one way to write a file (a row, ``sweep.toml``): whole or absent, flushed
    to disk; a killed write leaves a ``.*.tmp`` temporary, which the store recognises."""
    write_text(path, text, temp_suffix=".tmp")


def _check_same_sweep(store: Store, sweep: Sweep, stored: set[str]) -> Path | None:
    """Refuse to run ``sweep`` into a store that holds runs it does not name (``stored``,
    the run ids of its valid rows) under another sweep file: the report would pool them.
    The same file (the same TOML data) resumes (None); another file that names every
    stored run (``seeds = 5`` edited to ``seeds = 10``) returns where the old sweep.toml
    is to be kept: ``sweep.1.toml``, ``sweep.2.toml``..., the first free name."""
    path = store.root / "sweep.toml"
    try:
        old = path.read_bytes()
    except (FileNotFoundError, NotADirectoryError):  # no store yet (the lock makes it)
        return None
    except OSError as exc:
        raise OSError(
            exc.errno, f"cannot read the store's sweep file {path} (--out): {exc.strerror}"
        ) from None
    try:
        same = tomllib.loads(old.decode("utf-8-sig")) == tomllib.loads(sweep.text)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        same = old == sweep.text.encode()
    if same:
        return None
    dropped = sorted(stored - {run.run_id for run in sweep.runs})
    if dropped:
        raise RuntimeError(
            f"{store.root} is the store of another sweep file: its sweep.toml differs from "
            f"{sweep.source}, which does not name {len(dropped)} of its stored runs (e.g. "
            f"{dropped[0]}; the report would pool the runs of both). Give this file its "
            f"own store with --out DIR; or, to add its runs to this store on purpose (runs "
            f"both files name are reused), first rename {path} (e.g. to sweep.old.toml)"
        )
    k = 1
    while (store.root / f"sweep.{k}.toml").exists():
        k += 1
    return store.root / f"sweep.{k}.toml"


def _write_sweep_file(store: Store, sweep: Sweep, history: Path | None) -> None:
    """Make ``sweep``'s text the store's sweep.toml, the old one kept as ``history`` (never
    deleted; None: the same file); a failed write (a full disk) is an OSError saying what
    failed."""
    path = store.root / "sweep.toml"
    try:
        if history is not None:
            os.replace(path, history)
        _write_durably(path, sweep.text)
    except OSError as exc:
        raise OSError(
            exc.errno,
            f"cannot write the store's sweep file {path}: {exc.strerror or exc}; no run has "
            "started: make room and run the same command again",
        ) from exc


# ---------------------------------------------------------------------------- reading
def load_results(store: str | Path) -> Any:
    """The store's rows as a pandas DataFrame, one row per run: ``run_id``, ``status``,
    ``env_id``, ``algo``, ``seed``, ``variant``, every metric of ``compare --json`` as a
    column, ``curve`` (a list of dicts) and ``config``/``hyperparams`` (dicts). Only valid
    rows (:meth:`Store.problem`); :meth:`Store.scan` names the files left out."""
    return rows_frame(Store(store).existing().rows())


def rows_frame(rows: list[dict[str, Any]]) -> Any:
    """Rows (:meth:`Store.rows`) as :func:`load_results`' DataFrame."""
    import pandas as pd

    first = ["run_id", "status", "env_id", "algo", "seed", "variant", "plan_id"]
    frame = pd.DataFrame(rows)
    if frame.empty:
        return pd.DataFrame(columns=first)
    return frame.reindex(columns=first + [c for c in frame.columns if c not in first])

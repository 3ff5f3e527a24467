"""Sweeps: many :func:`~baselines.compare.compare` runs, on this machine's cores or a Ray
cluster, into a store that a rerun resumes.

    rlbasics sweep sweep.toml                      # a process per core (the default)
    rlbasics sweep sweep.toml --backend ray --address ray://head:10001
    rlbasics report runs/my-sweep                  # see baselines.report

The sweep file (TOML) names envs × algos × seeds, and optionally budgets and hyperparameter
overrides; a list of budgets or of values of one hyperparameter is swept too::

    name = "tabular"                    # the store: runs/tabular (default: the file's stem)
    seeds = 10                          # seeds 0..9, or a list such as [0, 1, 7]

    [[grid]]                            # one product of runs; a file may have several
    envs = ["RLBasics/GridWorld-v0", "RLBasics/RobotRoom-v0"]
    algos = ["q-learning", "sarsa"]
    timesteps = 20000                   # or a list: one run per budget

    [grid.hyperparams.q-learning]       # overrides of the shipped entry, per algo
    alpha = [0.1, 0.5]                  # a list: one run per value ([[64, 64]]: one list)

Keys at the top level (other than ``name`` and ``grid``) are defaults for every ``[[grid]]``;
a file without ``[[grid]]`` is one product of its top-level keys. Every env, algo and
hyperparameter name, and every (env, algo) pair, is checked (:func:`~baselines.compare.
plan_run`) before any run starts; an error names the file's line and the valid values.

The store, one directory per sweep::

    sweep.toml                the sweep file the store belongs to (sweep.1.toml...: earlier ones)
    results/<run_id>.json     one row per run, written atomically when the run ends
    quarantine/               *.json files of results/ that were no valid row (moved, never
                              deleted); other entries of results/ are ignored and left there
    report/                   what ``rlbasics report`` writes

A row holds every key of ``compare --json`` (the learning curve included), ``config`` (what
the sweep file asked for), ``status`` ("ok" or "failed"; a failed row has ``error`` and
``traceback``), ``run_id``, ``variant``, the host and the times. A run's id is a digest of
its config, so a rerun of the same file skips the finished runs and redoes the missing and
failed ones; :func:`load_results` reads the store into one pandas DataFrame. What a valid
row is, is said once, in :meth:`Store.problem`: the report skips (and names) every other
file, and the next sweep moves it (if it is a ``*.json`` file) into ``quarantine/`` and redoes
its run. A store belongs to one sweep file: the same one resumes, an edited one that names
every stored run replaces it (the old one kept), another one is refused (see
:func:`run_sweep`). ``--dry-run`` prints :func:`plan_sweep`, the plan the sweep follows.

Sizes are checked before memory is spent: a sweep file may name at most :data:`MAX_RUNS`
runs (counted from the grid's sizes before any list is built; ``RLBASICS_MAX_RUNS`` raises
it).
"""

from __future__ import annotations

import codecs
import contextlib
import dataclasses
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import re
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, NoReturn

import rl_envs
from baselines.files import write_text
from rl_envs.checks import SEED_MAX, check_int, check_seed

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Keys of a ``[[grid]]`` table (and defaults at the top level).
GRID_KEYS = ("envs", "algos", "seeds", "timesteps", "eval_freq", "tasks", "hyperparams")
#: Keys only the top level has.
TOP_KEYS = ("name", "grid")
#: Where ``rlbasics sweep`` puts a sweep's store unless told: ``runs/<name>``.
DEFAULT_ROOT = Path("runs")
BACKENDS = ("local", "ray")
#: The most runs one sweep file may name (counted before any list of runs is built); the
#: environment variable ``RLBASICS_MAX_RUNS`` replaces it. A row is about 10-50 kB (its
#: learning curve), so 10^5 runs are a few GB of store and hours to days of cores.
MAX_RUNS = 100_000


class SweepError(ValueError):
    """A sweep file that cannot run; the message starts with ``file:line:``."""


# ---------------------------------------------------------------------------- runs
@dataclass(frozen=True)
class RunConfig:
    """One ``compare`` call of a sweep. ``hyperparams`` are overrides of the shipped entry;
    None budgets and frequencies mean compare's defaults. ``plan`` is what those resolve to
    (:func:`resolve`: the whole entry, budget, eval_freq, tasks); it is part of the run's id,
    so a changed shipped hyperparameter file or default makes new runs, not stale skips."""

    env_id: str
    algo: str
    seed: int
    timesteps: int | None = None
    eval_freq: int | None = None
    tasks: int | None = None
    hyperparams: Mapping[str, Any] = field(default_factory=dict)
    plan: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "env_id": self.env_id,
            "algo": self.algo,
            "seed": self.seed,
            "timesteps": self.timesteps,
            "eval_freq": self.eval_freq,
            "tasks": self.tasks,
            "hyperparams": dict(sorted(self.hyperparams.items())),
            "plan": dict(self.plan),
        }

    @property
    def run_id(self) -> str:
        """``<env>.<algo>.seed<k>.<digest>``: readable, and equal for equal configs."""
        digest = hashlib.sha256(_canonical(self.to_dict()).encode()).hexdigest()[:10]
        env = self.env_id.rsplit("/", 1)[-1]
        return f"{env}.{self.algo}.seed{self.seed}.{digest}"

    @property
    def plan_id(self) -> str:
        """A digest of :attr:`plan`: runs of one variant with different plans (the shipped
        file changed between sweeps) are told apart by the report."""
        return hashlib.sha256(_canonical(dict(self.plan)).encode()).hexdigest()[:8]

    @property
    def variant(self) -> str:
        """What sets this run apart from its env, algo and seed (``default`` if nothing):
        the report's runs of one env, algo and variant differ only in the seed."""
        parts = [
            f"{k}={v}"
            for k, v in (("timesteps", self.timesteps), ("eval_freq", self.eval_freq),
                         ("tasks", self.tasks))
            if v is not None
        ]  # fmt: skip
        parts += [f"{k}={_canonical(v)}" for k, v in sorted(self.hyperparams.items())]
        return ", ".join(parts) or "default"


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


def resolve(cfg: RunConfig) -> dict[str, Any]:
    """What ``compare`` will run for ``cfg`` (via :func:`~baselines.compare.plan_run`):
    ``entry`` (the hyperparameters after overrides), ``budget``, ``eval_freq``, ``tasks``,
    and ``judge``, the version of the judging rules (:data:`~baselines.truth.JUDGE`), so that a
    store's rows judged by older rules are never reused as finished runs.
    Raises what plan_run raises."""
    from baselines.compare import plan_run
    from baselines.truth import JUDGE

    plan = plan_run(
        cfg.env_id,
        algo=cfg.algo,
        timesteps=cfg.timesteps,
        hyperparams=dict(cfg.hyperparams),
        eval_freq=cfg.eval_freq,
        tasks=cfg.tasks,
    )
    entry = json.loads(json.dumps(plan.entry, default=str))  # YAML's odd types as text
    return {"entry": entry, "budget": plan.budget, "eval_freq": plan.eval_freq,
            "tasks": plan.tasks, "judge": JUDGE}  # fmt: skip


@dataclass(frozen=True)
class Sweep:
    """A checked sweep file: its name, its text and its runs in file order."""

    name: str
    text: str
    runs: tuple[RunConfig, ...]
    source: str = "<sweep>"


# ---------------------------------------------------------------------------- the file
def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file (see the module docstring); a UTF-8 byte-order mark at
    its start is dropped."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SweepError(f"{path}: cannot read the sweep file: {exc.strerror}") from None
    bom = len(codecs.BOM_UTF8) if data.startswith(codecs.BOM_UTF8) else 0  # some editors'
    try:
        text = data[bom:].decode("utf-8")  # the byte-order mark dropped
    except UnicodeDecodeError as exc:
        start = exc.start + bom
        line = data[:start].count(b"\n") + 1
        raise SweepError(
            f"{path}:{line}: not UTF-8 text (TOML files are UTF-8): byte "
            f"0x{data[start]:02x} at position {start}"
        ) from None
    return parse_sweep(text, name=path.stem, source=str(path))


def parse_sweep(text: str, *, name: str = "sweep", source: str = "<sweep>") -> Sweep:
    """Check a sweep file's text and expand it into runs; :class:`SweepError` otherwise."""
    lines = _Lines(text, source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        line = re.search(r"line (\d+)", str(exc))
        raise SweepError(f"{source}:{line.group(1) if line else 1}: not TOML: {exc}") from None
    _known_keys(data, (*TOP_KEYS, *GRID_KEYS), lines, None, "the top level")
    name = data.get("name", name)
    if not isinstance(name, str) or not re.fullmatch(r"[\w.-]+", name) or name in (".", ".."):
        lines.fail(None, ("name",), f"name must be a folder name ([A-Za-z0-9_.-]), got {name!r}")
    groups = data.get("grid", [{}])
    if not isinstance(groups, list) or not all(isinstance(g, dict) for g in groups):
        lines.fail(None, ("grid",), "grid must be an array of tables: write [[grid]]")
    defaults = {k: v for k, v in data.items() if k in GRID_KEYS}
    runs: dict[str, RunConfig] = {}  # by run id: a run two grids name is run once
    named = [0]  # runs the grids name so far, counted before they are built
    for index, group in enumerate(groups):
        where = index if "grid" in data else None
        _known_keys(group, GRID_KEYS, lines, where, f"[[grid]] number {index + 1}")
        for run in _expand(defaults, group, lines, where, named):
            runs.setdefault(run.run_id, run)
    if not runs:
        lines.fail(None, (), "the sweep has no runs")
    used = {run.algo for run in runs.values()}
    for algo in (defaults.get("hyperparams") or {}).keys() - used:
        lines.fail(None, ("hyperparams", algo), f"hyperparams for {algo}, which no grid runs")
    return Sweep(name=name, text=text, runs=tuple(runs.values()), source=source)


def _known_keys(
    table: dict[str, Any], keys: Sequence[str], lines: _Lines, where: int | None, what: str
) -> None:
    for key in table:
        if key not in keys:
            lines.fail(where, (key,), f"unknown key {key!r} in {what}; valid: {', '.join(keys)}")


def max_runs() -> int:
    """:data:`MAX_RUNS`, or the environment variable ``RLBASICS_MAX_RUNS`` if set (a
    :class:`SweepError` if it is no positive integer)."""
    text = os.environ.get("RLBASICS_MAX_RUNS")
    if text is None:
        return MAX_RUNS
    try:
        return check_int("RLBASICS_MAX_RUNS", int(text), low=1)
    except ValueError:
        raise SweepError(
            f"the environment variable RLBASICS_MAX_RUNS must be a positive integer (the most "
            f"runs of one sweep file), got {text!r}"
        ) from None


def _expand(
    defaults: dict[str, Any],
    group: dict[str, Any],
    lines: _Lines,
    where: int | None,
    named: list[int],
) -> Iterator[RunConfig]:
    """The runs of one ``[[grid]]``: its keys over the top-level defaults. ``named[0]``
    counts the runs of the grids so far; above :func:`max_runs` the file is refused before
    this grid's runs are built."""
    from baselines.compare import ALGOS, hyperparameter_names

    def get(key: str) -> tuple[Any, int | None]:
        if key in group:
            return group[key], where
        return defaults.get(key), None

    def names(key: str, valid: Sequence[str], what: str) -> tuple[list[str], int | None]:
        value, at = get(key)
        if value is None:
            lines.fail(where, (key,), f"{key} is missing: a list of {what}s")
        items = [value] if isinstance(value, str) else value
        if not isinstance(items, list) or not items:
            lines.fail(at, (key,), f"{key} must be a non-empty list of {what}s, got {value!r}")
        for item in items:
            if item not in valid:
                lines.fail(
                    at, (key,), f"unknown {what} {item!r} in {key}; valid: {', '.join(valid)}",
                    value=item,
                )  # fmt: skip
        return list(dict.fromkeys(items)), at

    envs, envs_at = names("envs", rl_envs.ENV_IDS, "env")
    algos, algos_at = names("algos", ALGOS, "algo")
    seeds_value, seeds_at = get("seeds")
    if seeds_value is None:
        lines.fail(where, ("seeds",), "seeds is missing: a count (seeds 0..n-1) or a list")
    if isinstance(seeds_value, list) and seeds_value:
        for seed in seeds_value:  # rl_envs.checks: the CLI's --seed check
            try:
                check_seed("seeds", seed)
            except ValueError as exc:
                lines.fail(seeds_at, ("seeds",), str(exc), value=seed)
        n_seeds = len(set(seeds_value))
    else:
        try:
            n_seeds = check_int("seeds", seeds_value, low=1, high=SEED_MAX + 1)
        except ValueError:
            lines.fail(
                seeds_at, ("seeds",), f"seeds must be a count in 1..{SEED_MAX + 1} (seeds "
                f"0..n-1) or a non-empty list of seeds in 0..{SEED_MAX}, got {seeds_value!r}",
            )  # fmt: skip
    budgets = [
        _checked(get("timesteps"), "timesteps", lines, v)
        for v in _swept(get("timesteps"), listable=True)
    ]
    eval_freq = _checked(get("eval_freq"), "eval_freq", lines, _swept(get("eval_freq"))[0])
    tasks = _checked(get("tasks"), "tasks", lines, _swept(get("tasks"))[0])
    overrides = _hyperparams(defaults, group, where, lines, ALGOS)
    for algo in group.get("hyperparams") or {}:
        if algo not in algos:  # settings that would silently do nothing
            lines.fail(
                where, ("hyperparams", algo),
                f"hyperparams for {algo}, which this grid does not run (algos: "
                f"{', '.join(algos)})",
            )  # fmt: skip

    # the size, from the grid's lengths (a list's repeats counted: at most this many runs)
    variants = sum(
        len(budgets) * math.prod(
            len(v) if isinstance(v, list) else 1 for v in overrides.get(algo, ({}, {}))[0].values()
        )
        for algo in algos
    )  # fmt: skip
    named[0] += len(envs) * variants * n_seeds
    limit = max_runs()
    if named[0] > limit:
        # the line of this grid's longest list (seeds, envs, budgets, algos or one
        # hyperparameter's values); the grid's own line if it has no list longer than 1
        lists = [(n_seeds, seeds_at, ("seeds",)), (len(envs), envs_at, ("envs",)),
                 (len(budgets), get("timesteps")[1], ("timesteps",)),
                 (len(algos), algos_at, ("algos",))]  # fmt: skip
        for algo, (params, where_set) in overrides.items():
            lists += [
                (len(v), where_set[k], ("hyperparams", algo, k))
                for k, v in params.items()
                if isinstance(v, list) and algo in algos
            ]
        size, at, path = max(lists, key=lambda item: item[0])
        if size < 2:
            at, path = where, ()
        lines.fail(
            at, path,
            f"the sweep names {named[0]:,} runs (envs x algos x budgets x hyperparameter "
            f"values x seeds), more than MAX_RUNS = {limit:,} per sweep file: split it into "
            "several sweep files, each with its own store (--out), or raise the limit with "
            "the environment variable RLBASICS_MAX_RUNS",
        )  # fmt: skip
    seeds = list(dict.fromkeys(seeds_value)) if isinstance(seeds_value, list) else range(n_seeds)

    for algo in algos:
        params, where_set = overrides.get(algo, ({}, {}))
        valid = hyperparameter_names(algo) - {"n_timesteps"}
        for key in params:
            if key == "n_timesteps":
                lines.fail(
                    where_set[key], ("hyperparams", algo, key), "set the budget with timesteps"
                )
            if key not in valid:
                lines.fail(
                    where_set[key], ("hyperparams", algo, key),
                    f"{algo} has no hyperparameter {key!r}; valid: {', '.join(sorted(valid))}",
                )  # fmt: skip
        for key, value in params.items():
            try:
                _canonical(value)
            except (TypeError, ValueError):  # TOML dates and times: no learner takes them
                lines.fail(
                    where_set[key], ("hyperparams", algo, key),
                    f"hyperparams.{algo}.{key} must be a number, string, boolean or list, got "
                    f"{value!r}",
                )  # fmt: skip
        axes = [
            [(key, v) for v in (value if isinstance(value, list) else [value])]
            for key, value in sorted(params.items())
        ]
        for env_id, budget, combo in itertools.product(envs, budgets, itertools.product(*axes)):
            params = dict(combo)
            cfg = RunConfig(env_id, algo, 0, budget, eval_freq, tasks, params)
            try:  # everything compare checks, before any run starts
                plan = resolve(cfg)
            except (ValueError, TypeError) as exc:
                key = str(exc).split(" ", 1)[0]  # plan_run's messages start with the argument
                if key in ("timesteps", "eval_freq", "tasks") and get(key)[0] is not None:
                    lines.fail(get(key)[1], (key,), f"{env_id} with {algo}: {exc}")
                if key in params:
                    path, value = ("hyperparams", algo, key), params[key]
                    lines.fail(where_set[key], path, f"{env_id} with {algo}: {exc}", value=value)
                if params:  # about a setting's partner the file left out: the algo's table
                    at = where_set[next(iter(params))]
                    lines.fail(at, ("hyperparams", algo), f"{env_id} with {algo}: {exc}")
                lines.fail(algos_at, ("algos",), f"{env_id} with {algo}: {exc}", value=algo)
            for seed in seeds:
                yield dataclasses.replace(cfg, seed=seed, plan=plan)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _checked(found: tuple[Any, int | None], key: str, lines: _Lines, value: Any) -> Any:
    """``value`` (one of ``key``'s values; None: unset) through the CLI's check, a positive
    integer (``1e3`` is refused: it would name another run than ``1000``), or the file's
    error at its line."""
    if value is None:
        return None
    try:
        return check_int(key, value, low=1)
    except ValueError as exc:
        lines.fail(found[1], (key,), str(exc), value=value if isinstance(value, int) else None)


def _swept(found: tuple[Any, int | None], listable: bool = False) -> list[Any]:
    """A setting's values: ``[None]`` if unset, a list's items (repeats once) if it may be
    swept, else the value alone. ``plan_run`` checks them, with the setting's line."""
    value = found[0]
    items = value if listable and isinstance(value, list) and value else [value]
    return list({_canonical(v): v for v in items}.values())


def _hyperparams(
    defaults: dict[str, Any],
    group: dict[str, Any],
    where: int | None,
    lines: _Lines,
    algos: Sequence[str],
) -> dict[str, tuple[dict[str, Any], dict[str, int | None]]]:
    """Per algo: the overrides (the group's keys over the top level's) and, per key, where
    it was set (the grid's index, or None for the top level)."""
    out: dict[str, tuple[dict[str, Any], dict[str, int | None]]] = {}
    for table, at in ((defaults.get("hyperparams"), None), (group.get("hyperparams"), where)):
        if table is None:
            continue
        if not isinstance(table, dict):
            lines.fail(at, ("hyperparams",), "hyperparams must be a table of algo tables")
        for algo, params in table.items():
            if algo not in algos:
                lines.fail(
                    at, ("hyperparams", algo),
                    f"unknown algo {algo!r} in hyperparams; valid: {', '.join(algos)}",
                )  # fmt: skip
            if not isinstance(params, dict):
                lines.fail(
                    at, ("hyperparams", algo), f"hyperparams.{algo} must be a table of values"
                )
            merged, where_set = out.get(algo, ({}, {}))
            out[algo] = ({**merged, **params}, {**where_set, **dict.fromkeys(params, at)})
    return out


def _bracket_balance(line: str) -> int:
    """Opening minus closing brackets and braces on a TOML line, outside strings and
    comments."""
    balance, quote, i = 0, "", 0
    while i < len(line):
        ch = line[i]
        if quote:
            if ch == "\\" and quote == '"':
                i += 1  # an escaped character in a basic string
            elif ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            break
        elif ch in "[{":
            balance += 1
        elif ch in "]}":
            balance -= 1
        i += 1
    return balance


class _Lines:
    """Finds the line of a key in a TOML text, for error messages (tomllib keeps none)."""

    _HEADER = re.compile(r"^\s*\[(\[?)\s*([^\[\]]+?)\s*\]\]?\s*(#.*)?$")

    def __init__(self, text: str, source: str) -> None:
        self.lines = text.splitlines()
        self.source = source
        # (line index, dotted table name, is an array of tables); a line inside a list that
        # spans lines ("  [0.1, 0.2],") is no header
        self.headers = []
        depth = 0
        for i, line in enumerate(self.lines):
            m = self._HEADER.match(line) if depth == 0 else None
            if m:
                name = re.sub(r"\s*\.\s*", ".", m.group(2)).replace('"', "").replace("'", "")
                self.headers.append((i, name, bool(m.group(1))))
            else:
                depth = max(0, depth + _bracket_balance(line))

    def _span(self, where: int | None) -> list[int]:
        """Line indices of the top level (``where`` None) or of the where-th ``[[grid]]``
        with its sub-tables."""
        bounds = [*self.headers, (len(self.lines), "", False)]
        owned: list[int] = []
        if where is None:
            owned += range(bounds[0][0])
        grid = -1
        for (start, name, array), (end, _, _) in itertools.pairwise(bounds):
            if name == "grid" and array:
                grid += 1
            inside = name == "grid" or name.startswith("grid.")
            if (where is None and not inside) or (where is not None and inside and grid == where):
                owned += range(start, end)
        return owned

    def find(self, where: int | None, path: tuple[str, ...], value: Any = None) -> int:
        """1-based line of ``path`` (e.g. ``("hyperparams", "q-learning", "alpha")``) in the
        top level or the where-th grid; the line of ``value`` if a list spans lines."""
        span = self._span(where)
        if not span:
            return 1
        if not path:
            return span[0] + 1
        prefix = "grid." if where is not None else ""
        hit = None
        # a table, then the rest of the path as a (dotted) key in it: [grid.hyperparams.q-learning]
        # with alpha = ..., [grid.hyperparams] with q-learning.alpha = ..., or at the root
        for k in range(len(path) - 1, -1, -1):
            table = self._table(span, prefix + ".".join(path[:k])) if k else self._root(span, where)
            key = r"\s*\.\s*".join(rf"""["']?{re.escape(p)}["']?""" for p in path[k:])
            hit = self._first(table, rf"^\s*{key}\s*=")
            if hit is not None:
                break
        if hit is None:  # a table header of its own: [grid.hyperparams.q-learning]
            table = self._table(span, prefix + ".".join(path))
            hit = table[0] if table else None
        if hit is None:  # an inline table on one line
            words = r".*".join(rf"(?<![\w-]){re.escape(p)}(?![\w-])" for p in path)
            hit = self._first(span, words)
        if hit is None:
            return self.find(where, path[:-1])
        if value is not None:  # a list over several lines: the item's own line
            return self._item(span, hit, value) + 1
        return hit + 1

    def _item(self, span: list[int], start: int, value: Any) -> int:
        """The line of ``value`` in the list whose key is on line ``start`` (``start`` if
        the value is not found before the next key)."""
        if isinstance(value, str):
            pattern = "|".join(re.escape(f) for f in (json.dumps(value), f"'{value}'"))
        else:  # a whole number token: 1 is not in 10 or 0.1
            pattern = rf"(?<![\w.+-]){re.escape(json.dumps(value))}(?![\w.])"
        assignment = re.compile(r"""^\s*["'\w.-]+\s*=""")
        for i in (i for i in span if i >= start):
            if i > start and (assignment.match(self.lines[i]) or self._HEADER.match(self.lines[i])):
                break
            if re.search(pattern, self.lines[i].split("#", 1)[0]):
                return i
        return start

    def _root(self, span: list[int], where: int | None) -> list[int]:
        """The lines of the scope's own table: at the top level what precedes any header,
        in a grid the [[grid]] header's own lines."""
        if where is not None:
            return self._table(span, "grid")
        first = self.headers[0][0] if self.headers else len(self.lines)
        return [i for i in span if i < first]

    def _table(self, span: list[int], name: str) -> list[int]:
        """The lines of the table headed ``[name]`` inside ``span`` (empty if none)."""
        starts = [i for i, n, _ in self.headers if n == name and i in span]
        if not starts:
            return []
        ends = [i for i, _, _ in self.headers if i > starts[0]] + [len(self.lines)]
        return [i for i in span if starts[0] <= i < ends[0]]

    def _first(self, span: list[int], pattern: str) -> int | None:
        regex = re.compile(pattern)
        return next((i for i in span if regex.search(self.lines[i])), None)

    def fail(
        self, where: int | None, path: tuple[str, ...], message: str, value: Any = None
    ) -> NoReturn:
        raise SweepError(f"{self.source}:{self.find(where, path, value)}: {message}")


# ---------------------------------------------------------------------------- one run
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
        )
    except Exception as exc:  # recorded in the store; the sweep goes on
        row.update(_failed(cfg, f"{type(exc).__name__}: {exc}", traceback.format_exc()))
    else:
        row.update(status="ok", **result.to_dict())
    row["finished_at"] = _now()
    row["run_seconds"] = time.perf_counter() - start
    return row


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


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("rlbasics")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown"


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


# ---------------------------------------------------------------------------- the store
#: The metrics of an ok row that may be infinite or NaN: the value errors of a learner whose
#: estimates diverged (``compare`` writes them so; the report counts an infinite one and
#: trims it). Every other metric of ``compare --json`` is finite or null (not applicable),
#: so a NaN or infinite score is no row of this code's: the report would count the run and
#: drop its score.
DIVERGING = frozenset({"value_error_max", "value_error_mean"})


class Store:
    """One sweep's directory: ``results/<run_id>.json`` per run (see the module docstring).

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
        from baselines.compare import REQUIRED_KEYS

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
        if row["status"] == "failed":
            return None if isinstance(row["error"], str) else "error must be a string"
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
        curve = row.get("curve", [])
        if not isinstance(curve, list):
            return f"curve must be a list of evaluations, got {_json_type(curve)}"
        for point in curve:  # what the report reads of it
            if not (isinstance(point, dict) and _is_int(point.get("timesteps"))):
                return f"curve: an evaluation without an integer timesteps: {point!r:.80}"
            for key in ("normalized_score", "value_error_max"):
                if key in point and not _number_or_null(point[key]):
                    return f"curve: {key} must be a number or null, got {point[key]!r:.80}"
                if key not in DIVERGING and key in point and not _finite_or_null(point[key]):
                    return f"curve: {key} must be a finite number or null, got {point[key]!r:.80}"
        return None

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
            name = path.name
            if name.startswith(".") and name.endswith(".tmp"):
                skipped.append((name, "a temporary file of a write that did not finish"))
                continue
            if not self.movable(name) or not path.is_file():
                kind = "a directory" if path.is_dir() else "not a row file"
                skipped.append((name, f"{kind}, ignored (rows are files <run_id>.json)"))
                continue
            try:
                data = path.read_bytes()
                row = json.loads(data.decode("utf-8"))
            except OSError as exc:
                skipped.append((name, f"cannot read it: {exc.strerror}"))
                continue
            except UnicodeDecodeError as exc:
                skipped.append((name, f"not UTF-8 text (byte 0x{data[exc.start]:02x} at "
                                      f"position {exc.start})"))  # fmt: skip
                continue
            except json.JSONDecodeError as exc:
                why = "empty" if not data.strip() else f"not JSON ({exc})"
                skipped.append((name, why))
                continue
            why = self.problem(name, row)
            if why is None:
                rows[row["run_id"]] = row
            elif why.startswith("holds run "):  # a copy under another name
                copies.append((name, row))
            else:
                skipped.append((name, why))
        for name, row in copies:
            run_id = row["run_id"]
            if run_id not in rows:
                why = f"holds run {run_id} under another name ({run_id}.json is missing or bad)"
            elif _canonical(rows[run_id]) == _canonical(row):
                why = f"a copy of {run_id}.json (counted once, as {run_id}.json)"
            else:
                why = f"holds run {run_id}, like {run_id}.json, but differs from it: only "
                why += f"{run_id}.json, the file the sweep wrote, is counted"
            skipped.append((name, why))
        return dict(sorted(rows.items())), sorted(skipped)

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
        text = json.dumps(row, indent=1, allow_nan=True) + "\n"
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


def _write_durably(path: Path, text: str) -> None:
    """The store's one way to write a file (a row, ``sweep.toml``): whole or absent, flushed
    to disk; a killed write leaves a ``.*.tmp`` temporary, which the store recognises."""
    write_text(path, text, temp_suffix=".tmp")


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


# ---------------------------------------------------------------------------- running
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
        sweep: from :func:`load_sweep`.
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
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if workers is not None and (not _is_int(workers) or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if backend == "local" and address is not None:
        raise ValueError("address is for the ray backend; add --backend ray")
    if backend == "ray" and address is not None:
        check_ray_address(address)
    store_ = Store(store)
    plan_sweep(sweep, store_)  # before the backend: a refusal costs nothing
    with contextlib.ExitStack() as stack:
        ray_up = False
        if backend == "ray" and plan_sweep(sweep, store_).todo:
            stack.enter_context(_ray_session(address))  # the backend up, then the store
            ray_up = True
        try:
            stack.enter_context(store_.lock())
        except OSError as exc:
            raise OSError(
                exc.errno, f"cannot make the store {store_.root} (--out): {exc.strerror or exc}"
            ) from None
        plan = plan_sweep(sweep, store_)  # again, now that no other sweep can write it
        moved = store_.quarantine(plan.move)
        if moved:
            from tqdm import tqdm

            tqdm.write(
                f"rlbasics: moved {len(moved)} files that are not valid rows from "
                f"{store_.results} into {store_.quarantined} (their runs are redone):\n"
                + "\n".join(f"  {name}: {why}" for name, why in moved),
                file=sys.stderr,
            )
        _write_sweep_file(store_, sweep, plan)
        todo = plan.todo
        outcome = Outcome(store_.root, len(sweep.runs), len(sweep.runs) - len(todo))
        outcome.quarantined = moved
        if not todo:
            return outcome
        if backend == "ray" and not ray_up:  # rows went missing since the first look
            stack.enter_context(_ray_session(address))
        bar = _bar(outcome, progress)

        def finished(row: dict[str, Any]) -> None:
            store_.write(row)
            if row["status"] == "ok":
                outcome.ok.append(row["run_id"])
            else:
                outcome.failed.append(row)
                bar.write(f"failed: {row['run_id']}: {row['error']}", file=sys.stderr)
                bar.set_postfix(failed=len(outcome.failed))
            bar.update()

        try:
            if backend == "local":
                _run_local(todo, workers or os.cpu_count() or 1, finished)
            else:
                _run_ray(todo, finished)
        finally:
            bar.close()
    return outcome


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
    belongs to another sweep file (:func:`_check_same_sweep`), an OSError if it cannot be
    read."""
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


def _write_sweep_file(store: Store, sweep: Sweep, plan: Plan) -> None:
    """Make ``sweep``'s text the store's sweep.toml, the old one kept as ``plan.history``
    (never deleted); a failed write (a full disk) is an OSError saying what failed."""
    path = store.root / "sweep.toml"
    try:
        if plan.history is not None:
            os.replace(path, plan.history)
        _write_durably(path, sweep.text)
    except OSError as exc:
        raise OSError(
            exc.errno,
            f"cannot write the store's sweep file {path}: {exc.strerror or exc}; no run has "
            "started: make room and run the same command again",
        ) from exc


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


def _run_local(
    todo: list[RunConfig],
    workers: int,
    finished: Callable[[dict[str, Any]], None],
    task: Callable[[dict[str, Any]], dict[str, Any]] = run_one,
) -> None:
    """``task`` on each config in a process pool with at most ``workers`` runs in flight.

    A worker that dies (killed, out of memory, a crash in native code) breaks the pool and
    every run in flight with it. Those runs are then retried one at a time, each in a pool
    of its own: the one that kills its worker again is recorded as failed, the others run.
    """
    queue = list(reversed(todo))
    with _deferred_interrupts():
        while queue:
            suspects = _pool_round(queue, workers, finished, task)
            for cfg in suspects:  # alone, a run that breaks the pool is the one that died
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
    queue: list[RunConfig],
    workers: int,
    finished: Callable[[dict[str, Any]], None],
    task: Callable[[dict[str, Any]], dict[str, Any]],
) -> list[RunConfig]:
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
    queue: list[RunConfig],
    workers: int,
    finished: Callable[[dict[str, Any]], None],
    task: Callable[[dict[str, Any]], dict[str, Any]],
) -> list[RunConfig]:
    running: dict[Future, RunConfig] = {}
    broken: list[RunConfig] = []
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
                else:
                    finished(future.result())  # run_one records its own errors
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


# ---------------------------------------------------------------------------- Ray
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


def _run_ray(todo: list[RunConfig], finished: Callable[[dict[str, Any]], None]) -> None:
    """One Ray task per run (1 CPU each), results taken as they finish, in the session of
    :func:`_ray_session`. The cluster's nodes need rlbasics with its ``baselines`` extra
    installed (each row records the version that ran it): shipping the code with
    ``runtime_env`` py_modules breaks Ray Client's per-job server (ray-project/ray#31622;
    seen here with Ray 2.61)."""
    import ray

    task = ray.remote(num_cpus=1)(run_one)
    pending = {task.remote(cfg.to_dict()): cfg for cfg in todo}
    refs = list(pending)
    try:
        while refs:
            # whatever has finished within a second: one wait per batch, not per run
            ready, refs = ray.wait(refs, num_returns=len(refs), timeout=1.0)
            for ref in ready:
                cfg = pending.pop(ref)
                try:
                    row = ray.get(ref)
                except ray.exceptions.RayError as exc:  # the task, not the run, failed
                    row = _failed(cfg, f"Ray: {type(exc).__name__}: {exc}")
                finished(row)
    except BaseException:
        for ref in pending:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        raise

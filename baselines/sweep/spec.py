"""The sweep file: TOML text in, its checked runs out, each with its id.

:func:`load_sweep` and :func:`parse_sweep` check every key and value of a sweep file (its
format: :mod:`baselines.sweep`) and expand each ``[[grid]]`` into :class:`RunConfig` runs,
each planned by :func:`~baselines.compare.plan_run` (:func:`resolve`) before any run starts.
A file that cannot run is a :class:`SweepError` naming its line (found by
:mod:`baselines.sweep.lines`) and the valid values.

One grid, step by step (:func:`_grid_runs`): its settings are read and checked
(:func:`_read_grid`), its size is counted from its lists' lengths and checked against
:func:`max_runs` (:func:`_check_size`), and only then are its runs built (:func:`_expand`).
"""

from __future__ import annotations

import codecs
import dataclasses
import hashlib
import itertools
import json
import math
import os
import re
import sys
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import rl_envs
from baselines.sweep.lines import LineFinder
from rl_envs.checks import SEED_MAX, check_int, check_seed

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Keys of a ``[[grid]]`` table (and defaults at the top level).
GRID_KEYS = (
    "envs", "algos", "seeds", "timesteps", "eval_freq", "tasks", "hyperparams", "env_kwargs"
)  # fmt: skip
#: Keys only the top level has.
TOP_KEYS = ("name", "grid")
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
    so a changed shipped hyperparameter file or default makes new runs, not stale skips.
    ``env_kwargs``: what the env is made with (``gym.make(env_id, **env_kwargs)``); in the
    config and the id only when there are some, so a run of a shipped env keeps its id."""

    env_id: str
    algo: str
    seed: int
    timesteps: int | None = None
    eval_freq: int | None = None
    tasks: int | None = None
    hyperparams: Mapping[str, Any] = field(default_factory=dict)
    plan: Mapping[str, Any] = field(default_factory=dict)
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        made = {"env_kwargs": dict(sorted(self.env_kwargs.items()))} if self.env_kwargs else {}
        return {
            "env_id": self.env_id,
            **made,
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
        the report's runs of one env, algo and variant differ only in the seed; the env's
        keyword arguments as ``env.KEY=VALUE``."""
        parts = [f"env.{k}={_canonical(v)}" for k, v in sorted(self.env_kwargs.items())]
        parts += [
            f"{k}={v}"
            for k, v in (("timesteps", self.timesteps), ("eval_freq", self.eval_freq),
                         ("tasks", self.tasks))
            if v is not None
        ]  # fmt: skip
        parts += [f"{k}={_canonical(v)}" for k, v in sorted(self.hyperparams.items())]
        return ", ".join(parts) or "default"


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def resolve(cfg: RunConfig) -> dict[str, Any]:
    """What ``compare`` will run for ``cfg`` (via :func:`~baselines.compare.plan_run`):
    ``entry`` (the hyperparameters after overrides), ``budget``, ``eval_freq``, ``tasks``,
    and ``judge``, the version of the judging rules (:data:`~baselines.truth.JUDGE`), so that a
    store's rows judged by older rules are never reused as finished runs.
    Raises what plan_run raises."""
    from baselines.plan import plan_run
    from baselines.truth import JUDGE

    plan = plan_run(
        cfg.env_id,
        algo=cfg.algo,
        timesteps=cfg.timesteps,
        hyperparams=dict(cfg.hyperparams),
        eval_freq=cfg.eval_freq,
        tasks=cfg.tasks,
        env_kwargs=dict(cfg.env_kwargs),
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
    """Read and check a sweep file (see :mod:`baselines.sweep`); a UTF-8 byte-order mark at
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
    runs = _grid_runs(defaults, groups, lines, gridded="grid" in data)
    if not runs:
        lines.fail(None, (), "the sweep has no runs")
    used = {run.algo for run in runs}
    for algo in defaults.get("hyperparams") or {}:  # in file order: the first one is named
        if algo not in used:
            lines.fail(None, ("hyperparams", algo), f"hyperparams for {algo}, which no grid runs")
    return Sweep(name=name, text=text, runs=runs, source=source)


class _Lines(LineFinder):
    """The sweep file's lines and its name: :meth:`fail` refuses the file at a key's line."""

    def __init__(self, text: str, source: str) -> None:
        super().__init__(text)
        self.source = source

    def fail(
        self, where: int | None, path: tuple[str, ...], message: str, value: Any = None
    ) -> NoReturn:
        raise SweepError(f"{self.source}:{self.find(where, path, value)}: {message}")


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


# ---------------------------------------------------------------------------- the grids
def _grid_runs(
    defaults: dict[str, Any], groups: list[dict[str, Any]], lines: _Lines, gridded: bool
) -> tuple[RunConfig, ...]:
    """The runs of every grid (``groups``, over the top-level ``defaults``) in file order,
    each once (a run two grids name is run once). A grid's settings are checked first; then
    the runs of the grids so far are counted, and above :func:`max_runs` the file is refused
    before this grid's runs are built. ``gridded``: the file has ``[[grid]]`` tables (else
    its one group is its top level)."""
    runs: dict[str, RunConfig] = {}  # by run id
    named = 0  # runs the grids name so far, counted before they are built
    for index, group in enumerate(groups):
        where = index if gridded else None
        _known_keys(group, GRID_KEYS, lines, where, f"[[grid]] number {index + 1}")
        grid = _read_grid(_Scope(defaults, group, where, lines))
        named += grid.size
        _check_size(grid, named)
        for run in _expand(grid):
            runs.setdefault(run.run_id, run)
    return tuple(runs.values())


@dataclass(frozen=True)
class _Scope:
    """One ``[[grid]]``'s keys over the top level's, and the file's lines to refuse it at."""

    defaults: dict[str, Any]
    group: dict[str, Any]
    where: int | None  # the grid's index; None: a file without [[grid]]
    lines: _Lines

    def get(self, key: str) -> tuple[Any, int | None]:
        """``key``'s value (None if unset) and where it is set: the grid (``where``) or the
        top level (None)."""
        if key in self.group:
            return self.group[key], self.where
        return self.defaults.get(key), None

    def fail(
        self, at: int | None, path: tuple[str, ...], message: str, value: Any = None
    ) -> NoReturn:
        self.lines.fail(at, path, message, value)


#: Per algo: its hyperparameter overrides, and per key where it is set (``_Scope.get``).
_Overrides = dict[str, tuple[dict[str, Any], dict[str, int | None]]]


@dataclass(frozen=True)
class _Grid:
    """A grid's checked settings (:func:`_read_grid`), and where the lists are set."""

    scope: _Scope
    envs: list[str]
    envs_at: int | None
    algos: list[str]
    algos_at: int | None
    seeds: Sequence[int]  # a list's repeats once, or range(n)
    seeds_at: int | None
    budgets: list[int | None]  # [None]: compare's default
    eval_freq: int | None
    tasks: int | None
    overrides: _Overrides
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    env_kwargs_at: dict[str, int | None] = field(default_factory=dict)  # per key: where set

    def params(self, algo: str) -> tuple[dict[str, Any], dict[str, int | None]]:
        """``algo``'s overrides and where each is set."""
        return self.overrides.get(algo, ({}, {}))

    @property
    def size(self) -> int:
        """How many runs the grid names, from its lists' lengths, before any run is built (a
        hyperparameter list's repeats counted: at most this many runs)."""
        variants = sum(
            len(self.budgets)
            * math.prod(len(v) if isinstance(v, list) else 1 for v in self.params(algo)[0].values())
            for algo in self.algos
        )
        return len(self.envs) * variants * len(self.seeds)


def _read_grid(scope: _Scope) -> _Grid:
    """A grid's settings, each checked, in the order a refusal cites the first bad one:
    envs, algos, seeds, timesteps, eval_freq, tasks, hyperparams, env_kwargs."""
    from baselines.algos import ALGOS

    envs, envs_at = _names(scope, "envs", rl_envs.ENV_IDS, "env")
    algos, algos_at = _names(scope, "algos", ALGOS, "algo")
    seeds, seeds_at = _seeds(scope)
    timesteps = scope.get("timesteps")
    budgets = [
        _checked(timesteps, "timesteps", scope.lines, v) for v in _swept(timesteps, listable=True)
    ]
    eval_freq = _checked(scope.get("eval_freq"), "eval_freq", scope.lines,
                         _swept(scope.get("eval_freq"))[0])  # fmt: skip
    tasks = _checked(scope.get("tasks"), "tasks", scope.lines, _swept(scope.get("tasks"))[0])
    overrides = _hyperparams(scope, ALGOS)
    for algo in scope.group.get("hyperparams") or {}:
        if algo not in algos:  # settings that would silently do nothing
            scope.fail(
                scope.where, ("hyperparams", algo),
                f"hyperparams for {algo}, which this grid does not run (algos: "
                f"{', '.join(algos)})",
            )  # fmt: skip
    env_kwargs, env_kwargs_at = _env_kwargs(scope)
    return _Grid(scope, envs, envs_at, algos, algos_at, seeds, seeds_at, budgets, eval_freq,
                 tasks, overrides, env_kwargs, env_kwargs_at)  # fmt: skip


def _names(
    scope: _Scope, key: str, valid: Sequence[str], what: str
) -> tuple[list[str], int | None]:
    """The names ``key`` lists (a string: one name), each in ``valid``, repeats once, and
    where they are set."""
    value, at = scope.get(key)
    if value is None:
        scope.fail(scope.where, (key,), f"{key} is missing: a list of {what}s")
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not items:
        scope.fail(at, (key,), f"{key} must be a non-empty list of {what}s, got {value!r}")
    for item in items:
        if item not in valid:
            scope.fail(
                at, (key,), f"unknown {what} {item!r} in {key}; valid: {', '.join(valid)}",
                value=item,
            )  # fmt: skip
    return list(dict.fromkeys(items)), at


def _seeds(scope: _Scope) -> tuple[Sequence[int], int | None]:
    """The grid's seeds, each through the CLI's ``--seed`` check (a list, its repeats once;
    a count n: seeds 0..n-1), and where they are set."""
    value, at = scope.get("seeds")
    if value is None:
        scope.fail(scope.where, ("seeds",), "seeds is missing: a count (seeds 0..n-1) or a list")
    if isinstance(value, list) and value:
        for seed in value:  # rl_envs.checks: the CLI's --seed check
            try:
                check_seed("seeds", seed)
            except ValueError as exc:
                scope.fail(at, ("seeds",), str(exc), value=seed)
        return list(dict.fromkeys(value)), at
    try:
        count = check_int("seeds", value, low=1, high=SEED_MAX + 1)
    except ValueError:
        scope.fail(
            at, ("seeds",), f"seeds must be a count in 1..{SEED_MAX + 1} (seeds "
            f"0..n-1) or a non-empty list of seeds in 0..{SEED_MAX}, got {value!r}",
        )  # fmt: skip
    return range(count), at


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
    return list({_key(v): v for v in items}.values())


def _key(value: Any) -> str:
    """A value's identity for repeats: its canonical JSON, or its repr for what JSON cannot
    hold (a TOML date), which the setting's check then refuses at its line."""
    try:
        return _canonical(value)
    except TypeError:
        return repr(value)


def _hyperparams(scope: _Scope, algos: Sequence[str]) -> _Overrides:
    """Per algo: the overrides (the group's keys over the top level's) and, per key, where
    it was set (the grid's index, or None for the top level)."""
    out: _Overrides = {}
    tables = ((scope.defaults.get("hyperparams"), None),
              (scope.group.get("hyperparams"), scope.where))  # fmt: skip
    for table, at in tables:
        if table is None:
            continue
        if not isinstance(table, dict):
            scope.fail(at, ("hyperparams",), "hyperparams must be a table of algo tables")
        for algo, params in table.items():
            if algo not in algos:
                scope.fail(
                    at, ("hyperparams", algo),
                    f"unknown algo {algo!r} in hyperparams; valid: {', '.join(algos)}",
                )  # fmt: skip
            if not isinstance(params, dict):
                scope.fail(
                    at, ("hyperparams", algo), f"hyperparams.{algo} must be a table of values"
                )
            for key, value in params.items():
                if isinstance(value, list) and not value:  # swept over nothing: no runs
                    scope.fail(
                        at, ("hyperparams", algo, key),
                        f"hyperparams.{algo}.{key} = [] sweeps no value, so the grid would "
                        f"run no {algo} at all: give one or more values (a list is swept), "
                        f"or [[]] for the one value []",
                    )  # fmt: skip
            merged, where_set = out.get(algo, ({}, {}))
            out[algo] = ({**merged, **params}, {**where_set, **dict.fromkeys(params, at)})
    return out


def _env_kwargs(scope: _Scope) -> tuple[dict[str, Any], dict[str, int | None]]:
    """The grid's env keyword arguments (its ``env_kwargs`` table's keys over the top
    level's), each a keyword name with a JSON value (not swept: a list is one value, such as
    a ``desc``), and per key where it is set. ``plan_run`` then makes each env with them."""
    out: dict[str, Any] = {}
    where_set: dict[str, int | None] = {}
    tables = ((scope.defaults.get("env_kwargs"), None),
              (scope.group.get("env_kwargs"), scope.where))  # fmt: skip
    for table, at in tables:
        if table is None:
            continue
        if not isinstance(table, dict):
            scope.fail(
                at, ("env_kwargs",),
                f"env_kwargs must be a table of the env's keyword arguments, got {table!r}",
            )  # fmt: skip
        for key, value in table.items():
            if not key.isidentifier():
                scope.fail(at, ("env_kwargs", key),
                           f"env_kwargs: {key!r} is no keyword argument name")  # fmt: skip
            try:
                _canonical(value)
            except (TypeError, ValueError):  # TOML dates and times: no env takes them
                scope.fail(
                    at, ("env_kwargs", key),
                    f"env_kwargs.{key} must be a number, string, boolean, list or table, got "
                    f"{value!r}",
                )  # fmt: skip
            out[key], where_set[key] = value, at
    return out, where_set


def _check_size(grid: _Grid, named: int) -> None:
    """Refuse the file if its grids so far name more than :func:`max_runs` runs (``named``),
    at the line of this grid's longest list (seeds, envs, budgets, algos or one
    hyperparameter's values), or the grid's own line if it has no list longer than 1."""
    limit = max_runs()
    if named <= limit:
        return
    lists = [(len(grid.seeds), grid.seeds_at, ("seeds",)),
             (len(grid.envs), grid.envs_at, ("envs",)),
             (len(grid.budgets), grid.scope.get("timesteps")[1], ("timesteps",)),
             (len(grid.algos), grid.algos_at, ("algos",))]  # fmt: skip
    for algo, (params, where_set) in grid.overrides.items():
        lists += [
            (len(v), where_set[k], ("hyperparams", algo, k))
            for k, v in params.items()
            if isinstance(v, list) and algo in grid.algos
        ]
    size, at, path = max(lists, key=lambda item: item[0])
    if size < 2:
        at, path = grid.scope.where, ()
    grid.scope.fail(
        at, path,
        f"the sweep names {named:,} runs (envs x algos x budgets x hyperparameter "
        f"values x seeds), more than MAX_RUNS = {limit:,} per sweep file: split it into "
        "several sweep files, each with its own store (--out), or raise the limit with "
        "the environment variable RLBASICS_MAX_RUNS",
    )  # fmt: skip


def _expand(grid: _Grid) -> Iterator[RunConfig]:
    """The grid's runs, algo by algo (its hyperparameter names and values checked first):
    env x budget x hyperparameter values, each planned (:func:`_plan`), then one run per
    seed."""
    for algo in grid.algos:
        params, where_set = grid.params(algo)
        _check_hyperparams(grid.scope, algo, params, where_set)
        combos = _combinations(params)
        for env_id, budget, combo in itertools.product(grid.envs, grid.budgets, combos):
            cfg = RunConfig(env_id, algo, 0, budget, grid.eval_freq, grid.tasks, dict(combo),
                            env_kwargs=dict(grid.env_kwargs))  # fmt: skip
            plan = _plan(grid, cfg, where_set)
            for seed in grid.seeds:
                yield dataclasses.replace(cfg, seed=seed, plan=plan)


def _check_hyperparams(
    scope: _Scope, algo: str, params: dict[str, Any], where_set: dict[str, int | None]
) -> None:
    """Every overridden name is one of ``algo``'s hyperparameters (the budget is
    ``timesteps``), then every value is JSON (a number, string, boolean or list)."""
    from baselines.plan import hyperparameter_names

    valid = hyperparameter_names(algo) - {"n_timesteps"}
    for key in params:
        if key == "n_timesteps":
            scope.fail(where_set[key], ("hyperparams", algo, key), "set the budget with timesteps")
        if key not in valid:
            scope.fail(
                where_set[key], ("hyperparams", algo, key),
                f"{algo} has no hyperparameter {key!r}; valid: {', '.join(sorted(valid))}",
            )  # fmt: skip
    for key, value in params.items():
        try:
            _canonical(value)
        except (TypeError, ValueError):  # TOML dates and times: no learner takes them
            scope.fail(
                where_set[key], ("hyperparams", algo, key),
                f"hyperparams.{algo}.{key} must be a number, string, boolean or list, got "
                f"{value!r}",
            )  # fmt: skip


def _fail_env_kwarg(grid: _Grid, error: str, message: str) -> NoReturn:
    """Refuse the file at the env keyword argument ``error`` (plan_run's ``env_kwargs: ...``)
    names: the one it starts with (``desc has ...``) or quotes (``unexpected keyword argument
    'foo'``), else the first one set."""
    inner = error.split(":", 1)[1].strip() if ":" in error else error
    first = re.split(r"\W", inner, maxsplit=1)[0]
    quoted = re.search(r"keyword argument '(\w+)'", inner)
    named = [first] + ([quoted.group(1)] if quoted else [])
    key = next((k for k in named if k in grid.env_kwargs), next(iter(grid.env_kwargs)))
    grid.scope.fail(grid.env_kwargs_at[key], ("env_kwargs", key), message)


def _combinations(params: dict[str, Any]) -> Iterator[tuple[tuple[str, Any], ...]]:
    """Every combination of the overrides' values (a list: one per item; ``[[64, 64]]``: one
    list), as ``(key, value)`` pairs in key order."""
    axes = [
        [(key, v) for v in (value if isinstance(value, list) else [value])]
        for key, value in sorted(params.items())
    ]
    return itertools.product(*axes)


def _plan(grid: _Grid, cfg: RunConfig, where_set: dict[str, int | None]) -> dict[str, Any]:
    """:func:`resolve` of ``cfg`` (everything compare checks, before any run starts), or the
    file refused at the line of what ``plan_run``'s message starts with (the argument): a
    budget, eval_freq or tasks the file sets, one of the run's hyperparameters; else the
    algo's hyperparams table (about a setting's partner the file left out); else the algo
    in ``algos``. What the env refuses (``env_kwargs: ...``) is refused at the line of the
    keyword argument its message names, else of the env_kwargs table."""
    try:
        return resolve(cfg)
    except (ValueError, TypeError) as exc:
        scope, params = grid.scope, cfg.hyperparams
        message = f"{cfg.env_id} with {cfg.algo}: {exc}"
        key = str(exc).split(" ", 1)[0]
        if key.rstrip(":") == "env_kwargs" and grid.env_kwargs:
            _fail_env_kwarg(grid, str(exc), message)
        if key in ("timesteps", "eval_freq", "tasks") and scope.get(key)[0] is not None:
            scope.fail(scope.get(key)[1], (key,), message)
        if key in params:
            path, value = ("hyperparams", cfg.algo, key), params[key]
            scope.fail(where_set[key], path, message, value=value)
        if params:
            scope.fail(where_set[next(iter(params))], ("hyperparams", cfg.algo), message)
        scope.fail(grid.algos_at, ("algos",), message, value=cfg.algo)

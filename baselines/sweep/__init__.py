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
a file without ``[[grid]]`` is one product of its top-level keys. An ``env_kwargs`` table
makes every env of its grid (or of the file, at the top level) with those keyword
arguments, e.g. one's own map::

    [[grid]]
    envs = ["RLBasics/RobotRoom-v0"]
    algos = ["q-learning"]

    [grid.env_kwargs]                   # gym.make(env, **env_kwargs)
    desc = ["S..+", ".#..", "...-"]     # not swept: a list is one value
    step_reward = -0.5

A grid's ``env_kwargs`` keys replace the top level's one by one. They are in a run's config,
id and variant (``env.desc=[...]``) only when there are some, so the runs of the shipped
envs keep their ids. Every env, algo, hyperparameter name and env keyword argument, and
every (env, algo) pair, is checked (:func:`~baselines.compare.plan_run`) before any run
starts; an error names the file's line and the valid values.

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

The modules, each importing only those above it::

    lines        where a key is written in a TOML text (for the file's error messages)
    spec         the sweep file: TOML in, checked runs out (RunConfig, run ids, SweepError)
    store        the store on disk: what a row is, scan, quarantine, the lock, sweep.toml
    worker       one run: a config in, its row out (in a worker process or a Ray task)
    pool         the local backend: a process pool, a dead worker, Ctrl-C, kill -9
    ray_backend  the Ray backend
    runner       plan_sweep and run_sweep: the plan, then a backend

This package re-exports their public names; ``from baselines.sweep import X`` is the API.
"""

from __future__ import annotations

from baselines.sweep.pool import PIPE_WATCH_ONLY
from baselines.sweep.pool import _run_local as _run_local
from baselines.sweep.ray_backend import check_ray_address
from baselines.sweep.runner import (
    BACKENDS,
    DEFAULT_ROOT,
    Outcome,
    Plan,
    plan_sweep,
    run_sweep,
)
from baselines.sweep.spec import (
    GRID_KEYS,
    MAX_RUNS,
    TOP_KEYS,
    RunConfig,
    Sweep,
    SweepError,
    load_sweep,
    max_runs,
    parse_sweep,
    resolve,
)
from baselines.sweep.store import DIVERGING, Store, load_results, rows_frame
from baselines.sweep.store import write_text as write_text
from baselines.sweep.worker import run_one

__all__ = [
    "BACKENDS",
    "DEFAULT_ROOT",
    "DIVERGING",
    "GRID_KEYS",
    "MAX_RUNS",
    "PIPE_WATCH_ONLY",
    "TOP_KEYS",
    "Outcome",
    "Plan",
    "RunConfig",
    "Store",
    "Sweep",
    "SweepError",
    "check_ray_address",
    "load_results",
    "load_sweep",
    "max_runs",
    "parse_sweep",
    "plan_sweep",
    "resolve",
    "rows_frame",
    "run_one",
    "run_sweep",
]
# Not in __all__, imported by tests: _run_local (the pool with a task of the test's own), and
# write_text (the store's writer: tests/test_files.py checks it is baselines.files' one).
# The store's _write_durably is deliberately not here: patch baselines.sweep.store's.

"""Sweeps: the file is checked before any run (errors name the line and the valid values),
the store keeps one whole row per run, and a rerun — after a failure, a kill or Ctrl-C —
ends with every run stored exactly once."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from baselines.algos import ALGOS
from baselines.compare import REQUIRED_KEYS
from baselines.sweep import (
    RunConfig,
    Store,
    Sweep,
    SweepError,
    _run_local,
    load_results,
    load_sweep,
    parse_sweep,
    run_one,
    run_sweep,
)
from baselines.sweep.worker import RunBatch, batch_units, run_batch

SWEEP = """\
name = "demo"
seeds = 2

[[grid]]
envs = ["RLBasics/GridWorld-v0",
        "RLBasics/RobotRoom-v0"]
algos = ["q-learning", "sarsa"]
timesteps = [2000, 4000]

[grid.hyperparams.q-learning]
alpha = [0.1, 0.5]

[[grid]]
envs = ["RLBasics/LinearQuadratic-v0"]
algos = ["ppo"]
timesteps = 2048
"""

#: Four cheap runs (a fraction of a second each).
SMALL = """\
seeds = 2
envs = ["RLBasics/GridWorld-v0", "RLBasics/RecyclingRobot-v0"]
algos = ["q-learning"]
timesteps = 3000
"""


def test_a_sweep_is_the_product_of_its_grids():
    sweep = parse_sweep(SWEEP, name="ignored")
    assert sweep.name == "demo"
    # grid 1: 2 envs x (q-learning: 2 budgets x 2 alphas + sarsa: 2 budgets) x 2 seeds
    # grid 2: 1 env x 1 algo x 1 budget x 2 seeds
    assert len(sweep.runs) == 2 * (4 + 2) * 2 + 2
    q = [r for r in sweep.runs if r.algo == "q-learning"]
    assert {r.hyperparams["alpha"] for r in q} == {0.1, 0.5}
    assert {r.timesteps for r in sweep.runs} == {2000, 4000, 2048}
    assert len({r.run_id for r in sweep.runs}) == len(sweep.runs)
    # ids are digests of the config: the same file gives the same ids
    assert [r.run_id for r in parse_sweep(SWEEP).runs] == [r.run_id for r in sweep.runs]
    run = q[0]
    assert run.variant == "timesteps=2000, alpha=0.1"
    assert run.run_id.startswith("GridWorld-v0.q-learning.seed0.")


def test_top_level_hyperparams_for_no_grid_are_refused():
    with pytest.raises(SweepError, match=r"s.toml:6: hyperparams for sarsa, which no grid runs"):
        parse_sweep(SMALL + "\n[hyperparams.sarsa]\nalpha = 0.2\n", source="s.toml")


def test_seeds_as_a_list_and_repeated_runs_once():
    text = SMALL.replace("seeds = 2", "seeds = [3, 7, 3]")
    text += '\n[[grid]]\nenvs = ["RLBasics/GridWorld-v0"]\nalgos = ["q-learning"]\n'
    runs = parse_sweep(text).runs
    # the top level is the default of the one [[grid]]: (GridWorld, q-learning) seeds 3, 7
    assert sorted((r.env_id, r.seed) for r in runs) == [
        ("RLBasics/GridWorld-v0", 3),
        ("RLBasics/GridWorld-v0", 7),
    ]


@pytest.mark.parametrize(
    ("old", "new", "line", "message"),
    [
        ('"RLBasics/RobotRoom-v0"', '"RLBasics/Nope-v0"', 6, "unknown env 'RLBasics/Nope-v0'"),
        ('"q-learning", "sarsa"', '"q-learning", "sarsa2"', 7, "valid: dqn, ppo, a2c"),
        ("alpha =", "alfa =", 11, "q-learning has no hyperparameter 'alfa'; valid: alpha"),
        ("[grid.hyperparams.q-learning]", "[grid.hyperparams.qlearn]", 10, "unknown algo"),
        ('algos = ["ppo"]', 'algos = ["dqn"]', 15, "dqn needs Discrete actions"),
        ('algos = ["ppo"]', 'algos = ["sarsa"]', 15, "sarsa is a tabular learner"),
        ("seeds = 2", "sedes = 2", 2, "unknown key 'sedes' in the top level; valid: name"),
        ("timesteps = 2048", "timestep = 2048", 16, "unknown key 'timestep' in [[grid]] number 2"),
        ("seeds = 2", "seeds = 0", 2, "seeds must be a count in 1..4294967296 (seeds 0..n-1)"),
        ("timesteps = 2048", "timesteps = -3", 16, "timesteps must be a positive integer"),
        ("alpha = [0.1, 0.5]", "n_timesteps = 5", 11, "set the budget with timesteps"),
        ('name = "demo"', 'name = "../up"', 1, "name must be a folder name"),
        ('"q-learning", "sarsa"', '"sarsa"', 10, "hyperparams for q-learning, which this grid"),
        ("alpha = [0.1, 0.5]", "alpha = 2026-12-15", 11, "must be a number, string, boolean"),
        ('name = "demo"', 'name = "demo', 1, "not TOML"),
        # an empty list sweeps over nothing: the grid would silently run no q-learning
        ("alpha = [0.1, 0.5]", "alpha = []", 11, "hyperparams.q-learning.alpha = [] sweeps no"),
    ],
)
def test_a_bad_sweep_file_names_the_line_and_the_valid_values(old, new, line, message):
    assert old in SWEEP
    with pytest.raises(SweepError) as info:
        parse_sweep(SWEEP.replace(old, new), source="sweep.toml")
    text = str(info.value)
    assert text.startswith(f"sweep.toml:{line}: "), text
    assert message in text


@pytest.mark.parametrize(
    ("text", "line"),
    [
        # a top-level setting, merged under a grid's table of the same algo: its own line
        ('hyperparams.q-learning.bogus = 1\nseeds = 1\n[[grid]]\nenvs = ["RLBasics/GridWorld-v0"]'
         '\nalgos = ["q-learning"]\n[grid.hyperparams.q-learning]\nalpha = 0.5\n', 1),
        # a list's lines that look like table headers are not
        ('seeds = 1\nenvs = ["RLBasics/GridWorld-v0"]\nalgos = ["q-learning"]\n'
         '[hyperparams.q-learning]\nalpha = [\n  [0.1]\n]\nbogus = 2\n', 8),
        # an argument compare refuses is found on its own line, not on algos'
        ('seeds = 1\nenvs = ["RLBasics/GridWorld-v0"]\nalgos = ["q-learning"]\ntasks = 3\n', 4),
        # single-quoted names
        ("seeds = 1\n[[grid]]\nenvs = ['RLBasics/GridWorld-v0']\nalgos = ['q-learning']\n"
         "[grid.hyperparams.'q-learning']\nbogus = 1\n", 6),
        ("seeds = 1\nenvs = [\n  'RLBasics/GridWorld-v0',\n  'RLBasics/Nope-v0',\n]\n"
         "algos = ['q-learning']\n", 4),
        # a dotted key in a grid's hyperparams table
        ('seeds = 1\n[[grid]]\nenvs = ["RLBasics/GridWorld-v0"]\nalgos = ["q-learning"]\n'
         "[grid.hyperparams]\nq-learning.alpha = 0.5\nq-learning.bogus = 1\n", 7),
        # a bad value in a list over lines: its own line (0 is not in 10)
        ('seeds = 1\nenvs = ["RLBasics/GridWorld-v0"]\nalgos = ["n-step-td"]\n'
         "[hyperparams.n-step-td]\nn = [\n  10,\n  0,\n]\n", 7),
        # a setting whose partner is missing: the algo's table
        ('seeds = 1\nenvs = ["RLBasics/GridWorld-v0"]\nalgos = ["q-learning"]\n\n'
         "[hyperparams.q-learning]\nepsilon_decay_steps = 100\n", 5),
        # n = inf: refused like any other bad value (int(inf) overflows)
        ('seeds = 1\nenvs = ["RLBasics/GridWorld-v0"]\nalgos = ["n-step-td"]\n'
         "[hyperparams.n-step-td]\nn = inf\n", 5),
    ],
    ids=["merged", "nested-list", "tasks", "quoted-table", "quoted-item", "dotted-in-table",
         "list-item", "partner", "inf"],
)  # fmt: skip
def test_lines_in_other_layouts(text, line):
    with pytest.raises(SweepError, match=rf"^x.toml:{line}: "):
        parse_sweep(text, source="x.toml")


def test_a_bad_sweep_starts_no_run(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(SMALL.replace('"q-learning"', '"qlearning"'))
    store = tmp_path / "store"
    proc = subprocess.run(
        [sys.executable, "-m", "rl_envs.cli", "sweep", str(path), "--out", str(store)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode != 0
    assert f"{path}:3: unknown algo 'qlearning' in algos; valid:" in proc.stderr
    assert not store.exists()


def test_a_local_sweep_stores_one_row_per_run_and_a_rerun_skips_them(tmp_path):
    sweep = parse_sweep(SMALL)
    outcome = run_sweep(sweep, tmp_path / "s", workers=2, progress=False)
    assert (outcome.total, outcome.skipped, len(outcome.ok), outcome.failed) == (4, 0, 4, [])
    rows = Store(tmp_path / "s").rows()
    assert sorted(r["run_id"] for r in rows) == sorted(r.run_id for r in sweep.runs)
    for row in rows:
        assert row["status"] == "ok"
        assert set(REQUIRED_KEYS) <= set(row)
        assert row["config"]["seed"] == row["seed"]
        assert row["curve"] and row["curve"][-1]["timesteps"] == 3000
    assert (tmp_path / "s" / "sweep.toml").read_text() == SMALL
    again = run_sweep(sweep, tmp_path / "s", workers=2, progress=False)
    assert (again.skipped, again.ok, again.failed) == (4, [], [])
    assert Store(tmp_path / "s").rows() == rows  # untouched


def test_results_load_into_pandas_with_one_call(tmp_path):
    sweep = parse_sweep(SMALL)
    run_sweep(sweep, tmp_path / "s", workers=1, progress=False)
    frame = load_results(tmp_path / "s")
    assert len(frame) == 4
    assert list(frame.columns[:6]) == ["run_id", "status", "env_id", "algo", "seed", "variant"]
    assert set(REQUIRED_KEYS) <= set(frame.columns)
    assert frame["normalized_score"].between(-10, 1 + 1e-9).all()
    assert frame.groupby("env_id")["seed"].apply(sorted).to_dict() == {
        "RLBasics/GridWorld-v0": [0, 1],
        "RLBasics/RecyclingRobot-v0": [0, 1],
    }
    with pytest.raises(FileNotFoundError, match="not a sweep store"):
        load_results(tmp_path / "nothing")


def test_a_failed_run_is_recorded_and_retried_by_a_rerun(tmp_path):
    # values are checked before a sweep (below); here, runs that fail inside the learner,
    # as a value no check foresaw would: a sweep built by hand, past the file's checks
    good = list(parse_sweep(SMALL).runs)
    bad = [dataclasses.replace(r, hyperparams={"alpha": -1.0}) for r in good]
    sweep = Sweep(name="s", text=SMALL, runs=tuple(good + bad))
    outcome = run_sweep(sweep, tmp_path / "s", workers=2, progress=False)
    assert len(outcome.ok) == 4 and len(outcome.failed) == 4
    failed = outcome.failed[0]
    assert failed["status"] == "failed"
    assert "alpha must be a finite number in (0, 1], got -1.0" in failed["error"]
    assert "Traceback" in failed["traceback"]
    frame = load_results(tmp_path / "s")
    assert sorted(frame["status"]) == ["failed"] * 4 + ["ok"] * 4
    assert frame.loc[frame["status"] == "failed", "env_id"].notna().all()
    again = run_sweep(sweep, tmp_path / "s", workers=2, progress=False)
    assert (again.skipped, len(again.ok), len(again.failed)) == (4, 0, 4)  # only those redone
    assert len(Store(tmp_path / "s").rows()) == 8


def test_a_bad_value_is_refused_before_the_sweep():
    text = SMALL + "\n[hyperparams.q-learning]\nalpha = [0.5,\n  -1.0]\n"
    expected = r"^s.toml:8: .* alpha must be a finite number in \(0, 1\], got -1.0"
    with pytest.raises(SweepError, match=expected):
        parse_sweep(text, source="s.toml")


def _dies_on_seed_1(config: dict) -> dict:
    if config["seed"] == 1:
        os._exit(9)  # as if killed: the pool breaks
    return run_one(config)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_worker_that_dies_fails_its_run_and_the_sweep_goes_on(workers):
    runs = list(parse_sweep(SMALL.replace("seeds = 2", "seeds = 3")).runs)
    rows = []
    _run_local(runs, workers, rows.append, task=_dies_on_seed_1)
    assert len(rows) == len(runs)  # every run recorded once; the innocent ones redone
    by_seed = {}
    for row in rows:
        by_seed.setdefault(row["config"]["seed"], []).append(row["status"])
    assert by_seed == {0: ["ok", "ok"], 1: ["failed", "failed"], 2: ["ok", "ok"]}
    assert all("worker process died" in r["error"] for r in rows if r["status"] == "failed")


def test_a_worker_that_plans_otherwise_refuses_the_run():
    """A node with other code or hyperparameter files would run something else under the
    same run id: its row fails instead."""
    (run,) = parse_sweep(SMALL.replace("seeds = 2", "seeds = 1")).runs[:1]
    assert run.plan["budget"] == 3000 and run.plan["entry"]["n_timesteps"] == 3000
    config = run.to_dict()
    config["plan"] = {**config["plan"], "eval_freq": 7}
    row = run_one(config)
    assert row["status"] == "failed"
    assert "resolves this run differently from the sweep's driver" in row["error"]


def test_the_run_id_covers_what_the_config_resolves_to():
    (a,) = parse_sweep(SMALL.replace("seeds = 2", "seeds = 1")).runs[:1]
    b = RunConfig(**{**a.to_dict(), "plan": {**a.plan, "budget": 1}})  # another shipped file
    assert (a.run_id != b.run_id) and (a.variant == b.variant) and (a.plan_id != b.plan_id)


def test_rows_judged_by_older_rules_are_not_reused():
    from baselines.truth import JUDGE

    (a,) = parse_sweep(SMALL.replace("seeds = 2", "seeds = 1")).runs[:1]
    assert a.plan["judge"] == JUDGE
    older = RunConfig(**{**a.to_dict(), "plan": {k: v for k, v in a.plan.items() if k != "judge"}})
    assert older.run_id != a.run_id  # a store's pre-tie-rule row is redone, not skipped


def test_rows_are_whole_or_absent(tmp_path):
    store = Store(tmp_path)
    cfg = RunConfig("RLBasics/GridWorld-v0", "q-learning", 0)
    with pytest.raises(TypeError):  # not JSON: nothing may be left behind
        store.write({"run_id": cfg.run_id, "status": "ok", "bad": object()})
    assert list(store.results.iterdir()) == []
    # what a kill during a write leaves (a hidden temporary), and a foreign broken file
    (store.results / f".{cfg.run_id}.json.123.tmp").write_text('{"run_id": "x", "sta')
    (store.results / "broken.json").write_text('{"run_id": "y", "sta')
    assert store.rows() == [] and store.finished() == set()


def test_one_sweep_at_a_time_per_store(tmp_path):
    with (
        Store(tmp_path).lock(),
        pytest.raises(RuntimeError, match="another sweep is writing into"),
    ):
        run_sweep(parse_sweep(SMALL), tmp_path, progress=False)


def test_bad_arguments(tmp_path):
    sweep = parse_sweep(SMALL)
    with pytest.raises(ValueError, match=r"backend must be one of \['local', 'ray'\]"):
        run_sweep(sweep, tmp_path, backend="slurm")
    with pytest.raises(ValueError, match="workers must be a positive integer"):
        run_sweep(sweep, tmp_path, workers=0)
    with pytest.raises(ValueError, match="address is for the ray backend"):
        run_sweep(sweep, tmp_path, address="ray://127.0.0.1:1")


def test_kill_stops_the_workers_at_once(tmp_path):
    """``kill PID`` (the sweep alone, not its workers): the run in flight is stopped, not
    waited for. One quick run and one of 10^6 steps (several seconds)."""
    file = tmp_path / "sweep.toml"
    file.write_text(
        'seeds = 1\nenvs = ["RLBasics/GridWorld-v0"]\nalgos = ["q-learning"]\n'
        "timesteps = [2000, 1000000]\n"
    )
    store = tmp_path / "store"
    proc = subprocess.Popen(
        [sys.executable, "-m", "rl_envs.cli", "sweep", str(file), "--out", str(store),
         "--workers", "2", "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    _wait_for_rows(store, 1, proc)
    start = time.monotonic()
    proc.terminate()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert time.monotonic() - start < 3.0  # the long run alone needs several more seconds
    assert len(Store(store).rows()) == 1


# ---------------------------------------------------------------------------- kill, resume
# eight runs that do not batch (one seed each of eight settings), so that rows come one by one
SLOW_ENOUGH = """\
seeds = 1
envs = ["RLBasics/GridWorld-v0"]
algos = ["q-learning"]
timesteps = 40000

[hyperparams.q-learning]
alpha = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
"""


def _start(file: Path, store: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rl_envs.cli",
            "sweep",
            str(file),
            "--out",
            str(store),
            "--workers",
            "1",
            "--no-progress",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal gives it
    )


def _wait_for_rows(store: Path, n: int, proc: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while len(list((store / "results").glob("*.json"))) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the sweep made no progress"
        time.sleep(0.05)


@pytest.mark.parametrize(
    "sig", [signal.SIGKILL, signal.SIGINT, signal.SIGTERM], ids=["kill -9", "ctrl-c", "kill"]
)
def test_an_interrupted_sweep_resumes_and_runs_every_run_exactly_once(tmp_path, sig):
    file = tmp_path / "sweep.toml"
    file.write_text(SLOW_ENOUGH)
    store = tmp_path / "store"
    proc = _start(file, store)
    _wait_for_rows(store, 3, proc)
    os.killpg(proc.pid, sig)  # the sweep and its workers, as Ctrl-C in a terminal
    _, err = proc.communicate(timeout=60)
    if sig != signal.SIGKILL:
        assert proc.returncode == 130
        assert "interrupted; finished runs are stored" in err
    first = {r["run_id"]: r for r in Store(store).rows()}
    assert 3 <= len(first) < 8
    assert all(r["status"] == "ok" for r in first.values())

    proc = _start(file, store)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert f"{len(first)} finished before, {8 - len(first)} run now (" in out
    rows = Store(store).rows()
    expected = sorted(r.run_id for r in parse_sweep(SLOW_ENOUGH).runs)
    assert sorted(r["run_id"] for r in rows) == expected
    files = sorted(p.name for p in (store / "results").iterdir())
    assert files == sorted(f"{i}.json" for i in expected)  # no temporaries left
    for row in rows:  # the rows of the first sweep were not redone
        if row["run_id"] in first:
            assert row == first[row["run_id"]]


def test_the_commands(tmp_path, capsys):
    from rl_envs.cli import main

    file = tmp_path / "small.toml"
    file.write_text(SMALL)
    store = tmp_path / "store"
    assert main(["sweep", str(file), "--out", str(store), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert out.count("todo  ") == 4 and f"4 runs, 4 to do; store {store}" in out
    assert not store.exists()
    assert main(["sweep", str(file), "--out", str(store), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "small: 4 runs: 0 finished before, 4 run now (4 ok, 0 failed)" in out
    assert f"next: rlbasics report {store}" in out
    assert main(["report", str(store), "--reps", "500"]) == 0
    out = capsys.readouterr().out
    assert "RLBasics/GridWorld-v0   (exact optimal return 17.3286)" in out
    assert "q-learning" in out and "score IQM [95% CI]" in out
    assert "wrote" in out and "scores.png" in out and "curves.png" in out
    assert main(["report", str(store), "--reps", "500", "--json", "--no-plots"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["runs"] for r in rows] == [2, 2]
    with pytest.raises(SystemExit, match="not a sweep store"):
        main(["report", str(tmp_path / "nothing")])
    with pytest.raises(SystemExit, match="cannot read the sweep file"):
        main(["sweep", str(tmp_path / "missing.toml")])


def test_report_without_the_sweep_extra_says_how_to_get_it(monkeypatch, tmp_path):
    from rl_envs.cli import main

    monkeypatch.setitem(sys.modules, "arch", None)  # as if not installed
    monkeypatch.setitem(sys.modules, "arch.bootstrap", None)
    with pytest.raises(SystemExit, match=r"needs the sweep extra .*-e '\.\[sweep\]'"):
        main(["report", str(tmp_path)])


def test_the_first_unused_hyperparams_table_in_file_order_is_named():
    """Several top-level tables for algos no grid runs: the first one in the file is named,
    whatever the hash seed (the check walked a set: sarsa or td0 by PYTHONHASHSEED)."""
    text = SMALL + "\n[hyperparams.td0]\nalpha = 0.2\n[hyperparams.sarsa]\nalpha = 0.2\n"
    code = (
        "import sys\nfrom baselines.sweep import SweepError, parse_sweep\n"
        "try:\n    parse_sweep(sys.stdin.read(), source='s.toml')\n"
        "except SweepError as exc:\n    print(exc)\n"
    )
    seen = set()
    for seed in range(6):
        out = subprocess.run(
            [sys.executable, "-c", code],
            input=text,
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "PYTHONHASHSEED": str(seed)},
        )
        seen.add(out.stdout.strip())
    assert seen == {"s.toml:6: hyperparams for td0, which no grid runs"}


@pytest.mark.parametrize(
    ("setting", "shown"),
    [
        ("timesteps = 2026-12-15", "datetime.date(2026, 12, 15)"),
        ("eval_freq = 07:32:00", "datetime.time(7, 32)"),
        ("tasks = 2026-12-15T07:32:00", "datetime.datetime(2026, 12, 15, 7, 32)"),
    ],
)
def test_a_toml_date_is_refused_at_its_line(setting, shown):
    """TOML dates and times were taken as values and crashed the plan with a traceback
    (TypeError: Object of type date is not JSON serializable)."""
    text = 'envs = ["RLBasics/GridWorld-v0"]\nalgos = ["q-learning"]\nseeds = 1\n' + setting + "\n"
    key = setting.split(" ")[0]
    with pytest.raises(SweepError) as info:
        parse_sweep(text, source="d.toml")
    assert str(info.value).startswith(f"d.toml:4: {key} must be a positive integer, got {shown}")


# ---------------------------------------------------------------------------- batched seeds
#: Runs that differ only in their seed, of batched learners, and two that cannot batch.
BATCHES = """\
seeds = 3

[[grid]]
envs = ["RLBasics/CliffRoom-v0", "RLBasics/RecyclingRobot-v0"]
algos = ["sarsa", "mc-control"]
timesteps = 2000
eval_freq = 500

[[grid]]
envs = ["RLBasics/TicTacToe-v0"]
algos = ["afterstate-td"]
timesteps = 300
"""

#: What differs between a batch's row and the row of the same run alone: when and where.
TIMES = ("started_at", "finished_at", "run_seconds", "wall_seconds", "pid", "host")


def _untimed(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in TIMES}


def test_seeds_of_one_batched_learner_run_together():
    runs = list(parse_sweep(BATCHES).runs)
    units = batch_units(runs, workers=1)
    batches = [u for u in units if isinstance(u, RunBatch)]
    alone = [u for u in units if not isinstance(u, RunBatch)]
    assert [len(b.runs) for b in batches] == [3, 3, 3, 3]  # env x algo, their seeds
    assert [u.algo for u in alone] == ["afterstate-td"] * 3  # not a batched learner
    every = [r.run_id for b in batches for r in b.runs] + [u.run_id for u in alone]
    assert sorted(every) == sorted(r.run_id for r in runs)
    for batch in batches:  # one learner, one env, one setting: only the seed differs
        assert len({(r.env_id, r.algo, r.plan_id) for r in batch.runs}) == 1
        assert sorted(r.seed for r in batch.runs) == [0, 1, 2]
    three = [r for r in runs if r.algo == "sarsa" and r.env_id.endswith("CliffRoom-v0")]
    assert [len(u.runs) for u in batch_units(three, workers=1)] == [3]
    split = batch_units(three, workers=2)  # one group, two workers: one task each
    assert [len(u.runs) if isinstance(u, RunBatch) else 1 for u in split] == [2, 1]


def test_a_batch_stores_the_rows_its_runs_store_alone():
    runs = [r for r in parse_sweep(BATCHES).runs if r.algo == "sarsa"][:3]
    batched = run_batch([r.to_dict() for r in runs])
    alone = [run_one(r.to_dict()) for r in runs]
    assert [_untimed(b) for b in batched] == [_untimed(a) for a in alone]
    assert all(b["status"] == "ok" for b in batched)


def test_a_batch_that_cannot_run_falls_back_to_its_runs_alone():
    runs = [r for r in parse_sweep(BATCHES).runs if r.algo == "sarsa"][:2]
    configs = [r.to_dict() for r in runs]
    configs[1]["plan"] = {**configs[1]["plan"], "eval_freq": 7}  # another driver's plan
    rows = run_batch(configs)
    assert [r["status"] for r in rows] == ["ok", "failed"]
    assert "resolves this run differently" in rows[1]["error"]


def test_a_batched_sweep_reports_what_the_runs_alone_report(tmp_path):
    """The same sweep through batches and run by run: equal rows (but their times) and the
    same report."""
    from baselines.report import summarize
    from baselines.sweep import load_results

    sweep = parse_sweep(BATCHES)
    run_sweep(sweep, tmp_path / "batched", workers=2, progress=False)
    rows = []
    _run_local(list(sweep.runs), 2, rows.append, task=run_one)  # every run alone
    alone = Store(tmp_path / "alone")
    with alone.lock():
        for row in rows:
            alone.write(row)
    batched = {r["run_id"]: _untimed(r) for r in Store(tmp_path / "batched").rows()}
    assert batched == {r["run_id"]: _untimed(r) for r in rows}
    a = summarize(load_results(tmp_path / "batched"), reps=200)
    b = summarize(load_results(tmp_path / "alone"), reps=200)
    assert a.drop(columns=[c for c in a.columns if "second" in c]).equals(
        b.drop(columns=[c for c in b.columns if "second" in c])
    )


@pytest.mark.parametrize(
    "path",
    sorted((Path(__file__).resolve().parents[1] / "sweeps").glob("*.toml")),
    ids=lambda p: p.name,
)
def test_every_shipped_sweep_file_plans(path):
    # every run of the file goes through compare's own checks (plan_run) when it is loaded
    sweep = load_sweep(path)
    assert sweep.runs and all(run.algo in ALGOS for run in sweep.runs)

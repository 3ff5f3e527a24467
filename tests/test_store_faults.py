"""Faults and hostile input for sweeps and their store (issue 16): a killed driver leaves no
process behind; a bad, empty, non-UTF-8 or copied row file is named, skipped and redone,
never deleted; every value of a sweep file goes through the CLI's checker; a sweep's size is
checked before memory is spent; a store belongs to one sweep file; a full disk stops the
sweep with its rows intact. Each test failed before the fix it pins."""

from __future__ import annotations

import errno
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest

from baselines.report import write_report
from baselines.sweep import MAX_RUNS, Store, SweepError, load_sweep, parse_sweep, run_sweep

#: Two quick runs (about a second each): the store the tests below damage.
TWO = """\
seeds = 2
envs = ["RLBasics/GridWorld-v0"]
algos = ["q-learning"]
timesteps = 2000
"""


@pytest.fixture(scope="module")
def base_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("base") / "store"
    run_sweep(parse_sweep(TWO), root, workers=1, progress=False)
    return root


@pytest.fixture
def store(base_store: Path, tmp_path: Path) -> Path:
    root = tmp_path / "store"
    shutil.copytree(base_store, root)
    return root


def _ids(sweep_text: str = TWO) -> list[str]:
    return sorted(r.run_id for r in parse_sweep(sweep_text).runs)


def _report(store: Path):
    return write_report(store, reps=200, plots=False)


# ---------------------------------------------------------------------------- bad rows
def _not_its_digest(row: dict) -> dict:
    return {**row, "config": {**row["config"], "seed": 5}}  # edited: the id is not its digest


BAD_ROWS = {
    "null": (b"null\n", "not a row: a JSON null, not an object"),
    "non-utf8": (b'{"run_id": "\xff\xfe"}', "not UTF-8 text (byte 0xff at position 12)"),
    "empty": (b"", "empty"),
    "truncated": (b'{"run_id": "GridWorld-v0.q-learning.seed0.', "not JSON (Unterminated string"),
    "list": (b"[1, 2]", "not a row: a JSON list, not an object"),
    "missing-keys": (b'{"run_id": "x", "status": "ok"}', "missing keys: variant, config, env_id"),
    "bad-status": (lambda r: {**r, "status": "done"}, "status must be 'ok' or 'failed'"),
    "bad-type": (lambda r: {**r, "seed": "0"}, "seed must be a JSON integer, got '0'"),
    "metric-type": (lambda r: {**r, "normalized_score": "high"}, "normalized_score must be a"),
    "not-its-digest": (_not_its_digest, "is not its config's"),
    "other-run": (lambda r: {**r, "seed": 1}, "seed 1 is not its config's (0)"),
    # before: accepted; the report grouped the run under a variant of its own
    "bogus-variant": (lambda r: {**r, "variant": "bogus"}, "variant 'bogus' is not its config"),
    # before: accepted, the run counted in `runs` and its score left out of the IQM
    "nan-score": (lambda r: {**r, "normalized_score": float("nan")}, "normalized_score must be "
                  "a finite number or null (compare's is), got nan"),
    "inf-score": (lambda r: {**r, "normalized_score": float("inf")}, "got inf"),
    "inf-curve": (lambda r: {**r, "curve": [{**r["curve"][0], "normalized_score": -math.inf}]},
                  "curve: normalized_score must be a finite number or null, got -inf"),
    # before: accepted
    "negative-steps": (lambda r: {**r, "timesteps": -1}, "timesteps must be a positive integer"),
    "zero-steps": (lambda r: {**r, "timesteps": 0}, "timesteps must be a positive integer, got 0"),
}  # fmt: skip


def _damage(path: Path, how) -> None:
    if callable(how):
        path.write_text(json.dumps(how(json.loads(path.read_text()))))
    else:
        path.write_bytes(how)


@pytest.mark.parametrize("kind", list(BAD_ROWS))
def test_a_bad_row_file_is_named_and_skipped_by_the_report(store, kind):
    """Before: null and a list gave AttributeError/KeyError, non-UTF-8 UnicodeDecodeError,
    a row without keys an AttributeError, and empty or truncated files were left out
    without a word."""
    how, why = BAD_ROWS[kind]
    victim = store / "results" / f"{_ids()[0]}.json"
    _damage(victim, how)
    rows, skipped = Store(store).scan()
    assert list(rows) == _ids()[1:]
    assert [name for name, _ in skipped] == [victim.name]
    assert why in skipped[0][1], skipped
    report = _report(store)
    assert report.summary["runs"].tolist() == [1]  # the bad file is not counted
    assert f"skipped 1 files of {store / 'results'} that are not valid rows" in report.text
    (line,) = [x for x in report.text.splitlines() if x.startswith(f"  {victim.name}: ")]
    assert why in line
    assert report.skipped == tuple(skipped)


def test_report_json_names_a_skipped_file_on_stderr(store, tmp_path, capsys):
    """Before: ``report --json`` printed the summary only, so a skipped file went unsaid."""
    from rl_envs.cli import main

    victim = store / "results" / f"{_ids()[0]}.json"
    _damage(victim, b"null\n")
    assert main(["report", str(store), "--json", "--reps", "200", "--no-plots",
                 "--out", str(tmp_path / "r")]) == 0  # fmt: skip
    out, err = capsys.readouterr()
    assert [row["runs"] for row in json.loads(out)] == [1]  # stdout: pure JSON, 1 run counted
    assert f"rlbasics: skipped {victim.name}: not a row: a JSON null" in err


def test_the_sweep_moves_bad_files_aside_and_redoes_their_runs(store, capsys):
    """Before: the resume died of the first bad file (AttributeError, UnicodeDecodeError);
    a truncated row was silently redone and the bad file overwritten."""
    first, second = (store / "results" / f"{i}.json" for i in _ids())
    _damage(first, b"null\n")
    _damage(second, b"\xff\xfe")
    junk = store / "results" / ".x.json.123.tmp"  # what a killed write leaves
    junk.write_text('{"run_')
    (store / "quarantine").mkdir()
    (store / "quarantine" / first.name).write_text("an older one")  # never overwritten
    outcome = run_sweep(parse_sweep(TWO), store, workers=1, progress=False)
    assert (outcome.skipped, len(outcome.ok)) == (0, 2)
    assert sorted(name for name, _ in outcome.quarantined) == sorted(
        [first.name, second.name, junk.name]
    )
    assert "moved 3 files that are not valid rows" in capsys.readouterr().err
    assert sorted(p.name for p in (store / "results").iterdir()) == [first.name, second.name]
    assert Store(store).scan()[1] == []  # every file a valid row again, once each
    quarantine = store / "quarantine"
    assert (quarantine / first.name).read_text() == "an older one"
    assert (quarantine / f"{first.name}.1").read_bytes() == b"null\n"  # kept, byte for byte
    assert (quarantine / second.name).read_bytes() == b"\xff\xfe"
    assert (quarantine / junk.name).read_text() == '{"run_'
    log = (quarantine / "README.txt").read_text()
    assert f"results/{second.name} -> quarantine/{second.name}: not UTF-8 text" in log
    assert _report(store).summary["runs"].tolist() == [2]


def _dry_run(store: Path, text: str, capsys, tmp_path: Path) -> str:
    from rl_envs.cli import main

    file = tmp_path / "planned.toml"
    file.write_text(text)
    assert main(["sweep", str(file), "--out", str(store), "--dry-run"]) == 0
    return capsys.readouterr().out


def test_dry_run_and_load_results_do_not_move_anything(store, tmp_path, capsys):
    """Before: the test read Store.finished() only; --dry-run said nothing of the file the
    sweep would move (it printed "2 runs, 1 to do" and no more)."""
    from baselines.sweep import load_results

    victim = store / "results" / f"{_ids()[0]}.json"
    victim.write_text("null")
    before = sorted(p.name for p in store.rglob("*"))
    out = _dry_run(store, TWO, capsys, tmp_path)
    assert f"todo  {_ids()[0]}  timesteps=2000" in out
    assert f"done  {_ids()[1]}  timesteps=2000" in out
    assert f"would move 1 files to {store / 'quarantine'}/ (not valid rows" in out
    assert f"  {victim.name}: not a row: a JSON null, not an object" in out
    assert out.endswith(f"2 runs, 1 to do; store {store}\n")
    assert load_results(store)["run_id"].tolist() == _ids()[1:]
    assert victim.read_text() == "null" and not (store / "quarantine").exists()
    assert sorted(p.name for p in store.rglob("*")) == before  # nothing written either
    # and the sweep does what the dry run said: it moves that file and runs that one run
    outcome = run_sweep(parse_sweep(TWO), store, workers=1, progress=False)
    assert (outcome.skipped, outcome.ok) == (1, [_ids()[0]])
    assert [name for name, _ in outcome.quarantined] == [victim.name]


def test_dry_run_refuses_what_the_sweep_refuses(store, tmp_path, capsys):
    """Before: with another sweep file, --dry-run printed "1 runs, 1 to do" and exited 0,
    where the sweep refused the store."""
    from rl_envs.cli import main

    other = TWO.replace("seeds = 2", "seeds = [1, 5]")  # seed 0's stored run not named
    file = tmp_path / "other.toml"
    file.write_text(other)
    for dry_run in (["--dry-run"], []):
        with pytest.raises(SystemExit) as info:
            main(["sweep", str(file), "--out", str(store), "--no-progress", *dry_run])
        message = str(info.value)
        assert f"is the store of another sweep file: its sweep.toml differs from {file}" in (
            message
        )
        assert message.startswith("rlbasics: the sweep would refuse: " if dry_run else "rlb")
    assert (store / "sweep.toml").read_text() == TWO
    assert sorted(p.stem for p in (store / "results").iterdir()) == _ids()  # nothing ran


# ---------------------------------------------------------------------------- not rows
def test_only_row_files_are_moved_and_other_entries_are_left_alone(store, capsys):
    """Before: .DS_Store, notes.txt, X.json.bak and a folder in results/ were moved into
    quarantine/ by every sweep."""
    results = store / "results"
    others = [".DS_Store", "notes.txt", f"{_ids()[0]}.json.bak", "old"]
    for name in others[:3]:
        (results / name).write_text("mine")
    (results / "old").mkdir()
    (results / "old" / "a.json").write_text("{}")
    bad = results / "junk.json"
    bad.write_text("[]")
    report = _report(store)
    assert report.summary["runs"].tolist() == [2]
    skipped = dict(report.skipped)
    for name in others[:3]:
        assert skipped[name] == "not a row file, ignored (rows are files <run_id>.json)"
    assert skipped["old"] == "a directory, ignored (rows are files <run_id>.json)"
    assert skipped["junk.json"] == "not a row: a JSON list, not an object"
    outcome = run_sweep(parse_sweep(TWO), store, workers=1, progress=False)
    assert [name for name, _ in outcome.quarantined] == ["junk.json"]
    assert all((results / name).exists() for name in others)
    assert (results / "old" / "a.json").read_text() == "{}"
    assert sorted(p.name for p in (store / "quarantine").iterdir()) == ["README.txt", "junk.json"]
    outcome = run_sweep(parse_sweep(TWO), store, workers=1, progress=False)
    assert outcome.quarantined == []  # and the next sweep moves nothing


# ---------------------------------------------------------------------------- copies
def test_a_copied_row_is_counted_once_and_named(store):
    """Before: ``cp X.json "X (copy).json"`` made the report count 3 runs for 2 seeds."""
    original = store / "results" / f"{_ids()[0]}.json"
    copy = original.with_name(f"{original.stem} (copy).json")
    shutil.copy(original, copy)
    report = _report(store)
    assert report.summary["runs"].tolist() == [2]
    assert f"  {copy.name}: a copy of {original.name} (counted once, as {original.name})" in (
        report.text
    )
    # a copy that differs: the file the sweep wrote (named by the run id) is the one counted
    row = json.loads(original.read_text())
    copy.write_text(json.dumps({**row, "normalized_score": -5.0}))
    report = _report(store)
    assert report.summary["runs"].tolist() == [2]
    assert "but differs from it: only" in dict(report.skipped)[copy.name]
    assert report.summary["score_iqm"].iloc[0] > -5.0 / 2  # the copy's score is not in it
    # the next sweep moves the copy aside and redoes nothing
    outcome = run_sweep(parse_sweep(TWO), store, workers=1, progress=False)
    assert (outcome.skipped, outcome.ok) == (2, [])
    assert [name for name, _ in outcome.quarantined] == [copy.name]
    assert (store / "quarantine" / copy.name).exists()


def test_a_copy_of_a_missing_row_is_not_counted_and_the_run_redone(store):
    original = store / "results" / f"{_ids()[0]}.json"
    renamed = original.with_name("renamed.json")
    original.rename(renamed)
    rows, skipped = Store(store).scan()
    assert list(rows) == _ids()[1:]
    assert "under another name" in dict(skipped)["renamed.json"]
    assert _report(store).summary["runs"].tolist() == [1]  # not counted
    outcome = run_sweep(parse_sweep(TWO), store, workers=1, progress=False)
    assert (outcome.skipped, outcome.ok) == (1, [_ids()[0]])  # the run is redone
    assert [name for name, _ in outcome.quarantined] == ["renamed.json"]
    assert (store / "quarantine" / "renamed.json").exists() and not renamed.exists()
    assert sorted(Store(store).scan()[0]) == _ids() and Store(store).scan()[1] == []


# ---------------------------------------------------------------------------- the file
@pytest.mark.parametrize(
    ("old", "new", "line", "message"),
    [
        # before: accepted, a second variant "timesteps=1000.0" (the CLI refuses 1e3)
        ("timesteps = 2000", "timesteps = 1e3", 4, "must be a positive integer, got 1000.0"),
        ("timesteps = 2000", "timesteps = [2000,\n  3e3]", 4, "positive integer, got 3000.0"),
        ("timesteps = 2000", "eval_freq = 100.0", 4, "eval_freq must be a positive integer, got 1"),
        ("timesteps = 2000", "tasks = 2.0", 4, "tasks must be a positive integer, got 2.0"),
        # before: accepted, then failed in the learners (SB3 takes seeds < 2**32)
        ("seeds = 2", "seeds = [0, 4294967296]", 1, "seeds must be an integer in 0..4294967295"),
        ("seeds = 2", "seeds = [0,\n  -1]", 2, "seeds must be an integer in 0..4294967295, got -1"),
        ("seeds = 2", "seeds = [1.0]", 1, "seeds must be an integer in 0..4294967295, got 1.0"),
        ("seeds = 2", "seeds = 2.0", 1, "seeds must be a count in 1..4294967296 (seeds 0..n-1)"),
        ("seeds = 2", "seeds = []", 1, "or a non-empty list of seeds in 0..4294967295, got []"),
    ],
)  # fmt: skip
def test_every_number_of_the_file_goes_through_the_clis_checker(old, new, line, message):
    assert old in TWO
    with pytest.raises(SweepError) as info:
        parse_sweep(TWO.replace(old, new), source="s.toml")
    assert str(info.value).startswith(f"s.toml:{line}: "), info.value
    assert message in str(info.value)


def test_a_sweep_file_that_is_not_utf8_is_refused_with_its_line(tmp_path):
    path = tmp_path / "s.toml"
    path.write_bytes(TWO.encode() + b"# caf\xe9\n")
    with pytest.raises(SweepError, match=r"s.toml:5: not UTF-8 text .* byte 0xe9 at position 88"):
        load_sweep(path)


def test_a_byte_order_mark_is_dropped(tmp_path):
    """Before: a UTF-8 BOM at the start (some Windows editors write one) was
    ``s.toml:1: not TOML: Invalid statement (at line 1, column 1)``."""
    path = tmp_path / "s.toml"
    path.write_bytes(b"\xef\xbb\xbf" + TWO.encode())
    sweep = load_sweep(path)
    assert sweep.text == TWO and [r.run_id for r in sweep.runs] == _ids()
    path.write_bytes(b"\xef\xbb\xbf" + TWO.encode() + b"# caf\xe9\n")
    with pytest.raises(SweepError, match=r"s.toml:5: not UTF-8 text .* byte 0xe9 at position 91"):
        load_sweep(path)


def test_a_huge_sweep_is_refused_before_memory_is_spent():
    """Before: ``seeds = 1000000000`` filled 24 GB in planning until the kernel killed it;
    now the count comes from the grid's sizes, before any list."""
    text = TWO.replace("seeds = 2", "seeds = 1000000000")
    start = time.perf_counter()
    with pytest.raises(SweepError) as info:
        parse_sweep(text, source="s.toml")
    assert time.perf_counter() - start < 1.0
    message = str(info.value)
    assert message.startswith("s.toml:1: the sweep names 1,000,000,000 runs")
    assert f"more than MAX_RUNS = {MAX_RUNS:,} per sweep file" in message
    assert "split it into several sweep files" in message and "RLBASICS_MAX_RUNS" in message


def test_the_limit_counts_every_grid_and_is_raised_by_the_environment(monkeypatch):
    """Before: ``seeds = 100000`` planned 400,000 runs without a word (in 44 s)."""
    assert MAX_RUNS == 100_000
    text = (
        'seeds = 25001\nenvs = ["RLBasics/GridWorld-v0", "RLBasics/RecyclingRobot-v0"]\n'
        'algos = ["q-learning", "sarsa"]\n'
    )
    with pytest.raises(SweepError, match=r"^s.toml:1: the sweep names 100,004 runs"):
        parse_sweep(text, source="s.toml")
    monkeypatch.setenv("RLBASICS_MAX_RUNS", "12")
    two_grids = TWO.replace("seeds = 2", "seeds = 3") + (
        '[[grid]]\nenvs = ["RLBasics/GridWorld-v0"]\nalgos = ["q-learning"]\n'
        "[grid.hyperparams.q-learning]\nalpha = [0.1, 0.2, 0.3]\n"
    )  # 0 + 3 alphas x 3 seeds = 9 runs: accepted
    assert len(parse_sweep(two_grids).runs) == 9
    monkeypatch.setenv("RLBASICS_MAX_RUNS", "8")
    with pytest.raises(SweepError, match=r"names 9 runs .* more than MAX_RUNS = 8"):
        parse_sweep(two_grids)
    monkeypatch.setenv("RLBASICS_MAX_RUNS", "many")
    with pytest.raises(SweepError, match="RLBASICS_MAX_RUNS must be a positive integer"):
        parse_sweep(TWO)


@pytest.mark.parametrize("value", ["abc", "0", "-5", "1.5"])
@pytest.mark.parametrize("dry_run", [True, False])
def test_a_bad_max_runs_variable_is_one_line(tmp_path, monkeypatch, value, dry_run):
    """Before: ``RLBASICS_MAX_RUNS=abc rlbasics sweep t.toml --dry-run`` was a traceback
    (a plain ValueError that cmd_sweep did not catch)."""
    from rl_envs.cli import main

    file = tmp_path / "t.toml"
    file.write_text(TWO)
    monkeypatch.setenv("RLBASICS_MAX_RUNS", value)
    argv = ["sweep", str(file), "--out", str(tmp_path / "s"), "--no-progress"]
    with pytest.raises(SystemExit) as exc:
        main(argv + ["--dry-run"] * dry_run)
    assert str(exc.value) == (
        "rlbasics: the environment variable RLBASICS_MAX_RUNS must be a positive integer "
        f"(the most runs of one sweep file), got {value!r}"
    )
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize(
    ("extra", "line"),
    [
        # before: line 1 (seeds) for a sweep that six alphas made too big
        ("[hyperparams.q-learning]\nalpha = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]\n", 6),
        # a second grid without lists crosses the limit: the grid's own line
        ("[[grid]]\nseeds = 2\n[[grid]]\nenvs = ['RLBasics/RecyclingRobot-v0']\n", 7),
    ],
)
def test_the_limit_cites_the_list_that_made_the_sweep_too_big(monkeypatch, extra, line):
    monkeypatch.setenv("RLBASICS_MAX_RUNS", "2")
    text = TWO.replace("seeds = 2", "seeds = 1") + extra
    with pytest.raises(SweepError, match=rf"^s.toml:{line}: the sweep names \d+ runs"):
        parse_sweep(text, source="s.toml")


# ---------------------------------------------------------------------------- sweep.toml
def test_another_sweep_file_is_refused_and_the_same_one_resumes(store):
    """Before: another file silently replaced the store's sweep.toml and pooled its runs."""
    other = parse_sweep(TWO.replace("seeds = 2", "seeds = [1, 2]"), source="other.toml")
    with pytest.raises(RuntimeError) as info:
        run_sweep(other, store, workers=1, progress=False)
    message = str(info.value)
    assert f"{store} is the store of another sweep file: its sweep.toml differs from " in message
    assert f"other.toml, which does not name 1 of its stored runs (e.g. {_ids()[0]};" in message
    assert "--out DIR" in message and "rename" in message
    assert (store / "sweep.toml").read_text() == TWO
    assert sorted(p.stem for p in (store / "results").iterdir()) == _ids()  # nothing ran
    # the same file, reformatted and commented, is the same sweep: it resumes
    same = parse_sweep("# again\n" + TWO.replace(" = ", "="), source="again.toml")
    outcome = run_sweep(same, store, workers=1, progress=False)
    assert (outcome.skipped, outcome.ok) == (2, [])
    assert sorted(p.name for p in store.glob("sweep*")) == ["sweep.toml"]
    # moved aside as the message says, the other file runs into the store
    (store / "sweep.toml").rename(store / "sweep.old.toml")
    outcome = run_sweep(other, store, workers=1, progress=False)
    assert (outcome.skipped, len(outcome.ok)) == (1, 1)


def test_an_edited_sweep_file_that_adds_runs_resumes_and_keeps_the_old_file(store):
    """Before: ``seeds = 2`` edited to ``seeds = 4`` was refused unless sweep.toml was
    renamed by hand. A file naming every stored run now resumes: only the new runs run,
    it becomes sweep.toml, and the old one is kept as sweep.1.toml."""
    four = TWO.replace("seeds = 2", "seeds = 4")
    outcome = run_sweep(parse_sweep(four), store, workers=1, progress=False)
    assert outcome.skipped == 2
    assert sorted(outcome.ok) == sorted(set(_ids(four)) - set(_ids()))
    assert (store / "sweep.toml").read_text() == four
    assert (store / "sweep.1.toml").read_text() == TWO
    assert sorted(Store(store).scan()[0]) == _ids(four)
    # a file that drops a stored run (seed 3) is refused, and nothing changes
    three = TWO.replace("seeds = 2", "seeds = 3")
    with pytest.raises(RuntimeError, match="does not name 1 of its stored runs"):
        run_sweep(parse_sweep(three), store, workers=1, progress=False)
    assert (store / "sweep.toml").read_text() == four
    assert sorted(p.name for p in store.glob("sweep*")) == ["sweep.1.toml", "sweep.toml"]
    # back to the old file plus one more seed: the history grows, nothing is deleted
    five = TWO.replace("seeds = 2", "seeds = 5")
    assert len(run_sweep(parse_sweep(five), store, workers=1, progress=False).ok) == 1
    assert (store / "sweep.2.toml").read_text() == four
    assert (store / "sweep.1.toml").read_text() == TWO


def _no_ray_cluster(monkeypatch) -> None:
    """Ray's own answer to ``--address auto`` with no cluster (Ray not imported: fast)."""

    def init(address=None, **kwargs):
        raise ConnectionError("Could not find any running Ray instance. Please specify the one")

    fake = types.SimpleNamespace(init=init, shutdown=lambda: None)
    monkeypatch.setitem(sys.modules, "ray", fake)


def test_a_failing_ray_address_touches_nothing(store, tmp_path, monkeypatch):
    """Before: ``--address auto`` with no cluster wrote the new sweep.toml (and made the
    store's folder) before Ray said there was none."""
    _no_ray_cluster(monkeypatch)
    fresh = tmp_path / "fresh"
    with pytest.raises(ConnectionError, match="Could not find any running Ray instance"):
        run_sweep(parse_sweep(TWO), fresh, backend="ray", address="auto", progress=False)
    assert not fresh.exists()
    (store / "results" / f"{_ids()[0]}.json").unlink()  # one run to do
    before = {p: p.read_bytes() for p in store.rglob("*") if p.is_file()}
    with pytest.raises(ConnectionError):
        run_sweep(parse_sweep(TWO), store, backend="ray", address="auto", progress=False)
    assert {p: p.read_bytes() for p in store.rglob("*") if p.is_file()} == before


# ---------------------------------------------------------------------------- full disk
def test_a_full_disk_stops_the_sweep_with_its_rows_intact(tmp_path, monkeypatch):
    """No small tmpfs can be mounted here: the disk fills (ENOSPC) at the fsync of the
    second row, with its temporary file half written."""
    text = TWO.replace("seeds = 2", "seeds = 3")
    store = tmp_path / "store"
    results = store / "results"
    real_fsync, calls = os.fsync, []

    def fsync(fd: int) -> None:
        if list(results.glob(".*.tmp")):  # a row's temporary file is being written
            calls.append(fd)
            if len(calls) == 2:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(OSError) as info:
        run_sweep(parse_sweep(text), store, workers=1, progress=False)
    assert info.value.errno == errno.ENOSPC
    assert "cannot store the row of GridWorld-v0.q-learning.seed" in str(info.value)
    assert "No space left on device; the sweep stopped; the rows stored before are intact" in (
        str(info.value)
    )
    assert "run the same command again" in str(info.value)
    names = [p.name for p in results.iterdir()]
    assert len(names) == 1 and not names[0].startswith(".")  # no partial row left
    (kept,) = Store(store).rows()
    monkeypatch.setattr(os, "fsync", real_fsync)
    outcome = run_sweep(parse_sweep(text), store, workers=1, progress=False)
    assert (outcome.skipped, len(outcome.ok)) == (1, 2)
    assert sorted(p.stem for p in results.iterdir()) == _ids(text)
    assert Store(store).scan()[0][kept["run_id"]] == kept  # untouched


def test_a_full_disk_at_the_sweep_file_says_what_failed(tmp_path, monkeypatch):
    """Before: ``rlbasics: [Errno 28] No space left on device`` (no file named)."""
    from baselines.sweep import store as module

    real = module._write_durably

    def full(path: Path, text: str) -> None:
        if path.name == "sweep.toml":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(path, text)

    monkeypatch.setattr(module, "_write_durably", full)
    store = tmp_path / "store"
    with pytest.raises(OSError) as info:
        run_sweep(parse_sweep(TWO), store, workers=1, progress=False)
    assert info.value.errno == errno.ENOSPC
    assert str(info.value) == (
        f"[Errno 28] cannot write the store's sweep file {store / 'sweep.toml'}: No space left "
        "on device; no run has started: make room and run the same command again"
    )
    assert not (store / "results").exists()


def test_an_out_that_cannot_be_made_names_the_store(tmp_path):
    """Before: ``sweep t.toml --out /proc/x`` said ``rlbasics: [Errno 2] No such file or
    directory: '/proc/x'``, naming neither --out nor the store."""
    from rl_envs.cli import main

    file = tmp_path / "t.toml"
    file.write_text(TWO)
    (tmp_path / "a-file").write_text("")
    out = tmp_path / "a-file" / "store"
    with pytest.raises(SystemExit) as info:
        main(["sweep", str(file), "--out", str(out), "--no-progress"])
    assert str(info.value) == (
        f"rlbasics: [Errno 20] cannot make the store {out} (--out): Not a directory"
    )


# ---------------------------------------------------------------------------- kill -9
def _children(pid: int) -> list[int]:
    out: list[int] = []
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            out += map(int, Path(f"/proc/{pid}/task/{task}/children").read_text().split())
    except OSError:
        pass
    return out


def _descendants(pid: int) -> list[int]:
    found, stack = [], [pid]
    while stack:
        for child in _children(stack.pop()):
            found.append(child)
            stack.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")  # a zombie has exited; whoever adopted it reaps it


#: Two runs of a few seconds each, both in flight on two workers.
SLOW = """\
seeds = 2
envs = ["RLBasics/GridWorld-v0"]
algos = ["q-learning"]
timesteps = 40000
"""


@pytest.mark.slow
@pytest.mark.skipif(
    not Path(f"/proc/self/task/{os.getpid()}/children").exists(),
    reason="needs Linux's /proc/PID/task/TID/children to find the workers",
)
@pytest.mark.parametrize("watch", ["prctl and pipe", "pipe only"])
def test_kill_9_of_the_driver_leaves_no_process_and_the_sweep_resumes(tmp_path, watch):
    """Before: after ``kill -9`` of the sweep alone, its 2 workers and the resource tracker
    lived on (PPID 1), 3 of 3 still alive 15 s later. Now all are gone within ~0.1 s. With
    the prctl watch left out (PIPE_WATCH_ONLY: macOS's case), the pipe alone ends them."""
    from baselines.sweep import PIPE_WATCH_ONLY

    file = tmp_path / "slow.toml"
    file.write_text(SLOW)
    store = tmp_path / "store"
    argv = [sys.executable, "-m", "rl_envs.cli", "sweep", str(file), "--out", str(store),
            "--workers", "2", "--no-progress"]  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k != PIPE_WATCH_ONLY}
    if watch == "pipe only":
        env[PIPE_WATCH_ONLY] = "1"
    log = (tmp_path / "out.txt").open("w")  # not a pipe: surviving workers would hold it
    proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=env)
    deadline = time.monotonic() + 60
    family: list[int] = []
    try:
        # two workers with a run each, and the resource tracker
        while len(_descendants(proc.pid)) < 3:
            assert proc.poll() is None, (tmp_path / "out.txt").read_text()
            assert time.monotonic() < deadline, "no workers started"
            time.sleep(0.05)
        time.sleep(1.0)  # into their runs
        family = _descendants(proc.pid)
        assert len(family) == 3 and proc.poll() is None
        assert not list((store / "results").glob("*.json"))  # both runs in flight
        proc.kill()
        proc.wait()
        killed = time.monotonic()
        while any(map(_alive, family)) and time.monotonic() - killed < 10:
            time.sleep(0.02)
        left = [pid for pid in family if _alive(pid)]
        assert left == [], f"alive {time.monotonic() - killed:.1f} s after kill -9: {left}"
    finally:
        for pid in [*family, *_descendants(proc.pid), proc.pid]:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        log.close()
    if watch == "pipe only":
        return  # the resume is the same as with both watches
    again = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    assert "2 runs: 0 finished before, 2 run now (2 ok, 0 failed)" in again.stdout
    assert sorted(p.name for p in (store / "results").iterdir()) == [
        f"{i}.json" for i in _ids(SLOW)
    ]

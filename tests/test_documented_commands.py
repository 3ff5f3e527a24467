"""Every ``rlbasics`` command the README and the docs show runs as a user types it, progress
bar on.

The ``$ rlbasics ...`` lines are read from README.md and docs/**/*.md (the pages generated at
build time are not files there and show no ``$`` lines), so a newly documented command is
tested the moment it is written down; a line shown on several pages runs once. Each runs as
the installed console script in a fresh process with its working directory in pytest's
``tmp_path`` (relative ``--out`` folders and the sweep store land there) and with stderr on
a pseudo-terminal: the bars are drawn only on a terminal (tqdm's ``disable=None``), so a
pipe would hide a crash inside one (``rlbasics lq --method ppo`` once died in the bar with
``KeyError: 'policy_agreement'``). stdout stays a pipe, so ``--json`` output can be parsed.
Budgets are replaced by tiny ones (``--timesteps``, ``--iterations``, ``--runs``/``--steps``,
...); every other option is the page's. Beyond the documented lines, ``compare`` runs on
every kind of env it accepts, ``lq`` with every method and ``bandit`` with every figure.
Documented sweep files are planned in full (``--dry-run``); a tiny sweep file runs for real
and ``report`` summarises its store.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import re
import shlex
import struct
import subprocess
import sys
import termios
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

from rl_envs.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: README.md and every page of the docs site.
PAGES = [README, *sorted((ROOT / "docs").rglob("*.md"))]
BIN = Path(sys.executable).parent
RLBASICS = BIN / "rlbasics"
COLUMNS, ROWS = 100, 24

# ---------------------------------------------------------------------------- the commands


@dataclass(frozen=True)
class Command:
    argv: tuple[str, ...]  # after "rlbasics"
    source: str  # "PAGE:LINE" (README.md, docs/...) or "coverage"
    options: tuple[str, ...] = ()  # --options the README line's comment names

    @property
    def sub(self) -> str:
        return self.argv[0]


def readme_commands(text: str, page: str = "README.md") -> list[Command]:
    """Each ``$ rlbasics ...`` line of ``text`` (inside code blocks), its comment dropped;
    the ``--options`` the comment names are kept for the ``--help`` check."""
    out = []
    for number, line in enumerate(text.splitlines(), 1):
        if not line.startswith("$ rlbasics"):
            continue
        argv = shlex.split(line[2:], comments=True)
        comment = line.partition(" #")[2]
        out.append(
            Command(tuple(argv[1:]), f"{page}:{number}", tuple(re.findall(r"--[a-z-]+", comment)))
        )
    return out


TEXTS = {path.relative_to(ROOT).as_posix(): path.read_text(encoding="utf-8") for path in PAGES}
README_COMMANDS = [cmd for page, text in TEXTS.items() for cmd in readme_commands(text, page)]

#: What the README's lines do not show but the CLI accepts: compare on every kind of env
#: (tabular with a tabular learner, DQN, PPO and A2C; the bandit with DQN and PPO; the LQ
#: system), lq with every method, every bandit figure.
COVERAGE = [
    "compare RLBasics/CliffRoom-v0 --algo a2c",
    "compare RLBasics/KArmedBandit-v0 --algo ppo --json",
    "compare RLBasics/LinearQuadratic-v0 --algo ppo --json",
    "compare RLBasics/ThreeStateMDP-v0 --algo maskable-ppo --gamma 0.95",
    "compare RLBasics/TicTacToe-v0 --algo qrdqn",
    "lq --method reinforce",
    "lq --method es --json",
    "lq --method cma --out lq",
    "lq --method ppo",
    *(f"bandit --figure {f}" for f in ("2.2", "2.3", "2.4", "2.5", "2.6")),
    "solve RLBasics/RecyclingRobot-v0 --method pi",
    "envs --json",
]

# ------------------------------------------------------------------------- tiny budgets


def _set(argv: list[str], option: str, value: str) -> list[str]:
    """``argv`` with ``option`` set to ``value`` (replaced where given, else appended)."""
    if option in argv:
        i = argv.index(option)
        return [*argv[: i + 1], value, *argv[i + 2 :]]
    return [*argv, option, value]


def _get(argv: list[str], option: str, default: str | None = None) -> str | None:
    return argv[argv.index(option) + 1] if option in argv else default


#: Budgets: one PPO/A2C rollout, DQN a little past its shipped learning_starts (1000), a
#: few thousand steps for a tabular learner.
SB3_STEPS = {"dqn": "1200", "ppo": "512", "a2c": "512", "maskable-ppo": "512", "qrdqn": "1200"}
TABULAR_STEPS = "2000"
LQ_PPO_STEPS = "2000"  # one rollout: 8 envs x 250 steps
LQ_ITERATIONS = {"reinforce": "5", "es": "5", "cma": "3", "ppo": LQ_PPO_STEPS}


def _tiny_compare(argv: list[str]) -> list[str]:
    env_id, algo = argv[1], _get(argv, "--algo", "dqn")
    if "KArmedBandit" in env_id:
        return _set(_set(argv, "--timesteps", "100"), "--tasks", "2")
    if "LinearQuadratic" in env_id:
        return _set(argv, "--timesteps", LQ_PPO_STEPS)
    return _set(argv, "--timesteps", SB3_STEPS.get(algo, TABULAR_STEPS))


def _tiny_lq(argv: list[str]) -> list[str]:
    return _set(argv, "--iterations", LQ_ITERATIONS[_get(argv, "--method")])


def _tiny_bandit(argv: list[str]) -> list[str]:
    return _set(_set(argv, "--runs", "20"), "--steps", "50")


def _tiny_figure(argv: list[str]) -> list[str]:
    if argv[1] == "reinforce":  # REINFORCE's updates; SB3's PPO gets as many steps
        return _set(argv, "--iterations", "3")
    argv = _set(argv, "--steps", "500")
    return argv if "--no-dqn" in argv else _set(argv, "--dqn-steps", "600")


def _tiny_sweep(argv: list[str]) -> list[str]:
    return argv if "--dry-run" in argv else [*argv, "--dry-run"]  # a documented file: all runs


def _tiny_report(argv: list[str]) -> list[str]:
    return _set(argv, "--reps", "200")  # the store is replaced by the tiny sweep's


def _same(argv: list[str]) -> list[str]:
    return argv


@dataclass(frozen=True)
class Rule:
    tiny: Callable[[list[str]], list[str]]
    bar: Callable[[list[str]], bool]  # draws a progress bar
    slow: bool  # imports torch/SB3 or trains


def _always(argv: list[str]) -> bool:
    return True


def _never(argv: list[str]) -> bool:
    return False


#: One rule per subcommand; a new subcommand fails test_every_subcommand_has_a_rule.
RULES: dict[str, Rule] = {
    "envs": Rule(_same, _never, slow=False),
    "solve": Rule(_same, _never, slow=False),
    "compare": Rule(_tiny_compare, _always, slow=True),
    "bandit": Rule(_tiny_bandit, _always, slow=True),
    "figure": Rule(_tiny_figure, _never, slow=True),
    "lq": Rule(_tiny_lq, lambda argv: _get(argv, "--method") == "ppo", slow=True),
    "sweep": Rule(_tiny_sweep, lambda argv: "--dry-run" not in argv, slow=True),
    "report": Rule(_tiny_report, _never, slow=True),
    "hyperparams": Rule(_same, _never, slow=False),
}


def _commands() -> list[Command]:
    seen: set[tuple[str, ...]] = set()
    out = []
    coverage = [Command(tuple(shlex.split(c)), "coverage") for c in COVERAGE]
    for cmd in [*README_COMMANDS, *coverage]:
        rule = RULES.get(cmd.sub)
        argv = tuple(rule.tiny(list(cmd.argv))) if rule else cmd.argv
        if argv in seen:
            continue
        seen.add(argv)
        out.append(Command(argv, cmd.source, cmd.options))
    return out


COMMANDS = _commands()


def _param(cmd: Command) -> pytest.param:
    rule = RULES.get(cmd.sub)
    marks = [pytest.mark.slow] if rule is None or rule.slow else []
    return pytest.param(cmd, id=f"{cmd.source}: rlbasics {shlex.join(cmd.argv)}", marks=marks)


# ------------------------------------------------------------------------- on a terminal


@dataclass
class Run:
    argv: list[str]
    returncode: int
    stdout: str
    terminal: str  # everything written to stderr, as the terminal received it
    seconds: float

    def describe(self) -> str:
        return (
            f"$ {shlex.join(self.argv)}\nexit status {self.returncode} after "
            f"{self.seconds:.1f} s\n--- stdout\n{self.stdout[-3000:]}\n--- stderr (terminal)\n"
            f"{self.terminal[-3000:]}"
        )


def run_on_terminal(argv: list[str], cwd: Path, timeout: float = 600) -> Run:
    """``argv`` with stderr on a pseudo-terminal of COLUMNS x ROWS and stdout on a pipe."""
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", ROWS, COLUMNS, 0, 0))
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    env.pop("NO_COLOR", None)
    start = time.perf_counter()
    try:
        proc = subprocess.Popen(
            argv, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave
        )
    finally:
        os.close(slave)
    chunks: list[bytes] = []

    def drain() -> None:  # the terminal must be read, or a child that writes a lot blocks
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:  # EIO: every process holding the terminal has closed it
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        stdout, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        stdout, _ = proc.communicate()
    finally:
        reader.join(timeout=30)
        os.close(master)
    terminal = b"".join(chunks).decode("utf-8", errors="replace")
    return Run(argv, proc.returncode, stdout.decode(), terminal, time.perf_counter() - start)


#: A tqdm frame: "| 1200/1200 [00:03<00:00, ...", or, once the count has passed the total
#: (an SB3 rollout longer than the budget), tqdm's frame without one: "4096step [00:01, ...".
BAR = re.compile(r"\|\s*(\d+)/(\d+) \[|(\d+)[a-z]+ \[\d+:\d\d, ")


def bar_frames(terminal: str) -> list[tuple[int, int | None]]:
    """(count, total) of each frame drawn, in order; total None past the total."""
    return [
        (int(n), int(total)) if n else (int(past), None) for n, total, past in BAR.findall(terminal)
    ]


def check_bar(run: Run) -> None:
    """A bar was drawn and it ended at (or past) its total."""
    frames = bar_frames(run.terminal)
    totals = [total for _, total in frames if total is not None]
    assert totals, f"no progress bar was drawn\n{run.describe()}"
    n, _ = frames[-1]
    assert n >= totals[-1], f"the bar stopped at {n}/{totals[-1]}\n{run.describe()}"


# ------------------------------------------------------------------------------ fixtures

TINY_SWEEP = """\
name = "tiny"
seeds = 2

[[grid]]
envs = ["RLBasics/RecyclingRobot-v0", "RLBasics/CliffRoom-v0"]
algos = ["q-learning", "td0"]
timesteps = 2000
"""


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory: pytest.TempPathFactory) -> tuple[Run, Path]:
    """``rlbasics sweep tiny.toml`` (8 runs, the local pool) on a terminal; its store."""
    cwd = tmp_path_factory.mktemp("tiny-sweep")
    (cwd / "tiny.toml").write_text(TINY_SWEEP)
    run = run_on_terminal([str(RLBASICS), "sweep", "tiny.toml"], cwd)
    return run, cwd / "runs" / "tiny"


def as_checkout(folder: Path) -> Path:
    """``folder`` with the checkout's sweep files, for the documented relative paths."""
    (folder / "sweeps").mkdir()
    for path in (ROOT / "sweeps").glob("*.toml"):
        (folder / "sweeps" / path.name).write_text(path.read_text())
    return folder


def prepared(cmd: Command, workdir: Path, store: Path | None) -> list[str]:
    """The argv to run: ``report`` reads the tiny sweep's store (the README's is a big
    sweep's) and an absolute ``--out`` moves into ``workdir``."""
    argv = list(cmd.argv)
    if cmd.sub == "report":
        assert store is not None
        argv[1] = str(store)
    for i, arg in enumerate(argv[:-1]):
        if arg == "--out" and Path(argv[i + 1]).is_absolute():
            argv[i + 1] = str(workdir / Path(argv[i + 1]).relative_to("/"))
    return argv


#: Commands run two at a time (CI has two cores; most of a tiny run is one core importing).
WORKERS = 2


@pytest.fixture(scope="module")
def terminal_runs(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> dict[Command, tuple[Run, Path, list[str]]]:
    """Every command selected for test_command_runs_on_a_terminal, each in a folder of its
    own: its Run, the folder and the argv run."""
    wanted = [
        item.callspec.params["cmd"]
        for item in request.session.items
        if getattr(item, "originalname", None) == "test_command_runs_on_a_terminal"
        and item.module.__name__ == __name__
    ]
    store = (
        request.getfixturevalue("tiny_sweep")[1] if any(c.sub == "report" for c in wanted) else None
    )
    jobs = []
    for cmd in wanted:
        workdir = as_checkout(tmp_path_factory.mktemp("cmd"))
        jobs.append((cmd, workdir, prepared(cmd, workdir, store)))

    def one(job: tuple[Command, Path, list[str]]) -> tuple[Run, Path, list[str]]:
        _, workdir, argv = job
        return run_on_terminal([str(RLBASICS), *argv], workdir), workdir, argv

    with ThreadPoolExecutor(WORKERS) as pool:
        return dict(zip(wanted, pool.map(one, jobs), strict=True))


# --------------------------------------------------------------------------------- tests


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    (action,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def test_every_subcommand_has_a_rule_and_a_readme_line() -> None:
    subs = set(_subparsers())
    assert set(RULES) == subs, "give each subcommand a Rule: its tiny budget and its bar"
    shown = {c.sub for c in README_COMMANDS}
    assert subs <= shown, f"no `$ rlbasics` line in README.md or docs/ for {sorted(subs - shown)}"
    assert any(c.source.startswith("docs/") for c in README_COMMANDS), "no `$ rlbasics` in docs/"


def test_coverage_reaches_every_kind_of_env_and_every_choice() -> None:
    compared = {
        (c.argv[1], _get(list(c.argv), "--algo", "dqn")) for c in COMMANDS if c.sub == "compare"
    }
    algos_on = {env: {a for e, a in compared if e == env} for env, _ in compared}
    tabular = [env for env in algos_on if "KArmed" not in env and "LinearQuadratic" not in env]
    assert {"dqn", "ppo", "a2c"} <= set().union(*(algos_on[e] for e in tabular))
    assert any(algos_on[e] - {"dqn", "ppo", "a2c"} for e in tabular)  # a tabular learner
    assert {"dqn", "ppo"} <= algos_on["RLBasics/KArmedBandit-v0"]
    assert "ppo" in algos_on["RLBasics/LinearQuadratic-v0"]
    parsers = _subparsers()
    for sub, option in (("lq", "--method"), ("bandit", "--figure")):
        (action,) = [a for a in parsers[sub]._actions if option in a.option_strings]
        used = {_get(list(c.argv), option) for c in COMMANDS if c.sub == sub}
        assert set(action.choices) <= used, f"{sub} {option}: {set(action.choices) - used} untested"


def test_readme_commands_are_parsed() -> None:
    first = readme_commands("```\n$ rlbasics solve X -k a=1 --json   # also --gamma G\n```\n")
    assert first == [Command(("solve", "X", "-k", "a=1", "--json"), "README.md:2", ("--gamma",))]
    assert _set(["compare", "E", "--timesteps", "50000", "--seed", "3"], "--timesteps", "9") == [
        "compare", "E", "--timesteps", "9", "--seed", "3"
    ]  # fmt: skip
    assert len(README_COMMANDS) >= 15


@pytest.mark.parametrize("cmd", [_param(c) for c in COMMANDS])
def test_command_runs_on_a_terminal(
    cmd: Command, terminal_runs: dict[Command, tuple[Run, Path, list[str]]]
) -> None:
    run, workdir, argv = terminal_runs[cmd]
    assert run.returncode == 0, run.describe()
    assert "Traceback" not in run.terminal, run.describe()
    assert run.stdout.strip(), f"printed nothing\n{run.describe()}"
    if RULES[cmd.sub].bar(argv):
        check_bar(run)
    if "--json" in argv:
        data = json.loads(run.stdout)  # the bar went to stderr: stdout is one JSON document
        if cmd.sub == "compare":
            assert data["timesteps"] == int(_get(argv, "--timesteps")), run.describe()
    out = _get(argv, "--out")
    if out is not None:
        written = [p for p in (workdir / out).iterdir() if not p.name.startswith(".")]
        assert written, f"nothing written into --out {out}\n{run.describe()}"
        if cmd.sub == "compare":
            assert (workdir / out / "result.json").is_file(), run.describe()


@pytest.mark.slow
def test_sweep_runs_with_a_bar_and_report_reads_it(tiny_sweep: tuple[Run, Path]) -> None:
    run, store = tiny_sweep
    assert run.returncode == 0, run.describe()
    assert "8 runs: 0 finished before, 8 run now (8 ok, 0 failed)" in run.stdout, run.describe()
    check_bar(run)
    assert bar_frames(run.terminal)[-1] == (8, 8)
    assert len(list((store / "results").glob("*.json"))) == 8


@pytest.mark.slow
def test_readme_sweep_file_plans_and_its_errors_are_as_shown(tmp_path: Path) -> None:
    """The docs' example sweep file plans its 120 runs, and the two mistakes the page shows
    give the errors it shows, at the lines it shows."""
    text = TEXTS["docs/guides/sweeps.md"]
    toml = re.search(r"^```toml\n(.*?)^```", text, re.S | re.M).group(1)
    shown = [line for line in text.splitlines() if line.startswith("rlbasics: my-sweep.toml:")]
    assert len(shown) == 2
    (tmp_path / "my-sweep.toml").write_text(toml)
    run = run_on_terminal([str(RLBASICS), "sweep", "my-sweep.toml", "--dry-run"], tmp_path)
    assert run.returncode == 0, run.describe()
    assert run.stdout.splitlines()[-1] == "120 runs, 120 to do; store runs/my-sweep"
    for mistake, expected in zip(
        [('algos = ["q-learning"', 'algos = ["qlearning"'), ("\nalpha =", "\nalfa =")],
        shown,
        strict=True,
    ):
        assert mistake[0] in toml
        (tmp_path / "my-sweep.toml").write_text(toml.replace(*mistake))
        run = run_on_terminal([str(RLBASICS), "sweep", "my-sweep.toml", "--dry-run"], tmp_path)
        assert run.returncode != 0
        printed = run.terminal.strip().splitlines()[-1]
        prefix = expected.removesuffix("...").rstrip()
        assert printed.startswith(prefix), f"README shows\n{expected}\nCLI prints\n{printed}"


TOML_BLOCKS = [
    (page, m.start(), m.group(1))
    for page, text in TEXTS.items()
    for m in re.finditer(r"^```toml\n(.*?)^```", text, re.S | re.M)
]


@pytest.mark.parametrize(
    "page, toml", [(p, t) for p, _, t in TOML_BLOCKS], ids=[f"{p}:{i}" for p, i, _ in TOML_BLOCKS]
)
def test_every_documented_sweep_file_plans(page: str, toml: str, tmp_path: Path) -> None:
    """Every sweep file a page shows is planned in full (``--dry-run``) as a user would."""
    (tmp_path / "shown.toml").write_text(toml)
    run = run_on_terminal([str(RLBASICS), "sweep", "shown.toml", "--dry-run"], tmp_path)
    assert run.returncode == 0, run.describe()
    assert re.fullmatch(r"(\d+) runs, \1 to do; store runs/[\w.-]+", run.stdout.splitlines()[-1])


def test_help_lists_every_subcommand_with_its_summary(tmp_path: Path) -> None:
    run = run_on_terminal([str(RLBASICS), "--help"], tmp_path)
    assert run.returncode == 0, run.describe()
    listed = re.search(r"\{([a-z0-9,-]+)\}", run.stdout)
    assert listed is not None and set(listed.group(1).split(",")) == set(RULES), run.stdout
    (action,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    flat = " ".join(run.stdout.split())
    for choice in action._choices_actions:  # each subcommand's one-line help
        assert choice.help and f"{choice.dest} {choice.help}" in flat, (choice.dest, run.stdout)


@pytest.mark.parametrize("sub", sorted(RULES))
def test_subcommand_help_shows_the_options_the_readme_uses(
    sub: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """``rlbasics SUB --help`` (in this process: argparse prints the same) shows every
    option the README's lines and their comments use with SUB."""
    with pytest.raises(SystemExit) as exit_:
        main([sub, "--help"])
    assert exit_.value.code == 0
    shown = capsys.readouterr().out
    assert shown.startswith(f"usage: rlbasics {sub}")
    used = {
        arg
        for c in README_COMMANDS
        if c.sub == sub
        for arg in (*c.argv, *c.options)
        if arg.startswith("-")
    }
    missing = sorted(o for o in used if not re.search(rf"(^|[\s,\[]){re.escape(o)}\b", shown))
    assert not missing, f"rlbasics {sub} --help does not show {missing}\n{shown}"

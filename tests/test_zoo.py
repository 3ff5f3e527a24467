"""rl-zoo3's scripts on the RLBasics ids: ``python -m rl_envs.zoo`` (docs/guides/rl-zoo.md)
and ``rlbasics hyperparams``.

The page's shell lines (```bash blocks, lines starting ``python -m rl_envs.zoo`` or
``python -m rl_zoo3.``) run as written, in their order, each with ``bash -c`` in one folder
in pytest's ``tmp_path``, with the virtualenv's ``python`` and ``rlbasics`` first on
``PATH``, ``TMPDIR`` inside ``tmp_path`` and budgets cut (``-n``; two envs for the
subprocess line). ``record_training`` calls an ``ffmpeg`` program: imageio-ffmpeg's binary
(installed with rl-zoo3's video dependencies) is linked onto ``PATH`` for it. So a line the
page shows cannot go stale, and every script that writes a file is checked for that file.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import pytest
import yaml

import rl_envs.zoo as zoo
from baselines.config import hyperparams_file, load_hyperparams
from rl_envs.cli import main as rlbasics

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "guides" / "rl-zoo.md"
BIN = Path(sys.executable).parent
BASH_BLOCK = re.compile(r"^```bash[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)
#: What rl-zoo3 writes where it is run (relative ``-f``/``-o`` of the page, its defaults).
ZOO_OUTPUTS = {"logs", "videos", "training-videos", "rl-trained-agents"}


def page_lines(text: str) -> list[str]:
    """The zoo command lines of the page's ```bash blocks, in order."""
    return [
        line.strip()
        for block in BASH_BLOCK.findall(text)
        for line in block.splitlines()
        if line.startswith(("python -m rl_envs.zoo", "python -m rl_zoo3."))
    ]


LINES = page_lines(PAGE.read_text(encoding="utf-8"))


def _set_n(line: str, n: int) -> str:
    """``line`` with ``-n N`` (replaced where given, else appended)."""
    if re.search(r" -n \d+", line):
        return re.sub(r" -n \d+", f" -n {n}", line)
    return f"{line} -n {n}"


def tiny(line: str) -> str:
    """The page's line with a tiny budget: DQN 1,200 steps (past its learning_starts of
    1,000), one PPO rollout of two envs, 200 steps of enjoy (two GridWorld episodes), 20
    frames of video."""
    words = line.split()
    script = words[3] if words[2] == "rl_envs.zoo" else words[2].removeprefix("rl_zoo3.")
    if script == "train":
        if "--algo ppo" in line:
            return _set_n(line, 256) + " --hyperparams n_envs:2 n_steps:64"
        return _set_n(line, 1200)
    if script == "enjoy":
        return _set_n(line, 200)
    if script in ("record_video", "record_training"):
        return _set_n(line, 20)
    return line


@dataclass(frozen=True)
class Ran:
    line: str
    returncode: int
    stdout: str
    stderr: str
    seconds: float

    def describe(self) -> str:
        return (
            f"$ {self.line}\nexit status {self.returncode} after {self.seconds:.1f} s\n"
            f"--- stdout\n{self.stdout[-3000:]}\n--- stderr\n{self.stderr[-3000:]}"
        )


def _environment(folder: Path) -> dict[str, str]:
    import imageio_ffmpeg

    tools = folder / "bin"
    tools.mkdir(exist_ok=True)
    if not (tools / "ffmpeg").exists():
        (tools / "ffmpeg").symlink_to(imageio_ffmpeg.get_ffmpeg_exe())
    (folder / "tmp").mkdir(exist_ok=True)
    return dict(
        os.environ,
        PATH=f"{tools}{os.pathsep}{BIN}{os.pathsep}{os.environ.get('PATH', '')}",
        TMPDIR=str(folder / "tmp"),
        MPLBACKEND="Agg",
    )


def run_line(line: str, cwd: Path, env: dict[str, str]) -> Ran:
    start = time.perf_counter()
    out = subprocess.run(
        ["bash", "-c", line], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )
    return Ran(line, out.returncode, out.stdout, out.stderr, time.perf_counter() - start)


#: rl-zoo3's own record_video on a model the page trained: no --gym-packages flag, no ids.
BARE_RECORD_VIDEO = (
    "python -m rl_zoo3.record_video --algo dqn --env RLBasics/CliffRoom-v0 -f logs -n 5"
)


@dataclass(frozen=True)
class PageRuns:
    work: Path
    runs: dict[str, Ran]  # the page's line -> its tiny run
    bare: Ran  # BARE_RECORD_VIDEO, after the page's lines


def chains(lines: list[str]) -> list[list[str]]:
    """The lines in two chains, each in page order: those on GridWorld (train, then what
    plays the model) and the rest (which train models of their own)."""
    first = [line for line in lines if "RLBasics/GridWorld-v0" in line]
    return [first, [line for line in lines if line not in first]]


@pytest.fixture(scope="module")
def page_runs(tmp_path_factory: pytest.TempPathFactory) -> PageRuns:
    """Every zoo line of the page, tiny, in one folder: the two :func:`chains` side by side
    (CI has two cores; most of a run is one core importing torch), then BARE_RECORD_VIDEO."""
    work = tmp_path_factory.mktemp("zoo")
    env = _environment(work)
    before = {p.name for p in ROOT.iterdir()}

    def chain(lines: list[str]) -> dict[str, Ran]:
        return {line: run_line(tiny(line), work, env) for line in lines}

    with ThreadPoolExecutor(2) as pool:
        runs = {line: ran for part in pool.map(chain, chains(LINES)) for line, ran in part.items()}
    bare = run_line(BARE_RECORD_VIDEO, work, env)
    landed = ({p.name for p in ROOT.iterdir()} - before) & ZOO_OUTPUTS
    assert not landed, f"rl-zoo3 wrote into the checkout: {sorted(landed)}"
    return PageRuns(work, runs, bare)


# ------------------------------------------------------------------------ the page's lines


def test_the_page_shows_every_script_it_documents_and_the_tiny_budgets_apply() -> None:
    scripts = {line.split()[3] for line in LINES if line.startswith("python -m rl_envs.zoo")}
    assert {"--help", "train", "enjoy", "record_video", "record_training"} <= scripts
    assert any("--gym-packages rl_envs" in line for line in LINES)
    assert any("--vec-env subproc" in line for line in LINES)
    assert tiny("python -m rl_envs.zoo train --algo dqn --env E -f logs") == (
        "python -m rl_envs.zoo train --algo dqn --env E -f logs -n 1200"
    )
    assert tiny("python -m rl_envs.zoo record_video --algo dqn -n 100 -o x") == (
        "python -m rl_envs.zoo record_video --algo dqn -n 20 -o x"
    )
    assert tiny("python -m rl_envs.zoo --help") == "python -m rl_envs.zoo --help"


def _script(words: list[str]) -> str:
    return words[3] if words[2] == "rl_envs.zoo" else words[2].removeprefix("rl_zoo3.")


@pytest.mark.slow
@pytest.mark.parametrize("line", LINES, ids=[line[10:80] for line in LINES])
def test_every_line_of_the_page_runs(line: str, page_runs: PageRuns) -> None:
    ran, work = page_runs.runs[line], page_runs.work
    assert ran.returncode == 0, ran.describe()
    assert "Traceback" not in ran.stderr, ran.describe()
    words = shlex.split(ran.line)  # quotes removed; "$PWD" left as written
    script = _script(words)
    env_id = words[words.index("--env") + 1] if "--env" in words else ""
    name = env_id.replace("/", "-")  # rl-zoo3's folder and file names
    if script == "train":
        algo = words[words.index("--algo") + 1]
        run = sorted((work / "logs" / algo).glob(f"{name}_*"))[-1]
        assert (run / f"{name}.zip").is_file(), ran.describe()  # the model
        args = yaml.load((run / name / "args.yml").read_text(), Loader=yaml.UnsafeLoader)
        assert args["n_timesteps"] == int(words[words.index("-n") + 1])
        if "--vec-env" in words:
            assert args["vec_env"] == "subproc"
    elif script in ("record_video", "record_training"):
        folder = Path(words[words.index("-o") + 1].replace("$PWD", str(work)))
        videos = sorted(p.name for p in folder.glob("*.mp4"))
        assert videos, ran.describe()
        if script == "record_training":
            assert "training.mp4" in videos, ran.describe()
    elif script == "enjoy":
        assert re.search(r"^Mean reward: -?\d", ran.stdout, re.M), ran.describe()
        if "--no-render" not in words:  # the human mode: a text frame on every step
            steps = int(words[words.index("-n") + 1])
            assert len(ran.stdout.splitlines()) >= steps * _frame_rows(env_id), ran.describe()
    elif script == "--help":
        assert f"scripts of rl_zoo3 {version('rl_zoo3')}: {', '.join(zoo.scripts())}" in (
            ran.stdout
        )


def _frame_rows(env_id: str) -> int:
    """The lines of the env's text frame (what its ``human`` mode prints)."""
    import gymnasium as gym

    import rl_envs  # noqa: F401

    env = gym.make(env_id, render_mode="ansi")
    env.reset(seed=0)
    return len(env.render().splitlines())


@pytest.mark.slow
def test_record_video_without_rl_envs_zoo_does_not_know_the_ids(page_runs: PageRuns) -> None:
    """Why the module exists: rl-zoo3's own record_video (no --gym-packages) fails on our
    ids, a KeyError from gymnasium's registry; the page's record_video through rl_envs.zoo
    wrote its video."""
    ran = page_runs.bare
    assert ran.returncode != 0
    assert ran.stderr.rstrip().endswith("KeyError: 'RLBasics/CliffRoom-v0'"), ran.describe()


# ------------------------------------------------------------------- rl_envs.zoo itself


def test_help_lists_the_scripts_of_the_installed_rl_zoo3(capsys: pytest.CaptureFixture) -> None:
    assert zoo.main(["--help"]) == 0
    shown = capsys.readouterr().out
    listed = re.search(r"scripts of rl_zoo3 \S+: (.*)", shown).group(1).split(", ")
    assert listed == list(zoo.scripts())
    # every script rl-zoo3 documents as `python -m rl_zoo3.X`, and its plots
    assert {"train", "enjoy", "record_video", "record_training", "plots.plot_train"} <= set(listed)
    assert "utils" not in listed and "exp_manager" not in listed  # modules, not scripts


def test_a_script_is_named_in_full_or_by_its_last_part() -> None:
    known = ("enjoy", "plots.plot_train", "train", "x.train")
    assert zoo.resolve("enjoy", known) == "rl_zoo3.enjoy"
    assert zoo.resolve("rl_zoo3.enjoy", known) == "rl_zoo3.enjoy"
    assert zoo.resolve("plot_train", known) == "rl_zoo3.plots.plot_train"
    assert zoo.resolve("train", known) == "rl_zoo3.train"  # the full name wins


def test_an_unknown_script_is_refused_naming_the_valid_ones() -> None:
    with pytest.raises(SystemExit) as refused:
        zoo.main(["trian", "--algo", "dqn"])
    message = str(refused.value.code)
    assert message.startswith("python -m rl_envs.zoo: unknown script 'trian'; rl_zoo3 ")
    assert message.endswith(", ".join(zoo.scripts()))


def test_an_ambiguous_last_part_is_refused_naming_both() -> None:
    with pytest.raises(SystemExit, match=r"\(a\.go or b\.go\?\)"):
        zoo.resolve("go", ("a.go", "b.go"))


@pytest.mark.parametrize("argv", [["train", "--algo", "dqn"], ["--help"]])
def test_without_rl_zoo3_it_says_what_to_install(
    argv: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "rl_zoo3", None)  # as if not installed
    with pytest.raises(SystemExit) as refused:
        zoo.main(argv)
    assert refused.value.code == (
        "python -m rl_envs.zoo: rl_zoo3 is not installed: pip install 'rlbasics[zoo]'"
    )


def test_no_script_prints_the_usage_as_an_error(capsys: pytest.CaptureFixture) -> None:
    assert zoo.main([]) == 2
    assert capsys.readouterr().err.startswith("usage: python -m rl_envs.zoo SCRIPT [ARGS...]")


def test_a_missing_dependency_of_a_script_is_one_line_naming_its_extra(tmp_path: Path) -> None:
    """rl-zoo3's plot scripts import seaborn, declared only in rl_zoo3's ``plots`` extra;
    hidden here (whether installed or not), the error says how to get it."""
    code = (
        "import sys; sys.modules['seaborn'] = None\n"
        "from rl_envs.zoo import main\n"
        "main(['plot_train', '-a', 'dqn', '-e', 'RLBasics-GridWorld-v0', '-f', 'logs'])\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 1
    assert out.stderr.strip() == (
        "python -m rl_envs.zoo: rl_zoo3.plots.plot_train needs seaborn, which is not "
        "installed (rl-zoo3 declares it in its plots extra: pip install 'rl_zoo3[plots]')"
    )


def test_record_training_without_ffmpeg_is_refused_before_it_records(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))  # no ffmpeg there
    with pytest.raises(SystemExit) as refused:
        zoo.main(["record_training", "--algo", "dqn", "--env", "RLBasics/GridWorld-v0"])
    assert str(refused.value.code).startswith(
        "python -m rl_envs.zoo: record_training runs an `ffmpeg` program, and there is none "
        "on PATH: apt-get install ffmpeg, or link the one imageio-ffmpeg ships: ln -s "
    )


def test_a_zoo_subprocess_runs_through_rl_envs_zoo_in_this_interpreter() -> None:
    """record_training's ``python -m rl_zoo3.record_video ...`` becomes ``rl_envs.zoo
    record_video`` in sys.executable; any other command is left alone."""
    rewrite = zoo._zoo_command
    assert rewrite(["python", "-m", "rl_zoo3.record_video", "--env", "E"]) == [
        sys.executable, "-m", "rl_envs.zoo", "record_video", "--env", "E"
    ]  # fmt: skip
    assert rewrite(["/usr/bin/python3", "-m", "rl_zoo3.plots.plot_train"])[3] == (
        "plots.plot_train"
    )
    assert rewrite(["python", "enjoy.py", "--env", "E"]) is None  # rl_zoo3.benchmark's
    assert rewrite(["ffmpeg", "-i", "a.mp4"]) is None
    assert rewrite("python -m rl_zoo3.train") is None  # a shell string: not rewritten
    assert rewrite(["python", "-m", "rl_envs.zoo", "train"]) is None


def test_the_rewrite_is_undone_after_the_script(monkeypatch: pytest.MonkeyPatch) -> None:
    original = subprocess.call
    with zoo._children_see_the_ids():
        assert subprocess.call is not original
    assert subprocess.call is original


def test_importing_rl_envs_zoo_loads_neither_rl_zoo3_nor_torch() -> None:
    code = (
        "import sys, rl_envs, rl_envs.zoo\n"
        "print(sorted({m.partition('.')[0] for m in sys.modules} & "
        "{'rl_zoo3', 'torch', 'stable_baselines3', 'baselines'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def _closure(requirements: list[str], extras: dict[str, list[str]]) -> set[str]:
    """The distributions that ``requirements`` install, through the installed packages'
    metadata (``rlbasics[X]`` read from pyproject.toml's ``extras``); canonical names."""
    from importlib.metadata import PackageNotFoundError, requires

    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    found: set[str] = set()
    todo = [Requirement(r) for r in requirements]
    while todo:
        req = todo.pop()
        name = canonicalize_name(req.name)
        if name == "rlbasics":
            todo += [Requirement(r) for extra in req.extras for r in extras[extra]]
            continue
        key = f"{name}[{','.join(sorted(req.extras))}]"
        if key in found:
            continue
        found |= {key, name}
        try:
            declared = [Requirement(r) for r in requires(req.name) or []]
        except PackageNotFoundError:
            continue
        todo += [
            r
            for r in declared
            if r.marker is None or any(r.marker.evaluate({"extra": e}) for e in req.extras or {""})
        ]
    return found


def _imports_of_the_scripts() -> dict[str, str]:
    """``{top-level module: the rl_zoo3 file importing it}``: the imports that run when
    rl-zoo3's scripts (and the rl_zoo3 modules they import) load, in module code and
    ``if`` blocks; not those inside ``try`` (optional) or functions (lazy, for an option:
    ``--sampler auto`` imports optunahub, declared in rl_zoo3's ``extras`` extra)."""
    import ast

    folder = zoo._rl_zoo3_folder()
    todo = [f"rl_zoo3.{name}" for name in zoo.scripts()]
    seen: set[str] = set()
    found: dict[str, str] = {}
    while todo:
        module = todo.pop()
        path = folder.joinpath(*module.split(".")[1:])
        path = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
        if module in seen or not path.is_file():
            continue
        seen.add(module)
        stack: list[ast.AST] = [ast.parse(path.read_text(encoding="utf-8"))]
        while stack:
            node = stack.pop()
            if isinstance(node, ast.Try | ast.FunctionDef | ast.AsyncFunctionDef):
                continue  # optional, or lazy: `--sampler auto` imports optunahub
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for name in names:
                if name.startswith("rl_zoo3."):
                    todo.append(name)
                elif name.partition(".")[0] not in ("rl_zoo3", *sys.stdlib_module_names):
                    found.setdefault(name.partition(".")[0], path.name)
            stack.extend(ast.iter_child_nodes(node))
    return found


def test_the_zoo_extra_installs_what_rl_zoo3s_scripts_import() -> None:
    """Every package that rl-zoo3's scripts import is installed by ``rlbasics[zoo]`` (its
    closure over the installed metadata), or declared in rl_zoo3's ``plots`` extra, which
    the page and the error name. rl_zoo3 2.9.2 imports requests in load_from_hub and
    declares it nowhere (the huggingface_hub installed does not bring it): the extra lists
    it."""
    from importlib.metadata import packages_distributions, requires

    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    installed = _closure(extras["zoo"], extras)
    plots = {
        canonicalize_name(r.name)
        for r in map(Requirement, requires("rl_zoo3") or [])
        if r.marker is not None and r.marker.evaluate({"extra": "plots"})
    }
    distributions = packages_distributions()
    missing = {}
    for module, where in _imports_of_the_scripts().items():
        names = {canonicalize_name(d) for d in distributions.get(module, [module])}
        if not names & (installed | plots):
            missing[module] = where
    assert not missing, f"imported by rl-zoo3's scripts, installed by no extra: {missing}"
    assert "requests" in _imports_of_the_scripts()  # the check sees load_from_hub's import
    without = [r for r in extras["zoo"] if not r.startswith("requests")]
    assert "requests" not in _closure(without, extras)  # and the extra is what brings it


# ------------------------------------------------------------------- rlbasics hyperparams


def test_hyperparams_path_is_the_shipped_file(capsys: pytest.CaptureFixture) -> None:
    assert rlbasics(["hyperparams", "--path", "dqn"]) == 0
    printed = Path(capsys.readouterr().out.strip())
    assert printed.is_absolute() and printed.name == "dqn.yml"
    assert printed.read_bytes() == (ROOT / "baselines" / "hyperparams" / "dqn.yml").read_bytes()


def test_hyperparams_prints_the_file_or_one_entry(capsys: pytest.CaptureFixture) -> None:
    assert rlbasics(["hyperparams", "ppo"]) == 0
    assert capsys.readouterr().out == hyperparams_file("ppo").read_text(encoding="utf-8")
    assert rlbasics(["hyperparams", "dqn", "--env", "RLBasics/RobotRoom-v0"]) == 0
    entry = yaml.safe_load(capsys.readouterr().out)
    assert entry == {"RLBasics/RobotRoom-v0": load_hyperparams("dqn", "RLBasics/RobotRoom-v0")}
    assert entry["RLBasics/RobotRoom-v0"]["n_timesteps"] == 60000


NO_FILE = "rlbasics: no shipped hyperparameter file for algo 'a2c'; shipped: "
NO_ENTRY = "rlbasics: dqn.yml has no entry for env 'X-v0'; it has: RLBasics/GridWorld-v0, "


@pytest.mark.parametrize(
    "argv, message",
    [
        (["hyperparams", "a2c"], NO_FILE),
        (["hyperparams", "dqn", "--env", "X-v0"], NO_ENTRY),
    ],
)
def test_hyperparams_refuses_naming_what_there_is(argv: list[str], message: str) -> None:
    with pytest.raises(SystemExit) as refused:
        rlbasics(argv)
    said = str(refused.value.code)
    assert said.startswith(message)
    if argv[1] == "a2c":  # every shipped file, named as --path takes it
        shipped = sorted(p.stem for p in (ROOT / "baselines" / "hyperparams").glob("*.yml"))
        assert said == message + ", ".join(shipped)


def test_hyperparams_path_and_env_are_exclusive(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit) as refused:
        rlbasics(["hyperparams", "dqn", "--path", "--env", "RLBasics/GridWorld-v0"])
    assert refused.value.code == 2
    assert "argument --env: not allowed with argument --path" in capsys.readouterr().err

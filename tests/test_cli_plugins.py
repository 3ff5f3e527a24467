"""The ``rlbasics`` commands come in two layers (issue 17): ``envs`` and ``solve`` from the
truth layer (rl_envs/cli.py), the learners' commands from baselines/cli.py through the
``rlbasics.commands`` entry point. rl_envs never imports baselines. A missing extra or a
broken entry point is one line that names it, never a traceback."""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
import textwrap
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

import rl_envs.cli
from baselines.cli import EXTRA_MODULES
from baselines.files import jsonable, to_json

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]

#: The commands, in the order ``rlbasics --help`` lists them (as before the split).
COMMANDS = (
    "envs", "solve", "compare", "bandit", "figure", "lq", "sweep", "report", "hyperparams"
)  # fmt: skip

# ------------------------------------------------------------------ no arrow back up


def imports_of(source: str) -> list[tuple[int, str]]:
    """(line, module) of every import in ``source``, at any depth (inside functions, under
    ``if TYPE_CHECKING``), and of every ``importlib.import_module``/``__import__`` of a
    literal name."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module))
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", None))
            in ("import_module", "__import__")
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            found.append((node.lineno, node.args[0].value))
    return found


def test_the_import_finder_sees_imports_inside_functions():
    source = textwrap.dedent(
        """
        import json
        def f():
            from baselines.compare import compare
            import baselines
        def g():
            importlib.import_module("baselines.plots")
        """
    )
    assert imports_of(source) == [(2, "json"), (4, "baselines.compare"), (5, "baselines"),
                                  (7, "baselines.plots")]  # fmt: skip


def test_rl_envs_never_imports_baselines():
    """Before: rl_envs/cli.py imported baselines in 13 places, all inside functions."""
    modules = sorted((ROOT / "rl_envs").rglob("*.py"))
    assert ROOT / "rl_envs" / "cli.py" in modules
    back = [
        f"{path.relative_to(ROOT)}:{line} imports {name}"
        for path in modules
        for line, name in imports_of(path.read_text(encoding="utf-8"))
        if name == "baselines" or name.startswith("baselines.")
    ]
    assert not back, "\n".join(back)


def test_baselines_cli_loads_with_the_standard_library_and_rl_envs_alone():
    """Registering the learners' commands must not need an extra: every other import of
    baselines/cli.py is inside a command."""
    tree = ast.parse((ROOT / "baselines" / "cli.py").read_text(encoding="utf-8"))
    top = [node for node in tree.body if isinstance(node, ast.Import | ast.ImportFrom)]
    names = [a.name for n in top if isinstance(n, ast.Import) for a in n.names]
    names += [n.module for n in top if isinstance(n, ast.ImportFrom)]
    assert "rl_envs.cli" in names
    outside = [
        name
        for name in names
        if name.partition(".")[0] not in (*sys.stdlib_module_names, "__future__", "rl_envs")
    ]
    assert not outside, outside


def test_the_extras_modules_are_the_extras_of_pyproject():
    """EXTRA_MODULES (which extra a missing module names) lists what pyproject installs."""
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    import_names = {"pyyaml": "yaml"}  # the one distribution imported under another name
    for extra, modules in EXTRA_MODULES.items():
        declared = set()
        for requirement in extras[extra]:
            name = re.match(r"[A-Za-z0-9_.-]+", requirement).group().lower().replace("-", "_")
            if name != "rlbasics":  # "rlbasics[baselines]": the modules of another extra
                declared.add(import_names.get(name, name))
        assert set(modules) == declared, extra


# ------------------------------------------------------------- the entry point itself


def test_the_learners_are_registered_through_the_entry_point():
    (point,) = [
        ep
        for ep in rl_envs.cli.entry_points(group=rl_envs.cli.COMMANDS_GROUP)
        if ep.name == "learners"
    ]
    assert point.value == "baselines.cli:register"
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]
    assert declared[rl_envs.cli.COMMANDS_GROUP] == {"learners": "baselines.cli:register"}


def _listed(help_text: str) -> tuple[str, ...]:
    match = re.search(r"\{([a-z0-9,-]+)\}", help_text)
    assert match is not None, help_text
    return tuple(match.group(1).split(","))


def test_help_lists_every_command_in_its_order(capsys):
    with pytest.raises(SystemExit) as info:
        rl_envs.cli.main(["--help"])
    assert info.value.code == 0
    out, err = capsys.readouterr()
    assert _listed(out) == COMMANDS and err == ""


# --------------------------------------------------- the learners' extras not installed

BLOCKED = ("torch", "stable_baselines3", "matplotlib", "tqdm", "pandas", "arch", "yaml", "cma")

#: Runs each argv of sys.argv[1] (JSON) through rl_envs.cli.main with the learners' extras
#: unimportable (as if not installed); prints one JSON line per argv: the exit code, the
#: message of a SystemExit, stdout.
WITHOUT_EXTRAS = f"""
import contextlib, io, json, sys
for name in {BLOCKED!r}:
    sys.modules[name] = None
from rl_envs.cli import main
for argv in json.loads(sys.argv[1]):
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out):
            code = main(argv)
        message = None
    except SystemExit as exc:  # a str is printed to stderr, exit code 1
        code, message = (1, exc.code) if isinstance(exc.code, str) else (exc.code, None)
    print(json.dumps([code, message, out.getvalue()]), flush=True)
    print("--- end of", argv[0], file=sys.stderr, flush=True)
"""


def _missing(command: str, extra: str, modules: str) -> str:
    return (
        rf"^rlbasics {command} needs the {extra} extra \(({modules})(\.\w+)? is missing\): "
        rf"pip install -c constraints\.txt -e '\.\[{extra}\]'$"
    )


ANY_BASELINES = "|".join(EXTRA_MODULES["baselines"])


def test_without_the_extras_envs_and_solve_work_and_the_learners_name_their_extra(tmp_path):
    """Before: ``compare`` printed ``rlbasics: import of yaml halted; None in sys.modules``
    (or ``No module named 'yaml'``), naming no extra."""
    cases = [
        (["envs"], 0, None),
        (["solve", "RLBasics/GridWorld-v0"], 0, None),
        (["compare", "RLBasics/GridWorld-v0"], 1, _missing("compare", "baselines", ANY_BASELINES)),
        (["compare", "RLBasics/GridWorld-v0", "--algo", "q-learning", "--timesteps", "100"], 1,
         _missing("compare", "baselines", ANY_BASELINES)),
        (["bandit", "--figure", "2.2", "--out", str(tmp_path)], 1,
         _missing("bandit", "baselines", ANY_BASELINES)),
        (["figure", "18-9", "--no-dqn", "--out", str(tmp_path)], 1,
         _missing("figure", "baselines", ANY_BASELINES)),
        (["lq", "--method", "es"], 1, _missing("lq", "baselines", ANY_BASELINES)),
        (["report", str(tmp_path)], 1, _missing("report", "sweep", "arch|pandas")),
    ]  # fmt: skip
    proc = subprocess.run(
        [sys.executable, "-c", WITHOUT_EXTRAS, json.dumps([c[0] for c in cases])],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    results = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(results) == len(cases), proc.stdout
    for (argv, code, message), (got, said, out) in zip(cases, results, strict=True):
        assert got == code, (argv, got, said)
        if message is None:
            assert said is None and out.strip(), argv
        else:
            assert said is not None and re.search(message, said), (argv, said)
    envs, solve = results[0][2], results[1][2]
    assert all(env_id in envs for env_id in rl_envs.ENV_IDS)
    assert "24.419" in solve and "↑→↓←" in solve


# ------------------------------------------------------------------ a broken install


class _Failing:
    """An entry point whose ``load`` raises, as a broken install's would."""

    name, value, group = "learners", "baselines.cli:register", rl_envs.cli.COMMANDS_GROUP

    def load(self):
        raise ImportError("cannot import name 'register' from 'baselines.cli'")


def _registers_badly(subparsers) -> None:
    raise RuntimeError("register failed")


@pytest.fixture(
    params=["load-raises", "no-module", "register-raises", "none-installed"],
)
def broken(request, monkeypatch) -> str:
    """rl_envs.cli's entry points replaced by a broken one; the failure it must name."""
    group = rl_envs.cli.COMMANDS_GROUP
    points, named = {
        "load-raises": (
            [_Failing()],
            "the rlbasics.commands entry point learners = baselines.cli:register failed: "
            "ImportError: cannot import name 'register' from 'baselines.cli'",
        ),
        "no-module": (
            [EntryPoint("learners", "baselines.gone:register", group)],
            "the rlbasics.commands entry point learners = baselines.gone:register failed: "
            "ModuleNotFoundError: No module named 'baselines.gone'",
        ),
        "register-raises": (
            [EntryPoint("learners", f"{__name__}:_registers_badly", group)],
            f"the rlbasics.commands entry point learners = {__name__}:_registers_badly "
            "failed: RuntimeError: register failed",
        ),
        "none-installed": (
            [],
            "no rlbasics.commands entry point is installed (the learners' commands are "
            "registered by installing rlbasics: pip install -e .)",
        ),
    }[request.param]

    def entry_points(group: str):
        assert group == rl_envs.cli.COMMANDS_GROUP
        return points

    monkeypatch.setattr(rl_envs.cli, "entry_points", entry_points)
    return named


def test_a_broken_entry_point_leaves_envs_and_solve_working(broken, capsys):
    assert rl_envs.cli.main(["envs"]) == 0
    assert rl_envs.cli.main(["solve", "RLBasics/CliffRoom-v0"]) == 0
    out, err = capsys.readouterr()
    assert "RLBasics/GridWorld-v0" in out and "-8.000" in out
    assert err == ""  # the failure is named only when a missing command is asked for
    with pytest.raises(SystemExit) as info:
        rl_envs.cli.main(["--help"])
    out, err = capsys.readouterr()
    assert info.value.code == 0 and _listed(out) == ("envs", "solve") and err == ""


def test_a_broken_entry_point_is_named_when_its_command_is_asked_for(broken, capsys):
    with pytest.raises(SystemExit) as info:
        rl_envs.cli.main(["compare", "RLBasics/GridWorld-v0", "--algo", "q-learning"])
    err = capsys.readouterr().err
    assert info.value.code == 2 and "Traceback" not in err
    assert err.splitlines()[-1] == (
        "rlbasics: error: argument command: invalid choice: 'compare' (choose from 'envs', "
        f"'solve'); {broken}"
    )


def test_an_unknown_command_is_argparses_error_when_every_entry_point_loads(capsys):
    with pytest.raises(SystemExit) as info:
        rl_envs.cli.main(["nope"])
    err = capsys.readouterr().err
    assert info.value.code == 2
    assert err.splitlines()[-1].startswith(
        "rlbasics: error: argument command: invalid choice: 'nope' (choose from 'envs', "
        "'solve', 'compare', "
    )
    assert "entry point" not in err


def test_the_module_runs_every_command():
    """``python -m rl_envs.cli`` (rl_envs.cli loaded twice: as __main__ and by
    baselines.cli) lists every command."""
    proc = subprocess.run(
        [sys.executable, "-m", "rl_envs.cli", "--help"], capture_output=True, text=True
    )
    assert proc.returncode == 0 and proc.stderr == ""
    assert _listed(proc.stdout) == COMMANDS


# ------------------------------------------------------------------ one JSON writer


def test_to_json_writes_every_non_finite_float_as_null_at_any_depth():
    import numpy as np

    obj = {"J": -np.inf, "curve": [1.5, float("nan"), (np.float64(np.inf), 2)], "n": 3}
    text = to_json(obj, indent=None)
    assert text == '{"J": null, "curve": [1.5, null, [null, 2]], "n": 3}'
    assert json.dumps({"J": -np.inf}) == '{"J": -Infinity}'  # what json.dumps alone writes
    assert to_json({"x": np.float64(0.1)}) == json.dumps({"x": 0.1})  # same digits
    with pytest.raises(TypeError, match="ndarray is not JSON serializable"):
        to_json({"x": np.zeros(2)})


def test_jsonable_keeps_what_json_holds_and_writes_the_rest_as_text():
    assert [jsonable(v) for v in ("a", 1, 0.5, True, None, [1], {"a": 1})] == [
        "a", 1, 0.5, True, None, [1], {"a": 1}
    ]  # fmt: skip
    assert jsonable((4, "step")) == "(4, 'step')"
    assert jsonable(int) == "<class 'int'>"


def test_the_lq_json_is_strict_json(capsys):
    """Before: ``rlbasics lq --method es --iterations 3 --json`` printed ``"J": -Infinity``
    (the update diverged), which JSON parsers other than Python's refuse."""

    def refuse(constant: str) -> None:
        raise AssertionError(f"{constant} in the JSON")

    assert rl_envs.cli.main(["lq", "--method", "es", "--iterations", "3", "--json"]) == 0
    summaries = json.loads(capsys.readouterr().out, parse_constant=refuse)
    assert any(m["J"] is None for m in summaries.values())  # the diverged variant

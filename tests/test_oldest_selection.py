"""What scripts/test-oldest.sh runs on the oldest gymnasium: every truth-layer test file.

The script lists its test files by hand (TESTS); this checks the list against the test files
themselves, read as source: a file belongs to the truth layer when every module it imports
(anywhere in it, a function's body included, plus a module-level ``pytest.importorskip``) is
the standard library, one of the package's own dependencies (numpy, scipy, gymnasium), the
test tools (pytest, hypothesis), ``rl_envs`` or another file of tests/. So a new truth-layer
test file is named here until it is added to the list, and a file that starts importing
``baselines`` (SB3, torch, ...) is named until it is taken off. A few files import nothing
more but run what does in a subprocess (the docs build, the documented commands): they are
left out by name below. The script's OLDEST must be pyproject.toml's lower bound for
gymnasium.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "test-oldest.sh"
TESTS_DIR = ROOT / "tests"

#: Top-level modules a truth-layer test may import, beyond the standard library and tests/.
TRUTH_MODULES = frozenset({"numpy", "scipy", "gymnasium", "pytest", "hypothesis", "rl_envs"})

#: Files that import only truth-layer modules but run, in a subprocess, what needs the
#: extras: name -> (a word that must occur in the file, why it is left out).
SUBPROCESS_EXTRAS = {
    "test_docs.py": ("mkdocs", "builds the docs site with mkdocs (the docs extra)"),
    "test_readme.py": ("baselines", "runs README/docs python blocks, which train learners"),
    "test_documented_commands.py": ("compare", "runs every documented rlbasics command"),
    "test_shown_outputs.py": ("rlbasics", "runs the documented commands with pasted output"),
}


def _local_modules() -> frozenset[str]:
    return frozenset({"tests", "conftest"} | {p.stem for p in TESTS_DIR.glob("*.py")})


def imported_modules(source: str) -> set[str]:
    """Top-level names of the modules ``source`` imports: every ``import``/``from`` statement
    (relative imports excepted), wherever it is, and ``pytest.importorskip("x")`` outside
    functions (which skips the whole file when ``x`` is missing)."""
    tree = ast.parse(source)
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])

    def module_level_skips(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                continue
            if (
                isinstance(child, ast.Call)
                and isinstance(child.func, ast.Attribute)
                and child.func.attr == "importorskip"
                and child.args
                and isinstance(child.args[0], ast.Constant)
                and isinstance(child.args[0].value, str)
            ):
                found.add(child.args[0].value.split(".")[0])
            module_level_skips(child)

    module_level_skips(tree)
    return found


def beyond_truth_layer(source: str, local: frozenset[str] = frozenset()) -> set[str]:
    """The modules ``source`` imports that are not the truth layer's (empty for a truth-layer
    test file); ``local`` are the names of the test modules beside it."""
    allowed = TRUTH_MODULES | sys.stdlib_module_names | local
    return {m for m in imported_modules(source) if m not in allowed}


def truth_layer_files() -> set[str]:
    """tests/test_*.py files of the truth layer, as ``tests/NAME.py``."""
    local = _local_modules()
    return {
        f"tests/{p.name}"
        for p in TESTS_DIR.glob("test_*.py")
        if p.name not in SUBPROCESS_EXTRAS and not beyond_truth_layer(p.read_text(), local)
    }


def _script_array(name: str) -> list[str]:
    m = re.search(rf"^{name}=\(\n(.*?)^\)", SCRIPT.read_text(), re.S | re.M)
    assert m, f"scripts/test-oldest.sh has no {name}=( ... ) array"
    return [line.strip() for line in m.group(1).splitlines() if line.strip()]


def _oldest() -> str:
    m = re.search(r"^OLDEST=([0-9][0-9.]*)$", SCRIPT.read_text(), re.M)
    assert m, "scripts/test-oldest.sh sets no OLDEST=<version>"
    return m.group(1)


def _release(version: str) -> tuple[int, ...]:
    parts = [int(p) for p in version.split(".")]
    while parts and parts[-1] == 0:
        parts.pop()
    return tuple(parts)


def test_the_script_runs_every_truth_layer_test_file():
    listed = _script_array("TESTS")
    assert listed == sorted(listed), "keep TESTS in scripts/test-oldest.sh sorted"
    expected = truth_layer_files()
    missing = sorted(expected - set(listed))
    extra = sorted(set(listed) - expected)
    assert not missing, f"add to TESTS in scripts/test-oldest.sh: {missing}"
    assert not extra, (
        f"take off TESTS in scripts/test-oldest.sh (gone, or importing beyond the truth "
        f"layer): {extra}"
    )


def test_the_selection_splits_the_suite():
    chosen = truth_layer_files()
    assert {"tests/test_model.py", "tests/test_solvers.py", "tests/test_sampler.py"} <= chosen
    local = _local_modules()
    for name, beyond in [
        ("test_compare.py", "baselines"),
        ("test_sb3_readout.py", "torch"),
        ("test_ray_sweep.py", "ray"),
    ]:
        assert f"tests/{name}" not in chosen
        assert beyond in beyond_truth_layer((TESTS_DIR / name).read_text(), local)


@pytest.mark.parametrize(
    ("source", "beyond"),
    [
        ("import numpy as np\nfrom scipy import sparse\nimport gymnasium.spaces\n", set()),
        ("import os, json\nfrom rl_envs.model import TabularModel\n", set()),
        ("from __future__ import annotations\nfrom . import helpers\n", set()),
        ("import stable_baselines3\n", {"stable_baselines3"}),
        ("import torch.nn as nn\n", {"torch"}),
        ("def test_x():\n    from baselines.compare import compare\n", {"baselines"}),
        ("import pytest\nray = pytest.importorskip('ray')\n", {"ray"}),
        ("import pytest\ndef test_x():\n    pytest.importorskip('ray')\n", set()),
        ("s = 'import torch'\n# import baselines\n", set()),
    ],
)
def test_beyond_truth_layer_reads_the_imports(source, beyond):
    assert beyond_truth_layer(source) == beyond


def test_files_left_out_by_name_would_otherwise_be_chosen():
    local = _local_modules()
    for name, (word, _why) in SUBPROCESS_EXTRAS.items():
        path = TESTS_DIR / name
        assert path.exists(), f"SUBPROCESS_EXTRAS names a missing file: {name}"
        source = path.read_text()
        assert word in source, f"{name} no longer mentions {word!r}: recheck why it is left out"
        assert not beyond_truth_layer(source, local), f"{name} needs no entry in SUBPROCESS_EXTRAS"


def test_oldest_is_the_lower_bound_pyproject_declares():
    pyproject = (ROOT / "pyproject.toml").read_text()
    lines = [ln for ln in pyproject.splitlines() if re.match(r'\s*"gymnasium[ <>=!~]', ln)]
    assert len(lines) == 1, lines
    m = re.match(r'\s*"gymnasium>=([0-9.]+),<([0-9.]+)",\s*#(.*)$', lines[0])
    assert m, f'expected "gymnasium>=LOW,<HIGH",  # tested: ... in pyproject.toml: {lines[0]!r}'
    oldest = _oldest()
    assert _release(m.group(1)) == _release(oldest), (m.group(1), oldest)
    assert f"oldest {oldest}" in m.group(3), m.group(3)


def test_ci_runs_the_oldest_job_after_the_suite():
    commands = [ln.strip() for ln in (ROOT / ".ci" / "run").read_text().splitlines() if ln.strip()]
    assert "bash scripts/test.sh" in commands
    assert "bash scripts/test-oldest.sh" in commands
    assert commands.index("bash scripts/test.sh") < commands.index("bash scripts/test-oldest.sh")

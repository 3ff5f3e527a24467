"""The package's layers import one way: truth below learners, solvers below envs, no cycles.

Every module of ``rl_envs`` and ``baselines`` is parsed (imports inside functions count:
a lazy import is still a dependency; imports under ``if TYPE_CHECKING:`` do not, as they
never run). An import becomes an edge to the most specific module of ours it names:
``from baselines import plots`` is an edge to ``baselines.plots``, ``from rl_envs.solvers
import lq_solve`` one to ``rl_envs.solvers``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("rl_envs", "baselines")

#: Each module's layer, lowest first; a module may import only from its own layer or below
#: (docs/layout.md draws the same table). A new module must be placed here.
LAYERS: dict[str, int] = {
    # rl_envs: the truth
    "rl_envs.checks": 0,
    "rl_envs.model": 1,
    "rl_envs.lq_system": 1,
    "rl_envs.solvers": 2,
    "rl_envs.envs": 3,
    "rl_envs.text": 4,
    "rl_envs.vector": 4,
    "rl_envs.registration": 4,
    "rl_envs": 5,
    "rl_envs.cli": 6,
    "rl_envs.zoo": 6,
    # baselines: the learners, judged against the truth
    "baselines.files": 10,
    "baselines.algos": 10,
    "baselines.values": 10,
    "baselines.config": 10,
    "baselines.wrappers": 10,
    "baselines.truth.core": 11,
    "baselines.truth.tabular": 12,
    "baselines.truth.bandit": 12,
    "baselines.truth.lq": 12,
    "baselines.truth.rollout": 12,
    "baselines.truth.select": 13,
    "baselines.truth": 13,
    "baselines.tabular": 14,
    "baselines.bandits": 14,
    "baselines.lq": 14,
    "baselines.sb3": 14,
    "baselines.reinforce": 14,
    "baselines.vec": 14,
    "baselines.kernels_jit": 14,  # numba, imported only by kernels, when a kernel runs
    "baselines.kernels": 15,
    "baselines.comparison": 15,
    "baselines.plan": 15,
    "baselines.training": 16,
    "baselines.plots": 17,
    "baselines.batched": 17,  # imports training (judging); compare and sweeps call it
    "baselines.compare": 18,
    "baselines.geron": 19,
    "baselines.sweep.lines": 19,  # the sweep package, bottom up
    "baselines.sweep.spec": 20,
    "baselines.sweep.store": 21,
    "baselines.sweep.worker": 22,
    "baselines.sweep.pool": 23,
    "baselines.sweep.ray_backend": 23,
    "baselines.sweep.runner": 24,
    "baselines.sweep": 25,
    "baselines.report": 26,
    "baselines.cli": 27,
    "baselines": 27,
}


def _modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            found[name] = path
    return found


MODULES = _modules()


def _type_checking_only(node: ast.AST) -> bool:
    test = getattr(node, "test", None)
    return isinstance(node, ast.If) and (
        (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
        or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")
    )


def _imports(tree: ast.AST) -> list[tuple[int, str, tuple[str, ...]]]:
    """``(line, module, names)`` of every import that runs, in functions too, and of every
    ``importlib.import_module("literal")``; a relative import (the package writes none,
    and this graph would not place it) is a ValueError."""
    found = []
    stack = [tree]
    while stack:
        node = stack.pop()
        if _type_checking_only(node):
            stack.extend(node.orelse)  # the else branch runs
            continue
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name, ()) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                raise ValueError(f"line {node.lineno}: a relative import; write the full name")
            found.append((node.lineno, node.module, tuple(a.name for a in node.names)))
        elif _import_module_literal(node):
            found.append((node.lineno, node.args[0].value, ()))
        stack.extend(ast.iter_child_nodes(node))
    return found


def _import_module_literal(node: ast.AST) -> bool:
    """``importlib.import_module("x")`` or ``import_module("x")`` with a string literal."""
    if not (isinstance(node, ast.Call) and node.args):
        return False
    func = node.func
    name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
    first = node.args[0]
    return (
        name == "import_module" and isinstance(first, ast.Constant) and isinstance(first.value, str)
    )


def _ours(name: str) -> str | None:
    """The most specific module of ours that ``name`` (dotted) is or lies in."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _edges() -> dict[str, dict[str, int]]:
    """``{module: {imported module: first line}}`` over our modules."""
    edges: dict[str, dict[str, int]] = {}
    for name, path in MODULES.items():
        out = edges.setdefault(name, {})
        for line, module, names in _imports(ast.parse(path.read_text(encoding="utf-8"))):
            targets = [_ours(f"{module}.{n}") for n in names] if names else [_ours(module)]
            for target in (t if t is not None else _ours(module) for t in targets):
                if target is not None and target != name:
                    out.setdefault(target, line)
    return edges


EDGES = _edges()


def _layer(module: str) -> int:
    name = module
    while name not in LAYERS:
        name = name.rpartition(".")[0]
        if not name:
            raise KeyError(module)
    return LAYERS[name]


def _where(source: str, target: str) -> str:
    return f"{MODULES[source].relative_to(ROOT)}:{EDGES[source][target]} imports {target}"


def test_the_graph_sees_imports_inside_functions_and_skips_type_checking(tmp_path):
    tree = ast.parse(
        "from typing import TYPE_CHECKING\n"
        "import rl_envs.model\n"
        "if TYPE_CHECKING:\n    from baselines.compare import Comparison\n"
        "else:\n    import baselines.files\n"
        "def f():\n    from baselines import plots\n"
        "def g():\n    return importlib.import_module('baselines.report')\n"
    )
    found = {module for _, module, _ in _imports(tree)}
    assert found == {"typing", "rl_envs.model", "baselines.files", "baselines", "baselines.report"}
    with pytest.raises(ValueError, match="line 2: a relative import"):
        _imports(ast.parse("import os\nfrom . import compare\n"))
    assert _ours("baselines.plots") == "baselines.plots"
    assert _ours("rl_envs.solvers.lq_solve") == "rl_envs.solvers"
    assert _ours("numpy") is None


def test_every_module_has_a_layer():
    unplaced = []
    for module in MODULES:
        try:
            _layer(module)
        except KeyError:
            unplaced.append(module)
    assert not unplaced, f"place these modules in tests/test_layers.py LAYERS: {unplaced}"


def test_rl_envs_never_imports_baselines():
    bad = [
        _where(m, t)
        for m, targets in EDGES.items()
        if m.startswith("rl_envs")
        for t in targets
        if t.startswith("baselines")
    ]
    assert not bad, "the truth layer must not depend on the learners:\n" + "\n".join(bad)


def test_the_solvers_import_only_the_model_layer_and_checks():
    allowed = ("rl_envs.solvers", "rl_envs.model", "rl_envs.checks", "rl_envs.lq_system")
    bad = [
        _where(m, t)
        for m, targets in EDGES.items()
        if m.startswith("rl_envs.solvers")
        for t in targets
        if not t.startswith(allowed)
    ]
    assert not bad, "\n".join(bad)


def test_every_import_goes_down_or_across_a_layer():
    bad = [
        f"{_where(m, t)} (layer {_layer(m)} -> {_layer(t)})"
        for m, targets in EDGES.items()
        for t in targets
        if _layer(t) > _layer(m)
    ]
    assert not bad, "imports that go up a layer:\n" + "\n".join(bad)


def _cycles(edges: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}, "d": {"a": 1}}) == [
        ["a", "b", "c"]
    ]
    assert _cycles({"a": {"b": 1}, "b": {}}) == []


def test_there_is_no_import_cycle():
    assert _cycles(EDGES) == []


@pytest.mark.parametrize(
    "module", ["rl_envs.solvers", "rl_envs.model", "rl_envs.checks", "rl_envs.lq_system"]
)
def test_the_truth_layer_below_the_envs_loads_no_env(module):
    """Importing a solver (or the model) loads no env module: the import runs in a fresh
    interpreter, and what it loaded is read off ``sys.modules``."""
    import subprocess
    import sys

    code = (
        f"import sys, {module}\n"
        "print(sorted(m for m in sys.modules if m.startswith(('rl_envs.envs', 'baselines'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_tabular_learner_registry_is_the_algos_registry():
    from baselines.algos import ALGOS, SB3_NAMES, TABULAR_NAMES, TORCH_NAMES
    from baselines.sb3 import CONTRIB_ALGOS, SB3_ALGOS
    from baselines.tabular import LEARNERS

    assert tuple(LEARNERS) == TABULAR_NAMES
    assert tuple(SB3_ALGOS) + tuple(CONTRIB_ALGOS) == SB3_NAMES
    assert ALGOS == SB3_NAMES + TABULAR_NAMES + TORCH_NAMES

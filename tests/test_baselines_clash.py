"""OpenAI's ``baselines`` is also the top-level package ``baselines`` (issue 19): with both
installed, whichever comes first on sys.path is imported. Either way the user is told which
one won and what to do, instead of a bare ``No module named 'baselines.compare'``.

A stand-in for OpenAI's package (a ``baselines`` package with a ``baselines`` dist-info) is
written into tmp_path and put on PYTHONPATH before or after the checkout.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


@pytest.fixture
def openai_baselines(tmp_path: Path) -> Path:
    site = tmp_path / "site"
    (site / "baselines").mkdir(parents=True)
    (site / "baselines" / "__init__.py").write_text('"""A stand-in for OpenAI baselines."""\n')
    info = site / "baselines-0.1.6.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: baselines\nVersion: 0.1.6\n")
    return site


def _run(argv: list[str], pythonpath: list[Path], cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(map(str, pythonpath)))
    return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_ours_first_warns_that_the_other_is_hidden(openai_baselines: Path, tmp_path: Path):
    code = "import baselines, baselines.compare; print(baselines.__file__)"
    proc = _run([sys.executable, "-c", code], [ROOT, openai_baselines], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str(ROOT / "baselines" / "__init__.py")
    assert "another package named 'baselines' is installed (baselines 0.1.6 at" in proc.stderr
    assert "pip uninstall baselines" in proc.stderr


def test_theirs_first_the_cli_says_what_hides_the_learners(openai_baselines: Path, tmp_path):
    argv = [str(BIN / "rlbasics"), "compare", "RLBasics/GridWorld-v0"]
    proc = _run(argv, [openai_baselines], tmp_path)
    assert proc.returncode in (1, 2)  # 2: the entry point failed; 1: compare's import did
    assert "another package named 'baselines' is installed: baselines 0.1.6 at" in proc.stderr
    assert "hides RLBasics' learners" in proc.stderr
    solve = _run([str(BIN / "rlbasics"), "solve", "RLBasics/RecyclingRobot-v0"],
                 [openai_baselines], tmp_path)  # fmt: skip
    assert solve.returncode == 0 and "V*" in solve.stdout  # the truth layer still works


def test_no_clash_no_warning(tmp_path: Path):
    proc = _run([sys.executable, "-W", "error", "-c", "import baselines"], [], tmp_path)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr

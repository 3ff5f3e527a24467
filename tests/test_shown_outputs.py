"""Every command output pasted into README.md and docs/**/*.md is what the command prints.

A ```text block whose first line is ``$ rlbasics ...`` and which goes on with more lines is
a pasted run: the command runs as written (its budget included: the page shows what that
budget gives) as the installed console script, in a fresh process with its working
directory in pytest's ``tmp_path``, and its stdout must match the rest of the block as
doctest compares (ELLIPSIS, NORMALIZE_WHITESPACE): ``...`` stands for a wall time or for
lines the page leaves out; every number shown is checked. The README's output of
``bash scripts/main.sh`` (the ```text block after the ```bash block that runs it) is checked
the same way against the command the script ends with, read from the script.

Blocks that list commands without output are run with tiny budgets by
tests/test_documented_commands.py instead.
"""

from __future__ import annotations

import doctest
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
FENCE = re.compile(r"^```([\w+-]*)[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
BIN = Path(sys.executable).parent
MAIN_SCRIPT = "bash scripts/main.sh"


@dataclass(frozen=True)
class Shown:
    page: str  # relative to the checkout
    line: int  # of the opening fence
    argv: tuple[str, ...]  # the command, "rlbasics" first
    output: str  # what the page shows it printing

    @property
    def id(self) -> str:
        return f"{self.page.removesuffix('.md')}:line{self.line}"


def main_script_command() -> tuple[str, ...]:
    """The ``rlbasics`` command scripts/main.sh ends with (``"$@"`` dropped)."""
    last = (ROOT / "scripts" / "main.sh").read_text().strip().splitlines()[-1]
    argv = [a for a in shlex.split(last) if a != "$@"]
    assert argv[0].endswith("/rlbasics"), f"scripts/main.sh no longer ends with rlbasics: {last}"
    return ("rlbasics", *argv[1:])


def shown_outputs(text: str, page: str) -> list[Shown]:
    """The pasted runs of one page: ``$ rlbasics`` blocks with output, and the output of
    ``bash scripts/main.sh``."""
    blocks = list(FENCE.finditer(text))
    out = []
    for i, m in enumerate(blocks):
        lang, body = m.group(1), m.group(2)
        line = text.count("\n", 0, m.start()) + 1
        first, _, rest = body.partition("\n")
        if lang == "text" and first.startswith("$ rlbasics") and rest.strip():
            assert "$ " not in rest.splitlines()[0], f"{page}:{line}: one command per output block"
            out.append(Shown(page, line, tuple(shlex.split(first[2:], comments=True)), rest))
        elif lang == "text" and i and blocks[i - 1].group(2).strip() == MAIN_SCRIPT:
            out.append(Shown(page, line, main_script_command(), body))
    return out


TEXTS = {p.relative_to(ROOT).as_posix(): p.read_text(encoding="utf-8") for p in PAGES}
SHOWN = [s for page, text in TEXTS.items() for s in shown_outputs(text, page)]


def test_the_pasted_runs_are_found() -> None:
    pages = {s.page for s in SHOWN}
    assert {"README.md", "docs/quickstart.md", "docs/guides/own-map.md"} <= pages
    assert any(s.argv == main_script_command() for s in SHOWN if s.page == "README.md")
    assert len(SHOWN) >= 6


def test_parser_takes_a_command_with_output_and_the_main_script() -> None:
    text = (
        "```text\n$ rlbasics solve X   # note\nV* 1.0\n```\n"
        "```text\n$ rlbasics envs\n```\n"  # no output shown: not a pasted run
        f"```bash\n{MAIN_SCRIPT}\n```\nprose\n```text\nverdict\n```\n"
    )
    first, second = shown_outputs(text, "p.md")
    assert (first.line, first.argv, first.output) == (1, ("rlbasics", "solve", "X"), "V* 1.0\n")
    assert (second.argv, second.output) == (main_script_command(), "verdict\n")


@pytest.mark.slow
@pytest.mark.parametrize("shown", SHOWN, ids=[s.id for s in SHOWN])
def test_pasted_output_is_what_the_command_prints(shown: Shown, tmp_path: Path) -> None:
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run(
        [str(BIN / shown.argv[0]), *shown.argv[1:]],
        cwd=tmp_path,
        env=env,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    where = f"{shown.page}:{shown.line}: $ {shlex.join(shown.argv)}"
    assert proc.returncode == 0, f"{where}\nexit status {proc.returncode}\n{proc.stderr[-3000:]}"
    checker = doctest.OutputChecker()
    if not checker.check_output(shown.output, proc.stdout, FLAGS):
        diff = checker.output_difference(doctest.Example("", shown.output), proc.stdout, FLAGS)
        pytest.fail(f"{where}: the page shows another output\n{diff}")

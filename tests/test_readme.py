"""Every ```python block of README.md and of docs/**/*.md runs as written and prints what
the page shows.

Each block runs as a script of its own (``python block.py``) in a fresh process, with the
working directory in pytest's ``tmp_path`` so anything it writes lands there. The fenced
```text block right after it is its output: the printed output must match it, compared as
doctest does with ELLIPSIS and NORMALIZE_WHITESPACE (``...`` stands for what changes between
runs, such as a wall time; every number shown is checked). A block whose first line says
``# needs a Ray cluster`` is skipped; nothing else is. A block shown on two pages with the
same output (README's example is also in the docs) runs once. The pages generated at build
time (docs/gen_pages.py) are not files in docs/ and print no python blocks.
"""

from __future__ import annotations

import doctest
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: README.md and every page of the docs site (sorted, so the test ids are stable).
PAGES = [README, *sorted((ROOT / "docs").rglob("*.md"))]
#: A fenced block: its language (may be empty) and its body.
FENCE = re.compile(r"^```([\w+-]*)[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)
#: Blocks whose first line says this need a cluster and are skipped.
NEEDS_CLUSTER = re.compile(r"^#\s*needs a Ray cluster", re.I)
#: Blocks that train learners (torch, SB3, a process pool) or build the 10^6-state room.
SLOW_HINTS = ("baselines", "10^6")
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


@dataclass(frozen=True)
class Block:
    lang: str
    code: str
    line: int  # of the opening fence in its page
    output: str | None = None  # the ```text block right after a python block
    page: str = "README.md"  # relative to the checkout

    @property
    def title(self) -> str:
        first = next((s for s in self.code.splitlines() if s.strip()), "")
        return f"{self.page}:{self.line}: {first.strip()}"


def fenced_blocks(text: str) -> list[Block]:
    return [
        Block(m.group(1), m.group(2), text.count("\n", 0, m.start()) + 1)
        for m in FENCE.finditer(text)
    ]


def python_blocks(text: str, page: str = "README.md") -> list[Block]:
    """The python blocks, each with the ```text block that follows it as its output."""
    blocks = fenced_blocks(text)
    out = []
    for i, block in enumerate(blocks):
        if block.lang != "python":
            continue
        after = blocks[i + 1] if i + 1 < len(blocks) else None
        shown = after.code if after is not None and after.lang == "text" else None
        out.append(Block(block.lang, block.code, block.line, shown, page))
    return out


TEXTS = {path.relative_to(ROOT).as_posix(): path.read_text(encoding="utf-8") for path in PAGES}
ALL_BLOCKS = [b for page, text in TEXTS.items() for b in python_blocks(text, page)]


def _unique(blocks: list[Block]) -> list[Block]:
    """The first of each (code, output) pair: a block repeated on another page runs once."""
    seen: set[tuple[str, str | None]] = set()
    out = []
    for block in blocks:
        if (block.code, block.output) not in seen:
            seen.add((block.code, block.output))
            out.append(block)
    return out


BLOCKS = _unique(ALL_BLOCKS)


def _param(block: Block) -> pytest.param:
    slow = any(hint in block.code for hint in SLOW_HINTS)
    page = block.page.removesuffix(".md")
    return pytest.param(
        block, id=f"{page}:line{block.line}", marks=[pytest.mark.slow] if slow else []
    )


def test_every_python_fence_is_collected() -> None:
    for page, text in TEXTS.items():
        opened = [i for i, line in enumerate(text.splitlines(), 1) if line.startswith("```python")]
        collected = [b.line for b in ALL_BLOCKS if b.page == page]
        assert collected == opened, f"{page}: a ```python fence is not closed by a ``` line"
    assert len(BLOCKS) >= 6
    assert any(b.page.startswith("docs/") for b in BLOCKS), "no python block in docs/"


def test_a_repeated_block_runs_once() -> None:
    one, two = python_blocks("```python\nprint(1)\n```\n```text\n1\n```\n", "a.md") * 2
    other = Block("python", "print(1)\n", 1, "2\n", "b.md")
    assert _unique([one, two, other]) == [one, other]


@pytest.mark.parametrize("block", [_param(b) for b in BLOCKS])
def test_block_shows_its_output(block: Block) -> None:
    if NEEDS_CLUSTER.match(block.code.lstrip()):
        pytest.skip(f"{block.title}: needs a Ray cluster")
    assert block.output is not None, (
        f"{block.title}: no ```text block right after it shows what it prints"
    )
    assert block.output.strip(), f"{block.title}: its ```text block is empty"


@pytest.mark.parametrize("block", [_param(b) for b in BLOCKS])
def test_block_runs_and_prints_what_the_readme_shows(block: Block, tmp_path: Path) -> None:
    if NEEDS_CLUSTER.match(block.code.lstrip()):
        pytest.skip(f"{block.title}: needs a Ray cluster")
    script = tmp_path / "block.py"
    script.write_text(block.code, encoding="utf-8")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    proc = subprocess.run(
        [sys.executable, script.name],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert proc.returncode == 0, f"{block.title}\nexit status {proc.returncode}\n{proc.stderr}"
    assert block.output is not None, f"{block.title}: no ```text block shows its output"
    checker = doctest.OutputChecker()
    if not checker.check_output(block.output, proc.stdout, FLAGS):
        example = doctest.Example(source="", want=block.output)
        diff = checker.output_difference(example, proc.stdout, FLAGS)
        pytest.fail(f"{block.title}: the output differs from the page's\n{diff}")


def test_output_check_is_strict_on_numbers() -> None:
    """The comparison the blocks go through: a changed digit fails, ``...`` elides, spacing
    does not matter."""
    checker = doctest.OutputChecker()
    shown = "J* = -51.5026\nseed 0  ... s\n"
    assert checker.check_output(shown, "J* = -51.5026\nseed 0  62.9 s\n", FLAGS)
    assert checker.check_output(shown, "J*  =  -51.5026\n\nseed 0 1 s\n", FLAGS)
    assert not checker.check_output(shown, "J* = -51.5027\nseed 0  62.9 s\n", FLAGS)
    assert not checker.check_output(shown, "J* = -51.5026\n", FLAGS)


def test_parser_pairs_a_block_with_the_text_block_after_it() -> None:
    text = "x\n```python\nprint(1)\n```\n\nprints\n\n```text\n1\n```\n```python\npass\n```\n"
    first, second = python_blocks(text)
    assert (first.line, first.code, first.output) == (2, "print(1)\n", "1\n")
    assert (second.line, second.output) == (11, None)

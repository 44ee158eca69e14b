"""Every fenced `bash` and `python` block of README.md and docs/ runs as written, from a copy of
the repository's scenarios, in the order the page gives them (a page's blocks share one
working directory, so a block may use what an earlier one wrote).

A block's info string may say more after its language:

- `exit=N`: it ends with exit code N (`auvsim check` of a scenario built to fail is 1);
- `needs=display` or `needs=cluster`: it needs what CI does not have (a screen, a Dask or SLURM
  cluster), so it is not run here;
- `needs=ci`: it is the set-up `.ci/run` itself performs on a fresh machine (a new virtual
  environment and `pip install`), not run again here;
- a ```` ```toml file=PATH ```` block is written to PATH (a scenario a tutorial asks for).

Blocks in other languages (`text`, `toml` without a file, `console`) are shown, not run.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
RUNNABLE = ("bash", "python")
NOT_HERE = ("display", "cluster", "ci")
_FENCE = re.compile(r"^```([\w-]+)([^\n]*)\n(.*?)^```[ \t]*$", re.M | re.S)
# A block may take this long; a page's blocks, together, the sum of theirs.
_BLOCK_TIMEOUT_S = 600


@dataclass(frozen=True)
class Block:
    page: Path
    line: int
    language: str
    options: dict[str, str]
    text: str

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks(page: Path) -> list[Block]:
    text = page.read_text(encoding="utf-8")
    out = []
    for m in _FENCE.finditer(text):
        options = dict(
            part.split("=", 1) if "=" in part else (part, "") for part in m.group(2).split()
        )
        line = text[: m.start()].count("\n") + 1
        out.append(Block(page, line, m.group(1), options, m.group(3)))
    return out


def _workspace(tmp: Path) -> Path:
    """A working directory with copies of the scenarios a page runs (it may write next to
    them) and the test scenarios it names."""
    shutil.copytree(ROOT / "scenarios", tmp / "scenarios")
    (tmp / "tests").mkdir()
    shutil.copytree(ROOT / "tests" / "scenarios", tmp / "tests" / "scenarios")
    return tmp


def _run(block: Block, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.setdefault("MPLBACKEND", "Agg")
    if block.language == "bash":
        cmd = ["bash", "-e", "-o", "pipefail", "-c", block.text]
    else:
        cmd = [sys.executable, "-c", block.text]
    return subprocess.run(
        cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=_BLOCK_TIMEOUT_S
    )


def _pages_with_blocks() -> list[Path]:
    return [p for p in PAGES if any(b.language in RUNNABLE for b in blocks(p))]


@pytest.mark.parametrize("page", _pages_with_blocks(), ids=lambda p: p.name)
def test_every_block_of_the_page_runs(page, tmp_path):
    cwd = _workspace(tmp_path)
    ran = 0
    for block in blocks(page):
        if block.language == "toml" and "file" in block.options:
            target = cwd / block.options["file"]
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(block.text, encoding="utf-8")
            continue
        if block.language not in RUNNABLE:
            continue
        needs = block.options.get("needs")
        if needs is not None:
            assert needs in NOT_HERE, f"{block.where}: unknown needs={needs}"
            continue
        done = _run(block, cwd)
        expected = int(block.options.get("exit", "0"))
        assert done.returncode == expected, (
            f"{block.where}: exit {done.returncode}, expected {expected}\n"
            f"--- stdout\n{done.stdout[-3000:]}\n--- stderr\n{done.stderr[-3000:]}"
        )
        ran += 1
    assert ran >= 1


def test_every_page_marks_what_it_does_not_run():
    """A block that is not run says why (`needs=...`), and a runnable language is one this
    test knows: nothing is skipped silently."""
    problems = []
    for page in PAGES:
        for b in blocks(page):
            if b.language in ("sh", "shell", "py", "python3", "console-python"):
                problems.append(f"{b.where}: write ```bash or ```python, not ```{b.language}")
            needs = b.options.get("needs")
            if needs is not None and needs not in NOT_HERE:
                problems.append(f"{b.where}: needs={needs} is not one of {NOT_HERE}")
    assert not problems, "\n".join(problems)


def test_the_check_reads_fences_and_options():
    text = "intro\n```bash exit=1\nauvsim check x\n```\n```python needs=display\nimport a\n```\n"
    page = ROOT / "README.md"
    found = [
        (b.language, b.options, b.text)
        for b in (
            Block(
                page, 1, m.group(1), dict(p.split("=", 1) for p in m.group(2).split()), m.group(3)
            )
            for m in _FENCE.finditer(text)
        )
    ]
    assert found == [
        ("bash", {"exit": "1"}, "auvsim check x\n"),
        ("python", {"needs": "display"}, "import a\n"),
    ]

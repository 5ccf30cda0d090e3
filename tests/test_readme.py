"""Every ```python block of README.md and docs/*.md runs as written.

The blocks of one file run in order in one namespace (a later block may use what an
earlier one made), in a fresh temporary folder. Blocks fenced otherwise (```text,
```bash, ```python-norun, ...) are not run.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
FENCE = re.compile(r"^```(?P<info>[^\n`]*)\n(?P<code>.*?)^```\s*$", re.MULTILINE | re.DOTALL)


def python_blocks(text: str) -> list[tuple[int, str]]:
    """(line number, code) of each block fenced exactly as ```python."""
    blocks = []
    for match in FENCE.finditer(text):
        if match.group("info").strip() == "python":
            blocks.append((text.count("\n", 0, match.start("code")) + 1, match.group("code")))
    return blocks


DOCUMENTS = [p for p in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
             if python_blocks(p.read_text(encoding="utf-8"))]


def test_the_fence_reader():
    text = "a\n```python\nx = 1\n```\n```text\nnot run\n```\n```python-norun\nno\n```\n```python\ny = x\n```\n"
    assert python_blocks(text) == [(3, "x = 1\n"), (12, "y = x\n")]


def test_the_readme_has_runnable_blocks():
    assert REPO / "README.md" in DOCUMENTS


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.relative_to(REPO).as_posix())
def test_every_python_block_runs(document, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__readme__"}
    for line, code in python_blocks(document.read_text(encoding="utf-8")):
        name = f"{document.relative_to(REPO).as_posix()}, block at line {line}"
        exec(compile(code, name, "exec"), namespace)

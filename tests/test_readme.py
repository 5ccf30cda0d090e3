"""Every ```python block of README.md and docs/*.md runs as written.

The blocks of one file run in order in one namespace (a later block may use what an
earlier one made), in a fresh temporary folder. Blocks fenced otherwise (```text,
```bash, ```python-norun, ...) are not run.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from straight_walk import node_spacing, node_xs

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
def test_every_python_block_runs(document, tmp_path, monkeypatch, capsys):
    """Each block runs without error, and a block that prints prints something."""
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__readme__"}
    for line, code in python_blocks(document.read_text(encoding="utf-8")):
        name = f"{document.relative_to(REPO).as_posix()}, block at line {line}"
        capsys.readouterr()
        exec(compile(code, name, "exec"), namespace)
        if re.search(r"^\s*print\(", code, flags=re.M):
            assert capsys.readouterr().out.strip(), f"{name}: prints nothing"


def test_the_readme_example_prints_what_its_geometry_gives(tmp_path, monkeypatch, capsys):
    """The walk of the README: 20 m in steps of 0.1 m, an office (desk, monitor) for
    x < 10 m, then a kitchen (stove). A node per metre (``node_spacing``, from
    configuration A's a_t and e), so nodes 0..20 at x = 0..20; nodes 0-9 see the
    office, 10-20 the stove. The path from node 0 to the nearest kitchen node runs
    through every node in between to node 10: ten spacings, 10 m."""
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__readme__"}
    for line, code in python_blocks((REPO / "README.md").read_text(encoding="utf-8")):
        exec(compile(code, f"README.md, block at line {line}", "exec"), namespace)
    printed = capsys.readouterr().out.splitlines()
    assert len(printed) == 4, printed
    xs = node_xs(0.0, 20.0, 0.1)
    assert node_spacing(0.1) == pytest.approx(1.0) and len(xs) == 21
    categories = [int(c) for c in printed[0].strip("[]").split()]
    office = [c for x, c in zip(xs, categories) if x < 10.0]
    kitchen = [c for x, c in zip(xs, categories) if x >= 10.0]
    assert len(categories) == len(xs) and len(set(office)) == 1 and len(set(kitchen)) == 1
    assert office[0] != kitchen[0]
    # the category of the last node is named: its places are called so, the office's
    # (unlike every named place, as they saw no stove) have no name yet
    first_kitchen = next(i for i, x in enumerate(xs) if x >= 10.0)
    assert ast.literal_eval(printed[1]) == [None] * first_kitchen + ["kitchen"] * (len(xs) - first_kitchen)
    nodes, metres = ast.literal_eval(printed[2])
    assert nodes == list(range(first_kitchen + 1)) == list(range(11))
    assert metres == pytest.approx(xs[first_kitchen] - xs[0]) == pytest.approx(10.0)
    # the one question is about an office place, the only places without a name
    (question,) = ast.literal_eval(printed[3])
    assert question["environment"] == "building-1" and xs[question["node"]] < 10.0
    assert {name for name, _ in question["objects"]} <= {"desk", "monitor"} and question["objects"]
    assert (tmp_path / "robot.semmap").is_file()

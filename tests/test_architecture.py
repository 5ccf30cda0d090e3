"""The layout of the package (docs/architecture.md) and its promise that nothing changed for users.

* the import contracts of pyproject.toml hold (``lint-imports``: layers, imports
  only downward, no cycle);
* no module imports another module's private name, or reaches into one through
  an imported module;
* the kernel modules are listed where the kernels' caches are stamped;
* the module paths of earlier versions are the new modules themselves, quietly;
* what the last version before the layout wrote (tests/data/f5da02e) is what
  this one writes and reads: ``semmap reproduce all``'s results.json and
  report.md byte for byte, and its saved models load and answer the same.
"""
from __future__ import annotations

import ast
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from semmap._moved import MOVED

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "semmap"
BEFORE = Path(__file__).parent / "data" / "f5da02e"


def _module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _package_of(module: str, path: Path) -> str:
    return module if path.name == "__init__.py" else module.rpartition(".")[0]


def _resolve(module: str, path: Path, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = _package_of(module, path).split(".")
    base = base[: len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def private_reach_ins() -> list[str]:
    """Every import of another module's private name, of a private module from
    outside its package, and every ``module._name`` of an imported semmap module."""
    modules = _modules()
    found = []
    for module, path in modules.items():
        package = _package_of(module, path)
        tree = ast.parse(path.read_text(encoding="utf-8"))
        imported_modules: dict[str, str] = {}  # local name -> semmap module it stands for
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                target = _resolve(module, path, node)
                if not target.startswith("semmap"):
                    continue
                private_parts = [p for p in target.split(".") if _is_private(p)]
                if private_parts and target.rpartition(".")[0] != package:
                    found.append(f"{module}: imports the private module {target}")
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    if sub in modules:  # a module of the package
                        imported_modules[alias.asname or alias.name] = sub
                        if _is_private(alias.name) and target != package:
                            found.append(f"{module}: imports the private module {sub}")
                    elif _is_private(alias.name):
                        found.append(f"{module}: imports {target}'s private name {alias.name}")
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith("semmap") and alias.asname:
                        imported_modules[alias.asname] = alias.name
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in imported_modules and _is_private(node.attr)):
                found.append(f"{module}: uses {imported_modules[node.value.id]}.{node.attr}")
    return found


def test_import_contracts_hold():
    lint = Path(sys.executable).with_name("lint-imports")
    if not lint.exists():
        lint = shutil.which("lint-imports")
    assert lint, "import-linter is a dev dependency: pip install -e '.[dev]'"
    run = subprocess.run([str(lint)], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "0 broken" in run.stdout


def test_no_module_reaches_into_another_modules_private_names():
    assert private_reach_ins() == []


def test_the_private_name_check_finds_each_kind_of_reach_in(tmp_path, monkeypatch):
    # the check itself, on a small package of the three kinds (and one allowed import)
    import tests.test_architecture as me

    pkg = tmp_path / "semmap"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from . import _helpers\n")                       # allowed: its own
    (pkg / "_helpers.py").write_text("def _secret(): pass\n")
    (pkg / "a.py").write_text("def _hidden(): pass\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text("from ..a import _hidden\n"                       # a private name
                                      "from .. import _helpers\n"                       # another package's module
                                      "from .. import a\n\ndef f():\n    return a._hidden\n")  # a reach-in
    monkeypatch.setattr(me, "REPO", tmp_path)
    monkeypatch.setattr(me, "PACKAGE", pkg)
    assert sorted(me.private_reach_ins()) == [
        "semmap.sub.b: imports semmap.a's private name _hidden",
        "semmap.sub.b: imports the private module semmap._helpers",
        "semmap.sub.b: uses semmap.a._hidden",
    ]


def test_the_kernel_modules_are_exactly_those_that_define_kernels():
    from semmap.kernels.sources import KERNEL_MODULES, kernel_files

    defining = []
    for module, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef) and any(
                    isinstance(d, ast.Name) and d.id in ("njit", "njit_inline") for d in node.decorator_list):
                defining.append(module)
                break
    assert sorted(defining) == sorted(KERNEL_MODULES)
    assert all(f.is_file() for f in kernel_files())


def test_old_module_paths_are_the_new_modules_and_say_nothing():
    code = "\n".join([
        "import importlib, json, warnings",
        "warnings.simplefilter('error')",
        f"moved = {MOVED!r}",
        "same = {old: importlib.import_module(old) is importlib.import_module(new) for old, new in moved.items()}",
        "from semmap.datasets import load_cold, sequence_names",
        "from semmap.mapper import SemanticMapper, observe_run",
        "from semmap.app.server import create_app",
        "from semmap.viewers.mcap import export_mcap",
        "import semmap.topological_map as tm",
        "import semmap.core.mapper as mapper",
        "assert SemanticMapper is mapper.SemanticMapper and tm.__spec__.name == 'semmap.core.topological_map'",
        "print(json.dumps(same))",
    ])
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         cwd=REPO, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""
    assert json.loads(run.stdout) == {old: True for old in MOVED}


@pytest.mark.parametrize("name", ["olarfdssom", "mapcontext"])
def test_models_saved_before_the_layout_load_and_answer_the_same(name, tmp_path):
    from semmap import SemanticMapper

    expected = json.loads((BEFORE / "expected.json").read_text())[name]
    path = tmp_path / f"{name}.semmap"
    shutil.copy(BEFORE / f"{name}.semmap", path)
    sm = SemanticMapper.load(path)
    assert {e: sm.categories(e).tolist() for e in sm.maps_} == expected["categories"]
    assert {str(k): v for k, v in sm.names().items()} == expected["names"]
    assert sm.labels() == expected["labels"] and sm.n_transitions_ == expected["n_transitions"]
    # what places are called follows the naming model of this version (docs/naming.md); the
    # place that version's label names is called so, as then
    named = next(r for r in expected["labels"] if r["kind"] == "place")
    assert sm.place_names("west")[named["node"]] == expected["place_names"][named["node"]] == named["text"]
    # and it learns on exactly as it would have: saved again, it loads to the same state
    sm.observe_many(np.column_stack([np.linspace(0, 5, 50), np.zeros(50)]), np.full((50, 4), 0.3))
    sm.save(path)
    again = SemanticMapper.load(path)
    assert again.categories("west").tolist() == sm.categories("west").tolist()


def test_reproduce_all_writes_what_the_version_before_the_layout_wrote(tmp_path, cold_dir):
    from semmap.cli import main

    assert main(["reproduce", "all", "--no-figures", "--data", str(cold_dir), "--out", str(tmp_path)]) == 0
    now = json.loads((tmp_path / "results.json").read_text())
    assert now == json.loads((BEFORE / "reproduce_all.json").read_text())
    assert (tmp_path / "report.md").read_text() == (BEFORE / "reproduce_all.md").read_text()

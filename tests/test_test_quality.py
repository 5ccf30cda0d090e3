"""The suite keeps tests that can fail (issue 27), checked on its own source with ``ast``.

* every test function asserts: an ``assert``, ``pytest.raises`` / ``warns`` /
  ``fail``, a ``numpy.testing`` assertion, or a call of a helper that does one of
  these (helpers of the test modules, ``app_support.py`` and ``conftest.py``, found
  by name, transitively); :data:`ASSERTS_ELSEWHERE` lists the few tests whose
  assertion lives somewhere this check cannot follow;
* no assertion compares an expression with itself (``assert f(x) == f(x)`` holds
  whatever ``f`` does);
* no exception is swallowed in a test: an ``except`` clause whose body only
  passes, continues or returns lets both outcomes through, unless it is listed in
  :data:`SWALLOW_ALLOWED` with the reason;
* no docstring example of semmap is skipped (``+SKIP``), and no doctest is deselected.
"""
from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TESTS = REPO / "tests"

#: test -> where its assertion is.
ASSERTS_ELSEWHERE: dict[str, str] = {
    "test_sklearn_estimator_checks": "each check of scikit-learn's suite asserts (and raises) inside scikit-learn",
    "test_river_check_estimator": "river's check_estimator runs river's checks, which assert inside river",
    "test_river_dataset_checks": "river's dataset checks assert inside river, except the two disappearing-features "
                                 "checks, which fail only when learn_one or predict_one raises",
}

#: (file, test) -> why an ``except`` in that test may let the call go on: not the test's verdict.
SWALLOW_ALLOWED = {
    ("test_app_browser.py", "test_demo_serve_fills_in_live_in_the_browser"):
        "the page redraws its legend while the test clicks it: the click is tried again",
    ("test_map_command.py", "test_a_failed_map_leaves_no_figure_process"):
        "a process of /proc may end while it is read",
    ("test_experiments.py", "test_ctrl_c_stops_the_figure_process_too"):
        "a process of /proc may end while it is read",
    ("test_reliability_concurrency.py", "test_training_thread_and_querying_threads_never_see_a_torn_state"):
        "a label given to a cluster that learning just removed is refused (InputError), as documented",
    ("test_reliability_faults.py", "test_zip_header_flips_are_rejected_or_harmless"):
        "whether zipfile reads a member despite the flipped field is zipfile's (it differs between Python "
        "versions); the test holds that a refusal is a ModelFileError and a load the very model",
}

ASSERTING_CALLS = {"raises", "warns", "fail", "deprecated_call"}  # pytest.<name>


def _modules() -> dict[Path, ast.Module]:
    return {p: ast.parse(p.read_text(encoding="utf-8"), filename=str(p)) for p in sorted(TESTS.glob("*.py"))}


def _called_name(call: ast.Call) -> str | None:
    f = call.func
    if isinstance(f, ast.Name):
        return f.id
    if isinstance(f, ast.Attribute):
        return f.attr
    return None


def _direct_assert(node: ast.AST) -> bool:
    """Whether ``node`` holds an assertion of its own (not through a helper)."""
    for sub in ast.walk(node):
        if isinstance(sub, ast.Assert):
            return True
        if isinstance(sub, ast.Call):
            name = _called_name(sub)
            if name in ASSERTING_CALLS and isinstance(sub.func, ast.Attribute) \
                    and isinstance(sub.func.value, ast.Name) and sub.func.value.id == "pytest":
                return True
            if name and name.startswith("assert_"):  # numpy.testing.assert_*, unittest-style helpers
                return True
    return False


def _calls(node: ast.AST) -> set[str]:
    return {n for sub in ast.walk(node) if isinstance(sub, ast.Call) and (n := _called_name(sub))}


def _functions(modules) -> list[tuple[Path, ast.FunctionDef]]:
    out = []
    for path, tree in modules.items():
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                out.append((path, node))
    return out


def asserting_helpers(modules) -> set[str]:
    """Names of the functions of tests/ that assert, directly or through another such function."""
    functions = _functions(modules)
    asserting = {f.name for _, f in functions if _direct_assert(f)}
    changed = True
    while changed:
        changed = False
        for _, f in functions:
            if f.name not in asserting and _calls(f) & asserting:
                asserting.add(f.name)
                changed = True
    return asserting


def test_every_test_function_asserts():
    modules = _modules()
    helpers = asserting_helpers(modules)
    silent = []
    for path, tree in modules.items():
        if not path.name.startswith("test_"):
            continue
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name.startswith("test_"):
                if node.name in ASSERTS_ELSEWHERE:
                    continue
                if not (_direct_assert(node) or _calls(node) & helpers):
                    silent.append(f"{path.name}::{node.name} (line {node.lineno})")
    assert not silent, "tests that assert nothing:\n" + "\n".join(silent)
    assert set(ASSERTS_ELSEWHERE) <= {f.name for _, f in _functions(modules)}, "a stale entry of ASSERTS_ELSEWHERE"


def test_no_assertion_compares_an_expression_with_itself():
    same = []
    for path, tree in _modules().items():
        for node in ast.walk(tree):
            if isinstance(node, ast.Assert):
                for sub in ast.walk(node.test):
                    if isinstance(sub, ast.Compare):
                        operands = [sub.left, *sub.comparators]
                        for a, b in zip(operands, operands[1:]):
                            if ast.dump(a) == ast.dump(b):
                                same.append(f"{path.name}, line {node.lineno}: {ast.unparse(sub)}")
    assert not same, "comparisons that hold whatever the library does:\n" + "\n".join(same)


def _handlers_in_tests(tree: ast.Module):
    """(test name, handler) of every ``except`` inside a module-level test function (its nested functions too)."""
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name.startswith("test_"):
            for sub in ast.walk(node):
                if isinstance(sub, ast.ExceptHandler):
                    yield node.name, sub


def _lets_through(handler: ast.ExceptHandler) -> bool:
    return all(isinstance(s, (ast.Pass, ast.Continue, ast.Return))
               or (isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant)) for s in handler.body)


def test_no_exception_is_swallowed():
    swallowed, used = [], set()
    for path, tree in _modules().items():
        for test, handler in _handlers_in_tests(tree):
            if not _lets_through(handler):
                continue
            if (path.name, test) in SWALLOW_ALLOWED:
                used.add((path.name, test))
                continue
            swallowed.append(f"{path.name}, line {handler.lineno}, in {test}: "
                             f"except {ast.unparse(handler.type) if handler.type else ''}")
    assert not swallowed, "exceptions let through without a verdict:\n" + "\n".join(swallowed)
    assert used == set(SWALLOW_ALLOWED), f"stale entries of SWALLOW_ALLOWED: {set(SWALLOW_ALLOWED) - used}"


def test_no_docstring_example_is_skipped():
    skipped = [f"{p.relative_to(REPO)}:{i}" for p in sorted((REPO / "semmap").rglob("*.py"))
               for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if "doctest: +SKIP" in line]
    assert not skipped, "docstring examples shown but never run:\n" + "\n".join(skipped)
    conftest = (REPO / "conftest.py").read_text(encoding="utf-8")
    assert "doctest.SKIP" not in conftest and "pytest_deselected" not in conftest

"""The documentation: the MkDocs site builds with --strict, its tutorials run, its
examples run, the CLI reference is the parser's, and no file cites the internal
specification (users never had it: the method is docs/method.md)."""
from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO, cold_data_dir
from straight_walk import node_spacing, node_xs

DOCS = REPO / "docs"
TUTORIALS = DOCS / "tutorials"


def _hook():
    spec = importlib.util.spec_from_file_location("cli_reference", DOCS / "_hooks" / "cli_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _env(**extra) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["NO_MKDOCS_2_WARNING"] = "1"
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
                          cwd=REPO, env=_env(), capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout + done.stderr
    return out


def _nav_pages() -> list[str]:
    text = (REPO / "mkdocs.yml").read_text()
    nav = text[text.index("\nnav:"):]
    return re.findall(r"^\s*-\s*(?:[^:\n]+:\s*)?([\w/.-]+\.md)\s*$", nav, flags=re.M)


def test_site_builds_strict_with_every_page(site):
    for page in _nav_pages():
        html = site / ("index.html" if page == "index.md" else page[: -len(".md")].removesuffix("/index") + "/index.html")
        assert html.is_file(), page
    api = (site / "reference" / "api" / "index.html").read_text()
    assert "SemanticMapper" in api and "observe_many" in api
    method = (site / "method" / "index.html").read_text()
    assert "(20)" in method


def test_every_page_is_in_the_nav():
    pages = {str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md")}
    missing = sorted(pages - set(_nav_pages()))
    assert not missing, f"pages not in mkdocs.yml's nav (one line each): {missing}"


def test_cli_reference_is_the_parsers_help(site):
    from semmap.cli import build_parser

    hook = _hook()
    text = hook.cli_markdown()
    sections = list(hook._sections(build_parser(), 0))
    assert {p.prog for p, _, _ in sections} >= {"semmap", "semmap demo", "semmap map", "semmap reproduce",
                                                "semmap search", "semmap data download"}
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(hook.WIDTH + 2)
    try:
        for parser, _, _ in sections:
            assert parser.format_help().rstrip() in text, parser.prog
    finally:
        os.environ.pop("COLUMNS") if old is None else os.environ.__setitem__("COLUMNS", old)
    page = (site / "reference" / "cli" / "index.html").read_text()
    assert hook.MARKER not in page and "semmap data download" in page and "--environment" in page


def test_no_file_cites_the_internal_specification():
    pattern = re.compile("SP" + r"EC( |\.md|§)")  # split so that this file does not match itself
    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=REPO,
                            capture_output=True, text=True, check=True).stdout.split()
    offenders = []
    for name in listed:
        path = REPO / name
        if path.suffix in {".png", ".npy", ".semmap", ".pt", ".pth"} or not path.is_file():
            continue
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if pattern.search(line):
                offenders.append(f"{name}:{number}: {line.strip()}")
    assert not offenders, "\n".join(offenders)


#: Each function that implements an equation of docs/method.md, and the equations its
#: docstring must name.
IMPLEMENTATIONS = {
    "semmap.core.topological_map._activation": [1],
    "semmap.core.topological_map._winner": [2],
    "semmap.core.topological_map._object_value": [5],
    "semmap.core.topological_map.semmap_step": [1, 7],
    "semmap.core.place_clustering._activation_pair": [8, 9],
    "semmap.core.place_clustering._activation": [9],
    "semmap.core.place_clustering._winner": [10],
    "semmap.core.place_clustering._neighbours": [11],
    "semmap.core.place_clustering._adapt": [12, 13, 14],
    "semmap.core.place_clustering.som_learn_step": [10, 15, 16],
    "semmap.core.place_clustering._remove_losers": [16],
    "semmap.core.place_clustering.som_predict": [17],
    "semmap.core.metrics.accuracy": [18],
    "semmap.core.metrics.clustering_error": [19, 20],
}


def test_equations_are_numbered_and_point_both_ways():
    method = (DOCS / "method.md").read_text()
    numbers = [int(n) for n in re.findall(r"^\((\d+)\)", method, flags=re.M)]
    assert numbers == list(range(1, len(numbers) + 1)) and len(numbers) == 20
    for dotted, equations in IMPLEMENTATIONS.items():
        module_name, name = dotted.rsplit(".", 1)
        module = importlib.import_module(module_name)
        func = getattr(module, name)
        doc = getattr(func, "py_func", func).__doc__ or ""
        assert "docs/method.md" in doc, dotted
        ranges = [range(int(a), int(b) + 1) for a, b in re.findall(r"\((\d+)\)-\((\d+)\)", doc)]
        for eq in equations:
            assert f"({eq})" in doc or any(eq in r for r in ranges), (dotted, eq)
        # and the page names the function (or its module, for the private helpers)
        assert name in method, (dotted, "not named in docs/method.md")


def _python_blocks(page: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", page.read_text(), flags=re.M | re.S)


@pytest.mark.parametrize("page", ["index.md", "quickstart.md"])
def test_python_examples_of_the_pages_run(page, tmp_path):
    """Both pages walk 12 m in steps of 0.1 m (x = 0 .. 11.9), object 0 seen for
    x < 6 m and object 2 after: a node per metre (``node_spacing``, from
    configuration A), so 12 nodes, the first 6 of one category and the last 6 of
    another. The quickstart then observes one sample at x = 12 m, 1 m past the last
    node: a 13th node, the one whose category it prints."""
    blocks = _python_blocks(DOCS / page)
    assert len(blocks) == 1
    done = subprocess.run([sys.executable, "-c", blocks[0]], cwd=tmp_path, env=_env(), capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    printed = done.stdout.splitlines()
    xs = node_xs(0.0, 11.9, 0.1)
    assert len(xs) == 12
    categories = [int(c) for c in printed[0].strip("[]").split()]
    walk = categories[:len(xs)]
    first, second = walk[:6], walk[6:]
    assert [x < 6.0 for x in xs] == [True] * 6 + [False] * 6
    assert len(set(first)) == 1 and len(set(second)) == 1 and first[0] != second[0]
    if page == "index.md":
        assert len(printed) == 1 and len(categories) == 12
    else:
        assert 12.0 - xs[-1] >= node_spacing(0.1)  # far enough from node 11 for a node of its own
        assert len(printed) == 2 and len(categories) == 13
        assert int(printed[1]) == categories[12]  # category_of the node observe() returned: the 13th
        assert (tmp_path / "robot.semmap").is_file()


def test_every_tutorial_script_is_shown_on_its_page():
    for script in TUTORIALS.glob("*.py"):
        page = script.with_suffix(".md")
        assert f'--8<-- "tutorials/{script.name}"' in page.read_text(), script.name


def _run_tutorial(name: str, *args, cwd: Path, timeout: int = 900, **env) -> str:
    done = subprocess.run([sys.executable, str(TUTORIALS / name), *map(str, args)], cwd=cwd,
                          env=_env(**env), capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def test_tutorial_own_stream(tmp_path):
    out = _run_tutorial("own_stream.py", cwd=tmp_path)
    assert "3 clusters after 1200 vectors" in out
    assert "relevant dimensions [0, 1]" in out and "relevant dimensions [2, 3, 4]" in out
    assert "relevant dimensions [5, 6]" in out


def test_tutorial_reproduce(cold_dir, tmp_path):
    out = _run_tutorial("reproduce.py", cold_dir, 3, cwd=tmp_path)
    assert "topology: 695 nodes, 710 edges" in out
    assert "Freiburg1/Saarbrucken2" in out and "Both/Saarbrucken" in out and "over time:" in out


def test_tutorial_dask_search(cold_dir, tmp_path):
    pytest.importorskip("distributed")
    out = _run_tutorial("dask_search.py", cold_dir, 2, cwd=tmp_path)
    assert "scheduler at tcp://127.0.0.1:" in out and "best sample:" in out


def test_tutorial_bag(tmp_path):
    for module in ("torch", "torchvision", "rosbags", "PIL"):
        pytest.importorskip(module)
    """The tutorial's bags: 12 m driven at 1 m/s, odometry at 10 Hz, an image every third
    odometry message (x = 0, 0.3, .., 12.0), rooms of 4 m with one colour each. A node
    is made every ``node_spacing(0.3)`` along a straight walk, and each node categorizes
    the images from its own x up to the next node's: a node whose images all lie in one
    room gets that room's category, one whose images straddle a doorway a category of its
    own (both rooms' objects)."""
    out = _run_tutorial("bag.py", tmp_path / "work", cwd=tmp_path, OMP_NUM_THREADS="1")
    image_xs = [0.1 * k for k in range(0, 121, 3)]
    xs, spacing = node_xs(0.0, image_xs[-1], 0.3), node_spacing(0.3)
    n, frames = len(xs), len(image_xs)
    room = lambda x: min(int(x // 4.0 + 1e-9), 2)
    seen = [tuple(sorted({room(x) for x in image_xs if start - 1e-9 <= x < start + spacing - 1e-9}))
            for start in xs]
    groups = list(dict.fromkeys(seen))
    assert (frames, n) == (41, 11) and len(groups) == 5  # three rooms, two doorways
    for floor in ("floor-1", "floor-2"):
        assert (f"{floor}: {frames} frames read, 0 skipped by the reader, 0 rejected; {n} nodes, {n - 1} edges, "
                f"{len(groups)} place categories in this map") in out
        found = json.loads(re.search(rf"^{floor}: {n} nodes, {n - 1} edges, categories (\[.*\])$", out, re.M)[1])
        # the same partition of the nodes as the rooms they saw: one category per group, no two alike
        assert len(found) == n and len(set(found)) == len(groups)
        assert all((found[i] == found[j]) == (seen[i] == seen[j]) for i in range(n) for j in range(n))
    assert "continuing" in out and (tmp_path / "work" / "out-2" / "semantic_map.png").is_file()


def test_tutorial_names(tmp_path):
    """The tutorial's corridor: 12 m walked in steps of 0.1 m (x = 0 .. 11.9), a
    kitchen for x < 4, an office to 8, a bathroom to 12. A node per metre
    (``node_spacing``, from configuration A) puts nodes 0..11 at x = 0..11; the
    path from the last node (in the bathroom) to the nearest kitchen node runs back
    along the corridor, node by node, to the kitchen's last node."""
    out = _run_tutorial("names.py", cwd=tmp_path)
    xs = node_xs(0.0, 11.9, 0.1)
    room = ["kitchen" if x < 4.0 else "office" if x < 8.0 else "bathroom" for x in xs]
    assert len(xs) == 12 and room.count("kitchen") == room.count("office") == room.count("bathroom") == 4
    kitchen = max(i for i, r in enumerate(room) if r == "kitchen")
    last = len(xs) - 1
    path, metres = list(range(last, kitchen - 1, -1)), xs[last] - xs[kitchen]
    assert path == [11, 10, 9, 8, 7, 6, 5, 4, 3] and metres == pytest.approx(8.0)
    # which cluster is which room: the one holding that room's nodes of both floors (4 each),
    # characterized by that room's objects; the office is named as a cluster (the one with
    # most nodes whose first object is a desk), the others through a node of their room
    firsts = {"kitchen": "stove", "office": "desk", "bathroom": "washbasin"}
    clusters = {int(m[1]): (int(m[2]), m[3]) for m in
                re.finditer(r"^cluster (\d+): (\d+) nodes; characteristic objects: (\w+) ", out, re.M)}
    holding = {name: [cid for cid, (nodes, first) in clusters.items() if first == obj and nodes]
               for name, obj in firsts.items()}
    assert all(len(ids) == 1 and clusters[ids[0]][0] == 2 * room.count(name) for name, ids in holding.items())
    names = {holding[name][0]: name for name in ("kitchen", "office", "bathroom")}  # in the order named
    assert f"names: {names}" in out and f"after loading: {names}" in out
    assert f"name of node 5 of floor-2: {room[5]}" in out
    assert f"kitchens on floor-2: {[i for i, r in enumerate(room) if r == 'kitchen']}" in out
    assert f"path from the bathroom to the kitchen: nodes {path}, {metres:.1f} m" in out
    assert "error: no place is called 'garage'" in out


def _public_callables():
    """(dotted name, object) of every class and function a semmap module exports."""
    import inspect
    import pkgutil

    import semmap

    modules = ["semmap"] + [m.name for m in pkgutil.walk_packages(semmap.__path__, "semmap.")
                            if not any(part.startswith("_") for part in m.name.split("."))]
    seen = set()
    for name in modules:
        module = importlib.import_module(name)
        for attr in getattr(module, "__all__", []):
            obj = getattr(module, attr)
            obj = getattr(obj, "py_func", obj)  # a compiled kernel: its Python function
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            key = (obj.__module__, obj.__qualname__)
            if key not in seen:
                seen.add(key)
                yield f"{obj.__module__}.{obj.__qualname__}", obj


#: Public names that landed (branches categorizer, newcomer) after the examples were
#: written, still without one. Remove a name once its docstring has an example; no name
#: may be added.
AWAITING_EXAMPLES: set[str] = set()  # public names whose example is still to be written


def test_every_public_name_has_a_docstring_with_an_example():
    import inspect

    missing = [name for name, obj in _public_callables()
               if ">>>" not in (inspect.getdoc(obj) or "") and name not in AWAITING_EXAMPLES]
    assert not missing, "public names without a docstring example (>>>): " + ", ".join(missing)

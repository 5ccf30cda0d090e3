"""`semmap show | label | query` on models saved by `semmap map` (COLD vector files)
and by the demo, run as real commands; one writer per model file across processes."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from semmap import SemanticMapper
from semmap.exceptions import StaleModelError

REPO = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(REPO))


def semmap(*args, cwd=None, check=None, timeout=300) -> subprocess.CompletedProcess:
    result = subprocess.run([sys.executable, "-m", "semmap.cli", *map(str, args)], capture_output=True,
                            text=True, env=ENV, cwd=cwd, timeout=timeout)
    if check is not None:
        assert result.returncode == check, result.stderr
    return result


def one_error_line(result) -> str:
    """A rejected command: exit status 2 and one line `semmap: error: ...` on stderr."""
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("semmap: error: "), result.stderr
    return lines[0]


@pytest.fixture(scope="module")
def mapped(cold_dir, tmp_path_factory):
    """A model made by `semmap map` from two COLD vector files (two environments)."""
    root = tmp_path_factory.mktemp("mapped")
    model = root / "model.semmap"
    for env, name in (("f1", "freiburg_1_cloudy_1"), ("s1", "saarbrucken_1_cloudy_1")):
        semmap("map", "--vectors", cold_dir / "paths" / f"path_cold_{name}_20_semCTG.arff", "--model", model,
               "--out", root / "out", "--environment", env, check=0)
    return model


@pytest.fixture()
def model(mapped, tmp_path):
    path = tmp_path / "model.semmap"
    path.write_bytes(mapped.read_bytes())
    return path


def test_show_place_names(model):
    assert semmap("show", model, "--place-names", "--environment", "f1", check=0).stdout.splitlines()[0] == "0\t-"
    semmap("label", model, "--place", "f1:3", "kitchen", check=0)
    semmap("label", model, "--place", "f1:20", "corridor", check=0)
    sm = SemanticMapper.load(model)
    text = semmap("show", model, "--place-names", "--environment", "f1", check=0).stdout
    assert text.splitlines() == [f"{j}\t{'-' if name is None else name}" for j, name in enumerate(sm.place_names("f1"))]
    shown = json.loads(semmap("show", model, "--place-names", "--environment", "f1", "--json", check=0).stdout)
    assert shown == {"environment": "f1", "place_names": sm.place_names("f1")}
    assert {"kitchen", "corridor"} <= set(shown["place_names"]) <= {"kitchen", "corridor", None}
    assert shown["place_names"][3] == "kitchen" and shown["place_names"][20] == "corridor"
    assert "--place-names needs --environment" in one_error_line(semmap("show", model, "--place-names"))


def test_show_text_and_json(model):
    text = semmap("show", model, check=0).stdout
    sm = SemanticMapper.load(model)
    assert f"2 environments, {sm.model_.n_clusters_} place categor" in text
    for env in ("f1", "s1"):
        assert f"  {env} " in text
    shown = json.loads(semmap("show", model, "--json", check=0).stdout)
    assert [e["name"] for e in shown["environments"]] == ["f1", "s1"]
    assert [e["nodes"] for e in shown["environments"]] == [sm.maps_["f1"].n_nodes, sm.maps_["s1"].n_nodes]
    assert shown["categories"] == json.loads(json.dumps(sm.clusters()))
    assert sum(c["nodes"] for c in shown["categories"]) == sm.maps_["f1"].n_nodes + sm.maps_["s1"].n_nodes
    assert shown["labels"] == []
    only = json.loads(semmap("show", model, "--json", "--environment", "f1", check=0).stdout)
    assert sum(c["nodes"] for c in only["categories"]) == sm.maps_["f1"].n_nodes


def test_label_remove_show_and_query_agree_with_the_python_api(model):
    sm = SemanticMapper.load(model)
    cid = sm.category_of("f1", 5)
    out = semmap("label", model, "--place", "f1:5", "kitchen", check=0).stdout
    assert out.startswith(f"label 0: 'kitchen' on place f1:5 -- names place f1:5; in category {cid}") \
        and "saved" in out
    other = next(c for c in sm.model_.cluster_ids_.tolist() if c != cid)
    semmap("label", model, "--cluster", other, "corridor", check=0)
    semmap("label", model, "--cluster", cid, "pantry", check=0)   # a tie: the most recent names it
    sm = SemanticMapper.load(model)
    assert sm.names() == {cid: "pantry", other: "corridor"}
    text = semmap("show", model, check=0).stdout
    # the place keeps its name; its category is named otherwise, as a property of the category
    assert f"0: 'kitchen' on place f1:5 -- names place f1:5; in category {cid}, which is named 'pantry'" in text
    assert sm.name_at("f1", 5) == "kitchen"
    out = semmap("label", model, "--cluster", cid, "pantry", "--remove", check=0).stdout
    assert "removed 1 label 'pantry'" in out
    sm = SemanticMapper.load(model)
    assert sm.names() == {cid: "kitchen", other: "corridor"}
    assert [r["text"] for r in sm.labels()] == ["kitchen", "corridor"]
    # query: from a node and from a position, text and JSON, equal to path / nearest
    q = json.loads(semmap("query", model, "--environment", "f1", "--node", 0, "--to", "kitchen", "--json",
                          check=0).stdout)
    nodes, length = sm.path("f1", 0, "kitchen")
    assert q["path"] == nodes and q["length"] == pytest.approx(length, rel=1e-12) and q["name"] == "kitchen"
    text = semmap("query", model, "--environment", "f1", "--node", 0, "--to", "kitchen", check=0).stdout
    assert " -> ".join(map(str, nodes)) in text and f"{length:.2f} m" in text
    q = json.loads(semmap("query", model, "--environment", "f1", "--from", "1.0,2.0", "--to", "kitchen", "--json",
                          check=0).stdout)
    node, total = sm.nearest("f1", [1.0, 2.0], "kitchen")
    assert q["path"][-1] == node and q["length"] == pytest.approx(total, rel=1e-12)
    assert q["start_node"] == sm.maps_["f1"].nearest_node([1.0, 2.0])
    q = json.loads(semmap("query", model, "--environment", "f1", "--node", 0, "--to", str(other), "--json",
                          check=0).stdout)
    assert q["path"] == sm.path("f1", 0, other)[0] and q["cluster"] == other
    assert sorted(p.name for p in model.parent.iterdir()) == ["model.semmap"]  # no lock or temporary file left


@pytest.mark.parametrize("args,message", [
    (("show", "{missing}"), "not found"),
    (("show", "{model}", "--environment", "mars"), "unknown environment 'mars'"),
    (("label", "{model}", "--cluster", "99999", "kitchen"), "cluster 99999: not a current cluster"),
    (("label", "{model}", "--place", "f1", "kitchen"), "--place 'f1': expected ENVIRONMENT:NODE"),
    (("label", "{model}", "--place", "f1:9999", "kitchen"), "node 9999"),
    (("label", "{model}", "--place", "mars:1", "kitchen"), "unknown environment 'mars'"),
    (("label", "{model}", "--place", "f1:1", "  "), "non-empty"),
    (("label", "{model}", "--place", "f1:1", "x", "--remove"), "no label 'x' on place f1:1"),
    (("label", "{missing}", "--cluster", "0", "kitchen"), "not found"),
    (("query", "{model}", "--environment", "f1", "--node", "0", "--to", "garage"), "no place is called 'garage'"),
    (("query", "{model}", "--environment", "f1", "--from", "1,x", "--to", "garage"), "--from '1,x': expected X,Y"),
    (("query", "{model}", "--environment", "f1", "--node", "-1", "--to", "0"), "node -1"),
    (("query", "{model}", "--environment", "mars", "--node", "0", "--to", "0"), "unknown environment 'mars'"),
])
def test_bad_input_is_one_line_and_changes_nothing(model, tmp_path, args, message):
    before = model.read_bytes()
    args = [a.format(model=model, missing=tmp_path / "nope.semmap") for a in args]
    line = one_error_line(semmap(*args))
    assert message in line
    assert model.read_bytes() == before
    assert not (tmp_path / "nope.semmap").exists()


def test_commands_on_the_demo_model(tmp_path):
    semmap("demo", "--buildings", 1, "--runs", 1, "--no-figures", "--out", tmp_path, check=0)
    model = tmp_path / "model.semmap"
    shown = json.loads(semmap("show", model, "--json", check=0).stdout)
    env = shown["environments"][0]["name"]
    cid = shown["categories"][0]["id"]
    semmap("label", model, "--cluster", cid, "hall", check=0)
    sm = SemanticMapper.load(model)
    target = sm.places("hall", env)[0]
    q = json.loads(semmap("query", model, "--environment", env, "--node", target, "--to", "hall", "--json",
                          check=0).stdout)
    assert q["path"] == [target] and q["length"] == 0.0


# ----------------------------------------------------------------- one writer
HOLD = """
import sys
from semmap.core.persistence import model_lock
with model_lock(sys.argv[1], owner="a test robot"):
    print("held", flush=True)
    sys.stdin.readline()
"""


def test_a_held_model_is_refused_with_the_holder_named(model):
    before = model.read_bytes()
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(model)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env=ENV)
    try:
        assert holder.stdout.readline().strip() == "held"
        line = one_error_line(semmap("label", model, "--cluster", 0, "kitchen", "--wait", 0.5))
        assert f"is in use by a test robot (pid {holder.pid}" in line and "try again" in line
        vectors = model.parent / "v.csv"
        vectors.write_text("x,y,a\n" + "".join(f"{i},0,0.5\n" for i in range(5)))
        line = one_error_line(semmap("map", "--vectors", vectors, "--model", model, "--out", model.parent / "o",
                                     "--wait", 0.5))
        assert f"pid {holder.pid}" in line
    finally:
        holder.communicate("\n", timeout=60)
    assert model.read_bytes() == before


def test_concurrent_label_commands_lose_nothing(model):
    """Four `semmap label` processes at once on one file: they take turns, every label is kept."""
    procs = [subprocess.Popen([sys.executable, "-m", "semmap.cli", "label", str(model), "--place", f"f1:{k}",
                               f"room {k}", "--wait", "120"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, env=ENV) for k in range(4)]
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    texts = sorted(r["text"] for r in SemanticMapper.load(model).labels())
    assert texts == [f"room {k}" for k in range(4)]


def test_a_process_that_read_the_file_before_a_label_cannot_overwrite_it(model, tmp_path):
    mine = SemanticMapper.load(model)           # this process reads the file ...
    semmap("label", model, "--place", "f1:3", "kitchen", check=0)   # ... another one changes it
    mine.label_place("f1", 4, "office")
    with pytest.raises(StaleModelError, match="saved by another process"):
        mine.save(model)
    assert [r["text"] for r in SemanticMapper.load(model).labels()] == ["kitchen"]
    mine.save(tmp_path / "mine.semmap")         # the refused work is kept where the user puts it
    assert [r["text"] for r in SemanticMapper.load(tmp_path / "mine.semmap").labels()] == ["office"]

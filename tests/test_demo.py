"""Tests of ``semmap demo`` (semmap.tools.demo.run_demo) on the default simulated buildings.

The demo is deterministic: the margins asserted here are those measured on
these seeds (with config A, unchanged), with some room to spare. Measured
with 3 buildings x 3 runs: accuracy - majority rate 0.33-0.39 per building for
seed 0, >= 0.25 for seeds 0..2 (mean 0.33), >= 0.21 over seeds 0..15; CE
0.39-0.54; edge validity 1.0.
"""
from __future__ import annotations

import numpy as np
import pytest

from semmap import SemanticMapper, sim
from semmap.cli import main
from semmap.tools.demo import HEADERS, LEGEND, BuildingResult, run_demo

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    lines = []
    result = run_demo(seed=0, out=out, echo=lines.append)
    return result, lines, out


@pytest.fixture(scope="module")
def other_seeds():
    return {seed: run_demo(seed=seed, out=None, echo=lambda line: None) for seed in (1, 2)}


def test_prints_one_table_row_per_building(demo):
    result, lines, out = demo
    table = lines[0]
    assert table == result["table"]
    rows = table.splitlines()
    assert [c.strip() for c in rows[0].strip("|").split("|")] == HEADERS
    names = [b.name for b in sim.default_buildings(3, 0)]
    assert names == ["linear-0", "L-1", "loop-2"]
    assert len(rows) == 2 + len(names)
    for name, row, res in zip(names, rows[2:], result["results"]):
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[0] == name == res.name
        assert cells[1] == "3"  # three runs per building, like COLD's three runs per path
        assert float(cells[HEADERS.index("accuracy")]) == pytest.approx(res.accuracy, abs=5e-4)
    assert lines[1] == LEGEND and "majority baseline: the accuracy of calling every node" in LEGEND
    assert "place model:" in lines[2] and "3 runs each" in lines[2]
    assert lines[-1].startswith("wrote ")


def test_results_are_consistent_with_the_model(demo):
    result, _, _ = demo
    mapper, recordings = result["mapper"], result["recordings"]
    assert [r.name for r in recordings] == [f"{b}/run-{k}" for b in ("linear-0", "L-1", "loop-2") for k in (1, 2, 3)]
    assert list(mapper.maps_) == [r.name for r in recordings]
    for res in result["results"]:
        assert isinstance(res, BuildingResult)
        runs = [r for r in recordings if r.building.name == res.name]
        maps = [mapper.maps_[r.name] for r in runs]
        assert res.runs == len(runs) == 3
        assert res.samples == sum(len(r) for r in runs)
        assert res.nodes == sum(m.n_nodes for m in maps)
        assert res.edges == sum(m.n_edges for m in maps)
        found = np.concatenate([mapper.categories(r.name) for r in runs])
        assert res.clusters == len(set(found.tolist())) <= mapper.model_.n_clusters_
        assert 0 < res.majority_rate < res.accuracy <= 1
        assert 0 < res.ce <= 1


def test_saved_model_loads_and_gives_the_same_categories(demo):
    result, _, out = demo
    mapper = result["mapper"]
    assert out / "model.semmap" in result["files"]
    loaded = SemanticMapper.load(out / "model.semmap")
    assert list(loaded.maps_) == list(mapper.maps_)
    assert loaded.n_transitions_ == mapper.n_transitions_
    for env in mapper.maps_:
        assert np.array_equal(loaded.categories(env), mapper.categories(env))
        assert np.array_equal(loaded.maps_[env].centers_, mapper.maps_[env].centers_)


def test_figures_are_written(demo):
    result, _, out = demo
    pngs = sorted(p.name for p in out.glob("*.png"))
    expected = sorted(f"{b}_{kind}.png" for b in ("linear-0", "L-1", "loop-2")
                      for kind in ("floor_plan", "topological_map", "semantic_map"))
    assert pngs == expected
    for name in pngs:
        data = (out / name).read_bytes()
        assert data[:8] == PNG_MAGIC
        assert len(data) > 30_000, f"{name} is suspiciously small ({len(data)} bytes)"
        assert out / name in result["files"]


def test_every_default_building_has_valid_edges(demo, other_seeds):
    for res in [*demo[0]["results"], *(r for o in other_seeds.values() for r in o["results"])]:
        assert res.edge_validity >= 0.99, res
        assert res.edges >= res.nodes - 3 * res.runs  # every run's map is connected: a tree at least


def test_categorization_is_far_above_the_majority_rate(demo, other_seeds):
    """The issue: accuracy far above labelling every place with the most common category."""
    for res in demo[0]["results"]:
        assert res.accuracy >= res.majority_rate + 0.2, res
        assert res.ce >= 0.35, res  # the found clusters also match the categories' subspaces
    margins = [r.accuracy - r.majority_rate for o in (demo[0], *other_seeds.values()) for r in o["results"]]
    assert min(margins) >= 0.15, margins
    assert np.mean(margins) >= 0.25, margins


def test_same_seed_same_table_other_seed_other_table(demo, other_seeds):
    again = run_demo(seed=0, out=None, echo=lambda line: None)
    assert again["table"] == demo[0]["table"]
    assert other_seeds[1]["table"] != demo[0]["table"]


def test_cli_demo(tmp_path, capsys):
    assert main(["demo", "--seed", "1", "--buildings", "2", "--out", str(tmp_path), "--no-figures"]) == 0
    printed = capsys.readouterr().out
    names = [line.strip("|").split("|")[0].strip() for line in printed.splitlines()[2:] if line.startswith("|")]
    assert names == ["linear-1", "L-2"]
    assert (tmp_path / "model.semmap").exists()
    assert not list(tmp_path.glob("*.png"))


def test_rejects_a_bad_number_of_runs():
    from semmap.exceptions import InputError

    with pytest.raises(InputError, match="runs"):
        run_demo(runs=0, out=None, echo=lambda line: None)


def test_the_demo_names_its_buildings_by_answering_the_robots_questions(demo):
    result, lines, out = demo
    mapper, recordings = result["mapper"], result["recordings"]
    truth = {r.name: sim.node_categories(mapper.maps_[r.name].centers_, r.building) for r in recordings}
    names = recordings[0].category_names
    room_types = {names[c] for t in truth.values() for c in t.tolist()}
    naming = result["naming"]
    labels = mapper.labels()
    # one question per room type of the buildings, each a place answered with its true room type
    assert naming["questions"] == len(room_types) == len(labels)
    assert all(r["kind"] == "place" and r["text"] == names[truth[r["environment"]][r["node"]]] for r in labels)
    # the places it asked about are those semmap suggests, one after another
    again = SemanticMapper.load(out / "model.semmap")
    for label in reversed(labels):
        again.unlabel(label["index"])
    for label in labels:
        question = again.suggest(n=1)[0]
        assert (question["environment"], question["node"]) == (label["environment"], label["node"])
        again.label_place(label["environment"], label["node"], label["text"])
    named = [(mapper.name_at(env, j), names[c]) for env, t in truth.items() for j, c in enumerate(t.tolist())]
    assert naming["nodes"] == len(named)
    assert naming["named_right"] == sum(a == b for a, b in named) / len(named)
    assert naming["unnamed"] == sum(a is None for a, _ in named)
    assert naming["named_right"] > naming["random_named_right"]
    assert [line for line in lines if line.startswith("names:")] == [
        f"names: the robot asked {naming['questions']} questions (semmap ask), answered from the simulator's "
        f"truth: {naming['named_right']:.0%} of the {naming['nodes']} places are named right "
        f"({naming['unnamed']} without a name); {naming['questions']} places chosen at random instead: "
        f"{naming['random_named_right']:.0%}"]
    # the saved model keeps the labels and answers in them
    assert SemanticMapper.load(out / "model.semmap").place_names(recordings[0].name) == \
        mapper.place_names(recordings[0].name)
    assert SemanticMapper.load(out / "model.semmap").labels() == labels

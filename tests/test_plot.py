"""Tests of the plotting module: every figure renders to a non-empty PNG."""
from __future__ import annotations

import threading

import numpy as np
import pytest
from matplotlib.figure import Figure

from semmap import sim
from semmap.exceptions import InputError
from semmap.reporting.plots import (
    category_color,
    plot_floor_plan,
    plot_over_time,
    plot_semantic_map,
    plot_topological_map,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def assert_png(path):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 5_000  # a drawn figure, not an empty canvas


@pytest.fixture(scope="module")
def scene():
    """A building, a run and a small hand-made map of it (nodes every ~1 m along the run)."""
    building = sim.make_building(1, "L")
    rec = sim.simulate_run(building, seed=0)
    keep = [0]
    for i in range(1, len(rec)):
        if np.linalg.norm(rec.positions[i] - rec.positions[keep[-1]]) > 0.95:
            keep.append(i)
    centers = rec.positions[keep]
    edges = np.array([[i, i + 1] for i in range(len(keep) - 1)])
    true = sim.node_categories(centers, building)
    return building, rec, centers, edges, true


def test_floor_plan(tmp_path, scene):
    building, rec, *_ = scene
    fig = plot_floor_plan(building, rec, path=tmp_path / "floor.png")
    assert isinstance(fig, Figure)
    assert_png(tmp_path / "floor.png")
    plot_floor_plan(building, show_objects=False, path=tmp_path / "floor_bare.png")
    assert_png(tmp_path / "floor_bare.png")


def test_topological_map(tmp_path, scene):
    building, rec, centers, edges, _ = scene
    plot_topological_map(centers, edges, rec.positions, building=building, path=tmp_path / "topo.png")
    assert_png(tmp_path / "topo.png")
    # Without a floor plan, and with an edge through a wall highlighted when the plan is known.
    plot_topological_map(centers, edges, path=tmp_path / "topo_plain.png", title="plain")
    assert_png(tmp_path / "topo_plain.png")
    candidates = np.array([[0, j] for j in range(1, len(centers))])
    wall_crossing = candidates[sim.invalid_edges(centers, candidates, building)][0]
    through_wall = np.vstack([edges, [wall_crossing]])
    fig = plot_topological_map(centers, through_wall, building=building)
    assert "edge through a wall" in " ".join(t.get_text() for t in fig.axes[0].get_legend().get_texts())


def test_semantic_map_with_ground_truth(tmp_path, scene):
    building, rec, centers, edges, true = scene
    rng = np.random.default_rng(0)
    found = true * 2 + (rng.random(true.size) < 0.2)  # each category split in two clusters
    found[rng.random(true.size) < 0.1] = 99  # and a few nodes in a mixed cluster
    fig = plot_semantic_map(centers, edges, found, true=true, labels={0: "hall"}, trajectory=rec,
                            building=building, path=tmp_path / "semantic.png")
    assert len(fig.axes) == 2
    assert_png(tmp_path / "semantic.png")
    legend = " ".join(t.get_text() for t in fig.axes[0].get_legend().get_texts())
    assert "hall (cluster 0)" in legend and "stands for another category" in legend
    true_legend = " ".join(t.get_text() for t in fig.axes[1].get_legend().get_texts())
    assert "kitchen" in true_legend


def test_semantic_map_true_names_and_unassigned_nodes(tmp_path):
    centers = [[0, 0], [1, 0], [2, 0], [2, 1]]
    fig = plot_semantic_map(centers, [[0, 1], [1, 2], [2, 3]], found=[3, 3, 5, -1],
                            true=["corridor", "corridor", "kitchen", "kitchen"], path=tmp_path / "s.png")
    assert_png(tmp_path / "s.png")
    assert "75% of nodes agree" in fig.axes[0].get_title()  # the unassigned node disagrees


def test_semantic_map_without_ground_truth(tmp_path):
    fig = plot_semantic_map([[0, 0], [1, 0], [2, 0]], [[0, 1], [1, 2]], found=[0, 0, 1],
                            labels={1: "kitchen"}, path=tmp_path / "s.png")
    assert len(fig.axes) == 1
    assert_png(tmp_path / "s.png")


def test_over_time(tmp_path):
    names = [f"building-{i}/run-{r}" for i in range(3) for r in range(3)]
    rng = np.random.default_rng(1)
    own = rng.uniform(0.4, 0.8, len(names))
    fig = plot_over_time(names, own, own + 0.01, own + 0.1, own + 0.05, path=tmp_path / "time.png")
    assert_png(tmp_path / "time.png")
    assert [ax.get_ylabel() for ax in fig.axes] == ["1 - CE", "accuracy"]


def test_drawing_into_given_axes(scene):
    building, rec, centers, edges, _ = scene
    fig = Figure()
    ax1, ax2 = fig.subplots(1, 2)
    assert plot_floor_plan(building, ax=ax1) is fig
    assert plot_topological_map(centers, edges, ax=ax2) is fig


def test_plots_can_be_drawn_from_several_threads(tmp_path, scene):
    _, _, centers, edges, true = scene
    centers, edges, true = centers[:30], edges[:29], true[:30]
    errors = []

    def draw(i):
        try:
            plot_semantic_map(centers, edges, true, true=true, path=tmp_path / f"t{i}.png")
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=draw, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    sizes = {(tmp_path / f"t{i}.png").stat().st_size for i in range(3)}
    assert len(sizes) == 1  # the same figure each time


def test_bad_arguments_raise_input_error(tmp_path):
    with pytest.raises(InputError, match="centers"):
        plot_topological_map([[0, 0, 0]], [])
    with pytest.raises(InputError, match="edges"):
        plot_topological_map([[0, 0], [1, 1]], [[0, 2]])
    with pytest.raises(InputError, match="found"):
        plot_semantic_map([[0, 0], [1, 1]], [], found=[0])
    with pytest.raises(InputError, match="true"):
        plot_semantic_map([[0, 0], [1, 1]], [], found=[0, 1], true=[0, 7], category_names=("a", "b"))
    with pytest.raises(InputError, match="acc_after_all"):
        plot_over_time(["a", "b"], [0.1, 0.2], [0.1, 0.2], [0.1, 0.2], [0.1])
    with pytest.raises(InputError, match="folder"):
        plot_over_time(["a"], [0.1], [0.1], [0.1], [0.1], path=tmp_path / "missing" / "x.png")


def test_category_colors_are_stable():
    assert category_color("kitchen") != category_color("bathroom")
    assert category_color("unheard-of place") == category_color("unheard-of place")

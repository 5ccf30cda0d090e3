"""Tests of the plotting module: each figure draws what it was given (the nodes at
the given centres, one segment per edge and wall, a tint per room, the series
plotted), and the PNG written shows the known colours of what it draws."""
from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import LineCollection, PathCollection
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from PIL import Image

from semmap import sim
from semmap.exceptions import InputError
from semmap.reporting.plots import (
    category_color,
    plot_floor_plan,
    plot_over_time,
    plot_semantic_map,
    plot_topological_map,
)

WALL, DOOR, EDGE, TRAJECTORY = "#303030", "#4caf50", "#606060", "#5b8fd9"


def png_pixels(path):
    with Image.open(path) as img:
        assert img.format == "PNG"
        return np.asarray(img.convert("RGB"), dtype=np.float64)


def share_of(pixels, color, alpha=1.0, tol=4.0):
    """Share of the pixels of ``color`` drawn with ``alpha`` over the white background."""
    rgb = 255.0 * (alpha * np.array(to_rgb(color)) + (1.0 - alpha))
    return float(np.mean(np.all(np.abs(pixels - rgb) <= tol, axis=-1)))


def segments(ax):
    return [np.asarray(s) for c in ax.collections if isinstance(c, LineCollection) for s in c.get_segments()]


def node_offsets(ax):
    return np.concatenate([c.get_offsets() for c in ax.collections if isinstance(c, PathCollection)])


def legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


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
    ax = fig.axes[0]
    tints = [p for p in ax.patches if isinstance(p, Rectangle)]
    assert [(p.get_x(), p.get_y(), p.get_width(), p.get_height()) for p in tints] == \
        [(r.x0, r.y0, r.x1 - r.x0, r.y1 - r.y0) for r in building.rooms]
    assert [p.get_facecolor()[:3] for p in tints] == [to_rgb(category_color(r.category)) for r in building.rooms]
    walls = segments(ax)
    assert len(walls) == len(building.walls)
    np.testing.assert_allclose(np.concatenate(walls), building.walls.reshape(-1, 2))
    objects = node_offsets(ax)
    assert len(objects) == len(building.object_positions)
    np.testing.assert_allclose(np.sort(objects, axis=0), np.sort(building.object_positions, axis=0))
    legend = legend_texts(ax)
    assert legend[:3] == ["wall", "door / opening", "robot trajectory"]
    assert len(legend) == 3 + len(set(building.object_classes.tolist()))
    px = png_pixels(tmp_path / "floor.png")
    assert share_of(px, WALL) > 0.001 and share_of(px, DOOR, alpha=0.8) > 0.0005
    for category in {r.category for r in building.rooms}:  # every room tinted with its category's colour
        assert share_of(px, category_color(category), alpha=0.18) > 0.005, category
    bare = plot_floor_plan(building, show_objects=False, path=tmp_path / "floor_bare.png")
    assert legend_texts(bare.axes[0]) == ["wall", "door / opening"]
    assert not [c for c in bare.axes[0].collections if isinstance(c, PathCollection)]
    bare_px = png_pixels(tmp_path / "floor_bare.png")
    assert share_of(bare_px, TRAJECTORY, alpha=0.55, tol=12) < share_of(px, TRAJECTORY, alpha=0.55, tol=12)


def test_topological_map(tmp_path, scene):
    building, rec, centers, edges, _ = scene
    fig = plot_topological_map(centers, edges, rec.positions, building=building, path=tmp_path / "topo.png")
    ax = fig.axes[0]
    np.testing.assert_allclose(node_offsets(ax), centers)
    drawn = segments(ax)
    assert len(drawn) == len(building.walls) + len(edges)  # the faint plan's walls, then the edges
    np.testing.assert_allclose(np.stack(drawn[len(building.walls):]), centers[edges])
    assert f"nodes ({len(centers)})" in legend_texts(ax) and f"edges ({len(edges)})" in legend_texts(ax)
    assert share_of(png_pixels(tmp_path / "topo.png"), WALL, alpha=0.35) > 0.0001  # the faint walls
    # Without a floor plan, and with an edge through a wall highlighted when the plan is known.
    plain = plot_topological_map(centers, edges, path=tmp_path / "topo_plain.png", title="plain")
    assert plain.axes[0].get_title() == "plain" and not plain.axes[0].patches
    np.testing.assert_allclose(np.stack(segments(plain.axes[0])), centers[edges])
    plain_px = png_pixels(tmp_path / "topo_plain.png")
    assert share_of(plain_px, "#202020") > 0.0005  # the nodes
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
    for ax in fig.axes:  # each panel draws every node once (the ring round wrong nodes aside)
        assert np.unique(node_offsets(ax), axis=0).shape[0] == np.unique(centers, axis=0).shape[0]
    px = png_pixels(tmp_path / "semantic.png")
    assert share_of(px, category_color("kitchen"), tol=6) > 0.0002  # the true panel's kitchen nodes
    legend = " ".join(t.get_text() for t in fig.axes[0].get_legend().get_texts())
    assert "hall (cluster 0)" in legend and "stands for another category" in legend
    true_legend = " ".join(t.get_text() for t in fig.axes[1].get_legend().get_texts())
    assert "kitchen" in true_legend


def test_semantic_map_true_names_and_unassigned_nodes(tmp_path):
    centers = [[0, 0], [1, 0], [2, 0], [2, 1]]
    fig = plot_semantic_map(centers, [[0, 1], [1, 2], [2, 3]], found=[3, 3, 5, -1],
                            true=["corridor", "corridor", "kitchen", "kitchen"], path=tmp_path / "s.png")
    true_ax = fig.axes[1]
    by_colour = {tuple(c.get_facecolor()[0][:3]): c.get_offsets().tolist() for c in true_ax.collections
                 if isinstance(c, PathCollection)}
    assert by_colour == {to_rgb(category_color("corridor")): [[0, 0], [1, 0]],
                         to_rgb(category_color("kitchen")): [[2, 0], [2, 1]]}
    px = png_pixels(tmp_path / "s.png")
    assert share_of(px, category_color("corridor"), tol=6) > 0 and share_of(px, category_color("kitchen"), tol=6) > 0
    assert "75% of nodes agree" in fig.axes[0].get_title()  # the unassigned node disagrees


def test_semantic_map_without_ground_truth(tmp_path):
    fig = plot_semantic_map([[0, 0], [1, 0], [2, 0]], [[0, 1], [1, 2]], found=[0, 0, 1],
                            labels={1: "kitchen"}, path=tmp_path / "s.png")
    assert len(fig.axes) == 1
    np.testing.assert_allclose(np.sort(node_offsets(fig.axes[0]), axis=0), [[0, 0], [1, 0], [2, 0]])
    assert sorted(legend_texts(fig.axes[0])) == ["cluster 0 - 2 nodes", "kitchen (cluster 1) - 1 node"]
    np.testing.assert_allclose(np.stack(segments(fig.axes[0])), [[[0, 0], [1, 0]], [[1, 0], [2, 0]]])
    assert share_of(png_pixels(tmp_path / "s.png"), EDGE, alpha=0.8, tol=12) > 0


def test_over_time(tmp_path):
    names = [f"building-{i}/run-{r}" for i in range(3) for r in range(3)]
    rng = np.random.default_rng(1)
    own = rng.uniform(0.4, 0.8, len(names))
    fig = plot_over_time(names, own, own + 0.01, own + 0.1, own + 0.05, path=tmp_path / "time.png")
    assert [ax.get_ylabel() for ax in fig.axes] == ["1 - CE", "accuracy"]
    for ax, (first, final) in zip(fig.axes, [(own, own + 0.01), (own + 0.1, own + 0.05)]):
        lines = ax.get_lines()
        np.testing.assert_allclose(lines[0].get_xdata(), np.arange(len(names)))
        np.testing.assert_allclose(lines[0].get_ydata(), first)
        np.testing.assert_allclose(lines[1].get_ydata(), final)
    px = png_pixels(tmp_path / "time.png")
    assert share_of(px, "#1f77b4", tol=6) > 0.0005 and share_of(px, "#7f7f7f", tol=6) > 0.0005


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
    """Known names keep their colours; another name gets the same colour in every
    process, whatever the string hash seed (the colour of a name is not hash())."""
    assert category_color("kitchen") != category_color("bathroom")
    code = "from semmap.core.palette import category_color; print(category_color('unheard-of place'))"
    repo = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([repo, os.environ.get("PYTHONPATH", "")])}
    seen = {subprocess.run([sys.executable, "-c", code], env={**env, "PYTHONHASHSEED": seed}, capture_output=True,
                           text=True, check=True, timeout=120).stdout.strip() for seed in ("1", "2")}
    assert seen == {category_color("unheard-of place")}

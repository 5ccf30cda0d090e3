"""Figures of buildings, topological maps, semantic maps and learning over time.

Every function returns a :class:`matplotlib.figure.Figure` (and writes it as a
PNG when ``path`` is given). Figures are built from ``Figure`` objects with
the Agg canvas, never through ``pyplot``: no global state is touched, so
plots can be drawn from several threads at once and on machines without a
display. Pass ``ax`` to draw into an axes of a figure of your own.

Examples
--------
>>> import numpy as np
>>> centers = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.5]])
>>> edges = np.array([[0, 1], [1, 2]])
>>> fig = plot_semantic_map(centers, edges, found=[4, 4, 7], true=["corridor", "corridor", "kitchen"],
...                         labels={7: "kitchen"})
>>> len(fig.axes)    # found categories beside the true ones
2
"""
from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from ..core.palette import CATEGORY_COLORS, category_color, category_colors
from ..core.palette import PALETTE as _PALETTE
from ..exceptions import InputError

__all__ = [
    "CATEGORY_COLORS",
    "category_color",
    "plot_floor_plan",
    "plot_topological_map",
    "plot_semantic_map",
    "plot_over_time",
]

# Different clusters given the same colour (same label) are told apart by shape.
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "<", ">", "h", "p")
_WALL_COLOR = "#303030"
_DOOR_COLOR = "#4caf50"
_TRAJECTORY_COLOR = "#5b8fd9"
_EDGE_COLOR = "#606060"
_WRONG_COLOR = "#e00000"
_UNASSIGNED_COLOR = "#000000"


def _display(name: str) -> str:
    return str(name).replace("_", " ")


def _nodes(count: int) -> str:
    return f"{count} node" if count == 1 else f"{count} nodes"


# ------------------------------------------------------------------ helpers
def _new_axes(ax, figsize, ncols=1, layout="constrained"):
    """The axes to draw into: ``ax`` itself, or new ones on a fresh Agg figure."""
    if ax is not None:
        return ax.figure, [ax]
    fig = Figure(figsize=figsize, layout=layout)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, list(axes)


def _finish(fig, path, dpi=120):
    if path is not None:
        path = Path(path)
        if path.parent and not path.parent.exists():
            raise InputError(f"path: folder {str(path.parent)!r} does not exist")
        fig.savefig(path, dpi=dpi, bbox_inches="tight")  # legends sit outside the axes
    return fig


def _points(a, what):
    if hasattr(a, "positions"):  # a Recording or anything carrying positions
        a = a.positions
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InputError(f"{what}: expected shape (N, 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what}: contains NaN or inf")
    return arr


def _edges(edges, n_nodes):
    e = np.asarray(edges if edges is not None else np.zeros((0, 2)), dtype=np.float64)
    if e.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    if e.ndim != 2 or e.shape[1] != 2:
        raise InputError(f"edges: expected shape (E, 2), got {e.shape}")
    if not np.all(e == np.round(e)) or e.min() < 0 or e.max() >= n_nodes:
        raise InputError(f"edges: expected integer node indices in [0, {n_nodes})")
    return e.astype(np.int64)


def _labels_per_node(values, n, what):
    arr = np.asarray(values)
    if arr.ndim != 1 or arr.shape[0] != n:
        raise InputError(f"{what}: expected one value per node ({n}), got shape {arr.shape}")
    return arr


def _fit_figsize(points_list, building, width=7.5, panels=1, extra_width=0.0, extra_height=0.0):
    """A figure size whose aspect follows the drawn area (plus room for legends)."""
    boxes = [p for p in points_list if p is not None and len(p)]
    if building is not None:
        x0, y0, x1, y1 = building.bounds
        boxes.append(np.array([[x0, y0], [x1, y1]]))
    if not boxes:
        return (width * panels + extra_width, width * 0.75 + extra_height)
    allp = np.vstack(boxes)
    span = np.ptp(allp, axis=0) + 2.0
    aspect = float(np.clip(span[1] / span[0], 0.25, 2.5))
    return (width * panels + extra_width, max(3.0, min(width * aspect + 1.0, 12.0)) + extra_height)


def _draw_building(ax, building, faint=False, labels=True):
    alpha = 0.35 if faint else 1.0
    for room in building.rooms:
        # Tint each room with its category colour; it is what tells places apart.
        ax.add_patch(Rectangle((room.x0, room.y0), room.x1 - room.x0, room.y1 - room.y0,
                               facecolor=category_color(room.category), alpha=0.10 if faint else 0.18,
                               edgecolor="none", zorder=0))
    walls = building.walls
    ax.add_collection(LineCollection(walls.reshape(-1, 2, 2), colors=_WALL_COLOR,
                                     linewidths=1.6 if not faint else 1.0, alpha=alpha, zorder=1))
    if labels:
        for room in building.rooms:
            w, h = room.x1 - room.x0, room.y1 - room.y0
            ax.text(*room.center, _display(room.name), ha="center", va="center",
                    fontsize=7 if not faint else 6, color="#202020", alpha=0.9 if not faint else 0.6,
                    rotation=90 if h > 1.6 * w and w < 3 else 0, zorder=2, clip_on=True)
    ax.set_aspect("equal")
    x0, y0, x1, y1 = building.bounds
    ax.set_xlim(x0 - 0.5, x1 + 0.5)
    ax.set_ylim(y0 - 0.5, y1 + 0.5)


def _draw_trajectory(ax, traj, label="trajectory"):
    ax.plot(traj[:, 0], traj[:, 1], "-", color=_TRAJECTORY_COLOR, lw=0.7, alpha=0.55, label=label, zorder=3)
    ax.plot(*traj[0], marker="o", color=_TRAJECTORY_COLOR, ms=7, mfc="white", mew=1.5, zorder=6)
    ax.annotate("start", traj[0], xytext=(6, -10), textcoords="offset points", fontsize=7,
                color=_TRAJECTORY_COLOR)


def _draw_edges(ax, centers, edges, invalid=None):
    if not len(edges):
        return
    segs = centers[edges]
    ax.add_collection(LineCollection(segs, colors=_EDGE_COLOR, linewidths=0.9, alpha=0.8, zorder=4))
    if invalid is not None and invalid.any():
        ax.add_collection(LineCollection(segs[invalid], colors=_WRONG_COLOR, linewidths=2.0, zorder=5,
                                         label=f"edge through a wall ({int(invalid.sum())})"))


def _axis_labels(ax):
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")


# ------------------------------------------------------------------ floor plan
def plot_floor_plan(building, trajectory=None, ax=None, *, show_objects=True, title=None, path=None) -> Figure:
    """Walls, doors, rooms (tinted by category, with their names), objects and a trajectory.

    Parameters
    ----------
    building : semmap.sim.Building
    trajectory : array_like, shape (T, 2), or Recording, optional
    ax : matplotlib.axes.Axes, optional
        Draw here instead of on a new figure.
    show_objects : bool
        Draw the objects as small markers coloured by class.
    title : str, optional
        Defaults to the building's name.
    path : str or Path, optional
        Save the figure there as PNG.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from semmap.sim import make_building
    >>> fig = plot_floor_plan(make_building(0, "linear"))
    >>> fig.axes[0].get_title()
    'linear-0'
    """
    traj = _points(trajectory, "trajectory") if trajectory is not None else None
    fig, (ax,) = _new_axes(ax, _fit_figsize([traj], building, width=9.0, extra_width=2.5))
    _draw_building(ax, building)
    for door in building.doors:
        ax.plot([door.x0, door.x1], [door.y0, door.y1], color=_DOOR_COLOR, lw=3.5, alpha=0.8,
                solid_capstyle="butt", zorder=2)
    handles = [Line2D([], [], color=_WALL_COLOR, lw=1.6, label="wall"),
               Line2D([], [], color=_DOOR_COLOR, lw=3.5, label="door / opening")]
    if show_objects and len(building.object_classes):
        present = sorted(set(building.object_classes.tolist()))
        for k, cls in enumerate(present):
            pts = building.object_positions[building.object_classes == cls]
            color = _PALETTE[k % len(_PALETTE)]
            marker = _MARKERS[(k // len(_PALETTE)) % len(_MARKERS)]
            ax.scatter(pts[:, 0], pts[:, 1], s=14, color=color, marker=marker, edgecolors="black",
                       linewidths=0.3, zorder=4)
            handles.append(Line2D([], [], ls="", marker=marker, color=color, mec="black", mew=0.3,
                                  ms=5, label=_display(building.object_names[cls])))
    if traj is not None:
        _draw_trajectory(ax, traj)
        handles.insert(2, Line2D([], [], color=_TRAJECTORY_COLOR, lw=1.0, label="robot trajectory"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    ax.set_title(title if title is not None else building.name)
    _axis_labels(ax)
    return _finish(fig, path)


# ------------------------------------------------------------------ topological map
def plot_topological_map(centers, edges, trajectory=None, ax=None, *, building=None,
                         title="Topological map", path=None) -> Figure:
    """Map nodes and edges over the trajectory (and the floor plan, if known).

    With ``building`` given, edges that cross a wall are drawn in red.

    Parameters
    ----------
    centers : array_like, shape (N, 2)
    edges : array_like of int, shape (E, 2)
    trajectory : array_like, shape (T, 2), or Recording, optional
    ax : matplotlib.axes.Axes, optional
    building : semmap.sim.Building, optional
    title : str
    path : str or Path, optional

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> fig = plot_topological_map([[0, 0], [1, 0], [1, 1]], [[0, 1], [1, 2]], title="three nodes")
    >>> fig.axes[0].get_title()
    'three nodes'
    """
    c = _points(centers, "centers")
    e = _edges(edges, len(c))
    traj = _points(trajectory, "trajectory") if trajectory is not None else None
    fig, (ax,) = _new_axes(ax, _fit_figsize([c, traj], building, width=9.0))
    invalid = None
    if building is not None:
        from ..sim.evaluation import invalid_edges  # the simulator is only needed with a building

        _draw_building(ax, building, faint=True)
        invalid = invalid_edges(c, e, building) if len(e) else None
    if traj is not None:
        _draw_trajectory(ax, traj, label="robot trajectory")
    _draw_edges(ax, c, e, invalid)
    ax.scatter(c[:, 0], c[:, 1], s=22, color="#202020", edgecolors="white", linewidths=0.6, zorder=6,
               label=f"nodes ({len(c)})")
    handles = [Line2D([], [], color=_EDGE_COLOR, lw=0.9, label=f"edges ({len(e)})")]
    handles.append(Line2D([], [], ls="", marker="o", color="#202020", mec="white", label=f"nodes ({len(c)})"))
    if traj is not None:
        handles.append(Line2D([], [], color=_TRAJECTORY_COLOR, lw=1.0, label="robot trajectory"))
    if invalid is not None and invalid.any():
        handles.append(Line2D([], [], color=_WRONG_COLOR, lw=2.0, label=f"edge through a wall ({int(invalid.sum())})"))
    ax.legend(handles=handles, loc="best", fontsize=8, framealpha=0.85)
    ax.set_title(title)
    _axis_labels(ax)
    if building is None:
        ax.autoscale_view()
    return _finish(fig, path)


# ------------------------------------------------------------------ semantic map
def _true_names(true, category_names, n):
    """True categories as names (accepts names, or indices into category_names)."""
    arr = _labels_per_node(true, n, "true")
    if arr.dtype.kind in "iu" or (arr.dtype.kind == "f" and np.all(arr == np.round(arr))):
        idx = arr.astype(np.int64)
        if category_names is None:
            return np.array([f"category {i}" for i in idx], dtype=object)
        if idx.min() < 0 or idx.max() >= len(category_names):
            raise InputError(f"true: category indices must be in [0, {len(category_names)})")
        return np.array([category_names[i] for i in idx], dtype=object)
    return arr.astype(object)


def plot_semantic_map(
    centers,
    edges,
    found,
    true=None,
    labels: Mapping[int, str] | None = None,
    trajectory=None,
    building=None,
    *,
    category_names: Sequence[str] | None = None,
    label_notes: Sequence[str] | None = None,
    colors: Mapping[int, str] | None = None,
    title: str = "Semantic map",
    path=None,
) -> Figure:
    """Map nodes coloured by the place category found for them.

    Parameters
    ----------
    centers : array_like, shape (N, 2)
        Node centers.
    edges : array_like of int, shape (E, 2)
    found : array_like of int, shape (N,)
        Cluster id of each node (negative: not assigned to any cluster).
    true : array_like, shape (N,), optional
        True category of each node, as names or as indices into
        ``category_names``. Adds a second panel with the true categories and
        circles in red the nodes whose cluster stands for another category.
    labels : mapping of int to str, optional
        Human names of clusters (e.g. from a user naming the categories),
        shown in the legend. Without ground truth they also choose the
        cluster colours (a cluster labelled "kitchen" gets the kitchen colour).
    trajectory : array_like, shape (T, 2), or Recording, optional
    building : semmap.sim.Building, optional
        Floor plan drawn underneath; also supplies ``category_names``.
    category_names : sequence of str, optional
    label_notes : sequence of str, optional
        Labels that are not shown as a name (outvoted, or given to a cluster
        that is gone), one phrase each (:func:`semmap.views.summary.label_notes`);
        listed at the end of the legend so that no name a person gave is hidden.
    colors : mapping of int to str, optional
        The colour of each cluster as the model keeps it
        (:meth:`semmap.SemanticMapper.category_colors`): without ground truth the
        clusters take these, so that the figure and the web page and viewers agree.
    title : str
    path : str or Path, optional

    Returns
    -------
    matplotlib.figure.Figure

    Notes
    -----
    A cluster stands for the true category of most of its nodes (or, without
    ground truth, for its label) and takes that category's colour, so where
    the found categories agree with the true ones both panels look alike.
    Several clusters standing for the same category share the colour and
    differ in marker. A node agrees when its cluster stands for its true
    category; the share of agreeing nodes is the accuracy of equation (18) of docs/method.md.

    Examples
    --------
    >>> fig = plot_semantic_map([[0, 0], [1, 0]], [[0, 1]], found=[0, 1])
    >>> len(fig.axes)
    1
    """
    c = _points(centers, "centers")
    n = len(c)
    e = _edges(edges, n)
    found = _labels_per_node(found, n, "found")
    if found.dtype.kind not in "iu" and not (found.dtype.kind == "f" and np.all(found == np.round(found))):
        raise InputError("found: expected integer cluster ids")
    found = found.astype(np.int64)
    if labels is not None and not isinstance(labels, Mapping):
        raise InputError("labels: expected a mapping from cluster id to name")
    labels = {int(k): str(v) for k, v in (labels or {}).items()}
    if category_names is None and building is not None:
        category_names = building.category_names
    truth = _true_names(true, category_names, n) if true is not None else None
    traj = _points(trajectory, "trajectory") if trajectory is not None else None

    # What each cluster stands for: with ground truth, the true category of
    # most of its nodes (accuracy, equation (18) of docs/method.md, scores this way), else its human
    # label. Its colour is that category's colour, so that where the found
    # categories agree with the true ones the two panels look alike.
    clusters = [int(k) for k in np.unique(found[found >= 0])]
    stands_for, share = {}, {}
    for k in clusters:
        members = found == k
        if truth is not None:
            name, count = Counter(truth[members].tolist()).most_common(1)[0]
            stands_for[k], share[k] = name, count / int(members.sum())
        elif k in labels:
            stands_for[k] = labels[k]
    if category_names is not None:
        rank = {name: i for i, name in enumerate(category_names)}
    else:
        rank = {}
    # Legend and marker order: clusters of the same category next to each other.
    clusters.sort(key=lambda k: (k not in stands_for, rank.get(stands_for.get(k), len(rank)),
                                 str(stands_for.get(k, "")), k))
    # one colour per category shown (true ones and those clusters stand for), all different
    shown = sorted(set(stands_for.values()) | (set(truth.tolist()) if truth is not None else set()),
                   key=lambda name: (rank.get(name, len(rank)), str(name)))
    name_color = category_colors(shown)
    free = [c for c in _PALETTE if c not in name_color.values()] or list(_PALETTE)
    style, used_markers, unnamed = {}, Counter(), 0
    for k in clusters:
        if colors is not None and truth is None and k in colors:  # the model's own colours
            color = colors[k]
        elif k in stands_for:
            color = name_color[stands_for[k]]
        else:
            color = free[unnamed % len(free)]
            unnamed += 1
        style[k] = (color, _MARKERS[used_markers[color] % len(_MARKERS)])
        used_markers[color] += 1

    panels = 2 if truth is not None else 1
    legend_rows = (len(clusters) + 2) // 2  # the legend below the map has two columns
    fig, axes = _new_axes(None, _fit_figsize([c, traj], building, width=7.0, panels=panels, extra_width=0.5,
                                             extra_height=0.12 * legend_rows), ncols=panels,
                          # "compressed": the equal-aspect panels keep no blank bands around them
                          layout="compressed")
    found_ax = axes[0]
    # legends hang half an inch below each panel (past its tick labels and x label), wherever the
    # layout puts the panel
    from matplotlib.transforms import ScaledTranslation

    def below(ax):
        return {"bbox_to_anchor": (0.5, 0.0),
                "bbox_transform": ax.transAxes + ScaledTranslation(0.0, -0.5, fig.dpi_scale_trans)}

    def backdrop(ax):
        if building is not None:
            _draw_building(ax, building, faint=True, labels=False)
        if traj is not None:
            ax.plot(traj[:, 0], traj[:, 1], "-", color=_TRAJECTORY_COLOR, lw=0.5, alpha=0.35, zorder=3)
        _draw_edges(ax, c, e)

    backdrop(found_ax)
    handles = []
    for k in clusters:
        color, marker = style[k]
        pts = c[found == k]
        found_ax.scatter(pts[:, 0], pts[:, 1], s=46, color=color, marker=marker, edgecolors="black",
                         linewidths=0.5, zorder=6)
        text = f"{_display(labels[k])} (cluster {k})" if k in labels else f"cluster {k}"
        if truth is not None:
            text += f": {share[k]:.0%} {_display(stands_for[k])}"
        handles.append(Line2D([], [], ls="", marker=marker, color=color, mec="black", mew=0.5, ms=7,
                              label=f"{text} - {_nodes(int(np.sum(found == k)))}"))
    unassigned = found < 0
    if unassigned.any():
        found_ax.scatter(c[unassigned, 0], c[unassigned, 1], s=30, color=_UNASSIGNED_COLOR, marker="x",
                         zorder=6)
        handles.append(Line2D([], [], ls="", marker="x", color=_UNASSIGNED_COLOR, ms=7,
                              label=f"not categorized - {_nodes(int(unassigned.sum()))}"))
    for note in label_notes or ():
        handles.append(Line2D([], [], ls="", marker="", label=f"label {note}"))
    subtitle = "Found categories"
    if truth is not None:
        meaning = np.array([stands_for.get(k, None) if k >= 0 else None for k in found], dtype=object)
        wrong = meaning != truth
        if wrong.any():
            found_ax.scatter(c[wrong, 0], c[wrong, 1], s=150, facecolors="none", edgecolors=_WRONG_COLOR,
                             linewidths=1.6, zorder=7)
            handles.append(Line2D([], [], ls="", marker="o", mfc="none", mec=_WRONG_COLOR, mew=1.6, ms=11,
                                  label=f"cluster stands for another category - {_nodes(int(wrong.sum()))}"))
        subtitle += f": {1 - wrong.mean():.0%} of nodes agree"
    found_ax.set_title(subtitle, fontsize=10)
    found_ax.legend(handles=handles, loc="upper center", **below(found_ax), fontsize=7,
                    ncol=2 if len(handles) > 6 else 1, frameon=False, title_fontsize=8,
                    title="cluster: share of its nodes in the category it stands for" if truth is not None else None)
    _axis_labels(found_ax)

    if truth is not None:
        true_ax = axes[1]
        backdrop(true_ax)
        true_handles = []
        order = sorted(set(truth.tolist()), key=lambda name: (rank.get(name, len(rank)), str(name)))
        for name in order:
            pts = c[truth == name]
            true_ax.scatter(pts[:, 0], pts[:, 1], s=46, color=name_color[name], marker="o",
                            edgecolors="black", linewidths=0.5, zorder=6)
            true_handles.append(Line2D([], [], ls="", marker="o", color=name_color[name], mec="black",
                                       mew=0.5, ms=7, label=f"{_display(name)} - {_nodes(len(pts))}"))
        true_ax.set_title("True categories", fontsize=10)
        true_ax.legend(handles=true_handles, loc="upper center", **below(true_ax), fontsize=7,
                       ncol=2 if len(true_handles) > 6 else 1, frameon=False)
        _axis_labels(true_ax)
        true_ax.sharex(found_ax)
        true_ax.sharey(found_ax)
    if building is None:
        for ax in axes:
            ax.autoscale_view()
            # a straight tour has no extent across it: show at least 2 m each way
            for get, set_ in ((ax.get_xlim, ax.set_xlim), (ax.get_ylim, ax.set_ylim)):
                lo, hi = get()
                if hi - lo < 2.0:
                    set_((lo + hi) / 2 - 1.0, (lo + hi) / 2 + 1.0)
    fig.suptitle(title)
    return _finish(fig, path)


# ------------------------------------------------------------------ over time
def plot_over_time(names, ce_after_own, ce_after_all, acc_after_own, acc_after_all, *,
                   title="Learning one sequence after another", tolerance=0.02, path=None) -> Figure:
    """CE and accuracy of each sequence right after its own training and after all.

    Parameters
    ----------
    names : sequence of str
        Sequences in training order.
    ce_after_own, ce_after_all : array_like, shape (S,)
        1 - clustering error (higher is better) of each sequence's nodes,
        scored right after that sequence was learned, and at the end.
    acc_after_own, acc_after_all : array_like, shape (S,)
        Accuracy, likewise.
    title : str
    tolerance : float
        "Similar" means at most this much lower at the end than right after
        the sequence's own training.
    path : str or Path, optional

    Returns
    -------
    matplotlib.figure.Figure
        Two panels (CE above, accuracy below); a point above the dashed
        line of its own training means the sequence was not forgotten.

    Examples
    --------
    >>> fig = plot_over_time(["a", "b"], [0.5, 0.6], [0.55, 0.6], [0.7, 0.8], [0.72, 0.79])
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['1 - CE', 'accuracy']
    """
    if isinstance(names, str):
        raise InputError("names: expected a sequence of sequence names, got a single string")
    names = [str(x) for x in names]
    if not names:
        raise InputError("names: no sequences")
    series = {}
    for what, values in (("ce_after_own", ce_after_own), ("ce_after_all", ce_after_all),
                         ("acc_after_own", acc_after_own), ("acc_after_all", acc_after_all)):
        arr = np.asarray(values, dtype=np.float64)
        if arr.shape != (len(names),):
            raise InputError(f"{what}: expected {len(names)} values (one per sequence), got shape {arr.shape}")
        series[what] = arr
    fig = Figure(figsize=(max(7.0, 0.45 * len(names) + 3.0), 7.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 1, sharex=True)
    x = np.arange(len(names))
    for ax, key, ylabel in ((axes[0], "ce", "1 - CE"), (axes[1], "acc", "accuracy")):
        own, final = series[f"{key}_after_own"], series[f"{key}_after_all"]
        ax.plot(x, own, "--o", color="#7f7f7f", ms=5, label="right after its own training")
        ax.plot(x, final, "-s", color="#1f77b4", ms=5, label="after all sequences")
        worse = final < own - tolerance
        if worse.any():
            ax.scatter(x[worse], final[worse], s=90, facecolors="none", edgecolors=_WRONG_COLOR, zorder=5,
                       label=f"worse at the end (by > {tolerance:g})")
        kept = float(np.mean(final >= own - tolerance))
        ax.set_ylabel(ylabel)
        lo = np.nanmin(np.concatenate([own, final]))
        ax.set_ylim(min(0.0, lo - 0.05) if np.isfinite(lo) else 0.0, 1.02)
        ax.grid(True, axis="y", alpha=0.3)
        ax.set_title(f"{ylabel}: {kept:.0%} of sequences similar or better at the end", fontsize=10)
        ax.legend(fontsize=8, loc="lower right")
    axes[1].set_xticks(x)
    axes[1].set_xticklabels(names, rotation=60, ha="right", fontsize=8)
    axes[1].set_xlabel("sequence (in training order)")
    fig.suptitle(title)
    return _finish(fig, path)


# ------------------------------------------------------------------- baselines
_BASELINE_COLORS = {"OLARFDSSOM (A)": "#1f4e9c", "OLARFDSSOM (tuned)": "#6fa8ff", "DBSTREAM": "#d62728", "DenStream": "#ff7f0e",
           "CluStream": "#8c564b", "STREAMKMeans": "#e377c2", "MiniBatchKMeans": "#2ca02c", "Birch": "#7f7f7f"}


def plot_baselines(res: dict, path=None):
    """Mean (std) 1 - CE over every dimension, accuracy and clusters per condition and method.

    ``res`` is the ``baselines`` part of results.json (:func:`semmap.experiments.baselines.evaluate`)."""
    from ..experiments.baselines import PUBLISHED  # here: the figures' process imports this module early
    from ..experiments.protocol import condition_order

    conds = condition_order(res["conditions"])
    labels = res["methods"]
    fig = Figure(figsize=(11, 9.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    width = 0.8 / len(labels)
    x = np.arange(len(conds))
    panels = [("ce_all_dims", "1 - CE (every dimension relevant)"), ("accuracy", "accuracy"),
              ("clusters", "clusters found in the test nodes")]
    for ax, (key, title) in zip(axes, panels):
        for k, label in enumerate(labels):
            m = np.array([res["conditions"][c]["methods"][label][f"{key}_mean"] for c in conds])
            sd = np.array([res["conditions"][c]["methods"][label][f"{key}_std"] for c in conds])
            ax.errorbar(x - 0.4 + (k + 0.5) * width, m, yerr=sd, fmt="o", ms=5, capsize=2,
                        color=_BASELINE_COLORS[label], label=label)
        if key == "ce_all_dims":
            m = [res["conditions"][c]["methods"][PUBLISHED]["ce_mean"] for c in conds]
            ax.plot(x - 0.4 + 0.5 * width, m, "x", color=_BASELINE_COLORS[PUBLISHED], ms=8,
                    label="OLARFDSSOM (A), 1 - CE with its relevances")
        if key == "clusters":
            truth = ax.hlines([res["conditions"][c]["categories"] for c in conds], x - 0.45, x + 0.45,
                              colors="black", linestyles="dotted", lw=1.2, label="true categories of the test nodes")
            ax.legend(handles=[truth], fontsize=8, loc="upper left", frameon=False)
            ax.set_ylim(bottom=0)
        ax.set_ylabel(title)
        ax.grid(axis="y", alpha=0.3)
        for b in x[:-1]:
            ax.axvline(b + 0.5, color="#cccccc", lw=0.8)
    axes[0].legend(ncol=3, fontsize=8, loc="lower left", bbox_to_anchor=(0, 1.02), frameon=False)
    axes[2].set_xticks(x)
    axes[2].set_xticklabels([c.replace("/", " /\n") for c in conds])
    axes[2].set_xlabel("training sub-dataset / test sub-dataset")
    fig.suptitle(f"OLARFDSSOM against stock on-line clusterers: all-data protocol, "
                 f"{res['repetitions']} repetitions per condition (mean, std)", y=0.995)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120, bbox_inches="tight")
    return fig

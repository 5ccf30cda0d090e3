"""The one palette of semmap: the colours of place categories in every figure,
the web page and the robotics viewers (Foxglove, RViz).

Nothing here imports matplotlib, so servers and exporters can use it alone.
A category name always gets the same colour; a cluster takes the colour of
its name, and unnamed clusters take the other colours in order of their id.
"""
from __future__ import annotations

from typing import Iterable, Mapping

__all__ = ["CATEGORY_COLORS", "EXTRA_COLORS", "category_color", "cluster_colors", "hex_to_rgb"]

#: Fixed colours for the simulator's and COLD's usual place categories, so a
#: kitchen is the same colour in every figure. Corridors, the most common
#: place, get a quiet grey so that the rooms stand out.
CATEGORY_COLORS: Mapping[str, str] = {
    "corridor": "#a0a0a0",
    "one_person_office": "#1f77b4",
    "two_person_office": "#bcbd22",
    "kitchen": "#d62728",
    "bathroom": "#9467bd",
    "printer_area": "#ff7f0e",
    "stairs": "#8c564b",
    "meeting_room": "#2ca02c",
    "large_office": "#17becf",
    "terminal_room": "#e377c2",
    "robotics_lab": "#7f7f7f",
}
#: Colours for names outside CATEGORY_COLORS and for unnamed clusters.
EXTRA_COLORS: tuple[str, ...] = (
    "#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6", "#bfef45",
    "#469990", "#9a6324", "#800000", "#808000", "#000075", "#fabed4", "#ffd8b1", "#aaffc3",
)


def category_color(name: str) -> str:
    """Colour of a category name: fixed for known names, stable for others.

    >>> category_color("kitchen")
    '#d62728'
    >>> category_color("attic") == category_color("attic")
    True
    """
    if name in CATEGORY_COLORS:
        return CATEGORY_COLORS[name]
    # A stable hash (Python's str hash changes between runs).
    return EXTRA_COLORS[sum(name.encode()) % len(EXTRA_COLORS)]


def cluster_colors(cluster_ids: Iterable[int], names: Mapping[int, str] | None = None) -> dict[int, str]:
    """Colour of each cluster: the colour of its name where it has one, else the
    extra colours in order of cluster id (the same in every view of one model),
    skipping those a named cluster has (an unnamed cluster never looks named).

    >>> cluster_colors([7, 3, 9], {9: "kitchen"})
    {3: '#e6194b', 7: '#3cb44b', 9: '#d62728'}
    >>> category_color("hall") == EXTRA_COLORS[1]
    True
    >>> cluster_colors([1, 2, 3], {3: "hall"}) == {1: EXTRA_COLORS[0], 2: EXTRA_COLORS[2], 3: EXTRA_COLORS[1]}
    True
    """
    names = names or {}
    ids = sorted(int(c) for c in cluster_ids)
    out = {cid: category_color(names[cid]) for cid in ids if cid in names}
    free = [c for c in EXTRA_COLORS if c not in set(out.values())] or list(EXTRA_COLORS)
    k = 0
    for cid in ids:
        if cid not in out:
            out[cid] = free[k % len(free)]
            k += 1
    return dict(sorted(out.items()))


def hex_to_rgb(color: str) -> tuple[float, float, float]:
    """``"#rrggbb"`` as (r, g, b) in [0, 1] (what Foxglove and RViz markers take).

    >>> hex_to_rgb("#ff8000")
    (1.0, 0.5019607843137255, 0.0)
    """
    c = color.lstrip("#")
    return tuple(int(c[i:i + 2], 16) / 255 for i in (0, 2, 4))

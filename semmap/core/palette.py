"""The one palette of semmap: the colours of place categories in every figure,
the web page and the robotics viewers (Foxglove, RViz).

Nothing here imports matplotlib, so servers and exporters can use it alone.
A category name always gets the same colour; a cluster takes the colour of
its name, and unnamed clusters take the other colours in order of their id.

The 20 colours of :data:`PALETTE` stay apart (CIEDE2000 colour difference of at
least 11 between any two, tested): first the seven colours of Okabe & Ito's
palette for colour-blind viewers ("Color Universal Design", 2008; also in
Wong, "Points of view: Color blindness", Nature Methods 8, 441, 2011), used for
the most common categories and the first unnamed clusters; then colours of
Kelly's "Twenty-two colors of maximum contrast" (Color Engineering 3(6), 1965;
sRGB values as given by Green-Armytage, "A colour alphabet and the limits of
colour coding", Colour: Design & Creativity 5, 2010), chosen one by one as the
farthest from those before; and a grey for corridors, the most common place,
so that the rooms stand out. No set of 20 colours stays apart for every kind
of colour blindness: beyond the first seven, categories are also told apart by
marker shape in the figures.
"""
from __future__ import annotations

from typing import Iterable, Mapping

__all__ = ["PALETTE", "CATEGORY_COLORS", "EXTRA_COLORS", "category_color", "category_colors",
           "cluster_colors", "assign_colors", "hex_to_rgb"]

#: Every colour, in the order unnamed clusters and unknown names take them.
PALETTE: tuple[str, ...] = (
    # Okabe & Ito (without black)
    "#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00", "#CC79A7",
    # Kelly, farthest first
    "#BE0032", "#604E97", "#8DB600", "#654522", "#F99379", "#C2B280", "#2B3D26",
    "#B3446C", "#882D17", "#F38400", "#F3C300", "#222222",
    # corridors
    "#999999",
)

#: Fixed colours for the simulator's and COLD's place categories, so a kitchen
#: is the same colour in every figure.
CATEGORY_COLORS: Mapping[str, str] = {
    "corridor": "#999999",
    "one_person_office": "#0072B2",
    "two_person_office": "#56B4E9",
    "kitchen": "#D55E00",
    "bathroom": "#CC79A7",
    "printer_area": "#E69F00",
    "stairs": "#009E73",
    "meeting_room": "#F0E442",
    "large_office": "#604E97",
    "terminal_room": "#8DB600",
    "robotics_lab": "#654522",
}
#: The colours no name is fixed to: for other names (chosen by a stable hash).
EXTRA_COLORS: tuple[str, ...] = tuple(c for c in PALETTE if c not in CATEGORY_COLORS.values())

#: A name shown as inferred ("kitchen (inferred)") has the colour of the name itself.
_INFERRED = " (inferred)"


def _key(name: str) -> str:
    return str(name).removesuffix(_INFERRED).strip().replace(" ", "_")


def category_color(name: str) -> str:
    """Colour of a category name: fixed for known names, stable for others.

    Examples
    --------
    >>> category_color("kitchen")
    '#D55E00'
    >>> category_color("printer area (inferred)") == category_color("printer_area")
    True
    >>> category_color("attic") == category_color("attic")
    True
    """
    key = _key(name)
    if key in CATEGORY_COLORS:
        return CATEGORY_COLORS[key]
    # A stable hash (Python's str hash changes between runs).
    return EXTRA_COLORS[sum(key.encode()) % len(EXTRA_COLORS)]


def category_colors(names: Iterable[str]) -> dict[str, str]:
    """Colours of the categories shown together (one figure, one view): known names
    keep their fixed colour, the others take palette colours none of them uses, in
    the order given, so that up to 20 categories get 20 different colours.

    >>> category_colors(["corridor", "category 1", "category 10"])
    {'corridor': '#999999', 'category 1': '#E69F00', 'category 10': '#56B4E9'}
    """
    names = list(dict.fromkeys(names))
    out = {n: CATEGORY_COLORS[_key(n)] for n in names if _key(n) in CATEGORY_COLORS}
    free = [c for c in PALETTE if c not in out.values()]
    k = 0
    for n in names:
        if n not in out:
            out[n] = free[k % len(free)] if free else PALETTE[k % len(PALETTE)]
            k += 1
    return {n: out[n] for n in names}


def cluster_colors(cluster_ids: Iterable[int], names: Mapping[int, str] | None = None) -> dict[int, str]:
    """Colour of each cluster: the colour of its name where it has one, else the
    colours no named cluster uses, in order of cluster id (the same in every
    view of one model).

    Examples
    --------
    >>> cluster_colors([7, 3, 9], {9: "kitchen"})
    {3: '#E69F00', 7: '#56B4E9', 9: '#D55E00'}
    """
    names = names or {}
    ids = sorted(int(c) for c in cluster_ids)
    named = {cid: category_color(names[cid]) for cid in ids if cid in names}
    free = [c for c in PALETTE if c not in named.values()] or list(PALETTE)
    out, k = {}, 0
    for cid in ids:
        if cid in named:
            out[cid] = named[cid]
        else:
            out[cid] = free[k % len(free)]
            k += 1
    return dict(sorted(out.items()))


def assign_colors(assigned: Mapping[int, str], cluster_ids: Iterable[int]) -> dict[int, str]:
    """The colours of a model's place categories: each category keeps the colour it
    was given the first time (naming it, or a restart, never changes it); a new one
    takes the first colour of :data:`PALETTE` that no current category has, so that
    categories shown together never share a colour while the palette has unused ones.
    Categories that are gone give their colours back.

    Examples
    --------
    >>> first = assign_colors({}, [0, 1])
    >>> first
    {0: '#E69F00', 1: '#56B4E9'}
    >>> assign_colors(first, [1, 2, 3])  # 0 is gone: 1 keeps its colour, 2 takes the free one
    {1: '#56B4E9', 2: '#E69F00', 3: '#009E73'}
    """
    ids = sorted(set(int(c) for c in cluster_ids))
    out = {c: assigned[c] for c in ids if c in assigned}
    used = set(out.values())
    spare = [c for c in PALETTE if c not in used]
    k = 0
    for cid in ids:
        if cid not in out:
            if spare:
                out[cid] = spare.pop(0)
            else:  # every colour is taken: they repeat, in palette order
                out[cid] = PALETTE[k % len(PALETTE)]
                k += 1
    return dict(sorted(out.items()))


def hex_to_rgb(color: str) -> tuple[float, float, float]:
    """``"#rrggbb"`` as (r, g, b) in [0, 1] (what Foxglove and RViz markers take).

    Examples
    --------
    >>> hex_to_rgb("#ff8000")
    (1.0, 0.5019607843137255, 0.0)
    """
    c = color.lstrip("#")
    return tuple(int(c[i:i + 2], 16) / 255 for i in (0, 2, 4))

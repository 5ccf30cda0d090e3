"""The map as people see it, built once from a mapper's snapshot for every view.

:func:`view_of` takes :meth:`SemanticMapper.snapshot() <semmap.SemanticMapper.snapshot>`
(one moment of the model, under its lock) and adds what showing it needs: each
category's colour (:mod:`semmap.core.palette`, the colours of the figures), each
node's most certain objects, and where each name is written. The web page
(:mod:`semmap.views.app`), the Foxglove and RViz outputs (:mod:`semmap.views.viewers`)
and ``semmap show`` (:mod:`semmap.views.summary`) all read a :class:`MapView`, so
they cannot disagree about what a place is called or what colour it has.

Examples
--------
>>> import numpy as np, semmap
>>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
>>> _ = mapper.new_environment("lab")
>>> x = np.arange(0.0, 8.0, 0.1)
>>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
>>> view = view_of(mapper)
>>> view.environment, len(view.nodes) == mapper.maps_["lab"].n_nodes, view.nodes[0].color.startswith("#")
('lab', True, True)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


__all__ = ["NODE_OBJECTS", "UNCATEGORIZED_COLOR", "MapView", "view_of"]

#: Objects listed per node (its largest certainties).
NODE_OBJECTS = 3
#: Nodes before the place model has any category (the robot has not left its first place).
UNCATEGORIZED_COLOR = "#ffffff"


@dataclass(frozen=True)
class ShownCategory:
    """A place category: id, name (None if unnamed), nodes (in every map), nodes in
    the view's environment, colour (``#rrggbb``) and characteristic objects."""

    id: int
    name: str | None
    nodes: int
    nodes_here: int
    color: str
    objects: list


@dataclass(frozen=True)
class ShownNode:
    """A node: its index in the map, center (x, y), category (None before the first
    category exists), the place's name (or None), colour and most certain objects
    (``[[object name, certainty], ...]``, at most :data:`NODE_OBJECTS`, none of them 0)."""

    index: int
    x: float
    y: float
    category: int | None
    name: str | None
    color: str
    objects: list


@dataclass(frozen=True)
class NameTag:
    """Where a name is written: once over each stretch of the map it names (a
    connected group of places called so), over ``node``, the place of the stretch
    nearest its mean position, in the colour of that place's category."""

    text: str
    category: int
    node: int
    x: float
    y: float
    color: str


@dataclass(frozen=True)
class MapView:
    """A :class:`~semmap.core.snapshot.MapSnapshot` ready to show (see the module docstring).

    Examples
    --------
    >>> from semmap import SemanticMapper
    >>> sm = SemanticMapper("A")
    >>> _ = sm.new_environment("lab")
    >>> sm.observe_many([[2.0 * x, 0.0] for x in range(5)], [[0.9, 0.0, 0.0]] * 3 + [[0.0, 0.0, 0.8]] * 2)
    4
    >>> view = view_of(sm)
    >>> [n.category for n in view.nodes], [c.color for c in view.categories]
    ([0, 0, 0, 1, 1], ['#E69F00', '#56B4E9'])
    """

    environments: dict
    current_environment: str | None
    n_transitions: int
    object_names: tuple
    named_objects: bool
    categories: tuple
    labels: tuple
    environment: str | None
    nodes: tuple
    edges: tuple
    tags: tuple
    current: int | None

    @property
    def names(self) -> dict:
        """Category id -> its name, for the named categories."""
        return {c.id: c.name for c in self.categories if c.name is not None}


def _top_objects(objects: np.ndarray, object_names) -> list[list]:
    if not len(objects):
        return []
    top = np.argsort(-objects, axis=1, kind="stable")[:, :NODE_OBJECTS]
    return [[[object_names[i], float(row[i])] for i in order if row[i] > 0] for row, order in zip(objects, top)]


def _named_stretches(names, edges) -> list[np.ndarray]:
    """The stretches of the map that one name covers: the connected groups of places
    with the same name, in order of their first node (one tag is written over each)."""
    group = list(range(len(names)))

    def root(j):
        while group[j] != j:
            group[j] = group[group[j]]
            j = group[j]
        return j

    for a, b in np.asarray(edges, dtype=np.int64).reshape(-1, 2).tolist():
        if names[a] is not None and names[a] == names[b]:
            group[root(a)] = root(b)
    stretches: dict[int, list[int]] = {}
    for j, name in enumerate(names):
        if name is not None:
            stretches.setdefault(root(j), []).append(j)
    return sorted((np.array(m) for m in stretches.values()), key=lambda m: m[0])


def view_of(mapper, environment: str | None = None) -> MapView:
    """The view of ``mapper`` and of the map of ``environment`` (default: the current one).

    Raises
    ------
    InputError
        An unknown environment.

    Examples
    --------
    >>> from semmap import SemanticMapper
    >>> sm = SemanticMapper("A")
    >>> view_of(sm).environment is None, view_of(sm).nodes
    (True, ())
    """
    snap = mapper.snapshot(environment)
    colors = snap.colors
    categories = tuple(ShownCategory(c.id, c.name, c.nodes, c.nodes_here, colors[c.id],
                                     [[str(o), float(v)] for o, v in c.objects]) for c in snap.categories)
    cats = ([None] * snap.n_nodes if snap.node_categories is None
            else [int(c) for c in snap.node_categories.tolist()])
    centers = snap.centers
    top = _top_objects(snap.objects, snap.object_names)
    nodes = tuple(ShownNode(j, float(centers[j, 0]), float(centers[j, 1]), c, snap.node_names[j],
                            colors[c] if c is not None else UNCATEGORIZED_COLOR, top[j] if top else [])
                  for j, c in enumerate(cats))
    tags = []
    for members in _named_stretches(snap.node_names, snap.edges):
        pts = centers[members]
        nearest = int(members[np.argmin(((pts - pts.mean(axis=0)) ** 2).sum(axis=1))])
        cid = cats[nearest]
        tags.append(NameTag(snap.node_names[nearest], cid, nearest, float(centers[nearest, 0]),
                            float(centers[nearest, 1]), colors[cid] if cid is not None else UNCATEGORIZED_COLOR))
    return MapView(environments=dict(snap.environments), current_environment=snap.current_environment,
                   n_transitions=snap.n_transitions, object_names=snap.object_names,
                   named_objects=snap.named_objects, categories=categories, labels=snap.labels,
                   environment=snap.environment, nodes=nodes,
                   edges=tuple((int(a), int(b)) for a, b in snap.edges), tags=tuple(tags), current=snap.current_node)

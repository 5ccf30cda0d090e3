"""What the page shows, as plain JSON-ready dicts built from a mapper's :class:`~semmap.views.snapshot.MapView`.

Each view is one moment of the model (:meth:`SemanticMapper.snapshot()
<semmap.SemanticMapper.snapshot>`): a map's edges only name nodes it has, every
node's cluster is in the cluster list, and names match the labels. Nothing here
imports the web stack (the views are tested and reused without it).
"""
from __future__ import annotations

from ...exceptions import InputError
from ..snapshot import NODE_OBJECTS, MapView, view_of

__all__ = ["state_view", "map_view", "snapshot", "NODE_OBJECTS"]


def _state(view: MapView) -> dict:
    return {
        "environments": list(view.environments),
        "current_environment": view.current_environment,
        "n_transitions": view.n_transitions,
        "clusters": [{"id": c.id, "name": c.name, "nodes": c.nodes, "color": c.color, "objects": c.objects}
                     for c in view.categories],
        "labels": [dict(label) for label in view.labels],
    }


def _map(view: MapView) -> dict:
    return {"environment": view.environment,
            "nodes": [{"id": n.index, "x": n.x, "y": n.y, "cluster": n.category, "name": n.name,
                       "objects": n.objects} for n in view.nodes],
            "edges": [list(e) for e in view.edges], "current_node": view.current,
            "tags": [{"text": t.text, "node": t.node, "x": t.x, "y": t.y, "color": t.color} for t in view.tags]}


def state_view(mapper) -> dict:
    """``{"environments", "current_environment", "n_transitions", "clusters", "labels"}``;
    each cluster also carries its ``color`` (semmap.core.palette, as in the figures).

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> view = state_view(mapper)
    >>> view["environments"], [c["id"] for c in view["clusters"]] == mapper.model_.cluster_ids_.tolist()
    (['lab'], True)
    """
    return _state(view_of(mapper))


def map_view(mapper, environment: str) -> dict:
    """``{"environment", "nodes": [{"id", "x", "y", "cluster", "name", "objects"}],
    "edges": [[i, j], ...], "current_node"}`` of one environment (node ``cluster``
    and ``name`` are None before the first place category exists).

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> view = map_view(mapper, "lab")
    >>> view["environment"], len(view["nodes"]) == mapper.maps_["lab"].n_nodes
    ('lab', True)
    >>> sorted(view["nodes"][0])
    ['cluster', 'id', 'name', 'objects', 'x', 'y']
    """
    if not isinstance(environment, str):
        raise InputError(f"unknown environment {environment!r}; known: {list(mapper.maps_)}")
    return _map(view_of(mapper, environment))


def snapshot(mapper, environment: str | None = None) -> dict:
    """The state and the map of ``environment`` (default: the one being mapped),
    from one moment: what a live page receives in each event.

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> sorted(snapshot(mapper))[:3]
    ['clusters', 'current_environment', 'environments']
    """
    view = view_of(mapper, environment)
    state = _state(view)
    state["map"] = None if view.environment is None else _map(view)
    return state

"""What the page shows, as plain JSON-ready dicts built from a SemanticMapper.

Each view is built while holding the mapper's lock, so it is one consistent
moment of the model: a map's edges only name nodes it has, every node's
cluster is in the cluster list, and names match the labels. Nothing here
imports the web stack (the views are tested and reused without it).
"""
from __future__ import annotations

import numpy as np

from ..exceptions import InputError, NotFittedError
from ..palette import cluster_colors

__all__ = ["state_view", "map_view", "snapshot", "NODE_OBJECTS"]

#: Objects listed per node (its largest certainties).
NODE_OBJECTS = 3


def _object_names(mapper) -> list[str]:
    n = mapper.n_objects or 0
    return list(mapper.object_names) if mapper.object_names is not None else [f"object {i}" for i in range(n)]


def _clusters(mapper) -> list[dict]:
    if mapper.model_.n_clusters_ == 0:
        return []
    clusters = mapper.clusters()
    colors = cluster_colors([c["id"] for c in clusters], {c["id"]: c["name"] for c in clusters if c["name"]})
    return [{"id": int(c["id"]), "name": c["name"], "nodes": int(c["nodes"]), "color": colors[int(c["id"])],
             "objects": [[str(o), float(v)] for o, v in c["objects"]]} for c in clusters]


def state_view(mapper) -> dict:
    """``{"environments", "current_environment", "n_transitions", "clusters", "labels"}``;
    each cluster also carries its ``color`` (semmap.palette, as in the figures).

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
    with mapper._lock_obj():
        mapper._ensure_state()
        return {
            "environments": list(mapper.maps_),
            "current_environment": mapper.environment_,
            "n_transitions": int(mapper.n_transitions_),
            "clusters": _clusters(mapper),
            "labels": [dict(label) for label in mapper.labels()],
        }


def map_view(mapper, environment: str, names: dict | None = None) -> dict:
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
    with mapper._lock_obj():
        mapper._ensure_state()
        if not isinstance(environment, str) or environment not in mapper.maps_:
            raise InputError(f"unknown environment {environment!r}; known: {list(mapper.maps_)}")
        m = mapper.maps_[environment]
        centers, objects, edges = m.centers_, m.objects_, m.edges_
        try:
            cats = mapper.categories(environment).tolist()
        except NotFittedError:
            cats = [None] * len(centers)
        names = mapper.names() if names is None else names
        current = m.current_node_
    object_names = _object_names(mapper)
    top = np.argsort(-objects, axis=1, kind="stable")[:, :NODE_OBJECTS] if len(objects) else np.zeros((0, 0), int)
    nodes = []
    for j in range(len(centers)):
        nodes.append({
            "id": j, "x": float(centers[j, 0]), "y": float(centers[j, 1]), "cluster": cats[j],
            "name": None if cats[j] is None else names.get(cats[j]),
            "objects": [[object_names[i], float(objects[j, i])] for i in top[j] if objects[j, i] > 0],
        })
    return {"environment": environment, "nodes": nodes, "edges": edges.tolist(),
            "current_node": None if current < 0 else int(current)}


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
    with mapper._lock_obj():
        state = state_view(mapper)
        env = environment if environment is not None else state["current_environment"]
        names = {c["id"]: c["name"] for c in state["clusters"] if c["name"]}
        state["map"] = None if env is None else map_view(mapper, env, names)
        return state

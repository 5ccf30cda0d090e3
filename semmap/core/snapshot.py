"""One consistent moment of a :class:`~semmap.SemanticMapper`, for everything that shows it.

:meth:`SemanticMapper.snapshot() <semmap.SemanticMapper.snapshot>` fills a
:class:`MapSnapshot` under the mapper's lock, so that it is one moment of a model
another thread may be teaching: a map's edges only name nodes it has, every
node's category is in the category list, and the names match the labels. The
web page, the viewers and ``semmap show`` read this, never the mapper's state.
The arrays are copies: a snapshot never changes after it is made.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["CategorySummary", "MapSnapshot", "Place"]


@dataclass(frozen=True)
class CategorySummary:
    """One place category (a cluster of the place model) at the snapshot's moment.

    ``name`` is the category's own name (the majority of the labels that fall in
    it; None if none does), ``nodes`` how many nodes of every map it holds,
    ``nodes_here`` how many of the snapshot's environment, and ``objects`` its
    characteristic objects, ``[[object name, center value], ...]`` largest first
    (:func:`semmap.core.naming.characteristic_objects`).

    Examples
    --------
    >>> CategorySummary(3, "kitchen", nodes=12, nodes_here=5, objects=[["stove", 0.8]]).name
    'kitchen'
    """

    id: int
    name: str | None
    nodes: int
    nodes_here: int
    objects: list


@dataclass(frozen=True)
class Place:
    """Where the robot is: an environment, the node it is at (None before its
    first sample there), that node's category and the name of the place.

    Examples
    --------
    >>> Place("lab", 4, 1, "kitchen").as_dict()
    {'environment': 'lab', 'node': 4, 'category': 1, 'name': 'kitchen'}
    """

    environment: str
    node: int | None
    category: int | None
    name: str | None

    def as_dict(self) -> dict:
        return {"environment": self.environment, "node": self.node, "category": self.category, "name": self.name}


@dataclass(frozen=True)
class MapSnapshot:
    """The model and one environment's map, as they were at one moment.

    Model-wide: ``environments`` (name -> (nodes, edges), in creation order),
    ``current_environment``, ``n_transitions``, ``object_names`` (the
    recognizer's, or ``"object i"`` where none were given; ``named_objects``
    says which), ``categories`` (:class:`CategorySummary`, in the place model's
    order), ``colors`` (category id -> its colour, chosen once,
    :meth:`~semmap.SemanticMapper.category_colors`) and ``labels`` (as
    :meth:`~semmap.SemanticMapper.labels` lists them).

    The map of ``environment`` (None: the model has none yet, and the arrays are
    empty): node ``centers`` (K, 2), ``edges`` (E, 2), node ``objects`` (K, n),
    each node's ``node_categories`` (None before the first category exists) and
    ``node_names`` (the name of each place), and ``current_node`` (None before
    the first sample there).

    Examples
    --------
    >>> from semmap import SemanticMapper
    >>> sm = SemanticMapper("A")
    >>> _ = sm.new_environment("lab")
    >>> sm.observe_many([[0.0, 0.0], [5.0, 0.0]], [[0.9, 0.0], [0.0, 0.9]])
    1
    >>> snap = sm.snapshot()
    >>> snap.environments, snap.n_nodes, snap.names
    ({'lab': (2, 1)}, 2, {})
    """

    environments: dict
    current_environment: str | None
    n_transitions: int
    object_names: tuple
    named_objects: bool
    categories: tuple
    colors: dict
    labels: tuple
    environment: str | None
    centers: np.ndarray = field(repr=False)
    edges: np.ndarray = field(repr=False)
    objects: np.ndarray = field(repr=False)
    node_categories: np.ndarray | None = field(repr=False)
    node_names: tuple = field(repr=False)
    current_node: int | None

    @property
    def names(self) -> dict:
        """Category id -> its name, for the named categories."""
        return {c.id: c.name for c in self.categories if c.name is not None}

    @property
    def n_nodes(self) -> int:
        return int(self.centers.shape[0])

"""The semantic map as a neutral scene: what every viewer draws.

:func:`scene_of` reads a mapper's :class:`~semmap.views.snapshot.MapView` (one
moment of the model, as the web page and ``semmap show`` read it) and returns a
:class:`Scene` -- nodes with their positions, category, name and colour, the
edges, one text per named category, and the node the robot is at. The MCAP
recorder, the live Foxglove server and the ROS 2 bag writer all render this
one description, so they cannot disagree with each other or with the page, and
the colours come from :mod:`semmap.core.palette`, as in the figures.

Frame convention (see docs/viewers.md): everything is in one frame -- the
frame of the positions the mapper was given (the bag's, or the one chosen with
``--frame``; :data:`FRAME`, ``map``, when the input names none), in metres, on
the plane z = 0; texts float :data:`TEXT_HEIGHT` above the node they name. The
outputs take the frame as a parameter; the scene itself has none.

Examples
--------
>>> from semmap import SemanticMapper
>>> sm = SemanticMapper("A")
>>> sm.new_environment("lab")
'lab'
>>> for x in range(5):
...     node = sm.observe([2.0 * x, 0.0], [0.9, 0.0, 0.0] if x < 3 else [0.0, 0.0, 0.8])
>>> scene = scene_of(sm)
>>> len(scene.nodes), scene.edges[:2], scene.current
(5, ((0, 1), (1, 2)), 4)
>>> [n.category for n in scene.nodes], scene.nodes[0].color
([0, 0, 0, 1, 1], '#E69F00')
"""
from __future__ import annotations

from dataclasses import dataclass

from ...io.sources.stamps import seconds_to_ns
from ..snapshot import UNCATEGORIZED_COLOR, view_of

__all__ = ["FRAME", "NODE_DIAMETER", "TEXT_HEIGHT", "EDGE_COLOR", "UNCATEGORIZED_COLOR",
           "SceneNode", "SceneText", "Scene", "scene_of", "place_of", "stamp_ns"]

#: The coordinate frame of the messages when the input names none (positions are the
#: mapper's x, y in metres, z = 0).
FRAME = "map"
#: Diameter of a node's sphere (m).
NODE_DIAMETER = 0.3
#: Height of a category's text above its node (m).
TEXT_HEIGHT = 0.6
#: Places the robot asks about are marked by a ring of this diameter (m) and colour.
QUESTION_DIAMETER = 0.6
QUESTION_COLOR = "#d62728"
#: The questions marked in a recording's final map and in an export.
QUESTIONS_SHOWN = 5
#: Font size of the texts (m, as Foxglove and RViz take it).
TEXT_SIZE = 0.4
#: Width of the edge lines (m).
EDGE_WIDTH = 0.05
#: Edges: a light grey, visible on Foxglove's and RViz's dark backgrounds.
EDGE_COLOR = "#b0b0b0"


@dataclass(frozen=True)
class SceneNode:
    """One node: its index in the map, center (x, y), cluster id (None before the
    first category exists), the cluster's name (or None), colour (``#rrggbb``)
    and the objects most certainly seen there (``((name, certainty), ...)``, the
    view's, largest first).

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> node = scene_of(mapper).nodes[0]
    >>> (round(node.x, 2), node.y), node.name, node.objects_text()
    ((0.06, 0.0), None, 'stove 1.00')
    """

    index: int
    x: float
    y: float
    category: int | None
    name: str | None
    color: str
    objects: tuple = ()

    def objects_text(self, separator: str = ", ") -> str:
        """The objects seen here, for people: ``"stove 0.80, desk 0.10"``."""
        return separator.join(f"{name} {certainty:.2f}" for name, certainty in self.objects)


@dataclass(frozen=True)
class SceneText:
    """The name of a category, placed over the node of that category nearest to
    the mean position of its nodes in this map.

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> _ = mapper.label_place("lab", 0, "kitchen")
    >>> [(t.text, t.node) for t in scene_of(mapper).texts]
    [('kitchen', 1)]
    """

    text: str
    category: int
    node: int
    x: float
    y: float
    color: str


@dataclass(frozen=True)
class Scene:
    """One environment's semantic map, ready to draw (see :func:`scene_of`).

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> scene = scene_of(mapper)
    >>> scene.environment, len(scene.nodes) == mapper.maps_["lab"].n_nodes, len(scene.edges) > 0
    ('lab', True, True)
    >>> scene.place()["environment"]
    'lab'
    """

    environment: str
    nodes: tuple[SceneNode, ...]
    edges: tuple[tuple[int, int], ...]
    texts: tuple[SceneText, ...]
    current: int | None
    #: the places of this map the robot asks a person to name (:meth:`semmap.SemanticMapper.suggest`), best first
    questions: tuple[int, ...] = ()

    def place(self) -> dict:
        """Where the robot is: the JSON of ``/semmap/place`` (as :func:`place_of`)."""
        node = self.nodes[self.current] if self.current is not None else None
        return {"environment": self.environment,
                "node": None if node is None else node.index,
                "category": None if node is None else node.category,
                "name": None if node is None else node.name}

    def key(self) -> tuple:
        """Equal for scenes that look the same (to skip repeating an unchanged map)."""
        return (self.environment, self.nodes, self.edges, self.texts, self.questions)

    def structure(self) -> tuple:
        """Equal for scenes that differ at most in where nodes are and what their
        objects' certainties are (both drift a little with every sample): the same
        nodes, edges, categories and names."""
        return (self.environment, tuple((n.category, n.name) for n in self.nodes), self.edges,
                tuple((t.text, t.category, t.node) for t in self.texts), self.questions)


#: A time in seconds as integer nanoseconds (:func:`semmap.io.sources.stamps.seconds_to_ns`).
stamp_ns = seconds_to_ns


def _environment(mapper, environment: str | None) -> str:
    if environment is None:
        environment = mapper.current_place().environment  # no environment yet: InputError
    return environment


def place_of(mapper, environment: str | None = None) -> dict:
    """The place the robot is at in ``environment`` (default: the current one):
    ``{"environment", "node", "category", "name"}``, equal to ``scene_of(...).place()``
    but without predicting every node (it is asked after every sample).

    Examples
    --------
    >>> from semmap import SemanticMapper
    >>> sm = SemanticMapper("A")
    >>> place_of(sm.new_environment("lab") and sm)
    {'environment': 'lab', 'node': None, 'category': None, 'name': None}
    """
    return mapper.current_place(environment).as_dict()


def scene_of(mapper, environment: str | None = None, questions: int = 0) -> Scene:
    """The scene of one environment of ``mapper`` (default: the one being observed),
    with the ``questions`` places of it the robot asks about most (none by default:
    choosing them weighs the whole map, too much to do after every sample).

    Raises
    ------
    InputError
        Unknown environment, or a mapper with no environment yet.

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> node = scene_of(mapper, "lab").nodes[0]
    >>> node.index, node.category == int(mapper.categories("lab")[0]), node.color.startswith("#")
    (0, True, True)
    """
    view = view_of(mapper, _environment(mapper, environment))
    nodes = tuple(SceneNode(n.index, n.x, n.y, n.category, n.name, n.color,
                            tuple((str(o), float(c)) for o, c in n.objects)) for n in view.nodes)
    texts = tuple(SceneText(t.text, t.category, t.node, t.x, t.y, t.color) for t in view.tags)
    asked = tuple(q["node"] for q in mapper.suggest(view.environment, questions)) if questions else ()
    return Scene(environment=view.environment, nodes=nodes, edges=view.edges, texts=texts, current=view.current,
                 questions=asked)

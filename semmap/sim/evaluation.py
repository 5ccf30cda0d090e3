"""Checking a topological map against the building it was learned in.

* :func:`edge_validity` - share of map edges that a robot could drive along
  in a straight line (the segment between the two node centers crosses no
  wall; crossing through a door gap is fine). docs/method.md (section 4) asks that every edge
  join physically adjacent places; this is the measurable form of it.
* :func:`node_categories` - the true place category of each map node: the
  category of the room that contains the node's center (of the nearest room
  when noise put the center just outside the building). This is the ground
  truth for scoring categorization in simulation; it plays the role of the
  COLD vertex files' categories.

Examples
--------
>>> from semmap.sim.building import Building, Room, Door
>>> rooms = [Room("hall", "corridor", 0, 0, 6, 2), Room("k", "kitchen", 0, 2, 6, 5)]
>>> b = Building(rooms, [Door(2.0, 2.0, 3.0, 2.0, (0, 1))], [], np.zeros(0, int),
...              ("stove",), ("corridor", "kitchen"))
>>> centers = [[2.5, 1.0], [2.5, 3.0], [5.0, 1.0], [5.0, 3.0]]
>>> edges = [[0, 1], [2, 3], [0, 2]]        # through the door, through the wall, along the hall
>>> invalid_edges(centers, edges, b).tolist()
[False, True, False]
>>> round(edge_validity(centers, edges, b), 3)
0.667
>>> node_categories(centers, b).tolist()
[0, 1, 0, 1]
"""
from __future__ import annotations

import numpy as np

from ..exceptions import InputError
from .building import Building
from .geometry import crosses_walls

__all__ = ["invalid_edges", "edge_validity", "node_categories"]


def _centers_edges(centers, edges):
    c = np.asarray(centers, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != 2:
        raise InputError(f"centers: expected shape (N, 2), got {c.shape}")
    if not np.all(np.isfinite(c)):
        raise InputError("centers: contain NaN or inf")
    e = np.asarray(edges)
    if e.size == 0:
        return c, np.zeros((0, 2), dtype=np.int64)
    if e.ndim != 2 or e.shape[1] != 2:
        raise InputError(f"edges: expected shape (E, 2), got {e.shape}")
    if e.dtype.kind not in "iu":
        if e.dtype.kind != "f" or not np.all(e == np.round(e)):
            raise InputError("edges: expected integer node indices")
        e = e.astype(np.int64)
    if e.min() < 0 or e.max() >= c.shape[0]:
        raise InputError(f"edges: node indices must be in [0, {c.shape[0]}), got {int(e.min())}..{int(e.max())}")
    return c, e.astype(np.int64)


def invalid_edges(centers, edges, building: Building) -> np.ndarray:
    """Which edges cross a wall.

    Parameters
    ----------
    centers : array_like, shape (N, 2)
        Node centers.
    edges : array_like of int, shape (E, 2)
        Node index pairs.
    building : Building

    Returns
    -------
    numpy.ndarray of bool, shape (E,)
        True where the segment between the two centers touches a wall.

    Examples
    --------
    >>> from semmap.sim import make_building, simulate_run
    >>> import semmap
    >>> b = make_building(0, "linear")
    >>> run = simulate_run(b, 0)
    >>> m = semmap.TopologicalMap(a_t=0.553947076, e=0.013933267, s_t=5)
    >>> _ = m.learn_many(run.positions, run.objects)
    >>> int(invalid_edges(m.centers_, m.edges_, b).sum()) <= m.n_edges
    True
    """
    c, e = _centers_edges(centers, edges)
    return crosses_walls(c[e[:, 0]], c[e[:, 1]], building.walls)


def edge_validity(centers, edges, building: Building) -> float:
    """Share of edges whose segment crosses no wall (door gaps are open).

    A map without edges has nothing invalid: the result is 1.0.

    Parameters
    ----------
    centers : array_like, shape (N, 2)
    edges : array_like of int, shape (E, 2)
    building : Building

    Returns
    -------
    float in [0, 1]

    Examples
    --------
    >>> from semmap.sim import make_building, simulate_run
    >>> import semmap
    >>> b = make_building(0, "linear")
    >>> run = simulate_run(b, 0)
    >>> m = semmap.TopologicalMap(a_t=0.553947076, e=0.013933267, s_t=5)
    >>> _ = m.learn_many(run.positions, run.objects)
    >>> 0.9 <= edge_validity(m.centers_, m.edges_, b) <= 1.0
    True
    """
    bad = invalid_edges(centers, edges, building)
    return 1.0 if bad.size == 0 else float(1.0 - bad.mean())


def node_categories(centers, building: Building) -> np.ndarray:
    """True category index of each node: that of the room containing its center.

    Parameters
    ----------
    centers : array_like, shape (N, 2)
    building : Building

    Returns
    -------
    numpy.ndarray of int, shape (N,)
        Indices into ``building.category_names``.

    Examples
    --------
    >>> from semmap.sim import make_building
    >>> b = make_building(0, "linear")
    >>> cats = node_categories(b.spine[:2], b)
    >>> [b.category_names[c] for c in cats]
    ['corridor', 'corridor']
    """
    c, _ = _centers_edges(centers, np.zeros((0, 2), dtype=np.int64))
    return building.category_at(c)

"""Which places to ask a person to name: the robot's questions.

A person names a few places and semmap names the rest (:func:`semmap.core.naming.name_places`):
every place takes the name of the nearest named place between object vectors blended
with their map neighbours'. So the questions that help most are those whose answers
name many places right: places that stand for many others, unlike the places named
already. :func:`choose_places` picks them from the maps and the object vectors alone
(no truth): greedily, the place that brings the most places closer to a named (or
asked) one, in the same blended space the names are given in (the greedy algorithm of
the k-median problem, which starts from the places named already).
:func:`question_reason` says in words why a place is asked about.

The rule and its parameters (:data:`SUGGESTING`) are the ones the naming experiment
picked on its training conditions (``semmap reproduce naming``, docs/naming.md).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from .categorizers import blend_neighbours

__all__ = ["SUGGESTING", "choose_places", "question_reason"]

#: ``context``: the weight of the map neighbours in the blended vectors the questions are
#: chosen in; ``population``: at most this many places are weighed (evenly spaced over
#: all of them; the cost grows as its square).
SUGGESTING = {"context": 1.0, "population": 2000}


def choose_places(vectors: Sequence[np.ndarray], edges: Sequence[np.ndarray], named: Sequence[tuple[int, int]],
                  n: int, *, context: float | None = None, population: int | None = None) -> list[tuple[int, int]]:
    """``n`` places to ask about, best first, as ``(map, node)``: map ``i`` has node
    object vectors ``vectors[i]`` (K_i, m) and edges ``edges[i]``; ``named`` are the
    places named already (never asked again). Deterministic (ties: the lowest index).

    Examples
    --------
    Two rooms of three places each, one after the other (vectors not blended here):
    the first question stands for one room, the second for the other:

    >>> X = np.array([[0.9, 0.0]] * 3 + [[0.0, 0.8]] * 3)
    >>> E = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5]])
    >>> choose_places([X], [E], [], 2, context=0.0)
    [(0, 0), (0, 3)]
    >>> choose_places([X], [E], [(0, 1)], 1, context=0.0)  # the first room is named already
    [(0, 3)]
    """
    context = SUGGESTING["context"] if context is None else float(context)
    population = SUGGESTING["population"] if population is None else int(population)
    places = [(i, j) for i, X in enumerate(vectors) for j in range(np.asarray(X).shape[0])]
    if n <= 0 or not places:
        return []
    V = np.concatenate([blend_neighbours(np.asarray(X, dtype=np.float64), E, context)
                        for X, E in zip(vectors, edges) if np.asarray(X).shape[0]])
    index = {p: k for k, p in enumerate(places)}
    # the places weighed: evenly spaced over all of them when there are many
    weighed = np.unique(np.linspace(0, len(places) - 1, min(len(places), population)).round().astype(np.int64))
    W = V[weighed]
    named_rows = [index[p] for p in named if p in index]
    nearest = np.full(W.shape[0], np.inf)
    for k in named_rows:
        nearest = np.minimum(nearest, np.sqrt(((W - V[k]) ** 2).sum(axis=1)))
    candidates = [k for k in weighed.tolist() if k not in set(named_rows)]
    D = np.sqrt(((V[candidates][:, None, :] - W[None, :, :]) ** 2).sum(axis=-1))  # candidate x weighed
    chosen: list[int] = []
    free = np.ones(len(candidates), dtype=bool)
    for _ in range(min(n, len(candidates))):
        cost = np.minimum(nearest[None, :], D).sum(axis=1)
        cost[~free] = np.inf
        best = int(np.argmin(cost))
        free[best] = False
        chosen.append(candidates[best])
        nearest = np.minimum(nearest, D[best])
    return [places[k] for k in chosen]


def question_reason(objects: np.ndarray, named_objects: np.ndarray, object_names: Sequence[str],
                    nearest_name: str | None = None, seen: float = 0.3, top: int = 2) -> str:
    """Why a place with object vector ``objects`` is worth naming, in words, given the
    object vectors of the places named already (rows of ``named_objects``).

    Examples
    --------
    >>> names = ["desk", "monitor", "stove"]
    >>> question_reason(np.array([0.8, 0.9, 0.0]), np.array([[0.0, 0.0, 0.9]]), names, "kitchen")
    'no named place has seen monitor and desk (the nearest named place is called kitchen)'
    >>> question_reason(np.array([0.0, 0.0, 0.0]), np.zeros((0, 3)), names)
    'no place is named yet; nothing was seen here, as in many places'
    """
    objects = np.asarray(objects, dtype=np.float64)
    named_objects = np.asarray(named_objects, dtype=np.float64).reshape(-1, objects.shape[0])
    here = [i for i in np.argsort(-objects, kind="stable") if objects[i] >= seen][:top]
    if named_objects.shape[0] == 0:
        what = (f"{' and '.join(object_names[i] for i in here)} were seen here" if len(here) > 1 else
                f"{object_names[here[0]]} was seen here" if here else "nothing was seen here, as in many places")
        return f"no place is named yet; {what}"
    unseen = [i for i in here if named_objects[:, i].max() < seen]
    near = f" (the nearest named place is called {nearest_name})" if nearest_name else ""
    if unseen:
        return f"no named place has seen {' and '.join(object_names[i] for i in unseen)}{near}"
    if not here:
        return f"little was seen here, as in many places, and none of them is named{near}"
    return f"it stands for many places unlike the named ones{near}"

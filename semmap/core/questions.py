"""Which places to ask a person to name: the robot's questions.

A person names a few places and semmap names the rest (:func:`semmap.core.naming.name_places`):
every place takes the name of the nearest named place between object vectors blended
with their map neighbours'. So the questions that help most are those whose answers
name many places right: places that stand for many others, unlike the places named
already. :func:`choose_places` picks them from the maps and the object vectors alone
(no truth): greedily, the place that brings the most places closer to a named (or
asked) one, between object vectors blended with their map neighbours' (the greedy
algorithm of the k-median problem, which starts from the places named already); by
default each question is then moved to the medoid of the places nearest to it
(:data:`SUGGESTING`'s ``method``).
:func:`question_reason` says in words why a place is asked about.

The method and its parameters (:data:`SUGGESTING`) are the ones the naming experiment
picked on its training conditions (``semmap reproduce naming``, docs/naming.md).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from .categorizers import blend_neighbours

__all__ = ["SUGGESTING", "METHODS", "choose_places", "question_reason"]

#: How the questions are chosen (:func:`choose_places`). ``method``: ``"kmedian"`` (the greedy
#: algorithm of the k-median problem), ``"kmedoids"`` (the same, then each question moved to
#: the medoid of the places nearest to it until none moves), ``"typical"`` (those medoids'
#: places replaced by the most typical place of each: the one with the smallest mean distance
#: to its ``neighbours`` nearest places there) or ``"densest"`` (the first question the most
#: typical place of all, then the greedy k-median); ``context``: the weight of the map
#: neighbours in the blended vectors the questions are chosen in; ``neighbours``: see
#: ``method``; ``population``: at most this many places are weighed (evenly spaced over all
#: of them; the cost grows as its square). The values are those the naming experiment's
#: tuning picked on the means over both of its training conditions (``semmap reproduce
#: naming``, ``results.json["naming"]["tuning"]["shipped"]``; docs/naming.md, "Which places
#: to name"): the best mean share named right over three budgets.
SUGGESTING = {"method": "kmedoids", "context": 2.0, "neighbours": 10, "population": 2000}

#: The methods of :data:`SUGGESTING`.
METHODS = ("kmedian", "kmedoids", "typical", "densest")


def choose_places(vectors: Sequence[np.ndarray], edges: Sequence[np.ndarray], named: Sequence[tuple[int, int]],
                  n: int, *, context: float | None = None, population: int | None = None,
                  method: str | None = None, neighbours: int | None = None) -> list[tuple[int, int]]:
    """``n`` places to ask about, best first, as ``(map, node)``: map ``i`` has node
    object vectors ``vectors[i]`` (K_i, m) and edges ``edges[i]``; ``named`` are the
    places named already (never asked again). The keywords default to :data:`SUGGESTING`.
    Deterministic (ties: the lowest index).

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

    The greedy k-median asks first about the one place between two groups of four,
    empty places and others; the most typical place of all is one of a group:

    >>> Y = np.array([[0.0]] * 4 + [[0.2]] + [[0.5]] * 4)
    >>> choose_places([Y], [np.zeros((0, 2))], [], 1, method="kmedian")
    [(0, 4)]
    >>> choose_places([Y], [np.zeros((0, 2))], [], 1, method="typical", neighbours=2)
    [(0, 0)]
    """
    from scipy.spatial.distance import cdist

    context = SUGGESTING["context"] if context is None else float(context)
    population = SUGGESTING["population"] if population is None else int(population)
    method = SUGGESTING["method"] if method is None else str(method)
    neighbours = SUGGESTING["neighbours"] if neighbours is None else int(neighbours)
    if method not in METHODS:
        raise ValueError(f"method {method!r}: expected one of {', '.join(METHODS)}")
    places = [(i, j) for i, X in enumerate(vectors) for j in range(np.asarray(X).shape[0])]
    if n <= 0 or not places:
        return []
    V = np.concatenate([blend_neighbours(np.asarray(X, dtype=np.float64), E, context)
                        for X, E in zip(vectors, edges) if np.asarray(X).shape[0]])
    index = {p: k for k, p in enumerate(places)}
    # the places weighed: evenly spaced over all of them when there are many
    weighed = np.unique(np.linspace(0, len(places) - 1, min(len(places), population)).round().astype(np.int64))
    named_rows = sorted({index[p] for p in named if p in index})
    free = ~np.isin(weighed, named_rows)  # the weighed places that may be asked about
    if not free.any():
        return []
    D = cdist(V[weighed], V[weighed])  # weighed x weighed (exact: equal vectors are 0 apart)
    nearest = (cdist(V[named_rows], V[weighed]).min(axis=0) if named_rows
               else np.full(weighed.size, np.inf))  # each weighed place's distance to the places named
    first = None
    if method == "densest" and not named_rows:
        first = int(np.flatnonzero(free)[np.argmin(_typicality(D, np.flatnonzero(free), neighbours))])
    chosen = _greedy(D, nearest, free, min(n, int(free.sum())), first)
    if method in ("kmedoids", "typical"):
        chosen = _medoids(D, nearest, chosen, free)
    if method == "typical":
        chosen = _typical_members(D, nearest, chosen, free, neighbours)
    return [places[k] for k in weighed[chosen].tolist()]


def _greedy(D: np.ndarray, nearest: np.ndarray, free: np.ndarray, n: int, first: int | None) -> list[int]:
    """The greedy k-median: ``n`` times the free place that most lowers the sum over the
    weighed places of their distance to the nearest place named or asked (ties: the lowest
    index), evaluated lazily (a place's gain only falls as places are added, so a gain
    computed earlier bounds it; exactly the choices of evaluating every gain each time)."""
    import heapq

    reach = nearest.copy()
    chosen: list[int] = []
    if first is None and not np.isfinite(reach).all():  # nothing named: the medoid first
        cost = np.where(free, np.minimum(reach[None, :], D).sum(axis=1), np.inf)
        first = int(np.argmin(cost))
    if first is not None:
        chosen.append(first)
        reach = np.minimum(reach, D[first])
    def gains(rows):  # each row's fall of that sum, if asked about
        return np.maximum(reach[None, :] - D[rows], 0.0).sum(axis=1)

    rows = [k for k in np.flatnonzero(free).tolist() if k not in chosen]
    heap = [(-g, k, len(chosen)) for g, k in zip(gains(rows).tolist(), rows)]
    heapq.heapify(heap)
    while len(chosen) < n and heap:
        if heap[0][2] == len(chosen):  # computed since the last choice, and no bound above it
            chosen.append(heapq.heappop(heap)[1])
            reach = np.minimum(reach, D[chosen[-1]])
            continue
        stale = [heapq.heappop(heap) for _ in range(min(16, len(heap)))]  # the highest bounds, at once
        stale_rows = [k for _, k, _ in stale]
        for g, k in zip(gains(stale_rows).tolist(), stale_rows):
            heapq.heappush(heap, (-g, k, len(chosen)))
    return chosen


def _clusters(D: np.ndarray, nearest: np.ndarray, chosen: list[int]) -> list[np.ndarray]:
    """The weighed places nearest to each chosen one (a place as near to a named place or
    to an earlier question stays with that one)."""
    to = np.column_stack([nearest, D[chosen].T])  # weighed x (named, questions...)
    owner = np.argmin(to, axis=1) - 1
    return [np.flatnonzero(owner == q) for q in range(len(chosen))]


def _medoids(D, nearest, chosen, free, rounds: int = 100) -> list[int]:
    """Each question moved to the medoid of the places nearest to it (a free place of that
    group with the smallest sum of distances to the group) until none moves."""
    chosen = list(chosen)
    for _ in range(rounds):
        moved = list(chosen)
        for q, members in enumerate(_clusters(D, nearest, chosen)):
            options = members[free[members]]
            if options.size:
                moved[q] = int(options[np.argmin(D[np.ix_(options, members)].sum(axis=1))])
        if moved == chosen or len(set(moved)) < len(moved):
            break
        chosen = moved
    return chosen


def _typicality(D: np.ndarray, members: np.ndarray, neighbours: int) -> np.ndarray:
    """Mean distance of each of ``members`` to its ``neighbours`` nearest other members
    (smaller: more typical); 0 for a group of one."""
    k = min(int(neighbours), members.size - 1)
    if k <= 0:
        return np.zeros(members.size)
    within = D[np.ix_(members, members)]
    return np.partition(within, k, axis=1)[:, 1:k + 1].mean(axis=1)  # column 0: itself (0)


def _typical_members(D, nearest, chosen, free, neighbours) -> list[int]:
    """Each question replaced by the most typical free place of the places nearest to it."""
    out = list(chosen)
    for q, members in enumerate(_clusters(D, nearest, chosen)):
        options = members[free[members]]
        if options.size:
            t = _typicality(D, members, neighbours)[free[members]]
            out[q] = int(options[np.argmin(t)])
    return out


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

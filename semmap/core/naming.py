"""Names that last, and questions a map can answer: human labels and place queries.

A label is a person's statement about a place or a category, kept as
``(anchor, text, time)``. The anchor is an object vector: the labelled node's
object vector (``SemanticMapper.label_place``, "this place is a kitchen") or the
cluster's center when it was labelled (``SemanticMapper.label``). Nothing in a
label refers to a cluster id, which OLARFDSSOM may remove at its next removal
step; instead

* the cluster a label **names** is, at any moment, the cluster that predicts its
  anchor now (so every anchored label names a current cluster, through any
  amount of further learning, node removals, save and load);
* a cluster's **name** is the text of most of the labels that name it; a tie goes
  to the text given most recently (so labelling a cluster again renames it);
* a label whose text is not its cluster's name is **outvoted**; it stays listed.

The place queries work on a map's graph (:func:`weighted_graph`): node centers
joined by the map's edges, each edge weighted by the distance between its
nodes' centers, in metres when positions are.

Examples
--------
>>> vote([3, 3, 4, 3], ["kitchen", "office", "hall", "office"])
{3: 'office', 4: 'hall'}
>>> vote([3, 3], ["kitchen", "office"])          # a tie: the most recent label wins
{3: 'office'}
"""
from __future__ import annotations

import math
import time
import unicodedata
import warnings
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from ..exceptions import InputError, ModelFileError

__all__ = ["Label", "LabelBook", "label_text", "MAX_LABEL_LENGTH", "vote", "characteristic_objects", "weighted_graph", "shortest_to", "PLACE_NAMING",
           "LABEL_KINDS", "nearest_named_place", "name_places", "room_of"]

#: What a label is given to: a category (its anchor is the cluster's center), a place
#: (one node of a map) or the room around a place (the connected places of its
#: category next to it, as the map is categorized at each moment).
LABEL_KINDS = ("cluster", "place", "room")

#: How a place no person named gets its name (:func:`name_places`): the text of the
#: nearest named place, between object vectors blended with their map neighbours'
#: (``context``, :func:`semmap.core.categorizers.blend_neighbours`), so that places
#: that saw no object are told apart by what was seen around them; a named place of
#: another category counts ``penalty`` farther, and names only places within ``reach``
#: of it (squared distance), so that one name does not spread over every category.
#: The values are those the naming experiment's tuning picked on the means over both of
#: its training conditions, Freiburg/Freiburg and Saarbrucken/Saarbrucken (``semmap
#: reproduce naming``, ``results.json["naming"]["tuning"]["shipped"]``; docs/naming.md,
#: "Which places to name"): the best share named right among the settings that name no
#: more places wrong than the paper's cluster rule.
PLACE_NAMING = {"penalty": 0.0, "context": 4.0, "reach": 0.1}

#: Characteristic objects of a cluster: at most this many, each with a center value (the
#: typical certainty of the object in places of that category) of at least MIN_VALUE.
MAX_OBJECTS = 5
MIN_VALUE = 0.05


@dataclass
class Label:
    """One person's statement. ``anchor`` is None only for a label read from an old
    model file whose cluster was already gone there (it names nothing).

    Examples
    --------
    >>> import numpy as np
    >>> label = Label(0, "kitchen", np.array([0.9, 0.0]), time=0.0, kind="place", environment="lab", node=3)
    >>> label.text, label.kind, label.node
    ('kitchen', 'place', 3)
    """

    index: int                 # the label's number, never reused within a model
    text: str
    anchor: np.ndarray | None  # object vector (float64)
    time: float                # unix seconds when it was given
    kind: str                  # one of LABEL_KINDS: "cluster", "place" or "room"
    environment: str | None = None
    node: int | None = None
    given_to: int | None = None  # the cluster id it named when it was given


def vote(clusters: Sequence[int], texts: Sequence[str]) -> dict[int, str]:
    """Name of each cluster from the labels naming it, given oldest first: the
    most frequent text; on a tie, the text given most recently.

    Examples
    --------
    Two labels say "kitchen", one says "pantry": the majority names cluster 4;
    on a tie the most recent text wins (cluster 7):

    >>> vote([4, 4, 4, 7, 7], ["kitchen", "pantry", "kitchen", "office", "study"])
    {4: 'kitchen', 7: 'study'}
    """
    counts: dict[int, dict[str, list[int]]] = {}
    for order, (c, text) in enumerate(zip(clusters, texts)):
        entry = counts.setdefault(int(c), {}).setdefault(text, [0, -1])
        entry[0] += 1
        entry[1] = order
    return {c: max(by_text, key=lambda t: tuple(by_text[t])) for c, by_text in counts.items()}


# -------------------------------------------------------------------- label text
#: Longest label text, in characters (after the surrounding spaces are stripped).
MAX_LABEL_LENGTH = 60

#: Unicode categories no label text may hold: control and format characters (terminal
#: escape sequences, NUL, bidirectional overrides), line and paragraph separators, and
#: surrogates, which are not text at all (no UTF-8 for them: a JSON "\ud800" or invalid
#: UTF-8 bytes on a command line arrive as such, and every page or file showing one fails).
_NOT_IN_LABELS = {"Cc": "control", "Cf": "format", "Zl": "line separator", "Zp": "paragraph separator",
                  "Cs": "lone surrogate"}


def label_text(value) -> str:
    """The text of a label by the one rule of every way a label enters (the page and its
    API, ``semmap label``, :meth:`SemanticMapper.label <semmap.SemanticMapper.label>` and
    ``label_place``, model files): a string, stripped of surrounding spaces, not empty,
    at most :data:`MAX_LABEL_LENGTH` characters, valid Unicode text (no lone surrogate,
    which is what invalid UTF-8 on a command line becomes) without control or format
    characters. Returns the stripped text; raises :class:`~semmap.InputError`, one line
    naming the problem, otherwise.

    Examples
    --------
    >>> label_text("  kitchen ")
    'kitchen'
    >>> label_text("Küche"), label_text("厨房")
    ('Küche', '厨房')
    >>> label_text("\\x1b[31mred")
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: label text: control character U+001B at position 0 is not allowed
    >>> label_text("x" * 500)
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: label text: at most 60 characters, got 500
    """
    if not isinstance(value, str):
        raise InputError(f"label text: expected a string, got {type(value).__name__}")
    text = value.strip()
    if not text:
        raise InputError("label text: empty; expected a non-empty name")
    if len(text) > MAX_LABEL_LENGTH:
        raise InputError(f"label text: at most {MAX_LABEL_LENGTH} characters, got {len(text)}")
    for k, ch in enumerate(text):
        kind = _NOT_IN_LABELS.get(unicodedata.category(ch))
        if kind == "lone surrogate":
            raise InputError(f"label text: not valid Unicode text (a lone surrogate U+{ord(ch):04X} at position "
                             f"{k}; on a command line: bytes that are not UTF-8)")
        if kind is not None:
            raise InputError(f"label text: {kind} character U+{ord(ch):04X} at position {k} is not allowed")
    return text


def _repaired(text: str) -> str:
    """A label text read from a file that an older semmap wrote without the rule, made to
    follow it and to keep what can be kept: each refused character written out as its
    escape (``\\ud800``, ``\\x1b``), a text too long cut with an ellipsis."""
    out = "".join(ch.encode("unicode_escape").decode("ascii") if unicodedata.category(ch) in _NOT_IN_LABELS
                  else ch for ch in text.strip()).strip()
    if len(out) > MAX_LABEL_LENGTH:
        out = out[:MAX_LABEL_LENGTH - 1].rstrip() + "\u2026"
    return out or "(empty label)"


def _warn_repaired(where: str, repaired: list[tuple[int, str, str]]) -> None:
    if repaired:
        shown = "; ".join(f"label {index}: {old[:40]!r}{'...' if len(old) > 40 else ''} is now {new!r}"
                          for index, old, new in repaired)
        warnings.warn(f"semmap: {where} holds label texts that break the label rule, written by an older "
                      f"semmap ({shown}); they are kept so, and saved so with the next save", RuntimeWarning,
                      stacklevel=3)


@dataclass
class LabelBook:
    """The labels of one model, oldest first. The vote needs the place model
    (``som``, an :class:`~semmap.core.place_clustering.OLARFDSSOM`) to know which
    cluster predicts each anchor now; the book itself never changes with learning.

    Examples
    --------
    >>> import numpy as np, semmap
    >>> som = semmap.OLARFDSSOM(a_t=0.9, lp=0.1, beta=0.1, maxcomp=100, e_b=0.1, e_n=0.01, s=0.05, c=0.1)
    >>> _ = som.partial_fit([[0.9, 0.0], [0.0, 0.9]])
    >>> book = LabelBook()
    >>> _ = book.add("kitchen", [0.9, 0.0], kind="place", given_to=0, environment="lab", node=0)
    >>> _ = book.add("office", [0.0, 0.9], kind="cluster", given_to=1)
    >>> book.names(som)
    {0: 'kitchen', 1: 'office'}
    """

    labels: list[Label] = field(default_factory=list)
    next_index: int = 0

    def add(self, text: str, anchor: np.ndarray, kind: str, given_to: int, environment=None,
            node=None) -> Label:
        label = Label(self.next_index, label_text(text), np.array(anchor, dtype=np.float64), time.time(),
                      kind, environment, None if node is None else int(node), int(given_to))
        self.labels.append(label)
        self.next_index += 1
        return label

    def remove(self, index) -> Label:
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
            raise InputError(f"label index: expected an integer, got {index!r}")
        for k, label in enumerate(self.labels):
            if label.index == int(index):
                return self.labels.pop(k)
        known = [lab.index for lab in self.labels]
        raise InputError(f"label {index!r}: no such label (labels: {known if known else 'none'})")

    # -- the vote ----------------------------------------------------------------
    def _named_clusters(self, som) -> list[int | None]:
        """The cluster predicting each label's anchor now (None: no anchor, or no model)."""
        rows = [k for k, lab in enumerate(self.labels) if lab.anchor is not None]
        out: list[int | None] = [None] * len(self.labels)
        if rows and som.n_clusters_:
            pred = som.predict(np.stack([self.labels[k].anchor for k in rows]))
            for k, c in zip(rows, pred.tolist()):
                out[k] = int(c)
        return out

    def ordered(self) -> list[int]:
        """Positions of the labels in :attr:`labels`, oldest first (time, then number).

        Examples
        --------
        >>> book = LabelBook()
        >>> _ = book.add("office", [0.1], kind="cluster", given_to=0)
        >>> _ = book.add("kitchen", [0.9], kind="cluster", given_to=1)
        >>> book.labels[0].time = book.labels[1].time + 1.0  # given later (a clock set back)
        >>> book.ordered()
        [1, 0]
        """
        return sorted(range(len(self.labels)), key=lambda k: (self.labels[k].time, self.labels[k].index))

    def names(self, som) -> dict[int, str]:
        """Current cluster id -> name."""
        named = self._named_clusters(som)
        order = [k for k in self.ordered() if named[k] is not None]
        return vote([named[k] for k in order], [self.labels[k].text for k in order])

    def records(self, som) -> list[dict]:
        """Every label as a plain dict, with the cluster it names now and its status:
        ``"names"`` (its text is that cluster's name), ``"outvoted"``, or
        ``"unanchored"`` (read from an old file whose cluster was gone; names nothing)."""
        named = self._named_clusters(som)
        order = [k for k in self.ordered() if named[k] is not None]
        names = vote([named[k] for k in order], [self.labels[k].text for k in order])
        out = []
        for lab, cluster in zip(self.labels, named):
            if cluster is None:
                status = "unanchored"
            else:
                status = "names" if names.get(cluster) == lab.text else "outvoted"
            out.append({"index": lab.index, "text": lab.text, "kind": lab.kind,
                        "environment": lab.environment, "node": lab.node, "time": lab.time,
                        "cluster": cluster, "status": status, "given_to": lab.given_to})
        return out

    # -- persistence ---------------------------------------------------------------
    def to_file(self, n_objects: int | None) -> tuple[list[dict], dict[str, np.ndarray]]:
        """(meta records, arrays) for a model file; anchors are one float64 row per
        label (NaN for an unanchored one)."""
        dim = n_objects or 0
        anchors = np.full((len(self.labels), dim), np.nan)
        records = []
        for k, lab in enumerate(self.labels):
            if lab.anchor is not None:
                anchors[k] = lab.anchor
            records.append({"index": lab.index, "text": lab.text, "time": lab.time, "kind": lab.kind,
                            "environment": lab.environment, "node": lab.node, "given_to": lab.given_to,
                            "anchored": lab.anchor is not None})
        return records, {"labels/anchors": anchors}

    @classmethod
    def from_file(cls, path, records, next_index, arrays: dict, n_objects: int | None) -> "LabelBook":
        """The book saved by :meth:`to_file`; raises ModelFileError if it is inconsistent."""
        def bad(why):
            return ModelFileError(f"model file {path}: inconsistent content (labels: {why})")

        if not isinstance(records, list) or isinstance(next_index, bool) or not isinstance(next_index, int):
            raise bad("label_records must be a list and next_label_index an integer")
        anchors = arrays.get("labels/anchors")
        if anchors is None or anchors.dtype != np.float64 or anchors.ndim != 2 or anchors.shape[0] != len(records):
            raise bad("anchors missing or of the wrong shape")
        if records and anchors.shape[1] != (n_objects or 0):
            raise bad(f"anchors of dimension {anchors.shape[1]}, the model has {n_objects}")
        book = cls(next_index=next_index)
        seen = set()
        repaired = []
        for k, r in enumerate(records):
            try:
                index, text, when, kind = r["index"], r["text"], float(r["time"]), r["kind"]
                env, node, given_to, anchored = r["environment"], r["node"], r["given_to"], r["anchored"]
            except (KeyError, TypeError, ValueError):
                raise bad(f"record {k} is malformed") from None
            if (isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < next_index
                    or index in seen or not isinstance(text, str) or not text.strip()
                    or kind not in LABEL_KINDS or not math.isfinite(when)
                    or (kind != "cluster") != isinstance(env, str) or (node is not None and not isinstance(node, int))
                    or (given_to is not None and not isinstance(given_to, int)) or not isinstance(anchored, bool)):
                raise bad(f"record {k} is malformed")
            row = anchors[k]
            if anchored and not np.all(np.isfinite(row)):
                raise bad(f"record {k}: anchor is not finite")
            seen.add(index)
            if _repaired(text) != text.strip():
                repaired.append((index, text, _repaired(text)))
            book.labels.append(Label(index, _repaired(text), row.copy() if anchored else None, when, kind, env, node,
                                     given_to))
        _warn_repaired(f"model file {path}", repaired)
        return book

    @classmethod
    def from_old_labels(cls, labels: dict[int, str], som, when: float) -> "LabelBook":
        """Labels of a file written before labels had anchors (``{cluster id: text}``):
        each becomes a label anchored at that cluster's center in the file, given at
        ``when`` (the file's modification time, the latest it can have been given).
        A cluster that is not in the file any more (an older semmap lost it) leaves an
        unanchored label: listed, naming nothing, until the person removes it."""
        book = cls()
        ids = som.cluster_ids_.tolist() if som.n_clusters_ else []
        centers = som.centers_ if som.n_clusters_ else None
        repaired = []
        for cid, text in sorted(labels.items()):
            anchor = centers[ids.index(cid)].copy() if cid in ids else None
            if _repaired(text) != text.strip():
                repaired.append((book.next_index, text, _repaired(text)))
            book.labels.append(Label(book.next_index, _repaired(text), anchor, when, "cluster", None, None, cid))
            book.next_index += 1
        _warn_repaired("a model file of the format before anchored labels", repaired)
        return book


# -------------------------------------------------------------------------- places
def nearest_named_place(D: np.ndarray, categories: np.ndarray, label_categories: np.ndarray,
                        penalty: float) -> np.ndarray:
    """For every place (row of the distances ``D`` to the labelled places), the
    labelled place nearest to it, one whose category differs from the place's
    counting ``penalty`` farther; ties go to the latest label, as in the names'
    majority rule.

    Examples
    --------
    Place 0 (category 7) is nearer to label 1 (category 8), but label 0 shares its category:

    >>> D = np.array([[0.5, 0.2], [0.0, 0.0]])
    >>> nearest_named_place(D, np.array([7, 8]), np.array([7, 8]), penalty=0.5).tolist()
    [0, 1]
    """
    D = np.asarray(D, dtype=np.float64) + penalty * (np.asarray(label_categories)[None, :]
                                                     != np.asarray(categories)[:, None])
    return D.shape[1] - 1 - np.argmin(D[:, ::-1], axis=1)


def name_places(vectors: np.ndarray, label_vectors: np.ndarray, label_texts: Sequence[str], *,
                categories=None, label_categories=None, penalty: float = 0.0,
                reach: float = math.inf) -> list[str | None]:
    """The name of every place (row of ``vectors``) by :data:`PLACE_NAMING`'s rule: the
    text of the nearest named place (rows of ``label_vectors``, oldest first; squared
    Euclidean distance); ties go to the latest label. Where the categories are given, a
    named place of another category counts ``penalty`` farther and names only places
    within ``reach`` of it; a place left without a named place is None. The one rule of
    semmap's place names, used by :meth:`semmap.SemanticMapper.place_names` and measured
    by the naming experiment.

    Examples
    --------
    >>> X = np.array([[0.9, 0.0], [0.1, 0.8], [0.0, 0.0]])
    >>> name_places(X, np.array([[1.0, 0.0], [0.0, 1.0]]), ["kitchen", "office"])
    ['kitchen', 'office', 'office']
    >>> name_places(X, np.array([[1.0, 0.0]]), ["kitchen"], categories=np.array([0, 1, 1]),
    ...             label_categories=np.array([0]), reach=0.5)  # one name does not spread everywhere
    ['kitchen', None, None]
    """
    X = np.asarray(vectors, dtype=np.float64)
    A = np.asarray(label_vectors, dtype=np.float64).reshape(-1, X.shape[1] if X.ndim == 2 else 0)
    if X.shape[0] == 0 or A.shape[0] == 0:
        return [None] * X.shape[0]
    D = ((X[:, None, :] - A[None, :, :]) ** 2).sum(axis=-1)
    if categories is None or label_categories is None:
        chosen = D.shape[1] - 1 - np.argmin(D[:, ::-1], axis=1)
        return [label_texts[k] for k in chosen.tolist()]
    other = np.asarray(label_categories)[None, :] != np.asarray(categories)[:, None]
    D = np.where(other & (D > reach), np.inf, D + penalty * other)
    chosen = D.shape[1] - 1 - np.argmin(D[:, ::-1], axis=1)
    reached = np.isfinite(D[np.arange(D.shape[0]), chosen])
    return [label_texts[k] if ok else None for k, ok in zip(chosen.tolist(), reached.tolist())]


def room_of(node: int, categories: np.ndarray, edges: np.ndarray) -> list[int]:
    """The room around ``node``: the places connected to it over the map's edges
    through places of its own category (it included), in node order.

    Examples
    --------
    Nodes 0-1-2-3-4 in a row, categories 5 5 6 5 5: the room of node 0 stops at node 2:

    >>> room_of(0, np.array([5, 5, 6, 5, 5]), np.array([[0, 1], [1, 2], [2, 3], [3, 4]]))
    [0, 1]
    """
    categories = np.asarray(categories)
    own = categories[node]
    neighbours: dict[int, list[int]] = {}
    for a, b in np.asarray(edges, dtype=np.int64).reshape(-1, 2).tolist():
        if categories[a] == own and categories[b] == own:
            neighbours.setdefault(a, []).append(b)
            neighbours.setdefault(b, []).append(a)
    seen, todo = {int(node)}, [int(node)]
    while todo:
        for other in neighbours.get(todo.pop(), ()):
            if other not in seen:
                seen.add(other)
                todo.append(other)
    return sorted(seen)


# ------------------------------------------------------------------------ clusters
def characteristic_objects(center: np.ndarray, object_names: Sequence[str] | None,
                           top: int = MAX_OBJECTS) -> list[list]:
    """The objects that characterize a cluster: those with the largest center values
    (the typical certainty of the object in places of that category), at least
    ``MIN_VALUE``; ``[[object name, center value], ...]``, largest first. (The objects
    a category lacks are as relevant to OLARFDSSOM as those it has, so relevance
    alone does not tell them apart; the center value does.)

    Examples
    --------
    >>> characteristic_objects(np.array([0.9, 0.02, 0.4]), ["sink", "bed", "tv"])
    [['sink', 0.9], ['tv', 0.4]]
    """
    names = list(object_names) if object_names is not None else [f"object {i}" for i in range(center.shape[0])]
    keep = [i for i in range(center.shape[0]) if center[i] >= MIN_VALUE]
    keep.sort(key=lambda i: (-center[i], i))
    return [[names[i], float(center[i])] for i in keep[:top]]


# ------------------------------------------------------------------------- queries
def weighted_graph(centers: np.ndarray, edges: np.ndarray):
    """The map's graph for queries: node ``j`` at ``centers[j]`` (attribute ``pos``),
    the map's edges weighted (``weight``) by the distance between the two centers.

    Examples
    --------
    >>> import numpy as np
    >>> g = weighted_graph(np.array([[0.0, 0.0], [3.0, 4.0]]), np.array([[0, 1]]))
    >>> g.nodes[1]["pos"], g.edges[0, 1]["weight"]
    ((3.0, 4.0), 5.0)
    """
    import networkx as nx

    g = nx.Graph()
    g.add_nodes_from((j, {"pos": (float(x), float(y))}) for j, (x, y) in enumerate(centers))
    for a, b in np.asarray(edges, dtype=np.int64).reshape(-1, 2).tolist():
        g.add_edge(a, b, weight=float(math.dist(centers[a], centers[b])))
    return g


def shortest_to(graph, start: int, targets: Iterable[int], describe: str) -> tuple[list[int], float]:
    """The shortest path from ``start`` to the nearest of ``targets`` over the weighted
    graph: (nodes from start to that target, length). ``describe`` names the targets
    in the error raised when none is reachable.

    Examples
    --------
    >>> import numpy as np
    >>> g = weighted_graph(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [9.0, 9.0]]), np.array([[0, 1], [1, 2]]))
    >>> shortest_to(g, 0, [2], "a kitchen")
    ([0, 1, 2], 2.0)
    >>> shortest_to(g, 0, [3], "a kitchen")
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: no place a kitchen is reachable from node 0: node 3 is in a part of the map that no edge joins to it
    """
    import networkx as nx

    targets = sorted(set(int(t) for t in targets))
    if not targets:
        raise InputError(f"no place is {describe}")
    try:
        length, path = nx.multi_source_dijkstra(graph, targets, target=start, weight="weight")
    except nx.NetworkXNoPath:
        shown = ", ".join(map(str, targets[:10])) + (", ..." if len(targets) > 10 else "")
        where = f"node {shown} is" if len(targets) == 1 else f"nodes {shown} are"
        raise InputError(f"no place {describe} is reachable from node {start}: {where} in a part of "
                         "the map that no edge joins to it") from None
    return [int(j) for j in reversed(path)], float(length)

"""The on-line semantic mapping pipeline (docs/method.md, section 1): SEMMAP feeding OLARFDSSOM.

One :class:`~semmap.core.place_clustering.OLARFDSSOM` (the place model) is shared by
every environment; each environment (building) has its own
:class:`~semmap.core.topological_map.TopologicalMap`. Every transition of the current
map hands the object vector of the place just left to the place model's
training, so the model keeps learning, building after building, without
forgetting; the category of any node of any map can be asked for at any time.
"""
from __future__ import annotations

import contextlib
import copy
import os
import time
import warnings
from pathlib import Path

import numpy as np

from ..exceptions import InputError, ModelFileError, ModelLockedError, NotFittedError, StaleModelError
from ..kernels.jit import njit
from .categorizers import blend_neighbours, categorizer_from_json, categorizer_to_json, get_categorizer, map_vote
from .config import CONFIGS, Config, get_config
from .locking import Lockable
from .palette import assign_colors
from .naming import (PLACE_NAMING, LabelBook, characteristic_objects, name_places, room_of, shortest_to,
                     weighted_graph)
from .questions import choose_places, question_reason
from .persistence import holds_lock, model_lock, read_archive, saved_checksum, write_archive
from .place_clustering import I_NODES, OLARFDSSOM, Q_NMAX, som_learn_step
from .snapshot import CategorySummary, MapSnapshot, Place
from .topological_map import TopologicalMap, has_room, semmap_step
from .validation import as_certainties, as_certainty_matrix, as_position, as_positions

__all__ = ["SemanticMapper", "observe_run"]


@njit
def observe_run(P, R, start, sem_arrays, sem_prm, som_arrays, som_prm, emit, max_transitions,
                alpha, previous, has_previous, blended):
    """Stream samples ``start..`` of (P, R) through SEMMAP, training OLARFDSSOM on
    every emitted vector (docs/method.md, section 1); stops early when either needs more room or after
    ``max_transitions`` transitions (so that an auto-save can run). Returns
    (index of the first sample not processed, transitions); ``emit`` is scratch.

    With path context (the ``mapcontext`` categorizer, :mod:`semmap.core.categorizers`;
    ``previous`` not empty), OLARFDSSOM learns ``(o + alpha * previous) / (1 + alpha)``
    instead of the emitted ``o``: ``previous`` / ``has_previous[0]`` carry the last
    emitted vector of the environment from call to call, and ``blended`` is scratch.
    Without it, ``previous`` has no entries and the emitted vector is learned as it is.

    Examples
    --------
    What :meth:`SemanticMapper.observe_many` runs, over the arrays of the current
    map and of the place model:

    >>> import numpy as np
    >>> sm = SemanticMapper("A")
    >>> sm.new_environment("lab")
    'lab'
    >>> sm.observe([0.0, 0.0], [1.0, 0.0])  # the first node; allocates the arrays
    0
    >>> m, som = sm.maps_["lab"], sm.model_
    >>> P, R = np.array([[2.0, 0.0], [4.0, 0.0]]), np.array([[0.0, 1.0], [0.0, 1.0]])
    >>> no_context = np.empty(0), np.zeros(1, dtype=np.int64), np.empty(0)
    >>> observe_run(P, R, 0, *m.kernel_state(), *som.kernel_state(), np.empty(2), 10, 0.0, *no_context)
    (2, 2)
    >>> m.n_nodes, som.n_clusters_
    (3, 2)
    """
    som_capacity = som_arrays[0].shape[0]
    som_state = som_arrays[6]
    transitions = 0
    for t in range(start, P.shape[0]):
        if not has_room(sem_arrays, sem_prm) or (
            som_state[I_NODES] >= som_capacity and som_capacity < som_prm[Q_NMAX]
        ):
            return t, transitions
        if semmap_step(P[t], R[t], sem_arrays, sem_prm, emit) == 1:
            learned = emit
            if previous.shape[0] > 0:  # path context
                if has_previous[0] == 1:
                    for i in range(emit.shape[0]):
                        blended[i] = (emit[i] + alpha * previous[i]) / (1.0 + alpha)
                else:
                    for i in range(emit.shape[0]):
                        blended[i] = emit[i]
                for i in range(emit.shape[0]):
                    previous[i] = emit[i]
                has_previous[0] = 1
                learned = blended
            som_learn_step(learned, som_arrays, som_prm)
            transitions += 1
            if transitions >= max_transitions:
                return t + 1, transitions
    return P.shape[0], transitions


# the path context of observe_run when there is none
_NO_VECTOR = np.empty(0)
_NO_FLAG = np.zeros(1, dtype=np.int64)

#: Samples per compiled call when auto-saving every T seconds (time is checked between calls).
_TIMED_CHUNK = 4096
#: Seconds a save waits for another holder of the model file's lock (a short command) to finish.
SAVE_WAIT = 1.0
#: Largest object dimension a model file may give (a recognizer's classes: ImageNet has 1000).
#: Loading allocates room for it before any array is read, so a file must not choose it freely.
MAX_FILE_OBJECTS = 65536
#: The keys of a saved configuration: parameters, never a name or a path to read.
_SAVED_CONFIG_KEYS = {"name", "semmap", "olarfdssom"}


class SemanticMapper(Lockable):
    """Incremental semantic mapper: topological maps + on-line place categories.

    Parameters
    ----------
    config : str, mapping, Config or path
        ``"A"`` or ``"B"`` (docs/method.md, section 6), a parameter mapping, or a JSON file.
    object_names : sequence of str, optional
        Names of the n objects of the recognizer (for reports and checks).
    autosave : path, optional
        Save the model there every ``autosave_every`` transitions and/or every
        ``autosave_seconds`` seconds (checked when a transition happens).
    categorizer : str or MapContext, default "olarfdssom"
        How places are categorized: ``"olarfdssom"``, the paper's method, or
        ``"mapcontext"``, OLARFDSSOM with the topological map's context, or a
        :class:`~semmap.core.categorizers.MapContext` with other parameters
        (:mod:`semmap.core.categorizers`, docs/categorizer.md).
    autosave_every : int, optional
        Transitions between auto-saves. A transition is the robot moving on to
        another node (one vector handed to the place model), not a sample: a
        robot standing in one place makes none.
    autosave_seconds : float, optional
        Seconds between auto-saves, checked at transitions.

    Attributes
    ----------
    model_ : OLARFDSSOM, the shared place model
    maps_ : dict of str -> TopologicalMap, one map per environment, in creation order
    environment_ : str, the environment being observed
    category_colors_ : dict of int -> str, the colour chosen for each category (see :meth:`category_colors`)
    label_book_ : the labels people gave (see :meth:`labels`; :mod:`semmap.core.naming`)
    config_ : Config
    n_transitions_ : int, vectors handed to the place model so far

    Examples
    --------
    >>> sm = SemanticMapper("A")
    >>> sm.new_environment("lab")
    'lab'
    >>> for x in range(5):
    ...     node = sm.observe([2.0 * x, 0.0], [0.9, 0.0, 0.0] if x < 3 else [0.0, 0.0, 0.8])
    >>> sm.maps_["lab"].n_nodes, sm.n_transitions_
    (5, 4)
    >>> sm.categories("lab").tolist()
    [0, 0, 0, 1, 1]
    >>> sm.label(1, "kitchen")["cluster"]
    1
    >>> sm.name_of(sm.category_of("lab", 4)), sm.name_at("lab", 3)
    ('kitchen', 'kitchen')
    >>> sm.path("lab", 0, "kitchen")  # node 2, beside the kitchen, is called so too (PLACE_NAMING)
    ([0, 1, 2], 4.0)
    """

    def __init__(self, config="A", object_names=None, autosave=None, autosave_every=None,
                 autosave_seconds=None, categorizer="olarfdssom"):
        self.config = config
        self.object_names = object_names
        self.autosave = autosave
        self.autosave_every = autosave_every
        self.autosave_seconds = autosave_seconds
        self.categorizer = categorizer

    # -- state -------------------------------------------------------------------
    def _ensure_state(self) -> None:
        if "config_" in self.__dict__:
            return
        with self.lock():
            if "config_" in self.__dict__:
                return
            cfg = get_config(self.config)
            if self.object_names is not None:
                names = [str(n) for n in self.object_names]
                if not names or len(set(names)) != len(names):
                    raise InputError("object_names: expected distinct names, at least one")
            for key, val in (("autosave_every", self.autosave_every), ("autosave_seconds", self.autosave_seconds)):
                if val is not None and (isinstance(val, bool) or not isinstance(val, (int, float)) or val <= 0):
                    raise InputError(f"{key}: expected a positive number, got {val!r}")
            self.context_ = get_categorizer(self.categorizer)
            # path context (mapcontext): per environment, the last emitted vector and whether there is one
            self._path_previous: dict[str, tuple[np.ndarray, np.ndarray]] = {}
            self.model_ = OLARFDSSOM.from_config(cfg.olarfdssom)
            self.maps_: dict[str, TopologicalMap] = {}
            self.environment_: str | None = None
            self.label_book_ = LabelBook()
            self.category_colors_: dict[int, str] = {}  # chosen once per category (semmap.core.palette)
            self._recordings: dict[str, dict] = {}  # environment -> its positions' frame and time span
            self._bases: dict[str, str] = {}  # model file -> checksum of the save this mapper last read or wrote
            self.n_transitions_ = 0
            self.autosave_error_: Exception | None = None
            self._last_autosave = (0, time.monotonic())
            self.config_: Config = cfg  # last: its presence means the state is complete

    def _new_map(self) -> TopologicalMap:
        return TopologicalMap(**self.config_.semmap)

    @property
    def n_objects(self) -> int | None:
        """Dimension of the object vectors (fixed by the first observation)."""
        self._ensure_state()
        if self.object_names is not None:
            return len(self.object_names)
        with self.lock():
            return self.model_.n_features_in_ or next(
                (m.n_objects for m in self.maps_.values() if m.n_objects is not None), None)

    def new_environment(self, name: str | None = None) -> str:
        """Start a fresh map (a new building); the place model carries over."""
        with self.lock():
            self._ensure_state()
            if name is None:
                k = len(self.maps_)
                while f"env{k}" in self.maps_:
                    k += 1
                name = f"env{k}"
            if not isinstance(name, str) or not name:
                raise InputError(f"environment name: expected a non-empty string, got {name!r}")
            if not _is_text(name):  # a page, a file or a terminal could not show it
                raise InputError(f"environment name {name!r}: not valid Unicode text (a lone surrogate; on a "
                                 "command line or in a file name: bytes that are not UTF-8)")
            if name in self.maps_:
                raise InputError(f"environment {name!r} exists already")
            self.maps_[name] = self._new_map()
            self.environment_ = name
            return name

    def set_recording(self, environment: str, *, frame: str | None = None, first_ns: int | None = None,
                      last_ns: int | None = None) -> dict:
        """Say where the positions of ``environment`` come from: their coordinate frame
        (``map``, ``odom``) and the first and last stamp (integer nanoseconds) of the
        recording mapped there; a later tour keeps the first stamp and moves the last.
        Saved with the model; what :meth:`recording` answers.

        Examples
        --------
        >>> sm = SemanticMapper("A")
        >>> _ = sm.new_environment("floor-1")
        >>> sm.set_recording("floor-1", frame="odom", first_ns=1_700_000_000 * 10 ** 9, last_ns=1_700_000_060 * 10 ** 9)
        {'frame': 'odom', 'first_ns': 1700000000000000000, 'last_ns': 1700000060000000000}
        """
        with self.lock():
            self._map(environment)
            if frame is not None and (not isinstance(frame, str) or not frame):
                raise InputError(f"frame: expected a frame name, got {frame!r}")
            for name, value in (("first_ns", first_ns), ("last_ns", last_ns)):
                if value is not None and (isinstance(value, bool) or not isinstance(value, (int, np.integer))):
                    raise InputError(f"{name}: expected integer nanoseconds, got {value!r}")
            info = self.recording(environment)
            if frame is not None:
                info["frame"] = frame
            if first_ns is not None and info["first_ns"] is None:
                info["first_ns"] = int(first_ns)
            if last_ns is not None:
                info["last_ns"] = int(last_ns)
            self._recordings[environment] = info
            return dict(info)

    def recording(self, environment: str | None = None) -> dict:
        """The frame and time span of the recording mapped in ``environment`` (default:
        the current one): ``{"frame", "first_ns", "last_ns"}``, each None when unknown
        (models saved before semmap kept them, inputs without a frame or stamps).

        Examples
        --------
        >>> sm = SemanticMapper("A")
        >>> _ = sm.new_environment("lab")
        >>> sm.recording("lab")
        {'frame': None, 'first_ns': None, 'last_ns': None}
        """
        with self.lock():
            self._ensure_state()
            env = environment if environment is not None else self.environment_
            self._map(env)
            return dict(self._recordings.get(env, {"frame": None, "first_ns": None, "last_ns": None}))

    def switch_environment(self, name: str) -> None:
        """Continue observing in an existing environment."""
        if not isinstance(name, str):
            raise InputError(f"environment name: expected a string, got {name!r}")
        with self.lock():
            self._map(name)
            self.environment_ = name

    def _map(self, env: str | None) -> TopologicalMap:
        self._ensure_state()
        if env is None:
            env = self.environment_
            if env is None:
                raise InputError("no environment yet: call new_environment() or observe() first")
        try:
            return self.maps_[env]
        except (KeyError, TypeError):
            raise InputError(f"unknown environment {env!r}; known: {list(self.maps_)}") from None

    def _current_map(self) -> TopologicalMap:
        if self.environment_ is None:
            self.new_environment("default")
        return self.maps_[self.environment_]

    def _models_for(self, n: int) -> tuple[TopologicalMap, OLARFDSSOM]:
        """The current map and the place model, for n-dimensional objects (checked
        against the dimension fixed by the first observation)."""
        want = self.n_objects
        if want is not None and n != want:
            raise InputError(f"objects: expected dimension {want}, got {n}")
        return self._current_map(), self.model_

    @staticmethod
    def _make_room(m: TopologicalMap, som: OLARFDSSOM, n: int) -> None:
        """Allocate or grow both models for one more step; the caller holds both
        models' locks, so no reader ever sees a half-made state."""
        m.make_room(n)
        som.make_room(n)

    # -- learning ------------------------------------------------------------------
    def observe(self, position, objects) -> int:
        """Feed one sample (position, object certainties) of the current
        environment; returns the node the robot is at now (an index into the
        environment's map), unlike :meth:`observe_many`, which returns a count."""
        with self.lock():
            self._ensure_state()
            p = as_position(position)
            r = as_certainties(objects)
            m, som = self._models_for(r.shape[0])
            emit = np.empty(r.shape[0])
            with som.lock(), m.lock():
                self._make_room(m, som, r.shape[0])
                if semmap_step(p, r, *m.kernel_state(), emit) == 1:
                    som_learn_step(self._with_context(emit), *som.kernel_state())
                    self.n_transitions_ += 1
                    self._maybe_autosave()
            return m.current_node_

    def observe_many(self, positions, objects) -> int:
        """Feed samples in order (same result as ``observe`` on each, one compiled
        loop); returns the number of transitions they made (moves from one node to
        another, each training the place model once), not a node: ask
        ``maps_[environment_].current_node_`` for where the robot is."""
        with self.lock():
            self._ensure_state()
            P = as_positions(positions)
            R = as_certainty_matrix(objects)
            if P.shape[0] != R.shape[0]:
                raise InputError(f"positions and objects: {P.shape[0]} positions but {R.shape[0]} object rows")
            m, som = self._models_for(R.shape[1])
            t = 0
            total = 0
            scratch = np.empty(R.shape[1])
            with som.lock(), m.lock():
                while t < P.shape[0]:
                    self._make_room(m, som, R.shape[1])
                    limit, end = 2 ** 62, P.shape[0]
                    if self.autosave is not None:  # stop where a save falls due
                        if self.autosave_every is not None:
                            limit = max(1, self.autosave_every - (self.n_transitions_ - self._last_autosave[0]))
                        elif self.autosave_seconds is None:
                            limit = 1
                        if self.autosave_seconds is not None:
                            end = min(end, t + _TIMED_CHUNK)
                    if self.context_ is None:
                        alpha, previous, has_previous, blended = 0.0, _NO_VECTOR, _NO_FLAG, _NO_VECTOR
                    else:
                        alpha = float(self.context_.alpha)
                        previous, has_previous = self._previous_of(self.environment_, R.shape[1])
                        blended = np.empty(R.shape[1])
                    t, k = observe_run(P[:end], R[:end], t, *m.kernel_state(), *som.kernel_state(), scratch, limit,
                                       alpha, previous, has_previous, blended)
                    total += k
                    self.n_transitions_ += k
                    if k:
                        self._maybe_autosave()
            return total

    def _previous_of(self, env: str, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The path context of ``env``: its last emitted vector and a has-one flag."""
        if env not in self._path_previous:
            self._path_previous[env] = (np.zeros(n), np.zeros(1, dtype=np.int64))
        return self._path_previous[env]

    def _with_context(self, emit: np.ndarray) -> np.ndarray:
        """The vector OLARFDSSOM learns for the emitted ``emit`` (mapcontext: blended
        with the previous one of this environment, as in observe_run)."""
        if self.context_ is None:
            return emit
        previous, has_previous = self._previous_of(self.environment_, emit.shape[0])
        alpha = float(self.context_.alpha)
        out = (emit + alpha * previous) / (1.0 + alpha) if has_previous[0] == 1 else emit.copy()
        previous[:] = emit
        has_previous[0] = 1
        return out

    def _maybe_autosave(self) -> None:
        if self.autosave is None:
            return
        last_count, last_time = self._last_autosave
        due = (self.autosave_every is not None and self.n_transitions_ - last_count >= self.autosave_every) or (
            self.autosave_seconds is not None and time.monotonic() - last_time >= self.autosave_seconds)
        if self.autosave_every is None and self.autosave_seconds is None:
            due = True
        if due:
            try:
                self.save(self.autosave)
            except (OSError, ModelLockedError) as exc:
                # the sample is learned; failing here would make a retry learn it twice.
                # The save stays due and is tried again at the next transition.
                self.autosave_error_ = exc
                warnings.warn(f"semmap: auto-save to {self.autosave} failed: {exc}", RuntimeWarning,
                              stacklevel=3)
            else:
                self.autosave_error_ = None

    # -- querying --------------------------------------------------------------------
    def categories(self, env: str | None = None) -> np.ndarray:
        """Cluster id of every node of ``env`` (default: the current one), in node order."""
        with self.lock():
            m = self._map(env)
            if self.model_.n_clusters_ == 0:
                raise NotFittedError("no place categories learned yet (no transition so far)")
            objects = m.objects_
            if objects.shape[0] == 0:
                return np.zeros(0, dtype=np.int64)
            return self._categorize(m)

    def _categorize(self, m: TopologicalMap) -> np.ndarray:
        """The category of every node of map ``m`` (the caller holds the lock; the
        model has clusters): its cluster, and with mapcontext the map's vote."""
        found = self.model_.predict(m.objects_)
        if self.context_ is not None and self.context_.self_weight is not None:
            found = map_vote(found, m.objects_, m.edges_, self.context_)
        return found

    def category_of(self, env: str | None, node: int) -> int:
        """Cluster id of one node of ``env``."""
        with self.lock():
            m = self._map(env)
            if isinstance(node, bool) or not isinstance(node, (int, np.integer)) or not 0 <= node < m.n_nodes:
                raise InputError(f"node {node!r}: environment {env or self.environment_!r} has nodes 0..{m.n_nodes - 1}")
            if self.model_.n_clusters_ == 0:
                raise NotFittedError("no place categories learned yet (no transition so far)")
            if self.context_ is not None and self.context_.self_weight is not None:
                return int(self.categories(env)[int(node)])  # the vote needs the node's neighbours
            return self.model_.predict_one(m.object_vector(int(node)))

    # -- names ------------------------------------------------------------------------
    # A label is kept as (anchor, text, time); the cluster it names is the one that
    # predicts its anchor now, and a cluster's name is the vote of the labels naming
    # it (semmap.core.naming). No cluster id is stored, so no further learning can lose it.
    def _cluster_index(self, cluster_id) -> int:
        """Row of a current cluster id in the place model; InputError otherwise."""
        ids = self.model_.cluster_ids_.tolist() if self.model_.n_clusters_ else []
        if isinstance(cluster_id, bool) or not isinstance(cluster_id, (int, np.integer)) or int(cluster_id) not in ids:
            raise InputError(f"cluster {cluster_id!r}: not a current cluster id ({sorted(ids)})")
        return ids.index(int(cluster_id))

    def _record(self, index: int) -> dict:
        return next(r for r in self.label_book_.records(self.model_) if r["index"] == index)

    def label(self, cluster_id: int, text: str) -> dict:
        """Name a cluster: a label anchored at the cluster's center now (saved with
        the model). Returns the label as :meth:`labels` lists it."""
        with self.lock():
            self._ensure_state()
            row = self._cluster_index(cluster_id)
            lab = self.label_book_.add(text, self.model_.centers_[row], "cluster", int(cluster_id))
            return self._record(lab.index)

    def label_place(self, environment: str, node: int, text: str) -> dict:
        """"This place is a kitchen": a label anchored at the object vector of
        ``node`` of ``environment`` now. Returns the label as :meth:`labels` lists it."""
        return self._label_node("place", environment, node, text, "label a place")

    def label_room(self, environment: str, node: int, text: str) -> dict:
        """"This room is the kitchen": a label given to ``node`` of ``environment`` that
        names the room around it, the places connected to it through places of its
        category (:func:`semmap.core.naming.room_of`, as the map is categorized at each
        moment). A place label on one of those places still names that place. Returns
        the label as :meth:`labels` lists it."""
        return self._label_node("room", environment, node, text, "name a room")

    def _label_node(self, kind: str, environment: str, node: int, text: str, doing: str) -> dict:
        """A ``kind`` label ("place" or "room") anchored at the object vector of ``node`` now."""
        with self.lock():
            m = self._map(environment)
            node = self._node(environment, m, node)
            if self.model_.n_clusters_ == 0:
                raise NotFittedError(f"no place categories learned yet: {doing} once the robot has left it")
            anchor = m.object_vector(node)
            lab = self.label_book_.add(text, anchor, kind, self.model_.predict_one(anchor),
                                       environment=environment, node=node)
            return self._record(lab.index)

    def unlabel(self, index: int) -> dict:
        """Remove the label number ``index`` (see :meth:`labels`); returns it as it was listed."""
        with self.lock():
            self._ensure_state()
            record = next((r for r in self.label_book_.records(self.model_) if r["index"] == index
                           and not isinstance(index, bool)), None)
            self.label_book_.remove(index)
            return record

    def labels(self) -> list[dict]:
        """Every label, oldest first: ``index`` (its number, never reused), ``text``,
        ``kind`` (``"cluster"``, ``"place"`` or ``"room"``), ``environment`` and ``node``
        (of a place or room label), ``time`` (unix s), ``cluster`` (the category its
        anchor falls in now), ``status`` (``"names"``: its text is that category's own
        name; ``"outvoted"``: the category carries another name; a place or room label
        names its place or room either way), and ``given_to`` (the cluster it fell in
        when given; a cluster id not in ``clusters()`` any more means that cluster is gone).
        A label read from an old file whose cluster was already gone there has
        ``cluster`` None and status ``"unanchored"``."""
        with self.lock():
            self._ensure_state()
            return self.label_book_.records(self.model_)

    def category_colors(self) -> dict[int, str]:
        """The colour of every current place category (``#rrggbb``), chosen once per
        category and saved with the model (:func:`semmap.core.palette.assign_colors`):
        the same on the page, in the figures and in the viewers, whatever is named.

        Examples
        --------
        >>> sm = SemanticMapper("A")
        >>> sm.new_environment("lab")
        'lab'
        >>> sm.observe_many([[2.0 * x, 0.0] for x in range(5)], [[0.9, 0.0, 0.0]] * 3 + [[0.0, 0.0, 0.8]] * 2)
        4
        >>> colors = sm.category_colors()
        >>> _ = sm.label(1, "kitchen")
        >>> sm.category_colors() == colors
        True
        """
        with self.lock():
            self._ensure_state()
            ids = self.model_.cluster_ids_.tolist() if self.model_.n_clusters_ else []
            self.category_colors_ = assign_colors(self.category_colors_, ids)
            return dict(self.category_colors_)

    def names(self) -> dict[int, str]:
        """Current cluster id -> name: the text of most of the labels naming it (ties:
        the most recent)."""
        with self.lock():
            self._ensure_state()
            return self.label_book_.names(self.model_)

    @property
    def labels_(self) -> dict[int, str]:
        """The categories' names, as :meth:`names` gives them: kept for code written for
        semmap 0.1 (new code: :meth:`names` for the categories, :meth:`place_names` for
        the places; ``labels_`` elsewhere in the library means cluster ids, as in scikit-learn)."""
        return self.names()

    def name_of(self, cluster_id: int) -> str | None:
        """The name of a cluster now, or None."""
        if isinstance(cluster_id, bool) or not isinstance(cluster_id, (int, np.integer)):
            raise InputError(f"cluster id: expected an integer, got {cluster_id!r}")
        return self.names().get(int(cluster_id))

    def name_at(self, environment: str, node: int) -> str | None:
        """What ``node`` of ``environment`` is called now (:meth:`place_names`), or None."""
        with self.lock():
            m = self._map(environment)
            return self._place_names(environment)[self._node(environment, m, node)]

    def place_names(self, environment: str | None = None) -> list[str | None]:
        """What every node of ``environment`` (default: the current one) is called now:
        the one naming model behind every answer of semmap (``name_at``, ``semmap show``,
        ``semmap query --to``, the web page, the viewers).

        * A place a person named is called that, until the person renames it (a newer
          label there) or removes the label; a named room names every place of it
          (:meth:`label_room`), a place's own label winning over its room's.
        * Every other place takes the name of the nearest named place by
          :func:`semmap.core.naming.name_places` (:data:`~semmap.core.naming.PLACE_NAMING`):
          object vectors blended with their map neighbours', a named place of another
          category counting farther. A place or room label counts with its place as it
          is now, a category's label with the category's center when it was given.

        None for every node while no label is given. The categories keep their own
        names (the majority of their labels, :meth:`names`), a property of the categories.

        Examples
        --------
        >>> sm = SemanticMapper("A")
        >>> sm.new_environment("lab")
        'lab'
        >>> sm.observe_many([[2.0 * x, 0.0] for x in range(6)], [[0.9, 0.0, 0.0]] * 3 + [[0.0, 0.0, 0.8]] * 3)
        5
        >>> _ = sm.label_place("lab", 4, "kitchen")
        >>> _ = sm.label_place("lab", 1, "office")
        >>> sm.place_names("lab")
        ['office', 'office', 'office', 'kitchen', 'kitchen', 'kitchen']
        """
        with self.lock():
            self._map(environment)  # validates the name: an unknown one is an error
            return self._place_names(environment if environment is not None else self.environment_)

    def place_name(self, environment: str, node: int) -> str | None:
        """The name of one place: the same as :meth:`name_at`."""
        return self.name_at(environment, node)

    def _place_names(self, env: str, categorized: dict | None = None) -> list[str | None]:
        """:meth:`place_names` of ``env`` (the caller holds the lock; ``categorized``:
        environment -> categories of its nodes, where the caller has them already)."""
        m = self.maps_[env]
        n = m.n_nodes
        # names change only with the place model (at transitions), the labels and the map's
        # nodes and edges: asked after every sample, they are computed once for each state
        key = (self.n_transitions_, self.label_book_.next_index, len(self.label_book_.labels), n, m.n_edges)
        cached = self.__dict__.setdefault("_names_cache", {}).get(env)
        if cached is not None and cached[0] == key:
            return list(cached[1])
        names = self._name_places(env, m, categorized)
        self._names_cache[env] = (key, tuple(names))
        return names

    def _name_places(self, env: str, m: TopologicalMap, categorized: dict | None) -> list[str | None]:
        n = m.n_nodes
        ordered = [self.label_book_.labels[k] for k in self.label_book_.ordered()]
        labels = [lab for lab in ordered if lab.anchor is not None]
        if n == 0 or not labels:
            return [None] * n
        fitted = self.model_.n_clusters_ > 0
        categorized = dict(categorized or {})
        blended: dict[str, np.ndarray] = {}

        def categories(name):
            if name not in categorized:
                mm = self.maps_[name]
                categorized[name] = (self._categorize(mm) if fitted and mm.n_nodes
                                     else np.zeros(mm.n_nodes, dtype=np.int64))
            return categorized[name]

        def vectors(name):
            if name not in blended:
                mm = self.maps_[name]
                blended[name] = blend_neighbours(mm.objects_, mm.edges_, PLACE_NAMING["context"])
            return blended[name]

        def located(lab) -> bool:  # a place or room label whose place is still in its map
            return (lab.kind != "cluster" and lab.environment in self.maps_ and lab.node is not None
                    and lab.node < self.maps_[lab.environment].n_nodes)

        anchors, texts, label_categories = [], [], []
        for lab in labels:
            if located(lab):
                anchors.append(vectors(lab.environment)[lab.node])
                label_categories.append(int(categories(lab.environment)[lab.node]))
            else:
                anchors.append(lab.anchor)
                label_categories.append(int(self.model_.predict_one(lab.anchor)) if fitted else 0)
            texts.append(lab.text)
        names = name_places(vectors(env), np.stack(anchors), texts, categories=categories(env),
                            label_categories=np.array(label_categories), penalty=PLACE_NAMING["penalty"],
                            reach=PLACE_NAMING["reach"])
        # the places people named keep their names: rooms first (a later room over an
        # earlier one), then each place's own label (a later one over an earlier one)
        for kind in ("room", "place"):
            for lab in labels:
                if lab.kind == kind and lab.environment == env and located(lab):
                    members = room_of(lab.node, categories(env), m.edges_) if kind == "room" else [lab.node]
                    for j in members:
                        names[j] = lab.text
        return names

    # -- questions a map can answer -------------------------------------------------------
    def _node(self, env, m: TopologicalMap, node) -> int:
        if isinstance(node, bool) or not isinstance(node, (int, np.integer)) or not 0 <= node < m.n_nodes:
            raise InputError(f"node {node!r}: environment {env or self.environment_!r} has "
                             + (f"nodes 0..{m.n_nodes - 1}" if m.n_nodes else "no nodes yet"))
        return int(node)

    def clusters(self, environment: str | None = None) -> list[dict]:
        """The place categories now, in the place model's order: ``id``, ``name``
        (None if unnamed), ``nodes`` (how many nodes of ``environment``, or of all
        maps, it holds) and ``objects`` (its characteristic objects, ``[[object name,
        center value], ...]`` largest first, see :func:`semmap.core.naming.characteristic_objects`)."""
        with self.lock():
            self._ensure_state()
            if self.model_.n_clusters_ == 0:
                return []
            maps = [self._map(environment)] if environment is not None else list(self.maps_.values())
            counts: dict[int, int] = {}
            for m in maps:
                if m.n_nodes:
                    for c in self._categorize(m).tolist():
                        counts[c] = counts.get(c, 0) + 1
            names = self.names()
            object_names = self.object_names
            return [{"id": cid, "name": names.get(cid), "nodes": counts.get(cid, 0),
                     "objects": characteristic_objects(center, object_names)}
                    for cid, center in zip(self.model_.cluster_ids_.tolist(), self.model_.centers_)]

    def places(self, target, environment: str | None = None) -> list[int]:
        """The nodes of ``environment`` (default: the current one) that ``target`` stands
        for: a name (the places called so now, :meth:`place_names`; where no place is,
        the places of the categories named so) or a cluster id (the places of that category)."""
        with self.lock():
            m = self._map(environment)
            return self._places(environment if environment is not None else self.environment_, m, target)[0]

    def _places(self, env: str, m: TopologicalMap, target) -> tuple[list[int], str]:
        """The nodes ``target`` stands for in ``env``, and words for errors (the caller holds the lock)."""
        if isinstance(target, str):
            text = target.strip()
            called = [j for j, name in enumerate(self._place_names(env)) if name == text]
            if called:
                return called, f"called {text!r}"
            named = {c for c, name in self.names().items() if name == text}
            if named and m.n_nodes:
                return [j for j, c in enumerate(self._categorize(m).tolist()) if c in named], f"named {text!r}"
            known = sorted({name for e in self.maps_ for name in self._place_names(e) if name is not None}
                           | set(self.names().values()))
            if text in known:  # a name of places elsewhere: none of them in this map
                return [], f"called {text!r}"
            raise InputError(f"no place is called {target!r} ("
                             + (f"names: {', '.join(map(repr, known))}" if known else "no place has a name yet")
                             + ")")
        self._cluster_index(target)
        if self.model_.n_clusters_ == 0:
            raise NotFittedError("no place categories learned yet (no transition so far)")
        if not m.n_nodes:
            return [], f"of category {int(target)}"
        return [j for j, c in enumerate(self._categorize(m).tolist()) if c == int(target)], f"of category {int(target)}"

    def path(self, environment: str, start_node: int, target) -> tuple[list[int], float]:
        """The shortest path over the map's edges from ``start_node`` to the nearest
        place whose category is ``target`` (a name or a cluster id): (nodes from
        ``start_node`` to that place, length), the length summed over the distances
        between consecutive node centers (metres, if positions are)."""
        with self.lock():
            m = self._map(environment)
            if not m.n_nodes:
                raise InputError(f"environment {environment!r} has no nodes yet")
            start = self._node(environment, m, start_node)
            return self._path(environment, m, start, target)

    def _path(self, environment, m: TopologicalMap, start: int, target) -> tuple[list[int], float]:
        targets, words = self._places(environment, m, target)
        return shortest_to(weighted_graph(m.centers_, m.edges_), start, targets,
                           f"{words} in environment {environment!r}")

    def nearest(self, environment: str, position, target) -> tuple[int, float]:
        """The nearest place of category ``target`` (a name or a cluster id) from
        ``position``: (node, length), the length from ``position`` to the center of
        the node it falls in, then along the map's edges (see :meth:`path`)."""
        with self.lock():
            m = self._map(environment)
            p = as_position(position)
            if not m.n_nodes:
                raise InputError(f"environment {environment!r} has no nodes yet")
            start = m.nearest_node(p)
            nodes, length = self._path(environment, m, start, target)
            return nodes[-1], float(np.hypot(*(p - m.centers_[start]))) + length

    # -- what a view of the model reads ------------------------------------------------
    def snapshot(self, environment: str | None = None) -> MapSnapshot:
        """The model and the map of ``environment`` (default: the current one) at one
        moment, taken under the lock (:class:`~semmap.core.snapshot.MapSnapshot`): what the
        web page, the viewers and ``semmap show`` show. The arrays are copies.

        Examples
        --------
        >>> sm = SemanticMapper("A", object_names=["stove", "desk", "sofa"])
        >>> sm.new_environment("lab")
        'lab'
        >>> sm.observe_many([[2.0 * x, 0.0] for x in range(5)], [[0.9, 0.0, 0.0]] * 3 + [[0.0, 0.0, 0.8]] * 2)
        4
        >>> _ = sm.label(1, "kitchen")
        >>> snap = sm.snapshot()
        >>> snap.environment, snap.n_nodes, snap.node_categories.tolist(), snap.node_names[-1]
        ('lab', 5, [0, 0, 0, 1, 1], 'kitchen')
        >>> [(c.id, c.name, c.nodes) for c in snap.categories]
        [(0, None, 3), (1, 'kitchen', 2)]
        """
        with self.lock():
            self._ensure_state()
            env = environment if environment is not None else self.environment_
            if env is not None:
                self._map(env)  # an unknown environment: InputError
            n = self.n_objects or 0
            object_names = (tuple(str(o) for o in self.object_names) if self.object_names is not None
                            else tuple(f"object {i}" for i in range(n)))
            fitted = self.model_.n_clusters_ > 0
            per_map = {name: (self._categorize(m) if fitted and m.n_nodes else np.zeros(0, dtype=np.int64))
                       for name, m in self.maps_.items()}
            names = self.names()
            counts: dict[int, int] = {}
            for cats in per_map.values():
                for c in cats.tolist():
                    counts[c] = counts.get(c, 0) + 1
            here: dict[int, int] = {}
            for c in (per_map[env].tolist() if env is not None else []):
                here[c] = here.get(c, 0) + 1
            categories = tuple(
                CategorySummary(int(cid), names.get(int(cid)), counts.get(int(cid), 0), here.get(int(cid), 0),
                                characteristic_objects(center, self.object_names))
                for cid, center in zip(self.model_.cluster_ids_.tolist(), self.model_.centers_)) if fitted else ()
            if env is None:
                centers, edges, objects = np.zeros((0, 2)), np.zeros((0, 2), dtype=np.int64), np.zeros((0, n))
                node_categories, current = None, None
            else:
                m = self.maps_[env]
                centers, edges, objects = m.centers_, m.edges_, m.objects_
                objects = objects if objects.shape[1] == n else np.zeros((0, n))
                node_categories = per_map[env] if fitted else None
                current = m.current_node_ if 0 <= m.current_node_ < m.n_nodes else None
            node_names = (tuple(self._place_names(env, per_map)) if env is not None else ())
            return MapSnapshot(
                environments={name: (m.n_nodes, m.n_edges) for name, m in self.maps_.items()},
                current_environment=self.environment_, n_transitions=int(self.n_transitions_),
                object_names=object_names, named_objects=self.object_names is not None, categories=categories,
                colors=self.category_colors(),
                labels=tuple(self.labels()), environment=env, centers=centers, edges=edges, objects=objects,
                node_categories=node_categories, node_names=node_names,
                current_node=None if current is None else int(current))

    def suggest(self, environment: str | None = None, n: int = 5) -> list[dict]:
        """The places whose names would help most, best first: the robot's questions
        (:func:`semmap.core.questions.choose_places`, from the maps and the object vectors
        alone). Each is ``{"environment", "node", "x", "y", "category", "objects",
        "reason"}``: ``objects`` the most certain objects seen there (``[[name,
        certainty], ...]``), ``reason`` why it is asked, in words. Over every map, or
        ``environment``'s alone; never a place named already (itself or its room).

        Examples
        --------
        >>> sm = SemanticMapper("A", object_names=["desk", "monitor", "stove"])
        >>> sm.new_environment("lab")
        'lab'
        >>> sm.observe_many([[2.0 * x, 0.0] for x in range(6)], [[0.9, 0.8, 0.0]] * 3 + [[0.0, 0.0, 0.8]] * 3)
        5
        >>> [(q["node"], q["reason"]) for q in sm.suggest(n=2)]  # doctest: +NORMALIZE_WHITESPACE
        [(0, 'no place is named yet; desk and monitor were seen here'),
         (4, 'no place is named yet; stove was seen here')]
        >>> _ = sm.label_place("lab", 3, "kitchen")
        >>> [(q["node"], q["reason"]) for q in sm.suggest(n=1)]
        [(0, 'no named place has seen desk and monitor')]
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise InputError(f"n: expected a number of places >= 0, got {n!r}")
        with self.lock():
            self._ensure_state()
            envs = [environment] if environment is not None else list(self.maps_)
            for env in envs:
                self._map(env)
            envs = [e for e in envs if self.maps_[e].n_nodes]
            if not envs or n == 0:
                return []
            object_names = (list(self.object_names) if self.object_names is not None
                            else [f"object {i}" for i in range(self.n_objects or 0)])
            maps = [self.maps_[e] for e in envs]
            fitted = self.model_.n_clusters_ > 0
            categories = {e: self._categorize(m) if fitted else None for e, m in zip(envs, maps)}
            named = set()
            for lab in self.label_book_.labels:
                if lab.kind == "cluster" and fitted and lab.anchor is not None:
                    # a category named directly names its places here: never asked about again
                    c = int(self.model_.predict_one(lab.anchor))
                    for i, e in enumerate(envs):
                        named.update((i, int(j)) for j in np.flatnonzero(categories[e] == c))
                if lab.kind != "cluster" and lab.environment in envs and lab.node is not None \
                        and lab.node < self.maps_[lab.environment].n_nodes:
                    i = envs.index(lab.environment)
                    members = ([lab.node] if lab.kind == "place" or categories[lab.environment] is None
                               else room_of(lab.node, categories[lab.environment], maps[i].edges_))
                    named.update((i, j) for j in members)
            objects = [m.objects_ for m in maps]
            picks = choose_places(objects, [m.edges_ for m in maps], sorted(named), int(n))
            labelled = [lab for lab in self.label_book_.labels if lab.anchor is not None]
            named_objects = np.array([lab.anchor for lab in labelled]).reshape(-1, len(object_names))
            out = []
            for i, j in picks:
                env, m = envs[i], maps[i]
                here = objects[i][j]
                top = [[object_names[k], float(here[k])] for k in np.argsort(-here, kind="stable")[:3] if here[k] > 0]
                nearest = self._place_names(env)[j] if labelled else None
                out.append({"environment": env, "node": int(j), "x": float(m.centers_[j, 0]),
                            "y": float(m.centers_[j, 1]),
                            "category": None if categories[env] is None else int(categories[env][j]),
                            "objects": top, "reason": question_reason(here, named_objects, object_names, nearest)})
            return out

    def current_place(self, environment: str | None = None) -> Place:
        """Where the robot is in ``environment`` (default: the current one): its node,
        that node's category and the place's name, without categorizing the whole map
        (cheap enough to ask after every sample).

        Examples
        --------
        >>> sm = SemanticMapper("A")
        >>> sm.new_environment("lab")
        'lab'
        >>> sm.current_place()
        Place(environment='lab', node=None, category=None, name=None)
        """
        with self.lock():
            self._ensure_state()
            if environment is None and self.environment_ is None:
                raise InputError("the model has no environment yet: nothing to show")
            env = environment if environment is not None else self.environment_
            m = self._map(env)
            node = m.current_node_
            if not 0 <= node < m.n_nodes:
                return Place(env, None, None, None)
            category = int(self.category_of(env, node)) if self.model_.n_clusters_ else None
            name = self._place_names(env)[node] if self.label_book_.labels else None
            return Place(env, int(node), category, name)

    # -- changes taken back exactly ---------------------------------------------------
    @contextlib.contextmanager
    def keeping_labels(self):
        """A block whose changes to the labels are all taken back, exactly, if it
        raises: the labels as they were (numbers, times, anchors) and the next
        label number. The web page labels and saves inside one, so that a label
        whose save failed leaves no trace. Holds the mapper's lock throughout.

        Examples
        --------
        >>> sm = SemanticMapper("A")
        >>> sm.new_environment("lab")
        'lab'
        >>> sm.observe_many([[2.0 * x, 0.0] for x in range(5)], [[0.9, 0.0]] * 3 + [[0.0, 0.8]] * 2)
        4
        >>> _ = sm.label(1, "kitchen")
        >>> try:
        ...     with sm.keeping_labels():
        ...         _ = sm.unlabel(0)
        ...         raise OSError("the save failed")
        ... except OSError:
        ...     pass
        >>> [(r["index"], r["text"]) for r in sm.labels()]
        [(0, 'kitchen')]
        """
        with self.lock():
            self._ensure_state()
            kept = copy.deepcopy(self.label_book_)
            try:
                yield self
            except BaseException:
                self.label_book_ = kept
                raise

    # -- persistence -------------------------------------------------------------------
    def save(self, path) -> Path:
        """Save everything to ``path`` atomically (a crash never loses the previous save).

        The save holds the file's lock (:func:`semmap.core.persistence.model_lock`; it waits
        up to ``SAVE_WAIT`` s for another holder) unless this process holds it already,
        and refuses, with :class:`~semmap.StaleModelError`, to overwrite a file that
        another process saved since this mapper loaded or last saved it: that work
        would be lost. The mapper is unchanged either way."""
        with self.lock():
            self._ensure_state()
            records, label_arrays = self.label_book_.to_file(self.n_objects)
            arrays = {f"model/{k}": v for k, v in self.model_.get_state().items()}
            arrays.update(label_arrays)
            envs = list(self.maps_)
            for i, name in enumerate(envs):
                arrays.update({f"env{i}/{k}": v for k, v in self.maps_[name].get_state().items()})
                if name in self._path_previous:
                    arrays[f"context{i}/previous"], arrays[f"context{i}/has_previous"] = self._path_previous[name]
            meta = {
                "kind": "SemanticMapper",
                "config": self.config_.to_dict(),
                "object_names": None if self.object_names is None else [str(n) for n in self.object_names],
                "environments": envs,
                "current_environment": self.environment_,
                "labels": {str(k): v for k, v in self.names().items()},  # what older semmap versions read
                "label_records": records,
                "next_label_index": self.label_book_.next_index,
                "n_transitions": self.n_transitions_,
                "categorizer": categorizer_to_json(self.categorizer),
                "category_colors": {str(k): v for k, v in self.category_colors().items()},
                "recordings": {name: self._recordings[name] for name in envs if name in self._recordings},
            }
            if holds_lock(path):
                out = self._write(path, meta, arrays)
            else:
                with model_lock(path, owner="SemanticMapper.save", timeout=SAVE_WAIT):
                    out = self._write(path, meta, arrays)
            self._last_autosave = (self.n_transitions_, time.monotonic())
            return out

    def _write(self, path, meta: dict, arrays: dict) -> Path:
        """Write under the file's lock, unless another process saved there since our base."""
        key = os.path.realpath(path)
        base = self._bases.get(key)
        now = saved_checksum(path) if base is not None else None
        if now is not None and now != base:
            raise StaleModelError(
                f"model file {path} was saved by another process after this model read it; not "
                "overwritten (that work would be lost). This model is unchanged: save it to another "
                "file, or load the file again and redo the change")
        out = write_archive(path, meta, arrays)
        self._bases[key] = saved_checksum(out)
        return out

    @classmethod
    def load(cls, path, **kwargs) -> "SemanticMapper":
        """Load a model saved by :meth:`save`; it continues exactly where it stopped.
        ``kwargs`` (e.g. ``autosave=``) override the constructor parameters."""
        meta, arrays = read_archive(path)
        if meta.get("kind") != "SemanticMapper":
            raise ModelFileError(f"model file {path}: holds a {meta.get('kind')!r}, not a SemanticMapper")
        missing = [k for k in ("config", "environments", "current_environment", "labels", "n_transitions")
                   if k not in meta]
        if missing:
            raise ModelFileError(f"model file {path}: inconsistent content (missing {', '.join(missing)})")
        try:  # files from before categorizers have none: the paper's
            categorizer = categorizer_from_json(meta.get("categorizer"))
        except (InputError, TypeError) as exc:
            raise ModelFileError(f"model file {path}: inconsistent content ({exc})") from None
        saved = meta["config"]  # data: a string here is never read as the name of a file
        if (not isinstance(saved, dict) or not set(saved) <= _SAVED_CONFIG_KEYS
                or not all(isinstance(saved.get(k), dict) for k in ("semmap", "olarfdssom"))):
            raise ModelFileError(f"model file {path}: inconsistent content (config must be the saved parameters, "
                                 f"a mapping of semmap and olarfdssom; got {type(saved).__name__})")
        names = meta.get("object_names")
        if names is not None and (not isinstance(names, list) or not all(isinstance(n, str) for n in names)):
            raise ModelFileError(f"model file {path}: inconsistent content (object_names must be a list of strings)")
        _check_dimensions(path, arrays)
        params = {"config": saved, "object_names": names, "categorizer": categorizer}
        params.update(kwargs)  # keywords override what the file says
        sm = cls(**params)
        try:
            sm._ensure_state()
            if "config" not in kwargs:  # a published configuration is shown by its name, as it was given
                sm.config = next((name for name, c in CONFIGS.items() if c.to_dict() == saved), saved)
            # the arrays by their first path part, in one pass: looking each environment's up
            # among all keys took time quadratic in the environments (6 s of 22 at 1000)
            parts: dict = {}
            for k, v in arrays.items():
                head, slash, rest = k.partition("/")
                if slash:
                    parts.setdefault(head, {})[rest] = v
            sm.model_.set_state(parts.get("model", {}))
            for i, name in enumerate(meta["environments"]):
                m = sm._new_map()
                m.set_state(parts.get(f"env{i}", {}))
                sm.maps_[name] = m
                if f"context{i}/previous" in arrays:
                    sm._path_previous[name] = (np.array(arrays[f"context{i}/previous"], dtype=np.float64),
                                               np.array(arrays[f"context{i}/has_previous"], dtype=np.int64))
            current = meta["current_environment"]
            if current is not None and current not in sm.maps_:
                raise ModelFileError(f"model file {path}: current environment {current!r} is not among "
                                     f"the saved ones {list(sm.maps_)}")
            sm.environment_ = current
            for name, info in (meta.get("recordings") or {}).items():  # files from before it have none
                if name in sm.maps_ and isinstance(info, dict):
                    sm._recordings[name] = {key: info.get(key) for key in ("frame", "first_ns", "last_ns")}
            if not isinstance(meta["labels"], dict):
                raise ModelFileError(f"model file {path}: inconsistent content (labels must be a mapping, "
                                     f"got {meta['labels']!r})")
            old_labels = {int(k): str(v) for k, v in meta["labels"].items()}
            if "label_records" in meta:
                sm.label_book_ = LabelBook.from_file(path, meta["label_records"], meta.get("next_label_index"),
                                                     arrays, sm.model_.n_features_in_)
            else:  # written before labels had anchors
                sm.label_book_ = LabelBook.from_old_labels(old_labels, sm.model_, os.path.getmtime(path))
                lost = [f"{cid}: {text!r}" for cid, text in sorted(old_labels.items())
                        if cid not in set(sm.model_.cluster_ids_.tolist() if sm.model_.n_clusters_ else [])]
                if lost:
                    warnings.warn(f"semmap: model file {path} names clusters that it does not hold any more "
                                  f"({', '.join(lost)}); these labels are kept, marked \"unanchored\", and name "
                                  "nothing: give them again with label_place() or remove them with unlabel()",
                                  RuntimeWarning, stacklevel=2)
            colors = meta.get("category_colors", {})  # files from before colours were kept have none
            if not isinstance(colors, dict) or not all(
                    isinstance(c, str) and len(c) == 7 and c.startswith("#") for c in colors.values()):
                raise ModelFileError(f"model file {path}: inconsistent content (category_colors)")
            sm.category_colors_ = {int(k): v for k, v in colors.items()}
            sm.n_transitions_ = int(meta["n_transitions"])
            sm._last_autosave = (sm.n_transitions_, time.monotonic())
            sm._bases[os.path.realpath(path)] = meta["checksum"]
        except ModelFileError:
            raise
        except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError) as exc:
            raise ModelFileError(f"model file {path}: inconsistent content ({exc!r})") from None
        except MemoryError:  # the arrays fit the file; what they describe does not fit this machine
            raise ModelFileError(f"model file {path}: describes a model larger than this machine's memory") from None
        return sm

    def __repr__(self) -> str:
        extra = "" if self.categorizer == "olarfdssom" else f", categorizer={self.categorizer!r}"
        return f"SemanticMapper(config={self.config!r}{extra})"


def _check_dimensions(path, arrays: dict) -> None:
    """Refuse object dimensions beyond :data:`MAX_FILE_OBJECTS`: the models allocate
    room for them (several rows of that width) before the first array is copied,
    and an empty array of a huge width costs the file nothing."""
    for name, a in arrays.items():
        if name in ("model/dim",) or name.endswith("/n_objects"):
            values = np.asarray(a).ravel()
            if values.dtype.kind not in "iu" or values.size != 1 or not -1 <= int(values[0]) <= MAX_FILE_OBJECTS:
                raise ModelFileError(f"model file {path}: inconsistent content ({name} must be one object "
                                     f"dimension of at most {MAX_FILE_OBJECTS})")


def _is_text(name: str) -> bool:
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True

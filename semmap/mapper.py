"""The on-line semantic mapping pipeline (docs/method.md, section 1): SEMMAP feeding OLARFDSSOM.

One :class:`~semmap.place_clustering.OLARFDSSOM` (the place model) is shared by
every environment; each environment (building) has its own
:class:`~semmap.topological_map.TopologicalMap`. Every transition of the current
map hands the object vector of the place just left to the place model's
training, so the model keeps learning, building after building, without
forgetting; the category of any node of any map can be asked for at any time.
"""
from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np

from ._locking import Lockable
from ._jit import njit
from .config import Config, get_config
from .exceptions import InputError, NotFittedError
from .persistence import read_archive, write_archive
from .place_clustering import I_NODES, OLARFDSSOM, Q_NMAX, som_learn_step
from .topological_map import TopologicalMap, has_room, semmap_step
from .validation import as_certainties, as_certainty_matrix, as_position, as_positions

__all__ = ["SemanticMapper", "observe_run"]


@njit
def observe_run(P, R, start, sem_arrays, sem_prm, som_arrays, som_prm, emit, max_transitions):
    """Stream samples ``start..`` of (P, R) through SEMMAP, training OLARFDSSOM on
    every emitted vector (docs/method.md, section 1); stops early when either needs more room or after
    ``max_transitions`` transitions (so that an auto-save can run). Returns
    (index of the first sample not processed, transitions); ``emit`` is scratch."""
    som_capacity = som_arrays[0].shape[0]
    som_state = som_arrays[6]
    transitions = 0
    for t in range(start, P.shape[0]):
        if not has_room(sem_arrays, sem_prm) or (
            som_state[I_NODES] >= som_capacity and som_capacity < som_prm[Q_NMAX]
        ):
            return t, transitions
        if semmap_step(P[t], R[t], sem_arrays, sem_prm, emit) == 1:
            som_learn_step(emit, som_arrays, som_prm)
            transitions += 1
            if transitions >= max_transitions:
                return t + 1, transitions
    return P.shape[0], transitions


#: Samples per compiled call when auto-saving every T seconds (time is checked between calls).
_TIMED_CHUNK = 4096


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

    Attributes
    ----------
    model_ : OLARFDSSOM, the shared place model
    maps_ : dict of str -> TopologicalMap, one map per environment, in creation order
    environment_ : str, the environment being observed
    labels_ : dict of int -> str, human names of clusters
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
    >>> sm.label(1, "kitchen")
    >>> sm.name_of(sm.category_of("lab", 4))
    'kitchen'
    """

    def __init__(self, config="A", object_names=None, autosave=None, autosave_every=None,
                 autosave_seconds=None):
        self.config = config
        self.object_names = object_names
        self.autosave = autosave
        self.autosave_every = autosave_every
        self.autosave_seconds = autosave_seconds

    # -- state -------------------------------------------------------------------
    def _ensure_state(self) -> None:
        if "config_" in self.__dict__:
            return
        with self._lock_obj():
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
            self.model_ = OLARFDSSOM.from_config(cfg.olarfdssom)
            self.maps_: dict[str, TopologicalMap] = {}
            self.environment_: str | None = None
            self.labels_: dict[int, str] = {}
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
        with self._lock_obj():
            return self.model_.n_features_in_ or next(
                (m.n_objects for m in self.maps_.values() if m.n_objects is not None), None)

    def new_environment(self, name: str | None = None) -> str:
        """Start a fresh map (a new building); the place model carries over."""
        with self._lock_obj():
            self._ensure_state()
            if name is None:
                k = len(self.maps_)
                while f"env{k}" in self.maps_:
                    k += 1
                name = f"env{k}"
            if not isinstance(name, str) or not name:
                raise InputError(f"environment name: expected a non-empty string, got {name!r}")
            if name in self.maps_:
                raise InputError(f"environment {name!r} exists already")
            self.maps_[name] = self._new_map()
            self.environment_ = name
            return name

    def switch_environment(self, name: str) -> None:
        """Continue observing in an existing environment."""
        if not isinstance(name, str):
            raise InputError(f"environment name: expected a string, got {name!r}")
        with self._lock_obj():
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
        if m.n_objects is None:
            m._allocate(n)
        if som.n_features_in_ is None:
            som._allocate(n)
        m._ensure_room()
        som._ensure_room()

    # -- learning ------------------------------------------------------------------
    def observe(self, position, objects) -> int:
        """Feed one sample (position, object certainties) of the current
        environment; returns the node the robot is at now."""
        with self._lock_obj():
            self._ensure_state()
            p = as_position(position)
            r = as_certainties(objects)
            m, som = self._models_for(r.shape[0])
            emit = np.empty(r.shape[0])
            with som._lock_obj(), m._lock_obj():
                self._make_room(m, som, r.shape[0])
                if semmap_step(p, r, m._arrays, m._prm, emit) == 1:
                    som_learn_step(emit, som._arrays, som._prm)
                    self.n_transitions_ += 1
                    self._maybe_autosave()
            return m.current_node_

    def observe_many(self, positions, objects) -> int:
        """Feed samples in order (same result as ``observe`` on each, one compiled
        loop); returns the number of transitions."""
        with self._lock_obj():
            self._ensure_state()
            P = as_positions(positions)
            R = as_certainty_matrix(objects)
            if P.shape[0] != R.shape[0]:
                raise InputError(f"positions and objects: {P.shape[0]} positions but {R.shape[0]} object rows")
            m, som = self._models_for(R.shape[1])
            t = 0
            total = 0
            scratch = np.empty(R.shape[1])
            with som._lock_obj(), m._lock_obj():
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
                    t, k = observe_run(P[:end], R[:end], t, m._arrays, m._prm, som._arrays, som._prm,
                                       scratch, limit)
                    total += k
                    self.n_transitions_ += k
                    if k:
                        self._maybe_autosave()
            return total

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
            except OSError as exc:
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
        with self._lock_obj():
            m = self._map(env)
            if self.model_.n_clusters_ == 0:
                raise NotFittedError("no place categories learned yet (no transition so far)")
            objects = m.objects_
            if objects.shape[0] == 0:
                return np.zeros(0, dtype=np.int64)
            return self.model_.predict(objects)

    def category_of(self, env: str | None, node: int) -> int:
        """Cluster id of one node of ``env``."""
        with self._lock_obj():
            m = self._map(env)
            if isinstance(node, bool) or not isinstance(node, (int, np.integer)) or not 0 <= node < m.n_nodes:
                raise InputError(f"node {node!r}: environment {env or self.environment_!r} has nodes 0..{m.n_nodes - 1}")
            if self.model_.n_clusters_ == 0:
                raise NotFittedError("no place categories learned yet (no transition so far)")
            return self.model_.predict_one(m._arrays[2][int(node)])

    def label(self, cluster_id: int, text: str) -> None:
        """Attach a human name to a cluster (saved with the model)."""
        with self._lock_obj():
            self._ensure_state()
            if not isinstance(text, str) or not text.strip():
                raise InputError(f"label: expected a non-empty string, got {text!r}")
            ids = self.model_.cluster_ids_ if self.model_.n_clusters_ else np.zeros(0, dtype=np.int64)
            if isinstance(cluster_id, bool) or not isinstance(cluster_id, (int, np.integer)) or int(cluster_id) not in set(ids.tolist()):
                raise InputError(f"cluster {cluster_id!r}: not a current cluster id ({sorted(ids.tolist())})")
            self.labels_[int(cluster_id)] = text.strip()

    def name_of(self, cluster_id: int) -> str | None:
        """The human name of a cluster, or None."""
        self._ensure_state()
        if isinstance(cluster_id, bool) or not isinstance(cluster_id, (int, np.integer)):
            raise InputError(f"cluster id: expected an integer, got {cluster_id!r}")
        return self.labels_.get(int(cluster_id))

    # -- persistence -------------------------------------------------------------------
    def save(self, path) -> Path:
        """Save everything to ``path`` atomically (a crash never loses the previous save)."""
        with self._lock_obj():
            self._ensure_state()
            arrays = {f"model/{k}": v for k, v in self.model_.get_state().items()}
            envs = list(self.maps_)
            for i, name in enumerate(envs):
                arrays.update({f"env{i}/{k}": v for k, v in self.maps_[name].get_state().items()})
            meta = {
                "kind": "SemanticMapper",
                "config": self.config_.to_dict(),
                "object_names": None if self.object_names is None else [str(n) for n in self.object_names],
                "environments": envs,
                "current_environment": self.environment_,
                "labels": {str(k): v for k, v in self.labels_.items()},
                "n_transitions": self.n_transitions_,
            }
            out = write_archive(path, meta, arrays)
            self._last_autosave = (self.n_transitions_, time.monotonic())
            return out

    @classmethod
    def load(cls, path, **kwargs) -> "SemanticMapper":
        """Load a model saved by :meth:`save`; it continues exactly where it stopped.
        ``kwargs`` (e.g. ``autosave=``) override the constructor parameters."""
        from .exceptions import ModelFileError

        meta, arrays = read_archive(path)
        if meta.get("kind") != "SemanticMapper":
            raise ModelFileError(f"model file {path}: holds a {meta.get('kind')!r}, not a SemanticMapper")
        missing = [k for k in ("config", "environments", "current_environment", "labels", "n_transitions")
                   if k not in meta]
        if missing:
            raise ModelFileError(f"model file {path}: inconsistent content (missing {', '.join(missing)})")
        params = {"config": meta["config"], "object_names": meta.get("object_names")}
        params.update(kwargs)  # keywords override what the file says
        sm = cls(**params)
        try:
            sm._ensure_state()
            sm.model_.set_state({k[len("model/"):]: v for k, v in arrays.items() if k.startswith("model/")})
            for i, name in enumerate(meta["environments"]):
                prefix = f"env{i}/"
                m = sm._new_map()
                m.set_state({k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)})
                sm.maps_[name] = m
            current = meta["current_environment"]
            if current is not None and current not in sm.maps_:
                raise ModelFileError(f"model file {path}: current environment {current!r} is not among "
                                     f"the saved ones {list(sm.maps_)}")
            sm.environment_ = current
            if not isinstance(meta["labels"], dict):
                raise ModelFileError(f"model file {path}: inconsistent content (labels must be a mapping, "
                                     f"got {meta['labels']!r})")
            sm.labels_ = {int(k): str(v) for k, v in meta["labels"].items()}
            sm.n_transitions_ = int(meta["n_transitions"])
            sm._last_autosave = (sm.n_transitions_, time.monotonic())
        except ModelFileError:
            raise
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise ModelFileError(f"model file {path}: inconsistent content ({exc!r})") from None
        return sm

    def __repr__(self) -> str:
        return f"SemanticMapper(config={self.config!r})"

"""The COLD-semCTG data set (docs/method.md, section 5): loading and downloading.

18 robot sequences of the COLD database (Freiburg paths 1-2, Saarbrücken paths
1-4), each frame reduced to a position, 18 object certainties and a local place
category, plus the ground truth of every SEMMAP node. The files were published by
the authors of SEMMAP/OLARFDSSOM in their repository ygorsousa/SEMMAP-OLARFDSSOM
(folder ``dataset/``); :func:`download_cold` fetches them at a pinned commit and
checks each file against the SHA-256 shipped in ``semmap/registry/cold-semctg.txt``.

Where the data is read from, first match wins:

1. the ``data_dir`` argument (``--data`` on the command line);
2. the ``SEMMAP_DATA`` environment variable;
3. the user cache, ``pooch.os_cache("semmap") / "cold-semctg"``.

:func:`download_cold` writes into the user cache, or into ``dest`` when given;
never into ``$SEMMAP_DATA`` unless that folder is given as ``dest``.

The folder holds ``paths/`` (one ARFF file per sequence) and ``vertices/`` (one
ARFF and one ``.true`` file per sequence).

Examples
--------
>>> sequence_names("Freiburg")[:3]
('freiburg_1_cloudy_1', 'freiburg_1_night_1', 'freiburg_1_night_3')
>>> len(sequence_names()), len(sequence_names("Saarbrucken"))
(18, 12)
"""
from __future__ import annotations

import contextlib
import functools
import logging
import os
import re
import unicodedata
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..exceptions import InputError
from .arff import read_arff

__all__ = [
    "DEFAULT_URL",
    "DATA_ENV",
    "URL_ENV",
    "MIRROR_LAYOUT",
    "OBJECT_NAMES",
    "N_CATEGORIES",
    "SUBSETS",
    "DataError",
    "DownloadError",
    "ChecksumError",
    "TrueCluster",
    "Sequence",
    "default_cache_dir",
    "cold_data_dir",
    "sequence_names",
    "load_sequence",
    "load_cold",
    "load_subset",
    "write_cold",
    "download_cold",
    "COLD_INFERRED_NAMES",
    "category_names",
    "characteristic_objects",
]

#: Commit of ygorsousa/SEMMAP-OLARFDSSOM whose ``dataset/`` folder the registry pins.
SOURCE_COMMIT = "644615cd9f7dc7e33710364856ceffefb91424d9"
#: URL of the ``dataset/`` folder the files are downloaded from by default.
DEFAULT_URL = f"https://raw.githubusercontent.com/ygorsousa/SEMMAP-OLARFDSSOM/{SOURCE_COMMIT}/dataset/"
#: Environment variable naming the local data folder.
DATA_ENV = "SEMMAP_DATA"
#: Environment variable overriding the download URL (of the ``dataset/`` folder).
URL_ENV = "SEMMAP_DATA_URL"

#: The 18 objects of the recognizer output, in column order (spelling as in the files).
OBJECT_NAMES = (
    "window_shade", "bookcase", "eletric_fan", "studio_couch", "washbasin",
    "soap_dispenser", "toilet_seat", "photocopier", "monitor", "desktop_computer",
    "desk", "dining_table", "barber_chair", "bannister", "microwave", "stove",
    "dishwasher", "toaster",
)
#: Number of global place categories (ids 0..10) of the vertex files.
N_CATEGORIES = 11

#: Names of the global category ids that the data itself establishes (the files give
#: ids only): id -> (name, evidence), the evidence being the category's
#: characteristic objects (mean certainty over its nodes, :func:`characteristic_objects`),
#: checked on the data by the tests. The other ids (offices, meeting rooms, labs of
#: several kinds share desks, monitors and window shades) stay unnamed.
COLD_INFERRED_NAMES = {
    0: ("corridor", "the largest category (331 of 695 nodes), in both sites, where little is seen: "
                    "no object above 0.07 on average"),
    1: ("printer_area", "photocopier 0.80 on average, every other object below 0.11"),
    3: ("stairs", "bannister 0.46 (with washbasin 0.33), in Freiburg only"),
    4: ("bathroom", "washbasin 0.58, toilet_seat 0.41, soap_dispenser 0.10"),
}

_REGISTRY_RESOURCE = "io/registry/cold-semctg.txt"
#: Local sub-folder -> folder of the authors' ``dataset/``.
_REMOTE_FOLDERS = {"paths": "ARFF", "vertices": "Vertices"}
_NAME_PATTERN = re.compile(r"(freiburg|saarbrucken)_(\d+)_([a-z]+)_(\d+)")
_DOWNLOAD_HINT = (
    "Download it with `semmap data download cold` (or semmap.io.cold.download_cold()), "
    f"or give a folder holding paths/ and vertices/ (--data DIR, data_dir=, or ${DATA_ENV})."
)
#: What a mirror given to ``--url`` / ``base_url`` must hold (the authors' ``dataset/`` folder).
MIRROR_LAYOUT = (
    "URL/ARFF/path_cold_<sequence>_20_semCTG.arff and "
    "URL/Vertices/vertices_cold_<sequence>_20_semCTG.{arff,true}"
)


class DataError(InputError):
    """COLD-semCTG data is missing, incomplete or malformed.

    Examples
    --------
    >>> import tempfile
    >>> try:
    ...     load_sequence("freiburg_1_cloudy_1", tempfile.mkdtemp())
    ... except DataError as error:
    ...     print(str(error)[:25])
    COLD-semCTG file missing:
    """


class DownloadError(DataError, OSError):
    """A data file could not be downloaded (network failure, HTTP error, unwritable folder).

    Examples
    --------
    >>> issubclass(DownloadError, DataError), issubclass(DownloadError, OSError)
    (True, True)

    Nothing listens on port 9 of this machine (no network is needed to see the error):

    >>> try:
    ...     download_cold(dest="cold", base_url="http://127.0.0.1:9/nothing-here")
    ... except DownloadError as error:
    ...     print(str(error)[:56])
    could not download http://127.0.0.1:9/nothing-here/ARFF/
    """


class ChecksumError(DownloadError):
    """A downloaded file does not match its registered SHA-256; it was not kept.

    Examples
    --------
    >>> issubclass(ChecksumError, DownloadError)
    True
    """


# ------------------------------------------------------------------------- records


@dataclass(frozen=True, eq=False)
class TrueCluster:
    """One ground-truth subspace cluster of a ``.true`` file.

    Attributes
    ----------
    relevant_dims : ndarray of shape (18,), bool
        Relevant dimensions (all of them for COLD).
    members : ndarray of shape (k,), int64
        Indices of the member nodes (rows of ``Sequence.node_objects``).

    Examples
    --------
    >>> import numpy as np
    >>> cluster = TrueCluster(np.ones(18, dtype=bool), np.array([0, 1, 5]))
    >>> int(cluster.relevant_dims.sum()), cluster.members.tolist()
    (18, [0, 1, 5])
    """

    relevant_dims: np.ndarray
    members: np.ndarray


@dataclass(frozen=True, eq=False)
class Sequence:
    """One COLD-semCTG sequence: its frames and the ground truth of its map nodes.

    Arrays are read-only.

    Attributes
    ----------
    name : str
        Short name, e.g. ``"freiburg_1_cloudy_1"``.
    site : {"freiburg", "saarbrucken"}
    path : int
        Robot path number within the site.
    weather : str
        ``"cloudy"`` or ``"night"``.
    run : int
        Run number of that path under that weather.
    positions : ndarray of shape (T, 2), float64
        Robot position (x, y) per frame.
    objects : ndarray of shape (T, 18), float64
        Object certainties in [0, 1] per frame, columns as in ``object_names``.
    object_names : tuple of 18 str
    frame_categories : ndarray of shape (T,), int64
        Place category per frame as a *local* id of this file, not comparable
        across sequences.
    node_objects : ndarray of shape (K, 18), float64
        Object vector of each reference SEMMAP node, in creation order.
    node_categories : ndarray of shape (K,), int64
        Ground-truth category of each node, a global id in 0..10.
    true_clusters : tuple of TrueCluster
        The same ground truth as subspace clusters (from the ``.true`` file).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`,
    written by :func:`write_cold`; give your data folder instead):

    >>> seq = load_sequence("freiburg_1_cloudy_1", "cold-like")
    >>> seq.site, seq.path, seq.weather, seq.run, seq.n_nodes
    ('freiburg', 1, 'cloudy', 1, 81)
    >>> seq.positions.shape[1], seq.objects.shape[1]
    (2, 18)

    On the COLD-semCTG data the sequence has the 33 nodes of the published map.
    """

    name: str
    site: str
    path: int
    weather: str
    run: int
    positions: np.ndarray
    objects: np.ndarray
    object_names: tuple
    frame_categories: np.ndarray
    node_objects: np.ndarray
    node_categories: np.ndarray
    true_clusters: tuple

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.positions.shape[0])

    @property
    def n_nodes(self) -> int:
        """Number of reference map nodes K."""
        return int(self.node_objects.shape[0])

    def __repr__(self) -> str:
        return (
            f"Sequence(name={self.name!r}, frames={self.n_frames}, nodes={self.n_nodes}, "
            f"categories={sorted(set(self.node_categories.tolist()))})"
        )


# ------------------------------------------------------------------ names, subsets


def category_names() -> tuple[str, ...]:
    """Display name of each global category id 0..10: the inferred name, marked so,
    or ``"category <id>"``.

    >>> category_names()[:3]
    ('corridor (inferred)', 'printer_area (inferred)', 'category 2')
    """
    return tuple(f"{COLD_INFERRED_NAMES[i][0]} (inferred)" if i in COLD_INFERRED_NAMES else f"category {i}"
                 for i in range(N_CATEGORIES))


def characteristic_objects(sequences, category: int, top: int = 3) -> list[tuple[str, float]]:
    """The ``top`` objects of largest mean certainty over the nodes of ``category``
    in ``sequences`` (what a place of that category looks like to the recognizer).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), whose category 4 is a bathroom as in COLD
    (``semmap reproduce`` shows these in its report):

    >>> [name for name, _ in characteristic_objects(load_cold("cold-like"), 4)]
    ['washbasin', 'toilet_seat', 'soap_dispenser']

    On the COLD-semCTG data the first is ``'toilet_seat'``.
    """
    vectors = np.concatenate([s.node_objects[s.node_categories == category] for s in sequences])
    if not len(vectors):
        return []
    mean = vectors.mean(axis=0)
    order = np.argsort(-mean, kind="stable")[:top]
    return [(OBJECT_NAMES[i], float(mean[i])) for i in order]


@functools.lru_cache(maxsize=1)
def _registry() -> dict[str, str]:
    """Local file path (``paths/...``, ``vertices/...``) -> SHA-256, in file order."""
    text = resources.files("semmap").joinpath(_REGISTRY_RESOURCE).read_text(encoding="utf-8")
    registry = {}
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            fname, sha256 = line.split()
            registry[fname] = sha256
    return dict(sorted(registry.items()))


def _all_names() -> tuple[str, ...]:
    names = []
    for fname in _registry():
        match = re.fullmatch(r"paths/path_cold_(.+)_20_semCTG\.arff", fname)
        if match:
            names.append(match.group(1))
    return tuple(sorted(names))


#: Sub-datasets of the experiments (docs/method.md, section 7), by name.
SUBSETS = {
    "Freiburg": tuple(n for n in _all_names() if n.startswith("freiburg_")),
    "Saarbrucken": tuple(n for n in _all_names() if n.startswith("saarbrucken_")),
    "Both": _all_names(),
}


def _subset_key(subset: str) -> str:
    folded = unicodedata.normalize("NFKD", str(subset)).encode("ascii", "ignore").decode().lower()
    for key in SUBSETS:
        if key.lower() == folded:
            return key
    raise InputError(f"unknown sub-dataset {subset!r}; expected one of {list(SUBSETS)}")


def sequence_names(subset: str = "Both") -> tuple[str, ...]:
    """Names of the sequences of a sub-dataset, in canonical (sorted file) order.

    Parameters
    ----------
    subset : {"Both", "Freiburg", "Saarbrucken"}, default "Both"
        Case-insensitive; "Saarbrücken" is accepted too.

    Examples
    --------
    >>> sequence_names("saarbrücken")[:2]
    ('saarbrucken_1_cloudy_1', 'saarbrucken_1_cloudy_2')
    """
    return SUBSETS[_subset_key(subset)]


def _check_name(name: str) -> str:
    if name not in SUBSETS["Both"]:
        raise InputError(f"unknown COLD-semCTG sequence {name!r}; expected one of {list(SUBSETS['Both'])}")
    return name


def _files_of(name: str) -> tuple[str, str, str]:
    stem = f"cold_{name}_20_semCTG"
    return f"paths/path_{stem}.arff", f"vertices/vertices_{stem}.arff", f"vertices/vertices_{stem}.true"


# ------------------------------------------------------------------- data location


def default_cache_dir() -> Path:
    """The user cache folder for the data, ``pooch.os_cache("semmap") / "cold-semctg"``.

    Examples
    --------
    >>> default_cache_dir().name
    'cold-semctg'
    """
    import pooch

    return Path(pooch.os_cache("semmap")) / "cold-semctg"


def _resolve(data_dir, origin: str | None = None) -> tuple[Path, str]:
    if data_dir is not None:
        return Path(data_dir).expanduser(), origin or "the data_dir argument"
    from_env = os.environ.get(DATA_ENV)
    if from_env:
        return Path(from_env).expanduser(), f"the {DATA_ENV} environment variable"
    return default_cache_dir(), "the user cache (default location)"


def cold_data_dir(data_dir=None) -> Path:
    """The folder the data is read from: ``data_dir``, else ``$SEMMAP_DATA``, else the user cache.

    The folder is not required to exist.

    Examples
    --------
    >>> cold_data_dir("/data/cold").as_posix()
    '/data/cold'
    """
    return _resolve(data_dir)[0]


# ------------------------------------------------------------------------- reading


def _read_arff(file: Path, leading: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Numeric columns ``leading + OBJECT_NAMES`` and the integer ``category`` column."""
    expected = leading + OBJECT_NAMES + ("category",)
    numeric = leading + OBJECT_NAMES
    table = read_arff(file, DataError)
    if table.names != expected:
        raise DataError(f"{file}: unexpected columns {list(table.names)}; expected {list(expected)}")
    not_numeric = [c for c in numeric if table.kind(c) != "numeric"]
    if not_numeric:
        raise DataError(f"{file}: columns {not_numeric} must be numeric")
    if table.n_rows == 0:
        raise DataError(f"{file}: no data rows")
    values = np.column_stack([table.values(c) for c in numeric]).astype(np.float64)
    categories = table.integers("category")
    if not np.all(np.isfinite(values)):
        row, col = np.argwhere(~np.isfinite(values))[0]
        raise DataError(f"{file}: missing or non-finite value in row {row + 1}, column {numeric[col]!r}")
    objects = values[:, len(leading):]
    if objects.min() < 0.0 or objects.max() > 1.0:
        row, col = np.argwhere((objects < 0.0) | (objects > 1.0))[0]
        raise DataError(
            f"{file}: certainty {objects[row, col]!r} in row {row + 1}, column {OBJECT_NAMES[col]!r} is outside [0, 1]"
        )
    return values, categories


def _read_true_clusters(file: Path, n_nodes: int) -> tuple[TrueCluster, ...]:
    """Parse a ``.true`` file: ``DIM=<m>;...`` then per cluster m flags, a count, the members."""
    lines = file.read_text(encoding="utf-8", errors="replace").splitlines()
    header = re.match(r"\s*DIM\s*=\s*(\d+)", lines[0]) if lines else None
    if header is None:
        raise DataError(f"{file}: first line must start with 'DIM=<number of dimensions>'")
    n_dims = int(header.group(1))
    if n_dims != len(OBJECT_NAMES):
        raise DataError(f"{file}: DIM={n_dims}, expected {len(OBJECT_NAMES)}")
    clusters = []
    for line_number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        try:
            fields = [int(token) for token in line.split()]
        except ValueError:
            raise DataError(f"{file}, line {line_number}: expected integers, got {line.strip()[:60]!r}") from None
        flags, counted, members = fields[:n_dims], fields[n_dims:n_dims + 1], fields[n_dims + 1:]
        if len(flags) < n_dims or not counted:
            raise DataError(f"{file}, line {line_number}: expected {n_dims} relevance flags and a member count")
        if any(f not in (0, 1) for f in flags):
            raise DataError(f"{file}, line {line_number}: relevance flags must be 0 or 1")
        if counted[0] != len(members):
            raise DataError(f"{file}, line {line_number}: member count {counted[0]} but {len(members)} members listed")
        if any(m < 0 or m >= n_nodes for m in members):
            raise DataError(f"{file}, line {line_number}: member index out of range for {n_nodes} nodes")
        clusters.append(TrueCluster(_frozen(np.array(flags, dtype=bool)), _frozen(np.array(members, dtype=np.int64))))
    return tuple(clusters)


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.ascontiguousarray(array)
    array.setflags(write=False)
    return array


def _existing_file(root: Path, source: str, fname: str) -> Path:
    if root.exists() and not root.is_dir():
        raise DataError(f"COLD-semCTG data folder {root} (from {source}) is a file, expected a folder. {_DOWNLOAD_HINT}")
    if not root.is_dir():
        raise DataError(f"COLD-semCTG data not found: folder {root} (from {source}) does not exist. {_DOWNLOAD_HINT}")
    file = root / fname
    if not file.is_file():
        raise DataError(f"COLD-semCTG file missing: {file} (data folder {root}, from {source}). {_DOWNLOAD_HINT}")
    return file


def load_sequence(name: str, data_dir=None, *, origin: str | None = None) -> Sequence:
    """Load one sequence: its path file, vertex file and ``.true`` file.

    Parameters
    ----------
    name : str
        A name of :func:`sequence_names`, e.g. ``"saarbrucken_2_cloudy_1"``.
    data_dir : path-like, optional
        Data folder; by default ``$SEMMAP_DATA``, else the user cache.
    origin : str, optional
        How error messages name ``data_dir`` (the command line passes ``"--data"``).

    Returns
    -------
    Sequence

    Raises
    ------
    InputError
        For an unknown name.
    DataError
        When the folder or a file is missing, or a file is malformed.

    Examples
    --------
    >>> load_sequence("freiburg_1_cloudy_1", data_dir="/nonexistent")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    semmap.io.cold.DataError: COLD-semCTG data not found: folder /nonexistent (from the data_dir argument) does not exist. ...
    """
    _check_name(name)
    root, source = _resolve(data_dir, origin)
    path_name, vertex_name, true_name = _files_of(name)
    path_file, vertex_file, true_file = (_existing_file(root, source, f) for f in (path_name, vertex_name, true_name))

    frames, frame_categories = _read_arff(path_file, ("x", "y"))
    node_objects, node_categories = _read_arff(vertex_file, ())
    if node_categories.min() < 0 or node_categories.max() >= N_CATEGORIES:
        raise DataError(f"{vertex_file}: categories must be global ids 0..{N_CATEGORIES - 1}")
    true_clusters = _read_true_clusters(true_file, node_objects.shape[0])

    site, path, weather, run = _NAME_PATTERN.fullmatch(name).groups()
    return Sequence(
        name=name,
        site=site,
        path=int(path),
        weather=weather,
        run=int(run),
        positions=_frozen(frames[:, :2]),
        objects=_frozen(frames[:, 2:]),
        object_names=OBJECT_NAMES,
        frame_categories=_frozen(frame_categories),
        node_objects=_frozen(node_objects),
        node_categories=_frozen(node_categories),
        true_clusters=true_clusters,
    )


def load_cold(data_dir=None, names=None, *, origin: str | None = None) -> list[Sequence]:
    """Load several sequences (by default all 18, in canonical order).

    Parameters
    ----------
    data_dir : path-like, optional
        Data folder; by default ``$SEMMAP_DATA``, else the user cache.
    names : str or iterable of str, optional
        Sequence names, returned in the order given, or the name of a sub-dataset
        (``"Both"``, ``"Freiburg"``, ``"Saarbrucken"``). Default: all sequences.
    origin : str, optional
        How error messages name ``data_dir`` (the command line passes ``"--data"``).

    Returns
    -------
    list of Sequence

    Examples
    --------
    >>> load_cold("/nonexistent", names="Freiburg")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    semmap.io.cold.DataError: COLD-semCTG data not found: ...
    """
    if names is None:
        names = SUBSETS["Both"]
    elif isinstance(names, str):
        names = sequence_names(names)
    else:
        names = [_check_name(n) for n in names]
    return [load_sequence(n, data_dir, origin=origin) for n in names]


def load_subset(subset: str, data_dir=None) -> list[Sequence]:
    """Load the sequences of a sub-dataset (``"Both"``, ``"Freiburg"`` or ``"Saarbrucken"``).

    Equivalent to ``load_cold(data_dir, sequence_names(subset))``.

    Examples
    --------
    >>> sequence_names("Freiburg")[:2]
    ('freiburg_1_cloudy_1', 'freiburg_1_night_1')
    >>> [s.name for s in load_subset("Freiburg", "cold-like")][:2]  # the simulated stand-in of write_cold
    ['freiburg_1_cloudy_1', 'freiburg_1_night_1']
    """
    return load_cold(data_dir, sequence_names(subset))


def _arff_number(value: float) -> str:
    return repr(float(value))  # the shortest text that reads back as the same float


def _write_arff(file: Path, relation: str, columns: tuple[str, ...], values: np.ndarray, categories) -> None:
    declared = ",".join(str(c) for c in sorted(set(categories.tolist())))
    lines = [f"@relation {relation}"] + [f"@attribute {c} real " for c in columns]
    lines += [f"@attribute category {{{declared}}}", "@data"]
    lines += [",".join(map(_arff_number, row)) + f",{int(c)}" for row, c in zip(values, categories)]
    file.write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_cold(dest, sequences) -> Path:
    """Write sequences in the published form of COLD-semCTG, for :func:`load_cold` to read.

    ``dest`` gets ``paths/`` (the frames) and ``vertices/`` (the node vectors and their
    ground truth, as ``.arff`` and ``.true``) under the data set's file names. Each
    sequence needs ``name`` (one of :func:`sequence_names`), ``positions`` (T, 2),
    ``objects`` (T, 18), ``frame_categories`` (T,), ``node_objects`` (K, 18) and
    ``node_categories`` (K,, global ids 0..10): a :class:`Sequence`, or the
    simulated stand-ins of :func:`semmap.sim.cold_like`. Files of other sequences
    already in ``dest`` are left alone; the registry's checksums are not written nor
    checked (they are those of the real files).

    Returns
    -------
    Path
        ``dest``.

    Examples
    --------
    A small simulated stand-in for the data set (what the examples of the
    experiments run on):

    >>> from semmap import sim
    >>> data = write_cold("simulated-cold", sim.cold_like(sequence_names()))
    >>> sorted(p.name for p in data.iterdir()), len(list((data / "vertices").iterdir()))
    (['paths', 'vertices'], 36)
    >>> seq = load_sequence("freiburg_1_cloudy_1", data)
    >>> seq.site, seq.path, seq.weather, seq.run, seq.objects.shape[1]
    ('freiburg', 1, 'cloudy', 1, 18)
    """
    root = Path(dest).expanduser()
    items = list(sequences)
    for seq in items:
        _check_name(seq.name)
        positions, objects = np.asarray(seq.positions, dtype=np.float64), np.asarray(seq.objects, dtype=np.float64)
        node_objects = np.asarray(seq.node_objects, dtype=np.float64)
        frame_categories = np.asarray(seq.frame_categories, dtype=np.int64)
        node_categories = np.asarray(seq.node_categories, dtype=np.int64)
        n, k = len(OBJECT_NAMES), node_objects.shape[0]
        if positions.shape != (objects.shape[0], 2) or objects.shape[1:] != (n,) or node_objects.shape[1:] != (n,) \
                or frame_categories.shape != (positions.shape[0],) or node_categories.shape != (k,):
            raise InputError(f"sequence {seq.name!r}: expected positions (T, 2), objects (T, {n}), "
                             f"frame_categories (T,), node_objects (K, {n}) and node_categories (K,)")
        if k and (node_categories.min() < 0 or node_categories.max() >= N_CATEGORIES):
            raise InputError(f"sequence {seq.name!r}: node categories must be global ids 0..{N_CATEGORIES - 1}")
        path_name, vertex_name, true_name = _files_of(seq.name)
        for sub in ("paths", "vertices"):
            (root / sub).mkdir(parents=True, exist_ok=True)
        _write_arff(root / path_name, Path(path_name).stem, ("x", "y") + OBJECT_NAMES,
                    np.column_stack([positions, objects]), frame_categories)
        _write_arff(root / vertex_name, Path(vertex_name).stem, OBJECT_NAMES, node_objects, node_categories)
        lines = [f"DIM={n};FILE={Path(vertex_name).stem}.csv"]
        for category in dict.fromkeys(node_categories.tolist()):  # in order of first appearance
            members = np.flatnonzero(node_categories == category).tolist()
            lines.append(" ".join(["1"] * n + [str(len(members))] + [str(m) for m in members]))
        (root / true_name).write_text("\n".join(lines) + "\n", encoding="utf-8")
    return root


# ------------------------------------------------------------------------ download


@contextlib.contextmanager
def _quiet_pooch():
    """Silence pooch's per-file "Downloading ..." messages for the duration."""
    import pooch

    logger = pooch.get_logger()
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        yield
    finally:
        logger.setLevel(level)


def _remove_empty_folders(folders: list[Path]) -> None:
    """Remove the folders of ``folders`` (created by a failed download) that are empty, innermost first."""
    for folder in sorted(folders, key=lambda p: len(p.parts), reverse=True):
        with contextlib.suppress(OSError):
            folder.rmdir()  # only succeeds on an empty folder


def download_cold(dest=None, base_url: str | None = None, progress: bool = False, echo=None) -> Path:
    """Download the COLD-semCTG files, checking each against its registered SHA-256.

    Files already present with the right checksum are not downloaded again, so a
    second call does no network access. A file is written only after its checksum
    matched (pooch downloads to a temporary file first); a corrupted download
    leaves nothing behind, and a failed one no empty folder.

    Parameters
    ----------
    dest : path-like, optional
        Target folder; by default the user cache (:func:`default_cache_dir`),
        where :func:`load_cold` looks when neither ``data_dir`` nor
        ``$SEMMAP_DATA`` is given. ``$SEMMAP_DATA`` is never written into
        unless it is passed here. ``paths/`` and ``vertices/`` are created in it.
    base_url : str, optional
        URL of a folder laid out like the authors' ``dataset/``: ``URL/ARFF/`` holds
        the path files, ``URL/Vertices/`` the vertex and ``.true`` files
        (:data:`MIRROR_LAYOUT`). By default ``$SEMMAP_DATA_URL``, else
        :data:`DEFAULT_URL` (raw GitHub files at the pinned commit).
    progress : bool, default False
        Show a progress bar over the files.
    echo : callable, optional
        Receives one line saying where the files come from and go to.

    Returns
    -------
    Path
        The data folder.

    Raises
    ------
    DownloadError
        A file could not be fetched (the message names its URL, and for an HTTP
        error the layout the mirror must have) or written.
    ChecksumError
        A downloaded file does not match the registry; it was discarded.

    Examples
    --------
    ``semmap data download`` calls ``download_cold(progress=True)`` (it needs the network;
    the folder it returns holds ``paths/`` and ``vertices/``). Without a server to
    answer, the error says which file could not be fetched (see :class:`DownloadError`;
    tests/test_datasets.py downloads from a server of its own on 127.0.0.1). A
    destination that cannot be a folder is refused before any network access:

    >>> open("not-a-folder", "w").close()
    >>> download_cold("not-a-folder")
    Traceback (most recent call last):
    ...
    semmap.io.cold.DownloadError: not-a-folder: is a file, expected a folder to download COLD-semCTG into
    """
    import pooch
    import requests
    from tqdm.auto import tqdm

    root = Path(dest).expanduser() if dest is not None else default_cache_dir()
    if root.exists() and not root.is_dir():
        raise DownloadError(f"{root}: is a file, expected a folder to download COLD-semCTG into")
    base = (base_url or os.environ.get(URL_ENV) or DEFAULT_URL).rstrip("/") + "/"
    registry = _registry()
    urls = {}
    for fname in registry:
        folder, file_name = fname.split("/", 1)
        urls[fname] = f"{base}{_REMOTE_FOLDERS[folder]}/{file_name}"
    if echo is not None:
        echo(f"downloading {len(registry)} COLD-semCTG files from {base} into {root}")
    # every folder this download may create, to remove again if it fails while they are empty
    new_folders = [p for p in (*reversed(root.parents), root, *(root / f for f in _REMOTE_FOLDERS))
                   if not p.exists()]
    fetcher = pooch.create(path=root, base_url=base, registry=registry, urls=urls, retry_if_failed=0)
    downloader = pooch.HTTPDownloader(progressbar=False, timeout=60)

    try:
        with _quiet_pooch():
            for fname in tqdm(registry, desc="COLD-semCTG", unit="file", disable=not progress):
                url = urls[fname]
                try:
                    fetcher.fetch(fname, downloader=downloader)
                except requests.exceptions.HTTPError as exc:
                    raise DownloadError(
                        f"could not download {url}: {exc}. A mirror given by --url / base_url / ${URL_ENV} "
                        f"must hold {MIRROR_LAYOUT.replace('URL/', base)}") from exc
                except requests.exceptions.RequestException as exc:
                    raise DownloadError(f"could not download {url}: {exc}") from exc
                except ValueError as exc:  # pooch's hash mismatch
                    raise ChecksumError(
                        f"{url}: the downloaded file does not match its SHA-256 in semmap/{_REGISTRY_RESOURCE} "
                        f"and was discarded ({exc})"
                    ) from exc
                except OSError as exc:
                    raise DownloadError(f"could not save {url} into {root}: {exc}") from exc
    except BaseException:
        _remove_empty_folders(new_folders)
        raise
    return root

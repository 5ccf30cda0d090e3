"""One reader of ARFF files, for the COLD-semCTG data and for object-vector files of a user's own.

:func:`read_arff` reads the published files' own plain form (numeric columns and
nominal columns of integers, comma-separated numbers only) with numpy's C parser:
``scipy.io.arff``'s module alone takes longer to import (0.25 s) than this takes to
read all 54 COLD files. Anything else (comments in the data, quotes, missing
values ``?``, sparse rows, spaces, strings, dates) goes to
:func:`scipy.io.arff.loadarff`, followed by :func:`check_arff_rows`, since
loadarff silently drops a data row's extra fields. Either way the caller gets an
:class:`ArffTable`, and every problem is one :class:`~semmap.exceptions.InputError`
(or the subclass the caller names) saying the file and, where known, the line.
"""
from __future__ import annotations

import io
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import InputError

__all__ = ["ArffTable", "read_arff", "check_arff_rows"]

_ATTRIBUTE = re.compile(r"@attribute\s+(\S+)\s+(\S.*?)\s*$", re.IGNORECASE)


@dataclass(frozen=True)
class ArffTable:
    """The columns of an ARFF file: ``names`` in file order, each one's ``kind``
    (``"numeric"``, ``"nominal"`` or another ARFF type) and its values: a float64
    array for a numeric column, the texts for any other (``values``); ``integers``
    reads a column of integer categories whatever its kind.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "a.arff"
    >>> _ = path.write_text("@relation r\\n@attribute x numeric\\n@attribute c {0,1}\\n@data\\n0.5,1\\n2,0\\n")
    >>> table = read_arff(path)
    >>> table.names, table.kinds, table.values("x").tolist(), table.integers("c").tolist()
    (('x', 'c'), ('numeric', 'nominal'), [0.5, 2.0], [1, 0])
    """

    path: Path
    names: tuple
    kinds: tuple
    columns: dict
    n_rows: int
    error: type = InputError

    def kind(self, name: str) -> str:
        return self.kinds[self.names.index(name)]

    def values(self, name: str):
        """A numeric column as float64, any other as a list of texts."""
        column = self.columns[name]
        if self.kind(name) != "numeric" and isinstance(column, np.ndarray):  # the plain form's integer categories
            return [str(int(v)) for v in column]
        return column

    def integers(self, name: str) -> np.ndarray:
        """A column of integer categories (nominal or numeric) as int64."""
        column, kind = self.columns[name], self.kind(name)
        if kind == "nominal" and isinstance(column, np.ndarray):  # the plain form checked them already
            return column.astype(np.int64)
        if kind == "nominal":
            bad = [t for t in column if not t.strip().lstrip("-").isdigit()]
            if bad:
                raise self.error(f"{self.path}: {name} values must be integers, found {bad[0]!r}")
            return np.array([int(t) for t in column], dtype=np.int64)
        if kind == "numeric":
            if not np.all(np.isfinite(column)) or np.any(column != np.round(column)):
                raise self.error(f"{self.path}: {name} values must be integers")
            return column.astype(np.int64)
        raise self.error(f"{self.path}: {name} column must be nominal or numeric, got {kind}")


def read_arff(path, error: type[InputError] = InputError) -> ArffTable:
    """Read the ARFF file ``path`` (see the module docstring); ``error`` is the
    :class:`~semmap.exceptions.InputError` subclass every problem raises.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "bad.arff"
    >>> _ = path.write_text("@relation r\\n@attribute x numeric\\n@data\\nhigh\\n")
    >>> read_arff(path)
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: ...bad.arff: not a readable ARFF file (could not convert string to float: 'high')
    """
    path = Path(path)
    table = _read_plain(path, error)
    return table if table is not None else _read_general(path, error)


def _read_plain(path: Path, error) -> ArffTable | None:
    """The published files' own form, or None for anything else."""
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        return None
    header, sep, body = text.partition("@data\n")
    if not sep or any(c in body for c in "%'\"?{ \t\r@"):
        return None
    names, kinds, allowed = [], [], {}
    for line in header.splitlines():
        line = line.strip()
        if not line or line.lower().startswith("@relation"):
            continue
        match = _ATTRIBUTE.fullmatch(line)
        if match is None:
            return None
        name, kind = match.group(1), match.group(2)
        if kind.lower() in ("real", "numeric"):
            kinds.append("numeric")
        elif kind.startswith("{") and kind.endswith("}"):
            values = [v.strip() for v in kind[1:-1].split(",")]
            if not all(v.lstrip("-").isdigit() and str(int(v)) == v for v in values):
                return None
            allowed[name] = [int(v) for v in values]
            kinds.append("nominal")
        else:
            return None
        names.append(name)
    rows = body.split()
    n = len(names)
    if not rows or not n or len(set(names)) != n or any(row.count(",") != n - 1 for row in rows):
        return None
    try:  # numpy's C parser: the same correctly rounded doubles as float(), 7x faster
        table = np.loadtxt(io.StringIO(body), delimiter=",", dtype=np.float64, ndmin=2)
    except ValueError:
        return None
    if table.shape != (len(rows), n):
        return None
    columns = {}
    for k, name in enumerate(names):
        column = np.ascontiguousarray(table[:, k])
        if name in allowed and not np.isin(column, allowed[name]).all():
            return None
        columns[name] = column
    return ArffTable(path, tuple(names), tuple(kinds), columns, len(rows), error)


def _read_general(path: Path, error) -> ArffTable:
    from scipy.io import arff

    try:
        data, meta = arff.loadarff(path)
    except Exception as exc:  # scipy's parser raises many kinds (and IndexError on a short row)
        raise error(f"{path}: not a readable ARFF file ({exc})") from None
    names = tuple(meta.names())
    check_arff_rows(path, len(names), error)
    kinds = tuple(meta[name][0] for name in names)
    columns = {}
    for name, kind in zip(names, kinds):
        if kind == "numeric":
            columns[name] = np.asarray(data[name], dtype=np.float64)
        else:
            columns[name] = [v.decode() if isinstance(v, bytes) else str(v) for v in data[name]]
    return ArffTable(path, names, kinds, columns, int(data.shape[0]), error)


def _count_fields(line: str, delimiter: str) -> int:
    """Fields of one (stripped) ARFF data line; ``'...'`` and ``"..."`` values may hold the delimiter."""
    if "'" not in line and '"' not in line:
        return line.count(delimiter) + 1
    n, quote, escaped, field_start = 1, None, False, True
    for ch in line:
        if quote is not None:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == quote:
                quote = None
        elif ch == delimiter:
            n += 1
            field_start = True
        elif field_start and ch in "'\"":
            quote, field_start = ch, False
        elif not ch.isspace():
            field_start = False
    return n


def check_arff_rows(path, n_attributes: int, error: type[InputError] = InputError) -> None:
    """Raise unless every data line of the ARFF file ``path`` has ``n_attributes`` fields.

    :func:`scipy.io.arff.loadarff` silently drops the extra fields of a data row (and
    gives no line numbers), so a misaligned row would go unnoticed; call this after it
    parsed the file, with the number of attributes it found. Lines up to ``@data``,
    comments (``%``) and blank lines are skipped, as loadarff does; fields are split at
    the delimiter of the first data line (``,`` or a tab), outside quoted values.

    Raises
    ------
    InputError (or ``error``, a subclass)
        A data line with another number of fields; the message names the file, the
        line number and both counts.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "a.arff"
    >>> _ = path.write_text("@relation r\\n@attribute x numeric\\n@attribute y numeric\\n@data\\n1,2\\n3\\n")
    >>> check_arff_rows(path, 2)
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: ...
    """
    delimiter = None
    in_data = False
    with open(path, encoding="utf-8", errors="replace") as lines:
        for number, raw in enumerate(lines, start=1):
            if not in_data:
                in_data = raw.lstrip().lower().startswith("@data")
                continue
            line = raw.strip()
            if not line or raw.startswith("%"):
                continue
            if delimiter is None:
                delimiter = "," if "," in line or "\t" not in line else "\t"
            n_fields = _count_fields(line, delimiter)
            if n_fields != n_attributes:
                raise error(f"{path}, line {number}: {n_fields} fields, header has {n_attributes} attributes")

"""Object vectors already known: :class:`ObjectVectorSource` reads ARFF or CSV tables, :class:`VectorWriter`
writes the recognized frames of a recording as one (recognize once, map many times)."""
from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...core.validation import existing_file
from ...exceptions import InputError
from ..arff import read_arff
from .records import Frame, Source
from .stamps import ns_to_text, seconds_to_ns, text_to_ns
from .tables import CATEGORY_COLUMN, TIMESTAMP_COLUMNS, parse_number, read_csv


def _as_category(values: list[str]) -> list[int | str]:
    """Category labels as ints when all are integers, else as stripped strings."""
    stripped = [v.strip() for v in values]
    try:
        return [int(v) for v in stripped]
    except ValueError:
        return stripped


class ObjectVectorSource(Source):
    """Positions with known object vectors, from an ARFF or CSV file.

    Columns (case-insensitive for the reserved names): ``x``, ``y``, then one numeric
    column per object (their names are the object names, in file order), an optional
    ``category`` (kept on each frame as an int when all values are integers, else a
    string) and an optional ``timestamp`` (or ``time``; otherwise the row index is the
    time). Rows are yielded in file order. The COLD-semCTG ``paths/*.arff`` files have
    this layout.

    Parameters
    ----------
    path : str or Path
        ``.arff`` file (read with :func:`semmap.io.arff.read_arff`) or ``.csv`` file with
        a header row.

    Raises
    ------
    InputError
        Missing or unreadable file, missing ``x``/``y``, no object column, a
        non-numeric column, or a missing, non-numeric or out-of-[0, 1] value (the
        message names the row and column).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> table = pathlib.Path(tempfile.mkdtemp()) / "tour.csv"
    >>> _ = table.write_text("x,y,stove,desk\\n0.0,0.0,0.9,0.0\\n0.5,0.0,0.8,0.1\\n")
    >>> frames = list(ObjectVectorSource(table))
    >>> frames[1].position.tolist(), frames[1].objects.tolist()
    ([0.5, 0.0], [0.8, 0.1])
    """

    kind = "objects"

    def __init__(self, path: str | Path):
        super().__init__()
        self.path = existing_file(path)
        if self.path.suffix.lower() == ".arff":
            header, columns, lines = self._read_arff()
        else:
            header, columns, lines = self._read_csv()
        self._build(header, columns, lines)

    def _read_arff(self):
        table = read_arff(self.path)
        columns: dict[str, Any] = {name: table.values(name) for name in table.names}
        # a parsed ARFF file gives no line numbers; report data rows 1-based.
        lines = [f"data row {i + 1}" for i in range(table.n_rows)]
        return list(table.names), columns, lines

    def _read_csv(self):
        header, rows = read_csv(self.path)
        columns: dict[str, Any] = {name: [fields[k] for _, fields in rows] for k, name in enumerate(header)}
        lines = [f"line {line}" for line, _ in rows]
        return header, columns, lines

    def _build(self, header: list[str], columns: dict[str, Any], lines: list[str]) -> None:
        lowered = {h.lower(): h for h in header}
        missing = [c for c in ("x", "y") if c not in lowered]
        if missing:
            raise InputError(f"{self.path}: missing column(s) {missing}; columns are {header}")
        if not lines:
            raise InputError(f"{self.path}: no rows")
        time_name = next((lowered[c] for c in TIMESTAMP_COLUMNS if c in lowered), None)
        category_name = lowered.get(CATEGORY_COLUMN)
        reserved = {lowered["x"], lowered["y"], time_name, category_name}
        object_columns = [h for h in header if h not in reserved]
        if not object_columns:
            raise InputError(f"{self.path}: no object columns besides {sorted(n for n in reserved if n)}")

        def numeric(name: str, check_unit: bool) -> np.ndarray:
            values = columns[name]
            if isinstance(values, np.ndarray):
                array = values
                bad = np.flatnonzero(~np.isfinite(array))
                if bad.size:
                    raise InputError(f"{self.path}, {lines[bad[0]]}: column '{name}' is missing or not finite")
            else:
                if all(isinstance(v, str) for v in values) and self.path.suffix.lower() == ".arff":
                    raise InputError(f"{self.path}: column '{name}' is not numeric")
                array = np.array([parse_number(v, f"{self.path}, {line}", name)
                                  for v, line in zip(values, lines)])
            if check_unit:
                bad = np.flatnonzero((array < 0.0) | (array > 1.0))
                if bad.size:
                    raise InputError(
                        f"{self.path}, {lines[bad[0]]}: column '{name}' value {float(array[bad[0]])!r} "
                        f"is outside [0, 1] (object certainties)"
                    )
            return array

        self.object_names = tuple(object_columns)
        self.positions = np.column_stack([numeric(lowered["x"], False), numeric(lowered["y"], False)])
        self.objects = np.column_stack([numeric(name, True) for name in object_columns])
        self.times = (numeric(time_name, False) if time_name is not None
                      else np.arange(len(lines), dtype=np.float64))
        #: The timestamps as exact integer nanoseconds (the decimal text of a CSV, read
        #: without passing through a float), or None without a timestamp column.
        self.stamps_ns: list[int] | None = None
        if time_name is not None:
            values = columns[time_name]
            exact = ([text_to_ns(v) for v in values] if not isinstance(values, np.ndarray) else
                     [seconds_to_ns(float(v)) for v in values])
            self.stamps_ns = exact if all(v is not None for v in exact) else [seconds_to_ns(t) for t in self.times]
        self.categories: list[int | str] | None = None
        if category_name is not None:
            values = columns[category_name]
            if isinstance(values, np.ndarray):
                values = [repr(float(v)) if not float(v).is_integer() else str(int(v)) for v in values]
            self.categories = _as_category(values)
        self._lines = lines

    @property
    def description(self) -> str:
        return f"{len(self)} object vectors ({len(self.object_names)} objects) from {self.path}"

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    def _frames(self) -> Iterator[Frame]:
        for i in range(len(self)):
            yield Frame(
                float(self.times[i]),
                self.positions[i].copy(),
                objects=self.objects[i].copy(),
                category=None if self.categories is None else self.categories[i],
                origin=f"{self.path.name}, {self._lines[i]}",
                stamp_ns=None if self.stamps_ns is None else self.stamps_ns[i],
            )


class VectorWriter:
    """Writes recognized frames as a CSV table :class:`ObjectVectorSource` reads back.

    Columns ``timestamp, x, y`` and one per object; every number is written with
    ``repr`` (the shortest text that reads back as the same float64), so mapping
    from the file gives the very model mapping from the images gave, and a frame's
    integer-nanosecond stamp (:attr:`Frame.stamp_ns`) as exact decimal seconds, so
    that the outputs of a mapping from the file carry the recording's stamps. The table is
    written to ``PATH.part`` and renamed to ``path`` by :meth:`close`; after an
    error (:meth:`discard`) an existing ``path`` is left as it was.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "recognized.csv"
    >>> with VectorWriter(path, ("desk", "stove")) as out:
    ...     out.write(Frame(0.5, np.array([1.0, 2.0]), objects=np.array([0.25, 1 / 3])))
    >>> print(path.read_text().strip())
    timestamp,x,y,desk,stove
    0.5,1.0,2.0,0.25,0.3333333333333333
    >>> bool(ObjectVectorSource(path).objects[0, 1] == 1 / 3)
    True
    """

    def __init__(self, path: str | Path, object_names: Sequence[str]):
        self.path = Path(path)
        reserved = {"x", "y", *TIMESTAMP_COLUMNS, CATEGORY_COLUMN}
        clash = [n for n in object_names if n.lower() in reserved or "," in n or '"' in n]
        if clash:
            raise InputError(f"object names {clash} cannot be columns of a vector table")
        self.object_names = tuple(object_names)
        self._part = self.path.with_name(self.path.name + ".part")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self._part, "w", encoding="utf-8", newline="")
        except OSError as exc:
            raise InputError(f"{self.path}: cannot write ({exc})") from None
        self._file.write(",".join(("timestamp", "x", "y") + self.object_names) + "\n")
        self.rows = 0

    def write(self, frame: Frame) -> None:
        stamp = ns_to_text(frame.stamp_ns) if frame.stamp_ns is not None else repr(float(frame.timestamp))
        values = (*frame.position, *frame.objects)
        self._file.write(",".join((stamp, *(repr(float(v)) for v in values))) + "\n")
        self.rows += 1

    def close(self) -> Path:
        """Finish the table: ``PATH.part`` becomes ``path``."""
        if not self._file.closed:
            self._file.close()
            os.replace(self._part, self.path)
        return self.path

    def discard(self) -> None:
        """Drop what was written; ``path`` stays as it was."""
        if not self._file.closed:
            self._file.close()
            self._part.unlink(missing_ok=True)

    def __enter__(self) -> "VectorWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.discard()

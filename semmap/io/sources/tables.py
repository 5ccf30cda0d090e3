"""CSV tables: the pose tables of image folders and the columns every table shares."""
from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...core.validation import existing_file
from ...exceptions import InputError

TIMESTAMP_COLUMNS = ("timestamp", "time")


FILE_COLUMNS = ("file", "filename")


CATEGORY_COLUMN = "category"


def parse_number(text: str, where: str, column: str) -> float:
    value = text.strip()
    if not value:
        raise InputError(f"{where}: column '{column}' is empty")
    try:
        number = float(value)
    except ValueError:
        raise InputError(f"{where}: column '{column}' is not a number: {value!r}") from None
    if not math.isfinite(number):
        raise InputError(f"{where}: column '{column}' is not finite: {value!r}")
    return number


def read_csv(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header (stripped) and ``(line number, fields)`` rows; blank and ``#`` lines skipped."""
    existing_file(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read ({exc})") from None
    reader = csv.reader(io.StringIO(text))
    header: list[str] | None = None
    rows: list[tuple[int, list[str]]] = []
    try:
        for fields in reader:
            if not fields or all(not f.strip() for f in fields) or fields[0].lstrip().startswith("#"):
                continue
            if header is None:
                header = [f.strip() for f in fields]
                continue
            if len(fields) != len(header):
                raise InputError(
                    f"{path}, line {reader.line_num}: {len(fields)} fields, "
                    f"header has {len(header)}"
                )
            rows.append((reader.line_num, fields))
    except csv.Error as exc:
        raise InputError(f"{path}, line {reader.line_num}: {exc}") from None
    if header is None:
        raise InputError(f"{path}: empty file (no header)")
    lowered = [h.lower() for h in header]
    duplicated = sorted({h for h in lowered if lowered.count(h) > 1})
    if duplicated:
        raise InputError(f"{path}: duplicate columns {duplicated}")
    return header, rows


def find_column(header: list[str], names: Sequence[str]) -> int | None:
    lowered = [h.lower() for h in header]
    for name in names:
        if name in lowered:
            return lowered.index(name)
    return None


@dataclass
class PoseTable:
    """A pose table read by :func:`read_pose_table`.

    ``times`` is None without a timestamp column, ``files`` None without a file column;
    ``lines[i]`` is the line number of row i in ``path``.
    """

    path: Path
    positions: np.ndarray
    times: np.ndarray | None
    files: list[str] | None
    lines: list[int]

    def label(self, i: int) -> str:
        return f"{self.path.name}, line {self.lines[i]}"


def read_pose_table(path: str | Path) -> PoseTable:
    """Read a pose table CSV.

    The file has a header row. Columns (case-insensitive): ``x`` and ``y``
    (required), ``timestamp`` (or ``time``) and/or ``file`` (or ``filename``) — at
    least one of those two unless the images are paired in sorted order. Other
    columns are ignored. Blank lines and lines starting with ``#`` are skipped.

    Raises
    ------
    InputError
        Missing file or column, a row with the wrong number of fields, an empty or
        non-numeric ``x``, ``y`` or ``timestamp``, or no rows.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "poses.csv"
    >>> _ = path.write_text("file,x,y\\na.png,0.0,0.0\\nb.png,0.3,0.1\\n")
    >>> table = read_pose_table(path)
    >>> table.files, table.positions.tolist(), table.times
    (['a.png', 'b.png'], [[0.0, 0.0], [0.3, 0.1]], None)
    """
    path = Path(path)
    header, rows = read_csv(path)
    ix, iy = find_column(header, ["x"]), find_column(header, ["y"])
    missing = [name for name, i in (("x", ix), ("y", iy)) if i is None]
    if missing:
        raise InputError(f"{path}: missing column(s) {missing}; header is {header}")
    it = find_column(header, TIMESTAMP_COLUMNS)
    i_file = find_column(header, FILE_COLUMNS)
    if not rows:
        raise InputError(f"{path}: no pose rows")
    positions = np.empty((len(rows), 2))
    times = np.empty(len(rows)) if it is not None else None
    files: list[str] | None = [] if i_file is not None else None
    lines = []
    for k, (line, fields) in enumerate(rows):
        where = f"{path}, line {line}"
        positions[k, 0] = parse_number(fields[ix], where, header[ix])
        positions[k, 1] = parse_number(fields[iy], where, header[iy])
        if times is not None:
            times[k] = parse_number(fields[it], where, header[it])
        if files is not None:
            name = fields[i_file].strip()
            if not name:
                raise InputError(f"{where}: column '{header[i_file]}' is empty")
            files.append(name)
        lines.append(line)
    return PoseTable(path, positions, times, files, lines)

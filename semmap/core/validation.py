"""Input validation at the public boundary (done once, before any state changes).

Kernels trust their inputs; every public method converts and checks its
arguments here first, so a rejected call raises :class:`~semmap.InputError`
naming the problem and leaves the model untouched.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..exceptions import InputError

__all__ = [
    "MAX_ABS_VALUE",
    "as_vector",
    "as_matrix",
    "as_position",
    "as_positions",
    "as_certainties",
    "as_certainty_matrix",
    "existing_file",
]

#: Largest magnitude accepted for a coordinate or feature. Beyond it the squared
#: distances of equations (1) and (8) of docs/method.md would overflow to inf and poison the model with NaN.
MAX_ABS_VALUE = 1e100


def _numeric(a, what: str) -> np.ndarray:
    """``a`` as a C-contiguous float64 array; no copy when it already is one
    (the kernels only read their inputs, and what they keep they copy)."""
    try:
        arr = np.asarray(a)
    except Exception as exc:  # ragged lists and the like
        raise InputError(f"{what}: cannot be read as a numeric array ({exc})") from None
    if arr.dtype.kind not in "fiu":
        raise InputError(f"{what}: expected real numbers, got dtype {arr.dtype}")
    return np.asarray(arr, dtype=np.float64, order="C")  # keeps 0-d input 0-d


def _check_finite(arr: np.ndarray, what: str) -> None:
    # one reduction on the happy path: NaN makes the comparison false, inf exceeds the bound
    if arr.size == 0 or np.abs(arr).max() <= MAX_ABS_VALUE:
        return
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InputError(f"{what}: contains NaN or inf (first at index {tuple(int(i) for i in bad)})")
    if arr.size and np.max(np.abs(arr)) > MAX_ABS_VALUE:
        raise InputError(f"{what}: magnitude above {MAX_ABS_VALUE:g} is not supported")


def as_vector(x, what: str, dim: int | None = None, check_finite: bool = True) -> np.ndarray:
    """``x`` as a finite 1-D float64 array, of length ``dim`` when given.

    Examples
    --------
    >>> as_vector((1, 2), "x")
    array([1., 2.])
    >>> as_vector([1.0, float("nan")], "x")
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: x: contains NaN or inf (first at index (1,))
    """
    arr = _numeric(x, what)
    if arr.ndim != 1:
        raise InputError(f"{what}: expected a 1-D vector, got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise InputError(f"{what}: empty vector")
    if dim is not None and arr.shape[0] != dim:
        raise InputError(f"{what}: expected dimension {dim}, got {arr.shape[0]}")
    if check_finite:
        _check_finite(arr, what)
    return arr


def as_matrix(X, what: str, dim: int | None = None, allow_empty: bool = False,
              check_finite: bool = True) -> np.ndarray:
    """``X`` as a finite 2-D float64 C-contiguous array with ``dim`` columns when given.

    Examples
    --------
    >>> as_matrix([[1, 2], [3, 4]], "X", dim=2).flags.c_contiguous
    True
    >>> as_matrix([1, 2], "X")
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: X: expected a 2-D array (samples x dimensions), got shape (2,)
    """
    arr = _numeric(X, what)
    if arr.ndim != 2:
        raise InputError(f"{what}: expected a 2-D array (samples x dimensions), got shape {arr.shape}")
    if arr.shape[0] == 0 and not allow_empty:
        raise InputError(f"{what}: no samples")
    if arr.shape[1] == 0:
        raise InputError(f"{what}: zero dimensions")
    if dim is not None and arr.shape[1] != dim:
        raise InputError(f"{what}: expected dimension {dim}, got {arr.shape[1]}")
    if check_finite:
        _check_finite(arr, what)
    return arr


#: IEEE-754 bits of 1.0. For float64 x, ``0 <= bits(x) <= _ONE_BITS`` holds exactly
#: for x in [+0.0, 1.0]: negative numbers (and -0.0) have the sign bit set, and
#: NaN, inf and numbers above 1 have larger bit patterns.
_ONE_BITS = np.uint64(0x3FF0000000000000)


def _check_certainties(arr: np.ndarray, what: str) -> None:
    """Certainties in [0, 1]; the range check also rules out NaN and inf."""
    # one pass over the data on the happy path (a streamed array is usually not in
    # cache: a second pass costs as much as the first); -0.0 takes the slow path
    if arr.size == 0 or arr.view(np.uint64).max() <= _ONE_BITS:
        return
    if arr.min() >= 0.0 and arr.max() <= 1.0:
        return
    _check_finite(arr, what)  # names NaN / inf first
    idx = np.argwhere((arr < 0.0) | (arr > 1.0))[0]
    raise InputError(f"{what}: certainty {float(arr[tuple(idx)])!r} at index {tuple(int(i) for i in idx)} is outside [0, 1]")


def as_position(p) -> np.ndarray:
    """A position: a finite float64 vector of length 2.

    Examples
    --------
    >>> as_position([1, 2.5])
    array([1. , 2.5])
    >>> as_position([1.0, 2.0, 3.0])
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: position: expected dimension 2, got 3
    """
    return as_vector(p, "position", dim=2)


def as_positions(P) -> np.ndarray:
    """Positions: a finite float64 matrix of shape (samples, 2).

    Examples
    --------
    >>> as_positions([[0, 0], [0.5, 1]]).shape
    (2, 2)
    """
    return as_matrix(P, "positions", dim=2)


def as_certainties(r, dim: int | None = None) -> np.ndarray:
    """Object certainties: a float64 vector (of length ``dim`` when given) in [0, 1].

    Examples
    --------
    >>> as_certainties([0.0, 0.25, 1.0])
    array([0.  , 0.25, 1.  ])
    >>> as_certainties([0.5, 1.5])
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: objects: certainty 1.5 at index (1,) is outside [0, 1]
    """
    arr = as_vector(r, "objects", dim=dim, check_finite=False)
    _check_certainties(arr, "objects")
    return arr


def as_certainty_matrix(R, dim: int | None = None) -> np.ndarray:
    """Object certainties of many samples: a float64 matrix (samples, ``dim``) in [0, 1].

    Examples
    --------
    >>> as_certainty_matrix([[0.0, 1.0], [0.5, 0.5]], dim=2).shape
    (2, 2)
    """
    arr = as_matrix(R, "objects", dim=dim, check_finite=False)
    _check_certainties(arr, "objects")
    return arr


def existing_file(path, what: str = "file", error: type[InputError] = InputError) -> Path:
    """``path`` as a Path when it is an existing file; else ``error`` saying which
    is wrong (missing, or a folder where a file was expected).

    Examples
    --------
    >>> existing_file("/", "pose table")
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: /: is a folder, expected a pose table
    """
    path = Path(path)
    if path.is_dir():
        raise error(f"{path}: is a folder, expected a {what}")
    if not path.is_file():
        raise error(f"{path}: {what} not found")
    return path

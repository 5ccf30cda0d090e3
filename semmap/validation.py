"""Input validation at the public boundary (done once, before any state changes).

Kernels trust their inputs; every public method converts and checks its
arguments here first, so a rejected call raises :class:`~semmap.InputError`
naming the problem and leaves the model untouched.
"""
from __future__ import annotations

import numpy as np

from .exceptions import InputError

__all__ = [
    "MAX_ABS_VALUE",
    "as_vector",
    "as_matrix",
    "as_position",
    "as_positions",
    "as_certainties",
    "as_certainty_matrix",
]

#: Largest magnitude accepted for a coordinate or feature. Beyond it the squared
#: distances of SPEC §2/§3 would overflow to inf and poison the model with NaN.
MAX_ABS_VALUE = 1e100


def _numeric(a, what: str) -> np.ndarray:
    try:
        arr = np.asarray(a)
    except Exception as exc:  # ragged lists and the like
        raise InputError(f"{what}: cannot be read as a numeric array ({exc})") from None
    if arr.dtype.kind not in "fiu":
        raise InputError(f"{what}: expected real numbers, got dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=True)
    return arr


def _check_finite(arr: np.ndarray, what: str) -> None:
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InputError(f"{what}: contains NaN or inf (first at index {tuple(int(i) for i in bad)})")
    if arr.size and np.max(np.abs(arr)) > MAX_ABS_VALUE:
        raise InputError(f"{what}: magnitude above {MAX_ABS_VALUE:g} is not supported")


def as_vector(x, what: str, dim: int | None = None) -> np.ndarray:
    """A finite 1-D float64 copy of ``x``, of length ``dim`` when given."""
    arr = _numeric(x, what)
    if arr.ndim != 1:
        raise InputError(f"{what}: expected a 1-D vector, got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise InputError(f"{what}: empty vector")
    if dim is not None and arr.shape[0] != dim:
        raise InputError(f"{what}: expected dimension {dim}, got {arr.shape[0]}")
    _check_finite(arr, what)
    return arr


def as_matrix(X, what: str, dim: int | None = None, allow_empty: bool = False) -> np.ndarray:
    """A finite 2-D float64 C-contiguous copy of ``X`` with ``dim`` columns when given."""
    arr = _numeric(X, what)
    if arr.ndim != 2:
        raise InputError(f"{what}: expected a 2-D array (samples x dimensions), got shape {arr.shape}")
    if arr.shape[0] == 0 and not allow_empty:
        raise InputError(f"{what}: no samples")
    if arr.shape[1] == 0:
        raise InputError(f"{what}: zero dimensions")
    if dim is not None and arr.shape[1] != dim:
        raise InputError(f"{what}: expected dimension {dim}, got {arr.shape[1]}")
    _check_finite(arr, what)
    return np.ascontiguousarray(arr)


def _check_certainties(arr: np.ndarray, what: str) -> None:
    if arr.size and (arr.min() < 0.0 or arr.max() > 1.0):
        idx = np.argwhere((arr < 0.0) | (arr > 1.0))[0]
        v = arr[tuple(idx)]
        raise InputError(
            f"{what}: certainty {v!r} at index {tuple(int(i) for i in idx)} is outside [0, 1]"
        )


def as_position(p) -> np.ndarray:
    return as_vector(p, "position", dim=2)


def as_positions(P) -> np.ndarray:
    return as_matrix(P, "positions", dim=2)


def as_certainties(r, dim: int | None = None) -> np.ndarray:
    arr = as_vector(r, "objects", dim=dim)
    _check_certainties(arr, "objects")
    return arr


def as_certainty_matrix(R, dim: int | None = None) -> np.ndarray:
    arr = as_matrix(R, "objects", dim=dim)
    _check_certainties(arr, "objects")
    return arr

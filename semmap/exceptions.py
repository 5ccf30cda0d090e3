"""Errors raised by semmap.

Every rejected input raises :class:`InputError`, a :class:`ValueError`, whose
message names the problem; the model is left exactly as it was before the call.
"""
from __future__ import annotations

__all__ = ["InputError", "NotFittedError", "ModelFileError", "ModelLockedError", "StaleModelError"]


class InputError(ValueError):
    """An input was rejected (wrong shape or dimension, NaN/inf, value out of range,
    empty input, unknown environment or node). The model is unchanged."""


class NotFittedError(InputError, AttributeError):
    """The model has not learned anything yet, so it cannot answer."""


class ModelFileError(InputError):
    """A saved model file is missing, truncated, corrupted or of an unknown version."""


class ModelLockedError(InputError):
    """A model file is held by another process (or another holder in this one) that
    is changing it; its message names the holder. Nothing was read or written."""


class StaleModelError(ModelLockedError):
    """A save was refused because another process saved the file since this model
    read (or last saved) it: writing would silently overwrite that work. The
    model in memory is unchanged; save it to another path, or load the file again."""

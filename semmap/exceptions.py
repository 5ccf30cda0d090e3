"""Errors raised by semmap.

Every rejected input raises :class:`InputError`, a :class:`ValueError`, whose
message names the problem; the model is left exactly as it was before the call.
"""
from __future__ import annotations

__all__ = ["InputError", "NotFittedError", "ModelFileError"]


class InputError(ValueError):
    """An input was rejected (wrong shape or dimension, NaN/inf, value out of range,
    empty input, unknown environment or node). The model is unchanged."""


class NotFittedError(InputError, AttributeError):
    """The model has not learned anything yet, so it cannot answer."""


class ModelFileError(InputError):
    """A saved model file is missing, truncated, corrupted or of an unknown version."""

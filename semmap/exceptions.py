"""Errors raised by semmap.

Every rejected input raises :class:`InputError`, a :class:`ValueError`, whose
message names the problem; the model is left exactly as it was before the call.
"""
from __future__ import annotations

__all__ = ["InputError", "NotFittedError", "ModelFileError", "ModelLockedError", "StaleModelError"]


class InputError(ValueError):
    """An input was rejected (wrong shape or dimension, NaN/inf, value out of range,
    empty input, unknown environment or node). The model is unchanged.

    Examples
    --------
    >>> import semmap
    >>> try:
    ...     semmap.TopologicalMap(a_t=0.5, e=0.1, s_t=3).learn_one([0.0, 0.0], [2.0])
    ... except semmap.InputError as error:
    ...     print(error)
    objects: certainty 2.0 at index (0,) is outside [0, 1]
    >>> issubclass(semmap.InputError, ValueError)
    True
    """


class NotFittedError(InputError, AttributeError):
    """The model has not learned anything yet, so it cannot answer.

    Examples
    --------
    >>> import semmap
    >>> model = semmap.OLARFDSSOM(a_t=0.9, lp=0.1, beta=0.01, maxcomp=10, e_b=0.1, e_n=0.01, s=0.05, c=0.1)
    >>> try:
    ...     model.predict_one([0.5, 0.5])
    ... except semmap.NotFittedError as error:
    ...     print(type(error).__name__)
    NotFittedError
    """


class ModelFileError(InputError):
    """A saved model file is missing, truncated, corrupted or of an unknown version.

    Examples
    --------
    >>> import semmap
    >>> try:
    ...     semmap.SemanticMapper.load("no-such-file.semmap")
    ... except semmap.ModelFileError as error:
    ...     print(error)
    no-such-file.semmap: model file not found
    """


class ModelLockedError(InputError):
    """A model file is held by another process (or another holder in this one) that
    is changing it; its message names the holder. Nothing was read or written.

    Examples
    --------
    >>> import os, tempfile, semmap
    >>> from semmap.core.persistence import model_lock
    >>> path = os.path.join(tempfile.mkdtemp(), "robot.semmap")
    >>> with model_lock(path, owner="semmap serve"):
    ...     try:
    ...         with model_lock(path, owner="semmap map"):
    ...             pass
    ...     except semmap.ModelLockedError as error:
    ...         print("refused:", "semmap serve" in str(error))
    refused: True
    """


class StaleModelError(ModelLockedError):
    """A save was refused because another process saved the file since this model
    read (or last saved) it: writing would silently overwrite that work. The
    model in memory is unchanged; save it to another path, or load the file again.

    Examples
    --------
    >>> import os, tempfile, semmap
    >>> path = os.path.join(tempfile.mkdtemp(), "robot.semmap")
    >>> first = semmap.SemanticMapper("A")
    >>> _ = first.new_environment("lab")
    >>> _ = first.save(path)
    >>> second = semmap.SemanticMapper.load(path)
    >>> _ = first.observe([0.0, 0.0], [1.0]); _ = first.save(path)   # the file moves on
    >>> _ = second.observe([5.0, 0.0], [1.0])
    >>> try:
    ...     second.save(path)          # would overwrite what `first` saved
    ... except semmap.exceptions.StaleModelError:
    ...     print("refused")
    refused
    """

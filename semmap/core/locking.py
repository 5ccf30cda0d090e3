"""A re-entrant lock per model object, kept out of pickles."""
from __future__ import annotations

import threading


class Lockable:
    """Mixin: ``self.lock()`` is the object's RLock, created on first use
    (``__init__`` only stores parameters), and dropped from pickled state."""

    def lock(self) -> threading.RLock:
        """The model's re-entrant lock: every method holds it while it reads or
        changes the model; hold it (``with model.lock(): ...``) to make several
        calls one moment of a model that another thread is teaching."""
        lock = self.__dict__.get("_lock")
        if lock is None:
            lock = self.__dict__.setdefault("_lock", threading.RLock())
        return lock

    def __getstate__(self):
        d = self.__dict__.copy()
        d.pop("_lock", None)
        return d

    def __setstate__(self, d):
        self.__dict__.update(d)

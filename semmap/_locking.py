"""A re-entrant lock per model object, kept out of pickles."""
from __future__ import annotations

import threading


class Lockable:
    """Mixin: ``self._lock_obj()`` is the object's RLock, created on first use
    (``__init__`` only stores parameters), and dropped from pickled state."""

    def _lock_obj(self) -> threading.RLock:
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

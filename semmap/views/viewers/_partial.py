"""Outputs written under a hidden temporary name and renamed into place when complete.

A recording that stops half-way (a crash, a killed process) leaves no
truncated file under the name the user asked for: only a hidden
``.semmap-partial-*`` folder beside it, which :meth:`PartialOutput.discard`
removes when the writer fails.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from ...exceptions import InputError

__all__ = ["PartialOutput"]


class PartialOutput:
    """The destination ``path`` (a file or a folder) and the temporary path to write.

    Raises :class:`~semmap.InputError` when ``path`` exists (a recording is never
    overwritten) or its folder does not.
    """

    def __init__(self, path, what: str):
        self.path = Path(path)
        self.what = what
        if self.path.exists():
            raise InputError(f"{what} {self.path} exists already; remove it or choose another name")
        parent = self.path.parent
        if not parent.is_dir():
            raise InputError(f"{what} {self.path}: folder {parent} does not exist")
        self._dir = Path(tempfile.mkdtemp(prefix=".semmap-partial-", dir=parent))
        #: Where the writer writes (the same name, inside the hidden folder).
        self.temporary = self._dir / self.path.name

    def commit(self) -> Path:
        """Move the finished output into place."""
        if self.path.exists():
            self.discard()
            raise InputError(f"{self.what} {self.path} appeared while recording; the recording was removed")
        os.replace(self.temporary, self.path)
        self._dir.rmdir()
        return self.path

    def discard(self) -> None:
        """Remove the temporary output."""
        shutil.rmtree(self._dir, ignore_errors=True)

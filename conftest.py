"""Root pytest configuration: applies to the doctests of semmap/ and to tests/.

A docstring example marked ``+SKIP`` on every line (one that needs the COLD data,
a network or a server) is shown to readers but not run here: the tutorials under
docs/tutorials/ run those calls. Such doctests are deselected rather than
reported as skipped, so that a skip in the test summary always means something
is missing on the machine (as the GPU test does)."""
from __future__ import annotations

import doctest
import os

# A process that finds no compiled kernels starts compiling them in the background
# (semmap.kernels.compiled); the tests' processes must not, or every run on a fresh
# checkout would spend minutes of processor time on it. The tests of that start it
# themselves, into folders of their own.
os.environ["SEMMAP_AUTO_COMPILE"] = "0"


def pytest_collection_modifyitems(config, items):
    shown_only = []
    for item in items:
        test = getattr(item, "dtest", None)
        if test is not None and test.examples and all(
                ex.options.get(doctest.SKIP, False) for ex in test.examples):
            shown_only.append(item)
    if shown_only:
        config.hook.pytest_deselected(items=shown_only)
        items[:] = [item for item in items if item not in shown_only]

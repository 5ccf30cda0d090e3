"""Shared fixtures. The real COLD-semCTG data is read in place (never copied),
from the first of these that holds it (the README's order):

1. ``$SEMMAP_DATA``;
2. ``../shared/data/cold-semctg`` beside the repository;
3. the user cache that ``semmap data download cold`` fills
   (:func:`semmap.io.cold.default_cache_dir`).
"""
from __future__ import annotations

import functools
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings

REPO = Path(__file__).resolve().parents[1]

# CI runs the property tests on fixed examples (same commit, same result) and
# without per-example deadlines (the machines are shared and noisy); locally
# hypothesis keeps exploring new examples on every run.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


def cold_data_candidates() -> list[Path]:
    """Where the tests look for the data, in order."""
    from semmap.io.cold import DATA_ENV, default_cache_dir

    candidates = []
    if os.environ.get(DATA_ENV):
        candidates.append(Path(os.environ[DATA_ENV]).expanduser())
    candidates.append(REPO.parent / "shared" / "data" / "cold-semctg")
    candidates.append(default_cache_dir())
    return candidates


@functools.lru_cache(maxsize=1)
def cold_data_dir() -> Path | None:
    """The first candidate folder holding ``paths/`` and ``vertices/``, or None.

    Looked up once per session, before any test changes the environment."""
    for path in cold_data_candidates():
        if (path / "paths").is_dir() and (path / "vertices").is_dir():
            return path
    return None


def require_cold_data() -> Path:
    """The data folder, or skip the calling test saying where it was looked for."""
    path = cold_data_dir()
    if path is None:
        where = ", ".join(str(p) for p in cold_data_candidates())
        pytest.skip(f"COLD-semCTG data not found (looked in {where}); "
                    "set SEMMAP_DATA or run `semmap data download cold`")
    return path


def pytest_configure(config):
    cold_data_dir()  # before any test patches the environment or the user cache
    # the baselines' trained runs (semmap.experiments.baselines.store) go to a folder of
    # this session: no test reads what an earlier command left in the user cache
    from semmap.experiments.baselines.store import STORE_ENV

    RUN_CACHE.append(tempfile.TemporaryDirectory(prefix="semmap-runs-"))
    os.environ[STORE_ENV] = RUN_CACHE[-1].name


#: the session's folder of trained baseline runs
RUN_CACHE: list = []


def pytest_unconfigure(config):
    while RUN_CACHE:
        RUN_CACHE.pop().cleanup()


@pytest.fixture(scope="session")
def cold_dir() -> Path:
    return require_cold_data()


@pytest.fixture(scope="session")
def cold_sequences(cold_dir):
    from semmap.io.cold import load_cold

    return load_cold(cold_dir)


def pytest_collection_modifyitems(config, items):
    # scikit-learn's check_array_api_input runs only with SCIPY_ARRAY_API=1 set before
    # scipy is imported, which would switch scipy to its array-API mode for every other
    # test; OLARFDSSOM takes numpy arrays and claims no array-API support
    # (array_api_support=False), so that check is left out instead of skipping.
    left_out = [item for item in items
                if item.name.startswith("test_sklearn_estimator_checks[") and "check_array_api_input" in item.name]
    if left_out:
        config.hook.pytest_deselected(items=left_out)
        items[:] = [item for item in items if item not in left_out]


@pytest.fixture(scope="session")
def kernel_folder(tmp_path_factory):
    """A folder holding this checkout's compiled kernels: the one `semmap compile`
    (`make test` runs it) wrote, else one built here (a minute or two)."""
    pytest.importorskip("numba")
    from semmap.kernels import compiled as _aot

    found = _aot.module_path()
    if found is not None:
        return found.parent
    folder = tmp_path_factory.mktemp("kernels")
    env = {**os.environ, _aot.ENV_DIR: str(folder), "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    res = subprocess.run([sys.executable, "-m", "semmap.cli", "compile"], env=env, capture_output=True,
                         text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "wrote" in res.stdout
    return folder

"""Root pytest configuration: applies to the doctests of semmap/ and to tests/.

Every docstring example runs; none is skipped. Each doctest runs in a fresh
temporary folder (what an example writes, ``out/...`` or a model file, lands
there, as do exported ONNX models), which holds ``cold-like/`` when the example
names it: a small simulated stand-in for the COLD-semCTG
data (:func:`semmap.sim.cold_like`, written by :func:`semmap.io.cold.write_cold`,
made once per session), so that the examples of the experiments run on data of
the published form without the data set. The examples say
``load_cold("cold-like")`` where a reader would give their own data folder.
"""
from __future__ import annotations

import os

import pytest

# A process that finds no compiled kernels starts compiling them in the background
# (semmap.kernels.compiled); the tests' processes must not, or every run on a fresh
# checkout would spend minutes of processor time on it. The tests of that start it
# themselves, into folders of their own.
os.environ["SEMMAP_AUTO_COMPILE"] = "0"

COLD_LIKE = "cold-like"


@pytest.fixture(scope="session")
def _cold_like_folder(tmp_path_factory):
    from semmap import sim
    from semmap.io.cold import sequence_names, write_cold

    return write_cold(tmp_path_factory.mktemp("doctest-data") / COLD_LIKE, sim.cold_like(sequence_names()))


@pytest.fixture(autouse=True)
def _doctests_in_a_folder_of_their_own(request, tmp_path, monkeypatch):
    if not isinstance(request.node, pytest.DoctestItem):
        yield
        return
    # the simulated data are made the first time an example names them (seconds of work
    # that an example without them, or a run of one module's examples, need not wait for)
    if any(COLD_LIKE in example.source for example in request.node.dtest.examples):
        folder = request.getfixturevalue("_cold_like_folder")
        (tmp_path / COLD_LIKE).symlink_to(folder, target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SEMMAP_MODEL_CACHE", str(tmp_path / "models"))  # exported ONNX models land there too
    yield

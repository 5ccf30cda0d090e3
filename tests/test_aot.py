"""The kernels compiled ahead of time (`semmap compile`, semmap.kernels.compiled, semmap.tools.compile_kernels): they run
without numba, give the JIT's results bit for bit (tests/test_jit_paths.py compares
all three paths on the COLD data), and a call they were not compiled for goes to
the JIT instead of reinterpreting memory."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semmap.kernels import compiled as _aot
from semmap.kernels.compiled import Signature
from semmap.tools.compile_kernels import spec_of

REPO = Path(__file__).resolve().parents[1]

F8_2D = ["array", "<f8", 2, "C", False, True]
F8_2D_RO = ["array", "<f8", 2, "C", True, True]


def test_an_array_matches_only_its_own_dtype_dimensions_and_layout():
    s = Signature([F8_2D])
    a = np.zeros((3, 4))
    assert s.matches((a,))
    assert not s.matches((a.astype(np.float32),))         # same item size would unbox silently
    assert not s.matches((a.view(np.int64),))              # same item size, other type
    assert not s.matches((a[0],))                          # other dimensions
    assert not s.matches((np.asfortranarray(np.zeros((3, 4))),))
    assert not s.matches((a[:, ::2],))                     # not contiguous: numba's 'A' layout
    assert not s.matches((list(a),))
    assert not s.matches((a, a))                           # another number of arguments


def test_a_read_only_array_needs_a_read_only_signature():
    a = np.zeros((2, 2))
    a.setflags(write=False)
    assert not Signature([F8_2D]).matches((a,))            # the kernel writes into it
    assert Signature([F8_2D_RO]).matches((a,))
    assert Signature([F8_2D_RO]).matches((np.zeros((2, 2)),))  # a writable one is read the same


def test_layouts_as_numba_types_them():
    f = Signature([["array", "<f8", 2, "F", False, True]])
    assert f.matches((np.asfortranarray(np.zeros((3, 4))),))
    assert not f.matches((np.zeros((3, 4)),))
    any_layout = Signature([["array", "<f8", 2, "A", False, True]])
    assert any_layout.matches((np.zeros((3, 4))[:, ::2],))
    assert not any_layout.matches((np.zeros((3, 4)),))     # numba would type this one 'C'


_DTYPES = ("<f8", "<i8", "<f4", "<i4", "|b1")


@st.composite
def _arrays(draw):
    """Arrays as kernels may meet them: any of five dtypes and 0-3 dimensions, C or
    Fortran order, strided views, read-only or not, aligned or not."""
    dtype = np.dtype(draw(st.sampled_from(_DTYPES)))
    shape = tuple(draw(st.lists(st.integers(1, 3), max_size=3)))
    n = int(np.prod(shape))
    order = draw(st.sampled_from("CF"))
    if draw(st.booleans()) and dtype.itemsize > 1:  # misaligned: one byte into a buffer
        raw = bytearray(n * dtype.itemsize + 1)
        a = np.ndarray(shape, dtype=dtype, buffer=raw, offset=1, order=order)
    else:
        a = np.zeros(shape, dtype=dtype, order=order)
    if a.ndim and draw(st.booleans()):
        axis = draw(st.integers(0, a.ndim - 1))
        a = a[(slice(None),) * axis + (slice(None, None, draw(st.integers(1, 2))),)]
    if draw(st.booleans()):
        a.setflags(write=False)
    return a


@settings(max_examples=300, deadline=None)
@given(_arrays(), _arrays())
def test_an_array_signature_accepts_what_numba_typeof_would_compile_alike(a, b):
    """A signature made from numba's type of ``a`` accepts ``b`` exactly when the
    code compiled for ``a`` reads ``b`` correctly: the same dtype, dimensions and
    layout, and ``b`` writable unless that code never writes. numba types every
    array as aligned; a misaligned one is left to the JIT."""
    numba = pytest.importorskip("numba")
    ta, tb = numba.typeof(a), numba.typeof(b)
    assert ta.aligned  # what the aligned-only check below assumes
    s = Signature([spec_of(ta)])
    expected = (ta.dtype == tb.dtype and ta.ndim == tb.ndim and ta.layout == tb.layout
                and (not ta.mutable or tb.mutable) and b.flags.aligned)
    assert s.matches((b,)) is expected
    assert s.matches((a,)) is a.flags.aligned


def test_scalars_and_tuples():
    s = Signature([["int64"], ["float64"], ["bool"], ["tuple", [F8_2D, ["array", "<i8", 1, "C", False, True]]]])
    state = (np.zeros((2, 2)), np.zeros(3, dtype=np.int64))
    assert s.matches((1, 2.0, True, state))
    assert s.matches((np.int64(1), np.float64(2.0), np.bool_(False), state))
    assert not s.matches((1.0, 2.0, True, state))          # a float where an int64 goes
    assert not s.matches((True, 2.0, True, state))         # numba types bool apart from int
    assert not s.matches((1, 2, True, state))
    assert not s.matches((1, 2.0, True, (state[0], state[1].astype(np.int32))))
    assert not s.matches((1, 2.0, True, state[:1]))


def test_the_module_key_follows_the_sources(tmp_path, monkeypatch):
    """A module built from other kernel sources is never loaded."""
    key = _aot.module_key()
    assert key == _aot.module_key() and len(key) == 20
    monkeypatch.setenv(_aot.ENV_DIR, str(tmp_path))
    assert _aot.module_path() is None
    (tmp_path / (_aot.PREFIX + "0" * 20 + _aot.extension_suffix())).write_bytes(b"not this one")
    (tmp_path / (_aot.PREFIX + "0" * 20 + ".json")).write_text("{}")
    assert _aot.module_path() is None


def _run(code: str, folder: Path, *args, disable=False) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("SEMMAP_DISABLE_JIT", "NUMBA_DISABLE_JIT")}
    env.update({_aot.ENV_DIR: str(folder), "PYTHONPATH": str(REPO)})
    if disable:
        env[_aot.ENV_DISABLE] = "1"
    res = subprocess.run([sys.executable, "-c", code, *map(str, args)], env=env, capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


COLD_PASS = """
import json, sys
import semmap
from semmap.io.cold import load_cold
sequences = load_cold(sys.argv[1])
mapper = semmap.SemanticMapper("A")
for s in sequences:
    mapper.new_environment(s.name)
    mapper.observe_many(s.positions, s.objects)
categories = [mapper.categories(s.name).tolist() for s in sequences]
print(json.dumps({"numba": "numba" in sys.modules, "categories": categories,
                  "kernels": [m for m in sys.modules if m.startswith("_semmap_kernels_")]}))
"""


def test_a_cold_pass_runs_without_numba_and_equals_the_jit(kernel_folder, cold_dir):
    compiled = _run(COLD_PASS, kernel_folder, cold_dir)
    jit = _run(COLD_PASS, kernel_folder, cold_dir, disable=True)
    assert compiled["numba"] is False and len(compiled["kernels"]) == 1
    assert jit["numba"] is True and jit["kernels"] == []
    assert compiled["categories"] == jit["categories"]
    assert sum(len(c) for c in compiled["categories"]) == 695


def test_reproduce_all_data_runs_without_numba(kernel_folder, cold_dir, tmp_path):
    code = ("import json, sys; from semmap import cli; status = cli.main(sys.argv[1:]); "
            "print(json.dumps({'status': status, 'numba': 'numba' in sys.modules}))")
    out = _run(code, kernel_folder, "reproduce", "all-data", "--data", cold_dir, "--out", tmp_path / "r")
    assert out == {"status": 0, "numba": False}
    assert (tmp_path / "r" / "results.json").is_file()


def test_a_call_it_was_not_compiled_for_goes_to_the_jit(kernel_folder):
    """float32 certainties are converted at the boundary; a kernel called directly
    with a non-contiguous array gets numba's JIT, with the same answer as Python."""
    code = """
import json, sys
import numpy as np
from semmap import OLARFDSSOM
from semmap.core.place_clustering import som_predict
rng = np.random.default_rng(0)
X = rng.random((60, 6))
from semmap import get_config
som = OLARFDSSOM(**get_config("A").olarfdssom).partial_fit(X)
wide = np.zeros((60, 12)); wide[:, ::2] = X
strided = wide[:, ::2]
out = np.zeros(60, dtype=np.int64); som_predict(X, som._arrays, som._prm, out)
before = "numba" in sys.modules
out2 = np.zeros(60, dtype=np.int64); som_predict(strided, som._arrays, som._prm, out2)
print(json.dumps({"before": before, "after": "numba" in sys.modules, "same": out.tolist() == out2.tolist()}))
"""
    assert _run(code, kernel_folder) == {"before": False, "after": True, "same": True}


def test_status_says_where_the_kernels_are(kernel_folder, tmp_path):
    env = {**os.environ, _aot.ENV_DIR: str(kernel_folder), "PYTHONPATH": str(REPO)}
    res = subprocess.run([sys.executable, "-m", "semmap.cli", "compile", "--status"], env=env,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and f"compiled kernels: {kernel_folder}" in res.stdout
    env[_aot.ENV_DIR] = str(tmp_path)
    res = subprocess.run([sys.executable, "-m", "semmap.cli", "compile", "--status"], env=env,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and "none for these sources" in res.stdout


# -- compiled without a step to remember -------------------------------------------------

def _auto_env(folder: Path, **extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("SEMMAP_DISABLE_JIT", "NUMBA_DISABLE_JIT",
                                                            _aot.ENV_DISABLE)}
    env.update({_aot.ENV_DIR: str(folder), _aot.ENV_AUTO: "1", "PYTHONPATH": str(REPO)}, **extra)
    return env


CLAIM = """
import sys, time
from pathlib import Path
from semmap.kernels import compiled
start = float(sys.argv[2])
while time.time() < start:
    pass
print(compiled.claim(Path(sys.argv[1]), "k" * 20))
"""


def test_one_of_several_processes_claiming_at_once_gets_the_lock(tmp_path):
    start = str(time.time() + 2.0)
    procs = [subprocess.Popen([sys.executable, "-c", CLAIM, str(tmp_path), start], env=_auto_env(tmp_path),
                              stdout=subprocess.PIPE, text=True) for _ in range(5)]
    said = [p.communicate(timeout=60)[0].strip() for p in procs]
    assert sorted(said) == ["False"] * 4 + ["True"]


def test_a_lock_whose_process_ended_is_taken_over(tmp_path):
    key = "k" * 20
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    _aot.lock_path(tmp_path, key).write_text(json.dumps({"pid": dead.pid, "time": time.time()}))
    assert _aot.holder(tmp_path, key) is None and _aot.claim(tmp_path, key)
    assert _aot.holder(tmp_path, key) == os.getpid()
    assert not _aot.claim(tmp_path, key)  # held by a live process (this one)
    _aot.release(tmp_path, key)
    assert not _aot.lock_path(tmp_path, key).exists()


def test_a_folder_that_cannot_be_written_leaves_the_user_cache(tmp_path, monkeypatch):
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    monkeypatch.setattr(_aot, "cache_folders", lambda: [blocked / "kernels", tmp_path / "user"])
    assert _aot.writable_folder() == tmp_path / "user"


def test_nothing_starts_when_turned_off_or_after_a_failure(tmp_path, monkeypatch):
    monkeypatch.setenv(_aot.ENV_DIR, str(tmp_path))
    monkeypatch.setenv(_aot.ENV_AUTO, "0")
    assert _aot.start_background_build() is None
    monkeypatch.setenv(_aot.ENV_AUTO, "1")
    _aot.failure_path(tmp_path, _aot.module_key()).write_text("CompileError: no C compiler\n")
    assert _aot.start_background_build() is None and not _aot.lock_path(tmp_path, _aot.module_key()).exists()
    st = _aot.status()
    assert st["state"] == "failed" and "no C compiler" in st["error"]


FIRST_CALL = """
import sys, time, numpy as np
from semmap import OLARFDSSOM
start = float(sys.argv[1])
while time.time() < start:
    pass
OLARFDSSOM(a_t=0.9, lp=0.1, beta=0.1, maxcomp=100, e_b=0.1, e_n=0.01, s=0.05, c=0.1).partial_fit(np.eye(3))
"""


def test_the_first_processes_without_kernels_start_one_compile_and_say_it_once(tmp_path):
    """Three processes make their first kernel call at once in a folder without
    compiled kernels: one starts the compile in the background and says so in one
    line, the others keep the JIT silently; while it runs, `compile --status` says
    so; stopped half-way, it leaves no module, and its lock no longer counts."""
    pytest.importorskip("numba")
    start = str(time.time() + 3.0)
    env = _auto_env(tmp_path)
    procs = [subprocess.Popen([sys.executable, "-c", FIRST_CALL, start], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(3)]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert all(p.returncode == 0 for p in procs), errs
    said = [e for e in errs if e]
    assert said == [_aot.STARTED + "\n"], errs
    key = _aot.module_key()
    pid = json.loads(_aot.lock_path(tmp_path, key).read_text())["pid"]
    try:
        res = subprocess.run([sys.executable, "-m", "semmap.cli", "compile", "--status"], env=env,
                             capture_output=True, text=True, timeout=60)
        assert f"being compiled in the background (process {pid})" in res.stdout
    finally:
        os.killpg(pid, 9)  # the compile this test started (its own session)
    deadline = time.time() + 30
    while _aot.holder(tmp_path, key) is not None and time.time() < deadline:
        time.sleep(0.1)
    assert _aot.holder(tmp_path, key) is None
    assert not list(tmp_path.glob(_aot.PREFIX + "*"))  # nothing half-written where modules are looked for
    res = subprocess.run([sys.executable, "-m", "semmap.cli", "compile", "--status"], env=env,
                         capture_output=True, text=True, timeout=60)
    assert "none for these sources" in res.stdout

"""The compiled (numba) and the pure-Python paths give bit-identical models (docs/method.md, section 3,
note on numerics). Each path runs in its own interpreter, because the choice is
made when semmap is imported."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

SCRIPT = textwrap.dedent(r"""
    import json, sys
    import numpy as np
    import semmap.core.topological_map as tm
    from semmap import OLARFDSSOM, SemanticMapper, TopologicalMap, get_config
    from semmap.kernels.jit import JIT_ENABLED
    from semmap.io.cold import load_cold

    data_dir, out_file = sys.argv[1], sys.argv[2]
    seqs = load_cold(data_dir)
    out = {}

    # 1. the COLD pipeline, config A, all 18 sequences in canonical order
    sm = SemanticMapper("A")
    for s in seqs:
        sm.new_environment(s.name)
        sm.observe_many(s.positions, s.objects)
    for k, v in sm.model_.get_state().items():
        out["A/model/" + k] = v
    for name, m in sm.maps_.items():
        for k, v in m.get_state().items():
            out[f"A/{name}/{k}"] = v
        out[f"A/{name}/categories"] = sm.categories(name)

    # 2. the per-sample path (observe), config B, two sequences
    sb = SemanticMapper("B")
    for s in seqs[:2]:
        sb.new_environment(s.name)
        for p, r in zip(s.positions, s.objects):
            sb.observe(p, r)
    for k, v in sb.model_.get_state().items():
        out["B/model/" + k] = v
    out["B/categories"] = np.concatenate([sb.categories(n) for n in sb.maps_])

    # 3. OLARFDSSOM alone on every reference node vector, and its predictions
    X = np.concatenate([s.node_objects for s in seqs])
    som = OLARFDSSOM.from_config(get_config("B").olarfdssom).partial_fit(X)
    for k, v in som.get_state().items():
        out["som/" + k] = v
    out["som/predict"] = som.predict(X)

    # 4. SEMMAP with the grid search forced on, squared and Euclidean
    tm.LINEAR_SEARCH_MAX_NODES = 0
    for dist in ("squared", "euclidean"):
        for s in seqs[::5]:
            m = TopologicalMap(a_t=0.553947076, e=0.013933267, s_t=7, distance=dist)
            out[f"grid/{dist}/{s.name}/emits"] = m.learn_many(s.positions, s.objects)
            for k, v in m.get_state().items():
                out[f"grid/{dist}/{s.name}/{k}"] = v

    np.savez(out_file, **out)
    print(json.dumps({"jit": JIT_ENABLED, "arrays": len(out), "clusters": int(sm.model_.n_clusters_),
                      "numba": "numba" in sys.modules}))
""")


def _env(disable: bool, kernels=None) -> dict:
    """Pure Python (``disable``), the kernels compiled ahead of time in ``kernels``
    (semmap.kernels.compiled), or numba's JIT (neither)."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("SEMMAP_DISABLE_JIT", "NUMBA_DISABLE_JIT", "SEMMAP_DISABLE_AOT", "SEMMAP_KERNEL_CACHE")}
    if disable:
        env["SEMMAP_DISABLE_JIT"] = "1"
    if kernels is None:
        env["SEMMAP_DISABLE_AOT"] = "1"
    else:
        env["SEMMAP_KERNEL_CACHE"] = str(kernels)
    return env


def test_compiled_and_pure_paths_are_bit_identical(cold_dir, tmp_path, kernel_folder):
    """Pure Python, numba's JIT and the kernels compiled ahead of time (which must
    run without importing numba) give the same bytes."""
    pytest.importorskip("numba")
    procs = {}
    for name, env in (("pure", _env(True)), ("jit", _env(False)), ("aot", _env(False, kernel_folder))):
        procs[name] = subprocess.Popen(
            [sys.executable, "-c", SCRIPT, str(cold_dir), str(tmp_path / f"{name}.npz")],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    info = {}
    for name, proc in procs.items():
        try:
            out, err = proc.communicate(timeout=240)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            pytest.fail(f"the {name} run did not finish in time")
        assert proc.returncode == 0, f"{name} run failed:\n{err[-3000:]}"
        info[name] = json.loads(out.strip().splitlines()[-1])
    assert info["pure"]["jit"] is False and info["jit"]["jit"] is True
    assert info["pure"]["arrays"] == info["jit"]["arrays"] == info["aot"]["arrays"]
    assert info["jit"]["numba"] is True and info["aot"]["numba"] is False

    with np.load(tmp_path / "pure.npz") as a, np.load(tmp_path / "jit.npz") as b, \
            np.load(tmp_path / "aot.npz") as c:
        assert sorted(a.files) == sorted(b.files) == sorted(c.files)
        for other, name in ((b, "JIT-compiled"), (c, "ahead-of-time compiled")):
            differ = [k for k in a.files
                      if not (a[k].dtype == other[k].dtype and a[k].shape == other[k].shape
                              and a[k].tobytes() == other[k].tobytes())]
            assert not differ, f"the {name} and pure paths differ in {differ[:10]}"
        # sanity: the run did real work
        nodes = sum(a[k].shape[0] for k in a.files if k.startswith("A/") and k.endswith("/centers")
                    and not k.startswith("A/model/"))
        assert nodes == 695
        assert a["A/model/counters"][0] == info["jit"]["clusters"] >= 2


def test_cached_kernel_is_recompiled_when_an_inlined_helper_changes(tmp_path):
    """numba checks only the cached function's own file; semmap's kernels also
    carry a digest of every kernel module (kernels of another package: of every
    module of their folder), so editing the module of an inlined helper
    recompiles the caller instead of running stale code."""
    pytest.importorskip("numba")
    import semmap

    pkg = tmp_path / "kpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    helper = pkg / "helper.py"
    helper.write_text("from semmap.kernels.jit import njit_inline\n\n@njit_inline\ndef f(x):\n    return x + 1.0\n")
    (pkg / "caller.py").write_text("from semmap.kernels.jit import njit\nfrom .helper import f\n\n"
                                   "@njit\ndef g(x):\n    return f(x) * 10.0\n")
    code = ("from kpkg.caller import g; v = g(1.0); "
            "print(v, sum(g.stats.cache_hits.values()), sum(g.stats.cache_misses.values()))")
    env = dict(_env(False), PYTHONPATH=os.pathsep.join([str(tmp_path), os.path.dirname(os.path.dirname(semmap.__file__))]))

    def run():
        res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stderr[-2000:]
        value, hits, misses = res.stdout.split()
        return float(value), int(hits), int(misses)

    assert run() == (20.0, 0, 1)   # compiled and written to the cache
    assert run() == (20.0, 1, 0)   # loaded from the cache
    helper.write_text(helper.read_text().replace("x + 1.0", "x + 2.0"))  # caller.py unchanged
    assert run() == (30.0, 0, 1)   # the caller's stale entry is not used


def test_first_calls_from_several_threads_at_once():
    """Kernels compile (or load) on their first call: threads that all make a first
    call at once wait for the one compiling and then run compiled code."""
    pytest.importorskip("numba")
    import semmap

    code = textwrap.dedent("""
        import json, threading, numpy as np, semmap
        P = np.c_[np.arange(300.0) * 0.3, np.zeros(300)]; R = np.zeros((300, 18)); R[::7, 3] = 0.5
        start, out = threading.Barrier(4), {}
        def run(i):
            m = semmap.SemanticMapper("A"); m.new_environment("e")
            start.wait()
            m.observe_many(P, R)
            out[i] = (m.maps_["e"].n_nodes, m.model_.n_clusters_)
        threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
        [t.start() for t in threads]; [t.join() for t in threads]
        from semmap.core.topological_map import semmap_step
        print(json.dumps([sorted(out.values()), type(semmap_step).__name__]))
    """)
    env = dict(_env(False), PYTHONPATH=os.path.dirname(os.path.dirname(semmap.__file__)))
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    results, kind = json.loads(res.stdout)
    assert kind == "CPUDispatcher"  # the module global now names numba's dispatcher
    assert len(results) == 4 and all(r == results[0] for r in results) and results[0][0] > 10

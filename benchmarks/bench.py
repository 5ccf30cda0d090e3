"""semmap benchmarks: prints one JSON object of figures (medians over repeated runs,
in one process, after warm-up; the numba compile/cache-load time separately).

    python benchmarks/bench.py [--data DIR] [--repeats 31] [--quick] [--skip-compile]

Figures (targets in the README's Performance section):

* ``pipeline_samples_per_s`` -- SEMMAP + OLARFDSSOM over all 18 COLD sequences
  (config A) through ``SemanticMapper.observe_many``;
* ``observe_one_us`` -- per call of the one-sample ``observe``;
* ``semmap_samples_per_s``, ``olarfdssom_learn_per_s``, ``olarfdssom_predict_per_s``;
* ``all_data_seconds`` -- the all-data experiment, 6 conditions x 30 repetitions,
  maps built from scratch (data already loaded);
* ``olarfdssom_step_us`` -- one training step for 10/100/1000 nodes x dimension 18/128/1024
  (``olarfdssom_marginal_ns_per_node_dim``: the cost of one more node x dimension);
* ``semmap_step_ns`` -- one SEMMAP step with 100, 10^4 and 10^5 map nodes;
* ``stream`` -- memory over a 10^6-sample stream with node limits;
* whole processes, each a fresh interpreter (median of several runs after one
  untimed run): ``import_seconds`` (``import semmap``), ``cold_pass_seconds``
  (import, load the 18 sequences, SemanticMapper over all of them, the category of
  every node) and ``reproduce_all_data_seconds`` (``semmap reproduce all-data``,
  report and figure included), with the kernels compiled ahead of time when
  ``semmap compile`` has run (``compiled_kernels`` says where), and the same
  with numba's JIT in ``*_jit``; processor seconds (user + system) in ``*_cpu``;
* ``reproduce`` -- each ``semmap reproduce`` command's wall and processor seconds,
  once, as a fresh process (target: 60 s each on this project's 2 cores); the
  categorizer twice: after ``baselines``, reading the baseline runs it stored, and
  as a first run that trains them;
* ``scaling`` -- how cost grows: per-sample cost with 10^2 vs 10^5 map nodes and
  with 1 vs 10^3 environments in one model, memory per environment, save + load
  of models of each size, as ratios measured in one run (see :func:`scaling`);
* ``perception`` -- the recognizer's images/s per runtime, ``semmap map``'s
  frames/s on a bag of 640x480 frames, their ratio and the command's fixed start-up
  (see benchmarks/perception.py; skipped without torch);
* ``live_page`` -- the mapping slowdown while the web page of ``semmap serve`` follows
  it (an event-stream client in another process), COLD sequences fed in chunks of 32;
* ``targets`` -- each target of the Performance issue, its figure and whether it is met.
"""
from __future__ import annotations

import argparse
import gc
import importlib.util
import json
import os
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(1, str(Path(__file__).resolve().parent))  # perception.py

import semmap  # noqa: E402
from semmap import OLARFDSSOM, SemanticMapper, TopologicalMap, get_config  # noqa: E402
from semmap import experiments as ex  # noqa: E402
from semmap.kernels.jit import JIT_ENABLED  # noqa: E402
from semmap.io.cold import cold_data_dir, load_cold  # noqa: E402


def median_time(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` after one untimed call (which compiles or loads
    the kernels it needs); like timeit, the garbage collector is off while timing
    (collected once before the series)."""
    fn()
    times = []
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
    finally:
        gc.enable()
    return statistics.median(times)


def pipeline(seqs, cfg):
    mapper = SemanticMapper(cfg)
    for s in seqs:
        mapper.new_environment(s.name)
        mapper.observe_many(s.positions, s.objects)
    return mapper


def som_with_nodes(k: int, m: int, rng) -> OLARFDSSOM:
    """A model holding k nodes in dimension m that only adapts (a_t = 0, no removal)."""
    som = OLARFDSSOM(a_t=0.0, lp=0.0, beta=0.05, maxcomp=1e18, e_b=0.01, e_n=0.001, s=0.05, c=0.0)
    state = {"dim": np.array([m]), "centers": rng.random((k, m)), "distances": rng.random((k, m)) * 0.1,
             "relevances": rng.random((k, m)) * 0.9 + 0.1, "wins": np.zeros(k, dtype=np.int64),
             "ids": np.arange(k, dtype=np.int64), "neighbors": np.zeros((k, k), dtype=bool),
             "counters": np.array([k, 1, k], dtype=np.int64)}
    return som.set_state(state)


def map_with_nodes(k: int, cfg) -> TopologicalMap:
    """A SEMMAP map of k nodes on a square lattice with 1 m spacing (a building-sized map)."""
    side = int(np.ceil(np.sqrt(k)))
    xy = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)[:k].astype(float)
    n = 18
    state = {"centers": xy, "accumulators": np.zeros((k, n)), "objects": np.zeros((k, n)),
             "edges": np.zeros((0, 2), dtype=np.int64), "current": np.array([0]), "n_objects": np.array([n])}
    return TopologicalMap(**cfg.semmap).set_state(state)


def walk(n: int, rng, extent: float, step: float = 0.1) -> np.ndarray:
    """A bounded random walk: positions a robot could report, reflected at the borders."""
    angles = np.cumsum(rng.normal(0, 0.3, n))
    p = np.cumsum(np.stack([np.cos(angles), np.sin(angles)], 1) * step, 0) + extent / 2
    p = np.abs(p) % (2 * extent)
    return np.where(p > extent, 2 * extent - p, p)


def lattice_walk(k: int, spacing: float = 2.0) -> np.ndarray:
    """``k`` positions on a square lattice, row by row and back (a snake): every
    position a new SEMMAP node, each next to the last one."""
    side = int(np.ceil(np.sqrt(k)))
    rows = []
    for i in range(side):
        xs = np.arange(side) if i % 2 == 0 else np.arange(side)[::-1]
        rows.append(np.column_stack([xs, np.full(side, i)]))
    return np.concatenate(rows)[:k].astype(float) * spacing


def scaling(cfg, repeats: int, rng, nodes=(100, 100_000), environments=(1, 1000)) -> dict:
    """How the cost grows with the model, each ratio of figures measured one after
    the other in this process (``sizes`` says which; ``make bench``: 10^2 and 10^5
    map nodes, 1 and 10^3 environments):

    * ``observe_nodes_ratio``: per-sample cost of ``observe_many`` on a map of
      the larger size over the smaller (the same kind of 20 000-sample walk inside
      each map: the map hardly grows);
    * ``observe_environments_ratio``: per-sample cost of one 400-sample stream in
      a new environment of a model holding the larger number of environments over
      the smaller; ``memory_per_environment_ratio``: traced memory per environment;
    * ``save_load_nodes_ratio``, ``save_load_environments_ratio``: ``save`` +
      ``load`` seconds of the larger model over the smaller (linear: the sizes' ratio).
    """
    import tempfile

    n = 18
    small, large = nodes
    few, many = environments
    out = {"sizes": {"nodes": list(nodes), "environments": list(environments)}}

    def mapper_with_nodes(k: int) -> SemanticMapper:
        P = lattice_walk(k)
        R = np.zeros((k, n))
        R[rng.random(k) < 0.2, 3] = 0.5
        m = SemanticMapper(cfg)
        m.new_environment("big")
        m.observe_many(P, R)
        return m

    per_sample, sized = {}, {}
    for k in nodes:
        m = sized[k] = mapper_with_nodes(k)
        side = int(np.ceil(np.sqrt(k)))
        P = walk(20_000, rng, extent=(side - 1) * 2.0)
        R = np.zeros((P.shape[0], n))
        R[rng.random(P.shape[0]) < 0.1, 3] = 0.5
        per_sample[str(k)] = median_time(lambda: m.observe_many(P, R), max(3, repeats // 3)) / P.shape[0] * 1e9
    out["map_nodes"] = {str(k): v.maps_["big"].n_nodes for k, v in sized.items()}
    out["observe_ns_by_map_nodes"] = per_sample
    out["observe_nodes_ratio"] = per_sample[str(large)] / per_sample[str(small)]

    P = walk(400, rng, extent=20.0, step=0.3)
    R = (rng.random((400, n)) < 0.2) * rng.random((400, n))
    per_env, memory, models = {}, {}, {}
    for envs in environments:
        gc.collect()
        tracemalloc.start()
        base = tracemalloc.get_traced_memory()[0]
        m = SemanticMapper(cfg)
        for i in range(envs):
            m.new_environment(f"e{i}")
            m.observe_many(P, R)
        memory[str(envs)] = (tracemalloc.get_traced_memory()[0] - base) / envs / 1024
        tracemalloc.stop()
        models[envs] = m
        probes = iter(range(10**6))

        def one_more(m=m):  # a new environment each time: the stream always starts a map afresh
            m.new_environment(f"probe{next(probes)}")
            m.observe_many(P, R)
        per_env[str(envs)] = median_time(one_more, max(3, repeats // 3)) / P.shape[0] * 1e9
    out["observe_ns_by_environments"] = per_env
    out["observe_environments_ratio"] = per_env[str(many)] / per_env[str(few)]
    out["traced_kb_per_environment"] = memory
    out["memory_per_environment_ratio"] = memory[str(many)] / memory[str(few)]

    saved = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, m in ((f"{small}_nodes", sized[small]), (f"{large}_nodes", sized[large]),
                         (f"{few}_environments", models[few]), (f"{many}_environments", models[many])):
            path = Path(tmp) / f"{label}.semmap"
            save = median_time(lambda: m.save(path), 3)
            load = median_time(lambda: SemanticMapper.load(path), 3)
            saved[label] = {"save_seconds": save, "load_seconds": load, "bytes": path.stat().st_size}
    out["save_load"] = saved

    def both(label):
        return saved[label]["save_seconds"] + saved[label]["load_seconds"]
    out["save_load_nodes_ratio"] = both(f"{large}_nodes") / both(f"{small}_nodes")
    out["save_load_environments_ratio"] = both(f"{many}_environments") / both(f"{few}_environments")
    return out


def compile_seconds(data) -> float:
    """Time to compile the pipeline kernels from scratch: a fresh process with an
    empty numba cache runs one short sequence (the import itself is not counted)."""
    import subprocess
    import tempfile

    code = ("import time, semmap, numpy as np; m = semmap.SemanticMapper('A'); "
            "P = np.c_[np.arange(200.0) * 0.3, np.zeros(200)]; R = np.zeros((200, 18)); "
            "t0 = time.perf_counter(); m.observe_many(P, R); m.observe(P[0], R[0]); "
            "print(time.perf_counter() - t0)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(REPO))
        res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(res.stdout.strip().splitlines()[-1])


COLD_PASS = """
import sys
import semmap
from semmap.io.cold import load_cold
sequences = load_cold(sys.argv[1])
mapper = semmap.SemanticMapper("A")
for s in sequences:
    mapper.new_environment(s.name)
    mapper.observe_many(s.positions, s.objects)
categories = [mapper.categories(s.name) for s in sequences]
assert sum(len(c) for c in categories) == 695
"""


def process_seconds(argv, runs: int, env=None, warmup: bool = True) -> dict:
    """Median wall time and processor time (user + system, of the process and its
    children) of ``argv`` as a fresh process, after one untimed run (which fills the
    disk cache and numba's cache, as any earlier use on the machine has; ``warmup``
    False: none)."""
    env = dict(os.environ if env is None else env, PYTHONPATH=str(REPO))
    walls, cpus = [], []
    for i in range(int(not warmup), runs + 1):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if i:
            walls.append(wall)
            cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return {"wall": statistics.median(walls), "cpu": statistics.median(cpus)}


def whole_process(data: str, runs: int) -> dict:
    """The whole-process figures with the kernels compiled ahead of time (`semmap
    compile`; `make bench` runs it first) and, for comparison, with numba's JIT
    (``SEMMAP_DISABLE_AOT=1``): wall seconds, and processor seconds in ``*_cpu``."""
    import tempfile

    from semmap.kernels import compiled as _aot

    jit_env = dict(os.environ, SEMMAP_DISABLE_AOT="1")
    out = {"compiled_kernels": _aot.status()["module"]}
    with tempfile.TemporaryDirectory() as folder:
        commands = {
            "import_seconds": [sys.executable, "-c", "import semmap"],
            "cold_pass_seconds": [sys.executable, "-c", COLD_PASS, data],
            "reproduce_all_data_seconds": [sys.executable, "-m", "semmap.cli", "reproduce", "all-data",
                                           "--data", data, "--out", folder],
        }
        for key, argv in commands.items():
            for suffix, env in (("", None), ("_jit", jit_env)):
                if key == "import_seconds" and suffix:
                    continue  # nothing is compiled at import either way
                t = process_seconds(argv, runs, env)
                out[key + suffix] = t["wall"]
                out[key + suffix + "_cpu"] = t["cpu"]
    return out


#: every `semmap reproduce` command, in the order timed (the longest last); "categorizer" runs
#: after "baselines" and reads the baseline runs it left (semmap.experiments.baselines.store),
#: as a person's second run does, and "categorizer, first run" trains them itself
REPRODUCE = ("topology", "comparison", "all-data", "over-time", "naming", "all", "baselines", "categorizer",
             "categorizer, first run")
REPRODUCE_TARGET_SECONDS = 60.0


def reproduce_seconds(data: str, commands=REPRODUCE) -> dict:
    """Wall and processor seconds of each ``semmap reproduce COMMAND`` as a fresh
    process, once each (after the whole-process figures, whose runs warmed the
    disk cache), with the machine's cores as its workers; ``baselines`` needs the
    sklearn and river extras and is left out without them (and then the categorizer
    has no baselines to compare with). The stored baseline runs are in a folder of this
    run, empty at first, whatever the machine's user cache holds."""
    import tempfile

    from semmap.experiments.baselines.store import STORE_ENV

    out = {}
    with tempfile.TemporaryDirectory() as runs, tempfile.TemporaryDirectory() as first:
        for command in commands:
            if command == "baselines" and not (importlib.util.find_spec("river") and importlib.util.find_spec("sklearn")):
                continue
            name, _, when = command.partition(", ")
            env = dict(os.environ, **{STORE_ENV: first if when == "first run" else runs})
            with tempfile.TemporaryDirectory() as folder:
                t = process_seconds([sys.executable, "-m", "semmap.cli", "reproduce", name, "--data", data,
                                     "--out", folder], runs=1, env=env, warmup=False)
            out[command] = {"seconds": t["wall"], "cpu_seconds": t["cpu"]}
    return out


def live_page_slowdown(seqs, cfg, pairs: int, seconds: float) -> dict | None:
    """Samples/s of ``semmap.views.live.feed`` over the COLD sequences without and with a
    live page open (a LiveServer and one event-stream client in another process,
    as a browser would be), in alternating runs of ``seconds``; medians."""
    try:
        from semmap.views.app.server import LiveServer
    except ImportError:  # no semmap[app]
        return None
    import subprocess

    from semmap.views.live import feed

    def rate(outputs) -> float:
        mapped, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            m = SemanticMapper(cfg)
            for s in seqs:
                m.new_environment(s.name)
                feed(m, s.positions, s.objects, outputs)
                mapped += s.positions.shape[0]
        return mapped / (time.perf_counter() - t0)

    server = LiveServer(None, None, host="127.0.0.1", port=0)
    reader = ("import sys, httpx\nwith httpx.stream('GET', sys.argv[1], timeout=None) as r:\n"
              "    for line in r.iter_lines():\n        if line.startswith('data:'): print(len(line), flush=True)\n")
    client = subprocess.Popen([sys.executable, "-c", reader, f"http://127.0.0.1:{server.port}/api/events"],
                              stdout=subprocess.PIPE, text=True)
    try:
        client.stdout.readline()  # connected: the first (empty) snapshot arrived
        rate([server])  # untimed
        without, with_page, page_time, events = [], [], 0.0, 0
        for k in range(pairs):  # adjacent runs, in alternating order: a shared machine drifts
            for page in ((False, True) if k % 2 == 0 else (True, False)):
                if not page:
                    without.append(rate([]))
                    continue
                t0, v0 = time.perf_counter(), server.hub.version
                with_page.append(rate([server]))
                page_time += time.perf_counter() - t0
                events += server.hub.version - v0
    finally:
        server.close()
        client.wait(30)
    ratio = statistics.median(b / a for a, b in zip(without, with_page))
    return {"samples_per_s_without_page": statistics.median(without),
            "samples_per_s_with_page": statistics.median(with_page), "slowdown": 1 - ratio,
            "events_per_s": events / page_time, "pairs": pairs, "seconds_per_run": seconds}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", help="COLD-semCTG folder (default: $SEMMAP_DATA, ../shared/data/cold-semctg, cache)")
    ap.add_argument("--repeats", type=int, default=31)
    ap.add_argument("--quick", action="store_true", help="fewer repeats and a shorter stream (smoke run)")
    ap.add_argument("--skip-compile", action="store_true",
                    help="do not measure the compile time (a fresh process with an empty numba cache)")
    ap.add_argument("--skip-reproduce", action="store_true",
                    help="do not time the `semmap reproduce` commands (baselines and categorizer take minutes)")
    ap.add_argument("--skip-perception", action="store_true",
                    help="do not measure the recognizer and semmap map on images (minutes; needs torch)")
    args = ap.parse_args(argv)
    data = args.data or os.environ.get("SEMMAP_DATA")
    if data is None and (REPO.parent / "shared/data/cold-semctg").is_dir():
        data = str(REPO.parent / "shared/data/cold-semctg")
    repeats = 3 if args.quick else args.repeats
    rng = np.random.default_rng(0)
    cfg = get_config("A")
    seqs = load_cold(cold_data_dir(data))
    n_samples = sum(s.positions.shape[0] for s in seqs)
    out = {"semmap_version": semmap.__version__, "jit": JIT_ENABLED, "repeats": repeats,
           "cold_samples": n_samples}

    out["numba_compile_seconds"] = compile_seconds(data) if JIT_ENABLED and not args.skip_compile else None
    out.update(whole_process(str(cold_data_dir(data)), 3 if args.quick else 7))
    out["reproduce"] = None if args.skip_reproduce else reproduce_seconds(
        str(cold_data_dir(data)), ("topology",) if args.quick else REPRODUCE)
    t0 = time.perf_counter()
    mapper = pipeline(seqs, cfg)  # first call: numba loads its on-disk cache
    out["warmup_seconds"] = time.perf_counter() - t0

    t = median_time(lambda: pipeline(seqs, cfg), repeats)
    out["pipeline_seconds"] = t
    out["pipeline_samples_per_s"] = n_samples / t

    def one_by_one():
        m = SemanticMapper(cfg)
        for s in seqs[:6]:
            m.new_environment(s.name)
            for p, r in zip(s.positions, s.objects):
                m.observe(p, r)
    n_one = sum(s.positions.shape[0] for s in seqs[:6])
    out["observe_one_us"] = median_time(one_by_one, max(1, repeats // 2)) / n_one * 1e6

    def semmap_only():
        for s in seqs:
            TopologicalMap(**cfg.semmap).learn_many(s.positions, s.objects)
    out["semmap_samples_per_s"] = n_samples / median_time(semmap_only, repeats)

    emitted = np.concatenate([TopologicalMap(**cfg.semmap).learn_many(s.positions, s.objects) for s in seqs])
    out["olarfdssom_transitions"] = int(emitted.shape[0])
    out["olarfdssom_learn_per_s"] = emitted.shape[0] / median_time(
        lambda: OLARFDSSOM.from_config(cfg.olarfdssom).partial_fit(emitted), repeats)
    nodes = np.concatenate([mapper.maps_[s.name].objects_ for s in seqs])
    out["olarfdssom_predict_per_s"] = nodes.shape[0] / median_time(lambda: mapper.model_.predict(nodes), repeats)

    def all_data():
        ex.all_data(ex.MapCache({s.name: s for s in seqs}), cfg, 30, 0)
    out["all_data_seconds"] = median_time(all_data, max(1, repeats // 2))

    steps = {}
    for m in (18, 128, 1024):
        for k in (10, 100, 1000):
            som = som_with_nodes(k, m, rng)
            X = rng.random((max(50, 20000 // (k * m // 100 + 1)), m))
            t = median_time(lambda: som.partial_fit(X), repeats)
            steps[f"{k}x{m}"] = t / X.shape[0] * 1e6
    out["olarfdssom_step_us"] = steps
    # cost per node x dimension: flat if the step is linear in nodes x dimension
    out["olarfdssom_ns_per_node_dim"] = {k: v * 1e3 / (int(k.split("x")[0]) * int(k.split("x")[1]))
                                         for k, v in steps.items()}
    # the cost of one more node x dimension (100 -> 1000 nodes), per dimension: the
    # same for every dimension when the step is linear in nodes x dimension (the
    # per-node-dim figures above also carry the step's fixed cost, large at 10 nodes)
    out["olarfdssom_marginal_ns_per_node_dim"] = {
        str(m): (steps[f"1000x{m}"] - steps[f"100x{m}"]) * 1e3 / (900 * m) for m in (18, 128, 1024)}

    sem_steps = {}
    for k in (100, 10_000, 100_000):
        side = int(np.ceil(np.sqrt(k)))
        P = walk(20000, rng, extent=side - 1.0)
        R = np.zeros((P.shape[0], 18))
        R[rng.random(P.shape[0]) < 0.1, 3] = 0.5
        tmap = map_with_nodes(k, cfg)
        # the same map again and again: the walk stays inside it, so it hardly grows
        sem_steps[str(k)] = median_time(lambda: tmap.learn_many(P, R), repeats) / P.shape[0] * 1e9
    out["semmap_step_ns"] = sem_steps
    out["semmap_step_ratio_1e5_vs_100"] = sem_steps["100000"] / sem_steps["100"]
    out["scaling"] = (scaling(cfg, repeats, rng, nodes=(100, 10_000), environments=(1, 100)) if args.quick
                      else scaling(cfg, repeats, rng))

    # a 10^6-sample stream with node limits: memory must stay flat
    n_stream = 200_000 if args.quick else 1_000_000
    lim_cfg = cfg.replace({"n_max": 2000}, {"n_max": 200})
    P = walk(n_stream, rng, extent=200.0, step=0.2)
    R = (rng.random((n_stream, 18)) < 0.05) * rng.random((n_stream, 18))
    # warm-up: these arrays are writable, the COLD ones read-only, and numba compiles
    # (or loads) a kernel per array type; a compile must not count as stream memory
    SemanticMapper(lim_cfg).observe_many(P[:1000], R[:1000])
    m = SemanticMapper(lim_cfg)
    m.new_environment("soak")
    tracemalloc.start()
    chunk = 20_000
    peaks = []
    t0 = time.perf_counter()
    for i in range(0, n_stream, chunk):
        m.observe_many(P[i:i + chunk], R[i:i + chunk])
        peaks.append(tracemalloc.get_traced_memory()[0] / 2 ** 20)
    elapsed = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    out["stream"] = {"samples": n_stream, "samples_per_s": n_stream / elapsed,
                     "map_nodes": m.maps_["soak"].n_nodes, "clusters": m.model_.n_clusters_,
                     "traced_mb_after_first_chunk": peaks[0], "traced_mb_at_end": peaks[-1],
                     "traced_peak_mb": peak / 2 ** 20,
                     "process_max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
    out["perception"] = None
    if not args.skip_perception and importlib.util.find_spec("torch") and importlib.util.find_spec("rosbags"):
        from perception import perception

        out["perception"] = perception(quick=args.quick)
    out["live_page"] = live_page_slowdown(seqs, cfg, pairs=2 if args.quick else 15, seconds=0.5 if args.quick else 1.0)
    out["targets"] = targets(out)
    return out


def targets(out: dict) -> dict:
    """Each target of the Performance issue with the figure it is judged on."""
    marginal = list(out["olarfdssom_marginal_ns_per_node_dim"].values())
    spread = max(marginal) / min(marginal)  # flat (within 2x) when linear in nodes x dimension
    growth = out["stream"]["traced_mb_at_end"] / out["stream"]["traced_mb_after_first_chunk"]
    rows = {
        "pipeline_samples_per_s >= 1e7": (out["pipeline_samples_per_s"], out["pipeline_samples_per_s"] >= 1e7),
        "all_data_seconds <= 1": (out["all_data_seconds"], out["all_data_seconds"] <= 1.0),
        "semmap_step_ratio_1e5_vs_100 <= 3": (out["semmap_step_ratio_1e5_vs_100"],
                                              out["semmap_step_ratio_1e5_vs_100"] <= 3.0),
        "olarfdssom marginal ns per node x dim, max/min over dimensions <= 2": (spread, spread <= 2.0),
        "stream memory end / first chunk <= 1.5": (growth, growth <= 1.5),
    }
    # how cost grows, in ratios measured in one run: per sample flat (within 3x for the map's size,
    # whose grid search is not free, 1.5x for environments), memory per environment flat, and
    # save/load at most linear in the model's size (the sizes' ratio)
    sc = out.get("scaling")
    if sc:
        (small, large), (few, many) = sc["sizes"]["nodes"], sc["sizes"]["environments"]
        for key, what, limit in (("observe_nodes_ratio", f"{large} vs {small} map nodes", 3.0),
                                 ("observe_environments_ratio", f"{many} vs {few} environments", 1.5),
                                 ("memory_per_environment_ratio", f"{many} vs {few} environments", 1.5),
                                 ("save_load_nodes_ratio", f"{large} vs {small} map nodes", large / small),
                                 ("save_load_environments_ratio", f"{many} vs {few} environments", many / few)):
            rows[f"{key}, {what} <= {limit:g}"] = (sc[key], sc[key] <= limit)
    # whole processes (Performance II); Java's figures: cold pass 0.38 s, reproduce all-data 2.6 s;
    # judged with the kernels compiled ahead of time when `semmap compile` has run
    for key, limit in (("import_seconds", 0.3), ("cold_pass_seconds", 0.5), ("reproduce_all_data_seconds", 1.3)):
        if out.get(key) is not None:
            rows[f"{key} <= {limit}"] = (out[key], out[key] <= limit)
    for command, t in (out.get("reproduce") or {}).items():
        rows[f"reproduce {command} seconds <= {REPRODUCE_TARGET_SECONDS:g}"] = (
            t["seconds"], t["seconds"] <= REPRODUCE_TARGET_SECONDS)
    seen = out.get("perception")
    if seen:
        rows["map_vs_recognizer >= 0.95"] = (seen["map_vs_recognizer"], seen["map_vs_recognizer"] >= 0.95)
        fastest = max(seen["recognizer_speedup_vs_torch"].values())
        rows["fastest CPU runtime / torch images per s >= 2"] = (fastest, fastest >= 2.0)
    if out.get("live_page"):
        slowdown = out["live_page"]["slowdown"]
        rows["live page slowdown <= 10%"] = (max(slowdown, 0.0), slowdown <= 0.10)
    return {k: {"value": v, "met": bool(ok)} for k, (v, ok) in rows.items()}


if __name__ == "__main__":
    print(json.dumps(main(), indent=1))

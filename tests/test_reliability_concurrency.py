"""Reliability, part 3: one thread trains while others query and save.

docs/method.md, section 1: "a category can be asked for at any moment, from another thread,
while training goes on". Promises proved here (docs/reliability.md):

* a stress run -- one training thread (observe, observe_many, new and switched
  environments) and several querying threads (categories, category_of,
  OLARFDSSOM.predict, map snapshots, label / name_of, save + load) for a
  bounded time -- raises nothing unexpected, and every answer equals the answer
  of a complete model state: the state after k training calls, where k lies
  between the number of calls finished when the query started and when it
  returned (+1 for the call in flight). The states are recomputed afterwards
  by replaying the same training calls on a fresh mapper;
* another process loading the model file while this one keeps saving always
  gets a complete file.

The defects found while writing this suite are fixed; each keeps the test
that found it.
"""
from __future__ import annotations

import hashlib
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import semmap.core.mapper as mapper_module
from semmap.exceptions import InputError, NotFittedError
from semmap.core.mapper import SemanticMapper

CONFIG = {"base": "A", "semmap": {"n_max": 400}, "olarfdssom": {"n_max": 60}}
ENVS = ("north", "south", "east")
DIM = 18


def h(*parts) -> str:
    d = hashlib.sha256()
    for p in parts:
        if isinstance(p, np.ndarray):
            d.update(f"{p.dtype.str}{p.shape}".encode())
            d.update(np.ascontiguousarray(p).tobytes())
        else:
            d.update(repr(p).encode())
    return d.hexdigest()[:24]


def learned_digest(sm: SemanticMapper) -> str:
    """Digest of everything learned (labels excluded: a reader thread sets them)."""
    parts = []
    for k, v in sorted(sm.model_.get_state().items()):
        parts += [k, v]
    for name, m in sm.maps_.items():
        parts.append(name)
        for k, v in sorted(m.get_state().items()):
            parts += [k, v]
    parts += [sm.environment_, sm.n_transitions_]
    return h(*parts)


def training_schedule(seed=11, n_ops=1500):
    """A deterministic list of training calls over three environments, after a
    prologue that creates the environments and gives each its first sample
    (their allocation races with map readers: see test_first_sample_of_a_map_is_atomic)."""
    rng = np.random.default_rng(seed)
    pos = {e: rng.normal(0.0, 5.0, 2) for e in ENVS}
    prologue = []
    for env in ENVS:
        prologue += [("new_environment", env), ("observe", pos[env], rng.random(DIM) * 0.5)]
    ops, current = [], ENVS[-1]
    for i in range(n_ops):
        r = rng.random()
        if r < 0.02:
            current = ENVS[int(rng.integers(len(ENVS)))]
            ops.append(("switch_environment", current))
            continue
        n = int(rng.integers(1, 40)) if r < 0.75 else 1
        P = pos[current] + np.cumsum(rng.normal(0.0, 0.9, (n, 2)), axis=0)
        pos[current] = P[-1]
        R = rng.random((n, DIM)) * (rng.random((n, DIM)) < 0.2)
        ops.append(("observe_many", P, R) if n > 1 else ("observe", P[0], R[0]))
    return prologue, ops


def apply(sm: SemanticMapper, op) -> None:
    getattr(sm, op[0])(*op[1:])


def query_answers(sm: SemanticMapper, X: np.ndarray) -> dict:
    """What every query would answer on the (quiescent) state of ``sm``."""
    out = {"learned": learned_digest(sm)}
    fitted = sm.model_.n_clusters_ > 0
    out["predict"] = h(sm.model_.predict(X)) if fitted else "not fitted"
    for env in ENVS:
        m = sm.maps_.get(env)
        if m is None:
            out[("categories", env)] = "unknown"
            out[("nodes", env)] = None
            out[("map", env)] = "unknown"
            continue
        cats = sm.categories(env) if fitted else None
        out[("categories", env)] = h(cats) if fitted else "not fitted"
        out[("cats", env)] = cats
        out[("nodes", env)] = m.n_nodes
        out[("map", env)] = h(*[v for _, v in sorted(m.get_state().items())])
    return out


def expected_category_of(state: dict, env: str, node: int):
    if state[("nodes", env)] is None:
        return "unknown"
    if not 0 <= node < state[("nodes", env)]:
        return "bad node"
    cats = state.get(("cats", env))
    return "not fitted" if cats is None else int(cats[node])


@pytest.mark.slow
def test_training_thread_and_querying_threads_never_see_a_torn_state(tmp_path):
    prologue, ops = training_schedule()
    X = np.random.default_rng(3).random((40, DIM)) * (np.random.default_rng(4).random((40, DIM)) < 0.3)
    sm = SemanticMapper(CONFIG)
    done = [0]  # training calls finished
    stop = threading.Event()
    errors: list[BaseException] = []
    observations: list[tuple] = []  # (first, last, key, answer)
    lock = threading.Lock()
    counts: dict[str, int] = {}

    def note(first, key, answer):
        with lock:
            observations.append((first, done[0], key, answer))
            counts[key[0] if isinstance(key, tuple) else key] = counts.get(
                key[0] if isinstance(key, tuple) else key, 0) + 1

    def guarded(fn):
        def run():
            try:
                fn()
            except BaseException as exc:  # pragma: no cover - reported below
                errors.append(exc)
                stop.set()
        return run

    @guarded
    def trainer():
        deadline = time.monotonic() + 10.0
        for op in ops:
            if stop.is_set() or time.monotonic() > deadline:
                break
            apply(sm, op)
            done[0] += 1
            time.sleep(0.0003 if op[0] != "observe" else 0.0)
        stop.set()

    @guarded
    def categories_reader():
        rng = np.random.default_rng(1)
        while not stop.is_set():
            env = ENVS[int(rng.integers(3))]
            first = done[0]
            try:
                answer = h(sm.categories(env))
            except NotFittedError:
                answer = "not fitted"
            except InputError:
                answer = "unknown"
            note(first, ("categories", env), answer)
            node = int(rng.integers(0, 60))
            first = done[0]
            try:
                answer = sm.category_of(env, node)
            except NotFittedError:
                answer = "not fitted"
            except InputError as exc:
                answer = "unknown" if "unknown environment" in str(exc) else "bad node"
            note(first, ("category_of", env, node), answer)

    @guarded
    def model_reader():
        rng = np.random.default_rng(2)
        while not stop.is_set():
            first = done[0]
            try:
                answer = h(sm.model_.predict(X))
            except NotFittedError:
                answer = "not fitted"
            note(first, ("predict",), answer)
            env = ENVS[int(rng.integers(3))]
            first = done[0]
            m = sm.maps_.get(env) if "maps_" in sm.__dict__ else None
            answer = "unknown" if m is None else h(*[v for _, v in sorted(m.get_state().items())])
            note(first, ("map", env), answer)
            n = sm.n_transitions_ if "n_transitions_" in sm.__dict__ else 0
            assert n >= getattr(model_reader, "last", 0), "n_transitions_ went backwards"
            model_reader.last = n

    @guarded
    def labeller():
        while not stop.is_set():
            ids = sm.model_.cluster_ids_ if sm.model_.n_clusters_ else np.zeros(0, dtype=np.int64)
            for cid in ids[:5].tolist():
                try:
                    sm.label(cid, f"place {cid}")
                except InputError:
                    pass  # the cluster was removed in between: refused, as documented
                name = sm.name_of(cid)
                # a label names the cluster that predicts its anchor now, which learning may change
                assert name is None or name.startswith("place ")
                note(done[0], ("label",), None)
            time.sleep(0.001)

    @guarded
    def saver():
        k = 0
        while not stop.is_set():
            path = tmp_path / f"snapshot{k % 3}.semmap"
            first = done[0]
            sm.save(path)
            last = done[0]
            loaded = SemanticMapper.load(path)
            assert all(text.startswith("place ") for text in loaded.labels_.values())
            assert set(loaded.labels_) <= set(loaded.model_.cluster_ids_.tolist())
            with lock:
                observations.append((first, last, ("learned",), learned_digest(loaded)))
                counts["save"] = counts.get("save", 0) + 1
            k += 1

    for op in prologue:
        apply(sm, op)
    threads = [threading.Thread(target=f, name=f.__name__) for f in
               (trainer, categories_reader, categories_reader, model_reader, labeller, saver)]
    start = time.monotonic()
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    elapsed = time.monotonic() - start
    assert not any(t.is_alive() for t in threads)
    assert not errors, errors
    n_done = done[0]
    assert n_done > 200

    # replay the same training calls alone, recording what each state answers
    replay = SemanticMapper(CONFIG)
    for op in prologue:
        apply(replay, op)
    states = [query_answers(replay, X)]
    for op in ops[:n_done]:
        apply(replay, op)
        states.append(query_answers(replay, X))
    assert learned_digest(replay) == learned_digest(sm)

    for first, last, key, answer in observations:
        window = states[first:min(last + 1, n_done) + 1]
        if key[0] == "label":
            continue
        if key[0] == "category_of":
            candidates = {expected_category_of(s, key[1], key[2]) for s in window}
        elif key[0] == "predict":
            candidates = {s["predict"] for s in window}
        elif key[0] == "learned":
            candidates = {s["learned"] for s in window}
        else:
            candidates = {s[key] for s in window}
        assert answer in candidates, (
            f"{key}: answer seen between training calls {first} and {last} matches none of those states")
    assert all(counts.get(k, 0) > 20 for k in ("categories", "category_of", "predict", "map", "label")), counts
    assert counts.get("save", 0) >= 5, counts
    assert not list(tmp_path.glob(".*.tmp"))
    print(f"\nconcurrency: {n_done} training calls in {elapsed:.1f} s; checked {len(observations)} answers "
          f"against the replayed states: {counts}")


SAVER = textwrap.dedent('''
    import sys, time
    import numpy as np
    from semmap.core.mapper import SemanticMapper
    path, seconds = sys.argv[1], float(sys.argv[2])
    sm = SemanticMapper({config!r})
    rng = np.random.default_rng(0)
    pos = np.zeros(2)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        P = pos + np.cumsum(rng.normal(0.0, 0.9, (30, 2)), axis=0)
        pos = P[-1]
        sm.observe_many(P, rng.random((30, 18)) * (rng.random((30, 18)) < 0.2))
        sm.save(path)
        print(sm.n_transitions_, flush=True)
''')


def test_another_process_always_loads_a_complete_file(tmp_path):
    """A second process (a user interface, a backup job) loading the model file
    while the robot keeps saving it always gets a complete, valid model."""
    path = tmp_path / "live.semmap"
    script = tmp_path / "saver.py"
    script.write_text(SAVER.format(config=CONFIG))
    proc = subprocess.Popen([sys.executable, str(script), str(path), "4"], stdout=subprocess.PIPE, text=True)
    try:
        proc.stdout.readline()  # the first save is done
        loads, seen = 0, set()
        while proc.poll() is None:
            sm = SemanticMapper.load(path)  # never a ModelFileError
            seen.add(sm.n_transitions_)
            loads += 1
    finally:
        proc.wait(timeout=60)
    saved = {int(line) for line in proc.stdout.read().split()}
    assert proc.returncode == 0
    assert loads > 10 and len(seen) > 3
    print(f"\nconcurrent loads: {loads}, {len(seen)} distinct saves seen of {len(saved) + 1}")


def test_first_sample_of_a_map_is_atomic(monkeypatch):
    import semmap.core.topological_map as tm

    sm = SemanticMapper("A")
    sm.new_environment("lab")
    m = sm.maps_["lab"]
    before = h(*[v for _, v in sorted(m.get_state().items())])
    real_room = tm.TopologicalMap._ensure_room
    inside = threading.Event()

    def slow_room(self):  # called after _allocate published the new arrays
        inside.set()
        time.sleep(0.3)
        real_room(self)

    monkeypatch.setattr(tm.TopologicalMap, "_ensure_room", slow_room)
    t = threading.Thread(target=sm.observe, args=([0.0, 0.0], [0.5, 0.1]))
    t.start()
    assert inside.wait(5)
    seen = h(*[v for _, v in sorted(m.get_state().items())])  # while the first observe is running
    t.join()
    after = h(*[v for _, v in sorted(m.get_state().items())])
    assert seen in (before, after)


def test_queries_during_lazy_initialisation(monkeypatch):
    real = mapper_module.OLARFDSSOM.from_config
    entered = threading.Event()

    def slow_from_config(params):  # widen the window the race needs
        entered.set()
        time.sleep(0.3)
        return real(params)

    monkeypatch.setattr(mapper_module.OLARFDSSOM, "from_config", staticmethod(slow_from_config))
    sm = SemanticMapper("A")
    t = threading.Thread(target=sm.observe, args=([0.0, 0.0], [0.5, 0.1]))
    t.start()
    entered.wait(5)
    try:
        assert sm.name_of(0) is None
        assert sm.n_objects in (None, 2)
    finally:
        t.join()

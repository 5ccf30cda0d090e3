"""The live page of ``semmap serve``: the event stream while a mapper learns.

A bounded load test (20 event-stream clients on 127.0.0.1 while mapping runs
for a few seconds; every snapshot consistent, at least two a second) and
``semmap demo --serve`` end to end (the buildings fill in; a label given
during the demo is in the saved model)."""
from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from app_support import check_snapshot, read_events
from semmap import SemanticMapper, sim
from semmap.views.app.server import LiveServer
from semmap.views.live import close_all, feed

REPO = Path(__file__).resolve().parents[1]
CLIENTS = 20


def test_twenty_clients_follow_the_mapping(tmp_path):
    import httpx

    recordings = sim.default_recordings(1, runs=2, seed=3)
    warm = SemanticMapper("A")  # numba loads its kernels here, not while the clients count
    warm.observe_many(recordings[0].positions[:500], recordings[0].objects[:500])
    mapper = SemanticMapper("A", object_names=list(recordings[0].object_names))
    server = LiveServer(None, tmp_path / "model.semmap", host="127.0.0.1", port=0)
    stop = threading.Event()
    received = [[] for _ in range(CLIENTS)]
    errors: list = []
    clients = [httpx.Client(base_url=f"http://127.0.0.1:{server.port}") for _ in range(CLIENTS)]
    readers = [threading.Thread(target=read_events, args=(c, stop, received[k], errors), daemon=True)
               for k, c in enumerate(clients)]
    try:
        for r in readers:
            r.start()
        time.sleep(0.5)  # every client connected; the first snapshot (no mapper yet) is out
        t0 = time.monotonic()
        for rec in recordings:  # about 3 s of mapping
            mapper.new_environment(rec.name)
            feed(mapper, rec.positions, rec.objects, [server], stamps=rec.times, rate=4000)
        duration = time.monotonic() - t0
        time.sleep(3 * server.hub.interval)  # the last change reaches every client
    finally:
        stop.set()
        close_all([server])  # ends every stream
        for r in readers:
            r.join(30)
        for c in clients:
            c.close()
    assert not errors, errors[:3]
    assert not any(r.is_alive() for r in readers)
    final = {rec.name: mapper.maps_[rec.name].n_nodes for rec in recordings}
    for events in received:
        for event in events:
            check_snapshot(event)
        versions = [e["version"] for e in events]
        assert versions == sorted(set(versions)), "events out of order or repeated"
        transitions = [e["n_transitions"] for e in events]
        assert transitions == sorted(transitions)
        live = [e for e in events if e["map"] is not None]
        assert len(live) >= 2 * duration, f"{len(live)} snapshots in {duration:.1f} s of mapping"
        # the first run's map grows, then the second run's map appears and grows
        envs = [e["map"]["environment"] for e in live]
        assert envs == sorted(envs, key=[r.name for r in recordings].index)
        for name in final:
            sizes = [len(e["map"]["nodes"]) for e in live if e["map"]["environment"] == name]
            assert sizes == sorted(sizes) and len(set(sizes)) >= 3
        last = live[-1]
        assert last["n_transitions"] == mapper.n_transitions_
        assert len(last["map"]["nodes"]) == final[recordings[-1].name]


def _lines(stream, into: queue.Queue) -> None:
    for line in stream:
        into.put(line)
    into.put(None)


def _wait_for(lines: queue.Queue, words: str, timeout: float, seen: list) -> str:
    deadline = time.monotonic() + timeout
    while True:
        line = lines.get(timeout=max(deadline - time.monotonic(), 0.01))
        assert line is not None, "the command ended early:\n" + "".join(seen)
        seen.append(line)
        if words in line:
            return line


def test_demo_serve_fills_the_buildings_in_live(tmp_path):
    import httpx

    out = tmp_path / "demo"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))
    proc = subprocess.Popen(
        [sys.executable, "-m", "semmap.cli", "demo", "--serve", "127.0.0.1:0", "--buildings", "1", "--runs", "2",
         "--rate", "3000", "--no-figures", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=_lines, args=(proc.stdout, lines), daemon=True).start()
    seen: list = []
    events: list = []
    try:
        url = _wait_for(lines, "semantic map page:", 120, seen).split(": ", 1)[1].strip()
        assert url.startswith("http://127.0.0.1:") and "#token" not in url
        stop, errors = threading.Event(), []
        client = httpx.Client(base_url=url)
        reader = threading.Thread(target=read_events, args=(client, stop, events, errors), daemon=True)
        reader.start()
        deadline = time.monotonic() + 120
        while not any(e["map"] and len(e["map"]["nodes"]) > 20 and e["clusters"] for e in events):
            assert time.monotonic() < deadline and proc.poll() is None, "".join(seen) + proc.stderr.read()
            time.sleep(0.1)
        for _ in range(10):  # the place model may remove a cluster between the two requests
            cluster = max(client.get("/api/state").json()["clusters"], key=lambda c: c["nodes"])["id"]
            response = client.post("/api/labels", json={"cluster": cluster, "text": "named while mapping"})
            if response.status_code != 400:
                break
        assert response.status_code == 201, response.text
        _wait_for(lines, "serving until Ctrl-C", 120, seen)
        time.sleep(0.6)
        stop.set()
        cluster = client.get("/api/state").json()["clusters"][0]["id"]
        assert client.post("/api/labels", json={"cluster": cluster, "text": "named after mapping"}).status_code == 201
        reader.join(30)
        client.close()
        assert not errors, errors
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(60)
    assert proc.returncode == 0, proc.stderr.read()
    for event in events:
        check_snapshot(event)
    runs = [e["map"]["environment"] for e in events if e["map"]]
    assert runs[0] == "linear-0/run-1" and runs[-1] == "linear-0/run-2"
    growth = [len(e["map"]["nodes"]) for e in events if e["map"] and e["map"]["environment"] == "linear-0/run-1"]
    assert len(set(growth)) >= 5, f"the first run was seen at only {sorted(set(growth))} nodes"
    saved = SemanticMapper.load(out / "model.semmap")
    assert {"named while mapping", "named after mapping"} <= {l["text"] for l in saved.labels()}
    assert saved.n_transitions_ == events[-1]["n_transitions"]
    assert not (out / "model.semmap.lock").exists() or _lock_is_free(out / "model.semmap")


def _lock_is_free(path: Path) -> bool:
    from semmap.core.persistence import model_lock

    with model_lock(path, owner="test"):
        return True


def test_map_serve_shows_the_recording_and_keeps_the_labels(tmp_path, cold_dir):
    import httpx

    name = "freiburg_1_cloudy_1_20_semCTG"
    out = tmp_path / "map"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))
    proc = subprocess.Popen(
        [sys.executable, "-m", "semmap.cli", "map", "--vectors", str(cold_dir / "paths" / f"path_cold_{name}.arff"),
         "--environment", "freiburg", "--out", str(out), "--serve", "127.0.0.1:0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=_lines, args=(proc.stdout, lines), daemon=True).start()
    seen: list = []
    try:
        url = _wait_for(lines, "semantic map page:", 120, seen).split(": ", 1)[1].strip()
        _wait_for(lines, "serving until Ctrl-C", 180, seen)
        with httpx.Client(base_url=url) as client:
            state = client.get("/api/state").json()
            assert state["environments"] == ["freiburg"]
            nodes = client.get("/api/map/freiburg").json()["nodes"]
            cluster = max(state["clusters"], key=lambda c: c["nodes"])["id"]
            response = client.post("/api/labels", json={"environment": "freiburg", "node": 0, "text": "entrance"})
            assert response.status_code == 201, response.text
            assert client.post("/api/labels", json={"cluster": cluster, "text": "corridor"}).status_code == 201
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(60)
    assert proc.returncode == 0, proc.stderr.read()
    saved = SemanticMapper.load(out / "model.semmap")
    assert saved.maps_["freiburg"].n_nodes == len(nodes) > 10
    assert [(l["text"], l["kind"]) for l in saved.labels()] == [("entrance", "place"), ("corridor", "cluster")]
    assert _lock_is_free(out / "model.semmap")

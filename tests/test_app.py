"""HTTP tests of ``semmap serve`` (semmap/app): every endpoint and bad request
against a real uvicorn server on 127.0.0.1, the token rules, one writer per
model file, and labels that are in the file when the 201 is sent."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from app_support import (  # noqa: F401  (fixtures)
    COLD_NAMES, cold_model, cold_model_file, distance_along, serving,
)
from semmap import SemanticMapper, sim
from semmap.views.app.server import MAX_BODY_BYTES, MAX_LABEL_LENGTH, is_loopback, resolve_token
from semmap.core.palette import cluster_colors

REPO = Path(__file__).resolve().parents[1]


def test_state_describes_the_model(cold_model):
    sm = SemanticMapper.load(cold_model)
    with serving(cold_model) as (server, client):
        response = client.get("/api/state")
    assert response.status_code == 200 and response.headers["content-type"] == "application/json"
    assert response.headers["x-content-type-options"] == "nosniff"
    assert "default-src 'self'" in response.headers["content-security-policy"]
    state = response.json()
    assert state["environments"] == list(COLD_NAMES)
    assert state["current_environment"] == COLD_NAMES[-1]
    assert state["n_transitions"] == sm.n_transitions_
    assert state["labels"] == []
    expected = sm.clusters()
    assert [{k: c[k] for k in ("id", "name", "nodes", "objects")} for c in state["clusters"]] == \
        [{"id": c["id"], "name": c["name"], "nodes": c["nodes"], "objects": [list(o) for o in c["objects"]]}
         for c in expected]
    colors = cluster_colors([c["id"] for c in expected])
    assert {c["id"]: c["color"] for c in state["clusters"]} == colors
    assert sum(c["nodes"] for c in state["clusters"]) == sum(m.n_nodes for m in sm.maps_.values())


def test_map_of_each_environment(cold_model):
    sm = SemanticMapper.load(cold_model)
    with serving(cold_model) as (server, client):
        for env in COLD_NAMES:
            m = sm.maps_[env]
            data = client.get(f"/api/map/{env}").json()
            assert data["environment"] == env
            assert len(data["nodes"]) == m.n_nodes > 10
            assert data["edges"] == m.edges_.tolist()
            assert data["current_node"] == m.current_node_
            xy = np.array([[n["x"], n["y"]] for n in data["nodes"]])
            assert np.array_equal(xy, m.centers_)  # float64 through JSON, exactly
            assert [n["cluster"] for n in data["nodes"]] == sm.categories(env).tolist()
            assert all(n["name"] is None for n in data["nodes"])
            objects = m.objects_
            for n in data["nodes"]:
                values = [v for _, v in n["objects"]]
                assert values == sorted(values, reverse=True) and len(values) <= 3
                assert all(objects[n["id"], sm.object_names.index(o)] == v for o, v in n["objects"])


def test_environment_names_with_slashes(tmp_path):
    rec = sim.default_recordings(1, runs=1)[0]
    assert "/" in rec.name
    sm = SemanticMapper("A", object_names=list(rec.object_names))
    sm.new_environment(rec.name)
    sm.observe_many(rec.positions[:1500], rec.objects[:1500])
    path = sm.save(tmp_path / "model.semmap")
    with serving(path) as (server, client):
        raw = client.get(f"/api/map/{rec.name}")
        quoted = client.get("/api/map/" + rec.name.replace("/", "%2F"))
        assert raw.status_code == quoted.status_code == 200
        assert raw.json() == quoted.json() and len(raw.json()["nodes"]) == sm.maps_[rec.name].n_nodes
        target = sm.categories(rec.name)[-1]
        found = client.get(f"/api/path/{rec.name}", params={"from": 0, "to": str(target)})
        assert found.status_code == 200 and found.json()["nodes"][0] == 0


def test_labels_are_in_the_file_when_the_201_is_sent(cold_model):
    sm = SemanticMapper.load(cold_model)
    env = COLD_NAMES[0]
    cluster = int(sm.categories(env)[0])
    with serving(cold_model) as (server, client):
        response = client.post("/api/labels", json={"cluster": cluster, "text": "  corridor "})
        assert response.status_code == 201
        label = response.json()
        assert label["text"] == "corridor" and label["kind"] == "cluster" and label["cluster"] == cluster
        assert SemanticMapper.load(cold_model).names()[cluster] == "corridor"  # before any other request

        response = client.post("/api/labels", json={"environment": env, "node": 5, "text": "kitchen"})
        assert response.status_code == 201
        place = response.json()
        assert (place["kind"], place["environment"], place["node"]) == ("place", env, 5)
        saved = SemanticMapper.load(cold_model)
        assert [l["text"] for l in saved.labels()] == ["corridor", "kitchen"]
        assert saved.name_at(env, 5) is not None

        state = client.get("/api/state").json()
        assert [l["text"] for l in state["labels"]] == ["corridor", "kitchen"]
        map_names = [n["name"] for n in client.get(f"/api/map/{env}").json()["nodes"]]
        assert map_names == saved.place_names(env) and map_names[5] == "kitchen"  # one name per place

        response = client.delete(f"/api/labels/{place['index']}")
        assert response.status_code == 200 and response.json()["text"] == "kitchen"
        assert [l["text"] for l in SemanticMapper.load(cold_model).labels()] == ["corridor"]


def test_concurrent_labels_are_all_kept(cold_model):
    sm = SemanticMapper.load(cold_model)
    ids = [c["id"] for c in sm.clusters()]
    texts = [f"room {k}" for k in range(24)]
    with serving(cold_model) as (server, client):
        results = [None] * len(texts)

        def post(k):
            results[k] = client.post("/api/labels", json={"cluster": ids[k % len(ids)], "text": texts[k]})

        threads = [threading.Thread(target=post, args=(k,)) for k in range(len(texts))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert [r.status_code for r in results] == [201] * len(texts)
        assert sorted(r.json()["index"] for r in results) == list(range(len(texts)))
    saved = SemanticMapper.load(cold_model)
    assert sorted(l["text"] for l in saved.labels()) == sorted(texts)


def test_path_query(cold_model):
    sm = SemanticMapper.load(cold_model)
    env = COLD_NAMES[0]
    cats = sm.categories(env)
    distance = np.hypot(*(sm.maps_[env].centers_ - sm.maps_[env].centers_[0]).T)
    far = int(np.argmax(np.where(cats != cats[0], distance, -1)))  # another category, far away
    target = int(cats[far])
    with serving(cold_model) as (server, client):
        assert client.post("/api/labels", json={"cluster": target, "text": "the far room"}).status_code == 201
        for to in ("the far room", str(target)):
            response = client.get(f"/api/path/{env}", params={"from": 0, "to": to})
            assert response.status_code == 200, response.text
            data = response.json()
            nodes = data["nodes"]
            assert nodes[0] == 0 and cats[nodes[-1]] == target and len(nodes) >= 2
            edges = {tuple(e) for e in sm.maps_[env].edges_.tolist()}
            assert all((min(a, b), max(a, b)) in edges for a, b in zip(nodes, nodes[1:]))
            assert data["length"] == pytest.approx(distance_along(sm.maps_[env].centers_, nodes), rel=1e-12)
            assert (nodes, data["length"]) == (lambda p: ([int(n) for n in p[0]], float(p[1])))(
                SemanticMapper.load(cold_model).path(env, 0, target))


BAD_REQUESTS = [
    # (method, url, keyword arguments of httpx, status, words of the error)
    ("GET", "/api/map/nowhere", {}, 404, "unknown environment"),
    ("GET", "/api/nothing", {}, 404, "not found"),
    ("PUT", "/api/labels", {"json": {}}, 405, "method not allowed"),
    ("POST", "/api/labels", {"content": b'{"cluster": 1, "text": "a"}'}, 415, "json"),
    ("POST", "/api/labels", {"content": b"{", "headers": {"content-type": "application/json"}}, 400, "not valid json"),
    ("POST", "/api/labels", {"json": [1, 2]}, 400, "json object"),
    ("POST", "/api/labels", {"json": {"text": "a"}}, 400, "expected"),
    ("POST", "/api/labels", {"json": {"cluster": 1, "text": "a", "path": "/etc/passwd"}}, 400, "expected"),
    ("POST", "/api/labels", {"json": {"cluster": "1", "text": "a"}}, 400, "integer"),
    ("POST", "/api/labels", {"json": {"cluster": True, "text": "a"}}, 400, "integer"),
    ("POST", "/api/labels", {"json": {"cluster": 10 ** 9, "text": "a"}}, 400, "cluster"),
    ("POST", "/api/labels", {"json": {"cluster": "FIRST", "text": "   "}}, 400, "empty"),
    ("POST", "/api/labels", {"json": {"cluster": "FIRST", "text": "x" * (MAX_LABEL_LENGTH + 1)}}, 400, "at most"),
    ("POST", "/api/labels", {"json": {"cluster": "FIRST", "text": "two\nlines"}}, 400, "control"),
    ("POST", "/api/labels", {"json": {"cluster": "FIRST", "text": 7}}, 400, "string"),
    ("POST", "/api/labels", {"json": {"environment": "nowhere", "node": 0, "text": "a"}}, 404, "unknown environment"),
    ("POST", "/api/labels", {"json": {"environment": "ENV", "node": 10 ** 6, "text": "a"}}, 400, "node"),
    ("POST", "/api/labels", {"json": {"environment": "ENV", "node": -1, "text": "a"}}, 400, "node"),
    ("POST", "/api/labels", {"content": b"[" * (MAX_BODY_BYTES + 1),
                             "headers": {"content-type": "application/json"}}, 413, "at most"),
    ("POST", "/api/labels", {"content": iter([b" " * 1000] * 3), "headers": {"content-type": "application/json"}},
     413, "at most"),  # chunked, no Content-Length
    ("DELETE", "/api/labels/0", {}, 400, "label"),
    ("DELETE", "/api/labels/-1", {}, 400, "non-negative"),
    ("DELETE", "/api/labels/x", {}, 400, "non-negative"),
    ("GET", "/api/path/ENV", {}, 400, "from"),
    ("GET", "/api/path/ENV?from=a&to=x", {}, 400, "node number"),
    ("GET", "/api/path/ENV?from=100000&to=FIRST", {}, 400, "node"),
    ("GET", "/api/path/ENV?from=0&to=no%20such%20name", {}, 400, "no such name"),
    ("GET", "/api/path/nowhere?from=0&to=x", {}, 404, "unknown environment"),
    ("GET", "/api/state", {"headers": {"host": "attacker.example"}}, 400, "host"),
]


def _fill(value, env: str, first: int):
    if value == "ENV":
        return env
    if value == "FIRST":
        return first
    if isinstance(value, dict):
        return {k: _fill(v, env, first) for k, v in value.items()}
    if isinstance(value, str):
        return value.replace("ENV", env).replace("FIRST", str(first))
    return value


@pytest.mark.parametrize("method, url, kwargs, status, words", BAD_REQUESTS, ids=[
    f"{m} {u} {status} {w}" for m, u, _, status, w in BAD_REQUESTS])
def test_bad_requests_get_a_json_error_and_change_nothing(cold_model, method, url, kwargs, status, words):
    sm = SemanticMapper.load(cold_model)
    env, first = COLD_NAMES[0], int(sm.categories(COLD_NAMES[0])[0])
    before = cold_model.read_bytes()
    if "json" in kwargs:
        kwargs = dict(kwargs, json=_fill(kwargs["json"], env, first))
    with serving(cold_model) as (server, client):
        response = client.request(method, _fill(url, env, first), **kwargs)
        assert response.status_code == status, response.text
        assert response.headers["content-type"] == "application/json"
        error = response.json()["error"]
        assert isinstance(error, str) and "\n" not in error and "Traceback" not in error
        words_found = (w in error.lower() for w in words.split())
        assert all(words_found), error
        assert client.get("/api/state").json()["labels"] == []
    assert cold_model.read_bytes() == before


def test_a_failed_save_keeps_nothing(cold_model):
    with serving(cold_model) as (server, client):
        cluster = client.get("/api/state").json()["clusters"][0]["id"]
        saved = cold_model.read_bytes()
        cold_model.unlink()
        cold_model.mkdir()  # the save's rename onto a directory fails
        response = client.post("/api/labels", json={"cluster": cluster, "text": "kitchen"})
        assert response.status_code == 503
        assert "not kept" in response.json()["error"]
        assert client.get("/api/state").json()["labels"] == []
        cold_model.rmdir()
        cold_model.write_bytes(saved)
        assert client.post("/api/labels", json={"cluster": cluster, "text": "kitchen"}).status_code == 201
    assert SemanticMapper.load(cold_model).names()[cluster] == "kitchen"


def test_a_file_changed_behind_the_server_is_not_overwritten(cold_model, tmp_path):
    other = SemanticMapper.load(cold_model)
    cluster = int(other.categories(COLD_NAMES[0])[0])
    with serving(cold_model) as (server, client):
        other.label(cluster, "written by someone else")
        (tmp_path / "other").mkdir()
        other.save(tmp_path / "other" / "model.semmap")
        theirs = (tmp_path / "other" / "model.semmap").read_bytes()
        cold_model.write_bytes(theirs)  # e.g. a copy over the served file
        response = client.post("/api/labels", json={"cluster": cluster, "text": "kitchen"})
        assert response.status_code == 409
        assert "another process" in response.json()["error"] and "not kept" in response.json()["error"]
        assert client.get("/api/state").json()["labels"] == []
    assert cold_model.read_bytes() == theirs


def test_token_rules(cold_model):
    assert resolve_token("127.0.0.1", None) is None and resolve_token("localhost", None) is None
    assert resolve_token("::1", None) is None
    generated = {resolve_token("0.0.0.0", None) for _ in range(3)}
    assert len(generated) == 3 and all(len(t) >= 24 for t in generated)  # a fresh random token each time
    assert resolve_token("192.168.1.5", "given") == "given"
    for bad in ("", "a b", "tab\there"):
        with pytest.raises(ValueError, match="--token"):
            resolve_token("0.0.0.0", bad)
    assert is_loopback("127.0.0.2") and is_loopback("[::1]") and not is_loopback("0.0.0.0")
    assert not is_loopback("example.org")

    with serving(cold_model, token="s3cret-token") as (server, client):
        assert server.url.endswith("#token=s3cret-token")
        cluster = client.get("/api/state").json()["clusters"][0]["id"]  # reading needs no token
        body = {"cluster": cluster, "text": "kitchen"}
        for headers in ({}, {"authorization": "Bearer wrong"}, {"authorization": "s3cret-token"},
                        {"authorization": "Basic s3cret-token"}):
            response = client.post("/api/labels", json=body, headers=headers)
            assert response.status_code == 401 and "token" in response.json()["error"]
            assert client.delete("/api/labels/0", headers=headers).status_code == 401
        assert client.get("/api/state").json()["labels"] == []
        response = client.post("/api/labels", json=body, headers={"authorization": "Bearer s3cret-token"})
        assert response.status_code == 201
        assert client.delete("/api/labels/0", headers={"authorization": "Bearer s3cret-token"}).status_code == 200


def test_page_and_static_files(cold_model):
    with serving(cold_model) as (server, client):
        page = client.get("/")
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        assert "/static/app.js" in page.text and "<script>" not in page.text  # no inline script (CSP)
        for name, kind in (("app.js", "javascript"), ("style.css", "text/css")):
            response = client.get(f"/static/{name}")
            assert response.status_code == 200 and kind in response.headers["content-type"]
        assert client.get("/static/../server.py").status_code == 404
        assert client.get("/static/%2e%2e/server.py").status_code == 404
        js = client.get("/static/app.js").text
        assert "innerHTML" not in js  # model text is set with textContent only


def _env() -> dict:
    return dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))


def _serve_command(model: Path, *extra) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "semmap.cli", "serve", str(model), "--port", "0", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(),
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def test_serve_command_is_the_only_writer(cold_model):
    first = _serve_command(cold_model)
    try:
        url = first.stdout.readline().strip()
        assert url.startswith("semantic map page: http://127.0.0.1:"), url + first.stderr.read()
        deadline = time.monotonic() + 60
        while "serving until Ctrl-C" not in first.stdout.readline():
            assert time.monotonic() < deadline and first.poll() is None
        second = _serve_command(cold_model)
        out, err = second.communicate(timeout=120)
        assert second.returncode == 2
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("semmap: error:"), err
        assert str(first.pid) in lines[0] and "semmap serve" in lines[0]
        import httpx

        base = url.split(": ", 1)[1]
        cluster = httpx.get(base + "api/state").json()["clusters"][0]["id"]
        assert httpx.post(base + "api/labels", json={"cluster": cluster, "text": "lab"}).status_code == 201
    finally:
        first.send_signal(signal.SIGINT)
        out, err = first.communicate(timeout=60)
    assert first.returncode == 0, err
    assert "stopped" in out
    assert SemanticMapper.load(cold_model).names()[cluster] == "lab"
    again = _serve_command(cold_model)  # the lock is free again
    try:
        assert again.stdout.readline().startswith("semantic map page:")
    finally:
        again.send_signal(signal.SIGINT)
        again.communicate(timeout=60)


def test_serve_command_errors_are_one_line(tmp_path, cold_model):
    for args, words in (((str(tmp_path / "missing.semmap"),), "not found"),
                        ((str(cold_model), "--port", "70000"), "port"),
                        ((str(cold_model), "--token", "a b"), "--token")):
        proc = subprocess.run([sys.executable, "-m", "semmap.cli", "serve", *args], capture_output=True, text=True,
                              timeout=120, env=_env())
        assert proc.returncode == 2
        assert proc.stderr.startswith("semmap: error:") and proc.stderr.count("\n") == 1, proc.stderr
        assert words in proc.stderr

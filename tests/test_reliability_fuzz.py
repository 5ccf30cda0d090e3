"""Reliability, part 6: fuzzing the ways in (docs/reliability.md, section 6).

* Any request to the page's server, built byte by byte (any method, path, query,
  headers and body) and sent over a real socket to a real server on 127.0.0.1, is
  answered below 500; every error is one line of JSON; a refused request leaves the
  model file as it was, and the file always loads.
* Any label text, through every way a label enters (the Python API, the HTTP API,
  ``semmap label``, a model file written by an older semmap), meets the one rule
  (:func:`semmap.core.naming.label_text`): accepted everywhere as the same text, or
  refused everywhere with one line; nothing accepted can break a page, a file or
  ``semmap show`` afterwards.

Both are bounded (a few hundred examples, seconds each on 2 cores); ``make test``
runs them with the rest.
"""
from __future__ import annotations

import contextlib
import io
import json
import shutil
import socket
import zipfile
from pathlib import Path
from urllib.parse import quote, quote_from_bytes

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from semmap import SemanticMapper
from semmap.core import persistence
from semmap.exceptions import InputError, ModelFileError
from test_reliability_hostile import build_small_model

pytest.importorskip("starlette", reason="semmap[app] is not installed")
pytest.importorskip("uvicorn", reason="semmap[app] is not installed")

FUZZ = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
                database=None)

# ---------------------------------------------------------------------- requests
#: Pieces a path is made of: the API's own words, numbers in every script, and noise.
WORDS = ["", "api", "state", "map", "labels", "path", "events", "static", "app.js", "index.html", "..", ".",
         "lab", "hall", "2", "hall/2", "0", "1", "2", "-1", "01", "1.5", "1e3", "²", "١", "１", "𝟏", "9" * 30,
         "9" * 5000, "%", "%2F", "%00", "\ud800", "\x00", "\x1b[2J", "<script>", "' OR 1=1", "null", "true"]
PREFIXES = ["/", "/api/", "/api/state", "/api/map/", "/api/labels", "/api/labels/", "/api/path/", "/api/events",
            "/static/", "/api/map/lab", "/api/path/lab", "/api/path/hall/2"]
METHODS = ["GET", "POST", "DELETE", "PUT", "PATCH", "HEAD", "OPTIONS", "TRACE", "CONNECT", "BREW", "get"]
CONTENT_TYPES = ["application/json", "application/json; charset=utf-8", "APPLICATION/JSON", "text/plain",
                 "application/x-www-form-urlencoded", "multipart/form-data; boundary=x", "", None]


def _encoded(piece) -> str:
    """A path or query piece as the bytes a client may send: percent-encoded, whatever it holds."""
    if isinstance(piece, bytes):
        return quote_from_bytes(piece, safe="")
    return quote(piece.encode("utf-8", "surrogatepass"), safe="")


pieces = st.one_of(st.sampled_from(WORDS), st.text(max_size=12), st.binary(max_size=12))
texts = st.text(st.characters(exclude_categories=()), max_size=70)
json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-2 ** 70, 2 ** 70) | st.floats() | texts,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.sampled_from(["cluster", "text", "node",
                                                                                 "environment", "x"]) | texts,
                                                                inner, max_size=4),
    max_leaves=12)
label_bodies = st.one_of(
    st.fixed_dictionaries({"cluster": st.integers(-2, 5) | json_values, "text": texts | json_values}),
    st.fixed_dictionaries({"environment": st.sampled_from(["lab", "hall/2", "nowhere"]) | json_values,
                           "node": st.integers(-2, 300) | json_values, "text": texts | json_values}))
bodies = st.one_of(st.just(b""), st.binary(max_size=300),
                   label_bodies.map(lambda d: json.dumps(d).encode()),
                   json_values.map(lambda v: json.dumps(v).encode()),
                   st.integers(1, 2100).map(lambda n: b"[" * n), st.integers(2000, 3000).map(lambda n: b" " * n))


@st.composite
def requests(draw) -> tuple[str, bytes, bytes]:
    method = draw(st.sampled_from(METHODS) | st.from_regex(r"[A-Z]{1,10}", fullmatch=True))
    path = draw(st.sampled_from(PREFIXES)) + "/".join(_encoded(p) for p in draw(st.lists(pieces, max_size=3)))
    query = draw(st.lists(st.tuples(st.sampled_from(["from", "to", "x", "from"]) | pieces, pieces), max_size=3))
    if query:
        path += "?" + "&".join(f"{_encoded(k)}={_encoded(v)}" for k, v in query)
    body = draw(bodies)
    headers = [b"Connection: close"]
    content_type = draw(st.sampled_from(CONTENT_TYPES))
    if content_type is not None:
        headers.append(b"Content-Type: " + content_type.encode())
    if draw(st.booleans()):
        headers.append(b"Authorization: " + draw(st.sampled_from([b"Bearer x", b"Bearer", b"Basic eA==", b"\xff"])))
    length = draw(st.sampled_from(["exact", "exact", "exact", "none", "huge", "²"]))
    if length == "exact":
        headers.append(b"Content-Length: %d" % len(body))
    elif length == "huge":
        headers.append(b"Content-Length: 99999999999999999999")
        body = b""
    elif length == "²":
        headers.append("Content-Length: ²".encode())
        body = b""
    else:
        body = b""
    return method, path.encode("ascii"), b"\r\n".join(headers), body


def _send(port: int, method: str, target: bytes, headers: bytes, body: bytes) -> tuple[int, dict, bytes]:
    """One request over a fresh socket: (status, headers, body); an event stream ends at its headers."""
    with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
        sock.sendall(method.encode() + b" " + target + b" HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n" % port
                     + headers + b"\r\n\r\n" + body)
        data = b""
        while b"\r\n\r\n" not in data:
            chunk = sock.recv(65536)
            assert chunk, f"the server closed the connection without an answer: {data[:200]!r}"
            data += chunk
        head, _, rest = data.partition(b"\r\n\r\n")
        lines = head.decode("latin-1").split("\r\n")
        status = int(lines[0].split()[1])
        fields = {k.strip().lower(): v.strip() for k, _, v in (line.partition(":") for line in lines[1:])}
        if fields.get("content-type", "").startswith("text/event-stream") or method == "HEAD":
            return status, fields, b""
        while True:
            chunk = sock.recv(65536)
            if not chunk:
                break
            rest += chunk
        if fields.get("transfer-encoding") == "chunked":
            rest = _unchunk(rest)
        return status, fields, rest


def _unchunk(data: bytes) -> bytes:
    out = b""
    while data:
        size, _, data = data.partition(b"\r\n")
        n = int(size.split(b";")[0], 16)
        if n == 0:
            break
        out, data = out + data[:n], data[n + 2:]
    return out


def test_no_request_is_answered_500_and_refused_ones_change_nothing(tmp_path):
    from app_support import serving

    model = tmp_path / "model.semmap"
    build_small_model(model)
    with serving(model) as (server, client):
        port = server.port
        seen = {"answers": 0, "changes": 0}

        @settings(FUZZ, max_examples=250)
        @given(requests())
        def one_request(request):
            method, target, headers, body = request
            before = model.read_bytes()
            status, fields, payload = _send(port, method, target, headers, body)
            seen["answers"] += 1
            assert status < 500, (request, status, payload[:300])
            if status >= 400:
                assert fields.get("content-type") == "application/json", (request, status, fields, payload[:200])
            if status >= 400 and method != "HEAD":  # an answer to HEAD has no body
                error = json.loads(payload)["error"]
                assert isinstance(error, str) and error and "\n" not in error and "Traceback" not in error
            if status >= 400 or method not in ("POST", "DELETE"):
                assert model.read_bytes() == before, (request, status)
            elif model.read_bytes() != before:
                seen["changes"] += 1
                SemanticMapper.load(model)  # every change made leaves a file that loads

        one_request()
        state = client.get("/api/state").json()
    assert seen["answers"] >= 250
    assert [r["index"] for r in SemanticMapper.load(model).labels()] == [r["index"] for r in state["labels"]]


# -------------------------------------------------------------------- label text
DANGEROUS = ["\ud800", "\udcff", "\x1b", "\x1b[31m", "\n", "\r", "\t", "\x00", "\u202e", "\u200b", "\u2028",
             "\u2029", "\ufeff", "\x7f", "\x85", " ", "é", "厨", "🍳", "kitchen", "a", "\U000e0001", "\uffff"]
label_texts = st.one_of(
    texts,
    st.lists(st.sampled_from(DANGEROUS), max_size=8).map("".join),
    st.tuples(st.sampled_from(["x", "é", "厨", " ", "\ud800"]), st.integers(0, 70)).map(lambda t: t[0] * t[1]),
    st.tuples(st.sampled_from(DANGEROUS), st.integers(55, 65)).map(lambda t: " " + "k" * t[1] + t[0]),
)


def _rule(text):
    from semmap.core.naming import label_text

    try:
        return label_text(text)
    except InputError as exc:
        assert str(exc).startswith("label text: ") and "\n" not in str(exc)
        str(exc).encode("utf-8")
        return None


class _File:
    """Model files as an older semmap could have written them, with any label text."""

    def __init__(self, path: Path):
        with zipfile.ZipFile(path) as zf:
            self.data = {n: zf.read(n) for n in zf.namelist()}
        self.meta = json.loads(self.data["meta.json"])
        self.arrays = {n[:-4]: np.lib.format.read_array(io.BytesIO(b)) for n, b in self.data.items()
                       if n.endswith(".npy")}

    def write(self, path: Path, edit) -> Path:
        meta = json.loads(json.dumps(self.meta))
        edit(meta)
        meta["checksum"] = persistence.checksum(self.arrays, meta)
        with zipfile.ZipFile(path, "w") as zf:
            for name, blob in self.data.items():
                zf.writestr(name, json.dumps(meta).encode() if name == "meta.json" else blob)
        return path


def test_label_text_meets_one_rule_through_every_way_in(tmp_path):
    import warnings

    from app_support import serving
    from semmap.cli import main
    from semmap.views.app.views import state_view
    from semmap.views.summary import describe, format_text

    model = tmp_path / "model.semmap"
    sm = build_small_model(model)
    cluster = sm.clusters()[0]["id"]
    on_the_line = tmp_path / "cli.semmap"
    model_file_without_labels = tmp_path / "unlabelled.semmap"
    shutil.copyfile(model, model_file_without_labels)
    sm.label_place("lab", 3, "placeholder")
    sm.save(tmp_path / "labelled.semmap")
    old = _File(tmp_path / "labelled.semmap")
    python = SemanticMapper.load(model)

    with serving(model) as (server, client):
        @settings(FUZZ, max_examples=80)
        @given(label_texts, st.booleans(), st.booleans())
        def one_text(text, place, old_format):
            expected = _rule(text)
            # the Python API
            for call in (lambda: python.label(cluster, text), lambda: python.label_place("lab", 3, text)):
                if expected is None:
                    with pytest.raises(InputError, match="^label text: "):
                        call()
                else:
                    record = call()
                    assert record["text"] == expected
                    python.unlabel(record["index"])
            assert python.labels() == []
            # the HTTP API (JSON escapes a lone surrogate as \\udXXX, as a page's script may send it)
            body = {"environment": "lab", "node": 3, "text": text} if place else {"cluster": cluster, "text": text}
            response = client.post("/api/labels", content=json.dumps(body), headers={"content-type": "application/json"})
            if expected is None:
                assert response.status_code == 400 and response.json()["error"].startswith("label text: ")
            else:
                assert response.status_code == 201 and response.json()["text"] == expected
                state = client.get("/api/state")
                assert state.status_code == 200 and [r["text"] for r in state.json()["labels"]] == [expected]
                assert client.delete(f"/api/labels/{response.json()['index']}").status_code == 200
            # semmap label, as a shell gives it (invalid UTF-8 arrives as surrogate escapes)
            shutil.copyfile(model_file_without_labels, on_the_line)
            err = io.StringIO()
            where = ["--place", "lab:3"] if place else ["--cluster", str(cluster)]
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
                status = main(["label", str(on_the_line), *where, "--", text])
            if expected is None:
                assert status == 2 and err.getvalue().startswith("semmap: error: label text: ")
                err.getvalue().encode("utf-8")
            else:
                assert status == 0, err.getvalue()
                assert [r["text"] for r in SemanticMapper.load(on_the_line).labels()] == [expected]
            # a model file an older semmap wrote, in either label format
            if old_format:
                name, edit = "old", lambda m: (m.pop("label_records"), m.pop("next_label_index"),
                                               m.update(labels={str(cluster): text}))
            else:
                name, edit = "records", lambda m: m["label_records"][0].update(text=text)
            path = old.write(tmp_path / f"{name}.semmap", edit)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                try:
                    loaded = SemanticMapper.load(path)
                except ModelFileError:
                    assert name == "records" and not text.strip()  # an empty label: malformed
                    return
            shown = [r["text"] for r in loaded.labels()]
            assert len(shown) == 1 and _rule(shown[0]) == shown[0]
            if expected is not None:
                assert shown == [expected]
            json.dumps(state_view(loaded), ensure_ascii=False).encode("utf-8")
            format_text(describe(loaded), source=str(path)).encode("utf-8")

        one_text()
    assert SemanticMapper.load(model).labels() == []

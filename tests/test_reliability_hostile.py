"""Reliability, part 5: no input, file or request can break a person's map.

What an attacker or a careless user tried on the landed version, one test per way
in (docs/reliability.md, section 6): label text that is not text, a model path
that is a symbolic link, malformed requests, a failed change that must be undone
exactly, the token, a model file that points at other files or claims huge arrays,
a read-only model, idle and half-open connections, and the newcomer's command-line
surprises. Real files, real servers on 127.0.0.1, real ``semmap`` processes.
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import socket
import stat
import subprocess
import sys
import time
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from semmap import SemanticMapper
from semmap.core import persistence
from semmap.exceptions import InputError, ModelFileError

REPO = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))
OBJECTS = ["desk", "monitor", "stove"]
MAX_LABEL_LENGTH = 60  # the page's limit (semmap.core.naming.MAX_LABEL_LENGTH)


def label_text(value):
    from semmap.core.naming import label_text as rule  # imported here: each test fails on its own before the fix

    return rule(value)

#: Label texts the one rule refuses, each for its own reason.
BAD_TEXTS = {
    "lone surrogate": "kitchen\ud800",
    "surrogate escape of invalid UTF-8": "k\udcffitchen",
    "too long": "x" * 500,
    "one character too long": "y" * (MAX_LABEL_LENGTH + 1),
    "terminal escape sequence": "\x1b[31mred",
    "newline": "two\nlines",
    "NUL": "a\x00b",
    "right-to-left override": "\u202eevil",
    "empty": "   ",
    "not a string": 7,
}


# --------------------------------------------------------------------------- helpers
def build_small_model(path: Path) -> SemanticMapper:
    """Two environments (one with a ``/`` in its name) and a few categories, saved to ``path``."""
    x = np.linspace(0.0, 20.0, 201)
    positions = np.column_stack([x, np.zeros_like(x)])
    objects = np.zeros((201, 3))
    objects[:100, :2] = 0.9
    objects[100:, 2] = 0.8
    sm = SemanticMapper("A", object_names=OBJECTS)
    sm.new_environment("lab")
    sm.observe_many(positions, objects)
    sm.new_environment("hall/2")
    sm.observe_many(positions[::-1] + [0.0, 5.0], objects[::-1])
    sm.save(path)
    return sm


@pytest.fixture
def model(tmp_path) -> Path:
    path = tmp_path / "model.semmap"
    build_small_model(path)
    return path


def first_cluster(path) -> int:
    return SemanticMapper.load(path).clusters()[0]["id"]


def semmap(*args, env=None, timeout=300, **kwargs) -> subprocess.CompletedProcess:
    """A real ``semmap`` process; ``args`` may hold bytes (as a shell passes them)."""
    return subprocess.run([sys.executable, "-m", "semmap.cli", *[a if isinstance(a, bytes) else str(a) for a in args]],
                          capture_output=True, env=env or ENV, timeout=timeout, **kwargs)


def one_error_line(result) -> str:
    """A refused command: exit status 2 and one line ``semmap: error: ...``."""
    err = result.stderr.decode("utf-8", "replace") if isinstance(result.stderr, bytes) else result.stderr
    assert result.returncode == 2, (result.stdout, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("semmap: error: "), err
    return lines[0]


def members(path) -> dict:
    with zipfile.ZipFile(path) as zf:
        return {n: zf.read(n) for n in zf.namelist()}


def rewrite(path, data: dict, compress: dict | None = None) -> None:
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as zf:
        for name, blob in data.items():
            zf.writestr(name, blob, compress_type=(compress or {}).get(name, zipfile.ZIP_STORED))


def resigned(src, dst, edit) -> Path:
    """A copy of model file ``src`` whose meta data ``edit`` changed, with a valid
    checksum again: what an older semmap, or a careful forger, could have written."""
    data = members(src)
    meta = json.loads(data["meta.json"])
    edit(meta)
    arrays = {n[:-4]: np.lib.format.read_array(io.BytesIO(b)) for n, b in data.items() if n.endswith(".npy")}
    meta["checksum"] = persistence.checksum(arrays, meta)
    data["meta.json"] = json.dumps(meta).encode()
    rewrite(dst, data)
    return Path(dst)


@contextlib.contextmanager
def serve_process(model: Path, *extra, env=None):
    """``semmap serve MODEL --port 0 ...`` as a real process: (process, page address, lines it printed)."""
    proc = subprocess.Popen([sys.executable, "-m", "semmap.cli", "serve", str(model), "--port", "0", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env or ENV,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    printed = []
    try:
        deadline = time.monotonic() + 120
        while not printed or "serving until Ctrl-C" not in printed[-1]:
            line = proc.stdout.readline()
            assert line and time.monotonic() < deadline, "".join(printed) + proc.stderr.read()
            printed.append(line)
        url = next(line for line in printed if line.startswith("semantic map page: ")).split(": ", 1)[1].strip()
        yield proc, url.split("#")[0], printed
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        printed.extend([out, err])


def get_json(url: str, **kwargs):
    import httpx

    return httpx.request(kwargs.pop("method", "GET"), url, timeout=30, **kwargs)


def first_event(base: str) -> dict:
    import httpx

    with httpx.stream("GET", base + "api/events", timeout=30) as response:
        assert response.status_code == 200
        for line in response.iter_lines():
            if line.startswith("data: "):
                return json.loads(line[len("data: "):])
    raise AssertionError("the event stream ended without a snapshot")


# ------------------------------------------------------------- 1. label text, one rule
def test_label_text_is_one_rule():
    assert label_text("  kitchen ") == "kitchen"
    for fine in ("Küche", "厨房", "🍳 kitchen", "z" * MAX_LABEL_LENGTH, "hall 2/3"):
        assert label_text(fine) == fine
    for why, bad in BAD_TEXTS.items():
        with pytest.raises(InputError, match="^label text") as refused:
            label_text(bad)
        assert "\n" not in str(refused.value), why
        str(refused.value).encode("utf-8")  # the message itself is printable text


def test_the_python_api_refuses_what_the_page_refuses(model):
    sm = SemanticMapper.load(model)
    cluster = sm.clusters()[0]["id"]
    for why, bad in BAD_TEXTS.items():
        with pytest.raises(InputError, match="label text"):
            sm.label(cluster, bad)
        with pytest.raises(InputError, match="label text"):
            sm.label_place("lab", 3, bad)
    assert sm.labels() == []
    assert sm.label(cluster, "  kitchen ")["text"] == "kitchen"


def test_the_api_refuses_text_that_is_not_unicode_and_the_page_keeps_working(model):
    from app_support import serving

    before = model.read_bytes()
    cluster = first_cluster(model)
    bodies = [b'{"cluster": %d, "text": "kitchen\\ud800"}' % cluster,       # a lone surrogate, escaped in JSON
              b'{"cluster": %d, "text": "k\\udcffitchen"}' % cluster,
              b'{"cluster": %d, "text": "k\xffitchen"}' % cluster,          # invalid UTF-8 in the body
              b'{"cluster": %d, "text": "\\u001b[31mred"}' % cluster,
              json.dumps({"cluster": cluster, "text": "x" * 500}).encode()]
    with serving(model) as (server, client):
        for body in bodies:
            response = client.post("/api/labels", content=body, headers={"content-type": "application/json"})
            assert response.status_code == 400, (body, response.text)
            error = response.json()["error"]
            assert error.startswith("label text:" if b"\xff" not in body else "request body: not valid JSON"), error
        state = client.get("/api/state")
        assert state.status_code == 200 and state.json()["labels"] == []
        assert client.get("/api/map/lab").status_code == 200
        assert first_event(f"http://127.0.0.1:{server.port}/")["labels"] == []
    assert model.read_bytes() == before


def test_the_command_line_refuses_what_the_page_refuses(model):
    before = model.read_bytes()
    cluster = first_cluster(model)
    for text in (b"k\xffitchen", b"x" * 500, b"\x1b[31mred", b"a\tb"):
        line = one_error_line(semmap("label", model, "--cluster", cluster, text))
        assert "label text" in line
        line = one_error_line(semmap("label", model, "--place", "lab:3", text))
        assert "label text" in line
    assert model.read_bytes() == before
    ok = semmap("label", model, "--cluster", cluster, "Küche")
    assert ok.returncode == 0, ok.stderr
    assert [r["text"] for r in SemanticMapper.load(model).labels()] == ["Küche"]


def _broken_texts(meta):
    """Label texts that older versions of semmap accepted and saved."""
    sm_records = meta["label_records"]
    for record, text in zip(sm_records, ("kitchen\ud800", "x" * 500, "\x1b[2Jhall")):
        record["text"] = text
    meta["labels"] = {}


def test_a_model_file_with_label_texts_older_versions_accepted_still_loads_serves_and_shows(model, tmp_path):
    sm = SemanticMapper.load(model)
    cluster = sm.clusters()[0]["id"]
    for k in range(3):
        sm.label_place("lab", k, f"room {k}")
    sm.save(model)
    broken = resigned(model, tmp_path / "broken.semmap", _broken_texts)
    with pytest.warns(RuntimeWarning, match="label"):
        loaded = SemanticMapper.load(broken)
    texts = [r["text"] for r in loaded.labels()]
    assert len(texts) == 3 and all(label_text(t) == t for t in texts), texts
    assert texts[0].startswith("kitchen") and texts[2].endswith("hall")
    # the same for a file of the format before labels had anchors
    old = resigned(model, tmp_path / "old.semmap", lambda m: (m.pop("label_records"), m.pop("next_label_index"),
                                                              m.update(labels={str(cluster): "pantry\udcff"})))
    with pytest.warns(RuntimeWarning, match="label"):
        texts = [r["text"] for r in SemanticMapper.load(old).labels()]
    assert len(texts) == 1 and texts[0].startswith("pantry") and label_text(texts[0]) == texts[0]

    shown = semmap("show", broken)
    assert shown.returncode == 0, shown.stderr
    warned = shown.stderr.decode("utf-8").splitlines()
    assert warned and all(line.startswith("semmap: warning: ") for line in warned), warned
    assert "kitchen" in shown.stdout.decode("utf-8")
    assert json.loads(semmap("show", broken, "--json").stdout)["labels"]
    with serve_process(broken) as (proc, base, _):
        state = get_json(base + "api/state")
        assert state.status_code == 200 and len(state.json()["labels"]) == 3
        assert get_json(base + "api/map/lab").status_code == 200
        assert len(first_event(base)["labels"]) == 3


def test_an_environment_name_that_is_not_text_is_refused_and_an_old_one_still_shows(model, tmp_path):
    sm = SemanticMapper.load(model)
    with pytest.raises(InputError, match="not valid Unicode text"):
        sm.new_environment("hall\udcff")    # what the bytes b"hall\xff" of a file name or a command line become
    assert list(sm.maps_) == ["lab", "hall/2"]
    vectors = _vectors(tmp_path / "tour.csv")
    before = model.read_bytes()
    line = one_error_line(semmap("map", "--vectors", vectors, "--model", model, "--out", tmp_path / "o",
                                 "--environment", b"hall\xff"))
    assert "not valid Unicode text" in line and model.read_bytes() == before
    # a file an older semmap wrote with such a name: the page and semmap show still work
    old = resigned(model, tmp_path / "old.semmap", lambda m: m.update(environments=["lab", "hall\udcff"],
                                                                      current_environment="hall\udcff"))
    shown = semmap("show", old)
    assert shown.returncode == 0 and shown.stderr == b"" and b"  hall" in shown.stdout
    with serve_process(old) as (proc, base, _):
        state = get_json(base + "api/state")
        assert state.status_code == 200 and state.json()["environments"] == ["lab", "hall\udcff"]
        assert first_event(base)["current_environment"] == "hall\udcff"


# ------------------------------------------------------------- 2. a symbolic link
def test_a_model_path_that_is_a_symbolic_link_stays_one_and_its_target_gets_the_labels(model, tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    target = real / "target.semmap"
    model.rename(target)
    link = tmp_path / "link.semmap"
    link.symlink_to(target)
    cluster = first_cluster(target)

    sm = SemanticMapper.load(link)          # the Python API
    sm.label(cluster, "kitchen")
    sm.save(link)
    assert link.is_symlink() and [r["text"] for r in SemanticMapper.load(target).labels()] == ["kitchen"]

    with serve_process(link) as (proc, base, _):
        for text in ("hall", "office"):   # two saves: the second must take the same lock as the first
            response = get_json(base + "api/labels", method="POST", json={"cluster": cluster, "text": text})
            assert response.status_code == 201, response.text
            assert link.is_symlink() and os.path.samefile(link, target)
        assert not (tmp_path / "link.semmap.lock").exists()
        line = one_error_line(semmap("label", target, "--cluster", cluster, "pantry", "--wait", "0.3"))
        assert f"pid {proc.pid}" in line
    assert link.is_symlink()
    assert [r["text"] for r in SemanticMapper.load(target).labels()] == ["kitchen", "hall", "office"]


# ------------------------------------------------------------- 3. malformed requests
MALFORMED = [
    ("DELETE", "/api/labels/%C2%B2"),              # superscript two: str.isdigit() says yes, int() says no
    ("DELETE", "/api/labels/%D9%A1"),              # ARABIC-INDIC DIGIT ONE: int() reads 1
    ("DELETE", "/api/labels/%EF%BC%91"),           # FULLWIDTH DIGIT ONE: int() reads 1
    ("DELETE", "/api/labels/" + "9" * 5000),       # beyond int()'s limit of digits
    ("GET", "/api/path/lab?from=%C2%B2&to=x"),
    ("GET", "/api/path/lab?from=%D9%A1&to=two"),   # a path from node 1
    ("GET", "/api/path/lab?from=0&to=%C2%B2"),
    ("GET", "/api/path/lab?from=" + "9" * 5000 + "&to=0"),
    ("GET", "/api/path/lab?from=0&to=" + "9" * 5000),
]


@pytest.mark.parametrize("method, target", MALFORMED, ids=[f"{m} {t[:40]}" for m, t in MALFORMED])
def test_malformed_paths_and_queries_get_a_4xx_and_touch_no_other_label(model, method, target):
    from app_support import serving

    cluster = first_cluster(model)
    with serving(model) as (server, client):
        for text in ("zero", "one", "two"):
            assert client.post("/api/labels", json={"cluster": cluster, "text": text}).status_code == 201
        before = model.read_bytes()
        labels = client.get("/api/state").json()["labels"]
        response = client.request(method, target)
        assert 400 <= response.status_code < 500, response.text
        assert response.headers["content-type"] == "application/json"
        assert "\n" not in response.json()["error"]
        assert client.get("/api/state").json()["labels"] == labels
    assert model.read_bytes() == before


@pytest.mark.parametrize("body", [b"[" * 1500, b'{"text": "a", "cluster": ' + b"[" * 1010 + b"]" * 1010 + b"}"],
                         ids=["nested 1500 deep", "a value nested 1010 deep"])
def test_malformed_bodies_get_a_400(model, body):
    from app_support import serving

    before = model.read_bytes()
    with serving(model) as (server, client):
        response = client.post("/api/labels", content=body, headers={"content-type": "application/json"})
        assert response.status_code == 400, response.text
        assert "\n" not in response.json()["error"]
    assert model.read_bytes() == before


# ------------------------------------------------------------- 4. an exact undo
def test_a_failed_change_is_undone_exactly(model):
    from app_support import serving

    cluster = first_cluster(model)
    with serving(model) as (server, client):
        for text in ("zero", "one"):
            assert client.post("/api/labels", json={"cluster": cluster, "text": text}).status_code == 201
        anchors = [lab.anchor.copy() for lab in server.hub.mapper.label_book_.labels]
        labels = client.get("/api/state").json()["labels"]
        saved = model.read_bytes()
        model.unlink()
        model.mkdir()  # every save now fails (its rename onto a folder)
        response = client.delete("/api/labels/0")
        assert response.status_code == 503 and "not kept" in response.json()["error"]
        assert client.get("/api/state").json()["labels"] == labels       # the same index, time, cluster
        response = client.post("/api/labels", json={"cluster": cluster, "text": "two"})
        assert response.status_code == 503
        assert client.get("/api/state").json()["labels"] == labels
        model.rmdir()
        model.write_bytes(saved)
        response = client.post("/api/labels", json={"cluster": cluster, "text": "two"})
        assert response.status_code == 201 and response.json()["index"] == 2   # no number lost to the failure
    book = SemanticMapper.load(model).label_book_.labels
    assert [lab.index for lab in book] == [0, 1, 2]
    assert all(np.array_equal(lab.anchor, anchor) for lab, anchor in zip(book, anchors))
    assert [lab.time for lab in book[:2]] == [label["time"] for label in labels]


# ------------------------------------------------------------- 5. the token
def test_a_token_given_on_the_command_line_is_written_nowhere(model):
    secret = "s3cret-XYZ-1234567890"
    with serve_process(model, "--token", secret) as (proc, base, printed):
        lock = persistence.lock_path(model)
        assert lock.exists() and secret not in lock.read_text()
        line = one_error_line(semmap("label", model, "--cluster", first_cluster(model), "x", "--wait", "0.3"))
        assert f"pid {proc.pid}" in line and secret not in line
        headers = {"authorization": f"Bearer {secret}"}
        cluster = get_json(base + "api/state").json()["clusters"][0]["id"]
        assert get_json(base + "api/labels", method="POST", json={"cluster": cluster, "text": "a"}).status_code == 401
        assert get_json(base + "api/labels", method="POST", json={"cluster": cluster, "text": "a"},
                        headers=headers).status_code == 201
    assert secret not in "".join(printed)


def test_a_token_from_a_file_or_the_environment(model, tmp_path):
    token_file = tmp_path / "token"
    token_file.write_text("from-the-file-0123456789\n")
    token_file.chmod(0o600)
    for extra, env, token in ((("--token-file", str(token_file)), None, "from-the-file-0123456789"),
                              ((), dict(ENV, SEMMAP_TOKEN="from-the-environment-0123"), "from-the-environment-0123")):
        with serve_process(model, *extra, env=env) as (proc, base, printed):
            cluster = get_json(base + "api/state").json()["clusters"][0]["id"]
            body = {"cluster": cluster, "text": "lab"}
            assert get_json(base + "api/labels", method="POST", json=body).status_code == 401
            response = get_json(base + "api/labels", method="POST", json=body,
                                headers={"authorization": f"Bearer {token}"})
            assert response.status_code == 201
            assert token not in persistence.lock_path(model).read_text()
        assert token not in "".join(printed)
    for args, words in ((("--token-file", str(tmp_path / "missing")), "--token-file"),
                        (("--token-file", str(tmp_path)), "--token-file"),
                        (("--token-file", str(token_file), "--token", "abc"), "--token")):
        assert words in one_error_line(semmap("serve", model, "--port", "0", *args))
    token_file.write_text("\n")
    assert "--token-file" in one_error_line(semmap("serve", model, "--port", "0", "--token-file", token_file))


def test_a_token_that_could_never_match_is_refused(model):
    from semmap.views.app.server import resolve_token

    for bad in ("pässwort", "токен", "tab\there"):
        with pytest.raises(InputError, match="--token"):
            resolve_token("0.0.0.0", bad)
    assert "--token" in one_error_line(semmap("serve", model, "--port", "0", "--token", "pässwort"))


def test_the_host_allow_list_holds_off_loopback_too(model):
    from app_support import serving
    from semmap.views.app.server import AllowedHosts

    anywhere = AllowedHosts("0.0.0.0", ["robot.local"])
    assert "robot.local" in anywhere and "ROBOT.local" in anywhere and "192.168.1.5" in anywhere
    assert "10.0.0.7" in anywhere and "::1" in anywhere and "localhost" in anywhere
    assert "evil.example" not in anywhere and "robot.local.evil.example" not in anywhere and "" not in anywhere
    here = AllowedHosts("127.0.0.1")
    assert "127.0.0.1" in here and "127.0.0.2" in here and "localhost" in here and "::1" in here
    assert "192.168.1.5" not in here and "evil.example" not in here
    named = AllowedHosts("robot.lan")
    assert "robot.lan" in named and "evil.example" not in named

    with serving(model, allowed_hosts=anywhere) as (server, client):
        for host, status in (("evil.example", 400), (f"evil.example:{server.port}", 400),
                             (f"robot.local:{server.port}", 200), (f"192.168.1.5:{server.port}", 200),
                             (f"127.0.0.1:{server.port}", 200), (f"[::1]:{server.port}", 200)):
            response = client.get("/api/state", headers={"host": host})
            assert response.status_code == status, (host, response.text)
    with serve_process(model, "--allowed-host", "robot.local") as (proc, base, _):
        port = base.rsplit(":", 1)[1].strip("/")
        assert get_json(base + "api/state", headers={"host": f"robot.local:{port}"}).status_code == 200
        assert get_json(base + "api/state", headers={"host": f"evil.example:{port}"}).status_code == 400


def test_a_page_on_another_loopback_address_answers(model):
    with serve_process(model, "--host", "127.0.0.2") as (proc, base, _):
        assert base.startswith("http://127.0.0.2:")
        assert get_json(base + "api/state").status_code == 200
        assert get_json(base).status_code == 200


# ------------------------------------------------------------- 6. data, never a pointer
def test_a_string_in_the_models_configuration_is_never_read_as_a_path(model, tmp_path):
    elsewhere = tmp_path / "elsewhere.json"
    elsewhere.write_text(json.dumps({"base": "B", "olarfdssom": {"a_t": 0.5}}))
    for name, edit in (("path", lambda m: m.update(config=str(elsewhere))),
                       ("base path", lambda m: m["config"].update(base=str(elsewhere))),
                       ("a name", lambda m: m.update(config="B")),
                       ("a list", lambda m: m.update(config=[1, 2]))):
        crafted = resigned(model, tmp_path / f"{name}.semmap", edit)
        with pytest.raises(ModelFileError, match="config"):
            SemanticMapper.load(crafted)
    line = one_error_line(semmap("show", tmp_path / "path.semmap"))
    assert "config" in line and str(elsewhere) not in line.split("config", 1)[0]


# ------------------------------------------------------------- 7. bounded loads
def _with_member(model: Path, dst: Path, name: str, blob: bytes, compress=zipfile.ZIP_STORED) -> Path:
    data = members(model)
    data[name] = blob
    rewrite(dst, data, {name: compress})
    return dst


def _npy_header(shape, dtype="<f8") -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": dtype, "fortran_order": False, "shape": shape})
    return buf.getvalue()


def _peak_bytes(fn) -> tuple[int, BaseException | None]:
    tracemalloc.start()
    try:
        fn()
        raised = None
    except BaseException as exc:  # noqa: BLE001 - the test looks at it
        raised = exc
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak, raised


@pytest.mark.parametrize("shape", [(10 ** 12,), (2 * 10 ** 8,), (10 ** 6, 10 ** 6)])
def test_a_crafted_array_header_is_refused_without_allocating(model, tmp_path, shape):
    name = next(n for n in members(model) if n.startswith("env0/"))
    crafted = _with_member(model, tmp_path / "crafted.semmap", name, _npy_header(shape) + b"\0" * 64)
    peak, raised = _peak_bytes(lambda: SemanticMapper.load(crafted))
    assert isinstance(raised, ModelFileError), repr(raised)
    assert peak < 32 * 2 ** 20, peak
    line = one_error_line(semmap("show", crafted))
    assert str(crafted) in line


def test_a_compressed_member_is_refused_before_it_inflates(model, tmp_path):
    name = next(n for n in members(model) if n.startswith("env0/"))
    crafted = tmp_path / "bomb.semmap"
    data = members(model)
    with zipfile.ZipFile(crafted, "w") as zf:  # one member deflated: 256 MB of zeros in a few hundred kB
        for member, blob in data.items():
            if member != name:
                zf.writestr(member, blob)
        info = zipfile.ZipInfo(name)
        info.compress_type = zipfile.ZIP_DEFLATED
        with zf.open(info, "w", force_zip64=True) as fh:
            fh.write(_npy_header((32 * 2 ** 20,)))
            zeros = bytes(2 ** 20)
            for _ in range(256):
                fh.write(zeros)
    assert crafted.stat().st_size < 2 ** 20
    peak, raised = _peak_bytes(lambda: SemanticMapper.load(crafted))
    assert isinstance(raised, ModelFileError), repr(raised)
    assert peak < 32 * 2 ** 20, peak
    assert "compress" in one_error_line(semmap("show", crafted))


# ------------------------------------------------------------- 8. a read-only model
def test_a_read_only_model_is_refused_not_replaced(model):
    from app_support import serving

    model.chmod(0o444)
    before = model.read_bytes()
    sm = SemanticMapper.load(model)
    cluster = sm.clusters()[0]["id"]
    sm.label(cluster, "kitchen")
    with pytest.raises(OSError, match="read-only"):
        sm.save(model)
    assert stat.S_IMODE(model.stat().st_mode) == 0o444 and model.read_bytes() == before
    line = one_error_line(semmap("label", model, "--cluster", cluster, "kitchen"))
    assert "read-only" in line
    with serving(model) as (server, client):
        response = client.post("/api/labels", json={"cluster": cluster, "text": "kitchen"})
        assert response.status_code == 503 and "read-only" in response.json()["error"]
        assert client.get("/api/state").json()["labels"] == []
    assert stat.S_IMODE(model.stat().st_mode) == 0o444 and model.read_bytes() == before
    assert sorted(p.name for p in model.parent.iterdir()) == ["model.semmap"]


def test_a_save_keeps_the_mode_of_the_file_it_replaces(model):
    model.chmod(0o600)
    sm = SemanticMapper.load(model)
    sm.label(sm.clusters()[0]["id"], "kitchen")
    sm.save(model)
    assert stat.S_IMODE(model.stat().st_mode) == 0o600


# ------------------------------------------------------------- 9. server limits
def _closed_by_the_server(sock: socket.socket, within: float) -> bool:
    sock.settimeout(within)
    try:
        return sock.recv(1024) == b""
    except ConnectionResetError:
        return True
    except socket.timeout:
        return False


def test_connections_beyond_the_cap_are_closed_as_they_open(model):
    from semmap.views.app.server import LiveServer

    import httpx

    server = LiveServer(SemanticMapper.load(model), model, port=0, header_timeout=120.0, max_connections=10)
    sockets = []
    try:
        for _ in range(15):
            sockets.append(socket.create_connection(("127.0.0.1", server.port)))
        assert all(_closed_by_the_server(s, 10.0) for s in sockets[10:]), "one more connection than the cap"
        assert not any(_closed_by_the_server(s, 0.2) for s in sockets[:10]), "a connection within the cap"
        for s in sockets[:10]:
            s.close()
        deadline = time.monotonic() + 30
        while True:  # the server sees the closed sockets go: a page gets in again
            try:
                assert httpx.get(f"http://127.0.0.1:{server.port}/api/state", timeout=5).status_code == 200
                break
            except httpx.TransportError:
                assert time.monotonic() < deadline
                time.sleep(0.1)
    finally:
        for s in sockets:
            s.close()
        server.close()


def test_idle_and_half_open_connections_are_closed_and_a_live_page_is_not(model):
    from semmap.views.app.server import LiveServer

    import httpx

    server = LiveServer(SemanticMapper.load(model), model, port=0, header_timeout=1.0)
    sockets = []
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{server.port}", timeout=30) as client:
            with client.stream("GET", "/api/events") as events:   # a live page: a request being answered
                for k in range(40):
                    s = socket.create_connection(("127.0.0.1", server.port))
                    if k % 2:
                        s.sendall(b"GET /api/state HTTP/1.1\r\nHost: 127.0")   # headers that never end
                    sockets.append(s)
                assert all(_closed_by_the_server(s, 15.0) for s in sockets), "an idle connection stays open"
                cluster = client.get("/api/state").json()["clusters"][0]["id"]
                assert client.post("/api/labels", json={"cluster": cluster, "text": "lab"}).status_code == 201
                lines = events.iter_lines()
                snapshot = next(json.loads(line[6:]) for line in lines if line.startswith("data: ")
                                and json.loads(line[6:])["labels"])
                assert snapshot["labels"][0]["text"] == "lab"   # the stream outlived the timeout
    finally:
        for s in sockets:
            s.close()
        server.close()


def test_the_server_limits_are_the_documented_ones():
    from semmap.views.app import server

    doc = (REPO / "docs" / "serve.md").read_text()
    assert f"{server.HEADER_TIMEOUT:g} s" in doc and f"{server.MAX_CONNECTIONS} connections" in doc
    assert f"{server.KEEP_ALIVE_TIMEOUT:g} s" in doc and f"{server.MAX_HEADER_BYTES // 1024} KiB" in doc


# ------------------------------------------------------------- 10. the command line
def _vectors(path: Path) -> Path:
    rows = "".join(f"{0.2 * i},1,{0.9 if i < 20 else 0},0,{0.8 if i >= 20 else 0}\n" for i in range(40))
    path.write_text("x,y," + ",".join(OBJECTS) + "\n" + rows)
    return path


def test_map_refuses_a_configuration_that_an_existing_model_would_ignore(model, tmp_path):
    vectors = _vectors(tmp_path / "tour.csv")
    before = model.read_bytes()
    for config, words in (("B", "--config B"), (tmp_path / "missing.json", "missing.json")):
        line = one_error_line(semmap("map", "--vectors", vectors, "--model", model, "--out", tmp_path / "o",
                                     "--config", config, "--environment", "tour"))
        assert words in line
    assert model.read_bytes() == before
    same = semmap("map", "--vectors", vectors, "--model", model, "--out", tmp_path / "o", "--config", "A")
    assert same.returncode == 0, same.stderr


def test_show_into_a_closed_pipe_is_not_an_error(model):
    read, write = os.pipe()
    os.close(read)  # the reader is gone before semmap writes (what `semmap show | head` may meet)
    try:
        result = subprocess.run([sys.executable, "-m", "semmap.cli", "show", str(model)], stdout=write,
                                stderr=subprocess.PIPE, env=ENV, timeout=300)
    finally:
        os.close(write)
    assert result.returncode == 0 and result.stderr == b"", result.stderr


def test_a_query_from_far_off_the_map_says_so(model):
    target = int(SemanticMapper.load(model).categories("lab")[-1])
    far = semmap("query", model, "--environment", "lab", "--from", "1000,1000", "--to", target)
    assert far.returncode == 0, far.stderr
    assert b"off the map" in far.stdout + far.stderr
    assert json.loads(semmap("query", model, "--environment", "lab", "--from", "1000,1000", "--to", target,
                             "--json").stdout)["off_map"] is True
    near = semmap("query", model, "--environment", "lab", "--from", "5,0.5", "--to", target)
    assert near.returncode == 0 and b"off the map" not in near.stdout + near.stderr
    assert json.loads(semmap("query", model, "--environment", "lab", "--from", "5,0.5", "--to", target,
                             "--json").stdout)["off_map"] is False


def test_map_refuses_a_model_in_a_folder_that_does_not_exist(tmp_path):
    vectors = _vectors(tmp_path / "tour.csv")
    line = one_error_line(semmap("map", "--vectors", vectors, "--model", tmp_path / "no" / "such" / "m.semmap",
                                 "--out", tmp_path / "o"))
    assert str(tmp_path / "no" / "such") in line and "does not exist" in line
    assert not (tmp_path / "no").exists() and not (tmp_path / "o").exists()


def test_the_reliability_page_names_the_test_of_every_promise():
    import re

    page = (REPO / "docs" / "reliability.md").read_text()
    section = page[page.index("## 6. Hostile input"):page.index("## 7.")]
    named = set(re.findall(r"`(?:test_reliability_\w+\.py::)?(test_\w+)`", section))
    here = {name for path in ("test_reliability_hostile.py", "test_reliability_fuzz.py")
            for name in re.findall(r"^def (test_\w+)", (REPO / "tests" / path).read_text(), flags=re.M)}
    here.discard("test_the_reliability_page_names_the_test_of_every_promise")
    assert sorted(here - named) == [], "tests of promises the page does not list"
    assert sorted(named - here) == [], "tests the page lists that do not exist"

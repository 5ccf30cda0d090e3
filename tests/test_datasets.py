"""semmap.io.cold: loading the real COLD-semCTG files and downloading them from a
local HTTP server (127.0.0.1 only; no other network address is contacted)."""
import functools
import hashlib
import os
import shutil
import socket
import threading
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pooch
import pytest

from semmap.exceptions import InputError
from semmap.io import arff
from semmap.io import cold as datasets
from semmap.io.cold import (
    OBJECT_NAMES,
    ChecksumError,
    DataError,
    DownloadError,
    cold_data_dir,
    default_cache_dir,
    download_cold,
    load_cold,
    load_sequence,
    load_subset,
    sequence_names,
)
from semmap.exceptions import InputError

CANONICAL_NAMES = (
    "freiburg_1_cloudy_1", "freiburg_1_night_1", "freiburg_1_night_3",
    "freiburg_2_cloudy_1", "freiburg_2_cloudy_2", "freiburg_2_cloudy_3",
    "saarbrucken_1_cloudy_1", "saarbrucken_1_cloudy_2", "saarbrucken_1_cloudy_3",
    "saarbrucken_2_cloudy_1", "saarbrucken_2_cloudy_2", "saarbrucken_2_cloudy_3",
    "saarbrucken_3_cloudy_1", "saarbrucken_3_cloudy_2", "saarbrucken_3_cloudy_3",
    "saarbrucken_4_cloudy_1", "saarbrucken_4_cloudy_2", "saarbrucken_4_cloudy_3",
)
PUBLISHED_OBJECTS = (
    "window_shade bookcase eletric_fan studio_couch washbasin soap_dispenser toilet_seat "
    "photocopier monitor desktop_computer desk dining_table barber_chair bannister "
    "microwave stove dishwasher toaster"
).split()


@pytest.fixture(scope="module")
def sequences(cold_dir):
    return load_cold(cold_dir)


@pytest.fixture(scope="module")
def checksums():
    """Local path -> SHA-256, from the registry shipped in the package."""
    return datasets._registry()


@pytest.fixture(autouse=True)
def isolated_env(monkeypatch, tmp_path):
    """No data/URL overrides from the caller, a private user cache, and no proxy for 127.0.0.1."""
    for var in ("SEMMAP_DATA", "SEMMAP_DATA_URL", "http_proxy", "https_proxy", "HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY", "all_proxy"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("NO_PROXY", "127.0.0.1,localhost")
    # the user cache, on every platform, is a private temporary folder
    monkeypatch.setattr(pooch, "os_cache", lambda project: tmp_path / "user-cache" / project)


def _copy_sequence(src: Path, dst: Path, name: str) -> None:
    stem = f"cold_{name}_20_semCTG"
    for rel in (f"paths/path_{stem}.arff", f"vertices/vertices_{stem}.arff", f"vertices/vertices_{stem}.true"):
        (dst / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src / rel, dst / rel)


def _sha256(file: Path) -> str:
    return hashlib.sha256(file.read_bytes()).hexdigest()


# -------------------------------------------------------------------- real data


def test_names_and_subsets():
    assert sequence_names() == CANONICAL_NAMES
    assert sequence_names("Both") == CANONICAL_NAMES
    assert sequence_names("Freiburg") == CANONICAL_NAMES[:6]
    assert sequence_names("Saarbrucken") == sequence_names("Saarbrücken") == CANONICAL_NAMES[6:]
    with pytest.raises(InputError, match="unknown sub-dataset 'Paris'"):
        sequence_names("Paris")


def test_eighteen_sequences_in_canonical_order(sequences):
    assert [s.name for s in sequences] == list(CANONICAL_NAMES)
    assert [(s.site, s.path, s.weather, s.run) for s in sequences[:3]] == [
        ("freiburg", 1, "cloudy", 1), ("freiburg", 1, "night", 1), ("freiburg", 1, "night", 3)]
    assert {s.site for s in sequences[6:]} == {"saarbrucken"}


def test_object_names_match_the_published_list(sequences):
    assert list(OBJECT_NAMES) == PUBLISHED_OBJECTS
    assert all(s.object_names == OBJECT_NAMES for s in sequences)


def test_shapes_and_value_ranges(sequences):
    for s in sequences:
        t, k = s.n_frames, s.n_nodes
        assert t > 0 and k > 0
        assert s.positions.shape == (t, 2) and s.positions.dtype == np.float64
        assert s.objects.shape == (t, 18) and s.objects.dtype == np.float64
        assert s.frame_categories.shape == (t,) and s.frame_categories.dtype.kind == "i"
        assert s.node_objects.shape == (k, 18) and s.node_objects.dtype == np.float64
        assert s.node_categories.shape == (k,) and s.node_categories.dtype.kind == "i"
        assert 0.0 <= s.objects.min() and s.objects.max() <= 1.0
        assert 0.0 <= s.node_objects.min() and s.node_objects.max() <= 1.0
        assert s.frame_categories.min() >= 0


def test_vertex_counts_and_categories(sequences):
    assert sum(s.n_nodes for s in sequences) == 695
    all_categories = np.concatenate([s.node_categories for s in sequences])
    assert all_categories.min() >= 0 and all_categories.max() <= 10
    assert set(all_categories.tolist()) == set(range(11))


def test_true_clusters_partition_nodes_by_category(sequences):
    for s in sequences:
        members = np.concatenate([c.members for c in s.true_clusters])
        assert sorted(members.tolist()) == list(range(s.n_nodes)), s.name
        assert all(c.relevant_dims.shape == (18,) and c.relevant_dims.all() for c in s.true_clusters)
        categories = [set(s.node_categories[c.members].tolist()) for c in s.true_clusters]
        assert all(len(c) == 1 for c in categories), s.name
        assert len(s.true_clusters) == len(set(s.node_categories.tolist()))


def test_arrays_are_read_only(sequences):
    with pytest.raises(ValueError):
        sequences[0].positions[0, 0] = 1.0
    with pytest.raises(AttributeError):
        sequences[0].name = "other"


def test_dedicated_reader_equals_scipys_parse_on_every_published_file(cold_dir):
    """The fast reader of the published ARFF form reads every file of the data set
    (18 path and 18 vertex files) bit for bit as scipy's general ARFF parser does."""
    files = sorted(cold_dir.glob("paths/*.arff")) + sorted(cold_dir.glob("vertices/*.arff"))
    assert len(files) == 36
    for file in files:
        columns = (("x", "y") if file.parent.name == "paths" else ()) + OBJECT_NAMES + ("category",)
        fast = arff._read_plain(file, InputError)
        assert fast is not None and fast.names == columns, file
        general = arff._read_general(file, InputError)
        assert general.names == fast.names and general.kinds == fast.kinds, file
        for name in columns[:-1]:
            a, b = fast.values(name), general.values(name)
            assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), (file, name)
        a, b = fast.integers("category"), general.integers("category")
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), file


def test_loading_the_data_does_not_import_scipy(cold_dir):
    import subprocess
    import sys

    code = ("import sys, semmap; from semmap.io.cold import load_cold; load_cold(sys.argv[1]); "
            "print(sorted(m for m in ('scipy', 'numba', 'matplotlib', 'torch') if m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code, str(cold_dir)], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, PYTHONPATH=str(Path(datasets.__file__).parents[1])))
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip() == "[]"


def test_load_sequence_names_and_subsets(cold_dir):
    seq = load_sequence("saarbrucken_3_cloudy_2", cold_dir)
    assert (seq.site, seq.path, seq.weather, seq.run) == ("saarbrucken", 3, "cloudy", 2)
    assert seq.n_nodes == 18
    assert [s.name for s in load_cold(cold_dir, names="Freiburg")] == list(CANONICAL_NAMES[:6])
    assert [s.name for s in load_subset("freiburg", cold_dir)] == list(CANONICAL_NAMES[:6])
    order = ["saarbrucken_1_cloudy_1", "freiburg_2_cloudy_1"]
    assert [s.name for s in load_cold(cold_dir, names=order)] == order
    with pytest.raises(InputError, match="unknown COLD-semCTG sequence 'freiburg_9_cloudy_1'"):
        load_sequence("freiburg_9_cloudy_1", cold_dir)


# ------------------------------------------------------------- data location, errors


def test_location_resolution_order(monkeypatch, tmp_path):
    assert default_cache_dir() == tmp_path / "user-cache" / "semmap" / "cold-semctg"
    assert cold_data_dir() == default_cache_dir()
    monkeypatch.setenv("SEMMAP_DATA", str(tmp_path / "from-env"))
    assert cold_data_dir() == tmp_path / "from-env"
    assert cold_data_dir(tmp_path / "explicit") == tmp_path / "explicit"


def test_env_var_is_used_for_loading(monkeypatch, cold_dir):
    monkeypatch.setenv("SEMMAP_DATA", str(cold_dir))
    assert load_sequence("freiburg_1_cloudy_1").n_nodes == 33


def test_missing_folder_says_where_and_how_to_download(tmp_path, monkeypatch):
    with pytest.raises(DataError) as info:
        load_sequence("freiburg_1_cloudy_1")
    message = str(info.value)
    assert str(default_cache_dir()) in message and "user cache" in message
    assert "semmap data download cold" in message
    monkeypatch.setenv("SEMMAP_DATA", str(tmp_path / "nowhere"))
    with pytest.raises(InputError, match="SEMMAP_DATA environment variable"):
        load_cold()


def test_missing_file_is_named(cold_dir, tmp_path):
    _copy_sequence(cold_dir, tmp_path, "freiburg_1_cloudy_1")
    (tmp_path / "vertices" / "vertices_cold_freiburg_1_cloudy_1_20_semCTG.true").unlink()
    with pytest.raises(DataError, match=r"file missing: .*vertices_cold_freiburg_1_cloudy_1_20_semCTG\.true.*semmap data download cold"):
        load_sequence("freiburg_1_cloudy_1", tmp_path)


@pytest.mark.parametrize(
    "damage, expected",
    [
        (lambda text: text.replace("@attribute bookcase real", "@attribute bookshelf real"), "unexpected columns"),
        (lambda text: text.replace("\n0.0,0.0,0.0,", "\n0.0,abc,0.0,", 1), "not a readable ARFF file"),
        (lambda text: text.replace("\n0.0,0.0,0.0,", "\n0.0,?,0.0,", 1), "missing or non-finite value in row"),
        (lambda text: text.replace("\n0.0,0.0,0.0,", "\n0.0,0.0,7.5,", 1), "outside \\[0, 1\\]"),
        (lambda text: text.split("@data")[0] + "@data\n", "no data rows"),
    ],
)
def test_malformed_vertex_arff_names_the_file(cold_dir, tmp_path, damage, expected):
    _copy_sequence(cold_dir, tmp_path, "freiburg_1_cloudy_1")
    vertex_file = tmp_path / "vertices" / "vertices_cold_freiburg_1_cloudy_1_20_semCTG.arff"
    vertex_file.write_text(damage(vertex_file.read_text()))
    with pytest.raises(DataError, match=expected) as info:
        load_sequence("freiburg_1_cloudy_1", tmp_path)
    assert str(vertex_file) in str(info.value)


def test_malformed_path_arff_names_the_file(cold_dir, tmp_path):
    _copy_sequence(cold_dir, tmp_path, "freiburg_1_cloudy_1")
    path_file = tmp_path / "paths" / "path_cold_freiburg_1_cloudy_1_20_semCTG.arff"
    path_file.write_text(path_file.read_text().replace("@attribute y real", "@attribute y string"))
    with pytest.raises(DataError, match="path_cold_freiburg_1_cloudy_1_20_semCTG.arff"):
        load_sequence("freiburg_1_cloudy_1", tmp_path)


@pytest.mark.parametrize(
    "bad_line, expected",
    [
        ("1 " * 18 + "3 0 1", "member count 3 but 2 members"),
        ("1 " * 18 + "1 999", "out of range"),
        ("1 " * 17 + "2 1 0", "flags must be 0 or 1"),
        ("1 1 x", "expected integers"),
    ],
)
def test_malformed_true_file(cold_dir, tmp_path, bad_line, expected):
    _copy_sequence(cold_dir, tmp_path, "freiburg_1_cloudy_1")
    true_file = tmp_path / "vertices" / "vertices_cold_freiburg_1_cloudy_1_20_semCTG.true"
    true_file.write_text(true_file.read_text() + bad_line + "\n")
    with pytest.raises(DataError, match=expected) as info:
        load_sequence("freiburg_1_cloudy_1", tmp_path)
    assert str(true_file) in str(info.value) and "line 7" in str(info.value)


# ---------------------------------------------------------------------- download


class _Server:
    """A real HTTP server on 127.0.0.1 serving a tree laid out like raw.githubusercontent.com."""

    def __init__(self, root: Path):
        self.root = root
        self.requests = []
        requests = self.requests

        class Handler(SimpleHTTPRequestHandler):
            def do_GET(self):
                requests.append(self.path)
                super().do_GET()

            def log_message(self, *args):
                pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Handler, directory=str(root)))
        self.thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
        self.thread.start()
        port = self.httpd.server_address[1]
        self.base_url = f"http://127.0.0.1:{port}/ygorsousa/SEMMAP-OLARFDSSOM/{datasets.SOURCE_COMMIT}/dataset/"
        self.dataset = root / "ygorsousa" / "SEMMAP-OLARFDSSOM" / datasets.SOURCE_COMMIT / "dataset"

    def close(self):
        self.httpd.shutdown()
        self.httpd.server_close()
        self.thread.join(5)


@pytest.fixture
def server(cold_dir, checksums, tmp_path):
    root = tmp_path / "served"
    for fname in checksums:
        folder, name = fname.split("/")
        target = root / "ygorsousa" / "SEMMAP-OLARFDSSOM" / datasets.SOURCE_COMMIT / "dataset" / {"paths": "ARFF", "vertices": "Vertices"}[folder] / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(cold_dir / fname, target)
    srv = _Server(root)
    yield srv
    srv.close()


def test_registry_matches_the_data_files(cold_dir, checksums):
    assert len(checksums) == 54
    for fname, digest in checksums.items():
        assert _sha256(cold_dir / fname) == digest, fname


def test_download_fetches_and_verifies_every_file(server, checksums, tmp_path):
    cache = tmp_path / "cache"
    assert download_cold(cache, base_url=server.base_url) == cache
    assert len(server.requests) == len(checksums) == 54
    assert all("/dataset/ARFF/" in r or "/dataset/Vertices/" in r for r in server.requests)
    for fname, digest in checksums.items():
        assert _sha256(cache / fname) == digest, fname
    assert sorted(p.name for p in cache.iterdir()) == ["paths", "vertices"]
    assert sum(s.n_nodes for s in load_cold(cache)) == 695


def test_download_is_idempotent(server, tmp_path):
    cache = tmp_path / "cache"
    download_cold(cache, base_url=server.base_url)
    before = len(server.requests)
    download_cold(cache, base_url=server.base_url)
    assert len(server.requests) == before  # nothing fetched the second time


def test_download_uses_env_url_and_never_writes_into_semmap_data(server, monkeypatch, tmp_path):
    monkeypatch.setenv("SEMMAP_DATA_URL", server.base_url)
    monkeypatch.setenv("SEMMAP_DATA", str(tmp_path / "env-data"))
    lines = []
    assert download_cold(echo=lines.append) == default_cache_dir()
    assert lines == [f"downloading 54 COLD-semCTG files from {server.base_url} into {default_cache_dir()}"]
    assert not (tmp_path / "env-data").exists()  # the folder $SEMMAP_DATA names is not touched
    assert load_sequence("saarbrucken_4_cloudy_3", default_cache_dir()).n_nodes == 31
    # given as the destination, it is filled
    assert download_cold(tmp_path / "env-data") == tmp_path / "env-data"
    assert load_sequence("saarbrucken_4_cloudy_3").n_nodes == 31


def test_mirror_at_the_wrong_level_says_the_layout_and_leaves_no_folder(server, tmp_path):
    wrong = server.base_url + "ARFF/"  # one level too deep
    dest = tmp_path / "new" / "cache"
    with pytest.raises(DownloadError) as info:
        download_cold(dest, base_url=wrong)
    message = str(info.value)
    assert "404" in message and f"must hold {wrong}ARFF/path_cold_<sequence>_20_semCTG.arff" in message
    assert f"{wrong}Vertices/vertices_cold_<sequence>_20_semCTG.{{arff,true}}" in message
    assert not (tmp_path / "new").exists()  # no empty folders behind


def test_download_into_a_file_is_refused(tmp_path):
    target = tmp_path / "a-file"
    target.write_text("keep me")
    with pytest.raises(DownloadError, match="a-file: is a file, expected a folder"):
        download_cold(target, base_url="http://127.0.0.1:9/")
    assert target.read_text() == "keep me"


def test_download_defaults_to_user_cache(server):
    assert download_cold(base_url=server.base_url) == default_cache_dir()
    assert load_sequence("freiburg_2_cloudy_2").n_nodes == 47


def test_download_replaces_a_damaged_local_file(server, tmp_path, checksums):
    cache = tmp_path / "cache"
    download_cold(cache, base_url=server.base_url)
    damaged = cache / "paths" / "path_cold_freiburg_1_night_3_20_semCTG.arff"
    damaged.write_text("garbage")
    before = len(server.requests)
    download_cold(cache, base_url=server.base_url)
    assert len(server.requests) == before + 1
    assert _sha256(damaged) == checksums["paths/path_cold_freiburg_1_night_3_20_semCTG.arff"]


def test_corrupted_download_raises_and_leaves_nothing(server, tmp_path):
    served = server.dataset / "Vertices" / "vertices_cold_saarbrucken_2_cloudy_1_20_semCTG.arff"
    served.write_bytes(served.read_bytes() + b"\n% tampered\n")
    cache = tmp_path / "cache"
    with pytest.raises(ChecksumError) as info:
        download_cold(cache, base_url=server.base_url)
    message = str(info.value)
    assert server.base_url + "Vertices/vertices_cold_saarbrucken_2_cloudy_1_20_semCTG.arff" in message
    assert "SHA-256" in message
    assert isinstance(info.value, DownloadError) and isinstance(info.value, InputError)
    assert not (cache / "vertices" / served.name).exists()
    # no temporary leftovers: only registered files were written
    written = {p.relative_to(cache).as_posix() for p in cache.rglob("*") if p.is_file()}
    assert written <= set(datasets._registry())


def test_missing_file_on_server_raises_download_error(server, tmp_path):
    (server.dataset / "ARFF" / "path_cold_freiburg_1_cloudy_1_20_semCTG.arff").unlink()
    with pytest.raises(DownloadError, match=r"could not download http://127\.0\.0\.1:\d+/.*/ARFF/path_cold_freiburg_1_cloudy_1_20_semCTG\.arff.*404"):
        download_cold(tmp_path / "cache", base_url=server.base_url)


def test_server_down_raises_download_error(tmp_path):
    with socket.socket() as sock:  # a port nobody listens on once closed
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    url = f"http://127.0.0.1:{port}/dataset/"
    with pytest.raises(DownloadError, match=rf"could not download http://127\.0\.0\.1:{port}/dataset/ARFF/") as info:
        download_cold(tmp_path / "cache", base_url=url)
    assert isinstance(info.value, OSError)


def test_the_inferred_category_names_follow_from_the_data(sequences):
    from semmap.io.cold import COLD_INFERRED_NAMES, category_names, characteristic_objects

    categories = np.concatenate([s.node_categories for s in sequences])
    counts = np.bincount(categories, minlength=11)
    sites = {c: {s.site for s in sequences if c in s.node_categories} for c in range(11)}
    top = {c: characteristic_objects(sequences, c, top=18) for c in range(11)}
    # corridor: the largest category, in both sites, where little is seen
    assert counts.argmax() == 0 and counts[0] == 331 and sites[0] == {"freiburg", "saarbrucken"}
    assert top[0][0][1] < 0.07
    # printer area: the photocopier and little else
    assert top[1][0][0] == "photocopier" and top[1][0][1] > 0.79 and top[1][1][1] < 0.11
    # stairs: the bannister, in Freiburg only
    assert top[3][0][0] == "bannister" and sites[3] == {"freiburg"}
    # bathroom: washbasin, toilet seat, soap dispenser
    assert [name for name, _ in top[4][:3]] == ["washbasin", "toilet_seat", "soap_dispenser"]
    assert sorted(COLD_INFERRED_NAMES) == [0, 1, 3, 4]
    names = category_names()
    assert len(names) == 11 and names[4] == "bathroom (inferred)" and names[5] == "category 5"

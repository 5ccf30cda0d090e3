"""Helpers of the tests of ``semmap serve`` (semmap/app): models to serve, a real
server on 127.0.0.1, the consistency rules every snapshot must follow, and a
headless Chromium. No test_* names here (the test modules import from it)."""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("starlette", reason="semmap[app] is not installed")
pytest.importorskip("uvicorn", reason="semmap[app] is not installed")
httpx = pytest.importorskip("httpx", reason="the tests of semmap serve need httpx (semmap[dev])")

from semmap import SemanticMapper  # noqa: E402
from semmap.views.app.server import LiveServer  # noqa: E402

#: COLD sequences of the served model: two environments of one site.
COLD_NAMES = ("freiburg_1_cloudy_1", "freiburg_2_cloudy_1")


def build_cold_model(sequences, path: Path) -> Path:
    """A model of the COLD sequences ``COLD_NAMES``, saved to ``path``."""
    by_name = {s.name: s for s in sequences}
    first = by_name[COLD_NAMES[0]]
    sm = SemanticMapper("A", object_names=list(first.object_names))
    for name in COLD_NAMES:
        seq = by_name[name]
        sm.new_environment(name)
        sm.observe_many(seq.positions, seq.objects)
    sm.save(path)
    return path


@pytest.fixture(scope="session")
def cold_model_file(tmp_path_factory, cold_sequences) -> Path:
    return build_cold_model(cold_sequences, tmp_path_factory.mktemp("cold") / "model.semmap")


@pytest.fixture
def cold_model(tmp_path, cold_model_file) -> Path:
    """A fresh copy of the COLD model for one test (the tests write labels into it)."""
    path = tmp_path / "model.semmap"
    shutil.copyfile(cold_model_file, path)
    return path


@contextmanager
def serving(path: Path, **kwargs):
    """A real server (uvicorn, 127.0.0.1, a free port) over the model at ``path``,
    and an httpx client of it."""
    mapper = SemanticMapper.load(path)
    server = LiveServer(mapper, path, host="127.0.0.1", port=0, **kwargs)
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{server.port}", timeout=30) as client:
            yield server, client
    finally:
        server.close()
        assert not server.thread.is_alive(), "the server thread did not stop"


def check_snapshot(event: dict) -> None:
    """The consistency rules of one live snapshot (never a torn state)."""
    ids = {c["id"] for c in event["clusters"]}
    assert len(ids) == len(event["clusters"])
    texts = {label["text"] for label in event["labels"]}  # a place is called what some label says, or nothing
    m = event["map"]
    if m is None:
        assert event["current_environment"] is None
        return
    assert m["environment"] == event["current_environment"] and m["environment"] in event["environments"]
    n = len(m["nodes"])
    assert [node["id"] for node in m["nodes"]] == list(range(n))
    assert all(0 <= i < n and 0 <= j < n and i != j for i, j in m["edges"]), "an edge names a missing node"
    assert m["current_node"] is None or 0 <= m["current_node"] < n
    for node in m["nodes"]:
        if ids:
            assert node["cluster"] in ids, "a node's category is not in the cluster list"
            assert node["name"] is None or node["name"] in texts, "a place is called what no label says"
        else:
            assert node["cluster"] is None and node["name"] is None
    if ids:
        assert sum(c["nodes"] for c in event["clusters"]) >= n


def read_events(client, stop, into: list, errors: list) -> None:
    """Collect the snapshots of /api/events into ``into`` until ``stop`` is set."""
    try:
        with client.stream("GET", "/api/events", timeout=30) as response:
            assert response.status_code == 200
            assert response.headers["content-type"].startswith("text/event-stream")
            for line in response.iter_lines():
                if line.startswith("data: "):
                    into.append(json.loads(line[len("data: "):]))
                if stop.is_set():
                    break
    except Exception as exc:  # noqa: BLE001 - reported by the test
        errors.append(exc)


# ---------------------------------------------------------------------- browser
CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
CHROME_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run")


@pytest.fixture
def browser(tmp_path):
    """Headless Chromium through Selenium (skipped, saying why, when absent)."""
    webdriver = pytest.importorskip("selenium.webdriver", reason="the browser tests need selenium (semmap[dev])")
    from selenium.webdriver.chrome.service import Service

    for exe in (CHROMIUM, CHROMEDRIVER):
        if not os.access(exe, os.X_OK):
            pytest.skip(f"{exe} not found: install Debian's chromium and chromium-driver (.ci/run does)")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in CHROME_FLAGS:
        options.add_argument(flag)
    profile = tempfile.mkdtemp(prefix="chromium-", dir=tmp_path)
    options.add_argument(f"--user-data-dir={profile}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_page_load_timeout(60)
    try:
        yield driver
    finally:
        driver.quit()


def set_viewport(driver, width: int, height: int, mobile: bool = False) -> None:
    """Exactly ``width`` x ``height`` CSS pixels of page (what a screen of that size shows)."""
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                           {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": mobile})


def screenshot(driver, tmp_path: Path, name: str) -> Path:
    """Save a screenshot in the test's folder (and in $SEMMAP_SCREENSHOTS, if set)."""
    path = tmp_path / f"{name}.png"
    driver.save_screenshot(str(path))
    extra = os.environ.get("SEMMAP_SCREENSHOTS")
    if extra:
        Path(extra).mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, Path(extra) / path.name)
    return path


def console_errors(driver) -> list:
    return [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]


def distance_along(centers: np.ndarray, nodes) -> float:
    return float(sum(np.hypot(*(centers[a] - centers[b])) for a, b in zip(nodes, nodes[1:])))

"""The page of ``semmap serve`` in a real browser: headless Chromium (Debian's
chromium and chromium-driver) driven by Selenium, against a real server on
127.0.0.1 serving a COLD model. Screenshots go to each test's folder (and to
$SEMMAP_SCREENSHOTS when set)."""
from __future__ import annotations

import time

import pytest

from app_support import (  # noqa: F401  (fixtures)
    COLD_NAMES, browser, cold_model, cold_model_file, console_errors, screenshot, serving,
    set_viewport,
)
from semmap import SemanticMapper

pytest.importorskip("selenium", reason="the browser tests need selenium (semmap[dev])")
from selenium.common.exceptions import StaleElementReferenceException  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support import expected_conditions as ec  # noqa: E402
from selenium.webdriver.support.select import Select  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402


def wait(driver, condition, timeout=30):
    # a live page redraws its map, so an element read a moment ago may be gone: look again
    return WebDriverWait(driver, timeout, ignored_exceptions=(StaleElementReferenceException,)).until(condition)


def node_count(driver) -> int:
    return len(driver.find_elements(By.CSS_SELECTOR, "#map circle.node"))


def open_page(driver, url: str, n_nodes: int) -> None:
    driver.get(url)
    try:
        wait(driver, lambda d: node_count(d) == n_nodes, timeout=60)
        wait(driver, lambda d: "live" in d.find_element(By.ID, "status").get_attribute("class"), timeout=60)
    except Exception:
        status = driver.find_element(By.ID, "status")
        raise AssertionError(f"the page shows {node_count(driver)} nodes, expected {n_nodes}; status "
                             f"{status.text!r} ({status.get_attribute('class')!r}); console {driver.get_log('browser')}")


def click_node(driver, node: int) -> None:
    # found and clicked in one script: a live map may be redrawn between two WebDriver calls
    clicked = driver.execute_script(
        "const dot = document.querySelector(arguments[0]); if (!dot) return false;"
        "dot.dispatchEvent(new MouseEvent('click', {bubbles: true})); return true;",
        f'#map circle[data-node="{node}"]')
    assert clicked, f"the page shows no node {node}"
    wait(driver, lambda d: d.find_element(By.ID, "node-title").text.startswith(f"Node {node} "))


def test_page_shows_the_cold_model(browser, cold_model, tmp_path):
    sm = SemanticMapper.load(cold_model)
    with serving(cold_model) as (server, client):
        for width, height, mobile in ((1280, 800, False), (390, 844, True)):
            set_viewport(browser, width, height, mobile)
            env = COLD_NAMES[-1]  # the current environment is shown first
            m = sm.maps_[env]
            open_page(browser, server.url, m.n_nodes)
            status = browser.find_element(By.ID, "status").text
            assert f"{m.n_nodes} nodes" in status and f"{m.n_edges} edges" in status
            assert len(browser.find_elements(By.CSS_SELECTOR, "#map line.edge")) == m.n_edges
            assert len(browser.find_elements(By.CSS_SELECTOR, "#map circle.robot")) == 1
            legend = browser.find_elements(By.CSS_SELECTOR, "#legend li")
            assert len(legend) == sm.model_.n_clusters_
            # the page's colours are the palette's (as in the figures)
            colors = {c["id"]: c["color"] for c in client.get("/api/state").json()["clusters"]}
            cats = sm.categories(env)
            for node in (0, m.n_nodes - 1):
                fill = browser.find_element(By.CSS_SELECTOR, f'#map circle[data-node="{node}"]').get_attribute("fill")
                assert fill == colors[int(cats[node])]
            # the map fits in the window, and so does the page's width
            box = browser.find_element(By.ID, "map").rect
            assert box["width"] > 0.5 * width and box["x"] >= 0 and box["x"] + box["width"] <= width
            assert browser.execute_script("return document.documentElement.scrollWidth") <= width
            screenshot(browser, tmp_path, f"cold-{width}x{height}")
            # switch to the other environment
            Select(browser.find_element(By.ID, "env")).select_by_value(COLD_NAMES[0])
            wait(browser, lambda d: node_count(d) == sm.maps_[COLD_NAMES[0]].n_nodes)
            assert not browser.find_element(By.ID, "follow").is_selected()
            click_node(browser, 3)
            objects = browser.find_element(By.ID, "node-objects").text
            top = sm.maps_[COLD_NAMES[0]].objects_[3].argmax()
            assert sm.object_names[top].replace("_", " ") in objects
            screenshot(browser, tmp_path, f"cold-{COLD_NAMES[0]}-node-{width}x{height}")
            assert console_errors(browser) == []


def test_naming_a_category_in_the_page_saves_it(browser, cold_model, tmp_path):
    sm = SemanticMapper.load(cold_model)
    env = COLD_NAMES[-1]
    cluster = int(sm.categories(env)[0])
    with serving(cold_model) as (server, client):
        set_viewport(browser, 1280, 800)
        open_page(browser, server.url, sm.maps_[env].n_nodes)
        item = browser.find_element(By.CSS_SELECTOR, f'#legend li[data-cluster="{cluster}"]')
        item.find_element(By.CSS_SELECTOR, "button.name-cluster").click()
        field = browser.find_element(By.CSS_SELECTOR, f'#legend li[data-cluster="{cluster}"] input')
        field.send_keys("reading room")
        field.submit()
        wait(browser, lambda d: d.find_element(
            By.CSS_SELECTOR, f'#legend li[data-cluster="{cluster}"] .title').text == "reading room")
        assert SemanticMapper.load(cold_model).names()[cluster] == "reading room"  # saved before the answer
        browser.refresh()
        wait(browser, lambda d: node_count(d) == sm.maps_[env].n_nodes)
        assert browser.find_element(By.CSS_SELECTOR, f'#legend li[data-cluster="{cluster}"] .title').text \
            == "reading room"
        assert [l.text for l in browser.find_elements(By.CSS_SELECTOR, "#labels .text")] == ["reading room"]
        # name one place too, from its node
        click_node(browser, 2)
        browser.find_element(By.ID, "place-text").send_keys("my desk")
        browser.find_element(By.CSS_SELECTOR, "#place-form button").click()
        wait(browser, lambda d: len(d.find_elements(By.CSS_SELECTOR, "#labels li")) == 2)
        screenshot(browser, tmp_path, "named")
        assert console_errors(browser) == []
    saved = SemanticMapper.load(cold_model)
    assert [(l["text"], l["kind"]) for l in saved.labels()] == [("reading room", "cluster"), ("my desk", "place")]


def test_the_page_asks_for_a_token_it_was_not_given(browser, cold_model, tmp_path):
    """A token given with --token-file is never printed: the page opened without it asks
    for it at the first change, and the change is saved."""
    sm = SemanticMapper.load(cold_model)
    env = COLD_NAMES[-1]
    cluster = int(sm.categories(env)[0])
    with serving(cold_model, token="the-token-0123456789") as (server, client):
        set_viewport(browser, 1280, 800)
        open_page(browser, server.address, sm.maps_[env].n_nodes)
        item = browser.find_element(By.CSS_SELECTOR, f'#legend li[data-cluster="{cluster}"]')
        item.find_element(By.CSS_SELECTOR, "button.name-cluster").click()
        field = browser.find_element(By.CSS_SELECTOR, f'#legend li[data-cluster="{cluster}"] input')
        field.send_keys("reading room")
        field.submit()
        prompt = wait(browser, ec.alert_is_present())
        assert "token" in prompt.text
        prompt.send_keys("the-token-0123456789")
        prompt.accept()
        wait(browser, lambda d: d.find_element(
            By.CSS_SELECTOR, f'#legend li[data-cluster="{cluster}"] .title').text == "reading room")
    assert SemanticMapper.load(cold_model).names()[cluster] == "reading room"


def test_label_text_is_shown_as_text(browser, cold_model, tmp_path):
    sm = SemanticMapper.load(cold_model)
    env = COLD_NAMES[-1]
    cluster = int(sm.categories(env)[0])
    text = '<img src=x onerror="document.title=1">'
    with serving(cold_model) as (server, client):
        assert client.post("/api/labels", json={"cluster": cluster, "text": text}).status_code == 201
        open_page(browser, server.url, sm.maps_[env].n_nodes)
        title = browser.find_element(By.CSS_SELECTOR, f'#legend li[data-cluster="{cluster}"] .title')
        assert title.text == text
        assert browser.find_elements(By.CSS_SELECTOR, "aside img") == []
        assert browser.title == "semmap"


def test_a_path_query_draws_the_path(browser, cold_model, tmp_path):
    import numpy as np

    sm = SemanticMapper.load(cold_model)
    env = COLD_NAMES[-1]
    m = sm.maps_[env]
    cats = sm.categories(env)
    far = int(np.argmax(np.where(cats != cats[0], np.hypot(*(m.centers_ - m.centers_[0]).T), -1)))
    target = int(cats[far])
    with serving(cold_model) as (server, client):
        assert client.post("/api/labels", json={"cluster": target, "text": "far end"}).status_code == 201
        expected = client.get(f"/api/path/{env}", params={"from": 0, "to": "far end"}).json()
        for width, height, mobile in ((1280, 800, False), (390, 844, True)):
            set_viewport(browser, width, height, mobile)
            open_page(browser, server.url, m.n_nodes)
            click_node(browser, 0)
            Select(browser.find_element(By.ID, "path-to")).select_by_value("far end")
            browser.find_element(By.CSS_SELECTOR, "#path-form button").click()
            line = wait(browser, ec.presence_of_element_located((By.CSS_SELECTOR, "#map polyline.path")))
            points = line.get_attribute("points").split()
            assert len(points) == len(expected["nodes"]) >= 2
            x, y = (float(v) for v in points[-1].split(","))
            end = m.centers_[expected["nodes"][-1]]
            assert (x, -y) == (end[0], end[1])
            result = browser.find_element(By.ID, "path-result").text
            assert result.startswith("far end: ") and f"{expected['length']:.1f} m" in result
            browser.execute_script("arguments[0].scrollIntoView()", browser.find_element(By.ID, "map"))
            time.sleep(0.2)
            screenshot(browser, tmp_path, f"path-{width}x{height}")
            assert console_errors(browser) == []


def test_demo_serve_fills_in_live_in_the_browser(browser, tmp_path):
    """The issue's "done when": `semmap demo --serve` in Chromium, buildings filling
    in live, a category named in the page is in the saved model."""
    import os
    import queue
    import signal
    import subprocess
    import sys
    import threading
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    out = tmp_path / "demo"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(repo), os.environ.get("PYTHONPATH")])))
    proc = subprocess.Popen(
        [sys.executable, "-m", "semmap.cli", "demo", "--serve", "127.0.0.1:0", "--buildings", "2", "--runs", "1",
         "--rate", "2500", "--no-figures", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in proc.stdout] and None, daemon=True).start()
    try:
        first = lines.get(timeout=120)
        assert first.startswith("semantic map page: "), first + proc.stderr.read()
        set_viewport(browser, 1280, 800)
        browser.get(first.split(": ", 1)[1].strip())
        wait(browser, lambda d: node_count(d) >= 10, timeout=120)
        shown = "return [document.getElementById('env').value, document.querySelectorAll('#map circle.node').length]"
        seen = [tuple(browser.execute_script(shown))]
        screenshot(browser, tmp_path, "demo-live-first-building")
        deadline = time.monotonic() + 120
        while not seen[-1][0].startswith("L-1/") and time.monotonic() < deadline:
            time.sleep(0.3)
            seen.append(tuple(browser.execute_script(shown)))
        first_building = [n for e, n in seen if e.startswith("linear-0/")]
        assert len(set(first_building)) >= 3 and first_building == sorted(first_building), seen
        wait(browser, lambda d: node_count(d) >= 10, timeout=120)
        screenshot(browser, tmp_path, "demo-live-second-building")
        # name the largest category of the second building from the page
        for attempt in range(5):  # a category may vanish from the legend while the robot maps
            try:
                item = browser.find_elements(By.CSS_SELECTOR, "#legend li")[0]
                cluster = int(item.get_attribute("data-cluster"))
                item.find_element(By.CSS_SELECTOR, "button.name-cluster").click()
                field = browser.find_element(By.CSS_SELECTOR, "#legend li input")
                field.send_keys("hallway")
                field.submit()
                break
            except StaleElementReferenceException:
                continue
        wait(browser, lambda d: "hallway" in [e.text for e in d.find_elements(By.CSS_SELECTOR, "#labels .text")]
             or d.find_element(By.ID, "error").is_displayed())
        named = not browser.find_element(By.ID, "error").is_displayed()  # the cluster may have just vanished
        deadline = time.monotonic() + 180
        while True:
            line = lines.get(timeout=max(deadline - time.monotonic(), 0.01))
            if "serving until Ctrl-C" in line:
                break
        screenshot(browser, tmp_path, "demo-live-done")
        assert console_errors(browser) == []
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(60)
    assert proc.returncode == 0, proc.stderr.read()
    saved = SemanticMapper.load(out / "model.semmap")
    assert list(saved.maps_) == ["linear-0/run-1", "L-1/run-1"]
    if named:
        # the demo itself names places, answering the robot's questions; the page named a cluster
        given = [l for l in saved.labels() if l["kind"] == "cluster"]
        assert [(l["text"], l["kind"]) for l in given] == [("hallway", "cluster")]
        assert all(l["kind"] == "place" for l in saved.labels() if l["kind"] != "cluster")
        assert cluster in {c["id"] for c in saved.clusters()} or given[0]["cluster"] != cluster

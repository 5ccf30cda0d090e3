"""One name per place, everywhere: a place a person named is called so by `name_at`,
`semmap show`, `semmap query --to`, the web page, the MCAP scene and the RViz
markers (read back with the `mcap` and `rosbags` readers, not semmap's); the
categories' colours are the same on the page, in the figures and in the viewers, and
through a restart; the robot's questions (`semmap ask`, the page's walk-through); and
the place being named stays pinned while the map grows (Chromium)."""
from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from app_support import (  # noqa: F401  (fixtures)
    COLD_NAMES, browser, cold_model, cold_model_file, console_errors, screenshot, serving, set_viewport,
)
from semmap import SemanticMapper

REPO = Path(__file__).resolve().parents[1]
NAME = "office of prof"


def run_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "semmap.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=300, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})


def _a_room_node(sm, env) -> int:
    """A node whose category holds few of the map's nodes (an office, not the corridor)."""
    cats = sm.categories(env)
    counts = np.bincount(cats - cats.min())
    return int(np.flatnonzero(counts[cats - cats.min()] == counts[counts > 0].min())[0])


def test_a_named_place_is_called_so_everywhere(cold_model, tmp_path):
    pytest.importorskip("mcap")
    rosbags = pytest.importorskip("rosbags")  # noqa: F841
    sm = SemanticMapper.load(cold_model)
    env = COLD_NAMES[-1]
    node = _a_room_node(sm, env)
    cats = sm.categories(env)
    # the category's own name is another one (the most recent label of the category), the
    # place keeps its own
    sm.label_place(env, node, NAME)
    sm.label(int(cats[node]), "corridor")
    sm.save(cold_model)

    sm = SemanticMapper.load(cold_model)
    names = sm.place_names(env)
    assert sm.name_at(env, node) == NAME == names[node]
    assert sm.names()[int(cats[node])] == "corridor"  # the category is named so, as a property of it
    assert 0 < names.count(NAME) < len(names)  # the name does not spread over the whole cluster
    # semmap show
    shown = json.loads(run_cli("show", cold_model, "--environment", env, "--place-names", "--json").stdout)
    assert shown["place_names"] == names
    # semmap query --to: from every end of the map the way ends at a place called so
    far = int(np.argmax(np.hypot(*(sm.maps_[env].centers_ - sm.maps_[env].centers_[node]).T)))
    for start in (node, far):
        answer = json.loads(run_cli("query", cold_model, "--environment", env, "--node", start, "--to", NAME,
                                    "--json").stdout)
        assert answer["name"] == NAME and names[answer["path"][-1]] == NAME and answer["path"][0] == start
    assert json.loads(run_cli("query", cold_model, "--environment", env, "--node", node, "--to", NAME,
                              "--json").stdout)["path"] == [node]
    # the page
    with serving(cold_model) as (server, client):
        page = client.get(f"/api/map/{env}").json()
        assert [n["name"] for n in page["nodes"]] == names
        assert any(t["text"] == NAME for t in page["tags"])
    # the MCAP scene (read with the mcap package) and the ROS 2 markers (read with rosbags)
    mcap_file, bag = tmp_path / "map.mcap", tmp_path / "bag"
    assert run_cli("export", cold_model, "--environment", env, "--mcap", mcap_file, "--ros2-bag", bag).returncode == 0
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
    from mcap.reader import make_reader

    with open(mcap_file, "rb") as f:
        updates = [SceneUpdate.FromString(message.data) for schema, channel, message
                   in make_reader(f).iter_messages() if channel.topic == "/semmap/map"]
    entities = {e.id: e for e in updates[-1].entities}
    meta = {kv.key: kv.value for kv in entities[f"node/{node}"].metadata}
    assert meta["name"] == NAME
    assert NAME in [t.text for e in updates[-1].entities for t in e.texts]
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        connection = next(c for c in reader.connections if c.topic == "/semmap/markers")
        arrays = [reader.deserialize(raw, connection.msgtype) for _, _, raw in reader.messages([connection])]
    texts = [(m.text, m.pose.position.x, m.pose.position.y) for m in arrays[-1].markers if m.ns == "names"]
    assert NAME in [t for t, _, _ in texts]
    named_stretch = {j for j, n in enumerate(names) if n == NAME}
    centers = sm.maps_[env].centers_
    x, y = next((x, y) for t, x, y in texts if t == NAME)
    assert min(np.hypot(*(centers[list(named_stretch)] - [x, y]).T)) < 1e-9  # over a place it names


def test_the_colours_stay_put(cold_model, tmp_path):
    pytest.importorskip("mcap")
    from semmap.reporting.plots import plot_semantic_map
    from semmap.views.viewers import scene_of

    sm = SemanticMapper.load(cold_model)
    env = COLD_NAMES[-1]
    colors = sm.category_colors()
    ids = sm.model_.cluster_ids_.tolist()
    assert sorted(colors) == sorted(ids)
    assert len(set(colors.values())) == min(len(ids), 20)  # no two share a colour while the palette has more
    assert sm.snapshot(env).colors == colors
    # naming a category or a place changes no colour; nor does a restart of the server
    cats = sm.categories(env)
    sm.label(int(cats[0]), "kitchen")
    sm.label_place(env, 3, "desk of Ann")
    sm.save(cold_model)
    for restart in range(2):
        with serving(cold_model) as (server, client):
            page = {c["id"]: c["color"] for c in client.get("/api/state").json()["clusters"]}
            assert page == colors
    again = SemanticMapper.load(cold_model)
    assert again.category_colors() == colors
    scene = scene_of(again, env)
    assert [n.color for n in scene.nodes] == [colors[int(c)] for c in cats]
    # the figure `semmap map` draws: each cluster in the model's colour
    fig = plot_semantic_map(again.maps_[env].centers_, again.maps_[env].edges_, cats, labels=again.names(),
                            colors=colors)
    import matplotlib.colors as mcolors

    drawn = {}
    for line in fig.axes[0].get_legend().get_lines():
        drawn[line.get_label()] = mcolors.to_hex(line.get_markerfacecolor()).upper()
    assert set(drawn.values()) <= {c.upper() for c in colors.values()}
    assert drawn, "the figure has no legend entries"


def test_semmap_ask_lists_the_questions(cold_model):
    sm = SemanticMapper.load(cold_model)
    expected = sm.suggest(n=3)
    answer = json.loads(run_cli("ask", cold_model, "-n", 3, "--json").stdout)
    assert answer == {"questions": expected} and len(expected) == 3
    text = run_cli("ask", cold_model, "-n", 3).stdout.splitlines()
    assert [line.split()[1] for line in text[:3]] == [f"{q['environment']}:{q['node']}" for q in expected]
    assert text[-1].startswith(f"name one with: semmap label {cold_model} --place ")
    # answered, a question is not asked again, and the next ones follow the answer
    q = expected[0]
    sm.label_place(q["environment"], q["node"], "kitchen")
    after = sm.suggest(n=3)
    assert (q["environment"], q["node"]) not in [(a["environment"], a["node"]) for a in after]
    bad = run_cli("ask", cold_model, "-n", 0)
    assert bad.returncode == 2 and bad.stderr.startswith("semmap: error: ")


def test_label_while_serve_has_the_model_says_where_the_page_is(cold_model):
    proc = subprocess.Popen([sys.executable, "-m", "semmap.cli", "serve", str(cold_model), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    try:
        url = proc.stdout.readline().split(": ", 1)[1].strip()
        while "serving until Ctrl-C" not in proc.stdout.readline():
            pass
        t0 = time.monotonic()
        res = run_cli("label", cold_model, "--place", f"{COLD_NAMES[-1]}:0", "kitchen", "--wait", "30")
        assert time.monotonic() - t0 < 25  # at once, not after the wait
        assert res.returncode == 2
        assert res.stderr.strip() == (f"semmap: error: {cold_model} is open in `semmap serve` (pid {proc.pid}), "
                                      f"the only writer of it while it runs: name places on its page, {url}, "
                                      "or stop it first")
    finally:
        proc.terminate()
        proc.wait(60)


def _wait(driver, condition, timeout=60):
    from selenium.common.exceptions import StaleElementReferenceException
    from selenium.webdriver.support.ui import WebDriverWait

    # the page redraws the map while the robot maps, so an element read a moment ago
    # may be gone; that is a reason to look again, not a failure
    return WebDriverWait(driver, timeout, ignored_exceptions=(StaleElementReferenceException,)).until(condition)


def test_the_page_walks_a_person_through_the_questions(browser, cold_model, tmp_path):
    from selenium.webdriver.common.by import By

    sm = SemanticMapper.load(cold_model)
    with serving(cold_model) as (server, client):
        first = sm.suggest(n=5)[0]  # the page asks for 5 questions, chosen together
        # answered, the page asks again and pins the first new question
        sm.label_place(first["environment"], first["node"], "kitchen")
        second = next(q for q in sm.suggest(n=5) if (q["environment"], q["node"]) != (first["environment"], first["node"]))
        set_viewport(browser, 1280, 800)
        browser.get(server.url)
        _wait(browser, lambda d: d.find_element(By.ID, "ask-start").is_displayed())
        questions = browser.find_elements(By.CSS_SELECTOR, "#questions li")
        assert len(questions) == 5 and questions[0].text.startswith(f"{first['environment']} #{first['node']}")
        assert len(browser.find_elements(By.CSS_SELECTOR, "#map circle.question")) >= 1
        browser.find_element(By.ID, "ask-start").click()
        _wait(browser, lambda d: d.find_element(By.ID, "node-title").text
              == f"Node {first['node']} of {first['environment']}")
        assert browser.find_element(By.ID, "node-question").text.startswith("asked: ")
        browser.find_element(By.ID, "place-text").send_keys("kitchen")
        browser.find_element(By.CSS_SELECTOR, "#place-form button").click()
        # the next question comes up at once
        _wait(browser, lambda d: d.find_element(By.ID, "node-title").text
              == f"Node {second['node']} of {second['environment']}")
        screenshot(browser, tmp_path, "walk-through")
        assert console_errors(browser) == []
    saved = SemanticMapper.load(cold_model)
    assert [(l["kind"], l["environment"], l["node"], l["text"]) for l in saved.labels()] == [
        ("place", first["environment"], first["node"], "kitchen")]


def test_the_place_being_named_stays_pinned_while_the_map_grows(browser, tmp_path):
    """With "follow the robot" on, the robot maps on into a new environment while a
    person types a name: the panel and the label stay with the place first clicked."""
    from selenium.webdriver.common.by import By

    from semmap.views.app.server import LiveServer

    rng = np.random.default_rng(3)
    mapper = SemanticMapper("A", object_names=["desk", "stove", "bed"])
    mapper.new_environment("first")
    walk = np.column_stack([np.arange(0.0, 30.0, 0.25), np.zeros(120)])
    rooms = np.zeros((120, 3))
    rooms[:60, 0], rooms[60:, 1] = 0.8, 0.7
    mapper.observe_many(walk, rooms)
    server = LiveServer(mapper, None, host="127.0.0.1", port=0)
    stop = threading.Event()

    def robot():  # keeps mapping: the first map grows, then the robot moves into another building
        k = 0
        while not stop.is_set():
            with mapper.lock():
                if k == 20:
                    mapper.new_environment("second")
                mapper.observe([30.0 + k, 5.0 * rng.random()], rng.random(3) * 0.5)
            server.hub.mark()
            k += 1
            time.sleep(0.05)

    try:
        set_viewport(browser, 1280, 800)
        browser.get(server.url)
        _wait(browser, lambda d: len(d.find_elements(By.CSS_SELECTOR, "#map circle.node")) >= 10)
        thread = threading.Thread(target=robot, daemon=True)
        thread.start()
        # found and clicked in one script: the map may be redrawn between two WebDriver calls
        browser.execute_script("document.querySelector('#map circle[data-node=\"4\"]')"
                               ".dispatchEvent(new MouseEvent('click', {bubbles: true}))")
        _wait(browser, lambda d: d.find_element(By.ID, "node-title").text == "Node 4 of first")
        field = browser.find_element(By.ID, "place-text")
        for letter in "reading room":  # slowly, while the map grows and the robot moves on
            field.send_keys(letter)
            time.sleep(0.15)
        _wait(browser, lambda d: "second" in [o.get_attribute("value") for o in
                                              d.find_elements(By.CSS_SELECTOR, "#env option")])
        assert browser.find_element(By.ID, "node-title").text == "Node 4 of first"
        assert browser.find_element(By.ID, "follow").is_selected()
        browser.find_element(By.CSS_SELECTOR, "#place-form button").click()
        _wait(browser, lambda d: any(l["text"] == "reading room" for l in mapper.labels()))
        screenshot(browser, tmp_path, "pinned")
        # named, the place is let go: following resumes, and the page shows the map the robot is in
        _wait(browser, lambda d: not d.find_element(By.ID, "node-panel").is_displayed())
        _wait(browser, lambda d: d.find_element(By.ID, "env").get_attribute("value") == "second")
        assert console_errors(browser) == []
    finally:
        stop.set()
        server.close()
    label = next(l for l in mapper.labels() if l["text"] == "reading room")
    assert (label["kind"], label["environment"], label["node"]) == ("place", "first", 4)

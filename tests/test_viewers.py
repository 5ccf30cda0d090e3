"""The semantic map for Foxglove (MCAP) and RViz (ROS 2 bag), read back with the
readers the users' tools rely on: ``mcap``'s reader with the published Foxglove
protobuf schemas (``foxglove-schemas-protobuf``), and ``rosbags``' reader.

Every expectation is computed from the model's own public API (node centers,
edges, ``categories``, ``place_names``, ``category_colors``), never
from the scene description the writers share, so that a writer and the scene
cannot agree on a mistake.
"""
from __future__ import annotations

import json
import subprocess
from fractions import Fraction
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("foxglove")
pytest.importorskip("rosbags")
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage  # noqa: E402
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame  # noqa: E402
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rosbags.rosbag2 import Reader as Ros2Reader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from semmap import InputError, SemanticMapper  # noqa: E402
from semmap.cli import main  # noqa: E402
from semmap.views.live import feed  # noqa: E402
from semmap.core.palette import hex_to_rgb  # noqa: E402
from semmap.io.sources import ObjectVectorSource  # noqa: E402
from semmap.views.viewers import open_outputs  # noqa: E402
from semmap.views.viewers.mcap import McapRecorder, export_mcap  # noqa: E402
from semmap.views.viewers.ros2 import export_ros2_bag  # noqa: E402

SMALL_COLD = "path_cold_saarbrucken_3_cloudy_3_20_semCTG.arff"
JAZZY = get_typestore(Stores.ROS2_JAZZY)
PROTOBUF = {"foxglove.SceneUpdate": SceneUpdate, "foxglove.PoseInFrame": PoseInFrame,
            "foxglove.CompressedImage": CompressedImage}


# --------------------------------------------------------------------------- readers


def read_mcap(path: Path) -> list[tuple[str, int, object]]:
    """(topic, log time ns, decoded message) of every message, in file order; the
    file must be complete (summary and statistics present)."""
    out = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None  # a finished file
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.message_encoding == "json":
                assert schema.name == "semmap.Place" and schema.encoding == "jsonschema"
                decoded = json.loads(message.data)
            else:
                assert channel.message_encoding == "protobuf" and schema.encoding == "protobuf"
                decoded = PROTOBUF[schema.name]()
                decoded.ParseFromString(message.data)
            assert message.publish_time == message.log_time
            out.append((channel.topic, message.log_time, decoded))
        assert summary.statistics.message_count == len(out)
    return out


def read_ros2_bag(path: Path) -> list[tuple[str, int, object]]:
    with Ros2Reader(path) as reader:
        return [(c.topic, t, JAZZY.deserialize_cdr(raw, c.msgtype)) for c, t, raw in reader.messages()]


def ns(seconds: float) -> int:
    """The nanosecond nearest to a float time in seconds (exact arithmetic)."""
    return round(Fraction(seconds) * 10 ** 9)


def exact_ns(text: str) -> int:
    """Decimal seconds written as text, in nanoseconds (exact arithmetic)."""
    return round(Fraction(text) * 10 ** 9)


def of_topic(messages, topic):
    return [(t, m) for top, t, m in messages if top == topic]


# --------------------------------------------------------------------------- the model's map


def expected_map(sm: SemanticMapper, env: str, frame: str = "map") -> dict:
    """What a viewer must show of ``env``, from the model's public API."""
    import networkx as nx

    m = sm.maps_[env]
    categories = sm.categories(env).tolist()
    colors = sm.category_colors()  # chosen once per category, as on the page and in the figures
    called = sm.place_names(env)
    # a text per stretch of the map a name covers (connected places called so)
    g = nx.Graph()
    g.add_nodes_from(j for j, name in enumerate(called) if name is not None)
    g.add_edges_from((a, b) for a, b in m.edges_.tolist() if called[a] is not None and called[a] == called[b])
    stretches = list(nx.connected_components(g))
    names = sorted(called[min(c)] for c in stretches)
    text_rgb = {}
    for c in stretches:  # the text's colour: that of the category of one of its places
        text_rgb.setdefault(called[min(c)], set()).update(hex_to_rgb(colors[categories[j]]) for j in c)
    object_names = list(sm.object_names) if sm.object_names is not None else [
        f"object {i}" for i in range(m.objects_.shape[1])]
    # the objects seen at each node: its three most certain ones (none of them 0), largest first
    objects = [[(object_names[i], row[i]) for i in np.argsort(-row, kind="stable")[:3] if row[i] > 0]
               for row in m.objects_]
    return {"centers": m.centers_, "edges": [tuple(e) for e in m.edges_.tolist()],
            "rgb": [hex_to_rgb(colors[c]) for c in categories], "names": names,
            "categories": categories, "text_rgb": text_rgb, "called": called,
            "objects": objects, "frame": frame}


def objects_text(objects, separator=", ") -> str:
    return separator.join(f"{name} {value:.2f}" for name, value in objects)


def check_scene_update(update: SceneUpdate, want: dict) -> None:
    assert [d.type for d in update.deletions] == [1]  # ALL: every update is the whole map
    by_id = {e.id: e for e in update.entities}
    assert len(by_id) == len(update.entities)
    nodes = [by_id[f"node/{j}"] for j in range(len(want["centers"]))]
    assert sum(k.startswith("node/") for k in by_id) == len(want["centers"])
    assert {e.frame_id for e in update.entities} == {want["frame"]}
    for j, entity in enumerate(nodes):
        [sphere] = entity.spheres
        # positions are the model's float64 centers, exactly; z = 0
        assert (sphere.pose.position.x, sphere.pose.position.y, sphere.pose.position.z) == (
            want["centers"][j, 0], want["centers"][j, 1], 0.0)
        assert (sphere.color.r, sphere.color.g, sphere.color.b, sphere.color.a) == (*want["rgb"][j], 1.0)
        meta = {kv.key: kv.value for kv in entity.metadata}
        assert meta["category"] == str(want["categories"][j])
        assert meta["name"] == (want["called"][j] or "")  # what the place is called
        assert meta["objects"] == objects_text(want["objects"][j])  # what was seen there, on a click
    if want["edges"]:
        [line] = by_id["edges"].lines
        assert line.type == 2  # LINE_LIST
        points = [(p.x, p.y) for p in line.points]
        assert points == [tuple(want["centers"][j]) for edge in want["edges"] for j in edge]
    texts = [e.texts[0] for k, e in by_id.items() if k.startswith("name/")]
    assert sorted(t.text for t in texts) == want["names"]
    for t in texts:
        assert (t.color.r, t.color.g, t.color.b) in want["text_rgb"][t.text]
        assert t.pose.position.z > 0  # above the map's plane


def check_marker_array(array, want: dict) -> None:
    Marker = JAZZY.types["visualization_msgs/msg/Marker"]
    first, *markers = array.markers
    assert first.action == Marker.DELETEALL
    assert {m.header.frame_id for m in array.markers} == {want["frame"]}
    # a marker per node, its id the node's index: RViz selects one node
    spheres = [m for m in markers if m.ns == "nodes"]
    assert [m.id for m in spheres] == list(range(len(want["centers"])))
    assert all(m.type == Marker.SPHERE and m.action == Marker.ADD for m in spheres)
    assert [(m.pose.position.x, m.pose.position.y, m.pose.position.z) for m in spheres] == [
        (x, y, 0.0) for x, y in want["centers"].tolist()]
    for m, rgb in zip(spheres, want["rgb"]):
        assert (m.color.r, m.color.g, m.color.b, m.color.a) == pytest.approx((*rgb, 1.0), abs=1e-7)  # float32
    if want["edges"]:
        [lines] = [m for m in markers if m.ns == "edges"]
        assert lines.type == Marker.LINE_LIST
        assert [(p.x, p.y) for p in lines.points] == [tuple(want["centers"][j]) for e in want["edges"] for j in e]
    texts = [m for m in markers if m.ns == "names"]
    assert all(m.type == Marker.TEXT_VIEW_FACING for m in texts)
    assert sorted(m.text for m in texts) == want["names"]
    # the objects seen at each node, in a text under it (namespace "objects", id = node index)
    seen = {m.id: m for m in markers if m.ns == "objects"}
    assert sorted(seen) == [j for j, objects in enumerate(want["objects"]) if objects]
    for j, m in seen.items():
        assert m.type == Marker.TEXT_VIEW_FACING and m.text == objects_text(want["objects"][j], "\n")
        assert (m.pose.position.x, m.pose.position.y) == tuple(want["centers"][j]) and m.pose.position.z < 0


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def cold_file(cold_dir) -> Path:
    return cold_dir / "paths" / SMALL_COLD


@pytest.fixture(scope="module")
def stamped_csv(tmp_path_factory, cold_file) -> Path:
    """The small COLD run as a CSV with a timestamp column (10 Hz from t = 1.7e9 s)."""
    src = ObjectVectorSource(cold_file)
    times = 1.7e9 + 0.1 * np.arange(len(src))
    path = tmp_path_factory.mktemp("input") / "run.csv"
    lines = ["timestamp,x,y," + ",".join(src.object_names)]
    lines += [f"{t:.1f},{float(x)!r},{float(y)!r}," + ",".join(repr(float(v)) for v in row)
              for t, (x, y), row in zip(times, src.positions, src.objects)]
    path.write_text("\n".join(lines) + "\n")
    return path


def labelled(sm: SemanticMapper) -> SemanticMapper:
    """Name the two largest categories of the current map (kitchen, corridor)."""
    counts = np.bincount(sm.categories() - sm.categories().min())
    biggest = (np.argsort(counts)[::-1][:2] + sm.categories().min()).tolist()
    for cid, text in zip(biggest, ("kitchen", "corridor")):
        sm.label(int(cid), text)
    return sm


# --------------------------------------------------------------------------- MCAP


def test_map_command_records_mcap_and_ros2_bag_at_the_input_time_stamps(tmp_path, capsys, stamped_csv):
    out = tmp_path / "out"
    code = main(["map", "--vectors", str(stamped_csv), "--out", str(out), "--environment", "run",
                 "--mcap", str(tmp_path / "run.mcap"), "--ros2-bag", str(tmp_path / "bag")])
    stdout, stderr = capsys.readouterr()
    assert code == 0, stderr
    assert f"wrote {tmp_path / 'run.mcap'}:" in stdout and f"wrote {tmp_path / 'bag'}:" in stdout
    sm = SemanticMapper.load(out / "model.semmap")
    want = expected_map(sm, "run")
    src = ObjectVectorSource(stamped_csv)
    # the stamps as the table writes them, to the nanosecond (not the nearest float's nanosecond)
    input_ns = [exact_ns(line.split(",")[0]) for line in stamped_csv.read_text().splitlines()[1:]]
    assert input_ns[1] == 1_700_000_000_100_000_000 != ns(src.times[1])

    messages = read_mcap(tmp_path / "run.mcap")
    poses = of_topic(messages, "/semmap/pose")
    # one pose per frame, at the frame's own stamp, where the robot was
    assert [t for t, _ in poses] == input_ns
    assert all(p.timestamp.seconds * 10 ** 9 + p.timestamp.nanos == t for t, p in poses)
    np.testing.assert_array_equal([(p.pose.position.x, p.pose.position.y) for _, p in poses], src.positions)
    assert {p.frame_id for _, p in poses} == {"map"}
    maps = of_topic(messages, "/semmap/map")
    times = [t for t, _ in maps]
    assert len(maps) >= 10 and times == sorted(set(times)) and set(times) <= set(input_ns)
    assert all(np.diff(times[:-1]) >= 1e9)  # at most one map per second of input time
    assert times[-1] == input_ns[-1]  # the final map at the last frame
    node_counts = [sum(e.id.startswith("node/") for e in m.entities) for _, m in maps]
    assert node_counts == sorted(node_counts) and node_counts[0] < node_counts[-1]  # the map grows
    check_scene_update(maps[-1][1], want)
    places = of_topic(messages, "/semmap/place")
    assert places[-1][1] == {"environment": "run", "node": sm.maps_["run"].current_node_,
                             "category": int(sm.categories("run")[sm.maps_["run"].current_node_]), "name": None}
    assert [t for t, _ in places] == sorted(t for t, _ in places)

    bag = read_ros2_bag(tmp_path / "bag")
    arrays = of_topic(bag, "/semmap/markers")
    assert [t for t, _ in arrays] == times  # the same updates as the MCAP
    for t, array in arrays:
        assert {m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec for m in array.markers} == {t}
    check_marker_array(arrays[-1][1], want)
    assert [t for t, _ in of_topic(bag, "/semmap/pose")] == input_ns
    assert [json.loads(s.data) for _, s in of_topic(bag, "/semmap/place")] == [p for _, p in places]
    assert not list(tmp_path.glob(".semmap-partial-*"))
    # the saved model knows its recording's time: `semmap export` stamps the map with the last frame's time
    assert sm.recording("run") == {"frame": None, "first_ns": input_ns[0], "last_ns": input_ns[-1]}
    assert main(["export", str(out / "model.semmap"), "--mcap", str(tmp_path / "export.mcap"),
                 "--ros2-bag", str(tmp_path / "export_bag")]) == 0
    assert "stamped 2023-11-14T22:14:24.5Z (the last frame mapped)" in capsys.readouterr().out
    [(t, update)] = of_topic(read_mcap(tmp_path / "export.mcap"), "/semmap/map")
    [(t2, _)] = of_topic(read_ros2_bag(tmp_path / "export_bag"), "/semmap/markers")
    assert t == t2 == input_ns[-1]
    check_scene_update(update, want)


def test_export_writes_the_saved_map_with_its_names(tmp_path, capsys, cold_file):
    sm = SemanticMapper("A")
    sm.new_environment("first")
    src = ObjectVectorSource(cold_file)
    sm.observe_many(src.positions, src.objects)
    sm.new_environment("second")
    sm.observe_many(src.positions[:200] + 50.0, src.objects[:200])
    labelled(sm)
    model = tmp_path / "model.semmap"
    sm.save(model)
    for env in ("first", None):
        suffix = env or "current"
        code = main(["export", str(model), "--mcap", str(tmp_path / f"{suffix}.mcap"),
                     "--ros2-bag", str(tmp_path / f"{suffix}_bag"), "--stamp", "1700000000.25"]
                    + (["--environment", env] if env else []))
        stdout, stderr = capsys.readouterr()
        assert code == 0, stderr
        want = expected_map(sm, env or "second")
        assert set(want["names"]) <= {"kitchen", "corridor"} and want["names"]
        [(t, update)] = of_topic(read_mcap(tmp_path / f"{suffix}.mcap"), "/semmap/map")
        assert t == 1_700_000_000_250_000_000
        check_scene_update(update, want)
        [(t2, array)] = of_topic(read_ros2_bag(tmp_path / f"{suffix}_bag"), "/semmap/markers")
        assert t2 == t
        check_marker_array(array, want)
    # without --stamp the messages carry the model file's time
    main(["export", str(model), "--mcap", str(tmp_path / "mtime.mcap")])
    [(t, _)] = of_topic(read_mcap(tmp_path / "mtime.mcap"), "/semmap/map")
    assert t == ns(model.stat().st_mtime)


def test_a_recorder_fed_while_mapping_shows_the_names_given_half_way(tmp_path, cold_file):
    """A recorder fed while the mapper learns: names given half-way appear as texts;
    the final update equals the model's map."""
    src = ObjectVectorSource(cold_file)
    half = len(src) // 2
    stamps = 100.0 + 0.5 * np.arange(len(src))
    sm = SemanticMapper("A")
    sm.new_environment("lab")
    recorder = McapRecorder(tmp_path / "lab.mcap", interval=0.0)
    feed(sm, src.positions[:half], src.objects[:half], [recorder], stamps=stamps[:half])
    labelled(sm)
    feed(sm, src.positions[half:], src.objects[half:], [recorder], stamps=stamps[half:])
    recorder.close()
    maps = of_topic(read_mcap(tmp_path / "lab.mcap"), "/semmap/map")
    texts = [sorted(e.texts[0].text for e in m.entities if e.texts) for _, m in maps]
    assert texts[0] == [] and texts[-1] == expected_map(sm, "lab")["names"]
    check_scene_update(maps[-1][1], expected_map(sm, "lab"))
    poses = of_topic(read_mcap(tmp_path / "lab.mcap"), "/semmap/pose")
    # feed reports the last sample of every 32 with its stamp
    assert [t for t, _ in poses] == [ns(stamps[min(k + 32, n) - 1])
                                     for n, start in ((half, 0), (len(src), half))
                                     for k in range(start, n, 32)]


def test_existing_outputs_are_never_overwritten_and_bad_requests_change_nothing(tmp_path, capsys, cold_file):
    sm = SemanticMapper("A")
    sm.new_environment("lab")
    src = ObjectVectorSource(cold_file)
    sm.observe_many(src.positions[:100], src.objects[:100])
    target = tmp_path / "taken.mcap"
    target.write_bytes(b"someone's recording")
    with pytest.raises(InputError, match="exists already"):
        export_mcap(sm, target)
    assert target.read_bytes() == b"someone's recording"
    (tmp_path / "bag").mkdir()
    with pytest.raises(InputError, match="exists already"):
        export_ros2_bag(sm, tmp_path / "bag")
    with pytest.raises(InputError, match="unknown environment 'nope'"):
        export_mcap(sm, tmp_path / "new.mcap", environment="nope")
    with pytest.raises(InputError, match="does not exist"):
        export_mcap(sm, tmp_path / "no" / "such.mcap")
    with pytest.raises(InputError, match="time stamp -1.0"):
        export_ros2_bag(sm, tmp_path / "neg", stamp=-1.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "taken.mcap"]  # nothing half-made left
    # an output that cannot be made removes those made before it
    with pytest.raises(InputError):
        open_outputs(mcap=tmp_path / "a.mcap", ros2_bag=tmp_path / "bag")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "taken.mcap"]
    model = tmp_path / "m.semmap"
    sm.save(model)
    cases = [(["export", str(model)], "give --mcap FILE and/or --ros2-bag DIR"),
             (["export", str(tmp_path / "none.semmap"), "--mcap", "x.mcap"], "model file not found"),
             (["export", str(model), "--mcap", str(tmp_path / "e.mcap"), "--environment", "x"],
              "--environment 'x': not in"),
             (["map", "--vectors", str(cold_file), "--out", str(tmp_path / "o"), "--mcap-images"],
              "--mcap-images: goes with --mcap FILE"),
             (["map", "--vectors", str(cold_file), "--out", str(tmp_path / "o"), "--mcap", str(target),
               "--mcap-images"], "--mcap-images: this input has no images")]
    for argv, message in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("semmap: error: ") and message in err and err.count("\n") == 1, err
    assert main(["map", "--vectors", str(cold_file), "--out", str(tmp_path / "o"), "--mcap", str(target)]) == 2
    assert "taken.mcap exists already" in capsys.readouterr().err
    assert target.read_bytes() == b"someone's recording"
    assert not list(tmp_path.glob(".semmap-partial-*"))


def test_a_missing_extra_is_named_in_one_line(tmp_path, capsys, monkeypatch, cold_file):
    sm = SemanticMapper("A")
    sm.new_environment("lab")
    model = tmp_path / "m.semmap"
    sm.save(model)
    monkeypatch.setitem(sys.modules, "foxglove", None)  # as if foxglove-sdk were not installed
    with pytest.raises(InputError, match=r"pip install 'semmap\[foxglove\]'"):
        McapRecorder(tmp_path / "x.mcap")
    assert main(["export", str(model), "--mcap", str(tmp_path / "x.mcap")]) == 2
    assert capsys.readouterr().err == ("semmap: error: Foxglove output (MCAP and live) needs the foxglove-sdk "
                                       "package: pip install 'semmap[foxglove]'\n")
    monkeypatch.setitem(sys.modules, "rosbags.rosbag2", None)
    assert main(["export", str(model), "--ros2-bag", str(tmp_path / "b")]) == 2
    assert "pip install 'semmap[ros]'" in capsys.readouterr().err
    assert not (tmp_path / "x.mcap").exists() and not (tmp_path / "b").exists()


def test_importing_semmap_and_its_viewers_loads_no_viewer_package():
    code = ("import sys, semmap, semmap.views.viewers, semmap.views.viewers.mcap, semmap.views.viewers.ros2, "
            "semmap.views.viewers.foxglove_live, semmap.cli; "
            "print(sorted(m for m in ('foxglove', 'rosbags', 'mcap', 'PIL') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert out.stdout.strip() == "[]"


# --------------------------------------------------------------------------- any map


from hypothesis import given, settings, strategies as st  # noqa: E402

from semmap.views.viewers._foxglove import FoxgloveChannels  # noqa: E402
from semmap.views.viewers.ros2 import markers  # noqa: E402
from semmap.views.viewers.scene import scene_of  # noqa: E402


@st.composite
def walks(draw):
    """A robot walk (steps of up to 2 m) seeing 3 objects, and names for some clusters."""
    n = draw(st.integers(2, 60))
    steps = draw(st.lists(st.tuples(st.floats(-2, 2), st.floats(-2, 2)), min_size=n, max_size=n))
    seen = draw(st.lists(st.sampled_from([(0.9, 0, 0), (0, 0.8, 0), (0, 0, 0.7), (0, 0, 0)]), min_size=n,
                         max_size=n))
    names = draw(st.lists(st.sampled_from(["kitchen", "corridor", "lab", "attic"]), max_size=4))
    return np.cumsum(np.array(steps), axis=0), np.array(seen, dtype=float), names


@settings(max_examples=30, deadline=None)
@given(walks())
def test_the_foxglove_and_rviz_messages_of_any_map_equal_the_model(walk):
    positions, objects, names = walk
    sm = SemanticMapper("A")
    sm.new_environment("walk")
    sm.observe_many(positions, objects)
    if sm.model_.n_clusters_ == 0:
        return  # the robot never left its first place: no category to show yet
    ids = sm.model_.cluster_ids_.tolist()
    for k, text in enumerate(names):
        sm.label(ids[k % len(ids)], text)
    scene = scene_of(sm)
    update = SceneUpdate()
    update.ParseFromString(FoxgloveChannels().scene_update(scene, 12_500_000_000).encode())
    check_scene_update(update, expected_map(sm, "walk"))
    array = JAZZY.deserialize_cdr(JAZZY.serialize_cdr(markers(scene, 12_500_000_000, JAZZY),
                                                      "visualization_msgs/msg/MarkerArray"),
                                  "visualization_msgs/msg/MarkerArray")
    check_marker_array(array, expected_map(sm, "walk"))

"""A robot's own recordings, as a roboticist makes them: ``/camera/image_raw``, ``/odom``,
``/tf``, ``/tf_static``, ``/amcl_pose``, in ROS 1 bags and ROS 2 bags of sqlite3 and MCAP
storage, written here with rosbags. semmap must map them in the frame their poses are in
(or in ``map`` through the recording's ``map -> odom``), keep every stamp to the
nanosecond, refuse two clocks in one line, say what it read in the command line's words,
and keep the work done when it is interrupted. Every output is read back with ``mcap``
and ``rosbags``, not with semmap.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("foxglove")
rosbags = pytest.importorskip("rosbags")

from rosbags.interfaces import QosDurability, QosReliability  # noqa: E402
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import Reader as Ros2Reader  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402
from ruamel.yaml import YAML  # noqa: E402  (rosbags' own YAML reader)
from test_map_command import FAST, fast_weights, jpeg_bytes, one_torch_thread, room_image, room_of  # noqa: E402,F401
from test_viewers import of_topic, read_mcap, read_ros2_bag  # noqa: E402

from semmap import SemanticMapper  # noqa: E402
from semmap.cli import main  # noqa: E402
from semmap.io.sources import ObjectVectorSource, RosbagSource  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
ROS1 = get_typestore(Stores.ROS1_NOETIC)
ROS1.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
ROS2 = get_typestore(Stores.LATEST)
HUMBLE = get_typestore(Stores.ROS2_HUMBLE)
#: 2023-11-14T22:13:20.123456789Z: stamps whose last digits a float64 of the seconds would lose
START_NS = 1_700_000_000_123_456_789
STEP_NS = 100_000_003  # 10 Hz, and not a round number of nanoseconds
STORAGES = {"ros1": (1, None), "sqlite3": (2, StoragePlugin.SQLITE3), "mcap": (2, StoragePlugin.MCAP)}
ODOM, TF, IMAGE = "nav_msgs/msg/Odometry", "tf2_msgs/msg/TFMessage", "sensor_msgs/msg/Image"
COMPRESSED, POSE_COV = "sensor_msgs/msg/CompressedImage", "geometry_msgs/msg/PoseWithCovarianceStamped"


# --------------------------------------------------------------------------- a robot's recording


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


def rotate(yaw: float, x: float, y: float) -> tuple[float, float]:
    return math.cos(yaw) * x - math.sin(yaw) * y, math.sin(yaw) * x + math.cos(yaw) * y


class Robot:
    """The messages of one robot tour, with integer-nanosecond stamps."""

    def __init__(self, store, ros1: bool):
        self.store, self.T, self.ros1 = store, store.types, ros1

    def header(self, ns: int, frame: str):
        stamp = self.T["builtin_interfaces/msg/Time"](sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)
        if self.ros1:
            return self.T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def pose(self, x, y, yaw=0.0):
        T = self.T
        return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                                           orientation=T["geometry_msgs/msg/Quaternion"](*yaw_quaternion(yaw)))

    def odometry(self, ns, x, y, yaw=0.0, frame="odom"):
        T = self.T
        vector = T["geometry_msgs/msg/Vector3"]
        twist = T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=vector(x=0.0, y=0.0, z=0.0), angular=vector(x=0.0, y=0.0, z=0.0)),
            covariance=np.zeros(36))
        return T[ODOM](header=self.header(ns, frame), child_frame_id="base_link",
                       pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=self.pose(x, y, yaw), covariance=np.zeros(36)),
                       twist=twist)

    def amcl(self, ns, x, y, yaw=0.0):
        return self.T[POSE_COV](header=self.header(ns, "map"), pose=self.T["geometry_msgs/msg/PoseWithCovariance"](
            pose=self.pose(x, y, yaw), covariance=np.zeros(36)))

    def tf(self, ns, transforms):
        """``transforms``: (parent, child, x, y, yaw)."""
        T = self.T
        out = []
        for parent, child, x, y, yaw in transforms:
            out.append(T["geometry_msgs/msg/TransformStamped"](
                header=self.header(ns, parent), child_frame_id=child,
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
                    rotation=T["geometry_msgs/msg/Quaternion"](*yaw_quaternion(yaw)))))
        return T[TF](transforms=out)

    def image(self, ns, pixels, kind="rgb8"):
        if kind == "jpeg":
            return self.T[COMPRESSED](header=self.header(ns, "camera_link"), format="jpeg",
                                      data=np.frombuffer(jpeg_bytes(pixels), dtype=np.uint8).copy())
        height, width, _ = pixels.shape
        return self.T[IMAGE](header=self.header(ns, "camera_link"), height=height, width=width, encoding="rgb8",
                             is_bigendian=0, step=width * 3, data=pixels.reshape(-1).copy())


def drift(k: int) -> tuple[float, float, float]:
    """map -> odom at frame k: a localization's correction, slowly moving (x, y, yaw)."""
    return 1.0 + 0.01 * k, -0.5, 0.3


def tour_positions(n: int) -> np.ndarray:
    """Where the robot truly is (in map): 0.1 m a frame along x through the three rooms."""
    return np.column_stack([0.1 * np.arange(n), np.zeros(n)])


def write_recording(path: Path, storage: str, n: int = 81, *, odom: bool = True, map_frame: bool = False,
                    amcl: bool = False, kind: str = "rgb8", odom_stamps=None, image_stamps=None) -> Path:
    """A tour of ``n`` frames: camera, odometry (frame odom), /tf (odom -> base_link and, with
    ``map_frame``, a moving map -> odom), /tf_static (base_link -> camera_link). Without
    ``map_frame`` odom is where the robot truly is; with it, odom is the truth seen through
    the inverse of map -> odom (drift)."""
    ros, plugin = STORAGES[storage]
    store = ROS1 if ros == 1 else ROS2
    robot = Robot(store, ros == 1)
    truth = tour_positions(n)
    records = []
    for k in range(n):
        ns = START_NS + k * STEP_NS
        x, y = truth[k]
        if map_frame:  # odom = inverse(map -> odom) applied to the truth
            dx, dy, dyaw = drift(k)
            ox, oy = rotate(-dyaw, x - dx, y - dy)
            oyaw = -dyaw
        else:
            ox, oy, oyaw = x, y, 0.0
        stamp = ns if odom_stamps is None else odom_stamps[k]
        if odom:
            records.append(("/odom", ODOM, ns, robot.odometry(stamp, ox, oy, oyaw)))
        transforms = [("odom", "base_link", ox, oy, oyaw)]
        if map_frame:
            transforms.insert(0, ("map", "odom", *drift(k)))
        records.append(("/tf", TF, ns, robot.tf(stamp, transforms)))
        if amcl:
            records.append(("/amcl_pose", POSE_COV, ns, robot.amcl(ns, x, y)))
        image_ns = ns if image_stamps is None else image_stamps[k]
        pixels = room_image(room_of(x), k)
        records.append(("/camera/image_raw" if kind == "rgb8" else "/camera/image_raw/compressed",
                        IMAGE if kind == "rgb8" else COMPRESSED, ns, robot.image(image_ns, pixels, kind)))
    records.insert(0, ("/tf_static", TF, START_NS, robot.tf(START_NS, [("base_link", "camera_link", 0.2, 0.0, 0.0)])))
    writer = Writer1(path) if ros == 1 else Writer2(path, version=9, storage_plugin=plugin)
    connections = {}
    with writer:
        for topic, msgtype, ns, msg in records:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            data = store.serialize_ros1(msg, msgtype) if ros == 1 else store.serialize_cdr(msg, msgtype)
            writer.write(connections[topic], ns, data)
    return path


def bag_path(tmp_path: Path, storage: str, name: str = "tour") -> Path:
    return tmp_path / (f"{name}.bag" if storage == "ros1" else name)


def cli(capsys, *argv) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def mapped(tmp_path, capsys, fast_weights, bag, *extra, name="out"):  # noqa: F811
    out = tmp_path / name
    code, stdout, stderr = cli(capsys, "map", "--bag", bag, "--recognizer", FAST, "--weights", fast_weights,
                               "--out", out, "--mcap", tmp_path / f"{name}.mcap", "--mcap-images",
                               "--ros2-bag", tmp_path / f"{name}_markers", *extra)
    assert code == 0, stderr
    return out, stdout


def check_outputs(tmp_path, name, frame, positions, stamps):
    """The MCAP and the ROS 2 bag show the map and the robot in ``frame``, at ``positions``,
    stamped ``stamps`` (ns), exactly."""
    messages = read_mcap(tmp_path / f"{name}.mcap")
    poses = of_topic(messages, "/semmap/pose")
    assert [t for t, _ in poses] == stamps  # to the nanosecond
    assert all(p.timestamp.seconds * 10 ** 9 + p.timestamp.nanos == t for t, p in poses)
    assert {p.frame_id for _, p in poses} == {frame}
    np.testing.assert_allclose([(p.pose.position.x, p.pose.position.y) for _, p in poses], positions, atol=1e-9)
    [(_, last)] = of_topic(messages, "/semmap/map")[-1:]
    assert {e.frame_id for e in last.entities} == {frame}
    images = of_topic(messages, "/semmap/image")
    assert {i.frame_id for _, i in images} == {"camera_link"}  # the camera's own frame
    bag = read_ros2_bag(tmp_path / f"{name}_markers")
    assert [t for t, _ in of_topic(bag, "/semmap/pose")] == stamps
    assert {p.header.frame_id for _, p in of_topic(bag, "/semmap/pose")} == {frame}
    arrays = of_topic(bag, "/semmap/markers")
    assert {m.header.frame_id for m in arrays[-1][1].markers} == {frame}
    assert all(m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec == t for t, a in arrays for m in a.markers)
    return last, arrays[-1][1]


STAMPS = [START_NS + k * STEP_NS for k in range(81)]


# --------------------------------------------------------------------------- frames


@pytest.mark.parametrize("storage", list(STORAGES))
def test_an_odometry_recording_is_mapped_in_odom(tmp_path, capsys, fast_weights, storage):  # noqa: F811
    bag = write_recording(bag_path(tmp_path, storage), storage)
    out, stdout = mapped(tmp_path, capsys, fast_weights, bag)
    # what is read, from which topics, in which frame: said before anything is done
    assert (f"reading {bag}: images from /camera/image_raw (sensor_msgs/msg/Image), poses from /odom "
            "(nav_msgs/msg/Odometry, frame odom); mapped in frame odom") in stdout
    last, array = check_outputs(tmp_path, "out", "odom", tour_positions(81), STAMPS)
    sm = SemanticMapper.load(out / "model.semmap")
    assert sm.recording("tour") == {"frame": "odom", "first_ns": STAMPS[0], "last_ns": STAMPS[-1]}
    # the recognized vectors keep the stamps to the nanosecond, and mapping them gives the same stamps
    table = out / "recognized.csv"
    first = table.read_text().splitlines()[1].split(",")[0]
    assert first == "1700000000.123456789"
    assert ObjectVectorSource(table).stamps_ns == STAMPS
    # `semmap export` writes the map in the recording's frame, at its last frame's time
    code, stdout, err = cli(capsys, "export", out / "model.semmap", "--mcap", tmp_path / "export.mcap")
    assert code == 0, err
    [(t, update)] = of_topic(read_mcap(tmp_path / "export.mcap"), "/semmap/map")
    assert t == STAMPS[-1] and {e.frame_id for e in update.entities} == {"odom"}
    assert "frame odom, stamped 2023-11-14T22:13:28.123457029Z (the last frame mapped)" in stdout


@pytest.mark.parametrize("storage", ["ros1", "mcap"])
def test_a_recording_with_map_and_odom_is_mapped_in_map_through_the_transform(tmp_path, capsys, fast_weights,  # noqa: F811
                                                                                 storage):
    bag = write_recording(bag_path(tmp_path, storage), storage, map_frame=True)
    out, stdout = mapped(tmp_path, capsys, fast_weights, bag)
    assert "poses from /odom (nav_msgs/msg/Odometry, frame odom); mapped in frame map through map -> odom" in stdout
    # the robot where it truly was: the odometry carried through the moving map -> odom of each image's time
    truth = tour_positions(81)
    last, array = check_outputs(tmp_path, "out", "map", truth, STAMPS)
    sm = SemanticMapper.load(out / "model.semmap")
    assert sm.recording("tour")["frame"] == "map"
    assert sm.maps_["tour"].centers_[:, 0].max() > 7.0 and np.abs(sm.maps_["tour"].centers_[:, 1]).max() < 1e-6
    # --frame odom keeps the odometry's own coordinates (and says so)
    odom_out, stdout = mapped(tmp_path, capsys, fast_weights, bag, "--frame", "odom", name="odom")
    assert "mapped in frame odom" in stdout
    odom = np.array([rotate(-drift(k)[2], x - drift(k)[0], y - drift(k)[1]) for k, (x, y) in enumerate(truth)])
    check_outputs(tmp_path, "odom", "odom", odom, STAMPS)


@pytest.mark.parametrize("storage", ["ros1", "sqlite3"])
def test_a_recording_with_tf_only_gives_the_pose_of_base_link(tmp_path, capsys, fast_weights, storage):  # noqa: F811
    bag = write_recording(bag_path(tmp_path, storage), storage, odom=False, map_frame=True)
    out, stdout = mapped(tmp_path, capsys, fast_weights, bag)
    assert "positions of base_link from /tf, /tf_static; mapped in frame map" in stdout
    check_outputs(tmp_path, "out", "map", tour_positions(81), STAMPS)
    # the camera's frame (fixed on the robot, 0.2 m ahead) in odom
    source = RosbagSource(bag, base_frame="camera_link", frame="odom")
    frames = list(source)
    assert [f.stamp_ns for f in frames] == STAMPS
    want = [np.add(rotate(-drift(k)[2], x - drift(k)[0], y - drift(k)[1]), rotate(-drift(k)[2], 0.2, 0.0))
            for k, (x, y) in enumerate(tour_positions(81))]
    np.testing.assert_allclose([f.position for f in frames], want, atol=1e-9)
    # frames that are not in the recording: one line naming what is there
    for extra, message in ((["--base-frame", "base"], "frame 'base' is not in the recording's transforms; "
                                                       "frames: base_link, camera_link, map, odom"),
                           (["--frame", "world"], "no transform between 'world' and 'base_link'")):
        code, _, err = cli(capsys, "map", "--bag", bag, "--recognizer", FAST, "--weights", fast_weights,
                           "--out", tmp_path / "bad", *extra)
        assert code == 2 and err.startswith("semmap: error: ") and message in err and err.count("\n") == 1, err
        assert not (tmp_path / "bad").exists()


# --------------------------------------------------------------------------- clocks and stamps


def test_simulated_time_against_wall_clock_time_is_one_clear_error(tmp_path, capsys, fast_weights):  # noqa: F811
    """Odometry stamped from 0 (simulated time, its first message at exactly 0) and the
    camera in wall-clock time: nothing can be placed; one line says so with both
    ranges, nothing is written."""
    sim = [k * 100_000_000 for k in range(61)]  # 0 s, 0.1 s, ... 6 s
    bag = write_recording(tmp_path / "sim.bag", "ros1", n=61, odom_stamps=sim)
    out = tmp_path / "out"
    code, stdout, err = cli(capsys, "map", "--bag", bag, "--recognizer", FAST, "--weights", fast_weights,
                            "--out", out, "--mcap", tmp_path / "sim.mcap")
    assert code == 2
    [line] = err.splitlines()
    assert line == (f"semmap: error: {bag}: no image falls in the time of the poses: the images on "
                    "/camera/image_raw are stamped 2023-11-14T22:13:20.123456789Z (+0 s) to "
                    "2023-11-14T22:13:26.123456969Z (+6.00000018 s), the poses on /odom 0 s to 6 s; one clock "
                    "counts from 0 (simulated time) and the other is wall-clock time: record every node with the "
                    "same clock (use_sim_time)"), line
    assert not out.exists() and not (tmp_path / "sim.mcap").exists()  # no model, no table, no recording
    assert not list(tmp_path.glob(".semmap-partial-*"))


def test_stamps_in_messages_are_readable_and_a_pose_gap_says_its_length(tmp_path):
    stamps = [START_NS + k * STEP_NS for k in range(41)]
    gapped = [s if k < 20 else s + 2_600_000_000 for k, s in enumerate(stamps)]  # the odometry pauses 2.6 s
    bag = write_recording(tmp_path / "gap", "sqlite3", n=41, odom_stamps=gapped, image_stamps=stamps)
    source = RosbagSource(bag, pose_topic="/odom")
    frames = list(source)
    assert len(frames) == 20 and source.stats.skipped == {"pose gap longer than max_gap": 21}
    [first, *_] = source.stats.examples["pose gap longer than max_gap"]
    # every digit of the stamps, and the seconds since the recording's start
    assert first == ("/camera/image_raw[20]: time 2023-11-14T22:13:22.123456849Z (+2.00000006 s) falls in a gap "
                     "of 2.700000003 s between poses at 2023-11-14T22:13:22.023456846Z (+1.900000057 s) and "
                     "2023-11-14T22:13:24.723456849Z (+4.60000006 s) (max_gap=1 s)")


def test_summary_says_the_frames_kept_and_speaks_the_command_line(tmp_path, capsys, fast_weights):  # noqa: F811
    bag = write_recording(tmp_path / "tour", "mcap", n=31, amcl=True)
    args = ["map", "--bag", bag, "--recognizer", FAST, "--weights", fast_weights, "--out", tmp_path / "out"]
    code, _, err = cli(capsys, *args)
    assert code == 2 and "several pose topics, choose one with --pose-topic: /amcl_pose" in err, err
    assert "pose_topic" not in err
    code, stdout, err = cli(capsys, *args, "--pose-topic", "/amcl_pose", "--every", 0.5)
    assert code == 0, err
    assert "poses from /amcl_pose (geometry_msgs/msg/PoseWithCovarianceStamped, frame map); mapped in frame map" \
        in stdout
    assert "tour: 31 frames read (7 kept by --every 0.5), 0 skipped by the reader, 0 rejected;" in stdout
    assert ObjectVectorSource(tmp_path / "out" / "recognized.csv").stamps_ns == STAMPS[:31:5]
    # an existing --mcap is refused before anything is written: no table half-made either
    (tmp_path / "taken.mcap").write_bytes(b"someone's")
    code, _, err = cli(capsys, *args[:-1], tmp_path / "again", "--pose-topic", "/odom", "--mcap",
                       tmp_path / "taken.mcap")
    assert code == 2 and "taken.mcap exists already" in err
    assert not (tmp_path / "again" / "recognized.csv.part").exists()
    assert not (tmp_path / "again" / "recognized.csv").exists()


def test_a_second_tour_in_another_frame_is_refused(tmp_path, capsys, fast_weights):  # noqa: F811
    first = write_recording(tmp_path / "first.bag", "ros1", n=21)
    second = write_recording(tmp_path / "second.bag", "ros1", n=21, map_frame=True)
    model = tmp_path / "robot.semmap"
    base = ["map", "--recognizer", FAST, "--weights", fast_weights, "--model", model, "--environment", "floor"]
    code, _, err = cli(capsys, *base, "--bag", first, "--out", tmp_path / "a")
    assert code == 0, err
    saved = model.read_bytes()
    code, _, err = cli(capsys, *base, "--bag", second, "--out", tmp_path / "b")  # this one maps in map
    assert code == 2 and "environment 'floor' of" in err and "was mapped in frame 'odom'" in err
    assert model.read_bytes() == saved
    code, _, err = cli(capsys, *base, "--bag", second, "--frame", "odom", "--out", tmp_path / "b")
    assert code == 0, err


# --------------------------------------------------------------------------- what RViz needs


def test_the_markers_are_latched_and_a_humble_bag_is_written_for_humble(tmp_path, capsys, fast_weights):  # noqa: F811
    bag = write_recording(tmp_path / "tour", "sqlite3", n=41)
    out, _ = mapped(tmp_path, capsys, fast_weights, bag, "--ros2-distro", "humble")
    metadata = YAML(typ="safe").load((tmp_path / "out_markers" / "metadata.yaml").read_text())
    assert metadata["rosbag2_bagfile_information"]["version"] == 5  # as Humble's rosbag2 writes it
    with Ros2Reader(tmp_path / "out_markers") as reader:
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        messages = [(c.topic, HUMBLE.deserialize_cdr(raw, c.msgtype)) for c, _, raw in reader.messages()]
    for topic in ("/semmap/markers", "/semmap/place"):
        [profile] = qos[topic]
        assert profile.durability == QosDurability.TRANSIENT_LOCAL and profile.reliability == QosReliability.RELIABLE
        assert profile.depth == 1
    text = (tmp_path / "out_markers" / "metadata.yaml").read_text()
    assert "ros_distro" not in text and "type_description_hash" not in text
    arrays = [m for topic, m in messages if topic == "/semmap/markers"]
    sm = SemanticMapper.load(out / "model.semmap")
    assert len([m for m in arrays[-1].markers if m.ns == "nodes"]) == sm.maps_["tour"].n_nodes
    # the default bag is for Iron and later (version 8), its map latched too
    code, _, err = cli(capsys, "export", out / "model.semmap", "--ros2-bag", tmp_path / "jazzy")
    assert code == 0, err
    metadata = YAML(typ="safe").load((tmp_path / "jazzy" / "metadata.yaml").read_text())
    assert metadata["rosbag2_bagfile_information"]["version"] == 8
    with Ros2Reader(tmp_path / "jazzy") as reader:
        [marker_qos] = [c.ext.offered_qos_profiles for c in reader.connections if c.topic == "/semmap/markers"]
        assert marker_qos[0].durability == QosDurability.TRANSIENT_LOCAL


# --------------------------------------------------------------------------- Ctrl-C


def test_ctrl_c_while_mapping_a_bag_keeps_the_model_and_the_recognized_vectors(tmp_path, fast_weights):  # noqa: F811
    """An interrupted ``semmap map`` on a bag: the frames recognized and mapped until
    then are in the model and in recognized.csv, which maps again to the same model."""
    bag = write_recording(tmp_path / "long", "mcap", n=1500, kind="jpeg")
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONUNBUFFERED="1", OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "semmap.cli", "map", "--bag", str(bag), "--recognizer", FAST,
                             "--weights", str(fast_weights), "--batch-size", "8", "--out", str(out),
                             "--mcap", str(tmp_path / "long.mcap")],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    part = out / "recognized.csv.part"
    try:
        deadline = time.monotonic() + 300
        while not (part.exists() and part.read_text().count("\n") > 40):  # the header and 40 frames
            assert proc.poll() is None and time.monotonic() < deadline, "the mapping never got going"
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, stderr
    assert stderr.strip().endswith("semmap: interrupted") and "Traceback" not in stderr
    table = out / "recognized.csv"
    rows = ObjectVectorSource(table)
    assert 40 <= len(rows) < 1500 and not part.exists()
    assert f"wrote the recognized objects of {len(rows)} frames to {table}" in stdout
    assert f"(interrupted: it holds the {len(rows)} frames mapped until then)" in stdout
    sm = SemanticMapper.load(out / "model.semmap")
    assert sm.recording("long")["last_ns"] == rows.stamps_ns[-1] == START_NS + (len(rows) - 1) * STEP_NS
    # the MCAP is complete and holds the same frames
    assert [t for t, _ in of_topic(read_mcap(tmp_path / "long.mcap"), "/semmap/pose")] == rows.stamps_ns
    # minutes of network time kept: the table maps again to the very model
    again = SemanticMapper("A", object_names=list(rows.object_names))
    again.new_environment("long")
    again.observe_many(rows.positions, rows.objects)
    for key, value in sm.maps_["long"].get_state().items():
        assert value.tobytes() == again.maps_["long"].get_state()[key].tobytes(), key


def test_an_unset_stamp_takes_the_receive_time_and_the_summary_says_so(tmp_path, capsys, fast_weights):  # noqa: F811
    stamps = list(STAMPS[:21])
    stamps[0] = 0  # the driver's first odometry has no stamp: it is not simulated time
    bag = write_recording(tmp_path / "zero.bag", "ros1", n=21, odom_stamps=stamps)
    source = RosbagSource(bag)
    frames = list(source)
    assert len(frames) == 21 and source.stats.unstamped == {"/odom": 1, "/tf": 1}  # /tf is stamped as /odom
    code, stdout, err = cli(capsys, "map", "--bag", bag, "--recognizer", FAST, "--weights", fast_weights,
                            "--out", tmp_path / "out")
    assert code == 0, err
    assert "unset (zero) header stamps took the bag's receive time: 1 on /odom, 1 on /tf" in stdout

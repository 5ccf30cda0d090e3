"""Tests of semmap.io.sources: image folders with pose tables, ROS 1/2 bags, object-vector files.

Every bag is written here with rosbags' own writers, so the tests need no ROS and no
downloaded data. Images are tiny (32x32) so the whole module runs in a few seconds.
"""
from __future__ import annotations

import io
import logging
from pathlib import Path

import numpy as np
import pytest

from semmap.exceptions import InputError
from semmap.io.sources import (
    Frame,
    ImageFolderSource,
    ObjectVectorSource,
    PoseTrack,
    RosbagSource,
    open_source,
    read_pose_table,
)

Image = pytest.importorskip("PIL.Image")

SIZE = 32


def pattern(index: int, size: int = SIZE) -> np.ndarray:
    """A distinct RGB image per index: channels differ, so channel swaps are caught."""
    yy, xx = np.mgrid[0:size, 0:size]
    red = (xx * 7 + index * 13) % 256
    green = (yy * 5 + index * 29) % 256
    blue = ((xx + yy) * 3 + index * 53) % 256
    return np.stack([red, green, blue], axis=-1).astype(np.uint8)


def png_bytes(pixels: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="PNG")
    return buffer.getvalue()


# --------------------------------------------------------------------------- bag writing

rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

ROS1 = get_typestore(Stores.ROS1_NOETIC)
ROS2 = get_typestore(Stores.LATEST)
BASE_TIME = 1_000.0  # seconds; stamps are BASE_TIME + t


class Messages:
    """Build ROS messages with one typestore (ROS 1 and ROS 2 headers differ)."""

    def __init__(self, typestore):
        self.ts = typestore
        self.T = typestore.types

    def header(self, t: float | None):
        seconds = 0.0 if t is None else BASE_TIME + t
        sec = int(np.floor(seconds))
        nanosec = int(round((seconds - sec) * 1e9))
        stamp = self.T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
        Header = self.T["std_msgs/msg/Header"]
        if "seq" in Header.__dataclass_fields__:
            return Header(seq=0, stamp=stamp, frame_id="map")
        return Header(stamp=stamp, frame_id="map")

    def _pose(self, x, y):
        T = self.T
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )

    def _with_covariance(self, x, y):
        return self.T["geometry_msgs/msg/PoseWithCovariance"](pose=self._pose(x, y), covariance=np.zeros(36))

    def odometry(self, t, x, y):
        T = self.T
        vector = T["geometry_msgs/msg/Vector3"]
        twist = T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=vector(x=0.0, y=0.0, z=0.0),
                                               angular=vector(x=0.0, y=0.0, z=0.0)),
            covariance=np.zeros(36),
        )
        return T["nav_msgs/msg/Odometry"](header=self.header(t), child_frame_id="base",
                                          pose=self._with_covariance(x, y), twist=twist)

    def pose_stamped(self, t, x, y):
        return self.T["geometry_msgs/msg/PoseStamped"](header=self.header(t), pose=self._pose(x, y))

    def pose_with_covariance(self, t, x, y):
        return self.T["geometry_msgs/msg/PoseWithCovarianceStamped"](
            header=self.header(t), pose=self._with_covariance(x, y))

    def raw_image(self, t, rgb: np.ndarray, encoding: str = "rgb8", padding: int = 0):
        layouts = {
            "rgb8": lambda p: p,
            "bgr8": lambda p: p[:, :, ::-1],
            "rgba8": lambda p: np.concatenate([p, np.full(p.shape[:2] + (1,), 255, np.uint8)], axis=2),
            "bgra8": lambda p: np.concatenate([p[:, :, ::-1], np.full(p.shape[:2] + (1,), 255, np.uint8)], axis=2),
            "mono8": lambda p: p[:, :, :1],
            "16UC1": lambda p: np.repeat(p[:, :, :1], 2, axis=2),
        }
        pixels = np.ascontiguousarray(layouts[encoding](rgb))
        height, width, channels = pixels.shape
        rows = pixels.reshape(height, width * channels)
        if padding:
            rows = np.concatenate([rows, np.zeros((height, padding), np.uint8)], axis=1)
        return self.T["sensor_msgs/msg/Image"](
            header=self.header(t), height=height, width=width, encoding=encoding,
            is_bigendian=0, step=width * channels + padding, data=rows.reshape(-1).copy())

    def compressed_image(self, t, data: bytes, fmt: str = "png"):
        return self.T["sensor_msgs/msg/CompressedImage"](
            header=self.header(t), format=fmt, data=np.frombuffer(data, dtype=np.uint8).copy())


def write_bag(path: Path, ros: int, records, storage=StoragePlugin.SQLITE3) -> Path:
    """Write ``records``: (topic, msgtype, receive time t, message or raw bytes).

    ROS 1 when ``ros == 1`` (``path`` should end in .bag), else a ROS 2 bag directory.
    """
    typestore = ROS1 if ros == 1 else ROS2
    writer = Writer1(path) if ros == 1 else Writer2(path, version=9, storage_plugin=storage)
    connections = {}
    with writer:
        for topic, msgtype, t, msg in records:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=typestore)
            if isinstance(msg, bytes):
                data = msg
            elif ros == 1:
                data = typestore.serialize_ros1(msg, msgtype)
            else:
                data = typestore.serialize_cdr(msg, msgtype)
            writer.write(connections[topic], int(round((BASE_TIME + t) * 1e9)), data)
    return path


ODOM = "nav_msgs/msg/Odometry"
POSE = "geometry_msgs/msg/PoseStamped"
POSE_COV = "geometry_msgs/msg/PoseWithCovarianceStamped"
RAW = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"

POSE_TIMES = np.round(np.arange(0.0, 1.01, 0.1), 10)  # 11 poses from t=0 to 1 s
IMAGE_TIMES = [-0.05, 0.05, 0.25, 0.5, 0.72, 0.95, 1.2]  # first and last outside


def trajectory(t: float) -> tuple[float, float]:
    return 2.0 * t, 1.0 - t  # linear, so interpolation is exact


def recording(make: Messages, pose_kind: str = "odometry", image_kind: str = "raw"):
    records = []
    pose_type = {"odometry": ODOM, "pose": POSE, "pose_cov": POSE_COV}[pose_kind]
    build_pose = {"odometry": make.odometry, "pose": make.pose_stamped,
                  "pose_cov": make.pose_with_covariance}[pose_kind]
    for t in POSE_TIMES:
        records.append(("/odom", pose_type, t, build_pose(t, *trajectory(t))))
    for i, t in enumerate(IMAGE_TIMES):
        if image_kind == "raw":
            records.append(("/camera/image", RAW, t, make.raw_image(t, pattern(i))))
        else:
            records.append(("/camera/image/compressed", COMPRESSED, t,
                            make.compressed_image(t, png_bytes(pattern(i)))))
    records.sort(key=lambda r: r[2])
    return records


def check_frames(frames: list[Frame], source) -> None:
    inside = [(i, t) for i, t in enumerate(IMAGE_TIMES) if 0.0 <= t <= 1.0]
    assert len(frames) == len(inside)
    for frame, (i, t) in zip(frames, inside):
        assert frame.timestamp == pytest.approx(BASE_TIME + t, abs=1e-6)
        np.testing.assert_allclose(frame.position, trajectory(t), atol=1e-6)
        assert frame.image.dtype == np.uint8 and frame.image.shape == (SIZE, SIZE, 3)
        np.testing.assert_array_equal(frame.image, pattern(i))
        assert frame.objects is None
    assert source.stats.yielded == len(inside)
    assert source.stats.skipped == {"image outside pose time range": 2}
    assert len(source) == len(IMAGE_TIMES)


# --------------------------------------------------------------------------- bags: end to end


def test_ros1_bag_odometry_and_raw_images(tmp_path):
    path = write_bag(tmp_path / "run.bag", 1, recording(Messages(ROS1)))
    source = open_source(bag=path)
    assert isinstance(source, RosbagSource) and source.kind == "images"
    assert (source.image_topic, source.pose_topic) == ("/camera/image", "/odom")
    check_frames(list(source), source)


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP], ids=["sqlite3", "mcap"])
def test_ros2_bag_pose_stamped_and_compressed_images(tmp_path, storage):
    path = write_bag(tmp_path / "run", 2, recording(Messages(ROS2), "pose", "compressed"), storage)
    source = open_source(bag=path)
    assert (source.image_topic, source.pose_topic) == ("/camera/image/compressed", "/odom")
    check_frames(list(source), source)
    # A second pass gives the same frames and fresh counts.
    again = list(source)
    assert len(again) == source.stats.yielded == 5


def test_ros1_compressed_images_and_ros2_raw_images(tmp_path):
    bag1 = write_bag(tmp_path / "a.bag", 1, recording(Messages(ROS1), "pose", "compressed"))
    bag2 = write_bag(tmp_path / "b", 2, recording(Messages(ROS2), "odometry", "raw"))
    for path in (bag1, bag2):
        source = RosbagSource(path)
        check_frames(list(source), source)


@pytest.mark.parametrize("ros", [1, 2])
def test_pose_with_covariance_stamped(tmp_path, ros):
    make = Messages(ROS1 if ros == 1 else ROS2)
    name = "run.bag" if ros == 1 else "run"
    source = RosbagSource(write_bag(tmp_path / name, ros, recording(make, "pose_cov")))
    check_frames(list(source), source)


@pytest.mark.parametrize("ros", [1, 2])
def test_raw_image_encodings(tmp_path, ros):
    make = Messages(ROS1 if ros == 1 else ROS2)
    records = [("/odom", ODOM, t, make.odometry(t, *trajectory(t))) for t in POSE_TIMES]
    encodings = ["rgb8", "bgr8", "mono8", "rgba8", "bgra8"]
    for k, encoding in enumerate(encodings):
        records.append((f"/cam/{encoding}", RAW, 0.5, make.raw_image(0.5, pattern(k), encoding)))
    records.append(("/cam/padded", RAW, 0.5, make.raw_image(0.5, pattern(9), "bgr8", padding=4)))
    path = write_bag(tmp_path / ("enc.bag" if ros == 1 else "enc"), ros, records)
    for k, encoding in enumerate(encodings):
        [frame] = list(RosbagSource(path, image_topic=f"/cam/{encoding}"))
        expected = pattern(k)
        if encoding == "mono8":
            expected = np.repeat(expected[:, :, :1], 3, axis=2)
        np.testing.assert_array_equal(frame.image, expected, err_msg=encoding)
    [frame] = list(RosbagSource(path, image_topic="/cam/padded", pose_topic="/odom"))
    np.testing.assert_array_equal(frame.image, pattern(9))


def blocky(index: int) -> np.ndarray:
    """A pattern whose colour is constant on each 2x2 block: lossless under the chroma
    subsampling of YUV 4:2:2 / 4:2:0 and the 2x2 cells of a Bayer mosaic."""
    small = pattern(index, SIZE // 2)
    return np.repeat(np.repeat(small, 2, axis=0), 2, axis=1)


def yuv(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """BT.601 full range, the inverse of what cameras' YUV is decoded with."""
    r, g, b = (rgb[..., i].astype(np.float64) for i in range(3))
    y = 0.299 * r + 0.587 * g + 0.114 * b
    u = -0.168736 * r - 0.331264 * g + 0.5 * b + 128
    v = 0.5 * r - 0.418688 * g - 0.081312 * b + 128
    return tuple(np.clip(np.rint(c), 0, 255).astype(np.uint8) for c in (y, u, v))


def camera_image(make: Messages, t: float, rgb: np.ndarray, encoding: str):
    """``rgb`` as a camera publishes it in ``encoding`` (data laid out here, not by semmap)."""
    height, width, _ = rgb.shape
    y, u, v = yuv(rgb)
    big = False
    if encoding in ("yuv422", "yuv422_yuy2"):
        pairs = np.stack([y[:, 0::2], u[:, 0::2], y[:, 1::2], v[:, 0::2]], axis=-1)  # Y0 U Y1 V
        if encoding == "yuv422":
            pairs = pairs[..., [1, 0, 3, 2]]  # U Y0 V Y1 (UYVY)
        data, step = pairs.reshape(height, -1), 2 * width
    elif encoding == "nv21":
        chroma = np.stack([v[0::2, 0::2], u[0::2, 0::2]], axis=-1).reshape(height // 2, width)
        data, step = np.concatenate([y, chroma]), width
    elif encoding in ("mono16", "rgb16"):
        values = (rgb[..., :1] if encoding == "mono16" else rgb).astype(np.uint16) * 257  # full 16-bit range
        big = encoding == "rgb16"
        data = values.astype(">u2" if big else "<u2").view(np.uint8).reshape(height, -1)
        step = data.shape[1]
    elif encoding.startswith("bayer_"):
        pattern_ = encoding[len("bayer_"):-1]
        mosaic = np.empty((height, width), np.uint8)
        channel = {"r": 0, "g": 1, "b": 2}
        for k, (dy, dx) in enumerate([(0, 0), (0, 1), (1, 0), (1, 1)]):
            mosaic[dy::2, dx::2] = rgb[dy::2, dx::2, channel[pattern_[k]]]
        data, step = mosaic, width
    else:
        raise ValueError(encoding)
    return make.T["sensor_msgs/msg/Image"](
        header=make.header(t), height=height, width=width, encoding=encoding, is_bigendian=int(big), step=step,
        data=np.ascontiguousarray(data).reshape(-1).copy())


@pytest.mark.parametrize("ros", [1, 2])
def test_camera_encodings_yuv_bayer_and_16_bit(tmp_path, ros):
    make = Messages(ROS1 if ros == 1 else ROS2)
    records = [("/odom", ODOM, t, make.odometry(t, *trajectory(t))) for t in POSE_TIMES]
    encodings = ["yuv422", "yuv422_yuy2", "nv21", "mono16", "rgb16", "bayer_rggb8", "bayer_bggr8", "bayer_gbrg8",
                 "bayer_grbg8"]
    for k, encoding in enumerate(encodings):
        records.append((f"/cam/{encoding}", RAW, 0.5, camera_image(make, 0.5, blocky(k), encoding)))
    path = write_bag(tmp_path / ("enc.bag" if ros == 1 else "enc"), ros, records)
    for k, encoding in enumerate(encodings):
        [frame] = list(RosbagSource(path, image_topic=f"/cam/{encoding}"))
        expected = blocky(k)
        if encoding == "mono16":
            expected = np.repeat(expected[:, :, :1], 3, axis=2)
        assert frame.image.shape == expected.shape and frame.image.dtype == np.uint8
        # YUV rounds twice (to 8-bit YUV, back to 8-bit RGB); the others are exact
        tolerance = 3 if encoding.startswith(("yuv", "nv")) else 0
        np.testing.assert_allclose(frame.image.astype(int), expected.astype(int), atol=tolerance, err_msg=encoding)


def test_unsupported_encoding_is_an_error(tmp_path):
    make = Messages(ROS2)
    records = [("/odom", ODOM, t, make.odometry(t, *trajectory(t))) for t in POSE_TIMES]
    records.append(("/depth", RAW, 0.5, make.raw_image(0.5, pattern(0), "16UC1")))
    source = RosbagSource(write_bag(tmp_path / "depth", 2, records))
    with pytest.raises(InputError, match=r"/depth.*16UC1.*not supported"):
        list(source)


def test_zero_header_stamp_falls_back_to_bag_time(tmp_path):
    make = Messages(ROS1)
    records = [("/odom", ODOM, t, make.odometry(t, *trajectory(t))) for t in POSE_TIMES]
    image = make.raw_image(None, pattern(0))  # stamp 0: unset
    records.append(("/image", RAW, 0.3, image))
    [frame] = list(RosbagSource(write_bag(tmp_path / "s.bag", 1, records)))
    assert frame.timestamp == pytest.approx(BASE_TIME + 0.3, abs=1e-6)
    np.testing.assert_allclose(frame.position, trajectory(0.3), atol=1e-6)


def test_pose_gap_and_out_of_order_and_duplicate_poses(tmp_path):
    make = Messages(ROS2)
    times = [0.0, 0.2, 0.4, 3.0, 3.2]  # a 2.6 s gap
    records = [("/odom", ODOM, t, make.odometry(t, *trajectory(t))) for t in times]
    # Received late, out of order: sorted by header stamp when read.
    records.append(("/odom", ODOM, 3.5, make.odometry(0.1, *trajectory(0.1))))
    # Same stamp as an earlier pose, different position: the last one received wins.
    records.append(("/odom", ODOM, 3.6, make.odometry(3.2, 10.0, 10.0)))
    for i, t in enumerate([0.1, 0.3, 1.5, 3.1]):
        records.append(("/image", RAW, t, make.raw_image(t, pattern(i))))
    source = RosbagSource(write_bag(tmp_path / "gap", 2, records), max_gap=1.0)
    frames = list(source)
    assert [round(f.timestamp - BASE_TIME, 6) for f in frames] == [0.1, 0.3, 3.1]
    np.testing.assert_allclose(frames[0].position, trajectory(0.1), atol=1e-9)  # the late pose itself
    np.testing.assert_allclose(frames[2].position, (np.array(trajectory(3.0)) + [10.0, 10.0]) / 2, atol=1e-6)
    assert source.stats.skipped["pose gap longer than max_gap"] == 1
    assert source.stats.skipped["duplicate pose timestamp (last kept)"] == 1
    # A larger max_gap interpolates across it.
    frames = list(RosbagSource(tmp_path / "gap", max_gap=5.0))
    assert len(frames) == 4


def test_corrupt_messages_are_skipped_and_counted(tmp_path, caplog):
    make = Messages(ROS1)
    records = [("/odom", ODOM, t, make.odometry(t, *trajectory(t))) for t in POSE_TIMES]
    records.append(("/image", RAW, 0.1, make.raw_image(0.1, pattern(1))))
    records.append(("/image", RAW, 0.2, b"\x01\x02\x03"))  # not a message at all
    short = make.raw_image(0.3, pattern(3))
    short.data = short.data[:100]  # fewer bytes than height * step
    records.append(("/image", RAW, 0.3, short))
    records.append(("/image", RAW, 0.4, make.raw_image(0.4, pattern(4))))
    records.append(("/odom", ODOM, 0.45, b"\x00"))  # corrupt pose
    source = RosbagSource(write_bag(tmp_path / "bad.bag", 1, records))
    with caplog.at_level(logging.WARNING, logger="semmap.io.sources"):
        frames = list(source)
    assert [round(f.timestamp - BASE_TIME, 6) for f in frames] == [0.1, 0.4]
    assert source.stats.skipped == {"corrupt message": 1, "corrupt image data": 1, "corrupt pose message": 1}
    assert "/image[1]" in caplog.text and "/image[2]" in caplog.text
    assert "2 frames yielded, 3 skipped" in str(source.stats)


def test_undecodable_compressed_image_is_skipped(tmp_path):
    make = Messages(ROS2)
    records = [("/odom", POSE, t, make.pose_stamped(t, *trajectory(t))) for t in POSE_TIMES]
    records.append(("/image", COMPRESSED, 0.1, make.compressed_image(0.1, b"not a png")))
    records.append(("/image", COMPRESSED, 0.2, make.compressed_image(0.2, png_bytes(pattern(2)))))
    source = RosbagSource(write_bag(tmp_path / "c", 2, records))
    [frame] = list(source)
    np.testing.assert_array_equal(frame.image, pattern(2))
    assert source.stats.skipped == {"corrupt image data": 1}


# --------------------------------------------------------------------------- bags: broken inputs


def two_camera_bag(tmp_path: Path) -> Path:
    make = Messages(ROS1)
    records = [("/odom", ODOM, t, make.odometry(t, *trajectory(t))) for t in POSE_TIMES]
    records += [("/amcl_pose", POSE_COV, t, make.pose_with_covariance(t, 0.0, 0.0)) for t in POSE_TIMES]
    records.append(("/left/image", RAW, 0.5, make.raw_image(0.5, pattern(0))))
    records.append(("/right/image/compressed", COMPRESSED, 0.5, make.compressed_image(0.5, png_bytes(pattern(1)))))
    return write_bag(tmp_path / "two.bag", 1, records)


def test_ambiguous_topics_list_the_candidates(tmp_path):
    path = two_camera_bag(tmp_path)
    with pytest.raises(InputError, match=r"several image topics.*image_topic=.*/left/image.*/right/image/compressed"):
        open_source(bag=path, pose_topic="/odom")
    with pytest.raises(InputError, match=r"several pose topics.*pose_topic=.*/amcl_pose.*/odom"):
        open_source(bag=path, image_topic="/left/image")
    [frame] = list(open_source(bag=path, image_topic="/right/image/compressed", pose_topic="/amcl_pose"))
    np.testing.assert_array_equal(frame.image, pattern(1))
    np.testing.assert_array_equal(frame.position, [0.0, 0.0])


def test_missing_or_wrong_topic(tmp_path):
    path = two_camera_bag(tmp_path)
    with pytest.raises(InputError, match=r"image topic '/camera' is not in the bag; topics: /amcl_pose"):
        open_source(bag=path, image_topic="/camera", pose_topic="/odom")
    with pytest.raises(InputError, match=r"topic '/odom' has type nav_msgs/msg/Odometry, not a image type"):
        open_source(bag=path, image_topic="/odom", pose_topic="/odom")
    make = Messages(ROS1)
    no_poses = write_bag(tmp_path / "np.bag", 1, [("/image", RAW, 0.5, make.raw_image(0.5, pattern(0)))])
    with pytest.raises(InputError, match=r"no pose topic.*topics: /image \(sensor_msgs/msg/Image\)"):
        open_source(bag=no_poses)


def test_missing_bag(tmp_path):
    with pytest.raises(InputError, match="bag file not found"):
        open_source(bag=tmp_path / "nothing.bag")


def truncate(path: Path, keep: float) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


@pytest.mark.parametrize("keep", [0.5, 0.97, 0.02])
def test_truncated_ros1_bag(tmp_path, keep):
    path = write_bag(tmp_path / "run.bag", 1, recording(Messages(ROS1)))
    truncate(path, keep)
    with pytest.raises(InputError, match=r"run\.bag: cannot read bag"):
        list(open_source(bag=path))


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP], ids=["sqlite3", "mcap"])
def test_truncated_ros2_bag(tmp_path, storage):
    path = write_bag(tmp_path / "run", 2, recording(Messages(ROS2)), storage)
    [data_file] = [p for p in path.iterdir() if p.suffix in (".db3", ".mcap")]
    truncate(data_file, 0.5)
    with pytest.raises(InputError, match=r"run: cannot read bag"):
        list(open_source(bag=path))


def test_garbage_bag(tmp_path):
    path = tmp_path / "junk.bag"
    path.write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)) * 4)
    with pytest.raises(InputError, match=r"junk\.bag: cannot read bag"):
        open_source(bag=path)


# --------------------------------------------------------------------------- image folders


def write_images(folder: Path, names, corrupt=()) -> None:
    folder.mkdir(exist_ok=True)
    for i, name in enumerate(names):
        if name in corrupt:
            (folder / name).write_bytes(b"\x89PNG\r\n\x1a\n this is not an image")
        else:
            Image.fromarray(pattern(i)).save(folder / name)


def write_csv(path: Path, text: str) -> Path:
    path.write_text(text.strip() + "\n")
    return path


def test_folder_paired_by_file_name(tmp_path):
    folder = tmp_path / "images"
    write_images(folder, ["a.png", "b.png", "c.jpg"])
    (folder / "notes.txt").write_text("not an image: ignored")
    poses = write_csv(tmp_path / "poses.csv", """
        filename, x, y, timestamp, comment
        c.jpg, 3, 30, 30.0, third
        a.png, 1, 10, 10.0, first
        b, 2, 20, 20.0, the extension may be omitted
    """.replace("        ", ""))
    source = open_source(images=folder, poses=poses)
    assert isinstance(source, ImageFolderSource) and source.pair_by == "file"
    assert len(source) == 3
    frames = list(source)
    assert [f.origin for f in frames] == ["a.png", "b.png", "c.jpg"]  # sorted by timestamp
    assert [f.timestamp for f in frames] == [10.0, 20.0, 30.0]
    np.testing.assert_array_equal(frames[1].position, [2, 20])
    np.testing.assert_array_equal(frames[0].image, pattern(0))
    assert frames[2].image.shape == (SIZE, SIZE, 3)  # JPEG: lossy, shape only
    assert str(source.stats) == "3 frames yielded, none skipped"


def test_folder_paired_by_timestamp_interpolates(tmp_path):
    folder = tmp_path / "images"
    names = ["t100.25_x0_y0.png", "100.5.png", "101.png"]  # COLD style, plain, integer
    write_images(folder, names)
    write_csv(folder / "poses.csv", "timestamp,x,y\n101.0,4,4\n100.0,0,0\n100.5,2,0\n")  # out of order
    source = open_source(images=folder)  # poses.csv found in the folder
    assert source.pair_by == "timestamp"
    frames = list(source)
    assert [f.timestamp for f in frames] == [100.25, 100.5, 101.0]
    np.testing.assert_allclose([f.position for f in frames], [[1, 0], [2, 0], [4, 4]])
    np.testing.assert_array_equal(frames[0].image, pattern(0))


def test_folder_paired_in_sorted_order(tmp_path):
    folder = tmp_path / "images"
    write_images(folder, ["img2.png", "img10.png", "img1.png"])  # natural order: 1, 2, 10
    write_csv(tmp_path / "p.csv", "x,y\n0,0\n1,0\n2,0\n")
    frames = list(open_source(images=folder, poses=tmp_path / "p.csv"))
    assert [f.origin for f in frames] == ["img1.png", "img2.png", "img10.png"]
    assert [f.timestamp for f in frames] == [0.0, 1.0, 2.0]
    np.testing.assert_array_equal(frames[2].position, [2, 0])
    np.testing.assert_array_equal(frames[2].image, pattern(1))  # img10.png was written second


def test_folder_order_pairing_needs_equal_counts(tmp_path):
    folder = tmp_path / "images"
    write_images(folder, ["frame_1.png", "frame_2.png"])
    write_csv(tmp_path / "p.csv", "timestamp,x,y\n1,0,0\n")
    with pytest.raises(InputError, match=r"one pose per image: 2 images.*1 rows in p\.csv"):
        open_source(images=folder, poses=tmp_path / "p.csv")


def test_unreadable_image_is_skipped_and_counted(tmp_path, caplog):
    folder = tmp_path / "images"
    write_images(folder, ["1.png", "2.png", "3.png"], corrupt={"2.png"})
    write_csv(folder / "poses.csv", "timestamp,x,y\n1,0,0\n2,1,0\n3,2,0\n")
    source = ImageFolderSource(folder)
    with caplog.at_level(logging.WARNING, logger="semmap.io.sources"):
        frames = list(source)
    assert [f.origin for f in frames] == ["1.png", "3.png"]
    assert source.stats.skipped == {"unreadable image": 1}
    assert source.stats.examples["unreadable image"][0].startswith(str(folder / "2.png"))
    assert "2.png" in caplog.text
    assert str(source.stats) == "2 frames yielded, 1 skipped (1 unreadable image)"


def test_image_without_a_pose(tmp_path):
    folder = tmp_path / "images"
    write_images(folder, ["a.png", "b.png", "extra.png"])
    write_csv(tmp_path / "p.csv", "file,x,y\na.png,0,0\nb.png,1,1\n")
    with pytest.raises(InputError, match=r"1 image\(s\) in .*images without a pose in p\.csv: extra\.png"):
        open_source(images=folder, poses=tmp_path / "p.csv")
    write_csv(tmp_path / "q.csv", "file,x,y\na.png,0,0\nb.png,1,1\nextra.png,2,2\ngone.png,3,3\n")
    with pytest.raises(InputError, match=r"q\.csv, line 5: image 'gone\.png' is not in"):
        open_source(images=folder, poses=tmp_path / "q.csv")


def test_image_outside_pose_time_range(tmp_path):
    folder = tmp_path / "images"
    write_images(folder, ["1.0.png", "5.0.png"])
    write_csv(tmp_path / "p.csv", "timestamp,x,y\n0.5,0,0\n1.5,1,1\n")
    with pytest.raises(InputError, match=r"5\.0\.png: image without a pose in p\.csv: time 5 is outside"):
        open_source(images=folder, poses=tmp_path / "p.csv")


def test_pose_table_gaps(tmp_path):
    folder = tmp_path / "images"
    write_images(folder, ["0.5.png", "12.png"])
    write_csv(tmp_path / "p.csv", "timestamp,x,y\n0,0,0\n1,1,0\n10,10,0\n13,13,0\n")
    # 12 lies between poses 3 s apart: beyond the default max_gap of 1.
    with pytest.raises(InputError, match=r"12\.png: image without a pose.*gap of 3 between poses at 10 and 13 \(max_gap=1\)"):
        open_source(images=folder, poses=tmp_path / "p.csv")
    frames = list(open_source(images=folder, poses=tmp_path / "p.csv", max_gap=3.0))
    np.testing.assert_allclose([f.position for f in frames], [[0.5, 0], [12, 0]])


def test_duplicate_timestamps(tmp_path):
    folder = tmp_path / "images"
    write_images(folder, ["1.5.png"])
    # An exact repeated row is merged.
    write_csv(tmp_path / "same.csv", "timestamp,x,y\n1,0,0\n2,2,0\n1,0,0\n")
    [frame] = list(open_source(images=folder, poses=tmp_path / "same.csv"))
    np.testing.assert_allclose(frame.position, [1, 0])
    # The same time with two positions is an error naming both rows.
    write_csv(tmp_path / "clash.csv", "timestamp,x,y\n1,0,0\n2,2,0\n1,5,0\n")
    with pytest.raises(InputError, match=r"duplicate timestamp 1 with different positions: "
                                         r"clash\.csv, line 2 gives \(0\.0, 0\.0\), clash\.csv, line 4 gives \(5\.0, 0\.0\)"):
        open_source(images=folder, poses=tmp_path / "clash.csv")
    # Two images with the same time.
    write_images(folder, ["1.5.png", "1.50.png"])
    with pytest.raises(InputError, match=r"1\.5\.png and 1\.50\.png have the same timestamp 1\.5"):
        open_source(images=folder, poses=tmp_path / "same.csv")
    # A file listed twice with different poses.
    write_csv(tmp_path / "twice.csv", "file,x,y\n1.5.png,0,0\n1.50.png,1,1\n1.5.png,9,9\n")
    with pytest.raises(InputError, match=r"twice\.csv, line 4: image '1\.5\.png' already has a different pose"):
        open_source(images=folder, poses=tmp_path / "twice.csv")


@pytest.mark.parametrize("text, message", [
    ("timestamp,x\n1,0\n", r"missing column\(s\) \['y'\]"),
    ("timestamp,x,y\n1,0,zero\n", r"p\.csv, line 2: column 'y' is not a number: 'zero'"),
    ("timestamp,x,y\n1,0,0\n2,,0\n", r"p\.csv, line 3: column 'x' is empty"),
    ("timestamp,x,y\n1,0,0\nnan,1,1\n", r"p\.csv, line 3: column 'timestamp' is not finite"),
    ("timestamp,x,y\n1,0,0,7\n", r"p\.csv, line 2: 4 fields, header has 3"),
    ("timestamp,x,y\n", r"p\.csv: no pose rows"),
    ("", r"p\.csv: empty file"),
])
def test_bad_pose_tables(tmp_path, text, message):
    path = tmp_path / "p.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        read_pose_table(path)


def test_folder_errors(tmp_path):
    with pytest.raises(InputError, match="image folder not found"):
        open_source(images=tmp_path / "none")
    (tmp_path / "empty").mkdir()
    write_csv(tmp_path / "empty" / "poses.csv", "x,y\n0,0\n")
    with pytest.raises(InputError, match="no image files"):
        open_source(images=tmp_path / "empty")
    write_images(tmp_path / "some", ["a.png"])
    with pytest.raises(InputError, match="no pose table given and no poses.csv"):
        open_source(images=tmp_path / "some")


# --------------------------------------------------------------------------- object vectors

ARFF = """\
@relation tiny_semCTG
@attribute x real 
@attribute y real 
@attribute window_shade real 
@attribute bookcase real 
@attribute toaster real 
@attribute category {0,1,2}
@data
0.0,0.0,0.0,0.5,0.0,0
0.1,0.0,0.25,0.0,1.0,0
0.2,0.1,0.0,0.0,0.0,2
"""


def test_arff_object_vectors(tmp_path):
    path = tmp_path / "path.arff"
    path.write_text(ARFF)
    source = open_source(vectors=path)
    assert isinstance(source, ObjectVectorSource) and source.kind == "objects"
    assert source.object_names == ("window_shade", "bookcase", "toaster")
    frames = list(source)
    assert len(source) == len(frames) == 3
    assert [f.category for f in frames] == [0, 0, 2]
    assert [f.timestamp for f in frames] == [0.0, 1.0, 2.0]
    np.testing.assert_array_equal(frames[1].position, [0.1, 0.0])
    np.testing.assert_array_equal(frames[1].objects, [0.25, 0.0, 1.0])
    assert frames[0].image is None


def test_arff_missing_value(tmp_path):
    path = tmp_path / "bad.arff"
    path.write_text(ARFF.replace("0.1,0.0,0.25", "0.1,0.0,?"))
    with pytest.raises(InputError, match=r"bad\.arff, data row 2: column 'window_shade' is missing"):
        ObjectVectorSource(path)
    path.write_text(ARFF.replace("0.1,0.0,0.25", "0.1,0.0,high"))
    with pytest.raises(InputError, match=r"bad\.arff: not a readable ARFF file \(could not convert string to float: 'high'\)"):
        ObjectVectorSource(path)
    path.write_text("garbage\n")
    with pytest.raises(InputError, match=r"bad\.arff: not a readable ARFF file"):
        ObjectVectorSource(path)


def test_csv_object_vectors(tmp_path):
    path = write_csv(tmp_path / "v.csv", """
timestamp,x,y,desk,stove,category
0.5,1,2,0.1,0.9,kitchen
1.5,2,2,0.8,0.0,office
""")
    frames = list(ObjectVectorSource(path))
    assert [f.category for f in frames] == ["kitchen", "office"]
    assert [f.timestamp for f in frames] == [0.5, 1.5]
    np.testing.assert_array_equal(frames[0].objects, [0.1, 0.9])
    assert frames[1].origin == "v.csv, line 3"


@pytest.mark.parametrize("text, message", [
    ("x,desk\n1,0.5\n", r"missing column\(s\) \['y'\]"),
    ("x,y,category\n1,2,a\n", r"no object columns"),
    ("x,y,desk\n1,2,1.5\n", r"v\.csv, line 2: column 'desk' value 1\.5 is outside \[0, 1\]"),
    ("x,y,desk\n1,2,0.5\n1,2,high\n", r"v\.csv, line 3: column 'desk' is not a number: 'high'"),
    ("x,y,desk\n", r"v\.csv: no rows"),
])
def test_bad_vector_csv(tmp_path, text, message):
    path = tmp_path / "v.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        ObjectVectorSource(path)


def test_cold_semctg_path_file(cold_dir):
    path = cold_dir / "paths" / "path_cold_freiburg_1_cloudy_1_20_semCTG.arff"
    source = ObjectVectorSource(path)
    assert source.object_names[0] == "window_shade" and source.object_names[-1] == "toaster"
    assert len(source.object_names) == 18
    first = next(iter(source))
    np.testing.assert_allclose(first.position, [0.200554, 0.000158])
    assert first.category == 0


# --------------------------------------------------------------------------- open_source and helpers


def test_open_source_argument_errors(tmp_path):
    with pytest.raises(InputError, match="no input"):
        open_source()
    with pytest.raises(InputError, match="only one input, got bag and vectors"):
        open_source(bag="a.bag", vectors="v.csv")
    with pytest.raises(InputError, match="image_topic and pose_topic apply to bag files only"):
        open_source(images=tmp_path, image_topic="/camera")
    with pytest.raises(InputError, match="pose table goes with an image folder"):
        open_source(vectors="v.csv", poses="p.csv")


def test_pose_track():
    track, conflicts = PoseTrack.from_samples([2.0, 0.0, 1.0, 1.0], [[2, 2], [0, 0], [1, 1], [1, 1]])
    assert conflicts == 0 and len(track) == 3
    np.testing.assert_allclose(track.at(1.5), [1.5, 1.5])
    np.testing.assert_allclose(track.at(0.0), [0, 0])
    with pytest.raises(InputError, match="max_gap must be positive"):
        PoseTrack([0.0], [[0, 0]], max_gap=0)
    with pytest.raises(InputError, match="strictly increasing"):
        PoseTrack([1.0, 0.0], [[0, 0], [1, 1]])


def test_many_skips_are_logged_once_each_then_summarised(tmp_path, caplog):
    folder = tmp_path / "images"
    names = [f"{i}.png" for i in range(8)]
    write_images(folder, names, corrupt=set(names[1:]))
    write_csv(folder / "poses.csv", "timestamp,x,y\n" + "".join(f"{i},{i},0\n" for i in range(8)))
    source = ImageFolderSource(folder)
    with caplog.at_level(logging.WARNING, logger="semmap.io.sources"):
        frames = list(source)
    assert len(frames) == 1 and source.stats.skipped == {"unreadable image": 7}
    assert len(source.stats.examples["unreadable image"]) == 5
    messages = [r.getMessage() for r in caplog.records]
    assert sum(m.startswith("skipped (unreadable image)") for m in messages) == 5
    assert messages[-1].endswith("1 frames yielded, 7 skipped (7 unreadable image)")

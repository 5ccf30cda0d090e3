"""ROS 1 and ROS 2 bags, read with the ``rosbags`` package (:class:`RosbagSource`; no ROS installation needed)."""
from __future__ import annotations

import io
import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...exceptions import InputError
from .poses import DEFAULT_MAX_GAP, PoseLookupError, PoseTrack
from .records import SKIP_CORRUPT_IMAGE, SKIP_CORRUPT_MESSAGE, SKIP_DUPLICATE_POSE, Frame, Source, log

#: ROS message types read as images.
IMAGE_MESSAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")


#: ROS message types read as poses (only the x and y of the position are used).
POSE_MESSAGE_TYPES = (
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
)


def _stamp_seconds(msg: Any, bag_time_ns: int) -> float:
    """Header stamp in seconds; the bag's receive time when the stamp is unset (zero)."""
    header = getattr(msg, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is not None:
        sec, nsec = int(stamp.sec), int(stamp.nanosec)
        if sec or nsec:
            return sec + nsec * 1e-9
    return bag_time_ns * 1e-9


def _pose_xy(msg: Any, msgtype: str) -> tuple[float, float]:
    if msgtype == "geometry_msgs/msg/PoseStamped":
        position = msg.pose.position
    else:  # Odometry and PoseWithCovarianceStamped: pose is a PoseWithCovariance
        position = msg.pose.pose.position
    return float(position.x), float(position.y)


class _CorruptImage(Exception):
    pass


_RAW_ENCODINGS = {
    # encoding: (channels, channel order to get RGB)
    "rgb8": (3, [0, 1, 2]),
    "bgr8": (3, [2, 1, 0]),
    "8uc3": (3, [2, 1, 0]),  # OpenCV convention (cv_bridge)
    "rgba8": (4, [0, 1, 2]),
    "bgra8": (4, [2, 1, 0]),
    "8uc4": (4, [2, 1, 0]),
    "mono8": (1, [0, 0, 0]),
    "8uc1": (1, [0, 0, 0]),
}


def _decode_raw_image(msg: Any, topic: str) -> np.ndarray:
    encoding = str(msg.encoding).lower()
    if encoding not in _RAW_ENCODINGS:
        raise InputError(
            f"topic {topic}: image encoding {msg.encoding!r} is not supported "
            f"(supported: rgb8, bgr8, mono8, rgba8, bgra8, 8UC1, 8UC3, 8UC4)"
        )
    channels, order = _RAW_ENCODINGS[encoding]
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if height <= 0 or width <= 0:
        raise _CorruptImage(f"size {width}x{height}")
    if step < width * channels or data.size < height * step:
        raise _CorruptImage(
            f"{data.size} bytes for {width}x{height} {msg.encoding} with step {step}"
        )
    rows = data[: height * step].reshape(height, step)[:, : width * channels]
    pixels = rows.reshape(height, width, channels)
    return np.ascontiguousarray(pixels[:, :, order])


def _decode_compressed_image(msg: Any) -> np.ndarray:
    from PIL import Image

    try:
        with Image.open(io.BytesIO(np.asarray(msg.data, dtype=np.uint8).tobytes())) as img:
            img.load()
            return np.asarray(img.convert("RGB"), dtype=np.uint8)
    except Exception as exc:
        raise _CorruptImage(f"cannot decode {getattr(msg, 'format', '')!r} data: {exc}") from None


class RosbagSource(Source):
    """Images from a ROS 1 or ROS 2 bag, each with the pose interpolated at its time.

    Read with ``rosbags`` (``pip install rosbags``); no ROS installation is needed.

    Parameters
    ----------
    path : str or Path, or a sequence of them
        A ROS 1 ``.bag`` file (or several, read as one), or a ROS 2 bag (its directory,
        or a single ``.db3`` or ``.mcap`` file).
    image_topic : str, optional
        Topic of type ``sensor_msgs/msg/Image`` (encodings rgb8, bgr8, mono8, rgba8,
        bgra8 and the OpenCV names 8UC1/8UC3/8UC4) or ``sensor_msgs/msg/CompressedImage``
        (any format PIL decodes). Default: the only topic of such a type.
    pose_topic : str, optional
        Topic of type ``nav_msgs/msg/Odometry``, ``geometry_msgs/msg/PoseStamped`` or
        ``geometry_msgs/msg/PoseWithCovarianceStamped``; the x and y of the position
        are used. Default: the only topic of such a type.
    max_gap : float
        Largest time (seconds) between two consecutive poses across which a position
        is interpolated.

    Raises
    ------
    InputError
        At construction: the bag is missing, truncated or unreadable; a named topic is
        not in the bag or has the wrong type; no topic, or several, of the needed type
        when the topic is not named (the message lists the candidates). During
        iteration: the bag cannot be read further, or an image encoding is not
        supported.

    Notes
    -----
    Times are header stamps in seconds (the bag's receive time when a stamp is zero).
    All poses are read first, sorted by time; for repeated stamps with different
    positions the last received pose is kept (counted in :attr:`stats`). Images are
    yielded in recording order, each at the position linearly interpolated at its
    stamp. Skipped and counted in :attr:`stats`: messages that cannot be deserialized
    (``"corrupt message"``), images whose data do not decode (``"corrupt image data"``),
    images before the first or after the last pose (``"image outside pose time
    range"``) or in a pose gap longer than ``max_gap``.

    Examples
    --------
    With a bag of your robot, ``for frame in RosbagSource("tour.bag")`` gives
    ``frame.timestamp``, ``frame.position`` and ``frame.image`` (``tests/test_sources.py``
    and the tutorial ``docs/tutorials/bag.py`` write small bags with rosbags and
    read them). A bag that is not there is said at construction:

    >>> try:
    ...     RosbagSource("tour.bag", image_topic="/camera/image/compressed")
    ... except InputError as error:
    ...     print(error)
    tour.bag: bag file not found
    """

    kind = "images"

    def __init__(
        self,
        path: str | Path | Sequence[str | Path],
        image_topic: str | None = None,
        pose_topic: str | None = None,
        *,
        max_gap: float = DEFAULT_MAX_GAP,
    ):
        super().__init__()
        try:
            import rosbags  # noqa: F401
        except ImportError:
            raise ImportError(
                "reading bag files needs the 'rosbags' package: pip install rosbags "
                "(or pip install semmap[ros])"
            ) from None
        paths = [Path(path)] if isinstance(path, (str, Path)) else [Path(p) for p in path]
        if not paths:
            raise InputError("no bag file given")
        for p in paths:
            if not p.exists():
                raise InputError(f"{p}: bag file not found")
        if not (max_gap > 0):
            raise InputError(f"max_gap must be positive, got {max_gap!r}")
        self.paths = paths
        self.max_gap = float(max_gap)
        self._name = ", ".join(str(p) for p in paths)
        with self._open() as reader:
            topics = {name: (info.msgtype, info.msgcount)
                      for name, info in self._call(lambda: reader.topics).items()}
        self.topics: dict[str, tuple[str | None, int]] = topics
        self.image_topic = self._choose_topic(image_topic, IMAGE_MESSAGE_TYPES, "image", "image_topic")
        self.pose_topic = self._choose_topic(pose_topic, POSE_MESSAGE_TYPES, "pose", "pose_topic")
        self.image_type = topics[self.image_topic][0]
        self.pose_type = topics[self.pose_topic][0]

    # ---- reader plumbing: every rosbags failure becomes an InputError naming the bag

    def _call(self, func):
        try:
            return func()
        except InputError:
            raise
        except Exception as exc:
            raise InputError(f"{self._name}: cannot read bag ({type(exc).__name__}: {exc})") from None

    def _open(self):
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore

        is_ros2 = any(p.suffix != ".bag" for p in self.paths)
        typestore = get_typestore(Stores.LATEST if is_ros2 else Stores.ROS1_NOETIC)

        def make():
            reader = AnyReader(self.paths, default_typestore=typestore)
            reader.open()
            return reader

        reader = self._call(make)
        return _ClosingReader(reader)

    def _messages(self, reader, connections) -> Iterator[tuple[Any, int, bytes]]:
        iterator = self._call(lambda: iter(reader.messages(connections=connections)))
        while True:
            try:
                item = next(iterator)
            except StopIteration:
                return
            except Exception as exc:
                raise InputError(
                    f"{self._name}: cannot read bag further, it may be truncated or corrupt "
                    f"({type(exc).__name__}: {exc})"
                ) from None
            yield item

    def _choose_topic(self, topic: str | None, types: Sequence[str], what: str, argument: str) -> str:
        listing = ", ".join(f"{name} ({msgtype})" for name, (msgtype, _) in sorted(self.topics.items())) or "none"
        if topic is not None:
            if topic not in self.topics:
                raise InputError(f"{self._name}: {what} topic {topic!r} is not in the bag; topics: {listing}")
            msgtype = self.topics[topic][0]
            if msgtype not in types:
                raise InputError(
                    f"{self._name}: topic {topic!r} has type {msgtype}, not a {what} type "
                    f"({', '.join(types)})"
                )
            return topic
        candidates = sorted(name for name, (msgtype, _) in self.topics.items() if msgtype in types)
        if not candidates:
            raise InputError(
                f"{self._name}: no {what} topic (types {', '.join(types)}); topics: {listing}"
            )
        if len(candidates) > 1:
            raise InputError(
                f"{self._name}: several {what} topics, choose one with {argument}=: "
                + ", ".join(f"{name} ({self.topics[name][0]})" for name in candidates)
            )
        return candidates[0]

    # ---- iteration

    @property
    def description(self) -> str:
        return (f"{self._name}: images from {self.image_topic} ({self.image_type}), "
                f"poses from {self.pose_topic} ({self.pose_type})")

    def __len__(self) -> int:
        return int(self.topics[self.image_topic][1])

    def _read_poses(self, reader) -> PoseTrack:
        connections = [c for c in reader.connections if c.topic == self.pose_topic]
        times, positions = [], []
        for index, (connection, bag_time, raw) in enumerate(self._messages(reader, connections)):
            try:
                msg = reader.deserialize(raw, connection.msgtype)
                stamp = _stamp_seconds(msg, bag_time)
                xy = _pose_xy(msg, connection.msgtype)
                if not all(math.isfinite(v) for v in (stamp, *xy)):
                    raise ValueError(f"non-finite pose: time {stamp!r}, position {xy!r}")
                times.append(stamp)
                positions.append(xy)
            except Exception as exc:
                self.stats.record_skip(
                    "corrupt pose message", f"{self.pose_topic}[{index}] at {bag_time * 1e-9:.9f} s: {exc}"
                )
        if not times:
            raise InputError(f"{self._name}: no readable pose message on {self.pose_topic}")
        track, conflicts = PoseTrack.from_samples(times, positions, max_gap=self.max_gap, on_conflict="last")
        for _ in range(conflicts):
            self.stats.skipped[SKIP_DUPLICATE_POSE] += 1
        if conflicts:
            log.warning("%s: %d pose(s) with a repeated stamp and a different position; kept the last",
                        self.pose_topic, conflicts)
        return track

    def _frames(self) -> Iterator[Frame]:
        with self._open() as reader:
            track = self._read_poses(reader)
            connections = [c for c in reader.connections if c.topic == self.image_topic]
            for index, (connection, bag_time, raw) in enumerate(self._messages(reader, connections)):
                origin = f"{self.image_topic}[{index}]"
                try:
                    msg = reader.deserialize(raw, connection.msgtype)
                    stamp = _stamp_seconds(msg, bag_time)
                except Exception as exc:
                    self.stats.record_skip(SKIP_CORRUPT_MESSAGE, f"{origin} at {bag_time * 1e-9:.9f} s: {exc}")
                    continue
                try:
                    position = track.at(stamp)
                except PoseLookupError as exc:
                    self.stats.record_skip(exc.reason, f"{origin}: {exc}")
                    continue
                try:
                    if connection.msgtype == "sensor_msgs/msg/CompressedImage":
                        image = _decode_compressed_image(msg)
                    else:
                        image = _decode_raw_image(msg, self.image_topic)
                except _CorruptImage as exc:
                    self.stats.record_skip(SKIP_CORRUPT_IMAGE, f"{origin} at {stamp:.9f} s: {exc}")
                    continue
                yield Frame(stamp, position, image=image, origin=origin)


class _ClosingReader:
    """Context manager closing an open AnyReader, whatever happens."""

    def __init__(self, reader):
        self.reader = reader

    def __enter__(self):
        return self.reader

    def __exit__(self, *exc_info):
        try:
            self.reader.close()
        except Exception:
            pass
        return False

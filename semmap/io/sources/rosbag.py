"""ROS 1 and ROS 2 bags, read with the ``rosbags`` package (:class:`RosbagSource`; no ROS installation needed)."""
from __future__ import annotations

import io
import math
from collections import Counter
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...exceptions import InputError
from .encodings import CorruptImage, decode_raw
from .poses import DEFAULT_MAX_GAP, PoseLookupError, PoseTrack
from .records import SKIP_CORRUPT_IMAGE, SKIP_CORRUPT_MESSAGE, SKIP_DUPLICATE_POSE, SKIP_OUTSIDE_POSES, Frame, Source, log
from .stamps import TimeBase, is_epoch
from .transforms import FrameLocator, TransformedTrack, TransformTree, frame_name

#: ROS message types read as images.
IMAGE_MESSAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")


#: ROS message types read as poses (only the x and y of the position are used).
POSE_MESSAGE_TYPES = (
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
)

#: ROS message types of the transform topics (``/tf``, ``/tf_static``).
TF_MESSAGE_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")

#: The robot's base frame when reading poses from TF, the first of these the recording has.
BASE_FRAMES = ("base_link", "base_footprint")

#: The frame semmap maps in by default when the recording's transforms put one above the poses' frame.
MAP_FRAME = "map"


def _header_stamp(msg: Any) -> int | None:
    """Header stamp in integer nanoseconds; None when unset (zero) or absent."""
    stamp = getattr(getattr(msg, "header", None), "stamp", None)
    if stamp is None:
        return None
    ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    return ns or None


def _pose_xy(msg: Any, msgtype: str) -> tuple[float, float]:
    if msgtype == "geometry_msgs/msg/PoseStamped":
        position = msg.pose.position
    else:  # Odometry and PoseWithCovarianceStamped: pose is a PoseWithCovariance
        position = msg.pose.pose.position
    return float(position.x), float(position.y)


def _decode_compressed_image(msg: Any) -> np.ndarray:
    from PIL import Image

    try:
        with Image.open(io.BytesIO(np.asarray(msg.data, dtype=np.uint8).tobytes())) as img:
            img.load()
            return np.asarray(img.convert("RGB"), dtype=np.uint8)
    except Exception as exc:
        raise CorruptImage(f"cannot decode {getattr(msg, 'format', '')!r} data: {exc}") from None


class _Unstamped:
    """Which clock a recording's header stamps follow, to read an unset (zero) stamp.

    A zero stamp means "unset", and the bag's receive time stands in for it --
    unless the stamps count from 0 (simulated time) while the receive times are
    wall-clock time (a simulation recorded without ``use_sim_time``): then 0 is the
    first instant of the simulated clock, and a receive time would mix two clocks."""

    def __init__(self, stamps: Sequence[int | None]):
        given = [s for s in stamps if s is not None]
        self.simulated = bool(given) and not is_epoch(max(given))
        self.any_stamp = bool(given)

    def resolve(self, stamp: int | None, received: int) -> tuple[int, bool]:
        """(the stamp to use, whether the receive time stood in)."""
        if stamp is not None:
            return stamp, False
        if self.any_stamp and self.simulated and is_epoch(received):
            return 0, False
        return int(received), True


class RosbagSource(Source):
    """Images from a ROS 1 or ROS 2 bag, each with the robot's position at its time.

    Read with ``rosbags`` (``pip install rosbags``); no ROS installation is needed.

    Parameters
    ----------
    path : str or Path, or a sequence of them
        A ROS 1 ``.bag`` file (or several, read as one), or a ROS 2 bag (its directory,
        or a single ``.db3`` or ``.mcap`` file).
    image_topic : str, optional
        Topic of type ``sensor_msgs/msg/Image`` (the encodings of
        :mod:`semmap.io.sources.encodings`: 8- and 16-bit RGB, BGR and grey, YUV 4:2:2
        and 4:2:0, Bayer) or ``sensor_msgs/msg/CompressedImage`` (any format PIL
        decodes). Default: the only topic of such a type.
    pose_topic : str, optional
        Topic of type ``nav_msgs/msg/Odometry``, ``geometry_msgs/msg/PoseStamped`` or
        ``geometry_msgs/msg/PoseWithCovarianceStamped`` (the x and y of the position
        are used), or a transform topic (``/tf``): the position of ``base_frame``
        from ``/tf`` and ``/tf_static``. Default: the only pose topic; without one,
        ``/tf`` when the recording has it.
    max_gap : float
        Largest time (seconds) between two consecutive poses (or samples of a moving
        transform) across which a position is interpolated.
    frame : str, optional
        The frame to map in. Default: ``map`` when the recording's transforms put it
        above the poses' frame (an ``odom`` with a localization's ``map -> odom``), else
        the poses' own frame (their ``header.frame_id``); from ``/tf``, ``map``, else
        ``odom``, else the top of the robot's transform tree. Another frame than the
        poses' is reached through ``/tf`` and ``/tf_static`` at each image's time.
    base_frame : str, optional
        The robot's frame whose position ``/tf`` gives (default: ``base_link``, else
        ``base_footprint``). Only with poses from ``/tf``.

    Attributes
    ----------
    frame : str
        The frame of every position (and of semmap's outputs).
    pose_frame : str
        The frame the poses are given in (``""`` when their messages name none).
    transform : list of str or None
        The frames the positions are carried through (``['map', 'odom']``), or None.
    clock : TimeBase
        The recording's clock: integer nanoseconds, shown against its first stamp.

    Raises
    ------
    InputError
        At construction: the bag is missing, truncated or unreadable; a named topic is
        not in the bag or has the wrong type; no topic, or several, of the needed type
        when the topic is not named (the message lists the candidates); no readable
        pose; poses in several frames; a frame the recording's transforms do not reach.
        During iteration: the bag cannot be read further, or an image encoding is not
        supported.

    Notes
    -----
    Times are header stamps in integer nanoseconds (:attr:`Frame.stamp_ns`). A zero
    stamp is unset: the bag's receive time stands in (counted in
    ``stats.unstamped``), except on a simulated clock (stamps that count from 0)
    recorded with wall-clock receive times, where 0 is its first instant. All poses
    are read first, sorted by time; for repeated stamps with different positions
    the last received pose is kept (counted in :attr:`stats`). Images are yielded in
    recording order, each at the position linearly interpolated at its stamp.
    Skipped and counted in :attr:`stats`: messages that cannot be deserialized
    (``"corrupt message"``), images whose data do not decode (``"corrupt image
    data"``), images before the first or after the last pose (``"image outside pose
    time range"``), in a pose gap longer than ``max_gap``, or when a transform to
    the frame is missing. A pass that yields nothing says why in one line
    (:meth:`explain_empty`: for two clocks, both time ranges).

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
        frame: str | None = None,
        base_frame: str | None = None,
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
        for name, value in (("frame", frame), ("base_frame", base_frame)):
            if value is not None and (not isinstance(value, str) or not frame_name(value)):
                raise InputError(f"{name}: expected a frame name, got {value!r}")
        self.paths = paths
        self.max_gap = float(max_gap)
        self._name = ", ".join(str(p) for p in paths)
        with self._open() as reader:
            topics = {name: (info.msgtype, info.msgcount)
                      for name, info in self._call(lambda: reader.topics).items()}
            self.topics: dict[str, tuple[str | None, int]] = topics
            start = self._call(lambda: reader.start_time) if any(n for _, n in topics.values()) else None
            self.clock = TimeBase(per_second=10 ** 9, start=start)
            self.image_topic = self._choose_topic(image_topic, IMAGE_MESSAGE_TYPES, "image", "image_topic")
            self.tf_topics = sorted(name for name, (msgtype, _) in topics.items() if msgtype in TF_MESSAGE_TYPES)
            self.pose_topic = self._choose_pose_topic(pose_topic)
            self.image_type = topics[self.image_topic][0]
            self.pose_type = topics[self.pose_topic][0]
            self.from_tf = self.pose_type in TF_MESSAGE_TYPES
            if base_frame is not None and not self.from_tf:
                raise InputError(f"base_frame goes with poses from /tf; the poses come from {self.pose_topic}")
            self._prepare(reader, frame, base_frame)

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

    def _listing(self) -> str:
        return ", ".join(f"{name} ({msgtype})" for name, (msgtype, _) in sorted(self.topics.items())) or "none"

    def _choose_topic(self, topic: str | None, types: Sequence[str], what: str, argument: str) -> str:
        if topic is not None:
            if topic not in self.topics:
                raise InputError(f"{self._name}: {what} topic {topic!r} is not in the bag; topics: {self._listing()}")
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
                f"{self._name}: no {what} topic (types {', '.join(types)}); topics: {self._listing()}"
            )
        if len(candidates) > 1:
            raise InputError(
                f"{self._name}: several {what} topics, choose one with {argument}=: "
                + ", ".join(f"{name} ({self.topics[name][0]})" for name in candidates)
            )
        return candidates[0]

    def _choose_pose_topic(self, topic: str | None) -> str:
        dynamic = [t for t in self.tf_topics if not t.endswith("tf_static")]
        if topic is not None and topic in self.tf_topics:
            if topic.endswith("tf_static"):
                raise InputError(f"{self._name}: {topic} holds fixed transforms only; for the robot's "
                                 f"position from TF choose pose_topic={dynamic[0] if dynamic else '/tf'}")
            return topic
        candidates = sorted(name for name, (msgtype, _) in self.topics.items() if msgtype in POSE_MESSAGE_TYPES)
        if topic is None and not candidates and dynamic:
            return dynamic[0]  # a recording with TF only: the robot's position from its transforms
        if topic is None and len(candidates) > 1:
            raise InputError(
                f"{self._name}: several pose topics, choose one with pose_topic=: "
                + ", ".join(f"{name} ({self.topics[name][0]})" for name in candidates)
                + (f"; or {dynamic[0]} (the robot's base frame from TF)" if dynamic else ""))
        if topic is None and not candidates:
            raise InputError(f"{self._name}: no pose topic (types {', '.join(POSE_MESSAGE_TYPES)}) and no /tf; "
                             f"topics: {self._listing()}")
        if topic is None:
            return candidates[0]
        return self._choose_topic(topic, POSE_MESSAGE_TYPES + TF_MESSAGE_TYPES, "pose", "pose_topic")

    # ---- poses, transforms and the frame, read once

    def _read_tf(self, reader, clock_of: _Unstamped | None) -> TransformTree:
        tree = TransformTree(self.clock, self.max_gap)
        connections = [c for c in reader.connections if c.topic in self.tf_topics]
        pending = []
        for index, (connection, bag_time, raw) in enumerate(self._messages(reader, connections)):
            static = connection.topic.endswith("tf_static")
            try:
                msg = reader.deserialize(raw, connection.msgtype)
                for transform in msg.transforms:
                    t, r = transform.transform.translation, transform.transform.rotation
                    values = (t.x, t.y, t.z, r.x, r.y, r.z, r.w)
                    if not all(math.isfinite(v) for v in values):
                        raise ValueError(f"non-finite transform {values!r}")
                    pending.append((transform.header.frame_id, transform.child_frame_id,
                                    _header_stamp(transform), bag_time, (t.x, t.y, t.z), (r.x, r.y, r.z, r.w),
                                    static))
            except Exception as exc:
                self._skips.append(("corrupt transform message",
                                    f"{connection.topic}[{index}] at {self.clock.show(bag_time)}: {exc}"))
        if clock_of is None:  # poses from TF: the clock of its moving transforms
            clock_of = self._clock_of = _Unstamped([p[2] for p in pending if not p[6]])
        for parent, child, stamp, bag_time, translation, rotation, static in pending:
            stamp, unset = clock_of.resolve(stamp, bag_time)
            if unset and not static:
                self._unstamped["/tf"] += 1
            tree.add(parent, child, stamp, translation, rotation, static=static)
        tree.finish()
        return tree

    def _read_poses(self, reader) -> tuple[PoseTrack, str]:
        connections = [c for c in reader.connections if c.topic == self.pose_topic]
        samples, frames = [], Counter()
        for index, (connection, bag_time, raw) in enumerate(self._messages(reader, connections)):
            try:
                msg = reader.deserialize(raw, connection.msgtype)
                stamp = _header_stamp(msg)
                xy = _pose_xy(msg, connection.msgtype)
                if not all(math.isfinite(v) for v in xy):
                    raise ValueError(f"non-finite pose: position {xy!r}")
                samples.append((stamp, bag_time, xy))
                frames[frame_name(msg.header.frame_id)] += 1
            except Exception as exc:
                self._skips.append(("corrupt pose message",
                                    f"{self.pose_topic}[{index}] at {self.clock.show(bag_time)}: {exc}"))
        if not samples:
            raise InputError(f"{self._name}: no readable pose message on {self.pose_topic}")
        named = sorted(f for f in frames if f)
        if len(named) > 1:
            raise InputError(f"{self._name}: the poses on {self.pose_topic} are in several frames ("
                             + ", ".join(f"{f!r}: {frames[f]}" for f in named) + "); semmap maps in one")
        self._clock_of = _Unstamped([s for s, _, _ in samples])
        times = []
        for stamp, bag_time, _ in samples:
            stamp, unset = self._clock_of.resolve(stamp, bag_time)
            if unset:
                self._unstamped[self.pose_topic] += 1
            times.append(stamp)
        track, conflicts = PoseTrack.from_samples(times, [xy for _, _, xy in samples], max_gap=self.max_gap,
                                                  on_conflict="last", clock=self.clock)
        self._conflicts = conflicts
        if conflicts:
            log.warning("%s: %d pose(s) with a repeated stamp and a different position; kept the last",
                        self.pose_topic, conflicts)
        return track, named[0] if named else ""

    def _prepare(self, reader, frame: str | None, base_frame: str | None) -> None:
        self._skips: list[tuple[str, str]] = []
        self._unstamped: Counter = Counter()
        self._conflicts = 0
        self.transform: list[str] | None = None
        self.base_frame: str | None = None
        if self.from_tf:
            tree = self._read_tf(reader, None)
            base = frame_name(base_frame) if base_frame else next((f for f in BASE_FRAMES if f in tree), None)
            if base is None or base not in tree:
                raise InputError(f"{self._name}: " + (f"frame {base!r} is not in the recording's transforms"
                                                      if base else "no base_link or base_footprint frame in the "
                                                      "recording's transforms; name the robot's frame with "
                                                      "base_frame=") + f"; frames: {', '.join(tree.frames)}")
            above = tree.ancestors(base)
            if not above:
                raise InputError(f"{self._name}: frame {base!r} has no parent in the recording's transforms: "
                                 "nothing says where it is")
            target = frame_name(frame) if frame else next((f for f in (MAP_FRAME, "odom") if f in above), above[-1])
            self.base_frame, self.pose_frame, self.frame = base, target, target
            self._locator = FrameLocator(tree, target, base)
            self.transform = tree.path(target, base)
            return
        track, self.pose_frame = self._read_poses(reader)
        tree = self._read_tf(reader, self._clock_of) if self.tf_topics and (
            frame is not None or self.pose_frame not in ("", MAP_FRAME)) else None
        if frame is None:
            above = tree.ancestors(self.pose_frame) if tree is not None and self.pose_frame else []
            target = MAP_FRAME if MAP_FRAME in above or not self.pose_frame else self.pose_frame
        else:
            target = frame_name(frame)
        self.frame = target
        if not self.pose_frame or target == self.pose_frame:
            self._locator = track
            return
        if tree is None or self.pose_frame not in tree or target not in tree or \
                not tree.connects(target, self.pose_frame):
            frames = ", ".join(tree.frames) if tree is not None and tree.frames else "none"
            raise InputError(f"{self._name}: frame={target}: the poses on {self.pose_topic} are in "
                             f"{self.pose_frame!r}, and the recording's transforms do not join {self.pose_frame!r} "
                             f"to {target!r} (frames in /tf and /tf_static: {frames})")
        self._locator = TransformedTrack(track, tree, target, self.pose_frame)
        self.transform = tree.path(target, self.pose_frame)

    # ---- iteration

    @property
    def description(self) -> str:
        if self.from_tf:
            poses = f"positions of {self.base_frame} from {', '.join(self.tf_topics)}"
        else:
            poses = f"poses from {self.pose_topic} ({self.pose_type}" + (
                f", frame {self.pose_frame})" if self.pose_frame else ", no frame id)")
        through = f" through {' -> '.join(self.transform)}" if self.transform and not self.from_tf else ""
        return (f"{self._name}: images from {self.image_topic} ({self.image_type}), {poses}; "
                f"mapped in frame {self.frame}{through}")

    def __len__(self) -> int:
        return int(self.topics[self.image_topic][1])

    @property
    def pose_span(self) -> tuple[int, int]:
        """The first and last time (ns) at which the robot's position is known."""
        return int(self._locator.start), int(self._locator.end)

    def explain_empty(self) -> str:
        images = getattr(self, "_image_span", None)
        start, end = self.pose_span
        show = self.clock.show
        if images is None or self.stats.skipped.get(SKIP_OUTSIDE_POSES, 0) < self.stats.n_skipped \
                or not (images[1] < start or images[0] > end):
            return super().explain_empty()
        poses = f"the positions from {', '.join(self.tf_topics)}" if self.from_tf else f"the poses on {self.pose_topic}"
        text = (f"{self._name}: no image falls in the time of the poses: the images on {self.image_topic} are "
                f"stamped {show(images[0])} to {show(images[1])}, {poses} {show(start)} to {show(end)}")
        if is_epoch(images[0]) != is_epoch(start):
            text += ("; one clock counts from 0 (simulated time) and the other is wall-clock time: record "
                     "every node with the same clock (use_sim_time)")
        return text

    def _frames(self) -> Iterator[Frame]:
        for reason, detail in self._skips:
            self.stats.record_skip(reason, detail)
        if self._conflicts:
            self.stats.skipped[SKIP_DUPLICATE_POSE] += self._conflicts
        self.stats.unstamped.update(self._unstamped)
        self._image_span = None
        locator, clock_of = self._locator, self._clock_of
        with self._open() as reader:
            connections = [c for c in reader.connections if c.topic == self.image_topic]
            for index, (connection, bag_time, raw) in enumerate(self._messages(reader, connections)):
                origin = f"{self.image_topic}[{index}]"
                try:
                    msg = reader.deserialize(raw, connection.msgtype)
                    stamp, unset = clock_of.resolve(_header_stamp(msg), bag_time)
                except Exception as exc:
                    self.stats.record_skip(SKIP_CORRUPT_MESSAGE, f"{origin} at {self.clock.show(bag_time)}: {exc}")
                    continue
                if unset:
                    self.stats.unstamped[self.image_topic] += 1
                span = self._image_span
                self._image_span = (stamp, stamp) if span is None else (min(span[0], stamp), max(span[1], stamp))
                try:
                    position = locator.at(stamp)
                except PoseLookupError as exc:
                    # an image on another clock than the poses: explained once, with both ranges
                    other_clock = is_epoch(stamp) != is_epoch(locator.start)
                    self.stats.record_skip(exc.reason, f"{origin}: {exc}", quiet=other_clock)
                    continue
                try:
                    if connection.msgtype == "sensor_msgs/msg/CompressedImage":
                        image = _decode_compressed_image(msg)
                    else:
                        image = decode_raw(msg, self.image_topic)
                except CorruptImage as exc:
                    self.stats.record_skip(SKIP_CORRUPT_IMAGE, f"{origin} at {self.clock.show(stamp)}: {exc}")
                    continue
                yield Frame(stamp / 1e9, np.asarray(position, dtype=np.float64), image=image, origin=origin,
                            stamp_ns=stamp, camera_frame=frame_name(getattr(msg.header, "frame_id", "")) or None)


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

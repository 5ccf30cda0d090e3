"""ROS 2 bags for RViz: the semantic map as ``visualization_msgs/msg/MarkerArray``.

:class:`Ros2BagRecorder` is a live output (:mod:`semmap.views.live`) for
``semmap map ... --ros2-bag DIR``: on ``/semmap/markers`` it writes, at most
once per ``interval`` seconds of input time and always at the end, the whole
map as one MarkerArray -- a DELETEALL marker, then a sphere per node
(namespace ``nodes``, id = node index, so that RViz selects one node), the
edges as one line list (``edges``), a view-facing text per named category
(``names``, id = cluster id) and, under each node, a small text of the objects
seen there (``objects``, id = node index) -- plus the robot pose
(``/semmap/pose``, ``geometry_msgs/msg/PoseStamped``) and the place
(``/semmap/place``, ``std_msgs/msg/String`` holding the JSON of
:func:`semmap.views.viewers.scene.place_of`). :func:`export_ros2_bag` writes the
final map of a saved model.

``/semmap/markers`` and ``/semmap/place`` are recorded as latched topics
(QoS durability transient-local, reliable, depth 1): ``ros2 bag play`` offers
them so, and a display that subscribes transient-local gets the current map as
soon as it connects. Written with ``rosbags`` (no ROS installation needed),
sqlite3 storage, for one of two families of ROS 2 distributions
(:data:`DISTRIBUTIONS`): ``jazzy`` (metadata version 8: Iron, Jazzy, Kilted and
Rolling) or ``humble`` (metadata version 5, as Humble writes it).
"""
from __future__ import annotations

import json
from pathlib import Path

from ...core.palette import hex_to_rgb
from . import scene as sc
from ._extras import require
from ._recorder import Recorder

__all__ = ["Ros2BagRecorder", "export_ros2_bag", "TOPIC_MARKERS", "DISTRIBUTIONS", "typestore", "markers",
           "latched_qos"]

TOPIC_MARKERS = "/semmap/markers"
TOPIC_POSE = "/semmap/pose"
TOPIC_PLACE = "/semmap/place"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
STRING = "std_msgs/msg/String"
#: The bag formats semmap writes: the ROS 2 distributions whose ``ros2 bag play``
#: reads each one, and its metadata version.
DISTRIBUTIONS = {
    "jazzy": {"reads": ("iron", "jazzy", "kilted", "rolling"), "version": 8},
    "humble": {"reads": ("humble",), "version": 5},
}
#: Height (m) of the objects' text under each node, and its font size.
OBJECTS_HEIGHT, OBJECTS_SIZE = -0.25, 0.12
OBJECTS_COLOR = "#e0e0e0"
# metadata fields that came after Humble's version 5
_NEWER_FIELDS = ("custom_data", "ros_distro")
_NEWER_TOPIC_FIELDS = ("type_description_hash",)


def _distribution(distro: str) -> str:
    from ...exceptions import InputError

    if distro not in DISTRIBUTIONS:
        raise InputError(f"ROS 2 distribution {distro!r}: semmap writes bags for {' or '.join(DISTRIBUTIONS)}")
    return distro


def typestore(distro: str = "jazzy"):
    """The message types of the bags semmap writes for ``distro`` (``jazzy`` or ``humble``).

    Examples
    --------
    >>> "visualization_msgs/msg/MarkerArray" in typestore().types
    True
    >>> "visualization_msgs/msg/MarkerArray" in typestore("humble").types
    True
    """
    typesys = require("rosbags.typesys")
    store = {"jazzy": typesys.Stores.ROS2_JAZZY, "humble": typesys.Stores.ROS2_HUMBLE}[_distribution(distro)]
    return typesys.get_typestore(store)


def latched_qos():
    """The QoS of a latched topic (a map): transient-local, reliable, the last message kept.

    Examples
    --------
    >>> qos = latched_qos()
    >>> qos.durability.name, qos.reliability.name, qos.depth
    ('TRANSIENT_LOCAL', 'RELIABLE', 1)
    """
    interfaces = require("rosbags.interfaces")
    forever = interfaces.QosTime(sec=9223372036, nsec=854775807)  # rosbag2's "infinite" duration
    return interfaces.Qos(history=interfaces.QosHistory.KEEP_LAST, depth=1,
                          reliability=interfaces.QosReliability.RELIABLE,
                          durability=interfaces.QosDurability.TRANSIENT_LOCAL, deadline=forever, lifespan=forever,
                          liveliness=interfaces.QosLiveliness.AUTOMATIC, liveliness_lease_duration=forever,
                          avoid_ros_namespace_conventions=False)


class _Messages:
    def __init__(self, store, frame: str = sc.FRAME):
        self.store = store
        self.T = store.types
        self.frame = frame

    def header(self, ns: int):
        sec, nanosec = divmod(int(ns), 10 ** 9)
        return self.T["std_msgs/msg/Header"](stamp=self.T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
                                             frame_id=self.frame)

    def pose(self, x: float, y: float, z: float = 0.0):
        T = self.T
        return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=y, z=z),
                                           orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))

    def color(self, hex_color: str):
        r, g, b = hex_to_rgb(hex_color)
        return self.T["std_msgs/msg/ColorRGBA"](r=r, g=g, b=b, a=1.0)


def markers(scene: sc.Scene, stamp_ns: int, store=None, frame: str = sc.FRAME):
    """The scene as one ``visualization_msgs/msg/MarkerArray`` (a rosbags message)
    stamped ``stamp_ns`` (integer nanoseconds), in the frame ``frame``.

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> from semmap.views.viewers import scene_of
    >>> message = markers(scene_of(mapper), stamp_ns=10 ** 9, frame="odom")
    >>> [(m.ns, m.id) for m in message.markers][:3], message.markers[1].header.frame_id
    ([('', 0), ('nodes', 0), ('nodes', 1)], 'odom')
    """
    import numpy as np

    make = _Messages(store or typestore(), frame)
    T = make.T
    Marker = T["visualization_msgs/msg/Marker"]
    fields = Marker.__dataclass_fields__
    header = make.header(stamp_ns)
    vector = T["geometry_msgs/msg/Vector3"]
    zero = T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0)
    optional = {  # fields some distributions' Marker has and others not
        "texture_resource": lambda: "",
        "texture": lambda: T["sensor_msgs/msg/CompressedImage"](header=header, format="",
                                                                data=np.zeros(0, dtype=np.uint8)),
        "uv_coordinates": lambda: [],
        "mesh_file": lambda: T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, dtype=np.uint8)),
    }

    def marker(ns, mid, kind, pose, scale, color, points=(), text=""):
        extra = {name: make_default() for name, make_default in optional.items() if name in fields}
        return Marker(header=header, ns=ns, id=int(mid), type=kind, action=Marker.ADD, pose=pose, scale=scale,
                      color=color, lifetime=zero, frame_locked=False, points=list(points), colors=[],
                      text=text, mesh_resource="", mesh_use_embedded_materials=False, **extra)

    out = [marker("", 0, Marker.SPHERE, make.pose(0.0, 0.0), vector(x=1.0, y=1.0, z=1.0), make.color("#000000"))]
    out[0].action = Marker.DELETEALL
    d = sc.NODE_DIAMETER
    Point = T["geometry_msgs/msg/Point"]
    # a marker per node (namespace "nodes", id = node index): RViz selects markers, not points of one
    for n in scene.nodes:
        out.append(marker("nodes", n.index, Marker.SPHERE, make.pose(n.x, n.y), vector(x=d, y=d, z=d),
                          make.color(n.color), text=n.objects_text()))
    if scene.edges:
        points = [Point(x=scene.nodes[j].x, y=scene.nodes[j].y, z=0.0) for edge in scene.edges for j in edge]
        out.append(marker("edges", 0, Marker.LINE_LIST, make.pose(0.0, 0.0), vector(x=sc.EDGE_WIDTH, y=0.0, z=0.0),
                          make.color(sc.EDGE_COLOR), points=points))
    if scene.questions:  # the places to name next: larger, see-through red spheres around them
        q = sc.QUESTION_DIAMETER
        ring = marker("questions", 0, Marker.SPHERE_LIST, make.pose(0.0, 0.0), vector(x=q, y=q, z=q),
                      make.color(sc.QUESTION_COLOR), points=[Point(x=scene.nodes[j].x, y=scene.nodes[j].y, z=0.0)
                                                             for j in scene.questions])
        ring.color.a = 0.45
        out.append(ring)
    for k, text in enumerate(scene.texts):  # one marker per stretch a name covers
        out.append(marker("names", k, Marker.TEXT_VIEW_FACING,
                          make.pose(text.x, text.y, sc.TEXT_HEIGHT), vector(x=0.0, y=0.0, z=sc.TEXT_SIZE),
                          make.color(text.color), text=text.text))
    for n in scene.nodes:  # what was seen at each place, under its sphere (RViz can hide the namespace)
        if n.objects:
            out.append(marker("objects", n.index, Marker.TEXT_VIEW_FACING, make.pose(n.x, n.y, OBJECTS_HEIGHT),
                              vector(x=0.0, y=0.0, z=OBJECTS_SIZE), make.color(OBJECTS_COLOR),
                              text=n.objects_text("\n")))
    return T[MARKER_ARRAY](markers=out)


class Ros2BagRecorder(Recorder):
    """Record the map as MarkerArrays into the ROS 2 bag folder ``path`` (a live output).

    Parameters
    ----------
    path : path
        The bag folder to create; it must not exist.
    environment : str, optional
        The environment to show (default: the one being observed at each update).
    interval : float
        Least input time (s) between two MarkerArrays (see
        :class:`~semmap.views.viewers._recorder.Recorder` for when a map is written).
    frame : str
        The coordinate frame of the markers and poses (default ``map``).
    distro : {"jazzy", "humble"}
        Which ROS 2 distributions play the bag (:data:`DISTRIBUTIONS`).

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> import tempfile, pathlib
    >>> from semmap.views.live import close_all
    >>> folder = pathlib.Path(tempfile.mkdtemp()) / "markers"
    >>> recorder = Ros2BagRecorder(folder)
    >>> recorder.update(mapper, 1.0)
    >>> close_all([recorder])
    >>> (folder / "metadata.yaml").is_file()
    True
    """

    what = "ROS 2 bag"

    def __init__(self, path, *, environment: str | None = None, interval: float = 1.0, frame: str = sc.FRAME,
                 distro: str = "jazzy"):
        self.distro = _distribution(distro)
        super().__init__(path, environment=environment, interval=interval, frame=frame)

    def _open(self, path) -> None:
        rosbag2 = require("rosbags.rosbag2")
        self.store = typestore(self.distro)
        self._make = _Messages(self.store, self.frame_id)
        self._path = Path(path)
        # rosbags writes version 8 at least; a Humble bag is then given Humble's own metadata (_finish)
        self._writer = rosbag2.Writer(path, version=8, storage_plugin=rosbag2.StoragePlugin.SQLITE3)
        self._writer.open()
        latched = [latched_qos()]
        self._connections = {
            topic: self._writer.add_connection(topic, msgtype, typestore=self.store, offered_qos_profiles=qos)
            for topic, msgtype, qos in ((TOPIC_MARKERS, MARKER_ARRAY, latched), (TOPIC_POSE, POSE_STAMPED, ()),
                                        (TOPIC_PLACE, STRING, latched))}

    def _write(self, topic: str, msgtype: str, message, ns: int) -> None:
        self._writer.write(self._connections[topic], int(ns), self.store.serialize_cdr(message, msgtype))

    def _pose(self, position, ns: int) -> None:
        x, y = (float(v) for v in position)
        self._write(TOPIC_POSE, POSE_STAMPED, self._make.T[POSE_STAMPED](
            header=self._make.header(ns), pose=self._make.pose(x, y)), ns)

    def _place(self, place: dict, ns: int) -> None:
        self._write(TOPIC_PLACE, STRING, self._make.T[STRING](data=json.dumps(place)), ns)

    def _map(self, scene, ns: int) -> None:
        self._write(TOPIC_MARKERS, MARKER_ARRAY, markers(scene, ns, self.store, self.frame_id), ns)

    def _finish(self) -> None:
        self._writer.close()
        version = DISTRIBUTIONS[self.distro]["version"]
        if version < 8 and (self._path / "metadata.yaml").is_file():
            _rewrite_metadata(self._path / "metadata.yaml", version)


def _rewrite_metadata(path: Path, version: int) -> None:
    """The metadata of a bag, as an older rosbag2 writes it (without the fields that came later)."""
    from io import StringIO

    yaml = require("ruamel.yaml")
    reader = yaml.YAML(typ="safe")
    data = reader.load(path.read_text())
    info = data["rosbag2_bagfile_information"]
    info["version"] = version
    for key in _NEWER_FIELDS:
        info.pop(key, None)
    for topic in info["topics_with_message_count"]:
        for key in _NEWER_TOPIC_FIELDS:
            topic["topic_metadata"].pop(key, None)
    writer = yaml.YAML(typ="safe")
    writer.default_flow_style = False
    text = StringIO()
    writer.dump(data, text)
    path.write_text(text.getvalue())


def export_ros2_bag(mapper, path, environment: str | None = None, stamp: float = 0.0, *, frame: str = sc.FRAME,
                    stamp_ns: int | None = None, distro: str = "jazzy") -> Path:
    """Write the map of ``environment`` (default: the current one) as one MarkerArray
    (and the robot's place) at time ``stamp`` (s) or exactly at ``stamp_ns``
    (integer nanoseconds), in the frame ``frame``, into the new bag folder ``path``
    for the ROS 2 distributions of ``distro``.

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> import tempfile, pathlib
    >>> folder = export_ros2_bag(mapper, pathlib.Path(tempfile.mkdtemp()) / "lab_markers", distro="humble")
    >>> "version: 5" in (folder / "metadata.yaml").read_text()
    True
    """
    sc.scene_of(mapper, environment)  # an unknown environment fails before the bag is made
    recorder = Ros2BagRecorder(path, environment=environment, frame=frame, distro=distro)
    try:
        recorder.record_final(mapper, stamp, stamp_ns=stamp_ns)
    except BaseException:
        recorder.abort()
        raise
    recorder.close()
    return recorder.path

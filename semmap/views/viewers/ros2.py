"""ROS 2 bags for RViz: the semantic map as ``visualization_msgs/msg/MarkerArray``.

:class:`Ros2BagRecorder` is a live output (:mod:`semmap.views.live`) for
``semmap map ... --ros2-bag DIR``: on ``/semmap/markers`` it writes, at most
once per ``interval`` seconds of input time and always at the end, the whole
map as one MarkerArray -- a DELETEALL marker, then a sphere per node
(one SPHERE_LIST, namespace ``nodes``, points and colours in node order), the edges as one line list (``edges``) and a
view-facing text per named category (``names``, id = cluster id) -- plus the
robot pose (``/semmap/pose``, ``geometry_msgs/msg/PoseStamped``) and the
place (``/semmap/place``, ``std_msgs/msg/String`` holding the JSON of
:func:`semmap.views.viewers.scene.place_of`). :func:`export_ros2_bag` writes the
final map of a saved model. Written with ``rosbags`` (no ROS installation
needed): a ROS 2 Jazzy bag (metadata version 8, sqlite3 storage), played with
``ros2 bag play DIR``; in RViz add a MarkerArray display on
``/semmap/markers`` with the fixed frame ``map``.
"""
from __future__ import annotations

import json
from pathlib import Path

from ...core.palette import hex_to_rgb
from . import scene as sc
from ._extras import require
from ._recorder import Recorder

__all__ = ["Ros2BagRecorder", "export_ros2_bag", "TOPIC_MARKERS", "typestore", "markers"]

TOPIC_MARKERS = "/semmap/markers"
TOPIC_POSE = "/semmap/pose"
TOPIC_PLACE = "/semmap/place"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
STRING = "std_msgs/msg/String"


def typestore():
    """The message types of the bags semmap writes (ROS 2 Jazzy).

    Examples
    --------
    >>> "visualization_msgs/msg/MarkerArray" in typestore().types
    True
    """
    typesys = require("rosbags.typesys")
    return typesys.get_typestore(typesys.Stores.ROS2_JAZZY)


class _Messages:
    def __init__(self, store):
        self.store = store
        self.T = store.types

    def header(self, stamp: float):
        sec, nanosec = divmod(sc.stamp_ns(stamp), 10 ** 9)
        return self.T["std_msgs/msg/Header"](stamp=self.T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
                                             frame_id=sc.FRAME)

    def pose(self, x: float, y: float, z: float = 0.0):
        T = self.T
        return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=y, z=z),
                                           orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))

    def color(self, hex_color: str):
        r, g, b = hex_to_rgb(hex_color)
        return self.T["std_msgs/msg/ColorRGBA"](r=r, g=g, b=b, a=1.0)


def markers(scene: sc.Scene, stamp: float, store=None):
    """The scene as one ``visualization_msgs/msg/MarkerArray`` (a rosbags message).

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> from semmap.views.viewers import scene_of
    >>> message = markers(scene_of(mapper), stamp=1.0)
    >>> len(message.markers) > 0
    True
    """
    import numpy as np

    make = _Messages(store or typestore())
    T = make.T
    Marker = T["visualization_msgs/msg/Marker"]
    header = make.header(stamp)
    vector = T["geometry_msgs/msg/Vector3"]
    zero = T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0)

    def marker(ns, mid, kind, pose, scale, color, points=(), text=""):
        return Marker(header=header, ns=ns, id=mid, type=kind, action=Marker.ADD, pose=pose, scale=scale,
                      color=color, lifetime=zero, frame_locked=False, points=list(points), colors=[],
                      texture_resource="", texture=T["sensor_msgs/msg/CompressedImage"](
                          header=header, format="", data=np.zeros(0, dtype=np.uint8)),
                      uv_coordinates=[], text=text, mesh_resource="",
                      mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, dtype=np.uint8)),
                      mesh_use_embedded_materials=False)

    out = [marker("", 0, Marker.SPHERE, make.pose(0.0, 0.0), vector(x=1.0, y=1.0, z=1.0), make.color("#000000"))]
    out[0].action = Marker.DELETEALL
    d = sc.NODE_DIAMETER
    Point = T["geometry_msgs/msg/Point"]
    if scene.nodes:  # one SPHERE_LIST, a colour per node: a marker per node costs RViz and the bag much more
        spheres = marker("nodes", 0, Marker.SPHERE_LIST, make.pose(0.0, 0.0), vector(x=d, y=d, z=d),
                         make.color("#ffffff"), points=[Point(x=n.x, y=n.y, z=0.0) for n in scene.nodes])
        spheres.colors = [make.color(n.color) for n in scene.nodes]
        out.append(spheres)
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

    def _open(self, path) -> None:
        rosbag2 = require("rosbags.rosbag2")
        self.store = typestore()
        self._make = _Messages(self.store)
        self._writer = rosbag2.Writer(path, version=8, storage_plugin=rosbag2.StoragePlugin.SQLITE3)
        self._writer.open()
        self._connections = {topic: self._writer.add_connection(topic, msgtype, typestore=self.store)
                             for topic, msgtype in ((TOPIC_MARKERS, MARKER_ARRAY), (TOPIC_POSE, POSE_STAMPED),
                                                    (TOPIC_PLACE, STRING))}

    def _write(self, topic: str, msgtype: str, message, stamp: float) -> None:
        self._writer.write(self._connections[topic], sc.stamp_ns(stamp), self.store.serialize_cdr(message, msgtype))

    def _pose(self, position, stamp: float) -> None:
        x, y = (float(v) for v in position)
        self._write(TOPIC_POSE, POSE_STAMPED, self._make.T[POSE_STAMPED](
            header=self._make.header(stamp), pose=self._make.pose(x, y)), stamp)

    def _place(self, place: dict, stamp: float) -> None:
        self._write(TOPIC_PLACE, STRING, self._make.T[STRING](data=json.dumps(place)), stamp)

    def _map(self, scene, stamp: float) -> None:
        self._write(TOPIC_MARKERS, MARKER_ARRAY, markers(scene, stamp, self.store), stamp)

    def _finish(self) -> None:
        self._writer.close()


def export_ros2_bag(mapper, path, environment: str | None = None, stamp: float = 0.0) -> Path:
    """Write the map of ``environment`` (default: the current one) as one MarkerArray
    (and the robot's place) at time ``stamp`` (s) into the new bag folder ``path``.

    Examples
    --------
    >>> import numpy as np, semmap
    >>> mapper = semmap.SemanticMapper("A", object_names=["stove", "desk"])
    >>> _ = mapper.new_environment("lab")
    >>> x = np.arange(0.0, 8.0, 0.1)
    >>> _ = mapper.observe_many(np.column_stack([x, 0 * x]), np.column_stack([x < 4, x >= 4]) * 0.8)
    >>> import tempfile, pathlib
    >>> folder = export_ros2_bag(mapper, pathlib.Path(tempfile.mkdtemp()) / "lab_markers")
    >>> (folder / "metadata.yaml").is_file()
    True
    """
    sc.scene_of(mapper, environment)  # an unknown environment fails before the bag is made
    recorder = Ros2BagRecorder(path, environment=environment)
    try:
        recorder.record_final(mapper, stamp)
    except BaseException:
        recorder.abort()
        raise
    recorder.close()
    return recorder.path

"""The scene as Foxglove messages, logged to the channels of one SDK context.

The MCAP recorder and the live WebSocket server are two sinks of the same
:class:`FoxgloveChannels`, so they write the same topics with the same
messages:

* ``/semmap/map``   ``foxglove.SceneUpdate``: a sphere per node (entity ``node/<j>``,
  with its category, name and the objects seen there as metadata), the edges as one line list (entity
  ``edges``) and a text per named category (entity ``name/<cluster id>``);
  every update is the whole map, after a deletion of everything older;
* ``/semmap/pose``  ``foxglove.PoseInFrame``: where the robot is;
* ``/semmap/place`` JSON (schema ``semmap.Place``): environment, node, category, name;
* ``/semmap/image`` ``foxglove.CompressedImage`` (JPEG), when images are recorded,
  in the camera's frame (the image's header, else ``camera``).

Every message is in the channels' ``frame`` and stamped with integer nanoseconds.
"""
from __future__ import annotations

import io
import json

from ...core.palette import hex_to_rgb
from . import scene as sc
from ._extras import require

__all__ = ["TOPIC_MAP", "TOPIC_POSE", "TOPIC_PLACE", "TOPIC_IMAGE", "PLACE_SCHEMA", "CAMERA_FRAME",
           "FoxgloveChannels"]

TOPIC_MAP = "/semmap/map"
TOPIC_POSE = "/semmap/pose"
TOPIC_PLACE = "/semmap/place"
TOPIC_IMAGE = "/semmap/image"
#: JSON schema of the ``/semmap/place`` messages.
PLACE_SCHEMA = {
    "type": "object",
    "title": "semmap.Place",
    "description": "The place the robot is at: its node, that node's category (cluster id) and name.",
    "properties": {
        "environment": {"type": "string"},
        "node": {"type": ["integer", "null"]},
        "category": {"type": ["integer", "null"]},
        "name": {"type": ["string", "null"]},
    },
}


#: The frame of the images whose input names none.
CAMERA_FRAME = "camera"


class FoxgloveChannels:
    """The semmap topics in a ``foxglove.Context`` (one per output, so that an MCAP
    file and a server never mix their messages), in the coordinate frame ``frame``."""

    def __init__(self, context=None, images: bool = False, frame: str = sc.FRAME):
        fg = require("foxglove")
        from foxglove.channels import CompressedImageChannel, PoseInFrameChannel, SceneUpdateChannel

        self._fg = fg
        self.frame = frame
        self.context = context if context is not None else fg.Context()
        self.map = SceneUpdateChannel(TOPIC_MAP, context=self.context)
        self.pose = PoseInFrameChannel(TOPIC_POSE, context=self.context)
        self.place = fg.Channel(TOPIC_PLACE, context=self.context, message_encoding="json", schema=fg.Schema(
            name="semmap.Place", encoding="jsonschema", data=json.dumps(PLACE_SCHEMA).encode()))
        self.image = CompressedImageChannel(TOPIC_IMAGE, context=self.context) if images else None

    # ------------------------------------------------------------------ messages
    def scene_update(self, scene: sc.Scene, ns: int):
        """The whole scene as one ``SceneUpdate`` stamped ``ns`` (integer nanoseconds)."""
        from foxglove.messages import (
            Color,
            KeyValuePair,
            LinePrimitive,
            LinePrimitiveLineType,
            Point3,
            Pose,
            Quaternion,
            SceneEntity,
            SceneEntityDeletion,
            SceneEntityDeletionType,
            SceneUpdate,
            SpherePrimitive,
            TextPrimitive,
            Timestamp,
            Vector3,
        )

        t = Timestamp(*divmod(int(ns), 10 ** 9))
        frame = self.frame

        def color(hex_color: str) -> Color:
            r, g, b = hex_to_rgb(hex_color)
            return Color(r=r, g=g, b=b, a=1.0)

        def pose(x: float, y: float, z: float = 0.0) -> Pose:
            return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))

        d = sc.NODE_DIAMETER
        entities = [
            SceneEntity(timestamp=t, frame_id=frame, id=f"node/{n.index}", metadata=[
                KeyValuePair(key="environment", value=scene.environment),
                KeyValuePair(key="node", value=str(n.index)),
                KeyValuePair(key="category", value="" if n.category is None else str(n.category)),
                KeyValuePair(key="name", value=n.name or ""),
                KeyValuePair(key="objects", value=n.objects_text())],
                spheres=[SpherePrimitive(pose=pose(n.x, n.y), size=Vector3(x=d, y=d, z=d), color=color(n.color))])
            for n in scene.nodes]
        if scene.edges:
            points = [Point3(x=scene.nodes[j].x, y=scene.nodes[j].y, z=0.0) for edge in scene.edges for j in edge]
            entities.append(SceneEntity(timestamp=t, frame_id=frame, id="edges", lines=[LinePrimitive(
                type=LinePrimitiveLineType.LineList, pose=pose(0.0, 0.0), thickness=sc.EDGE_WIDTH,
                points=points, color=color(sc.EDGE_COLOR))]))
        if scene.questions:  # the places to name next
            q = sc.QUESTION_DIAMETER
            entities.append(SceneEntity(timestamp=t, frame_id=frame, id="questions", spheres=[
                SpherePrimitive(pose=pose(scene.nodes[j].x, scene.nodes[j].y), size=Vector3(x=q, y=q, z=q),
                                color=Color(**dict(zip("rgb", hex_to_rgb(sc.QUESTION_COLOR))), a=0.45))
                for j in scene.questions]))
        for k, text in enumerate(scene.texts):  # one entity per stretch a name covers
            entities.append(SceneEntity(timestamp=t, frame_id=frame, id=f"name/{k}", texts=[
                TextPrimitive(pose=pose(text.x, text.y, sc.TEXT_HEIGHT), billboard=True, font_size=sc.TEXT_SIZE,
                              color=color(text.color), text=text.text)]))
        return SceneUpdate(deletions=[SceneEntityDeletion(timestamp=t, type=SceneEntityDeletionType.All)],
                           entities=entities)

    # ------------------------------------------------------------------ logging
    # every stamp is integer nanoseconds: the input's own, written as it came
    def log_scene(self, scene: sc.Scene, ns: int) -> None:
        self.map.log(self.scene_update(scene, ns), log_time=int(ns))

    def log_place(self, place: dict, ns: int) -> None:
        self.place.log(place, log_time=int(ns))

    def log_pose(self, position, ns: int) -> None:
        from foxglove.messages import Pose, PoseInFrame, Quaternion, Timestamp, Vector3

        ns = int(ns)
        self.pose.log(PoseInFrame(
            timestamp=Timestamp(*divmod(ns, 10 ** 9)), frame_id=self.frame,
            pose=Pose(position=Vector3(x=float(position[0]), y=float(position[1]), z=0.0),
                      orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))), log_time=ns)

    def log_image(self, rgb, ns: int, frame_id: str | None = None) -> None:
        """An RGB ``(H, W, 3)`` uint8 image as a JPEG ``CompressedImage`` in the
        camera's frame ``frame_id`` (default :data:`CAMERA_FRAME`)."""
        if self.image is None:
            return
        from foxglove.messages import CompressedImage, Timestamp

        Image = require("PIL.Image")
        buffer = io.BytesIO()
        Image.fromarray(rgb).save(buffer, format="JPEG", quality=85)
        ns = int(ns)
        self.image.log(CompressedImage(timestamp=Timestamp(*divmod(ns, 10 ** 9)), frame_id=frame_id or CAMERA_FRAME,
                                       data=buffer.getvalue(), format="jpeg"), log_time=ns)

    def close(self) -> None:
        for channel in (self.map, self.pose, self.place, self.image):
            if channel is not None:
                channel.close()

"""A simulator of office buildings, a robot driving through them and its object recognizer.

It produces what the real pipeline consumes (docs/method.md, section 1): a stream of positions
and object-certainty vectors, here with the ground truth attached (the room
and place category of every sample), so that maps and categorizations can be
scored without the COLD data.

* :mod:`~semmap.sim.catalogue` - the 18 default objects and the place categories
  with their object distributions;
* :mod:`~semmap.sim.building` - procedural buildings (:func:`make_building`,
  :func:`default_buildings`): rooms, doors, walls, objects;
* :mod:`~semmap.sim.robot` - route through the rooms and noisy motion;
* :mod:`~semmap.sim.detector` - field of view, range, occlusion by walls,
  misses and false positives;
* :mod:`~semmap.sim.recording` - :func:`simulate_run` puts them together;
* :mod:`~semmap.sim.evaluation` - :func:`edge_validity`, :func:`node_categories`;
* :mod:`~semmap.sim.cold_like` - :func:`cold_like`, a small simulated stand-in for
  COLD-semCTG (its 18 sequence names, written by :func:`semmap.io.cold.write_cold`).

The defaults aim at what makes COLD categorizable: most frames see nothing
(about three in four), corridors are nearly empty, every category has a few
characteristic objects that the robot sees again and again while it looks
around and goes round each room, so that SEMMAP's places accumulate them
(``o = log_6(1 + phi)`` grows large only for objects seen often near a
place), and the next room is seen through its door before the robot enters.

Everything random comes from a seeded :class:`numpy.random.Generator`: the
same seeds give the same buildings and recordings.

Examples
--------
>>> from semmap import sim
>>> building = sim.make_building(seed=0, layout="loop")
>>> rec = sim.simulate_run(building, seed=0)
>>> rec.objects.shape == (len(rec), len(sim.DEFAULT_OBJECTS))
True
>>> set(rec.category_labels) <= set(building.category_names)
True
"""
from .building import LAYOUTS, Building, Door, Room, as_rng, default_buildings, make_building
from .cold_like import COLD_LIKE_CATEGORY_IDS, ColdLikeSequence, cold_like
from .catalogue import CORRIDOR, DEFAULT_CATEGORIES, DEFAULT_OBJECTS, DEFAULT_SALIENCE, PlaceCategory
from .detector import DetectorModel, detect, visible_objects
from .evaluation import edge_validity, invalid_edges, node_categories
from .geometry import crosses_walls, segments_cross, walls_from_rooms
from .recording import Recording, default_recordings, simulate_run
from .robot import Motion, RobotModel, drive, plan_route

__all__ = [
    "LAYOUTS", "Building", "Door", "Room", "as_rng", "default_buildings", "make_building",
    "CORRIDOR", "DEFAULT_CATEGORIES", "DEFAULT_OBJECTS", "DEFAULT_SALIENCE", "PlaceCategory",
    "DetectorModel", "detect", "visible_objects",
    "edge_validity", "invalid_edges", "node_categories",
    "crosses_walls", "segments_cross", "walls_from_rooms",
    "Recording", "default_recordings", "simulate_run",
    "Motion", "RobotModel", "drive", "plan_route",
    "COLD_LIKE_CATEGORY_IDS", "ColdLikeSequence", "cold_like",
]

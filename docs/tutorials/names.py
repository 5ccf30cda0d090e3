"""Name places and ask for paths: human names for the categories semmap found.

Run from the repository root:  python docs/tutorials/names.py

semmap finds place categories without labels; a person may then name a few of them.
A name is anchored to what was named (a place of a map, or a cluster as it is now), so
it keeps following its category while the model goes on learning; the map can then
answer questions in those words: where are the kitchens, which is nearest, how do I
get there.
"""
import tempfile
from pathlib import Path

import numpy as np

import semmap

objects = ["stove", "microwave", "desk", "monitor", "washbasin", "toilet_seat"]
rooms = [  # (x from, x to, what is seen there): a corridor of three rooms, 4 m each
    (0.0, 4.0, {"stove": 0.8, "microwave": 0.6}),
    (4.0, 8.0, {"desk": 0.9, "monitor": 0.7}),
    (8.0, 12.0, {"washbasin": 0.8, "toilet_seat": 0.6}),
]


def tour(y: float):
    """Positions every 0.1 m along the corridor at height y, and what is seen there."""
    x = np.arange(0.0, 12.0, 0.1)
    seen = np.zeros((x.size, len(objects)))
    for start, end, room in rooms:
        inside = (x >= start) & (x < end)
        for name, certainty in room.items():
            seen[inside, objects.index(name)] = certainty
    return np.column_stack([x, np.full_like(x, y)]), seen


mapper = semmap.SemanticMapper("A", object_names=objects)
for floor, y in (("floor-1", 0.0), ("floor-2", 3.0)):
    mapper.new_environment(floor)
    mapper.observe_many(*tour(y))

# What was found: each cluster with its characteristic objects.
# (A cluster may hold no node of the maps now: it still exists in the model.)
for cluster in mapper.clusters():
    objects_seen = ", ".join(f"{name} {value:.2f}" for name, value in cluster["objects"][:2])
    print(f"cluster {cluster['id']}: {cluster['nodes']} nodes; characteristic objects: {objects_seen}")

# Name a place: node 0 of floor-1 is in the first room.
mapper.label_place("floor-1", 0, "kitchen")
# Name a cluster: the one with most nodes among those whose first characteristic object is a desk.
office = max((c for c in mapper.clusters() if c["objects"] and c["objects"][0][0] == "desk"),
             key=lambda c: c["nodes"])["id"]
mapper.label(office, "office")
mapper.label_place("floor-2", mapper.maps_["floor-2"].n_nodes - 1, "bathroom")

print("names:", mapper.names())
for label in mapper.labels():
    print(f"label {label['index']}: {label['text']!r} ({label['kind']}), names cluster {label['cluster']}: "
          f"{label['status']}")

# The name of any node, and the places of a category, by name.
print("name of node 5 of floor-2:", mapper.name_at("floor-2", 5))
print("kitchens on floor-2:", mapper.places("kitchen", "floor-2"))

# Questions about a map: the nearest kitchen to where the robot is, and the way there
# (the shortest path over the map's edges; lengths in metres).
node, length = mapper.nearest("floor-2", [11.0, 3.0], "kitchen")
print(f"nearest kitchen from (11, 3): node {node}, {length:.1f} m away")
path, length = mapper.path("floor-2", mapper.maps_["floor-2"].n_nodes - 1, "kitchen")
print(f"path from the bathroom to the kitchen: nodes {path}, {length:.1f} m")

# Names are kept with the model.
saved = Path(tempfile.mkdtemp()) / "named.semmap"
mapper.save(saved)
print("after loading:", semmap.SemanticMapper.load(saved).names())

# An unknown name is one clear error, not an empty answer.
try:
    mapper.places("garage")
except semmap.InputError as error:
    print("error:", error)

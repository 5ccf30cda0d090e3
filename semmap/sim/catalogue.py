"""Objects and place categories of the simulated office buildings.

The default object list is the one of the COLD-semCTG data set (docs/method.md, section 5), in
the data set's order and spelling ("eletric_fan", "bannister"). Each place
category says how many instances of each object a room of that category holds
on average, how wide such a room is along its corridor, and how wide its door is.

Examples
--------
>>> len(DEFAULT_OBJECTS), DEFAULT_OBJECTS[2]
(18, 'eletric_fan')
>>> DEFAULT_CATEGORIES["kitchen"].objects["stove"]
1.5
>>> [c.name for c in DEFAULT_CATEGORIES.values()][:3]
['corridor', 'one_person_office', 'two_person_office']
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, Sequence

from ..exceptions import InputError

__all__ = [
    "DEFAULT_OBJECTS",
    "DEFAULT_CATEGORIES",
    "DEFAULT_SALIENCE",
    "CORRIDOR",
    "PlaceCategory",
    "check_object_names",
]

#: The 18 objects of COLD-semCTG, in column order.
DEFAULT_OBJECTS: tuple[str, ...] = (
    "window_shade", "bookcase", "eletric_fan", "studio_couch", "washbasin",
    "soap_dispenser", "toilet_seat", "photocopier", "monitor", "desktop_computer",
    "desk", "dining_table", "barber_chair", "bannister", "microwave", "stove",
    "dishwasher", "toaster",
)

#: Name of the category the building generator uses for corridors.
CORRIDOR = "corridor"


@dataclass(frozen=True)
class PlaceCategory:
    """What a room of one category contains and how it is shaped.

    Parameters
    ----------
    name : str
        Category name, e.g. ``"kitchen"``.
    objects : mapping of str to float
        Expected number of instances of each object in one room. A value of
        2.5 gives 2 instances plus a third one half of the time.
    width : (float, float)
        Range of the room's extent along its corridor, in metres.
    door_width : float
        Width of the door gap, in metres. ``None`` makes the room an alcove open
        to the corridor over its whole width but for 0.3 m at each side.
    per_area : float or None
        If set, ``objects`` counts instances per ``per_area`` square metres
        instead of per room (used for corridors, whose size varies a lot).

    Examples
    --------
    >>> PlaceCategory("pantry", {"toaster": 1.0}, width=(2.0, 3.0)).door_width
    1.0
    """

    name: str
    objects: Mapping[str, float] = field(default_factory=dict)
    width: tuple[float, float] = (3.0, 4.0)
    door_width: float | None = 1.0
    per_area: float | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"place category: name must be a non-empty string, got {self.name!r}")
        for obj, count in self.objects.items():
            if not (isinstance(count, (int, float)) and math.isfinite(count) and count >= 0):
                raise InputError(
                    f"place category {self.name!r}: expected count of {obj!r} must be a finite number >= 0, got {count!r}"
                )
        lo, hi = self.width
        if not (0 < lo <= hi):
            raise InputError(f"place category {self.name!r}: width range must satisfy 0 < min <= max, got {self.width!r}")
        if self.door_width is not None and not (0 < self.door_width):
            raise InputError(f"place category {self.name!r}: door_width must be > 0, got {self.door_width!r}")
        if self.per_area is not None and not (self.per_area > 0):
            raise InputError(f"place category {self.name!r}: per_area must be > 0, got {self.per_area!r}")
        # Frozen and hashable-looking: keep the object table read-only too.
        object.__setattr__(self, "objects", MappingProxyType(dict(self.objects)))


def _categories(*cats: PlaceCategory) -> Mapping[str, PlaceCategory]:
    return MappingProxyType({c.name: c for c in cats})


#: Default place categories. The distributions follow what the COLD vertex
#: files show an ImageNet classifier reports in each kind of place: every
#: category has a few characteristic objects, seen again and again there
#: (printer areas: photocopiers and paper shelves; bathrooms: washbasins,
#: toilet seats and soap dispensers; stairs: bannisters and windows, reported
#: as "window_shade"; kitchens: microwave, stove, dishwasher, toaster and a
#: table; one-person offices: bookcases, monitors, desktop computers and a
#: desk; two-person offices: twice the desks and more monitors, office chairs,
#: reported as "barber_chair", and windows; meeting rooms: a big table,
#: couches and windows), and corridors are nearly empty. Rooms hold several
#: instances of their characteristic objects, as real ones do.
DEFAULT_CATEGORIES: Mapping[str, PlaceCategory] = _categories(
    PlaceCategory(
        CORRIDOR,
        {"window_shade": 0.02, "bookcase": 0.02},
        width=(2.0, 2.4),
        per_area=10.0,
    ),
    PlaceCategory(
        "one_person_office",
        {"desk": 1.0, "monitor": 2.0, "desktop_computer": 2.0, "bookcase": 2.5},
        width=(2.8, 3.4),
    ),
    PlaceCategory(
        "two_person_office",
        {"desk": 2.0, "monitor": 3.0, "desktop_computer": 1.5, "barber_chair": 2.5, "window_shade": 3.0},
        width=(4.0, 5.0),
    ),
    PlaceCategory(
        "kitchen",
        {"microwave": 1.5, "stove": 1.5, "dishwasher": 1.5, "toaster": 1.0, "dining_table": 1.0},
        width=(3.0, 4.0),
    ),
    PlaceCategory(
        "bathroom",
        {"washbasin": 2.5, "soap_dispenser": 2.0, "toilet_seat": 2.0},
        width=(2.2, 2.8),
    ),
    PlaceCategory(
        "printer_area",
        {"photocopier": 2.5, "bookcase": 1.5},
        width=(2.2, 3.0),
        door_width=None,
    ),
    PlaceCategory(
        "stairs",
        {"bannister": 4.0, "window_shade": 2.0},
        width=(2.8, 3.4),
        door_width=None,
    ),
    PlaceCategory(
        "meeting_room",
        {"dining_table": 2.0, "studio_couch": 2.0, "window_shade": 3.0},
        width=(4.5, 6.0),
        door_width=1.2,
    ),
)

#: How strongly the simulated recognizer responds to each object (1 = as
#: strongly as it can). COLD's recognizer almost never reported an electric fan
#: or a stove; photocopiers and washbasins it reported with high certainty.
DEFAULT_SALIENCE: Mapping[str, float] = MappingProxyType({
    "window_shade": 0.8, "bookcase": 0.8, "eletric_fan": 0.4, "studio_couch": 0.7,
    "washbasin": 1.0, "soap_dispenser": 0.7, "toilet_seat": 0.9, "photocopier": 1.0,
    "monitor": 0.9, "desktop_computer": 0.8, "desk": 0.8, "dining_table": 0.8,
    "barber_chair": 0.8, "bannister": 0.9, "microwave": 0.9, "stove": 0.6,
    "dishwasher": 0.8, "toaster": 0.7,
})


def check_object_names(object_names: Sequence[str]) -> tuple[str, ...]:
    """The object list as a tuple of distinct non-empty strings.

    Examples
    --------
    >>> check_object_names(["desk", "stove"])
    ('desk', 'stove')
    >>> check_object_names(["desk", "desk"])
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: object_names: 'desk' appears more than once
    """
    if isinstance(object_names, str):
        raise InputError("object_names: expected a sequence of names, got a single string")
    names = tuple(object_names)
    if not names:
        raise InputError("object_names: the object list is empty")
    seen = set()
    for name in names:
        if not isinstance(name, str) or not name:
            raise InputError(f"object_names: every name must be a non-empty string, got {name!r}")
        if name in seen:
            raise InputError(f"object_names: {name!r} appears more than once")
        seen.add(name)
    return names

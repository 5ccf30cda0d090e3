"""A small simulated stand-in for COLD-semCTG: the same 18 sequence names, sites,
paths and runs, the same 18 objects, the same kinds of files, made in seconds.

One simulated building per COLD path (Freiburg paths 1-2, Saarbrücken paths 1-4),
one simulated run per sequence of that path, recorded at a lower frame rate than the
simulator's default so that each sequence has about as many frames as a COLD one
(1000-2500). Each run gets what the vertex files of COLD hold: the object vector of
every node of its SEMMAP map, built with the data set's summation limit ``s_t = 7``
(docs/method.md, section 5), and the global category of each node (the room it
stands in). :func:`semmap.io.cold.write_cold` writes them in the published form,
which :func:`semmap.io.cold.load_cold` reads like the real data: what the
documentation's examples of the experiments run on, without the data set.

Examples
--------
>>> from semmap import sim
>>> runs = sim.cold_like(["freiburg_1_cloudy_1", "saarbrucken_2_night_1"])
>>> [r.name for r in runs], runs[0].objects.shape[1]
(['freiburg_1_cloudy_1', 'saarbrucken_2_night_1'], 18)
>>> bool(runs[0].node_objects.shape[0] > 10), sorted(set(runs[0].node_categories.tolist()))[:2]
(True, [0, 1])
"""
from __future__ import annotations

import functools
import re
from dataclasses import dataclass

import numpy as np

from ..core.config import get_config
from ..core.topological_map import TopologicalMap
from ..exceptions import InputError
from .building import LAYOUTS, make_building
from .catalogue import DEFAULT_CATEGORIES
from .evaluation import node_categories
from .recording import simulate_run
from .robot import RobotModel

__all__ = ["ColdLikeSequence", "COLD_LIKE_CATEGORY_IDS", "cold_like"]

#: Global category id (0..10, as in the vertex files of COLD) of each simulated
#: category: the four COLD names the data establishes keep their ids (corridor 0,
#: printer area 1, stairs 3, bathroom 4), the others take the free ones.
COLD_LIKE_CATEGORY_IDS = {
    "corridor": 0, "printer_area": 1, "one_person_office": 2, "stairs": 3, "bathroom": 4,
    "two_person_office": 5, "kitchen": 6, "meeting_room": 7,
}
_NAME = re.compile(r"(freiburg|saarbrucken)_(\d+)_([a-z]+)_(\d+)")
_SITES = {"freiburg": 0, "saarbrucken": 1}
_WEATHERS = {"cloudy": 0, "night": 1, "sunny": 2}


@dataclass(frozen=True, eq=False)
class ColdLikeSequence:
    """One simulated sequence in the terms of a COLD-semCTG one (the fields
    :func:`semmap.io.cold.write_cold` writes).

    Examples
    --------
    >>> run = cold_like(["freiburg_2_night_3"])[0]
    >>> run.positions.shape[1], run.frame_categories.shape == (run.positions.shape[0],)
    (2, True)
    """

    name: str
    positions: np.ndarray          # (T, 2)
    objects: np.ndarray            # (T, 18) certainties in [0, 1]
    frame_categories: np.ndarray   # (T,) global category of the room of each frame
    node_objects: np.ndarray       # (K, 18) the SEMMAP map's node vectors (s_t = 7)
    node_categories: np.ndarray    # (K,) global category of each node


def _building(site: str, path: int):
    seed = 100 * _SITES[site] + path
    return make_building(seed, LAYOUTS[(seed - 1) % len(LAYOUTS)], name=f"{site}-{path}")


@functools.lru_cache(maxsize=64)
def _sequence(name: str, rate_hz: float) -> ColdLikeSequence:
    match = _NAME.fullmatch(name)
    if match is None or match.group(3) not in _WEATHERS:
        raise InputError(f"sequence name {name!r}: expected <freiburg|saarbrucken>_<path>_<cloudy|night|sunny>_<run>")
    site, path, weather, run = match.group(1), int(match.group(2)), match.group(3), int(match.group(4))
    building = _building(site, path)
    rec = simulate_run(building, (_SITES[site], path, _WEATHERS[weather], run), name=name,
                       robot=RobotModel(rate_hz=rate_hz))
    ids = np.array([COLD_LIKE_CATEGORY_IDS[c] for c in building.category_names], dtype=np.int64)
    params = dict(get_config("A").semmap, s_t=7)
    m = TopologicalMap(**params)
    m.learn_many(rec.positions, rec.objects)
    frozen = []
    for array in (rec.positions, rec.objects, ids[rec.category], m.objects_, ids[node_categories(m.centers_, building)]):
        array = np.ascontiguousarray(array)
        array.setflags(write=False)
        frozen.append(array)
    return ColdLikeSequence(name, *frozen)


def cold_like(names, rate_hz: float = 2.0) -> list[ColdLikeSequence]:
    """Simulated sequences named like COLD-semCTG's (``freiburg_1_cloudy_1``, ...).

    Parameters
    ----------
    names : iterable of str
        Sequence names, e.g. :func:`semmap.io.cold.sequence_names` (all 18). The site
        and path choose the building, the weather and run seed the run, so the runs
        of one path are tours of one building.
    rate_hz : float, default 2.0
        Frames per second of the simulated robot.

    Returns
    -------
    list of ColdLikeSequence
        In the order of ``names``; the same names always give the same sequences.

    Examples
    --------
    >>> a, b = cold_like(["saarbrucken_3_cloudy_1", "saarbrucken_3_cloudy_2"])
    >>> bool(a.positions.shape != b.positions.shape)   # two runs of one building differ
    True
    """
    if isinstance(names, str):
        names = [names]
    return [_sequence(str(n), float(rate_hz)) for n in names]

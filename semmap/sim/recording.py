"""Simulated runs: a robot drives through a building and records what it sees.

Examples
--------
>>> from semmap.sim.building import make_building
>>> rec = simulate_run(make_building(0, "linear"), seed=1)
>>> rec.positions.shape[1], rec.objects.shape[1], len(rec) == rec.room.shape[0]
(2, 18, True)
>>> bool(((rec.objects >= 0) & (rec.objects <= 1)).all())
True
>>> rec.category_names[rec.category[0]]
'corridor'
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import InputError
from .building import Building, as_rng, default_buildings
from .detector import DetectorModel, detect
from .robot import RobotModel, drive

__all__ = ["Recording", "simulate_run", "default_recordings"]


@dataclass(frozen=True, eq=False)
class Recording:
    """One simulated run, sample by sample.

    Attributes
    ----------
    positions : numpy.ndarray, shape (T, 2)
        Reported (noisy) positions: what a SLAM system would hand SEMMAP.
    objects : numpy.ndarray, shape (T, n)
        Recognizer certainties in [0, 1], one column per ``object_names``.
    room : numpy.ndarray of int, shape (T,)
        Index (into ``building.rooms``) of the room the robot really is in.
    category : numpy.ndarray of int, shape (T,)
        Index (into ``category_names``) of that room's category.
    category_names, object_names : tuple of str
    building : Building
    true_positions : numpy.ndarray, shape (T, 2)
        Where the robot really was.
    headings : numpy.ndarray, shape (T,)
        Viewing direction, radians.
    times : numpy.ndarray, shape (T,)
        Seconds since the start.
    waypoints : numpy.ndarray, shape (P, 2)
        The planned route.
    name : str

    Examples
    --------
    >>> from semmap.sim import make_building
    >>> run = simulate_run(make_building(0, "linear"), 0, name="linear-0/run-1")
    >>> run.name, run.positions.shape[1], run.objects.shape[1] == len(run.object_names)
    ('linear-0/run-1', 2, True)
    """

    positions: np.ndarray
    objects: np.ndarray
    room: np.ndarray
    category: np.ndarray
    category_names: tuple
    object_names: tuple
    building: Building
    true_positions: np.ndarray
    headings: np.ndarray
    times: np.ndarray
    waypoints: np.ndarray
    name: str = "run"

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    @property
    def category_labels(self) -> list[str]:
        """The category name of every sample."""
        return [self.category_names[c] for c in self.category]


def simulate_run(
    building: Building,
    seed=0,
    *,
    robot: RobotModel | None = None,
    detector: DetectorModel | None = None,
    waypoints=None,
    name: str | None = None,
) -> Recording:
    """Drive through ``building`` and record positions, detections and ground truth.

    Parameters
    ----------
    building : Building
    seed : int, tuple of int or numpy.random.Generator
        Seeds the route (points visited inside rooms), the motion, the
        position errors and the detector. Same seed, same recording.
    robot : RobotModel, optional
    detector : DetectorModel, optional
    waypoints : array_like, shape (P, 2), optional
        A route of your own instead of the planned tour.
    name : str, optional
        Defaults to ``"<building name>/run-<seed>"``.

    Returns
    -------
    Recording

    Examples
    --------
    >>> from semmap.sim import make_building
    >>> b = make_building(0, "linear")
    >>> a, c = simulate_run(b, 0), simulate_run(b, 0)
    >>> bool((a.positions == c.positions).all()), len(a) > 100
    (True, True)
    """
    if not isinstance(building, Building):
        raise InputError(f"building: expected a Building, got {type(building).__name__}")
    rng = as_rng(seed)
    motion = drive(building, rng, robot, waypoints)
    objects = detect(building, motion.true_positions, motion.headings, rng, detector)
    room = building.nearest_room(motion.true_positions)
    if name is None:
        label = "rng" if isinstance(seed, np.random.Generator) else "-".join(
            str(int(v)) for v in (seed if isinstance(seed, (tuple, list)) else (seed,)))
        name = f"{building.name}/run-{label}"
    return Recording(
        positions=motion.positions,
        objects=objects,
        room=room,
        category=building.room_categories[room],
        category_names=building.category_names,
        object_names=building.object_names,
        building=building,
        true_positions=motion.true_positions,
        headings=motion.headings,
        times=motion.times,
        waypoints=motion.waypoints,
        name=name,
    )


def default_recordings(n_buildings: int = 3, runs: int = 3, seed: int = 0, **kwargs) -> list[Recording]:
    """``runs`` recordings in each of :func:`default_buildings` ``(n_buildings, seed)``.

    Like COLD (several runs of each path), runs of one building differ in the
    points visited inside rooms, the speed, the position errors and the
    detections. Run ``r`` (0-based) of building ``i`` is seeded with
    ``(seed, i, r)`` and named ``"<building>/run-<r + 1>"``. Extra keyword
    arguments go to :func:`simulate_run`.

    Examples
    --------
    >>> [r.name for r in default_recordings(2, 2)]
    ['linear-0/run-1', 'linear-0/run-2', 'L-1/run-1', 'L-1/run-2']
    """
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise InputError(f"runs: expected a positive number of runs per building, got {runs!r}")
    return [
        simulate_run(b, (seed, i, r), name=f"{b.name}/run-{r + 1}", **kwargs)
        for i, b in enumerate(default_buildings(n_buildings, seed))
        for r in range(runs)
    ]

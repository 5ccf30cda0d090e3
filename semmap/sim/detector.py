"""The simulated object recognizer (the recognizer of docs/method.md, section 1).

At each sample the robot looks along its heading. An object is *visible* when
it is within ``range_m``, inside the horizontal field of view and in line of
sight (the segment robot-object crosses no wall; door gaps are open). A
visible object is reported with a probability and a certainty that both fall
with distance (beyond ``near_m``, with the square of the remaining range by
default: an object's image shrinks with the square of its distance) and with
the angle off the optical axis; certainties below the reporting threshold are
dropped (COLD-semCTG kept only certainties >= 0.2, the "_20_" of its file
names). False positives are rare, and rarer still where there is nothing to
be confused by: their rate grows with the number of objects in view, so the
bare walls of a corridor give almost none, as in COLD, whose corridor places
mostly show no object at all. The output for a sample is, per class, the
highest certainty among that class's objects.

Because walls occlude but doors do not, the robot sees into a room through
its door before it enters: the transition effect of the real data.

Examples
--------
>>> from semmap.sim.building import Building, Room, Door
>>> rooms = [Room("hall", "corridor", 0, 0, 10, 2), Room("k", "kitchen", 0, 2, 10, 6)]
>>> objects = [[4.5, 2.5], [6.3, 4.5]]       # a stove behind the door, a toaster behind the wall
>>> b = Building(rooms, [Door(4.0, 2.0, 5.0, 2.0, (0, 1))], objects, [0, 1],
...              ("stove", "toaster"), ("corridor", "kitchen"))
>>> robot_at, looking_north = [[4.5, 0.2]], [np.pi / 2]   # both objects are in the field of view
>>> visible_objects(b, robot_at, looking_north)[1].tolist()
[0]
>>> exact = DetectorModel(near_m=3.0, detect_probability=1.0, false_positive_rate=0.0,
...                       clutter_false_positive_rate=0.0, certainty_noise=0.0)
>>> seen = detect(b, robot_at, looking_north, np.random.default_rng(0), exact)
>>> bool(seen[0, 0] > 0), float(seen[0, 1])
(True, 0.0)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..exceptions import InputError
from .building import Building
from .catalogue import DEFAULT_SALIENCE
from .geometry import crosses_walls

__all__ = ["DetectorModel", "detect", "visible_objects"]


@dataclass(frozen=True)
class DetectorModel:
    """Parameters of the simulated recognizer.

    Parameters
    ----------
    range_m : float
        Objects farther than this (metres) are never seen.
    near_m : float
        Up to this distance (metres) distance does not degrade recognition;
        beyond it, the quality of a view falls to 0 at ``range_m`` as
        ``((range_m - d) / (range_m - near_m)) ** falloff``.
    fov_deg : float
        Full horizontal field of view, degrees.
    detect_probability : float
        Chance of reporting a visible object seen head-on within ``near_m``;
        it is multiplied by the quality of the view, which falls with
        distance beyond ``near_m`` and quadratically with the angle off the
        optical axis, to 0 at the edge of the field of view. The certainty
        reported is ``salience * (0.35 + 0.65 * quality)`` times noise.
    threshold : float
        Certainties below it are reported as 0.
    certainty_noise : float
        Standard deviation of the log-normal noise on reported certainties.
    false_positive_rate : float
        Chance per sample and class of a spurious detection, whatever is in
        view.
    clutter_false_positive_rate : float
        Added to that chance for each object in view (in range, field of view
        and line of sight): a recognizer is confused far more often by a
        cluttered room than by the bare walls of a corridor.
    falloff : float
        Exponent of the fall of view quality with distance (1: linear).
    salience : mapping of str to float, optional
        How strongly each object class is recognized, in (0, 1]
        (default :data:`~semmap.sim.catalogue.DEFAULT_SALIENCE`; classes not
        in it get ``default_salience``).
    default_salience : float

    Examples
    --------
    >>> DetectorModel().range_m, DetectorModel(range_m=3.0).range_m
    (5.0, 3.0)
    """

    range_m: float = 5.0
    near_m: float = 2.5
    fov_deg: float = 60.0
    detect_probability: float = 0.7
    threshold: float = 0.2
    certainty_noise: float = 0.3
    false_positive_rate: float = 0.00005
    clutter_false_positive_rate: float = 0.0001
    falloff: float = 2.0
    salience: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_SALIENCE))
    default_salience: float = 0.8

    def __post_init__(self):
        checks = {
            "range_m": (0, None), "near_m": (0, None), "fov_deg": (0, 360), "detect_probability": (0, 1),
            "threshold": (0, 1), "certainty_noise": (0, None), "false_positive_rate": (0, 1),
            "clutter_false_positive_rate": (0, 1), "falloff": (0, None),
            "default_salience": (0, 1),
        }
        for name, (lo, hi) in checks.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise InputError(f"detector model: {name} must be a finite number, got {v!r}")
            if v < lo or (hi is not None and v > hi):
                raise InputError(f"detector model: {name} must be in [{lo}, {hi if hi is not None else 'inf'}], got {v!r}")
        if self.range_m == 0 or self.fov_deg == 0:
            raise InputError("detector model: range_m and fov_deg must be > 0")
        if self.near_m >= self.range_m:
            raise InputError(f"detector model: near_m ({self.near_m}) must be below range_m ({self.range_m})")
        for k, v in self.salience.items():
            if not (isinstance(v, (int, float)) and 0 <= v <= 1):
                raise InputError(f"detector model: salience of {k!r} must be in [0, 1], got {v!r}")


def _pose_arrays(building, positions, headings):
    pos = np.asarray(positions, dtype=np.float64)
    head = np.asarray(headings, dtype=np.float64).reshape(-1)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise InputError(f"positions: expected shape (T, 2), got {pos.shape}")
    if head.shape[0] != pos.shape[0]:
        raise InputError(f"headings: expected {pos.shape[0]} values (one per position), got {head.shape[0]}")
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(head))):
        raise InputError("positions/headings: contain NaN or inf")
    return pos, head


def visible_objects(building: Building, positions, headings, model: DetectorModel | None = None):
    """All (sample, object) pairs in range, in the field of view and in line of sight.

    Parameters
    ----------
    building : Building
    positions : array_like, shape (T, 2)
        True robot positions.
    headings : array_like, shape (T,)
        Viewing directions, radians.
    model : DetectorModel, optional

    Returns
    -------
    samples, objects : numpy.ndarray of int, shape (M,)
        Sample index and object index of each visible pair.
    distance, off_axis : numpy.ndarray, shape (M,)
        Distance (m) and absolute angle from the optical axis (radians).

    Examples
    --------
    >>> import numpy as np
    >>> from semmap.sim import make_building
    >>> b = make_building(0, "linear")
    >>> pairs = visible_objects(b, b.spine[:1], np.zeros(1))
    >>> isinstance(pairs, tuple)
    True
    """
    model = model or DetectorModel()
    pos, head = _pose_arrays(building, positions, headings)
    objs = building.object_positions
    if objs.shape[0] == 0 or pos.shape[0] == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0), np.zeros(0)
    # Cheap tests first on the full T x K grid, the wall test only on survivors.
    dx = objs[None, :, 0] - pos[:, 0:1]
    dy = objs[None, :, 1] - pos[:, 1:2]
    dist = np.hypot(dx, dy)
    off = np.abs((np.arctan2(dy, dx) - head[:, None] + np.pi) % (2 * np.pi) - np.pi)
    candidate = (dist <= model.range_m) & (off <= np.deg2rad(model.fov_deg) / 2)
    samples, objects = np.nonzero(candidate)
    clear = ~crosses_walls(pos[samples], objs[objects], building.walls)
    samples, objects = samples[clear], objects[clear]
    return samples, objects, dist[samples, objects], off[samples, objects]


def detect(building: Building, positions, headings, rng: np.random.Generator,
           model: DetectorModel | None = None) -> np.ndarray:
    """Object certainties seen from each pose.

    Parameters
    ----------
    building : Building
    positions : array_like, shape (T, 2)
        True robot positions.
    headings : array_like, shape (T,)
        Viewing directions, radians.
    rng : numpy.random.Generator
    model : DetectorModel, optional

    Returns
    -------
    numpy.ndarray, shape (T, n_objects)
        Certainties in [0, 1]; 0 means "not reported".

    Examples
    --------
    >>> import numpy as np
    >>> from semmap.sim import make_building
    >>> b = make_building(0, "linear")
    >>> seen = detect(b, b.spine, np.zeros(len(b.spine)), np.random.default_rng(0))
    >>> seen.shape == (len(b.spine), len(b.object_names)), bool(((seen >= 0) & (seen <= 1)).all())
    (True, True)
    """
    model = model or DetectorModel()
    pos, _ = _pose_arrays(building, positions, headings)
    n_samples, n_classes = pos.shape[0], building.n_objects
    samples, objects, dist, off = visible_objects(building, positions, headings, model)
    by_distance = np.clip((model.range_m - dist) / (model.range_m - model.near_m), 0.0, 1.0) ** model.falloff
    by_angle = 1.0 - (off / (np.deg2rad(model.fov_deg) / 2)) ** 2
    quality = np.clip(by_distance * by_angle, 0.0, 1.0)
    salience = np.array([model.salience.get(name, model.default_salience) for name in building.object_names])
    classes = building.object_classes[objects]
    # Draw all random numbers for every visible pair, used or not, so that the
    # stream does not depend on which detections succeed.
    hit = rng.random(samples.size) < model.detect_probability * quality
    noise = np.exp(model.certainty_noise * rng.standard_normal(samples.size) - model.certainty_noise**2 / 2)
    certainty = np.clip(salience[classes] * (0.35 + 0.65 * quality) * noise, 0.0, 1.0)
    out = np.zeros((n_samples, n_classes))
    np.maximum.at(out, (samples[hit], classes[hit]), certainty[hit])
    in_view = np.bincount(samples, minlength=n_samples)
    fp_rate = np.minimum(model.false_positive_rate + model.clutter_false_positive_rate * in_view, 1.0)
    spurious = rng.random((n_samples, n_classes)) < fp_rate[:, None]
    fake = rng.uniform(model.threshold, 0.6, (n_samples, n_classes))
    out = np.where(spurious, np.maximum(out, fake), out)
    out[out < model.threshold] = 0.0
    return out

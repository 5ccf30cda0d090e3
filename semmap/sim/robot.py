"""The robot: a route through the building and the motion along it.

The route follows the corridor centre line (the building's *spine*) and, at
each room, turns towards its door, goes through it, visits one to three
points inside and comes back out the same way, as the COLD robot did. At each
point it visits inside a room the robot stops and looks around (turns in
place, ``RobotModel.look_around_deg``), as a robot being shown a room does:
the camera then sees the whole room from there, so a place accumulates the
evidence of everything in the room, not only of what happened to lie ahead
of it while driving. Corridors are driven through without stopping. The
motion along the route has a smoothly varying speed that drops at turns; the
heading is the direction of motion, smoothed (a robot turns in finite time);
the reported positions carry SLAM-like errors: a slowly drifting offset plus
white noise.

Examples
--------
>>> from semmap.sim.building import make_building
>>> b = make_building(0, "linear")
>>> motion = drive(b, np.random.default_rng(0))
>>> motion.true_positions.shape[0] > 1000, motion.positions.shape == motion.true_positions.shape
(True, True)
>>> bool((b.room_at(motion.true_positions) >= 0).all())
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from ..exceptions import InputError
from .building import Building
from .geometry import crosses_walls

__all__ = ["RobotModel", "Motion", "plan_route", "drive"]

#: Arc-length resolution (metres) of the speed profile.
_DS = 0.01


@dataclass(frozen=True)
class RobotModel:
    """How the robot moves and how well it knows where it is.

    Parameters
    ----------
    speed : float
        Mean speed on straight stretches, m/s (COLD's robots: about 0.3-0.5).
    speed_variation : float
        Relative standard deviation of the smoothly varying speed.
    rate_hz : float
        Sampling rate of positions and detections.
    turn_slowdown : float
        Speed factor right at a waypoint (the robot slows down to turn).
    position_noise : float
        Standard deviation (m) of the white noise on reported positions.
    drift : float
        Standard deviation (m) of the slowly varying offset of reported
        positions (SLAM/odometry error).
    drift_time : float
        Correlation time (s) of that offset.
    heading_noise_deg : float
        Standard deviation of the heading error, degrees.
    heading_smoothing : float
        Time (s) over which the heading follows a change of direction.
    room_margin : float
        Distance (m) the route keeps from the walls inside rooms.
    visit_probability : float
        Chance that each room is visited (1: all rooms).
    room_rounds : int
        How many times the robot goes round the points it visits in a room
        (just inside the door, then one to three points in the room) before
        it leaves.
    look_around_deg : float
        How far (degrees) the robot turns in place at each point it visits
        inside a room, in a random direction (0: it does not stop).
    turn_rate_deg : float
        Speed of that turn in place, degrees per second.

    Examples
    --------
    >>> RobotModel().speed, RobotModel(speed=0.3).speed
    (0.4, 0.3)
    """

    speed: float = 0.4
    speed_variation: float = 0.2
    rate_hz: float = 8.0
    turn_slowdown: float = 0.4
    position_noise: float = 0.01
    drift: float = 0.03
    drift_time: float = 20.0
    heading_noise_deg: float = 3.0
    heading_smoothing: float = 1.0
    room_margin: float = 0.6
    visit_probability: float = 1.0
    room_rounds: int = 2
    look_around_deg: float = 360.0
    turn_rate_deg: float = 45.0

    def __post_init__(self):
        positive = ("speed", "rate_hz", "drift_time", "room_margin", "turn_rate_deg")
        non_negative = ("speed_variation", "position_noise", "drift", "heading_noise_deg", "heading_smoothing",
                        "look_around_deg")
        for name in positive + non_negative:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise InputError(f"robot model: {name} must be a finite number, got {v!r}")
            if v < 0 or (name in positive and v == 0):
                raise InputError(f"robot model: {name} must be {'> 0' if name in positive else '>= 0'}, got {v!r}")
        if isinstance(self.room_rounds, bool) or not isinstance(self.room_rounds, (int, np.integer)) or self.room_rounds < 1:
            raise InputError(f"robot model: room_rounds must be an integer >= 1, got {self.room_rounds!r}")
        for name in ("turn_slowdown", "visit_probability"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0 < v <= 1):
                raise InputError(f"robot model: {name} must be in (0, 1], got {v!r}")


@dataclass(frozen=True)
class Motion:
    """Samples of one drive: times (T,), true and reported positions (T, 2),
    headings (T,) in radians, and the route's waypoints (P, 2).

    Examples
    --------
    >>> import numpy as np
    >>> from semmap.sim import make_building
    >>> motion = drive(make_building(0, "linear"), np.random.default_rng(0))
    >>> motion.positions.shape == motion.true_positions.shape, motion.times.shape == motion.headings.shape
    (True, True)
    """

    times: np.ndarray
    true_positions: np.ndarray
    positions: np.ndarray
    headings: np.ndarray
    waypoints: np.ndarray


def _project(point, spine, closed):
    """Arc length along the spine and the point on it nearest to ``point``,
    one candidate per spine segment, nearest first."""
    pts = np.vstack([spine, spine[:1]]) if closed else spine
    a, b = pts[:-1], pts[1:]
    seg = b - a
    seg_len = np.linalg.norm(seg, axis=1)
    t = np.clip(np.einsum("ij,ij->i", point - a, seg) / seg_len**2, 0.0, 1.0)
    foot = a + t[:, None] * seg
    arc = np.concatenate([[0.0], np.cumsum(seg_len)])[:-1] + t * seg_len
    order = np.argsort(np.linalg.norm(foot - point, axis=1), kind="stable")
    return [(arc[k], foot[k]) for k in order]


def _room_visit(building: Building, room_index: int, door, rng, margin, look_around,
                rounds=1) -> tuple[list, list]:
    """Waypoints from the door into the room, around it and back to the door,
    and the in-place turn (radians, signed) at each of them."""
    room = building.rooms[room_index]
    cx, cy = door.center
    # The inward normal of the door: towards the room's centre.
    if door.vertical:
        inward = np.array([np.sign(room.center[0] - cx), 0.0])
        depth = room.x1 - room.x0
    else:
        inward = np.array([0.0, np.sign(room.center[1] - cy)])
        depth = room.y1 - room.y0
    mx = min(margin, (room.x1 - room.x0) / 2 - 0.1)
    my = min(margin, (room.y1 - room.y0) / 2 - 0.1)
    gate = np.array([cx, cy])
    inside = gate + inward * min(1.0, depth / 2)
    n_points = 1 + int(room.area > 12) + int(room.area > 22 and rng.random() < 0.5)
    points = [np.array([rng.uniform(room.x0 + mx, room.x1 - mx), rng.uniform(room.y0 + my, room.y1 - my)])
              for _ in range(n_points)]
    # It looks around just inside the door and at every point it visits, then
    # goes round them again (rounds - 1 times) before it leaves.
    looks = [look_around * (1.0 if rng.random() < 0.5 else -1.0) for _ in range(n_points + 1)]
    tour, turns = [gate], [0.0]
    for k in range(rounds):
        tour += [inside] + points
        turns += looks if k == 0 else [0.0] * (n_points + 1)
    return tour + [inside, gate], turns + [0.0, 0.0]


def plan_route(building: Building, rng: np.random.Generator, robot: RobotModel | None = None,
               *, return_turns: bool = False):
    """Waypoints of a tour of the building.

    The tour starts at the first spine point, follows the spine and detours
    into every room that has a door on a corridor (or a random share of them,
    ``robot.visit_probability``), in the order their doors come along the
    spine. An open spine is then followed back to its start; a closed one is
    followed round to its start.

    Parameters
    ----------
    building : Building
        Must have a spine.
    rng : numpy.random.Generator
    robot : RobotModel, optional
    return_turns : bool
        Also return the in-place turn at each waypoint.

    Returns
    -------
    numpy.ndarray, shape (P, 2)
        The waypoints.
    numpy.ndarray, shape (P,)
        Only with ``return_turns``: the angle (radians, positive
        anticlockwise) the robot turns in place on reaching each waypoint;
        non-zero at the points it visits inside rooms
        (``robot.look_around_deg``).

    Examples
    --------
    >>> import numpy as np
    >>> from semmap.sim import make_building
    >>> route = plan_route(make_building(0, "linear"), np.random.default_rng(0))
    >>> route.shape[1], len(route) > 10
    (2, True)
    """
    robot = robot or RobotModel()
    if building.spine is None:
        raise InputError(f"building {building.name!r}: has no spine (corridor centre line) to plan a route along")
    spine, closed = building.spine, building.spine_closed
    corridor = building.category_names.index("corridor") if "corridor" in building.category_names else -1
    detours = []  # (arc length along the spine, waypoints, turns)
    for door in building.doors:
        a, b = door.rooms
        kinds = building.room_categories[[a, b]]
        if (kinds[0] == corridor) == (kinds[1] == corridor):
            continue  # corridor junctions and room-to-room doors are not detours
        if rng.random() >= robot.visit_probability:
            continue
        room = b if kinds[0] == corridor else a
        gate = np.array(door.center)
        for arc, foot in _project(gate, spine, closed):
            # Approach the door from the part of the spine it faces.
            if not crosses_walls(gate[None] + 1e-6 * (foot - gate)[None], foot[None], building.walls)[0]:
                break
        else:
            continue  # no spine point in sight of this door: leave the room out
        tour, turns = _room_visit(building, room, door, rng, robot.room_margin, np.deg2rad(robot.look_around_deg),
                                  robot.room_rounds)
        detours.append((arc, [foot] + tour + [foot], [0.0] + turns + [0.0]))
    detours.sort(key=lambda d: d[0])
    pts = np.vstack([spine, spine[:1]]) if closed else spine
    vertex_arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    route, turn, k = [pts[0]], [0.0], 0
    for v in range(1, len(pts)):
        while k < len(detours) and detours[k][0] <= vertex_arc[v]:
            route += detours[k][1]
            turn += detours[k][2]
            k += 1
        route.append(pts[v])
        turn.append(0.0)
    if not closed:
        route += list(pts[-2::-1])
        turn += [0.0] * (len(pts) - 1)
    route, turn = np.array(route), np.array(turn)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(route, axis=0), axis=1) > 1e-9])
    if not return_turns:
        return route[keep]
    # a turn at a dropped duplicate point happens at the point it duplicates
    return route[keep], np.bincount(np.cumsum(keep) - 1, weights=turn)


def _ar1(rng, n, correlation_steps):
    """A stationary AR(1) sequence of ``n`` values with unit variance."""
    a = np.exp(-1.0 / max(correlation_steps, 1e-9))
    noise = rng.standard_normal(n)
    out, _ = lfilter([np.sqrt(1 - a * a)], [1.0, -a], noise[1:], zi=[a * noise[0]])
    return np.concatenate([[noise[0]], out])


def drive(building: Building, rng: np.random.Generator, robot: RobotModel | None = None,
          waypoints: np.ndarray | None = None, turns=None) -> Motion:
    """Drive along a route and sample the robot's state at ``robot.rate_hz``.

    Parameters
    ----------
    building : Building
    rng : numpy.random.Generator
    robot : RobotModel, optional
    waypoints : array_like, shape (P, 2), optional
        The route; planned with :func:`plan_route` when omitted.
    turns : array_like, shape (P,), optional
        With ``waypoints``: the angle (radians) to turn in place on reaching
        each waypoint (default: none). A planned route brings its own.

    Returns
    -------
    Motion

    Examples
    --------
    >>> import numpy as np
    >>> from semmap.sim import make_building
    >>> motion = drive(make_building(0, "linear"), np.random.default_rng(0), RobotModel(rate_hz=4.0))
    >>> float(np.round(np.diff(motion.times[:2])[0], 6))
    0.25
    """
    robot = robot or RobotModel()
    if waypoints is None:
        route, turns = plan_route(building, rng, robot, return_turns=True)
    else:
        route = np.asarray(waypoints, dtype=np.float64)
        if route.ndim != 2 or route.shape[1] != 2 or route.shape[0] < 2:
            raise InputError(f"waypoints: expected shape (P >= 2, 2), got {route.shape}")
        if turns is None:
            turns = np.zeros(route.shape[0])
        turns = np.asarray(turns, dtype=np.float64).reshape(-1)
        if turns.shape[0] != route.shape[0] or not np.all(np.isfinite(turns)):
            raise InputError(f"turns: expected {route.shape[0]} finite angles (one per waypoint), got {turns.shape[0]}")
    if not np.all(np.isfinite(route)):
        raise InputError("waypoints: contain NaN or inf")
    seg_len = np.linalg.norm(np.diff(route, axis=0), axis=1)
    vertex_arc = np.concatenate([[0.0], np.cumsum(seg_len)])
    total = vertex_arc[-1]
    if total <= 0:
        raise InputError("waypoints: the route has zero length")

    # Speed as a function of arc length: smooth random variation, slower near
    # waypoints (turns). Time is the integral of ds / v; inverting it at the
    # sampling instants gives where the robot is at each sample.
    s = np.arange(0.0, total + _DS, _DS)
    s[-1] = min(s[-1], total)
    variation = np.exp(robot.speed_variation * _ar1(rng, s.size, 2.0 / _DS) - robot.speed_variation**2 / 2)
    # The slowdown at a waypoint grows with the angle turned there: none
    # where the route goes straight on (through a door), turn_slowdown for a
    # U-turn; the ends of the route count as U-turns.
    unit = np.diff(route, axis=0) / np.where(seg_len > 0, seg_len, 1.0)[:, None]
    bend = np.ones(route.shape[0])
    bend[1:-1] = np.arccos(np.clip(np.einsum("ij,ij->i", unit[:-1], unit[1:]), -1.0, 1.0)) / np.pi
    to_vertex, nearest = _nearest_gap(s, vertex_arc)
    slow = 1.0 - (1.0 - robot.turn_slowdown) * bend[nearest]
    corner = slow + (1.0 - slow) * np.clip(to_vertex / 0.4, 0.0, 1.0)
    speed = robot.speed * variation * corner
    t_of_s = np.concatenate([[0.0], np.cumsum(np.diff(s) / (0.5 * (speed[1:] + speed[:-1])))])

    # Turns in place: the robot stops at waypoint k for |turns[k]| / turn_rate
    # seconds. The clock then runs on while the driving clock stands still.
    stop = np.abs(turns) / np.deg2rad(robot.turn_rate_deg)
    stops = np.nonzero(stop > 0)[0]
    times = np.arange(0.0, t_of_s[-1] + stop.sum(), 1.0 / robot.rate_hz)
    seconds = stop[stops]
    arrive = np.interp(vertex_arc[stops], s, t_of_s)  # driving clock at each stop
    begin = arrive + np.concatenate([[0.0], np.cumsum(seconds)[:-1]])  # wall clock at each stop
    k = np.searchsorted(begin, times, side="right") - 1  # the last stop begun at each sample
    kk = np.maximum(k, 0)
    if stops.size:
        into = np.where(k >= 0, times - begin[kk], np.inf)  # seconds into that stop
        turning = into < seconds[kk]
        share = np.where(turning, into / seconds[kk], 0.0)
        drive_t = np.where(turning, arrive[kk], times - np.concatenate([[0.0], np.cumsum(seconds)])[k + 1])
    else:
        turning, share, drive_t = np.zeros(times.size, dtype=bool), np.zeros(times.size), times
    arc = np.interp(drive_t, t_of_s, s)
    true_xy = np.column_stack([np.interp(arc, vertex_arc, route[:, 0]), np.interp(arc, vertex_arc, route[:, 1])])

    # Heading: direction of the route segment (while turning in place: of the
    # segment that led there, rotated by the share of the turn done),
    # averaged over heading_smoothing seconds (unit vectors are averaged,
    # which handles the wrap-around).
    seg = np.clip(np.searchsorted(vertex_arc, arc, side="right") - 1, 0, len(seg_len) - 1)
    if stops.size:
        seg = np.where(turning, np.clip(stops[kk] - 1, 0, len(seg_len) - 1), seg)
    direction = np.diff(route, axis=0)[seg] / seg_len[seg, None]
    if stops.size:
        angle = share * turns[stops][kk]
        c, sn = np.cos(angle), np.sin(angle)
        direction = np.column_stack([c * direction[:, 0] - sn * direction[:, 1],
                                     sn * direction[:, 0] + c * direction[:, 1]])
    window = max(1, int(round(robot.heading_smoothing * robot.rate_hz)))
    if window > 1:
        kernel = np.ones(window) / window
        pad = window // 2
        padded = np.pad(direction, ((pad, window - 1 - pad), (0, 0)), mode="edge")
        direction = np.column_stack([np.convolve(padded[:, i], kernel, mode="valid") for i in range(2)])
    headings = np.arctan2(direction[:, 1], direction[:, 0])
    headings = headings + np.deg2rad(robot.heading_noise_deg) * rng.standard_normal(times.size)

    n = times.size
    drift_steps = robot.drift_time * robot.rate_hz
    offset = robot.drift * np.column_stack([_ar1(rng, n, drift_steps), _ar1(rng, n, drift_steps)])
    reported = true_xy + offset + robot.position_noise * rng.standard_normal((n, 2))
    return Motion(times, true_xy, reported, headings, route)


def _nearest_gap(s, vertex_arc):
    """Distance from each arc length in ``s`` to the nearest vertex arc length,
    and the index of that vertex."""
    k = np.clip(np.searchsorted(vertex_arc, s), 1, len(vertex_arc) - 1)
    before, after = np.abs(s - vertex_arc[k - 1]), np.abs(vertex_arc[k] - s)
    return np.minimum(before, after), np.where(before <= after, k - 1, k)

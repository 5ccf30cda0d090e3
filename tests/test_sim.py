"""Tests of the office-building simulator (semmap.sim)."""
from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from semmap.exceptions import InputError
from semmap import sim
from semmap.sim import (
    DEFAULT_CATEGORIES,
    DEFAULT_OBJECTS,
    Building,
    DetectorModel,
    Door,
    RobotModel,
    Room,
    crosses_walls,
    default_buildings,
    detect,
    edge_validity,
    invalid_edges,
    make_building,
    node_categories,
    simulate_run,
    visible_objects,
)

#: A detector without chance: every visible object is reported, nothing else.
EXACT = DetectorModel(range_m=5.0, near_m=4.9, detect_probability=1.0, false_positive_rate=0.0,
                      clutter_false_positive_rate=0.0, certainty_noise=0.0)
#: The default detector without false positives.
NO_FALSE_POSITIVES = DetectorModel(false_positive_rate=0.0, clutter_false_positive_rate=0.0)
SMALL_SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def hall_and_kitchen(door=True, objects=((5.0, 4.0),), classes=(0,)):
    """A 10 x 2 m hall (room 0) below a 10 x 4 m kitchen (room 1), door at x = 4..5."""
    rooms = [Room("hall", "corridor", 0, 0, 10, 2), Room("kitchen", "kitchen", 0, 2, 10, 6)]
    doors = [Door(4.0, 2.0, 5.0, 2.0, (0, 1))] if door else []
    return Building(rooms, doors, list(objects), list(classes), ("stove", "toaster"), ("corridor", "kitchen"),
                    spine=[(0.8, 1.0), (9.2, 1.0)])


@pytest.fixture(scope="module")
def buildings():
    return default_buildings(3)


@pytest.fixture(scope="module")
def recordings(buildings):
    return [simulate_run(b, seed=(7, i)) for i, b in enumerate(buildings)]


# ---------------------------------------------------------------- determinism
def test_same_seed_same_building_and_recording():
    a, b = make_building(5, "L"), make_building(5, "L")
    assert np.array_equal(a.walls, b.walls)
    assert np.array_equal(a.object_positions, b.object_positions)
    assert [r.rect for r in a.rooms] == [r.rect for r in b.rooms]
    ra, rb = simulate_run(a, seed=3), simulate_run(b, seed=3)
    for field in ("positions", "true_positions", "headings", "objects", "room", "category"):
        assert np.array_equal(getattr(ra, field), getattr(rb, field)), field


def test_different_run_seeds_differ_but_share_the_building():
    b = make_building(0, "linear")
    r1, r2 = simulate_run(b, seed=1), simulate_run(b, seed=2)
    assert r1.building is r2.building
    assert len(r1) != len(r2) or not np.array_equal(r1.positions, r2.positions)


def test_simulation_uses_no_global_random_state():
    np.random.seed(0)
    first = simulate_run(make_building(1, "loop"), seed=4).objects
    np.random.seed(12345)
    second = simulate_run(make_building(1, "loop"), seed=4).objects
    assert np.array_equal(first, second)


# ---------------------------------------------------------------- buildings
def test_default_buildings_differ_in_layout_and_share_categories(buildings):
    assert [b.layout for b in buildings] == ["linear", "L", "loop"]
    assert len({b.category_names for b in buildings}) == 1
    assert buildings[0].category_names == tuple(DEFAULT_CATEGORIES)
    for b in buildings:
        assert set(b.room_categories) == set(range(len(b.category_names)))
    shapes = {tuple(b.walls.ravel().round(3)) for b in buildings}
    assert len(shapes) == 3


def test_same_layout_different_seed_gives_another_building():
    a, b = make_building(0, "linear"), make_building(1, "linear")
    assert a.category_names == b.category_names
    assert a.walls.shape != b.walls.shape or not np.allclose(a.walls, b.walls)


@SMALL_SETTINGS
@given(seed=st.integers(0, 10_000), layout=st.sampled_from(sim.LAYOUTS))
def test_generated_buildings_are_consistent(seed, layout):
    b = make_building(seed, layout)
    corridor = b.category_names.index("corridor")
    # Every category of the catalogue occurs.
    assert set(b.room_categories) == set(range(len(b.category_names)))
    # Every object lies inside a room and only objects of its category's distribution appear.
    rooms_of_objects = b.room_at(b.object_positions)
    assert (rooms_of_objects >= 0).all()
    for k, room in enumerate(rooms_of_objects):
        category = DEFAULT_CATEGORIES[b.rooms[room].category]
        assert b.object_names[b.object_classes[k]] in category.objects
    # Every room but the corridors has exactly one door, and it leads to a corridor.
    for i, room in enumerate(b.rooms):
        if b.room_categories[i] == corridor:
            continue
        doors = b.doors_of(i)
        assert len(doors) == 1
        other = [r for r in b.doors[doors[0]].rooms if r != i][0]
        assert b.room_categories[other] == corridor
    # The outer boundary is closed: a segment from any room center to far away crosses a wall.
    centers = np.array([r.center for r in b.rooms])
    far = centers + np.array([1000.0, 0.0])
    assert crosses_walls(centers, far, b.walls).all()


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(building_seed=st.integers(0, 10_000), run_seed=st.integers(0, 10_000), layout=st.sampled_from(sim.LAYOUTS))
def test_runs_visit_every_room_without_crossing_walls(building_seed, run_seed, layout):
    b = make_building(building_seed, layout)
    rec = simulate_run(b, seed=run_seed)
    p = rec.true_positions
    assert not crosses_walls(p[:-1], p[1:], b.walls).any()
    assert set(rec.room.tolist()) == set(range(len(b.rooms)))
    assert np.array_equal(rec.room, b.room_at(p))  # never outside, never ambiguous
    assert ((rec.objects >= 0) & (rec.objects <= 1)).all()


def test_object_list_is_configurable():
    names = ("stove", "desk", "unicorn")
    b = make_building(2, "linear", object_names=names)
    assert b.object_names == names
    assert set(b.object_names[c] for c in b.object_classes) <= {"stove", "desk"}
    rec = simulate_run(b, seed=0, detector=NO_FALSE_POSITIVES)
    assert rec.objects.shape[1] == 3
    assert rec.object_names == names
    assert (rec.objects[:, 2] == 0).all()  # no unicorn anywhere, no false positives
    assert (rec.objects[:, :2] > 0).any()


def test_building_rejects_bad_input():
    with pytest.raises(InputError, match="layout"):
        make_building(0, "spiral")
    with pytest.raises(InputError, match="seed"):
        make_building(-1)
    with pytest.raises(InputError, match="overlap"):
        Building([Room("a", "corridor", 0, 0, 2, 2), Room("b", "corridor", 1, 1, 3, 3)], [], [], [])
    with pytest.raises(InputError, match="shared wall"):
        Building([Room("a", "corridor", 0, 0, 2, 2), Room("b", "kitchen", 2, 0, 4, 2)],
                 [Door(0.5, 2.0, 1.5, 2.0, (0, 1))], [], [])
    with pytest.raises(InputError, match="in no room"):
        Building([Room("a", "corridor", 0, 0, 2, 2)], [], [[5.0, 5.0]], [0])
    with pytest.raises(InputError, match="category_names"):
        Building([Room("a", "attic", 0, 0, 2, 2)], [], [], [])
    with pytest.raises(InputError, match="x0 < x1"):
        Room("a", "corridor", 2, 0, 1, 1)
    with pytest.raises(InputError, match="unknown categories"):
        make_building(0, required=["ballroom"])
    with pytest.raises(InputError, match="spine"):
        simulate_run(Building([Room("a", "corridor", 0, 0, 2, 2)], [], [], []), seed=0)


def test_objects_stand_along_walls_and_clear_of_doors():
    from semmap.sim.building import _DOOR_CLEARANCE, _WALL_BAND, _segment_distance

    for seed, layout in [(0, "linear"), (1, "L"), (2, "loop"), (17, "loop")]:
        b = make_building(seed, layout)
        for k, r in enumerate(b.room_at(b.object_positions)):
            room, (x, y) = b.rooms[r], b.object_positions[k]
            assert min(x - room.x0, room.x1 - x, y - room.y0, room.y1 - y) <= _WALL_BAND[1] + 1e-9
            if DEFAULT_CATEGORIES[room.category].door_width is None:
                continue  # corridors, and alcoves open over their whole width
            for d in b.doors_of(r):
                assert _segment_distance(b.object_positions[k:k + 1], b.doors[d].segment)[0] >= _DOOR_CLEARANCE


def test_rooms_hold_several_of_their_characteristic_objects():
    b = make_building(0, "linear")
    rooms = b.room_at(b.object_positions)
    for r, room in enumerate(b.rooms):
        expected = DEFAULT_CATEGORIES[room.category].objects
        if room.category == "corridor":
            assert (rooms == r).sum() <= 2  # corridors are nearly empty
            continue
        names = [b.object_names[c] for c in b.object_classes[rooms == r]]
        assert set(names) <= set(expected)
        assert len(names) >= sum(int(v) for v in expected.values())


# ---------------------------------------------------------------- robot
def test_robot_looks_around_inside_rooms_and_never_stops_in_corridors():
    b = make_building(4, "L")
    robot = RobotModel()
    rec = simulate_run(b, seed=2, robot=robot)
    step = np.linalg.norm(np.diff(rec.true_positions, axis=0), axis=1)
    stopped = np.concatenate([[False], step < 1e-9])
    corridor = b.category_names.index("corridor")
    assert stopped.mean() > 0.15
    assert not (stopped & (rec.category == corridor)).any()
    # In every room but the corridors the robot turns round on the spot at least once.
    turned = np.abs(np.diff(np.unwrap(rec.headings)))
    for r in range(len(b.rooms)):
        if b.room_categories[r] == corridor:
            continue
        in_place = stopped[1:] & stopped[:-1] & (rec.room[1:] == r)
        assert np.rad2deg(turned[in_place].sum()) > robot.look_around_deg * 0.9, b.rooms[r].name
    # Without looking around the robot never stops, and the run is shorter.
    quick = simulate_run(b, seed=2, robot=RobotModel(look_around_deg=0.0))
    assert (np.linalg.norm(np.diff(quick.true_positions, axis=0), axis=1) > 1e-9).all()
    assert len(quick) < len(rec)


def test_planned_turns_are_at_the_points_visited_inside_rooms():
    b = make_building(0, "linear")
    robot = RobotModel(look_around_deg=270.0)
    route, turns = sim.plan_route(b, np.random.default_rng(3), robot, return_turns=True)
    assert route.shape == (turns.shape[0], 2)
    assert np.array_equal(route, sim.plan_route(b, np.random.default_rng(3), robot))
    corridor = b.category_names.index("corridor")
    at = b.room_categories[b.nearest_room(route[turns != 0])]
    assert (at != corridor).all()
    assert np.allclose(np.abs(turns[turns != 0]), np.deg2rad(270.0))
    # Each room: one look just inside the door, one at every point visited.
    rooms_looked_at = set(b.nearest_room(route[turns != 0]).tolist())
    assert rooms_looked_at == {r for r in range(len(b.rooms)) if b.room_categories[r] != corridor}


def test_going_round_a_room_twice_makes_the_route_longer_but_no_turn_longer():
    b = make_building(1, "loop")
    once, t1 = sim.plan_route(b, np.random.default_rng(5), RobotModel(room_rounds=1), return_turns=True)
    twice, t2 = sim.plan_route(b, np.random.default_rng(5), RobotModel(room_rounds=2), return_turns=True)
    length = lambda r: np.linalg.norm(np.diff(r, axis=0), axis=1).sum()
    assert length(twice) > length(once) + 10.0
    assert np.isclose(np.abs(t1).sum(), np.abs(t2).sum())  # the robot looks around on the first round only


def test_turning_in_place_on_given_waypoints():
    b = hall_and_kitchen()
    robot = RobotModel(speed_variation=0.0, heading_noise_deg=0.0, turn_rate_deg=90.0, drift=0.0, position_noise=0.0)
    route = [(1.0, 1.0), (5.0, 1.0), (9.0, 1.0)]
    straight = sim.drive(b, np.random.default_rng(0), robot, waypoints=route)
    turning = sim.drive(b, np.random.default_rng(0), robot, waypoints=route, turns=[0.0, 2 * np.pi, 0.0])
    assert turning.times[-1] - straight.times[-1] == pytest.approx(4.0, abs=0.2)  # 360 degrees at 90 deg/s
    at_middle = np.linalg.norm(turning.true_positions - [5.0, 1.0], axis=1) < 1e-9
    assert at_middle.sum() == pytest.approx(4.0 * robot.rate_hz, abs=2)
    assert np.rad2deg(np.abs(np.diff(np.unwrap(turning.headings[at_middle]))).sum()) > 300


def test_false_positives_come_from_clutter():
    empty = Building([Room("hall", "corridor", 0, 0, 20, 10)], [], [], np.zeros(0, int), ("stove", "toaster"),
                     ("corridor",))
    cluttered = Building([Room("hall", "corridor", 0, 0, 20, 10)], [], [(6.0, 5.0 + 0.2 * k) for k in range(-5, 5)],
                         [0] * 10, ("stove", "toaster"), ("corridor",))
    model = DetectorModel(false_positive_rate=0.0, clutter_false_positive_rate=0.001)
    poses, heading = np.tile([[3.0, 5.0]], (20_000, 1)), np.zeros(20_000)
    toaster_empty = (detect(empty, poses, heading, np.random.default_rng(0), model)[:, 1] > 0).mean()
    toaster_cluttered = (detect(cluttered, poses, heading, np.random.default_rng(0), model)[:, 1] > 0).mean()
    assert toaster_empty == 0.0
    assert toaster_cluttered == pytest.approx(10 * 0.001, rel=0.3)


def test_recognition_falls_faster_with_the_square_of_distance():
    b = Building([Room("hall", "corridor", 0, 0, 20, 10)], [], [(10.0, 5.0)], [0], ("stove",), ("corridor",))
    rates = {}
    for falloff in (1.0, 2.0):
        model = DetectorModel(range_m=5.0, near_m=1.0, falloff=falloff, false_positive_rate=0.0,
                              clutter_false_positive_rate=0.0, threshold=0.0)
        seen = detect(b, np.tile([[7.0, 5.0]], (4000, 1)), np.zeros(4000), np.random.default_rng(0), model)
        rates[falloff] = (seen[:, 0] > 0).mean()
    # 3 m away: view quality 0.5 (linear) or 0.25 (squared)
    assert rates[1.0] == pytest.approx(0.7 * 0.5, abs=0.03)
    assert rates[2.0] == pytest.approx(0.7 * 0.25, abs=0.03)


# ---------------------------------------------------------------- recordings
def test_every_sample_has_a_valid_room_and_category(recordings):
    for rec in recordings:
        b = rec.building
        assert rec.room.shape == rec.category.shape == (len(rec),)
        assert ((rec.room >= 0) & (rec.room < len(b.rooms))).all()
        assert np.array_equal(rec.category, b.room_categories[rec.room])
        assert (b.room_at(rec.true_positions) >= 0).all()  # the robot never leaves the building
        assert rec.category_names == b.category_names and rec.object_names == b.object_names


def test_certainties_are_in_unit_interval_and_thresholded(recordings):
    threshold = DetectorModel().threshold
    for rec in recordings:
        o = rec.objects
        assert o.shape == (len(rec), len(DEFAULT_OBJECTS))
        assert ((o >= 0) & (o <= 1)).all()
        assert ((o == 0) | (o >= threshold)).all()
        # Like COLD-semCTG: most frames report nothing, some report several objects.
        empty = (o.max(axis=1) == 0).mean()
        assert 0.4 < empty < 0.95
        assert ((o > 0).sum(axis=1) >= 2).any()


def test_robot_never_drives_through_a_wall(recordings):
    for rec in recordings:
        p = rec.true_positions
        assert not crosses_walls(p[:-1], p[1:], rec.building.walls).any()


def test_sampling_rate_and_speed_are_realistic(recordings):
    for rec in recordings:
        dt = np.diff(rec.times)
        assert np.allclose(dt, 1 / RobotModel().rate_hz)
        speed = np.linalg.norm(np.diff(rec.true_positions, axis=0), axis=1) / dt
        assert 0.25 < np.median(speed) < 0.55
        assert speed.max() < 1.0
        assert speed.std() > 0.02  # the speed varies
        error = np.linalg.norm(rec.positions - rec.true_positions, axis=1)
        assert 0 < np.median(error) < 0.15  # noisy but close


def test_simulation_is_fast(buildings):
    start = time.perf_counter()
    rec = simulate_run(buildings[2], seed=0)
    elapsed = time.perf_counter() - start
    assert len(rec) > 2000
    assert elapsed < 1.0, f"{len(rec)} samples took {elapsed:.2f} s"


def test_default_recordings_are_several_runs_per_building():
    recs = sim.default_recordings(n_buildings=2, runs=2)
    assert [r.name for r in recs] == ["linear-0/run-1", "linear-0/run-2", "L-1/run-1", "L-1/run-2"]
    assert recs[0].building is recs[1].building
    assert not np.array_equal(recs[0].objects[:500], recs[1].objects[:500])


# ---------------------------------------------------------------- detector
def test_wall_occludes_and_door_does_not():
    # Both objects are 2.5 m north of the robot's line of sight region; only
    # the one behind the door gap can be seen.
    b = hall_and_kitchen(objects=[(4.5, 3.0), (7.5, 3.0)], classes=[0, 1])
    looking_north = [np.pi / 2]
    through_door = detect(b, [[4.5, 1.0]], looking_north, np.random.default_rng(0), EXACT)
    behind_wall = detect(b, [[7.5, 1.0]], looking_north, np.random.default_rng(0), EXACT)
    assert through_door[0, 0] > 0
    assert behind_wall[0, 1] == 0
    # Without the wall the second object is seen from the same pose.
    open_plan = Building([Room("hall", "corridor", 0, 0, 10, 6)], [], [(7.5, 3.0)], [1],
                         ("stove", "toaster"), ("corridor", "kitchen"))
    assert detect(open_plan, [[7.5, 1.0]], looking_north, np.random.default_rng(0), EXACT)[0, 1] > 0


def test_objects_outside_field_of_view_or_range_are_not_seen():
    b = hall_and_kitchen(objects=[(4.5, 3.0)])
    rng = np.random.default_rng(0)
    assert detect(b, [[4.5, 1.0]], [-np.pi / 2], rng, EXACT)[0, 0] == 0  # looking away
    far = Building([Room("hall", "corridor", 0, 0, 20, 2)], [], [(15.0, 1.0)], [0],
                   ("stove",), ("corridor",))
    assert detect(far, [[1.0, 1.0]], [0.0], rng, EXACT)[0, 0] == 0  # 14 m > range
    assert detect(far, [[12.0, 1.0]], [0.0], rng, EXACT)[0, 0] > 0


def test_certainty_and_detection_rate_fall_with_distance_and_angle():
    b = Building([Room("hall", "corridor", 0, 0, 20, 10)], [], [(10.0, 5.0)], [0], ("stove",), ("corridor",))
    model = DetectorModel(range_m=5.0, near_m=1.5, detect_probability=1.0, false_positive_rate=0.0,
                          clutter_false_positive_rate=0.0, certainty_noise=0.0, threshold=0.0)
    repeats = 200

    def seen(poses, headings):
        values = detect(b, np.repeat(poses, repeats, axis=0), np.repeat(headings, repeats),
                        np.random.default_rng(0), model)[:, 0].reshape(len(poses), repeats)
        return values.max(axis=1), (values > 0).mean(axis=1)  # certainty when seen, detection rate

    certainty, rate = seen([[8.0, 5.0], [7.0, 5.0], [6.0, 5.0]], [0.0] * 3)
    assert certainty[0] > certainty[1] > certainty[2] > 0
    assert rate[0] > rate[1] > rate[2] > 0
    certainty, rate = seen([[8.0, 5.0]] * 3, [0.0, 0.2, 0.4])
    assert certainty[0] > certainty[1] > certainty[2] > 0
    assert rate[0] > rate[2] > 0


@SMALL_SETTINGS
@given(
    robot=st.tuples(st.floats(0.2, 9.8), st.floats(0.2, 1.8)),
    heading=st.floats(-np.pi, np.pi),
    objects=st.lists(st.tuples(st.floats(0.3, 9.7), st.floats(2.3, 5.7)), min_size=1, max_size=8),
)
def test_nothing_is_seen_through_a_solid_wall(robot, heading, objects):
    b = hall_and_kitchen(door=False, objects=objects, classes=[0] * len(objects))
    samples, seen, _, _ = visible_objects(b, [robot], [heading])
    assert seen.size == 0


@SMALL_SETTINGS
@given(
    robot=st.tuples(st.floats(0.5, 9.5), st.floats(2.5, 5.5)),
    heading=st.floats(-np.pi, np.pi),
    objects=st.lists(st.tuples(st.floats(0.3, 9.7), st.floats(2.3, 5.7)), min_size=1, max_size=8),
)
def test_in_one_convex_room_everything_in_range_and_view_is_seen(robot, heading, objects):
    b = hall_and_kitchen(objects=objects, classes=[0] * len(objects))
    model = DetectorModel()
    _, seen, _, _ = visible_objects(b, [robot], [heading], model)
    rel = np.array(objects) - np.array(robot)
    dist = np.hypot(rel[:, 0], rel[:, 1])
    off = np.abs((np.arctan2(rel[:, 1], rel[:, 0]) - heading + np.pi) % (2 * np.pi) - np.pi)
    expected = np.nonzero((dist <= model.range_m) & (off <= np.deg2rad(model.fov_deg) / 2))[0]
    assert sorted(seen.tolist()) == expected.tolist()


def test_next_room_is_seen_through_its_door_before_entering():
    b = hall_and_kitchen(objects=[(4.5, 3.5)])
    route = [(1.0, 1.0), (4.5, 1.0), (4.5, 4.5)]  # along the hall, turn, through the door
    rec = simulate_run(b, seed=0, waypoints=route, detector=EXACT)
    entered = int(np.argmax(rec.room == 1))
    assert entered > 0 and (rec.room[:entered] == 0).all()
    assert (rec.objects[:entered, 0] > 0).any()


def test_rooms_are_seen_before_entering_in_default_buildings(buildings):
    """The transition effect: in most room entries, an object class of the room
    is already reported during the last seconds in the corridor."""
    detector = NO_FALSE_POSITIVES
    for i, b in enumerate(buildings):
        rec = simulate_run(b, seed=(1, i), detector=detector)
        corridor = b.category_names.index("corridor")
        kinds = b.room_categories[rec.room]
        entries = np.nonzero((kinds[1:] != corridor) & (kinds[:-1] == corridor))[0] + 1
        object_rooms = b.room_at(b.object_positions)
        seen_early = 0
        for t in entries:
            classes = np.unique(b.object_classes[object_rooms == rec.room[t]])
            seen_early += bool((rec.objects[max(0, t - 40):t][:, classes] > 0).any())
        assert len(entries) >= 8
        assert seen_early >= 0.7 * len(entries)


def test_detector_and_robot_models_reject_bad_parameters():
    with pytest.raises(InputError, match="fov_deg"):
        DetectorModel(fov_deg=-5)
    with pytest.raises(InputError, match="near_m"):
        DetectorModel(near_m=6.0, range_m=5.0)
    with pytest.raises(InputError, match="speed"):
        RobotModel(speed=0)
    with pytest.raises(InputError, match="visit_probability"):
        RobotModel(visit_probability=1.5)
    with pytest.raises(InputError, match="room_rounds"):
        RobotModel(room_rounds=0)
    with pytest.raises(InputError, match="turn_rate_deg"):
        RobotModel(turn_rate_deg=0.0)
    with pytest.raises(InputError, match="look_around_deg"):
        RobotModel(look_around_deg=-90.0)
    with pytest.raises(InputError, match="clutter_false_positive_rate"):
        DetectorModel(clutter_false_positive_rate=2.0)
    with pytest.raises(InputError, match="falloff"):
        DetectorModel(falloff=-1.0)
    b = hall_and_kitchen()
    with pytest.raises(InputError, match="turns"):
        sim.drive(b, np.random.default_rng(0), waypoints=[(1.0, 1.0), (5.0, 1.0)], turns=[0.0])
    with pytest.raises(InputError, match="headings"):
        detect(b, [[1.0, 1.0], [2.0, 1.0]], [0.0], np.random.default_rng(0))


# ---------------------------------------------------------------- evaluation
def test_edge_validity_on_hand_made_edges():
    b = hall_and_kitchen()
    centers = np.array([[4.5, 1.0], [4.5, 3.0], [8.0, 1.0], [8.0, 3.0], [2.0, 1.0]])
    through_door, through_wall, along_hall = [0, 1], [2, 3], [0, 4]
    assert edge_validity(centers, [through_door], b) == 1.0
    assert edge_validity(centers, [through_wall], b) == 0.0
    assert edge_validity(centers, [through_door, through_wall, along_hall, [2, 4]], b) == 0.75
    assert invalid_edges(centers, [through_door, through_wall], b).tolist() == [False, True]
    # Diagonal through the gap is still valid; diagonal past the door jamb is not.
    assert edge_validity([[4.0, 1.5], [5.0, 2.5]], [[0, 1]], b) == 1.0
    assert edge_validity([[1.0, 1.5], [6.0, 2.5]], [[0, 1]], b) == 0.0
    assert edge_validity(centers, np.zeros((0, 2), int), b) == 1.0


@SMALL_SETTINGS
@given(
    hall=st.tuples(st.floats(0.1, 9.9), st.floats(0.1, 1.9)),
    kitchen=st.tuples(st.floats(0.1, 9.9), st.floats(2.1, 5.9)),
)
def test_an_edge_between_rooms_is_valid_exactly_when_it_passes_the_door(hall, kitchen):
    b = hall_and_kitchen()  # door gap x in [4, 5] on the wall y = 2
    (x0, y0), (x1, y1) = hall, kitchen
    x_at_wall = x0 + (x1 - x0) * (2.0 - y0) / (y1 - y0)
    if abs(x_at_wall - 4.0) < 1e-6 or abs(x_at_wall - 5.0) < 1e-6:
        return  # grazing a door jamb: touching counts as crossing, skip the knife edge
    expected = 1.0 if 4.0 < x_at_wall < 5.0 else 0.0
    assert edge_validity([hall, kitchen], [[0, 1]], b) == expected
    # Edges inside one room are always valid (rooms are convex).
    assert edge_validity([hall, (9.0, 1.0), kitchen, (1.0, 5.0)], [[0, 1], [2, 3]], b) == 1.0


def test_edge_validity_rejects_bad_edges():
    b = hall_and_kitchen()
    with pytest.raises(InputError, match="node indices"):
        edge_validity([[1.0, 1.0]], [[0, 3]], b)
    with pytest.raises(InputError, match="shape"):
        edge_validity([[1.0, 1.0, 0.0]], [[0, 0]], b)


def test_node_categories_follow_the_room_of_the_center():
    b = hall_and_kitchen()
    cats = node_categories([[1.0, 1.0], [1.0, 5.0], [1.0, 6.2], [-0.1, 1.0]], b)
    assert cats.tolist() == [0, 1, 1, 0]  # the last two lie just outside: nearest room


def test_semmap_nodes_of_default_buildings_are_categorizable(recordings):
    """Like COLD's vertex files: corridor places mostly see nothing, and room
    places see their category's characteristic objects, little else."""
    topological_map = pytest.importorskip("semmap.core.topological_map")
    for rec in recordings:
        tm = topological_map.TopologicalMap(a_t=0.553947076, e=0.013933267, s_t=5)
        tm.learn_many(rec.positions, rec.objects)
        true, o = node_categories(tm.centers_, rec.building), tm.objects_
        corridor = rec.category_names.index("corridor")
        assert (o[true == corridor].max(axis=1) == 0).mean() > 0.25
        for c, name in enumerate(rec.category_names):
            if c == corridor or not (true == c).any():
                continue
            own = [rec.object_names.index(n) for n in DEFAULT_CATEGORIES[name].objects]
            rest = [i for i in range(len(rec.object_names)) if i not in own]
            assert o[true == c][:, own].mean() > 0.4, name
            assert o[true == c][:, rest].mean() < 0.06, name


def test_semmap_maps_of_default_buildings_have_valid_edges(buildings, recordings):
    """SEMMAP maps (docs/method.md, section 2) with the published parameters: ~1 m node spacing, edges through doors only."""
    topological_map = pytest.importorskip("semmap.core.topological_map")
    for rec in recordings:
        tm = topological_map.TopologicalMap(a_t=0.553947076, e=0.013933267, s_t=5)
        tm.learn_many(rec.positions, rec.objects)
        centers, edges = tm.centers_, tm.edges_
        assert edge_validity(centers, edges, rec.building) >= 0.99
        lengths = np.linalg.norm(centers[edges[:, 0]] - centers[edges[:, 1]], axis=1)
        assert 0.8 < np.median(lengths) < 1.4

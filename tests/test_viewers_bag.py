"""The issue's "done" case: a ROS 2 bag of a robot tour goes in, one ``semmap map``
command, and an MCAP (with the camera images) and a ROS 2 bag of markers come out
that decode with the official schemas and show the same map as the saved model.

The tour, the bag and the small prototype recognizer are those of
``test_map_command`` (synthetic rooms; a ShuffleNet whose classifier knows them).
"""
from __future__ import annotations

import io
from fractions import Fraction

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("torchvision")
pytest.importorskip("foxglove")
Image = pytest.importorskip("PIL.Image")

from test_map_command import FAST, fast_weights, one_torch_thread, tour, tour_bag  # noqa: E402,F401  (fixtures)
from test_sources import BASE_TIME  # noqa: E402
from test_viewers import (  # noqa: E402
    check_marker_array,
    check_scene_update,
    expected_map,
    of_topic,
    read_mcap,
    read_ros2_bag,
)

from semmap import SemanticMapper  # noqa: E402
from semmap.cli import main  # noqa: E402


def test_a_bag_goes_in_and_an_mcap_and_a_ros2_bag_come_out(tmp_path, capsys, fast_weights):  # noqa: F811
    positions = tour(lanes=1, length=8.0)  # 81 poses and images, 0.1 s apart
    bag = tour_bag(tmp_path / "tour", 2, positions, image_kind="compressed", fmt="jpeg")
    out = tmp_path / "out"
    code = main(["map", "--bag", str(bag), "--recognizer", FAST, "--weights", str(fast_weights),
                 "--out", str(out), "--mcap", str(tmp_path / "tour.mcap"), "--mcap-images",
                 "--ros2-bag", str(tmp_path / "markers")])
    stdout, stderr = capsys.readouterr()
    assert code == 0, stderr
    sm = SemanticMapper.load(out / "model.semmap")
    want = expected_map(sm, "tour")
    assert len(want["centers"]) >= 6 and len(set(want["categories"])) >= 2
    stamps = [round(Fraction(BASE_TIME + round(k * 0.1, 9)) * 10 ** 9) for k in range(len(positions))]

    messages = read_mcap(tmp_path / "tour.mcap")
    poses = of_topic(messages, "/semmap/pose")
    assert [t for t, _ in poses] == stamps  # every image's own stamp
    np.testing.assert_allclose([(p.pose.position.x, p.pose.position.y) for _, p in poses], positions, atol=1e-9)
    images = of_topic(messages, "/semmap/image")
    assert [t for t, _ in images] == stamps
    for _, image in images[:3]:
        assert image.format == "jpeg"
        with Image.open(io.BytesIO(image.data)) as decoded:
            assert decoded.format == "JPEG" and decoded.size == (64, 64)
    maps = of_topic(messages, "/semmap/map")
    assert len(maps) >= 3 and maps[-1][0] == stamps[-1]
    check_scene_update(maps[-1][1], want)

    arrays = of_topic(read_ros2_bag(tmp_path / "markers"), "/semmap/markers")
    assert [t for t, _ in arrays] == [t for t, _ in maps]
    check_marker_array(arrays[-1][1], want)

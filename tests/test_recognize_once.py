"""Recognize once, map many times: ``semmap map`` keeps the recognized certainties,
``semmap recognize`` writes only them, ``--vectors`` maps them again to the very same
model; ``--every`` / ``--max-rate`` subsample frames by time stamp."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("torch")
pytest.importorskip("rosbags")

from test_map_command import FAST, fast_weights, one_torch_thread, tour, tour_bag  # noqa: E402,F401  (fixtures)

from semmap import SemanticMapper  # noqa: E402
from semmap.cli import main  # noqa: E402
from semmap.io.sources import Frame, ObjectVectorSource, subsample  # noqa: E402


def cli(capsys, *argv) -> tuple[int, str, str]:
    capsys.readouterr()
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse's own checks of the numbers
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def assert_same_model(a: SemanticMapper, b: SemanticMapper) -> None:
    assert list(a.maps_) == list(b.maps_)
    for name in a.maps_:
        for key, value in a.maps_[name].get_state().items():
            other = b.maps_[name].get_state()[key]
            assert value.dtype == other.dtype and value.tobytes() == other.tobytes(), (name, key)
    for key, value in a.model_.get_state().items():
        other = b.model_.get_state()[key]
        assert value.dtype == other.dtype and value.tobytes() == other.tobytes(), key


def test_map_keeps_the_certainties_and_remapping_them_gives_the_same_model(tmp_path, capsys, fast_weights):
    bag = tour_bag(tmp_path / "tour", 2, tour())
    recognizer = ["--recognizer", FAST, "--weights", fast_weights]
    code, out, err = cli(capsys, "map", "--bag", bag, *recognizer, "--out", tmp_path / "images")
    assert code == 0, err
    table = tmp_path / "images" / "recognized.csv"
    assert f"to {table}" in out and "--vectors" in out
    source = ObjectVectorSource(table)
    assert len(source) == len(tour()) and source.object_names[0] == "window_shade"
    assert np.all(np.diff(source.times) > 0)  # the bag's stamps, not row numbers

    code, out, err = cli(capsys, "map", "--vectors", table, "--environment", "tour", "--out", tmp_path / "vectors")
    assert code == 0, err
    assert not (tmp_path / "vectors" / "recognized.csv").exists()  # nothing recognized: nothing to keep
    assert_same_model(SemanticMapper.load(tmp_path / "images" / "model.semmap"),
                      SemanticMapper.load(tmp_path / "vectors" / "model.semmap"))

    # ``semmap recognize`` writes the same table, and nothing else
    code, out, err = cli(capsys, "recognize", bag, *recognizer, "--out", tmp_path / "only" / "tour.csv")
    assert code == 0, err
    assert (tmp_path / "only" / "tour.csv").read_text() == table.read_text()
    assert sorted(p.name for p in (tmp_path / "only").iterdir()) == ["tour.csv"]


def test_every_and_max_rate_subsample_by_time_stamp(tmp_path, capsys, fast_weights):
    positions = tour(lanes=1, length=3.0)  # 31 frames at 10 Hz
    bag = tour_bag(tmp_path / "tour", 2, positions)
    recognizer = ["--recognizer", FAST, "--weights", fast_weights]
    code, out, err = cli(capsys, "recognize", bag, *recognizer, "--max-rate", 2, "--out", tmp_path / "a.csv")
    assert code == 0, err
    times = ObjectVectorSource(tmp_path / "a.csv").times
    np.testing.assert_allclose(times - times[0], np.arange(0.0, 3.01, 0.5), atol=1e-9)
    code, out, err = cli(capsys, "map", "--bag", bag, *recognizer, "--every", 0.5, "--out", tmp_path / "m")
    assert code == 0, err
    assert (tmp_path / "m" / "recognized.csv").read_text() == (tmp_path / "a.csv").read_text()
    assert "tour: 31 frames read" in out  # the reader read them all; 7 were recognized and mapped


def test_recognize_errors_leave_files_alone(tmp_path, capsys, fast_weights):
    bag = tour_bag(tmp_path / "tour", 2, tour(lanes=1, length=1.0))
    target = tmp_path / "kept.csv"
    target.write_text("someone's table\n")
    recognizer = ["--recognizer", FAST, "--weights", fast_weights]
    for extra, message in ((["--max-rate", 0], "--max-rate: must be a positive number"),
                           (["--every", -1], "--every: must be a positive number"),
                           (["--every", 1, "--max-rate", 2], "not allowed with argument"),
                           (["--image-topic", "/nope"], "image topic '/nope' is not in the bag"),
                           (["--runtime", "onnxruntime", "--device", "cuda"], "device")):
        code, out, err = cli(capsys, "recognize", bag, *recognizer, *extra, "--out", target)
        assert code == 2, (extra, err)
        assert "semmap" in err and "error: " in err and message in err, err
        assert target.read_text() == "someone's table\n"
        assert not (tmp_path / "kept.csv.part").exists()
    code, out, err = cli(capsys, "recognize", tmp_path / "missing.bag", *recognizer, "--out", target)
    assert code == 2 and "semmap: error:" in err


@given(st.lists(st.floats(0.0, 100.0), min_size=0, max_size=40).map(sorted), st.floats(0.0, 5.0))
def test_subsample_keeps_frames_every_seconds_apart(stamps, every):
    frames = [Frame(t, np.zeros(2)) for t in stamps]
    kept = [f.timestamp for f in subsample(frames, every)]
    if stamps:
        assert kept[0] == stamps[0]
    assert all(b - a >= every - 1e-6 for a, b in zip(kept, kept[1:]))
    # every dropped frame is closer than ``every`` to the last kept one before it
    for t in stamps:
        before = [k for k in kept if k <= t]
        assert t in kept or t - before[-1] < every - 1e-6

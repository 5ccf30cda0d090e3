"""End-to-end tests of ``semmap map``: bag / image folder / vector file -> saved model + figure.

Every input is made here: ROS 1 and ROS 2 bags are written with rosbags' own writers
(helpers from ``test_sources``), image folders with PIL, pose and vector tables as CSV.
Pretrained weights cannot be downloaded here, so weights files are made here too:

* a default-initialised Inception-v3 (the published recognizer), used once, for the
  "ROS 2 tour + Inception-v3 weights -> model and figure" case;
* a small ShuffleNet-v2 (``--recognizer shufflenet_v2_x0_5``, 5-10 ms per image on
  one CPU thread) whose classifier is a nearest-prototype one built from the synthetic room
  images: each room gets three COLD objects, so the object vectors, and thus the
  place categories, depend on the room as a trained network's would.

The robot tours move 0.1 m per frame through three 4 m "rooms" (one colour and
texture each); with SEMMAP's a_t = 0.5539 a node is made about every 0.9 m.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
torchvision = pytest.importorskip("torchvision")
Image = pytest.importorskip("PIL.Image")
pytest.importorskip("rosbags")

from test_sources import (  # noqa: E402  (helpers only: no test_* names are imported)
    COMPRESSED,
    ODOM,
    POSE,
    RAW,
    ROS1,
    ROS2,
    Messages,
    png_bytes,
    write_bag,
)

from semmap import SemanticMapper  # noqa: E402
from semmap.cli import main  # noqa: E402
from semmap.recognition import COLD_OBJECTS  # noqa: E402

SIZE = 64
ROOM_LENGTH = 4.0
FAST = "shufflenet_v2_x0_5"
#: The COLD objects the prototype classifier reports in each room.
ROOM_OBJECTS = (("stove", "microwave", "toaster"),
                ("desk", "monitor", "bookcase"),
                ("washbasin", "toilet_seat", "soap_dispenser"))


# --------------------------------------------------------------------------- synthetic world


def room_of(x: float) -> int:
    return int(min(max(x // ROOM_LENGTH, 0), 2))


def room_image(room: int, index: int) -> np.ndarray:
    """A 64x64 RGB view of a room: red stripes, green checkerboard or blue diagonals,
    with per-frame noise."""
    rng = np.random.default_rng(1000 * room + index)
    yy, xx = np.mgrid[0:SIZE, 0:SIZE]
    flat = np.zeros_like(xx)
    if room == 0:
        base = np.stack([200 + flat, 40 + 40 * ((yy // 8) % 2), 30 + flat], axis=-1)
    elif room == 1:
        base = np.stack([30 + flat, 60 + 150 * (((xx // 8) + (yy // 8)) % 2), 40 + flat], axis=-1)
    else:
        base = np.stack([20 + flat, 40 + flat, 120 + 100 * ((xx + yy) % 16 < 8)], axis=-1)
    return np.clip(base + rng.integers(-20, 21, size=base.shape), 0, 255).astype(np.uint8)


def tour(step: float = 0.1, lanes: int = 2, length: float = 3 * ROOM_LENGTH) -> np.ndarray:
    """Positions ``(k, 2)``: along y=0 through the three rooms, over 1.5 m, and back."""
    out = np.arange(0.0, length + 1e-9, step)
    points = [np.column_stack([out, np.zeros_like(out)])]
    if lanes > 1:
        side = np.arange(step, 1.5 + 1e-9, step)
        points.append(np.column_stack([np.full_like(side, out[-1]), side]))
        back = out[::-1][1:]
        points.append(np.column_stack([back, np.full_like(back, 1.5)]))
    return np.round(np.concatenate(points), 9)


def tour_bag(path: Path, ros: int, positions: np.ndarray, *, image_kind: str = "raw",
             pose_kind: str = "odometry", dt: float = 0.1, image_every: int = 1,
             fmt: str = "png", rooms=(0, 1, 2), edit=None) -> Path:
    """A bag of a tour: a pose every ``dt`` seconds and an image every ``image_every``
    poses, at the same stamp. ``rooms`` maps room index -> the room whose look it has.
    ``edit(records)`` may change the records before writing."""
    make = Messages(ROS1 if ros == 1 else ROS2)
    pose_type, build_pose = {"odometry": (ODOM, make.odometry), "pose": (POSE, make.pose_stamped)}[pose_kind]
    records = []
    for k, (x, y) in enumerate(positions):
        t = round(k * dt, 9)
        records.append(("/odom", pose_type, t, build_pose(t, float(x), float(y))))
        if k % image_every == 0:
            pixels = room_image(rooms[room_of(x)], k)
            if image_kind == "raw":
                records.append(("/camera/image", RAW, t, make.raw_image(t, pixels)))
            else:
                buffer = png_bytes(pixels) if fmt == "png" else jpeg_bytes(pixels)
                records.append(("/camera/image/compressed", COMPRESSED, t, make.compressed_image(t, buffer, fmt)))
    if edit is not None:
        edit(records)
    return write_bag(path, ros, records)


def jpeg_bytes(pixels: np.ndarray) -> bytes:
    import io

    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="JPEG", quality=90)
    return buffer.getvalue()


def vector_rows(positions: np.ndarray, rooms=(0, 1, 2)) -> np.ndarray:
    """Object certainties ``(k, 18)`` of the prototype classifier's kind, per room."""
    names = list(COLD_OBJECTS)
    rows = np.zeros((len(positions), len(names)))
    for k, (x, _) in enumerate(positions):
        for name in ROOM_OBJECTS[rooms[room_of(x)]]:
            rows[k, names.index(name)] = 0.3 + 0.03 * ((k * 7 + names.index(name)) % 5) / 4
    return rows


def write_vectors_csv(path: Path, positions: np.ndarray, objects: np.ndarray, names) -> Path:
    lines = ["x,y," + ",".join(names)]
    lines += [f"{x:.6f},{y:.6f}," + ",".join(f"{v:.6f}" for v in row) for (x, y), row in zip(positions, objects)]
    path.write_text("\n".join(lines) + "\n")
    return path


# --------------------------------------------------------------------------- weights files


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread():
    """The CLI runs in this process; on a shared CPU one intra-op thread is faster."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)



def _prepare(name: str):
    preprocess = torchvision.models.get_model_weights(name).DEFAULT.transforms()
    return lambda images: torch.stack([preprocess(torch.from_numpy(im).permute(2, 0, 1)) for im in images])


@pytest.fixture(scope="module")
def fast_weights(tmp_path_factory) -> Path:
    """ShuffleNet-v2 x0.5: random convolutions, batch-norm statistics of the room images,
    and a nearest-prototype classifier: object o of room r gets the logit
    ``-scale * ||f - mu_r||^2`` (up to a term common to all classes), every other
    ImageNet class a logit of -50."""
    torch.manual_seed(0)
    model = torchvision.models.get_model(FAST, weights=None)
    prepare = _prepare(FAST)
    for module in model.modules():
        if isinstance(module, torch.nn.BatchNorm2d):
            module.momentum = None  # running statistics := those of the calibration batch
    model.train()
    with torch.no_grad():
        model(prepare([room_image(r, k) for r in range(3) for k in range(4)]))
    model.eval()
    fc, model.fc = model.fc, torch.nn.Identity()
    with torch.no_grad():
        mus = torch.stack([model(prepare([room_image(r, 100 + k) for k in range(4)])).mean(0) for r in range(3)])
        scale = 10.0 / float(torch.cdist(mus, mus).max()) ** 2
        fc.weight.zero_()
        fc.bias.fill_(-50.0)
        for r, objects in enumerate(ROOM_OBJECTS):
            for name in objects:
                fc.weight[COLD_OBJECTS[name]] = 2 * scale * mus[r]
                fc.bias[COLD_OBJECTS[name]] = -scale * float(mus[r] @ mus[r])
    model.fc = fc
    path = tmp_path_factory.mktemp("weights") / "shufflenet_rooms.pt"
    torch.save(model.state_dict(), path)
    return path


@pytest.fixture(scope="module")
def inception_weights(tmp_path_factory) -> Path:
    """A plain state_dict of a default-initialised torchvision Inception-v3."""
    torch.manual_seed(0)
    model = torchvision.models.inception_v3(weights=None, aux_logits=True, init_weights=True)
    path = tmp_path_factory.mktemp("weights") / "inception_v3_random.pth"
    torch.save(model.state_dict(), path)
    return path


# --------------------------------------------------------------------------- running the CLI


def run(capsys, *argv) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main(["map", *[str(a) for a in argv]])
    out, err = capsys.readouterr()
    return code, out, err


def summary_line(out: str, env: str) -> str:
    [line] = [ln for ln in out.splitlines() if ln.startswith(f"{env}: ")]
    return line


def check_outputs(out_dir: Path, model_path: Path | None = None) -> SemanticMapper:
    model_path = model_path or out_dir / "model.semmap"
    assert model_path.is_file()
    figure = out_dir / "semantic_map.png"
    assert figure.is_file() and figure.stat().st_size > 10_000
    with Image.open(figure) as img:
        assert img.width > 300 and img.height > 200  # cropped tight: a straight tour is a wide, low figure
        pixels = np.asarray(img.convert("RGB")).reshape(-1, 3)
        assert len(np.unique(pixels, axis=0)) > 5  # not a blank canvas
    return SemanticMapper.load(model_path)


# --------------------------------------------------------------------------- bags end to end


def test_ros2_tour_with_inception_v3_weights_gives_model_and_figure(tmp_path, capsys, inception_weights):
    """The issue's "done" case: a ROS 2 bag of a robot tour + Inception-v3 weights ->
    one ``semmap map`` command -> saved model and semantic map figure. Odometry at
    10 Hz, JPEG images at 1 Hz (0.6 m apart, poses interpolated at image stamps)."""
    positions = tour(step=0.1, lanes=1, length=9.0)[:91]  # 9 m, 91 poses
    bag = tour_bag(tmp_path / "tour", 2, positions, image_kind="compressed", fmt="jpeg", image_every=6)
    out = tmp_path / "out"
    code, stdout, stderr = run(capsys, "--bag", bag, "--weights", inception_weights, "--out", out)
    assert code == 0, stderr
    line = summary_line(stdout, "tour")
    assert line.startswith("tour: 16 frames read, 0 skipped by the reader, 0 rejected;")
    sm = check_outputs(out)
    assert list(sm.maps_) == ["tour"]
    m = sm.maps_["tour"]
    assert m.n_nodes >= 5 and m.n_edges >= m.n_nodes - 1
    assert f"{m.n_nodes} nodes, {m.n_edges} edges" in line
    assert tuple(sm.object_names) == tuple(COLD_OBJECTS)  # Inception-v3's 18 COLD classes by default
    assert sm.n_transitions_ >= m.n_nodes - 1 and sm.model_.n_clusters_ >= 1
    # node centers lie on the driven line
    assert np.all(np.abs(m.centers_[:, 1]) < 1e-9) and m.centers_[:, 0].max() > 7.0


def test_ros2_tour_then_ros1_building_continues_the_model(tmp_path, capsys, fast_weights):
    positions = tour()  # 256 frames, 0.1 m apart, out and back through the three rooms
    first = tour_bag(tmp_path / "tour", 2, positions)  # raw rgb8 + Odometry, sqlite3
    out1 = tmp_path / "out1"
    code, stdout, stderr = run(capsys, "--bag", first, "--recognizer", FAST, "--weights", fast_weights,
                               "--out", out1)
    assert code == 0, stderr
    assert summary_line(stdout, "tour").startswith(f"tour: {len(positions)} frames read, 0 skipped by the reader, "
                                                    "0 rejected;")
    sm1 = check_outputs(out1)
    m1 = sm1.maps_["tour"]
    assert list(sm1.maps_) == ["tour"]
    # ~12 m out and back on two lanes 1.5 m apart: nodes about 0.9-1.2 m apart
    assert 15 <= m1.n_nodes <= 40 and m1.n_edges >= m1.n_nodes - 1
    # The nodes of each room carry that room's objects, and the rooms get categories of their own.
    # (Nodes within 1 m of a doorway may have seen both rooms.)
    names = list(COLD_OBJECTS)
    x = m1.centers_[:, 0]
    rooms = np.array([room_of(v) for v in x])
    deep = np.abs(x - ROOM_LENGTH * np.round(x / ROOM_LENGTH)) > 1.0
    for r, objects in enumerate(ROOM_OBJECTS):
        columns = [names.index(o) for o in objects]
        inside = m1.objects_[(rooms == r) & deep]
        assert len(inside) >= 2, r
        assert inside[:, columns].min() > 0.2, r
        assert inside[:, columns].min() > 3 * np.delete(inside, columns, axis=1).max(), r
    categories = sm1.categories("tour")
    assert len(set(categories.tolist())) >= 2
    assert sm1.model_.n_clusters_ >= 2

    # A second building, recorded with ROS 1 (PoseStamped, PNG images), rooms in another order.
    second = tour_bag(tmp_path / "building2.bag", 1, tour(lanes=1, length=8.0), image_kind="compressed",
                      pose_kind="pose", rooms=(2, 0, 1))
    out2 = tmp_path / "out2"
    model = out1 / "model.semmap"
    code, stdout, stderr = run(capsys, "--bag", second, "--recognizer", FAST, "--weights", fast_weights,
                               "--model", model, "--environment", "lab2", "--out", out2)
    assert code == 0, stderr
    assert f"continuing {model}" in stdout and "environments ['tour']" in stdout
    assert summary_line(stdout, "lab2").startswith("lab2: 81 frames read, 0 skipped by the reader, 0 rejected;")
    sm2 = check_outputs(out2, model)
    assert not (out2 / "model.semmap").exists()  # --model names the file that is continued and saved
    assert list(sm2.maps_) == ["tour", "lab2"]
    # the first environment is kept exactly; the place model went on learning
    for key, value in m1.get_state().items():
        np.testing.assert_array_equal(sm2.maps_["tour"].get_state()[key], value, err_msg=key)
    assert sm2.maps_["lab2"].n_nodes >= 6
    assert sm2.n_transitions_ >= sm1.n_transitions_ + sm2.maps_["lab2"].n_nodes - 1
    assert sm2.environment_ == "lab2"
    assert len(sm2.categories("tour")) == m1.n_nodes


def test_default_model_in_out_dir_is_continued_and_same_environment_switched_to(tmp_path, capsys, fast_weights):
    bag = tour_bag(tmp_path / "walk", 2, tour(lanes=1, length=5.0))
    out = tmp_path / "out"
    assert run(capsys, "--bag", bag, "--recognizer", FAST, "--weights", fast_weights, "--out", out)[0] == 0
    n1 = SemanticMapper.load(out / "model.semmap").n_transitions_
    # A second run over the same out dir continues OUT/model.semmap, in the environment of
    # the same name (the input's name), and says so.
    code, stdout, _ = run(capsys, "--bag", bag, "--recognizer", FAST, "--weights", fast_weights, "--out", out)
    assert code == 0 and "continuing" in stdout
    sm = SemanticMapper.load(out / "model.semmap")
    assert list(sm.maps_) == ["walk"] and sm.n_transitions_ >= n1


# --------------------------------------------------------------------------- image folders


def image_folder(tmp_path: Path, positions: np.ndarray, dt: float = 0.5, corrupt=(), pose_dt: float = 0.1,
                 drop=None) -> tuple[Path, Path]:
    """Images named by their timestamps (``t<time>.png``) and a pose table sampled
    every ``pose_dt`` (denser than the images, so positions are interpolated).
    ``drop(t)`` removes pose rows."""
    folder = tmp_path / "images"
    folder.mkdir()
    times = np.arange(len(positions)) * dt
    for k, ((x, _), t) in enumerate(zip(positions, times)):
        path = folder / f"t{t:.3f}.png"
        if k in corrupt:
            path.write_bytes(b"\x89PNG\r\n\x1a\n not really a PNG")
        else:
            Image.fromarray(room_image(room_of(x), k)).save(path)
    pose_times = np.round(np.arange(0.0, times[-1] + 1e-9, pose_dt), 9)
    px = np.interp(pose_times, times, positions[:, 0])
    py = np.interp(pose_times, times, positions[:, 1])
    rows = [f"{t:.3f},{x:.6f},{y:.6f}" for t, x, y in zip(pose_times, px, py) if drop is None or not drop(t)]
    poses = tmp_path / "poses.csv"
    poses.write_text("timestamp,x,y\n" + "\n".join(rows) + "\n")
    return folder, poses


def test_image_folder_with_pose_csv(tmp_path, capsys, fast_weights):
    positions = tour(step=0.5, lanes=1, length=12.0)  # 25 images, 0.5 m apart
    folder, poses = image_folder(tmp_path, positions)
    out = tmp_path / "out"
    code, stdout, stderr = run(capsys, "--images", folder, "--poses", poses, "--recognizer", FAST,
                               "--weights", fast_weights, "--environment", "office", "--out", out)
    assert code == 0, stderr
    assert summary_line(stdout, "office").startswith("office: 25 frames read, 0 skipped by the reader, 0 rejected;")
    sm = check_outputs(out)
    m = sm.maps_["office"]
    assert m.n_nodes >= 8 and m.n_edges == m.n_nodes - 1  # a straight line: a chain
    np.testing.assert_allclose(m.centers_[:, 1], 0.0, atol=1e-9)
    assert len(set(sm.categories("office").tolist())) >= 2


def test_image_folder_unreadable_image_is_skipped_and_counted(tmp_path, capsys, caplog, fast_weights):
    positions = tour(step=0.5, lanes=1, length=6.0)  # 13 images
    folder, poses = image_folder(tmp_path, positions, corrupt={4})
    out = tmp_path / "out"
    code, stdout, stderr = run(capsys, "--images", folder, "--poses", poses, "--recognizer", FAST,
                               "--weights", fast_weights, "--out", out)
    assert code == 0, stderr
    assert summary_line(stdout, "images").startswith(
        "images: 12 frames read, 1 skipped by the reader ({'unreadable image': 1}), 0 rejected;")
    assert "t2.000.png" in caplog.text  # the skipped file is named in the log
    assert SemanticMapper.load(out / "model.semmap").maps_["images"].n_nodes >= 3


def test_image_folder_pose_table_with_a_gap(tmp_path, capsys, fast_weights):
    """An image inside a pose gap longer than --max-gap has no position: a clear error
    naming the image and the gap (the documented behaviour of image folders); a larger
    --max-gap interpolates across it."""
    positions = tour(step=0.5, lanes=1, length=6.0)  # images every 0.5 s, t = 0 .. 6
    folder, poses = image_folder(tmp_path, positions, drop=lambda t: 2.05 < t < 4.95)  # 3 s gap
    out = tmp_path / "out"
    args = ["--images", folder, "--poses", poses, "--recognizer", FAST, "--weights", fast_weights, "--out", out]
    code, stdout, stderr = run(capsys, *args)
    assert code == 2
    assert "semmap: error:" in stderr and "t2.500.png" in stderr
    assert "gap of 3 between poses at 2 and 5 (--max-gap 1)" in stderr  # the option the person typed
    assert not (out / "model.semmap").exists()
    code, stdout, stderr = run(capsys, *args, "--max-gap", "3.5")
    assert code == 0, stderr
    assert "images: 13 frames read" in stdout


# --------------------------------------------------------------------------- vector files


def test_vector_csv_and_configs(tmp_path, capsys):
    positions = tour()
    csv = write_vectors_csv(tmp_path / "walk.csv", positions, vector_rows(positions), list(COLD_OBJECTS))
    out = tmp_path / "a"
    code, stdout, stderr = run(capsys, "--vectors", csv, "--out", out)
    assert code == 0, stderr
    line = summary_line(stdout, "walk")
    assert line.startswith(f"walk: {len(positions)} frames read, 0 skipped by the reader, 0 rejected;")
    sm = check_outputs(out)
    m = sm.maps_["walk"]
    assert 15 <= m.n_nodes <= 40 and m.n_edges >= m.n_nodes - 1
    assert tuple(sm.object_names) == tuple(COLD_OBJECTS)
    assert sm.config_.name == "A"
    assert len(set(sm.categories("walk").tolist())) >= 2
    # --config B and --config FILE
    code, _, stderr = run(capsys, "--vectors", csv, "--config", "B", "--out", tmp_path / "b")
    assert code == 0, stderr
    sm_b = SemanticMapper.load(tmp_path / "b" / "model.semmap")
    assert sm_b.config_.name == "B" and sm_b.config_.semmap["s_t"] == 7
    assert sm_b.maps_["walk"].n_nodes == m.n_nodes  # same SEMMAP a_t and e
    config = tmp_path / "mine.json"
    config.write_text(json.dumps({"base": "A", "semmap": {"a_t": 0.3}}))
    code, _, stderr = run(capsys, "--vectors", csv, "--config", config, "--out", tmp_path / "c")
    assert code == 0, stderr
    sm_c = SemanticMapper.load(tmp_path / "c" / "model.semmap")
    assert sm_c.config_.semmap["a_t"] == 0.3
    assert sm_c.maps_["walk"].n_nodes < m.n_nodes  # lower threshold: nodes further apart
    code, _, stderr = run(capsys, "--vectors", csv, "--config", tmp_path / "none.json", "--out", tmp_path / "d")
    assert code == 2 and "unknown configuration" in stderr


def test_the_figure_drawn_by_the_second_process_is_the_one_drawn_here(tmp_path, capsys, monkeypatch):
    """`semmap map` draws its figure in a second process (started first, so that its
    matplotlib import overlaps the command's own); where that process cannot start
    (or matplotlib is imported already), the command draws it itself: the same bytes."""
    import os
    import subprocess
    import sys

    positions = tour()
    csv = write_vectors_csv(tmp_path / "walk.csv", positions, vector_rows(positions), list(COLD_OBJECTS))
    # a fresh process: no matplotlib yet, so the second process draws
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    subprocess.run([sys.executable, "-m", "semmap.cli", "map", "--vectors", str(csv), "--out", str(tmp_path / "worker")],
                   env=env, check=True, capture_output=True, timeout=300)

    def no_process(*args, **kwargs):
        raise OSError("no second process here")

    monkeypatch.setattr(subprocess, "Popen", no_process)
    code, stdout, _ = run(capsys, "--vectors", csv, "--out", tmp_path / "here")
    assert code == 0 and f"and {tmp_path / 'here' / 'semantic_map.png'}" in stdout
    png = "semantic_map.png"
    assert (tmp_path / "worker" / png).read_bytes() == (tmp_path / "here" / png).read_bytes()
    assert not list(tmp_path.rglob("*.part"))


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="needs Linux /proc")
def test_a_failed_map_leaves_no_figure_process(tmp_path):
    """The figure's process starts before the input is read; a command that then
    fails (here: a vector file without its columns) stops it."""
    import os
    import subprocess
    import sys
    import uuid

    tag = uuid.uuid4().hex
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n0,0\n")
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1]), "SEMMAP_TEST_TAG": tag}
    done = subprocess.run([sys.executable, "-m", "semmap.cli", "map", "--vectors", str(bad),
                           "--out", str(tmp_path / "out")], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stderr.startswith("semmap: error: ") and done.stderr.count("\n") == 1
    left = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and f"SEMMAP_TEST_TAG={tag}".encode() in (proc / "environ").read_bytes():
                left.append((proc / "cmdline").read_bytes())
        except OSError:
            pass
    assert left == []


def test_vector_model_continued_with_a_bag(tmp_path, capsys, fast_weights):
    """A model learned from object vectors with the 18 COLD objects goes on learning from
    images: the recognizer reports the same 18 objects."""
    positions = tour(lanes=1)
    csv = write_vectors_csv(tmp_path / "vectors.csv", positions, vector_rows(positions), list(COLD_OBJECTS))
    out = tmp_path / "out"
    assert run(capsys, "--vectors", csv, "--out", out)[0] == 0
    before = SemanticMapper.load(out / "model.semmap")
    bag = tour_bag(tmp_path / "robot", 2, tour(lanes=1, length=8.0), rooms=(1, 2, 0))
    code, stdout, stderr = run(capsys, "--bag", bag, "--recognizer", FAST, "--weights", fast_weights, "--out", out)
    assert code == 0, stderr
    assert "robot: 81 frames read, 0 skipped by the reader, 0 rejected;" in stdout
    after = SemanticMapper.load(out / "model.semmap")
    assert list(after.maps_) == ["vectors", "robot"]
    assert after.n_transitions_ > before.n_transitions_


def test_vector_model_with_other_objects_is_not_continued_from_images(tmp_path, capsys, fast_weights):
    positions = tour(lanes=1, length=4.0)
    csv = write_vectors_csv(tmp_path / "three.csv", positions, vector_rows(positions)[:, :3], ["a", "b", "c"])
    out = tmp_path / "out"
    assert run(capsys, "--vectors", csv, "--out", out)[0] == 0
    saved = (out / "model.semmap").read_bytes()
    bag = tour_bag(tmp_path / "robot", 2, tour(lanes=1, length=3.0))
    code, stdout, stderr = run(capsys, "--bag", bag, "--recognizer", FAST, "--weights", fast_weights, "--out", out)
    assert code == 2
    assert "semmap: error:" in stderr and "objects" in stderr and "['a', 'b', 'c']" in stderr
    assert (out / "model.semmap").read_bytes() == saved


def test_cold_semctg_arff_gives_the_reference_node_count(tmp_path, capsys, cold_dir):
    from scipy.io import arff

    name = "freiburg_1_cloudy_1_20_semCTG"
    path = cold_dir / "paths" / f"path_cold_{name}.arff"
    vertices, _ = arff.loadarff(str(cold_dir / "vertices" / f"vertices_cold_{name}.arff"))
    out = tmp_path / "out"
    code, stdout, stderr = run(capsys, "--vectors", path, "--environment", "freiburg", "--out", out)
    assert code == 0, stderr
    sm = check_outputs(out)
    assert sm.maps_["freiburg"].n_nodes == len(vertices)
    assert f"{len(vertices)} nodes" in summary_line(stdout, "freiburg")
    assert len(sm.object_names) == 18 and sm.object_names[0] == "window_shade"


# --------------------------------------------------------------------------- broken inputs


@pytest.fixture
def small_bag(tmp_path) -> Path:
    return tour_bag(tmp_path / "small", 2, tour(lanes=1, length=3.0))


def test_missing_topic(tmp_path, capsys, small_bag, fast_weights):
    common = ["--recognizer", FAST, "--weights", fast_weights, "--out", tmp_path / "out"]
    code, _, stderr = run(capsys, "--bag", small_bag, "--image-topic", "/nope", *common)
    assert code == 2
    assert "semmap: error:" in stderr and "image topic '/nope' is not in the bag" in stderr
    assert "/camera/image (sensor_msgs/msg/Image)" in stderr  # lists what there is
    code, _, stderr = run(capsys, "--bag", small_bag, "--pose-topic", "/camera/image", *common)
    assert code == 2 and "topic '/camera/image' has type sensor_msgs/msg/Image, not a pose type" in stderr
    make = Messages(ROS2)
    no_images = write_bag(tmp_path / "poses_only", 2, [("/odom", ODOM, t, make.odometry(t, t, 0.0)) for t in (0, 1)])
    code, _, stderr = run(capsys, "--bag", no_images, *common)
    assert code == 2 and "no image topic" in stderr and "/odom (nav_msgs/msg/Odometry)" in stderr
    assert not (tmp_path / "out" / "model.semmap").exists()


@pytest.mark.parametrize("ros", [1, 2])
def test_truncated_bag_is_an_error_and_leaves_the_model_alone(tmp_path, capsys, fast_weights, ros):
    out = tmp_path / "out"
    common = ["--recognizer", FAST, "--weights", fast_weights, "--out", out]
    good = tour_bag(tmp_path / ("good.bag" if ros == 1 else "good"), ros, tour(lanes=1, length=3.0))
    assert run(capsys, "--bag", good, *common)[0] == 0
    saved = (out / "model.semmap").read_bytes()
    broken = tour_bag(tmp_path / ("cut.bag" if ros == 1 else "cut"), ros, tour(lanes=1, length=6.0))
    data_file = broken if ros == 1 else next(p for p in broken.iterdir() if p.suffix == ".db3")
    data = data_file.read_bytes()
    data_file.write_bytes(data[: len(data) // 2])
    code, stdout, stderr = run(capsys, "--bag", broken, *common)
    assert code == 2
    assert "semmap: error:" in stderr and "cannot read bag" in stderr and "cut" in stderr
    assert "Traceback" not in stderr
    assert (out / "model.semmap").read_bytes() == saved  # the saved model is not touched


class RecordingBar:
    """Stands in for tqdm: records the total and the updates of the progress bar."""

    made: list = []

    def __init__(self, total=None, **kwargs):
        self.total, self.kwargs, self.n = total, kwargs, 0
        RecordingBar.made.append(self)

    def update(self, n=1):
        self.n += n

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        return False


def test_corrupt_messages_are_counted_and_skipped(tmp_path, capsys, caplog, monkeypatch, fast_weights):
    import tqdm

    monkeypatch.setattr(tqdm, "tqdm", RecordingBar)
    RecordingBar.made.clear()
    make = Messages(ROS1)

    def damage(records):
        images = [i for i, r in enumerate(records) if r[1] == RAW]
        topic, msgtype, t, _ = records[images[5]]
        records[images[5]] = (topic, msgtype, t, b"\x01\x02\x03")  # not a message at all
        short = make.raw_image(records[images[9]][2], room_image(0, 9))
        short.data = short.data[:100]  # fewer bytes than height * step
        records[images[9]] = (topic, msgtype, records[images[9]][2], short)
        topic, msgtype, t, _ = records[images[12] - 1]  # the pose just before image 12
        records[images[12] - 1] = (topic, msgtype, t, b"\x00")

    positions = tour(lanes=1, length=3.0)  # 31 frames
    bag = tour_bag(tmp_path / "damaged.bag", 1, positions, edit=damage)
    out = tmp_path / "out"
    code, stdout, stderr = run(capsys, "--bag", bag, "--recognizer", FAST, "--weights", fast_weights, "--out", out)
    assert code == 0, stderr
    line = summary_line(stdout, "damaged")
    assert line.startswith("damaged: 29 frames read, 3 skipped by the reader (")
    for reason in ("'corrupt message': 1", "'corrupt image data': 1", "'corrupt pose message': 1"):
        assert reason in line
    assert "0 rejected" in line
    assert "/camera/image[5]" in caplog.text and "/camera/image[9]" in caplog.text
    assert SemanticMapper.load(out / "model.semmap").maps_["damaged"].n_nodes >= 3
    # the progress bar runs over the bag's image messages and advances once per frame read
    [bar] = RecordingBar.made
    assert bar.total == len(positions) and bar.n == 29 and bar.kwargs["unit"] == "frame"


def test_nan_pose_is_skipped_by_the_reader_and_counted(tmp_path, capsys, fast_weights):
    make = Messages(ROS2)
    positions = tour(lanes=1, length=4.0)  # 41 frames

    def poison(records):
        for i, (topic, msgtype, t, _) in enumerate(records):
            if msgtype == ODOM and abs(t - 2.0) < 1e-9:  # the pose of frame 20
                records[i] = (topic, msgtype, t, make.odometry(t, math.nan, 0.0))

    bag = tour_bag(tmp_path / "nan", 2, positions, edit=poison)
    out = tmp_path / "out"
    code, stdout, stderr = run(capsys, "--bag", bag, "--recognizer", FAST, "--weights", fast_weights, "--out", out)
    assert code == 0, stderr
    # frame 20 gets its pose interpolated from its neighbours
    assert summary_line(stdout, "nan").startswith(
        "nan: 41 frames read, 1 skipped by the reader ({'corrupt pose message': 1}), 0 rejected;")
    m = SemanticMapper.load(out / "model.semmap").maps_["nan"]
    assert m.n_nodes >= 3 and np.all(np.isfinite(m.centers_))
    assert m.centers_[:, 0].max() > 3.0


def test_rejected_frame_is_reported_counted_and_the_rest_processed(tmp_path, capsys, fast_weights):
    make = Messages(ROS2)
    positions = tour(lanes=1, length=4.0)  # 41 frames

    def poison(records):  # a finite pose the mapper refuses (beyond 1e100)
        for i, (topic, msgtype, t, _) in enumerate(records):
            if msgtype == ODOM and abs(t - 2.0) < 1e-9:
                records[i] = (topic, msgtype, t, make.odometry(t, 1e200, 0.0))

    bag = tour_bag(tmp_path / "far", 2, positions, edit=poison)
    out = tmp_path / "out"
    code, stdout, stderr = run(capsys, "--bag", bag, "--recognizer", FAST, "--weights", fast_weights, "--out", out)
    assert code == 0, stderr
    line = summary_line(stdout, "far")
    assert line.startswith("far: 41 frames read, 0 skipped by the reader, ") and " 0 rejected" not in line
    assert "semmap: skipped frame /camera/image[20]:" in stderr and "1e+100" in stderr
    m = SemanticMapper.load(out / "model.semmap").maps_["far"]
    assert m.n_nodes >= 3 and np.all(np.abs(m.centers_) < 100)
    assert m.centers_[:, 0].max() > 3.0  # frames after the bad one were mapped


def test_no_readable_pose_is_a_clear_error(tmp_path, capsys, fast_weights):
    make = Messages(ROS2)

    def poison(records):
        for i, (topic, msgtype, t, _) in enumerate(records):
            if msgtype == ODOM:
                records[i] = (topic, msgtype, t, make.odometry(t, math.nan, math.nan))

    bag = tour_bag(tmp_path / "lost", 2, tour(lanes=1, length=0.5), edit=poison)  # 6 frames
    code, _, stderr = run(capsys, "--bag", bag, "--recognizer", FAST, "--weights", fast_weights,
                          "--out", tmp_path / "out")
    assert code == 2 and "no readable pose message" in stderr


def test_no_usable_frame_still_saves_and_says_so(tmp_path, capsys, fast_weights):
    make = Messages(ROS2)

    def poison(records):
        for i, (topic, msgtype, t, _) in enumerate(records):
            if msgtype == ODOM:
                records[i] = (topic, msgtype, t, make.odometry(t, 1e200, 1e200))

    bag = tour_bag(tmp_path / "lost", 2, tour(lanes=1, length=0.5), edit=poison)  # 6 frames
    out = tmp_path / "out"
    code, stdout, stderr = run(capsys, "--bag", bag, "--recognizer", FAST, "--weights", fast_weights, "--out", out)
    assert code == 0, stderr
    assert "lost: 6 frames read, 0 skipped by the reader, 6 rejected; 0 nodes" in stdout
    assert "no frame was mapped" in stdout and not (out / "semantic_map.png").exists()
    assert stderr.count("semmap: skipped frame") == 5  # the first five are shown, all are counted


def test_argument_and_weights_errors(tmp_path, capsys, small_bag, fast_weights):
    out = tmp_path / "out"
    code, _, stderr = run(capsys, "--bag", small_bag, "--recognizer", FAST, "--weights", tmp_path / "none.pt",
                          "--out", out)
    assert code == 2 and "weights file not found" in stderr
    broken = tmp_path / "cut.pt"
    broken.write_bytes(fast_weights.read_bytes()[:1000])
    code, _, stderr = run(capsys, "--bag", small_bag, "--recognizer", FAST, "--weights", broken, "--out", out)
    assert code == 2 and "not a readable PyTorch weights file" in stderr
    code, _, stderr = run(capsys, "--bag", small_bag, "--weights", fast_weights, "--out", out)  # inception_v3
    assert code == 2 and "weights do not fit model inception_v3" in stderr
    code, _, stderr = run(capsys, "--bag", small_bag, "--recognizer", "no_such_net", "--out", out)
    assert code == 2 and "unknown torchvision classification model 'no_such_net'" in stderr
    code, _, stderr = run(capsys, "--bag", small_bag, "--poses", tmp_path / "p.csv", "--out", out)
    assert code == 2 and "pose table goes with an image folder" in stderr
    code, _, stderr = run(capsys, "--bag", tmp_path / "absent.bag", "--out", out)
    assert code == 2 and "bag file not found" in stderr
    with pytest.raises(SystemExit) as exc:  # argparse: exactly one input
        main(["map", "--bag", str(small_bag), "--vectors", "v.csv"])
    assert exc.value.code == 2
    assert not (out / "model.semmap").exists()

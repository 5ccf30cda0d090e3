"""Perception figures of the benchmark (needs semmap[vision] and rosbags; ONNX
Runtime and OpenVINO are measured when installed).

* ``recognizer_images_per_s`` -- the network alone (Inception-v3 with random
  weights, preprocessing included) on 640x480 frames, per runtime;
* ``map_frames_per_s`` -- the marginal rate of the whole ``semmap map`` command on a
  generated ROS 2 bag of 640x480 frames (two bag lengths, 16 and 48 frames, fresh
  processes, three runs each), and
  ``map_startup_seconds``, its fixed part (start, imports, network, figure);
* ``map_vs_recognizer`` -- their ratio (1: the mapping costs nothing beside the network).

No download: the weights are a default-initialised torchvision Inception-v3 saved
to a temporary file, the exported ONNX models go to a temporary cache.
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
WIDTH, HEIGHT = 640, 480
BASE_TIME = 1000.0


def frame_image(k: int) -> np.ndarray:
    """A 640x480 RGB view: smooth colour ramps and a moving bar, with noise."""
    rng = np.random.default_rng(k)
    yy, xx = np.mgrid[0:HEIGHT, 0:WIDTH]
    bar = ((xx + 16 * k) % 160 < 40) * 90
    image = np.stack([(xx * 255) // WIDTH, (yy * 255) // HEIGHT, 60 + bar], axis=-1)
    return np.clip(image + rng.integers(-15, 16, size=image.shape), 0, 255).astype(np.uint8)


def write_bag(path: Path, n_frames: int, rate: float = 10.0) -> Path:
    """A ROS 2 bag: a PoseStamped and a raw rgb8 image every 1/rate s, 0.1 m apart."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.LATEST)
    T = ts.types

    def header(t):
        sec = int(BASE_TIME + t)
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=int(round((BASE_TIME + t - sec) * 1e9))), frame_id="map")

    with Writer(path, version=9) as writer:
        poses = writer.add_connection("/pose", "geometry_msgs/msg/PoseStamped", typestore=ts)
        images = writer.add_connection("/camera/image", "sensor_msgs/msg/Image", typestore=ts)
        for k in range(n_frames):
            t = k / rate
            pose = T["geometry_msgs/msg/PoseStamped"](header=header(t), pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=0.1 * k, y=0.0, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))
            image = T["sensor_msgs/msg/Image"](header=header(t), height=HEIGHT, width=WIDTH, encoding="rgb8",
                                               is_bigendian=0, step=3 * WIDTH,
                                               data=frame_image(k).reshape(-1))
            stamp = int(round((BASE_TIME + t) * 1e9))
            writer.write(poses, stamp, ts.serialize_cdr(pose, "geometry_msgs/msg/PoseStamped"))
            writer.write(images, stamp, ts.serialize_cdr(image, "sensor_msgs/msg/Image"))
    return path


def inception_weights(path: Path) -> Path:
    import torch
    import torchvision

    torch.manual_seed(0)
    model = torchvision.models.inception_v3(weights=None, aux_logits=True, init_weights=True)
    torch.save(model.state_dict(), path)
    return path


def _median_rate(fn, n_items: int, repeats: int) -> float:
    fn()  # warm-up: first batch, allocator, thread pools
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return n_items / statistics.median(times)


def _map_seconds(bag: Path, weights: Path, out: Path, env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "semmap.cli", "map", "--bag", str(bag), "--weights", str(weights),
                    "--out", str(out)], env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


def perception(quick: bool = False, runtimes=("torch", "onnxruntime", "openvino")) -> dict:
    """The perception figures (see the module notes); ``quick``: few frames, one repeat."""
    import importlib.util

    from semmap.recognition import ImageNetRecognizer

    n_images, repeats = (8, 1) if quick else (16, 3)
    # both full-run lengths leave the first place, so both draw the semantic map figure
    # (an 8-frame bag did not: its start-up then lacked the figure the longer one had)
    short, long_ = (4, 12) if quick else (16, 48)
    runs = 1 if quick else 3
    out: dict = {"frame_size": [WIDTH, HEIGHT]}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        weights = inception_weights(tmp / "inception_v3_random.pt")
        saved_cache = os.environ.get("SEMMAP_MODEL_CACHE")
        os.environ["SEMMAP_MODEL_CACHE"] = str(tmp / "exported")  # no export is left behind
        images = [frame_image(k) for k in range(n_images)]
        rates, startup = {}, {}
        for runtime in runtimes:
            if runtime != "torch" and importlib.util.find_spec(runtime) is None:
                continue
            t0 = time.perf_counter()
            recognizer = ImageNetRecognizer(weights=weights, runtime=runtime, batch_size=8)
            startup[runtime] = time.perf_counter() - t0  # the first time: with the export
            rates[runtime] = _median_rate(lambda: recognizer(images), n_images, repeats)
            del recognizer
        if saved_cache is None:
            del os.environ["SEMMAP_MODEL_CACHE"]
        else:
            os.environ["SEMMAP_MODEL_CACHE"] = saved_cache
        out["recognizer_images_per_s"] = rates["torch"]
        out["recognizer_images_per_s_by_runtime"] = rates
        out["recognizer_speedup_vs_torch"] = {k: v / rates["torch"] for k, v in rates.items()}
        out["recognizer_construction_seconds_by_runtime"] = startup

        env = dict(os.environ, PYTHONPATH=str(REPO))
        bags = {n: write_bag(tmp / f"bag{n}", n) for n in (short, long_)}
        seconds = {n: statistics.median(_map_seconds(bags[n], weights, tmp / f"out{n}_{r}", env)
                                        for r in range(runs)) for n in bags}
        rate = (long_ - short) / (seconds[long_] - seconds[short])
        out["map_seconds"] = {str(n): s for n, s in seconds.items()}
        out["map_frames_per_s"] = rate
        out["map_startup_seconds"] = seconds[short] - short / rate
        out["map_vs_recognizer"] = rate / rates["torch"]
    return out


if __name__ == "__main__":
    import json

    sys.path.insert(0, str(REPO))
    print(json.dumps(perception(quick="--quick" in sys.argv), indent=1))

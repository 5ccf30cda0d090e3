"""Perception figures of the benchmark (needs semmap[vision] and rosbags; ONNX
Runtime and OpenVINO are measured when installed).

* ``recognizer_images_per_s`` -- the network alone (Inception-v3 with random
  weights, preprocessing included) on 640x480 frames, per runtime, each runtime in
  a fresh process, and ``recognizer_speedup_vs_torch``, each runtime's rate over
  torch's of the same round;
* ``map_frames_per_s`` -- the marginal rate of the whole ``semmap map`` command on a
  generated ROS 2 bag of 640x480 frames (two bag lengths, 48 and 112 frames, fresh
  processes, five rounds), and
  ``map_startup_seconds``, its fixed part (start, imports, network, figure);
* ``map_vs_recognizer`` -- the command's marginal rate over the network's alone (torch,
  in a fresh process, batches of 32 as the command runs it), timed in the same round (1: the mapping costs
  nothing beside the network).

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


def _rate(fn, n_items: int) -> float:
    t0 = time.perf_counter()
    fn()
    return n_items / (time.perf_counter() - t0)


def _map_seconds(bag: Path, weights: Path, out: Path, env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "semmap.cli", "map", "--bag", str(bag), "--weights", str(weights),
                    "--out", str(out)], env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


# one runtime in a fresh process, as a user runs it: in one process, the runtimes'
# thread pools slowed each other (torch by up to a third in its first rounds after
# OpenVINO and ONNX Runtime had run)
_RATE_SCRIPT = """
import json, statistics, sys, time
sys.path.insert(0, sys.argv[1])
from perception import _rate, frame_image
from semmap.recognition import ImageNetRecognizer
runtime, weights, n_images, repeats, batch = sys.argv[2], sys.argv[3], *map(int, sys.argv[4:7])
t0 = time.perf_counter()
recognizer = ImageNetRecognizer(weights=weights, runtime=runtime, batch_size=batch)  # torch's import included
built = time.perf_counter() - t0
images = [frame_image(k) for k in range(n_images)]
recognizer(images[:batch])  # warm-up: the first pass of a whole batch, allocator, thread pools
rate = statistics.median(_rate(lambda: recognizer(images), n_images) for _ in range(repeats))
print(json.dumps({"construction_seconds": built, "images_per_s": rate}))
"""


def _runtime_rate(runtime: str, weights: Path, n_images: int, repeats: int, env: dict, batch: int = 8) -> dict:
    """Images/s of ``runtime`` in a fresh process (median of ``repeats`` passes over
    ``n_images`` frames after a warm-up batch) and its construction time."""
    import json

    done = subprocess.run([sys.executable, "-c", _RATE_SCRIPT, str(Path(__file__).resolve().parent), runtime,
                           str(weights), str(n_images), str(repeats), str(batch)], env=env, check=True,
                          capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def perception(quick: bool = False, runtimes=("torch", "onnxruntime", "openvino")) -> dict:
    """The perception figures (see the module notes); ``quick``: few frames, one round.

    The machine is shared and its speed drifts by a third within minutes, so every
    ratio is taken within one round, of things timed one right after the other, and
    the median over the rounds is reported: a round of the runtimes runs each in a
    fresh process on the same images; a round of the map figures times the short
    bag, the long bag and the network alone on as many images as they differ by."""
    import importlib.util

    n_images, repeats, rounds = (8, 1, 1) if quick else (16, 3, 5)
    # both lengths leave the first place, so both draw the semantic map figure (an
    # 8-frame bag did not: its start-up then lacked the figure the longer one had);
    # both end in a batch of 16 after batches of 32, so they pay the same first call
    # of each batch shape (torch's slow first pass: +0.5 s at 32 images, +0.2 s at 16)
    # and differ by two whole batches of 32
    short, long_ = (4, 36) if quick else (48, 112)  # quick: still enough frames between them to outweigh a process start's noise
    map_rounds = 1 if quick else 5
    out: dict = {"frame_size": [WIDTH, HEIGHT]}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        weights = inception_weights(tmp / "inception_v3_random.pt")
        env = dict(os.environ, PYTHONPATH=str(REPO))
        # no export is left behind; the first process of each runtime makes it
        rate_env = dict(env, SEMMAP_MODEL_CACHE=str(tmp / "exported"))
        runtimes = [r for r in runtimes if r == "torch" or importlib.util.find_spec(r) is not None]
        by_round = {runtime: [] for runtime in runtimes}
        startup = {runtime: [] for runtime in runtimes}
        for _ in range(rounds):
            for runtime in runtimes:
                measured = _runtime_rate(runtime, weights, n_images, repeats, rate_env)
                by_round[runtime].append(measured["images_per_s"])
                startup[runtime].append(measured["construction_seconds"])
        speedups = {runtime: [r / t for r, t in zip(rates, by_round["torch"])] for runtime, rates in by_round.items()}
        out["recognizer_images_per_s"] = statistics.median(by_round["torch"])
        out["recognizer_images_per_s_by_runtime"] = {k: statistics.median(v) for k, v in by_round.items()}
        out["recognizer_images_per_s_by_round"] = by_round
        out["recognizer_speedup_vs_torch"] = {k: statistics.median(v) for k, v in speedups.items()}
        out["recognizer_speedup_vs_torch_by_round"] = speedups
        # the first time with the export (ONNX Runtime, OpenVINO), then from the cache
        out["recognizer_construction_seconds_by_runtime"] = {k: v[0] for k, v in startup.items()}
        out["recognizer_construction_cached_seconds_by_runtime"] = {
            k: statistics.median(v[1:]) for k, v in startup.items() if len(v) > 1}

        bags = {n: write_bag(tmp / f"bag{n}", n) for n in (short, long_)}
        seconds = {short: [], long_: []}
        ratios, command_rates, network_rates = [], [], []
        for r in range(map_rounds):
            for n in (short, long_):
                seconds[n].append(_map_seconds(bags[n], weights, tmp / f"out{n}_{r}", env))
            command_rates.append((long_ - short) / (seconds[long_][-1] - seconds[short][-1]))
            # the network alone in a fresh process too, batches of 32 as `semmap map` runs it
            network_rates.append(_runtime_rate("torch", weights, long_ - short, 1, env, batch=32)["images_per_s"])
            ratios.append(command_rates[-1] / network_rates[-1])
        rate = statistics.median(command_rates)
        out["map_seconds"] = {str(n): statistics.median(s) for n, s in seconds.items()}
        out["map_frames_per_s"] = rate
        out["map_startup_seconds"] = out["map_seconds"][str(short)] - short / rate
        out["map_network_images_per_s"] = statistics.median(network_rates)
        out["map_vs_recognizer"] = statistics.median(ratios)
        out["map_vs_recognizer_by_round"] = ratios
    return out


if __name__ == "__main__":
    import json

    sys.path.insert(0, str(REPO))
    print(json.dumps(perception(quick="--quick" in sys.argv), indent=1))

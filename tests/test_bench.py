"""The benchmark script runs end to end and reports every figure and target
(it measures speed; the targets themselves are judged on its output, not here)."""
from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench.py"


def test_bench_quick_run_reports_all_figures(cold_dir):
    res = subprocess.run([sys.executable, str(BENCH), "--data", str(cold_dir), "--quick", "--skip-compile",
                          "--skip-perception"],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout)
    assert out["cold_samples"] == 30292 and out["olarfdssom_transitions"] == 1241
    for key in ("pipeline_samples_per_s", "semmap_samples_per_s", "olarfdssom_learn_per_s",
                "olarfdssom_predict_per_s", "observe_one_us", "all_data_seconds"):
        assert out[key] > 0, key
    assert set(out["olarfdssom_step_us"]) == {f"{k}x{m}" for k in (10, 100, 1000) for m in (18, 128, 1024)}
    assert set(out["olarfdssom_marginal_ns_per_node_dim"]) == {"18", "128", "1024"}
    assert set(out["semmap_step_ns"]) == {"100", "10000", "100000"}
    assert out["stream"]["samples"] == 200_000 and out["stream"]["map_nodes"] == 2000
    for key in ("import_seconds", "cold_pass_seconds", "reproduce_all_data_seconds",
                "cold_pass_seconds_jit", "reproduce_all_data_seconds_jit"):
        assert 0 < out[key] < 60 and 0 < out[key + "_cpu"] < 120, key
    assert out["compiled_kernels"] is None or "_semmap_kernels_" in out["compiled_kernels"]
    assert out["perception"] is None
    live = out["live_page"]
    assert live["samples_per_s_with_page"] > 0 and live["samples_per_s_without_page"] > 0
    assert live["events_per_s"] > 0 and live["pairs"] == 2
    sc = out["scaling"]  # --quick: 10^4 map nodes and 10^2 environments
    assert sc["sizes"] == {"nodes": [100, 10_000], "environments": [1, 100]}
    for key in ("observe_nodes_ratio", "observe_environments_ratio", "memory_per_environment_ratio",
                "save_load_nodes_ratio", "save_load_environments_ratio"):
        assert sc[key] > 0, key
    assert set(sc["save_load"]) == {"100_nodes", "10000_nodes", "1_environments", "100_environments"}
    assert set(out["reproduce"]) == {"topology"} and 0 < out["reproduce"]["topology"]["seconds"] < 120
    assert "reproduce topology seconds <= 60" in out["targets"]
    assert sum(k.startswith(("observe_", "memory_", "save_load_")) for k in out["targets"]) == 5
    assert len(out["targets"]) == 15 and "live page slowdown <= 10%" in out["targets"]
    assert all(isinstance(t["met"], bool) and t["value"] >= 0 for t in out["targets"].values())


def test_targets_are_judged_on_the_figures():
    spec = importlib.util.spec_from_file_location("bench", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    fig = {"pipeline_samples_per_s": 9.9e6, "all_data_seconds": 0.5, "semmap_step_ratio_1e5_vs_100": 3.5,
           "olarfdssom_marginal_ns_per_node_dim": {"18": 0.9, "128": 0.6, "1024": 1.1},
           "stream": {"traced_mb_at_end": 1.2, "traced_mb_after_first_chunk": 1.0}}
    met = {k: v["met"] for k, v in bench.targets(fig).items()}
    assert met == {"pipeline_samples_per_s >= 1e7": False, "all_data_seconds <= 1": True,
                   "semmap_step_ratio_1e5_vs_100 <= 3": False,
                   "olarfdssom marginal ns per node x dim, max/min over dimensions <= 2": True,
                   "stream memory end / first chunk <= 1.5": True}


def test_perception_figures(tmp_path):
    """The perception part on a few frames, torch only: every figure is there and
    the ratio is the two rates'."""
    pytest.importorskip("torch")
    pytest.importorskip("rosbags")
    sys.path.insert(0, str(BENCH.parent))
    from perception import perception

    out = perception(quick=True, runtimes=("torch",))
    assert out["frame_size"] == [640, 480]
    assert set(out["recognizer_images_per_s_by_runtime"]) == {"torch"}
    assert out["recognizer_images_per_s"] > 0 and out["map_frames_per_s"] > 0
    # one round: the command's marginal rate over the network's, timed beside it
    assert out["map_vs_recognizer"] == out["map_frames_per_s"] / out["map_network_images_per_s"]
    assert out["map_vs_recognizer_by_round"] == [out["map_vs_recognizer"]]
    assert out["recognizer_speedup_vs_torch"] == {"torch": 1.0}
    assert set(out["map_seconds"]) == {"4", "36"} and math.isfinite(out["map_startup_seconds"])

"""Reliability, part 4: long runs (soak), bounded by sample count and time.

10^6 simulated samples go through ``observe_many`` in chunks, with node limits
on both learners (SEMMAP ``n_max`` and OLARFDSSOM ``n_max``), and the process's
memory is watched with tracemalloc (every Python and numpy allocation) and the
resident set size. Promises proved here (docs/reliability.md):

* patrol -- a robot driving the same buildings over and over (three buildings
  and a campus joining them, four environments, auto-save on, categories asked
  and labels given along the way): after warm-up the traced memory stays flat,
  every map stays within SEMMAP's n_max and the place model within
  OLARFDSSOM's n_max, and the final model saves and reloads identically;
* exploration -- a robot that keeps entering new ground with a bounded map: the
  node counts sit at their limits, edges stay within n_max (n_max - 1) / 2 and
  the state stays finite, and the traced memory grows only with the edges the
  map keeps.

Each scenario stops at 10^6 samples or after TIME_LIMIT seconds, whichever
comes first (at least 2 x 10^5 samples are required), so a slow CI machine
makes the run shorter, not the suite longer.
"""
from __future__ import annotations

import gc
import os
import time
import tracemalloc

import numpy as np
import pytest

from semmap import sim
from semmap.core.mapper import SemanticMapper

pytestmark = pytest.mark.slow

N_SAMPLES = 10 ** 6
TIME_LIMIT = 45.0  # seconds per scenario
MIN_SAMPLES = 2 * 10 ** 5
SEMMAP_NMAX, SOM_NMAX = 150, 40


def rss_bytes() -> int | None:
    """Resident set size now (Linux), else None."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


class Meter:
    """Memory after each chunk: traced bytes (tracemalloc) and RSS, in a
    preallocated array so that measuring allocates nothing."""

    def __init__(self, capacity: int):
        self.marks = np.zeros((capacity, 3))
        self.n = 0

    def mark(self, samples: int) -> None:
        gc.collect()
        rss = rss_bytes()
        self.marks[self.n] = (samples, tracemalloc.get_traced_memory()[0], -1 if rss is None else rss)
        self.n += 1

    def growth_after_warmup(self, warmup_samples: int) -> tuple[float, float | None]:
        m = self.marks[: self.n]
        base = m[np.searchsorted(m[:, 0], warmup_samples)]
        end = m[-1]
        rss = None if base[2] < 0 else end[2] - base[2]
        return end[1] - base[1], rss


def campus_and_buildings():
    """Three simulated buildings, each as its own environment and, placed side by
    side, as a campus (more places than SEMMAP's n_max: the limit binds, and the
    map is large enough for the grid search)."""
    buildings = sim.default_buildings()
    runs = [sim.simulate_run(b, seed=i) for i, b in enumerate(buildings)]
    parts, offset = [], 0.0
    for r in runs:
        p = r.positions.copy()
        p[:, 0] += offset - p[:, 0].min()
        offset = p[:, 0].max() + 5.0
        parts.append(p)
    campus = (np.concatenate(parts), np.concatenate([r.objects for r in runs]))
    return [(f"building{i}", r.positions, r.objects) for i, r in enumerate(runs)] + [("campus", *campus)]


def test_soak_patrol_memory_flat_and_within_limits(tmp_path):
    config = {"base": "A", "semmap": {"n_max": SEMMAP_NMAX}, "olarfdssom": {"n_max": SOM_NMAX}}
    autosave = tmp_path / "robot.semmap"
    sm = SemanticMapper(config, autosave=autosave, autosave_every=2000)
    envs = campus_and_buildings()
    for name, _, _ in envs:
        sm.new_environment(name)
    rng = np.random.default_rng(0)
    meter = Meter(capacity=N_SAMPLES // min(len(p) for _, p, _ in envs) + 8)
    tracemalloc.start()
    start = time.monotonic()
    try:
        samples = 0
        meter.mark(0)
        while samples < N_SAMPLES and time.monotonic() - start < TIME_LIMIT:
            for name, P0, R0 in envs:
                if samples >= N_SAMPLES:
                    break
                n = min(len(P0), N_SAMPLES - samples)
                sm.switch_environment(name)
                P = P0[:n] + rng.normal(0.0, 0.05, (n, 2))  # a new pass: new odometry noise
                sm.observe_many(P, R0[:n])
                del P
                samples += n
                cats = sm.categories(name)
                assert len(cats) == sm.maps_[name].n_nodes
                sm.label(int(cats[-1]), f"seen in {name}")
            meter.mark(samples)
        elapsed = time.monotonic() - start
        traced, rss = meter.growth_after_warmup(warmup_samples=samples // 10)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()

    assert samples >= MIN_SAMPLES
    for name, m in sm.maps_.items():
        assert 0 < m.n_nodes <= SEMMAP_NMAX, name
        assert m.n_edges <= m.n_nodes * (m.n_nodes - 1) // 2
        assert np.isfinite(m.centers_).all() and ((m.objects_ >= 0) & (m.objects_ <= 1)).all()
    assert sm.maps_["campus"].n_nodes == SEMMAP_NMAX  # the limit was reached and held
    assert 1 < sm.model_.n_clusters_ <= SOM_NMAX
    assert traced <= 64 * 1024, f"traced memory grew by {traced / 1024:.0f} KiB after warm-up"
    if rss is not None:
        assert rss <= 32 * 2 ** 20, f"RSS grew by {rss / 2 ** 20:.1f} MiB after warm-up"
    # the auto-saved file and a final save both reload to the same model
    final = tmp_path / "final.semmap"
    sm.save(final)
    again = SemanticMapper.load(final)
    for name in sm.maps_:
        np.testing.assert_array_equal(again.categories(name), sm.categories(name))
    assert SemanticMapper.load(autosave).n_transitions_ >= sm.n_transitions_ - 2000 - len(envs[-1][1])
    assert not list(tmp_path.glob(".*.tmp"))
    print(f"\npatrol soak: {samples} samples in {elapsed:.1f} s ({samples / elapsed:,.0f}/s), "
          f"{sm.n_transitions_} transitions; nodes {[m.n_nodes for m in sm.maps_.values()]} "
          f"(n_max {SEMMAP_NMAX}), edges {[m.n_edges for m in sm.maps_.values()]}, "
          f"{sm.model_.n_clusters_} place clusters (n_max {SOM_NMAX}); memory after warm-up: "
          f"traced {traced / 1024:+.1f} KiB, RSS {0 if rss is None else rss / 2 ** 20:+.1f} MiB, "
          f"traced peak {peak / 2 ** 20:.1f} MiB")


EXPLORE_NMAX, EXPLORE_SOM_NMAX, CHUNK = 400, 60, 20_000


@pytest.fixture(scope="module")
def exploration():
    """A random walk reflected inside a 120 m x 120 m square with a 400-node map:
    the robot keeps meeting places its map has no room for."""
    config = {"base": "A", "semmap": {"n_max": EXPLORE_NMAX}, "olarfdssom": {"n_max": EXPLORE_SOM_NMAX}}
    sm = SemanticMapper(config)
    sm.new_environment("world")
    rng = np.random.default_rng(1)
    pos = np.zeros(2)
    meter = Meter(capacity=N_SAMPLES // CHUNK + 8)
    edges_at = []
    tracemalloc.start()
    start = time.monotonic()
    try:
        samples = 0
        meter.mark(0)
        while samples < N_SAMPLES and time.monotonic() - start < TIME_LIMIT:
            P = pos + np.cumsum(rng.normal(0.0, 0.4, (CHUNK, 2)), axis=0)
            P = np.abs((P + 60.0) % 240.0 - 120.0) - 60.0
            pos = P[-1]
            R = rng.random((CHUNK, 18)) * (rng.random((CHUNK, 18)) < 0.1)
            sm.observe_many(P, R)
            del P, R
            samples += CHUNK
            meter.mark(samples)
            edges_at.append(sm.maps_["world"].n_edges)
        elapsed = time.monotonic() - start
        warmup = samples // 10
        traced, rss = meter.growth_after_warmup(warmup)
    finally:
        tracemalloc.stop()
    warm_index = max(int(warmup // CHUNK) - 1, 0)
    return dict(sm=sm, samples=samples, elapsed=elapsed, traced=traced, rss=rss,
                edges_warm=edges_at[warm_index], edges_end=edges_at[-1])


def test_soak_exploration_node_counts_stay_within_limits(exploration):
    sm, samples = exploration["sm"], exploration["samples"]
    m = sm.maps_["world"]
    assert samples >= MIN_SAMPLES
    assert m.n_nodes == EXPLORE_NMAX and sm.model_.n_clusters_ <= EXPLORE_SOM_NMAX
    assert m.n_edges <= EXPLORE_NMAX * (EXPLORE_NMAX - 1) // 2
    assert np.isfinite(m.centers_).all() and ((m.objects_ >= 0) & (m.objects_ <= 1)).all()
    assert np.isfinite(sm.model_.centers_).all()
    cats = sm.categories("world")
    assert set(cats.tolist()) <= set(sm.model_.cluster_ids_.tolist())
    print(f"\nexploration soak: {samples} samples in {exploration['elapsed']:.1f} s, {m.n_nodes} nodes, "
          f"{m.n_edges} edges ({exploration['edges_warm']} after warm-up), {sm.model_.n_clusters_} clusters; "
          f"memory after warm-up: traced {exploration['traced'] / 1024:+.0f} KiB, "
          f"RSS {0 if exploration['rss'] is None else exploration['rss'] / 2 ** 20:+.1f} MiB")


def test_soak_exploration_memory_grows_only_with_the_edges(exploration):
    """With n_max binding, the only state that may still grow is the edge list
    (bounded by n_max (n_max - 1) / 2): 32 bytes per edge slot, capacity doubling."""
    allowed = 64 * max(exploration["edges_end"], 1) + 128 * 1024
    assert exploration["traced"] <= allowed, (
        f"traced memory grew by {exploration['traced'] / 1024:.0f} KiB after warm-up; the edges "
        f"({exploration['edges_warm']} -> {exploration['edges_end']}) account for at most {allowed / 1024:.0f} KiB")

"""The published experiments (docs/method.md, section 7) on the real COLD data, and `semmap reproduce`."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from documented import documented_all_data, within_spread
from semmap import SemanticMapper, get_config
from semmap.experiments import paper as ex
from semmap.experiments.protocol import repetition_rng
from semmap.experiments.statistics import mean_std
from semmap.cli import main
from semmap.io.cold import sequence_names


@pytest.fixture(scope="module")
def cache(cold_sequences):
    return ex.MapCache({s.name: s for s in cold_sequences})


def test_topology_matches_the_published_maps(cache):
    res = ex.topology(cache, get_config("A"))
    assert (res["nodes"], res["edges"]) == (695, 710)
    assert len(res["per_sequence"]) == 18
    for name, v in res["per_sequence"].items():
        assert v["nodes"] == cache.sequences[name].node_categories.size


def test_map_cache_builds_each_map_once(cache):
    cfg = get_config("A")
    a = cache.get("freiburg_1_cloudy_1", cfg.semmap)
    n = len(cache)
    assert cache.get("freiburg_1_cloudy_1", cfg.semmap) is a
    assert len(cache) == n
    b = cache.get("freiburg_1_cloudy_1", get_config("B").semmap)  # s_t differs: another map
    assert b is not a and b.node_objects.shape == a.node_objects.shape


def test_replaying_cached_transitions_equals_streaming_through_the_mapper(cache):
    """The experiments' shortcut must be exactly the pipeline of docs/method.md, section 1."""
    cfg = get_config("A")
    condition, repetition, seed = 3, 1, 5  # Both/Saarbrucken
    som = ex.train_condition(cache, cfg, condition, repetition, seed)
    train_names = list(sequence_names("Both"))
    order = [train_names[i] for i in repetition_rng(seed, condition, repetition).permutation(len(train_names))]
    mapper = SemanticMapper(cfg)
    for name in order:
        seq = cache.sequences[name]
        mapper.new_environment(name)
        mapper.observe_many(seq.positions, seq.objects)
    for key, value in som.get_state().items():
        np.testing.assert_array_equal(mapper.model_.get_state()[key], value)
    for name in order:
        np.testing.assert_array_equal(mapper.categories(name), som.predict(cache.get(name, cfg.semmap).node_objects))


def test_all_data_is_deterministic_and_plausible(cache):
    cfg = get_config("A")
    a = ex.all_data(cache, cfg, repetitions=3, seed=7)
    b = ex.all_data(cache, cfg, repetitions=3, seed=7)
    assert a == b
    c = ex.all_data(cache, cfg, repetitions=3, seed=8)
    assert c != a
    # 3 repetitions of another seed lie within the spread of the documented 30
    # (tests/documented.py: Z = 4 standard errors of the difference of the means)
    for key, doc in documented_all_data().items():
        v = a[key]
        assert v["repetitions"] == 3 and v["categories"] == doc["categories"]
        for what in ("ce", "accuracy", "clusters"):
            assert within_spread(v[f"{what}_mean"], doc[what], 3), (key, what, v, doc)
    assert a["Both/Freiburg"]["categories"] == 11
    # unsupervised place categories are far better than one cluster for everything
    majority = max(np.bincount(np.concatenate([cache.sequences[n].node_categories
                                               for n in sequence_names("Freiburg")])) / 1.0)
    total = sum(cache.sequences[n].node_categories.size for n in sequence_names("Freiburg"))
    assert a["Both/Freiburg"]["accuracy_mean"] > majority / total + 0.1


def test_repetitions_do_not_depend_on_order_of_execution(cache):
    cfg = get_config("A")
    forward = [ex.all_data_run(cache, cfg, 0, r, 3) for r in range(3)]
    backward = [ex.all_data_run(cache, cfg, 0, r, 3) for r in reversed(range(3))][::-1]
    assert forward == backward


def test_over_time_scores_every_sequence_twice(cache):
    """Each sequence is scored by the model trained on the order up to it ("after
    own") and by the model trained on all 18 ("after all"), recomputed here with
    the protocol's own training; the shares count the rows."""
    from semmap.experiments.protocol import public, score, train

    cfg = get_config("A")
    res = ex.over_time(cache, cfg, seed=0)
    order = res["order"]
    assert sorted(order) == sorted(sequence_names("Both")) and order != list(sequence_names("Both"))
    assert [r["name"] for r in res["sequences"]] == order
    final = train(cache, cfg, order)
    for i in (0, 7, 17):
        own = public(score(train(cache, cfg, order[:i + 1]), cache, cfg, [order[i]]))
        end = public(score(final, cache, cfg, [order[i]]))
        row = res["sequences"][i]
        assert (row["ce_after_own"], row["accuracy_after_own"]) == (own["ce"], own["accuracy"])
        assert (row["ce_after_all"], row["accuracy_after_all"]) == (end["ce"], end["accuracy"])
    rows = res["sequences"]
    for k in ("ce", "accuracy"):
        similar = sum(r[f"{k}_after_all"] >= r[f"{k}_after_own"] - ex.SIMILAR_TOLERANCE for r in rows)
        better = sum(r[f"{k}_after_all"] >= r[f"{k}_after_own"] for r in rows)
        assert res[f"{k}_similar_or_better"] == similar / 18 and res[f"{k}_better_or_equal"] == better / 18
    # the first sequence was scored by a model of one sequence, the others by more: they differ
    assert any(r["ce_after_own"] != r["ce_after_all"] for r in rows[:-1])


def test_reproduce_command_writes_results_and_report(cold_dir, tmp_path, capsys):
    out1, out2 = tmp_path / "a", tmp_path / "b"
    argv = ["reproduce", "all", "--data", str(cold_dir), "--repetitions", "2", "--seed", "1"]
    assert main(argv + ["--out", str(out1)]) == 0
    printed = capsys.readouterr().out
    assert "Both/Freiburg" in printed and "695" in printed
    assert main(argv + ["--out", str(out2), "--no-figures"]) == 0
    r1 = json.loads((out1 / "results.json").read_text())
    r2 = json.loads((out2 / "results.json").read_text())
    assert r1 == r2  # same seed, same results
    assert r1["topology"]["nodes"] == 695 and r1["topology"]["edges"] == 710
    assert set(r1["comparison"]) == {"Freiburg1/Freiburg2", "Freiburg1/Saarbrucken1", "Freiburg1/Saarbrucken2"}
    assert set(r1["comparison"]["Freiburg1/Freiburg2"]) >= {"accuracy", "ce", "clusters"}
    assert {"ce_mean", "ce_std", "accuracy_mean", "accuracy_std", "clusters_mean", "clusters_std",
            "categories", "repetitions"} <= set(r1["all_data"]["Both/Saarbrucken"])
    assert "tests" in r1["all_data"]
    assert len(r1["over_time"]["sequences"]) == 18
    assert r1["config"]["name"] == "A" and r1["comparison_config"]["name"] == "B"
    assert len(r1["data"]["checksums"]) == 54 and r1["semmap_version"]
    report = (out1 / "report.md").read_text()
    for figure in ("topological_map.png", "semantic_map.png", "over_time.png"):
        assert (out1 / figure).stat().st_size > 10_000
        assert figure in report
    assert "## All data" in report and "(0." in report
    assert set(r1["naming"]["active"]) == {f"{a}/{b}" for a, b in ex.ALL_DATA_CONDITIONS}
    for key, row in r1["naming"]["conditions"].items():
        assert row["accuracy_mean"] == pytest.approx(r1["all_data"][key]["accuracy_mean"], abs=1e-12)
        assert set(r1["naming"]["active"][key]) == {"random", "per_category", "semmap"}
    assert "## Naming" in report and "### The tuning" in report


def test_reproduce_rejects_bad_arguments(cold_dir, tmp_path, capsys):
    assert main(["reproduce", "topology", "--data", str(tmp_path / "nowhere"), "--out", str(tmp_path)]) == 2
    assert "nowhere" in capsys.readouterr().err
    assert main(["reproduce", "all-data", "--data", str(cold_dir), "--config", "Z", "--out", str(tmp_path)]) == 2
    assert "unknown configuration" in capsys.readouterr().err


@given(st.lists(st.floats(-10, 10, allow_nan=False), min_size=2, max_size=40),
       st.lists(st.floats(-10, 10, allow_nan=False), min_size=2, max_size=40),
       st.sampled_from([None, 0, 1]))
@settings(deadline=None)
def test_all_data_tests_are_scipy_stats(a, b, digits):
    """The Mann-Whitney U and Welch t of the all-data comparison, computed without
    importing scipy.stats, are scipy.stats' (ties included; exact U for small samples
    without ties is scipy's own)."""
    from scipy import stats

    from semmap.experiments.statistics import mann_whitney_u, welch_t

    a, b = np.array(a), np.array(b)
    if digits is not None:
        a, b = np.round(a, digits), np.round(b, digits)
    mw = stats.mannwhitneyu(a, b, alternative="two-sided")
    assert mann_whitney_u(a, b) == (float(mw.statistic), float(mw.pvalue))
    stats_of = (*mean_std(a), a.size, *mean_std(b), b.size)
    tt = stats.ttest_ind_from_stats(*stats_of, equal_var=False)
    t, p = welch_t(*stats_of)
    assert np.array_equal([t, p], [tt.statistic, tt.pvalue], equal_nan=True)


def test_tests_of_a_constant_sample_are_exact_and_silent():
    import warnings

    from scipy import stats

    from semmap.experiments.statistics import stat_tests as _stat_tests

    varied = np.array([0.26214526, 0.42544493, 0.31457431, 0.31457431, 0.28835979])
    constant = np.full(5, 0.31457431)  # every repetition scored the same
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # scipy's "precision loss" warning would fail here
        res = _stat_tests(varied, constant)
    # Welch's t with a zero variance: t = (mean_a - mean_b) / sqrt(var_a / n_a), n_a - 1 degrees of freedom
    t = (varied.mean() - constant[0]) / np.sqrt(varied.var(ddof=1) / 5)
    assert res["welch_t"] == pytest.approx(t, rel=1e-12)
    assert res["welch_t_p"] == pytest.approx(2 * stats.t.sf(abs(t), 4), rel=1e-12)
    other = np.array([0.3, 0.35, 0.31, 0.29, 0.4])
    assert _stat_tests(varied, other)["welch_t_p"] == pytest.approx(
        stats.ttest_ind(varied, other, equal_var=False).pvalue, rel=1e-12)


def test_the_map_figures_drawn_by_the_second_process_are_the_ones_drawn_here(cold_dir, tmp_path, monkeypatch):
    """`semmap reproduce` draws the map figures in a second process while it runs the
    experiments; where that process cannot start it draws them itself, the same bytes."""
    import os
    import subprocess
    import sys

    argv = ["reproduce", "topology", "--data", str(cold_dir), "--no-figures"]
    # a fresh process: no matplotlib yet, so the second process draws
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    subprocess.run([sys.executable, "-m", "semmap.cli", *argv[:-1], "--out", str(tmp_path / "worker")],
                   env=env, check=True, capture_output=True, timeout=300)

    def no_process(*args, **kwargs):
        raise OSError("no second process here")

    monkeypatch.setattr(subprocess, "Popen", no_process)
    assert main(argv[:-1] + ["--out", str(tmp_path / "here")]) == 0
    png = "topological_map.png"
    assert (tmp_path / "worker" / png).read_bytes() == (tmp_path / "here" / png).read_bytes()
    assert png in (tmp_path / "here" / "report.md").read_text()
    assert not list(tmp_path.rglob("*.part"))


def test_ctrl_c_stops_the_figure_process_too(cold_dir, tmp_path):
    """An interrupted `semmap reproduce` leaves neither its figure process running
    nor a half-written figure."""
    import os
    import signal
    import subprocess
    import sys
    import time
    import uuid

    tag = uuid.uuid4().hex
    repo = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(repo), "SEMMAP_TEST_TAG": tag}
    out = tmp_path / "r"
    process = subprocess.Popen([sys.executable, "-m", "semmap.cli", "reproduce", "all", "--data", str(cold_dir),
                                "--repetitions", "3", "--out", str(out)],
                               env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def figure_processes():
        found = []
        for proc in Path("/proc").iterdir():
            try:
                if proc.name.isdigit() and f"SEMMAP_TEST_TAG={tag}".encode() in (proc / "environ").read_bytes() \
                        and b"figures_worker" in (proc / "cmdline").read_bytes():
                    found.append(int(proc.name))
            except OSError:
                pass
        return found

    deadline = time.monotonic() + 60
    while not figure_processes():
        assert process.poll() is None and time.monotonic() < deadline, process.stderr.read()
        time.sleep(0.01)
    time.sleep(0.3)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert stderr == "semmap: interrupted\n"
    assert figure_processes() == []
    assert not out.exists() or not list(out.glob("*.part"))

"""`semmap reproduce baselines`: stock on-line clusterers on the all-data protocol."""
from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

pytest.importorskip("sklearn")
pytest.importorskip("river")

from semmap import experiments as ex  # noqa: E402
from semmap import get_config  # noqa: E402
from semmap.experiments.protocol import TUNING_CONDITIONS, score_labels  # noqa: E402
from semmap.experiments.baselines import (LABELS, runs, load_tuned, tune,  # noqa: E402
                              tuning_sample)
from semmap.experiments.baselines.methods import BASELINES, METHODS, build, sample_params  # noqa: E402
from semmap.cli import main  # noqa: E402
from semmap.core.config import LHS_RANGES  # noqa: E402
from semmap.io.cold import sequence_names  # noqa: E402


@pytest.fixture(scope="module")
def cache(cold_sequences):
    return ex.MapCache({s.name: s for s in cold_sequences})


def _untimed(obj):
    """Drop the timings (CPU seconds differ from run to run) from a result tree."""
    if isinstance(obj, dict):
        return {k: _untimed(v) for k, v in obj.items() if not k.startswith("seconds")}
    if isinstance(obj, list):
        return [_untimed(v) for v in obj]
    return obj


@pytest.mark.parametrize("method", list(METHODS))
def test_samples_cover_the_documented_ranges(method):
    n = 40
    params = sample_params(method, n, seed=4)
    assert params == sample_params(method, n, seed=4) != sample_params(method, n, seed=5)
    for name, (lo, hi, kind) in METHODS[method].ranges.items():
        if name not in params[0]:  # a derived parameter (DenStream's beta * mu, OLARFDSSOM's e_n share)
            continue
        values = [p[name] for p in params]
        assert all(lo <= v <= hi for v in values), name
        if kind == "int":
            assert all(isinstance(v, int) for v in values)
        else:  # one sample per stratum of the (log) range
            f = (lambda v: (math.log(v) - math.log(lo)) / (math.log(hi) - math.log(lo))) if kind == "log" \
                else (lambda v: (v - lo) / (hi - lo))
            assert len({min(int(f(v) * n), n - 1) for v in values}) == n, name
    if method == "DenStream":
        assert all(1.1 <= p["beta"] * p["mu"] <= 5.0 + 1e-9 for p in params)
    if method == "OLARFDSSOM":
        assert all(LHS_RANGES["e_n"][0] <= p["e_n"] <= p["e_b"] for p in params)


@pytest.mark.parametrize("method", BASELINES)
def test_every_baseline_runs_the_protocol_reproducibly(cache, method):
    params = sample_params(method, 3, seed=0)[1]
    first = runs(cache, method, params, condition=2, repetitions=2, seed=9)
    again = runs(cache, method, params, condition=2, repetitions=2, seed=9)
    assert _untimed(first) == _untimed(again)  # same seed, same result
    for r in first:
        assert 0.0 < r["ce_all_dims"] <= 1.0 and 0.0 < r["accuracy"] <= 1.0 and r["clusters"] >= 1
        assert r["ce"] == r["ce_all_dims"]  # no relevances: every dimension counts
        assert r["seconds_per_sample"] >= 0.0


def test_olarfdssom_through_the_hook_is_the_published_protocol(cache):
    cfg = get_config("A")
    for condition in (0, 5):
        done = runs(cache, "OLARFDSSOM", cfg.olarfdssom, condition, repetitions=3, seed=2)
        for r, run in enumerate(done):
            published = ex.all_data_run(cache, cfg, condition, r, 2)
            assert _untimed(run) == published
            assert run["ce"] != run["ce_all_dims"]  # its relevances make a difference


class _Recording(dict):
    def __init__(self, data):
        super().__init__(data)
        self.read = set()

    def __getitem__(self, key):
        self.read.add(key)
        return super().__getitem__(key)


def test_tuning_never_reads_the_reported_test_site(cold_sequences):
    """The parameters used on conditions tested on a site are chosen without any
    of that site's sequences: neither their object vectors nor their labels."""
    for site, condition in TUNING_CONDITIONS.items():
        sequences = _Recording({s.name: s for s in cold_sequences})
        cache = ex.MapCache(sequences)
        runs(cache, "Birch", sample_params("Birch", 1)[0], condition, repetitions=2, seed=0)
        assert sequences.read and not sequences.read & set(sequence_names(site))


@pytest.mark.slow
def test_tuning_resumes_and_runs_on_dask(cold_dir, tmp_path):
    distributed = pytest.importorskip("distributed")
    local = tune(tmp_path / "local", methods=["STREAMKMeans"], samples=3, repetitions=1, seed=1,
                 data_dir=cold_dir, workers=1)
    assert set(local["methods"]["STREAMKMeans"]) == set(TUNING_CONDITIONS)
    samples = (tmp_path / "local" / "tuning" / "STREAMKMeans" / "samples.jsonl").read_text().splitlines()
    assert len(samples) == 3
    # a tuning interrupted after one sample, on a two-worker Dask cluster
    part = tmp_path / "dask" / "tuning" / "STREAMKMeans"
    part.mkdir(parents=True)
    (part / "search.json").write_text((tmp_path / "local" / "tuning" / "STREAMKMeans" / "search.json").read_text())
    (part / "samples.jsonl").write_text(samples[0] + "\n")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True,
                                  dashboard_address=None) as cluster:
        remote = tune(tmp_path / "dask", methods=["STREAMKMeans"], samples=3, repetitions=1, seed=1,
                      data_dir=cold_dir, scheduler=cluster.scheduler_address)
    assert _untimed(remote) == _untimed(local)
    best = local["methods"]["STREAMKMeans"]["Freiburg"]
    rec = tuning_sample(best["sample"], "STREAMKMeans", best["params"], 1, 1, str(cold_dir))
    assert rec["sites"]["Freiburg"]["score"] == best["score"]


def test_the_shipped_parameters_cover_every_method_and_site():
    tuned = load_tuned()
    assert tuned["budget"] == {"samples": 100, "repetitions": 5}
    for method in ("OLARFDSSOM", *BASELINES):
        for site in TUNING_CONDITIONS:
            entry = tuned["methods"][method][site]
            assert entry["failed_samples"] < 100
            build(method, entry["params"], 0)  # the library accepts them


@pytest.mark.slow
def test_reproduce_baselines_quick(cold_dir, tmp_path, capsys):
    out = tmp_path / "tuned"
    argv = ["reproduce", "baselines", "--quick", "--data", str(cold_dir), "--seed", "3"]
    assert main(argv + ["--tune", "--workers", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "Birch" in printed and "µs/sample" in printed
    stored = len(BASELINES) * len(ex.ALL_DATA_CONDITIONS) * 3  # each stock clusterer's 3 runs of each condition
    assert f"trained runs in {os.environ['SEMMAP_RUN_CACHE']} for `semmap reproduce categorizer` ({stored} new)" \
        in printed
    res = json.loads((out / "results.json").read_text())["baselines"]
    assert res["repetitions"] == 3 and res["tuning"]["budget"] == {"samples": 4, "repetitions": 1}
    assert res["methods"] == list(LABELS)
    assert sorted(res["conditions"]) == sorted("/".join(c) for c in ex.ALL_DATA_CONDITIONS)
    for cond in res["conditions"].values():
        assert sorted(cond["methods"]) == sorted(LABELS)
        for label, v in cond["methods"].items():
            assert 0.0 < v["ce_all_dims_mean"] <= 1.0 and v["clusters_mean"] >= 1
            assert ("tests" in v) == (label != "OLARFDSSOM (A)")
    tuned = json.loads((out / "tuned.json").read_text())
    assert set(tuned["methods"]) == {"OLARFDSSOM", *BASELINES}
    report = (out / "report.md").read_text()
    assert "## Against stock on-line clusterers" in report and "baselines.png" in report
    assert (out / "baselines.png").stat().st_size > 20_000
    # the same tuned parameters from the file, in one process: the same numbers
    again = tmp_path / "again"
    assert main(argv + ["--tuned", str(out / "tuned.json"), "--workers", "1", "--no-figures", "--out", str(again)]) == 0
    res2 = json.loads((again / "results.json").read_text())["baselines"]
    assert _untimed(res2) == _untimed(res)
    assert "for `semmap reproduce categorizer` (0 new)" in capsys.readouterr().out  # the same runs again


def test_reproduce_baselines_rejects_bad_arguments(cold_dir, tmp_path, capsys):
    assert main(["reproduce", "all-data", "--tune", "--data", str(cold_dir), "--out", str(tmp_path)]) == 2
    assert "belong to `semmap reproduce baselines`" in capsys.readouterr().err
    assert main(["reproduce", "baselines", "--tuned", str(tmp_path / "none.json"), "--data", str(cold_dir),
                 "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("semmap: error: tuned parameters") and err.count("\n") == 1
    assert main(["reproduce", "baselines", "--config", "B", "--data", str(cold_dir), "--out", str(tmp_path)]) == 2


# ------------------------------------------------- the trained runs kept across commands
BIRCH = {"threshold": 0.3, "branching_factor": 50, "n_clusters": 6}


def _no_training(*args, **kwargs):
    raise AssertionError("trained again: the stored run was not read")


def test_a_trained_run_is_kept_and_read_back_not_trained_again(cache, tmp_path, monkeypatch):
    from semmap.experiments.baselines import evaluation
    from semmap.experiments.baselines.store import RunStore

    store = RunStore(tmp_path / "runs")
    first = evaluation.trained_categories(cache, "Birch", BIRCH, 2, 1, seed=4, store=store)
    assert sorted(first) == sorted(set(sequence_names("Saarbrucken")) | set(sequence_names("Freiburg")))
    assert len(list((tmp_path / "runs").glob("*.npz"))) == 1
    monkeypatch.setattr(evaluation, "build", _no_training)
    again = evaluation.trained_categories(cache, "Birch", BIRCH, 2, 1, seed=4, store=store)
    assert sorted(again) == sorted(first) and all(np.array_equal(again[n], first[n]) for n in first)
    # any other input is another run: trained, so here the refusal to train shows
    for change in (dict(params={**BIRCH, "n_clusters": 7}), dict(repetition=2), dict(seed=5), dict(condition=1)):
        args = {"params": BIRCH, "condition": 2, "repetition": 1, "seed": 4, **change}
        with pytest.raises(AssertionError, match="trained again"):
            evaluation.trained_categories(cache, "Birch", args["params"], args["condition"], args["repetition"],
                                          args["seed"], store=store)


def test_the_baselines_command_leaves_the_runs_the_categorizer_reads(cache, tmp_path, monkeypatch):
    from semmap.experiments.baselines import evaluation
    from semmap.experiments.baselines.store import RunStore

    store = RunStore(tmp_path / "runs")
    done = evaluation.runs(cache, "Birch", BIRCH, 4, repetitions=2, seed=3, timed=False, store=store)
    assert len(list((tmp_path / "runs").glob("*.npz"))) == 2
    test = sequence_names("Saarbrucken")
    true = np.concatenate([cache.sequences[n].node_categories for n in test])
    monkeypatch.setattr(evaluation, "build", _no_training)
    for repetition, run in enumerate(done):
        found = evaluation.trained_categories(cache, "Birch", BIRCH, 4, repetition, seed=3, store=store)
        pred = np.concatenate([found[n] for n in test])
        scored = score_labels(true, pred)
        assert {k: scored[k] for k in ("accuracy", "ce", "ce_all_dims", "clusters")} == \
            {k: run[k] for k in ("accuracy", "ce", "ce_all_dims", "clusters")}


def test_a_damaged_or_unwritable_store_costs_a_training_not_a_result(cache, tmp_path):
    from semmap.experiments.baselines import evaluation
    from semmap.experiments.baselines.store import RunStore

    store = RunStore(tmp_path / "runs")
    first = evaluation.trained_categories(cache, "Birch", BIRCH, 1, 0, seed=0, store=store)
    (path,) = (tmp_path / "runs").glob("*.npz")
    for damage in (b"", b"PK\x03\x04 not a zip", path.read_bytes()[:100]):
        path.write_bytes(damage)
        again = evaluation.trained_categories(cache, "Birch", BIRCH, 1, 0, seed=0, store=store)
        assert all(np.array_equal(again[n], first[n]) for n in first)
        assert store.get(path.stem) is not None  # written anew, whole
    blocked = tmp_path / "a-file"
    blocked.write_text("not a folder")
    found = evaluation.trained_categories(cache, "Birch", BIRCH, 1, 0, seed=0, store=RunStore(blocked))
    assert all(np.array_equal(found[n], first[n]) for n in first)
    assert blocked.read_text() == "not a folder"


def test_the_key_follows_the_training_vectors_and_their_order():
    from semmap.experiments.baselines.store import run_key

    rng = np.random.default_rng(0)
    a, b = rng.random((5, 3)), rng.random((4, 3))
    predicted = {"s": rng.random((2, 3))}
    key = run_key("Birch", "scikit-learn", BIRCH, 0, [a, b], predicted)
    assert key != run_key("Birch", "scikit-learn", BIRCH, 0, [b, a], predicted)  # another order
    changed = a.copy()
    changed[2, 1] = np.nextafter(changed[2, 1], 2.0)  # one vector, one ulp
    assert key != run_key("Birch", "scikit-learn", BIRCH, 0, [changed, b], predicted)
    assert key != run_key("Birch", "scikit-learn", BIRCH, 0, [a, b], {"t": predicted["s"]})
    assert key != run_key("Birch", "scikit-learn", BIRCH, 1, [a, b], predicted)
    assert key == run_key("Birch", "scikit-learn", dict(reversed(BIRCH.items())), 0, [a, b], predicted)

"""`semmap search`: LHS sampling, scoring, resume, local processes and a real Dask cluster."""
from __future__ import annotations

import csv
import json

import pytest

from semmap import get_config
from semmap.cli import main
from semmap.core.config import LHS_RANGES
from semmap.experiments.search import lhs_configs
from semmap.experiments.search import run_search as library_run_search


def run_search(settings: dict):
    return library_run_search(**settings)


def _args(out, cold_dir, **kw):
    base = dict(samples=4, repetitions=1, workers=1, scheduler=None, seed=3, data_dir=str(cold_dir), out=str(out))
    base.update(kw)
    return base


def test_lhs_covers_the_ranges_and_is_seeded():
    cfgs = lhs_configs(50, seed=2)
    assert [c.to_dict() for c in cfgs] == [c.to_dict() for c in lhs_configs(50, seed=2)]
    assert [c.to_dict() for c in cfgs] != [c.to_dict() for c in lhs_configs(50, seed=3)]
    for key in ("a_t", "lp", "beta", "maxcomp", "e_b", "s", "c"):
        lo, hi = LHS_RANGES[key]
        values = sorted(c.olarfdssom[key] for c in cfgs)
        assert lo <= values[0] and values[-1] <= hi
        # Latin Hypercube: one sample in each of the 50 strata
        strata = {min(int((v - lo) / (hi - lo) * 50), 49) for v in values}
        assert len(strata) == 50
    assert all(LHS_RANGES["e_n"][0] <= c.olarfdssom["e_n"] <= c.olarfdssom["e_b"] for c in cfgs)
    s_t = {c.semmap["s_t"] for c in cfgs}
    assert s_t <= set(range(2, 16)) and len(s_t) >= 10
    assert all(c.semmap["a_t"] == get_config("A").semmap["a_t"] for c in cfgs)


def test_search_writes_sorted_results_and_a_usable_best_config(cold_dir, tmp_path, capsys):
    assert main(["search", "--samples", "4", "--repetitions", "1", "--workers", "2", "--seed", "3",
                 "--data", str(cold_dir), "--out", str(tmp_path)]) == 0
    rows = list(csv.DictReader(open(tmp_path / "results.csv")))
    assert len(rows) == 4
    scores = [float(r["1 - CE"]) for r in rows]
    assert scores == sorted(scores, reverse=True)
    best = get_config(tmp_path / "best.json")
    assert best.olarfdssom["a_t"] == pytest.approx(float(rows[0]["OLARFDSSOM a_t"]), rel=1e-8)
    assert "rank" in capsys.readouterr().out


def test_search_resumes_and_gives_the_same_results_whatever_the_workers(cold_dir, tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    run_search(_args(one, cold_dir, workers=1))
    # an interrupted run: two samples done, the last line cut mid-write
    two.mkdir()
    (two / "search.json").write_text((one / "search.json").read_text())
    lines = (one / "samples.jsonl").read_text().splitlines()
    (two / "samples.jsonl").write_text("\n".join(lines[:2]) + "\n" + lines[2][:40])
    run_search(_args(two, cold_dir, workers=2))
    done = [json.loads(x) for x in (two / "samples.jsonl").read_text().splitlines() ]
    assert sorted(r["index"] for r in done) == [0, 1, 2, 3]
    assert (one / "results.csv").read_text() == (two / "results.csv").read_text()


def test_search_refuses_a_folder_of_another_search(cold_dir, tmp_path):
    run_search(_args(tmp_path, cold_dir, samples=1))
    from semmap import InputError

    with pytest.raises(InputError, match="other settings"):
        run_search(_args(tmp_path, cold_dir, samples=2))


def test_search_on_a_real_dask_cluster(cold_dir, tmp_path):
    distributed = pytest.importorskip("distributed")
    local = tmp_path / "local"
    run_search(_args(local, cold_dir, samples=3))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True,
                                  dashboard_address=None) as cluster:
        out = tmp_path / "dask"
        run_search(_args(out, cold_dir, samples=3, scheduler=cluster.scheduler_address))
    assert (out / "results.csv").read_text() == (local / "results.csv").read_text()

"""Latin Hypercube parameter search scored by the all-data protocol (docs/method.md, sections 6 and 7).

Each sample is a configuration drawn by :func:`lhs_configs` over the ranges of
docs/method.md, section 6 (``e_n`` as a fraction of ``e_b``, ``s_t`` an integer); its score is the
mean ``1 - CE`` (1 - clustering error, higher is better) over the six all-data
conditions, each repeated ``repetitions`` times. Samples run in local worker
processes, or on a Dask distributed cluster (``--scheduler ADDRESS``; the
workers must see the data folder). Every finished sample is appended at once to
``OUT/samples.jsonl``, so an interrupted search resumes where it stopped; the
sorted table goes to ``OUT/results.csv`` and the best configuration to
``OUT/best.json``, a file ``--config`` accepts.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ..core.config import CONFIGS, LHS_RANGES, Config, get_config
from ..core.metrics import SCORE_NAME
from ..exceptions import InputError
from .jobs import cold_cache, run_jobs
from .sampling import e_n_of, lhs_unit, scale

__all__ = ["lhs_configs", "score_config", "run_search", "PARAMETERS"]

#: The sampled dimensions, in LHS column order.
PARAMETERS = ("a_t", "lp", "beta", "maxcomp", "e_b", "e_n", "s", "c", "s_t")


def lhs_configs(n: int, seed: int = 0, base: Config | None = None) -> list[Config]:
    """``n`` configurations from a Latin Hypercube over the ranges of docs/method.md, section 6.

    Examples
    --------
    >>> cfgs = lhs_configs(3, seed=1)
    >>> [0.8 <= c.olarfdssom["a_t"] <= 0.999 for c in cfgs]
    [True, True, True]
    >>> all(c.olarfdssom["e_n"] <= c.olarfdssom["e_b"] for c in cfgs)
    True
    """
    base = base or CONFIGS["A"]
    u = lhs_unit(n, len(PARAMETERS), seed)
    out = []
    for i, row in enumerate(u):
        v = dict(zip(PARAMETERS, row))
        som = {k: scale(v[k], *LHS_RANGES[k]) for k in ("a_t", "lp", "beta", "maxcomp", "e_b", "s", "c")}
        som["e_n"] = e_n_of(v["e_n"], som["e_b"])
        s_t = scale(v["s_t"], *LHS_RANGES["s_t"], "int")
        out.append(base.replace({"s_t": s_t}, som, name=f"lhs-{seed}-{i}"))
    return out


def score_config(cfg: Config, repetitions: int, seed: int, data_dir: str) -> dict:
    """All-data protocol for one configuration: mean CE and accuracy over conditions.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``docs/tutorials/dask_search.py`` runs a search:

    >>> from semmap import get_config
    >>> result = score_config(get_config("A"), repetitions=30, seed=0, data_dir="cold-like")
    >>> round(result["score"], 3), sorted(result["conditions"])[:2]
    (0.543, ['Both/Freiburg', 'Both/Saarbrucken'])

    On the COLD-semCTG data: ``0.517``.
    """
    from .paper import all_data

    res = all_data(cold_cache(str(data_dir)), cfg, repetitions, seed)
    conds = {k: v for k, v in res.items() if k != "tests"}
    return {
        "score": float(np.mean([v["ce_mean"] for v in conds.values()])),
        "accuracy": float(np.mean([v["accuracy_mean"] for v in conds.values()])),
        "clusters": float(np.mean([v["clusters_mean"] for v in conds.values()])),
        "conditions": {k: {"ce": v["ce_mean"], "accuracy": v["accuracy_mean"]} for k, v in conds.items()},
    }


def score_sample(index: int, cfg_dict: dict, repetitions: int, seed: int, data_dir: str) -> dict:
    """One job of the search: :func:`score_config` of sample ``index``."""
    cfg = get_config(cfg_dict)
    res = score_config(cfg, repetitions, seed, data_dir)
    return {"index": index, "config": cfg.to_dict(), **res}


def ranked(records: list[dict]) -> list[dict]:
    """Best first: higher mean 1 - CE, then accuracy, then the lower sample index."""
    return sorted(records, key=lambda r: (-r["score"], -r["accuracy"], r["index"]))


def write_results(out: Path, records: list[dict]) -> tuple[Path, Path]:
    """Write results.csv and best.json from records in rank order."""
    # parameters named with their module: SEMMAP and OLARFDSSOM both have an a_t
    cols = ["rank", "index", SCORE_NAME, "accuracy", "clusters", "SEMMAP s_t",
            *(f"OLARFDSSOM {k}" for k in PARAMETERS[:-1])]
    csv_path = out / "results.csv"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for rank, r in enumerate(records, 1):
            som, sem = r["config"]["olarfdssom"], r["config"]["semmap"]
            w.writerow([rank, r["index"], f"{r['score']:.6f}", f"{r['accuracy']:.6f}", f"{r['clusters']:.3f}",
                        sem["s_t"], *(f"{som[k]:.9g}" for k in PARAMETERS[:-1])])
    best = records[0]
    best_path = out / "best.json"
    best_path.write_text(json.dumps({**best["config"], "name": f"search-best-{best['index']}",
                                     "search": {"sample": best["index"], "score": best["score"],
                                                "accuracy": best["accuracy"]}}, indent=1))
    return csv_path, best_path


def run_search(out, samples: int = 100, repetitions: int = 5, seed: int = 0, data_dir=None, workers=None,
               scheduler=None) -> list[dict]:
    """Run (or resume) a search in folder ``out``; returns every sample's record, best
    first, and writes ``OUT/results.csv`` and ``OUT/best.json`` (``semmap search``).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``docs/tutorials/dask_search.py`` runs a search:

    >>> records = run_search("out/search", samples=4, repetitions=1, data_dir="cold-like", workers=1)
    >>> len(records), records[0]["score"] >= records[-1]["score"]
    (4, True)
    """
    from ..io.cold import cold_data_dir

    for option, value in (("samples", samples), ("repetitions", repetitions)):
        if value < 1:
            raise InputError(f"{option}: must be at least 1, got {value}")
    data_dir = str(cold_data_dir(data_dir))
    cold_cache(data_dir, origin="--data")  # missing or bad data: one clear error before anything is written
    out = Path(out)
    configs = lhs_configs(samples, seed)
    jobs = [(i, configs[i].to_dict(), repetitions, seed, data_dir) for i in range(len(configs))]
    meta = {"samples": samples, "repetitions": repetitions, "seed": seed}
    done = run_jobs(out, meta, jobs, score_sample, workers, scheduler, desc="search")
    records = ranked(list(done.values()))
    write_results(out, records)
    return records

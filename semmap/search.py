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
import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from .config import CONFIGS, LHS_RANGES, Config, get_config
from .exceptions import InputError
from .metrics import SCORE_DEFINITION, SCORE_NAME

__all__ = ["lhs_configs", "lhs_unit", "score_config", "run_search", "run_jobs", "PARAMETERS"]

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
        som = {}
        for k in ("a_t", "lp", "beta", "maxcomp", "e_b", "s", "c"):
            lo, hi = LHS_RANGES[k]
            som[k] = float(lo + v[k] * (hi - lo))
        lo_en = LHS_RANGES["e_n"][0]
        som["e_n"] = float(lo_en + v["e_n"] * max(som["e_b"] - lo_en, 0.0))
        lo, hi = LHS_RANGES["s_t"]
        s_t = int(min(hi, math.floor(lo + v["s_t"] * (hi - lo + 1))))
        out.append(base.replace({"s_t": s_t}, som, name=f"lhs-{seed}-{i}"))
    return out


def lhs_unit(n: int, d: int, seed: int = 0) -> np.ndarray:
    """``n`` points of a seeded Latin Hypercube in the unit cube [0, 1)^d.

    Examples
    --------
    >>> u = lhs_unit(4, 2, seed=0)
    >>> u.shape, sorted((u[:, 0] * 4).astype(int).tolist())
    ((4, 2), [0, 1, 2, 3])
    """
    from scipy.stats import qmc

    if n < 1:
        raise InputError(f"n: must be at least 1, got {n}")
    return qmc.LatinHypercube(d=d, seed=np.random.default_rng(seed)).random(n)


_WORKER_CACHE: dict = {}


def _cache_for(data_dir: str, origin: str | None = None):
    """One MapCache per process and data folder (maps are reused across samples)."""
    from .datasets import load_cold
    from .experiments import MapCache

    cache = _WORKER_CACHE.get(data_dir)
    if cache is None:
        cache = MapCache({s.name: s for s in load_cold(data_dir, origin=origin)})
        _WORKER_CACHE[data_dir] = cache
    return cache


def score_config(cfg: Config, repetitions: int, seed: int, data_dir: str) -> dict:
    """All-data protocol for one configuration: mean CE and accuracy over conditions.

    Examples
    --------
    With the COLD-semCTG data (``docs/tutorials/dask_search.py`` runs a search):

    >>> from semmap import get_config
    >>> result = score_config(get_config("A"), repetitions=30, seed=0, data_dir="cold-semctg")  # doctest: +SKIP
    >>> round(result["score"], 3), sorted(result["conditions"])[:2]  # doctest: +SKIP
    (0.517, ['Both/Freiburg', 'Both/Saarbrucken'])
    """
    from .experiments import all_data

    res = all_data(_cache_for(str(data_dir)), cfg, repetitions, seed)
    conds = {k: v for k, v in res.items() if k != "tests"}
    return {
        "score": float(np.mean([v["ce_mean"] for v in conds.values()])),
        "accuracy": float(np.mean([v["accuracy_mean"] for v in conds.values()])),
        "clusters": float(np.mean([v["clusters_mean"] for v in conds.values()])),
        "conditions": {k: {"ce": v["ce_mean"], "accuracy": v["accuracy_mean"]} for k, v in conds.items()},
    }


def _score_sample(index: int, cfg_dict: dict, repetitions: int, seed: int, data_dir: str) -> dict:
    cfg = get_config(cfg_dict)
    res = score_config(cfg, repetitions, seed, data_dir)
    return {"index": index, "config": cfg.to_dict(), **res}


def _read_done(path: Path) -> dict[int, dict]:
    done = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rec = json.loads(line)
                done[int(rec["index"])] = rec
            except (ValueError, KeyError, TypeError):
                continue  # a line cut by an interruption: that sample runs again
    return done


def _append(path: Path, rec: dict) -> None:
    with open(path, "a") as fh:
        fh.write(json.dumps(rec, sort_keys=True) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def _ranked(records: list[dict]) -> list[dict]:
    """Best first: higher mean 1 - CE, then accuracy, then the lower sample index."""
    return sorted(records, key=lambda r: (-r["score"], -r["accuracy"], r["index"]))


def _write_results(out: Path, records: list[dict]) -> tuple[Path, Path]:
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


def run_search(args) -> int:
    """``semmap search``: run (or resume) a search and write its results.

    Examples
    --------
    ``args`` holds the options of ``semmap search`` (what the command passes):

    >>> from semmap.cli import build_parser
    >>> args = build_parser().parse_args(["search", "--samples", "4", "--out", "out/search"])
    >>> args.samples, args.repetitions, args.scheduler
    (4, 5, None)
    >>> run_search(args)  # doctest: +SKIP
    0
    """
    from .datasets import cold_data_dir
    from .report import table

    for option, value in (("--samples", args.samples), ("--repetitions", args.repetitions)):
        if value < 1:
            raise InputError(f"{option}: must be at least 1, got {value}")
    data_dir = str(cold_data_dir(args.data))
    _cache_for(data_dir, origin="--data")  # missing or bad data: one clear error before anything is written
    out = Path(args.out)
    configs = lhs_configs(args.samples, args.seed)
    jobs = [(i, configs[i].to_dict(), args.repetitions, args.seed, data_dir) for i in range(len(configs))]
    meta = {"samples": args.samples, "repetitions": args.repetitions, "seed": args.seed}
    done = run_jobs(out, meta, jobs, _score_sample, args.workers, args.scheduler, desc="search")
    records = _ranked(list(done.values()))
    csv_path, best_path = _write_results(out, records)
    top = records[:10]
    print(f"score: mean {SCORE_DEFINITION}; over the six all-data conditions x {args.repetitions} repetitions")
    print(table(["rank", "sample", f"{SCORE_NAME} (mean)", "accuracy (mean)", "clusters", "SEMMAP s_t",
                 "OLARFDSSOM a_t", "OLARFDSSOM lp", "OLARFDSSOM maxcomp"],
                [[k + 1, r["index"], f"{r['score']:.4f}", f"{r['accuracy']:.4f}", f"{r['clusters']:.1f}",
                  r["config"]["semmap"]["s_t"], f"{r['config']['olarfdssom']['a_t']:.4f}",
                  f"{r['config']['olarfdssom']['lp']:.4f}", f"{r['config']['olarfdssom']['maxcomp']:.1f}"]
                 for k, r in enumerate(top)]))
    print(f"wrote {csv_path} and {best_path} (use it with --config {best_path})")
    return 0


def run_jobs(out: Path, meta: dict, jobs: list[tuple], fn, workers=None, scheduler=None,
             desc: str = "search") -> dict[int, dict]:
    """Run ``fn(*job)`` for every job not yet recorded in ``OUT/samples.jsonl``.

    The machinery of every LHS search (``semmap search``, the tuning of the
    baselines): ``job[0]`` is the sample index, ``fn`` a module-level function
    returning a JSON-able record with that ``"index"``; each record is appended
    (and fsynced) as soon as it is done, so an interrupted run resumes; ``meta``
    (in ``OUT/search.json``) must match the folder's earlier run. Jobs run in
    ``workers`` local processes or on the Dask cluster at ``scheduler``.
    Returns every record by index.

    Examples
    --------
    Any job function can run this way (``workers=1``: in this process; more, or a
    Dask ``scheduler``, need a module-level function):

    >>> import tempfile, pathlib
    >>> def square(index, value):
    ...     return {"index": index, "value": value * value}
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> done = run_jobs(out, {"what": "squares"}, [(i, i) for i in range(3)], square, workers=1)
    >>> [done[i]["value"] for i in sorted(done)]
    [0, 1, 4]
    """
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    meta_path = out / "search.json"
    if meta_path.exists():
        old = json.loads(meta_path.read_text())
        if {k: old.get(k) for k in meta} != meta:
            raise InputError(f"{out} holds a search with other settings {old}; use another --out")
    meta_path.write_text(json.dumps(meta))
    samples_path = out / "samples.jsonl"
    done = _read_done(samples_path)
    if samples_path.exists():  # drop a line cut by an interruption before appending
        tmp = samples_path.with_suffix(".jsonl.tmp")
        tmp.write_text("".join(json.dumps(done[i], sort_keys=True) + "\n" for i in sorted(done)))
        os.replace(tmp, samples_path)
    todo = [job for job in jobs if job[0] not in done]
    if done:
        print(f"resuming: {len(done)} of {len(jobs)} samples already done", file=sys.stderr)
    with tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc=desc, unit="sample", disable=None,
              file=sys.stderr) as bar:
        for rec in _execute(todo, workers, scheduler, fn):
            done[rec["index"]] = rec
            _append(samples_path, rec)
            bar.update(1)
    return done


def _execute(jobs, workers, scheduler, fn=_score_sample):
    """Yield finished records of ``fn(*job)``, in completion order."""
    if not jobs:
        return
    if scheduler:
        try:
            from distributed import Client, as_completed as dask_completed
        except ImportError:
            raise InputError("--scheduler needs the distributed extra: pip install 'semmap[distributed]'") from None
        with Client(scheduler) as client:
            futures = [client.submit(fn, *job, pure=False) for job in jobs]
            for fut in dask_completed(futures):
                yield fut.result()
        return
    workers = workers or os.cpu_count() or 1
    if workers <= 1:
        for job in jobs:
            yield fn(*job)
        return
    with ProcessPoolExecutor(max_workers=workers, initializer=_ignore_interrupts) as pool:
        futures = [pool.submit(fn, *job) for job in jobs]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        except BaseException:  # Ctrl-C or an error: drop the samples not started
            pool.shutdown(wait=True, cancel_futures=True)
            raise


def _ignore_interrupts() -> None:
    """Worker processes leave Ctrl-C to the main process, which reports it once."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)

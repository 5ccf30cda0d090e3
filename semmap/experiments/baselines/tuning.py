"""Tuning every method on the training conditions only (``semmap reproduce baselines --tune``)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ... import __version__
from ...exceptions import InputError
from ..jobs import cold_cache, run_jobs
from ..protocol import TUNING_CONDITIONS, condition_key
from .evaluation import runs
from .methods import BASELINES, METHODS, sample_params

__all__ = ["TUNED_PATH", "BUDGET", "QUICK_BUDGET", "tuning_sample", "tune", "load_tuned"]

#: the parameters shipped with semmap (``semmap reproduce baselines`` reads them unless told otherwise)
TUNED_PATH = Path(__file__).with_name("tuned.json")
#: the budget of `semmap search`'s defaults, given to every method
BUDGET = {"samples": 100, "repetitions": 5}
QUICK_BUDGET = {"samples": 4, "repetitions": 1}


def tuning_sample(index: int, method: str, params: dict, repetitions: int, seed: int, data_dir: str) -> dict:
    """Score one parameter sample on every tuning condition (a job of :func:`semmap.experiments.jobs.run_jobs`).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as one job of :func:`tune`:

    >>> rec = tuning_sample(0, "Birch", {"threshold": 0.5}, repetitions=2, seed=0, data_dir="cold-like")
    >>> rec["method"], sorted(rec["sites"]), rec["sites"]["Freiburg"]["condition"]
    ('Birch', ['Freiburg', 'Saarbrucken'], 'Saarbrucken/Saarbrucken')
    """
    cache = cold_cache(str(data_dir))
    rec = {"index": index, "method": method, "params": params, "sites": {}}
    for site, condition in TUNING_CONDITIONS.items():
        try:
            done = runs(cache, method, params, condition, repetitions, seed, timed=False)
        except Exception as exc:  # a sample the library refuses: recorded, ranked last
            rec["sites"][site] = {"score": 0.0, "accuracy": 0.0, "clusters": 0.0, "error": f"{type(exc).__name__}: {exc}"}
            continue
        rec["sites"][site] = {
            "score": float(np.mean([r["ce"] for r in done])),
            "accuracy": float(np.mean([r["accuracy"] for r in done])),
            "clusters": float(np.mean([r["clusters"] for r in done])),
            "condition": condition_key(condition),
        }
    return rec


def tune(out, methods=None, samples: int = BUDGET["samples"], repetitions: int = BUDGET["repetitions"],
         seed: int = 0, data_dir=None, workers=None, scheduler=None) -> dict:
    """Tune ``methods`` (default: OLARFDSSOM and every baseline); returns (and
    writes to ``OUT/tuned.json``) the chosen parameters per method and test site.
    Each method's samples go to ``OUT/tuning/<method>/samples.jsonl`` (resumable).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as what ``semmap reproduce baselines --tune`` runs:

    >>> tuned = tune("out/tuning", methods=["DBSTREAM"], samples=2, repetitions=1, data_dir="cold-like")
    >>> sorted(tuned["methods"]), sorted(tuned["methods"]["DBSTREAM"]), tuned["budget"]
    (['DBSTREAM'], ['Freiburg', 'Saarbrucken'], {'samples': 2, 'repetitions': 1})
    >>> sorted(p.name for p in Path("out/tuning").iterdir())
    ['tuned.json', 'tuning']
    """
    from ...io.cold import cold_data_dir

    if samples < 1 or repetitions < 1:
        raise InputError("tuning: --samples and --tune-repetitions must be at least 1")
    data_dir = str(cold_data_dir(data_dir))
    out = Path(out)
    chosen = {}
    for method in methods or ("OLARFDSSOM", *BASELINES):
        params = sample_params(method, samples, seed)
        jobs = [(i, method, p, repetitions, seed, data_dir) for i, p in enumerate(params)]
        meta = {"method": method, "samples": samples, "repetitions": repetitions, "seed": seed}
        done = run_jobs(out / "tuning" / method, meta, jobs, tuning_sample, workers, scheduler, desc=f"tune {method}")
        chosen[method] = {}
        for site in TUNING_CONDITIONS:
            ranked = sorted(done.values(), key=lambda r: (-r["sites"][site]["score"], -r["sites"][site]["accuracy"],
                                                          r["index"]))
            best = ranked[0]
            chosen[method][site] = {"params": best["params"], "sample": best["index"], **best["sites"][site],
                                    "failed_samples": sum("error" in r["sites"][site] for r in ranked)}
    tuned = {"semmap_version": __version__, "seed": seed, "budget": {"samples": samples, "repetitions": repetitions},
             "tuned_on": {site: condition_key(c) for site, c in TUNING_CONDITIONS.items()},
             "ranges": {m: {k: list(v) for k, v in METHODS[m].ranges.items()} for m in chosen},
             "methods": chosen}
    out.mkdir(parents=True, exist_ok=True)
    (out / "tuned.json").write_text(json.dumps(tuned, indent=1, sort_keys=True) + "\n")
    return tuned


def load_tuned(path=None) -> dict:
    """The tuned parameters (``semmap/experiments/baselines/tuned.json`` by default).

    Examples
    --------
    After ``semmap reproduce baselines --tune`` has written them:

    >>> tuned = load_tuned()
    >>> "OLARFDSSOM" in tuned["methods"]
    True
    """
    path = Path(path) if path else TUNED_PATH
    try:
        tuned = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"tuned parameters {path}: cannot be read ({exc})") from None
    missing = [m for m in ("OLARFDSSOM", *BASELINES) if set(TUNING_CONDITIONS) - set(tuned.get("methods", {}).get(m, {}))]
    if missing:
        raise InputError(f"tuned parameters {path}: no parameters for {missing} (run with --tune)")
    return tuned



"""The all-data protocol for OLARFDSSOM and every stock clusterer: ``results.json``'s ``baselines`` part."""
from __future__ import annotations

import time
import warnings

import numpy as np

from ...core.config import CONFIGS
from ...exceptions import InputError
from ...io.cold import sequence_names
from ..jobs import cold_cache, execute
from ..protocol import ALL_DATA_CONDITIONS, public, score, train_condition
from ..statistics import stat_tests, summarize
from .methods import BASELINES, build

__all__ = ["PUBLISHED", "TUNED", "LABELS", "evaluate"]

PUBLISHED = "OLARFDSSOM (A)"
TUNED = "OLARFDSSOM (tuned)"
#: report rows: label -> method
LABELS = {PUBLISHED: "OLARFDSSOM", TUNED: "OLARFDSSOM", **{b: b for b in BASELINES}}


def _cfg():
    return CONFIGS["A"]  # every method sees configuration A's SEMMAP node streams


def run_seed(seed: int, condition: int, repetition: int) -> int:
    """The seed of a stochastic method in one repetition (apart from the order's stream)."""
    return int(np.random.SeedSequence([int(seed), int(condition), int(repetition), 16]).generate_state(1)[0])


def runs(cache, method: str, params: dict, condition: int, repetitions: int, seed: int,
         timed: bool = True, each=None) -> list[dict]:
    """``repetitions`` runs of one all-data condition with one method; each run's
    score plus its CPU seconds per training sample (learning only). ``timed``:
    an untimed run first, so that no clock counts loading compiled kernels.
    ``each(repetition, model)``: more keys for each run's record, from its trained model."""
    from threadpoolctl import threadpool_limits

    cfg = _cfg()
    train, test = ALL_DATA_CONDITIONS[condition]
    n_train = sum(cache.get(n, cfg.semmap).emitted.shape[0] for n in sequence_names(train))
    for name in sequence_names(test):
        cache.get(name, cfg.semmap)  # maps are built before any clock starts
    out = []
    # one thread per process (jobs run in parallel instead): scikit-learn's
    # thread pools cost ten times the work on these small batches
    with threadpool_limits(1), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # e.g. Birch finding fewer subclusters than n_clusters
        if timed:
            train_condition(cache, cfg, condition, 0, seed, build(method, params, run_seed(seed, condition, 0)))
        for r in range(repetitions):
            model = build(method, params, run_seed(seed, condition, r))
            t0 = time.process_time()
            model = train_condition(cache, cfg, condition, r, seed, model)
            seconds = time.process_time() - t0
            res = public(score(model, cache, cfg, list(sequence_names(test))))
            res["seconds_per_sample"] = seconds / n_train
            if each is not None:
                res.update(each(r, model))
            out.append(res)
    return out


def evaluate_job(index: int, label: str, params: dict, condition: int, repetitions: int, seed: int,
                 data_dir: str) -> dict:
    """All repetitions of one (method, condition): a job of :func:`semmap.experiments.jobs.execute`."""
    cache = cold_cache(str(data_dir))
    done = runs(cache, LABELS[label], params, condition, repetitions, seed)
    test = sequence_names(ALL_DATA_CONDITIONS[condition][1])
    categories = np.unique(np.concatenate([cache.sequences[n].node_categories for n in test])).size
    return {"index": index, "label": label, "condition": condition, "params": params, "runs": done,
            "categories": int(categories)}


def evaluate(tuned: dict, repetitions: int = 30, seed: int = 0, data_dir=None, workers=None, scheduler=None) -> dict:
    """The all-data protocol for every method: ``results.json``'s ``baselines`` part.

    Examples
    --------
    ``semmap reproduce baselines`` runs ``evaluate(load_tuned(), repetitions=30)``:
    one :func:`evaluate_job` per method and condition (8 x 6), each of them like this
    one, on ``cold-like``, a small simulated stand-in for the COLD-semCTG data
    (:func:`semmap.sim.cold_like`; give your data folder instead):

    >>> from semmap.experiments.baselines.tuning import load_tuned
    >>> params = load_tuned()["methods"]["Birch"]["Freiburg"]["params"]
    >>> job = evaluate_job(0, "Birch", params, 1, repetitions=2, seed=0, data_dir="cold-like")
    >>> job["label"], ALL_DATA_CONDITIONS[job["condition"]], len(job["runs"])
    ('Birch', ('Freiburg', 'Freiburg'), 2)
    """
    from ...io.cold import cold_data_dir

    if repetitions < 1:
        raise InputError("--repetitions: must be at least 1")
    data_dir = str(cold_data_dir(data_dir))
    jobs = []
    for label, method in LABELS.items():
        for ci, (_, test) in enumerate(ALL_DATA_CONDITIONS):
            params = CONFIGS["A"].olarfdssom if label == PUBLISHED else tuned["methods"][method][test]["params"]
            jobs.append((len(jobs), label, dict(params), ci, repetitions, seed, data_dir))
    records = sorted(execute(jobs, workers, scheduler, evaluate_job), key=lambda r: r["index"])
    conditions = {}
    for ci, (train, test) in enumerate(ALL_DATA_CONDITIONS):
        rows = {r["label"]: r for r in records if r["condition"] == ci}
        reference = rows[PUBLISHED]["runs"]
        cond = {}
        for label in LABELS:
            done = rows[label]["runs"]
            entry = {**summarize(done, ("ce", "ce_all_dims", "accuracy", "clusters", "seconds_per_sample")),
                     "params": rows[label]["params"], "repetitions": repetitions}
            if label != PUBLISHED and repetitions > 1:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # scipy on nearly identical samples
                    entry["tests"] = {key: stat_tests(np.array([r[key] for r in done]),
                                                      np.array([r[key] for r in reference]))
                                      for key in ("ce_all_dims", "accuracy")}
            cond[label] = entry
        conditions[f"{train}/{test}"] = {"categories": rows[PUBLISHED]["categories"], "methods": cond}
    return {"methods": list(LABELS), "repetitions": repetitions, "seed": seed,
            "tuning": {k: tuned[k] for k in ("budget", "tuned_on", "seed", "ranges")},
            "conditions": conditions}



"""The all-data protocol for OLARFDSSOM and every stock clusterer: ``results.json``'s ``baselines`` part."""
from __future__ import annotations

import time
import warnings

import numpy as np

from ...core.config import CONFIGS
from ...exceptions import InputError
from ...io.cold import sequence_names
from ..jobs import cold_cache, execute
from ..protocol import ALL_DATA_CONDITIONS, public, relevances_of, score_labels, train_condition, training_order
from ..statistics import stat_tests, summarize
from .methods import BASELINES, METHODS, build
from .store import RunStore, run_key

__all__ = ["PUBLISHED", "TUNED", "LABELS", "evaluate", "runs", "trained_categories"]

PUBLISHED = "OLARFDSSOM (A)"
TUNED = "OLARFDSSOM (tuned)"
#: report rows: label -> method
LABELS = {PUBLISHED: "OLARFDSSOM", TUNED: "OLARFDSSOM", **{b: b for b in BASELINES}}


def _cfg():
    return CONFIGS["A"]  # every method sees configuration A's SEMMAP node streams


def run_seed(seed: int, condition: int, repetition: int) -> int:
    """The seed of a stochastic method in one repetition (apart from the order's stream)."""
    return int(np.random.SeedSequence([int(seed), int(condition), int(repetition), 16]).generate_state(1)[0])


def _asked(condition: int) -> list[str]:
    """Every sequence a run of ``condition`` categorizes the nodes of: its training and test sequences."""
    train, test = ALL_DATA_CONDITIONS[condition]
    return sorted(set(sequence_names(train)) | set(sequence_names(test)))


def _categories(model, cache, cfg, names) -> dict[str, np.ndarray]:
    return {n: np.asarray(model.predict(cache.get(n, cfg.semmap).node_objects), dtype=np.int64) for n in names}


def _key(cache, cfg, method: str, params: dict, condition: int, repetition: int, seed: int, names) -> str:
    return run_key(method, METHODS[method].library, params, run_seed(seed, condition, repetition),
                   [cache.get(n, cfg.semmap).emitted for n in training_order(condition, repetition, seed)],
                   {n: cache.get(n, cfg.semmap).node_objects for n in names})


def _scored(model, found: dict, cache, test) -> dict:
    """:func:`~semmap.experiments.protocol.score` of the test nodes from their categories ``found``."""
    true = np.concatenate([cache.sequences[n].node_categories for n in test])
    return public(score_labels(true, np.concatenate([found[n] for n in test]), relevances_of(model)))


def runs(cache, method: str, params: dict, condition: int, repetitions: int, seed: int,
         timed: bool = True, store: RunStore | None = None) -> list[dict]:
    """``repetitions`` runs of one all-data condition with one method; each run's
    score plus its CPU seconds per training sample (learning only). ``timed``:
    an untimed run first, so that no clock counts loading compiled kernels.
    ``store``: where each trained stock clusterer's categories are kept for
    :func:`trained_categories` (every run is trained here all the same: its time is measured).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead): two runs of Freiburg/Freiburg, the same with the same seed:

    >>> from semmap.experiments.protocol import MapCache
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> params = {"n_clusters": 5, "reassignment_ratio": 0.01}
    >>> done = runs(cache, "MiniBatchKMeans", params, 1, repetitions=2, seed=0, timed=False)
    >>> sorted(done[0]), done[0]["clusters"] <= 5
    (['accuracy', 'ce', 'ce_all_dims', 'clusters', 'seconds_per_sample'], True)
    >>> again = runs(cache, "MiniBatchKMeans", params, 1, repetitions=2, seed=0, timed=False)
    >>> [r["accuracy"] for r in again] == [r["accuracy"] for r in done]
    True
    """
    from threadpoolctl import threadpool_limits

    cfg = _cfg()
    train, test = ALL_DATA_CONDITIONS[condition]
    n_train = sum(cache.get(n, cfg.semmap).emitted.shape[0] for n in sequence_names(train))
    stored = store is not None and METHODS[method].library != "semmap"
    names = _asked(condition) if stored else list(sequence_names(test))
    for name in names:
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
            found = _categories(model, cache, cfg, names)
            if stored:
                store.put(_key(cache, cfg, method, params, condition, r, seed, names), found)
            res = _scored(model, found, cache, sequence_names(test))
            res["seconds_per_sample"] = seconds / n_train
            out.append(res)
    return out


def trained_categories(cache, method: str, params: dict, condition: int, repetition: int, seed: int,
                       store: RunStore | None = None) -> dict[str, np.ndarray]:
    """The categories that ``method`` trained on one repetition of ``condition`` (as in
    :func:`runs`) gives every node of the condition's training and test sequences,
    by sequence; read from ``store`` (default: :class:`~.store.RunStore`'s folder)
    when a run of the same inputs is there, else trained now and kept there.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead); the second call reads what the first trained:

    >>> from semmap.experiments.protocol import MapCache
    >>> from semmap.io.cold import load_cold
    >>> from semmap.experiments.baselines.store import RunStore
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> store = RunStore("runs")
    >>> params = {"n_clusters": 5, "reassignment_ratio": 0.01}
    >>> found = trained_categories(cache, "MiniBatchKMeans", params, 1, 0, seed=0, store=store)
    >>> len(found), sorted(found)[0], found["freiburg_1_cloudy_1"].shape
    (6, 'freiburg_1_cloudy_1', (81,))
    >>> again = trained_categories(cache, "MiniBatchKMeans", params, 1, 0, seed=0, store=store)
    >>> all((again[n] == found[n]).all() for n in found)
    True
    """
    from threadpoolctl import threadpool_limits

    cfg = _cfg()
    store = store if store is not None else RunStore()
    names = _asked(condition)
    key = _key(cache, cfg, method, params, condition, repetition, seed, names)
    found = store.get(key, names)
    if found is None:
        with threadpool_limits(1), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = train_condition(cache, cfg, condition, repetition, seed,
                                    build(method, params, run_seed(seed, condition, repetition)))
            found = _categories(model, cache, cfg, names)
        store.put(key, found)
    return found


def evaluate_job(index: int, label: str, params: dict, condition: int, repetitions: int, seed: int,
                 data_dir: str) -> dict:
    """All repetitions of one (method, condition): a job of :func:`semmap.experiments.jobs.execute`."""
    cache = cold_cache(str(data_dir))
    done = runs(cache, LABELS[label], params, condition, repetitions, seed, store=RunStore())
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



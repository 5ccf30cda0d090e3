"""One repetition of one condition with one candidate: its scores and its naming shares."""
from __future__ import annotations

import dataclasses

import numpy as np

from ...core.categorizers import MapContext
from ...core.config import Config
from ...core.metrics import accuracy, clustering_error, clustering_error_all_dims, n_clusters
from ...io.cold import sequence_names
from ...exceptions import InputError
from ..jobs import Workers, cold_cache
from ..protocol import ALL_DATA_CONDITIONS, MapCache, draw_labels, training_order
from .candidates import CLUSTER_NAMING, DEFAULT_NAMING, NamingRule, as_candidate, categorize, train_candidate
from .naming_rules import NamingContext, name_places

#: named places per true category in the naming experiment
NAMING_K = (1, 2, 5)


def run_condition(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int,
                  context: MapContext | None, ks=NAMING_K) -> dict:
    """One repetition of one condition with one categorizer (None: the paper's
    OLARFDSSOM): accuracy, 1 - CE and clusters on the test nodes, and for every
    ``k`` the share of test nodes named right by each naming rule.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce categorizer`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.core.categorizers import get_categorizer
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> run = run_condition(cache, get_config("A"), 0, 0, 0, get_categorizer("mapcontext"))
    >>> round(run["accuracy"], 3), round(run["naming_k1"], 3), run["clusters"]
    (0.691, 0.666, 10)
    """
    return run_many(cache, cfg, condition, repetition, seed, [(context, ks)])[0]


def _training_key(cand) -> tuple:
    # what train_candidate reads of a candidate: a path context of alpha 0 leaves the stream as it is
    return (cand.context.alpha if cand.context is not None else 0.0, cand.scaling, cand.learn_zero)


def run_many(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int, items) -> list[dict]:
    """:func:`run_condition` of each ``(categorizer, ks)`` of ``items`` in one
    repetition, each as if alone (the same numbers), with the work they share done
    once: one place model per training stream (the map votes of the screening all
    learn the paper's), one categorization per categorizer whatever its naming
    rule, one label draw per ``k`` and one naming per rule.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as the screening runs every idea of a stage:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> a, b = run_many(cache, get_config("A"), 0, 0, 0, [(None, (1,)), (MapContext(), ())])
    >>> round(a["accuracy"], 4), round(a["naming_k1"], 4), round(b["accuracy"], 4), sorted(b)
    (0.7295, 0.5727, 0.7205, ['accuracy', 'ce', 'ce_all_dims', 'clusters'])
    >>> a == run_condition(cache, get_config("A"), 0, 0, 0, None, ks=(1,))
    True
    """
    train_names, test = (list(sequence_names(side)) for side in ALL_DATA_CONDITIONS[condition])
    needed = sorted(set(test) | set(train_names))
    true = np.concatenate([cache.sequences[n].node_categories for n in test])
    models, categorized, labels, contexts, named = {}, {}, {}, {}, {}
    out = []
    for context, ks in items:
        cand = as_candidate(context)
        tkey = _training_key(cand)
        som = models.get(tkey)
        if som is None:
            som = models[tkey] = train_candidate(cache, cfg, training_order(condition, repetition, seed), cand)
        ckey = (tkey, dataclasses.replace(cand, naming=None))
        done = categorized.get(ckey)
        if done is None:
            categories = {name: categorize(som, cache.get(name, cfg.semmap), cand) for name in needed}
            pred = np.concatenate([categories[n] for n in test])
            relevances = dict(zip(som.cluster_ids_.tolist(), som.relevances_))
            scores = {"accuracy": float(accuracy(true, pred)),
                      "ce": float(clustering_error(true, pred, relevances=relevances, threshold=0.5)),
                      "ce_all_dims": float(clustering_error_all_dims(true, pred)),
                      "clusters": int(n_clusters(pred))}
            done = categorized[ckey] = (categories, scores)
        categories, scores = done
        run = dict(scores)
        rule = cand.naming or (CLUSTER_NAMING if cand.context is None else DEFAULT_NAMING)

        def names(r, k):
            key = (ckey, k, r)
            if key not in named:
                if k not in labels:
                    labels[k] = draw_labels(cache, cfg, condition, repetition, seed, k)
                if (ckey, k) not in contexts:
                    contexts[ckey, k] = NamingContext(cache, cfg, som, categories, test, *labels[k])
                named[key] = name_places(r, contexts[ckey, k])
            return named[key]

        for k in ks:
            for key, r in (("cluster_naming", CLUSTER_NAMING), ("nearest_in_cluster", DEFAULT_NAMING),
                           ("nearest", NamingRule("nearest"))):
                run[f"{key}_k{k}"] = float(np.mean(names(r, k) == true))
            run[f"unnamed_k{k}"] = float(np.mean(names(CLUSTER_NAMING, k) == -1))
            # the naming rule of each categorizer: the paper's names clusters; mapcontext
            # names a place by the nearest labelled place of its category (module docstring)
            run[f"naming_k{k}"] = float(np.mean(names(rule, k) == true))
        out.append(run)
    return out


def runs(cache, cfg, condition, repetitions, seed, context, ks=NAMING_K) -> list[dict]:
    return [run_condition(cache, cfg, condition, r, seed, context, ks) for r in range(repetitions)]


def _task(index: int, data_dir: str, cfg: Config, seed: int, condition: int, repetition: int, items) -> dict:
    """One job of :class:`Runner`: :func:`run_many` in a worker process (its maps built once per process)."""
    return {"index": index, "runs": run_many(cold_cache(data_dir), cfg, condition, repetition, seed, items)}


def _call(index: int, data_dir: str, fn, args) -> dict:
    """One job of :meth:`Runner.map`: ``fn(cache, *args)`` in a worker process."""
    return {"index": index, "result": fn(cold_cache(data_dir), *args)}


class Runner:
    """Where the research loop's repetitions run: this process (``workers=1``),
    local worker processes or the Dask cluster at ``scheduler``, through the one
    job runner (:func:`semmap.experiments.jobs.execute`). Each job is a pure
    function of its arguments and the results are gathered in the order asked,
    so the numbers do not depend on where or in which order the jobs ran.

    Workers load the COLD data from ``data_dir`` (needed unless ``workers=1``).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), three repetitions of condition 4 in this process:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> [paper] = Runner(cache, get_config("A"), seed=0).runs([(4, None, (1,), 3)])
    >>> [round(run["accuracy"], 3) for run in paper]
    [0.725, 0.707, 0.716]
    """

    def __init__(self, cache: MapCache, cfg: Config, seed: int = 0, workers: int | None = 1, scheduler=None,
                 data_dir=None, progress=None):
        if (scheduler or workers != 1) and data_dir is None:
            raise InputError("the research loop's workers need the data folder (data_dir)")
        self.cache, self.cfg, self.seed, self.progress = cache, cfg, int(seed), progress
        self.workers, self.scheduler = workers, scheduler
        self.data_dir = None if data_dir is None else str(data_dir)
        # one set of workers for every round: each keeps its maps, rings and data between rounds
        self.pool = None if self.local else Workers(workers, scheduler)

    def close(self) -> None:
        """Stop the workers (``with Runner(...) as runner:`` does it)."""
        if self.pool is not None:
            self.pool.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def local(self) -> bool:
        return not self.scheduler and self.workers == 1

    def runs(self, requests) -> list[list[dict]]:
        """For each ``(condition, categorizer, ks, repetitions)`` of ``requests``, its
        :func:`run_condition` of every repetition in order; the requests of one
        repetition of one condition run as one job (:func:`run_many`), so that they
        share their place models and categorizations."""
        tasks = {}  # (condition, repetition) -> [(request, item)]
        for i, (condition, context, ks, repetitions) in enumerate(requests):
            for r in range(repetitions):
                tasks.setdefault((int(condition), r), []).append((i, (context, tuple(ks))))
        order = list(tasks)
        steps = [sum(1 / requests[i][3] for i, _ in tasks[key]) for key in order]
        if self.local:
            done = []
            for key, step in zip(order, steps):
                done.append(run_many(self.cache, self.cfg, key[0], key[1], self.seed, [it for _, it in tasks[key]]))
                self._tick(step)
        else:
            jobs = [(j, self.data_dir, self.cfg, self.seed, key[0], key[1], [it for _, it in tasks[key]])
                    for j, key in enumerate(order)]
            got = {}
            for rec in self.pool.execute(jobs, _task):
                got[rec["index"]] = rec["runs"]
                self._tick(steps[rec["index"]])
            done = [got[j] for j in range(len(order))]
        out = [[None] * requests[i][3] for i in range(len(requests))]
        for key, results in zip(order, done):
            for (i, _), run in zip(tasks[key], results):
                out[i][key[1]] = run
        return out

    def map(self, fn, arguments, steps=None) -> list:
        """``fn(cache, *args)`` for each ``args`` of ``arguments`` (``fn`` a
        module-level function), as jobs; the results in order."""
        arguments = list(arguments)
        steps = steps or [1] * len(arguments)
        if self.local:
            out = []
            for args, step in zip(arguments, steps):
                out.append(fn(self.cache, *args))
                self._tick(step)
            return out
        got = {}
        for rec in self.pool.execute([(j, self.data_dir, fn, tuple(a)) for j, a in enumerate(arguments)], _call):
            got[rec["index"]] = rec["result"]
            self._tick(steps[rec["index"]])
        return [got[j] for j in range(len(arguments))]

    def _tick(self, step) -> None:
        if self.progress is not None and step:
            self.progress.update(step)

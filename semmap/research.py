"""The research loop of place categorizers (``semmap reproduce categorizer``; docs/categorizer.md).

A candidate categorizer is measured exactly like the paper's method in the
all-data protocol of :mod:`semmap.experiments`: the same SEMMAP node streams of
configuration A, the same 30 seeded training orders per condition, the same
measures (:mod:`semmap.metrics`), and the naming experiment: after training,
``k`` places per true category drawn at random from the training environments
are named with their true category, and every test node gets a name (or none);
the share of test nodes named right is reported (a node without a name counts
as wrong). Three ways of naming are compared on the same labels:

* ``paper``: OLARFDSSOM, a cluster named by the majority of the labels whose
  place falls in it (ties: the most recent), a node named by its cluster;
* ``nearest_named``: no clustering, each test node takes the name of the
  nearest labelled place in object space (squared Euclidean distance);
* ``semmap``: the candidate categorizer; a node is named by the nearest
  labelled place (same distance) among the labels whose place falls in its
  category, or by the nearest labelled place overall when its category holds
  none. Names thus go through the categories and through object-vector
  similarity: two categories whose labels fell in one cluster both survive.

Every rule is also reported for every categorizer (``cluster_naming_k``,
``nearest_in_cluster_k``; ``unnamed_k``: share left without a name by the
cluster rule).

Tuning never sees a reported test sequence: as for the baselines, the
parameters used on the conditions tested on Freiburg are chosen on
Saarbrucken/Saarbrucken (train on the Saarbrucken sequences and score them),
those tested on Saarbrucken on Freiburg/Freiburg (:data:`TUNING_CONDITIONS`).
"""
from __future__ import annotations

import itertools
from dataclasses import asdict

import numpy as np

from .categorizers import MapContext, neighbour_vote, smooth_path
from .config import Config
from .datasets import sequence_names
from .experiments import ALL_DATA_CONDITIONS, MapCache, _rep_rng, _stat_tests
from .metrics import accuracy, clustering_error, clustering_error_all_dims, n_clusters
from .naming import vote
from .place_clustering import OLARFDSSOM

__all__ = ["TUNING_CONDITIONS", "GRID", "NAMING_K", "training_order", "draw_labels", "run_condition",
           "tune", "categorizer_experiment", "nearest_label"]

#: test site -> the all-data condition whose training sequences choose the parameters used there
TUNING_CONDITIONS = {"Freiburg": 4, "Saarbrucken": 1}
#: the tuning grid of the ``mapcontext`` categorizer: path context ``alpha`` x map vote
#: (``self_weight``, ``hops``, ``decay``; ``self_weight`` None: no vote)
GRID = {"alpha": (0.0, 0.25, 0.5, 1.0),
        "vote": ((None, 1, 1.0), (0.5, 1, 1.0), (1.5, 1, 1.0), (0.5, 2, 0.5), (0.5, 2, 0.75), (0.5, 3, 0.5),
                 (0.5, 3, 0.75))}
#: named places per true category in the naming experiment
NAMING_K = (1, 2, 5)
#: a spawn key of the label draws, apart from the training orders' streams
_LABEL_STREAM = 1218


def training_order(condition: int, repetition: int, seed: int) -> list[str]:
    """The training sequences of one repetition, in the order of :func:`semmap.experiments.train_condition`.

    Examples
    --------
    >>> order = training_order(0, 0, seed=0)  # Both/Freiburg: all 18 sequences, shuffled
    >>> len(order), order == training_order(0, 0, seed=0)
    (18, True)
    """
    names = list(sequence_names(ALL_DATA_CONDITIONS[condition][0]))
    return [names[i] for i in _rep_rng(seed, condition, repetition).permutation(len(names))]


def _train(cache: MapCache, cfg: Config, order, context: MapContext | None) -> OLARFDSSOM:
    som = OLARFDSSOM.from_config(cfg.olarfdssom)
    for name in order:
        emitted = cache.get(name, cfg.semmap).emitted
        if context is not None:  # each sequence is a new environment: its path starts afresh
            emitted = smooth_path(emitted, context.alpha)
        if emitted.shape[0]:
            som.partial_fit(emitted)
    return som


def _categorize(som: OLARFDSSOM, built, context: MapContext | None) -> np.ndarray:
    pred = som.predict(built.node_objects)
    if context is not None and context.self_weight is not None:
        pred = neighbour_vote(pred, built.edges, context.self_weight, context.hops, context.decay)
    return pred


def draw_labels(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int, k: int):
    """``k`` places per true category of the training environments (all of a
    category's places when it has fewer), in a random naming order, as
    (sequence, node) pairs and their categories.

    Examples
    --------
    With the COLD-semCTG data (``semmap reproduce categorizer`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> places, categories = draw_labels(cache, get_config("A"), 0, 0, seed=0, k=1)  # doctest: +SKIP
    >>> len(places) == len(set(categories.tolist()))  # doctest: +SKIP
    True
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), condition, repetition, _LABEL_STREAM, k]))
    places, cats = [], []
    for name in sequence_names(ALL_DATA_CONDITIONS[condition][0]):
        truth = cache.sequences[name].node_categories
        places += [(name, j) for j in range(truth.shape[0])]
        cats.append(truth)
    cats = np.concatenate(cats)
    chosen = []
    for c in np.unique(cats):
        members = np.flatnonzero(cats == c)
        chosen += sorted(rng.choice(members, size=min(k, members.size), replace=False).tolist())
    chosen = [chosen[i] for i in rng.permutation(len(chosen))]  # the order a person names them in (ties: the latest)
    return [places[i] for i in chosen], cats[np.array(chosen)]


def run_condition(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int,
                  context: MapContext | None, ks=NAMING_K) -> dict:
    """One repetition of one condition with one categorizer (None: the paper's
    OLARFDSSOM): accuracy, 1 - CE and clusters on the test nodes, and for every
    ``k`` the share of test nodes named right by each naming rule.

    Examples
    --------
    With the COLD-semCTG data (``semmap reproduce categorizer`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.categorizers import get_categorizer
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> run = run_condition(cache, get_config("A"), 0, 0, 0, get_categorizer("mapcontext"))  # doctest: +SKIP
    >>> 0 <= run["accuracy"] <= 1 and 0 <= run["naming_k1"] <= 1  # doctest: +SKIP
    True
    """
    som = _train(cache, cfg, training_order(condition, repetition, seed), context)
    test = list(sequence_names(ALL_DATA_CONDITIONS[condition][1]))
    categories = {}  # sequence -> categories of its nodes (test and labelled ones)
    needed = set(test) | set(sequence_names(ALL_DATA_CONDITIONS[condition][0]))
    for name in needed:
        categories[name] = _categorize(som, cache.get(name, cfg.semmap), context)
    true = np.concatenate([cache.sequences[n].node_categories for n in test])
    pred = np.concatenate([categories[n] for n in test])
    relevances = dict(zip(som.cluster_ids_.tolist(), som.relevances_))
    out = {"accuracy": float(accuracy(true, pred)),
           "ce": float(clustering_error(true, pred, relevances=relevances, threshold=0.5)),
           "ce_all_dims": float(clustering_error_all_dims(true, pred)),
           "clusters": int(n_clusters(pred))}
    X_test = np.concatenate([cache.get(n, cfg.semmap).node_objects for n in test])
    for k in ks:
        places, cats = draw_labels(cache, cfg, condition, repetition, seed, k)
        anchors = np.stack([cache.get(n, cfg.semmap).node_objects[j] for n, j in places])
        label_categories = np.array([categories[n][j] for n, j in places])
        names = vote(label_categories, cats)
        by_cluster = np.array([names.get(int(c), -1) for c in pred])
        nearest_all = cats[nearest_label(X_test, anchors)]
        by_nearest_in_cluster = np.array([cats[members[nearest_label(x[None], anchors[members])[0]]]
                                          if (members := np.flatnonzero(label_categories == c)).size else fallback
                                          for x, c, fallback in zip(X_test, pred, nearest_all)])
        out[f"cluster_naming_k{k}"] = float(np.mean(by_cluster == true))
        out[f"unnamed_k{k}"] = float(np.mean(by_cluster == -1))
        out[f"nearest_in_cluster_k{k}"] = float(np.mean(by_nearest_in_cluster == true))
        out[f"nearest_k{k}"] = float(np.mean(nearest_all == true))
        # the naming rule of each categorizer: the paper's names clusters; mapcontext
        # names a place by the nearest labelled place of its category (module docstring)
        out[f"naming_k{k}"] = out[f"cluster_naming_k{k}" if context is None else f"nearest_in_cluster_k{k}"]
    return out


def nearest_label(X: np.ndarray, anchors: np.ndarray) -> np.ndarray:
    """Index of the nearest anchor (squared Euclidean distance) of every row of X;
    ties, frequent because many places have no object at all (zero vectors),
    go to the latest label, as in the names' majority rule.

    Examples
    --------
    >>> nearest_label(np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([[0.0, 0.0], [0.9, 1.0], [0.0, 0.0]])).tolist()
    [2, 1]
    """
    d = ((X[:, None, :] - anchors[None, :, :]) ** 2).sum(axis=-1)
    return anchors.shape[0] - 1 - np.argmin(d[:, ::-1], axis=1)


def _runs(cache, cfg, condition, repetitions, seed, context, ks=NAMING_K) -> list[dict]:
    return [run_condition(cache, cfg, condition, r, seed, context, ks) for r in range(repetitions)]


def _summary(runs: list[dict], keys) -> dict:
    out = {}
    for key in keys:
        v = np.array([r[key] for r in runs], dtype=float)
        out[f"{key}_mean"] = float(v.mean())
        out[f"{key}_std"] = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return out


# ------------------------------------------------------------------------ tuning
def _grid() -> list[MapContext]:
    return [MapContext(alpha=a, self_weight=w, hops=h, decay=d)
            for a, (w, h, d) in itertools.product(GRID["alpha"], GRID["vote"])]


def tune(cache: MapCache, cfg: Config, repetitions: int = 5, seed: int = 0, progress=None) -> dict:
    """Every grid point on each tuning condition; per test site the point with
    the best mean accuracy among those with no more clusters (mean) than the
    condition's categories (ties: the better 1 - CE, then grid order).

    Examples
    --------
    With the COLD-semCTG data (``semmap reproduce categorizer`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> sorted(tune(cache, get_config("A"), repetitions=1)["chosen"])  # doctest: +SKIP
    ['Freiburg', 'Saarbrucken']
    """
    rows = {site: [] for site in TUNING_CONDITIONS}
    for i, ctx in enumerate(_grid()):
        for site, condition in TUNING_CONDITIONS.items():
            runs = _runs(cache, cfg, condition, repetitions, seed, ctx, ks=())
            rows[site].append({"index": i, **asdict(ctx), **_summary(runs, ("accuracy", "ce", "clusters"))})
            if progress is not None:
                progress.update(1)
    chosen = {}
    for site, condition in TUNING_CONDITIONS.items():
        cats = _categories(cache, condition)
        ok = [r for r in rows[site] if r["clusters_mean"] <= cats] or rows[site]
        best = max(ok, key=lambda r: (round(r["accuracy_mean"], 12), round(r["ce_mean"], 12), -r["index"]))
        chosen[site] = {**{k: best[k] for k in ("alpha", "self_weight", "hops", "decay")},
                        "tuned_on": "/".join(ALL_DATA_CONDITIONS[condition])}
    # the parameters shipped as CATEGORIZERS["mapcontext"], for environments of
    # neither site: the best mean accuracy over both tuning conditions
    mean_acc = [np.mean([rows[site][i]["accuracy_mean"] for site in TUNING_CONDITIONS]) for i in range(len(_grid()))]
    best = _grid()[int(np.argmax(np.round(mean_acc, 12)))]
    return {"repetitions": repetitions, "grid": {k: list(v) for k, v in GRID.items()}, "rows": rows,
            "chosen": chosen, "shipped": asdict(best)}


def _categories(cache: MapCache, condition: int) -> int:
    names = sequence_names(ALL_DATA_CONDITIONS[condition][0])
    return int(np.unique(np.concatenate([cache.sequences[n].node_categories for n in names])).size)


# -------------------------------------------------------------------- experiment
def _load_tuned():
    """The shipped tuned parameters of the baselines, or None (module or file missing)."""
    try:
        from .baselines import load_tuned
        from .exceptions import InputError

        try:
            return load_tuned()
        except InputError:
            return None
    except ImportError:
        return None


def _baseline_runs(cache: MapCache, cfg: Config, method: str, params: dict, condition: int, repetitions: int,
                   seed: int, ks=(1,)) -> list[dict]:
    """Accuracy, clusters and cluster-rule naming of one tuned baseline, on the same
    orders, test nodes and label draws as :func:`run_condition`."""
    import warnings

    from threadpoolctl import threadpool_limits

    from .baselines import _run_seed
    from .baselines.methods import build

    train, test = ALL_DATA_CONDITIONS[condition]
    out = []
    with threadpool_limits(1), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # e.g. Birch finding fewer subclusters than n_clusters
        for r in range(repetitions):
            model = build(method, params, _run_seed(seed, condition, r))
            for name in training_order(condition, r, seed):
                emitted = cache.get(name, cfg.semmap).emitted
                if emitted.shape[0]:
                    model.partial_fit(emitted)
            found = {n: np.asarray(model.predict(cache.get(n, cfg.semmap).node_objects))
                     for n in set(sequence_names(train)) | set(sequence_names(test))}
            true = np.concatenate([cache.sequences[n].node_categories for n in sequence_names(test)])
            pred = np.concatenate([found[n] for n in sequence_names(test)])
            run = {"accuracy": float(accuracy(true, pred)), "clusters": int(n_clusters(pred))}
            for k in ks:
                places, cats = draw_labels(cache, cfg, condition, r, seed, k)
                names = vote(np.array([found[n][j] for n, j in places]), cats)
                run[f"naming_k{k}"] = float(np.mean(np.array([names.get(int(c), -1) for c in pred]) == true))
            out.append(run)
    return out


def best_baseline(cache: MapCache, cfg: Config, condition: int, repetitions: int, seed: int, tuned: dict | None):
    """The tuned on-line baseline of :mod:`semmap.baselines` with the best mean
    accuracy on ``condition`` (each with the parameters tuned for its test site),
    or None without tuned parameters. Returns (summary, runs)."""
    if tuned is None:
        return None, None
    from .baselines.methods import BASELINES

    test = ALL_DATA_CONDITIONS[condition][1]
    best = None
    for method in BASELINES:
        runs = _baseline_runs(cache, cfg, method, tuned["methods"][method][test]["params"], condition,
                              repetitions, seed)
        summary = {"method": method, **_summary(runs, ("accuracy", "clusters", "naming_k1"))}
        if best is None or summary["accuracy_mean"] > best[0]["accuracy_mean"]:
            best = (summary, runs)
    return best


def categorizer_experiment(cache: MapCache, cfg: Config, name: str = "mapcontext", repetitions: int = 30,
                           seed: int = 0, tune_repetitions: int = 5, progress=None, tuned="shipped") -> dict:
    """``results.json["categorizer"]``: per condition the paper's method, the best
    tuned baseline, the nearest-named rule and the candidate (tuned on the other
    site's training sequences), with Mann-Whitney tests of the candidate against each.
    ``tuned``: the baselines' tuned parameters (default: those shipped with
    :mod:`semmap.baselines`; None: no baseline).

    Examples
    --------
    With the COLD-semCTG data (``semmap reproduce categorizer`` runs these calls):

    >>> from semmap import get_config
    >>> from semmap.datasets import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold()})  # doctest: +SKIP
    >>> res = categorizer_experiment(cache, get_config("A"), repetitions=2, tune_repetitions=1)  # doctest: +SKIP
    >>> res["name"], sorted(res["conditions"]["Both/Freiburg"])  # doctest: +SKIP
    ('mapcontext', ['best_baseline', 'nearest_named', 'paper', 'semmap'])
    """
    tuned = _load_tuned() if tuned == "shipped" else tuned
    tuning = tune(cache, cfg, tune_repetitions, seed, progress)
    conditions, tests = {}, {}
    keys = ["accuracy", "ce", "ce_all_dims", "clusters", *[f"{rule}_k{k}" for k in NAMING_K for rule in
                                             ("naming", "cluster_naming", "nearest_in_cluster", "unnamed")]]
    for ci, (train, test) in enumerate(ALL_DATA_CONDITIONS):
        key = f"{train}/{test}"
        ctx = MapContext(**{k: tuning["chosen"][test][k] for k in ("alpha", "self_weight", "hops", "decay")})
        paper = _runs(cache, cfg, ci, repetitions, seed, None)
        ours = _runs(cache, cfg, ci, repetitions, seed, ctx)
        if progress is not None:
            progress.update(1)
        nearest = [{f"naming_k{k}": r[f"nearest_k{k}"] for k in NAMING_K} for r in paper]
        baseline, baseline_runs = best_baseline(cache, cfg, ci, repetitions, seed, tuned)
        entry = {
            "paper": _summary(paper, keys),
            "best_baseline": baseline,
            "nearest_named": {"accuracy_mean": None, "clusters_mean": None,
                              **_summary(nearest, [f"naming_k{k}" for k in NAMING_K])},
            "semmap": {**_summary(ours, keys), "params": asdict(ctx)},
            "categories": _categories(cache, ci),
            "dataset_categories": int(np.unique(np.concatenate([s.node_categories for s in cache.sequences.values()])).size),
        }
        conditions[key] = entry
        arr = lambda runs, k: np.array([r[k] for r in runs], dtype=float)
        tests[key] = {
            "accuracy vs paper": _stat_tests(arr(ours, "accuracy"), arr(paper, "accuracy")),
            "naming_k1 vs paper": _stat_tests(arr(ours, "naming_k1"), arr(paper, "naming_k1")),
            "naming_k1 vs nearest_named": _stat_tests(arr(ours, "naming_k1"), arr(nearest, "naming_k1")),
        }
        if baseline is not None:
            tests[key]["accuracy vs best_baseline"] = _stat_tests(arr(ours, "accuracy"), arr(baseline_runs, "accuracy"))
    return {"name": name, "repetitions": repetitions, "seed": seed, "conditions": conditions, "tests": tests,
            "tuning": tuning, "targets": targets({"conditions": conditions})}


# ----------------------------------------------------------------------- report
ACCURACY_MARGIN = 0.05  # the targets of docs/categorizer.md: +0.05 accuracy, +0.05 naming over nearest-named


def _cell(entry, key, digits=3):
    if entry is None or entry.get(f"{key}_mean") is None:
        return "n/a"
    std = entry.get(f"{key}_std")
    return f"{entry[f'{key}_mean']:.{digits}f}" + ("" if std is None else f" ({std:.{digits}f})")


def _p(test: dict) -> str:
    return f"{test['mannwhitney_p']:.2g}"


def targets(res: dict) -> dict:
    """Per condition: how far the candidate is from each target (positive: met by that much)."""
    out = {}
    for key, v in res["conditions"].items():
        ours, paper, base = v["semmap"], v["paper"], v["best_baseline"]
        rivals = [paper["accuracy_mean"]] + ([base["accuracy_mean"]] if base else [])
        out[key] = {
            "accuracy_over_rivals": ours["accuracy_mean"] - max(rivals) - ACCURACY_MARGIN,
            "clusters_under_categories": v["dataset_categories"] - ours["clusters_mean"],
            "naming_over_paper_accuracy": ours["naming_k1_mean"] - paper["accuracy_mean"],
            "naming_over_nearest": ours["naming_k1_mean"] - v["nearest_named"]["naming_k1_mean"] - ACCURACY_MARGIN,
            "baseline_known": base is not None,
        }
    return out


def categorizer_tables(res: dict) -> str:
    """The results tables (Markdown, also readable in a terminal)."""
    from .report import table

    rows, names = [], []
    for key, v in res["conditions"].items():
        t = res["tests"][key]
        base = v["best_baseline"]
        rows.append([key, _cell(v["paper"], "accuracy"),
                     "n/a" if base is None else f"{_cell(base, 'accuracy')} {base['method']}",
                     _cell(v["semmap"], "accuracy"), _p(t["accuracy vs paper"]),
                     _p(t["accuracy vs best_baseline"]) if "accuracy vs best_baseline" in t else "n/a",
                     _cell(v["paper"], "clusters", 1), _cell(v["semmap"], "clusters", 1), v["categories"]])
        names.append([key, _cell(v["paper"], "naming_k1"), _cell(v["nearest_named"], "naming_k1"),
                      _cell(v["semmap"], "naming_k1"), _p(t["naming_k1 vs paper"]),
                      _p(t["naming_k1 vs nearest_named"]), _cell(v["semmap"], "naming_k2"),
                      _cell(v["semmap"], "naming_k5")])
    acc = table(["train/test", "paper accuracy", "best baseline", f"{res['name']} accuracy", "p vs paper",
                 "p vs baseline",
                 "paper clusters", f"{res['name']} clusters", "categories (train)"], rows)
    nam = table(["train/test", "paper k=1", "nearest-named k=1", f"{res['name']} k=1", "p vs paper",
                 "p vs nearest", f"{res['name']} k=2", f"{res['name']} k=5"], names)
    met = []
    for key, g in targets(res).items():
        yes = lambda x: "met" if x >= 0 else f"{x:+.3f}"
        met.append([key, yes(g["accuracy_over_rivals"]) + ("" if g["baseline_known"] else " (paper only)"),
                    yes(g["clusters_under_categories"]), yes(g["naming_over_paper_accuracy"]),
                    yes(g["naming_over_nearest"])])
    tgt = table(["train/test", "accuracy >= rivals + 0.05", "clusters <= categories (11)",
                 "naming k=1 >= paper accuracy", "naming k=1 >= nearest + 0.05"], met)
    return "\n\n".join([acc, nam, tgt])


def report_section(res: dict) -> list[str]:
    """The ``report.md`` section of ``semmap reproduce categorizer``."""
    chosen = res["tuning"]["chosen"]
    tuned = "; ".join(f"tested on {site}: alpha={c['alpha']}, self_weight={c['self_weight']}, hops={c['hops']}, "
                      f"decay={c['decay']} "
                      f"(tuned on {c['tuned_on']})" for site, c in chosen.items())
    baseline = ("the best tuned on-line baseline of `semmap reproduce baselines` per condition"
                if any(v["best_baseline"] for v in res["conditions"].values())
                else "no tuned baseline parameters shipped with this version (semmap/baselines/tuned.json; n/a)")
    return ["## Categorizer", "",
            f"`{res['name']}` against the paper's OLARFDSSOM on the all-data protocol ({res['repetitions']} "
            f"repetitions, the same training orders), {baseline}, and the nearest-named-place rule. "
            f"Parameters: {tuned}. Mann-Whitney U tests, two-sided. Naming: k places per true category "
            "of the training environments named, share of test places named right (no name counts as wrong). "
            "Targets: a positive number is met, a negative one is the gap. See docs/categorizer.md.", "",
            categorizer_tables(res), ""]

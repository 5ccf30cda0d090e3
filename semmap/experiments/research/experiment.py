"""``semmap reproduce categorizer``: the candidate against the paper, the baselines and the nearest-named rule."""
from __future__ import annotations

from dataclasses import asdict

import numpy as np

from ...core.categorizers import MapContext
from ...core.config import Config
from ...core.naming import vote
from ...io.cold import sequence_names
from ..protocol import ALL_DATA_CONDITIONS, TUNING_CONDITIONS, MapCache, public, score_labels, train_categories
from ..statistics import stat_tests, summarize
from .candidates import Candidate, NamingRule
from .repetitions import NAMING_K, Runner, draw_labels
from .screening import screen
from .tuning import tune


# -------------------------------------------------------------------- experiment
def _load_tuned():
    """The shipped tuned parameters of the baselines, or None (module or file missing)."""
    try:
        from ...exceptions import InputError
        from ..baselines import load_tuned

        try:
            return load_tuned()
        except InputError:
            return None
    except ImportError:
        return None


def baseline_runs(cache: MapCache, cfg: Config, method: str, params: dict, condition: int, repetitions: int,
                  seed: int, ks=(1,)) -> list[dict]:
    """The runs of one tuned baseline, each with its score and the cluster-rule naming
    shares of the same label draws as :func:`run_condition`. The trained runs are
    those of ``semmap reproduce baselines`` (:func:`semmap.experiments.baselines.runs`:
    configuration A's node streams, the same orders and seeds), read from the store
    where that command or an earlier one left them
    (:func:`semmap.experiments.baselines.trained_categories`)."""
    from ..baselines import trained_categories

    test = sequence_names(ALL_DATA_CONDITIONS[condition][1])
    true = np.concatenate([cache.sequences[n].node_categories for n in test])
    out = []
    for repetition in range(repetitions):
        found = trained_categories(cache, method, params, condition, repetition, seed)
        pred = np.concatenate([found[n] for n in test])
        res = public(score_labels(true, pred))
        for k in ks:
            places, cats = draw_labels(cache, cfg, condition, repetition, seed, k)
            names = vote(np.array([found[n][j] for n, j in places]), cats)
            res[f"naming_k{k}"] = float(np.mean(np.array([names.get(int(c), -1) for c in pred]) == true))
        out.append(res)
    return out


def best_baseline(cache: MapCache, cfg: Config, condition: int, repetitions: int, seed: int, tuned: dict | None,
                  runner: Runner | None = None):
    """The tuned on-line baseline of :mod:`semmap.experiments.baselines` with the best mean
    accuracy on ``condition`` (each with the parameters tuned for its test site),
    or None without tuned parameters. Returns (summary, runs)."""
    return best_baselines(cache, cfg, [condition], repetitions, seed, tuned, runner)[0]


def best_baselines(cache: MapCache, cfg: Config, conditions, repetitions: int, seed: int, tuned: dict | None,
                   runner: Runner | None = None) -> list:
    """:func:`best_baseline` of each of ``conditions``, every (method, condition) one job of ``runner``."""
    if tuned is None:
        return [(None, None) for _ in conditions]
    from ..baselines.methods import BASELINES

    runner = runner or Runner(cache, cfg, seed)
    asked = [(cfg, method, tuned["methods"][method][ALL_DATA_CONDITIONS[ci][1]]["params"], ci, repetitions, seed)
             for ci in conditions for method in BASELINES]
    done = iter(runner.map(baseline_runs, asked, steps=[1 / len(BASELINES)] * len(asked)))
    out = []
    for ci in conditions:
        best = None
        for method in BASELINES:
            runs_done = next(done)
            summary = {"method": method, **summarize(runs_done, ("accuracy", "clusters", "naming_k1"))}
            if best is None or summary["accuracy_mean"] > best[0]["accuracy_mean"]:
                best = (summary, runs_done)
        out.append(best)
    return out


def categorizer_experiment(cache: MapCache, cfg: Config, name: str = "mapcontext", repetitions: int = 30,
                           seed: int = 0, tune_repetitions: int = 10, progress=None, tuned="shipped",
                           screen_repetitions: int = 30, screening: dict | None = None,
                           runner: Runner | None = None) -> dict:
    """``results.json["categorizer"]``: per condition the paper's method, the best
    tuned baseline, the nearest-named rule and the candidate, with Mann-Whitney
    tests of the candidate against each.

    For the conditions tested on one site, everything about the candidate comes
    from the other site's training sequences: :func:`screen` (which ideas go on,
    and the naming rule), then :func:`tune` on the screening's grid for that
    site. ``screening``: a result of :func:`screen` to reuse (default: run it).
    ``tuned``: the baselines' tuned parameters (default: those shipped with
    :mod:`semmap.experiments.baselines`; None: no baseline). ``runner``: where the
    repetitions run (:class:`~semmap.experiments.research.repetitions.Runner`:
    local worker processes or Dask; default: in this process); the results are
    the same wherever they run.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce categorizer`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> from dataclasses import asdict
    >>> from semmap.core.categorizers import MapContext
    >>> from semmap.experiments.research.candidates import DEFAULT_NAMING
    >>> # one candidate per site in place of what screen() picks (its own example runs it)
    >>> picked = {"grid": [asdict(MapContext())], "naming_rule": asdict(DEFAULT_NAMING)}
    >>> screening = {"picked": {"Freiburg": picked, "Saarbrucken": picked}}
    >>> res = categorizer_experiment(cache, get_config("A"), repetitions=2, tune_repetitions=1, tuned=None,
    ...                              screening=screening)
    >>> res["name"], sorted(res["conditions"]["Both/Freiburg"])
    ('mapcontext', ['best_baseline', 'categories', 'dataset_categories', 'nearest_named', 'paper', 'semmap'])
    """
    tuned = _load_tuned() if tuned == "shipped" else tuned
    runner = runner or Runner(cache, cfg, seed)
    runner.progress = progress if progress is not None else runner.progress
    if screening is None:
        screening = screen(cache, cfg, screen_repetitions, seed, runner=runner)
    grids = {site: screening["picked"][site]["grid"] for site in TUNING_CONDITIONS}
    tuning = tune(cache, cfg, tune_repetitions, seed, grids=grids, runner=runner)
    # every condition's runs at once: the paper's and the candidate's of one repetition share a job
    contexts, rules = [], []
    for ci, (train, test) in enumerate(ALL_DATA_CONDITIONS):
        contexts.append(MapContext(**{k: tuning["chosen"][test][k] for k in ("alpha", "self_weight", "hops", "decay",
                                                                             "zero_weight")}))
        rules.append(NamingRule(**screening["picked"][test]["naming_rule"]))
    asked = [request for ci in range(len(ALL_DATA_CONDITIONS))
             for request in ((ci, None, NAMING_K, repetitions),
                             (ci, Candidate(contexts[ci], naming=rules[ci]), NAMING_K, repetitions))]
    done = iter(runner.runs(asked))
    baselines = best_baselines(cache, cfg, range(len(ALL_DATA_CONDITIONS)), repetitions, seed, tuned, runner)
    conditions, tests = {}, {}
    keys = ["accuracy", "ce", "ce_all_dims", "clusters", *[f"{rule}_k{k}" for k in NAMING_K for rule in
                                             ("naming", "cluster_naming", "nearest_in_cluster", "unnamed")]]
    for ci, (train, test) in enumerate(ALL_DATA_CONDITIONS):
        key = f"{train}/{test}"
        ctx, rule = contexts[ci], rules[ci]
        paper, ours = next(done), next(done)
        nearest = [{f"naming_k{k}": r[f"nearest_k{k}"] for k in NAMING_K} for r in paper]
        baseline, baseline_done = baselines[ci]
        entry = {
            "paper": summarize(paper, keys),
            "best_baseline": baseline,
            "nearest_named": {"accuracy_mean": None, "clusters_mean": None,
                              **summarize(nearest, [f"naming_k{k}" for k in NAMING_K])},
            "semmap": {**summarize(ours, keys), "params": asdict(ctx), "naming_rule": asdict(rule)},
            "categories": train_categories(cache, ci),
            "dataset_categories": int(np.unique(np.concatenate([s.node_categories for s in cache.sequences.values()])).size),
        }
        conditions[key] = entry
        arr = lambda runs, k: np.array([r[k] for r in runs], dtype=float)
        tests[key] = {
            "accuracy vs paper": stat_tests(arr(ours, "accuracy"), arr(paper, "accuracy")),
            "naming_k1 vs paper": stat_tests(arr(ours, "naming_k1"), arr(paper, "naming_k1")),
            "naming_k1 vs nearest_named": stat_tests(arr(ours, "naming_k1"), arr(nearest, "naming_k1")),
        }
        if baseline is not None:
            tests[key]["accuracy vs best_baseline"] = stat_tests(arr(ours, "accuracy"), arr(baseline_done, "accuracy"))
    return {"name": name, "repetitions": repetitions, "seed": seed, "conditions": conditions, "tests": tests,
            "screening": screening, "tuning": tuning, "targets": targets({"conditions": conditions})}


# ----------------------------------------------------------------------- report
ACCURACY_MARGIN = 0.05  # the targets of docs/categorizer.md: +0.05 accuracy, +0.05 naming over nearest-named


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

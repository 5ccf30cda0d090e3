"""OLARFDSSOM against stock on-line clusterers on the all-data protocol.

``semmap reproduce baselines`` runs the all-data experiment of
:mod:`semmap.experiments` (the same SEMMAP node streams of configuration A,
the same shuffled orders per condition and repetition, the same scoring) for
OLARFDSSOM and for river's DBSTREAM, DenStream, CluStream and STREAMKMeans and
scikit-learn's MiniBatchKMeans and Birch (:mod:`semmap.baselines.methods`).

Tuning (``--tune``) gives every method the budget of ``semmap search`` (100
Latin Hypercube samples over its ranges, each scored with 5 repetitions) and
its score, mean 1 - CE (over every dimension for a clusterer without
relevances), through the same job runner (:func:`semmap.search.run_jobs`:
local processes or Dask, resumable). No labels of a reported test sequence
are used: the parameters used on the conditions tested on Freiburg are chosen
by the Saarbrucken/Saarbrucken score (train on the Saarbrucken sequences, score
them), those tested on Saarbrucken by the Freiburg/Freiburg score. OLARFDSSOM
is reported with its published configuration A (found by a search scored on
all six conditions, so with the test labels) and tuned like the baselines.
The chosen parameters ship in ``semmap/baselines/tuned.json``.
"""
from __future__ import annotations

import json
import time
import warnings
from pathlib import Path

import numpy as np

from .._version import __version__
from ..config import CONFIGS
from ..exceptions import InputError
from .methods import BASELINES, METHODS, build, sample_params

__all__ = ["TUNED_PATH", "TUNING_CONDITIONS", "BUDGET", "QUICK_BUDGET", "LABELS", "load_tuned",
           "tune", "evaluate", "tuning_sample"]

TUNED_PATH = Path(__file__).with_name("tuned.json")
#: test site -> the all-data condition whose training sequences choose the parameters used there
TUNING_CONDITIONS = {"Freiburg": 4, "Saarbrucken": 1}
#: the budget of `semmap search`'s defaults, given to every method
BUDGET = {"samples": 100, "repetitions": 5}
QUICK_BUDGET = {"samples": 4, "repetitions": 1}
PUBLISHED = "OLARFDSSOM (A)"
TUNED = "OLARFDSSOM (tuned)"
#: report rows: label -> method
LABELS = {PUBLISHED: "OLARFDSSOM", TUNED: "OLARFDSSOM", **{b: b for b in BASELINES}}


def _cfg():
    return CONFIGS["A"]  # every method sees configuration A's SEMMAP node streams


def _run_seed(seed: int, condition: int, repetition: int) -> int:
    """The seed of a stochastic method in one repetition (apart from the order's stream)."""
    return int(np.random.SeedSequence([int(seed), int(condition), int(repetition), 16]).generate_state(1)[0])


def _runs(cache, method: str, params: dict, condition: int, repetitions: int, seed: int,
          timed: bool = True) -> list[dict]:
    """``repetitions`` runs of one all-data condition with one method; each run's
    score plus its CPU seconds per training sample (learning only). ``timed``:
    an untimed run first, so that no clock counts loading compiled kernels."""
    from threadpoolctl import threadpool_limits

    from .. import experiments as ex
    from ..datasets import sequence_names

    cfg = _cfg()
    train, test = ex.ALL_DATA_CONDITIONS[condition]
    n_train = sum(cache.get(n, cfg.semmap).emitted.shape[0] for n in sequence_names(train))
    for name in sequence_names(test):
        cache.get(name, cfg.semmap)  # maps are built before any clock starts
    out = []
    # one thread per process (jobs run in parallel instead): scikit-learn's
    # thread pools cost ten times the work on these small batches
    with threadpool_limits(1), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # e.g. Birch finding fewer subclusters than n_clusters
        if timed:
            ex.train_condition(cache, cfg, condition, 0, seed, build(method, params, _run_seed(seed, condition, 0)))
        for r in range(repetitions):
            model = build(method, params, _run_seed(seed, condition, r))
            t0 = time.process_time()
            model = ex.train_condition(cache, cfg, condition, r, seed, model)
            seconds = time.process_time() - t0
            res = ex._public(ex.score(model, cache, cfg, list(sequence_names(test))))
            res["seconds_per_sample"] = seconds / n_train
            out.append(res)
    return out


# ------------------------------------------------------------------------ tuning
def tuning_sample(index: int, method: str, params: dict, repetitions: int, seed: int, data_dir: str) -> dict:
    """Score one parameter sample on every tuning condition (a job of :func:`semmap.search.run_jobs`).

    Examples
    --------
    With the COLD-semCTG data (one job of :func:`tune`):

    >>> tuning_sample(0, "Birch", {"threshold": 0.5}, repetitions=2, seed=0, data_dir="cold-semctg")  # doctest: +SKIP
    """
    from ..search import _cache_for

    from .. import experiments as ex

    cache = _cache_for(str(data_dir))
    rec = {"index": index, "method": method, "params": params, "sites": {}}
    for site, condition in TUNING_CONDITIONS.items():
        try:
            runs = _runs(cache, method, params, condition, repetitions, seed, timed=False)
        except Exception as exc:  # a sample the library refuses: recorded, ranked last
            rec["sites"][site] = {"score": 0.0, "accuracy": 0.0, "clusters": 0.0, "error": f"{type(exc).__name__}: {exc}"}
            continue
        rec["sites"][site] = {
            "score": float(np.mean([r["ce"] for r in runs])),
            "accuracy": float(np.mean([r["accuracy"] for r in runs])),
            "clusters": float(np.mean([r["clusters"] for r in runs])),
            "condition": "/".join(ex.ALL_DATA_CONDITIONS[condition]),
        }
    return rec


def tune(out, methods=None, samples: int = BUDGET["samples"], repetitions: int = BUDGET["repetitions"],
         seed: int = 0, data_dir=None, workers=None, scheduler=None) -> dict:
    """Tune ``methods`` (default: OLARFDSSOM and every baseline); returns (and
    writes to ``OUT/tuned.json``) the chosen parameters per method and test site.
    Each method's samples go to ``OUT/tuning/<method>/samples.jsonl`` (resumable).

    Examples
    --------
    With the COLD-semCTG data (what ``semmap reproduce baselines --tune`` runs):

    >>> tuned = tune("out/tuning", methods=["DBSTREAM"], samples=20, repetitions=2)  # doctest: +SKIP
    """
    from ..datasets import cold_data_dir
    from ..search import run_jobs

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
             "tuned_on": {site: "/".join(_condition_name(c)) for site, c in TUNING_CONDITIONS.items()},
             "ranges": {m: {k: list(v) for k, v in METHODS[m].ranges.items()} for m in chosen},
             "methods": chosen}
    out.mkdir(parents=True, exist_ok=True)
    (out / "tuned.json").write_text(json.dumps(tuned, indent=1, sort_keys=True) + "\n")
    return tuned


def _condition_order(res: dict) -> list[str]:
    """The conditions of ``res`` in report order (results.json sorts its keys)."""
    from ..experiments import ALL_DATA_CONDITIONS

    return [key for key in ("/".join(c) for c in ALL_DATA_CONDITIONS) if key in res["conditions"]]


def _condition_name(condition: int) -> tuple[str, str]:
    from ..experiments import ALL_DATA_CONDITIONS

    return ALL_DATA_CONDITIONS[condition]


def load_tuned(path=None) -> dict:
    """The tuned parameters (``semmap/baselines/tuned.json`` by default).

    Examples
    --------
    After ``semmap reproduce baselines --tune`` has written them:

    >>> tuned = load_tuned()                                  # doctest: +SKIP
    >>> "OLARFDSSOM" in tuned["methods"]                      # doctest: +SKIP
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


# -------------------------------------------------------------------- evaluation
def evaluate_job(index: int, label: str, params: dict, condition: int, repetitions: int, seed: int,
                 data_dir: str) -> dict:
    """All repetitions of one (method, condition): a job of :func:`semmap.search.run_jobs`'s runner."""
    from ..search import _cache_for

    from ..datasets import sequence_names
    from ..experiments import ALL_DATA_CONDITIONS

    cache = _cache_for(str(data_dir))
    runs = _runs(cache, LABELS[label], params, condition, repetitions, seed)
    test = sequence_names(ALL_DATA_CONDITIONS[condition][1])
    categories = np.unique(np.concatenate([cache.sequences[n].node_categories for n in test])).size
    return {"index": index, "label": label, "condition": condition, "params": params, "runs": runs,
            "categories": int(categories)}


def _summary(runs: list[dict]) -> dict:
    out = {}
    for key in ("ce", "ce_all_dims", "accuracy", "clusters", "seconds_per_sample"):
        v = np.array([r[key] for r in runs], dtype=float)
        out[f"{key}_mean"] = float(v.mean())
        out[f"{key}_std"] = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return out


def evaluate(tuned: dict, repetitions: int = 30, seed: int = 0, data_dir=None, workers=None, scheduler=None) -> dict:
    """The all-data protocol for every method: ``results.json``'s ``baselines`` part.

    Examples
    --------
    With the COLD-semCTG data (what ``semmap reproduce baselines`` runs):

    >>> results = evaluate(load_tuned(), repetitions=30)  # doctest: +SKIP
    >>> sorted(results)                                   # doctest: +SKIP
    """
    from .. import experiments as ex
    from ..datasets import cold_data_dir
    from ..search import _execute
    from ..experiments import _stat_tests

    if repetitions < 1:
        raise InputError("--repetitions: must be at least 1")
    data_dir = str(cold_data_dir(data_dir))
    jobs = []
    for label, method in LABELS.items():
        for ci, (_, test) in enumerate(ex.ALL_DATA_CONDITIONS):
            params = CONFIGS["A"].olarfdssom if label == PUBLISHED else tuned["methods"][method][test]["params"]
            jobs.append((len(jobs), label, dict(params), ci, repetitions, seed, data_dir))
    records = sorted(_execute(jobs, workers, scheduler, evaluate_job), key=lambda r: r["index"])
    conditions = {}
    for ci, (train, test) in enumerate(ex.ALL_DATA_CONDITIONS):
        rows = {r["label"]: r for r in records if r["condition"] == ci}
        reference = rows[PUBLISHED]["runs"]
        cond = {}
        for label in LABELS:
            runs = rows[label]["runs"]
            entry = {**_summary(runs), "params": rows[label]["params"], "repetitions": repetitions}
            if label != PUBLISHED and repetitions > 1:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # scipy on nearly identical samples
                    entry["tests"] = {key: _stat_tests(np.array([r[key] for r in runs]),
                                                       np.array([r[key] for r in reference]))
                                      for key in ("ce_all_dims", "accuracy")}
            cond[label] = entry
        conditions[f"{train}/{test}"] = {"categories": rows[PUBLISHED]["categories"], "methods": cond}
    return {"methods": list(LABELS), "repetitions": repetitions, "seed": seed,
            "tuning": {k: tuned[k] for k in ("budget", "tuned_on", "seed", "ranges")},
            "conditions": conditions}


# ----------------------------------------------------------------------- figure
_COLORS = {PUBLISHED: "#1f4e9c", TUNED: "#6fa8ff", "DBSTREAM": "#d62728", "DenStream": "#ff7f0e",
           "CluStream": "#8c564b", "STREAMKMeans": "#e377c2", "MiniBatchKMeans": "#2ca02c", "Birch": "#7f7f7f"}


def plot_baselines(res: dict, path=None):
    """Mean (std) 1 - CE over every dimension, accuracy and clusters per condition and method.

    ``res`` is the ``baselines`` part of results.json (:func:`evaluate`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    conds = _condition_order(res)
    labels = res["methods"]
    fig = Figure(figsize=(11, 9.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    width = 0.8 / len(labels)
    x = np.arange(len(conds))
    panels = [("ce_all_dims", "1 - CE (every dimension relevant)"), ("accuracy", "accuracy"),
              ("clusters", "clusters found in the test nodes")]
    for ax, (key, title) in zip(axes, panels):
        for k, label in enumerate(labels):
            m = np.array([res["conditions"][c]["methods"][label][f"{key}_mean"] for c in conds])
            sd = np.array([res["conditions"][c]["methods"][label][f"{key}_std"] for c in conds])
            ax.errorbar(x - 0.4 + (k + 0.5) * width, m, yerr=sd, fmt="o", ms=5, capsize=2,
                        color=_COLORS[label], label=label)
        if key == "ce_all_dims":
            m = [res["conditions"][c]["methods"][PUBLISHED]["ce_mean"] for c in conds]
            ax.plot(x - 0.4 + 0.5 * width, m, "x", color=_COLORS[PUBLISHED], ms=8,
                    label="OLARFDSSOM (A), 1 - CE with its relevances")
        if key == "clusters":
            truth = ax.hlines([res["conditions"][c]["categories"] for c in conds], x - 0.45, x + 0.45,
                              colors="black", linestyles="dotted", lw=1.2, label="true categories of the test nodes")
            ax.legend(handles=[truth], fontsize=8, loc="upper left", frameon=False)
            ax.set_ylim(bottom=0)
        ax.set_ylabel(title)
        ax.grid(axis="y", alpha=0.3)
        for b in x[:-1]:
            ax.axvline(b + 0.5, color="#cccccc", lw=0.8)
    axes[0].legend(ncol=3, fontsize=8, loc="lower left", bbox_to_anchor=(0, 1.02), frameon=False)
    axes[2].set_xticks(x)
    axes[2].set_xticklabels([c.replace("/", " /\n") for c in conds])
    axes[2].set_xlabel("training sub-dataset / test sub-dataset")
    fig.suptitle(f"OLARFDSSOM against stock on-line clusterers: all-data protocol, "
                 f"{res['repetitions']} repetitions per condition (mean, std)", y=0.995)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120, bbox_inches="tight")
    return fig


# -------------------------------------------------------------------------- CLI
def reproduce(args, out: Path, echo=print) -> tuple[dict, dict]:
    """``semmap reproduce baselines``: tune if asked, evaluate, draw; returns
    (the ``baselines`` part of results.json, figures)."""
    from .. import report
    from ..estimators import require

    for module, extra in (("river", "river"), ("sklearn", "sklearn")):
        try:
            require(module, extra)
        except ImportError as exc:
            raise InputError(str(exc)) from None
    quick = getattr(args, "quick", False)
    repetitions = 3 if quick and args.repetitions == 30 else args.repetitions
    if args.tune:
        budget = QUICK_BUDGET if quick else {"samples": args.samples, "repetitions": args.tune_repetitions}
        tuned = tune(out, samples=budget["samples"], repetitions=budget["repetitions"], seed=args.seed,
                     data_dir=args.data, workers=args.workers, scheduler=args.scheduler)
        echo(f"tuned every method with {budget['samples']} samples x {budget['repetitions']} repetitions: "
             f"{out / 'tuned.json'} (copy it to {TUNED_PATH} to ship it)")
    else:
        tuned = load_tuned(args.tuned)
    t0 = time.perf_counter()
    res = evaluate(tuned, repetitions, args.seed, args.data, args.workers, args.scheduler)
    res["seconds"] = time.perf_counter() - t0
    echo(f"Baselines (all-data protocol, {repetitions} repetitions, {res['seconds']:.0f} s)")
    echo(report.baselines_table(res))
    figures = {}
    if not args.no_figures:
        plot_baselines(res, out / "baselines.png")
        figures["baselines"] = "baselines.png"
    return res, figures

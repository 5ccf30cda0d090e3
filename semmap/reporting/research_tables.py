"""Tables of the categorizer research (``semmap reproduce categorizer``, docs/categorizer.md)."""
from __future__ import annotations

from ..experiments.protocol import TUNING_CONDITIONS
from ..experiments.research import targets
from .tables import mean_std, p_value, table



def _cell(entry, key, digits=3):
    """``mean (std)`` of ``key`` in ``entry`` (the mean alone where it has no std; n/a where it has no mean)."""
    if entry is None or entry.get(f"{key}_mean") is None:
        return "n/a"
    std = entry.get(f"{key}_std")
    return f"{entry[f'{key}_mean']:.{digits}f}" if std is None else mean_std(entry[f"{key}_mean"], std, digits)


def categorizer_tables(res: dict) -> str:
    """The results tables (Markdown, also readable in a terminal)."""
    rows, names = [], []
    for key, v in res["conditions"].items():
        t = res["tests"][key]
        base = v["best_baseline"]
        rows.append([key, _cell(v["paper"], "accuracy"),
                     "n/a" if base is None else f"{_cell(base, 'accuracy')} {base['method']}",
                     _cell(v["semmap"], "accuracy"), p_value(t["accuracy vs paper"]),
                     p_value(t["accuracy vs best_baseline"]) if "accuracy vs best_baseline" in t else "n/a",
                     _cell(v["paper"], "clusters", 1), _cell(v["semmap"], "clusters", 1), v["categories"]])
        names.append([key, _cell(v["paper"], "naming_k1"), _cell(v["nearest_named"], "naming_k1"),
                      _cell(v["semmap"], "naming_k1"), p_value(t["naming_k1 vs paper"]),
                      p_value(t["naming_k1 vs nearest_named"]), _cell(v["semmap"], "naming_k2"),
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


def screening_tables(screening: dict) -> str:
    """The screening's tables (Markdown): every idea on each tuning condition,
    mean (std) over the repetitions, and what the screening decided.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce categorizer --screen`` prints these tables:

    >>> from semmap import get_config
    >>> from semmap.experiments.protocol import MapCache
    >>> from semmap.experiments.research import screen
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> print(screening_tables(screen(cache, get_config("A"), repetitions=1)))
    Stage A: each idea alone, against the paper's method
    ...
    """
    sites = list(TUNING_CONDITIONS)
    heads = [f"{screening['tuned_on'][s]} (for {s} tests)" for s in sites]

    def acc(v):
        return f"{_cell(v, 'accuracy')}, {v['clusters_mean']:.1f} cl." + (f" {v['verdict']}" if v.get("verdict") else "")

    out = []
    for stage, title in (("A", "Stage A: each idea alone, against the paper's method"),
                         ("B", "Stage B: each idea added to the stage's best map vote, against it")):
        rows = [[r["idea"], *[acc(r["sites"][s]) for s in sites]] for r in screening["rows"] if r["stage"] == stage]
        if stage == "B":
            rows.insert(0, ["(the best map vote of stage A)",
                            *[next(x["sites"][s]["on"] for x in screening["rows"] if x["stage"] == "B") for s in sites]])
        out += [title, "", table(["idea", *[f"{h}: accuracy, clusters" for h in heads]], rows), ""]
    rows = [[r["idea"], "paper's clusters" if r["family"] == "paper" else "picked categorizer",
             *[_cell(r["sites"][s], "naming_k1") + (" picked" if r["sites"][s].get("verdict") == "picked" else "")
               for s in sites]] for r in screening["rows"] if r["stage"] == "C"]
    out += ["Stage C: naming rules, one named place per category (share of places named right)", "",
            table(["rule", "on", *heads], rows), ""]
    picked = [[s, screening["tuned_on"][s], p["categorizer"], p["naming"],
               "; ".join(p["research_only_winners"]) or "none", len(p["grid"])]
              for s, p in screening["picked"].items()]
    out += ["Picked", "", table(["tests on", "screened on", "categorizer", "naming rule",
                                  "winners MapContext cannot carry", "tuning grid points"], picked), "",
            f"Naming rule with the best mean share over both (SemanticMapper.place_names): "
            f"{screening['shipped_naming']['idea']} ({screening['shipped_naming']['naming_k1_mean']:.3f})", ""]
    geo = [[k, f"{v['elongation_auc']:.2f}", f"{v['degree_auc']:.2f}", f"{v['elongation_auc_no_object']:.2f}",
            f"{v['degree_auc_no_object']:.2f}", f"{v['no_object_share']:.2f}", f"{v['corridor_share_of_no_object']:.2f}"]
           for k, v in screening["geometry"].items()]
    out += ["Geometry: how well the map's shape tells corridor nodes from the others (ROC AUC, 0.5: not at all)", "",
            table(["condition", "elongation", "degree", "elongation, no object", "degree, no object",
                   "share with no object", "corridors among them"], geo)]
    return "\n".join(out)


def report_section(res: dict) -> list[str]:
    """The ``report.md`` section of ``semmap reproduce categorizer``."""
    chosen = res["tuning"]["chosen"]
    tuned = "; ".join(f"tested on {site}: alpha={c['alpha']}, self_weight={c['self_weight']}, hops={c['hops']}, "
                      f"decay={c['decay']} "
                      f"(tuned on {c['tuned_on']})" for site, c in chosen.items())
    baseline = ("the best tuned on-line baseline of `semmap reproduce baselines` per condition"
                if any(v["best_baseline"] for v in res["conditions"].values())
                else "no tuned baseline parameters shipped with this version (semmap/experiments/baselines/tuned.json; n/a)")
    return ["## Categorizer", "",
            f"`{res['name']}` against the paper's OLARFDSSOM on the all-data protocol ({res['repetitions']} "
            f"repetitions, the same training orders), {baseline}, and the nearest-named-place rule. "
            f"Parameters: {tuned}. Mann-Whitney U tests, two-sided. Naming: k places per true category "
            "of the training environments named, share of test places named right (no name counts as wrong). "
            "Targets: a positive number is met, a negative one is the gap. See docs/categorizer.md.", "",
            categorizer_tables(res), "",
            f"### Screening ({res['screening']['repetitions']} repetitions, training conditions only)", "",
            screening_tables(res["screening"]), ""]

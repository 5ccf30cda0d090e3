"""Terminal tables and the Markdown report of ``semmap reproduce`` (docs/method.md, section 7)."""
from __future__ import annotations

from pathlib import Path

from .metrics import SCORE_DEFINITION, SCORE_NAME


def _ms(mean: float, std: float, digits: int = 3) -> str:
    return f"{mean:.{digits}f} ({std:.{digits}f})"


def table(headers: list[str], rows: list[list]) -> str:
    """A GitHub-flavoured Markdown table (also readable in a terminal)."""
    cells = [[str(c) for c in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) if cells else len(h) for i, h in enumerate(headers)]
    line = lambda r: "| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |"
    return "\n".join([line(headers), "|" + "|".join("-" * (w + 2) for w in widths) + "|", *map(line, cells)])


def topology_table(res: dict) -> str:
    rows = [[n, v["nodes"], v["edges"], f"{v['max_edge_length']:.2f}", v["outlier_edges"]]
            for n, v in res["per_sequence"].items()]
    rows.append(["**total**", res["nodes"], res["edges"], "", res["outlier_edges"]])
    return table(["sequence", "nodes", "edges", "longest edge (m)", "outlier edges"], rows)


def comparison_table(res: dict) -> str:
    rows = []
    for k, v in res.items():
        p = v["published"]
        rows.append([k, f"{v['accuracy']:.4f}", f"{v['ce']:.4f}", v["clusters"],
                     f"{p['SPMK']:.4f}", f"{p['SPACT']:.4f}", f"{p['SPMK+SPACT']:.4f}"])
    return table(["train/test", "accuracy", SCORE_NAME, "clusters", "SPMK", "SPACT", "SPMK+SPACT"], rows)


def all_data_table(res: dict) -> str:
    rows = []
    for k, v in res.items():
        if k == "tests":
            continue
        rows.append([k, _ms(v["ce_mean"], v["ce_std"]), _ms(v["accuracy_mean"], v["accuracy_std"]),
                     _ms(v["clusters_mean"], v["clusters_std"], 2), v["categories"], v["repetitions"]])
    return table(["train/test", f"{SCORE_NAME} mean (std)", "accuracy mean (std)", "clusters mean (std)",
                  "true categories (train)", "repetitions"], rows)


def tests_table(res: dict) -> str:
    rows = []
    for k, v in res.get("tests", {}).items():
        for metric, shown in (("ce", SCORE_NAME), ("accuracy", "accuracy")):
            t = v[metric]
            rows.append([k, shown, f"{t['mannwhitney_p']:.4g}", f"{t['welch_t_p']:.4g}"])
    return table(["comparison", "metric", "Mann-Whitney U p", "Welch t p"], rows)


def _p(entry: dict, key: str) -> str:
    t = entry.get("tests", {}).get(key)
    return "" if t is None else f"{t['mannwhitney_p']:.2g}"


def baselines_table(res: dict) -> str:
    """Per condition and method: mean (std) of 1 - CE (with relevances where the
    method has them, and over every dimension), accuracy, clusters, learning time
    per sample, and Mann-Whitney p against OLARFDSSOM (A)."""
    from .baselines import _condition_order

    rows = []
    for cond in _condition_order(res):
        for label in res["methods"]:  # in report order (results.json sorts the keys)
            v = res["conditions"][cond]["methods"][label]
            own = _ms(v["ce_mean"], v["ce_std"]) if label.startswith("OLARFDSSOM") else ""
            rows.append([cond, label, own, _ms(v["ce_all_dims_mean"], v["ce_all_dims_std"]),
                         _ms(v["accuracy_mean"], v["accuracy_std"]), _ms(v["clusters_mean"], v["clusters_std"], 1),
                         f"{v['seconds_per_sample_mean'] * 1e6:.1f}", _p(v, "ce_all_dims"), _p(v, "accuracy")])
    return table(["train/test", "method", "1 - CE, relevances", "1 - CE, all dims", "accuracy", "clusters",
                  "µs/sample", "p (1 - CE all dims)", "p (accuracy)"], rows)


def over_time_table(res: dict) -> str:
    rows = [[i + 1, r["name"], f"{r['ce_after_own']:.3f}", f"{r['ce_after_all']:.3f}",
             f"{r['accuracy_after_own']:.3f}", f"{r['accuracy_after_all']:.3f}"]
            for i, r in enumerate(res["sequences"])]
    return table(["#", "sequence", f"{SCORE_NAME} after own", f"{SCORE_NAME} after all", "accuracy after own",
                  "accuracy after all"], rows)


def categories_table(sequences) -> str:
    """COLD's category ids with the names the data establishes (marked inferred) and
    each category's characteristic objects, the evidence."""
    from .datasets import COLD_INFERRED_NAMES, N_CATEGORIES, category_names, characteristic_objects

    names = category_names()
    rows = []
    for c in range(N_CATEGORIES):
        nodes = sum(int((s.node_categories == c).sum()) for s in sequences)
        sites = "/".join(sorted({s.site for s in sequences if c in s.node_categories}))
        objects = ", ".join(f"{o} {m:.2f}" for o, m in characteristic_objects(sequences, c))
        rows.append([c, names[c].replace("_", " "), nodes, sites, objects,
                     COLD_INFERRED_NAMES[c][1] if c in COLD_INFERRED_NAMES else ""])
    return table(["id", "name", "nodes", "sites", "characteristic objects (mean certainty)", "why this name"], rows)


def naming_table(res: dict) -> str:
    """Naming rate (k labelled places per category) beside the nearest-labelled-place
    baseline, the unnamed test nodes and the all-data accuracy of the same models."""
    rows = []
    for key, v in res.items():
        ks = [k for k in v if k.startswith("k=")]
        for k in ks:
            r = v[k]
            rows.append([key, k[2:], r["labels"], _ms(r["rate_mean"], r["rate_std"]),
                         _ms(r["baseline_mean"], r["baseline_std"]), _ms(r["unnamed_mean"], r["unnamed_std"], 1),
                         f"{r['baseline_wins']}/{v['repetitions']}",
                         _ms(v["accuracy_mean"], v["accuracy_std"]) if k == ks[0] else "", v["test_nodes"]])
    return table(["train/test", "k", "labels", "named right mean (std)", "nearest labelled place mean (std)",
                  "unnamed nodes mean (std)", "baseline better", "all-data accuracy", "test nodes"], rows)


def markdown(results: dict, figures: dict[str, str], sequences=None) -> str:
    """The report: a results section with tables, figures and tests (and, given the
    COLD ``sequences``, a table of the place categories)."""
    cfg = results["config"]
    out = ["# semmap: reproduction of the published evaluation on COLD-semCTG", "",
           f"semmap {results['semmap_version']}, configuration `{cfg['name']}` for the categorization "
           f"experiments, seed {results['seed']}. Raw numbers: `results.json`.", "",
           f"Scores: accuracy is the share of nodes whose cluster stands for their true category (the "
           f"true category of most of the cluster's nodes); {SCORE_DEFINITION}. Both are computed over "
           "every scored node; relevance threshold 0.5.", ""]
    if sequences is not None:
        out += ["## Place categories", "",
                "The files number the categories 0..10. Where a category's characteristic objects make its "
                "kind plain, the name is shown, marked *inferred*; the others keep their number.", "",
                categories_table(sequences), ""]
    if "topology" in results:
        t = results["topology"]
        out += ["## Topological maps", "",
                f"SEMMAP (a_t={cfg['semmap']['a_t']}, e={cfg['semmap']['e']}) built {t['nodes']} nodes and "
                f"{t['edges']} edges over the 18 sequences (published: 695 nodes, 710 edges). "
                f"Edges longer than 3x the median edge length of their map: {t['outlier_edges']}.", "",
                topology_table(t), ""]
        if "topological_map" in figures:
            out += [f"![Topological map]({figures['topological_map']})", "",
                    "*Figure 1. Topological map of a Freiburg path-2 sequence over its trajectory.*", ""]
    if "comparison" in results:
        out += ["## Comparison with Constante et al. (2013)", "",
                "Configuration B; trained on the first sequence then the second, without labels; the "
                "nodes of the second are categorized and scored. Published accuracies of the "
                "supervised baselines beside ours.", "", comparison_table(results["comparison"]), ""]
    if "all_data" in results:
        a = results["all_data"]
        reps = next(v["repetitions"] for k, v in a.items() if k != "tests")
        out += ["## All data", "",
                f"{reps} repetitions per condition, each with its own shuffled training order; every node "
                "of the test sub-dataset is categorized by the final model.", "", all_data_table(a), "",
                "Does training on both sites hurt the site's own categorization (Both/X against X/X)?", "",
                tests_table(a), ""]
        if "semantic_map" in figures:
            out += [f"![Semantic map]({figures['semantic_map']})", "",
                    "*Figure 2. Semantic map of a Freiburg path-2 sequence. Left, the categories found: each "
                    "cluster has the colour of the true category most of its nodes have (clusters standing "
                    "for the same category differ in marker), and a red ring marks a node whose cluster "
                    "stands for another category than the node's. Right, the true categories.*", ""]
    if "over_time" in results:
        o = results["over_time"]
        tol = o["similar_tolerance"]
        out += ["## Over time", "",
                "All 18 sequences in one shuffled order; each is scored right after its own training and "
                "again after all of them.", "", over_time_table(o), "",
                f"Similar (at most {tol} lower) or better at the end: {SCORE_NAME} {o['ce_similar_or_better']:.0%}, "
                f"accuracy {o['accuracy_similar_or_better']:.0%} of the sequences "
                f"(better or equal: {SCORE_NAME} {o['ce_better_or_equal']:.0%}, "
                f"accuracy {o['accuracy_better_or_equal']:.0%}).", ""]
        if "over_time" in figures:
            out += [f"![Over time]({figures['over_time']})", "", f"*Figure 3. {SCORE_NAME} and accuracy of each sequence right "
                    "after its own training and after all sequences.*", ""]
    if "naming" in results:
        out += ["## Naming", "",
                "After training as in the all-data protocol, a person labels k places per true category, "
                "drawn at random from the training environments; a cluster is named by most of the labels "
                "falling in it. Named right: the share of test nodes whose name is their true category (a "
                "node without a name counts as wrong). Baseline: the same labels without clustering, each "
                "test node taking the text of the nearest labelled place in object space. The all-data "
                "accuracy names every cluster with all the ground truth.", "",
                naming_table(results["naming"]), ""]
    if "baselines" in results:
        b = results["baselines"]
        t = b["tuning"]
        out += ["## Against stock on-line clusterers", "",
                f"The all-data protocol ({b['repetitions']} repetitions per condition, the same node streams and "
                "orders) for OLARFDSSOM and six stock on-line clusterers. Each method was tuned with "
                f"{t['budget']['samples']} Latin Hypercube samples x {t['budget']['repetitions']} repetitions, "
                "scored by mean 1 - CE on the other site's training sequences only (conditions tested on "
                f"Freiburg use the parameters chosen on {t['tuned_on']['Freiburg']}, those tested on "
                f"Saarbrucken the ones chosen on {t['tuned_on']['Saarbrucken']}). OLARFDSSOM (A) is the "
                "published configuration (its search saw every condition). A clusterer without relevances "
                "has no subspace: its 1 - CE counts every dimension; OLARFDSSOM is shown both ways. Always "
                "read accuracy beside the cluster count: it rises with it. µs/sample: CPU time of learning "
                "per training sample. p: two-sided Mann-Whitney U against OLARFDSSOM (A).", "",
                baselines_table(b), ""]
        if "baselines" in figures:
            out += [f"![Baselines]({figures['baselines']})", "",
                    "*Figure 4. Mean and standard deviation per condition and method; dotted: the number of "
                    "true categories of the test nodes.*", ""]
    if "categorizer" in results:
        from .research import report_section

        out += report_section(results["categorizer"])
    if "categorizer_screen" in results:
        from .research import screening_tables

        out += ["## Categorizer screening", "",
                f"Every idea of docs/categorizer.md on the training conditions only "
                f"({results['categorizer_screen']['repetitions']} repetitions).", "",
                screening_tables(results["categorizer_screen"]), ""]
    return "\n".join(out)


def write(out_dir: Path, text: str) -> Path:
    path = Path(out_dir) / "report.md"
    path.write_text(text)
    return path

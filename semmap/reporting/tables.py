"""Tables of the experiments' results: GitHub-flavoured Markdown, also readable in a terminal."""
from __future__ import annotations

from ..core.metrics import SCORE_DEFINITION, SCORE_NAME
from ..experiments.protocol import condition_order

__all__ = ["table", "mean_std", "p_value"]


def mean_std(mean: float, std: float, digits: int = 3) -> str:
    """``"mean (std)"`` with ``digits`` decimals.

    Examples
    --------
    >>> mean_std(0.51234, 0.0345)
    '0.512 (0.035)'
    """
    return f"{mean:.{digits}f} ({std:.{digits}f})"


def p_value(test: dict | None) -> str:
    """The Mann-Whitney p-value of a test of :func:`semmap.experiments.statistics.stat_tests`,
    two significant digits (empty without a test).

    Examples
    --------
    >>> p_value({"mannwhitney_p": 0.01234}), p_value(None)
    ('0.012', '')
    """
    return "" if test is None else f"{test['mannwhitney_p']:.2g}"


def table(headers: list[str], rows: list[list]) -> str:
    """A GitHub-flavoured Markdown table (also readable in a terminal).

    Examples
    --------
    >>> print(table(["method", "accuracy"], [["OLARFDSSOM", "0.61"]]))
    | method     | accuracy |
    |------------|----------|
    | OLARFDSSOM | 0.61     |
    """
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
        rows.append([k, mean_std(v["ce_mean"], v["ce_std"]), mean_std(v["accuracy_mean"], v["accuracy_std"]),
                     mean_std(v["clusters_mean"], v["clusters_std"], 2), v["categories"], v["repetitions"]])
    return table(["train/test", f"{SCORE_NAME} mean (std)", "accuracy mean (std)", "clusters mean (std)",
                  "true categories (train)", "repetitions"], rows)


def tests_table(res: dict) -> str:
    rows = []
    for k, v in res.get("tests", {}).items():
        for metric, shown in (("ce", SCORE_NAME), ("accuracy", "accuracy")):
            t = v[metric]
            rows.append([k, shown, f"{t['mannwhitney_p']:.4g}", f"{t['welch_t_p']:.4g}"])
    return table(["comparison", "metric", "Mann-Whitney U p", "Welch t p"], rows)


def baselines_table(res: dict) -> str:
    """Per condition and method: mean (std) of 1 - CE (with relevances where the
    method has them, and over every dimension), accuracy, clusters, learning time
    per sample, and Mann-Whitney p against OLARFDSSOM (A)."""
    rows = []
    for cond in condition_order(res["conditions"]):
        for label in res["methods"]:  # in report order (results.json sorts the keys)
            v = res["conditions"][cond]["methods"][label]
            own = mean_std(v["ce_mean"], v["ce_std"]) if label.startswith("OLARFDSSOM") else ""
            rows.append([cond, label, own, mean_std(v["ce_all_dims_mean"], v["ce_all_dims_std"]),
                         mean_std(v["accuracy_mean"], v["accuracy_std"]), mean_std(v["clusters_mean"], v["clusters_std"], 1),
                         f"{v['seconds_per_sample_mean'] * 1e6:.1f}", p_value(v.get("tests", {}).get("ce_all_dims")),
                         p_value(v.get("tests", {}).get("accuracy"))])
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
    from ..io.cold import COLD_INFERRED_NAMES, N_CATEGORIES, category_names, characteristic_objects

    names = category_names()
    rows = []
    for c in range(N_CATEGORIES):
        nodes = sum(int((s.node_categories == c).sum()) for s in sequences)
        sites = "/".join(sorted({s.site for s in sequences if c in s.node_categories}))
        objects = ", ".join(f"{o} {m:.2f}" for o, m in characteristic_objects(sequences, c))
        rows.append([c, names[c].replace("_", " "), nodes, sites, objects,
                     COLD_INFERRED_NAMES[c][1] if c in COLD_INFERRED_NAMES else ""])
    return table(["id", "name", "nodes", "sites", "characteristic objects (mean certainty)", "why this name"], rows)


def search_table(records: list[dict], repetitions: int, top: int = 10) -> str:
    """The best ``top`` samples of a parameter search (records of
    :func:`semmap.experiments.search.run_search`, best first), under a line saying the score."""
    rows = [[k + 1, r["index"], f"{r['score']:.4f}", f"{r['accuracy']:.4f}", f"{r['clusters']:.1f}",
             r["config"]["semmap"]["s_t"], f"{r['config']['olarfdssom']['a_t']:.4f}",
             f"{r['config']['olarfdssom']['lp']:.4f}", f"{r['config']['olarfdssom']['maxcomp']:.1f}"]
            for k, r in enumerate(records[:top])]
    return (f"score: mean {SCORE_DEFINITION}; over the six all-data conditions x {repetitions} repetitions\n"
            + table(["rank", "sample", f"{SCORE_NAME} (mean)", "accuracy (mean)", "clusters", "SEMMAP s_t",
                     "OLARFDSSOM a_t", "OLARFDSSOM lp", "OLARFDSSOM maxcomp"], rows))

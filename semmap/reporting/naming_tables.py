"""Tables of the naming experiment (``semmap reproduce naming``, docs/naming.md, "Which places to name")."""
from __future__ import annotations

from ..experiments.naming import CHOOSERS, RULES, TARGET_MARGIN
from ..experiments.protocol import condition_order
from .tables import mean_std, p_value, table

__all__ = ["budget_table", "rules_table", "targets_table", "tuning_tables", "naming_tables", "cells"]


def cells(line: str) -> list[str]:
    """The cells of one line of a table, stripped.

    Examples
    --------
    >>> cells("| a   | 0.5 |")
    ['a', '0.5']
    """
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _b(key: str) -> int:
    return int(key.split("=")[1])


def _settings(s: dict) -> str:
    """A chooser's or a rule's settings in words."""
    if "method" in s:
        extra = f", {s['neighbours']} neighbours" if s["method"] in ("typical", "densest") else ""
        return f"{s['method']}, context {s['context']:g}{extra}"
    reach = "none" if s["reach"] is None or s["reach"] == float("inf") else f"{s['reach']:g}"
    return f"penalty {s['penalty']:g}, context {s['context']:g}, reach {reach}"


def budget_table(res: dict) -> str:
    """Per condition, chooser and budget, semmap's rule: the share of test places named right
    and named wrong, mean (std) over the repetitions, and the Mann-Whitney p of semmap's
    suggestions against ``random`` and ``per_category`` at the same B.

    Examples
    --------
    >>> cell = {"share_mean": 0.6, "share_std": 0.1}
    >>> res = {"active": {"F/F": {"random": {"B=8": cell}, "per_category": {"B=8": cell}, "semmap": {"B=8": cell}}},
    ...        "wrong": {"F/F": {c: {"B=8": {"wrong_mean": 0.3, "wrong_std": 0.1}} for c in CHOOSERS}},
    ...        "tests": {"F/F": {"B=8": {"semmap vs random": {"mannwhitney_p": 0.5},
    ...                                  "semmap vs per_category": {"mannwhitney_p": 0.01}}}}}
    >>> cells(budget_table(res).splitlines()[2])  # doctest: +NORMALIZE_WHITESPACE
    ['F/F', '8', '0.600 (0.100)', '0.300 (0.100)', '0.600 (0.100)', '0.300 (0.100)', '0.600 (0.100)',
     '0.300 (0.100)', '0.5', '0.01']
    """
    rows = []
    for key in condition_order(res["active"]) or list(res["active"]):
        active, wrong, tests = res["active"][key], res["wrong"][key], res["tests"][key]
        for b in sorted(active["semmap"], key=_b):
            cells = []
            for c in CHOOSERS:
                if b in active[c]:
                    cells += [mean_std(active[c][b]["share_mean"], active[c][b]["share_std"]),
                              mean_std(wrong[c][b]["wrong_mean"], wrong[c][b]["wrong_std"])]
                else:
                    cells += ["", ""]
            t = tests[b]
            rows.append([key, _b(b), *cells, p_value(t.get("semmap vs random")),
                         p_value(t.get("semmap vs per_category"))])
    return table(["train/test", "B", "random right", "random wrong", "per_category right", "per_category wrong",
                  "semmap right", "semmap wrong", "p semmap vs random", "p semmap vs per_category"], rows)


def rules_table(res: dict) -> str:
    """Per condition, chooser and budget, the share of test places named right by each rule
    (the paper's cluster rule, nearest named, semmap's), mean over the repetitions, with the
    share named wrong after a slash.

    Examples
    --------
    >>> cell = {"share_mean": 0.5, "share_std": 0.1, "wrong_mean": 0.25, "wrong_std": 0.1}
    >>> res = {"rules": {"F/F": {r: {c: {"B=8": cell} for c in CHOOSERS} for r in RULES}}}
    >>> cells(rules_table(res).splitlines()[2])
    ['F/F', 'random', '8', '0.500 / 0.250', '0.500 / 0.250', '0.500 / 0.250']
    """
    rows = []
    for key in condition_order(res["rules"]) or list(res["rules"]):
        rules = res["rules"][key]
        for c in CHOOSERS:
            for b in sorted(rules["semmap"][c], key=_b):
                rows.append([key, c, _b(b), *[f"{rules[r][c][b]['share_mean']:.3f} / {rules[r][c][b]['wrong_mean']:.3f}"
                                              for r in RULES]])
    return table(["train/test", "chooser", "B", "paper (cluster majority) right / wrong", "nearest named right / wrong",
                  "semmap right / wrong"], rows)


def targets_table(res: dict) -> str:
    """The targets (:func:`semmap.experiments.naming.targets`): with B = the number of
    categories and semmap's suggestions, the share named right against the full-truth
    accuracy of the same place models and against ``per_category`` + 0.15; with half that
    budget, against ``per_category`` under the rule shipped before; each "met" or the gap;
    and the ceiling of the share (test places of a category the training environments have).

    Examples
    --------
    >>> res = {"targets": {"F/F": {"share": 0.7, "over_accuracy": 0.04, "over_per_category": -0.05, "half_share": 0.6,
    ...                            "half_over_previous": 0.05, "ceiling": 1.0}},
    ...        "conditions": {"F/F": {"accuracy_mean": 0.66, "budgets": {"half": "B=4", "once": "B=8"},
    ...                               "previous": {"per_category": {"B=8": {"share_mean": 0.55}}}}},
    ...        "active": {"F/F": {"per_category": {"B=8": {"share_mean": 0.6}}}}}
    >>> cells(targets_table(res).splitlines()[2])
    ['F/F', '8', '0.700', '0.660', 'met', '0.750', '-0.050', '0.600', '0.550', 'met', '1.000']
    """
    rows = []
    yes = lambda x: "met" if x >= 0 else f"{x:+.3f}"
    for key in condition_order(res["targets"]) or list(res["targets"]):
        g, cond = res["targets"][key], res["conditions"][key]
        once = cond["budgets"]["once"]
        rows.append([key, _b(once), f"{g['share']:.3f}", f"{cond['accuracy_mean']:.3f}", yes(g["over_accuracy"]),
                     f"{res['active'][key]['per_category'][once]['share_mean'] + TARGET_MARGIN:.3f}",
                     yes(g["over_per_category"]), f"{g['half_share']:.3f}",
                     f"{cond['previous']['per_category'][once]['share_mean']:.3f}", yes(g["half_over_previous"]),
                     f"{g['ceiling']:.3f}"])
    return table(["train/test", "B", "semmap right", "full-truth accuracy", ">= accuracy",
                  f"per_category + {TARGET_MARGIN:g}", ">= per_category + 0.15", "semmap right, B/2",
                  "per_category, rule before", "B/2 >= it", "ceiling"], rows)


def tuning_tables(tuning: dict) -> str:
    """The tuning (:func:`semmap.experiments.naming.tune`) on its training conditions: every
    point of the rule's grid (share named right and wrong, the paper's share wrong, the
    guard), every chooser candidate (share named right per budget under the rule chosen for
    that site), and what was chosen per test site and shipped.

    Examples
    --------
    >>> site = {"right": 0.5, "wrong": 0.3, "paper_wrong": 0.4, "paper_right": 0.3, "within_guard": True}
    >>> tuning = {"tuned_on": {"Freiburg": "S/S"}, "rules": [{"penalty": 0.0, "context": 2.0, "reach": 0.1,
    ...           "sites": {"Freiburg": site}}], "rule_indices": [0],
    ...           "choosers": [{"suggesting": {"method": "kmedian", "context": 1.0, "neighbours": 10},
    ...                         "sites": {"Freiburg": {"rule 0": {"half_right": 0.4, "once_right": 0.5,
    ...                                                           "twice_right": 0.6, "right": 0.5}}}}],
    ...           "chosen": {"Freiburg": {"naming": {"penalty": 0.0, "context": 2.0, "reach": 0.1},
    ...                                   "suggesting": {"method": "kmedian", "context": 1.0, "neighbours": 10},
    ...                                   "tuned_on": "S/S", "rule_index": 0, "chooser_index": 0}},
    ...           "shipped": {"naming": {"penalty": 0.0, "context": 2.0, "reach": 0.1},
    ...                       "suggesting": {"method": "kmedian", "context": 1.0, "neighbours": 10}}}
    >>> cells(tuning_tables(tuning).splitlines()[4])
    ['0.0', '2.0', '0.1', '0.500', '0.300', '0.400', 'yes, chosen']
    """
    if "rules" not in tuning:  # settings given, not tuned (e.g. semmap.experiments.naming.shipped_tuning())
        return table(["tests on", "rule (PLACE_NAMING)", "chooser (SUGGESTING)"],
                     [[s, _settings(c["naming"]), _settings(c["suggesting"])] for s, c in tuning["chosen"].items()])
    sites = list(tuning["tuned_on"])
    rows = []
    for i, row in enumerate(tuning["rules"]):
        cells = []
        for s in sites:
            v = row["sites"][s]
            mark = ("yes" if v["within_guard"] else "no") + (", chosen" if tuning["chosen"][s]["rule_index"] == i else "")
            cells += [f"{v['right']:.3f}", f"{v['wrong']:.3f}", f"{v['paper_wrong']:.3f}", mark]
        rows.append([row["penalty"], row["context"], "none" if row["reach"] is None else row["reach"], *cells])
    heads = []
    for s in sites:
        on = tuning["tuned_on"][s]
        heads += [f"{on} right", f"{on} wrong", f"{on} paper wrong", f"{on} within guard"]
    out = [f"The rule, on {', '.join(tuning['tuned_on'][s] for s in sites)} (mean over the repetitions and the "
           "label sets of random, per_category and the chooser shipped before; the guard: share named wrong "
           "not above the paper's cluster rule's)", "",
           table(["penalty", "context", "reach", *heads], rows), ""]
    rows = []
    for k, row in enumerate(tuning["choosers"]):
        cells = []
        for s in sites:
            v = row["sites"][s][f"rule {tuning['chosen'][s]['rule_index']}"]
            mark = " chosen" if tuning["chosen"][s]["chooser_index"] == k else ""
            cells += [f"{v['half_right']:.3f}", f"{v['once_right']:.3f}", f"{v['twice_right']:.3f}",
                      f"{v['right']:.3f}{mark}"]
        rows.append([_settings(row["suggesting"]), *cells])
    heads = []
    for s in sites:
        on = tuning["tuned_on"][s]
        heads += [f"{on} B/2", f"{on} B", f"{on} 2B", f"{on} mean"]
    out += ["The chooser (semmap's share named right under the rule chosen on the same condition)", "",
            table(["chooser", *heads], rows), ""]
    rows = [[s, tuning["chosen"][s]["tuned_on"], _settings(tuning["chosen"][s]["naming"]),
             _settings(tuning["chosen"][s]["suggesting"])] for s in sites]
    rows.append(["other environments (shipped)", "both, means", _settings(tuning["shipped"]["naming"]),
                 _settings(tuning["shipped"]["suggesting"])])
    out += ["Chosen", "", table(["tests on", "tuned on", "rule (PLACE_NAMING)", "chooser (SUGGESTING)"], rows)]
    return "\n".join(out)


def naming_tables(res: dict) -> str:
    """Every table of the naming experiment, as the terminal shows them.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce naming`` prints these tables (with
    one repetition rather than 30, so no p values): the titles, and the first row of the first table:

    >>> from semmap import get_config
    >>> from semmap.experiments.naming import naming
    >>> from semmap.experiments.protocol import MapCache
    >>> from semmap.io.cold import load_cold
    >>> res = naming(MapCache({s.name: s for s in load_cold("cold-like")}), get_config("A"), repetitions=1)
    >>> text = naming_tables(res)
    >>> for line in text.splitlines():
    ...     if line and not line.startswith("|"):
    ...         print(line)
    semmap's rule: share of test places named right and named wrong, by chooser and budget B
    Targets (semmap's suggestions)
    Every rule: share named right / named wrong
    Tuning (training conditions only, 1 repetitions)
    The rule, on Saarbrucken/Saarbrucken, Freiburg/Freiburg (mean over the repetitions and the label sets of random, per_category and the chooser shipped before; the guard: share named wrong not above the paper's cluster rule's)
    The chooser (semmap's share named right under the rule chosen on the same condition)
    Chosen
    >>> cells(text.splitlines()[4])
    ['Both/Freiburg', '4', '0.682 (0.000)', '0.318 (0.000)', '', '', '0.748 (0.000)', '0.252 (0.000)', '', '']
    """
    return "\n\n".join([
        "semmap's rule: share of test places named right and named wrong, by chooser and budget B",
        budget_table(res), "Targets (semmap's suggestions)", targets_table(res),
        "Every rule: share named right / named wrong", rules_table(res),
        f"Tuning (training conditions only, {res['tuning']['repetitions']} repetitions)" if "rules" in res["tuning"]
        else "Settings (not tuned here)",
        tuning_tables(res["tuning"])])

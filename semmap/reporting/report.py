"""The Markdown report of ``semmap reproduce`` (docs/method.md, section 7)."""
from __future__ import annotations

from pathlib import Path

from ..core.metrics import SCORE_DEFINITION, SCORE_NAME
from ..experiments.naming import TARGET_MARGIN
from .naming_tables import budget_table, rules_table, targets_table, tuning_tables
from .research_tables import report_section, screening_tables
from .tables import (
    all_data_table,
    baselines_table,
    categories_table,
    comparison_table,
    over_time_table,
    tests_table,
    topology_table,
)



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
        n = results["naming"]
        tuned = {site: chosen["tuned_on"] for site, chosen in n["tuning"]["chosen"].items()}
        out += ["## Naming", "",
                f"After training as in the all-data protocol ({n['repetitions']} repetitions), a person names B places "
                "of the training environments (B = half, once and twice the number of true categories there; a "
                "named place's answer is its true category), and every test place gets a name or none. The places "
                "are chosen at random (random), one at random per true category (per_category: it uses the truth), "
                "or by semmap's questions (semmap: `choose_places`, which sees no truth). Right: the share of test "
                "places named with their true category (no name counts as wrong); wrong: the share named with "
                "another. semmap's rule is that of `SemanticMapper.place_names`; its chooser and rule were tuned on the "
                f"training conditions only (the conditions tested on Freiburg use what was chosen on "
                f"{tuned['Freiburg']}, those tested on Saarbrucken what was chosen on {tuned['Saarbrucken']}). "
                "p: two-sided Mann-Whitney U over the repetitions.", "",
                budget_table(n), "",
                "Targets, with semmap's suggestions: at B = the number of categories, at least the full-truth "
                f"accuracy of the same place models (every cluster named with all the truth) and per_category + "
                f"{TARGET_MARGIN:g}; at half that budget, at least per_category under the rule shipped before "
                "(penalty 0.5, context 2, no reach). The ceiling is the share of test places whose category the "
                "training environments have at all.", "",
                targets_table(n), "",
                "Every rule on the same places (right / wrong): the paper's (a cluster named by the majority of "
                "its labels), nearest named (no clustering, the nearest named place in object space) and "
                "semmap's.", "",
                rules_table(n), "",
                "### The tuning" if "rules" in n["tuning"] else "### The settings (not tuned here)", "",
                tuning_tables(n["tuning"]), ""]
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
        out += report_section(results["categorizer"])
    if "categorizer_screen" in results:
        out += ["## Categorizer screening", "",
                f"Every idea of docs/categorizer.md on the training conditions only "
                f"({results['categorizer_screen']['repetitions']} repetitions).", "",
                screening_tables(results["categorizer_screen"]), ""]
    return "\n".join(out)


def write(out_dir: Path, text: str) -> Path:
    """Write the report as ``OUT/report.md``."""
    path = Path(out_dir) / "report.md"
    path.write_text(text)
    return path

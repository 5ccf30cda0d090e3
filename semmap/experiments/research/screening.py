"""The screening: every idea at fixed parameters, on the training conditions only."""
from __future__ import annotations

from dataclasses import asdict

import numpy as np

from ...core.categorizers import MapContext, zero_vectors
from ...core.config import Config
from ...io.cold import sequence_names
from ..protocol import ALL_DATA_CONDITIONS, TUNING_CONDITIONS, MapCache, condition_key, train_categories
from ..statistics import summarize
from .candidates import CLUSTER_NAMING, DEFAULT_NAMING, Candidate, NamingRule, elongation
from .repetitions import Runner


def _vote(w, h=1, d=1.0, **kw) -> MapContext:
    return MapContext(self_weight=w, hops=h, decay=d, **kw)


#: stage A of the screening: ideas on their own, against the paper's method
SCREEN_ALONE = (
    ("vote", "map vote, own weight 0.5", Candidate(_vote(0.5))),
    ("vote", "map vote, own weight 1.0", Candidate(_vote(1.0))),
    ("vote", "map vote, own weight 1.5", Candidate(_vote(1.5))),
    ("vote", "map vote over 2 hops, decay 0.25", Candidate(_vote(0.5, 2, 0.25))),
    ("vote", "map vote over 2 hops, decay 0.5", Candidate(_vote(0.5, 2, 0.5))),
    ("vote", "map vote over 2 hops, decay 0.75", Candidate(_vote(0.5, 2, 0.75))),
    ("vote", "map vote over 2 hops, decay 1", Candidate(_vote(0.5, 2, 1.0))),
    ("vote", "map vote over 3 hops, decay 0.5", Candidate(_vote(0.5, 3, 0.5))),
    ("vote", "map vote over 3 hops, decay 0.75", Candidate(_vote(0.5, 3, 0.75))),
    ("vote", "map vote over 3 hops, decay 1", Candidate(_vote(0.5, 3, 1.0))),
    ("vote", "map vote over 4 hops, decay 0.75", Candidate(_vote(0.5, 4, 0.75))),
    ("vote", "map vote over 5 hops, decay 0.75", Candidate(_vote(0.5, 5, 0.75))),
    ("vote", "map vote over 3 hops, decay 0.75, own weight 1.0", Candidate(_vote(1.0, 3, 0.75))),
    ("vote", "map vote over 3 hops, decay 0.75, own weight 0.25", Candidate(_vote(0.25, 3, 0.75))),
    ("path", "path context while learning, alpha 0.25", Candidate(MapContext(alpha=0.25, self_weight=None))),
    ("path", "path context while learning, alpha 0.5", Candidate(MapContext(alpha=0.5, self_weight=None))),
    ("path", "path context while learning, alpha 1", Candidate(MapContext(alpha=1.0, self_weight=None))),
    ("smooth", "node vectors smoothed over map neighbours, 0.5", Candidate(MapContext(self_weight=None), smooth=0.5)),
    ("smooth", "node vectors smoothed over map neighbours, 1", Candidate(MapContext(self_weight=None), smooth=1.0)),
    ("smooth", "node vectors smoothed over map neighbours, 2", Candidate(MapContext(self_weight=None), smooth=2.0)),
    ("zero", "zero object vectors not learned", Candidate(learn_zero=False)),
    ("scaling", "L2-normalized vectors", Candidate(scaling="l2")),
    ("scaling", "max-normalized vectors", Candidate(scaling="max")),
    ("scaling", "square-root vectors", Candidate(scaling="sqrt")),
)


def _with(vote: Candidate, **changes) -> Candidate:
    import dataclasses

    ctx = {k: changes.pop(k) for k in ("alpha", "zero_weight") if k in changes}
    return dataclasses.replace(vote, context=dataclasses.replace(vote.context, **ctx), **changes)


#: stage B: ideas added to the best map vote of stage A (per tuning condition), against it
SCREEN_ADDED = (
    ("path", "+ path context, alpha 0.25", dict(alpha=0.25)),
    ("path", "+ path context, alpha 0.5", dict(alpha=0.5)),
    ("path", "+ path context, alpha 1", dict(alpha=1.0)),
    ("vote", "+ a second round of the vote", dict(rounds=2)),
    ("vote", "+ votes weighted by object-vector similarity", dict(similarity=True)),
    ("smooth", "+ node vectors smoothed over map neighbours, 1", dict(smooth=1.0)),
    ("zero", "+ zero object vectors not learned", dict(learn_zero=False)),
    ("zero", "+ places with no object: own weight 0 (neighbours decide)", dict(zero_weight=0.0)),
    ("zero", "+ places with no object: own weight 0.1", dict(zero_weight=0.1)),
    ("zero", "+ neighbours with no object vote with weight 0.5", dict(quiet=0.5)),
    ("zero", "+ neighbours with no object vote with weight 0.25", dict(quiet=0.25)),
    ("vote", "+ every vote weighted by the voter's winning activation", dict(confidence=True)),
    ("geometry", "+ own weight 0 only off corridor-like stretches (elongation >= 0.05)",
     dict(zero_weight=0.0, corridor=0.05)),
    ("geometry", "+ own weight 0 only off corridor-like stretches (elongation >= 0.15)",
     dict(zero_weight=0.0, corridor=0.15)),
    ("scaling", "+ square-root vectors", dict(scaling="sqrt")),
    ("scaling", "+ L2-normalized vectors", dict(scaling="l2")),
)


#: stage C: naming rules, on the paper's clusters and on the categorizer stage B picks
SCREEN_NAMING = (
    ("paper", "cluster majority (the paper's rule)", CLUSTER_NAMING),
    ("paper", "cluster, else the nearest label", NamingRule("cluster_else_nearest")),
    ("paper", "nearest label within the category, else nearest", DEFAULT_NAMING),
    ("picked", "cluster majority (the paper's rule)", CLUSTER_NAMING),
    ("picked", "cluster, else the nearest label", NamingRule("cluster_else_nearest")),
    ("picked", "cluster, else the label nearest the cluster's center", NamingRule("cluster_else_center")),
    ("picked", "nearest-named (no categories)", NamingRule("nearest")),
    ("picked", "nearest-named + map vote on names", NamingRule("nearest", name_vote=True)),
    ("picked", "nearest label within the category, else nearest", DEFAULT_NAMING),
    ("picked", "the same + map vote on names", NamingRule(name_vote=True)),
    ("picked", "label propagation (map + 8-NN object graph)", NamingRule("propagation")),
    ("picked", "label propagation, alpha 0.5", NamingRule("propagation", alpha=0.5)),
    ("picked", "label propagation, alpha 0.99", NamingRule("propagation", alpha=0.99)),
    ("picked", "label propagation, 4-NN", NamingRule("propagation", neighbours=4)),
    ("picked", "label propagation, 16-NN", NamingRule("propagation", neighbours=16)),
    ("picked", "label propagation, 8-NN within the category", NamingRule("propagation", by_category=True)),
    ("picked", "label propagation, 8-NN within the category + map vote on names",
     NamingRule("propagation", by_category=True, name_vote=True)),
    ("picked", "label propagation + map vote on names", NamingRule("propagation", name_vote=True)),
    ("picked", "label propagation, 4-NN within the category + map vote on names",
     NamingRule("propagation", neighbours=4, by_category=True, name_vote=True)),
    ("picked", "label propagation, 16-NN within the category + map vote on names",
     NamingRule("propagation", neighbours=16, by_category=True, name_vote=True)),
    ("picked", "label propagation, alpha 0.5, 8-NN within the category + map vote on names",
     NamingRule("propagation", alpha=0.5, by_category=True, name_vote=True)),
    ("picked", "label propagation, alpha 0.99, 8-NN within the category + map vote on names",
     NamingRule("propagation", alpha=0.99, by_category=True, name_vote=True)),
    ("picked", "nearest label, another category's 0.25 farther", NamingRule("category_penalty", penalty=0.25)),
    ("picked", "nearest label, another category's 0.5 farther", NamingRule("category_penalty", penalty=0.5)),
    ("picked", "nearest label, another category's 1 farther", NamingRule("category_penalty", penalty=1.0)),
    ("picked", "nearest label, another category's 2 farther", NamingRule("category_penalty", penalty=2.0)),
    ("picked", "nearest label, another category's 0.5 farther + map vote on names",
     NamingRule("category_penalty", penalty=0.5, name_vote=True)),
    ("picked", "nearest-named; no object: the map neighbours' names", NamingRule("nearest", zero="map")),
    ("picked", "nearest-named, vectors with map context 0.5", NamingRule("nearest", context=0.5)),
    ("picked", "nearest-named, vectors with map context 1", NamingRule("nearest", context=1.0)),
    ("picked", "within the category, vectors with map context 0.5", NamingRule(context=0.5)),
    ("picked", "within the category, vectors with map context 1", NamingRule(context=1.0)),
    ("picked", "within the category, vectors with map context 2", NamingRule(context=2.0)),
    ("picked", "within the category, vectors with map context 1 + map vote on names",
     NamingRule(context=1.0, name_vote=True)),
    ("picked", "another category's 0.5 farther, vectors with map context 0.5",
     NamingRule("category_penalty", penalty=0.5, context=0.5)),
    ("picked", "another category's 0.5 farther, vectors with map context 1",
     NamingRule("category_penalty", penalty=0.5, context=1.0)),
    ("picked", "another category's 1 farther, vectors with map context 1",
     NamingRule("category_penalty", penalty=1.0, context=1.0)),
    ("picked", "another category's 0.5 farther, vectors with map context 0.5 + map vote on names",
     NamingRule("category_penalty", penalty=0.5, context=0.5, name_vote=True)),
    ("picked", "another category's 0.5 farther, vectors with map context 1 + map vote on names",
     NamingRule("category_penalty", penalty=0.5, context=1.0, name_vote=True)),
    ("picked", "another category's 0.5 farther, vectors with map context 2",
     NamingRule("category_penalty", penalty=0.5, context=2.0)),
    ("picked", "nearest-named, vectors with map context 0.5 + map vote on names",
     NamingRule("nearest", context=0.5, name_vote=True)),
    ("picked", "label propagation, 4-NN within the category + map vote, vectors with map context 0.5",
     NamingRule("propagation", neighbours=4, by_category=True, name_vote=True, context=0.5)),
    ("picked", "within the category, distance: Manhattan", NamingRule(distance="manhattan")),
    ("picked", "within the category, distance: cosine", NamingRule(distance="cosine")),
    ("picked", "within the category, distance: square roots", NamingRule(distance="sqrt")),
    ("picked", "within the category, distance: L1-normalized", NamingRule(distance="l1norm")),
    ("picked", "within the category, distance: the cluster's relevances", NamingRule(distance="relevance")),
    ("picked", "within the category, distance: mean relevances", NamingRule(distance="mean_relevance")),
    ("picked", "within the category, nearest by map path first", NamingRule("map_in_category")),
    ("picked", "within the category; no object: the category's majority name", NamingRule(zero="category")),
    ("picked", "within the category; no object: the map neighbours' names", NamingRule(zero="map")),
)


def _summary(done, ks=()) -> dict:
    return summarize(done, ("accuracy", "clusters", *[f"naming_k{k}" for k in ks]))


def _best(rows: list[dict], cats: int) -> dict:
    """The row with the best mean accuracy among those with no more clusters than categories."""
    ok = [r for r in rows if r["clusters_mean"] <= cats] or rows
    return max(ok, key=lambda r: round(r["accuracy_mean"], 12))  # ties: the first


def screen(cache: MapCache, cfg: Config, repetitions: int = 30, seed: int = 0, progress=None,
           runner: Runner | None = None) -> dict:
    """Every idea of docs/categorizer.md at fixed parameters, on training data only.

    For each test site, the screening runs on its tuning condition
    (:data:`TUNING_CONDITIONS`: the other site's training sequences, trained on
    and scored), so nothing it decides for a site has seen that site's
    sequences. Three stages, each deciding per tuning condition:

    A. ideas on their own (:data:`SCREEN_ALONE`) against the paper's method;
       the best map vote (mean accuracy, no more clusters than categories) goes on;
    B. ideas added to that vote (:data:`SCREEN_ADDED`), against it; the best of
       the vote and these is the categorizer picked;
    C. naming rules (:data:`SCREEN_NAMING`, k = 1) on the paper's clusters and
       on the picked categorizer; the rule with the best share is picked.

    What goes on to the tuning grid of a site (:func:`tune`): the map votes
    better than the paper's method, and the path context and zero-vector
    weights better than the vote without them. ``runner``: where the
    repetitions run (:class:`~semmap.experiments.research.repetitions.Runner`;
    default: in this process); each stage's ideas of one repetition share their
    place models.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce categorizer --screen`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> res = screen(cache, get_config("A"), repetitions=1)
    >>> sorted(res["picked"]["Freiburg"])
    ['carried', 'categorizer', 'grid', 'naming', 'naming_rule', 'research_only_winners', 'vote']
    """
    import dataclasses

    runner = runner or Runner(cache, cfg, seed)
    runner.progress = progress if progress is not None else runner.progress
    sites = list(TUNING_CONDITIONS.items())
    # stage A, both sites at once: the paper's method and every idea on its own
    asked = [(condition, cand, ks, repetitions) for _, condition in sites
             for cand, ks in [(Candidate(), (1,))] + [(cand, ()) for _, _, cand in SCREEN_ALONE]]
    done = iter(runner.runs(asked))
    papers, stages_a, best_votes = {}, {}, {}
    for site, condition in sites:
        cats = train_categories(cache, condition)
        papers[site] = {"stage": "A", "family": "paper", "idea": "the paper's OLARFDSSOM", "candidate": Candidate(),
                        **_summary(next(done), (1,))}
        stages_a[site] = [{"stage": "A", "family": family, "idea": idea, "candidate": cand,
                           **_summary(next(done))} for family, idea, cand in SCREEN_ALONE]
        best_votes[site] = _best([r for r in stages_a[site] if r["family"] == "vote"], cats)
    # stage B: ideas added to each site's best vote
    asked = [(condition, _with(best_votes[site]["candidate"], **change), (), repetitions)
             for site, condition in sites for _, _, change in SCREEN_ADDED]
    done = iter(runner.runs(asked))
    stages_b, chosen = {}, {}
    for site, condition in sites:
        stages_b[site] = []
        for family, idea, change in SCREEN_ADDED:
            cand = _with(best_votes[site]["candidate"], **change)
            stages_b[site].append({"stage": "B", "family": family, "idea": idea, "candidate": cand, "change": change,
                                   **_summary(next(done))})
        # the categorizer stage C names with
        chosen[site] = _best([best_votes[site], *stages_b[site]], train_categories(cache, condition))
    # stage C: the naming rules on the paper's clusters and on each site's categorizer
    named = {site: [(on, idea, rule, dataclasses.replace(Candidate() if on == "paper" else chosen[site]["candidate"],
                                                         naming=rule)) for on, idea, rule in SCREEN_NAMING]
             for site, _ in sites}
    done = iter(runner.runs([(condition, cand, (1,), repetitions) for site, condition in sites
                             for _, _, _, cand in named[site]]))
    stages_c = {site: [{"stage": "C", "family": on, "idea": idea, "candidate": cand, "rule": rule,
                        **_summary(next(done), (1,))} for on, idea, rule, cand in named[site]]
                for site, _ in sites}
    rows, picked = [], {}
    for site, condition in sites:
        cats = train_categories(cache, condition)
        paper, stage_a, stage_b, stage_c = papers[site], stages_a[site], stages_b[site], stages_c[site]
        votes = [r for r in stage_a if r["family"] == "vote"]
        best_vote = best_votes[site]
        chosen_row = chosen[site]
        naming = max((r for r in stage_c if r["family"] == "picked"), key=lambda r: round(r["naming_k1_mean"], 12))
        for r in stage_a:
            r["better"] = r["accuracy_mean"] > paper["accuracy_mean"]
        for r in stage_b:
            r["better"] = r["accuracy_mean"] > best_vote["accuracy_mean"]
        for r in stage_a + stage_b + stage_c + [paper]:
            r["verdict"] = "" if r["stage"] == "C" or r is paper else "better" if r["better"] else "worse"
        best_vote["verdict"] += ", best vote"
        chosen_row["verdict"] += ", picked"
        naming["verdict"] = "picked"
        carried_votes = [r["candidate"].context for r in votes if r["better"]] or [best_vote["candidate"].context]
        alphas = sorted({0.0} | {r["candidate"].context.alpha for r in stage_b
                                 if r["family"] == "path" and r["better"]})
        zeros = [None] + sorted({r["candidate"].context.zero_weight for r in stage_b
                                 if r["family"] == "zero" and r["better"]
                                 and r["candidate"].context.zero_weight is not None})
        import dataclasses

        grid = [dataclasses.replace(v, alpha=a, zero_weight=z) for a in alphas for z in zeros for v in carried_votes]
        # winners MapContext cannot carry (they would need code before they could ship)
        research_only = [r["idea"] for r in stage_b if r["better"] and r["clusters_mean"] <= cats
                         and not set(r["change"]) <= {"alpha", "zero_weight"}]
        picked[site] = {"vote": best_vote["idea"], "categorizer": chosen_row["idea"], "naming": naming["idea"],
                        "naming_rule": asdict(naming["rule"]), "carried": [r["idea"] for r in stage_a + stage_b
                                                                          if r["better"]],
                        "research_only_winners": research_only, "grid": [asdict(g) for g in grid]}
        for r in [paper, *stage_a, *stage_b, *stage_c]:
            key = (r["stage"], r["family"], r["idea"])
            row = next((x for x in rows if (x["stage"], x["family"], x["idea"]) == key), None)
            if row is None:
                row = {"stage": r["stage"], "family": r["family"], "idea": r["idea"], "sites": {}}
                rows.append(row)
            row["sites"][site] = {k: v for k, v in r.items() if k.endswith(("_mean", "_std")) or k == "verdict"}
            if r["stage"] == "B":
                row["sites"][site]["on"] = best_vote["idea"]
    # the rule shipped as naming.PLACE_NAMING, for environments of neither
    # site: the best mean share over both tuning conditions
    named = [(r, np.mean([r["sites"][site]["naming_k1_mean"] for site in TUNING_CONDITIONS]))
             for r in rows if r["stage"] == "C" and r["family"] == "picked"]
    best_row, best_share = max(named, key=lambda x: round(x[1], 12))
    shipped = {"idea": best_row["idea"], "naming_k1_mean": float(best_share),
               "rule": asdict(next(rule for on, idea, rule in SCREEN_NAMING
                                   if on == "picked" and idea == best_row["idea"]))}
    return {"repetitions": repetitions, "seed": seed,
            "tuned_on": {site: condition_key(TUNING_CONDITIONS[site]) for site in TUNING_CONDITIONS},
            "rows": rows, "picked": picked, "shipped_naming": shipped, "geometry": geometry_check(cache, cfg)}


def roc_auc(positive: np.ndarray, score: np.ndarray) -> float:
    """Area under the ROC curve: the chance that a positive scores above a negative (ties: half).

    Examples
    --------
    >>> roc_auc(np.array([True, False, True]), np.array([0.9, 0.1, 0.5]))
    1.0
    """
    from scipy.stats import rankdata

    positive = np.asarray(positive, dtype=bool)
    n1, n0 = int(positive.sum()), int((~positive).sum())
    if n1 == 0 or n0 == 0:
        return float("nan")
    ranks = rankdata(score)
    return float((ranks[positive].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def geometry_check(cache: MapCache, cfg: Config) -> dict:
    """How well the map's own geometry tells corridors from rooms, per site:
    the area under the ROC curve of :func:`elongation` (lower: more
    corridor-like) and of the node degree (higher: more corridor-like) for the
    nodes of the corridor category (category 0) against all others, among all
    nodes and among those with no object (0.5: no information).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as :func:`screen` reports these numbers:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> sorted(geometry_check(cache, get_config("A")))
    ['Freiburg/Freiburg', 'Saarbrucken/Saarbrucken']
    """
    out = {}
    for site, condition in TUNING_CONDITIONS.items():
        elong, degree, corridor, zero = [], [], [], []
        for name in sequence_names(ALL_DATA_CONDITIONS[condition][0]):
            built = cache.get(name, cfg.semmap)
            elong.append(elongation(built.centers, built.edges))
            degree.append(np.bincount(built.edges.ravel(), minlength=built.centers.shape[0]))
            corridor.append(cache.sequences[name].node_categories == 0)
            zero.append(zero_vectors(built.node_objects))
        elong, degree, corridor, zero = map(np.concatenate, (elong, degree, corridor, zero))
        out[condition_key(TUNING_CONDITIONS[site])] = {
            "elongation_auc": roc_auc(corridor, -elong), "degree_auc": roc_auc(corridor, degree),
            "elongation_auc_no_object": roc_auc(corridor[zero], -elong[zero]),
            "degree_auc_no_object": roc_auc(corridor[zero], degree[zero]),
            "no_object_share": float(zero.mean()), "corridor_share_of_no_object": float(corridor[zero].mean())}
    return out


def screen_steps() -> int:
    """The progress steps of :func:`screen` (one per idea and tuning condition).

    Examples
    --------
    >>> screen_steps() == 2 * (1 + len(SCREEN_ALONE) + len(SCREEN_ADDED) + len(SCREEN_NAMING))
    True
    """
    return len(TUNING_CONDITIONS) * (1 + len(SCREEN_ALONE) + len(SCREEN_ADDED) + len(SCREEN_NAMING))

"""One repetition of one condition with one candidate: its scores and its naming shares."""
from __future__ import annotations

import numpy as np

from ...core.categorizers import MapContext
from ...core.config import Config
from ...core.metrics import accuracy, clustering_error, clustering_error_all_dims, n_clusters
from ...io.cold import sequence_names
from ..protocol import ALL_DATA_CONDITIONS, MapCache, training_order
from .candidates import CLUSTER_NAMING, DEFAULT_NAMING, NamingRule, as_candidate, categorize, train_candidate
from .naming_rules import NamingContext, name_places

#: named places per true category in the naming experiment
NAMING_K = (1, 2, 5)


#: a spawn key of the label draws, apart from the training orders' streams
_LABEL_STREAM = 1218


def draw_labels(cache: MapCache, cfg: Config, condition: int, repetition: int, seed: int, k: int):
    """``k`` places per true category of the training environments (all of a
    category's places when it has fewer), in a random naming order, as
    (sequence, node) pairs and their categories.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce categorizer`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> places, categories = draw_labels(cache, get_config("A"), 0, 0, seed=0, k=1)
    >>> len(places) == len(set(categories.tolist()))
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
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce categorizer`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.core.categorizers import get_categorizer
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> run = run_condition(cache, get_config("A"), 0, 0, 0, get_categorizer("mapcontext"))
    >>> 0 <= run["accuracy"] <= 1 and 0 <= run["naming_k1"] <= 1
    True
    """
    cand = as_candidate(context)
    som = train_candidate(cache, cfg, training_order(condition, repetition, seed), cand)
    test = list(sequence_names(ALL_DATA_CONDITIONS[condition][1]))
    categories = {}  # sequence -> categories of its nodes (test and labelled ones)
    needed = set(test) | set(sequence_names(ALL_DATA_CONDITIONS[condition][0]))
    for name in sorted(needed):
        categories[name] = categorize(som, cache.get(name, cfg.semmap), cand)
    true = np.concatenate([cache.sequences[n].node_categories for n in test])
    pred = np.concatenate([categories[n] for n in test])
    relevances = dict(zip(som.cluster_ids_.tolist(), som.relevances_))
    out = {"accuracy": float(accuracy(true, pred)),
           "ce": float(clustering_error(true, pred, relevances=relevances, threshold=0.5)),
           "ce_all_dims": float(clustering_error_all_dims(true, pred)),
           "clusters": int(n_clusters(pred))}
    rule = cand.naming or (CLUSTER_NAMING if cand.context is None else DEFAULT_NAMING)
    for k in ks:
        places, cats = draw_labels(cache, cfg, condition, repetition, seed, k)
        ctx = NamingContext(cache, cfg, som, categories, test, places, cats)
        for key, r in (("cluster_naming", CLUSTER_NAMING), ("nearest_in_cluster", DEFAULT_NAMING),
                       ("nearest", NamingRule("nearest"))):
            out[f"{key}_k{k}"] = float(np.mean(name_places(r, ctx) == true))
        out[f"unnamed_k{k}"] = float(np.mean(name_places(CLUSTER_NAMING, ctx) == -1))
        # the naming rule of each categorizer: the paper's names clusters; mapcontext
        # names a place by the nearest labelled place of its category (module docstring)
        out[f"naming_k{k}"] = float(np.mean(name_places(rule, ctx) == true))
    return out


def runs(cache, cfg, condition, repetitions, seed, context, ks=NAMING_K) -> list[dict]:
    return [run_condition(cache, cfg, condition, r, seed, context, ks) for r in range(repetitions)]

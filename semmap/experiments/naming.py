"""``semmap reproduce naming``: which places to ask a person to name, and how the rest get names.

After training as in the all-data protocol (configuration A, the six train/test
conditions, R repetitions each with its own training order), a person names
``B`` places of the training environments, and every test place gets a name
(or none). ``B`` is half, once and twice the number of true categories of the
training environments (:func:`budgets`). The places are chosen three ways
(:data:`CHOOSERS`):

* ``random``: ``B`` places drawn at random from the training environments;
* ``per_category``: one random place per true category
  (:func:`semmap.experiments.protocol.draw_labels` with ``k = 1``; it uses the
  truth, so only at ``B`` = the number of categories);
* ``semmap``: the product's own questions, :func:`semmap.core.questions.choose_places`
  over the training environments' maps (what :meth:`semmap.SemanticMapper.suggest`
  asks of a mapper holding these maps, in the data's order: the maps do not depend
  on the training order, and the questions depend on the order of the maps only
  through exact ties); it sees no truth, and asks the same in every repetition.

A named place's answer is its true category. The names are given three ways
(:data:`RULES`):

* ``paper``: a cluster named by the majority of the labels whose place falls in
  it (:func:`semmap.core.naming.vote`), a test place by its cluster;
* ``nearest_named``: no clustering, the text of the nearest named place in object
  space (:func:`semmap.core.naming.name_places` without categories);
* ``semmap``: the product's rule, exactly as :meth:`semmap.SemanticMapper.place_names`
  applies it (:func:`product_names`).

Reported: the share of test places named right (no name counts as wrong) and the
share named wrong. The parameters of semmap's chooser and rule are chosen on the
training conditions only (:func:`tune`): those used for the conditions tested on
one site come from the other site's training condition
(:data:`~semmap.experiments.protocol.TUNING_CONDITIONS`). Every repetition is a
pure function of its arguments (its streams spawned from the seed by
:func:`~semmap.experiments.protocol.repetition_rng`), so the results do not
depend on the number of workers.
"""
from __future__ import annotations

import math
from typing import Sequence as Seq

import numpy as np

from ..core.categorizers import blend_neighbours
from ..core.config import Config
from ..core.metrics import accuracy
from ..core.naming import PLACE_NAMING, name_places, vote
from ..core.questions import choose_places
from ..io.cold import sequence_names
from .protocol import (
    ALL_DATA_CONDITIONS,
    TUNING_CONDITIONS,
    MapCache,
    condition_key,
    draw_labels,
    repetition_rng,
    train_categories,
    train_condition,
)
from .statistics import stat_tests, summarize

__all__ = ["CHOOSERS", "RULES", "BUDGETS", "PREVIOUS_NAMING", "TARGET_MARGIN", "NAMING_GRID", "SUGGESTING_CANDIDATES",
           "budgets", "NamingData", "choose", "product_names", "name_with", "naming_run", "naming_job", "tune",
           "tune_steps", "naming", "naming_steps", "targets", "shipped_tuning", "as_stored"]

#: How the ``B`` places to name are chosen (module docstring).
CHOOSERS = ("random", "per_category", "semmap")
#: How the other places get names (module docstring).
RULES = ("paper", "nearest_named", "semmap")
#: The budgets, as multiples of the number of true categories of the training environments.
BUDGETS = ("half", "once", "twice")
#: The rule semmap shipped before this experiment tuned it (no reach): the "today's k = 1"
#: share of the targets is ``per_category`` with this rule.
PREVIOUS_NAMING = {"penalty": 0.5, "context": 2.0, "reach": math.inf}
#: semmap's suggestions at B = the number of categories should name this much more right than
#: one random place per category (:func:`targets`).
TARGET_MARGIN = 0.15
#: The grid of :data:`semmap.core.naming.PLACE_NAMING` that :func:`tune` searches.
NAMING_GRID = {"penalty": (0.0, 0.25, 0.5, 1.0), "context": (1.0, 2.0, 4.0), "reach": (0.1, 0.2, 0.4, math.inf)}
#: The settings of :data:`semmap.core.questions.SUGGESTING` that :func:`tune` compares
#: (the first is the chooser shipped before, so that a change must do better).
SUGGESTING_CANDIDATES = tuple({"method": m, "context": c, "neighbours": k, "population": 2000} for m, c, k in (
    ("kmedian", 1.0, 10), ("kmedian", 2.0, 10), ("kmedoids", 1.0, 10), ("kmedoids", 2.0, 10),
    ("typical", 1.0, 10), ("typical", 2.0, 10), ("typical", 1.0, 20), ("densest", 1.0, 10)))

#: spawn keys of the random choices, apart from the training orders' and draw_labels' streams
_RANDOM_STREAM = 2418


def shipped_tuning() -> dict:
    """A stand-in for :func:`tune`'s result that uses the shipped constants
    (:data:`~semmap.core.naming.PLACE_NAMING`, :data:`~semmap.core.questions.SUGGESTING`)
    for both test sites: ``naming(cache, cfg, tuning=shipped_tuning())`` measures what
    semmap ships on every condition (not a protocol result: those constants were chosen on
    the means over both training conditions).

    Examples
    --------
    >>> shipped_tuning()["chosen"]["Freiburg"]["naming"] == as_stored(PLACE_NAMING)
    True
    """
    from ..core.questions import SUGGESTING

    return {"repetitions": 0, "chosen": {site: {"naming": as_stored(PLACE_NAMING), "suggesting": dict(SUGGESTING),
                                                "tuned_on": "the shipped constants"} for site in TUNING_CONDITIONS}}


def budgets(categories: int) -> dict[str, int]:
    """The budgets ``B`` for ``categories`` true categories: half (rounded up), once, twice.

    Examples
    --------
    >>> budgets(9)
    {'half': 5, 'once': 9, 'twice': 18}
    """
    return {"half": (int(categories) + 1) // 2, "once": int(categories), "twice": 2 * int(categories)}


class NamingData:
    """What the naming experiment reads of the COLD maps, computed once per process:
    node vectors blended with their map neighbours per (sequence, weight), the
    training places of each condition, the test places' truth.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce naming`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> data = NamingData(MapCache({s.name: s for s in load_cold("cold-like")}), get_config("A"))
    >>> data.blended("freiburg_1_cloudy_1", 2.0).shape
    (81, 18)

    On the COLD-semCTG data: ``(33, 18)``.
    """

    def __init__(self, cache: MapCache, cfg: Config):
        self.cache, self.cfg = cache, cfg
        self._blended: dict = {}
        self._suggestions: dict = {}

    def built(self, name: str):
        return self.cache.get(name, self.cfg.semmap)

    def truth(self, name: str) -> np.ndarray:
        return self.cache.sequences[name].node_categories

    def blended(self, name: str, weight: float) -> np.ndarray:
        """The node vectors of ``name`` blended with their map neighbours' (as the mapper does)."""
        key = (name, float(weight))
        if key not in self._blended:
            b = self.built(name)
            self._blended[key] = blend_neighbours(b.node_objects, b.edges, float(weight))
        return self._blended[key]

    def suggestions(self, condition: int, n: int, suggesting: dict | None = None) -> list[tuple[str, int]]:
        """:func:`~semmap.core.questions.choose_places` over the maps of the training
        environments of ``condition`` (in the data's order; nothing named yet), as
        (sequence, node); the same for every repetition, so computed once."""
        names = tuple(sequence_names(ALL_DATA_CONDITIONS[condition][0]))
        key = (names, int(n), tuple(sorted((suggesting or {}).items())))
        if key not in self._suggestions:
            picks = choose_places([self.built(s).node_objects for s in names], [self.built(s).edges for s in names],
                                  [], int(n), **(suggesting or {}))
            self._suggestions[key] = [(names[i], j) for i, j in picks]
        return list(self._suggestions[key])

    def test_vectors(self, test: tuple, weight: float) -> np.ndarray:
        """The blended vectors of the nodes of the sequences ``test``, concatenated."""
        key = (tuple(test), float(weight))
        if key not in self._blended:
            self._blended[key] = np.concatenate([self.blended(n, weight) for n in test])
        return self._blended[key]

    def offsets(self, test: tuple) -> dict[str, int]:
        """Where each sequence of ``test`` starts among their concatenated nodes."""
        sizes = [self.truth(n).size for n in test]
        return dict(zip(test, np.cumsum([0] + sizes[:-1]).tolist()))

    def places(self, condition: int) -> list[tuple[str, int]]:
        """Every training place of ``condition``, sequence by sequence."""
        return [(n, j) for n in sequence_names(ALL_DATA_CONDITIONS[condition][0]) for j in range(self.truth(n).size)]


# ------------------------------------------------------------------------ choosers
def choose(data: NamingData, chooser: str, condition: int, repetition: int, seed: int, n: int,
           suggesting: dict | None = None) -> list[tuple[str, int]]:
    """The ``n`` places of the training environments that ``chooser`` has a person name, in
    the order they are named, as (sequence, node). ``suggesting``: the keywords of
    :func:`~semmap.core.questions.choose_places` (default: :data:`~semmap.core.questions.SUGGESTING`).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce naming`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> data = NamingData(MapCache({s.name: s for s in load_cold("cold-like")}), get_config("A"))
    >>> places = choose(data, "semmap", 1, 0, 0, 8)
    >>> len(places), places[:2]
    (8, [('freiburg_2_cloudy_1', 49), ('freiburg_2_cloudy_1', 60)])
    """
    if chooser == "random":
        pool = data.places(condition)
        rng = repetition_rng(seed, _RANDOM_STREAM, condition, repetition, n)
        return [pool[i] for i in rng.choice(len(pool), size=min(n, len(pool)), replace=False).tolist()]
    if chooser == "per_category":
        return draw_labels(data.cache, data.cfg, condition, repetition, seed, k=1)[0]
    if chooser == "semmap":
        return data.suggestions(condition, n, suggesting)
    raise ValueError(f"chooser {chooser!r}: expected one of {', '.join(CHOOSERS)}")


# ---------------------------------------------------------------------------- rules
def product_names(data: NamingData, categories: dict, test: Seq[str], places: Seq[tuple[str, int]],
                  texts: Seq[str], params: dict | None = None) -> list[str | None]:
    """The name of every node of the sequences ``test`` (concatenated) from the named
    ``places`` (oldest first, with their ``texts``), exactly as
    :meth:`semmap.SemanticMapper.place_names` gives it to a mapper whose maps are
    these sequences, whose place model gives ``categories`` (sequence -> category of
    each node) and whose place labels are these: every vector blended with its own
    map's neighbours, a named place's as it is in its map, by
    :func:`semmap.core.naming.name_places` with ``params`` (default
    :data:`~semmap.core.naming.PLACE_NAMING`; a reach of None is none); a named place
    itself is called its text.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce naming`` runs these calls
    (tests/test_naming_experiment.py checks them against ``SemanticMapper.place_names``):

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> data = NamingData(MapCache({s.name: s for s in load_cold("cold-like")}), get_config("A"))
    >>> som = train_condition(data.cache, data.cfg, 1, 0, 0)
    >>> test = list(sequence_names("Freiburg"))
    >>> categories = {n: som.predict(data.built(n).node_objects) for n in test}
    >>> names = product_names(data, categories, test, [(test[0], 0)], ["corridor"])
    >>> names[:3], len(names), names.count("corridor")
    (['corridor', None, None], 440, 25)
    """
    p = dict(PLACE_NAMING if params is None else params)
    context = float(p["context"])
    test = tuple(test)
    anchors = np.stack([data.blended(n, context)[j] for n, j in places])
    label_categories = np.array([int(categories[n][j]) for n, j in places])
    names = name_places(data.test_vectors(test, context), anchors, list(texts), categories=_concatenated(categories, test),
                        penalty=float(p["penalty"]), reach=_reach(p["reach"]), label_categories=label_categories)
    offsets = data.offsets(test)
    for (n, j), text in zip(places, texts):  # the places people named keep their names (the latest label)
        if n in offsets:
            names[offsets[n] + j] = text
    return names


def _reach(value) -> float:
    """A rule's reach; None (as results.json keeps an infinite one) is no reach."""
    return math.inf if value is None else float(value)


def as_stored(params: dict) -> dict:
    """A rule's parameters as results.json keeps them: no reach (infinite) as None, so that
    the file is strict JSON.

    Examples
    --------
    >>> as_stored({"penalty": 0.5, "context": 2.0, "reach": math.inf})
    {'penalty': 0.5, 'context': 2.0, 'reach': None}
    """
    return {k: (None if k == "reach" and (v is None or math.isinf(v)) else v) for k, v in params.items()}


def _concatenated(categories: dict, test: tuple) -> np.ndarray:
    """The categories of the test places, concatenated."""
    return np.concatenate([categories[n] for n in test])


def name_with(rule: str, data: NamingData, categories: dict, test: Seq[str], places: Seq[tuple[str, int]],
              texts: Seq[str], params: dict | None = None) -> list[str | None]:
    """The names of the test places under ``rule`` (one of :data:`RULES`); ``params``: the
    parameters of semmap's rule (default :data:`~semmap.core.naming.PLACE_NAMING`).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce naming`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> data = NamingData(MapCache({s.name: s for s in load_cold("cold-like")}), get_config("A"))
    >>> som = train_condition(data.cache, data.cfg, 1, 0, 0)
    >>> test = list(sequence_names("Freiburg"))
    >>> categories = {n: som.predict(data.built(n).node_objects) for n in test}
    >>> names = name_with("paper", data, categories, test, [(test[0], 0)], ["corridor"])
    >>> len(names), names.count("corridor"), names.count(None)
    (440, 23, 417)

    On the COLD-semCTG data, the Freiburg sequences have 231 places.
    """
    if rule == "semmap":
        return product_names(data, categories, test, places, texts, params)
    if rule == "paper":
        names = vote([int(categories[n][j]) for n, j in places], list(texts))
        return [names.get(c) for c in _concatenated(categories, tuple(test)).tolist()]
    if rule == "nearest_named":
        X = data.test_vectors(tuple(test), 0.0)  # blended with weight 0: the node vectors themselves
        return name_places(X, np.stack([data.built(n).node_objects[j] for n, j in places]), list(texts))
    raise ValueError(f"rule {rule!r}: expected one of {', '.join(RULES)}")


def _shares(names: list, truth: np.ndarray) -> tuple[float, float]:
    """(share named right, share named wrong) of the test places; no name is neither."""
    names = np.array(names, dtype=object)
    right = names == truth
    return float(right.mean()), float(((names != None) & ~right).mean())  # noqa: E711 (elementwise)


class _Repetition:
    """One repetition of one condition: its place model's categories and the test truth."""

    def __init__(self, data: NamingData, condition: int, repetition: int, seed: int):
        train, test = ALL_DATA_CONDITIONS[condition]
        self.data, self.condition, self.repetition, self.seed = data, condition, repetition, seed
        som = train_condition(data.cache, data.cfg, condition, repetition, seed)
        self.test = list(sequence_names(test))
        needed = dict.fromkeys(list(sequence_names(train)) + self.test)
        self.categories = {n: som.predict(data.built(n).node_objects) for n in needed}
        y = np.concatenate([data.truth(n) for n in self.test])
        self.truth = np.array([str(c) for c in y.tolist()], dtype=object)
        self.accuracy = float(accuracy(y, np.concatenate([self.categories[n] for n in self.test])))

    def texts(self, places) -> list[str]:
        return [str(int(self.data.truth(n)[j])) for n, j in places]

    def shares(self, rule: str, places, params: dict | None = None) -> tuple[float, float]:
        names = name_with(rule, self.data, self.categories, self.test, places, self.texts(places), params)
        return _shares(names, self.truth)


def _label_sets(rep: _Repetition, bs: dict, suggesting: dict | None) -> dict[tuple[str, str], list]:
    """(chooser, budget) -> the places named, for every chooser and budget of one repetition."""
    out = {}
    for budget, n in bs.items():
        for chooser in CHOOSERS:
            if chooser == "per_category" and budget != "once":
                continue
            out[chooser, budget] = choose(rep.data, chooser, rep.condition, rep.repetition, rep.seed, n, suggesting)
    return out


# ---------------------------------------------------------------------- experiment
def naming_run(data: NamingData, condition: int, repetition: int, seed: int, naming_params: dict | None = None,
               suggesting: dict | None = None) -> dict:
    """One repetition of one condition (a pure function of its arguments): the full-truth
    accuracy of its place model, and for every rule, chooser and budget the share of test
    places named right and named wrong (``shares[rule][chooser]["B=<n>"] = [right, wrong]``);
    ``previous``: the shares of ``per_category`` and ``semmap`` under :data:`PREVIOUS_NAMING`
    (``previous[chooser]["B=<n>"]``). ``naming_params``
    and ``suggesting``: semmap's rule and chooser (default: the shipped constants).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce naming`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> data = NamingData(MapCache({s.name: s for s in load_cold("cold-like")}), get_config("A"))
    >>> run = naming_run(data, 1, 0, seed=0)
    >>> round(run["accuracy"], 3), run["test_places"]
    (0.707, 440)
    >>> {b: [round(x, 3) for x in v] for b, v in run["shares"]["semmap"]["semmap"].items()}
    {'B=4': [0.423, 0.336], 'B=8': [0.739, 0.186], 'B=16': [0.775, 0.207]}
    """
    rep = _Repetition(data, condition, repetition, seed)
    bs = budgets(train_categories(data.cache, condition))
    shares: dict = {rule: {c: {} for c in CHOOSERS} for rule in RULES}
    sets = _label_sets(rep, bs, suggesting)
    for (chooser, budget), places in sets.items():
        for rule in RULES:
            shares[rule][chooser][f"B={bs[budget]}"] = list(rep.shares(rule, places, naming_params))
    previous = {c: {f"B={bs[b]}": list(rep.shares("semmap", p, PREVIOUS_NAMING)) for (cc, b), p in sets.items()
                    if cc == c} for c in ("per_category", "semmap")}
    return {"accuracy": rep.accuracy, "test_places": int(rep.truth.size), "shares": shares, "previous": previous}


def _rules_job(data: NamingData, condition: int, repetition: int, seed: int) -> dict:
    """Stage 1 of :func:`tune` on one repetition: every point of :data:`NAMING_GRID` and the
    paper's rule on the label sets of ``random``, ``per_category`` and the chooser shipped
    before (``SUGGESTING_CANDIDATES[0]``)."""
    rep = _Repetition(data, condition, repetition, seed)
    sets = _label_sets(rep, budgets(train_categories(data.cache, condition)), SUGGESTING_CANDIDATES[0])
    return {"paper": {f"{c}/{b}": list(rep.shares("paper", p)) for (c, b), p in sets.items()},
            "grid": [{f"{c}/{b}": list(rep.shares("semmap", p, g)) for (c, b), p in sets.items()} for g in _grid()]}


def _choosers_job(data: NamingData, condition: int, repetition: int, seed: int, rules: Seq[dict]) -> dict:
    """Stage 2 of :func:`tune` on one repetition: every chooser candidate under each of ``rules``."""
    rep = _Repetition(data, condition, repetition, seed)
    bs = budgets(train_categories(data.cache, condition))
    out = []
    for cand in SUGGESTING_CANDIDATES:
        sets = {b: choose(data, "semmap", condition, repetition, seed, n, cand) for b, n in bs.items()}
        out.append([{b: list(rep.shares("semmap", p, r)) for b, p in sets.items()} for r in rules])
    return {"candidates": out}


#: the NamingData of this process, by where its data is (worker processes build their own)
_DATA: dict = {}


def naming_job(index: int, source: str, cfg: Config, what: str, condition: int, repetition: int, seed: int,
               args: tuple = ()) -> dict:
    """One job of the naming experiment for :func:`semmap.experiments.jobs.execute`
    (``what``: ``"run"``, :func:`naming_run` with ``args``; ``"rules"`` and ``"choosers"``:
    the two stages of :func:`tune`), on the data of ``source`` (a COLD folder; in this
    process, the data :func:`naming` registered under it).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce naming`` runs these calls
    (the same repetition as :func:`naming_run`'s example):

    >>> from semmap import get_config
    >>> rec = naming_job(0, "cold-like", get_config("A"), "run", 1, 0, 0)
    >>> rec["index"], sorted(rec["shares"]), round(rec["accuracy"], 3)
    (0, ['nearest_named', 'paper', 'semmap'], 0.707)
    """
    data = _DATA.get(source)
    if data is None:
        from .jobs import cold_cache

        data = _DATA[source] = NamingData(cold_cache(source), cfg)
    if what == "run":
        out = naming_run(data, condition, repetition, seed, *args)
    elif what == "rules":
        out = _rules_job(data, condition, repetition, seed)
    elif what == "choosers":
        out = _choosers_job(data, condition, repetition, seed, *args)
    else:
        raise ValueError(f"job {what!r}: expected run, rules or choosers")
    return {"index": index, **out}


def _run(data: NamingData, specs: list[tuple], workers: int | None, data_dir, progress) -> list[dict]:
    """The jobs ``(what, condition, repetition, seed, args)``, in order: in this process, or
    in ``workers`` processes (each reading the data of ``data_dir``)."""
    from .jobs import execute

    parallel = data_dir is not None and (workers or 1) > 1
    source = str(data_dir) if parallel else f"this process: {id(data)}"
    _DATA[source] = data  # this process's own, which forked workers share
    if parallel:  # every map built and the kernels compiled once, here, rather than in each worker
        for name in data.cache.sequences:
            data.built(name)
        train_condition(data.cache, data.cfg, 1, 0, 0).predict(data.built(next(iter(data.cache.sequences))).node_objects)
    out: list = [None] * len(specs)
    try:
        for rec in execute([(i, source, data.cfg, *spec) for i, spec in enumerate(specs)],
                           workers if parallel else 1, None, naming_job):
            out[rec.pop("index")] = rec
            if progress is not None:
                progress.update(1)
    finally:
        _DATA.pop(source, None)
    return out


def _grid() -> list[dict]:
    return [{"penalty": p, "context": c, "reach": r} for p in NAMING_GRID["penalty"] for c in NAMING_GRID["context"]
            for r in NAMING_GRID["reach"]]


def _mean_cells(runs: list[dict], cells: Seq[str], k: int) -> float:
    return float(np.mean([[run[cell][k] for cell in cells] for run in runs]))


def tune_steps(repetitions: int) -> int:
    """The progress steps of :func:`tune` (one per job).

    Examples
    --------
    >>> tune_steps(30)
    120
    """
    return 2 * len(TUNING_CONDITIONS) * int(repetitions)


def tune(data: NamingData, repetitions: int = 30, seed: int = 0, progress=None, workers: int | None = 1,
         data_dir=None) -> dict:
    """semmap's naming rule and chooser, chosen on the training conditions only
    (:data:`~semmap.experiments.protocol.TUNING_CONDITIONS`: what is used for tests on a
    site comes from the other site's training sequences, trained on and scored).

    1. The rule (:data:`~semmap.core.naming.PLACE_NAMING`): every point of :data:`NAMING_GRID`
       on the places of ``random`` (every budget), ``per_category`` and the chooser shipped
       before (``SUGGESTING_CANDIDATES[0]``, every budget): the mean share named right and
       named wrong over the repetitions and these seven label sets. Criterion: the best
       share named right among the points whose share named wrong is not above the paper's
       cluster rule's on the same places (ties: grid order; if no point is, among all).
    2. The chooser (:data:`~semmap.core.questions.SUGGESTING`): every candidate of
       :data:`SUGGESTING_CANDIDATES` with the rule of step 1; criterion: the best mean
       share named right over the repetitions and the three budgets (ties: the first).

    What ships (for environments of neither site) is chosen the same way on the means
    over both tuning conditions (the rule: among the points within the guard on both).
    Rules are kept as results.json keeps them (:func:`as_stored`: no reach as None).
    ``workers`` processes run the repetitions when ``data_dir`` (the COLD folder) is given.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce naming`` runs these calls
    (with one repetition rather than 30):

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> data = NamingData(MapCache({s.name: s for s in load_cold("cold-like")}), get_config("A"))
    >>> tuning = tune(data, repetitions=1)
    >>> tuning["chosen"]["Freiburg"]["naming"], tuning["chosen"]["Freiburg"]["suggesting"]["method"]
    ({'penalty': 0.0, 'context': 1.0, 'reach': None}, 'kmedoids')
    >>> tuning["shipped"]["suggesting"]["method"]
    'densest'
    """
    grid = _grid()
    sites = list(TUNING_CONDITIONS)
    specs = [("rules", TUNING_CONDITIONS[site], r, seed, ()) for site in sites for r in range(repetitions)]
    done = _run(data, specs, workers, data_dir, progress)
    stage1 = {site: done[k * repetitions:(k + 1) * repetitions] for k, site in enumerate(sites)}
    cells = list(stage1[sites[0]][0]["paper"])
    rule_rows = []
    for g, point in enumerate(grid):
        row = {**as_stored(point), "sites": {}}
        for site in sites:
            runs = [run["grid"][g] for run in stage1[site]]
            paper = [run["paper"] for run in stage1[site]]
            right, wrong = _mean_cells(runs, cells, 0), _mean_cells(runs, cells, 1)
            row["sites"][site] = {"right": right, "wrong": wrong, "paper_wrong": _mean_cells(paper, cells, 1),
                                  "paper_right": _mean_cells(paper, cells, 0)}
            row["sites"][site]["within_guard"] = wrong <= row["sites"][site]["paper_wrong"]
        rule_rows.append(row)

    def pick_rule(site_list):
        ok = [i for i, row in enumerate(rule_rows) if all(row["sites"][s]["within_guard"] for s in site_list)]
        ok = ok or list(range(len(rule_rows)))
        return max(ok, key=lambda i: (round(np.mean([rule_rows[i]["sites"][s]["right"] for s in site_list]), 12), -i))

    chosen_rule = {site: pick_rule([site]) for site in sites}
    shipped_rule = pick_rule(sites)
    rules = sorted({chosen_rule[s] for s in sites} | {shipped_rule})
    specs = [("choosers", TUNING_CONDITIONS[site], r, seed, ([grid[i] for i in rules],))
             for site in sites for r in range(repetitions)]
    done = _run(data, specs, workers, data_dir, progress)
    stage2 = {site: done[k * repetitions:(k + 1) * repetitions] for k, site in enumerate(sites)}
    chooser_rows = []
    for k, cand in enumerate(SUGGESTING_CANDIDATES):
        row = {"suggesting": dict(cand), "sites": {}}
        for site in sites:
            row["sites"][site] = {}
            for ri, i in enumerate(rules):
                per_b = {b: [run["candidates"][k][ri][b] for run in stage2[site]] for b in BUDGETS}
                row["sites"][site][f"rule {i}"] = {
                    **{f"{b}_right": float(np.mean([x[0] for x in v])) for b, v in per_b.items()},
                    **{f"{b}_wrong": float(np.mean([x[1] for x in v])) for b, v in per_b.items()},
                    "right": float(np.mean([[x[0] for x in v] for v in per_b.values()]))}
        chooser_rows.append(row)

    def pick_chooser(site_list, rule_of):
        score = [np.mean([row["sites"][s][f"rule {rule_of[s]}"]["right"] for s in site_list]) for row in chooser_rows]
        return max(range(len(chooser_rows)), key=lambda k: (round(score[k], 12), -k))

    chosen = {}
    for site in sites:
        k = pick_chooser([site], chosen_rule)
        chosen[site] = {"naming": as_stored(grid[chosen_rule[site]]), "suggesting": dict(SUGGESTING_CANDIDATES[k]),
                        "tuned_on": condition_key(TUNING_CONDITIONS[site]), "rule_index": chosen_rule[site],
                        "chooser_index": k}
    k = pick_chooser(sites, {s: shipped_rule for s in sites})
    shipped = {"naming": as_stored(grid[shipped_rule]), "suggesting": dict(SUGGESTING_CANDIDATES[k]),
               "rule_index": shipped_rule, "chooser_index": k}
    return {"repetitions": repetitions, "seed": seed,
            "tuned_on": {site: condition_key(TUNING_CONDITIONS[site]) for site in sites},
            "label_sets": cells, "rules": rule_rows, "rule_indices": rules, "choosers": chooser_rows,
            "chosen": chosen, "shipped": shipped}


def naming_steps(repetitions: int) -> int:
    """The progress steps of :func:`naming` with its tuning (one per job).

    Examples
    --------
    >>> naming_steps(30)
    300
    """
    return tune_steps(repetitions) + len(ALL_DATA_CONDITIONS) * int(repetitions)


def naming(cache: MapCache, cfg: Config, repetitions: int = 30, seed: int = 0, progress=None,
           tuning: dict | None = None, workers: int | None = 1, data_dir=None) -> dict:
    """The naming experiment (module docstring): ``results.json["naming"]``.

    ``active``: ``{condition: {chooser: {"B=<n>": {"share_mean", "share_std"}}}}`` for
    semmap's rule (share named right); ``wrong``: the same for the share named wrong;
    ``rules``: both shares for every rule; ``tests``: Mann-Whitney U of semmap's
    suggestions against ``per_category`` and ``random`` at the same B (semmap's rule);
    ``conditions``: per condition the full-truth accuracy of the same place models, the
    budgets, the ceiling (the share of test places of a category the training
    environments have) and the settings used; ``targets`` (:func:`targets`); ``tuning``
    (:func:`tune`, run first unless given). ``workers`` processes run the repetitions
    when ``data_dir`` (the COLD folder of ``cache``) is given; the results are the same.

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce naming`` runs these calls
    (with one repetition rather than 30, its tuning included):

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> res = naming(cache, get_config("A"), repetitions=1)
    >>> {b: round(v["share_mean"], 3) for b, v in res["active"]["Both/Freiburg"]["semmap"].items()}
    {'B=4': 0.748, 'B=8': 0.791, 'B=16': 0.83}

    On the COLD-semCTG data the training environments of ``Both/Freiburg`` have 11
    categories: the budgets are ``B=6``, ``B=11`` and ``B=22``.
    """
    data = NamingData(cache, cfg)
    if tuning is None:
        tuning = tune(data, repetitions, seed, progress, workers, data_dir)
    out = {"repetitions": int(repetitions), "seed": int(seed), "active": {}, "wrong": {}, "rules": {}, "tests": {},
           "conditions": {}, "tuning": tuning}
    specs = []
    for ci, (train, test) in enumerate(ALL_DATA_CONDITIONS):
        settings = tuning["chosen"][test]
        specs += [("run", ci, r, seed, (settings["naming"], settings["suggesting"])) for r in range(repetitions)]
    done = _run(data, specs, workers, data_dir, progress)
    for ci, (train, test) in enumerate(ALL_DATA_CONDITIONS):
        key = condition_key(ci)
        settings = tuning["chosen"][test]
        runs = done[ci * repetitions:(ci + 1) * repetitions]
        rules = {}
        for rule in RULES:
            rules[rule] = {}
            for c in CHOOSERS:
                rules[rule][c] = {}
                for b in runs[0]["shares"][rule][c]:
                    v = [{"share": x["shares"][rule][c][b][0], "wrong": x["shares"][rule][c][b][1]} for x in runs]
                    rules[rule][c][b] = summarize(v, ("share", "wrong"))
        out["rules"][key] = rules
        out["active"][key] = {c: {b: {k: v[k] for k in ("share_mean", "share_std")} for b, v in rules["semmap"][c].items()}
                              for c in CHOOSERS}
        out["wrong"][key] = {c: {b: {k: v[k] for k in ("wrong_mean", "wrong_std")} for b, v in rules["semmap"][c].items()}
                             for c in CHOOSERS}
        arr = lambda c, b: np.array([x["shares"]["semmap"][c][b][0] for x in runs])
        bs = budgets(train_categories(cache, ci))
        tests = {}
        for budget, n in bs.items():
            b = f"B={n}"
            tests[b] = {"semmap vs random": stat_tests(arr("semmap", b), arr("random", b)) if repetitions > 1 else None}
            if budget == "once":
                tests[b]["semmap vs per_category"] = (stat_tests(arr("semmap", b), arr("per_category", b))
                                                      if repetitions > 1 else None)
        out["tests"][key] = tests
        train_cats = set(np.unique(np.concatenate([cache.sequences[n].node_categories
                                                   for n in sequence_names(train)])).tolist())
        y = np.concatenate([cache.sequences[n].node_categories for n in sequence_names(test)])
        out["conditions"][key] = {
            **summarize(runs, ("accuracy",)), "budgets": {k: f"B={n}" for k, n in bs.items()},
            "categories": len(train_cats), "test_places": int(y.size),
            "ceiling": float(np.isin(y, sorted(train_cats)).mean()),  # test places of a category the training has
            "previous": {c: {b: summarize([{"share": x["previous"][c][b][0], "wrong": x["previous"][c][b][1]}
                                           for x in runs], ("share", "wrong")) for b in runs[0]["previous"][c]}
                         for c in runs[0]["previous"]},
            "naming": as_stored(settings["naming"]), "suggesting": settings["suggesting"],
            "tuned_on": settings["tuned_on"]}
    out["targets"] = targets(out)
    return out


def targets(res: dict) -> dict:
    """Per condition, how far semmap's suggestions (semmap's rule) are from each target
    (positive: met by that much): at B = the number of categories, the share named right
    against the full-truth accuracy of the same place models and against ``per_category``
    + :data:`TARGET_MARGIN`; at half that budget, against ``per_category`` under
    :data:`PREVIOUS_NAMING` (the rule shipped before).

    Examples
    --------
    >>> res = {"active": {"F/F": {"semmap": {"B=4": {"share_mean": 0.6}, "B=8": {"share_mean": 0.7}},
    ...                           "per_category": {"B=8": {"share_mean": 0.5}}}},
    ...        "conditions": {"F/F": {"accuracy_mean": 0.66, "budgets": {"half": "B=4", "once": "B=8"},
    ...                               "previous": {"per_category": {"B=8": {"share_mean": 0.55}}}, "ceiling": 1.0}}}
    >>> {k: round(v, 2) for k, v in targets(res)["F/F"].items()}
    {'share': 0.7, 'over_accuracy': 0.04, 'over_per_category': 0.05, 'half_share': 0.6, 'half_over_previous': 0.05, 'ceiling': 1.0}
    """
    out = {}
    for key, cond in res["conditions"].items():
        active = res["active"][key]
        once, half = cond["budgets"]["once"], cond["budgets"]["half"]
        share = active["semmap"][once]["share_mean"]
        out[key] = {"share": share, "over_accuracy": share - cond["accuracy_mean"],
                    "over_per_category": share - active["per_category"][once]["share_mean"] - TARGET_MARGIN,
                    "half_share": active["semmap"][half]["share_mean"],
                    "half_over_previous": (active["semmap"][half]["share_mean"]
                                           - cond["previous"]["per_category"][once]["share_mean"]),
                    "ceiling": cond["ceiling"]}
    return out

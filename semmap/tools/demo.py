"""``semmap demo``: the whole pipeline on simulated buildings, one after another.

The robot tours N procedurally generated office buildings (:mod:`semmap.sim`),
each several times, as COLD has three runs of each path
(:func:`semmap.sim.default_recordings`). Every run gets a fresh SEMMAP map;
all maps feed one OLARFDSSOM place model, which keeps learning from run to run
and from building to building. Because the simulator knows the walls and the
rooms, every map can be scored: edge validity (edges that cross no wall),
``1 - CE`` and accuracy of the found categories against the true room
categories, the majority baseline (the share of the most common category: what
labelling every place with it would score), and the number of clusters. Every building is scored, over the nodes
of all its runs, with the final model: later buildings must not have made the
earlier ones worse. Then a person names the categories: one labelled place per
room type of the first run (``SemanticMapper.label_place``), and the demo reports
how many nodes of the other runs get the name of their true room type.

Examples
--------
>>> out = run_demo(seed=0, buildings=1, runs=1, out=None, echo=lambda s: None)
>>> [r.name for r in out["results"]], out["results"][0].runs
(['linear-0'], 1)
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import sim
from ..core.mapper import SemanticMapper
from ..core.metrics import SCORE_DEFINITION, SCORE_NAME, accuracy, clustering_error, n_clusters
from ..exceptions import InputError
from ..views.live import feed

__all__ = ["BuildingResult", "run_demo", "ask_and_answer", "HEADERS", "LEGEND"]

#: Columns of the printed table, in order.
HEADERS = ["building", "runs", "samples", "nodes", "edges", "edge validity", SCORE_NAME, "accuracy",
           "majority baseline", "clusters"]

#: What the columns mean, printed under the table.
LEGEND = "\n".join([
    "nodes, edges and scores: over the nodes of all runs of each building, with the final place model "
    "(the figures show the first run alone, so their share of agreeing nodes differs from the accuracy here)",
    "edge validity: share of edges that cross no wall",
    f"{SCORE_DEFINITION}",
    "accuracy: share of nodes whose cluster stands for their true room category (the true category of most "
    "of the cluster's nodes)",
    "majority baseline: the accuracy of calling every node the building's most common category; "
    "accuracy must beat it",
    "clusters: place clusters among the building's nodes",
])


@dataclass
class BuildingResult:
    """Scores of one building, over the map nodes of all its runs.

    Examples
    --------
    >>> r = BuildingResult("linear-0", runs=3, samples=900, nodes=120, edges=130, edge_validity=1.0,
    ...                    ce=0.71, accuracy=0.83, majority_rate=0.4, clusters=9)
    >>> r.row()[:2], r.row()[-1]
    (['linear-0', 3], 9)
    """

    name: str
    runs: int
    samples: int
    nodes: int
    edges: int
    edge_validity: float
    ce: float
    accuracy: float
    majority_rate: float
    clusters: int

    def row(self) -> list:
        return [self.name, self.runs, self.samples, self.nodes, self.edges, f"{self.edge_validity:.3f}",
                f"{self.ce:.3f}", f"{self.accuracy:.3f}", f"{self.majority_rate:.3f}", self.clusters]


def _score(mapper: SemanticMapper, building, recordings) -> tuple[BuildingResult, list]:
    """Score ``building`` over its runs; also returns (true, found) per run."""
    rel = dict(zip(mapper.model_.cluster_ids_.tolist(), mapper.model_.relevances_))
    per_run, bad_edges, n_edges, nodes = [], 0, 0, 0
    for rec in recordings:
        m = mapper.maps_[rec.name]
        true = sim.node_categories(m.centers_, building)
        found = mapper.categories(rec.name)
        per_run.append((true, found))
        bad_edges += int(sim.invalid_edges(m.centers_, m.edges_, building).sum())
        n_edges += m.n_edges
        nodes += m.n_nodes
    true = np.concatenate([t for t, _ in per_run])
    found = np.concatenate([f for _, f in per_run])
    res = BuildingResult(
        name=building.name, runs=len(recordings), samples=sum(len(r) for r in recordings),
        nodes=nodes, edges=n_edges,
        edge_validity=1.0 if n_edges == 0 else 1.0 - bad_edges / n_edges,
        ce=float(clustering_error(true, found, relevances=rel)),
        accuracy=float(accuracy(true, found)),
        majority_rate=float(np.bincount(true).max() / true.size),
        clusters=int(n_clusters(found)),
    )
    return res, per_run


def ask_and_answer(mapper: SemanticMapper, recordings, questions: int | None = None, seed: int = 0) -> dict:
    """Name the buildings as a person would: answer the robot's questions
    (:meth:`SemanticMapper.suggest`, one at a time, each answer before the next
    question) from the simulator's truth, then score every place's name against the
    truth. Beside it, the same number of places chosen at random and named the same
    way, on a copy of the model. ``questions``: how many (default: the number of room
    types the buildings have). Returns ``questions``, ``nodes``, ``named_right``,
    ``unnamed`` and ``random_named_right``.

    Examples
    --------
    The demo calls it after its tours (its result is ``run_demo(...)["naming"]``):

    >>> out = run_demo(seed=0, buildings=1, runs=2, out=None, echo=lambda line: None)
    >>> sorted(out["naming"])
    ['named_right', 'nodes', 'questions', 'random_named_right', 'unnamed']
    >>> n = out["naming"]
    >>> n["questions"], n["nodes"], n["unnamed"]
    (8, 101, 28)
    >>> round(n["named_right"], 2), round(n["random_named_right"], 2)
    (0.5, 0.5)

    On one building of two tours the robot's questions do no better than as many
    random places; on the demo's three buildings of three tours they name 52% of
    the places right against 42% (seed 0).
    """
    import copy

    names = recordings[0].category_names
    truth = {rec.name: sim.node_categories(mapper.maps_[rec.name].centers_, rec.building) for rec in recordings}
    if questions is None:
        questions = len(set(np.concatenate(list(truth.values())).tolist()))
    unnamed_model = copy.deepcopy(mapper)
    asked = 0
    for _ in range(questions):
        question = mapper.suggest(n=1)
        if not question:
            break
        env, node = question[0]["environment"], question[0]["node"]
        mapper.label_place(env, node, names[truth[env][node]])  # what a person standing there would say
        asked += 1
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 24]))
    places = [(env, j) for env, t in truth.items() for j in range(t.size)]
    for k in rng.choice(len(places), size=min(asked, len(places)), replace=False).tolist():
        env, node = places[k]
        unnamed_model.label_place(env, node, names[truth[env][node]])

    def score(model):
        right = unnamed = 0
        for env, t in truth.items():
            called = model.place_names(env)
            right += sum(name == names[c] for name, c in zip(called, t.tolist()))
            unnamed += sum(name is None for name in called)
        return right, unnamed

    right, unnamed = score(mapper)
    random_right, _ = score(unnamed_model)
    nodes = len(places)
    share = (lambda k: k / nodes if nodes else float("nan"))
    return {"questions": asked, "nodes": nodes, "named_right": share(right), "unnamed": unnamed,
            "random_named_right": share(random_right)}


def run_demo(seed: int = 0, buildings: int = 3, out: str | Path | None = "out/demo", config="A",
             figures: bool = True, echo=print, runs: int = 3, outputs=(), rate: float | None = None) -> dict:
    """Run the demo.

    Parameters
    ----------
    seed : int
        Seeds the buildings and the runs (:func:`semmap.sim.default_recordings`).
    buildings : int
        Number of buildings (layouts linear, L, loop, linear, ...).
    out : path or None
        Folder for the saved model (``model.semmap``) and, with ``figures``,
        three PNGs per building (floor plan, topological map, semantic map of
        its first run). Nothing is written when None.
    config : str, mapping or path
        Parameter configuration (docs/method.md, section 6), "A" by default.
    figures : bool
    echo : callable
        Receives the printed lines (the results table first).
    runs : int
        Runs per building, all streamed into the one place model.
    outputs : sequence of semmap.views.live.LiveOutput
        Views that follow the mapping (the web page, Foxglove), updated as
        the samples stream in (:func:`semmap.views.live.feed`); the caller closes them.
    rate : float or None
        Samples per second of the replay (None: as fast as possible), so that
        a person watching ``outputs`` sees the buildings fill in.

    Returns
    -------
    dict
        ``results`` (one :class:`BuildingResult` per building), ``mapper``
        (the trained :class:`~semmap.SemanticMapper`), ``recordings``,
        ``table`` (the printed table), ``naming`` (:func:`ask_and_answer`)
        and ``files`` (what was written).

    Examples
    --------
    >>> out = run_demo(seed=0, buildings=1, runs=1, out=None, echo=lambda line: None)
    >>> result = out["results"][0]
    >>> result.name, result.nodes > 10, 0.0 <= result.ce <= 1.0
    ('linear-0', True, True)
    """
    from ..reporting.tables import table

    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise InputError(f"runs: expected a positive number of runs per building, got {runs!r}")
    recordings = sim.default_recordings(buildings, runs=runs, seed=seed)
    mapper = SemanticMapper(config, object_names=list(recordings[0].object_names))
    for rec in recordings:
        mapper.new_environment(rec.name)
        if outputs or rate:
            feed(mapper, rec.positions, rec.objects, outputs, stamps=rec.times, rate=rate)
        else:
            mapper.observe_many(rec.positions, rec.objects)
    by_building: dict[str, list] = {}
    for rec in recordings:
        by_building.setdefault(rec.building.name, []).append(rec)
    results, scored = [], []
    for recs in by_building.values():
        res, per_run = _score(mapper, recs[0].building, recs)
        results.append(res)
        scored.append((recs[0], *per_run[0]))
    text = table(HEADERS, [r.row() for r in results])
    echo(text)
    echo(LEGEND)
    echo(f"place model: {mapper.model_.n_clusters_} categories after {mapper.n_transitions_} transitions "
         f"in {len(results)} building{'s' if len(results) > 1 else ''}, {runs} run{'s' if runs > 1 else ''} each")
    naming = ask_and_answer(mapper, recordings, seed=seed)
    echo(f"names: the robot asked {naming['questions']} questions (semmap ask), answered from the simulator's "
         f"truth: {naming['named_right']:.0%} of the {naming['nodes']} places are named right "
         f"({naming['unnamed']} without a name); {naming['questions']} places chosen at random instead: "
         f"{naming['random_named_right']:.0%}")
    written = []
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        written.append(mapper.save(out / "model.semmap"))
        if figures:
            from ..reporting import plots as plot
            from ..views.summary import label_notes

            cat_names = recordings[0].category_names
            notes = label_notes(mapper)
            for rec, true, found in scored:
                b = rec.building
                m = mapper.maps_[rec.name]
                stem = b.name.replace("/", "_")
                run = f"run 1 of {runs}" if runs > 1 else "one run"
                figs = {
                    "floor_plan": plot.plot_floor_plan(b, trajectory=rec.positions),
                    "topological_map": plot.plot_topological_map(
                        m.centers_, m.edges_, rec.positions, building=b,
                        title=f"Topological map of {b.name} ({run})"),
                    "semantic_map": plot.plot_semantic_map(
                        m.centers_, m.edges_, found, true=true, labels=mapper.names(), category_names=cat_names,
                        label_notes=notes, trajectory=rec.positions, building=b, title=f"Semantic map of {b.name} ({run})"),
                }
                for kind, fig in figs.items():
                    path = out / f"{stem}_{kind}.png"
                    fig.savefig(path, dpi=110, bbox_inches="tight")
                    written.append(path)
        echo("wrote " + ", ".join(str(p) for p in written))
    return {"results": results, "mapper": mapper, "recordings": recordings, "table": text, "naming": naming,
            "files": written}

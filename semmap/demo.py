"""``semmap demo``: the whole pipeline on simulated buildings, one after another.

The robot tours N procedurally generated office buildings (:mod:`semmap.sim`).
Each building gets a fresh SEMMAP map; all maps feed one OLARFDSSOM place model,
which keeps learning from building to building. Because the simulator knows the
walls and the rooms, every map can be scored: edge validity (edges that cross
no wall), CE and accuracy of the found categories against the true room
categories, and the number of clusters.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import sim
from .mapper import SemanticMapper
from .metrics import accuracy, clustering_error, n_clusters

__all__ = ["BuildingResult", "run_demo"]


@dataclass
class BuildingResult:
    name: str
    samples: int
    nodes: int
    edges: int
    edge_validity: float
    ce: float
    accuracy: float
    majority_rate: float
    clusters: int


def _score(mapper: SemanticMapper, env: str, building) -> tuple[BuildingResult, np.ndarray, np.ndarray]:
    m = mapper.maps_[env]
    centers, edges = m.centers_, m.edges_
    true = sim.node_categories(centers, building)
    found = mapper.categories(env)
    som = mapper.model_
    rel = dict(zip(som.cluster_ids_.tolist(), som.relevances_))
    res = BuildingResult(
        name=env, samples=0, nodes=m.n_nodes, edges=m.n_edges,
        edge_validity=float(sim.edge_validity(centers, edges, building)),
        ce=float(clustering_error(true, found, relevances=rel)),
        accuracy=float(accuracy(true, found)),
        majority_rate=float(np.bincount(true).max() / true.size),
        clusters=int(n_clusters(found)),
    )
    return res, true, found


def run_demo(seed: int = 0, buildings: int = 3, out: str | Path | None = "out/demo", config="A",
             figures: bool = True, echo=print) -> dict:
    """Run the demo; returns the per-building results (and writes figures and
    the saved model under ``out`` unless it is None)."""
    from .report import table

    recordings = [sim.simulate_run(b, seed=(seed, i)) for i, b in enumerate(sim.default_buildings(buildings, seed))]
    mapper = SemanticMapper(config, object_names=list(recordings[0].object_names))
    results = []
    for rec in recordings:
        env = mapper.new_environment(rec.building.name)
        mapper.observe_many(rec.positions, rec.objects)
    # score every building with the final model: later buildings must not have
    # made the earlier ones worse (the model keeps learning without forgetting)
    scored = []
    for rec in recordings:
        res, true, found = _score(mapper, rec.building.name, rec.building)
        res.samples = len(rec)
        results.append(res)
        scored.append((rec, true, found))
    echo(table(["building", "samples", "nodes", "edges", "edge validity", "CE", "accuracy",
                "majority rate", "clusters"],
               [[r.name, r.samples, r.nodes, r.edges, f"{r.edge_validity:.3f}", f"{r.ce:.3f}",
                 f"{r.accuracy:.3f}", f"{r.majority_rate:.3f}", r.clusters] for r in results]))
    echo(f"place model: {mapper.model_.n_clusters_} categories after {mapper.n_transitions_} transitions "
         f"in {len(recordings)} buildings")
    written = []
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        written.append(mapper.save(out / "model.semmap"))
        if figures:
            from . import plot

            cat_names = recordings[0].category_names
            for rec, true, found in scored:
                m = mapper.maps_[rec.building.name]
                stem = rec.building.name.replace("/", "_")
                fig = plot.plot_floor_plan(rec.building, trajectory=rec.positions)
                fig.savefig(out / f"{stem}_floor_plan.png", dpi=110)
                fig = plot.plot_topological_map(m.centers_, m.edges_, rec.positions, building=rec.building,
                                                title=f"Topological map of {rec.building.name}")
                fig.savefig(out / f"{stem}_topological_map.png", dpi=110)
                fig = plot.plot_semantic_map(m.centers_, m.edges_, found, true=true, labels=mapper.labels_,
                                             category_names=cat_names, trajectory=rec.positions,
                                             building=rec.building,
                                             title=f"Semantic map of {rec.building.name}")
                fig.savefig(out / f"{stem}_semantic_map.png", dpi=110)
                written += [out / f"{stem}_{kind}.png" for kind in ("floor_plan", "topological_map", "semantic_map")]
        echo("wrote " + ", ".join(str(p) for p in written))
    return {"results": results, "mapper": mapper, "files": written}

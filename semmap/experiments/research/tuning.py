"""The tuning: a grid of the ``mapcontext`` categorizer on each tuning condition."""
from __future__ import annotations

import itertools
from dataclasses import asdict

import numpy as np

from ...core.categorizers import MapContext
from ...core.config import Config
from ..protocol import TUNING_CONDITIONS, MapCache, condition_key, train_categories
from ..statistics import summarize
from .repetitions import Runner

#: a fixed tuning grid of the ``mapcontext`` categorizer, used by :func:`tune` when no
#: screening gives the grids: path context ``alpha`` x map vote (``self_weight``,
#: ``hops``, ``decay``; ``self_weight`` None: no vote). ``categorizer_experiment``
#: tunes on the grids its screening leaves instead.
GRID = {"alpha": (0.0, 0.25, 0.5, 1.0),
        "vote": ((None, 1, 1.0), (0.5, 1, 1.0), (1.5, 1, 1.0), (0.5, 2, 0.5), (0.5, 2, 0.75), (0.5, 3, 0.5),
                 (0.5, 3, 0.75))}


# ------------------------------------------------------------------------ tuning
def _grid() -> list[MapContext]:
    return [MapContext(alpha=a, self_weight=w, hops=h, decay=d)
            for a, (w, h, d) in itertools.product(GRID["alpha"], GRID["vote"])]


def tune(cache: MapCache, cfg: Config, repetitions: int = 5, seed: int = 0, progress=None,
         grids: dict | None = None, runner: Runner | None = None) -> dict:
    """Every grid point on each tuning condition; per test site the point of its
    own grid with the best mean accuracy among those with no more clusters
    (mean) than the condition's categories (ties: the better 1 - CE, then grid order).

    ``grids``: test site -> its grid (MapContexts, e.g. ``screen()["picked"][site]["grid"]``);
    default: :data:`GRID` for both. The union of the grids is run on both
    tuning conditions, so that the parameters shipped as
    ``CATEGORIZERS["mapcontext"]`` (for environments of neither site) can be
    the point with the best mean accuracy over both. ``runner``: where the
    repetitions run (default: in this process); the grid points of one
    repetition share their place models (one per path context).

    Examples
    --------
    On ``cold-like``, a small simulated stand-in for the COLD-semCTG data (:func:`semmap.sim.cold_like`;
    give your data folder instead), as ``semmap reproduce categorizer`` runs these calls:

    >>> from semmap import get_config
    >>> from semmap.io.cold import load_cold
    >>> cache = MapCache({s.name: s for s in load_cold("cold-like")})
    >>> sorted(tune(cache, get_config("A"), repetitions=1)["chosen"])
    ['Freiburg', 'Saarbrucken']
    """
    if grids is None:
        grids = {site: _grid() for site in TUNING_CONDITIONS}
    grids = {site: [g if isinstance(g, MapContext) else MapContext(**g) for g in grid] for site, grid in grids.items()}
    union = list(dict.fromkeys(g for site in TUNING_CONDITIONS for g in grids[site]))
    runner = runner or Runner(cache, cfg, seed)
    runner.progress = progress if progress is not None else runner.progress
    if runner.progress is not None and getattr(runner.progress, "total", None) is not None:
        runner.progress.total += len(union) * len(TUNING_CONDITIONS)  # the grid is known only now
    rows = {site: [] for site in TUNING_CONDITIONS}
    asked = [(condition, ctx, (), repetitions) for ctx in union for condition in TUNING_CONDITIONS.values()]
    done = iter(runner.runs(asked))
    for i, ctx in enumerate(union):
        for site, condition in TUNING_CONDITIONS.items():
            rows[site].append({"index": i, **asdict(ctx), "in_grid": ctx in grids[site],
                               **summarize(next(done), ("accuracy", "ce", "clusters"))})
    chosen = {}
    keys = ("alpha", "self_weight", "hops", "decay", "zero_weight")
    for site, condition in TUNING_CONDITIONS.items():
        cats = train_categories(cache, condition)
        own = [r for r in rows[site] if r["in_grid"]]
        ok = [r for r in own if r["clusters_mean"] <= cats] or own
        best = max(ok, key=lambda r: (round(r["accuracy_mean"], 12), round(r["ce_mean"], 12), -r["index"]))
        chosen[site] = {**{k: best[k] for k in keys}, "tuned_on": condition_key(TUNING_CONDITIONS[site])}
    # the parameters shipped as CATEGORIZERS["mapcontext"], for environments of
    # neither site: the best mean accuracy over both tuning conditions
    mean_acc = [np.mean([rows[site][i]["accuracy_mean"] for site in TUNING_CONDITIONS]) for i in range(len(union))]
    best = union[int(np.argmax(np.round(mean_acc, 12)))]
    return {"repetitions": repetitions, "grids": {site: [asdict(g) for g in grid] for site, grid in grids.items()},
            "rows": rows, "chosen": chosen, "shipped": asdict(best)}

"""Experiments on COLD-semCTG: the published evaluation and the research beyond it.

* :mod:`~semmap.experiments.protocol` -- conditions, training orders, seeds, the
  node-stream cache and scoring, shared by every experiment;
* :mod:`~semmap.experiments.paper` -- the paper's experiments (topology, comparison,
  all data, over time);
* :mod:`~semmap.experiments.naming` -- the naming experiment: which places to ask a
  person to name, and how the rest get names;
* :mod:`~semmap.experiments.jobs` -- one job runner (local worker processes or a Dask cluster);
* :mod:`~semmap.experiments.search` -- the Latin Hypercube parameter search;
* :mod:`~semmap.experiments.baselines` -- OLARFDSSOM against stock on-line clusterers;
* :mod:`~semmap.experiments.research` -- the research loop of place categorizers;
* :mod:`~semmap.experiments.statistics` -- summaries and tests over repetitions.
"""
from . import naming
from .naming import naming_run
from .paper import (
                    ALL_DATA_CONDITIONS,
                    COMPARISON_PAIRS,
                    PUBLISHED_COMPARISON,
                    SIMILAR_TOLERANCE,
                    BuiltMap,
                    MapCache,
                    all_data,
                    all_data_run,
                    comparison,
                    over_time,
                    score,
                    topology,
                    train_condition,
)

__all__ = [
    "BuiltMap", "MapCache", "score", "train_condition", "all_data_run", "topology", "comparison", "all_data", "over_time",
    "naming_run", "naming", "ALL_DATA_CONDITIONS", "COMPARISON_PAIRS", "PUBLISHED_COMPARISON", "SIMILAR_TOLERANCE",
]

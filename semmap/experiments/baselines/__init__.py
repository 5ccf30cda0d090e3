"""OLARFDSSOM against stock on-line clusterers on the all-data protocol.

``semmap reproduce baselines`` runs the all-data experiment of
:mod:`semmap.experiments.protocol` (the same SEMMAP node streams of configuration A,
the same shuffled orders per condition and repetition, the same scoring) for
OLARFDSSOM and for river's DBSTREAM, DenStream, CluStream and STREAMKMeans and
scikit-learn's MiniBatchKMeans and Birch (:mod:`semmap.experiments.baselines.methods`).

Tuning (``--tune``) gives every method the budget of ``semmap search`` (100
Latin Hypercube samples over its ranges, each scored with 5 repetitions) and
its score, mean 1 - CE (over every dimension for a clusterer without
relevances), through the same job runner (:func:`semmap.experiments.jobs.run_jobs`:
local processes or Dask, resumable). No labels of a reported test sequence
are used: the parameters used on the conditions tested on Freiburg are chosen
by the Saarbrucken/Saarbrucken score (train on the Saarbrucken sequences, score
them), those tested on Saarbrucken by the Freiburg/Freiburg score. OLARFDSSOM
is reported with its published configuration A (found by a search scored on
all six conditions, so with the test labels) and tuned like the baselines.
The chosen parameters ship in ``semmap/experiments/baselines/tuned.json``.

:mod:`.methods` makes each method, :mod:`.tuning` tunes them, :mod:`.evaluation`
runs the protocol for all of them and :mod:`.store` keeps each trained run's
categories for the next command that needs the same run.
"""
from __future__ import annotations

from .evaluation import LABELS, PUBLISHED, TUNED, evaluate, evaluate_job, run_seed, runs, trained_categories
from .methods import BASELINES, METHODS, build, sample_params
from .tuning import BUDGET, QUICK_BUDGET, TUNED_PATH, load_tuned, tune, tuning_sample

__all__ = ["BASELINES", "METHODS", "build", "sample_params", "LABELS", "PUBLISHED", "TUNED", "evaluate", "runs", "trained_categories",
           "TUNED_PATH", "BUDGET", "QUICK_BUDGET", "tuning_sample", "tune", "load_tuned"]

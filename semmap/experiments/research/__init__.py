"""The research loop of place categorizers (``semmap reproduce categorizer``; docs/categorizer.md).

A candidate categorizer is measured exactly like the paper's method in the
all-data protocol of :mod:`semmap.experiments.protocol`: the same SEMMAP node streams of
configuration A, the same 30 seeded training orders per condition, the same
measures (:mod:`semmap.core.metrics`), and the naming experiment: after training,
``k`` places per true category drawn at random from the training environments
are named with their true category, and every test node gets a name (or none);
the share of test nodes named right is reported (a node without a name counts
as wrong). Three ways of naming are compared on the same labels:

* ``paper``: OLARFDSSOM, a cluster named by the majority of the labels whose
  place falls in it (ties: the most recent), a node named by its cluster;
* ``nearest_named``: no clustering, each test node takes the name of the
  nearest labelled place in object space (squared Euclidean distance);
* ``semmap``: the candidate categorizer with the naming rule its screening
  picked (:class:`NamingRule`, :func:`screen`), e.g. the nearest labelled
  place with a label of another category counting farther, distances taken
  between object vectors blended with their map neighbours'.

Every rule is also reported for every categorizer (``cluster_naming_k``,
``nearest_in_cluster_k``: the nearest label of the node's category, else the
nearest; ``unnamed_k``: share left without a name by the cluster rule).

Nothing about a candidate sees a reported test sequence: as for the
baselines, everything used on the conditions tested on Freiburg (which ideas
go on, the naming rule, the parameters) is chosen on Saarbrucken/Saarbrucken
(train on the Saarbrucken sequences and score them), and everything used on
those tested on Saarbrucken on Freiburg/Freiburg
(:data:`~semmap.experiments.protocol.TUNING_CONDITIONS`): first :func:`screen`
(every idea at fixed parameters), then :func:`tune` (the grid the screening left).

The modules, in the order they build on each other: :mod:`.candidates` (what is
studied), :mod:`.naming_rules`, :mod:`.repetitions` (one repetition), :mod:`.screening`,
:mod:`.tuning` and :mod:`.experiment` (the whole comparison).
"""
from __future__ import annotations

from ..protocol import TUNING_CONDITIONS, training_order
from .candidates import (CLUSTER_NAMING, DEFAULT_NAMING, Candidate, NamingRule, as_candidate, categorize, elongation,
                         train_candidate, winning_activation)
from .experiment import ACCURACY_MARGIN, baseline_runs, best_baseline, categorizer_experiment, targets
from .naming_rules import NamingContext, name_places, nearest_label
from .repetitions import NAMING_K, Runner, draw_labels, run_condition, run_many, runs
from .screening import SCREEN_ADDED, SCREEN_ALONE, SCREEN_NAMING, geometry_check, roc_auc, screen, screen_steps
from .tuning import GRID, tune

__all__ = ["TUNING_CONDITIONS", "GRID", "NAMING_K", "Candidate", "NamingRule", "training_order", "draw_labels",
           "run_condition", "run_many", "Runner", "name_places", "elongation", "roc_auc", "screen", "screen_steps", "geometry_check",
           "tune", "categorizer_experiment", "nearest_label"]

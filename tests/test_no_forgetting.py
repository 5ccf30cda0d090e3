"""What "keeps learning in new buildings without forgetting old ones" (README) means, measured.

On the real COLD-semCTG data, one :class:`~semmap.SemanticMapper` learns building A
(the 6 Freiburg sequences), a person names one place of each true category of A's
first sequence, and the mapper goes on learning B (the Saarbrücken sequences of
paths 1 and 2) and C (paths 3 and 4). Over A's map nodes, the mapper *after A alone*
(the model that learns A alone) is compared with the same mapper *after A, B and C*:

* ``accuracy_alone`` / ``accuracy_after``: the accuracy of A's nodes (equation (18));
* ``category_kept``: the share of A's nodes whose category (cluster id) is the same;
* ``pairs_kept``: the share of pairs of A's nodes that are still together, or still
  apart, as they were (the categories as a partition, whatever their ids);
* ``name_kept``: the share of A's named nodes whose name is the same;
* ``accuracy_never``, ``pairs_never``: for reference, a mapper that learned B and C
  only, scored on A's nodes, and its grouping of them against the model of A.

Each repetition shuffles the order of the sequences within each building
(``repetition_rng(0, 7, r)``); docs/fidelity.md ("No forgetting, measured") reports the
mean (std) over 30 repetitions, which the test reads from the page. The repetitions
are deterministic, so the documented means must come out to their printed precision
(half a unit of the third decimal); the claim itself is held with a tolerance from
the repetitions' spread: the mean paired difference ``accuracy_after -
accuracy_alone`` must not be below zero by more than 2 of its standard errors
(its std / sqrt(30)).
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from semmap import SemanticMapper
from semmap.core.metrics import accuracy
from semmap.experiments.protocol import repetition_rng
from semmap.io.cold import sequence_names

FIDELITY = Path(__file__).resolve().parents[1] / "docs" / "fidelity.md"
REPETITIONS = 30
MEASURES = ("accuracy_alone", "accuracy_after", "accuracy_never", "category_kept", "pairs_kept", "pairs_never",
            "name_kept")

BUILDING_A = list(sequence_names("Freiburg"))
BUILDING_B = [n for n in sequence_names("Saarbrucken") if n.split("_")[1] in ("1", "2")]
BUILDING_C = [n for n in sequence_names("Saarbrucken") if n.split("_")[1] in ("3", "4")]


def pairs_kept(a: np.ndarray, b: np.ndarray) -> float:
    """The share of pairs of nodes grouped alike by ``a`` and ``b`` (the Rand index)."""
    upper = np.triu_indices(a.size, 1)
    return float(np.mean((a[:, None] == a[None, :])[upper] == (b[:, None] == b[None, :])[upper]))


def repetition(sequences: dict, r: int) -> dict:
    rng = repetition_rng(0, 7, r)
    a, b, c = ([names[i] for i in rng.permutation(len(names))] for names in (BUILDING_A, BUILDING_B, BUILDING_C))

    def learn(mapper, names):
        for name in names:
            mapper.new_environment(name)
            mapper.observe_many(sequences[name].positions, sequences[name].objects)

    def a_as_seen(mapper):
        found = np.concatenate([mapper.categories(n) for n in a])
        names = [mapper.name_at(n, j) for n in a for j in range(mapper.maps_[n].n_nodes)]
        return found, names

    mapper = SemanticMapper("A")
    learn(mapper, a)
    first = sequences[a[0]]
    for category in np.unique(first.node_categories):  # the person's labels: one place per category
        mapper.label_place(a[0], int(np.flatnonzero(first.node_categories == category)[0]), f"category {category}")
    truth = np.concatenate([sequences[n].node_categories for n in a])
    assert truth.size == sum(mapper.maps_[n].n_nodes for n in a)  # the maps are the published ones
    found_alone, names_alone = a_as_seen(mapper)
    learn(mapper, b + c)
    found_after, names_after = a_as_seen(mapper)
    never = SemanticMapper("A")
    learn(never, b + c)
    found_never = never.model_.predict(np.concatenate([mapper.maps_[n].objects_ for n in a]))
    named = [k for k, name in enumerate(names_alone) if name is not None]
    assert named, "the labels name some of A's nodes"
    return {
        "accuracy_alone": float(accuracy(truth, found_alone)),
        "accuracy_after": float(accuracy(truth, found_after)),
        "accuracy_never": float(accuracy(truth, found_never)),
        "category_kept": float(np.mean(found_alone == found_after)),
        "pairs_kept": pairs_kept(found_alone, found_after),
        "pairs_never": pairs_kept(found_alone, found_never),
        "name_kept": float(np.mean([names_alone[k] == names_after[k] for k in named])),
    }


@pytest.fixture(scope="module")
def runs(cold_sequences):
    sequences = {s.name: s for s in cold_sequences}
    return [repetition(sequences, r) for r in range(REPETITIONS)]


def documented() -> dict:
    text = FIDELITY.read_text(encoding="utf-8")
    section = text[text.index("## No forgetting, measured"):]
    out = {}
    for measure in MEASURES:
        m = re.search(rf"^\| `{measure}` \|[^|\n]*\| (\d\.\d{{3}}) \((\d\.\d{{3}})\) \|$", section, flags=re.M)
        assert m, f"{measure} in the no-forgetting table of docs/fidelity.md"
        out[measure] = (float(m.group(1)), float(m.group(2)))
    return out


def test_the_documented_no_forgetting_numbers_are_what_the_library_computes(runs):
    for measure, (mean, std) in documented().items():
        values = np.array([r[measure] for r in runs])
        assert abs(values.mean() - mean) <= 0.0005, (measure, values.mean(), mean)
        assert abs(values.std(ddof=1) - std) <= 0.0005, (measure, values.std(ddof=1), std)


def test_building_a_is_categorized_as_well_after_b_and_c(runs):
    """The claim: learning B and C costs A's nodes no accuracy (the paired mean
    difference is at most 2 standard errors below zero)."""
    diff = np.array([r["accuracy_after"] - r["accuracy_alone"] for r in runs])
    assert diff.mean() >= -2.0 * diff.std(ddof=1) / math.sqrt(diff.size), diff.mean()


def test_the_model_remembers_how_it_grouped_building_a(runs):
    """Accuracy alone cannot show memory (a model that never saw A scores as well on
    A's nodes, ``accuracy_never``): the memory is in how A's nodes are grouped. More
    pairs of A's nodes stay grouped as the model of A grouped them than a model that
    never saw A groups them so: the mean paired difference is above zero by more
    than 2 of its standard errors."""
    diff = np.array([r["pairs_kept"] - r["pairs_never"] for r in runs])
    assert diff.mean() > 2.0 * diff.std(ddof=1) / math.sqrt(diff.size), diff.mean()

"""The reproduction on the real COLD-semCTG data, pinned to what docs/fidelity.md reports.

The expected numbers are read from docs/fidelity.md itself ("The last run"), so the
page and the suite cannot drift apart: a change of behaviour that moves a reported
number fails here, and so does an edit of the page that the library does not bear out.

Two kinds of check, with their tolerances said where they are used:

* **the documented run** (seed 0, the default): the library must give the printed
  numbers to their printed precision -- within half a unit of the last digit shown
  (0.0005 for a 3-decimal mean, 0.005 for a 2-decimal cluster count, 0.00005 for a
  4-decimal accuracy). Every number is deterministic for a given seed, so this is a
  strict regression check;
* **another seed** (seed 1): the all-data means must lie within the spread that 30
  repetitions allow. Both runs are means of n = 30 independent repetitions with
  standard deviation s (the documented std), so their difference has standard error
  s * sqrt(2 / n); the tolerance is 4 such standard errors (a chance of about 6e-5
  per number for a correct library). This holds the claim that the table is the
  method's, not one seed's.
"""
from __future__ import annotations

import re

import pytest

from documented import FIDELITY, REPETITIONS, documented_all_data, documented_comparison, half_unit, within_spread
from semmap import get_config
from semmap.experiments import paper as ex


@pytest.fixture(scope="module")
def cache(cold_sequences):
    return ex.MapCache({s.name: s for s in cold_sequences})


@pytest.fixture(scope="module")
def all_data_seed0(cache):
    return ex.all_data(cache, get_config("A"), repetitions=REPETITIONS, seed=0)


def test_the_documented_all_data_table_is_what_the_library_computes(all_data_seed0):
    """Table 4 of the reproduction (docs/fidelity.md), seed 0: every mean and std to
    its printed precision, the cluster counts too, the true categories exactly."""
    for key, doc in documented_all_data().items():
        got = all_data_seed0[key]
        assert got["repetitions"] == REPETITIONS and got["categories"] == doc["categories"], key
        for what in ("ce", "accuracy", "clusters"):
            mean, std, decimals = doc[what]
            tol = 0.5 * 10.0 ** -decimals
            assert abs(got[f"{what}_mean"] - mean) <= tol, (key, what, got[f"{what}_mean"], mean)
            assert abs(got[f"{what}_std"] - std) <= tol, (key, what, got[f"{what}_std"], std)


def test_the_all_data_means_hold_for_another_seed(cache):
    """The table is the method's, not seed 0's: with seed 1 every mean (1 - CE,
    accuracy, clusters) lies within Z = 4 standard errors of the difference of two
    30-repetition means, s * sqrt(2 / 30), s the documented std (module docstring)."""
    other = ex.all_data(cache, get_config("A"), repetitions=REPETITIONS, seed=1)
    for key, doc in documented_all_data().items():
        for what in ("ce", "accuracy", "clusters"):
            assert within_spread(other[key][f"{what}_mean"], doc[what], REPETITIONS), (key, what, other[key], doc)


def test_the_documented_comparison_is_what_the_library_computes(cache):
    """Table 3 (configuration B, one deterministic run per pair: no repetitions, so
    the tolerance is the printed precision, half a unit of the 4th decimal), and the
    published accuracies of Constante et al. beside it."""
    res = ex.comparison(cache, get_config("B"))
    for key, doc in documented_comparison().items():
        got = res[key]
        assert abs(got["accuracy"] - float(doc["accuracy"])) <= half_unit(doc["accuracy"]), (key, got["accuracy"])
        assert abs(got["ce"] - float(doc["ce"])) <= half_unit(doc["ce"]), (key, got["ce"])
        assert got["clusters"] == doc["clusters"], key
        for method in ("SPMK", "SPACT", "SPMK+SPACT"):
            assert got["published"][method] == doc[method], (key, method)


def test_the_documented_topology_is_what_the_library_computes(cache):
    """695 nodes, 710 edges, no edge longer than 3 times its map's median, the longest 1.90 m."""
    text = FIDELITY.read_text(encoding="utf-8")
    m = re.search(r"The 18 maps: (\d+) nodes and (\d+) edges; no edge longer than (\d+) times the median\s+"
                  r"edge length of its map \(the longest is (\d+\.\d+) m\)", text)
    assert m, "the topology sentence of docs/fidelity.md"
    res = ex.topology(cache, get_config("A"))
    assert (res["nodes"], res["edges"], res["outlier_edges"]) == (int(m.group(1)), int(m.group(2)), 0)
    assert len(res["per_sequence"]) == 18
    longest = max(v["max_edge_length"] for v in res["per_sequence"].values())
    assert abs(longest - float(m.group(4))) <= half_unit(m.group(4))
    assert all(v["max_edge_length"] <= int(m.group(3)) * v["median_edge_length"] for v in res["per_sequence"].values())


def test_the_documented_over_time_shares_are_what_the_library_computes(cache):
    """Over time (no forgetting), seed 0: the shares of sequences whose 1 - CE and
    accuracy after all 18 are similar (at most SIMILAR_TOLERANCE lower) or better
    than right after their own training, as the page prints them (whole percent:
    1/18 is 5.6 points, so the percentage pins the count of sequences exactly)."""
    text = FIDELITY.read_text(encoding="utf-8")
    m = re.search(r"Over time: (\d+)% of the sequences have a 1 - CE similar \(at most (\d\.\d+) lower\) or better\s+"
                  r"after all 18 sequences than right after their own training, (\d+)% an accuracy similar", text)
    assert m, "the over-time sentence of docs/fidelity.md"
    assert float(m.group(2)) == ex.SIMILAR_TOLERANCE
    res = ex.over_time(cache, get_config("A"), seed=0)
    assert round(100 * res["ce_similar_or_better"]) == int(m.group(1))
    assert round(100 * res["accuracy_similar_or_better"]) == int(m.group(3))

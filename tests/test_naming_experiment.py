"""The naming experiment (semmap.experiments.naming, ``semmap reproduce naming``) on the real
COLD data, and the rules and questions it measures (semmap.core.naming.name_places,
semmap.core.questions.choose_places) on cases worked out by hand; the questions' own
cases are in tests/test_questions.py."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from semmap import SemanticMapper, get_config
from semmap.core.naming import PLACE_NAMING, name_places, vote
from semmap.core.questions import SUGGESTING, choose_places
from semmap.experiments import naming as nx
from semmap.experiments.protocol import (ALL_DATA_CONDITIONS, MapCache, condition_key,
                                         draw_labels, train_categories, train_condition, training_order)
from semmap.io.cold import sequence_names

CFG = get_config("A")
CONDITIONS = [condition_key(c) for c in range(len(ALL_DATA_CONDITIONS))]
#: a fixed tuning (the shipped constants for both sites), so that tests of the experiment need not tune
FIXED = nx.shipped_tuning()


@pytest.fixture(scope="module")
def cache(cold_sequences):
    return MapCache({s.name: s for s in cold_sequences})


@pytest.fixture(scope="module")
def data(cache):
    return nx.NamingData(cache, CFG)


@pytest.fixture(scope="module")
def result(cache):
    return nx.naming(cache, CFG, repetitions=2, seed=3, tuning=FIXED)


# ----------------------------------------------------------------- the experiment
def test_the_result_has_every_condition_chooser_budget_and_rule(result, cache):
    assert set(result["active"]) == set(CONDITIONS) == set(result["wrong"]) == set(result["rules"])
    for ci, key in enumerate(CONDITIONS):
        bs = nx.budgets(train_categories(cache, ci))
        keys = {f"B={n}" for n in bs.values()}
        active = result["active"][key]
        assert set(active) == {"random", "per_category", "semmap"}
        assert set(active["random"]) == set(active["semmap"]) == keys
        assert set(active["per_category"]) == {f"B={bs['once']}"}  # it uses the truth: one place per category
        for chooser, cells in active.items():
            for b, cell in cells.items():
                assert set(cell) == {"share_mean", "share_std"}
                wrong = result["wrong"][key][chooser][b]
                assert set(wrong) == {"wrong_mean", "wrong_std"}
                assert 0 <= cell["share_mean"] <= 1 and 0 <= wrong["wrong_mean"] <= 1
                assert cell["share_mean"] + wrong["wrong_mean"] <= 1 + 1e-12  # no name is neither
                assert result["rules"][key]["semmap"][chooser][b]["share_mean"] == cell["share_mean"]
        assert set(result["rules"][key]) == {"paper", "nearest_named", "semmap"}
        # nearest named names every place: right and wrong add up to 1 in every repetition
        for cells in result["rules"][key]["nearest_named"].values():
            for cell in cells.values():
                assert cell["share_mean"] + cell["wrong_mean"] == pytest.approx(1.0)
        assert set(result["tests"][key][f"B={bs['once']}"]) == {"semmap vs random", "semmap vs per_category"}
        assert set(result["tests"][key][f"B={bs['half']}"]) == {"semmap vs random"}
        cond = result["conditions"][key]
        assert cond["budgets"] == {k: f"B={n}" for k, n in bs.items()}
        assert 0 < cond["ceiling"] <= 1 and 0 < cond["accuracy_mean"] <= 1
        assert set(result["targets"][key]) == {"share", "over_accuracy", "over_per_category", "half_share",
                                               "half_over_previous", "ceiling"}
    # a site's categories are all in Both; the other site lacks some of them
    assert result["conditions"]["Both/Freiburg"]["ceiling"] == 1.0
    assert result["conditions"]["Saarbrucken/Freiburg"]["ceiling"] < 1.0


def test_the_accuracy_is_the_all_data_experiments(result, cache):
    from semmap.experiments.paper import all_data

    assert {k: round(v["accuracy_mean"], 12) for k, v in result["conditions"].items()} == {
        k: round(v["accuracy_mean"], 12) for k, v in all_data(cache, CFG, repetitions=2, seed=3).items() if k != "tests"}


def test_the_results_do_not_depend_on_the_workers_or_the_order(cache, data, cold_dir):
    one = nx.naming(cache, CFG, repetitions=1, seed=4, tuning=FIXED, workers=1)
    two = nx.naming(cache, CFG, repetitions=1, seed=4, tuning=FIXED, workers=2, data_dir=cold_dir)
    assert one == two
    forward = [nx.naming_run(data, 4, r, 4) for r in range(2)]
    backward = [nx.naming_run(data, 4, r, 4) for r in reversed(range(2))][::-1]
    assert forward == backward
    assert nx.naming_run(data, 4, 0, 5) != forward[0]  # another seed, other orders and draws


def test_per_category_is_draw_labels_with_one_place_per_category(data, cache):
    for condition in range(len(ALL_DATA_CONDITIONS)):
        for repetition in (0, 1):
            places = nx.choose(data, "per_category", condition, repetition, 2, train_categories(cache, condition))
            assert places == draw_labels(cache, CFG, condition, repetition, 2, k=1)[0]
            truth = [int(cache.sequences[n].node_categories[j]) for n, j in places]
            assert len(truth) == len(set(truth)) == train_categories(cache, condition)


def test_the_semmap_chooser_never_sees_the_truth(cold_sequences, data):
    """The places semmap asks about do not change when the truth is permuted (while one
    random place per category does): choose_places sees only the maps."""
    rng = np.random.default_rng(0)
    permuted = {s.name: dataclasses.replace(s, node_categories=rng.permutation(s.node_categories))
                for s in cold_sequences}
    other = nx.NamingData(MapCache(permuted), CFG)
    for condition in (0, 1, 4):
        for n in nx.budgets(train_categories(data.cache, condition)).values():
            assert nx.choose(other, "semmap", condition, 0, 0, n) == nx.choose(data, "semmap", condition, 0, 0, n)
            assert nx.choose(other, "random", condition, 0, 0, n) == nx.choose(data, "random", condition, 0, 0, n)
    assert nx.choose(other, "per_category", 1, 0, 0, 8) != nx.choose(data, "per_category", 1, 0, 0, 8)
    # and it is choose_places over the training environments' maps
    names = list(sequence_names("Freiburg"))
    picks = choose_places([data.built(s).node_objects for s in names], [data.built(s).edges for s in names], [], 8)
    assert nx.choose(data, "semmap", 1, 0, 0, 8) == [(names[i], j) for i, j in picks]


@pytest.mark.parametrize("condition", [1, 4])
def test_the_semmap_rule_is_what_the_mapper_calls_the_places(cache, cold_sequences, data, condition):
    """The experiment measures the product: labelling the chosen places through a
    SemanticMapper trained on the same sequences in the same order names every place as
    the experiment's semmap rule does (and the paper's rule is the mapper's cluster names)."""
    seed, repetition = 1, 0
    order = training_order(condition, repetition, seed)
    by_name = {s.name: s for s in cold_sequences}
    sm = SemanticMapper("A")
    for name in order:
        sm.new_environment(name)
        sm.observe_many(by_name[name].positions, by_name[name].objects)
    som = train_condition(cache, CFG, condition, repetition, seed)
    test = list(sequence_names(ALL_DATA_CONDITIONS[condition][1]))
    categories = {n: som.predict(data.built(n).node_objects) for n in test}
    for n in test:
        np.testing.assert_array_equal(sm.categories(n), categories[n])
    places = (nx.choose(data, "semmap", condition, repetition, seed, 9)
              + nx.choose(data, "random", condition, repetition, seed, 4))
    texts = [f"category {cache.sequences[n].node_categories[j]}" for n, j in places]
    for (n, j), text in zip(places, texts):
        sm.label_place(n, j, text)
    names = nx.product_names(data, categories, test, places, texts)
    mapper_names = [name for n in test for name in sm.place_names(n)]
    assert names == mapper_names
    assert nx.name_with("semmap", data, categories, test, places, texts) == mapper_names
    assert len(set(names) - {None}) > 3
    # the paper's rule: each place takes its cluster's name, the vote of the labels in it
    paper = nx.name_with("paper", data, categories, test, places, texts)
    clusters = vote([int(categories[n][j]) for n, j in places], texts)
    assert sm.names() == clusters
    assert paper == [clusters.get(int(c)) for n in test for c in sm.categories(n)]


def test_the_tuning_picks_by_its_criteria_on_the_training_conditions(data):
    tuning = nx.tune(data, repetitions=1, seed=0)
    assert tuning["tuned_on"] == {"Freiburg": "Saarbrucken/Saarbrucken", "Saarbrucken": "Freiburg/Freiburg"}
    rows = tuning["rules"]
    assert len(rows) == math.prod(len(v) for v in nx.NAMING_GRID.values())
    for site, chosen in tuning["chosen"].items():
        ok = [r for r in rows if r["sites"][site]["within_guard"]] or rows
        best = max(r["sites"][site]["right"] for r in ok)
        assert rows[chosen["rule_index"]]["sites"][site]["right"] == best
        assert chosen["naming"] == {k: rows[chosen["rule_index"]][k] for k in ("penalty", "context", "reach")}
        rule = f"rule {chosen['rule_index']}"
        scores = [row["sites"][site][rule]["right"] for row in tuning["choosers"]]
        assert scores[chosen["chooser_index"]] == max(scores)
        assert chosen["suggesting"] == nx.SUGGESTING_CANDIDATES[chosen["chooser_index"]]
    assert tuning["shipped"]["naming"] in [{k: r[k] for k in ("penalty", "context", "reach")} for r in rows]
    assert tuning["shipped"]["suggesting"] in nx.SUGGESTING_CANDIDATES


def test_the_shipped_constants_are_among_what_the_tuning_compares():
    assert PLACE_NAMING["penalty"] in nx.NAMING_GRID["penalty"]
    assert PLACE_NAMING["context"] in nx.NAMING_GRID["context"]
    assert PLACE_NAMING["reach"] in nx.NAMING_GRID["reach"]
    assert SUGGESTING in nx.SUGGESTING_CANDIDATES


def test_budgets_are_half_once_and_twice_the_categories():
    assert nx.budgets(11) == {"half": 6, "once": 11, "twice": 22}
    assert nx.budgets(8) == {"half": 4, "once": 8, "twice": 16}
    assert nx.budgets(9)["half"] == 5


# ---------------------------------------------------------- the rule, by hand
def test_reach_limits_a_name_of_another_category_and_only_that():
    """Squared distances from the label at 0: 0.04, 0.09, 0.25 (places 1-3)."""
    X = np.array([[0.0], [0.2], [0.3], [0.5]])
    label = np.array([[0.0]])
    other = dict(categories=np.array([1, 2, 2, 2]), label_categories=np.array([1]))
    assert name_places(X, label, ["hall"], **other, reach=0.09) == ["hall", "hall", "hall", None]  # 0.09 is in reach
    assert name_places(X, label, ["hall"], **other, reach=0.05) == ["hall", "hall", None, None]
    assert name_places(X, label, ["hall"], **other, reach=math.inf) == ["hall"] * 4
    same = dict(categories=np.array([1, 1, 1, 1]), label_categories=np.array([1]))
    assert name_places(X, label, ["hall"], **same, reach=0.0) == ["hall"] * 4  # its own category: no limit


def test_penalty_and_reach_decide_between_a_nearer_name_and_one_of_the_own_category():
    """Labels "a" at 0 (category 5) and "b" at 1 (category 6); place 1 at 0.45 is of category 6:
    0.2025 from "a", 0.3025 from "b" (squared)."""
    X = np.array([[0.0], [0.45], [0.55], [1.0]])
    labels = np.array([[0.0], [1.0]])
    cats = dict(categories=np.array([5, 6, 5, 6]), label_categories=np.array([5, 6]))
    assert name_places(X, labels, ["a", "b"], **cats, penalty=0.0) == ["a", "a", "b", "b"]  # the nearest
    assert name_places(X, labels, ["a", "b"], **cats, penalty=0.5) == ["a", "b", "a", "b"]  # "a" counts 0.7025
    assert name_places(X, labels, ["a", "b"], **cats, penalty=0.0, reach=0.2) == ["a", "b", "a", "b"]
    assert name_places(X, labels, ["a", "b"], **cats, penalty=0.0, reach=0.21) == ["a", "a", "b", "b"]


def test_context_tells_empty_places_apart_by_their_neighbours():
    """Four places in a row, 0 and 3 see objects, 1 and 2 none: blended with their
    neighbours (context 1), place 1 takes place 0's name and place 2 place 3's."""
    from semmap.core.categorizers import blend_neighbours

    X = np.array([[0.8, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.8]])
    E = np.array([[0, 1], [1, 2], [2, 3]])
    labels = np.array([[0.8, 0.0], [0.0, 0.8]])
    assert name_places(X, labels, ["office", "kitchen"])[1:3] == ["kitchen", "kitchen"]  # a tie: the latest
    B = blend_neighbours(X, E, 1.0)
    assert B[1].tolist() == pytest.approx([0.2, 0.0]) and B[2].tolist() == pytest.approx([0.0, 0.2])
    assert name_places(B, blend_neighbours(X, E, 1.0)[[0, 3]], ["office", "kitchen"]) == [
        "office", "office", "kitchen", "kitchen"]

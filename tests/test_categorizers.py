"""Place categorizers (semmap/core/categorizers.py), the research loop (semmap/experiments/research/) and
`SemanticMapper(categorizer=...)` on the real COLD data."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from semmap import InputError, OLARFDSSOM, SemanticMapper, get_config
from semmap.experiments import paper as ex
from semmap.experiments import research as rs
from semmap.experiments.protocol import train_categories
from semmap.core.categorizers import CATEGORIZERS, MapContext, get_categorizer, neighbour_vote, smooth_path
from semmap.cli import main
from semmap.core.persistence import read_archive, write_archive

CFG = get_config("A")


@pytest.fixture(scope="module")
def cache(cold_sequences):
    return ex.MapCache({s.name: s for s in cold_sequences})


# ------------------------------------------------------------------------ the parts
edge_lists = st.integers(1, 12).flatmap(lambda n: st.tuples(
    st.lists(st.integers(0, 3), min_size=n, max_size=n),
    st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda e: e[0] != e[1]), max_size=20)))


@given(edge_lists, st.floats(0.01, 3.0))
def test_neighbour_vote_keeps_found_ids_and_isolated_nodes(case, self_weight):
    labels, edges = case
    pred = np.array(labels) * 7 + 100
    edges = np.array(edges, dtype=np.int64).reshape(-1, 2)
    voted = neighbour_vote(pred, edges, self_weight)
    assert set(voted.tolist()) <= set(pred.tolist())
    degree = np.bincount(edges.ravel(), minlength=pred.size)
    assert np.array_equal(voted[degree == 0], pred[degree == 0])
    # a node whose own weight beats all its neighbours together keeps its category
    strong = neighbour_vote(pred, edges, float(degree.max(initial=0)) + 1.0)
    assert np.array_equal(strong, pred)


@given(edge_lists, st.integers(1, 4), st.floats(0.1, 1.0))
def test_a_wider_vote_reaches_only_connected_nodes(case, hops, decay):
    labels, edges = case
    pred = np.array(labels)
    edges = np.array(edges, dtype=np.int64).reshape(-1, 2)
    voted = neighbour_vote(pred, edges, 0.5, hops, decay)
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    n = pred.size
    _, comp = connected_components(csr_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n)),
                                   directed=False)
    for j in range(n):  # a node's new category is one found in its own part of the map
        assert voted[j] in set(pred[comp == comp[j]].tolist())
    if hops == 1:
        assert np.array_equal(voted, neighbour_vote(pred, edges, 0.5))


def test_neighbour_vote_takes_the_majority_of_neighbours():
    # node 1 (a doorway) has neighbours 0, 2 (category 5) and 3 (9): 5 gets 2, its own 9
    # gets 0.5 + 1; the leaves (own weight 0.5) take their one neighbour's category
    edges = np.array([[0, 1], [1, 2], [1, 3]])
    assert neighbour_vote(np.array([5, 9, 5, 9]), edges, 0.5).tolist() == [9, 5, 9, 9]
    assert neighbour_vote(np.array([5, 9, 5, 7]), edges, 0.5).tolist() == [9, 5, 9, 9]
    assert neighbour_vote(np.array([5, 9, 5, 7]), edges, 1.5).tolist() == [5, 5, 5, 7]
    # three hops, decay 0.5: node 3 sees node 1 (9, weight 1), nodes 0, 2 (5, 0.5 each) and its own 7 (0.5);
    # 9 and 5 tie, the lowest id wins
    assert neighbour_vote(np.array([5, 9, 5, 7]), edges, 0.5, 3, 0.5).tolist() == [5, 5, 5, 5]
    chain = np.array([[0, 1], [1, 2], [2, 3], [3, 4]])
    assert neighbour_vote(np.array([1, 1, 2, 2, 2]), chain, 0.5, 2, 0.5).tolist() == [1, 1, 2, 2, 2]
    with pytest.raises(InputError, match="self_weight"):
        neighbour_vote(np.array([5, 9]), edges[:1], 0.0)


def test_smooth_path_blends_each_vector_with_the_one_before():
    E = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    assert np.array_equal(smooth_path(E, 0.0), E)
    assert smooth_path(E, 1.0).tolist() == [[1.0, 0.0], [0.5, 0.5], [0.0, 0.5]]
    assert smooth_path(E, 1.0, previous=np.array([1.0, 1.0]))[0].tolist() == [1.0, 0.5]


def test_categorizer_names_and_parameters_are_checked():
    assert get_categorizer("olarfdssom") is None
    assert isinstance(get_categorizer("mapcontext"), MapContext)
    for bad in ("OLARFDSSOM", "", None, 3):
        with pytest.raises(InputError, match="categorizer .*expected one of"):
            get_categorizer(bad)
    with pytest.raises(InputError, match="alpha"):
        MapContext(alpha=-1.0)
    for bad in (float("nan"), 0.0, -1.0):
        with pytest.raises(InputError, match="self_weight"):
            MapContext(self_weight=bad)
    for bad in (0, 1.5, True):
        with pytest.raises(InputError, match="hops"):
            MapContext(hops=bad)
    for bad in (0.0, 1.5):
        with pytest.raises(InputError, match="decay"):
            MapContext(decay=bad)
    with pytest.raises(InputError, match="categorizer 'nope'"):
        SemanticMapper(categorizer="nope").new_environment("lab")


# ------------------------------------------------------------------ the mapper option
def _stream(sm: SemanticMapper, cold, names, split=300):
    """Every sequence a new environment; the first samples one by one, the rest at once."""
    by_name = {s.name: s for s in cold}
    for n in names:
        s = by_name[n]
        sm.new_environment(n)
        for p, o in zip(s.positions[:split], s.objects[:split]):
            sm.observe(p, o)
        sm.observe_many(s.positions[split:], s.objects[split:])
    return sm


def test_default_categorizer_is_the_papers_olarfdssom_bit_for_bit(cache, cold_sequences):
    names = rs.training_order(0, 3, 0)[:5]
    default = _stream(SemanticMapper("A"), cold_sequences, names)
    named = _stream(SemanticMapper("A", categorizer="olarfdssom"), cold_sequences, names)
    som = OLARFDSSOM.from_config(CFG.olarfdssom)
    for n in names:
        som.partial_fit(cache.get(n, CFG.semmap).emitted)
    for sm in (default, named):
        for key, value in som.get_state().items():
            assert np.array_equal(sm.model_.get_state()[key], value), key
        for n in names:
            assert np.array_equal(sm.categories(n), som.predict(cache.get(n, CFG.semmap).node_objects))


def test_shipped_mapcontext_learns_what_olarfdssom_learns_and_votes_over_the_map(cache, cold_sequences, tmp_path):
    names = rs.training_order(0, 2, 0)[:4]
    sm = _stream(SemanticMapper("A", categorizer="mapcontext"), cold_sequences, names)
    plain = _stream(SemanticMapper("A"), cold_sequences, names)
    for key, value in plain.model_.get_state().items():
        assert np.array_equal(sm.model_.get_state()[key], value), key
    ctx = CATEGORIZERS["mapcontext"]
    changed = 0
    for n in names:
        built = cache.get(n, CFG.semmap)
        assert np.array_equal(sm.categories(n), rs.categorize(plain.model_, built, ctx))
        changed += int(np.sum(sm.categories(n) != plain.categories(n)))
    assert changed > 0
    back = SemanticMapper.load(sm.save(tmp_path / "shipped.semmap"))
    assert back.categorizer == "mapcontext" and np.array_equal(back.categories(names[0]), sm.categories(names[0]))


def test_mapcontext_in_the_mapper_equals_the_research_loop(cache, cold_sequences, tmp_path):
    names = rs.training_order(3, 1, 0)[:6]
    ctx = MapContext(alpha=0.5, self_weight=0.5, hops=2, decay=0.5)
    sm = _stream(SemanticMapper("A", categorizer=ctx), cold_sequences, names)
    som = rs.train_candidate(cache, CFG, names, ctx)
    assert np.array_equal(sm.model_.centers_, som.centers_)
    assert np.array_equal(sm.model_.cluster_ids_, som.cluster_ids_)
    for n in names:
        built = cache.get(n, CFG.semmap)
        found = sm.categories(n)
        assert np.array_equal(found, rs.categorize(som, built, ctx))
        assert [sm.category_of(n, j) for j in range(found.size)] == found.tolist()
    # the map vote changes some nodes; the path context changes the model
    plain = _stream(SemanticMapper("A"), cold_sequences, names)
    assert not np.array_equal(plain.model_.centers_, sm.model_.centers_)

    # saved and loaded, it goes on exactly as the original (the path context included)
    path = sm.save(tmp_path / "m.semmap")
    back = SemanticMapper.load(path)
    assert back.categorizer == ctx and "MapContext" in repr(back)
    s = next(x for x in cold_sequences if x.name == names[0])
    for model in (sm, back):
        model.switch_environment(names[-1])
        model.observe_many(s.positions[:400], s.objects[:400])
    for key, value in sm.model_.get_state().items():
        assert np.array_equal(back.model_.get_state()[key], value), key
    assert np.array_equal(sm.categories(names[-1]), back.categories(names[-1]))


def test_model_files_without_a_categorizer_load_as_the_papers(tmp_path, cold_sequences):
    sm = _stream(SemanticMapper("A"), cold_sequences, ["saarbrucken_3_cloudy_1"])
    path = sm.save(tmp_path / "old.semmap")
    meta, arrays = read_archive(path)
    del meta["categorizer"]
    write_archive(path, meta, arrays)
    back = SemanticMapper.load(path)
    assert back.categorizer == "olarfdssom" and back.context_ is None
    assert np.array_equal(back.categories(), sm.categories())


def _vectors_csv(path, seq):
    lines = ["x,y," + ",".join(seq.object_names)]
    lines += [f"{float(x)!r},{float(y)!r}," + ",".join(repr(float(v)) for v in row)
              for (x, y), row in zip(seq.positions, seq.objects)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_map_command_takes_a_categorizer_and_keeps_the_saved_one(cold_sequences, tmp_path, capsys):
    seq = next(s for s in cold_sequences if s.name == "saarbrucken_3_cloudy_1")
    csv = _vectors_csv(tmp_path / "walk.csv", seq)
    out = tmp_path / "out"
    assert main(["map", "--vectors", str(csv), "--categorizer", "mapcontext", "--out", str(out)]) == 0
    sm = SemanticMapper.load(out / "model.semmap")
    assert sm.categorizer == "mapcontext"
    direct = SemanticMapper("A", object_names=list(seq.object_names), categorizer="mapcontext")
    direct.new_environment("walk")
    direct.observe_many(seq.positions, seq.objects)
    assert np.array_equal(sm.categories("walk"), direct.categories("walk"))
    capsys.readouterr()
    before = (out / "model.semmap").read_bytes()
    code = main(["map", "--vectors", str(csv), "--categorizer", "olarfdssom", "--out", str(out),
                 "--environment", "again"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("semmap: error: ") and err.count("\n") == 1
    assert "categorizes with 'mapcontext'" in err
    assert (out / "model.semmap").read_bytes() == before
    try:  # argparse's usage error (exits, or returns 2 where cli.main catches it)
        code = main(["map", "--vectors", str(csv), "--categorizer", "kmeans", "--out", str(out)])
    except SystemExit as exc:
        code = exc.code
    assert code == 2 and "invalid choice: 'kmeans'" in capsys.readouterr().err


# ------------------------------------------------------------------- the research loop
def test_research_run_of_the_paper_equals_the_all_data_protocol(cache):
    for condition, repetition in ((0, 0), (4, 2)):
        ours = rs.run_condition(cache, CFG, condition, repetition, 0, None, ks=(1,))
        theirs = ex.all_data_run(cache, CFG, condition, repetition, 0)
        assert {k: ours[k] for k in ("accuracy", "ce", "ce_all_dims", "clusters")} == theirs


def test_label_draws_are_per_category_of_the_training_environments(cache):
    places, cats = rs.draw_labels(cache, CFG, 5, 3, 0, 2)  # Freiburg/Saarbrucken: trained on Freiburg
    assert all(n.startswith("freiburg") for n, _ in places)
    assert [cache.sequences[n].node_categories[j] for n, j in places] == cats.tolist()
    values, counts = np.unique(cats, return_counts=True)
    assert counts.max() == 2 and values.size == train_categories(cache, 5)
    again = rs.draw_labels(cache, CFG, 5, 3, 0, 2)
    assert again[0] == places and np.array_equal(again[1], cats)


def test_nearest_label_ties_go_to_the_latest_label():
    anchors = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    assert rs.nearest_label(np.array([[0.0, 0.0], [0.9, 0.0]]), anchors).tolist() == [2, 1]


@pytest.fixture
def small_screen(monkeypatch):
    """A few ideas of each screening stage (the whole screening is `semmap reproduce categorizer --screen`),
    where the screening reads them and where these tests do."""
    from semmap.experiments.research import screening

    for module in (rs, screening):
        _small_screen(monkeypatch, module)


def _small_screen(monkeypatch, rs_module):
    rs = rs_module
    monkeypatch.setattr(rs, "SCREEN_ALONE", (rs.SCREEN_ALONE[0], rs.SCREEN_ALONE[8], rs.SCREEN_ALONE[-1]))
    added = [a for a in rs.SCREEN_ADDED if a[2] in (dict(alpha=0.5), dict(zero_weight=0.0), dict(rounds=2))]
    monkeypatch.setattr(rs, "SCREEN_ADDED", tuple(added))
    naming = [n for n in rs.SCREEN_NAMING if n[2] in (rs.CLUSTER_NAMING, rs.DEFAULT_NAMING, rs.NamingRule("nearest"),
                                                      rs.NamingRule("category_penalty", penalty=0.5, context=1.0))]
    monkeypatch.setattr(rs, "SCREEN_NAMING", tuple(naming))


def test_screening_sees_only_the_tuning_conditions_and_decides_per_site(cache, small_screen, monkeypatch):
    seen = []
    run = rs.run_many

    def recording(cache, cfg, condition, repetition, seed, items):
        seen.extend([condition] * len(items))  # one run per idea and repetition
        return run(cache, cfg, condition, repetition, seed, items)

    from semmap.experiments.research import repetitions as research_runs

    monkeypatch.setattr(research_runs, "run_many", recording)
    res = rs.screen(cache, CFG, repetitions=2)
    assert set(seen) == set(rs.TUNING_CONDITIONS.values())
    assert len(seen) == 2 * rs.screen_steps()
    for site, picked in res["picked"].items():
        tuned_on = res["tuned_on"][site]
        assert tuned_on == "/".join(ex.ALL_DATA_CONDITIONS[rs.TUNING_CONDITIONS[site]])
        assert site not in tuned_on  # never decided on the sequences it is tested on
        rows = {r["idea"]: r["sites"][site] for r in res["rows"] if r["stage"] in ("A", "B")}
        cats = train_categories(cache, rs.TUNING_CONDITIONS[site])
        # the picked categorizer: the best accuracy among the rows with no more clusters than categories
        # (all rows when none has so few), out of stage A's best vote and the ideas added to it
        stage = {i: v for i, v in rows.items() if i.startswith("+") or i == picked["vote"]}
        ok = {i: v for i, v in stage.items() if v["clusters_mean"] <= cats} or stage
        assert rows[picked["categorizer"]]["accuracy_mean"] == max(v["accuracy_mean"] for v in ok.values())
        assert "picked" in rows[picked["categorizer"]]["verdict"]
        naming = {r["idea"]: r["sites"][site]["naming_k1_mean"] for r in res["rows"]
                  if r["stage"] == "C" and r["family"] == "picked"}
        assert naming[picked["naming"]] == max(naming.values())
        shares = {r["idea"]: np.mean(list(v["naming_k1_mean"] for v in r["sites"].values()))
                  for r in res["rows"] if r["stage"] == "C" and r["family"] == "picked"}
        assert shares[res["shipped_naming"]["idea"]] == max(shares.values())
        # the grid: the votes better than the paper's method, with the add-ons that beat the best vote
        grid = [MapContext(**g) for g in picked["grid"]]
        paper = rows["the paper's OLARFDSSOM"]["accuracy_mean"]
        votes = {(c.context.self_weight, c.context.hops, c.context.decay): rows[idea]["accuracy_mean"]
                 for family, idea, c in rs.SCREEN_ALONE if family == "vote"}
        better = {v for v, acc in votes.items() if acc > paper}
        assert {(g.self_weight, g.hops, g.decay) for g in grid} == (better or {max(votes, key=votes.get)})
        path_wins = rows["+ path context, alpha 0.5"]["accuracy_mean"] > rows[picked["vote"]]["accuracy_mean"]
        assert any(g.alpha == 0.5 for g in grid) == path_wins
    json.dumps(res)
    from semmap.reporting.research_tables import screening_tables

    text = screening_tables(res)
    assert "Stage A" in text and "Stage C" in text and "Saarbrucken/Saarbrucken (for Freiburg tests)" in text


def test_runs_of_many_ideas_at_once_equal_each_run_alone(cache):
    """One repetition's ideas share their place models and namings (run_many),
    and give what each gives alone."""
    items = [(None, (1,)), (rs.Candidate(MapContext(self_weight=0.5, hops=2, decay=0.5)), ()),
             (rs.Candidate(MapContext(alpha=0.5)), (1, 2)),
             (rs.Candidate(MapContext(), naming=rs.NamingRule("propagation")), (1,)),
             (rs.Candidate(MapContext(), naming=rs.NamingRule("nearest", context=1.0)), (1,))]
    together = rs.run_many(cache, CFG, 4, 1, 0, items)
    assert together == [rs.run_condition(cache, CFG, 4, 1, 0, ctx, ks) for ctx, ks in items]


def test_the_screening_gives_the_same_numbers_in_worker_processes(cache, small_screen, cold_dir):
    """The research loop's jobs are pure functions of their arguments, gathered in
    a fixed order: two local workers give what one process gives."""
    alone = rs.screen(cache, CFG, repetitions=2)
    with rs.Runner(cache, CFG, 0, workers=2, data_dir=cold_dir) as runner:
        workers = rs.screen(cache, CFG, repetitions=2, runner=runner)
    assert json.dumps(workers, sort_keys=True, default=str) == json.dumps(alone, sort_keys=True, default=str)


def test_categorizer_experiment_writes_the_results_form(cache, small_screen):
    res = rs.categorizer_experiment(cache, CFG, repetitions=3, tune_repetitions=1, screen_repetitions=1)
    assert res["name"] == "mapcontext"
    assert list(res["conditions"]) == [f"{a}/{b}" for a, b in ex.ALL_DATA_CONDITIONS]
    for key, v in res["conditions"].items():
        for entry in ("paper", "semmap"):
            assert 0 < v[entry]["accuracy_mean"] <= 1 and 0 <= v[entry]["naming_k1_mean"] <= 1
            assert v[entry]["clusters_mean"] >= 1
        assert set(v) >= {"paper", "best_baseline", "nearest_named", "semmap"}
        assert 0 <= v["nearest_named"]["naming_k1_mean"] <= 1
        assert 0 <= res["tests"][key]["accuracy vs paper"]["mannwhitney_p"] <= 1
        # the conditions of a site use its screening's naming rule and its tuning's point
        site = key.split("/")[1]
        assert v["semmap"]["naming_rule"] == res["screening"]["picked"][site]["naming_rule"]
        assert {k: v["semmap"]["params"][k] for k in v["semmap"]["params"]} == \
            {k: res["tuning"]["chosen"][site][k] for k in v["semmap"]["params"]}
        assert MapContext(**v["semmap"]["params"]) in [MapContext(**g) for g in res["tuning"]["grids"][site]]
    paper = ex.all_data(cache, CFG, repetitions=3)
    for key, v in res["conditions"].items():
        assert v["paper"]["accuracy_mean"] == pytest.approx(paper[key]["accuracy_mean"], abs=1e-12)
    for site, chosen in res["tuning"]["chosen"].items():
        assert chosen["tuned_on"] == "/".join(ex.ALL_DATA_CONDITIONS[rs.TUNING_CONDITIONS[site]])
        assert not chosen["tuned_on"].endswith(site)  # never tuned on the sequences it is tested on
    json.dumps(res)  # fits results.json
    from semmap.reporting.research_tables import report_section

    text = "\n".join(report_section(res))
    assert "## Categorizer" in text and "Both/Freiburg" in text and "nearest-named" in text and "Stage B" in text


def test_naming_rules_span_nearest_named_and_the_category_rule(cache):
    ctx = MapContext(self_weight=0.5, hops=3, decay=0.75)
    for condition, repetition in ((1, 0), (5, 2)):
        plain = rs.run_condition(cache, CFG, condition, repetition, 0, ctx, ks=(1, 2))
        for rule, key in ((rs.NamingRule("category_penalty", penalty=0.0), "nearest"),
                          (rs.NamingRule("category_penalty", penalty=1e9), "nearest_in_cluster"),
                          (rs.NamingRule("nearest"), "nearest"), (rs.CLUSTER_NAMING, "cluster_naming")):
            run = rs.run_condition(cache, CFG, condition, repetition, 0, rs.Candidate(ctx, naming=rule), ks=(1, 2))
            assert run["naming_k1"] == plain[f"{key}_k1"] and run["naming_k2"] == plain[f"{key}_k2"]
        # the paper's method names by its clusters; a candidate by the nearest label of its category
        assert plain["naming_k1"] == plain["nearest_in_cluster_k1"]
        assert rs.run_condition(cache, CFG, condition, repetition, 0, None, ks=(1,))["naming_k1"] == \
            rs.run_condition(cache, CFG, condition, repetition, 0, None, ks=(1,))["cluster_naming_k1"]
        for rule in (rs.NamingRule("propagation", neighbours=4, by_category=True, name_vote=True),
                     rs.NamingRule(context=1.0), rs.NamingRule("map_in_category"), rs.NamingRule(zero="map"),
                     rs.NamingRule(distance="relevance"), rs.NamingRule("cluster_else_center")):
            share = rs.run_condition(cache, CFG, condition, repetition, 0, rs.Candidate(ctx, naming=rule),
                                     ks=(1,))["naming_k1"]
            assert 0 <= share <= 1
    with pytest.raises(InputError, match="naming rule 'guess'"):
        rs.run_condition(cache, CFG, 1, 0, 0, rs.Candidate(ctx, naming=rs.NamingRule("guess")), ks=(1,))


class _Map:
    def __init__(self, objects, edges):
        self.node_objects, self.edges = np.asarray(objects, float), np.asarray(edges, np.int64).reshape(-1, 2)


def _naming_context(maps, test, places, cats, categories):
    ctx = rs.NamingContext.__new__(rs.NamingContext)
    ctx.test, ctx.places, ctx.cats, ctx.categories = test, places, np.asarray(cats), categories
    ctx.built = lambda name: maps[name]
    ctx.X = np.concatenate([maps[n].node_objects for n in test])
    ctx.pred = np.concatenate([categories[n] for n in test])
    ctx.anchors = np.stack([maps[n].node_objects[j] for n, j in places])
    ctx.label_categories = np.array([categories[n][j] for n, j in places])
    ctx.offsets = np.cumsum([0] + [categories[n].shape[0] for n in test])
    return ctx


def test_label_propagation_and_map_context_name_places_that_saw_nothing():
    # a room (objects in 0, 1; nothing seen in 2) and a corridor (3, 4, 5: nothing seen) on one map;
    # the corridor label comes last, so nearest-named gives every object-less place its name
    objects = [[1.0, 0.0], [0.9, 0.1], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    maps = {"m": _Map(objects, [[0, 2], [1, 2], [2, 3], [3, 4], [4, 5]])}
    categories = {"m": np.array([7, 7, 7, 8, 8, 8])}
    ctx = _naming_context(maps, ["m"], [("m", 0), ("m", 5)], [1, 0], categories)
    assert rs.name_places(rs.NamingRule("nearest"), ctx).tolist() == [1, 1, 0, 0, 0, 0]
    # the vectors with their neighbours' context tell the doorway place 2 from the corridor
    assert rs.name_places(rs.NamingRule("nearest", context=1.0), ctx).tolist() == [1, 1, 1, 0, 0, 0]
    assert rs.name_places(rs.NamingRule(), ctx).tolist() == [1, 1, 1, 0, 0, 0]  # by the categories
    assert rs.name_places(rs.NamingRule("propagation", neighbours=1, by_category=True), ctx).tolist() == \
        [1, 1, 1, 0, 0, 0]
    assert rs.name_places(rs.NamingRule("nearest", zero="map"), ctx).tolist()[:2] == [1, 1]


def test_blend_and_elongation_and_auc():
    X = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    from semmap.core.categorizers import blend_neighbours

    assert np.array_equal(blend_neighbours(X, np.zeros((0, 2)), 1.0), X)
    assert blend_neighbours(X, np.array([[0, 1], [1, 2]]), 1.0)[1].tolist() == [0.25, 0.25]
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    ring = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    assert np.allclose(rs.elongation(square, ring), 1.0)
    assert np.allclose(rs.elongation(square[:3] * [1, 0], ring[:2]), 0.0)
    assert rs.elongation(square[:2], ring[:1]).tolist() == [1.0, 1.0]  # too few nodes to tell
    assert rs.roc_auc(np.array([True, False]), np.array([0.0, 1.0])) == 0.0
    assert rs.roc_auc(np.array([True, False, True, False]), np.ones(4)) == 0.5


def test_zero_weight_lets_the_neighbours_decide_places_that_saw_nothing(cache, cold_sequences, tmp_path):
    edges = np.array([[0, 1], [1, 2]])
    # an isolated node with no weight of its own keeps its category
    assert neighbour_vote(np.array([4, 5, 6]), np.zeros((0, 2)), 0.5, own=np.zeros(3)).tolist() == [4, 5, 6]
    assert np.array_equal(neighbour_vote(np.array([4, 5, 4]), edges, 0.5, pair_weights=np.ones((3, 3))),
                          neighbour_vote(np.array([4, 5, 4]), edges, 0.5))
    with pytest.raises(InputError, match="zero_weight"):
        MapContext(zero_weight=-0.1)
    ctx = MapContext(self_weight=1.5, hops=2, decay=0.5, zero_weight=0.0)
    names = rs.training_order(4, 0, 0)[:5]
    sm = _stream(SemanticMapper("A", categorizer=ctx), cold_sequences, names)
    som = rs.train_candidate(cache, CFG, names, ctx)
    changed = 0
    for n in names:
        built = cache.get(n, CFG.semmap)
        assert np.array_equal(sm.categories(n), rs.categorize(som, built, ctx))
        without = rs.categorize(som, built, MapContext(self_weight=1.5, hops=2, decay=0.5))
        changed += int(np.sum(sm.categories(n) != without))
    assert changed > 0
    back = SemanticMapper.load(sm.save(tmp_path / "zero.semmap"))
    assert back.categorizer == ctx and np.array_equal(back.categories(names[0]), sm.categories(names[0]))
    from semmap.core.categorizers import categorizer_to_json

    assert "zero_weight" not in categorizer_to_json(MapContext())["mapcontext"]  # older files' form


def test_research_only_ideas_change_what_they_say(cache):
    base = rs.Candidate(MapContext(self_weight=0.5, hops=3, decay=0.75))
    plain = rs.run_condition(cache, CFG, 4, 0, 0, base, ks=())
    import dataclasses

    # the winning activation is that of the node OLARFDSSOM predicts, equation (9)-(10) of docs/method.md
    som = rs.train_candidate(cache, CFG, rs.training_order(4, 0, 0), None)
    X = cache.get("saarbrucken_1_cloudy_1", CFG.semmap).node_objects
    W, C = som.relevances_, som.centers_
    D = np.sqrt((W[None] * (X[:, None, :] - C[None]) ** 2).sum(-1))
    act = W.sum(1)[None] / (W.sum(1)[None] + D + som.epsilon)
    assert np.array_equal(som.cluster_ids_[act.argmax(1)], som.predict(X))
    assert np.allclose(rs.winning_activation(som, X), act.max(1))
    for change in (dict(scaling="sqrt"), dict(learn_zero=False), dict(smooth=1.0), dict(similarity=True),
                   dict(rounds=2), dict(quiet=0.5)):
        assert rs.run_condition(cache, CFG, 4, 0, 0, dataclasses.replace(base, **change), ks=()) != plain, change
    with pytest.raises(InputError, match="scaling 'log'"):
        rs.run_condition(cache, CFG, 4, 0, 0, dataclasses.replace(base, scaling="log"), ks=())


def test_best_baseline_uses_the_same_orders_and_labels(cache):
    pytest.importorskip("river")
    pytest.importorskip("sklearn")
    from semmap.experiments.baselines.methods import BASELINES, sample_params

    tuned = {"methods": {m: {site: {"params": sample_params(m, 1, seed=0)[0]} for site in ("Freiburg", "Saarbrucken")}
                         for m in BASELINES}}
    summary, runs = rs.best_baseline(cache, CFG, 1, 1, 0, tuned)  # Freiburg/Freiburg, one repetition
    assert summary["method"] in BASELINES and len(runs) == 1
    assert 0 < summary["accuracy_mean"] <= 1 and 0 <= summary["naming_k1_mean"] <= 1
    again = rs.baseline_runs(cache, CFG, summary["method"], tuned["methods"][summary["method"]]["Freiburg"]["params"],
                              1, 1, 0)
    untimed = lambda rows: [{k: v for k, v in r.items() if k != "seconds_per_sample"} for r in rows]
    assert untimed(again) == untimed(runs)  # seeded: same result (but for the CPU time it took)
    assert rs.best_baseline(cache, CFG, 1, 1, 0, None) == (None, None)


def test_place_queries_and_names_follow_the_categorizer(cold_sequences):
    names = ["freiburg_1_cloudy_1", "freiburg_2_cloudy_1"]
    sm = _stream(SemanticMapper("A", categorizer="mapcontext"), cold_sequences, names)
    env = names[-1]
    found = sm.categories(env)
    counts = {c["id"]: c["nodes"] for c in sm.clusters(env)}
    for cid in np.unique(found).tolist():
        assert sm.places(cid, env) == np.flatnonzero(found == cid).tolist()
        assert counts[cid] == int(np.sum(found == cid))
    node = int(np.flatnonzero(found == found[0])[-1])
    sm.label(int(found[0]), "corridor")
    assert sm.name_at(env, node) == "corridor"
    nodes, _ = sm.path(env, node, "corridor")
    assert found[nodes[-1]] == found[0]


def test_place_names_of_the_mapper_follow_the_research_loops_rule(cache, cold_sequences, monkeypatch):
    # The research loop's nearest-labelled-place rule has no reach; the shipped rule's
    # reach is held against the naming experiment in tests/test_naming_experiment.py.
    from semmap.core.naming import PLACE_NAMING

    monkeypatch.setitem(PLACE_NAMING, "reach", math.inf)
    names = rs.training_order(1, 0, 0)[:3]  # Freiburg sequences
    sm = _stream(SemanticMapper("A", categorizer="mapcontext"), cold_sequences, names)
    assert sm.place_names(names[0]) == [None] * cache.get(names[0], CFG.semmap).node_objects.shape[0]
    places, cats = rs.draw_labels(cache, CFG, 1, 0, 0, 1)
    places = [(n, j) for n, j in places if n in names]
    cats = np.array([cache.sequences[n].node_categories[j] for n, j in places])
    for (n, j), c in zip(places, cats):
        sm.label_place(n, j, f"c{c:02d}")  # texts in the order of the categories: the same ties
    ctx = CATEGORIZERS["mapcontext"]
    categories = {n: rs.categorize(sm.model_, cache.get(n, CFG.semmap), ctx) for n in names}
    rule = rs.NamingRule("category_penalty", penalty=PLACE_NAMING["penalty"], context=PLACE_NAMING["context"])
    for env in names:
        naming = rs.NamingContext(cache, CFG, sm.model_, categories, [env], places, cats)
        expected = [f"c{c:02d}" for c in rs.name_places(rule, naming)]
        assert sm.place_names(env) == expected
        assert sm.place_name(env, 3) == expected[3]
    # a labelled place keeps its label (no two of these look alike); more labels change names around them
    for (n, j), c in zip(places, cats):
        assert sm.place_name(n, j) == f"c{c:02d}"
    before = sm.place_names(names[0])
    sm.label_place(names[0], 0, "entrance")
    assert sm.place_names(names[0])[0] == "entrance" and sm.place_names(names[0]) != before
    with pytest.raises(InputError, match="node 9999"):
        sm.place_name(names[0], 9999)

"""SemanticMapper, the SEMMAP -> OLARFDSSOM pipeline (docs/method.md, section 1)."""
from __future__ import annotations

import time
from collections import Counter

import numpy as np
import pytest

from semmap import CONFIGS, InputError, NotFittedError, SemanticMapper, get_config


# ----------------------------------------------------------------------- helpers


def same_bits(a, b) -> bool:
    a = np.asarray(a)
    b = np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def states_equal(s1: dict, s2: dict) -> bool:
    return s1.keys() == s2.keys() and all(same_bits(s1[k], s2[k]) for k in s1)


def snapshot(sm: SemanticMapper) -> dict:
    """Everything a SemanticMapper has learned, as comparable values."""
    return {
        "model": sm.model_.get_state(),
        "maps": [(name, m.get_state()) for name, m in sm.maps_.items()],
        "env": sm.environment_,
        "labels": dict(sm.labels_),
        "n_transitions": sm.n_transitions_,
    }


def snapshots_equal(a: dict, b: dict) -> bool:
    return (states_equal(a["model"], b["model"])
            and [n for n, _ in a["maps"]] == [n for n, _ in b["maps"]]
            and all(states_equal(x, y) for (_, x), (_, y) in zip(a["maps"], b["maps"]))
            and a["env"] == b["env"] and a["labels"] == b["labels"]
            and a["n_transitions"] == b["n_transitions"])


def majority_accuracy(true, pred) -> float:
    """Equation (18) of docs/method.md: each cluster is labelled with its majority category."""
    true, pred = np.asarray(true), np.asarray(pred)
    correct = 0
    for c in np.unique(pred):
        correct += Counter(true[pred == c].tolist()).most_common(1)[0][1]
    return correct / len(true)


def small_stream():
    # three rooms along x: objects (1,0,0) / (0,1,0) / (0,0,1); 2 m between samples
    P = np.array([[2.0 * i, 0.0] for i in range(15)])
    R = np.zeros((15, 3))
    R[:5, 0] = 0.9
    R[5:10, 1] = 0.8
    R[10:, 2] = 0.7
    return P, R


def trained_mapper():
    sm = SemanticMapper("A")
    sm.new_environment("lab")
    P, R = small_stream()
    sm.observe_many(P, R)
    return sm


# ---------------------------------------------------------------- configurations


@pytest.mark.parametrize("name", ["A", "B", "a", "b"])
def test_named_configs(name):
    sm = SemanticMapper(name)
    sm.new_environment("x")
    cfg = CONFIGS[name.upper()]
    assert sm.config_ == cfg
    assert sm.model_.get_params() == {**{"n_max": 10000, "epsilon": 1e-7}, **cfg.olarfdssom}
    m = sm.maps_["x"]
    assert (m.a_t, m.e, m.s_t) == (cfg.semmap["a_t"], cfg.semmap["e"], cfg.semmap["s_t"])
    assert m.s_t == (5 if name.upper() == "A" else 7)


def test_config_from_mapping():
    cfg = {"semmap": {"a_t": 0.6, "e": 0.02, "s_t": 3},
           "olarfdssom": dict(CONFIGS["B"].olarfdssom, a_t=0.95)}
    sm = SemanticMapper(cfg)
    sm.new_environment("x")
    assert sm.model_.a_t == 0.95 and sm.model_.maxcomp == 89
    assert (sm.maps_["x"].a_t, sm.maps_["x"].s_t) == (0.6, 3)
    # flat prefixed keys on top of a base configuration
    sm2 = SemanticMapper({"base": "B", "semmap_s_t": 9, "olarfdssom_lp": 0.05})
    sm2.new_environment()
    assert sm2.config_.semmap["s_t"] == 9 and sm2.config_.olarfdssom["lp"] == 0.05
    assert sm2.config_.olarfdssom["maxcomp"] == 89
    assert get_config(cfg).olarfdssom["a_t"] == 0.95


@pytest.mark.parametrize("config,fragment", [
    ("Z", "unknown configuration"),
    ({"semmap": {"a_t": 0.5, "e": 0.1}}, "s_t"),
    ({"base": "A", "bogus": 1}, "unknown key"),
    ({"base": "A", "olarfdssom": {"a_t": 2.0}}, "a_t"),
    (42, "configuration"),
])
def test_bad_config(config, fragment):
    sm = SemanticMapper(config)
    with pytest.raises(InputError, match=fragment):
        sm.new_environment("x")
    with pytest.raises(InputError, match=fragment):
        sm.observe([0.0, 0.0], [0.5])


# -------------------------------------------------------------------- environments


def test_new_environment_keeps_the_place_model():
    sm = trained_mapper()
    model = sm.model_
    before = model.get_state()
    lab_state = sm.maps_["lab"].get_state()
    assert sm.new_environment("office") == "office"
    assert sm.environment_ == "office" and list(sm.maps_) == ["lab", "office"]
    assert sm.model_ is model and states_equal(before, model.get_state())
    assert sm.maps_["office"].n_nodes == 0
    # categories of the old environment are still there
    assert sm.categories("lab").shape == (sm.maps_["lab"].n_nodes,)
    # the new environment trains the same model further; the old map stays as it was
    P, R = small_stream()
    n0 = sm.n_transitions_
    k = sm.observe_many(P[::-1] + 100.0, R[::-1])
    assert k > 0 and sm.n_transitions_ == n0 + k
    assert sm.model_ is model and not states_equal(before, model.get_state())
    assert states_equal(lab_state, sm.maps_["lab"].get_state())
    assert sm.maps_["office"].n_nodes == sm.maps_["lab"].n_nodes
    # default names and duplicates
    assert sm.new_environment() == "env2"
    with pytest.raises(InputError, match="exists"):
        sm.new_environment("lab")
    with pytest.raises(InputError, match="environment name"):
        sm.new_environment("")
    assert list(sm.maps_) == ["lab", "office", "env2"] and sm.environment_ == "env2"


def test_switch_environment_continues_that_map():
    sm = trained_mapper()
    sm.new_environment("other")
    sm.observe([50.0, 50.0], [0.1, 0.1, 0.1])
    sm.switch_environment("lab")
    lab = sm.maps_["lab"]
    n = lab.n_nodes
    node = sm.observe([28.0, 0.1], [0.0, 0.0, 0.7])  # next to lab's last node
    assert node == lab.current_node_ == n - 1 and lab.n_nodes == n
    with pytest.raises(InputError, match="unknown environment"):
        sm.switch_environment("nowhere")
    assert sm.environment_ == "lab"


def test_observe_without_environment_makes_default():
    sm = SemanticMapper("A")
    assert sm.observe([0.0, 0.0], [0.5, 0.0]) == 0
    assert list(sm.maps_) == ["default"] and sm.environment_ == "default"


# --------------------------------------------------------------- observe == many


def test_observe_equals_observe_many(cold_sequences):
    seqs = cold_sequences[:3]
    one, many = SemanticMapper("A"), SemanticMapper("A")
    for s in seqs:
        one.new_environment(s.name)
        many.new_environment(s.name)
        t0 = one.n_transitions_
        nodes = [one.observe(p, r) for p, r in zip(s.positions, s.objects)]
        k = many.observe_many(s.positions, s.objects)
        assert k == one.n_transitions_ - t0 > 0
        assert nodes[-1] == one.maps_[s.name].current_node_
        assert max(nodes) == one.maps_[s.name].n_nodes - 1 == s.n_nodes - 1
    assert snapshots_equal(snapshot(one), snapshot(many))
    for s in seqs:
        assert same_bits(one.categories(s.name), many.categories(s.name))


def test_observe_many_in_pieces_equals_one_call(cold_sequences):
    s = cold_sequences[0]
    a, b = SemanticMapper("B"), SemanticMapper("B")
    a.observe_many(s.positions, s.objects)
    for part in np.array_split(np.arange(s.n_frames), 7):
        b.observe_many(s.positions[part], s.objects[part])
    assert snapshots_equal(snapshot(a), snapshot(b))


def test_observe_returns_current_node_and_emits_on_transitions():
    sm = SemanticMapper("A")
    sm.new_environment("lab")
    P, R = small_stream()
    nodes = [sm.observe(p, r) for p, r in zip(P, R)]
    # samples 2 m apart, SEMMAP a_t = 0.554 (radius 0.897): every sample is a new node
    assert nodes == list(range(15))
    assert sm.n_transitions_ == 14 and sm.maps_["lab"].n_edges == 14
    assert sm.model_.n_features_in_ == 3


# ------------------------------------------------------------------ categories


def test_categories_and_category_of_agree():
    sm = trained_mapper()
    cats = sm.categories("lab")
    assert cats.dtype == np.int64 and cats.shape == (sm.maps_["lab"].n_nodes,)
    assert [sm.category_of("lab", j) for j in range(len(cats))] == cats.tolist()
    assert [sm.category_of(None, np.int64(j)) for j in range(len(cats))] == cats.tolist()
    assert same_bits(sm.categories(), cats)  # default: the current environment
    assert set(cats.tolist()) <= set(sm.model_.cluster_ids_.tolist())
    # the categories are the model's clustering of the nodes' object vectors
    assert same_bits(cats, sm.model_.predict(sm.maps_["lab"].objects_))
    # three rooms with disjoint objects: the first and last rooms differ
    assert cats[0] != cats[-1]
    before = snapshot(sm)
    sm.categories("lab")
    sm.category_of("lab", 0)
    assert snapshots_equal(before, snapshot(sm))  # querying does not learn


def test_categories_of_an_empty_new_environment():
    sm = trained_mapper()
    sm.new_environment("empty")
    assert sm.categories("empty").shape == (0,)


def test_categories_before_any_transition():
    sm = SemanticMapper("A")
    sm.new_environment("lab")
    with pytest.raises(InputError):
        sm.categories("lab")
    sm.observe([0.0, 0.0], [0.5, 0.0])   # one sample: no transition, nothing learned yet
    with pytest.raises(NotFittedError):
        sm.categories("lab")
    with pytest.raises(NotFittedError):
        sm.category_of("lab", 0)


@pytest.mark.parametrize("call,fragment", [
    (lambda sm: sm.categories("nowhere"), "unknown environment"),
    (lambda sm: sm.category_of("nowhere", 0), "unknown environment"),
    (lambda sm: sm.category_of("lab", -1), "node"),
    (lambda sm: sm.category_of("lab", 15), "node"),
    (lambda sm: sm.category_of("lab", True), "node"),
    (lambda sm: sm.category_of("lab", 1.0), "node"),
    (lambda sm: sm.category_of("lab", "0"), "node"),
    (lambda sm: sm.categories(["lab"]), "unknown environment"),
    (lambda sm: sm.label(10 ** 6, "kitchen"), "cluster"),
    (lambda sm: sm.label(True, "kitchen"), "cluster"),
    (lambda sm: sm.label(int(sm.model_.cluster_ids_[0]), ""), "label"),
    (lambda sm: sm.label(int(sm.model_.cluster_ids_[0]), 5), "label"),
])
def test_unknown_environment_node_cluster(call, fragment):
    sm = trained_mapper()
    before = snapshot(sm)
    with pytest.raises(InputError, match=fragment):
        call(sm)
    assert snapshots_equal(before, snapshot(sm))


def test_label_and_name_of_survive_save_load(tmp_path):
    sm = trained_mapper()
    cats = sm.categories("lab")
    sm.label(int(cats[0]), "  kitchen ")
    sm.label(int(cats[-1]), "office")
    assert sm.name_of(cats[0]) == "kitchen" and sm.name_of(cats[-1]) == "office"
    assert sm.name_of(10 ** 6) is None
    path = sm.save(tmp_path / "m.semmap")
    back = SemanticMapper.load(path)
    assert back.labels_ == {int(cats[0]): "kitchen", int(cats[-1]): "office"}
    assert back.name_of(back.category_of("lab", 0)) == "kitchen"
    assert back.name_of(back.category_of("lab", len(cats) - 1)) == "office"
    assert snapshots_equal(snapshot(sm), snapshot(back))
    # relabelling replaces the name
    back.label(int(cats[0]), "bathroom")
    assert back.name_of(cats[0]) == "bathroom"


# ------------------------------------------------------------------ COLD pipeline


def test_cold_pipeline_config_a(cold_sequences):
    sm = SemanticMapper("A", object_names=cold_sequences[0].object_names)
    for s in cold_sequences:  # canonical order, one environment per sequence
        sm.new_environment(s.name)
        sm.observe_many(s.positions, s.objects)
    assert list(sm.maps_) == [s.name for s in cold_sequences]
    assert [m.n_nodes for m in sm.maps_.values()] == [s.n_nodes for s in cold_sequences]
    assert sum(m.n_edges for m in sm.maps_.values()) == 710
    # one transition per edge traversal: at least one per edge, and each node but the first of a map
    assert sm.n_transitions_ >= 710
    true = np.concatenate([s.node_categories for s in cold_sequences])
    pred = np.concatenate([sm.categories(s.name) for s in cold_sequences])
    assert len(true) == len(pred) == 695
    acc = majority_accuracy(true, pred)
    majority_rate = Counter(true.tolist()).most_common(1)[0][1] / len(true)
    assert acc > majority_rate, (acc, majority_rate)
    # one training order of all 18 sequences: its accuracy on each site's nodes lies within
    # the spread of the documented Both/<site> condition (tests/documented.py, 1 repetition)
    from documented import documented_all_data, within_spread
    doc = documented_all_data()
    for site in ("Freiburg", "Saarbrucken"):
        mine = np.array([s.name.startswith(site.lower()) for s in cold_sequences for _ in range(s.n_nodes)])
        site_acc = majority_accuracy(true[mine], pred[mine])
        assert within_spread(site_acc, doc[f"Both/{site}"]["accuracy"], 1), (site, site_acc)
    assert 2 <= len(set(pred.tolist())) <= sm.model_.n_clusters_
    # cross-check with semmap.core.metrics
    from semmap.core.metrics import accuracy
    assert accuracy(true, pred) == pytest.approx(acc)


# ------------------------------------------------------------------ validation


BAD = [
    ("observe", ([0.0, 0.0], [0.1, 0.2]), "dimension"),
    ("observe", ([0.0, 0.0], [0.1, 0.2, 0.3, 0.4]), "dimension"),
    ("observe", ([0.0, np.nan], [0.1, 0.2, 0.3]), "NaN"),
    ("observe", ([0.0, 0.0], [0.1, np.inf, 0.3]), "inf"),
    ("observe", ([0.0, 0.0], [0.1, 1.2, 0.3]), "outside"),
    ("observe", ([0.0, 0.0, 0.0], [0.1, 0.2, 0.3]), "position"),
    ("observe", ([0.0, 0.0], []), "empty"),
    ("observe", ([0.0, 0.0], ["a", "b", "c"]), "dtype"),
    ("observe_many", ([[0.0, 0.0], [1.0, 1.0]], [[0.1, 0.2, 0.3]]), "positions"),
    ("observe_many", (np.zeros((0, 2)), np.zeros((0, 3))), "no samples"),
    ("observe_many", ([[0.0, 0.0]], [[0.1, 0.2]]), "dimension"),
    ("observe_many", ([[0.0, 0.0], [1.0, 1.0]], [[0.1, 0.2, 0.3], [0.1, -0.2, 0.3]]), "outside"),
    ("observe_many", ([[0.0, 0.0], [np.inf, 1.0]], [[0.1, 0.2, 0.3]] * 2), "inf"),
    ("observe_many", ([0.0, 0.0], [0.1, 0.2, 0.3]), "2-D"),
]


@pytest.mark.parametrize("method,args,fragment", BAD)
def test_rejected_input_leaves_everything_unchanged(method, args, fragment):
    sm = trained_mapper()
    sm.label(int(sm.model_.cluster_ids_[0]), "kitchen")
    before = snapshot(sm)
    with pytest.raises(InputError, match=fragment):
        getattr(sm, method)(*args)
    assert snapshots_equal(before, snapshot(sm))
    ref = trained_mapper()
    ref.label(int(ref.model_.cluster_ids_[0]), "kitchen")
    for x in (sm, ref):
        x.observe([30.0, 0.0], [0.5, 0.5, 0.5])
    assert snapshots_equal(snapshot(ref), snapshot(sm))


@pytest.mark.parametrize("method,args,fragment", [b for b in BAD if b[2] != "dimension"])
def test_rejected_first_input_creates_nothing(method, args, fragment):
    sm = SemanticMapper("A")
    with pytest.raises(InputError, match=fragment):
        getattr(sm, method)(*args)
    assert sm.maps_ == {} and sm.environment_ is None and sm.n_transitions_ == 0
    assert sm.model_.n_features_in_ is None


def test_object_names_fix_the_dimension():
    sm = SemanticMapper("A", object_names=["cup", "bed"])
    with pytest.raises(InputError, match="expected dimension 2, got 3"):
        sm.observe([0.0, 0.0], [0.1, 0.2, 0.3])
    assert sm.maps_ == {}
    sm.observe([0.0, 0.0], [0.1, 0.2])
    with pytest.raises(InputError, match="object_names"):
        SemanticMapper("A", object_names=["cup", "cup"]).new_environment("x")


def test_dimension_fixed_across_environments():
    sm = trained_mapper()
    sm.new_environment("b")
    with pytest.raises(InputError, match="expected dimension 3"):
        sm.observe([0.0, 0.0], [0.1, 0.2])
    assert sm.maps_["b"].n_nodes == 0 and sm.maps_["b"].n_objects is None


@pytest.mark.parametrize("bad", [None, "abc", [1]])
def test_name_of_bad_cluster_id_is_input_error(bad):
    sm = trained_mapper()
    with pytest.raises(InputError, match="cluster"):
        sm.name_of(bad)


def test_categories_from_another_thread_while_observing(cold_sequences):
    import threading

    s = cold_sequences[0]
    P, R = s.positions[:700], s.objects[:700]
    sm = SemanticMapper("A")
    sm.new_environment(s.name)
    sm.observe_many(P[:200], R[:200])
    errors, seen = [], []
    done = threading.Event()
    started = threading.Barrier(3, timeout=30)

    def train():
        try:
            started.wait()
            for p, r in zip(P[200:], R[200:]):
                sm.observe(p, r)
                time.sleep(0)  # let the readers in
        except Exception as exc:  # pragma: no cover
            errors.append(repr(exc))
        finally:
            done.set()

    def ask():
        try:
            started.wait()
            while True:
                finished = done.is_set()
                cats = sm.categories(s.name)
                node = sm.maps_[s.name].n_nodes - 1
                one = sm.category_of(s.name, node)
                seen.append((len(cats), one))
                if finished:
                    break
        except Exception as exc:
            errors.append(repr(exc))

    threads = [threading.Thread(target=train), threading.Thread(target=ask), threading.Thread(target=ask)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not any(t.is_alive() for t in threads)
    assert not errors, errors[:3]
    n_nodes = sm.maps_[s.name].n_nodes
    assert len(seen) >= 2 and all(0 < n <= n_nodes for n, _ in seen)
    assert max(n for n, _ in seen) == n_nodes  # a query after the end sees the whole map
    # the same stream without readers ends in the same state
    ref = SemanticMapper("A")
    ref.new_environment(s.name)
    ref.observe_many(P, R)
    assert snapshots_equal(snapshot(ref), snapshot(sm))


def test_pipeline_equals_semmap_emits_fed_to_olarfdssom(cold_sequences):
    # docs/method.md, section 1: the place model is trained on exactly the vectors SEMMAP emits on
    # transitions, in order, across environments
    from semmap import OLARFDSSOM, TopologicalMap

    cfg = CONFIGS["A"]
    seqs = cold_sequences[:4]
    sm = SemanticMapper("A")
    emitted = []
    for s in seqs:
        sm.new_environment(s.name)
        sm.observe_many(s.positions, s.objects)
        m = TopologicalMap(**cfg.semmap)
        emitted.append(m.learn_many(s.positions, s.objects))
        assert states_equal(m.get_state(), sm.maps_[s.name].get_state())
    X = np.concatenate(emitted)
    assert sm.n_transitions_ == len(X)
    som = OLARFDSSOM.from_config(cfg.olarfdssom).partial_fit(X)
    assert states_equal(som.get_state(), sm.model_.get_state())

"""Names that last (labels anchored at object vectors, the majority vote) and the
place queries over a map's graph (semmap.core.naming, SemanticMapper)."""
from __future__ import annotations

import inspect
import json
import math
import os
import subprocess
import sys
import zipfile
from collections import Counter

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from semmap import InputError, ModelFileError, ModelLockedError, NotFittedError, SemanticMapper
from semmap.exceptions import StaleModelError
from semmap.core.naming import LabelBook, vote
from semmap.core.persistence import holds_lock, model_lock, read_archive, write_archive
from semmap.core.topological_map import TopologicalMap

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# ----------------------------------------------------------------------- helpers
def expected_names(records: list[dict]) -> dict[int, str]:
    """The majority rule written out independently of semmap.core.naming: per cluster, the
    most frequent text of the labels naming it; a tie goes to the most recent label."""
    by_cluster: dict[int, list[dict]] = {}
    for r in sorted(records, key=lambda r: (r["time"], r["index"])):
        if r["cluster"] is not None:
            by_cluster.setdefault(r["cluster"], []).append(r)
    out = {}
    for c, rs in by_cluster.items():
        counts = Counter(r["text"] for r in rs)
        top = max(counts.values())
        out[c] = next(r["text"] for r in reversed(rs) if counts[r["text"]] == top)
    return out


def check_labels(sm: SemanticMapper, given: list[dict]) -> None:
    """Every label given is listed, names a current cluster, and the names obey the majority rule."""
    records = sm.labels()
    assert [r["index"] for r in records] == [g["index"] for g in given]
    assert [r["text"] for r in records] == [g["text"] for g in given]
    ids = set(sm.model_.cluster_ids_.tolist())
    assert all(r["cluster"] in ids for r in records)
    names = sm.names()
    assert names == expected_names(records)
    assert set(names) <= ids
    for r in records:
        assert r["status"] == ("names" if names[r["cluster"]] == r["text"] else "outvoted")
    for c in ids:
        assert sm.name_of(c) == names.get(c)


# ---------------------------------------------------------------- labels on COLD
def test_labels_given_early_survive_learning_removals_and_save_load(cold_sequences, tmp_path):
    """A person names places and categories after the first sequence; 17 more
    sequences of learning remove clusters; every label still names a current one."""
    first, rest = cold_sequences[0], cold_sequences[1:]
    sm = SemanticMapper("A", object_names=list(first.object_names))
    sm.new_environment(first.name)
    sm.observe_many(first.positions, first.objects)
    m = sm.maps_[first.name]
    assert m.n_nodes == first.n_nodes  # so node j is the reference node j with its ground truth
    rng = np.random.default_rng(0)
    given = []
    for node in rng.choice(m.n_nodes, size=12, replace=False).tolist():
        given.append(sm.label_place(first.name, node, f"category {first.node_categories[node]}"))
    for cid in sm.model_.cluster_ids_.tolist():
        given.append(sm.label(cid, f"cluster {cid}"))
    early_ids = set(sm.model_.cluster_ids_.tolist())
    check_labels(sm, given)
    for r in given:  # just given: each names the cluster it was given to
        assert r["cluster"] == r["given_to"]

    for k, seq in enumerate(rest):
        sm.new_environment(seq.name)
        sm.observe_many(seq.positions, seq.objects)
        check_labels(sm, given)
        if k == 5:  # half way: save, load, go on with the loaded model
            sm = SemanticMapper.load(sm.save(tmp_path / "half.semmap"))
            check_labels(sm, given)
    gone = early_ids - set(sm.model_.cluster_ids_.tolist())
    assert gone, "the place model removed none of the early clusters: the test would prove nothing"
    assert any(r["given_to"] in gone for r in sm.labels())
    assert sm.names(), "no cluster carries a name any more"
    back = SemanticMapper.load(sm.save(tmp_path / "end.semmap"))
    assert back.labels() == sm.labels() and back.names() == sm.names()
    check_labels(back, given)
    # the names reach the nodes of every map, also of the environments learned after labelling
    named_nodes = sum(back.name_at(seq.name, j) is not None for seq in rest for j in range(back.maps_[seq.name].n_nodes))
    assert named_nodes > 0
    # a labelled node still carries the name its labels gave its category (or one that outvoted it)
    for r in back.labels():
        if r["kind"] == "place":
            assert back.name_of(r["cluster"]) is not None


def test_the_reported_loss_no_longer_happens(cold_sequences):
    """The issue's report: label(128, 'kitchen'), then a second environment removed
    cluster 128 and every name was gone without a word."""
    a, b = cold_sequences[0], cold_sequences[6]  # Freiburg, then Saarbrucken
    sm = SemanticMapper("A")
    sm.new_environment(a.name)
    sm.observe_many(a.positions, a.objects)
    ids = sm.model_.cluster_ids_.tolist()
    for cid in ids:
        sm.label(cid, f"room {cid}")
    sm.new_environment(b.name)
    sm.observe_many(b.positions, b.objects)
    assert set(ids) - set(sm.model_.cluster_ids_.tolist()), "no early cluster was removed"
    assert len(sm.labels()) == len(ids)
    assert any(sm.name_at(a.name, j) is not None for j in range(sm.maps_[a.name].n_nodes))


# ----------------------------------------------------------------- vote invariants
label_lists = st.lists(st.tuples(st.integers(0, 4), st.sampled_from(["kitchen", "office", "hall", "lab"])),
                       max_size=30)


@given(label_lists)
def test_vote_is_the_majority_with_the_most_recent_breaking_ties(labels):
    clusters = [c for c, _ in labels]
    texts = [t for _, t in labels]
    names = vote(clusters, texts)
    assert set(names) == set(clusters)
    for c, name in names.items():
        mine = [t for cc, t in labels if cc == c]
        counts = Counter(mine)
        assert counts[name] == max(counts.values())
        tied = {t for t in counts if counts[t] == counts[name]}
        assert mine[max(i for i, t in enumerate(mine) if t in tied)] == name


@given(label_lists, st.sampled_from(["kitchen", "office", "hall", "lab"]), st.integers(0, 4))
def test_vote_one_more_label_never_takes_a_name_from_another_cluster(labels, text, cluster):
    clusters, texts = [c for c, _ in labels], [t for _, t in labels]
    before = vote(clusters, texts)
    after = vote(clusters + [cluster], texts + [text])
    assert {c: n for c, n in after.items() if c != cluster} == {c: n for c, n in before.items() if c != cluster}
    # a label that agrees with the name keeps it; the text of a new label on an unnamed cluster names it
    if before.get(cluster) in (None, text):
        assert after[cluster] == text


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.booleans(), st.integers(0, 14), st.sampled_from(["kitchen", "office", "hall"])),
                min_size=1, max_size=12))
def test_labels_of_a_mapper_follow_the_rule(ops):
    sm = small_mapper()
    given = []
    for as_place, j, text in ops:
        if as_place:
            given.append(sm.label_place("lab", j, text))
        else:
            given.append(sm.label(int(sm.model_.cluster_ids_[j % sm.model_.n_clusters_]), text))
    check_labels(sm, given)
    removed = given[len(given) // 2]
    assert sm.unlabel(removed["index"])["text"] == removed["text"]
    check_labels(sm, [g for g in given if g is not removed])


# ---------------------------------------------------------------------- small maps
def small_mapper() -> SemanticMapper:
    """Three rooms along x (objects (1,0,0), (0,1,0), (0,0,1)), 2 m between samples."""
    P = np.array([[2.0 * i, 0.0] for i in range(15)])
    R = np.zeros((15, 3))
    R[:5, 0], R[5:10, 1], R[10:, 2] = 0.9, 0.8, 0.7
    sm = SemanticMapper("A", object_names=["stove", "desk", "bed"])
    sm.new_environment("lab")
    sm.observe_many(P, R)
    return sm


def test_labels_replace_and_outvote():
    sm = small_mapper()
    cid = sm.category_of("lab", 0)
    sm.label(cid, "kitchen")
    assert sm.name_of(cid) == "kitchen" and sm.name_at("lab", 0) == "kitchen"
    sm.label(cid, "bathroom")                          # a tie: the most recent wins
    assert sm.name_of(cid) == "bathroom"
    sm.label_place("lab", 1, "kitchen")                # two against one
    assert sm.name_of(cid) == "kitchen"
    statuses = [(r["text"], r["status"]) for r in sm.labels()]
    assert statuses == [("kitchen", "names"), ("bathroom", "outvoted"), ("kitchen", "names")]
    assert sm.labels()[2]["kind"] == "place" and sm.labels()[2]["environment"] == "lab"
    assert sm.labels()[2]["node"] == 1
    assert sm.unlabel(0)["text"] == "kitchen"
    assert sm.name_of(cid) == "kitchen"                # a tie again: the place label is the most recent
    assert [r["index"] for r in sm.labels()] == [1, 2]  # numbers are never reused
    assert sm.label(cid, "bathroom")["index"] == 3 and sm.name_of(cid) == "bathroom"


def test_clusters_report_names_counts_and_objects():
    sm = small_mapper()
    cats = sm.categories("lab")
    sm.label(int(cats[0]), "kitchen")
    rows = sm.clusters()
    assert [r["id"] for r in rows] == sm.model_.cluster_ids_.tolist()
    assert sum(r["nodes"] for r in rows) == sm.maps_["lab"].n_nodes
    assert {r["id"]: r["nodes"] for r in rows} == {c: int(np.sum(cats == c)) for c in rows_ids(rows)}
    kitchen = next(r for r in rows if r["id"] == int(cats[0]))
    assert kitchen["name"] == "kitchen" and kitchen["objects"][0][0] == "stove"
    values = [v for _, v in kitchen["objects"]]
    assert values == sorted(values, reverse=True)
    assert all(r["name"] is None for r in rows if r["id"] != int(cats[0]))
    sm.new_environment("empty")
    assert all(r["nodes"] == 0 for r in sm.clusters("empty"))


def rows_ids(rows):
    return [r["id"] for r in rows]


def hand_built(centers, edges, objects) -> SemanticMapper:
    """A mapper whose environment "hand" is the given map (its place model learned
    from the small three-room stream)."""
    sm = small_mapper()
    centers = np.asarray(centers, dtype=float)
    objects = np.asarray(objects, dtype=float)
    m = TopologicalMap(**sm.config_.semmap)
    edges = np.array(sorted({(min(a, b), max(a, b)) for a, b in edges if a != b}), dtype=np.int64).reshape(-1, 2)
    m.set_state({"centers": centers, "accumulators": objects, "objects": objects, "edges": edges,
                 "current": np.array([0 if len(centers) else -1]), "n_objects": np.array([3])})
    sm.maps_["hand"] = m
    return sm


#: object vectors of the three rooms as the small stream's map holds them (one per category)
ROOMS = small_mapper().maps_["lab"].objects_[[0, 7, 14]]
assert len(set(small_mapper().model_.predict(ROOMS).tolist())) == 3


@st.composite
def maps(draw):
    k = draw(st.integers(2, 14))
    centers = draw(st.lists(st.tuples(st.integers(-20, 20), st.integers(-20, 20)), min_size=k, max_size=k,
                            unique=True))
    pairs = [(a, b) for a in range(k) for b in range(a + 1, k)]
    edges = draw(st.lists(st.sampled_from(pairs), max_size=3 * k))
    rooms = draw(st.lists(st.integers(0, 2), min_size=k, max_size=k))
    start = draw(st.integers(0, k - 1))
    return np.array(centers, dtype=float) * 1.5, edges, ROOMS[rooms], start


@settings(max_examples=60, deadline=None)
@given(maps(), st.integers(0, 2))
def test_path_and_nearest_equal_networkx_shortest_paths(built, room):
    centers, edges, objects, start = built
    sm = hand_built(centers, edges, objects)
    target = sm.model_.predict_one(ROOMS[room])
    sm.label(target, "kitchen")
    g = nx.Graph()
    g.add_nodes_from(range(len(centers)))
    g.add_weighted_edges_from((a, b, math.hypot(*(centers[a] - centers[b]))) for a, b in edges)
    cats = sm.categories("hand")
    # the places called kitchen (the one naming model), and the category's own places
    kitchens = [j for j, name in enumerate(sm.place_names("hand")) if name == "kitchen"]
    assert sm.places("kitchen", "hand") == kitchens
    assert sm.places(target, "hand") == [j for j in range(len(centers)) if cats[j] == target]
    assert all(sm.name_at("hand", j) == "kitchen" for j in kitchens)
    reachable = {t: nx.shortest_path_length(g, start, t, weight="weight") for t in kitchens
                 if nx.has_path(g, start, t)}
    if not reachable:
        with pytest.raises(InputError, match="kitchen"):
            sm.path("hand", start, "kitchen")
        return
    best = min(reachable.values())
    path, length = sm.path("hand", start, "kitchen")
    assert path[0] == start and path[-1] in kitchens
    assert all(g.has_edge(a, b) for a, b in zip(path, path[1:]))
    assert math.isclose(length, best, rel_tol=1e-12, abs_tol=1e-12)
    assert math.isclose(sum(g[a][b]["weight"] for a, b in zip(path, path[1:])), length, rel_tol=1e-12)
    assert math.isclose(reachable[path[-1]], best, rel_tol=1e-12, abs_tol=1e-12)
    # from a position: the leg to the center of the node the position is in, then the same search
    position = centers[start] + [0.2, -0.1]
    node, total = sm.nearest("hand", position, "kitchen")
    s = sm.maps_["hand"].nearest_node(position)
    assert node in kitchens
    want = math.hypot(*(position - centers[s])) + min(
        nx.shortest_path_length(g, s, t, weight="weight") for t in kitchens if nx.has_path(g, s, t))
    assert math.isclose(total, want, rel_tol=1e-12, abs_tol=1e-12)


def test_query_errors_are_clear_and_change_nothing():
    sm = hand_built([[0, 0], [3, 0], [6, 0], [30, 0]], [(0, 1), (1, 2)], ROOMS[[0, 0, 1, 2]])
    cid = sm.category_of("hand", 3)
    sm.label(cid, "bedroom")
    before = (sm.labels(), sm.model_.get_state()["centers"].tobytes())
    cases = [
        (lambda: sm.path("hand", 0, "garage"), "no place is called 'garage'"),
        (lambda: sm.places("garage", "hand"), "no place is called 'garage'"),
        (lambda: sm.path("hand", 0, 10 ** 6), "not a current cluster"),
        (lambda: sm.path("hand", 0, "bedroom"), "no place called 'bedroom' in environment 'hand' is reachable from node 0: node 3 is"),
        (lambda: sm.path("hand", 9, "bedroom"), "node 9"),
        (lambda: sm.path("nowhere", 0, "bedroom"), "unknown environment"),
        (lambda: sm.nearest("hand", [float("nan"), 0.0], "bedroom"), "position"),
        (lambda: sm.unlabel(7), "no such label"),
        (lambda: sm.unlabel("0"), "integer"),
        (lambda: sm.label_place("hand", 4, "x"), "node 4"),
        (lambda: sm.label_place("hand", 0, "  "), "non-empty"),
        (lambda: sm.label(10 ** 6, "x"), "not a current cluster"),
    ]
    for call, message in cases:
        with pytest.raises(InputError, match=message):
            call()
    assert (sm.labels(), sm.model_.get_state()["centers"].tobytes()) == before
    sm.new_environment("empty")
    with pytest.raises(InputError, match="no nodes"):
        sm.path("empty", 0, "bedroom")
    with pytest.raises(InputError, match="no nodes"):
        sm.nearest("empty", [0.0, 0.0], "bedroom")
    assert sm.places("bedroom", "empty") == []
    fresh = SemanticMapper("A")
    fresh.new_environment("x")
    fresh.observe([0.0, 0.0], [0.5, 0.5])
    with pytest.raises(NotFittedError):
        fresh.label_place("x", 0, "start")


def test_path_on_the_doctest_corridor():
    sm = small_mapper()
    end = sm.category_of("lab", 14)
    sm.label(end, "bedroom")
    path, length = sm.path("lab", 0, "bedroom")
    first = sm.places("bedroom", "lab")[0]
    assert path == list(range(first + 1)) and length == pytest.approx(sm.maps_["lab"].centers_[first, 0] - sm.maps_["lab"].centers_[0, 0])


# ------------------------------------------------------------------- model files
def rewrite_as_old_file(src, dst, labels: dict):
    """The file as semmap wrote it before labels had anchors: ``labels: {id: text}`` only."""
    meta, arrays = read_archive(src)
    for key in ("label_records", "next_label_index", "format", "version", "semmap_version", "checksum"):
        meta.pop(key, None)
    arrays.pop("labels/anchors")
    meta["labels"] = {str(k): v for k, v in labels.items()}
    write_archive(dst, meta, arrays)


def test_old_files_load_as_center_anchored_labels(tmp_path):
    sm = small_mapper()
    ids = sm.model_.cluster_ids_.tolist()
    path = sm.save(tmp_path / "new.semmap")
    rewrite_as_old_file(path, tmp_path / "old.semmap", {ids[0]: "kitchen", ids[-1]: "office", 999: "garage"})
    with pytest.warns(RuntimeWarning, match="999: 'garage'"):
        old = SemanticMapper.load(tmp_path / "old.semmap")
    records = old.labels()
    assert [(r["text"], r["given_to"], r["kind"]) for r in records] == [
        ("kitchen", ids[0], "cluster"), ("office", ids[-1], "cluster"), ("garage", 999, "cluster")]
    assert [r["status"] for r in records] == ["names", "names", "unanchored"]
    assert records[2]["cluster"] is None
    assert old.names() == {ids[0]: "kitchen", ids[-1]: "office"}
    when = os.path.getmtime(tmp_path / "old.semmap")
    assert all(r["time"] == when for r in records)
    # saved again, the labels keep their anchors (and the unanchored one stays listed)
    back = SemanticMapper.load(old.save(tmp_path / "again.semmap"))
    assert back.labels() == records
    back.unlabel(records[2]["index"])
    assert [r["text"] for r in back.labels()] == ["kitchen", "office"]


def test_new_files_keep_the_names_for_older_readers(tmp_path):
    sm = small_mapper()
    cid = sm.category_of("lab", 0)
    sm.label_place("lab", 0, "kitchen")
    path = sm.save(tmp_path / "m.semmap")
    with zipfile.ZipFile(path) as zf:
        meta = json.loads(zf.read("meta.json"))
    assert meta["labels"] == {str(cid): "kitchen"}
    assert meta["label_records"][0]["text"] == "kitchen"


@pytest.mark.parametrize("change", [
    lambda m, a: m.update(label_records="x"),
    lambda m, a: m["label_records"][0].update(kind="garage"),
    lambda m, a: m["label_records"][0].update(index=99),
    lambda m, a: m["label_records"][0].update(text=""),
    lambda m, a: m.update(next_label_index=None),
    lambda m, a: a.update({"labels/anchors": a["labels/anchors"][:, :2]}),
    lambda m, a: a.update({"labels/anchors": np.full_like(a["labels/anchors"], np.nan)}),
])
def test_inconsistent_label_records_are_refused(tmp_path, change):
    sm = small_mapper()
    sm.label_place("lab", 0, "kitchen")
    meta, arrays = read_archive(sm.save(tmp_path / "m.semmap"))
    for key in ("format", "version", "semmap_version", "checksum"):
        meta.pop(key)
    change(meta, arrays)
    write_archive(tmp_path / "bad.semmap", meta, arrays)
    with pytest.raises(ModelFileError, match="inconsistent"):
        SemanticMapper.load(tmp_path / "bad.semmap")


# ----------------------------------------------------------------- one writer
HOLD = """
import sys, time
from semmap.core.persistence import model_lock
with model_lock(sys.argv[1], owner="test holder"):
    print("held", flush=True)
    sys.stdin.readline()
"""


def test_model_lock_names_its_holder_in_this_and_another_process(tmp_path):
    path = tmp_path / "m.semmap"
    with model_lock(path, owner="first"):
        assert holds_lock(path)
        with pytest.raises(ModelLockedError, match=rf"first \(pid {os.getpid()}"):
            with model_lock(path, owner="second"):
                pass
    assert not holds_lock(path)
    assert not (tmp_path / "m.semmap.lock").exists()   # removed once released
    env = dict(os.environ, PYTHONPATH=REPO)
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(path)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True, env=env)
    try:
        assert proc.stdout.readline().strip() == "held"
        sm = small_mapper()
        with pytest.raises(ModelLockedError, match=rf"test holder \(pid {proc.pid}: .*-c"):
            sm.save(path)
        assert not path.exists()
    finally:
        proc.communicate("\n", timeout=60)
    assert proc.returncode == 0
    small_mapper().save(path)  # released when the holder ended
    assert path.exists()


def test_a_lock_file_removed_by_its_last_holder_is_not_trusted(tmp_path):
    """A waiter may open the lock file just before the last holder removes it; locking
    that removed file would let a third process lock a new one beside it. The check
    that guards against it, and that the lock still works after such a swap:"""
    from filelock import FileLock

    from semmap.core.persistence import _still_the_lock_file

    path = tmp_path / "m.semmap.lock"
    stale = FileLock(str(path))
    stale.acquire(timeout=0)
    assert _still_the_lock_file(stale, path)
    path.unlink()
    assert not _still_the_lock_file(stale, path)
    path.write_text("")                              # another file there now
    assert not _still_the_lock_file(stale, path)
    stale.release()
    with model_lock(tmp_path / "m.semmap", owner="after the swap"):
        with pytest.raises(ModelLockedError, match="after the swap"):
            with model_lock(tmp_path / "m.semmap"):
                pass


def test_a_stale_save_is_refused_and_nothing_is_lost(tmp_path):
    path = tmp_path / "m.semmap"
    small_mapper().save(path)
    a = SemanticMapper.load(path)
    b = SemanticMapper.load(path)
    b.label_place("lab", 0, "kitchen")
    b.save(path)                      # b saved after a read the file
    a.label_place("lab", 14, "bedroom")
    with pytest.raises(StaleModelError, match="saved by another process"):
        a.save(path)
    assert [r["text"] for r in SemanticMapper.load(path).labels()] == ["kitchen"]
    assert [r["text"] for r in a.labels()] == ["bedroom"]   # a's work is still there, to save elsewhere
    a.save(tmp_path / "mine.semmap")
    b.label_place("lab", 14, "bedroom")
    b.save(path)                      # b's base is its own last save: allowed
    assert [r["text"] for r in SemanticMapper.load(path).labels()] == ["kitchen", "bedroom"]


def test_autosave_respects_a_newer_save(tmp_path):
    path = tmp_path / "m.semmap"
    sm = small_mapper()
    sm.save(path)
    other = SemanticMapper.load(path)
    other.label_place("lab", 0, "kitchen")
    other.save(path)
    sm.autosave, sm.autosave_every = path, 1
    with pytest.warns(RuntimeWarning, match="auto-save .* saved by another process"):
        sm.observe([40.0, 0.0], [0.0, 0.0, 0.9])
        sm.observe([44.0, 0.0], [0.5, 0.0, 0.0])
    assert isinstance(sm.autosave_error_, StaleModelError)
    assert [r["text"] for r in SemanticMapper.load(path).labels()] == ["kitchen"]


def test_figures_list_the_labels_not_shown_as_names():
    from semmap.reporting import plots as plot
    from semmap.views.summary import label_notes

    sm = small_mapper()
    cid = sm.category_of("lab", 0)
    sm.label(cid, "kitchen")
    sm.label_place("lab", 1, "kitchen")
    sm.label_place("lab", 2, "pantry")
    assert label_notes(sm) == [f"'pantry': outvoted, cluster {cid} is named 'kitchen'"]
    m = sm.maps_["lab"]
    fig = plot.plot_semantic_map(m.centers_, m.edges_, sm.categories("lab"), labels=sm.labels_,
                                 label_notes=label_notes(sm))
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert f"label 'pantry': outvoted, cluster {cid} is named 'kitchen'" in texts
    assert any(t.startswith(f"kitchen (cluster {cid})") for t in texts)


# --------------------------------------------------- the rules on hand-made cases
def test_label_text_length_limit_is_inclusive():
    from semmap.core.naming import MAX_LABEL_LENGTH, label_text

    assert label_text(" " + "x" * MAX_LABEL_LENGTH + " ") == "x" * MAX_LABEL_LENGTH
    with pytest.raises(InputError, match=f"at most {MAX_LABEL_LENGTH} characters, got {MAX_LABEL_LENGTH + 1}"):
        label_text("x" * (MAX_LABEL_LENGTH + 1))


def _record(index=0, text="kitchen", kind="place", environment="lab", node=3, given_to=1, anchored=True,
            when=100.0):
    return {"index": index, "text": text, "time": when, "kind": kind, "environment": environment, "node": node,
            "given_to": given_to, "anchored": anchored}


def _book(records, next_index=None, anchors=None, n_objects=2):
    anchors = np.full((len(records), n_objects or 0), 0.5) if anchors is None else anchors
    next_index = len(records) if next_index is None else next_index
    return LabelBook.from_file("m.semmap", records, next_index, {"labels/anchors": anchors}, n_objects)


def test_label_records_read_back_as_written():
    book = _book([_record(0), _record(1, "office", kind="cluster", environment=None, node=None, given_to=None,
                                      anchored=False)], next_index=5)
    assert book.next_index == 5
    first, second = book.labels
    assert (first.index, first.text, first.kind, first.environment, first.node, first.given_to, first.time) == (
        0, "kitchen", "place", "lab", 3, 1, 100.0)
    assert first.anchor.tolist() == [0.5, 0.5]
    assert (second.index, second.text, second.anchor, second.given_to) == (1, "office", None, None)
    # a model without objects yet holds only unanchored labels, of dimension 0
    alone = _book([_record(anchored=False)], n_objects=None)
    assert alone.labels[0].anchor is None


@pytest.mark.parametrize("records,next_index,why", [
    ([{k: v for k, v in _record().items() if k != "node"}], 1, "record 0 is malformed"),   # a key missing
    ([_record(index=1)], 1, "record 0 is malformed"),                  # index == next_label_index
    ([_record(index=-1)], 1, "record 0 is malformed"),
    ([_record(index=True)], 2, "record 0 is malformed"),               # a bool is not an index
    ([_record(index=0), _record(index=0, text="office")], 2, "record 1 is malformed"),  # an index twice
    ([_record(text=3)], 1, "record 0 is malformed"),
    ([_record(text="  ")], 1, "record 0 is malformed"),
    ([_record(when="noon")], 1, "record 0 is malformed"),
    ([_record(when=math.inf)], 1, "record 0 is malformed"),
    ([_record(environment=None)], 1, "record 0 is malformed"),         # a place label needs its map
    ([_record(kind="cluster")], 1, "record 0 is malformed"),           # a cluster label has none
    ([_record(node="3")], 1, "record 0 is malformed"),
    ([_record(given_to=1.5)], 1, "record 0 is malformed"),
    ([_record(anchored="yes")], 1, "record 0 is malformed"),
])
def test_each_malformed_label_record_is_refused(records, next_index, why):
    with pytest.raises(ModelFileError, match=f"m.semmap: inconsistent content \\(labels: {why}\\)"):
        _book(records, next_index)


@pytest.mark.parametrize("anchors,why", [
    (np.zeros((1, 2, 1)), "anchors missing or of the wrong shape"),
    (np.zeros(2), "anchors missing or of the wrong shape"),
    (np.zeros(1), "anchors missing or of the wrong shape"),          # one row, but not a matrix
    (np.zeros((1, 2), dtype=np.complex128), "anchors missing or of the wrong shape"),
    (np.zeros((2, 2)), "anchors missing or of the wrong shape"),      # two rows for one record
    (np.zeros((1, 2), dtype=np.float32), "anchors missing or of the wrong shape"),
    (np.zeros((1, 3)), "anchors of dimension 3, the model has 2"),   # wider than the model
    (np.zeros((1, 1)), "anchors of dimension 1, the model has 2"),
    (np.array([[0.5, np.nan]]), "record 0: anchor is not finite"),
])
def test_label_anchors_of_the_wrong_shape_are_refused(anchors, why):
    with pytest.raises(ModelFileError, match=f"\\(labels: {why}\\)"):
        _book([_record()], anchors=anchors)


def test_a_clean_file_loads_without_a_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        book = _book([_record(text="  kitchen  "), _record(1, "b" * 60)])
    assert [lab.text for lab in book.labels] == ["kitchen", "b" * 60]


def test_texts_an_older_semmap_wrote_are_repaired_with_a_warning_at_the_callers_line():
    long = "a" * 45  # more than the 40 characters a warning quotes, and within the limit
    too_long = "word " * 30
    records_line = inspect.currentframe().f_lineno + 1
    records = [_record(0, "bad\x1bname"), _record(1, long + "\x00"), _record(2, too_long), _record(3, "x" * 40),
               _record(4, "z" * 40 + "\x7f")]  # 41 characters; DEL sorts after its escape "\\x7f"
    with pytest.warns(RuntimeWarning) as caught:  # called here: the warning names this line
        book = LabelBook.from_file("m.semmap", records, 5, {"labels/anchors": np.full((5, 2), 0.5)}, 2)
    assert [lab.text for lab in book.labels] == [
        "bad\\x1bname", long + "\\x00", ("word " * 12)[:59].rstrip() + "\u2026", "x" * 40, "z" * 40 + "\\x7f"]
    assert len(book.labels[2].text) == 60  # 59 characters and the ellipsis
    assert len(caught) == 1
    message = str(caught[0].message)
    assert message.startswith("semmap: model file m.semmap holds label texts that break the label rule")
    assert "label 0: 'bad\\x1bname' is now 'bad\\\\x1bname'" in message
    assert f"label 1: {(long + chr(0))[:40]!r}... is now" in message
    assert "label 3" not in message  # 40 characters of clean text need no repair
    assert f"label 4: {'z' * 40!r}... is now" in message
    # reported at the line that loaded the file, not inside semmap.core.naming nor further up
    assert (caught[0].filename, caught[0].lineno) == (__file__, records_line + 3)


def test_repair_cuts_at_the_limit_with_an_ellipsis():
    from semmap.core.naming import MAX_LABEL_LENGTH, label_text

    with pytest.warns(RuntimeWarning, match="break the label rule"):
        book = _book([_record(text="x" * 100), _record(1, "x" * 58 + " " + "y" * 10), _record(2, "\x1b" * 2)])
    assert book.labels[0].text == "x" * (MAX_LABEL_LENGTH - 1) + "\u2026"
    assert label_text(book.labels[0].text) == book.labels[0].text  # what is repaired follows the rule
    assert book.labels[1].text == "x" * 58 + "\u2026"  # the space before the cut is dropped
    assert book.labels[2].text == "\\x1b\\x1b"


def test_warning_quotes_exactly_40_characters_without_dots():
    with pytest.warns(RuntimeWarning) as caught:
        _book([_record(text="y" * 39 + "\x07")])
    assert f"label 0: {'y' * 39 + chr(7)!r} is now" in str(caught[0].message)


def test_old_labels_get_consecutive_indices():
    book = LabelBook.from_old_labels({4: "kitchen", 9: "office", 2: "hall"}, small_mapper().model_, when=5.0)
    assert [lab.index for lab in book.labels] == [0, 1, 2]
    assert [lab.text for lab in book.labels] == ["hall", "kitchen", "office"]  # by cluster id
    assert book.next_index == 3


def test_remove_takes_only_the_label_of_that_index():
    book = LabelBook()
    for text in ("a", "b", "c"):
        book.add(text, [0.0], kind="cluster", given_to=0)
    assert book.remove(1).text == "b"
    with pytest.raises(InputError, match=r"label 1: no such label \(labels: \[0, 2\]\)"):
        book.remove(1)
    assert [lab.index for lab in book.labels] == [0, 2]
    with pytest.raises(InputError, match="expected an integer"):
        book.remove(True)


def test_nearest_named_place_penalty_and_ties():
    from semmap.core.naming import nearest_named_place

    D = np.array([[0.4, 0.1, 0.4],
                  [0.3, 0.3, 0.3],
                  [0.0, 0.5, 0.9]])
    same = np.array([1, 2, 3])
    # no penalty: the nearest; on a tie, the latest label (row 1)
    assert nearest_named_place(D, same, np.array([1, 2, 3]), penalty=0.0).tolist() == [1, 2, 0]
    # label 1 is of another category than place 0: 0.1 + 0.5 is farther than 0.4, and among
    # labels 0 and 2 at 0.4 the latest wins; place 1 (category 2) keeps label 1 of its own category
    assert nearest_named_place(D, same, np.array([1, 2, 1]), penalty=0.5).tolist() == [2, 1, 0]
    # place 1 (category 1): 0.3, 0.3 + 0.2, 0.3: the latest of the two; place 2 (category 7):
    # 0.0 + 0.2 of label 0 beats 0.5 of label 1, its own category
    assert nearest_named_place(D, np.array([1, 1, 7]), np.array([1, 7, 1]), penalty=0.2).tolist() == [1, 2, 0]
    # more places than labels
    assert nearest_named_place(np.array([[1.0, 0.0], [0.0, 1.0], [2.0, 2.0]]), np.zeros(3), np.zeros(2),
                               penalty=0.0).tolist() == [1, 0, 1]


def test_name_places_reach_penalty_and_empty_cases():
    from semmap.core.naming import name_places

    X = np.array([[0.0, 0.0], [0.3, 0.0], [0.5, 0.0], [1.0, 0.0]])
    A = np.array([[0.0, 0.0], [1.0, 0.0]])
    texts = ["hall", "kitchen"]
    # squared distances: place 1 is 0.09 from hall, 0.49 from kitchen; place 2 is 0.25 from both
    assert name_places(X, A, texts) == ["hall", "hall", "kitchen", "kitchen"]
    cats, label_cats = np.array([0, 1, 1, 1]), np.array([0, 1])
    # for places of category 5, both named places are of another category: each names
    # places within the reach (hall: 0.09 <= 0.09; kitchen: 0.0) and no farther
    assert name_places(X, A, texts, categories=np.array([0, 5, 5, 5]), label_categories=label_cats,
                       reach=0.09) == ["hall", "hall", None, "kitchen"]
    assert name_places(X, A, texts, categories=np.array([0, 5, 5, 5]), label_categories=label_cats,
                       reach=0.08) == ["hall", None, None, "kitchen"]
    # a penalty counts other categories farther, within the reach: place 1 goes to kitchen (0.49)
    # rather than hall (0.09 + 0.5 = 0.59); place 0 keeps hall, its own category
    assert name_places(X, A, texts, categories=cats, label_categories=label_cats, penalty=0.5) == [
        "hall", "kitchen", "kitchen", "kitchen"]
    assert name_places(X, A, texts, categories=cats, label_categories=label_cats, penalty=0.3) == [
        "hall", "hall", "kitchen", "kitchen"]  # 0.09 + 0.3 = 0.39 < 0.49
    # a place of a third category (at x = 3: 9 from hall, 4 from kitchen), with every named
    # place past the reach, is named by none; with the reach at 4, kitchen names it
    far, far_cats = np.vstack([X, [[3.0, 0.0]]]), np.array([0, 1, 1, 1, 9])
    assert name_places(far, A, texts, categories=far_cats, label_categories=label_cats, reach=0.5) == [
        "hall", "hall", "kitchen", "kitchen", None]
    assert name_places(far, A, texts, categories=far_cats, label_categories=label_cats, reach=4.0) == [
        "hall", "hall", "kitchen", "kitchen", "kitchen"]
    # three labels, ties to the latest
    assert name_places(np.array([[0.5, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0]]),
                       ["a", "b", "c"]) == ["c"]
    assert name_places(X, np.zeros((0, 2)), []) == [None, None, None, None]
    assert name_places(np.zeros((0, 2)), A, texts) == []


def test_room_of_follows_edges_through_its_own_category():
    from semmap.core.naming import room_of

    categories = np.array([5, 5, 6, 5, 5, 5])
    edges = [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [5, 3]]
    assert room_of(4, categories, edges) == [3, 4, 5]
    assert room_of(0, categories, np.array(edges)) == [0, 1]
    assert room_of(2, categories, edges) == [2]
    assert room_of(1, categories, np.zeros((0, 2))) == [1]


def test_characteristic_objects_order_threshold_and_default_names():
    from semmap.core.naming import MIN_VALUE, characteristic_objects

    center = np.array([0.2, 0.9, MIN_VALUE, 0.2, MIN_VALUE / 2, 0.5, 0.3, 0.4])
    assert characteristic_objects(center, None) == [
        ["object 1", 0.9], ["object 5", 0.5], ["object 7", 0.4], ["object 6", 0.3], ["object 0", 0.2]]
    assert characteristic_objects(center, list("abcdefgh"), top=8) == [
        ["b", 0.9], ["f", 0.5], ["h", 0.4], ["g", 0.3], ["a", 0.2], ["d", 0.2], ["c", MIN_VALUE]]


@pytest.mark.parametrize("n_targets,shown", [(1, "node 11 is"), (10, "nodes 11, 12, 13, 14, 15, 16, 17, 18, 19, 20 are"),
                                             (11, "nodes 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, ... are")])
def test_unreachable_targets_are_listed_up_to_ten(n_targets, shown):
    from semmap.core.naming import shortest_to, weighted_graph

    centers = np.column_stack([np.arange(30.0), np.zeros(30)])
    g = weighted_graph(centers, np.array([[0, 1]]))
    with pytest.raises(InputError) as caught:
        shortest_to(g, 0, range(11, 11 + n_targets), "a kitchen")
    assert str(caught.value) == (f"no place a kitchen is reachable from node 0: {shown} in a part of the map "
                                 "that no edge joins to it")


def test_the_shipped_naming_constants_are_what_the_tuning_picked():
    """PLACE_NAMING is the choice of the naming experiment's tuning on its training
    conditions, as `semmap reproduce all` recorded it (tests/data/f5da02e; the chooser's
    SUGGESTING: tests/test_questions.py)."""
    from semmap.core.naming import PLACE_NAMING

    with open(os.path.join(REPO, "tests", "data", "f5da02e", "reproduce_all.json")) as f:
        recorded = json.load(f)
    assert PLACE_NAMING == recorded["naming"]["tuning"]["shipped"]["naming"]


def test_old_labels_with_clean_texts_load_without_a_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        book = LabelBook.from_old_labels({1: "kitchen", 2: "b" * 60}, small_mapper().model_, when=5.0)
    assert [lab.text for lab in book.labels] == ["kitchen", "b" * 60]
    # and with a warning whenever one is repaired, whichever way its escape sorts
    for text, repaired in (("a\x7f", "a\\x7f"), ("a\x1b", "a\\x1b")):
        with pytest.warns(RuntimeWarning, match="a model file of the format before anchored labels"):
            book = LabelBook.from_old_labels({1: text}, small_mapper().model_, when=5.0)
        assert book.labels[0].text == repaired


def test_label_files_of_a_model_without_objects_have_zero_width_anchors():
    assert LabelBook().to_file(None)[1]["labels/anchors"].shape == (0, 0)
    book = _book([_record(anchored=False)], n_objects=None)
    records, arrays = book.to_file(None)
    assert arrays["labels/anchors"].shape == (1, 0)
    assert records[0]["anchored"] is False
    assert LabelBook.from_file("m.semmap", records, 1, arrays, None).labels[0].anchor is None


def test_label_book_header_is_checked():
    for next_index in (True, 2.0, "2"):
        with pytest.raises(ModelFileError, match="label_records must be a list and next_label_index an integer"):
            _book([_record()], next_index=next_index)
    with pytest.raises(ModelFileError, match="label_records must be a list"):
        LabelBook.from_file("m.semmap", "x", 1, {"labels/anchors": np.zeros((1, 2))}, 2)
    with pytest.raises(ModelFileError, match="anchors missing or of the wrong shape"):
        _book([_record(), _record(1)], anchors=np.zeros((1, 2)))  # fewer rows than records


def test_name_places_needs_both_categories_for_the_category_rule():
    from semmap.core.naming import name_places

    X, A = np.array([[0.0, 0.0], [0.9, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0]])
    plain = name_places(X, A, ["hall", "kitchen"])
    assert plain == ["hall", "kitchen"]
    # one of the two given is the plain rule (no reach): even with a reach that would refuse all
    assert name_places(X, A, ["hall", "kitchen"], categories=np.array([3, 3]), reach=0.0) == plain
    assert name_places(X, A, ["hall", "kitchen"], label_categories=np.array([4, 5]), reach=0.0) == plain
    with pytest.raises(TypeError):
        name_places(X, A, ["hall", "kitchen"], np.array([3, 3]))  # the rule's options are keywords only

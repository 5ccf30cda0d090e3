"""Reliability, part 2: bad input everywhere, driven by hypothesis.

Every public entry point that takes data is fed malformed, extreme and
adversarial values: NaN, +-inf, huge and subnormal numbers, values a hair
outside their range, wrong dtypes (strings, objects, complex, bool, float16,
big-endian, non-contiguous views), empty and ragged arrays, scalars, None,
the wrong dimension after the first sample, duplicate and out-of-order
timestamps, corrupt messages. Each call must either

* work correctly -- checked against a twin model fed only the clean float64
  version of every accepted input, and against independent reference
  computations (winner searches, pose interpolation, file parsing) -- or
* raise the documented error, :class:`semmap.InputError` (a ``ValueError``),
  and leave the model exactly as it was (state digests before and after).

Any other exception fails the test (hypothesis then shrinks it to a minimal
example). Every call is counted per target, accepted or rejected; the counts
are printed in the terminal summary and written as JSON to
``<pytest basetemp>/reliability_input_cases.json`` (and to the file named by
``$SEMMAP_RELIABILITY_CASES`` when set).
"""
from __future__ import annotations

import io
import json
import math
import os
import unicodedata
import warnings
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st

from semmap.io.cold import OBJECT_NAMES, DataError, load_sequence
from semmap.exceptions import InputError, NotFittedError
from semmap.core.mapper import SemanticMapper
from semmap.core.place_clustering import OLARFDSSOM
from semmap.io.sources import ObjectVectorSource, PoseTrack, RosbagSource
from semmap.core.topological_map import TopologicalMap
from semmap.core.validation import MAX_ABS_VALUE

# --------------------------------------------------------------------------- case counting

CASES: dict[str, Counter] = defaultdict(Counter)
REPORT_NAME = "reliability_input_cases.json"


def record(target: str, outcome: str) -> None:
    CASES[target][outcome] += 1


class _CaseReport:
    """Terminal-summary plugin, registered by the fixture below."""

    def __init__(self, path: Path):
        self.path = path

    def pytest_terminal_summary(self, terminalreporter):
        if not CASES:
            return
        terminalreporter.write_sep("-", "bad-input cases tried per target (hypothesis)")
        total = Counter()
        for target in sorted(CASES):
            c = CASES[target]
            total.update(c)
            terminalreporter.write_line(
                f"{target:44s} {sum(c.values()):7d} calls: {c['accepted']:6d} accepted, {c['rejected']:6d} rejected")
        terminalreporter.write_line(
            f"{'total':44s} {sum(total.values()):7d} calls: {total['accepted']:6d} accepted, "
            f"{total['rejected']:6d} rejected   ({self.path})")


@pytest.fixture(scope="module", autouse=True)
def _case_counter(request, tmp_path_factory):
    path = tmp_path_factory.getbasetemp() / REPORT_NAME
    manager = request.config.pluginmanager
    if not manager.has_plugin("semmap-reliability-cases"):
        manager.register(_CaseReport(path), "semmap-reliability-cases")
    yield
    report = {target: dict(c, total=sum(c.values())) for target, c in sorted(CASES.items())}
    text = json.dumps(report, indent=1, sort_keys=True)
    path.write_text(text)
    extra = os.environ.get("SEMMAP_RELIABILITY_CASES")
    if extra:
        Path(extra).write_text(text)


_FUZZ = settings(deadline=None, database=None, print_blob=True,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                        HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much])


def fuzz(n: int):
    """Hypothesis settings for one target: n examples (each a sequence of calls)."""
    return settings(_FUZZ, max_examples=n)

# --------------------------------------------------------------------------- adversarial values

NAN, INF = float("nan"), float("inf")
SPECIAL = [NAN, INF, -INF, MAX_ABS_VALUE, -MAX_ABS_VALUE, float(np.nextafter(MAX_ABS_VALUE, INF)),
           -float(np.nextafter(MAX_ABS_VALUE, INF)), 1e300, -1.7e308, 5e-324, -5e-324, -0.0, 0.0, 1.0,
           float(np.nextafter(1.0, 2.0)), 1e-300, 0.5, 1e15, 2.0 ** 53 + 1, 3.5e38, 7e4]
UNIT_SPECIAL = [0.0, -0.0, 1.0, 5e-324, 1e-300, float(np.nextafter(1.0, 0.0)), float(np.nextafter(1.0, 2.0)),
                -5e-324, 1.5, NAN, INF, -INF, 1e100]


def _quiet(fn):
    def run(*args, **kwargs):
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            return fn(*args, **kwargs)
    return run


def _readonly(a):
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


def _strided(a):
    a = np.asarray(a, dtype=np.float64)
    big = np.repeat(a, 2, axis=-1)
    return big[..., ::2]


#: How a list of floats is handed over: (name, converter). Many of them must be rejected.
WRAPPERS = [
    ("list", lambda v: list(v)),
    ("tuple", lambda v: tuple(v)),
    ("float64", lambda v: np.array(v, dtype=np.float64)),
    ("float32", _quiet(lambda v: np.array(v, dtype=np.float32))),
    ("float16", _quiet(lambda v: np.array(v, dtype=np.float16))),
    ("big-endian", lambda v: np.array(v, dtype=">f8")),
    ("strided view", _strided),
    ("read-only", _readonly),
    ("int64", _quiet(lambda v: np.array(np.nan_to_num(np.asarray(v, float)).clip(-2**62, 2**62), dtype=np.int64))),
    ("uint8", _quiet(lambda v: np.array(np.nan_to_num(np.asarray(v, float)).clip(0, 255), dtype=np.uint8))),
    ("bool", lambda v: np.asarray(v, dtype=float) > 0.5),
    ("object", lambda v: np.array(list(v), dtype=object)),
    ("strings", lambda v: [repr(x) for x in v]),
    ("complex", lambda v: np.asarray(v, dtype=float) + 0j),
    ("with None", lambda v: list(v)[:-1] + [None] if len(v) else [None]),
    ("scalar", lambda v: float(v[0]) if len(v) else 0.0),
    ("nested", lambda v: [list(v)]),
    ("ragged", lambda v: [list(v), [1.0]]),
    ("None", lambda v: None),
    ("dict", lambda v: {"x": list(v)}),
    ("datetime", lambda v: np.array(["2024-01-01"] * max(len(v), 1), dtype="datetime64[D]")),
]
CLEAN = ["list", "tuple", "float64", "float32", "big-endian", "strided view", "read-only", "int64"]


@st.composite
def vectors(draw, dim=None, unit=False, scale=50.0):
    """A vector-like input: mostly well formed, often not."""
    n = dim if dim is not None and draw(st.integers(0, 9)) else draw(st.integers(0, 5))
    if unit:
        good = st.floats(0.0, 1.0)
        bad = st.sampled_from(UNIT_SPECIAL)
    else:
        good = st.floats(-scale, scale)
        bad = st.sampled_from(SPECIAL) | st.floats(allow_nan=True, allow_infinity=True)
    elements = good if draw(st.integers(0, 3)) else st.one_of(good, bad)
    values = draw(st.lists(elements, min_size=n, max_size=n))
    name, wrap = draw(st.sampled_from(WRAPPERS[:8]) if draw(st.integers(0, 2)) else st.sampled_from(WRAPPERS))
    note(f"vector via {name}: {values!r}")
    return wrap(values)


MATRIX_WRAPPERS = [
    ("float64", lambda X: X),
    ("list of lists", lambda X: X.tolist()),
    ("fortran", np.asfortranarray),
    ("float32", _quiet(lambda X: X.astype(np.float32))),
    ("big-endian", lambda X: X.astype(">f8")),
    ("transposed copy view", lambda X: np.ascontiguousarray(X.T).T),
    ("strided", _strided),
    ("read-only", _readonly),
    ("object", lambda X: X.astype(object)),
    ("strings", lambda X: X.astype(str)),
    ("complex", lambda X: X + 0j),
    ("bool", lambda X: X > 0.5),
    ("1-D", lambda X: X.ravel()),
    ("3-D", lambda X: X[None]),
    ("ragged", lambda X: [list(r) for r in X] + [[0.0]]),
    ("None", lambda X: None),
]


@st.composite
def matrices(draw, dim=None, unit=False, walk=False, max_rows=120, rows=None):
    """A matrix-like input built from a drawn seed (cheap for large sizes), with
    a few adversarial entries and a drawn container/dtype. ``rows``: the row
    count to use most of the time (so that paired inputs match)."""
    if rows is not None and draw(st.integers(0, 9)):
        n = rows
    else:
        n = draw(st.integers(0, max_rows) if draw(st.integers(0, 9)) else st.sampled_from([0, 1, 2]))
    d = dim if dim is not None and draw(st.integers(0, 9)) else draw(st.integers(0, 5))
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    if unit:
        X = rng.random((n, d)) * (rng.random((n, d)) < draw(st.sampled_from([0.05, 0.3, 1.0])))
    elif walk:
        step = draw(st.sampled_from([0.01, 0.3, 1.0, 3.0, 1e3]))
        offset = draw(st.sampled_from([0.0, 0.0, 1e3, 1e9, 1e14, 1e15, 1e16, -1e12, 9e99]))
        X = offset + np.cumsum(rng.normal(0.0, step, (n, d)), axis=0)
    else:
        X = rng.normal(0.5, draw(st.sampled_from([0.1, 1.0, 1e6, 1e99])), (n, d))
    if n and d and not draw(st.integers(0, 2)):
        for _ in range(draw(st.integers(1, 3))):
            X[draw(st.integers(0, n - 1)), draw(st.integers(0, d - 1))] = draw(
                st.sampled_from(UNIT_SPECIAL if unit else SPECIAL))
    name, wrap = draw(st.sampled_from(MATRIX_WRAPPERS[:8]) if draw(st.integers(0, 2))
                      else st.sampled_from(MATRIX_WRAPPERS))
    note(f"matrix {X.shape} via {name}")
    return wrap(X)


# --------------------------------------------------------------------------- the oracle

VALID, INVALID = "valid", "invalid"


@_quiet
def expect_array(obj, ndim, dim=None, unit=False, allow_empty=False):
    """The documented contract of semmap.core.validation: real numbers (int, uint or
    float dtype; bool is refused), the right number of dimensions (a scalar is not a 1-vector) and
    columns, not empty, finite, magnitude <= MAX_ABS_VALUE, certainties in
    [0, 1]. Returns (verdict, clean float64 array or None)."""
    try:
        arr = np.asarray(obj)
    except Exception:
        return INVALID, None
    verdict = VALID
    if arr.dtype.kind not in "fiu":
        return INVALID, None
    a = np.array(arr, dtype=np.float64)
    if a.ndim != ndim or (a.shape[0] == 0 and not allow_empty) or (ndim == 2 and a.shape[1] == 0):
        return INVALID, None
    if dim is not None and a.shape[-1] != dim:
        return INVALID, None
    if a.size and (not np.isfinite(a).all() or np.abs(a).max() > MAX_ABS_VALUE):
        return INVALID, None
    if unit and a.size and (a.min() < 0.0 or a.max() > 1.0):
        return INVALID, None
    return verdict, np.ascontiguousarray(a)


def combine(*verdicts):
    return INVALID if INVALID in verdicts else VALID


def attempt(target, verdict, call):
    """Run ``call``; only InputError may come out. Checks the verdict, counts."""
    try:
        result = call()
    except InputError as exc:
        assert str(exc), "an error message names the problem"
        record(target, "rejected")
        assert verdict != VALID, f"{target}: a valid input was rejected: {exc}"
        return False, None
    record(target, "accepted")
    assert verdict != INVALID, f"{target}: an invalid input was accepted"
    return True, result


def digest_arrays(state: dict) -> tuple:
    return tuple((k, np.asarray(v).dtype.str, np.asarray(v).shape, np.asarray(v).tobytes()) for k, v in sorted(state.items()))


def mapper_digest(sm: SemanticMapper) -> tuple:
    sm._ensure_state()  # lazy initialisation is not a change of the model
    return (digest_arrays(sm.model_.get_state()),
            tuple((name, digest_arrays(m.get_state())) for name, m in sm.maps_.items()),
            sm.environment_, tuple(sorted(sm.labels_.items())), sm.n_transitions_)


# --------------------------------------------------------------------------- invariants


def check_map(m: TopologicalMap, s_t: float, n_max) -> None:
    k = m.n_nodes
    assert n_max is None or k <= n_max
    if k == 0:
        return
    c, acc, obj, edges = m.centers_, m.accumulators_, m.objects_, m.edges_
    assert np.isfinite(c).all() and np.isfinite(acc).all() and np.isfinite(obj).all()
    assert (obj >= 0).all() and (obj <= 1).all(), "object vectors stay in [0, 1]"
    assert (acc >= 0).all() and (acc <= s_t).all(), "accumulators stay in [0, s_t]"
    if len(edges):
        assert (edges[:, 0] < edges[:, 1]).all() and (edges >= 0).all() and (edges < k).all()
        assert len({tuple(e) for e in edges.tolist()}) == len(edges), "no duplicate edges"
    assert 0 <= m.current_node_ < k


def check_som(som: OLARFDSSOM) -> None:
    if som.n_clusters_ == 0:
        return
    c, d, w, ids, adj = som.centers_, som.distances_, som.relevances_, som.cluster_ids_, som.neighbors_
    assert np.isfinite(c).all() and np.isfinite(d).all() and (d >= 0).all()
    assert ((w >= 0) & (w <= 1)).all(), "relevances in [0, 1]"
    assert len(set(ids.tolist())) == len(ids), "cluster ids are unique"
    assert (adj == adj.T).all() and not adj.diagonal().any()
    assert som.n_clusters_ <= (som.n_max or 10000)


def brute_winner_map(m: TopologicalMap, p: np.ndarray) -> int:
    """Equation (2) of docs/method.md computed independently: argmax of 1/(1+d), lowest index on ties."""
    C = m.centers_
    dx, dy = p[0] - C[:, 0], p[1] - C[:, 1]
    sq = dx * dx + dy * dy
    d = np.sqrt(sq) if m.distance == "euclidean" else sq
    return int(np.argmax(1.0 / (1.0 + d)))


def brute_winner_som(som: OLARFDSSOM, x: np.ndarray) -> int:
    """Clustering, equation (17) of docs/method.md, computed independently, same operation order (Python floats)."""
    C, W, ids = som.centers_, som.relevances_, som.cluster_ids_
    eps = 1e-7 if som.epsilon is None else float(som.epsilon)
    best, s = -1.0, -1
    for j in range(C.shape[0]):
        s_j = d2 = 0.0
        for i in range(x.shape[0]):
            s_j += float(W[j, i])
            diff = float(x[i]) - float(C[j, i])
            d2 += float(W[j, i]) * (diff * diff)
        a = s_j / (s_j + math.sqrt(d2) + eps)
        if a > best:
            best, s = a, j
    return int(ids[s])


# --------------------------------------------------------------------------- TopologicalMap

semmap_params = st.fixed_dictionaries({
    "a_t": st.one_of(st.just(0.553947076), st.floats(1e-6, 1.0)),
    "e": st.one_of(st.just(0.013933267), st.floats(0.0, 1.0)),
    "s_t": st.one_of(st.integers(1, 15), st.floats(1.0, 100.0)),
    "n_max": st.one_of(st.none(), st.integers(1, 8), st.integers(97, 130)),
    "distance": st.sampled_from(["squared", "euclidean"]),
})


@st.composite
def map_ops(draw):
    dim = draw(st.integers(1, 4))
    ops = []
    for _ in range(draw(st.integers(1, 10))):
        kind = draw(st.sampled_from(["one", "one", "many", "many", "nearest"]))
        if kind == "one":
            ops.append(("one", draw(vectors(2, scale=draw(st.sampled_from([1.0, 50.0, 1e15])))), draw(vectors(dim, unit=True))))
        elif kind == "many":
            n = draw(st.integers(1, 160))
            ops.append(("many", draw(matrices(2, walk=True, rows=n)), draw(matrices(dim, unit=True, rows=n))))
        else:
            ops.append(("nearest", draw(vectors(2, scale=60.0))))
    return ops


@fuzz(500)
@given(params=semmap_params, ops=map_ops())
def test_topological_map_learn_one_learn_many_nearest(params, ops):
    a, b = TopologicalMap(**params), TopologicalMap(**params)
    n_max = params["n_max"]
    for op in ops:
        before = digest_arrays(a.get_state())
        dim = a.n_objects
        if op[0] == "one":
            vp, p = expect_array(op[1], 1, 2)
            vr, r = expect_array(op[2], 1, dim, unit=True)
            ok, out = attempt("TopologicalMap.learn_one", combine(vp, vr), lambda: a.learn_one(op[1], op[2]))
            if ok:
                ref = b.learn_one(p, r)
                assert (out is None and ref is None) or np.array_equal(out, ref)
        elif op[0] == "many":
            vp, P = expect_array(op[1], 2, 2)
            vr, R = expect_array(op[2], 2, dim, unit=True)
            verdict = combine(vp, vr)
            if P is not None and R is not None and P.shape[0] != R.shape[0]:
                verdict = INVALID
            ok, out = attempt("TopologicalMap.learn_many", verdict, lambda: a.learn_many(op[1], op[2]))
            if ok:
                assert np.array_equal(out, b.learn_many(P, R))
        else:
            vp, p = expect_array(op[1], 1, 2)
            verdict = vp if a.n_nodes else INVALID
            ok, s = attempt("TopologicalMap.nearest_node", verdict, lambda: a.nearest_node(op[1]))
            if ok:
                assert s == brute_winner_map(a, p)
            assert digest_arrays(a.get_state()) == before, "nearest_node never learns"
        if not ok:
            assert digest_arrays(a.get_state()) == before, "a rejected input changed the map"
        assert digest_arrays(a.get_state()) == digest_arrays(b.get_state())
        check_map(a, params["s_t"], n_max)


# --------------------------------------------------------------------------- OLARFDSSOM

som_params = st.fixed_dictionaries({
    "a_t": st.one_of(st.just(0.987982820), st.floats(0.0, 1.0)),
    "lp": st.floats(0.0, 1.0),
    "beta": st.floats(0.0, 1.0),
    "maxcomp": st.one_of(st.just(34.616710667), st.floats(1e-3, 200.0)),
    "e_b": st.floats(0.0, 1.0),
    "e_n": st.floats(0.0, 1.0),
    "s": st.one_of(st.floats(1e-300, 1e-250), st.floats(1e-6, 1.0)),
    "c": st.floats(0.0, 2.0),
    "n_max": st.one_of(st.none(), st.integers(1, 12)),
    "epsilon": st.one_of(st.none(), st.just(0.0), st.floats(1e-12, 1e-3)),
})


@st.composite
def som_ops(draw):
    dim = draw(st.integers(1, 5))
    ops = []
    for _ in range(draw(st.integers(1, 10))):
        kind = draw(st.sampled_from(["learn_one", "learn_one", "partial_fit", "partial_fit", "predict",
                                     "predict_one", "fit"]))
        if kind in ("learn_one", "predict_one"):
            ops.append((kind, draw(vectors(dim, unit=False, scale=draw(st.sampled_from([1.0, 1.0, 1e50]))))))
        else:
            ops.append((kind, draw(matrices(dim, max_rows=80))))
    return ops


@fuzz(500)
@given(params=som_params, ops=som_ops())
def test_olarfdssom_learn_and_predict(params, ops):
    a, b = OLARFDSSOM(**params), OLARFDSSOM(**params)
    for kind, arg in ops:
        before = digest_arrays(a.get_state())
        dim = a.n_features_in_
        target = f"OLARFDSSOM.{kind}"
        if kind in ("learn_one", "predict_one"):
            verdict, x = expect_array(arg, 1, dim)
        else:
            verdict, x = expect_array(arg, 2, None if kind == "fit" else dim, allow_empty=kind == "predict")
        if kind.startswith("predict") and a.n_clusters_ == 0:
            verdict = INVALID  # NotFittedError, an InputError
        call = {"learn_one": lambda: a.learn_one(arg), "partial_fit": lambda: a.partial_fit(arg),
                "fit": lambda: a.fit(arg), "predict": lambda: a.predict(arg),
                "predict_one": lambda: a.predict_one(arg)}[kind]
        ok, out = attempt(target, verdict, call)
        if ok:
            if kind == "predict":
                assert out.dtype == np.int64 and out.shape == (x.shape[0],)
                assert [brute_winner_som(a, row) for row in x] == out.tolist()
            elif kind == "predict_one":
                assert out == brute_winner_som(a, x)
            else:
                getattr(b, kind)(x)
        if not ok or kind.startswith("predict"):
            assert digest_arrays(a.get_state()) == before, "the model changed"
        assert digest_arrays(a.get_state()) == digest_arrays(b.get_state())
        check_som(a)


# --------------------------------------------------------------------------- SemanticMapper

names = st.one_of(st.none(), st.just("default"), st.sampled_from(["lab", "hall", "env0", "env1", ""]),
                  st.integers(-2, 3), st.just(["lab"]), st.floats(allow_nan=True))
query_envs = st.one_of(st.none(), st.none(), st.just("default"), names)
node_ids = st.one_of(st.integers(-3, 40), st.booleans(), st.floats(0, 5), st.just(np.int64(0)), st.none(),
                     st.just("0"), st.integers(2 ** 63, 2 ** 64))


def _a_label_text(text) -> bool:
    """The label rule, written out here: a string, not empty once stripped, at most 60
    characters, and none of them a control, format, separator or surrogate character."""
    if not isinstance(text, str) or not text.strip() or len(text.strip()) > 60:
        return False
    return all(unicodedata.category(ch) not in ("Cc", "Cf", "Zl", "Zp", "Cs") for ch in text.strip())


texts = st.one_of(st.sampled_from(["kitchen", "  office ", "", "   ", "\n"]), st.none(), st.integers(0, 3),
                  st.text(max_size=8))


@st.composite
def mapper_ops(draw, dim):
    ops = []
    for _ in range(draw(st.integers(1, 14))):
        kind = draw(st.sampled_from(["observe"] * 3 + ["observe_many"] * 3 + [
            "categories", "categories", "category_of", "category_of", "label", "label", "new_environment",
            "switch_environment"]))
        if kind == "observe":
            ops.append((kind, draw(vectors(2, scale=draw(st.sampled_from([2.0, 30.0, 1e99])))),
                        draw(vectors(dim, unit=True))))
        elif kind == "observe_many":
            n = draw(st.integers(1, 120))
            ops.append((kind, draw(matrices(2, walk=True, rows=n)), draw(matrices(dim, unit=True, rows=n))))
        elif kind == "categories":
            ops.append((kind, draw(query_envs)))
        elif kind == "category_of":
            # ("pick", k): resolved when run to node k modulo the node count (a valid node)
            ops.append((kind, draw(query_envs), draw(st.one_of(st.tuples(st.just("pick"), st.integers(0, 99)),
                                                               node_ids))))
        elif kind == "label":
            # ("pick", k): resolved when run to the k-th current cluster id (modulo their number)
            pick = st.tuples(st.just("pick"), st.integers(0, 99))
            ops.append((kind, draw(st.one_of(pick, pick, pick, st.integers(-1, 60), st.booleans(), st.floats(0, 3),
                                             st.none())), draw(st.one_of(st.just("kitchen"), texts))))
        elif kind == "switch_environment":
            ops.append((kind, draw(names)))  # None included: refused with InputError
        else:
            ops.append((kind, draw(names)))
    return ops


@st.composite
def mapper_case(draw):
    dim = draw(st.integers(1, 4))
    object_names = draw(st.one_of(st.none(), st.just([f"o{i}" for i in range(dim)])))
    config = draw(st.sampled_from([
        "A", "B", {"base": "A", "semmap": {"n_max": 3}, "olarfdssom": {"n_max": 2}},
        {"base": "B", "semmap": {"distance": "euclidean", "n_max": 120}}]))
    ops = draw(mapper_ops(dim))
    if draw(st.integers(0, 5)):  # start from a model that knows a few places, so queries can succeed
        rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
        n = draw(st.integers(2, 60))
        warm = ("observe_many", np.cumsum(rng.normal(0.0, 1.5, (n, 2)), axis=0),
                rng.random((n, dim)) * (rng.random((n, dim)) < 0.4))
        ops = [warm] + ops
    return config, object_names, ops


def _env_of(sm: SemanticMapper, env):
    """The map ``env`` names, or None when the mapper must refuse it."""
    if env is None:
        env = sm.environment_
    try:
        return sm.maps_.get(env)
    except TypeError:
        return None


@fuzz(500)
@given(case=mapper_case())
def test_semantic_mapper_observe_and_queries(case):
    config, object_names, ops = case
    a, b = SemanticMapper(config, object_names=object_names), SemanticMapper(config, object_names=object_names)
    for op in ops:
        kind = op[0]
        before = mapper_digest(a)
        target = f"SemanticMapper.{kind}"
        b._ensure_state()
        dim = b.n_objects
        if kind == "observe":
            vp, p = expect_array(op[1], 1, 2)
            vr, r = expect_array(op[2], 1, dim, unit=True)
            ok, out = attempt(target, combine(vp, vr), lambda: a.observe(op[1], op[2]))
            if ok:
                assert out == b.observe(p, r)
        elif kind == "observe_many":
            vp, P = expect_array(op[1], 2, 2)
            vr, R = expect_array(op[2], 2, dim, unit=True)
            verdict = combine(vp, vr)
            if P is not None and R is not None and P.shape[0] != R.shape[0]:
                verdict = INVALID
            ok, out = attempt(target, verdict, lambda: a.observe_many(op[1], op[2]))
            if ok:
                assert out == b.observe_many(P, R)
        elif kind == "categories":
            m = _env_of(b, op[1])
            verdict = VALID if m is not None and b.model_.n_clusters_ else INVALID
            ok, out = attempt(target, verdict, lambda: a.categories(op[1]))
            if ok:
                assert np.array_equal(out, b.categories(op[1]))
                assert set(out.tolist()) <= set(b.model_.cluster_ids_.tolist())
        elif kind == "category_of":
            m, node = _env_of(b, op[1]), op[2]
            if isinstance(node, tuple):
                node = node[1] % m.n_nodes if m is not None and m.n_nodes else node[1]
            good_node = (not isinstance(node, bool) and isinstance(node, (int, np.integer)) and m is not None
                         and 0 <= node < m.n_nodes)
            verdict = VALID if good_node and b.model_.n_clusters_ else INVALID
            ok, out = attempt(target, verdict, lambda: a.category_of(op[1], node))
            if ok:
                assert out == b.category_of(op[1], node)
        elif kind == "label":
            cid, text = op[1], op[2]
            ids = set(b.model_.cluster_ids_.tolist()) if b.model_.n_clusters_ else set()
            if isinstance(cid, tuple):
                cid = sorted(ids)[cid[1] % len(ids)] if ids else cid[1]
            good = (_a_label_text(text) and not isinstance(cid, bool)
                    and isinstance(cid, int) and cid in ids)
            ok, _ = attempt(target, VALID if good else INVALID, lambda: a.label(cid, text))
            if ok:
                b.label(cid, text)
                assert a.name_of(cid) == text.strip()
        elif kind == "new_environment":
            name = op[1]
            # None picks the next free automatic name, so it is always accepted
            good = (isinstance(name, str) and name and name not in b.maps_) or name is None
            ok, out = attempt(target, VALID if good else INVALID, lambda: a.new_environment(name))
            if ok:
                assert out == b.new_environment(name)
        else:
            name = op[1]
            good = isinstance(name, str) and name in b.maps_
            ok, _ = attempt(target, VALID if good else INVALID, lambda: a.switch_environment(name))
            if ok:
                b.switch_environment(name)
        if not ok or kind in ("categories", "category_of"):
            assert mapper_digest(a) == before, f"{kind}: the mapper changed"
        assert mapper_digest(a) == mapper_digest(b)
        for name_, m in a.maps_.items():
            check_map(m, a.config_.semmap["s_t"], a.config_.semmap.get("n_max"))
        check_som(a.model_)


def test_scalar_is_not_a_vector():
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=2)
    with pytest.raises(InputError, match="1-D"):
        m.learn_one([0.0, 0.0], 0.3)
    som = OLARFDSSOM(a_t=0.9, lp=0.1, beta=0.1, maxcomp=100, e_b=0.1, e_n=0.01, s=0.05, c=0.1)
    with pytest.raises(InputError, match="1-D"):
        som.learn_one(0.3)
    with pytest.raises(InputError, match="1-D"):
        SemanticMapper("A").observe([0.0, 0.0], 0.3)
    assert m.n_nodes == 0 and som.n_clusters_ == 0


def test_name_of_rejects_bad_ids_with_input_error():
    sm = SemanticMapper("A")
    for x in range(5):
        sm.observe([2.0 * x, 0.0], [0.9, 0.0, 0.0] if x < 3 else [0.0, 0.0, 0.8])
    sm.label(1, "kitchen")
    assert sm.name_of(1) == "kitchen"
    for bad in (None, [1], "abc", 1.7, True):
        with pytest.raises(InputError):
            sm.name_of(bad)
    assert sm.name_of(np.int64(1)) == "kitchen" and sm.name_of(12345) is None


def test_switch_environment_none_keeps_the_current_environment():
    sm = SemanticMapper("A")
    sm.observe([0.0, 0.0], [0.5, 0.0])
    with pytest.raises(InputError, match="environment name: expected a string, got None"):
        sm.switch_environment(None)
    assert sm.environment_ == "default"
    sm.observe([5.0, 0.0], [0.0, 0.5])
    assert list(sm.maps_) == ["default"] and sm.maps_["default"].n_nodes == 2


def test_new_environment_without_name_never_collides():
    sm = SemanticMapper("A")
    sm.new_environment("env1")
    assert sm.new_environment() not in ("env1",)


@pytest.mark.parametrize("s_t", [0.5, 1e-17])
def test_summation_limit_below_one_is_rejected(s_t):
    m = TopologicalMap(a_t=0.5, e=0.1, s_t=s_t)  # checked with the other parameters, at the first sample
    with pytest.raises(InputError, match=r"s_t: must be >= 1.0"):
        m.learn_one([0.0, 0.0], [0.9, 0.1])
    assert m.n_nodes == 0


# --------------------------------------------------------------------------- object-vector files

NUMBER_CELLS = {  # stripped text -> value, or None if not a finite number
    "0": 0.0, "1": 1.0, "0.5": 0.5, "0.25": 0.25, "5e-1": 0.5, "-0": -0.0, "1.0": 1.0, ".75": 0.75,
    "1e-320": 1e-320, "-3.5": -3.5, "12": 12.0, "1e300": 1e300, "-1e99": -1e99, "1.5": 1.5,
    "1.0000000000000002": 1.0000000000000002, "-1e-320": -1e-320,
    "nan": None, "NaN": None, "inf": None, "-inf": None, "1e400": None, "": None, "abc": None, "?": None,
}
UNIT_GOOD = ["0", "1", "0.5", " 0.25 ", "5e-1", "-0", "1.0", ".75", "1e-320"]
COORD_GOOD = ["0", "1", "0.5", "-3.5", "12", "1e300", "-1e99", "1e-320"]
BAD_ANY = ["nan", "NaN", "inf", "-inf", "1e400", "", "abc"]
UNIT_BAD = ["1.5", "1.0000000000000002", "-1e-320", "-3.5", "12"]
CATEGORY_CELLS = ["0", "1", "7", "-2", "kitchen", " office ", "3.5", "x y"]


TABLE_FAULTS = ["none"] * 6 + ["bad cell", "bad cell", "bad cells", "missing x or y", "no object column",
                                "duplicate names", "ragged row", "no rows"]


@st.composite
def object_tables(draw):
    """A table for ObjectVectorSource: (columns, rows, ragged). Half the tables are
    well formed; the others carry one drawn fault (a bad cell, a structural flaw)."""
    fault = draw(st.sampled_from(TABLE_FAULTS))
    n_objects = 0 if fault == "no object column" else draw(st.integers(1, 3))
    pool = ["chair", "desk", "sink", "Desk", "tv", "bed"]
    if fault == "duplicate names":
        object_names = draw(st.lists(st.sampled_from(pool), min_size=2, max_size=3))
    else:
        object_names = draw(st.lists(st.sampled_from(["chair", "desk", "sink", "tv", "bed"]),
                                     min_size=n_objects, max_size=n_objects, unique=True))
    columns = [("coord", draw(st.sampled_from(["x", "X", " x "]))), ("coord", draw(st.sampled_from(["y", "Y"])))]
    if fault == "missing x or y":
        columns.pop(draw(st.integers(0, 1)))
    if draw(st.booleans()):
        columns.append(("time", draw(st.sampled_from(["timestamp", "time", "Time"]))))
    if draw(st.booleans()):
        columns.append(("category", draw(st.sampled_from(["category", "Category"]))))
    columns += [("object", name) for name in object_names]
    columns = draw(st.permutations(columns))
    rows = []
    for _ in range(0 if fault == "no rows" else draw(st.integers(1, 6))):
        row = []
        for kind, _name in columns:
            if kind == "category":
                row.append(draw(st.sampled_from(CATEGORY_CELLS)))
            elif kind == "object":
                row.append(draw(st.sampled_from(UNIT_GOOD)))
            else:
                row.append(draw(st.sampled_from(COORD_GOOD)))
        rows.append(row)
    if fault in ("bad cell", "bad cells") and rows:
        for _ in range(1 if fault == "bad cell" else draw(st.integers(2, 4))):
            i, j = draw(st.integers(0, len(rows) - 1)), draw(st.integers(0, len(columns) - 1))
            kind = columns[j][0]
            if kind != "category":
                rows[i][j] = draw(st.sampled_from(UNIT_BAD + BAD_ANY if kind == "object" else BAD_ANY))
    ragged = None
    if fault == "ragged row" and rows:
        ragged = draw(st.sampled_from(["extra", "missing"]))
        row = rows[draw(st.integers(0, len(rows) - 1))]
        if ragged == "extra":
            row.append("0.5")
        else:
            row.pop()
    return columns, rows, ragged


def expected_table(columns, rows, ragged=None, arff=False):
    """What ObjectVectorSource must produce: (verdict, frames)."""
    lowered = [name.strip().lower() for _, name in columns]
    verdict = VALID
    if len(set(lowered)) != len(lowered):
        if not arff or len({n.strip() for _, n in columns}) != len(columns):
            return INVALID, None  # duplicate columns (ARFF: only exact duplicates are refused;
            # 'desk' and 'Desk' are two columns to scipy's ARFF reader and to semmap)
    if ragged is not None:  # a row with a field missing or one too many: see test_arff_row_with_extra_fields_is_rejected
        return INVALID, None
    kinds = [k for k, _ in columns]
    if kinds.count("coord") < 2 or "object" not in kinds or not rows:
        return INVALID, None
    frames = []
    for row in rows:
        values = {}
        for (kind, name), cell in zip(columns, row):
            if kind == "category":
                continue
            v = NUMBER_CELLS[cell.strip()]
            if v is None or (kind == "object" and not 0.0 <= v <= 1.0):
                return INVALID, None
            values.setdefault(kind, []).append(v)
        frames.append(values)
    order = [i for i, (k, _) in enumerate(columns) if k == "coord"]
    x_first = columns[order[0]][1].strip().lower() == "x"
    out = []
    for i, (row, values) in enumerate(zip(rows, frames)):
        coords = values["coord"] if x_first else values["coord"][::-1]
        cats = [cell for (k, _), cell in zip(columns, row) if k == "category"]
        out.append((values.get("time", [float(i)])[0], coords, values["object"], cats[0].strip() if cats else None))
    if out and out[0][3] is not None:
        try:
            ints = [int(c[3]) for c in out]
            out = [(t, p, o, n) for (t, p, o, _), n in zip(out, ints)]
        except ValueError:
            pass
    return verdict, out


def write_csv(path: Path, columns, rows, newline="\n", bom=False, noise=0):
    lines = [",".join(name for _, name in columns)]
    for row in rows:
        lines.append(",".join(row))
        if noise and len(lines) % 2:
            lines.append("# a comment" if noise == 1 else "")
    text = newline.join(lines) + newline
    path.write_bytes((("\ufeff" if bom else "") + text).encode("utf-8"))


def write_arff(path: Path, columns, rows, noise=0):
    lines = ["@relation test", ""]
    for kind, name in columns:
        if kind == "category":
            lines.append(f"@attribute {name.strip()} {{{','.join(sorted({c.strip() for c in CATEGORY_CELLS if ' ' not in c.strip()}))}}}")
        else:
            lines.append(f"@attribute {name.strip()} numeric")
    lines += ["", "@data"]
    for row in rows:
        lines.append(",".join(cell.strip() if cell.strip() else "?" for cell in row))
        if noise:
            lines.append("% comment")
    path.write_text("\n".join(lines) + "\n")


def check_frames(source, expected) -> None:
    frames = list(source)
    assert len(frames) == len(expected) == len(source) == source.stats.yielded
    for frame, (t, p, o, cat) in zip(frames, expected):
        assert frame.timestamp == t
        assert frame.position.tolist() == p
        assert frame.objects.tolist() == o
        assert frame.category == cat
        assert np.isfinite(frame.position).all() and ((frame.objects >= 0) & (frame.objects <= 1)).all()


def feed_frames(frames, target) -> None:
    """Frames into a mapper: a frame is learned, or refused with InputError (a
    coordinate beyond MAX_ABS_VALUE), never anything else."""
    sm = SemanticMapper("A")
    for f in frames:
        objects = f.objects if f.objects is not None else np.zeros(3)
        verdict, _ = expect_array(f.position, 1, 2)
        before = mapper_digest(sm)
        ok, _ = attempt(target, verdict, lambda: sm.observe(f.position, objects))
        if not ok:
            assert mapper_digest(sm) == before


@fuzz(400)
@given(table=object_tables(), newline=st.sampled_from(["\n", "\r\n"]), bom=st.booleans(),
       noise=st.integers(0, 2))
def test_object_vector_csv(tmp_path_factory, table, newline, bom, noise):
    columns, rows, ragged = table
    # a row whose cells are all blank is a blank line, skipped like one
    rows = [r for r in rows if any(c.strip() for c in r)]
    path = tmp_path_factory.mktemp("csv") / "vectors.csv"
    write_csv(path, columns, rows, newline, bom, noise)
    note(path.read_text(encoding="utf-8-sig"))
    verdict, expected = expected_table(columns, rows, ragged)
    ok, source = attempt("ObjectVectorSource (CSV)", verdict, lambda: ObjectVectorSource(path))
    if ok:
        check_frames(source, expected)
        assert source.object_names == tuple(name for k, name in columns if k == "object")
        feed_frames(list(source), "ObjectVectorSource (CSV) -> observe")


@fuzz(300)
@given(table=object_tables(), noise=st.integers(0, 1))
def test_object_vector_arff(tmp_path_factory, table, noise):
    columns, rows, ragged = table
    rows = [[c.strip() for c in r] for r in rows]
    path = tmp_path_factory.mktemp("arff") / "vectors.arff"
    write_arff(path, columns, rows, noise)
    note(path.read_text())
    verdict, expected = expected_table(columns, rows, ragged, arff=True)
    if any(c == "x y" for r in rows for c in r[:len(columns)]):
        verdict, expected = INVALID, None  # not a declared nominal value
    ok, source = attempt("ObjectVectorSource (ARFF)", verdict, lambda: ObjectVectorSource(path))
    if ok and expected is not None:
        check_frames(source, expected)
        feed_frames(list(source), "ObjectVectorSource (ARFF) -> observe")


def test_arff_row_with_extra_fields_is_rejected(tmp_path):
    path = tmp_path / "v.arff"
    path.write_text("@relation r\n@attribute x numeric\n@attribute y numeric\n@attribute a numeric\n"
                    "@data\n0,0,0.5\n1,1,0.5,0.9\n")
    with pytest.raises(InputError):
        ObjectVectorSource(path)


# --------------------------------------------------------------------------- the COLD loader

COLD_NAME = "freiburg_1_cloudy_1"


def _cold_header(columns, category):
    lines = ["@relation cold", ""] + [f"@attribute {c} numeric" for c in columns]
    lines.append("@attribute category " + ("numeric" if category == "numeric" else "{0,1,2,3,4,5,6,7,8,9,10}"))
    return lines + ["", "@data"]


@st.composite
def cold_path_files(draw):
    fault = draw(st.sampled_from(["none"] * 5 + ["bad cell", "bad category", "swap", "missing", "extra-column",
                                                 "no rows"]))
    n_rows = 0 if fault == "no rows" else draw(st.integers(1, 5))
    columns = ["x", "y"] + list(OBJECT_NAMES)
    if fault == "swap":
        i = draw(st.integers(0, 18))
        columns[i], columns[i + 1] = columns[i + 1], columns[i]
    elif fault == "missing":
        columns.pop(draw(st.integers(0, 19)))
    elif fault == "extra-column":
        columns.insert(draw(st.integers(0, 20)), "lamp")
    category = draw(st.sampled_from(["nominal", "numeric"]))
    table = [[draw(st.sampled_from(UNIT_GOOD if c in OBJECT_NAMES else COORD_GOOD)) for c in columns]
             for _ in range(n_rows)]
    cats = [draw(st.sampled_from(["0", "3", "10"])) for _ in range(n_rows)]
    if fault == "bad cell":
        i, j = draw(st.integers(0, n_rows - 1)), draw(st.integers(0, len(columns) - 1))
        unit = columns[j] in OBJECT_NAMES
        table[i][j] = draw(st.sampled_from(["?", "nan", "inf", "1e400"] + (["1.5", "-3.5"] if unit else [])))
    elif fault == "bad category":
        cats[draw(st.integers(0, n_rows - 1))] = draw(st.sampled_from(["2.5", "?", "11", "-1"]))
    rows = [",".join([c.strip() or "?" for c in cells] + [cat]) for cells, cat in zip(table, cats)]
    expected = [[NUMBER_CELLS[c.strip()] for c in cells] for cells in table]
    text = "\n".join(_cold_header(columns, category) + rows) + "\n"
    valid = fault == "none"
    if fault == "bad category" and category == "numeric" and not {"2.5", "?"} & set(cats):
        valid = True  # frame categories are per-sequence local ids: any integer will do
    return text, valid, expected


@fuzz(200)
@given(case=cold_path_files())
def test_cold_loader_path_file(tmp_path_factory, case):
    text, valid, expected = case
    root = tmp_path_factory.mktemp("cold")
    (root / "paths").mkdir()
    (root / "vertices").mkdir()
    stem = f"cold_{COLD_NAME}_20_semCTG"
    (root / "paths" / f"path_{stem}.arff").write_text(text)
    (root / "vertices" / f"vertices_{stem}.arff").write_text(
        "\n".join(_cold_header(list(OBJECT_NAMES), "nominal") + [",".join(["0.5"] * 18 + ["3"])]) + "\n")
    (root / "vertices" / f"vertices_{stem}.true").write_text("DIM=18;\n" + " ".join(["1"] * 18) + " 1 0\n")
    note(text)
    ok, seq = attempt("datasets.load_sequence (COLD ARFF)", VALID if valid else INVALID,
                      lambda: load_sequence(COLD_NAME, data_dir=root))
    if ok:
        got = np.column_stack([seq.positions, seq.objects])
        assert got.tolist() == expected
    if not ok:
        with pytest.raises(DataError):
            load_sequence(COLD_NAME, data_dir=root)


# --------------------------------------------------------------------------- poses and bags


@st.composite
def pose_samples(draw, finite=True):
    n = draw(st.integers(0, 8))
    pool = draw(st.lists(st.sampled_from([0.0, 0.5, 1.0, 1.0, 1.5, 2.0, 3.5, 10.0, -1.0, 1e9]),
                         min_size=1, max_size=4))
    times = draw(st.lists(st.sampled_from(pool), min_size=n, max_size=n))
    coords = st.sampled_from([0.0, 1.0, -2.0, 5.0, 1e300, -1e300]) if finite else st.sampled_from(
        [0.0, 1.0, NAN, INF, -INF])
    positions = draw(st.lists(st.tuples(coords, coords), min_size=n, max_size=n))
    if not finite and n:
        times[draw(st.integers(0, n - 1))] = draw(st.sampled_from([NAN, INF, 0.0]))
    return times, positions


def reference_track(times, positions, on_conflict):
    """PoseTrack.from_samples as documented: stable sort by time; repeated stamps
    with equal positions merge; with different ones 'error' raises, 'last' keeps
    the later sample. Returns (times, positions, conflicts) or None (error)."""
    order = sorted(range(len(times)), key=lambda i: times[i])
    kt, kp, conflicts = [], [], 0
    for i in order:
        if kt and times[i] == kt[-1]:
            if tuple(positions[i]) == kp[-1]:
                continue
            if on_conflict == "error":
                return None
            conflicts += 1
            kp[-1] = tuple(positions[i])
            continue
        kt.append(times[i])
        kp.append(tuple(positions[i]))
    return kt, kp, conflicts


def reference_at(kt, kp, t, max_gap):
    """Position at t by linear interpolation, or None (outside / in a gap)."""
    if not kt[0] <= t <= kt[-1]:
        return None
    for k, tk in enumerate(kt):
        if tk == t:
            return list(kp[k])
        if tk > t:
            t0, t1 = kt[k - 1], tk
            if t1 - t0 > max_gap:
                return None
            w = (t - t0) / (t1 - t0)
            return [(1.0 - w) * kp[k - 1][i] + w * kp[k][i] for i in range(2)]
    return None


@fuzz(400)
@given(samples=pose_samples(), on_conflict=st.sampled_from(["error", "last"]),
       max_gap=st.sampled_from([0.4, 1.0, 5.0, math.inf]),
       queries=st.lists(st.sampled_from([-1.0, 0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 2.0, 3.0, 10.0, 1e9]), max_size=6))
def test_pose_track_duplicate_and_out_of_order_timestamps(samples, on_conflict, max_gap, queries):
    times, positions = samples
    ref = reference_track(times, positions, on_conflict) if times else None
    ok, out = attempt("PoseTrack.from_samples", VALID if ref else INVALID,
                      lambda: PoseTrack.from_samples(times, positions, max_gap=max_gap, on_conflict=on_conflict))
    if not ok:
        return
    track, conflicts = out
    kt, kp, ref_conflicts = ref
    assert track.times.tolist() == kt and [tuple(p) for p in track.positions.tolist()] == kp
    assert conflicts == ref_conflicts
    for t in queries:
        expected = reference_at(kt, kp, t, max_gap)
        ok, got = attempt("PoseTrack.at", VALID if expected is not None else INVALID, lambda: track.at(t))
        if ok:
            assert got.tolist() == expected


def test_pose_track_rejects_non_finite_times_and_positions():
    for times, positions in (([0.0, NAN, 2.0], [[0, 0], [1, 1], [2, 2]]),
                             ([0.0, 1.0, 2.0], [[0, 0], [NAN, 1], [2, 2]]),
                             ([0.0, 1.0, INF], [[0, 0], [1, 1], [2, 2]])):
        with pytest.raises(InputError):
            PoseTrack(times, positions).at(0.5)


rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

TYPESTORES = {1: get_typestore(Stores.ROS1_NOETIC), 2: get_typestore(Stores.LATEST)}
POSE_TYPES = {"odom": "nav_msgs/msg/Odometry", "pose": "geometry_msgs/msg/PoseStamped"}
RAW, COMPRESSED = "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"


def _msg(ros, kind, sec, nsec, **kw):
    T = TYPESTORES[ros].types
    stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
    Header = T["std_msgs/msg/Header"]
    header = Header(seq=0, stamp=stamp, frame_id="map") if ros == 1 else Header(stamp=stamp, frame_id="map")
    if kind in POSE_TYPES:
        pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=kw["x"], y=kw["y"], z=0.0),
                                           orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
        if kind == "pose":
            return T["geometry_msgs/msg/PoseStamped"](header=header, pose=pose)
        v = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        return T["nav_msgs/msg/Odometry"](
            header=header, child_frame_id="base",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](linear=v, angular=v),
                                                            covariance=np.zeros(36)))
    if kind == "raw":
        data = np.arange(kw.get("nbytes", 12), dtype=np.uint8)
        return T[RAW](header=header, height=2, width=2, encoding=kw.get("encoding", "rgb8"), is_bigendian=0,
                      step=6, data=data)
    return T[COMPRESSED](header=header, format="png", data=np.frombuffer(kw["data"], dtype=np.uint8).copy())


def _png() -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.zeros((2, 2, 3), np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


PNG = _png()
STAMPS = [(0, 0), (100, 0), (100, 250_000_000), (100, 500_000_000), (101, 0), (101, 0), (102, 750_000_000),
          (103, 0), (99, 900_000_000)]
COORDS = [0.0, 1.0, -4.0, 2.5, 0.5, 3.0, -1.0, 1e200, -1e200, 1e101]


@st.composite
def bags(draw):
    ros = draw(st.sampled_from([1, 1, 2]))
    pose_kind = draw(st.sampled_from(list(POSE_TYPES)))
    image_type = draw(st.sampled_from([RAW, RAW, COMPRESSED]))
    messages = []  # (topic kind, payload spec)
    for _ in range(draw(st.integers(0, 7))):
        stamp = draw(st.sampled_from(STAMPS))
        corrupt = draw(st.integers(0, 9)) == 0
        messages.append(("pose", stamp, draw(st.sampled_from(COORDS)), draw(st.sampled_from(COORDS)), corrupt))
    for _ in range(draw(st.integers(0, 6))):
        stamp = draw(st.sampled_from(STAMPS))
        if image_type == RAW:
            flavour = draw(st.sampled_from(["ok"] * 5 + ["short", "garbage", "bad encoding"]))
        else:
            flavour = draw(st.sampled_from(["ok"] * 5 + ["undecodable", "garbage"]))
        messages.append(("image", stamp, flavour, None, None))
    messages = draw(st.permutations(messages))
    # distinct receive times, in recording order
    receive = sorted(draw(st.lists(st.integers(99_000, 104_000), min_size=len(messages), max_size=len(messages),
                                   unique=True)))
    max_gap = draw(st.sampled_from([0.3, 1.0, 10.0]))
    return ros, pose_kind, image_type, list(zip([r * 1_000_000 for r in receive], messages)), max_gap


def write_bag(path: Path, ros, pose_kind, image_type, records) -> Path:
    ts = TYPESTORES[ros]
    writer = Writer1(path) if ros == 1 else Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP)
    with writer:
        pose_conn = writer.add_connection("/pose", POSE_TYPES[pose_kind], typestore=ts)
        image_conn = writer.add_connection("/camera", image_type, typestore=ts)
        for t_ns, (topic, stamp, a, b, corrupt) in records:
            if topic == "pose":
                conn, msgtype = pose_conn, POSE_TYPES[pose_kind]
                msg = None if corrupt else _msg(ros, pose_kind, *stamp, x=a, y=b)
            else:
                conn, msgtype = image_conn, image_type
                msg = None if a == "garbage" else (
                    _msg(ros, "raw", *stamp, nbytes=5 if a == "short" else 12,
                         encoding="32FC1" if a == "bad encoding" else "rgb8") if image_type == RAW
                    else _msg(ros, "compressed", *stamp, data=b"no png" if a == "undecodable" else PNG))
            if msg is None:
                data = b"\x01\x02\x03"
            else:
                data = ts.serialize_ros1(msg, msgtype) if ros == 1 else ts.serialize_cdr(msg, msgtype)
            writer.write(conn, t_ns, data)
    return path


def reference_bag(records, max_gap):
    """What RosbagSource must yield, from its documented behaviour. Returns
    ("error", None) or ("frames", [(stamp, position)], skip counts)."""
    def nanoseconds(stamp, t_ns):  # stamps stay integer nanoseconds; an unset (zero) one takes the receive time
        sec, nsec = stamp
        return sec * 10 ** 9 + nsec if (sec or nsec) else t_ns

    poses = [(nanoseconds(stamp, t), (a, b)) for t, (topic, stamp, a, b, corrupt) in records
             if topic == "pose" and not corrupt]
    skips = Counter()
    skips["corrupt pose message"] = sum(1 for _, m in records if m[0] == "pose" and m[4])
    if not poses:
        return "error", None, None
    kt, kp, conflicts = reference_track([p[0] for p in poses], [p[1] for p in poses], "last")
    if conflicts:
        skips["duplicate pose timestamp (last kept)"] = conflicts
    frames = []
    for t, (topic, stamp, flavour, _, _) in records:
        if topic != "image":
            continue
        if flavour == "garbage":
            skips["corrupt message"] += 1
            continue
        when = nanoseconds(stamp, t)
        pos = reference_at(kt, kp, when, max_gap * 1e9)
        if pos is None:
            outside = not kt[0] <= when <= kt[-1]
            skips["image outside pose time range" if outside else "pose gap longer than max_gap"] += 1
            continue
        if flavour == "bad encoding":
            return "error", None, None
        if flavour in ("short", "undecodable"):
            skips["corrupt image data"] += 1
            continue
        frames.append((when / 1e9, pos))  # Frame.timestamp: the float nearest the stamp
    return "frames", frames, +skips


@fuzz(150)
@given(bag=bags())
def test_rosbag_duplicate_out_of_order_and_corrupt_messages(tmp_path_factory, bag):
    ros, pose_kind, image_type, records, max_gap = bag
    path = tmp_path_factory.mktemp("bag") / ("run.bag" if ros == 1 else "run")
    write_bag(path, ros, pose_kind, image_type, records)
    note(f"ROS{ros} {pose_kind}/{image_type} max_gap={max_gap}: {records}")
    kind, frames, skips = reference_bag(records, max_gap)

    def read():
        source = RosbagSource(path, max_gap=max_gap)
        return source, list(source)

    ok, out = attempt("RosbagSource", INVALID if kind == "error" else VALID, read)
    if not ok:
        return
    source, got = out
    assert [(f.timestamp, f.position.tolist()) for f in got] == frames
    assert +source.stats.skipped == skips
    assert all(f.image.shape == (2, 2, 3) and f.image.dtype == np.uint8 for f in got)
    feed_frames(got, "RosbagSource -> observe")


def test_rosbag_non_finite_pose_is_skipped_and_counted(tmp_path):
    def rec(t, topic, *rest):
        ns = int(round(t * 1e9))
        return ns, (topic, (ns // 10 ** 9, ns % 10 ** 9)) + rest

    records = [rec(100.0 + 0.1 * k, "pose", x, 0.0, False) for k, x in enumerate([0.0, 1.0, NAN, 3.0, INF])]
    records += [rec(t, "image", "ok", None, None) for t in (100.05, 100.15, 100.25, 100.35)]
    path = write_bag(tmp_path / "nan.bag", 1, "pose", RAW, sorted(records))
    source = RosbagSource(path)
    frames = list(source)
    assert all(np.isfinite(f.position).all() for f in frames)
    assert source.stats.skipped["corrupt pose message"] == 2

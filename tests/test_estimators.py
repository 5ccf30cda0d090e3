"""The scikit-learn and river adapters of OLARFDSSOM: their ecosystems' own
check suites, and the same clusters as the one OLARFDSSOM on the same data."""
from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

pytest.importorskip("sklearn")
pytest.importorskip("river")

from river import checks as river_checks  # noqa: E402
from river import stream  # noqa: E402
from sklearn.base import clone  # noqa: E402
from sklearn.metrics import adjusted_rand_score  # noqa: E402
from sklearn.model_selection import GridSearchCV  # noqa: E402
from sklearn.pipeline import make_pipeline  # noqa: E402
from sklearn.preprocessing import MinMaxScaler  # noqa: E402
from sklearn.utils.estimator_checks import parametrize_with_checks  # noqa: E402

from semmap import InputError, OLARFDSSOM, get_config  # noqa: E402
from semmap.estimators import require  # noqa: E402
from semmap.estimators.river import OLARFDSSOMClusterer as RiverOLARFDSSOM  # noqa: E402
from semmap.estimators.sklearn import EXPECTED_FAILED_CHECKS, OLARFDSSOMClusterer  # noqa: E402

A = get_config("A").olarfdssom


def _expected_failures(estimator):
    # configuration A (the default) fails check_clustering for the reasons in
    # EXPECTED_FAILED_CHECKS; with a_t = 0.6 every check passes
    return EXPECTED_FAILED_CHECKS if estimator.a_t == A["a_t"] else {}


@parametrize_with_checks([OLARFDSSOMClusterer(), OLARFDSSOMClusterer(a_t=0.6)],
                         expected_failed_checks=_expected_failures, xfail_strict=True)
def test_sklearn_estimator_checks(estimator, check):
    check(estimator)


@pytest.mark.parametrize("params", list(RiverOLARFDSSOM._unit_test_params()))
def test_river_check_estimator(params):
    river_checks.check_estimator(RiverOLARFDSSOM(**params))


# river's check_estimator runs no dataset check on clusterers (it has no
# clustering dataset); run its dataset checks here on a stream of object
# vectors. check_emerging_features is left out on purpose: OLARFDSSOM's
# dimension is fixed by the first sample, so a new feature is refused.
RIVER_DATASET_CHECKS = ["check_learn_one", "check_pickling", "check_predict_one_pure",
                        "check_disappearing_features", "check_radically_disappearing_features",
                        "check_predict_one_before_any_learn", "check_no_state_aliasing_with_input",
                        "check_clone_is_independent", "check_shuffle_features_no_impact"]


@pytest.mark.parametrize("check", RIVER_DATASET_CHECKS)
def test_river_dataset_checks(check):
    X = np.random.default_rng(0).uniform(size=(150, 6))
    dataset = list(stream.iter_array(X, feature_names=[f"object_{i}" for i in range(6)]))
    getattr(river_checks.common, check)(RiverOLARFDSSOM(a_t=0.9), dataset=dataset)


def _stream(cold_sequences):
    return np.concatenate([s.objects[s.objects.any(axis=1)] for s in cold_sequences[:4]])


def test_all_three_give_the_same_clusters_on_the_cold_stream(cold_sequences):
    X = _stream(cold_sequences)
    som = OLARFDSSOM.from_config(A).partial_fit(X)
    sk = OLARFDSSOMClusterer()
    for chunk in np.array_split(X, 7):  # partial_fit in pieces: the same on-line run
        sk.partial_fit(chunk)
    rv = RiverOLARFDSSOM()
    for x, _ in stream.iter_array(X):
        rv.learn_one(x)
    expected = som.predict(X)
    assert np.unique(expected).size > 3
    np.testing.assert_array_equal(sk.predict(X), expected)
    np.testing.assert_array_equal([rv.predict_one(x) for x, _ in stream.iter_array(X)], expected)
    np.testing.assert_array_equal(OLARFDSSOMClusterer().fit_predict(X), expected)
    for key, value in som.get_state().items():
        np.testing.assert_array_equal(sk.model_.get_state()[key], value)
        np.testing.assert_array_equal(rv.model.get_state()[key], value)


@settings(max_examples=25)
@given(arrays(np.float64, st.tuples(st.integers(1, 60), st.integers(1, 5)), elements=st.floats(0, 1)),
       st.floats(0.5, 0.99))
def test_adapters_equal_olarfdssom_on_any_stream(X, a_t):
    params = {**A, "a_t": a_t, "maxcomp": 10}
    expected = OLARFDSSOM(**params).partial_fit(X).predict(X)
    np.testing.assert_array_equal(OLARFDSSOMClusterer(**params).fit(X).labels_, expected)
    rv = RiverOLARFDSSOM(**params)
    for x, _ in stream.iter_array(X):
        rv.learn_one(x)
    np.testing.assert_array_equal([rv.predict_one(x) for x, _ in stream.iter_array(X)], expected)


def test_pipeline_grid_search_and_clone():
    rng = np.random.default_rng(3)
    centers = rng.uniform(0, 10, size=(3, 4))
    y = np.repeat([0, 1, 2], 40)
    X = centers[y] + rng.normal(scale=0.3, size=(120, 4))
    order = rng.permutation(120)
    X, y = X[order], y[order]
    pipe = make_pipeline(MinMaxScaler(), OLARFDSSOMClusterer())
    search = GridSearchCV(pipe, {"olarfdssomclusterer__a_t": [0.6, 0.8, 0.99]}, scoring="adjusted_rand_score", cv=3)
    search.fit(X, y)
    scores = dict(zip(search.cv_results_["param_olarfdssomclusterer__a_t"], search.cv_results_["mean_test_score"]))
    assert search.best_score_ == max(scores.values()) > scores[0.99]  # 0.99 splits the blobs
    assert adjusted_rand_score(y, search.predict(X)) > 0.9
    est = OLARFDSSOMClusterer(a_t=0.7, maxcomp=20)
    twin = clone(est)
    assert twin.get_params() == est.get_params() and not hasattr(twin, "model_")
    assert est.set_params(lp=0.05).lp == 0.05


def test_sklearn_refuses_bad_input_and_keeps_its_model():
    est = OLARFDSSOMClusterer().fit(np.eye(3))
    before = est.model_.get_state()
    with pytest.raises(ValueError, match="3 features"):
        est.partial_fit(np.ones((2, 4)))
    with pytest.raises(ValueError, match="NaN"):
        est.partial_fit(np.array([[np.nan, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="a_t"):
        est.set_params(a_t=2.0).fit(np.eye(3))
    for key, value in before.items():
        np.testing.assert_array_equal(est.model_.get_state()[key], value)


def test_river_refuses_new_features_and_keeps_its_model():
    rv = RiverOLARFDSSOM()
    rv.learn_one({"desk": 0.5, "sink": 0.0})
    before = rv.model.get_state()
    with pytest.raises(InputError, match="'oven'"):
        rv.learn_one({"desk": 0.1, "oven": 1.0})
    with pytest.raises(InputError, match="NaN"):
        rv.learn_one({"desk": float("nan")})
    for key, value in before.items():
        np.testing.assert_array_equal(rv.model.get_state()[key], value)
    assert rv.predict_one({"sink": 1.0}) in rv.centers


def test_a_missing_extra_is_named(monkeypatch):
    monkeypatch.setitem(sys.modules, "river", None)
    with pytest.raises(ImportError, match=r"pip install 'semmap\[river\]'"):
        require("river", "river")

"""OLARFDSSOM as a scikit-learn clusterer (``pip install 'semmap[sklearn]'``).

:class:`OLARFDSSOMClusterer` is a thin adapter over :class:`semmap.OLARFDSSOM`:
``fit`` / ``partial_fit`` / ``predict`` / ``fit_predict``, ``get_params`` /
``set_params``, clone-able, usable in a ``Pipeline`` and in ``GridSearchCV``
with a clustering score. ``partial_fit`` learns on-line, one row at a time in
order, exactly as :meth:`semmap.OLARFDSSOM.partial_fit`; labels are
OLARFDSSOM's cluster ids (the ids of the winning nodes), which stay with a
cluster for as long as it lives and are never reused.

Examples
--------
>>> import numpy as np
>>> from semmap.estimators.sklearn import OLARFDSSOMClusterer
>>> X = np.array([[0.0, 1.0], [0.1, 0.9], [1.0, 0.0], [0.9, 0.1]])
>>> OLARFDSSOMClusterer(a_t=0.9).fit_predict(X).tolist()
[0, 0, 1, 1]
"""
from __future__ import annotations

import numpy as np

from . import require

require("sklearn", "sklearn")

from sklearn.base import BaseEstimator, ClusterMixin  # noqa: E402
from sklearn.utils.validation import check_is_fitted, validate_data  # noqa: E402

from ..core.config import CONFIGS  # noqa: E402
from ..core.place_clustering import OLARFDSSOM  # noqa: E402

__all__ = ["OLARFDSSOMClusterer", "EXPECTED_FAILED_CHECKS"]

_A = CONFIGS["A"].olarfdssom

#: scikit-learn checks that the default estimator (configuration A) fails on
#: purpose, and why; the tests pass it to ``parametrize_with_checks(...,
#: expected_failed_checks=...)``. With ``a_t=0.6`` every check passes (tested).
EXPECTED_FAILED_CHECKS = {
    "check_clustering": (
        "configuration A's activation threshold a_t=0.988 is tuned for 18-dimensional object vectors in "
        "[0, 1]; on the check's standardized 2-D blobs it grows about 15 clusters (adjusted Rand index "
        "0.26 < 0.4), and their ids, which OLARFDSSOM never reuses, are not the consecutive 0..k-1 the "
        "check expects"
    ),
}


class OLARFDSSOMClusterer(ClusterMixin, BaseEstimator):
    """On-line subspace clustering (OLARFDSSOM) with scikit-learn's interface.

    Parameters are those of :class:`semmap.OLARFDSSOM`; the defaults are the
    published configuration A.

    Attributes
    ----------
    model_ : semmap.OLARFDSSOM
        The wrapped model (all its attributes: ``centers_``, ``relevances_``, ...).
    labels_ : ndarray of shape (n_samples,)
        Cluster ids of the rows of the last ``fit`` / ``partial_fit`` batch,
        predicted by the model after it learned them.
    cluster_ids_, cluster_centers_, relevances_ : ndarray
        Ids, centers and relevance vectors of the current clusters.
    n_features_in_ : int

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[0.0, 1.0], [0.1, 0.9], [1.0, 0.0], [0.9, 0.1]])
    >>> model = OLARFDSSOMClusterer(a_t=0.9).fit(X)
    >>> model.labels_.tolist(), model.predict([[0.05, 0.95]]).tolist()
    ([0, 0, 1, 1], [0])
    """

    def __init__(self, a_t=_A["a_t"], lp=_A["lp"], beta=_A["beta"], maxcomp=_A["maxcomp"], e_b=_A["e_b"],
                 e_n=_A["e_n"], s=_A["s"], c=_A["c"], n_max=10000, epsilon=1e-7):
        self.a_t = a_t
        self.lp = lp
        self.beta = beta
        self.maxcomp = maxcomp
        self.e_b = e_b
        self.e_n = e_n
        self.s = s
        self.c = c
        self.n_max = n_max
        self.epsilon = epsilon

    def _new_model(self) -> OLARFDSSOM:
        return OLARFDSSOM(**self.get_params())

    def fit(self, X, y=None):
        """Forget everything, then learn the rows of X in order."""
        X = validate_data(self, X, reset=True, dtype=np.float64, order="C")
        model = self._new_model()
        model.partial_fit(X)  # bad parameters raise here, before anything is replaced
        self.model_ = model
        self.labels_ = model.predict(X)
        return self

    def partial_fit(self, X, y=None):
        """Learn the rows of X in order, continuing from what was learned."""
        first = not hasattr(self, "model_")
        X = validate_data(self, X, reset=first, dtype=np.float64, order="C")
        model = self._new_model() if first else self.model_
        model.partial_fit(X)
        self.model_ = model
        self.labels_ = model.predict(X)
        return self

    def predict(self, X):
        """Cluster id of every row of X; nothing is learned."""
        check_is_fitted(self, "model_")
        X = validate_data(self, X, reset=False, dtype=np.float64, order="C")
        return self.model_.predict(X)

    @property
    def cluster_ids_(self) -> np.ndarray:
        check_is_fitted(self, "model_")
        return self.model_.cluster_ids_

    @property
    def cluster_centers_(self) -> np.ndarray:
        check_is_fitted(self, "model_")
        return self.model_.centers_

    @property
    def relevances_(self) -> np.ndarray:
        check_is_fitted(self, "model_")
        return self.model_.relevances_

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.non_deterministic = False
        tags.input_tags.allow_nan = False
        return tags

"""Summaries and tests over the repetitions of an experiment.

:func:`summarize` gives the mean and sample standard deviation of each measure
(one formula for every experiment); :func:`stat_tests` compares two samples.
The two tests are computed as :mod:`scipy.stats` does:

``scipy.stats`` takes longer to import (0.5 s and more) than the whole all-data
experiment takes to run, for two formulas: these follow scipy's own steps (its
``mannwhitneyu`` with ``method="auto"`` and ``ttest_ind_from_stats`` with ``equal_var=False``,
two-sided) with the same special functions, and fall back to scipy.stats where
scipy would use the exact distribution of U (a sample of 8 or fewer without ties).
tests/test_experiments.py checks them against scipy.stats.
"""
from __future__ import annotations

import numpy as np

__all__ = ["summarize", "mean_std", "stat_tests", "mann_whitney_u", "welch_t"]


def summarize(runs, keys) -> dict:
    """``{key_mean, key_std}`` for each of ``keys`` over ``runs`` (dicts): the mean and the
    sample standard deviation (ddof 1; 0 for a single run).

    Examples
    --------
    >>> summarize([{"a": 1.0}, {"a": 3.0}], ["a"])
    {'a_mean': 2.0, 'a_std': 1.4142135623730951}
    """
    out = {}
    for key in keys:
        v = np.array([r[key] for r in runs], dtype=float)
        out[f"{key}_mean"] = float(v.mean())
        out[f"{key}_std"] = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return out


def mean_std(x: np.ndarray) -> tuple[float, float]:
    """Mean and sample standard deviation; exactly (x[0], 0) for a constant sample, whose
    computed mean may differ from x[0] in the last bit (scipy then warns of precision loss).

    Examples
    --------
    >>> mean_std(np.array([0.1, 0.1, 0.1]))
    (0.1, 0.0)
    """
    if np.all(x == x[0]):
        return float(x[0]), 0.0
    return float(x.mean()), float(x.std(ddof=1))


def stat_tests(a, b) -> dict:
    """Mann-Whitney U and Welch's t-test of two samples (two-sided p-values).

    Examples
    --------
    >>> sorted(stat_tests(np.array([0.1, 0.2, 0.3]), np.array([0.2, 0.3, 0.4])))
    ['mannwhitney_p', 'mannwhitney_u', 'welch_t', 'welch_t_p']
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if np.all(a == a[0]) and np.all(b == b[0]):
        return {"mannwhitney_p": 1.0 if a[0] == b[0] else 0.0, "welch_t_p": 1.0 if a[0] == b[0] else 0.0}
    u, u_p = mann_whitney_u(a, b)
    # Welch's t-test from the samples' statistics: one sample may be constant (all its
    # repetitions scored the same), which the test allows (its variance is 0)
    t, t_p = welch_t(*mean_std(a), a.size, *mean_std(b), b.size)
    return {"mannwhitney_u": u, "mannwhitney_p": u_p, "welch_t": t, "welch_t_p": t_p}


def _average_ranks(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """1-based ranks (ties get their mean rank) and the size of each group of ties."""
    order = np.argsort(values, kind="mergesort")
    sorted_values = values[order]
    starts = np.flatnonzero(np.r_[True, sorted_values[1:] != sorted_values[:-1]])
    counts = np.diff(np.r_[starts, values.size])
    mean_rank = starts + (counts + 1) / 2.0  # the ranks starts+1 .. starts+counts, averaged
    ranks = np.empty(values.size)
    ranks[order] = np.repeat(mean_rank, counts)
    return ranks, counts


def mann_whitney_u(a, b) -> tuple[float, float]:
    """U statistic of ``a`` and the two-sided p-value (asymptotic, tie-corrected,
    with continuity correction), as ``scipy.stats.mannwhitneyu(a, b)``.

    Examples
    --------
    >>> u, p = mann_whitney_u(np.arange(10.0), np.arange(10.0) + 5)
    >>> u, round(p, 4)
    (12.5, 0.0051)
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    n1, n2 = a.size, b.size
    ranks, ties = _average_ranks(np.concatenate([a, b]))
    if (n1 <= 8 or n2 <= 8) and not np.any(ties > 1):  # scipy's exact distribution
        from scipy import stats

        result = stats.mannwhitneyu(a, b, alternative="two-sided")
        return float(result.statistic), float(result.pvalue)
    from scipy.special import ndtr

    u1 = np.sum(ranks[:n1]) - n1 * (n1 + 1) / 2
    u = max(u1, n1 * n2 - u1)
    n = n1 + n2
    t = ties.astype(np.float64)
    s = np.sqrt(n1 * n2 / 12 * ((n + 1) - np.sum(t ** 3 - t) / (n * (n - 1))))
    with np.errstate(divide="ignore", invalid="ignore"):  # all values tied: s = 0, as scipy
        z = (u - n1 * n2 / 2 - 0.5) / s
    return float(u1), float(np.clip(2 * ndtr(-z), 0.0, 1.0))


def welch_t(mean1: float, std1: float, n1: int, mean2: float, std2: float, n2: int) -> tuple[float, float]:
    """t statistic and two-sided p-value of Welch's t-test from the samples' means,
    sample standard deviations and sizes, as
    ``scipy.stats.ttest_ind_from_stats(..., equal_var=False)``.

    Examples
    --------
    >>> t, p = welch_t(0.6, 0.05, 30, 0.55, 0.05, 30)
    >>> round(t, 3), round(p, 4)
    (3.873, 0.0003)
    """
    from scipy.special import stdtr

    vn1, vn2 = np.float64(std1) ** 2 / n1, np.float64(std2) ** 2 / n2
    with np.errstate(divide="ignore", invalid="ignore"):
        df = (vn1 + vn2) ** 2 / (vn1 ** 2 / (n1 - 1) + vn2 ** 2 / (n2 - 1))
        if np.isnan(df):  # both variances 0: any df will do, as in scipy
            df = np.float64(1.0)
        t = (np.float64(mean1) - np.float64(mean2)) / np.sqrt(vn1 + vn2)
    return float(t), float(2 * stdtr(df, -np.abs(t)))

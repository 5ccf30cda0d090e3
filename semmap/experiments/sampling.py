"""Latin Hypercube sampling: points of the unit cube and their scaling onto parameter ranges.

One implementation for every search: ``semmap search`` (:mod:`semmap.experiments.search`)
and the tuning of the baselines (:mod:`semmap.experiments.baselines`).
"""
from __future__ import annotations

import math

import numpy as np

from ..core.config import LHS_RANGES
from ..exceptions import InputError

__all__ = ["lhs_unit", "scale", "e_n_of"]


def lhs_unit(n: int, d: int, seed: int = 0) -> np.ndarray:
    """``n`` points of a seeded Latin Hypercube in the unit cube [0, 1)^d.

    Examples
    --------
    >>> u = lhs_unit(4, 2, seed=0)
    >>> u.shape, sorted((u[:, 0] * 4).astype(int).tolist())
    ((4, 2), [0, 1, 2, 3])
    """
    from scipy.stats import qmc

    if n < 1:
        raise InputError(f"n: must be at least 1, got {n}")
    return qmc.LatinHypercube(d=d, seed=np.random.default_rng(seed)).random(n)


def scale(u: float, low, high, kind: str = "float"):
    """Point ``u`` of [0, 1) onto the range [low, high]: ``"float"`` linearly, ``"log"``
    linearly in the logarithm, ``"int"`` onto the integers low..high (each an equal share).

    Examples
    --------
    >>> scale(0.5, 0.0, 2.0), scale(0.5, 1.0, 100.0, "log"), scale(0.99, 2, 15, "int")
    (1.0, 10.000000000000002, 15)
    """
    if kind == "int":
        return int(min(high, math.floor(low + u * (high - low + 1))))
    if kind == "log":
        return float(math.exp(math.log(low) + u * (math.log(high) - math.log(low))))
    return float(low + u * (high - low))


def e_n_of(u: float, e_b: float) -> float:
    """The neighbour learning rate e_n of a sample: ``u`` of the way from its minimum to ``e_b``
    (docs/method.md, section 6: e_n is sampled as a fraction of e_b).

    Examples
    --------
    >>> e_n_of(0.5, 0.1001)  # halfway from 0.0001 to 0.1001
    0.0501
    """
    lo = LHS_RANGES["e_n"][0]
    return float(lo + u * max(e_b - lo, 0.0))

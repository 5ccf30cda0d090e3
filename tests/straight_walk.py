"""Where the map's nodes fall when a robot walks a straight line at an even step,
derived by hand from the rule of docs/method.md (section 3) and a configuration's
parameters, for the tests that check the printed output of the documentation's
examples (tests/test_readme.py, tests/test_docs.py). No test_* names here."""
from __future__ import annotations

import math

from semmap import get_config


def node_spacing(step: float, config: str = "A") -> float:
    """The distance between consecutive nodes of a straight walk in steps of ``step``.

    A sample makes a new node when its activation ``1 / (1 + d^2)`` to the nearest
    node is below ``a_t``, i.e. when it is farther than ``reach = sqrt(1/a_t - 1)``.
    Until then every sample moves the newest node ``e`` of the way towards it; the
    i-th sample past the node is ``i * step`` ahead of where the node was made, so
    after ``k - 1`` samples the node has moved forward by ``drift``, between the
    bounds below (each pull is ``e`` times a distance between ``i * step - drift``
    and ``i * step``). The k-th sample makes the next node when ``k * step - drift``
    exceeds ``reach``; the spacing is ``k * step`` when both bounds agree on k.
    """
    p = get_config(config).semmap
    reach, e = math.sqrt(1.0 / p["a_t"] - 1.0), p["e"]

    def drift(pulls: int) -> tuple[float, float]:
        upper = e * step * pulls * (pulls + 1) / 2           # each pull at most e * i * step
        return e * (step * pulls * (pulls + 1) / 2 - pulls * upper), upper

    for k in range(1, 10_000):
        upper = drift(k - 1)[1]
        if k * step - upper > reach:  # past reach however far the node moved
            assert all(j * step - drift(j - 1)[0] <= reach for j in range(1, k)), \
                "the bounds do not decide the spacing"
            return k * step
    raise AssertionError("no spacing found")


def node_xs(first: float, last: float, step: float, config: str = "A") -> list[float]:
    """x where each node is made on a walk from ``first`` to ``last`` (included)."""
    spacing = node_spacing(step, config)
    count = int(math.floor((last - first) / spacing + 1e-9)) + 1
    return [first + i * spacing for i in range(count)]

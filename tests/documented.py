"""What docs/fidelity.md reports, read from the page for the tests that pin the
reproduction to it (tests/test_reproduction.py, tests/test_no_forgetting.py and the
plausibility checks of tests/test_experiments.py and tests/test_mapper.py). No test_*
names here."""
from __future__ import annotations

import re
from pathlib import Path

from semmap.experiments import paper as ex

FIDELITY = Path(__file__).resolve().parents[1] / "docs" / "fidelity.md"
#: repetitions of the documented all-data table
REPETITIONS = 30
#: standard errors allowed where a run is compared with the documented mean: a chance of
#: about 6e-5 per number that a correct library falls outside (normal approximation)
Z = 4.0


def _table(title_start: str) -> list[list[str]]:
    """The rows (cells stripped) of the first Markdown table after the paragraph starting ``title_start``."""
    text = FIDELITY.read_text(encoding="utf-8")
    start = text.index(title_start)
    rows = []
    for line in text[start:].splitlines()[1:]:
        if line.startswith("|"):
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
        elif rows:
            break
    assert len(rows) > 2, f"no table after {title_start!r} in {FIDELITY}"
    return rows[2:]  # without the header and the |---| line


def _mean_std(cell: str) -> tuple[float, float, int]:
    """``"0.603 (0.028)"`` -> (0.603, 0.028, 3 decimals)."""
    m = re.fullmatch(r"(\d+\.(\d+)) \((\d+\.\d+)\)", cell)
    assert m, cell
    return float(m.group(1)), float(m.group(3)), len(m.group(2))


def _key(cell: str) -> str:
    return cell.replace("Saarbrücken", "Saarbrucken").replace(" / ", "/")


def documented_all_data() -> dict:
    rows = _table("All data, configuration A, 30 repetitions")
    out = {}
    for key, ce, acc, clusters, categories in rows:
        out[_key(key)] = {"ce": _mean_std(ce), "accuracy": _mean_std(acc), "clusters": _mean_std(clusters),
                          "categories": int(categories)}
    assert list(out) == [f"{a}/{b}" for a, b in ex.ALL_DATA_CONDITIONS]
    return out


def documented_comparison() -> dict:
    rows = _table("Comparison with Constante et al. (2013), configuration B")
    out = {_key(r[0]): {"accuracy": r[1], "ce": r[2], "clusters": int(r[3]), "SPMK": float(r[4]),
                        "SPACT": float(r[5]), "SPMK+SPACT": float(r[6])} for r in rows}
    assert list(out) == list(ex.COMPARISON_PAIRS)
    return out


def half_unit(printed: str) -> float:
    """Half a unit of the last digit of a printed number: the rounding it went through."""
    return 0.5 * 10.0 ** -len(printed.split(".")[1])


def within_spread(value: float, documented: tuple[float, float, int], repetitions: int) -> bool:
    """Whether the mean of ``repetitions`` runs lies within Z standard errors of the
    documented 30-repetition mean: documented = (mean, std, decimals); the standard
    error of the difference of the two means is std * sqrt(1 / repetitions + 1 / 30),
    and half a unit of the printed precision is added for the rounding of the page."""
    mean, std, decimals = documented
    tol = Z * std * (1.0 / repetitions + 1.0 / REPETITIONS) ** 0.5 + 0.5 * 10.0 ** -decimals
    return abs(value - mean) <= tol

"""Named parameter configurations and the parameter-search ranges (docs/method.md, section 6).

A configuration has two parts, ``semmap`` (the topological map, equations (1)-(7) of docs/method.md) and
``olarfdssom`` (the place clustering, equations (8)-(17)).

Examples
--------
>>> cfg = get_config("A")
>>> cfg.semmap["s_t"], cfg.olarfdssom["maxcomp"]
(5, 34.616710667)

A mapping (or JSON file) in the same nested form, or flat with ``semmap_`` /
``olarfdssom_`` prefixes, is accepted wherever a configuration name is.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ..exceptions import InputError

__all__ = ["Config", "CONFIGS", "LHS_RANGES", "get_config", "SEMMAP_KEYS", "OLARFDSSOM_KEYS"]

SEMMAP_KEYS = ("a_t", "e", "s_t", "n_max", "distance")
OLARFDSSOM_KEYS = ("a_t", "lp", "beta", "maxcomp", "e_b", "e_n", "s", "c", "n_max", "epsilon")

#: SEMMAP parameters shared by both published configurations; with them the 18
#: COLD sequences give exactly the 695 reference nodes (docs/method.md, section 5).
_SEMMAP_A_T = 0.553947076
_SEMMAP_E = 0.013933267


@dataclass(frozen=True)
class Config:
    """Parameters of one semantic mapper: ``semmap`` and ``olarfdssom`` dicts.

    Examples
    --------
    >>> cfg = Config({"a_t": 0.5, "e": 0.1, "s_t": 3}, CONFIGS["A"].olarfdssom, name="mine")
    >>> cfg.replace(semmap={"s_t": 4}).semmap["s_t"]
    4
    >>> sorted(cfg.to_dict())
    ['name', 'olarfdssom', 'semmap']
    """

    semmap: dict = field(default_factory=dict)
    olarfdssom: dict = field(default_factory=dict)
    name: str = "custom"

    def to_dict(self) -> dict:
        return {"name": self.name, "semmap": dict(self.semmap), "olarfdssom": dict(self.olarfdssom)}

    def replace(self, semmap: Mapping | None = None, olarfdssom: Mapping | None = None, name=None) -> "Config":
        return _make(
            {**self.semmap, **(semmap or {})},
            {**self.olarfdssom, **(olarfdssom or {})},
            name or self.name,
        )


def _check_number(section: str, key: str, value, lo=None, hi=None, lo_open=False, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"config {section}.{key}: expected a number, got {value!r}")
    if not math.isfinite(value):
        raise InputError(f"config {section}.{key}: must be finite, got {value!r}")
    if integer and value != int(value):
        raise InputError(f"config {section}.{key}: must be an integer, got {value!r}")
    if lo is not None and (value <= lo if lo_open else value < lo):
        raise InputError(f"config {section}.{key}: must be {'>' if lo_open else '>='} {lo}, got {value!r}")
    if hi is not None and value > hi:
        raise InputError(f"config {section}.{key}: must be <= {hi}, got {value!r}")


def validate_semmap_params(p: Mapping) -> dict:
    p = dict(p)
    unknown = set(p) - set(SEMMAP_KEYS)
    if unknown:
        raise InputError(f"config semmap: unknown parameter(s) {sorted(unknown)}")
    for k in ("a_t", "e", "s_t"):
        if k not in p:
            raise InputError(f"config semmap: missing parameter {k!r}")
    _check_number("semmap", "a_t", p["a_t"], 0.0, 1.0, lo_open=True)
    _check_number("semmap", "e", p["e"], 0.0, 1.0)
    # s_t >= 1: below it a first certainty (up to 1) would already exceed the limit
    _check_number("semmap", "s_t", p["s_t"], 1.0)
    if p.get("n_max") is not None:
        _check_number("semmap", "n_max", p["n_max"], 1, integer=True)
        p["n_max"] = int(p["n_max"])
    if p.get("distance", "squared") not in ("squared", "euclidean"):
        raise InputError(f"config semmap.distance: 'squared' or 'euclidean', got {p['distance']!r}")
    if float(p["s_t"]).is_integer():
        p["s_t"] = int(p["s_t"])
    return p


def validate_olarfdssom_params(p: Mapping) -> dict:
    p = dict(p)
    unknown = set(p) - set(OLARFDSSOM_KEYS)
    if unknown:
        raise InputError(f"config olarfdssom: unknown parameter(s) {sorted(unknown)}")
    for k in ("a_t", "lp", "beta", "maxcomp", "e_b", "e_n", "s", "c"):
        if k not in p:
            raise InputError(f"config olarfdssom: missing parameter {k!r}")
    _check_number("olarfdssom", "a_t", p["a_t"], 0.0, 1.0)
    _check_number("olarfdssom", "lp", p["lp"], 0.0, 1.0)
    _check_number("olarfdssom", "beta", p["beta"], 0.0, 1.0)
    _check_number("olarfdssom", "maxcomp", p["maxcomp"], 0.0, lo_open=True)
    _check_number("olarfdssom", "e_b", p["e_b"], 0.0, 1.0)
    _check_number("olarfdssom", "e_n", p["e_n"], 0.0, 1.0)
    _check_number("olarfdssom", "s", p["s"], 0.0, lo_open=True)
    _check_number("olarfdssom", "c", p["c"], 0.0)
    if p.get("n_max") is not None:
        _check_number("olarfdssom", "n_max", p["n_max"], 1, integer=True)
        p["n_max"] = int(p["n_max"])
    if p.get("epsilon") is not None:
        _check_number("olarfdssom", "epsilon", p["epsilon"], 0.0)
    return p


def _make(semmap: Mapping, olarfdssom: Mapping, name: str) -> Config:
    return Config(validate_semmap_params(semmap), validate_olarfdssom_params(olarfdssom), name)


CONFIGS: dict[str, Config] = {
    "A": _make(
        {"a_t": _SEMMAP_A_T, "e": _SEMMAP_E, "s_t": 5},
        {
            "a_t": 0.987982820, "lp": 0.191412335, "beta": 0.016263271, "maxcomp": 34.616710667,
            "e_b": 0.011776426, "e_n": 0.007630646, "s": 0.078087203, "c": 0.030168021,
        },
        "A",
    ),
    "B": _make(
        {"a_t": _SEMMAP_A_T, "e": _SEMMAP_E, "s_t": 7},
        {
            "a_t": 0.9668, "lp": 0.1414, "beta": 0.0532, "maxcomp": 89,
            "e_b": 0.0436, "e_n": 0.0109, "s": 0.0453, "c": 0.1108,
        },
        "B",
    ),
}

#: Latin Hypercube ranges (docs/method.md, section 6): (min, max). ``e_n`` is sampled as a fraction
#: of ``e_b`` (its range is [0.0001, e_b]); ``s_t`` is an integer.
LHS_RANGES: dict[str, tuple[float, float]] = {
    "a_t": (0.8, 0.999),
    "lp": (0.01, 0.2),
    "beta": (0.001, 0.1),
    "maxcomp": (5.0, 150.0),
    "e_b": (0.001, 0.2),
    "e_n": (0.0001, 1.0),  # upper bound is e_b
    "s": (0.01, 0.1),
    "c": (0.0, 0.5),
    "s_t": (2, 15),
}


def get_config(config: "str | Mapping | Config | Path | None" = "A") -> Config:
    """Resolve a configuration: ``"A"``/``"B"``, a :class:`Config`, a mapping, or a JSON file path.

    Examples
    --------
    >>> get_config("B").semmap["s_t"]
    7
    >>> get_config({"base": "A", "olarfdssom": {"a_t": 0.99}}).olarfdssom["a_t"]
    0.99
    >>> get_config("Z")
    Traceback (most recent call last):
    ...
    semmap.exceptions.InputError: unknown configuration 'Z': not one of ['A', 'B'] nor a file
    """
    if config is None:
        config = "A"
    if isinstance(config, Config):
        return config
    if isinstance(config, str) and config.upper() in CONFIGS and not Path(config).is_file():
        return CONFIGS[config.upper()]
    if isinstance(config, (str, Path)):
        path = Path(config)
        if not path.is_file():
            raise InputError(f"unknown configuration {str(config)!r}: not one of {sorted(CONFIGS)} nor a file")
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise InputError(f"configuration file {path}: not valid JSON ({exc})") from None
        if not isinstance(data, Mapping):
            raise InputError(f"configuration file {path}: expected a JSON object")
        return _from_mapping(data, name=str(data.get("name", path.stem)))
    if isinstance(config, Mapping):
        return _from_mapping(config, name=str(config.get("name", "custom")))
    raise InputError(f"configuration: expected a name, mapping or file, got {type(config).__name__}")


def _from_mapping(data: Mapping[str, Any], name: str) -> Config:
    data = dict(data)
    if "config" in data and isinstance(data["config"], Mapping):  # a search result file
        data = dict(data["config"])
    base = data.pop("base", None)
    data.pop("name", None)
    data.pop("search", None)  # provenance written by `semmap search`
    data.pop("description", None)
    sem = dict(data.pop("semmap", {}) or {})
    som = dict(data.pop("olarfdssom", {}) or {})
    for key in list(data):
        if key.startswith("semmap_"):
            sem[key[len("semmap_"):]] = data.pop(key)
        elif key.startswith("olarfdssom_"):
            som[key[len("olarfdssom_"):]] = data.pop(key)
    if data:
        raise InputError(f"configuration: unknown key(s) {sorted(data)}")
    if base is not None:
        return get_config(base).replace(sem, som, name)
    return _make(sem, som, name)

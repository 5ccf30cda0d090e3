"""semmap.core.palette: 20 colours that stay apart (CIEDE2000), the first seven also for
simulated protanopia and deuteranopia; fixed colours per name; one colour per category
in a view."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from semmap.core.palette import (
    CATEGORY_COLORS,
    EXTRA_COLORS,
    PALETTE,
    category_color,
    category_colors,
    cluster_colors,
    hex_to_rgb,
)

# Machado, Oliveira & Fernandes (2009), severity 1.0, on linear RGB
PROTANOPIA = np.array([[0.152286, 1.052583, -0.204868], [0.114503, 0.786281, 0.099216],
                       [-0.003882, -0.048116, 1.051998]])
DEUTERANOPIA = np.array([[0.367322, 0.860646, -0.227968], [0.280085, 0.672501, 0.047413],
                         [-0.011820, 0.042940, 0.968881]])


def linear_rgb(color: str) -> np.ndarray:
    c = np.array(hex_to_rgb(color))
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def lab(rgb_linear: np.ndarray) -> tuple[float, float, float]:
    """CIE L*a*b* (D65) of a linear sRGB colour."""
    m = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
    xyz = m @ np.clip(rgb_linear, 0.0, 1.0) / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return 116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])


def ciede2000(lab1, lab2) -> float:
    """CIEDE2000 colour difference (Sharma, Wu & Dalal 2005, equations 1-22)."""
    (l1, a1, b1), (l2, a2, b2) = lab1, lab2
    c_mean = (math.hypot(a1, b1) + math.hypot(a2, b2)) / 2
    g = 0.5 * (1 - math.sqrt(c_mean ** 7 / (c_mean ** 7 + 25 ** 7)))
    a1p, a2p = (1 + g) * a1, (1 + g) * a2
    c1p, c2p = math.hypot(a1p, b1), math.hypot(a2p, b2)
    h1p = math.degrees(math.atan2(b1, a1p)) % 360
    h2p = math.degrees(math.atan2(b2, a2p)) % 360
    dlp, dcp = l2 - l1, c2p - c1p
    if c1p * c2p == 0:
        dhp = 0.0
    else:
        dhp = h2p - h1p
        dhp -= 360 if dhp > 180 else -360 if dhp < -180 else 0
    dhp_big = 2 * math.sqrt(c1p * c2p) * math.sin(math.radians(dhp / 2))
    lp_mean, cp_mean = (l1 + l2) / 2, (c1p + c2p) / 2
    if c1p * c2p == 0:
        hp_mean = h1p + h2p
    elif abs(h1p - h2p) <= 180:
        hp_mean = (h1p + h2p) / 2
    else:
        hp_mean = (h1p + h2p + (360 if h1p + h2p < 360 else -360)) / 2
    t = (1 - 0.17 * math.cos(math.radians(hp_mean - 30)) + 0.24 * math.cos(math.radians(2 * hp_mean))
         + 0.32 * math.cos(math.radians(3 * hp_mean + 6)) - 0.20 * math.cos(math.radians(4 * hp_mean - 63)))
    d_theta = 30 * math.exp(-(((hp_mean - 275) / 25) ** 2))
    r_c = 2 * math.sqrt(cp_mean ** 7 / (cp_mean ** 7 + 25 ** 7))
    s_l = 1 + 0.015 * (lp_mean - 50) ** 2 / math.sqrt(20 + (lp_mean - 50) ** 2)
    s_c, s_h = 1 + 0.045 * cp_mean, 1 + 0.015 * cp_mean * t
    r_t = -math.sin(math.radians(2 * d_theta)) * r_c
    return math.sqrt((dlp / s_l) ** 2 + (dcp / s_c) ** 2 + (dhp_big / s_h) ** 2
                     + r_t * (dcp / s_c) * (dhp_big / s_h))


def smallest_difference(colors, vision=None) -> float:
    labs = [lab(linear_rgb(c) if vision is None else vision @ linear_rgb(c)) for c in colors]
    return min(ciede2000(a, b) for a, b in itertools.combinations(labs, 2))


def test_ciede2000_against_published_pairs():
    # pairs 1, 7 and 17 of Sharma, Wu & Dalal's test data
    assert ciede2000((50.0, 2.6772, -79.7751), (50.0, 0.0, -82.7485)) == pytest.approx(2.0425, abs=1e-4)
    assert ciede2000((50.0, 0.0, 0.0), (50.0, -1.0, 2.0)) == pytest.approx(2.3669, abs=1e-4)
    assert ciede2000((50.0, 2.5, 0.0), (73.0, 25.0, -18.0)) == pytest.approx(27.1492, abs=1e-4)


def test_twenty_colours_that_stay_apart():
    assert len(PALETTE) >= 20 and len(set(PALETTE)) == len(PALETTE)
    assert smallest_difference(PALETTE) >= 11.0


def test_the_first_seven_stay_apart_for_colour_blind_viewers():
    for vision in (PROTANOPIA, DEUTERANOPIA):
        assert smallest_difference(PALETTE[:7], vision) >= 10.0


def test_fixed_and_extra_colours_are_the_palette():
    assert set(CATEGORY_COLORS.values()) | set(EXTRA_COLORS) == set(PALETTE)
    assert len(set(CATEGORY_COLORS.values())) == len(CATEGORY_COLORS)
    assert not set(CATEGORY_COLORS.values()) & set(EXTRA_COLORS)


def test_names_of_one_view_get_different_colours():
    names = ["corridor", "kitchen"] + [f"category {i}" for i in range(18)]
    colors = category_colors(names)
    assert len(set(colors.values())) == 20
    assert colors["kitchen"] == category_color("kitchen") == CATEGORY_COLORS["kitchen"]
    assert category_color("bathroom (inferred)") == CATEGORY_COLORS["bathroom"]


def test_unnamed_clusters_get_the_colours_no_name_uses():
    colors = cluster_colors(range(100, 120), {105: "kitchen"})
    assert len(set(colors.values())) == 20 and colors[105] == CATEGORY_COLORS["kitchen"]
    assert cluster_colors([3, 1, 2]) == cluster_colors([1, 2, 3])

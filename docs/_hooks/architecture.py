"""MkDocs hook: the picture of semmap's layers on docs/architecture.md, drawn from the code.

The page holds the marker ``<!-- semmap-layers -->``; at build time it is replaced
by an SVG drawn from the import graph of the checked-out package (read by grimp,
the graph library of import-linter, which ``make test`` runs on the same layers):
one row per layer of ``pyproject.toml``'s first contract, one box per part of a
layer with its modules and lines, and one arrow per pair of parts that import
each other, as thick as the number of modules that do. Nothing is drawn by hand,
so the picture cannot drift from the code; ``layers_svg()`` is what
``tests/test_docs.py`` checks.
"""
from __future__ import annotations

import html
import math
import sys
import tomllib
from pathlib import Path

MARKER = "<!-- semmap-layers -->"

_ROOT = Path(__file__).resolve().parents[2]
if str(_ROOT) not in sys.path:  # draw the checked-out semmap, not another install
    sys.path.insert(0, str(_ROOT))

WIDTH = 1000
ROW = 74
GAP = 56
PAD = 12
#: what every layer uses: drawn as the ground, without arrows
GROUND = "semmap.exceptions"


def layers() -> list[list[str]]:
    """The parts of each layer of the first import contract of pyproject.toml, top first."""
    config = tomllib.loads((_ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"][0]
    return [[p.strip() for p in layer.replace(":", "|").split("|")] for layer in config["layers"]]


def _part_of(module: str, parts: list[str]) -> str | None:
    best = None
    for part in parts:
        if (module == part or module.startswith(part + ".")) and (best is None or len(part) > len(best)):
            best = part
    return best


def _lines(module: str) -> int:
    rel = Path(*module.split(".")[1:])
    path = _ROOT / "semmap" / rel
    files = sorted(path.rglob("*.py")) if path.is_dir() else [path.with_suffix(".py")]
    return sum(len(f.read_text(encoding="utf-8").splitlines()) for f in files if f.is_file())


def dependencies() -> dict[tuple[str, str], int]:
    """(importing part, imported part) -> how many modules of the first import the second."""
    import grimp

    graph = grimp.build_graph("semmap")
    parts = [p for layer in layers() for p in layer]
    pairs: dict[tuple[str, str], set] = {}
    for module in graph.modules:
        a = _part_of(module, parts)
        if a is None:
            continue
        for imported in graph.find_modules_directly_imported_by(module):
            b = _part_of(imported, parts)
            if b is not None and b != a:
                pairs.setdefault((a, b), set()).add(module)
    return {pair: len(modules) for pair, modules in pairs.items()}


def _children(part: str) -> list[str]:
    path = _ROOT / "semmap" / Path(*part.split(".")[1:])
    if not path.is_dir():
        return []
    names = [p.stem for p in sorted(path.glob("*.py")) if p.stem != "__init__"]
    names += [p.name + "/" for p in sorted(path.iterdir()) if p.is_dir() and (p / "__init__.py").is_file()]
    return names


def _wrap(words: list[str], per_line: int) -> list[str]:
    lines, line = [], ""
    for word in words:
        candidate = f"{line}  {word}" if line else word
        if len(candidate) > per_line and line:
            lines.append(line)
            line = word
        else:
            line = candidate
    return lines + ([line] if line else [])


def layers_svg() -> str:
    """The SVG (see the module docstring): on the left the layers, top first, each
    part with its modules; on the right who imports whom, a row per importing part
    and a column per imported one, each cell the number of modules that import it.
    Every import runs downward, so every cell stands below the diagonal; an upward
    one (which would fail ``make test``) is drawn red."""
    rows = layers()
    deps = dependencies()
    order = [p for row in rows for p in row]
    short = {p: p.removeprefix("semmap.") for p in order}
    left_w, row_h, gap = 470, 64, 10
    height = PAD * 2 + len(rows) * (row_h + gap)
    cell = min(34, (WIDTH - left_w - 3 * PAD - 150) / len(order))
    mx, my = left_w + 2 * PAD + 92, PAD + 96
    height = max(height, my + cell * len(order) + PAD + 20)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {WIDTH} {height:.0f}" width="100%" '
           'role="img" aria-label="semmap\'s layers and the imports between them" font-family="sans-serif">']
    for r, row in enumerate(rows):
        y = PAD + r * (row_h + gap)
        width = (left_w - (len(row) - 1) * 6) / len(row)
        for k, part in enumerate(row):
            x = PAD + k * (width + 6)
            out.append(f'<rect x="{x:.0f}" y="{y}" width="{width:.0f}" height="{row_h}" rx="7" fill="#eef3fb" '
                       'stroke="#1f4e9c" stroke-width="1.1"/>')
            out.append(f'<text x="{x + 8:.0f}" y="{y + 18}" font-size="13" font-weight="bold" fill="#1f2d3d">'
                       f'{html.escape(short[part])}</text>')
            out.append(f'<text x="{x + width - 8:.0f}" y="{y + row_h - 7}" font-size="10" fill="#5b6b7f" '
                       f'text-anchor="end">{_lines(part)} lines</text>')
            words = _children(part) if part != GROUND else ["what every layer raises"]
            for i, text in enumerate(_wrap(words, max(int((width - 16) / 5.6), 8))[:2]):
                out.append(f'<text x="{x + 8:.0f}" y="{y + 33 + 12 * i}" font-size="10" fill="#33475b">'
                           f'{html.escape(text)}</text>')
    out.append(f'<text x="{mx:.0f}" y="{PAD + 12}" font-size="12" fill="#1f2d3d">imported part</text>')
    out.append(f'<text x="{mx - 96:.0f}" y="{my - 6:.0f}" font-size="12" fill="#1f2d3d">importing part</text>')
    for k, part in enumerate(order):
        cx = mx + k * cell + cell / 2
        out.append(f'<text transform="translate({cx + 4:.0f},{my - 6:.0f}) rotate(-55)" font-size="11" '
                   f'fill="#33475b">{html.escape(short[part])}</text>')
        out.append(f'<text x="{mx - 6:.0f}" y="{my + k * cell + cell / 2 + 4:.0f}" font-size="11" '
                   f'fill="#33475b" text-anchor="end">{html.escape(short[part])}</text>')
    top = max(deps.values(), default=1)
    for i, a in enumerate(order):
        for k, b in enumerate(order):
            x, y = mx + k * cell, my + i * cell
            n = deps.get((a, b), 0)
            upward = n and k <= i
            if a == b:
                fill = "#d9dee5"
            elif n:
                fill = "#d62728" if upward else f"rgba(31,78,156,{0.18 + 0.72 * math.sqrt(n / top):.2f})"
            else:
                fill = "#ffffff"
            out.append(f'<rect x="{x:.1f}" y="{y:.1f}" width="{cell:.1f}" height="{cell:.1f}" fill="{fill}" '
                       'stroke="#c5ccd6" stroke-width="0.6">'
                       + (f'<title>{html.escape(a)} imports {html.escape(b)}: {n} module{"s" * (n != 1)}</title>'
                          if n else "") + '</rect>')
            if n:
                out.append(f'<text x="{x + cell / 2:.1f}" y="{y + cell / 2 + 4:.1f}" font-size="11" '
                           f'text-anchor="middle" fill="{"#ffffff" if n / top > 0.35 or upward else "#1f2d3d"}">'
                           f'{n}</text>')
    out.append("</svg>")
    return "\n".join(out)


def dependency_table() -> str:
    """Markdown: every pair of parts that import each other, with how many modules do."""
    rows = ["| importing | imported | modules |", "|---|---|---|"]
    order = [p for layer in layers() for p in layer]
    for (a, b), n in sorted(dependencies().items(), key=lambda kv: (order.index(kv[0][0]), order.index(kv[0][1]))):
        rows.append(f"| `{a}` | `{b}` | {n} |")
    return "\n".join(rows)


def on_page_markdown(markdown: str, page, config, files) -> str:
    if MARKER in markdown:
        # one raw block (a div, no blank line) that Markdown leaves as it is
        picture = '<div class="semmap-layers">' + layers_svg().replace("\n", "") + "</div>"
        markdown = markdown.replace(MARKER, picture)
    return markdown

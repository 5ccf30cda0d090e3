"""MkDocs hook: the command-line reference, generated from semmap's own parser.

``docs/reference/cli.md`` holds the marker ``<!-- semmap-cli -->``; at build time it is
replaced by the help of ``semmap`` and of every subcommand, as ``semmap ... --help``
prints it, so the page cannot drift from the code. ``cli_markdown()`` is also what
``tests/test_docs.py`` checks.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

MARKER = "<!-- semmap-cli -->"
#: Help is formatted at this width whatever the terminal building the site.
WIDTH = 90

_ROOT = Path(__file__).resolve().parents[2]
if str(_ROOT) not in sys.path:  # document the checked-out semmap, not another install
    sys.path.insert(0, str(_ROOT))


def _subcommands(parser: argparse.ArgumentParser):
    """(name, one-line help, parser) of each subcommand, in the order they were added."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                yield name, helps.get(name), sub


def _sections(parser: argparse.ArgumentParser, depth: int):
    yield parser, None, depth
    for _name, summary, sub in _subcommands(parser):
        for item in _sections(sub, depth + 1):
            yield (item[0], summary, item[2]) if item[0] is sub else item


def cli_markdown() -> str:
    """Markdown of ``semmap --help`` and of every subcommand's ``--help``."""
    from semmap.cli import build_parser

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(WIDTH + 2)  # argparse wraps at COLUMNS - 2
    try:
        parts = []
        for parser, summary, depth in _sections(build_parser(), 0):
            parts.append(f"{'#' * min(depth + 2, 4)} `{parser.prog}`\n")
            if summary:
                parts.append(f"{summary[0].upper()}{summary[1:]}.\n")
            parts.append(f"```text\n{parser.format_help().rstrip()}\n```\n")
        return "\n".join(parts)
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


def on_page_markdown(markdown, page, config, files):
    if MARKER in markdown:
        return markdown.replace(MARKER, cli_markdown())
    return markdown

"""``semmap search``: the Latin Hypercube parameter search."""
from __future__ import annotations

from pathlib import Path

from .common import echo


def cmd_search(args) -> int:
    from ..experiments.search import run_search
    from ..reporting.tables import search_table

    out = Path(args.out)
    records = run_search(out, samples=args.samples, repetitions=args.repetitions, seed=args.seed,
                         data_dir=args.data, workers=args.workers, scheduler=args.scheduler)
    echo(search_table(records, args.repetitions))
    echo(f"wrote {out / 'results.csv'} and {out / 'best.json'} (use it with --config {out / 'best.json'})")
    return 0

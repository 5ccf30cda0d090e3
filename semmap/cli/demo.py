"""``semmap demo``: the whole pipeline on simulated buildings."""
from __future__ import annotations

import contextlib
from pathlib import Path

from ..exceptions import InputError
from .common import echo
from .live import end_live, following, live_outputs, viewer_outputs

#: Samples per second of the demo's replay while a page or a viewer follows it (a tour in a few seconds).
DEMO_LIVE_RATE = 1500.0


def cmd_demo(args) -> int:
    from ..tools.demo import run_demo

    if args.buildings < 1:
        raise InputError(f"--buildings: must be at least 1, got {args.buildings}")
    if args.runs < 1:
        raise InputError(f"--runs: must be at least 1, got {args.runs}")
    if args.rate is not None and args.rate < 0:
        raise InputError(f"--rate: must be a number of samples per second, or 0 for full speed; got {args.rate}")
    with contextlib.ExitStack() as stack:
        page = live_outputs(args, Path(args.out) / "model.semmap", "semmap demo --serve", stack)
        viewers = viewer_outputs(args)
        outputs = page + viewers
        rate = args.rate if args.rate is not None else (DEMO_LIVE_RATE if outputs else None)
        with following(viewers):
            run_demo(seed=args.seed, buildings=args.buildings, runs=args.runs, out=args.out, config=args.config,
                     figures=not args.no_figures, echo=echo, outputs=outputs, rate=rate or None)
        end_live(page, viewers)
    return 0

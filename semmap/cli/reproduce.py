"""``semmap reproduce``: the published evaluation, the baselines and the categorizer research."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from .. import __version__
from ..exceptions import InputError
from ..tools.figures import FigureProcess, save_figure
from .common import echo

EXPERIMENTS = ("topology", "comparison", "all-data", "over-time", "naming")


#: research experiments, run only when named (not part of "all")
RESEARCH = ("categorizer",)


def cmd_reproduce(args) -> int:
    wanted = EXPERIMENTS if args.experiment == "all" else (args.experiment,)
    if args.experiment != "baselines" and (args.tune or args.quick or args.tuned):
        raise InputError("--tune, --quick and --tuned belong to `semmap reproduce baselines`")
    if args.experiment == "baselines" and args.config is not None:
        raise InputError("reproduce baselines: every method sees configuration A's node streams; drop --config")
    if args.repetitions < 1:
        raise InputError(f"--repetitions: must be at least 1, got {args.repetitions}")
    if args.screen and args.experiment != "categorizer":
        raise InputError("--screen belongs to `semmap reproduce categorizer`")
    out = Path(args.out)
    t0 = time.perf_counter()
    # before anything is imported here: the figures' process (its matplotlib import and
    # drawing) is the longest part of a short reproduction, and every import of this
    # process it waited for would add to the command's length
    maps = FigureProcess(out, () if args.no_figures else
                          [f for f, experiment in MAP_FIGURES.items() if experiment in wanted])
    try:
        from ..core.config import get_config
        from ..experiments import protocol
        from ..io.cold import cold_data_dir, load_cold
        from ..reporting import report

        cfg = get_config(args.config or "A")
        cmp_cfg = get_config(args.config or "B")
        data_dir = cold_data_dir(args.data)
        sequences = {s.name: s for s in load_cold(data_dir, origin="--data")}
        cache = protocol.MapCache(sequences)
        out.mkdir(parents=True, exist_ok=True)
        if maps.which:
            maps.send(_map_figure_inputs(cache, cfg, args.seed, maps.which))
        figures = {}
        results = {"semmap_version": __version__, "seed": args.seed, "config": cfg.to_dict(),
                   "data": {"checksums": protocol.data_checksums(data_dir)}}
        _reproduce(args, wanted, cache, cfg, cmp_cfg, out, results, figures, data_dir)
        figures.update(maps.finish())
    finally:
        maps.close()  # stops it if this command failed or was interrupted
    if not args.no_figures and "over_time" in results:
        figures.update(_over_time_figure(out, results))
    (out / "results.json").write_text(json.dumps(results, indent=1, sort_keys=True))
    report.write(out, report.markdown(results, figures, sequences=list(sequences.values())))
    echo(f"wrote {out / 'results.json'} and {out / 'report.md'} ({time.perf_counter() - t0:.1f} s)")
    return 0


def _reproduce(args, wanted, cache, cfg, cmp_cfg, out: Path, results: dict, figures: dict, data_dir) -> None:
    """The experiments of `semmap reproduce`, each printed as it ends, into ``results``."""
    from ..experiments import paper as ex
    from ..experiments import protocol
    from ..reporting import tables

    if set(wanted) - {"topology"}:
        from ..core.metrics import SCORE_DEFINITION

        echo(f"Scores: accuracy = share of nodes whose cluster stands for their true category; {SCORE_DEFINITION}.")
        echo()
    if "topology" in wanted:
        results["topology"] = ex.topology(cache, cfg)
        echo("Topology (SEMMAP, %s)" % cfg.name)
        echo(tables.topology_table(results["topology"]))
        echo()
    if "comparison" in wanted:
        results["comparison_config"] = cmp_cfg.to_dict()
        results["comparison"] = ex.comparison(cache, cmp_cfg)
        echo(f"Comparison with Constante et al. 2013 (config {cmp_cfg.name})")
        echo(tables.comparison_table(results["comparison"]))
        echo()
    if "all-data" in wanted:
        bar = None
        if sys.stderr.isatty():  # tqdm shows nothing elsewhere: not worth its import there
            from tqdm import tqdm

            bar = tqdm(total=args.repetitions * len(protocol.ALL_DATA_CONDITIONS), desc="all-data", unit="run",
                       file=sys.stderr)
        try:
            results["all_data"] = ex.all_data(cache, cfg, args.repetitions, args.seed, progress=bar)
        finally:
            if bar is not None:
                bar.close()
        echo(f"All data (config {cfg.name}, {args.repetitions} repetitions)")
        echo(tables.all_data_table(results["all_data"]))
        if results["all_data"]["tests"]:
            echo(tables.tests_table(results["all_data"]))
        echo()
    if "over-time" in wanted:
        results["over_time"] = ex.over_time(cache, cfg, args.seed)
        echo(f"Over time (config {cfg.name})")
        echo(tables.over_time_table(results["over_time"]))
        echo()
    if "naming" in wanted:
        from tqdm import tqdm

        from ..experiments import naming
        from ..io.cold import cold_data_dir
        from ..reporting.naming_tables import naming_tables

        with tqdm(total=naming.naming_steps(args.repetitions), desc="naming", unit="job", disable=None,
                  file=sys.stderr) as bar:
            results["naming"] = naming.naming(cache, cfg, args.repetitions, args.seed, progress=bar,
                                              workers=args.workers, data_dir=cold_data_dir(args.data))
        echo(f"Naming (config {cfg.name}, {args.repetitions} repetitions): a person names B places, semmap names "
             "the rest")
        echo(naming_tables(results["naming"]))
        echo()
    if "baselines" in wanted:
        results["baselines"], baseline_figures = reproduce_baselines(args, out)
        figures.update(baseline_figures)
        echo()
    if "categorizer" in wanted:
        from tqdm import tqdm

        from ..experiments import research
        from ..experiments.baselines.methods import BASELINES
        from ..experiments.baselines.store import RunStore
        from ..reporting import research_tables

        # local worker processes (or Dask) for the repetitions; the same numbers as in one process
        with research.Runner(cache, cfg, args.seed, workers=args.workers, scheduler=args.scheduler,
                             data_dir=data_dir) as runner:
            if args.screen:  # the screening alone: every idea on the training conditions
                with tqdm(total=research.screen_steps(), desc="screening", unit="step", disable=None,
                          file=sys.stderr) as bar:
                    results["categorizer_screen"] = research.screen(cache, cfg, args.repetitions, args.seed, bar,
                                                                    runner=runner)
                echo(f"Categorizer screening (config {cfg.name}, {args.repetitions} repetitions, training "
                       "conditions only)")
                echo(research_tables.screening_tables(results["categorizer_screen"]))
            else:
                # the screening's steps, then per condition the paper, the candidate and the baselines;
                # tune() adds its grid's
                steps = research.screen_steps() + 3 * len(protocol.ALL_DATA_CONDITIONS)
                store = RunStore()
                before = len(store)
                with tqdm(total=steps, desc="categorizer", unit="step", disable=None, file=sys.stderr) as bar:
                    results["categorizer"] = research.categorizer_experiment(cache, cfg, repetitions=args.repetitions,
                                                                             seed=args.seed, progress=bar, runner=runner)
                echo(f"Categorizer (config {cfg.name}, {args.repetitions} repetitions)")
                if any(v["best_baseline"] for v in results["categorizer"]["conditions"].values()):
                    trained = len(store) - before
                    asked = len(BASELINES) * len(protocol.ALL_DATA_CONDITIONS) * args.repetitions
                    echo(f"baselines: {asked - trained} of {asked} runs read from {store.folder}, "
                         f"{trained} trained and kept there")
                echo(research_tables.categorizer_tables(results["categorizer"]))
        echo()


MAP_FIGURES = {"topological_map": "topology", "semantic_map": "all-data"}  # figure -> experiment it shows


FIGURE_SEQUENCE = "freiburg_2_cloudy_1"


def _map_figure_inputs(cache, cfg, seed: int, which) -> dict:
    """What the map figures of the reproduction show, ``{figure: (plot function,
    keyword arguments)}``: the topological map and the semantic map of one sequence,
    which need no experiment's results."""
    from ..experiments import protocol
    from ..io.cold import category_names

    inputs = {}
    name = FIGURE_SEQUENCE
    seq = cache.sequences[name]
    built = cache.get(name, cfg.semmap)
    if "topological_map" in which:
        inputs["topological_map"] = ("plot_topological_map", {
            "centers": built.centers, "edges": built.edges, "trajectory": seq.positions,
            "title": f"SEMMAP topological map, {name}"})
    if "semantic_map" in which:
        # the model of the first Both/Freiburg repetition, trained as in all_data_run
        train, test = protocol.ALL_DATA_CONDITIONS[0]
        som = protocol.train_condition(cache, cfg, 0, 0, seed)
        inputs["semantic_map"] = ("plot_semantic_map", {
            "centers": built.centers, "edges": built.edges, "found": som.predict(built.node_objects),
            "true": seq.node_categories, "category_names": category_names(), "trajectory": seq.positions,
            "title": f"Semantic map of {name} (trained on {train}, repetition 1)"})
    return inputs


def _over_time_figure(out: Path, results: dict) -> dict:
    from ..reporting import plots as plot

    rows = results["over_time"]["sequences"]
    fig = plot.plot_over_time([r["name"] for r in rows], [r["ce_after_own"] for r in rows],
                              [r["ce_after_all"] for r in rows], [r["accuracy_after_own"] for r in rows],
                              [r["accuracy_after_all"] for r in rows],
                              tolerance=results["over_time"]["similar_tolerance"])
    save_figure(fig, out / "over_time.png")
    return {"over_time": "over_time.png"}


def reproduce_baselines(args, out: Path) -> tuple[dict, dict]:
    """``semmap reproduce baselines``: tune if asked, evaluate, draw; returns
    (the ``baselines`` part of results.json, figures)."""
    from ..estimators import require
    from ..experiments.baselines import QUICK_BUDGET, TUNED_PATH, evaluate, load_tuned, tune
    from ..experiments.baselines.store import RunStore
    from ..reporting.tables import baselines_table

    for module, extra in (("river", "river"), ("sklearn", "sklearn")):
        try:
            require(module, extra)
        except ImportError as exc:
            raise InputError(str(exc)) from None
    repetitions = 3 if args.quick and args.repetitions == 30 else args.repetitions
    if args.tune:
        budget = QUICK_BUDGET if args.quick else {"samples": args.samples, "repetitions": args.tune_repetitions}
        tuned = tune(out, samples=budget["samples"], repetitions=budget["repetitions"], seed=args.seed,
                     data_dir=args.data, workers=args.workers, scheduler=args.scheduler)
        echo(f"tuned every method with {budget['samples']} samples x {budget['repetitions']} repetitions: "
             f"{out / 'tuned.json'} (copy it to {TUNED_PATH} to ship it)")
    else:
        tuned = load_tuned(args.tuned)
    t0 = time.perf_counter()
    store = RunStore()
    before = len(store)
    res = evaluate(tuned, repetitions, args.seed, args.data, args.workers, args.scheduler)
    res["seconds"] = time.perf_counter() - t0
    echo(f"Baselines (all-data protocol, {repetitions} repetitions, {res['seconds']:.0f} s)")
    echo(f"kept the stock clusterers' trained runs in {store.folder} for `semmap reproduce categorizer` "
         f"({len(store) - before} new)")
    echo(baselines_table(res))
    figures = {}
    if not args.no_figures:
        from ..reporting.plots import plot_baselines

        plot_baselines(res, out / "baselines.png")
        figures["baselines"] = "baselines.png"
    return res, figures

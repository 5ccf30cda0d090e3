"""The ``semmap`` command line.

    semmap demo                      the full pipeline on simulated buildings
    semmap reproduce [EXPERIMENT]    the published evaluation on COLD-semCTG
    semmap search                    Latin Hypercube parameter search
    semmap map                       a semantic map from your robot's recordings
    semmap recognize INPUT --out F   the recognized objects of a recording, to map many times
    semmap serve MODEL               the semantic map in a web page, where a person names places
    semmap export MODEL              a saved map for Foxglove (MCAP) or RViz (ROS 2 bag)
    semmap show | label | query      what a saved model holds, name its categories, ask it the way
    semmap data download cold        fetch the COLD-semCTG files into the user cache
"""
from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
import time
from pathlib import Path

from ._version import __version__
from .exceptions import InputError

EXPERIMENTS = ("topology", "comparison", "all-data", "over-time", "naming")
#: research experiments, run only when named (not part of "all")
RESEARCH = ("categorizer",)
#: Seconds a command waits for another holder of a model file (e.g. a second `semmap label`).
LOCK_WAIT = 10.0


def _add_config(p: argparse.ArgumentParser, default: str | None = "A") -> None:
    p.add_argument("--config", default=default, metavar="A|B|FILE",
                   help="parameter configuration: A or B (the published ones) or a JSON file" +
                        (f" (default: {default})" if default else ""))


def _add_foxglove(p: argparse.ArgumentParser) -> None:
    p.add_argument("--foxglove", action="store_true",
                   help="stream the map live to Foxglove (WebSocket on 127.0.0.1; Ctrl-C to stop)")
    p.add_argument("--port", type=int, default=8765, help="port of --foxglove (default 8765)")


def _add_wait(p: argparse.ArgumentParser) -> None:
    p.add_argument("--wait", type=float, default=LOCK_WAIT, metavar="S",
                   help=f"seconds to wait while another process changes the model file (default {LOCK_WAIT:g})")


def _print(text: str = "") -> None:
    print(text, flush=True)


class _Parser(argparse.ArgumentParser):
    """argparse with every usage error on one line: ``semmap: error: ...`` (exit status 2)."""

    def error(self, message):
        message = message.removeprefix("argument ")
        self.exit(2, f"semmap: error: {message} (see `{self.prog} --help`)\n")


def _at_least_one(text: str) -> int:
    """argparse type of counts (runs, samples, batch size, ...): an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


# ----------------------------------------------------------------------- reproduce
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
    maps = _FigureProcess(out, () if args.no_figures else
                          [f for f, experiment in MAP_FIGURES.items() if experiment in wanted])
    try:
        from . import experiments as ex
        from . import report
        from .config import get_config
        from .datasets import cold_data_dir, load_cold

        cfg = get_config(args.config or "A")
        cmp_cfg = get_config(args.config or "B")
        data_dir = cold_data_dir(args.data)
        sequences = {s.name: s for s in load_cold(data_dir, origin="--data")}
        cache = ex.MapCache(sequences)
        out.mkdir(parents=True, exist_ok=True)
        if maps.which:
            maps.send(_map_figure_inputs(cache, cfg, args.seed, maps.which))
        figures = {}
        results = {"semmap_version": __version__, "seed": args.seed, "config": cfg.to_dict(),
                   "data": {"checksums": ex.data_checksums(data_dir)}}
        _reproduce(args, wanted, cache, cfg, cmp_cfg, out, results, figures)
        figures.update(maps.finish())
    finally:
        maps.close()  # stops it if this command failed or was interrupted
    if not args.no_figures and "over_time" in results:
        figures.update(_over_time_figure(out, results))
    (out / "results.json").write_text(json.dumps(results, indent=1, sort_keys=True))
    report.write(out, report.markdown(results, figures, sequences=list(sequences.values())))
    _print(f"wrote {out / 'results.json'} and {out / 'report.md'} ({time.perf_counter() - t0:.1f} s)")
    return 0


def _reproduce(args, wanted, cache, cfg, cmp_cfg, out: Path, results: dict, figures: dict) -> None:
    """The experiments of `semmap reproduce`, each printed as it ends, into ``results``."""
    from . import experiments as ex
    from . import report

    if set(wanted) - {"topology"}:
        from .metrics import SCORE_DEFINITION

        _print(f"Scores: accuracy = share of nodes whose cluster stands for their true category; {SCORE_DEFINITION}.")
        _print()
    if "topology" in wanted:
        results["topology"] = ex.topology(cache, cfg)
        _print("Topology (SEMMAP, %s)" % cfg.name)
        _print(report.topology_table(results["topology"]))
        _print()
    if "comparison" in wanted:
        results["comparison_config"] = cmp_cfg.to_dict()
        results["comparison"] = ex.comparison(cache, cmp_cfg)
        _print(f"Comparison with Constante et al. 2013 (config {cmp_cfg.name})")
        _print(report.comparison_table(results["comparison"]))
        _print()
    if "all-data" in wanted:
        bar = None
        if sys.stderr.isatty():  # tqdm shows nothing elsewhere: not worth its import there
            from tqdm import tqdm

            bar = tqdm(total=args.repetitions * len(ex.ALL_DATA_CONDITIONS), desc="all-data", unit="run",
                       file=sys.stderr)
        try:
            results["all_data"] = ex.all_data(cache, cfg, args.repetitions, args.seed, progress=bar)
        finally:
            if bar is not None:
                bar.close()
        _print(f"All data (config {cfg.name}, {args.repetitions} repetitions)")
        _print(report.all_data_table(results["all_data"]))
        if results["all_data"]["tests"]:
            _print(report.tests_table(results["all_data"]))
        _print()
    if "over-time" in wanted:
        results["over_time"] = ex.over_time(cache, cfg, args.seed)
        _print(f"Over time (config {cfg.name})")
        _print(report.over_time_table(results["over_time"]))
        _print()
    if "naming" in wanted:
        from tqdm import tqdm

        with tqdm(total=args.repetitions * len(ex.ALL_DATA_CONDITIONS), desc="naming", unit="run",
                  disable=None, file=sys.stderr) as bar:
            results["naming"] = ex.naming(cache, cfg, args.repetitions, args.seed, progress=bar)
        _print(f"Naming (config {cfg.name}, {args.repetitions} repetitions): test nodes named with their "
               "true category, k labelled places per category")
        _print(report.naming_table(results["naming"]))
        _print()
    if "baselines" in wanted:
        from . import baselines

        results["baselines"], baseline_figures = baselines.reproduce(args, out, echo=_print)
        figures.update(baseline_figures)
        _print()
    if "categorizer" in wanted:
        from tqdm import tqdm

        from . import research

        if args.screen:  # the screening alone: every idea on the training conditions
            with tqdm(total=research.screen_steps(), desc="screening", unit="step", disable=None,
                      file=sys.stderr) as bar:
                results["categorizer_screen"] = research.screen(cache, cfg, args.repetitions, args.seed, bar)
            _print(f"Categorizer screening (config {cfg.name}, {args.repetitions} repetitions, training "
                   "conditions only)")
            _print(research.screening_tables(results["categorizer_screen"]))
        else:
            steps = research.screen_steps() + len(ex.ALL_DATA_CONDITIONS)  # tune() adds its grid's
            with tqdm(total=steps, desc="categorizer", unit="step", disable=None, file=sys.stderr) as bar:
                results["categorizer"] = research.categorizer_experiment(cache, cfg, repetitions=args.repetitions,
                                                                         seed=args.seed, progress=bar)
            _print(f"Categorizer (config {cfg.name}, {args.repetitions} repetitions)")
            _print(research.categorizer_tables(results["categorizer"]))
        _print()


MAP_FIGURES = {"topological_map": "topology", "semantic_map": "all-data"}  # figure -> experiment it shows
FIGURE_SEQUENCE = "freiburg_2_cloudy_1"


def _save_figure(fig, path: Path) -> None:
    """Write a PNG complete or not at all (a stopped process leaves no half file)."""
    part = path.with_name(path.name + ".part")
    fig.savefig(part, format="png", dpi=120, bbox_inches="tight")
    part.replace(path)


def _map_figure_inputs(cache, cfg, seed: int, which) -> dict:
    """What the map figures of the reproduction show, ``{figure: (plot function,
    keyword arguments)}``: the topological map and the semantic map of one sequence,
    which need no experiment's results."""
    from . import experiments as ex
    from .datasets import category_names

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
        train, test = ex.ALL_DATA_CONDITIONS[0]
        som = ex.train_condition(cache, cfg, 0, 0, seed)
        inputs["semantic_map"] = ("plot_semantic_map", {
            "centers": built.centers, "edges": built.edges, "found": som.predict(built.node_objects),
            "true": seq.node_categories, "category_names": category_names(), "trajectory": seq.positions,
            "title": f"Semantic map of {name} (trained on {train}, repetition 1)"})
    return inputs


def _draw_figures(out: Path, inputs: dict) -> dict:
    from . import plot

    figures = {}
    for figure, (function, kwargs) in inputs.items():
        _save_figure(getattr(plot, function)(**kwargs), out / f"{figure}.png")
        figures[figure] = f"{figure}.png"
    return figures


def _figures_worker() -> None:
    """The second process of :class:`_FigureProcess`: imports matplotlib while the
    parent works, then draws what the parent sends on stdin (pickled: a pipe between
    two processes of this command)."""
    import pickle

    try:
        from . import plot  # noqa: F401 - matplotlib, the longest part, before the inputs arrive

        job = pickle.load(sys.stdin.buffer)
        _draw_figures(Path(job["out"]), job["inputs"])
    except Exception:  # the parent draws them itself then, where a bug shows its traceback
        sys.exit(1)


class _FigureProcess:
    """PNG figures drawn by a second process while this one works: importing
    matplotlib and drawing take longer than `reproduce all-data` itself and about a
    second of `map`'s start, and a machine has a second core for them. The process
    starts first and imports matplotlib; :meth:`send` gives it what to draw, and
    :meth:`finish` waits for the files. Where the process cannot run or fails,
    :meth:`finish` draws them here instead; :meth:`close` stops it (on an error or a
    Ctrl-C here), leaving no half-written file."""

    def __init__(self, out: Path, which):
        import os
        import subprocess

        self.out = out
        self.which = list(which)  # the figures it may be sent
        self.process = None
        self.inputs: dict = {}
        if not self.which or "matplotlib.backends.backend_agg" in sys.modules:
            return  # nothing to draw, or matplotlib is here already (a caller of main()): drawn here
        package_parent = str(Path(__file__).resolve().parents[1])
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [package_parent,
                                                                       os.environ.get("PYTHONPATH")])))
        try:
            # its own session: a Ctrl-C reaches this process only, which stops it (close)
            self.process = subprocess.Popen(
                [sys.executable, "-c", "from semmap.cli import _figures_worker; _figures_worker()"],
                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                start_new_session=True)
        except OSError:
            self.process = None

    def send(self, inputs: dict) -> None:
        """Draw ``inputs``, ``{figure: (name of a semmap.plot function, its keyword
        arguments)}``, as ``<out>/<figure>.png``."""
        import pickle

        self.inputs = inputs
        if self.process is not None:
            try:
                pickle.dump({"out": str(self.out), "inputs": inputs}, self.process.stdin)
                self.process.stdin.close()
            except OSError:  # it has ended already: finish() draws them here
                self.close()

    def finish(self) -> dict:
        """``{figure: file name}`` once every figure sent is written."""
        if not self.inputs:
            return {}
        if self.process is not None:
            self.process.wait()
            failed = self.process.returncode != 0
            self.process = None
            done = {f: f"{f}.png" for f in self.inputs if (self.out / f"{f}.png").is_file()}
            if not failed and len(done) == len(self.inputs):
                return done
        return _draw_figures(self.out, self.inputs)

    def close(self) -> None:
        """Stop the process if it still runs (nothing to draw, or this command failed
        or was interrupted)."""
        if self.process is not None:
            if self.process.poll() is None:
                self.process.kill()
            self.process.wait()
            if not self.process.stdin.closed:
                try:
                    self.process.stdin.close()
                except OSError:  # a pipe whose reader is gone
                    pass
            self.process = None
            for f in self.which:
                (self.out / f"{f}.png.part").unlink(missing_ok=True)


def _over_time_figure(out: Path, results: dict) -> dict:
    from . import plot

    rows = results["over_time"]["sequences"]
    fig = plot.plot_over_time([r["name"] for r in rows], [r["ce_after_own"] for r in rows],
                              [r["ce_after_all"] for r in rows], [r["accuracy_after_own"] for r in rows],
                              [r["accuracy_after_all"] for r in rows],
                              tolerance=results["over_time"]["similar_tolerance"])
    _save_figure(fig, out / "over_time.png")
    return {"over_time": "over_time.png"}


# ---------------------------------------------------------------------------- demo
def cmd_demo(args) -> int:
    from .demo import run_demo

    if args.buildings < 1:
        raise InputError(f"--buildings: must be at least 1, got {args.buildings}")
    if args.runs < 1:
        raise InputError(f"--runs: must be at least 1, got {args.runs}")
    if args.rate is not None and args.rate < 0:
        raise InputError(f"--rate: must be a number of samples per second, or 0 for full speed; got {args.rate}")
    with contextlib.ExitStack() as stack:
        page = _live_outputs(args, Path(args.out) / "model.semmap", "semmap demo --serve", stack)
        viewers = _viewer_outputs(args)
        outputs = page + viewers
        rate = args.rate if args.rate is not None else (DEMO_LIVE_RATE if outputs else None)
        with _following(viewers):
            run_demo(seed=args.seed, buildings=args.buildings, runs=args.runs, out=args.out, config=args.config,
                     figures=not args.no_figures, echo=_print, outputs=outputs, rate=rate or None)
        _end_live(page, viewers)
    return 0


#: Samples per second of the demo's replay while a page or a viewer follows it (a tour in a few seconds).
DEMO_LIVE_RATE = 1500.0


def _live_outputs(args, model_path: Path, owner: str, stack: contextlib.ExitStack) -> list:
    """The web page asked for on the command line (``--serve``), closed by ``stack``.
    The command holds the model file's lock while it serves."""
    from .live import close_all

    outputs: list = []
    stack.callback(close_all, outputs)
    if getattr(args, "serve", None):
        from .app import parse_address, require_app, start_page
        from .persistence import holds_lock, model_lock

        require_app()
        host, port = parse_address(args.serve)
        if getattr(args, "foxglove", False) and port == args.port:
            raise InputError(f"--serve and --foxglove both want port {port}: give one of them another port "
                             "(--serve [HOST:]PORT, --port PORT)")
        model_path.parent.mkdir(parents=True, exist_ok=True)
        if not holds_lock(model_path):  # semmap map holds it already, from reading to saving
            stack.enter_context(model_lock(model_path, owner=owner))
        outputs.append(start_page(None, model_path, host, port, args.token, _print))
    return outputs


def _end_live(page: list, viewers: list) -> None:
    """After the input's end: the page (and a Foxglove server) keep serving until
    Ctrl-C; then recorders complete their files."""
    if page:
        from .app import wait_for_interrupt

        wait_for_interrupt(_print)
        _finish_outputs(viewers, KeyboardInterrupt())  # files complete, servers closed
    else:
        _finish_outputs(viewers)


def _viewer_outputs(args, environment=None) -> list:
    """The live outputs asked for on the command line (MCAP, ROS 2 bag, Foxglove server)."""
    if not (getattr(args, "mcap", None) or getattr(args, "ros2_bag", None) or getattr(args, "foxglove", False)):
        return []
    from .viewers import open_outputs

    outputs = open_outputs(mcap=getattr(args, "mcap", None), mcap_images=getattr(args, "mcap_images", False),
                           ros2_bag=getattr(args, "ros2_bag", None),
                           foxglove_port=args.port if getattr(args, "foxglove", False) else None,
                           environment=environment)
    for out in outputs:
        if getattr(out, "url", None):
            _print(f"Foxglove: open {out.url} (Open connection > Foxglove WebSocket), 3D panel, frame 'map'")
    return outputs


def _finish_outputs(outputs: list, error: BaseException | None = None) -> None:
    """Complete files after the input's end or Ctrl-C, removed partial files after
    an error; a live server keeps serving until Ctrl-C after the input's end."""
    if outputs:
        from .viewers import finish_outputs

        finish_outputs(outputs, error, echo=_print)


@contextlib.contextmanager
def _following(outputs: list):
    """Outputs that follow a piece of work: on an error or Ctrl-C they are finished
    at once (:func:`_finish_outputs`); after success the caller finishes them."""
    try:
        yield outputs
    except BaseException as exc:
        _finish_outputs(outputs, exc)
        raise


# ----------------------------------------------------------------------------- map
def cmd_map(args) -> int:
    """Build (or continue) a semantic map from a robot's recordings."""
    # first: its matplotlib import overlaps this process's imports (torch's above all)
    figure = _FigureProcess(Path(args.out), ["semantic_map"])
    try:
        with contextlib.ExitStack() as live:  # the page of --serve, if asked for
            return _map(args, live, figure)
    finally:
        figure.close()  # nothing was sent to draw, or this command failed or was interrupted


def _map(args, live: contextlib.ExitStack, figure: _FigureProcess) -> int:
    import numpy as np
    from tqdm import tqdm

    from .live import notify
    from .mapper import SemanticMapper
    from .persistence import model_lock
    from .sources import open_source

    if args.mcap_images and not args.mcap:
        raise InputError("--mcap-images: goes with --mcap FILE")
    extra = {"max_gap": args.max_gap} if args.max_gap is not None else {}
    if args.images is not None:
        extra["pair_by"] = args.pair_by
    source = open_source(bag=args.bag, image_topic=args.image_topic, pose_topic=args.pose_topic,
                         images=args.images, poses=args.poses, vectors=args.vectors, **extra)
    if args.mcap_images and source.kind != "images":
        raise InputError("--mcap-images: this input has no images (it gives object vectors)")
    frames, object_names = _recognized(args, source)
    recorded = None
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model_path = Path(args.model) if args.model else out / "model.semmap"
    if model_path.is_dir():
        raise InputError(f"--model {model_path}: is a folder, expected a model file (created when missing)")
    # held from reading the model to saving it (and while --serve shows it): no other writer in between
    live.enter_context(model_lock(model_path, owner="semmap map --serve" if getattr(args, "serve", None)
                                  else "semmap map", timeout=args.wait))
    page = _live_outputs(args, model_path, "semmap map --serve", live)
    if model_path.exists():
        mapper = SemanticMapper.load(model_path)
        known = mapper.object_names
        if object_names is not None and (
                list(known) != list(object_names) if known is not None
                else mapper.n_objects not in (None, len(object_names))):
            # every frame would be rejected: say so once, before reading anything
            raise InputError(
                f"{model_path} was learned with {mapper.n_objects} objects"
                + (f" {list(known)}" if known is not None else "")
                + f"; this input gives {len(object_names)}: {list(object_names)}. "
                  "Use the same objects (--objects) or another --model")
        if args.categorizer is not None and args.categorizer != mapper.categorizer:
            raise InputError(f"{model_path} categorizes with {mapper.categorizer!r}, not {args.categorizer!r}; "
                             "leave out --categorizer or use another --model")
        _print(f"continuing {model_path}: {mapper.model_.n_clusters_} place categories, "
               f"environments {list(mapper.maps_)}")
    else:
        mapper = SemanticMapper(args.config, object_names=list(object_names) if object_names else None,
                                categorizer=args.categorizer or "olarfdssom")
    env = args.environment or Path(str(args.bag or args.images or args.vectors)).stem
    if env in getattr(mapper, "maps_", {}):
        # a second tour of the same place: its map grows on (use another --environment for a new map)
        mapper.switch_environment(env)
        _print(f"continuing environment {env} ({mapper.maps_[env].n_nodes} nodes)")
    else:
        mapper.new_environment(env)
    if source.kind == "images":  # recognize once: the certainties, to map again with --vectors
        from .sources import VectorWriter

        recorded = VectorWriter(out / "recognized.csv", object_names)
    rejected = 0
    trajectory = []
    viewers = _viewer_outputs(args, env)
    outputs = page + viewers
    try:
        with tqdm(total=len(source), desc="frames", unit="frame", disable=None, file=sys.stderr) as bar, \
                _following(viewers):
            for frame in frames:
                bar.update(1)
                try:
                    mapper.observe(frame.position, frame.objects)
                except InputError as exc:  # reported and counted, never dropped silently
                    rejected += 1
                    if rejected <= 5:
                        print(f"semmap: skipped frame {frame.origin}: {exc}", file=sys.stderr)
                    continue
                trajectory.append(frame.position)
                if recorded is not None:
                    recorded.write(frame)
                notify(outputs, mapper, frame)
    except BaseException:
        if recorded is not None:
            recorded.discard()
        raise
    if recorded is not None:
        recorded.close()
    m = mapper.maps_[env]
    if m.n_nodes and mapper.model_.n_clusters_:  # drawn by the figure's process while the model is saved
        from .summary import label_notes

        figure.send({"semantic_map": ("plot_semantic_map", {
            "centers": m.centers_, "edges": m.edges_, "found": mapper.categories(env), "labels": mapper.labels_,
            "label_notes": label_notes(mapper), "trajectory": np.array(trajectory) if trajectory else None,
            "title": f"Semantic map of {env}"})})
    with _following(viewers):
        mapper.save(model_path)
    stats = source.stats
    _print(f"{env}: {stats.yielded} frames read, {stats.n_skipped} skipped by the reader"
           + (f" ({dict(stats.skipped)})" if stats.n_skipped else "")
           + f", {rejected} rejected; {m.n_nodes} nodes, {m.n_edges} edges, "
           + (f"{len(set(mapper.categories(env).tolist()))} place categories in this map "
              f"({mapper.model_.n_clusters_} in the model)" if m.n_nodes and mapper.model_.n_clusters_
              else f"{mapper.model_.n_clusters_} place categories"))
    if recorded is not None:
        _print(f"wrote the recognized objects of {recorded.rows} frames to {recorded.path} "
               f"(map them again with --vectors {recorded.path})")
    if figure.inputs:
        figure.finish()
        _print(f"wrote {model_path} and {out / 'semantic_map.png'}")
    elif not m.n_nodes:
        _print(f"wrote {model_path} (no frame was mapped: no figure)")
    else:
        _print(f"wrote {model_path} (no place category yet: the robot never left its first place)")
    _end_live(page, viewers)
    return 0


# -------------------------------------------------------------------------- export
def cmd_export(args) -> int:
    """Write the map of a saved model for Foxglove (MCAP) and/or RViz (ROS 2 bag)."""
    from .mapper import SemanticMapper

    if not (args.mcap or args.ros2_bag):
        raise InputError("export: give --mcap FILE and/or --ros2-bag DIR")
    from .validation import existing_file

    existing_file(args.model, "model file")
    mapper = SemanticMapper.load(args.model)
    env = args.environment or mapper.environment_
    if env is None:
        raise InputError(f"{args.model}: the model has no environment (nothing was mapped)")
    if env not in mapper.maps_:
        raise InputError(f"--environment {env!r}: not in {args.model}; environments: {list(mapper.maps_)}")
    # the map as saved: stamped with the model file's time
    stamp = args.stamp if args.stamp is not None else Path(args.model).stat().st_mtime
    written = []
    if args.mcap:
        from .viewers.mcap import export_mcap

        written.append(export_mcap(mapper, args.mcap, env, stamp))
    if args.ros2_bag:
        from .viewers.ros2 import export_ros2_bag

        try:
            written.append(export_ros2_bag(mapper, args.ros2_bag, env, stamp))
        except BaseException:
            for path in written:  # all or nothing
                Path(path).unlink()
            raise
    m = mapper.maps_[env]
    _print(f"{env}: {m.n_nodes} nodes, {m.n_edges} edges, {mapper.model_.n_clusters_} place categories; "
           f"wrote {' and '.join(str(p) for p in written)}")
    return 0


def _recognized(args, source):
    """The frames of ``source`` (subsampled by --every / --max-rate) with their
    object vectors, recognized by the network of the arguments for images; and
    the object names."""
    from .sources import subsample

    every = _every(args)
    frames = subsample(source, every) if every else source
    if source.kind != "images":
        return frames, source.object_names
    from .recognition import ImageNetRecognizer, recognize_frames

    objects = [o.strip() for o in args.objects.split(",")] if args.objects else None
    try:
        recognizer = ImageNetRecognizer(model=args.recognizer, objects=objects, weights=args.weights,
                                        device=args.device, batch_size=args.batch_size, runtime=args.runtime)
    except ImportError as exc:  # torch missing: one line naming the extra
        raise InputError(str(exc)) from None
    frames = recognize_frames(frames, recognizer, batch_size=args.batch_size,
                              keep_images=getattr(args, "mcap_images", False))
    return frames, recognizer.object_names


def _every(args) -> float:
    """Seconds between kept frames, 0 to keep them all (argparse has checked that the
    number is positive and that only one of the two options is given)."""
    if args.max_rate is not None:
        return 1.0 / args.max_rate
    return args.every or 0.0


# ----------------------------------------------------------------------- recognize
def cmd_recognize(args) -> int:
    """Only the recognition step: a bag or an image folder -> a vector table."""
    from tqdm import tqdm

    from .sources import VectorWriter, open_source

    path = Path(args.input)
    extra = {"max_gap": args.max_gap} if args.max_gap is not None else {}
    if path.is_dir() and not (path / "metadata.yaml").is_file():  # not a ROS 2 bag: an image folder
        source = open_source(images=path, poses=args.poses, pair_by=args.pair_by, **extra)
    else:
        if args.poses is not None:
            raise InputError("--poses goes with an image folder, not a bag")
        source = open_source(bag=path, image_topic=args.image_topic, pose_topic=args.pose_topic, **extra)
    if source.kind != "images":
        raise InputError(f"{path}: holds no images to recognize")
    frames, object_names = _recognized(args, source)
    t0 = time.perf_counter()
    with VectorWriter(args.out, object_names) as out, \
            tqdm(total=len(source), desc="frames", unit="frame", disable=None, file=sys.stderr) as bar:
        for frame in frames:
            bar.update(1)
            out.write(frame)
    _print(f"wrote the objects of {out.rows} frames to {out.path} ({time.perf_counter() - t0:.1f} s); "
           f"map them with: semmap map --vectors {out.path}")
    return 0


def _add_recognizer(p: argparse.ArgumentParser) -> None:
    p.add_argument("--objects", metavar="LIST",
                   help="comma-separated ImageNet classes to recognize (default: the 18 of the paper)")
    p.add_argument("--recognizer", default="inception_v3", metavar="MODEL",
                   help="torchvision classifier (default inception_v3)")
    p.add_argument("--weights", metavar="FILE", help="local weights file (default: torchvision's pretrained)")
    p.add_argument("--device", default="cpu", help="torch device of the recognizer: cpu, cuda, cuda:1, ... (default cpu)")
    p.add_argument("--batch-size", type=_at_least_one, default=32, metavar="N",
                   help="images per forward pass of the recognizer (default 32)")
    p.add_argument("--runtime", default="torch", choices=["torch", "onnxruntime", "openvino"],
                   help="what runs the network: torch (default) or its ONNX export on ONNX Runtime or "
                        "OpenVINO, CPU only (pip install 'semmap[onnx]' / 'semmap[openvino]')")
    rate = p.add_mutually_exclusive_group()
    rate.add_argument("--every", type=_positive_float, metavar="S",
                      help="keep one frame every S seconds of time stamps (recognize fewer frames)")
    rate.add_argument("--max-rate", type=_positive_float, metavar="HZ", help="keep at most HZ frames per second")


# --------------------------------------------------------------------------- serve
def cmd_serve(args) -> int:
    """Serve a saved model's page; the only writer of the file while it runs."""
    from .app import parse_address, require_app, start_page, wait_for_interrupt
    from .mapper import SemanticMapper
    from .persistence import model_lock
    from .validation import existing_file

    require_app()
    host, port = parse_address(f"[{args.host}]:{args.port}" if ":" in args.host else f"{args.host}:{args.port}")
    model_path = existing_file(args.model, "model file")  # before the lock, which would leave MODEL.lock behind
    with model_lock(model_path, owner="semmap serve"):
        mapper = SemanticMapper.load(model_path)
        server = start_page(mapper, model_path, host, port, args.token, _print)
        try:
            _print(f"serving {model_path}: {len(mapper.maps_)} environments, "
                   f"{mapper.model_.n_clusters_} place categories; every label is saved to it")
            wait_for_interrupt(_print)
        finally:
            server.close()
    return 0


def _add_serve(p: argparse.ArgumentParser) -> None:
    p.add_argument("--serve", nargs="?", const="127.0.0.1:8765", metavar="[HOST:]PORT",
                   help="show the map live in a web page (default 127.0.0.1:8765) and keep serving "
                        "after the mapping until Ctrl-C")
    p.add_argument("--token", metavar="T", help="token the page needs to change the model (default: none "
                   "on 127.0.0.1, generated and printed for any other host)")


# ---------------------------------------------------------------- show, label, query
def cmd_show(args) -> int:
    from .mapper import SemanticMapper
    from .summary import describe, format_text

    mapper = SemanticMapper.load(args.model)
    if args.place_names:  # every node's name from the place labels (docs/categorizer.md)
        if args.environment is None:
            raise InputError("--place-names needs --environment: the map whose places to name")
        names = mapper.place_names(args.environment)
        if args.json:
            _print(json.dumps({"environment": args.environment, "place_names": names}, indent=1))
        else:
            _print("\n".join(f"{node}\t{'-' if name is None else name}" for node, name in enumerate(names)))
        return 0
    summary = describe(mapper, args.environment)
    if args.json:
        _print(json.dumps(summary, indent=1))
    else:
        _print(format_text(summary, source=args.model))
    return 0


def _place(text: str) -> tuple[str, int]:
    env, sep, node = text.rpartition(":")
    if not sep or not env or not node.strip().lstrip("-").isdigit():
        raise InputError(f"--place {text!r}: expected ENVIRONMENT:NODE, e.g. lab:12")
    return env, int(node)


def cmd_label(args) -> int:
    from .mapper import SemanticMapper
    from .persistence import model_lock
    from .summary import format_label

    place = _place(args.place) if args.place is not None else None
    with model_lock(args.model, owner="semmap label", timeout=args.wait):
        mapper = SemanticMapper.load(args.model)
        if args.remove:
            done = _remove_labels(mapper, args.cluster, place, args.text)
        else:
            if args.cluster is not None:
                record = mapper.label(args.cluster, args.text)
            else:
                record = mapper.label_place(*place, args.text)
            record = next(r for r in mapper.labels() if r["index"] == record["index"])
            done = format_label(record, mapper.names())
        mapper.save(args.model)
    _print(f"{done}; saved {args.model}")
    return 0


def _remove_labels(mapper, cluster, place, text: str) -> str:
    """Remove the labels with ``text`` given to that place, or naming (or given to) that cluster."""
    text = text.strip()
    if place is not None:
        chosen = [r for r in mapper.labels() if r["kind"] == "place" and (r["environment"], r["node"]) == place
                  and r["text"] == text]
        where = f"place {place[0]}:{place[1]}"
    else:
        chosen = [r for r in mapper.labels() if r["text"] == text and cluster in (r["cluster"], r["given_to"])]
        where = f"cluster {cluster}"
    if not chosen:
        listed = [f"{r['index']}: {r['text']!r}" for r in mapper.labels()]
        raise InputError(f"no label {text!r} on {where} (labels: {', '.join(listed) if listed else 'none'})")
    for r in chosen:
        mapper.unlabel(r["index"])
    return (f"removed {len(chosen)} label{'s' * (len(chosen) != 1)} {text!r} on {where} "
            f"(number{'s' * (len(chosen) != 1)} {', '.join(str(r['index']) for r in chosen)})")


def _position(text: str):
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        return [float(parts[0]), float(parts[1])]
    except ValueError:
        raise InputError(f"--from {text!r}: expected X,Y in the map's units, e.g. 3.5,-1.2") from None


def cmd_query(args) -> int:
    from .mapper import SemanticMapper

    mapper = SemanticMapper.load(args.model)
    env = args.environment if args.environment is not None else mapper.environment_
    if env is None:
        raise InputError(f"{args.model} has no environment yet")
    target: str | int = args.to
    names = set(mapper.names().values())
    if args.to.strip() not in names and args.to.strip().isdigit():
        target = int(args.to)  # a cluster id, unless a category carries that name
    m = mapper._map(env)
    if args.node is not None:
        start, leg = args.node, 0.0
        nodes, length = mapper.path(env, start, target)
    else:
        position = _position(args.from_)
        _, total = mapper.nearest(env, position, target)   # checks the position
        start = m.nearest_node(position)                   # the node nearest() starts from
        nodes, length = mapper.path(env, start, target)
        leg = total - length
    centers = m.centers_
    answer = {"environment": env, "to": args.to, "path": nodes, "length": leg + length,
              "start_node": start, "leg_to_start": leg,
              "positions": [[float(centers[j, 0]), float(centers[j, 1])] for j in nodes],
              "name": mapper.name_at(env, nodes[-1]), "cluster": mapper.category_of(env, nodes[-1])}
    if args.json:
        _print(json.dumps(answer, indent=1))
        return 0
    what = f"{answer['name']!r}" if isinstance(target, str) else f"category {target}"
    start_text = f"node {start}" if args.node is not None else f"({args.from_}), {leg:.2f} m from node {start},"
    _print(f"{env}: from {start_text} to {what} at node {nodes[-1]}: {' -> '.join(map(str, nodes))}, "
           f"{leg + length:.2f} m")
    return 0


# -------------------------------------------------------------------------- search
def cmd_search(args) -> int:
    from .search import run_search

    return run_search(args)


# ---------------------------------------------------------------------------- data
def cmd_data(args) -> int:
    from .datasets import download_cold

    import os

    from .datasets import DATA_ENV

    path = download_cold(dest=args.dest, base_url=args.url, progress=not args.quiet, echo=_print)
    _print(f"COLD-semCTG is in {path} (every file's SHA-256 checked)")
    data_env = os.environ.get(DATA_ENV)
    if data_env and Path(data_env).expanduser().resolve() != path.resolve():
        _print(f"note: ${DATA_ENV} is set to {data_env}, which semmap reads first; "
               f"unset it, or use --data {path}")
    return 0


# ---------------------------------------------------------------------------- compile
def cmd_compile(args) -> int:
    from . import _aot

    if args.status:
        st = _aot.status()
        if st["module"]:
            _print(f"compiled kernels: {st['module']}")
        elif st["disabled"]:
            _print(f"compiled kernels: not used ({_aot.ENV_DISABLE} is set); numba's JIT compiles them")
        else:
            _print("compiled kernels: none for these sources on this machine; numba's JIT compiles them "
                   "in each process (run `semmap compile`)")
        _print("looked in: " + ", ".join(st["folders"]))
        return 0
    existing = _aot.module_path() if not args.force else None
    if existing is not None:
        _print(f"the compiled kernels are up to date: {existing} (--force compiles them again)")
        return 0
    path = _aot.build(progress=_print)
    _print(f"every process now runs the kernels from {path.name} without importing numba")
    return 0


# ---------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="semmap", description="Incremental semantic mapping with unsupervised on-line learning "
                                   "(SEMMAP + OLARFDSSOM).")
    parser.add_argument("--version", action="version", version=f"semmap {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("demo", help="the full pipeline over simulated buildings (no data needed)")
    p.add_argument("--seed", type=int, default=0, help="seed of the buildings and the robot's runs (default 0)")
    p.add_argument("--buildings", type=_at_least_one, default=3, metavar="N",
                   help="simulated buildings, one after another (default 3)")
    p.add_argument("--runs", type=_at_least_one, default=3, metavar="R",
                   help="robot tours per building (default 3, like COLD)")
    p.add_argument("--out", default="out/demo", metavar="DIR", help="output folder (default out/demo)")
    _add_config(p)
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    _add_serve(p)
    p.add_argument("--rate", type=float, default=None, metavar="SAMPLES/S",
                   help=f"replay pace (default: full speed; {DEMO_LIVE_RATE:g} when a page or a viewer "
                        "follows the demo; 0: full speed)")
    _add_foxglove(p)
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("reproduce", help="run the published evaluation on COLD-semCTG (topology, comparison, all data, over time)")
    p.add_argument("experiment", nargs="?", default="all", choices=EXPERIMENTS + ("all", "baselines") + RESEARCH,
                   help="an experiment, all of them, baselines: OLARFDSSOM against stock on-line "
                        "clusterers (needs the sklearn and river extras), or categorizer: the map-context "
                        "categorizer against the paper's method, the baselines and nearest-named naming "
                        "(docs/categorizer.md); the last two are not part of all")
    p.add_argument("--data", metavar="DIR", help="COLD-semCTG folder (default: $SEMMAP_DATA, then the user cache)")
    p.add_argument("--repetitions", type=_at_least_one, default=30, metavar="R",
                   help="repetitions of the all-data and naming experiments (default 30)")
    p.add_argument("--seed", type=int, default=0, help="seed of the training orders (default 0)")
    _add_config(p, default=None)
    p.epilog = "Without --config: A for topology, all-data and over-time, B for the comparison (as published)."
    p.add_argument("--out", default="out/reproduce", metavar="DIR", help="output folder (default out/reproduce)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--screen", action="store_true",
                   help="categorizer: only the screening of every idea on the training conditions "
                        "(R repetitions each; docs/categorizer.md)")
    b = p.add_argument_group("baselines")
    b.add_argument("--tune", action="store_true",
                   help="tune every method again (writes OUT/tuned.json) instead of using the shipped parameters")
    b.add_argument("--tuned", metavar="FILE", help="tuned parameters to use (default: the ones shipped with semmap)")
    b.add_argument("--quick", action="store_true",
                   help="for CI: 3 repetitions, and with --tune a tuning budget of 4 samples x 1 repetition")
    b.add_argument("--samples", type=_at_least_one, default=100, metavar="N",
                   help="LHS samples per method when tuning (default 100)")
    b.add_argument("--tune-repetitions", type=_at_least_one, default=5, metavar="R",
                   help="repetitions per sample when tuning (default 5)")
    b.add_argument("--workers", type=_at_least_one, default=None, metavar="W",
                   help="local worker processes (default: CPU count)")
    b.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask distributed cluster at ADDRESS")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("map", help="build or continue a semantic map from a bag, images + poses, or vectors")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--bag", metavar="FILE", help="ROS 1 (.bag) or ROS 2 bag")
    src.add_argument("--images", metavar="DIR", help="folder of images (with --poses)")
    src.add_argument("--vectors", metavar="FILE", help="ARFF/CSV of x, y and object certainties")
    p.add_argument("--image-topic", metavar="T", help="image topic of the bag (default: detected when there is one)")
    p.add_argument("--pose-topic", metavar="T", help="pose topic of the bag (default: detected when there is one)")
    p.add_argument("--poses", metavar="FILE", help="pose table CSV: timestamp or file, x, y")
    p.add_argument("--pair-by", default="auto", choices=["auto", "file", "timestamp", "order"],
                   help="how images meet their poses (image folders)")
    p.add_argument("--max-gap", type=_positive_float, default=None, metavar="S",
                   help="longest pose gap (s) to interpolate over (default 1)")
    _add_recognizer(p)
    _add_config(p)
    p.add_argument("--model", metavar="PATH", help="model file to continue and save (default OUT/model.semmap)")
    p.add_argument("--categorizer", choices=["olarfdssom", "mapcontext"], default=None,
                   help="place categorizer of a new model: olarfdssom (the paper's, default) or mapcontext "
                        "(with the map's context, docs/categorizer.md); a saved model keeps its own")
    p.add_argument("--environment", metavar="NAME",
                   help="environment (map) name, default: the input's name. A name the model already has "
                        "continues that map (a second tour of the same floor); a new name starts a new map")
    p.add_argument("--out", default="out/map", metavar="DIR", help="output folder (default out/map)")
    p.add_argument("--mcap", metavar="FILE", help="record the growing map for Foxglove (a new MCAP file), "
                                                   "at the input's time stamps")
    p.add_argument("--mcap-images", action="store_true", help="also record the images in the MCAP (large)")
    p.add_argument("--ros2-bag", metavar="DIR", help="record the growing map as RViz markers (a new ROS 2 bag)")
    _add_foxglove(p)
    _add_serve(p)
    _add_wait(p)
    p.set_defaults(func=cmd_map)

    p = sub.add_parser("recognize", help="recognize the objects of a bag or image folder once, into a "
                                         "vector table that 'semmap map --vectors' reads")
    p.add_argument("input", metavar="INPUT", help="ROS 1 (.bag) or ROS 2 bag, or a folder of images")
    p.add_argument("--out", required=True, metavar="FILE", help="the vector table to write (CSV)")
    p.add_argument("--image-topic", metavar="T", help="image topic of the bag (default: detected when there is one)")
    p.add_argument("--pose-topic", metavar="T", help="pose topic of the bag (default: detected when there is one)")
    p.add_argument("--poses", metavar="FILE", help="pose table CSV of an image folder (default: its poses.csv)")
    p.add_argument("--pair-by", default="auto", choices=["auto", "file", "timestamp", "order"],
                   help="how images meet their poses (image folders)")
    p.add_argument("--max-gap", type=_positive_float, default=None, metavar="S",
                   help="longest pose gap (s) to interpolate over (default 1)")
    _add_recognizer(p)
    p.set_defaults(func=cmd_recognize, out_is_file=True)

    p = sub.add_parser("serve", help="the semantic map of a saved model in a web page, where a person names places")
    p.add_argument("model", metavar="MODEL", help="model file (saved by demo or map); labels are saved into it")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1, this machine "
                   "only; any other needs a token)")
    p.add_argument("--port", type=int, default=8765, help="port (default 8765; 0: any free port)")
    p.add_argument("--token", metavar="T", help="token for changes (default: none on 127.0.0.1, generated "
                   "and printed for any other host)")
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("export", help="write a saved map for Foxglove (MCAP) or RViz (ROS 2 bag of markers)")
    p.add_argument("model", metavar="MODEL", help="model file (saved by semmap map or semmap demo)")
    p.add_argument("--mcap", metavar="FILE", help="new MCAP file for Foxglove")
    p.add_argument("--ros2-bag", metavar="DIR", help="new ROS 2 bag folder (MarkerArray on /semmap/markers)")
    p.add_argument("--environment", metavar="NAME", help="which map (default: the last one observed)")
    p.add_argument("--stamp", type=float, default=None, metavar="S",
                   help="time of the messages, s since 1970 (default: the model file's time)")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("show", help="what a saved model holds: environments, categories, names, labels")
    p.add_argument("model", metavar="MODEL", help="model file (saved by semmap map or the demo)")
    p.add_argument("--environment", metavar="E", help="count the nodes of this environment only")
    p.add_argument("--json", action="store_true", help="print JSON for programs")
    p.add_argument("--place-names", action="store_true",
                   help="with --environment: every node's name from the nearest labelled places "
                        "(SemanticMapper.place_names, docs/categorizer.md) instead of the summary")
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("label", help="name a category (or a place) of a saved model, or remove a label")
    p.add_argument("model", metavar="MODEL", help="model file to change (saved by semmap map or the demo)")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--cluster", type=int, metavar="ID", help="name this category (its id in semmap show)")
    which.add_argument("--place", metavar="ENV:NODE", help="say what this place is (a node of an environment)")
    p.add_argument("text", metavar="TEXT", help="the name, e.g. kitchen")
    p.add_argument("--remove", action="store_true", help="remove the label(s) TEXT of that cluster or place instead")
    _add_wait(p)
    p.epilog = ("A category is named by most of the labels that fall in it (ties: the most recent), "
                "so names survive further learning. The file is changed under its lock, atomically.")
    p.set_defaults(func=cmd_label)

    p = sub.add_parser("query", help="the shortest way through a saved map to a named place")
    p.add_argument("model", metavar="MODEL", help="model file (saved by semmap map or the demo)")
    p.add_argument("--environment", metavar="E", help="the map to search (default: the model's current one)")
    start = p.add_mutually_exclusive_group(required=True)
    start.add_argument("--from", dest="from_", metavar="X,Y", help="start at this position")
    start.add_argument("--node", type=int, metavar="N", help="start at this node")
    p.add_argument("--to", required=True, metavar="TEXT", help="a category name (or a category id)")
    p.add_argument("--json", action="store_true", help="print JSON for programs")
    p.set_defaults(func=cmd_query)

    p = sub.add_parser("search", help="Latin Hypercube parameter search scored by the all-data protocol")
    p.add_argument("--samples", type=_at_least_one, default=100, metavar="N",
                   help="configurations drawn by the Latin Hypercube (default 100)")
    p.add_argument("--repetitions", type=_at_least_one, default=5, metavar="R",
                   help="repetitions of each all-data condition per configuration (default 5)")
    p.add_argument("--workers", type=_at_least_one, default=None, metavar="W",
                   help="local worker processes (default: CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask distributed cluster at ADDRESS")
    p.add_argument("--seed", type=int, default=0, help="seed of the Latin Hypercube and the training orders (default 0)")
    p.add_argument("--data", metavar="DIR", help="COLD-semCTG folder (default: $SEMMAP_DATA, then the user cache)")
    p.add_argument("--out", default="out/search", metavar="DIR",
                   help="output folder; a search there with the same settings is resumed (default out/search)")
    p.set_defaults(func=cmd_search)

    p = sub.add_parser("data", help="manage datasets")
    dsub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    d = dsub.add_parser("download", help="download a dataset into the user cache, verifying SHA-256",
                        description="Download COLD-semCTG, checking every file against the SHA-256 shipped "
                                    "with semmap. It is written into the user cache, or into --dest; never into "
                                    "$SEMMAP_DATA unless you give that folder as --dest.")
    d.add_argument("dataset", choices=["cold"], help="the dataset: cold (COLD-semCTG)")
    d.add_argument("--dest", metavar="DIR", help="target folder (default: the user cache, where semmap reads the "
                                                 "data when neither --data nor $SEMMAP_DATA is given)")
    d.add_argument("--url", metavar="URL",
                   help="a mirror laid out like the authors' dataset/ folder: URL/ARFF/path_cold_*.arff and "
                        "URL/Vertices/vertices_cold_*.{arff,true} (default: $SEMMAP_DATA_URL, else the authors' "
                        "repository at a pinned commit)")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.set_defaults(func=cmd_data)

    p = sub.add_parser("compile", help="compile the kernels once, ahead of time, so that each process starts "
                                       "without numba (a minute or two; needs a C compiler)",
                       description="Compile semmap's numba kernels ahead of time into one extension module "
                                   "(in semmap's __pycache__, else the user cache, or $SEMMAP_KERNEL_CACHE). "
                                   "Processes then run them without importing numba, which saves about half "
                                   "a second of every command; results are bit-identical. Without it (or "
                                   "with SEMMAP_DISABLE_AOT=1), numba compiles them on first use as before. "
                                   "Run it again after updating semmap.")
    p.add_argument("--status", action="store_true", help="only say whether compiled kernels exist and where")
    p.add_argument("--force", action="store_true", help="compile again even when up-to-date kernels exist")
    p.set_defaults(func=cmd_compile)
    return parser


def _new_folders(path) -> list[Path]:
    """The folders that creating ``path`` would make (missing ones, outermost first)."""
    path = Path(path)
    return [p for p in (*reversed(path.parents), path) if not p.exists()]


def _check_out(args) -> list[Path]:
    """Refuse an --out that is a file; the folders a failed command should not leave behind."""
    out = getattr(args, "out", None)
    if out is None or getattr(args, "out_is_file", False):  # recognize --out names a file
        return []
    if getattr(args, "out_is_file", False):  # `recognize --out FILE`: a file, in folders made for it
        if Path(out).is_dir():
            raise InputError(f"--out {out}: is a folder, expected a file")
        return _new_folders(Path(out).parent)
    if Path(out).exists() and not Path(out).is_dir():
        raise InputError(f"--out {out}: is a file, expected a folder")
    return _new_folders(out)


def _remove_if_empty(folders: list[Path]) -> None:
    for folder in reversed(folders):
        with contextlib.suppress(OSError):
            folder.rmdir()  # only removes an empty folder


def _interrupted() -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not interrupt the goodbye
    print("semmap: interrupted", file=sys.stderr, flush=True)
    return 130


class _CtrlC:
    """While the command runs, Ctrl-C raises KeyboardInterrupt as usual and is also
    remembered: an extension module interrupted while it loads (numpy) may report it
    as an ImportError of its own, which must read as the interrupt it was."""

    #: Seconds after a Ctrl-C within which another one is the same press repeated.
    REPEAT = 1.0

    def __init__(self):
        self.seen = False
        self._last = None
        self._previous = None

    def _handler(self, signum, frame):
        now = time.monotonic()
        if self._last is not None and now - self._last < self.REPEAT:
            return  # the command is stopping already; a quick second press must not break its goodbye
        self.seen, self._last = True, now
        raise KeyboardInterrupt

    def __enter__(self):
        import threading

        # only the main thread may set handlers; leave a handler someone else installed
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc):
        if self._previous is not None and signal.getsignal(signal.SIGINT) == self._handler:
            signal.signal(signal.SIGINT, self._previous)
        return False


# Commands whose arrays are small: OpenBLAS's thread pool (started when numpy loads)
# costs them more than it gives; `map` and `recognize` run a network, whose library
# may use OpenBLAS's threads too.
_SMALL_ARRAYS = {"demo", "reproduce", "serve", "export", "show", "label", "query", "search", "data", "compile"}


def _one_blas_thread(command: str) -> None:
    """One OpenBLAS thread for the commands of small arrays, unless the user chose
    (OPENBLAS_NUM_THREADS): its pool of threads took 0.2-0.45 s of processor time in
    `semmap reproduce all-data`, which is 1.2 s in all. Only before numpy loads."""
    import os

    if command in _SMALL_ARRAYS and "numpy" not in sys.modules:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main(argv=None) -> int:
    """Run the ``semmap`` command; returns the exit status (0, 2 on an error, 130 on Ctrl-C).

    Every error a user can cause is one line ``semmap: error: ...`` on stderr, and
    Ctrl-C at any moment (the imports of a command included) one line
    ``semmap: interrupted``. A failed command leaves no output folder it created empty.
    """
    created: list[Path] = []
    with _CtrlC() as ctrl_c:
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            if not getattr(args, "func", None):
                parser.print_help()
                return 0
            created = _check_out(args)
            _one_blas_thread(args.command)
            return int(args.func(args) or 0)
        except KeyboardInterrupt:
            _remove_if_empty(created)
            return _interrupted()
        except InputError as exc:
            _remove_if_empty(created)
            print(f"semmap: error: {exc}", file=sys.stderr)
            return 2
        except OSError as exc:  # the file system refused something (permissions, a full disk, ...)
            _remove_if_empty(created)
            where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
            print(f"semmap: error: {where}{exc.strerror or exc}", file=sys.stderr)
            return 2
        except Exception:
            if not ctrl_c.seen:
                raise  # a bug: its traceback is what a report needs
            _remove_if_empty(created)
            return _interrupted()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

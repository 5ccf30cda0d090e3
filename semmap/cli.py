"""The ``semmap`` command line.

    semmap demo                      the full pipeline on simulated buildings
    semmap reproduce [EXPERIMENT]    the published evaluation on COLD-semCTG
    semmap search                    Latin Hypercube parameter search
    semmap map                       a semantic map from your robot's recordings
    semmap export MODEL              a saved map for Foxglove (MCAP) or RViz (ROS 2 bag)
    semmap data download cold        fetch the COLD-semCTG files into the user cache
"""
from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from pathlib import Path

from ._version import __version__
from .exceptions import InputError

EXPERIMENTS = ("topology", "comparison", "all-data", "over-time")


def _add_config(p: argparse.ArgumentParser, default: str | None = "A") -> None:
    p.add_argument("--config", default=default, metavar="A|B|FILE",
                   help="parameter configuration: A or B (the published ones) or a JSON file" +
                        (f" (default: {default})" if default else ""))


def _add_foxglove(p: argparse.ArgumentParser) -> None:
    p.add_argument("--foxglove", action="store_true",
                   help="stream the map live to Foxglove (WebSocket on 127.0.0.1; Ctrl-C to stop)")
    p.add_argument("--port", type=int, default=8765, help="port of --foxglove (default 8765)")


def _print(text: str = "") -> None:
    print(text, flush=True)


# ----------------------------------------------------------------------- reproduce
def cmd_reproduce(args) -> int:
    from . import experiments as ex
    from . import report
    from .config import get_config
    from .datasets import cold_data_dir, load_cold

    wanted = EXPERIMENTS if args.experiment == "all" else (args.experiment,)
    if args.repetitions < 1:
        raise InputError("--repetitions: must be at least 1")
    cfg = get_config(args.config or "A")
    cmp_cfg = get_config(args.config or "B")
    data_dir = cold_data_dir(args.data)
    sequences = {s.name: s for s in load_cold(data_dir)}
    cache = ex.MapCache(sequences)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {"semmap_version": __version__, "seed": args.seed, "config": cfg.to_dict(),
               "data": {"checksums": ex.data_checksums(data_dir)}}
    figures = {}
    t0 = time.perf_counter()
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
        from tqdm import tqdm

        with tqdm(total=args.repetitions * len(ex.ALL_DATA_CONDITIONS), desc="all-data", unit="run",
                  disable=None, file=sys.stderr) as bar:
            results["all_data"] = ex.all_data(cache, cfg, args.repetitions, args.seed, progress=bar)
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
    if not args.no_figures:
        figures = _reproduce_figures(out, results, cache, cfg, args.seed)
    (out / "results.json").write_text(json.dumps(results, indent=1, sort_keys=True))
    report.write(out, report.markdown(results, figures))
    _print(f"wrote {out / 'results.json'} and {out / 'report.md'} ({time.perf_counter() - t0:.1f} s)")
    return 0


def _reproduce_figures(out: Path, results: dict, cache, cfg, seed: int) -> dict:
    from . import experiments as ex
    from . import plot

    figures = {}
    name = "freiburg_2_cloudy_1"
    seq = cache.sequences[name]
    built = cache.get(name, cfg.semmap)
    if "topology" in results:
        fig = plot.plot_topological_map(built.centers, built.edges, trajectory=seq.positions,
                                        title=f"SEMMAP topological map, {name}")
        fig.savefig(out / "topological_map.png", dpi=120, bbox_inches="tight")
        figures["topological_map"] = "topological_map.png"
    if "all_data" in results:
        # the model of the first Both/Freiburg repetition, trained as in all_data_run
        train, test = ex.ALL_DATA_CONDITIONS[0]
        som = ex.train_condition(cache, cfg, 0, 0, seed)
        found = som.predict(built.node_objects)
        fig = plot.plot_semantic_map(built.centers, built.edges, found, true=seq.node_categories,
                                     trajectory=seq.positions,
                                     title=f"Semantic map of {name} (trained on {train}, repetition 1)")
        fig.savefig(out / "semantic_map.png", dpi=120, bbox_inches="tight")
        figures["semantic_map"] = "semantic_map.png"
    if "over_time" in results:
        rows = results["over_time"]["sequences"]
        fig = plot.plot_over_time([r["name"] for r in rows], [r["ce_after_own"] for r in rows],
                                  [r["ce_after_all"] for r in rows], [r["accuracy_after_own"] for r in rows],
                                  [r["accuracy_after_all"] for r in rows],
                                  tolerance=results["over_time"]["similar_tolerance"])
        fig.savefig(out / "over_time.png", dpi=120, bbox_inches="tight")
        figures["over_time"] = "over_time.png"
    return figures


# ---------------------------------------------------------------------------- demo
def cmd_demo(args) -> int:
    from .demo import run_demo

    if args.buildings < 1:
        raise InputError("--buildings: must be at least 1")
    if args.runs < 1:
        raise InputError("--runs: must be at least 1")
    if args.rate is not None and not args.rate > 0:
        raise InputError("--rate: must be a positive number of samples per second")
    outputs = _viewer_outputs(args)
    rate = args.rate if args.rate is not None else (DEMO_VIEWER_RATE if outputs else None)
    with _following(outputs):
        run_demo(seed=args.seed, buildings=args.buildings, runs=args.runs, out=args.out, config=args.config,
                 figures=not args.no_figures, echo=_print, outputs=outputs, rate=rate)
    _finish_outputs(outputs)
    return 0


#: Samples per second of ``semmap demo`` when a viewer follows it (a tour of a building in ~15 s).
DEMO_VIEWER_RATE = 400.0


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
    import numpy as np
    from tqdm import tqdm

    from . import plot
    from .live import notify
    from .mapper import SemanticMapper
    from .sources import open_source

    if args.mcap_images and not args.mcap:
        raise InputError("--mcap-images: goes with --mcap FILE")
    extra = {"max_gap": args.max_gap} if args.max_gap is not None else {}
    if args.images is not None:
        extra["pair_by"] = args.pair_by
    source = open_source(bag=args.bag, image_topic=args.image_topic, pose_topic=args.pose_topic,
                         images=args.images, poses=args.poses, vectors=args.vectors, **extra)
    frames = source
    object_names = source.object_names
    if args.mcap_images and source.kind != "images":
        raise InputError("--mcap-images: this input has no images (it gives object vectors)")
    if source.kind == "images":
        from .recognition import ImageNetRecognizer, recognize_frames

        objects = [o.strip() for o in args.objects.split(",")] if args.objects else None
        recognizer = ImageNetRecognizer(model=args.recognizer, objects=objects, weights=args.weights,
                                        device=args.device, batch_size=args.batch_size)
        object_names = recognizer.object_names
        frames = recognize_frames(source, recognizer, batch_size=args.batch_size, keep_images=args.mcap_images)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model_path = Path(args.model) if args.model else out / "model.semmap"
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
        _print(f"continuing {model_path}: {mapper.model_.n_clusters_} place categories, "
               f"environments {list(mapper.maps_)}")
    else:
        mapper = SemanticMapper(args.config, object_names=list(object_names) if object_names else None)
    env = args.environment or Path(str(args.bag or args.images or args.vectors)).stem
    if env in getattr(mapper, "maps_", {}):
        mapper.switch_environment(env)
    else:
        mapper.new_environment(env)
    rejected = 0
    trajectory = []
    outputs = _viewer_outputs(args, env)
    with tqdm(total=len(source), desc="frames", unit="frame", disable=None, file=sys.stderr) as bar, \
            _following(outputs):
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
            notify(outputs, mapper, frame)
        mapper.save(model_path)
    m = mapper.maps_[env]
    stats = source.stats
    _print(f"{env}: {stats.yielded} frames read, {stats.n_skipped} skipped by the reader"
           + (f" ({dict(stats.skipped)})" if stats.n_skipped else "")
           + f", {rejected} rejected; {m.n_nodes} nodes, {m.n_edges} edges, "
             f"{mapper.model_.n_clusters_} place categories")
    if m.n_nodes and mapper.model_.n_clusters_:
        fig = plot.plot_semantic_map(m.centers_, m.edges_, mapper.categories(env), labels=mapper.labels_,
                                     trajectory=np.array(trajectory) if trajectory else None,
                                     title=f"Semantic map of {env}")
        fig.savefig(out / "semantic_map.png", dpi=120, bbox_inches="tight")
        _print(f"wrote {model_path} and {out / 'semantic_map.png'}")
    elif not m.n_nodes:
        _print(f"wrote {model_path} (no frame was mapped: no figure)")
    else:
        _print(f"wrote {model_path} (no place category yet: the robot never left its first place)")
    _finish_outputs(outputs)
    return 0


# -------------------------------------------------------------------------- export
def cmd_export(args) -> int:
    """Write the map of a saved model for Foxglove (MCAP) and/or RViz (ROS 2 bag)."""
    from .mapper import SemanticMapper

    if not (args.mcap or args.ros2_bag):
        raise InputError("export: give --mcap FILE and/or --ros2-bag DIR")
    if not Path(args.model).is_file():
        raise InputError(f"{args.model}: model file not found")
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


# -------------------------------------------------------------------------- search
def cmd_search(args) -> int:
    from .search import run_search

    return run_search(args)


# ---------------------------------------------------------------------------- data
def cmd_data(args) -> int:
    from .datasets import download_cold

    path = download_cold(dest=args.dest, base_url=args.url, progress=not args.quiet)
    _print(f"COLD-semCTG is in {path}")
    return 0


# ---------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="semmap", description="Incremental semantic mapping with unsupervised on-line learning "
                                   "(SEMMAP + OLARFDSSOM).")
    parser.add_argument("--version", action="version", version=f"semmap {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("demo", help="the full pipeline over simulated buildings (no data needed)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--buildings", type=int, default=3)
    p.add_argument("--runs", type=int, default=3, help="robot tours per building (default 3, like COLD)")
    p.add_argument("--out", default="out/demo", metavar="DIR", help="output folder (default out/demo)")
    _add_config(p)
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--rate", type=float, default=None, metavar="N",
                   help="replay at N samples per second (default: as fast as possible; "
                        f"{DEMO_VIEWER_RATE:g} when a viewer follows the demo)")
    _add_foxglove(p)
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("reproduce", help="run the published evaluation on COLD-semCTG (topology, comparison, all data, over time)")
    p.add_argument("experiment", nargs="?", default="all", choices=EXPERIMENTS + ("all",))
    p.add_argument("--data", metavar="DIR", help="COLD-semCTG folder (default: $SEMMAP_DATA, then the user cache)")
    p.add_argument("--repetitions", type=int, default=30, help="repetitions of the all-data experiment (default 30)")
    p.add_argument("--seed", type=int, default=0)
    _add_config(p, default=None)
    p.epilog = "Without --config: A for topology, all-data and over-time, B for the comparison (as published)."
    p.add_argument("--out", default="out/reproduce", metavar="DIR", help="output folder (default out/reproduce)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("map", help="build or continue a semantic map from a bag, images + poses, or vectors")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--bag", metavar="FILE", help="ROS 1 (.bag) or ROS 2 bag")
    src.add_argument("--images", metavar="DIR", help="folder of images (with --poses)")
    src.add_argument("--vectors", metavar="FILE", help="ARFF/CSV of x, y and object certainties")
    p.add_argument("--image-topic", metavar="T")
    p.add_argument("--pose-topic", metavar="T")
    p.add_argument("--poses", metavar="FILE", help="pose table CSV: timestamp or file, x, y")
    p.add_argument("--pair-by", default="auto", choices=["auto", "file", "timestamp", "order"],
                   help="how images meet their poses (image folders)")
    p.add_argument("--max-gap", type=float, default=None, metavar="S",
                   help="longest pose gap (s) to interpolate over (default 1)")
    p.add_argument("--objects", metavar="LIST",
                   help="comma-separated ImageNet classes to recognize (default: the 18 of the paper)")
    p.add_argument("--recognizer", default="inception_v3", help="torchvision classifier (default inception_v3)")
    p.add_argument("--weights", metavar="FILE", help="local weights file (default: torchvision's pretrained)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--batch-size", type=int, default=32)
    _add_config(p)
    p.add_argument("--model", metavar="PATH", help="model file to continue and save (default OUT/model.semmap)")
    p.add_argument("--environment", metavar="NAME", help="environment name (default: the input's name)")
    p.add_argument("--out", default="out/map", metavar="DIR")
    p.add_argument("--mcap", metavar="FILE", help="record the growing map for Foxglove (a new MCAP file), "
                                                   "at the input's time stamps")
    p.add_argument("--mcap-images", action="store_true", help="also record the images in the MCAP (large)")
    p.add_argument("--ros2-bag", metavar="DIR", help="record the growing map as RViz markers (a new ROS 2 bag)")
    _add_foxglove(p)
    p.set_defaults(func=cmd_map)

    p = sub.add_parser("export", help="write a saved map for Foxglove (MCAP) or RViz (ROS 2 bag of markers)")
    p.add_argument("model", metavar="MODEL", help="model file (saved by semmap map or semmap demo)")
    p.add_argument("--mcap", metavar="FILE", help="new MCAP file for Foxglove")
    p.add_argument("--ros2-bag", metavar="DIR", help="new ROS 2 bag folder (MarkerArray on /semmap/markers)")
    p.add_argument("--environment", metavar="NAME", help="which map (default: the last one observed)")
    p.add_argument("--stamp", type=float, default=None, metavar="S",
                   help="time of the messages, s since 1970 (default: the model file's time)")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("search", help="Latin Hypercube parameter search scored by the all-data protocol")
    p.add_argument("--samples", type=int, default=100)
    p.add_argument("--repetitions", type=int, default=5)
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask distributed cluster at ADDRESS")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--data", metavar="DIR")
    p.add_argument("--out", default="out/search", metavar="DIR")
    p.set_defaults(func=cmd_search)

    p = sub.add_parser("data", help="manage datasets")
    dsub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    d = dsub.add_parser("download", help="download a dataset into the user cache, verifying SHA-256")
    d.add_argument("dataset", choices=["cold"])
    d.add_argument("--dest", metavar="DIR", help="target folder (default: $SEMMAP_DATA, then the user cache)")
    d.add_argument("--url", help="base URL of the dataset folder (default: the authors' repository, pinned)")
    d.add_argument("--quiet", action="store_true")
    d.set_defaults(func=cmd_data)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"semmap: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("semmap: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

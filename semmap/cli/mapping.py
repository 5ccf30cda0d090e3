"""``semmap map``, ``semmap recognize`` and ``semmap export``: a robot's recordings in, maps out."""
from __future__ import annotations

import contextlib
import sys
import time
from pathlib import Path

from ..exceptions import InputError
from ..tools.figures import FigureProcess
from .common import echo
from .live import end_live, following, live_outputs, viewer_outputs


def cmd_map(args) -> int:
    """Build (or continue) a semantic map from a robot's recordings."""
    if args.model:  # a folder of its own is the person's to make: a typo must not make one
        folder = Path(args.model).parent
        if not folder.is_dir():
            raise InputError(f"--model {args.model}: the folder {folder} does not exist"
                             + (" (it is a file)" if folder.exists() else "; create it first"))
    # first: its matplotlib import overlaps this process's imports (torch's above all)
    figure = FigureProcess(Path(args.out), ["semantic_map"])
    try:
        with contextlib.ExitStack() as live:  # the page of --serve, if asked for
            return _map(args, live, figure)
    finally:
        figure.close()  # nothing was sent to draw, or this command failed or was interrupted


def _map(args, live: contextlib.ExitStack, figure: FigureProcess) -> int:
    import numpy as np
    from tqdm import tqdm

    from ..core.mapper import SemanticMapper
    from ..core.persistence import model_lock
    from ..io.sources import open_source
    from ..views.live import notify

    if args.mcap_images and not args.mcap:
        raise InputError("--mcap-images: goes with --mcap FILE")
    extra = {"max_gap": args.max_gap} if args.max_gap is not None else {}
    if args.images is not None:
        extra["pair_by"] = args.pair_by
    source = open_source(bag=args.bag, image_topic=args.image_topic, pose_topic=args.pose_topic,
                         images=args.images, poses=args.poses, vectors=args.vectors, **extra)
    if args.mcap_images and source.kind != "images":
        raise InputError("--mcap-images: this input has no images (it gives object vectors)")
    frames, object_names = recognized(args, source)
    recorded = None
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model_path = Path(args.model) if args.model else out / "model.semmap"
    if model_path.is_dir():
        raise InputError(f"--model {model_path}: is a folder, expected a model file (created when missing)")
    # held from reading the model to saving it (and while --serve shows it): no other writer in between
    live.enter_context(model_lock(model_path, owner="semmap map --serve" if getattr(args, "serve", None)
                                  else "semmap map", timeout=args.wait))
    page = live_outputs(args, model_path, "semmap map --serve", live)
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
        if args.config is not None:  # a saved model keeps its parameters: say so rather than ignore them
            from ..core.config import get_config

            wanted, saved = get_config(args.config), mapper.config_
            if (wanted.semmap, wanted.olarfdssom) != (saved.semmap, saved.olarfdssom):
                shown = mapper.config if isinstance(mapper.config, str) else "its own parameters"
                raise InputError(f"--config {args.config}: {model_path} was learned with configuration {shown}, "
                                 "which it keeps; leave out --config or use another --model")
        echo(f"continuing {model_path}: {mapper.model_.n_clusters_} place categories, "
               f"environments {list(mapper.maps_)}")
    else:
        mapper = SemanticMapper(args.config or "A", object_names=list(object_names) if object_names else None,
                                categorizer=args.categorizer or "olarfdssom")
    env = args.environment or Path(str(args.bag or args.images or args.vectors)).stem
    if env in getattr(mapper, "maps_", {}):
        # a second tour of the same place: its map grows on (use another --environment for a new map)
        mapper.switch_environment(env)
        echo(f"continuing environment {env} ({mapper.maps_[env].n_nodes} nodes)")
    else:
        mapper.new_environment(env)
    if source.kind == "images":  # recognize once: the certainties, to map again with --vectors
        from ..io.sources import VectorWriter

        recorded = VectorWriter(out / "recognized.csv", object_names)
    rejected = 0
    trajectory = []
    viewers = viewer_outputs(args, env)
    outputs = page + viewers
    try:
        with tqdm(total=len(source), desc="frames", unit="frame", disable=None, file=sys.stderr) as bar, \
                following(viewers):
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
        from ..views.summary import label_notes

        figure.send({"semantic_map": ("plot_semantic_map", {
            "centers": m.centers_, "edges": m.edges_, "found": mapper.categories(env), "labels": mapper.names(),
            "colors": mapper.category_colors(),
            "label_notes": label_notes(mapper), "trajectory": np.array(trajectory) if trajectory else None,
            "title": f"Semantic map of {env}"})})
    with following(viewers):
        mapper.save(model_path)
    stats = source.stats
    echo(f"{env}: {stats.yielded} frames read, {stats.n_skipped} skipped by the reader"
           + (f" ({dict(stats.skipped)})" if stats.n_skipped else "")
           + f", {rejected} rejected; {m.n_nodes} nodes, {m.n_edges} edges, "
           + (f"{len(set(mapper.categories(env).tolist()))} place categories in this map "
              f"({mapper.model_.n_clusters_} in the model)" if m.n_nodes and mapper.model_.n_clusters_
              else f"{mapper.model_.n_clusters_} place categories"))
    if recorded is not None:
        echo(f"wrote the recognized objects of {recorded.rows} frames to {recorded.path} "
               f"(map them again with --vectors {recorded.path})")
    if figure.inputs:
        figure.finish()
        echo(f"wrote {model_path} and {out / 'semantic_map.png'}")
    elif not m.n_nodes:
        echo(f"wrote {model_path} (no frame was mapped: no figure)")
    else:
        echo(f"wrote {model_path} (no place category yet: the robot never left its first place)")
    end_live(page, viewers)
    return 0


def cmd_export(args) -> int:
    """Write the map of a saved model for Foxglove (MCAP) and/or RViz (ROS 2 bag)."""
    from ..core.mapper import SemanticMapper

    if not (args.mcap or args.ros2_bag):
        raise InputError("export: give --mcap FILE and/or --ros2-bag DIR")
    from ..core.validation import existing_file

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
        from ..views.viewers.mcap import export_mcap

        written.append(export_mcap(mapper, args.mcap, env, stamp))
    if args.ros2_bag:
        from ..views.viewers.ros2 import export_ros2_bag

        try:
            written.append(export_ros2_bag(mapper, args.ros2_bag, env, stamp))
        except BaseException:
            for path in written:  # all or nothing
                Path(path).unlink()
            raise
    m = mapper.maps_[env]
    echo(f"{env}: {m.n_nodes} nodes, {m.n_edges} edges, {mapper.model_.n_clusters_} place categories; "
           f"wrote {' and '.join(str(p) for p in written)}")
    return 0


def recognized(args, source):
    """The frames of ``source`` (subsampled by --every / --max-rate) with their
    object vectors, recognized by the network of the arguments for images; and
    the object names."""
    from ..io.sources import subsample

    every = seconds_between_frames(args)
    frames = subsample(source, every) if every else source
    if source.kind != "images":
        return frames, source.object_names
    from ..recognition.networks import ImageNetRecognizer, recognize_frames

    objects = [o.strip() for o in args.objects.split(",")] if args.objects else None
    try:
        recognizer = ImageNetRecognizer(model=args.recognizer, objects=objects, weights=args.weights,
                                        device=args.device, batch_size=args.batch_size, runtime=args.runtime)
    except ImportError as exc:  # torch missing: one line naming the extra
        raise InputError(str(exc)) from None
    frames = recognize_frames(frames, recognizer, batch_size=args.batch_size,
                              keep_images=getattr(args, "mcap_images", False))
    return frames, recognizer.object_names


def seconds_between_frames(args) -> float:
    """Seconds between kept frames, 0 to keep them all (argparse has checked that the
    number is positive and that only one of the two options is given)."""
    if args.max_rate is not None:
        return 1.0 / args.max_rate
    return args.every or 0.0


def cmd_recognize(args) -> int:
    """Only the recognition step: a bag or an image folder -> a vector table."""
    from tqdm import tqdm

    from ..io.sources import VectorWriter, open_source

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
    frames, object_names = recognized(args, source)
    t0 = time.perf_counter()
    with VectorWriter(args.out, object_names) as out, \
            tqdm(total=len(source), desc="frames", unit="frame", disable=None, file=sys.stderr) as bar:
        for frame in frames:
            bar.update(1)
            out.write(frame)
    echo(f"wrote the objects of {out.rows} frames to {out.path} ({time.perf_counter() - t0:.1f} s); "
           f"map them with: semmap map --vectors {out.path}")
    return 0

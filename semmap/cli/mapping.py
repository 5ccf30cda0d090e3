"""``semmap map``, ``semmap recognize`` and ``semmap export``: a robot's recordings in, maps out."""
from __future__ import annotations

import contextlib
import sys
import time
from pathlib import Path

from ..exceptions import InputError
from ..tools.figures import FigureProcess
from .common import cli_words, echo, uninterrupted
from .live import end_live, finish_outputs, live_outputs, viewer_outputs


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


def _open_source(args, **inputs):
    """The input of the arguments, said in one line: what is read, from which topics, in which frame."""
    from ..io.sources import open_source

    extra = {"max_gap": args.max_gap} if args.max_gap is not None else {}
    if inputs.get("bag") is not None:
        extra.update(frame=getattr(args, "frame", None), base_frame=getattr(args, "base_frame", None))
    elif getattr(args, "frame", None) is not None or getattr(args, "base_frame", None) is not None:
        raise InputError("--frame and --base-frame go with --bag (the frames of its /tf)")
    source = open_source(**inputs, **extra)
    echo(f"reading {source.description}")
    return source


def _map(args, live: contextlib.ExitStack, figure: FigureProcess) -> int:
    import numpy as np

    from ..core.mapper import SemanticMapper
    from ..core.persistence import model_lock

    if args.mcap_images and not args.mcap:
        raise InputError("--mcap-images: goes with --mcap FILE")
    inputs = {"bag": args.bag, "image_topic": args.image_topic, "pose_topic": args.pose_topic,
              "images": args.images, "poses": args.poses, "vectors": args.vectors}
    if args.images is not None:
        inputs["pair_by"] = args.pair_by
    source = _open_source(args, **inputs)
    if args.mcap_images and source.kind != "images":
        raise InputError("--mcap-images: this input has no images (it gives object vectors)")
    frame_id = getattr(source, "frame", None)  # a bag's frame; tables name none
    frames, object_names = recognized(args, source)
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
        before = mapper.recording(env)["frame"]
        if before is not None and frame_id is not None and before != frame_id:
            # positions of two frames in one map would be a map of neither
            raise InputError(f"environment {env!r} of {model_path} was mapped in frame {before!r}; this input's "
                             f"positions are in {frame_id!r}: map it with --frame {before} (if its /tf joins the "
                             "two) or into another --environment")
        # a second tour of the same place: its map grows on (use another --environment for a new map)
        mapper.switch_environment(env)
        echo(f"continuing environment {env} ({mapper.maps_[env].n_nodes} nodes)")
    else:
        mapper.new_environment(env)
    viewers = viewer_outputs(args, env, frame=frame_id or "map")
    outputs = page + viewers
    recorded = None
    if source.kind == "images":  # recognize once: the certainties, to map again with --vectors
        from ..io.sources import VectorWriter

        try:
            recorded = VectorWriter(out / "recognized.csv", object_names)
        except BaseException as exc:
            finish_outputs(viewers, exc)
            raise
    counts = {"kept": 0, "rejected": 0}
    trajectory: list = []
    stamps: list = []  # the first and last stamp mapped (ns)
    interrupted = None
    try:
        interrupted = _map_frames(frames, source, mapper, recorded, outputs, counts, trajectory, stamps)
        if interrupted is not None and not counts["kept"]:
            raise interrupted  # stopped before the first frame: nothing to keep
        if interrupted is None and source.stats.yielded == 0 and len(source):
            raise InputError(source.explain_empty())  # nothing could be used: say why, write nothing
    except BaseException as exc:
        if recorded is not None:
            recorded.discard()
        finish_outputs(viewers, exc)
        raise
    if stamps:
        mapper.set_recording(env, frame=frame_id, first_ns=stamps[0], last_ns=stamps[-1])
    elif frame_id is not None:
        mapper.set_recording(env, frame=frame_id)
    if recorded is not None:
        recorded.close()
    m = mapper.maps_[env]
    if interrupted is None and m.n_nodes and mapper.model_.n_clusters_:  # drawn while the model is saved
        from ..views.summary import label_notes

        figure.send({"semantic_map": ("plot_semantic_map", {
            "centers": m.centers_, "edges": m.edges_, "found": mapper.categories(env), "labels": mapper.names(),
            "colors": mapper.category_colors(),
            "label_notes": label_notes(mapper), "trajectory": np.array(trajectory) if trajectory else None,
            "title": f"Semantic map of {env}"})})
    try:
        with uninterrupted():  # the save is atomic, and a Ctrl-C during it waits for its end
            mapper.save(model_path)
    except KeyboardInterrupt as exc:  # pressed while saving: the model is saved
        interrupted = interrupted or exc
    except BaseException as exc:
        finish_outputs(viewers, exc if interrupted is None else interrupted)
        raise
    _summary(args, env, source, mapper, counts)
    if recorded is not None:
        echo(f"wrote the recognized objects of {recorded.rows} frames to {recorded.path} "
               f"(map them again with --vectors {recorded.path})")
    if interrupted is not None:
        echo(f"wrote {model_path} (interrupted: it holds the {counts['kept'] - counts['rejected']} frames "
             "mapped until then)")
        finish_outputs(viewers, interrupted)
        raise interrupted
    if figure.inputs:
        figure.finish()
        echo(f"wrote {model_path} and {out / 'semantic_map.png'}")
    elif not m.n_nodes:
        echo(f"wrote {model_path} (no frame was mapped: no figure)")
    else:
        echo(f"wrote {model_path} (no place category yet: the robot never left its first place)")
    end_live(page, viewers)
    return 0


def _map_frames(frames, source, mapper, recorded, outputs, counts, trajectory, stamps):
    """Observe every frame; returns the KeyboardInterrupt of a Ctrl-C (the frames
    mapped until then are kept: the model, the vectors and the recordings agree),
    or None at the input's end."""
    from tqdm import tqdm

    from ..views.live import notify

    try:
        with tqdm(total=len(source), desc="frames", unit="frame", disable=None, file=sys.stderr) as bar:
            for frame in frames:
                bar.update(1)
                # one frame is mapped, recorded and shown whole, or not at all: a Ctrl-C waits for its end
                with uninterrupted():
                    counts["kept"] += 1
                    try:
                        mapper.observe(frame.position, frame.objects)
                    except InputError as exc:  # reported and counted, never dropped silently
                        counts["rejected"] += 1
                        if counts["rejected"] <= 5:
                            print(f"semmap: skipped frame {frame.origin}: {exc}", file=sys.stderr)
                        continue
                    trajectory.append(frame.position)
                    stamp = frame.nanoseconds()
                    if stamp is not None:
                        stamps[:] = [stamps[0] if stamps else stamp, stamp]
                    if recorded is not None:
                        recorded.write(frame)
                    notify(outputs, mapper, frame)
    except KeyboardInterrupt as exc:
        return exc
    return None


def _summary(args, env: str, source, mapper, counts: dict) -> None:
    """The line saying what was read, kept, skipped and mapped (in the command line's words)."""
    stats = source.stats
    m = mapper.maps_[env]
    every = seconds_between_frames(args)
    rate = (f" ({counts['kept']} kept by " + (f"--max-rate {args.max_rate:g}" if args.max_rate is not None
                                             else f"--every {args.every:g}") + ")") if every else ""
    line = (f"{env}: {stats.yielded} frames read{rate}, {stats.n_skipped} skipped by the reader"
            + (f" ({dict(stats.skipped)})" if stats.n_skipped else "")
            + f", {counts['rejected']} rejected; {m.n_nodes} nodes, {m.n_edges} edges, "
            + (f"{len(set(mapper.categories(env).tolist()))} place categories in this map "
               f"({mapper.model_.n_clusters_} in the model)" if m.n_nodes and mapper.model_.n_clusters_
               else f"{mapper.model_.n_clusters_} place categories"))
    echo(cli_words(line))
    unstamped = getattr(stats, "unstamped", None)
    if unstamped:
        echo("  unset (zero) header stamps took the bag's receive time: "
             + ", ".join(f"{n} on {topic}" for topic, n in sorted(unstamped.items())))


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
    from ..io.sources.stamps import format_stamp, seconds_to_ns

    recording = mapper.recording(env)
    frame = recording["frame"] or "map"
    if args.stamp is not None:
        stamp_ns, when = args.stamp, "--stamp"
    elif recording["last_ns"] is not None:  # the recording's own time base: the map as of its last frame
        stamp_ns, when = recording["last_ns"], "the last frame mapped"
    else:
        stamp_ns = seconds_to_ns(Path(args.model).stat().st_mtime)
        when = "the model file's time: this model does not say when its map was recorded"
    written = []
    if args.mcap:
        from ..views.viewers.mcap import export_mcap

        written.append(export_mcap(mapper, args.mcap, env, frame=frame, stamp_ns=stamp_ns))
    if args.ros2_bag:
        from ..views.viewers.ros2 import export_ros2_bag

        try:
            written.append(export_ros2_bag(mapper, args.ros2_bag, env, frame=frame, stamp_ns=stamp_ns,
                                           distro=args.ros2_distro))
        except BaseException:
            for path in written:  # all or nothing
                Path(path).unlink()
            raise
    echo(f"frame {frame}, stamped {format_stamp(stamp_ns)} ({when})")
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

    from ..io.sources import VectorWriter

    path = Path(args.input)
    if path.is_dir() and not (path / "metadata.yaml").is_file():  # not a ROS 2 bag: an image folder
        source = _open_source(args, images=path, poses=args.poses, pair_by=args.pair_by)
    else:
        if args.poses is not None:
            raise InputError("--poses goes with an image folder, not a bag")
        source = _open_source(args, bag=path, image_topic=args.image_topic, pose_topic=args.pose_topic)
    if source.kind != "images":
        raise InputError(f"{path}: holds no images to recognize")
    frames, object_names = recognized(args, source)
    t0 = time.perf_counter()
    out = VectorWriter(args.out, object_names)
    try:
        with tqdm(total=len(source), desc="frames", unit="frame", disable=None, file=sys.stderr) as bar:
            for frame in frames:
                bar.update(1)
                with uninterrupted():  # a row is written whole
                    out.write(frame)
    except KeyboardInterrupt:  # the frames recognized until then are kept: minutes of network time
        out.close()
        echo(f"wrote the objects of {out.rows} frames to {out.path} (interrupted: the frames recognized "
             f"until then); map them with: semmap map --vectors {out.path}")
        raise
    except BaseException:
        out.discard()
        raise
    if source.stats.yielded == 0 and len(source):
        out.discard()
        raise InputError(source.explain_empty())
    out.close()
    echo(f"wrote the objects of {out.rows} frames to {out.path} ({time.perf_counter() - t0:.1f} s); "
           f"map them with: semmap map --vectors {out.path}")
    return 0

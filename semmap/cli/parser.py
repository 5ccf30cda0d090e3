"""The ``semmap`` command line: every command, its options and their checks (the only module of
semmap that builds an argparse parser; the commands turn what it parses into plain arguments)."""
from __future__ import annotations

import argparse

from .. import __version__
from .common import LOCK_WAIT, TOKEN_ENV
from .compile import cmd_compile
from .data import cmd_data
from .demo import DEMO_LIVE_RATE, cmd_demo
from .mapping import cmd_export, cmd_map, cmd_recognize
from .names import cmd_ask, cmd_label, cmd_query, cmd_show
from .reproduce import EXPERIMENTS, RESEARCH, cmd_reproduce
from .search import cmd_search
from .serve import cmd_serve


class Parser(argparse.ArgumentParser):
    """argparse with every usage error on one line: ``semmap: error: ...`` (exit status 2)."""

    def error(self, message):
        message = message.removeprefix("argument ")
        self.exit(2, f"semmap: error: {message} (see `{self.prog} --help`)\n")


def at_least_one(text: str) -> int:
    """argparse type of counts (runs, samples, batch size, ...): an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _ask_count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 1 <= value <= 1000:
        raise argparse.ArgumentTypeError(f"must be between 1 and 1000, got {value}")
    return value


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def seconds_as_ns(text: str) -> int:
    """argparse type of a time stamp given in seconds: exact integer nanoseconds, from 0 on."""
    from ..io.sources.stamps import text_to_ns

    value = text_to_ns(text)
    if value is None or value < 0:
        raise argparse.ArgumentTypeError(f"expected seconds since 1970 (a number from 0 on), got {text!r}")
    return value


def add_frames(p: argparse.ArgumentParser) -> None:
    p.add_argument("--frame", metavar="F",
                   help="coordinate frame to map in (default: the poses' own frame, or map when the bag's /tf "
                        "puts map above it); another frame is reached through the bag's /tf and /tf_static")
    p.add_argument("--base-frame", metavar="F",
                   help="with poses from /tf (--pose-topic /tf, or a bag without a pose topic): the robot's "
                        "frame (default: base_link, else base_footprint)")


def add_ros2_distro(p: argparse.ArgumentParser) -> None:
    p.add_argument("--ros2-distro", default="jazzy", choices=["jazzy", "humble"],
                   help="which ROS 2 distributions play the --ros2-bag: jazzy (default; Iron, Jazzy, Kilted, "
                        "Rolling: metadata version 8) or humble (Humble: version 5)")


def add_config(p: argparse.ArgumentParser, default: str | None = "A") -> None:
    p.add_argument("--config", default=default, metavar="A|B|FILE",
                   help="parameter configuration: A or B (the published ones) or a JSON file" +
                        (f" (default: {default})" if default else ""))


def add_foxglove(p: argparse.ArgumentParser) -> None:
    p.add_argument("--foxglove", action="store_true",
                   help="stream the map live to Foxglove (WebSocket on 127.0.0.1; Ctrl-C to stop)")
    p.add_argument("--port", type=int, default=8765, help="port of --foxglove (default 8765)")


def add_wait(p: argparse.ArgumentParser) -> None:
    p.add_argument("--wait", type=float, default=LOCK_WAIT, metavar="S",
                   help=f"seconds to wait while another process changes the model file (default {LOCK_WAIT:g})")


def add_recognizer(p: argparse.ArgumentParser) -> None:
    p.add_argument("--objects", metavar="LIST",
                   help="comma-separated ImageNet classes to recognize (default: the 18 of the paper)")
    p.add_argument("--recognizer", default="inception_v3", metavar="MODEL",
                   help="torchvision classifier (default inception_v3)")
    p.add_argument("--weights", metavar="FILE", help="local weights file (default: torchvision's pretrained)")
    p.add_argument("--device", default="cpu", help="torch device of the recognizer: cpu, cuda, cuda:1, ... (default cpu)")
    p.add_argument("--batch-size", type=at_least_one, default=32, metavar="N",
                   help="images per forward pass of the recognizer (default 32)")
    p.add_argument("--runtime", default="torch", choices=["torch", "onnxruntime", "openvino"],
                   help="what runs the network: torch (default) or its ONNX export on ONNX Runtime or "
                        "OpenVINO, CPU only (pip install 'semmap[onnx]' / 'semmap[openvino]')")
    rate = p.add_mutually_exclusive_group()
    rate.add_argument("--every", type=positive_float, metavar="S",
                      help="keep one frame every S seconds of time stamps (recognize fewer frames)")
    rate.add_argument("--max-rate", type=positive_float, metavar="HZ", help="keep at most HZ frames per second")


def add_token(p: argparse.ArgumentParser, what: str = "the page") -> None:
    """--token / --token-file (one of them) and --allowed-host, for every command that serves the page."""
    token = p.add_mutually_exclusive_group()
    token.add_argument("--token", metavar="T", help=f"token {what} needs to change the model (default: "
                       f"${TOKEN_ENV}, else none on 127.0.0.1, generated and printed for any other host); "
                       "other users can see a command line: prefer --token-file or the variable")
    token.add_argument("--token-file", metavar="FILE", help="read the token from the first line of FILE")
    p.add_argument("--allowed-host", action="append", default=[], metavar="NAME",
                   help="a host name the page is opened by (e.g. robot.local), beyond localhost and IP "
                        "addresses; requests naming any other host are refused (DNS rebinding); repeatable")


def add_serve(p: argparse.ArgumentParser) -> None:
    p.add_argument("--serve", nargs="?", const="127.0.0.1:8765", metavar="[HOST:]PORT",
                   help="show the map live in a web page (default 127.0.0.1:8765) and keep serving "
                        "after the mapping until Ctrl-C")
    add_token(p)


def build_parser() -> argparse.ArgumentParser:
    """The parser of every ``semmap`` command.

    Examples
    --------
    >>> build_parser().parse_args(["demo", "--buildings", "2"]).buildings
    2
    """
    parser = Parser(
        prog="semmap", description="Incremental semantic mapping with unsupervised on-line learning "
                                   "(SEMMAP + OLARFDSSOM).")
    parser.add_argument("--version", action="version", version=f"semmap {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("demo", help="the full pipeline over simulated buildings (no data needed)")
    p.add_argument("--seed", type=int, default=0, help="seed of the buildings and the robot's runs (default 0)")
    p.add_argument("--buildings", type=at_least_one, default=3, metavar="N",
                   help="simulated buildings, one after another (default 3)")
    p.add_argument("--runs", type=at_least_one, default=3, metavar="R",
                   help="robot tours per building (default 3, like COLD)")
    p.add_argument("--out", default="out/demo", metavar="DIR", help="output folder (default out/demo)")
    add_config(p)
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    add_serve(p)
    p.add_argument("--rate", type=float, default=None, metavar="SAMPLES/S",
                   help=f"replay pace (default: full speed; {DEMO_LIVE_RATE:g} when a page or a viewer "
                        "follows the demo; 0: full speed)")
    add_foxglove(p)
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("reproduce", help="run the published evaluation on COLD-semCTG (topology, comparison, all data, over time)")
    p.add_argument("experiment", nargs="?", default="all", choices=EXPERIMENTS + ("all", "baselines") + RESEARCH,
                   help="an experiment, all of them, baselines: OLARFDSSOM against stock on-line "
                        "clusterers (needs the sklearn and river extras), or categorizer: the map-context "
                        "categorizer against the paper's method, the baselines and nearest-named naming "
                        "(docs/categorizer.md); the last two are not part of all")
    p.add_argument("--data", metavar="DIR", help="COLD-semCTG folder (default: $SEMMAP_DATA, then the user cache)")
    p.add_argument("--repetitions", type=at_least_one, default=30, metavar="R",
                   help="repetitions of the all-data and naming experiments (default 30)")
    p.add_argument("--seed", type=int, default=0, help="seed of the training orders (default 0)")
    add_config(p, default=None)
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
    b.add_argument("--samples", type=at_least_one, default=100, metavar="N",
                   help="LHS samples per method when tuning (default 100)")
    b.add_argument("--tune-repetitions", type=at_least_one, default=5, metavar="R",
                   help="repetitions per sample when tuning (default 5)")
    p.add_argument("--workers", type=at_least_one, default=None, metavar="W",
                   help="local worker processes of the baselines, the categorizer research and the naming "
                        "experiment (default: CPU count; 1: this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the baselines, the categorizer research and the naming experiment on a Dask "
                        "distributed cluster at ADDRESS")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("map", help="build or continue a semantic map from a bag, images + poses, or vectors")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--bag", metavar="FILE", help="ROS 1 (.bag) or ROS 2 bag")
    src.add_argument("--images", metavar="DIR", help="folder of images (with --poses)")
    src.add_argument("--vectors", metavar="FILE", help="ARFF/CSV of x, y and object certainties")
    p.add_argument("--image-topic", metavar="T", help="image topic of the bag (default: detected when there is one)")
    p.add_argument("--pose-topic", metavar="T", help="pose topic of the bag, or /tf for the robot's frame from TF "
                                                      "(default: detected when there is one; /tf without one)")
    add_frames(p)
    p.add_argument("--poses", metavar="FILE", help="pose table CSV: timestamp or file, x, y")
    p.add_argument("--pair-by", default="auto", choices=["auto", "file", "timestamp", "order"],
                   help="how images meet their poses (image folders)")
    p.add_argument("--max-gap", type=positive_float, default=None, metavar="S",
                   help="longest pose gap (s) to interpolate over (default 1)")
    add_recognizer(p)
    p.add_argument("--config", default=None, metavar="A|B|FILE",
                   help="parameter configuration of a new model: A or B (the published ones) or a JSON file "
                        "(default: A); a saved model keeps its own, and another one given here is refused")
    p.add_argument("--model", metavar="PATH", help="model file to continue and save (default OUT/model.semmap; "
                                                   "its folder must exist)")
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
    add_ros2_distro(p)
    add_foxglove(p)
    add_serve(p)
    add_wait(p)
    p.set_defaults(func=cmd_map)

    p = sub.add_parser("recognize", help="recognize the objects of a bag or image folder once, into a "
                                         "vector table that 'semmap map --vectors' reads")
    p.add_argument("input", metavar="INPUT", help="ROS 1 (.bag) or ROS 2 bag, or a folder of images")
    p.add_argument("--out", required=True, metavar="FILE", help="the vector table to write (CSV)")
    p.add_argument("--image-topic", metavar="T", help="image topic of the bag (default: detected when there is one)")
    p.add_argument("--pose-topic", metavar="T", help="pose topic of the bag, or /tf for the robot's frame from TF "
                                                      "(default: detected when there is one; /tf without one)")
    add_frames(p)
    p.add_argument("--poses", metavar="FILE", help="pose table CSV of an image folder (default: its poses.csv)")
    p.add_argument("--pair-by", default="auto", choices=["auto", "file", "timestamp", "order"],
                   help="how images meet their poses (image folders)")
    p.add_argument("--max-gap", type=positive_float, default=None, metavar="S",
                   help="longest pose gap (s) to interpolate over (default 1)")
    add_recognizer(p)
    p.set_defaults(func=cmd_recognize, out_is_file=True)

    p = sub.add_parser("serve", help="the semantic map of a saved model in a web page, where a person names places")
    p.add_argument("model", metavar="MODEL", help="model file (saved by demo or map); labels are saved into it")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1, this machine "
                   "only; any other needs a token)")
    p.add_argument("--port", type=int, default=8765, help="port (default 8765; 0: any free port)")
    add_token(p, "the page")
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("export", help="write a saved map for Foxglove (MCAP) or RViz (ROS 2 bag of markers)")
    p.add_argument("model", metavar="MODEL", help="model file (saved by semmap map or semmap demo)")
    p.add_argument("--mcap", metavar="FILE", help="new MCAP file for Foxglove")
    p.add_argument("--ros2-bag", metavar="DIR", help="new ROS 2 bag folder (MarkerArray on /semmap/markers)")
    p.add_argument("--environment", metavar="NAME", help="which map (default: the last one observed)")
    p.add_argument("--stamp", type=seconds_as_ns, default=None, metavar="S",
                   help="time of the messages, s since 1970 (default: the last frame mapped in that environment; "
                        "for models saved before semmap kept it, the model file's time)")
    add_ros2_distro(p)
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
    which.add_argument("--room", metavar="ENV:NODE", help="name the room around this place: the places "
                       "connected to it through places of its category")
    p.add_argument("text", metavar="TEXT", help="the name, e.g. kitchen")
    p.add_argument("--remove", action="store_true",
                   help="remove the label(s) TEXT of that cluster, place or room instead")
    add_wait(p)
    p.epilog = ("A place you name is called so until you rename it or remove the label; the other places "
                "take the name of the nearest named place (docs/naming.md). A category's own name is the one "
                "most of the labels falling in it give (ties: the most recent). The file is changed under its "
                "lock, atomically.")
    p.set_defaults(func=cmd_label)

    p = sub.add_parser("ask", help="the places whose names would help most: what to name next")
    p.add_argument("model", metavar="MODEL", help="model file (saved by semmap map or the demo)")
    p.add_argument("--environment", metavar="E", help="ask about this environment only (default: every map)")
    p.add_argument("-n", type=_ask_count, default=5, metavar="N", help="how many places (default 5)")
    p.add_argument("--json", action="store_true", help="print JSON for programs")
    p.set_defaults(func=cmd_ask)

    p = sub.add_parser("query", help="the shortest way through a saved map to a named place")
    p.add_argument("model", metavar="MODEL", help="model file (saved by semmap map or the demo)")
    p.add_argument("--environment", metavar="E", help="the map to search (default: the model's current one)")
    start = p.add_mutually_exclusive_group(required=True)
    start.add_argument("--from", dest="from_", metavar="X,Y", help="start at this position")
    start.add_argument("--node", type=int, metavar="N", help="start at this node")
    p.add_argument("--to", required=True, metavar="TEXT",
                   help="a place's name: the way to the nearest place called so (or a category id)")
    p.add_argument("--json", action="store_true", help="print JSON for programs")
    p.set_defaults(func=cmd_query)

    p = sub.add_parser("search", help="Latin Hypercube parameter search scored by the all-data protocol")
    p.add_argument("--samples", type=at_least_one, default=100, metavar="N",
                   help="configurations drawn by the Latin Hypercube (default 100)")
    p.add_argument("--repetitions", type=at_least_one, default=5, metavar="R",
                   help="repetitions of each all-data condition per configuration (default 5)")
    p.add_argument("--workers", type=at_least_one, default=None, metavar="W",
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
                                   "The first process that finds no compiled kernels starts this compile in "
                                   "the background by itself (SEMMAP_AUTO_COMPILE=0: not).")
    p.add_argument("--status", action="store_true",
                   help="only say where the compiled kernels are and whether they are current")
    p.add_argument("--force", action="store_true", help="compile again even when up-to-date kernels exist")
    p.add_argument("--wait", action="store_true",
                   help="wait for a compile running in the background; exit status 1 if no kernels result")
    p.add_argument("--background", action="store_true", help=argparse.SUPPRESS)  # what a process starts by itself
    p.add_argument("--folder", help=argparse.SUPPRESS)
    p.set_defaults(func=cmd_compile)
    return parser

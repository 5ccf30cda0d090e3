"""Typical mistakes with every `semmap` subcommand, run as a user runs them (a real
subprocess): exit status 2, one line ``semmap: error: ...`` on stderr naming the
problem, no traceback, and no empty output folder left behind."""
from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from semmap.cli import build_parser

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A folder with a file, an empty folder and a small vector file."""
    root = tmp_path_factory.mktemp("mistakes")
    (root / "a-file").write_text("not a folder")
    (root / "a-folder").mkdir()
    (root / "vectors.csv").write_text("x,y,desk,stove\n0,0,0.9,0\n1.5,0,0.8,0\n3,0,0,0.9\n4.5,0,0,0.8\n")
    (root / "bad.json").write_text("{not json")
    return root


def closed_port_url() -> str:
    with socket.socket() as sock:  # a port nobody listens on once closed
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    return f"http://127.0.0.1:{port}/dataset/"


def run_semmap(args, cwd, env=None, timeout=120):
    environment = {**os.environ, "PYTHONPATH": str(REPO), "NO_PROXY": "127.0.0.1", **(env or {})}
    return subprocess.run([sys.executable, "-m", "semmap.cli", *args], cwd=cwd, env=environment,
                          capture_output=True, text=True, timeout=timeout)


def assert_one_line_error(result, *fragments):
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr and "Traceback" not in result.stdout
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("semmap: error: "), lines[0]
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


# (arguments, fragments the error line must contain); "OUT" is a folder that must not exist afterwards
MISTAKES = {
    "demo: zero buildings": (["demo", "--buildings", "0", "--out", "OUT"], ["--buildings: must be at least 1, got 0"]),
    "demo: runs not a number": (["demo", "--runs", "three", "--out", "OUT"], ["--runs: expected a whole number"]),
    "demo: unknown config": (["demo", "--config", "C", "--out", "OUT"], ["unknown configuration 'C'"]),
    "demo: config not JSON": (["demo", "--config", "bad.json", "--out", "OUT"], ["bad.json: not valid JSON"]),
    "demo: out is a file": (["demo", "--out", "a-file"], ["--out a-file: is a file, expected a folder"]),
    "reproduce: unknown experiment": (["reproduce", "topologie"], ["invalid choice: 'topologie'"]),
    "reproduce: missing data": (["reproduce", "--data", "nowhere", "--out", "OUT"],
                                ["folder nowhere (from --data) does not exist"]),
    "reproduce: data is a file": (["reproduce", "--data", "a-file", "--out", "OUT"],
                                  ["a-file (from --data) is a file, expected a folder"]),
    "reproduce: empty data folder": (["reproduce", "--data", "a-folder", "--out", "OUT"],
                                     ["COLD-semCTG file missing", "from --data"]),
    "reproduce: zero repetitions": (["reproduce", "--repetitions", "0", "--out", "OUT"],
                                    ["--repetitions: must be at least 1, got 0"]),
    "reproduce: unknown config": (["reproduce", "--config", "C", "--out", "OUT"], ["unknown configuration 'C'"]),
    "search: zero samples": (["search", "--samples", "0", "--out", "OUT"], ["--samples: must be at least 1, got 0"]),
    "search: zero workers": (["search", "--workers", "0", "--out", "OUT"], ["--workers: must be at least 1, got 0"]),
    "search: missing data": (["search", "--data", "nowhere", "--out", "OUT"], ["folder nowhere (from --data)"]),
    "search: out is a file": (["search", "--data", "DATA", "--out", "a-file"],
                              ["--out a-file: is a file, expected a folder"]),
    "map: no input": (["map", "--out", "OUT"], ["one of the arguments --bag --images --vectors is required"]),
    "map: missing vectors": (["map", "--vectors", "nothing.csv", "--out", "OUT"], ["nothing.csv: file not found"]),
    "map: a folder for the vectors": (["map", "--vectors", "a-folder", "--out", "OUT"],
                                      ["a-folder: is a folder, expected a file"]),
    "map: out is a file": (["map", "--vectors", "vectors.csv", "--out", "a-file"],
                           ["--out a-file: is a file, expected a folder"]),
    "map: model is a folder": (["map", "--vectors", "vectors.csv", "--model", "a-folder", "--out", "OUT"],
                               ["--model a-folder: is a folder, expected a model file"]),
    "map: model is not a model": (["map", "--vectors", "vectors.csv", "--model", "bad.json", "--out", "OUT"],
                                  ["bad.json"]),
    "map: unknown config": (["map", "--vectors", "vectors.csv", "--config", "C", "--out", "OUT"],
                            ["unknown configuration 'C'"]),
    "map: zero batch size": (["map", "--vectors", "vectors.csv", "--batch-size", "0", "--out", "OUT"],
                             ["--batch-size: must be at least 1, got 0"]),
    "map: negative gap": (["map", "--vectors", "vectors.csv", "--max-gap", "-1", "--out", "OUT"],
                          ["--max-gap: must be a positive number, got -1"]),
    "map: images is a file": (["map", "--images", "a-file", "--out", "OUT"], ["a-file: is a file, expected an image folder"]),
    "map: missing bag": (["map", "--bag", "tour.bag", "--out", "OUT"], ["tour.bag: bag file not found"]),
    "data: unknown dataset": (["data", "download", "imagenet"], ["invalid choice: 'imagenet'"]),
    "data: dest is a file": (["data", "download", "cold", "--dest", "a-file", "--quiet"],
                             ["a-file: is a file, expected a folder"]),
    "data: server down": (["data", "download", "cold", "--dest", "OUT", "--url", "URL", "--quiet"],
                          ["could not download http://127.0.0.1:"]),
    "recognize: missing bag": (["recognize", "tour.bag", "--out", "objects.csv"], ["tour.bag: bag file not found"]),
    "recognize: folder without poses": (["recognize", "a-folder", "--out", "objects.csv"],
                                        ["no pose table given and no poses.csv"]),
    "serve: missing model": (["serve", "robot.semmap", "--port", "0"], ["robot.semmap: model file not found"]),
    "serve: a folder for the model": (["serve", "a-folder", "--port", "0"], ["a-folder: is a folder"]),
    "serve: bad port": (["serve", "vectors.csv", "--port", "-5"], ["port in 0..65535"]),
    "export: missing model": (["export", "robot.semmap", "--mcap", "map.mcap"], ["robot.semmap: model file not found"]),
    "export: not a model": (["export", "vectors.csv", "--mcap", "map.mcap"], ["vectors.csv: unreadable"]),
    "reproduce baselines: zero samples": (["reproduce", "baselines", "--samples", "0"],
                                          ["--samples: must be at least 1, got 0"]),
    "reproduce: screen without categorizer": (["reproduce", "all-data", "--screen", "--out", "OUT"],
                                              ["--screen belongs to `semmap reproduce categorizer`"]),
    "unknown command": (["mapp"], ["invalid choice: 'mapp'"]),
    "unknown option": (["demo", "--colour", "red"], ["unrecognized arguments: --colour red"]),
}


@pytest.mark.parametrize("case", list(MISTAKES))
def test_a_mistake_gives_one_line_and_status_2(case, workdir, cold_dir, tmp_path):
    args, fragments = MISTAKES[case]
    out = tmp_path / "out" / "new"
    args = [str(out) if a == "OUT" else str(cold_dir) if a == "DATA" else closed_port_url() if a == "URL" else a
            for a in args]
    result = run_semmap(args, cwd=workdir, env={"SEMMAP_DATA": str(cold_dir)})
    assert_one_line_error(result, *fragments)
    assert not (tmp_path / "out").exists(), "a failed command left a folder behind"
    assert (workdir / "a-file").read_text() == "not a folder"
    assert sorted(p.name for p in workdir.iterdir()) == ["a-file", "a-folder", "bad.json", "vectors.csv"]


def _subcommands(parser: argparse.ArgumentParser, prefix=()):
    """(command words, parser) of every subcommand, nested ones included."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*prefix, name), sub
                yield from _subcommands(sub, (*prefix, name))


def test_every_subcommand_answers_a_bad_option_with_one_line(tmp_path):
    commands = [words for words, _ in _subcommands(build_parser())]
    assert {"demo", "reproduce", "search", "map", "data", "recognize", "serve", "export"} <= {w[0] for w in commands}
    for words in commands:
        result = run_semmap([*words, "--no-such-option"], cwd=tmp_path)
        assert_one_line_error(result)  # the option, or a missing required argument, is named


def test_every_option_has_a_help_text():
    missing = []
    for words, sub in [((), build_parser()), *_subcommands(build_parser())]:
        for action in sub._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            if not action.help:
                missing.append(" ".join(("semmap", *words, *(action.option_strings or [action.dest]))))
    assert missing == []


def test_a_second_tour_of_an_environment_says_it_continues(workdir, tmp_path):
    out = tmp_path / "out"
    first = run_semmap(["map", "--vectors", "vectors.csv", "--environment", "floor-2", "--out", str(out)], cwd=workdir)
    assert first.returncode == 0, first.stderr
    assert "continuing environment" not in first.stdout
    again = run_semmap(["map", "--vectors", "vectors.csv", "--environment", "floor-2", "--out", str(out)], cwd=workdir)
    assert again.returncode == 0, again.stderr
    assert "continuing environment floor-2 (4 nodes)" in again.stdout

"""Live Foxglove and Ctrl-C: a client on loopback speaking the Foxglove WebSocket
protocol (``websockets``) follows the map while it is learned, and an interrupted
recording is always either complete or gone, and said so.

Every wait is bounded (``asyncio.wait_for`` / ``subprocess`` timeouts); servers
listen on 127.0.0.1 only, on a port the system picks (``--port 0``).
"""
from __future__ import annotations

import asyncio
import json
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("foxglove")
websockets = pytest.importorskip("websockets")
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate  # noqa: E402

from semmap import SemanticMapper  # noqa: E402
from semmap.views.live import feed  # noqa: E402
from semmap.io.sources import ObjectVectorSource  # noqa: E402
from semmap.views.viewers import finish_outputs, open_outputs  # noqa: E402
from semmap.views.viewers.foxglove_live import FoxgloveServer  # noqa: E402

from test_viewers import (  # noqa: E402  (helpers only)
    SMALL_COLD,
    check_scene_update,
    expected_map,
    of_topic,
    read_mcap,
    read_ros2_bag,
)

REPO = Path(__file__).resolve().parents[1]
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


async def follow_map(url: str, wanted: int = 1, timeout: float = 60.0, growing: int = 0,
                     subprotocols=SUBPROTOCOLS) -> list[tuple[int, SceneUpdate]]:
    """Connect (offering ``subprotocols``), subscribe to /semmap/map once it is
    advertised, and return the messages (log time ns, decoded SceneUpdate) until
    ``wanted`` came and the maps had ``growing`` different node counts."""
    received = []

    def enough() -> bool:
        return len(received) >= wanted and len({node_count(u) for _, u in received}) >= growing

    async def run():
        async with websockets.connect(url, subprotocols=subprotocols, open_timeout=timeout) as ws:
            # the server answers in the client's own name of the protocol
            assert ws.subprotocol == ("foxglove.sdk.v1" if "foxglove.sdk.v1" in subprotocols else subprotocols[0])
            info = json.loads(await ws.recv())
            assert info["op"] == "serverInfo" and info["name"] == "semmap"
            while not enough():
                message = await ws.recv()
                if isinstance(message, str):
                    data = json.loads(message)
                    if data["op"] == "advertise":
                        for channel in data["channels"]:
                            if channel["topic"] == "/semmap/map":
                                assert channel["schemaName"] == "foxglove.SceneUpdate"
                                assert channel["encoding"] == "protobuf"
                                await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                                    {"id": 7, "channelId": channel["id"]}]}))
                    continue
                opcode, subscription, log_time = struct.unpack_from("<BIQ", message)
                if opcode != 1:  # only message data is asked for
                    continue
                assert subscription == 7
                update = SceneUpdate()
                update.ParseFromString(message[13:])
                received.append((log_time, update))

    await asyncio.wait_for(run(), timeout)
    return received


def node_count(update: SceneUpdate) -> int:
    return sum(e.id.startswith("node/") for e in update.entities)


def port_is_free(port: int, within: float = 5.0) -> bool:
    """Nobody listens on 127.0.0.1:port any more (connections are refused) within ``within`` s."""
    deadline = time.monotonic() + within
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
        except ConnectionRefusedError:
            return True
        if time.monotonic() > deadline:
            return False
        time.sleep(0.1)


@pytest.fixture(scope="module")
def cold_run(cold_dir) -> ObjectVectorSource:
    return ObjectVectorSource(cold_dir / "paths" / SMALL_COLD)


# --------------------------------------------------------------------------- in process


def test_a_foxglove_client_follows_the_map_while_it_is_learned(cold_run):
    server = FoxgloveServer(0, rate=50.0)
    sm = SemanticMapper("A")
    sm.new_environment("lab")
    try:
        assert server.url == f"ws://127.0.0.1:{server.port}" and server.port > 0
        done = threading.Event()

        def learn():  # ~4 s: a robot streaming 150 samples a second
            try:
                feed(sm, cold_run.positions, cold_run.objects, [server], rate=150.0, chunk=8)
            finally:
                done.set()

        worker = threading.Thread(target=learn)
        started = time.time()
        worker.start()
        received = asyncio.run(follow_map(server.url, growing=3))
        assert not done.is_set()  # the updates came while the mapper was learning
        worker.join(60)
        counts = [node_count(u) for _, u in received]
        assert counts == sorted(counts) and counts[0] < counts[-1]
        times = [t for t, _ in received]
        assert times == sorted(times) and started * 1e9 <= times[0] <= time.time() * 1e9  # wall-clock stamps
        # once learning stopped, the map a viewer that connects now gets is the model's
        stop = threading.Event()

        def republish():  # as ``hold`` does, for viewers that connect late
            while not stop.wait(0.2):
                server.publish()

        publisher = threading.Thread(target=republish)
        publisher.start()
        try:
            [(_, last)] = asyncio.run(follow_map(server.url, timeout=30))
        finally:
            stop.set()
            publisher.join()
        check_scene_update(last, expected_map(sm, "lab"))
    finally:
        server.close()
    assert port_is_free(server.port)


@pytest.mark.parametrize("subprotocol", ["foxglove.sdk.v1", "foxglove.websocket.v1"])
def test_clients_offering_either_name_of_the_protocol_connect(subprotocol, cold_run):
    """The Foxglove SDK serves "foxglove.sdk.v1" only; older Foxglove Studio and
    Lichtblick offer "foxglove.websocket.v1", the same protocol by its older name:
    both get the map (a relay renames it in the handshake)."""
    server = FoxgloveServer(0)
    sm = SemanticMapper("A")
    sm.new_environment("lab")
    feed(sm, cold_run.positions[:200], cold_run.objects[:200], [server])
    stop = threading.Event()

    def republish():
        while not stop.wait(0.1):
            server.publish()

    publisher = threading.Thread(target=republish)
    publisher.start()
    try:
        [(_, update)] = asyncio.run(follow_map(server.url, timeout=30, subprotocols=[subprotocol]))
        check_scene_update(update, expected_map(sm, "lab"))

        async def refused():  # a client speaking neither is refused, as by the SDK itself
            with pytest.raises(websockets.exceptions.InvalidStatus) as info:
                async with websockets.connect(server.url, subprotocols=["other.v1"], open_timeout=30):
                    pass
            return info.value.response.status_code

        assert asyncio.run(refused()) == 400
    finally:
        stop.set()
        publisher.join()
        server.close()
    assert port_is_free(server.port)


def test_a_taken_port_is_one_clear_error(cold_run):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(Exception) as info:
            FoxgloveServer(port)
        assert f"cannot serve Foxglove on 127.0.0.1:{port}" in str(info.value)
        assert "--port" in str(info.value)


def test_after_an_error_partial_recordings_are_removed_and_said_so(tmp_path, capsys, cold_run):
    sm = SemanticMapper("A")
    sm.new_environment("lab")
    outputs = open_outputs(mcap=tmp_path / "a.mcap", ros2_bag=tmp_path / "bag")
    feed(sm, cold_run.positions[:100], cold_run.objects[:100], outputs, stamps=np.arange(100.0))
    finish_outputs(outputs, RuntimeError("the bag is truncated"))
    err = capsys.readouterr().err
    assert f"removed the partial {tmp_path / 'a.mcap'}" in err and f"removed the partial {tmp_path / 'bag'}" in err
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- real processes, SIGINT


def start(*argv, cwd: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "semmap.cli", *map(str, argv)], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def server_line(proc: subprocess.Popen) -> str:
    """The line that gives the server's address (after the one saying what is read)."""
    for _ in range(5):
        line = proc.stdout.readline()
        if "ws://" in line or not line:
            return line
    return line


def test_demo_streams_live_to_foxglove_and_stops_cleanly_on_ctrl_c(tmp_path):
    proc = start("demo", "--foxglove", "--port", "0", "--buildings", "1", "--runs", "1", "--rate", "400",
                 "--no-figures", "--out", tmp_path / "demo", cwd=tmp_path)
    try:
        line = server_line(proc)  # printed once the server is up
        match = re.search(r"ws://127\.0\.0\.1:(\d+)", line)
        assert match, (line, proc.stderr.read() if proc.poll() is not None else "")
        received = asyncio.run(follow_map(match.group(0), growing=3, timeout=90))
        counts = [node_count(u) for _, u in received]
        assert counts == sorted(counts) and counts[-1] > counts[0]
        assert proc.poll() is None  # still mapping (5674 samples at 400/s)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().endswith("semmap: interrupted")
    assert port_is_free(int(match.group(1)))


def test_ctrl_c_while_recording_leaves_complete_files(tmp_path, cold_run):
    """SIGINT while ``semmap map`` records an MCAP and a ROS 2 bag of a long input:
    both files are closed and complete, hold the map up to the interruption, and
    the run says so."""
    n = 40 * len(cold_run)  # the run driven forty times: ~27000 frames at 10 Hz
    times = 1.7e9 + 0.1 * np.arange(n)
    positions = np.tile(cold_run.positions, (40, 1))
    objects = np.tile(cold_run.objects, (40, 1))
    path = tmp_path / "long.csv"
    rows = ["timestamp,x,y," + ",".join(cold_run.object_names)]
    rows += [f"{t:.1f},{x!r},{y!r}," + ",".join(f"{v:.6g}" for v in row)
             for t, (x, y), row in zip(times, positions.tolist(), objects.tolist())]
    path.write_text("\n".join(rows) + "\n")
    proc = start("map", "--vectors", path, "--out", tmp_path / "out", "--mcap", tmp_path / "long.mcap",
                 "--ros2-bag", tmp_path / "bag", cwd=tmp_path)
    try:
        # well inside the mapping loop: the MCAP writer has written its first chunk of messages
        deadline = time.monotonic() + 180
        while not any(p.stat().st_size > 10_000 for p in tmp_path.glob(".semmap-partial-*/long.mcap")):
            assert proc.poll() is None and time.monotonic() < deadline, "the recording never got going"
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().endswith("semmap: interrupted")
    for name in ("long.mcap", "bag"):
        assert f"wrote {tmp_path / name}:" in out and "(interrupted: it holds what was mapped until then)" in out
    assert not list(tmp_path.glob(".semmap-partial-*"))
    messages = read_mcap(tmp_path / "long.mcap")  # complete: summary, statistics, every message decodes
    poses = of_topic(messages, "/semmap/pose")
    assert 0 < len(poses) < n
    bag = read_ros2_bag(tmp_path / "bag")
    # the two recordings hold the same frames (a Ctrl-C waits for the frame being
    # mapped to reach every output) and the same last map
    mcap_times, bag_times = [t for t, _ in poses], [t for t, _ in of_topic(bag, "/semmap/pose")]
    assert mcap_times == bag_times
    last_update = of_topic(messages, "/semmap/map")[-1][1]
    last_array = of_topic(bag, "/semmap/markers")[-1][1]
    spheres = [m for m in last_array.markers if m.ns == "nodes"]
    assert node_count(last_update) == len(spheres) > 0
    # and the model is saved with the frames mapped until then, as the recordings show them
    assert f"wrote {tmp_path / 'out' / 'model.semmap'} (interrupted: it holds the {len(poses)} frames" in out
    model = SemanticMapper.load(tmp_path / "out" / "model.semmap")
    assert model.maps_["long"].n_nodes == len(spheres)
    assert model.recording("long")["last_ns"] == mcap_times[-1]


def test_map_with_foxglove_serves_the_final_map_until_ctrl_c(tmp_path, cold_dir):
    proc = start("map", "--vectors", cold_dir / "paths" / SMALL_COLD, "--out", tmp_path / "out",
                 "--environment", "run", "--foxglove", "--port", "0", cwd=tmp_path)
    try:
        match = re.search(r"ws://127\.0\.0\.1:(\d+)", server_line(proc))
        assert match
        lines = []
        while not any(line.startswith("serving the map on ") for line in lines):  # mapping done
            lines.append(proc.stdout.readline())
            assert lines[-1], (lines, proc.poll())
        [(_, last)] = asyncio.run(follow_map(match.group(0), timeout=60))  # a viewer connecting after the end
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    check_scene_update(last, expected_map(SemanticMapper.load(tmp_path / "out" / "model.semmap"), "run"))
    assert port_is_free(int(match.group(1)))

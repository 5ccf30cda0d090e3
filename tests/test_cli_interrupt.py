"""Ctrl-C at any moment of a real `semmap` process -- while Python imports numpy,
numba and the kernels, and while the command works -- gives one line
``semmap: interrupted`` and exit status 130, never a traceback."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

# The moments, found by watching which libraries the process has loaded (Linux
# /proc/PID/maps): while numpy loads (the command's first imports), a second later
# (the simulator at work), while numba's LLVM loads (at the first kernel call) and
# just after (the mapping).
# With kernels compiled ahead of time (`semmap compile`) numba never loads: the
# kernel module does instead.
MOMENTS = {
    "numpy loading": ("numpy", 0.0),
    "simulating": ("numpy", 1.0),
    "numba loading": ("llvmlite", 0.0),
    "mapping": ("llvmlite", 0.3),
    "compiled kernels loading": ("_semmap_kernels_", 0.0),  # mapping then takes a fraction of a second
}


def start_demo(out: Path, kernels: Path | None = None) -> subprocess.Popen:
    """The demo under numba's JIT, or with the compiled kernels in ``kernels``."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    if kernels is None:
        env["SEMMAP_DISABLE_AOT"] = "1"
    else:
        env["SEMMAP_KERNEL_CACHE"] = str(kernels)
    return subprocess.Popen([sys.executable, "-m", "semmap.cli", "demo", "--buildings", "12", "--no-figures",
                             "--out", str(out)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_until_loaded(process: subprocess.Popen, library: str, timeout: float = 60.0) -> None:
    maps = Path(f"/proc/{process.pid}/maps")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            pytest.fail(f"semmap ended before loading {library}: {process.stderr.read()}")
        try:
            if library in maps.read_text():
                return
        except OSError:
            pass
        time.sleep(0.002)
    pytest.fail(f"semmap did not load {library} within {timeout} s")


def interrupt(process: subprocess.Popen) -> tuple[str, str]:
    process.send_signal(signal.SIGINT)
    try:
        return process.communicate(timeout=60)
    finally:
        process.kill()


def exit_status(process: subprocess.Popen) -> int:
    """The status a shell reports. After a KeyboardInterrupt that passed through an
    exec() of source text (numba and dataclasses generate code so), CPython ends the
    process by SIGINT even when the program handled it: shells report 128 + 2 = 130."""
    return 128 - process.returncode if process.returncode < 0 else process.returncode


pytestmark = pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs Linux /proc")


@pytest.mark.parametrize("moment", list(MOMENTS))
def test_ctrl_c_gives_one_line_and_status_130(moment, tmp_path, request):
    library, delay = MOMENTS[moment]
    out = tmp_path / "demo"
    process = start_demo(out, request.getfixturevalue("kernel_folder") if "compiled" in moment else None)
    wait_until_loaded(process, library)
    time.sleep(delay)
    if process.poll() is not None:
        pytest.fail(f"the demo ended before the interrupt: {process.stderr.read()}")
    stdout, stderr = interrupt(process)
    assert exit_status(process) == 130, (process.returncode, stderr)
    assert process.returncode in (130, -signal.SIGINT)
    assert stderr == "semmap: interrupted\n"
    assert "Traceback" not in stdout
    # nothing half-written: no folder at all, or one holding only complete files
    assert not out.exists() or all(not p.name.endswith(".tmp") for p in out.iterdir())


def test_a_second_ctrl_c_while_stopping_changes_nothing(tmp_path):
    process = start_demo(tmp_path / "demo")
    wait_until_loaded(process, "llvmlite")
    time.sleep(0.3)
    process.send_signal(signal.SIGINT)
    _, stderr = interrupt(process)
    assert exit_status(process) == 130 and stderr == "semmap: interrupted\n"


def test_the_command_starts_without_numpy():
    """What runs before main's handler (the console script's `from semmap.cli import
    main`) loads no numpy, scipy or numba: a Ctrl-C then would give a traceback."""
    code = "import sys, semmap.cli; print(sorted({'numpy', 'scipy', 'numba'} & set(sys.modules)))"
    result = subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": str(REPO)},
                            capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"


#: A `semmap` command whose work is half finalizers (as numba's and llvmlite's frees are
#: while kernels load): a Ctrl-C often lands in a ``__del__``, where Python can only print
#: "Exception ignored ... KeyboardInterrupt" and go on.
FINALIZING = """
import sys, time
from semmap.cli import entry

class Finalized:
    def __del__(self):
        t = time.monotonic()
        while time.monotonic() - t < 0.05:
            pass

def work(args):
    print("ready", flush=True)
    for _ in range(100):
        Finalized()
        t = time.monotonic()
        while time.monotonic() - t < 0.05:
            pass
    print("finished", flush=True)
    return 0

build = entry.build_parser
def parser():
    p = build()
    next(a for a in p._actions if a.dest == "command").add_parser("finalize").set_defaults(func=work)
    return p
entry.build_parser = parser
sys.exit(entry.main(["finalize"]))
"""


@pytest.mark.parametrize("delay", [0.1, 0.33, 0.6, 0.85])
def test_a_ctrl_c_that_lands_in_a_finalizer_still_stops_the_command(delay):
    process = subprocess.Popen([sys.executable, "-c", FINALIZING], env={**os.environ, "PYTHONPATH": str(REPO)},
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert process.stdout.readline() == "ready\n"
    time.sleep(delay)
    stdout, stderr = interrupt(process)
    assert exit_status(process) == 130, (process.returncode, stderr)
    assert stderr == "semmap: interrupted\n"  # not "Exception ignored in: ... KeyboardInterrupt"
    assert "finished" not in stdout

"""PNG figures drawn by a second process while the command works (``semmap reproduce``, ``semmap map``)."""
from __future__ import annotations

import sys
from pathlib import Path


def save_figure(fig, path: Path) -> None:
    """Write a PNG complete or not at all (a stopped process leaves no half file)."""
    part = path.with_name(path.name + ".part")
    fig.savefig(part, format="png", dpi=120, bbox_inches="tight")
    part.replace(path)


def draw_figures(out: Path, inputs: dict) -> dict:
    from ..reporting import plots as plot

    figures = {}
    for figure, (function, kwargs) in inputs.items():
        save_figure(getattr(plot, function)(**kwargs), out / f"{figure}.png")
        figures[figure] = f"{figure}.png"
    return figures


def figures_worker() -> None:
    """The second process of :class:`FigureProcess`: imports matplotlib while the
    parent works, then draws what the parent sends on stdin (pickled: a pipe between
    two processes of this command)."""
    import pickle

    try:
        from ..reporting import plots  # noqa: F401 - matplotlib, the longest part, before the inputs arrive

        job = pickle.load(sys.stdin.buffer)
        draw_figures(Path(job["out"]), job["inputs"])
    except Exception:  # the parent draws them itself then, where a bug shows its traceback
        sys.exit(1)


class FigureProcess:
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
                [sys.executable, "-c", "from semmap.tools.figures import figures_worker; figures_worker()"],
                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                start_new_session=True)
        except OSError:
            self.process = None

    def send(self, inputs: dict) -> None:
        """Draw ``inputs``, ``{figure: (name of a semmap.reporting.plots function, its keyword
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
        return draw_figures(self.out, self.inputs)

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

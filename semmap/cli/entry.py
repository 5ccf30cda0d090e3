"""``semmap``'s entry point: one line for every error a user can cause, one for Ctrl-C."""
from __future__ import annotations

import contextlib
import signal
import sys
import time
from pathlib import Path

from ..exceptions import InputError
from .common import OutputClosed, cli_words, hold_interrupt
from .parser import build_parser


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


def _in_finalizer(frame) -> bool:
    """Whether Python code runs inside a finalizer (a ``__del__``, a ``weakref.finalize``
    callback) or the unraisable hook: an exception raised there is printed and lost."""
    hook = _CtrlC._unraisable.__code__
    while frame is not None:
        code = frame.f_code
        if code.co_name == "__del__" or code is hook or (
                code.co_name == "__call__" and code.co_filename.endswith("weakref.py")):
            return True
        frame = frame.f_back
    return False


class _CtrlC:
    """While the command runs, Ctrl-C raises KeyboardInterrupt as usual and is also
    remembered: an extension module interrupted while it loads (numpy) may report it
    as an ImportError of its own, which must read as the interrupt it was.

    Two places would lose it. Inside a step marked
    :func:`~semmap.cli.common.uninterrupted` it waits for the step's end. Inside a
    finalizer (``__del__``) or a callback from C code -- numba and llvmlite free
    their objects so while kernels load -- Python cannot raise it and only prints
    "Exception ignored"; there it is not raised (or it is taken back from
    ``sys.unraisablehook``) and delivered again, every 10 ms, until it lands in the
    command's own code."""

    #: Seconds after a Ctrl-C within which another one is the same press repeated.
    REPEAT = 1.0
    #: Seconds between two deliveries of a press that could not be raised.
    AGAIN = 0.01

    def __init__(self):
        self.seen = False
        self._last = None
        self._previous = None
        self._previous_hook = None
        self._again = False
        self._courier = None

    def _handler(self, signum, frame):
        if self._again:  # a press that could not be raised yet, delivered again
            if _in_finalizer(frame):
                return  # the courier brings it again
            self._again = False
            if hold_interrupt():
                return  # raised when the step that must not be cut in half ends
            raise KeyboardInterrupt
        now = time.monotonic()
        if self._last is not None and now - self._last < self.REPEAT:
            return  # the command is stopping already; a quick second press must not break its goodbye
        self.seen, self._last = True, now
        if hold_interrupt():
            return
        if _in_finalizer(frame):  # raised here, it would be printed and lost
            self._deliver_again()
            return
        raise KeyboardInterrupt

    def _deliver_again(self) -> None:
        import threading

        self._again = True
        if self._courier is None or not self._courier.is_alive():
            self._courier = threading.Thread(target=self._carry, name="semmap-ctrl-c", daemon=True)
            self._courier.start()

    def _carry(self) -> None:
        import _thread

        while self._again:
            time.sleep(self.AGAIN)
            if self._again:
                _thread.interrupt_main(signal.SIGINT)

    def _unraisable(self, unraisable):
        if isinstance(unraisable.exc_value, KeyboardInterrupt) and self._previous is not None:
            self._deliver_again()  # raised in a callback of C code: deliver it where it can stop the command
            return
        self._previous_hook(unraisable)

    def swallowed(self) -> bool:
        """A Ctrl-C is waiting to be delivered (the command ended first)."""
        return self._again

    def delivered(self) -> None:
        """The KeyboardInterrupt reached the command's end: nothing more to deliver."""
        self._again = False

    def __enter__(self):
        import threading

        # only the main thread may set handlers; leave a handler someone else installed
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self._previous = signal.signal(signal.SIGINT, self._handler)
            self._previous_hook, sys.unraisablehook = sys.unraisablehook, self._unraisable
        return self

    def __exit__(self, *exc):
        self._again = False
        if self._previous is not None and signal.getsignal(signal.SIGINT) == self._handler:
            signal.signal(signal.SIGINT, self._previous)
        if self._previous_hook is not None and sys.unraisablehook == self._unraisable:
            sys.unraisablehook = self._previous_hook
        return False


# Commands whose arrays are small: OpenBLAS's thread pool (started when numpy loads)
# costs them more than it gives; `map` and `recognize` run a network, whose library
# may use OpenBLAS's threads too.
_SMALL_ARRAYS = {"demo", "reproduce", "serve", "export", "show", "label", "query", "ask", "search", "data",
                 "compile"}


def _one_blas_thread(command: str) -> None:
    """One OpenBLAS thread for the commands of small arrays, unless the user chose
    (OPENBLAS_NUM_THREADS): its pool of threads took 0.2-0.45 s of processor time in
    `semmap reproduce all-data`, which is 1.2 s in all. Only before numpy loads."""
    import os

    if command in _SMALL_ARRAYS and "numpy" not in sys.modules:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings as one line each, like errors: ``semmap: warning: ...``."""
    text = " ".join(str(message).split())
    text = text.removeprefix("semmap: ") if text.startswith("semmap: ") else f"{category.__name__}: {text}"
    try:
        print(f"semmap: warning: {text}", file=sys.stderr if file is None else file, flush=True)
    except OSError:
        pass  # nowhere to say it


def _output_closed() -> int:
    """The reader of stdout left (``semmap show | head``): what it read was all it wanted.
    Point stdout at /dev/null so that the final flush at exit has somewhere to go."""
    import os

    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    return 0


def main(argv=None) -> int:
    """Run the ``semmap`` command; returns the exit status (0, 2 on an error, 130 on Ctrl-C).

    Every error a user can cause is one line ``semmap: error: ...`` on stderr, and
    Ctrl-C at any moment (the imports of a command included) one line
    ``semmap: interrupted``. A failed command leaves no output folder it created empty.

    Examples
    --------
    >>> main(["compile", "--status"])  # doctest: +ELLIPSIS
    compiled kernels: ...
    looked in: ...
    0
    """
    created: list[Path] = []
    import warnings

    with _CtrlC() as ctrl_c, warnings.catch_warnings():
        warnings.showwarning = _one_line_warning
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            if not getattr(args, "func", None):
                parser.print_help()
                return 0
            created = _check_out(args)
            _one_blas_thread(args.command)
            status = int(args.func(args) or 0)
            if ctrl_c.swallowed():  # the command ended before a Ctrl-C could be delivered: still a Ctrl-C
                raise KeyboardInterrupt
            return status
        except KeyboardInterrupt:
            ctrl_c.delivered()
            _remove_if_empty(created)
            return _interrupted()
        except OutputClosed:
            return _output_closed()
        except InputError as exc:
            _remove_if_empty(created)
            print(f"semmap: error: {cli_words(exc)}", file=sys.stderr)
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

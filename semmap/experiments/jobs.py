"""One job runner for every experiment: local worker processes or a Dask cluster, resumable.

:func:`run_jobs` runs the jobs not yet recorded in a folder's ``samples.jsonl``
and appends each record as it is done (an interrupted run resumes there);
:func:`execute` only runs them. A job is a tuple whose first item is its index,
run as ``fn(*job)`` by a module-level function (so that a worker process or a
Dask worker can call it); :func:`cold_cache` gives each worker process one
:class:`~semmap.experiments.protocol.MapCache` per data folder, so that maps are
built once per process, not once per job.
"""
from __future__ import annotations

import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from ..exceptions import InputError

__all__ = ["run_jobs", "execute", "Workers", "cold_cache"]

_WORKER_CACHE: dict = {}


def cold_cache(data_dir: str, origin: str | None = None):
    """One :class:`~semmap.experiments.protocol.MapCache` of the COLD data in
    ``data_dir`` per process (maps are reused across jobs).

    Examples
    --------
    >>> cold_cache("cold-like") is cold_cache("cold-like")
    True
    """
    from ..io.cold import load_cold
    from .protocol import MapCache

    cache = _WORKER_CACHE.get(data_dir)
    if cache is None:
        cache = MapCache({s.name: s for s in load_cold(data_dir, origin=origin)})
        _WORKER_CACHE[data_dir] = cache
    return cache


def read_records(path: Path) -> dict[int, dict]:
    """The records of a ``samples.jsonl`` by index (a line cut by an interruption is left out)."""
    done = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rec = json.loads(line)
                done[int(rec["index"])] = rec
            except (ValueError, KeyError, TypeError):
                continue  # a line cut by an interruption: that sample runs again
    return done


def append_record(path: Path, rec: dict) -> None:
    """Append one record to a ``samples.jsonl`` and sync it to disk."""
    with open(path, "a") as fh:
        fh.write(json.dumps(rec, sort_keys=True) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def run_jobs(out: Path, meta: dict, jobs: list[tuple], fn, workers=None, scheduler=None,
             desc: str = "search") -> dict[int, dict]:
    """Run ``fn(*job)`` for every job not yet recorded in ``OUT/samples.jsonl``.

    The machinery of every LHS search (``semmap search``, the tuning of the
    baselines): ``job[0]`` is the sample index, ``fn`` a module-level function
    returning a JSON-able record with that ``"index"``; each record is appended
    (and fsynced) as soon as it is done, so an interrupted run resumes; ``meta``
    (in ``OUT/search.json``) must match the folder's earlier run. Jobs run in
    ``workers`` local processes or on the Dask cluster at ``scheduler``.
    Returns every record by index.

    Examples
    --------
    Any job function can run this way (``workers=1``: in this process; more, or a
    Dask ``scheduler``, need a module-level function):

    >>> import tempfile, pathlib
    >>> def square(index, value):
    ...     return {"index": index, "value": value * value}
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> done = run_jobs(out, {"what": "squares"}, [(i, i) for i in range(3)], square, workers=1)
    >>> [done[i]["value"] for i in sorted(done)]
    [0, 1, 4]
    """
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    meta_path = out / "search.json"
    if meta_path.exists():
        old = json.loads(meta_path.read_text())
        if {k: old.get(k) for k in meta} != meta:
            raise InputError(f"{out} holds a search with other settings {old}; use another --out")
    meta_path.write_text(json.dumps(meta))
    samples_path = out / "samples.jsonl"
    done = read_records(samples_path)
    if samples_path.exists():  # drop a line cut by an interruption before appending
        tmp = samples_path.with_suffix(".jsonl.tmp")
        tmp.write_text("".join(json.dumps(done[i], sort_keys=True) + "\n" for i in sorted(done)))
        os.replace(tmp, samples_path)
    todo = [job for job in jobs if job[0] not in done]
    if done:
        print(f"resuming: {len(done)} of {len(jobs)} samples already done", file=sys.stderr)
    with tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc=desc, unit="sample", disable=None,
              file=sys.stderr) as bar:
        for rec in execute(todo, workers, scheduler, fn):
            done[rec["index"]] = rec
            append_record(samples_path, rec)
            bar.update(1)
    return done


def execute(jobs, workers, scheduler, fn, pool: "Workers | None" = None):
    """Yield finished records of ``fn(*job)``, in completion order (one process when
    ``workers`` is 1, else a pool of ``workers`` processes, or the Dask cluster at
    ``scheduler``). ``pool``: :class:`Workers` kept across calls (their processes,
    and what each has cached, serve every call) instead of new ones for this call.

    Examples
    --------
    >>> [r["x"] for r in execute([(0, 3), (1, 4)], 1, None, lambda index, x: {"index": index, "x": x * x})]
    [9, 16]
    """
    if not jobs:
        return
    if pool is not None:
        yield from pool.execute(jobs, fn)
        return
    with Workers(workers, scheduler) as once:
        yield from once.execute(jobs, fn)


class Workers:
    """Local worker processes, or a client of the Dask cluster at ``scheduler``,
    started on first use and kept until :meth:`close`: a study that runs its jobs
    in several rounds (each depending on the last) keeps its workers, and the
    maps and models they hold, from one round to the next.

    Examples
    --------
    >>> with Workers(1) as pool:  # one worker: the jobs run in this process
    ...     [r["x"] for r in pool.execute([(0, 2)], lambda index, x: {"index": index, "x": x + 1})]
    [3]
    """

    def __init__(self, workers=None, scheduler=None):
        self.workers = workers or os.cpu_count() or 1
        self.scheduler = scheduler
        self._pool = self._client = None

    def execute(self, jobs, fn):
        """Yield finished records of ``fn(*job)`` for ``jobs``, in completion order."""
        if not jobs:
            return
        if self.scheduler:
            if self._client is None:
                try:
                    from distributed import Client
                except ImportError:
                    raise InputError("--scheduler needs the distributed extra: pip install 'semmap[distributed]'") from None
                self._client = Client(self.scheduler)
            from distributed import as_completed as dask_completed

            futures = [self._client.submit(fn, *job, pure=False) for job in jobs]
            for fut in dask_completed(futures):
                yield fut.result()
            return
        if self.workers <= 1:
            for job in jobs:
                yield fn(*job)
            return
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers, initializer=_ignore_interrupts)
        futures = [self._pool.submit(fn, *job) for job in jobs]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        except BaseException:  # Ctrl-C or an error: drop the samples not started
            for fut in futures:
                fut.cancel()
            self.close()
            raise

    def close(self) -> None:
        """Stop the worker processes (or close the Dask client)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _ignore_interrupts() -> None:
    """Worker processes leave Ctrl-C to the main process, which reports it once."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)

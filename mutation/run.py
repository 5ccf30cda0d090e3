"""Mutation testing of the core modules (`make mutation`, docs/testing.md).

For each configuration named on the command line (default: every ``mutation/*.toml``)
this copies the sources and tests into ``out/mutation/<name>/w<i>/`` (the copies are
what cosmic-ray mutates, one worker per copy; the checkout is never touched), checks
that the copy is the ``semmap`` the tests import, runs the tests once unmutated, then
lets cosmic-ray try every mutant and prints the counts: killed, timed out, survived.
The session (``out/mutation/<name>/session.sqlite``) stays for ``cr-report``; the
surviving mutants' diffs go to ``out/mutation/<name>/survivors.txt``.

The kernels run as plain Python (``SEMMAP_DISABLE_JIT=1``, bit-identical by design,
semmap/kernels/jit.py): a mutant of a kernel is then tested without a numba compile,
and a mutant that loops forever is stopped by the timeout. The property tests run on
fixed examples (``CI=1``: the derandomized profile of tests/conftest.py), so two runs
of the same code give the same counts.

``--survivors`` tests again, against the tests as they are now, only the mutants that
survived in the last session (after tests were added: a killed mutant stays killed).

``--sample N`` tests a random sample of N of the module's mutants (seeded by ``--seed``,
drawn from the mutants sorted by line, operator and occurrence, so the same code gives the
same sample) and reports the score with its 95 % Wilson interval: for a module whose every
mutant would take hours, a sample of a few hundred estimates the score to a few points.

    python mutation/run.py [metrics ...] [--jobs N] [--survivors] [--sample N [--seed S]]
"""
from __future__ import annotations

import argparse
import functools
import math
import os
import random
import shutil
import socket
import sqlite3
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HERE = ROOT / "mutation"
OUT = ROOT / "out" / "mutation"
COPIED = ("semmap", "tests", "docs", "README.md", "conftest.py", "pyproject.toml")  # tests read docs too
UNSAMPLED = "not in the sample"


def _copy_tree(dest: Path) -> None:
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".hypothesis", "*.nbi", "*.nbc", "*.so")
    for name in COPIED:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=ignore)
        else:
            shutil.copy2(src, dest / name)


@functools.lru_cache(maxsize=1)
def _cold_data() -> str | None:
    """The COLD-semCTG folder the checkout's tests read, found by tests/conftest.py itself
    (in a process of its own: importing it sets test-session state). The copies under
    out/mutation/ have no ../shared beside them, so it is passed on."""
    found = subprocess.run([sys.executable, "-c", "import conftest; print(conftest.cold_data_dir() or '')"],
                           cwd=ROOT / "tests", capture_output=True, text=True, check=True).stdout.strip()
    return found or None


def _env(copy: Path) -> dict:
    env = dict(os.environ)
    data = _cold_data()
    if data:
        env["SEMMAP_DATA"] = data
    env["PYTHONPATH"] = str(copy)  # the copy first: the editable install points at the checkout
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env["SEMMAP_DISABLE_JIT"] = "1"
    env["SEMMAP_AUTO_COMPILE"] = "0"
    env["CI"] = "1"
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _cr(*args, cwd: Path, env: dict, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosmic_ray.cli", *args], cwd=cwd, env=env, check=True, **kw)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_port(port: int, proc: subprocess.Popen, seconds: float = 60.0) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise SystemExit(f"cosmic-ray worker on port {port} exited ({proc.returncode})")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise SystemExit(f"cosmic-ray worker on port {port} did not start")


def _counts(session: Path) -> tuple[Counter, list]:
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    counts, survivors = Counter(), []
    with use_db(str(session), WorkDB.Mode.open) as db:
        counts["mutants"] = db.num_work_items
        for item, result in db.completed_work_items:
            if result.worker_outcome == WorkerOutcome.SKIPPED:
                counts["unsampled" if result.output == UNSAMPLED else "excluded"] += 1
            elif result.worker_outcome != WorkerOutcome.NORMAL:
                counts[str(result.worker_outcome)] += 1
            elif result.test_outcome == TestOutcome.KILLED:
                counts["timeout" if result.output == "timeout" else "killed"] += 1
            elif result.test_outcome == TestOutcome.SURVIVED:
                counts["survived"] += 1
                survivors.append((item, result))
            else:
                counts[str(result.test_outcome)] += 1
        counts["pending"] = len(list(db.pending_work_items))
    return counts, survivors


def sampled_job_ids(pending, n: int, seed: int) -> set[str]:
    """The job ids of a seeded sample of ``n`` work items: the same mutants for the same code.

    cosmic-ray gives each mutant a random job id per session, so the sample is drawn from
    the items sorted on what they mutate (line and column, operator, occurrence)."""
    def order(item):
        m = item.mutations[0]
        return (tuple(m.start_pos), m.operator_name, m.occurrence)

    pending = sorted(pending, key=order)
    return {item.job_id for item in random.Random(seed).sample(pending, min(n, len(pending)))}


def _keep_sample(session: Path, n: int, seed: int) -> None:
    """Mark every pending mutant outside the sample as skipped, so `exec` tests only the sample."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    with use_db(str(session), WorkDB.Mode.open) as db:
        pending = db.pending_work_items
        kept = sampled_job_ids(pending, n, seed)
        db.set_multiple_results([item.job_id for item in pending if item.job_id not in kept],
                                WorkResult(worker_outcome=WorkerOutcome.SKIPPED, output=UNSAMPLED))


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of a binomial share (sound near 0 and 1, unlike p +- 2 se)."""
    if n == 0:
        return float("nan"), float("nan")
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def run(name: str, jobs: int, survivors_only: bool = False, sample: int | None = None,
        seed: int = 0) -> Counter:
    from cosmic_ray.config import load_config, serialize_config

    config = load_config(str(HERE / f"{name}.toml"))
    work = OUT / name
    copies = [work / f"w{i}" for i in range(jobs)]
    for copy in copies:
        _copy_tree(copy)
    env = _env(copies[0])
    module = config["module-path"]

    where = subprocess.run(
        [sys.executable, "-c", "import importlib, sys; print(importlib.import_module(sys.argv[1]).__file__)",
         module.removesuffix(".py").replace("/", ".")],
        cwd=copies[0], env=env, check=True, capture_output=True, text=True).stdout.strip()
    if Path(where).resolve() != (copies[0] / module).resolve():
        raise SystemExit(f"the tests would import {where}, not the copy {copies[0] / module}")

    start = time.monotonic()
    baseline = subprocess.run(config["test-command"].split() + ["-rs"], cwd=copies[0], env=env,
                              capture_output=True, text=True, timeout=config["timeout"])
    if baseline.returncode != 0:
        raise SystemExit(f"{name}: the tests fail without any mutation:\n{baseline.stdout[-3000:]}")
    print(f"{name}: {module}; unmutated tests pass in {time.monotonic() - start:.1f} s", flush=True)
    skipped = [line for line in baseline.stdout.splitlines() if line.startswith("SKIPPED")]
    if skipped:  # a skipped test kills no mutant: say so before the score
        print(f"{name}: {len(skipped)} line(s) of skipped tests, which kill no mutant here:", *skipped,
              sep="\n  ", flush=True)

    session = work / "session.sqlite"
    if survivors_only and not session.exists():
        raise SystemExit(f"{name}: no session {session} to take the survivors from")
    if not survivors_only:
        session.unlink(missing_ok=True)
    if jobs > 1:
        ports = [_free_port() for _ in copies]
        config["distributor"] = {"name": "http", "http": {"worker-urls": [f"http://127.0.0.1:{p}" for p in ports]}}
    (work / "config.toml").write_text(serialize_config(config))
    if survivors_only:
        with sqlite3.connect(session) as db:
            db.execute("DELETE FROM work_results WHERE test_outcome = 'SURVIVED'")
    else:
        _cr("init", str(work / "config.toml"), str(session), cwd=copies[0], env=env)
        subprocess.run([sys.executable, "-m", "cosmic_ray.tools.filters.operators_filter", str(session),
                        str(work / "config.toml")], cwd=copies[0], env=env, check=True)
        if sample is not None:
            _keep_sample(session, sample, seed)
    counts, _ = _counts(session)
    print(f"{name}: {counts['mutants']} mutants, {counts['excluded']} excluded by the operator filter, "
          + (f"{counts['unsampled']} outside a random sample (seed {seed}), " if counts["unsampled"] else "")
          + f"{counts['pending']} to test with {jobs} worker(s)", flush=True)

    workers = []
    try:
        if jobs > 1:
            for copy, port in zip(copies, ports):
                log = open(work / f"{copy.name}.log", "w")
                workers.append(subprocess.Popen(
                    [sys.executable, "-m", "cosmic_ray.cli", "http-worker", "--port", str(port)],
                    cwd=copy, env=_env(copy), stdout=log, stderr=subprocess.STDOUT))
            for proc, port in zip(workers, ports):
                _wait_for_port(port, proc)
        start = time.monotonic()
        _cr("exec", str(work / "config.toml"), str(session), cwd=copies[0], env=env)
    finally:
        for proc in workers:
            proc.terminate()
        for proc in workers:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
    elapsed = time.monotonic() - start

    counts, survivors = _counts(session)
    with open(work / "survivors.txt", "w") as out:
        for item, result in survivors:
            for m in item.mutations:
                out.write(f"# {m.module_path}:{m.start_pos[0]} {m.operator_name} #{m.occurrence}\n")
            out.write(result.diff + "\n\n")
    tested = counts["killed"] + counts["timeout"] + counts["survived"]
    score = (counts["killed"] + counts["timeout"]) / tested if tested else float("nan")
    print(f"{name}: {tested} mutants tested in {elapsed / 60:.1f} min: killed {counts['killed']}, "
          f"timeout {counts['timeout']}, survived {counts['survived']}"
          + "".join(f", {k} {v}" for k, v in counts.items()
                    if k not in ("mutants", "excluded", "unsampled", "pending", "killed", "timeout", "survived")
                    and v)
          + f"; score {score:.1%} (killed + timeout) / tested", flush=True)
    if counts["unsampled"]:
        low, high = wilson_interval(counts["killed"] + counts["timeout"], tested)
        print(f"{name}: a random sample of {tested} of the {tested + counts['unsampled']} mutants the filter "
              f"keeps: the module's score is {low:.1%} to {high:.1%} (95 % Wilson interval)", flush=True)
    for item, _ in survivors:
        m = item.mutations[0]
        print(f"  survived: {m.module_path}:{m.start_pos[0]} {m.operator_name}")
    print(f"  diffs: {work / 'survivors.txt'}; all results: cr-report {session}", flush=True)
    if counts["pending"]:
        print(f"{name}: {counts['pending']} mutants not tested", flush=True)
    return counts


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--survivors", action="store_true",
                        help="test again only the last session's surviving mutants")
    parser.add_argument("--sample", type=int, metavar="N",
                        help="test a seeded random sample of N mutants per module, with the score's interval")
    parser.add_argument("--seed", type=int, default=0, help="the sample's seed (default 0)")
    parser.add_argument("names", nargs="*", help="configurations under mutation/ (default: all)")
    parser.add_argument("--jobs", type=int, default=int(os.environ.get("MUTATION_JOBS", min(2, os.cpu_count() or 1))),
                        help="parallel workers, each on its own copy (default: $MUTATION_JOBS or up to 2)")
    args = parser.parse_args(argv)
    if args.sample is not None and (args.sample < 1 or args.survivors):
        parser.error("--sample needs N >= 1, and cannot go with --survivors (that reuses the last sample)")
    names = args.names or sorted(p.stem for p in HERE.glob("*.toml"))
    for name in names:
        run(name, max(1, args.jobs), args.survivors, args.sample, args.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())

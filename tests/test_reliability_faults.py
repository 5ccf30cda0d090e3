"""Reliability, part 1: saved models survive crashes, corruption and long runs.

Promises proved here (see docs/reliability.md):

* a process killed with SIGKILL at any moment of a save/observe loop leaves a
  file that loads and equals one of its completed saves (or the save in flight);
* a crash or an error during a save leaves the previous file intact, and a
  save that failed removes its temporary file;
* the file is flushed and fsynced before the rename, the directory after it;
* a truncated, bit-flipped, edited or future-version file fails to load with
  ``ModelFileError`` (a ``ValueError``) and nothing is half-loaded;
* auto-save every N transitions or every T seconds writes files that load and
  equal the model at that moment; a model reloaded after a crash continues
  exactly as if it had never stopped.

The defects found while writing this suite are fixed; each keeps the test
that found it.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import signal
import stat
import subprocess
import sys
import textwrap
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

import semmap.core.mapper as mapper_module
import semmap.core.persistence as persistence
from semmap.exceptions import InputError, ModelFileError
from semmap.core.mapper import SemanticMapper
from semmap.core.persistence import FORMAT_VERSION, read_archive, write_archive

# --------------------------------------------------------------------------- helpers

#: The state digest, as source text: the SIGKILL child executes the very same code.
DIGEST_SOURCE = '''
def state_digest(sm):
    """SHA-256 of everything a SemanticMapper saves: place model, every map
    (in order), current environment, labels, transition count, configuration."""
    import hashlib, json
    import numpy as np
    h = hashlib.sha256()

    def arrays(prefix, state):
        for key in sorted(state):
            a = np.ascontiguousarray(state[key])
            h.update(f"{prefix}/{key}|{a.dtype.str}|{a.shape}|".encode())
            h.update(a.tobytes())

    sm._ensure_state()
    arrays("model", sm.model_.get_state())
    for name, m in sm.maps_.items():
        arrays("env:" + name, m.get_state())
    meta = [list(sm.maps_), sm.environment_, sorted((int(k), v) for k, v in sm.labels_.items()),
            int(sm.n_transitions_), sm.config_.to_dict(),
            None if sm.object_names is None else [str(n) for n in sm.object_names]]
    h.update(json.dumps(meta, sort_keys=True).encode())
    return h.hexdigest()
'''
exec(DIGEST_SOURCE)  # defines state_digest here too

#: A configuration with bounded maps, so files stay small and runs stay fast.
SMALL = {"base": "A", "semmap": {"n_max": 1500}, "olarfdssom": {"n_max": 200}}


def walk(rng: np.random.Generator, n: int, start=(0.0, 0.0), step=0.8, dim=18):
    """A random walk of n positions and sparse object certainties."""
    P = np.asarray(start, dtype=float) + np.cumsum(rng.normal(0.0, step, (n, 2)), axis=0)
    R = rng.random((n, dim)) * (rng.random((n, dim)) < 0.15)
    return P, R


def trained_mapper(seed=0, n=400, config=SMALL, **kwargs) -> SemanticMapper:
    rng = np.random.default_rng(seed)
    sm = SemanticMapper(config, **kwargs)
    sm.new_environment("lab")
    sm.observe_many(*walk(rng, n))
    sm.new_environment("hall")
    sm.observe_many(*walk(rng, n // 2, start=(50.0, 0.0)))
    sm.label(int(sm.model_.cluster_ids_[0]), "kitchen")
    return sm


def temp_files(path: Path) -> list[Path]:
    """Temporary files of saves to ``path`` (``.<name>.*.tmp`` beside it)."""
    return sorted(path.parent.glob(f".{path.name}.*.tmp"))


def rezip(src: Path, dst: Path, meta_change=None, member_change=None) -> Path:
    """Copy a model file member by member, editing meta.json and/or members
    (CRCs stay valid: this is a deliberate edit, not a corruption)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_STORED) as zout:
        for name in zin.namelist():
            data = zin.read(name)
            if name == "meta.json" and meta_change is not None:
                meta = json.loads(data)
                meta_change(meta)
                data = json.dumps(meta).encode()
            elif member_change is not None:
                data = member_change(name, data)
            zout.writestr(name, data)
    return dst


# --------------------------------------------------------------------------- SIGKILL

CHILD = textwrap.dedent('''
    import sys
    from pathlib import Path
    import numpy as np
    from semmap.core.mapper import SemanticMapper
    {digest}
    path, seed = Path(sys.argv[1]), int(sys.argv[2])
    config = {config!r}
    sm = SemanticMapper.load(path) if path.exists() else SemanticMapper(config)
    warm = SemanticMapper(config)  # the kernels load on first use: before the kills start, not after
    warm.observe_many(np.arange(6.0).reshape(3, 2) * 10, np.full((3, 18), 0.5))
    warm.observe([99.0, 99.0], np.zeros(18))
    print("ready", state_digest(sm), flush=True)
    rng = np.random.default_rng(seed)
    pos = rng.normal(0.0, 30.0, 2)
    k = 0
    while True:
        k += 1
        if sm.environment_ is None or (k % 11 == 0 and len(sm.maps_) < 4):
            sm.new_environment("env%d" % len(sm.maps_))
        n = int(rng.integers(1, 60))
        P = pos + np.cumsum(rng.normal(0.0, 0.8, (n, 2)), axis=0)
        pos = P[-1]
        R = rng.random((n, 18)) * (rng.random((n, 18)) < 0.15)
        if k % 2:
            sm.observe_many(P, R)
        else:
            for p, r in zip(P, R):
                sm.observe(p, r)
        if k % 5 == 0 and sm.model_.n_clusters_:
            sm.label(int(sm.model_.cluster_ids_[-1]), "place %d" % k)
        digest = state_digest(sm)
        print("saving", digest, flush=True)
        sm.save(path)
        print("saved", digest, flush=True)
''')


def run_child(script: Path, path: Path, seed: int, env=None):
    return subprocess.Popen([sys.executable, str(script), str(path), str(seed)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


@pytest.mark.slow
def test_sigkill_during_repeated_saves_always_leaves_a_completed_save(tmp_path):
    """A real child process loops observe -> save to one path; it is killed with
    SIGKILL at random moments, 20-40 times (bounded to about 20 s). After every
    kill the file loads, and equals the last completed save or the save that was
    in flight (its digest is announced before the save starts). The next child
    resumes from that file, so a crash costs at most the work since the last save."""
    script = tmp_path / "child.py"
    script.write_text(CHILD.format(digest=DIGEST_SOURCE, config=SMALL))
    path = tmp_path / "model.semmap"
    initial = SemanticMapper(SMALL)
    initial.save(path)
    expected = state_digest(initial)

    rng = np.random.default_rng(20240601)
    deadline = time.monotonic() + 20.0
    kills = during_save = 0
    saves_total = 0
    while kills < 40 and (kills < 20 or time.monotonic() < deadline):
        if time.monotonic() > deadline + 15.0:  # a very slow machine: stop anyway (at least 10 kills below)
            break
        proc = run_child(script, path, seed=kills)
        ready = proc.stdout.readline().split()
        assert ready[:1] == ["ready"], (ready, proc.stderr.read() if proc.poll() is not None else "")
        # the resumed child saw exactly what the previous check accepted
        assert ready[1] == expected
        early = []
        if kills % 3 == 0:  # every third child dies only after a completed save: work between kills, at any load
            while not early or early[-1].startswith("saving"):
                early.append(proc.stdout.readline())
            assert early[-1].startswith("saved"), early
        time.sleep(float(rng.choice([0.0, rng.uniform(0.0, 0.05), rng.uniform(0.05, 0.4)])))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        assert proc.returncode == -signal.SIGKILL, proc.stderr.read()
        out = "".join(early) + proc.stdout.read()
        lines = [ln.split() for ln in out.split("\n")[:-1]]  # only complete lines
        saved = [d for kind, d in lines if kind == "saved"]
        in_flight = lines[-1][1] if lines and lines[-1][0] == "saving" else None
        saves_total += len(saved)
        acceptable = {saved[-1] if saved else expected}
        if in_flight is not None:
            acceptable.add(in_flight)
            during_save += 1
        loaded = SemanticMapper.load(path)  # never raises: always a complete file
        got = state_digest(loaded)
        assert got in acceptable, f"kill {kills}: the file is neither the last completed save nor the one in flight"
        expected = got
        kills += 1
    assert kills >= 10
    assert saves_total >= (kills + 2) // 3  # the children did real work between kills (every third at least)
    print(f"\nSIGKILL test: {kills} kills ({during_save} while a save was in flight), "
          f"{saves_total} completed saves, {len(temp_files(path))} stray temporary files")


KILL_AT_RENAME = textwrap.dedent('''
    import os, signal, sys
    import numpy as np
    import semmap.core.persistence as persistence
    from semmap.core.mapper import SemanticMapper
    path = sys.argv[1]
    sm = SemanticMapper.load(path)
    sm.observe_many(np.random.default_rng(int(sys.argv[2])).random((50, 2)) * 30, np.full((50, 18), 0.3))
    def die(src, dst):  # the power goes out after the data was written, before the rename
        os.kill(os.getpid(), signal.SIGKILL)
    persistence.os.replace = die
    sm.save(path)
''')


def _kill_at_rename(tmp_path: Path, path: Path, seed: int) -> None:
    script = tmp_path / "kill_at_rename.py"
    script.write_text(KILL_AT_RENAME)
    result = subprocess.run([sys.executable, str(script), str(path), str(seed)], capture_output=True, timeout=120)
    assert result.returncode == -signal.SIGKILL, result.stderr.decode()


def test_kill_between_write_and_rename_keeps_the_previous_save(tmp_path):
    """Deterministic crash point: the child dies (SIGKILL) after writing the new
    file and before renaming it. The previous save is intact and loads."""
    path = tmp_path / "model.semmap"
    sm = trained_mapper()
    sm.save(path)
    before = state_digest(sm)
    _kill_at_rename(tmp_path, path, seed=1)
    assert state_digest(SemanticMapper.load(path)) == before
    assert len(temp_files(path)) == 1  # the orphan of the killed save


def test_stray_temporary_files_do_not_accumulate(tmp_path):
    path = tmp_path / "model.semmap"
    sm = trained_mapper()
    sm.save(path)
    for seed in range(3):
        _kill_at_rename(tmp_path, path, seed)
    # the robot restarts and saves successfully: no save is in flight any more
    sm = SemanticMapper.load(path)
    sm.save(path)
    assert temp_files(path) == []


@pytest.mark.parametrize("failure", ["fsync", "replace", "interrupt"])
def test_failed_save_keeps_previous_file_and_removes_its_temporary(tmp_path, monkeypatch, failure):
    """Disk full at fsync, a failing rename or a KeyboardInterrupt in the middle of
    a save: the save raises, the previous file is intact, no temporary remains,
    the in-memory model is untouched and auto-save still considers itself due."""
    path = tmp_path / "model.semmap"
    sm = trained_mapper()
    sm.save(path)
    before_file = state_digest(SemanticMapper.load(path))
    sm.observe_many(*walk(np.random.default_rng(5), 100))
    before_model = state_digest(sm)
    last_autosave = sm._last_autosave

    def boom(*args, **kwargs):
        if failure == "interrupt":
            raise KeyboardInterrupt
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(persistence.os, "fsync" if failure == "fsync" else "replace", boom)
    with pytest.raises(KeyboardInterrupt if failure == "interrupt" else OSError):
        sm.save(path)
    monkeypatch.undo()
    assert state_digest(SemanticMapper.load(path)) == before_file
    assert temp_files(path) == []
    assert state_digest(sm) == before_model
    assert sm._last_autosave == last_autosave


def test_data_is_fsynced_before_the_rename_and_the_directory_after(tmp_path, monkeypatch):
    """Durability against a power cut (which SIGKILL does not simulate): the new
    file's bytes reach the disk before it replaces the old one, and the rename
    itself is made durable by syncing the directory."""
    calls = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        calls.append(("fsync", "dir" if stat.S_ISDIR(os.fstat(fd).st_mode) else "file"))
        return real_fsync(fd)

    def replace(src, dst):
        calls.append(("replace", Path(dst).name))
        return real_replace(src, dst)

    monkeypatch.setattr(persistence.os, "fsync", fsync)
    monkeypatch.setattr(persistence.os, "replace", replace)
    trained_mapper().save(tmp_path / "m.semmap")
    assert calls == [("fsync", "file"), ("replace", "m.semmap"), ("fsync", "dir")]


# --------------------------------------------------------------------------- corrupt files


@pytest.fixture(scope="module")
def small_model_file(tmp_path_factory):
    """A small but complete model file: two environments, a label, 3 objects (8-9 kB)."""
    path = tmp_path_factory.mktemp("model") / "small.semmap"
    rng = np.random.default_rng(0)
    sm = SemanticMapper(SMALL)
    sm.new_environment("lab")
    sm.observe_many(*walk(rng, 40, dim=3))
    sm.new_environment("hall")
    sm.observe_many(*walk(rng, 20, start=(50.0, 0.0), dim=3))
    sm.label(int(sm.model_.cluster_ids_[0]), "kitchen")
    sm.save(path)
    return path, state_digest(sm)


def _load_outcome(data: bytes, scratch: Path):
    scratch.write_bytes(data)
    try:
        return "loaded", state_digest(SemanticMapper.load(scratch))
    except ModelFileError as exc:
        assert str(exc)  # a message naming the problem
        return "rejected", None


def _zip_structure(data: bytes) -> set[int]:
    """Offsets of the ZIP bookkeeping of the first two members (meta.json and an
    array): their local headers and central-directory entries, and the end record."""
    offsets = set()
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        infos = zf.infolist()
        for info in infos[:2]:
            offsets.update(range(info.header_offset, info.header_offset + 30 + len(info.filename.encode())))
        first_entry = data.index(b"PK\x01\x02")
        second_entry = data.index(b"PK\x01\x02", first_entry + 4)
        offsets.update(range(first_entry, data.index(b"PK\x01\x02", second_entry + 4)))
        offsets.update(range(data.rindex(b"PK\x05\x06"), len(data)))
    return offsets


def test_every_truncation_is_rejected(small_model_file, tmp_path):
    """A file cut at any length (a partial copy, a full disk) is refused with
    ModelFileError: never a crash, never a half-loaded model. Tried: every
    length within 600 bytes of either end, every 7th length in between."""
    path, _ = small_model_file
    data = path.read_bytes()
    cuts = sorted(set(range(0, 600)) | set(range(len(data) - 600, len(data))) | set(range(0, len(data), 7)))
    for n in cuts:
        assert _load_outcome(data[:n], tmp_path / "cut.semmap")[0] == "rejected", f"cut at {n} of {len(data)}"
    print(f"\ntruncations tried: {len(cuts)} of a {len(data)}-byte file, all rejected")


def test_bit_flips_are_rejected_or_harmless(small_model_file, tmp_path):
    """One bit flipped, at every byte of the ZIP bookkeeping of two members and
    of the end record, and at 1500 random bytes anywhere: the load either fails
    or gives the very same model (the flip hit a byte nothing depends on, e.g. a
    ZIP timestamp). A flip never yields a different model."""
    path, digest = small_model_file
    data = path.read_bytes()
    rng = np.random.default_rng(7)
    positions = sorted(_zip_structure(data) | set(rng.choice(len(data), size=1500, replace=False).tolist()))
    outcomes = {"loaded": 0, "rejected": 0}
    for i in positions:
        b = bytearray(data)
        b[i] ^= 1 << (i % 8)
        kind, got = _load_outcome(bytes(b), tmp_path / "flip.semmap")  # any other exception fails the test
        outcomes[kind] += 1
        if kind == "loaded":
            assert got == digest, f"bit flip at byte {i} loaded a different model"
    assert outcomes["rejected"] > 0.6 * len(positions)
    print(f"\nbit flips tried: {len(positions)} of {len(data)} bytes: {outcomes}")


def _local_header_offsets(data: bytes) -> list[int]:
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        return [info.header_offset for info in zf.infolist()]


@pytest.mark.parametrize("field,offset,bit", [("version needed", 4, 0x80), ("flags: encrypted", 6, 0x01),
                                              ("compression method", 8, 0x01)])
def test_zip_header_flips_are_rejected_or_harmless(small_model_file, tmp_path, field, offset, bit):
    # flags that make zipfile refuse a member (NotImplementedError, RuntimeError) must
    # come out as ModelFileError; where zipfile ignores the field, the model is intact
    path, digest = small_model_file
    for k, start in enumerate(_local_header_offsets(path.read_bytes())):
        data = bytearray(path.read_bytes())
        data[start + offset] ^= bit
        (tmp_path / f"f{k}.semmap").write_bytes(bytes(data))
        try:
            loaded = SemanticMapper.load(tmp_path / f"f{k}.semmap")
        except ModelFileError:
            continue
        assert state_digest(loaded) == digest, field


def test_garbage_empty_missing_and_directory_are_rejected(tmp_path):
    for name, content in [("empty", b""), ("garbage", os.urandom(4096)), ("text", b"hello\n" * 100),
                          ("zip-without-meta", None), ("npz", None)]:
        path = tmp_path / f"{name}.semmap"
        if name == "zip-without-meta":
            with zipfile.ZipFile(path, "w") as zf:
                zf.writestr("a.npy", b"x")
        elif name == "npz":
            np.savez(path, a=np.arange(3))
            path = path.with_suffix(".semmap.npz")
        else:
            path.write_bytes(content)
        with pytest.raises(ModelFileError, match=r"model file"):
            SemanticMapper.load(path)
    with pytest.raises(ModelFileError, match="not found"):
        SemanticMapper.load(tmp_path / "nothing.semmap")
    with pytest.raises(ModelFileError):
        SemanticMapper.load(tmp_path)
    assert issubclass(ModelFileError, ValueError) and issubclass(ModelFileError, InputError)


@pytest.mark.parametrize("version,match", [(FORMAT_VERSION + 1, "newer semmap"), (999, "newer semmap"),
                                           (0, "invalid format version"), ("1", "invalid format version"),
                                           (None, "invalid format version"), (1.5, "invalid format version")])
def test_future_or_invalid_version_is_refused_with_a_clear_message(small_model_file, tmp_path, version, match):
    path, _ = small_model_file
    edited = rezip(path, tmp_path / "v.semmap", meta_change=lambda m: m.update(version=version))
    with pytest.raises(ModelFileError, match=match):
        SemanticMapper.load(edited)


def test_other_format_or_kind_is_refused(small_model_file, tmp_path):
    path, _ = small_model_file
    with pytest.raises(ModelFileError, match="not a semmap model file"):
        SemanticMapper.load(rezip(path, tmp_path / "f.semmap", meta_change=lambda m: m.update(format="other")))
    with pytest.raises(ModelFileError, match="not a SemanticMapper"):
        SemanticMapper.load(_rewrite(path, tmp_path / "k.semmap", meta_change=lambda m: m.update(kind="Other")))


def test_edited_array_fails_the_checksum(small_model_file, tmp_path):
    """An array member replaced by another valid .npy (a deliberate edit, with a
    valid ZIP CRC) is caught by the checksum."""
    path, _ = small_model_file

    def change(name, data):
        if name == "env0/centers.npy":
            a = np.lib.format.read_array(io.BytesIO(data))
            a[0, 0] += 1.0
            buf = io.BytesIO()
            np.lib.format.write_array(buf, a)
            return buf.getvalue()
        return data

    with pytest.raises(ModelFileError, match="checksum mismatch"):
        SemanticMapper.load(rezip(path, tmp_path / "e.semmap", member_change=change))


@pytest.mark.parametrize("change", [
    {"n_transitions": 10 ** 6}, {"labels": {"0": "attic"}}, {"environments": ["hall", "lab"]},
    {"current_environment": "lab"}, {"object_names": ["a", "b", "c"]}, {"semmap_version": "0.0.1"}])
def test_edited_meta_fails_the_checksum(small_model_file, tmp_path, change):
    """meta.json is covered by the checksum too: an edited transition count,
    label, environment list or configuration is refused."""
    path, _ = small_model_file
    edited = rezip(path, tmp_path / "m.semmap", meta_change=lambda m: m.update(change))
    with pytest.raises(ModelFileError, match="checksum mismatch"):
        SemanticMapper.load(edited)


# Files whose checksum is right but whose content is inconsistent (a buggy writer,
# another tool, a hand-made file). Each is loaded, and used, in a child process,
# because some of them crash the interpreter.
PROBE = textwrap.dedent('''
    import sys
    import numpy as np
    from semmap.exceptions import ModelFileError
    from semmap.core.mapper import SemanticMapper
    try:
        sm = SemanticMapper.load(sys.argv[1])
    except ModelFileError:
        print("rejected"); raise SystemExit
    except Exception as exc:
        print("load raised", type(exc).__name__, exc); raise SystemExit
    try:
        for env in sm.maps_:
            sm.switch_environment(env)
            sm.categories(env)
        sm.switch_environment(sm.environment_) if sm.environment_ in sm.maps_ else None
        sm.observe_many(np.random.default_rng(0).random((50, 2)) * 30, np.full((50, sm.n_objects), 0.25))
        for m in sm.maps_.values():  # still a sound model?
            assert np.isfinite(m.centers_).all(), "non-finite centers"
            assert m.n_edges == 0 or (m.edges_ < m.n_nodes).all(), "edge to a missing node"
            assert -1 <= m.current_node_ < m.n_nodes, "current node out of range"
        print("loaded and usable")
    except Exception as exc:
        print("use raised", type(exc).__name__, exc)
''')


def _rewrite(src: Path, dst: Path, meta_change=None, array_change=None) -> Path:
    meta, arrays = read_archive(src)
    for key in ("format", "version", "semmap_version", "checksum"):
        meta.pop(key)
    if meta_change:
        meta_change(meta)
    if array_change:
        array_change(arrays)
    return write_archive(dst, meta, arrays)  # a fresh, valid checksum


def _set(key, value):
    return lambda arrays: arrays.__setitem__(key, np.asarray(value))


def _poke(key, index, value):
    def change(arrays):
        a = arrays[key].copy()
        a[index] = value
        arrays[key] = a
    return change


INCONSISTENT_REJECTED = {
    "missing environment arrays": dict(meta_change=lambda m: m["environments"].append("ghost")),
    "node count beyond the arrays": dict(array_change=_poke("model/counters", 0, 10 ** 5)),
    "dimension mismatch": dict(array_change=_set("model/dim", [7])),
    "strings for numbers": dict(array_change=_set("env0/objects", ["a", "b"])),
    "invalid configuration": dict(meta_change=lambda m: m.update(config={"semmap": {"a_t": 5}})),
    "non-integer label key": dict(meta_change=lambda m: m.update(labels={"x": "y"})),
    "unknown current environment": dict(meta_change=lambda m: m.update(current_environment="zzz")),
    "labels not a mapping": dict(meta_change=lambda m: m.update(labels=[1, 2])),
    "missing meta field": dict(meta_change=lambda m: m.pop("n_transitions")),
}

INCONSISTENT_BUGS = {
    "current node out of range (out-of-bounds access at the next observe)": dict(array_change=_set("env0/current", [10 ** 6])),
    "edge to a node that does not exist (SIGSEGV in load)": dict(array_change=_set("env0/edges", [[0, 10 ** 6]])),
    "NaN node center (loads silently, poisons the map)": dict(array_change=_poke("env0/centers", (0, 0), np.nan)),
}


def _probe(tmp_path: Path, src: Path, change: dict) -> str:
    path = _rewrite(src, tmp_path / "inconsistent.semmap", **change)
    script = tmp_path / "probe.py"
    script.write_text(PROBE)
    result = subprocess.run([sys.executable, str(script), str(path)], capture_output=True, text=True, timeout=120)
    if result.returncode < 0:
        return f"killed by signal {-result.returncode}"
    return result.stdout.strip() or result.stderr.strip()[-300:]


def test_probe_passes_an_intact_file(small_model_file, tmp_path):
    """Control for the probe below: a file rewritten without change loads and is sound."""
    path, _ = small_model_file
    assert _probe(tmp_path, path, {}) == "loaded and usable"


@pytest.mark.parametrize("case", list(INCONSISTENT_REJECTED))
def test_inconsistent_file_with_valid_checksum_is_rejected(small_model_file, tmp_path, case):
    path, _ = small_model_file
    edited = _rewrite(path, tmp_path / "inconsistent.semmap", **INCONSISTENT_REJECTED[case])
    with pytest.raises(ModelFileError, match="model file"):
        SemanticMapper.load(edited)


@pytest.mark.parametrize("case", list(INCONSISTENT_BUGS))
def test_inconsistent_file_with_valid_checksum_is_rejected_bugs(small_model_file, tmp_path, case):
    path, _ = small_model_file
    assert _probe(tmp_path, path, INCONSISTENT_BUGS[case]) == "rejected"


def test_failed_load_touches_nothing(small_model_file, tmp_path):
    """A load that fails leaves the file as it was and creates nothing."""
    path, _ = small_model_file
    data = path.read_bytes()
    broken = tmp_path / "broken.semmap"
    broken.write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError):
        SemanticMapper.load(broken, autosave=broken, autosave_every=1)
    assert broken.read_bytes() == data[: len(data) // 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.semmap"]


# --------------------------------------------------------------------------- resume, autosave


def test_restart_from_a_save_continues_exactly(tmp_path):
    """Crash-and-resume equals never stopping: a model saved, reloaded and fed
    the rest of the stream ends bit-identical to one that ran straight through,
    with the grid search active (maps beyond 96 nodes) and at the node limits."""
    rng = np.random.default_rng(3)
    chunks = [walk(rng, 300, start=(10.0 * i, 0.0)) for i in range(8)]
    straight = SemanticMapper(SMALL)
    resumed = SemanticMapper(SMALL)
    for i, chunk in enumerate(chunks):
        straight.observe_many(*chunk)
        resumed.observe_many(*chunk)
        if i % 2:
            resumed.save(tmp_path / "m.semmap")
            resumed = SemanticMapper.load(tmp_path / "m.semmap")
    assert straight.maps_["default"].n_nodes > 96
    assert state_digest(resumed) == state_digest(straight)
    np.testing.assert_array_equal(resumed.categories(), straight.categories())


class _SaveSpy:
    """Wraps SemanticMapper.save on one instance: digest of the model at each save."""

    def __init__(self, sm):
        self.sm, self.real, self.saves = sm, sm.save, []
        sm.save = self

    def __call__(self, path):
        out = self.real(path)
        self.saves.append((self.sm.n_transitions_, state_digest(self.sm), state_digest(SemanticMapper.load(path))))
        return out


def test_autosave_every_n_transitions(tmp_path):
    path = tmp_path / "auto.semmap"
    sm = SemanticMapper(SMALL, autosave=path, autosave_every=25)
    spy = _SaveSpy(sm)
    for p, r in zip(*walk(np.random.default_rng(1), 600)):
        sm.observe(p, r)
    counts = [n for n, _, _ in spy.saves]
    assert counts == list(range(25, sm.n_transitions_ + 1, 25))
    assert all(model == on_disk for _, model, on_disk in spy.saves)  # each file is the model of that moment
    assert temp_files(path) == []


def test_autosave_every_t_seconds(tmp_path, monkeypatch):
    class Clock:
        now = 1000.0

        def monotonic(self):
            return self.now

    clock = Clock()
    monkeypatch.setattr(mapper_module, "time", clock)
    path = tmp_path / "auto.semmap"
    sm = SemanticMapper(SMALL, autosave=path, autosave_seconds=60)
    spy = _SaveSpy(sm)
    P, R = walk(np.random.default_rng(2), 400)
    for i, (p, r) in enumerate(zip(P, R)):
        clock.now += 1.0  # one sample per second
        sm.observe(p, r)
    # about one save a minute (at the first transition after each minute)
    assert len(spy.saves) in (len(P) // 60 - 1, len(P) // 60, len(P) // 60 + 1)
    assert all(model == on_disk for _, model, on_disk in spy.saves)


def test_autosave_continues_after_load(tmp_path):
    path = tmp_path / "auto.semmap"
    sm = SemanticMapper(SMALL, autosave=path, autosave_every=10)
    sm.observe_many(*walk(np.random.default_rng(4), 200))
    n = sm.n_transitions_ // 10 * 10  # the last auto-save (every 10, also inside the batch)
    sm = SemanticMapper.load(path, autosave=path, autosave_every=10)
    assert sm.n_transitions_ == n
    spy = _SaveSpy(sm)
    for p, r in zip(*walk(np.random.default_rng(5), 200, start=(40.0, 0.0))):
        sm.observe(p, r)
    assert spy.saves and spy.saves[0][0] == n + 10


def test_autosave_rejects_bad_settings():
    for kwargs in ({"autosave_every": 0}, {"autosave_every": -3}, {"autosave_seconds": 0.0},
                   {"autosave_every": True}, {"autosave_seconds": "60"}):
        sm = SemanticMapper("A", autosave="x.semmap", **kwargs)
        with pytest.raises(InputError, match="autosave"):
            sm.observe([0.0, 0.0], [0.5])


def test_autosave_every_n_transitions_inside_observe_many(tmp_path):
    path = tmp_path / "auto.semmap"
    sm = SemanticMapper(SMALL, autosave=path, autosave_every=100)
    spy = _SaveSpy(sm)
    sm.observe_many(*walk(np.random.default_rng(1), 3000))
    assert sm.n_transitions_ > 1000
    assert len(spy.saves) >= sm.n_transitions_ // 100


def test_failing_autosave_does_not_break_observe(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    sm = SemanticMapper(SMALL, autosave=blocker / "sub" / "model.semmap", autosave_every=1)
    reference = SemanticMapper(SMALL)
    P, R = walk(np.random.default_rng(0), 50)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a warning about the failed save is welcome
        for p, r in zip(P, R):
            sm.observe(p, r)
            reference.observe(p, r)
    assert sm.n_transitions_ > 0
    assert state_digest(sm) == state_digest(reference)

"""Saving and loading a SemanticMapper (semmap.core.persistence): exact continuation,
atomic saves, and clear errors for damaged files."""
from __future__ import annotations

import io
import json
import os
import stat
import zipfile

import numpy as np
import pytest

import semmap.core.persistence as persistence
from semmap import InputError, ModelFileError, SemanticMapper, get_config

from test_mapper import same_bits, snapshot, snapshots_equal, trained_mapper


# ----------------------------------------------------------------------- helpers


def full_equal(a: SemanticMapper, b: SemanticMapper) -> bool:
    """Every array of model_ and of every map, categories, counters and labels."""
    if not snapshots_equal(snapshot(a), snapshot(b)):
        return False
    if a.model_.n_clusters_ == 0:
        return b.model_.n_clusters_ == 0
    return all(same_bits(a.categories(env), b.categories(env)) for env in a.maps_)


def members(path) -> dict:
    with zipfile.ZipFile(path) as zf:
        return {n: zf.read(n) for n in zf.namelist()}


def write_members(path, data: dict) -> None:
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as zf:
        for name, blob in data.items():
            zf.writestr(name, blob)


def edit_meta(src, dst, fn, resign=True) -> None:
    """Edit meta.json; by default re-sign it (a new valid checksum) so the edit itself
    is what the loader must catch, unless the edit sets the checksum."""
    data = members(src)
    meta = json.loads(data["meta.json"])
    old = meta.get("checksum")
    fn(meta)
    if resign and meta.get("checksum") == old:
        arrays = {n[:-4]: np.lib.format.read_array(io.BytesIO(b)) for n, b in data.items() if n.endswith(".npy")}
        meta["checksum"] = persistence.checksum(arrays, meta)
    data["meta.json"] = json.dumps(meta).encode()
    write_members(dst, data)


def test_meta_is_covered_by_the_checksum(saved, tmp_path):
    _, path = saved
    edit_meta(path, tmp_path / "edited.semmap", lambda m: m.update(n_transitions=m["n_transitions"] + 1),
              resign=False)
    with pytest.raises(ModelFileError, match="checksum mismatch"):
        SemanticMapper.load(tmp_path / "edited.semmap")


def npy_bytes(a) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(a), allow_pickle=False)
    return buf.getvalue()


def files_in(directory) -> list[str]:
    return sorted(os.listdir(directory))


# ------------------------------------------------------------- exact continuation


@pytest.mark.parametrize("config", ["A", "B"])
def test_save_mid_stream_load_continue_equals_uninterrupted(cold_sequences, tmp_path, config):
    seqs = cold_sequences
    straight = SemanticMapper(config)
    for s in seqs:
        straight.new_environment(s.name)
        straight.observe_many(s.positions, s.objects)

    # the same stream, saved and reloaded three times: between sequences, in the middle of a
    # sequence (the current node and accumulators must carry over), and after one frame
    cuts = {5: None, 9: seqs[9].n_frames // 2, 13: 1}
    sm = SemanticMapper(config)
    path = tmp_path / "model.semmap"
    for i, s in enumerate(seqs):
        sm.new_environment(s.name)
        cut = cuts.get(i)
        if cut is None and i in cuts:  # before the first frame of this sequence
            sm.save(path)
            sm = SemanticMapper.load(path)
            cut = 0
        if cut:
            sm.observe_many(s.positions[:cut], s.objects[:cut])
            sm.save(path)
            sm = SemanticMapper.load(path)
            assert sm.environment_ == s.name
        sm.observe_many(s.positions[cut or 0:], s.objects[cut or 0:])
    assert full_equal(straight, sm)
    assert sm.n_transitions_ == straight.n_transitions_
    assert files_in(tmp_path) == ["model.semmap"]


def test_save_load_roundtrip_every_array(tmp_path):
    sm = trained_mapper()
    sm.new_environment("empty")             # a map with no node yet
    sm.label(int(sm.model_.cluster_ids_[0]), "kitchen")
    back = SemanticMapper.load(sm.save(tmp_path / "m"))
    assert full_equal(sm, back)
    assert back.config_ == sm.config_ and back.environment_ == "empty"
    assert back.maps_["empty"].n_objects is None
    # both continue identically, in the empty map and in an old one
    for x in (sm, back):
        x.observe([100.0, 0.0], [0.2, 0.0, 0.9])
        x.switch_environment("lab")
        x.observe([28.5, 0.0], [0.0, 0.0, 0.4])
        x.observe([40.0, 0.0], [0.7, 0.0, 0.0])
    assert full_equal(sm, back)


def test_save_before_anything_learned(tmp_path):
    sm = SemanticMapper("B", object_names=["a", "b"])
    back = SemanticMapper.load(sm.save(tmp_path / "fresh.semmap"))
    assert back.maps_ == {} and back.model_.n_features_in_ is None
    assert back.object_names == ["a", "b"] and back.config_ == sm.config_
    for x in (sm, back):
        x.observe_many([[0.0, 0.0], [3.0, 0.0], [6.0, 0.0]], [[0.1, 0.0], [0.0, 0.9], [0.5, 0.5]])
    assert full_equal(sm, back)


def test_save_into_new_directory_and_overwrite(tmp_path):
    sm = trained_mapper()
    target = tmp_path / "a" / "b" / "m.semmap"
    sm.save(target)
    sm.observe([30.0, 0.0], [0.3, 0.3, 0.3])
    sm.save(target)  # overwrite
    assert full_equal(sm, SemanticMapper.load(target))
    assert files_in(target.parent) == ["m.semmap"]


# ----------------------------------------------------------------- atomic saves


def _boom_after(real, n, exc):
    calls = {"n": 0}

    def wrapper(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] > n:
            raise exc
        return real(*args, **kwargs)
    return wrapper


@pytest.mark.parametrize("where,exc", [
    ("replace", OSError("disk on fire")),
    ("write_array", OSError("no space left on device")),
    ("write_array", KeyboardInterrupt()),
    ("fsync", OSError("I/O error")),
])
def test_failed_save_keeps_previous_file(tmp_path, monkeypatch, where, exc):
    sm = trained_mapper()
    path = tmp_path / "model.semmap"
    sm.save(path)
    saved = SemanticMapper.load(path)
    sm.observe([30.0, 0.0], [0.2, 0.2, 0.9])   # change the model after the save
    sm.label(int(sm.model_.cluster_ids_[0]), "kitchen")
    if where == "replace":
        monkeypatch.setattr(os, "replace", _boom_after(os.replace, 0, exc))
    elif where == "write_array":  # fail in the middle: after a few arrays were written
        monkeypatch.setattr(np.lib.format, "write_array", _boom_after(np.lib.format.write_array, 3, exc))
    else:
        monkeypatch.setattr(os, "fsync", _boom_after(os.fsync, 0, exc))
    with pytest.raises(type(exc)):
        sm.save(path)
    monkeypatch.undo()
    assert files_in(tmp_path) == ["model.semmap"]    # no temporary file left behind
    old = SemanticMapper.load(path)
    assert full_equal(old, saved)
    assert old.labels_ == {}
    # the failed save did not disturb the live model: a retry saves the new state
    sm.save(path)
    assert full_equal(SemanticMapper.load(path), sm)


def test_failed_first_save_leaves_nothing(tmp_path, monkeypatch):
    sm = trained_mapper()
    monkeypatch.setattr(np.lib.format, "write_array", _boom_after(np.lib.format.write_array, 1, OSError("x")))
    with pytest.raises(OSError):
        sm.save(tmp_path / "model.semmap")
    assert files_in(tmp_path) == []


# ---------------------------------------------------------------- damaged files


@pytest.fixture()
def saved(tmp_path):
    sm = trained_mapper()
    sm.label(int(sm.model_.cluster_ids_[0]), "kitchen")
    return sm, sm.save(tmp_path / "good.semmap")


def test_missing_file(tmp_path):
    with pytest.raises(ModelFileError, match="not found"):
        SemanticMapper.load(tmp_path / "nope.semmap")
    with pytest.raises(ModelFileError):
        SemanticMapper.load(tmp_path)  # a directory
    assert issubclass(ModelFileError, InputError) and issubclass(ModelFileError, ValueError)


@pytest.mark.parametrize("keep", [0, 10, 100, 0.5, -1, -22])
def test_truncated_file(saved, tmp_path, keep):
    _, path = saved
    blob = path.read_bytes()
    n = int(len(blob) * keep) if isinstance(keep, float) else (keep if keep >= 0 else len(blob) + keep)
    bad = tmp_path / "truncated.semmap"
    bad.write_bytes(blob[:n])
    with pytest.raises(ModelFileError, match="truncated|corrupted|not a semmap"):
        SemanticMapper.load(bad)


def test_garbage_file(tmp_path):
    bad = tmp_path / "garbage.semmap"
    bad.write_bytes(b"this is not a model\n" * 50)
    with pytest.raises(ModelFileError, match=str(bad.name)):
        SemanticMapper.load(bad)


def test_flipped_bytes_are_detected_or_harmless(saved, tmp_path):
    sm, path = saved
    blob = bytearray(path.read_bytes())
    rng = np.random.default_rng(0)
    positions = sorted(set(rng.integers(0, len(blob), 150).tolist()) | {len(blob) // 2, 40, len(blob) - 30})
    detected = 0
    for pos in positions:
        bad = bytearray(blob)
        bad[pos] ^= 0x5A
        f = tmp_path / "flipped.semmap"
        f.write_bytes(bytes(bad))
        try:
            back = SemanticMapper.load(f)
        except ModelFileError as exc:
            assert str(f) in str(exc)
            detected += 1
        else:  # the flip hit something that does not matter (zip timestamps, ...): no silent damage
            assert full_equal(sm, back), pos
    assert detected > len(positions) // 2


def test_flipped_byte_in_array_data(saved, tmp_path):
    _, path = saved
    blob = bytearray(path.read_bytes())
    data = members(path)
    arr = data["model/centers.npy"]
    pos = bytes(blob).find(arr) + len(arr) - 3   # inside the float data of model/centers
    blob[pos] ^= 0x01
    f = tmp_path / "flip.semmap"
    f.write_bytes(bytes(blob))
    with pytest.raises(ModelFileError, match="corrupted"):
        SemanticMapper.load(f)


def test_checksum_mismatch(saved, tmp_path):
    _, path = saved
    data = members(path)
    centers = np.lib.format.read_array(io.BytesIO(data["model/centers.npy"]))
    centers[0, 0] += 1e-12                      # a valid member with a valid CRC, different bytes
    data["model/centers.npy"] = npy_bytes(centers)
    write_members(tmp_path / "edited.semmap", data)
    with pytest.raises(ModelFileError, match="checksum mismatch"):
        SemanticMapper.load(tmp_path / "edited.semmap")
    # a member removed
    data = members(path)
    del data["env0/edges.npy"]
    write_members(tmp_path / "less.semmap", data)
    with pytest.raises(ModelFileError, match="checksum"):
        SemanticMapper.load(tmp_path / "less.semmap")


def test_missing_meta(saved, tmp_path):
    _, path = saved
    data = members(path)
    del data["meta.json"]
    write_members(tmp_path / "nometa.semmap", data)
    with pytest.raises(ModelFileError, match="no meta.json"):
        SemanticMapper.load(tmp_path / "nometa.semmap")


def test_future_version(saved, tmp_path):
    _, path = saved
    edit_meta(path, tmp_path / "v2.semmap", lambda m: m.update(version=persistence.FORMAT_VERSION + 1))
    with pytest.raises(ModelFileError, match=r"format version 2 .*newer semmap.*reads up to version 1"):
        SemanticMapper.load(tmp_path / "v2.semmap")


@pytest.mark.parametrize("edit,fragment", [
    (lambda m: m.update(version=0), "invalid format version"),
    (lambda m: m.update(version="1"), "invalid format version"),
    (lambda m: m.pop("version"), "invalid format version"),
    (lambda m: m.update(format="something-else"), "not a semmap model file"),
    (lambda m: m.update(kind="OLARFDSSOM"), "not a SemanticMapper"),
    (lambda m: m.pop("environments"), "inconsistent"),
    (lambda m: m.pop("config"), "inconsistent"),
    (lambda m: m.update(config={"semmap": {"a_t": 2.0}}), "inconsistent"),
    (lambda m: m.update(n_transitions=None), "inconsistent"),
    (lambda m: m.update(environments=["lab", "ghost"]), "inconsistent"),
    (lambda m: m.update(checksum="0" * 64), "checksum mismatch"),
])
def test_bad_meta(saved, tmp_path, edit, fragment):
    _, path = saved
    edit_meta(path, tmp_path / "bad.semmap", edit)
    with pytest.raises(ModelFileError, match=fragment):
        SemanticMapper.load(tmp_path / "bad.semmap")


def test_meta_not_json(saved, tmp_path):
    _, path = saved
    data = members(path)
    data["meta.json"] = b"{not json"
    write_members(tmp_path / "bad.semmap", data)
    with pytest.raises(ModelFileError, match="corrupted"):
        SemanticMapper.load(tmp_path / "bad.semmap")
    data["meta.json"] = b"[1, 2]"
    write_members(tmp_path / "bad2.semmap", data)
    with pytest.raises(ModelFileError, match="not a semmap model file"):
        SemanticMapper.load(tmp_path / "bad2.semmap")


def test_pickled_member_refused(saved, tmp_path):
    _, path = saved
    data = members(path)
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.array([{"x": 1}], dtype=object), allow_pickle=True)
    data["model/extra.npy"] = buf.getvalue()
    write_members(tmp_path / "pickle.semmap", data)
    with pytest.raises(ModelFileError):
        SemanticMapper.load(tmp_path / "pickle.semmap")


def test_inconsistent_arrays_with_valid_checksum(saved, tmp_path):
    # arrays of the wrong shape, with a checksum recomputed to match: refused, not half-loaded
    _, path = saved
    data = members(path)
    arrays = {n[:-4]: np.lib.format.read_array(io.BytesIO(b)) for n, b in data.items() if n.endswith(".npy")}
    arrays["model/centers"] = arrays["model/centers"][:, :2]
    meta = json.loads(data["meta.json"])
    meta["checksum"] = persistence.checksum(arrays, meta)
    out = {"meta.json": json.dumps(meta).encode()}
    out.update({n + ".npy": npy_bytes(a) for n, a in arrays.items()})
    write_members(tmp_path / "shape.semmap", out)
    with pytest.raises(ModelFileError, match="inconsistent"):
        SemanticMapper.load(tmp_path / "shape.semmap")


@pytest.mark.parametrize("labels", [None, [1, 2], "kitchen"])
def test_bad_labels_in_meta(saved, tmp_path, labels):
    _, path = saved
    edit_meta(path, tmp_path / "labels.semmap", lambda m: m.update(labels=labels))
    with pytest.raises(ModelFileError, match="inconsistent"):
        SemanticMapper.load(tmp_path / "labels.semmap")


def test_current_environment_not_saved(saved, tmp_path):
    _, path = saved
    edit_meta(path, tmp_path / "env.semmap", lambda m: m.update(current_environment="ghost"))
    with pytest.raises(ModelFileError, match="current environment 'ghost' is not among the saved ones"):
        SemanticMapper.load(tmp_path / "env.semmap")


def test_load_keyword_errors_do_not_blame_the_file(saved):
    _, path = saved
    with pytest.raises((TypeError, InputError)) as info:
        SemanticMapper.load(path, autosave_evrey=3)
    assert not isinstance(info.value, ModelFileError)


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_model_files_follow_the_umask(tmp_path, umask, mode):
    sm = SemanticMapper("A")
    sm.new_environment("lab")
    sm.observe_many([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]], [[0.9, 0.0], [0.0, 0.9], [0.9, 0.0]])
    old = os.umask(umask)
    try:
        path = sm.save(tmp_path / "m.semmap")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == mode


def test_a_loaded_published_configuration_is_shown_by_its_name(tmp_path):
    for name in ("A", "B"):
        sm = SemanticMapper(name)
        sm.new_environment("lab")
        path = sm.save(tmp_path / f"{name}.semmap")
        assert repr(SemanticMapper.load(path)) == f"SemanticMapper(config={name!r})"
    custom = SemanticMapper(get_config("A").replace({"s_t": 3}, name="mine").to_dict())
    custom.new_environment("lab")
    loaded = SemanticMapper.load(custom.save(tmp_path / "custom.semmap"))
    assert isinstance(loaded.config, dict) and loaded.config["semmap"]["s_t"] == 3


def test_the_lock_notes_the_command_line_without_its_token(tmp_path, monkeypatch):
    """`semmap serve --token ...` holds the model: the lock file names the command for
    other writers' messages, with the token's value left out in both spellings."""
    import sys

    monkeypatch.setattr(sys, "argv", ["semmap", "serve", "m.semmap", "--token", "s3cret", "--token=other",
                                      "--port", "0", "--tokens=kept"])
    path = tmp_path / "m.semmap"
    with persistence.model_lock(path, owner="semmap serve"):
        on_disk = persistence.lock_path(path).read_text()
        note = persistence.lock_note(path)
    assert note["command"] == "semmap serve m.semmap --token *** --token=*** --port 0 --tokens=kept"
    assert "s3cret" not in on_disk and "other" not in on_disk
    assert (note["owner"], note["pid"]) == ("semmap serve", os.getpid())

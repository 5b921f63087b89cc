"""The io registry, sources (fsspec), Dataset, samples and the never-modify rule."""

from __future__ import annotations

import os
import pickle
import stat

import fsspec
import numpy as np
import pytest

import mocapflow.io as mio
from mocapflow import samples
from mocapflow.data import Recording, ScalarChannel
from mocapflow.errors import FormatError, ParameterError
from mocapflow.io import Dataset, Format, register_format
from mocapflow.io.sources import fetch


def test_builtin_formats():
    names = {f.name for f in mio.formats()}
    assert {"bvh", "c3d", "trc", "mot", "csv", "amc", "asf"} <= names


def test_plugin_format(tmp_path):
    def reader(path, **opts):
        vals = np.array([float(x) for x in open(path).read().split()[1:]])
        return Recording(channels={"v": ScalarChannel(vals, rate=10.0)}, metadata={"format": "xyz", "path": path})

    def writer(rec, path, **opts):
        with open(path, "w") as fh:
            fh.write("XYZ " + " ".join(repr(float(x)) for x in rec.channels["v"].values))

    register_format(Format("xyz", (".xyz",), reader, writer, None, lambda h: h.startswith(b"XYZ"), "test"),
                    replace=True)
    p = tmp_path / "a.xyz"
    mio.write(Recording(channels={"v": ScalarChannel([1.0, 2.0], rate=10)}), p)
    assert mio.read(p).channels["v"].values.tolist() == [1.0, 2.0]
    # content decides when the extension is unknown
    q = tmp_path / "noext"
    q.write_bytes(p.read_bytes())
    assert mio.read(q).format == "xyz"
    with pytest.raises(ParameterError, match="already registered"):
        register_format(Format("xyz", (".xyz",), reader))


def test_content_decides_without_extension(tmp_path):
    src = samples.path("bvh/cmu_12_01_walk.bvh")
    p = tmp_path / "walk.data"
    p.write_bytes(src.read_bytes())
    assert mio.read(p).motion.n_frames == 524
    bad = tmp_path / "x.unknown"
    bad.write_bytes(b"\x00\x00garbage")
    with pytest.raises(FormatError, match="unknown format"):
        mio.read(bad)
    with pytest.raises(ParameterError, match="unknown format"):
        mio.read(p, format="nope")
    with pytest.raises(ParameterError, match="no writer"):
        mio.write(Recording(), tmp_path / "x.amc")


def test_memory_and_file_urls(tmp_path):
    data = samples.path("bvh/cmu_12_01_walk.bvh").read_bytes()
    fs = fsspec.filesystem("memory")
    fs.pipe("/mocapflow-test/walk.bvh", data)
    cache = tmp_path / "cache"
    rec = mio.read("memory://mocapflow-test/walk.bvh", cache_dir=cache)
    assert rec.motion.n_frames == 524 and rec.metadata["url"] == "memory://mocapflow-test/walk.bvh"
    cached = list(cache.rglob("walk.bvh"))
    assert len(cached) == 1 and cached[0].read_bytes() == data
    mtime = cached[0].stat().st_mtime_ns
    assert fetch("memory://mocapflow-test/walk.bvh", cache_dir=cache) == cached[0]
    assert cached[0].stat().st_mtime_ns == mtime  # second fetch hits the cache
    lazy = mio.open("memory://mocapflow-test/walk.bvh", cache_dir=cache)
    assert lazy.metadata["n_frames"] == 524 and not lazy.loaded
    # file:// is used in place, never copied
    url = samples.path("bvh/cmu_12_01_walk.bvh").as_uri()
    assert fetch(url) == samples.path("bvh/cmu_12_01_walk.bvh")
    assert mio.read(url).motion.n_joints == 31
    with pytest.raises(FormatError, match="cannot fetch"):
        mio.read("memory://mocapflow-test/missing.bvh", cache_dir=cache)


def test_dataset_lists_headers_without_samples(shared_data):
    ds = Dataset(shared_data)
    by_name = {os.path.basename(r.path): r for r in ds}
    assert len(ds) >= 48
    assert {"Empty.c3d", "Empty.trc", "Truncated.trc"} == {os.path.basename(p) for p in ds.errors}
    walk = by_name["cmu_12_01_walk.bvh"]
    assert not walk.loaded and walk.metadata["n_frames"] == 524
    assert by_name["vicon_FunctionalWalk.c3d"].metadata["n_frames"] == 438
    assert by_name["gait2354_subject01_walk1.trc"].metadata["n_markers"] == 41
    assert all(not r.loaded for r in ds if r.format not in ("asf",))
    bvh = Dataset(str(shared_data / "bvh" / "*.bvh"))
    assert len(bvh) == 7 and all(h["format"] == "bvh" for h in bvh.headers())
    assert len(Dataset(shared_data, formats=["c3d"])) == len([p for p in ds.paths if p.endswith(".c3d")])
    with pytest.raises(ParameterError):
        Dataset(shared_data / "nothing-here")
    pickle.loads(pickle.dumps(walk))  # lazy recordings ship to workers


def test_find_lists_a_folder_a_glob_or_a_file_here_or_on_a_store(tmp_path):
    from mocapflow.io.dataset import find

    walk = samples.path("bvh/cmu_12_01_walk.bvh").read_bytes()
    (tmp_path / "sub").mkdir()
    for name in ("a.bvh", "sub/b.bvh", "notes.txt"):
        (tmp_path / name).write_bytes(walk)
    assert find(tmp_path) == [str(tmp_path / "a.bvh"), str(tmp_path / "sub" / "b.bvh")]
    assert find(f"{tmp_path}/*.bvh") == [str(tmp_path / "a.bvh")] == find(tmp_path / "a.bvh")
    store = fsspec.filesystem("memory")
    store.pipe({"/walks/one.bvh": walk, "/walks/deep/two.bvh": walk, "/walks/readme.md": b"#"})
    try:
        assert find("memory://walks/") == ["memory:///walks/deep/two.bvh", "memory:///walks/one.bvh"]
        assert find("memory://walks/*.bvh") == ["memory:///walks/one.bvh"]
        assert find("memory://walks/", formats=["c3d"]) == []
        with pytest.raises(ParameterError, match="neither a folder, a file nor a glob"):
            find("memory://nowhere")
    finally:
        store.rm("/walks", recursive=True)
    with pytest.raises(ParameterError, match="neither a folder, a file nor a glob"):
        find(tmp_path / "nothing-here")


def test_a_reference_reads_nothing_until_touched_and_then_reads_like_read(tmp_path):
    path = samples.path("bvh/cmu_12_01_walk.bvh")
    ref = mio.reference(str(path))
    assert not ref.loaded and ref.metadata == {"path": str(path), "name": "cmu_12_01_walk", "format": "bvh"}
    shipped = pickle.loads(pickle.dumps(ref))  # what a worker receives
    assert shipped.motion.n_frames == mio.read(path).motion.n_frames == 524
    assert shipped.up_axis == "y" and shipped.metadata["n_frames"] == 524
    with pytest.raises(FormatError):
        mio.reference(str(tmp_path / "missing.bvh")).motion


def test_samples():
    names = samples.names()
    assert "bvh/cmu_12_01_walk.bvh" in names
    total = sum(samples.path(n).stat().st_size for n in names)
    assert total < 2 * 1024 * 1024
    m = mio.read(samples.path("cmu_12_01_walk.bvh")).motion
    assert m.n_frames >= 512 and "LeftLeg" in m.skeleton.names
    readme = samples.path("bvh/cmu_12_01_walk.bvh").parent.parent / "README.md"
    assert "CMU" in readme.read_text() and "Apache-2.0" in readme.read_text()
    with pytest.raises(ParameterError):
        samples.path("nope.bvh")


def test_readers_never_modify_read_only_files(tmp_path, shared_data):
    import warnings
    for n in samples.names():
        src = samples.path(n)
        dst = tmp_path / n.replace("/", "_")
        dst.write_bytes(src.read_bytes())
        if n.endswith(".amc"):
            (tmp_path / "amc_cmu_02.asf").write_bytes(samples.path("amc/cmu_02.asf").read_bytes())
        os.chmod(dst, stat.S_IRUSR | stat.S_IRGRP)
    for p in sorted(tmp_path.iterdir()):
        before = (p.read_bytes(), p.stat().st_mtime_ns)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            kw = {"asf": tmp_path / "amc_cmu_02.asf"} if p.suffix == ".amc" else {}
            mio.read(p, **kw)
        assert (p.read_bytes(), p.stat().st_mtime_ns) == before
    assert not any(os.access(shared_data / "bvh" / f, os.W_OK) for f in os.listdir(shared_data / "bvh")) \
        or os.geteuid() == 0


def test_atomic_writers_keep_old_file_on_failure(tmp_path):
    p = tmp_path / "x.bvh"
    p.write_text("old")
    with pytest.raises(ParameterError):
        mio.write(Recording(), p)
    assert p.read_text() == "old" and [x.name for x in tmp_path.iterdir()] == ["x.bvh"]


def test_written_files_get_the_permissions_of_a_plain_open_or_keep_the_replaced_ones(tmp_path):
    """mkstemp's temporary file is owner-only; what is written must not be (a lab shares its results)."""
    from mocapflow.atomic import atomic_write

    old = os.umask(0o022)
    try:
        mio.write(mio.read(samples.path("bvh/cmu_12_01_walk.bvh")), tmp_path / "walk.bvh")
        with atomic_write(tmp_path / "notes.txt") as fh:
            fh.write("x")
    finally:
        os.umask(old)
    assert (tmp_path / "walk.bvh").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "notes.txt").stat().st_mode & 0o777 == 0o644
    os.chmod(tmp_path / "notes.txt", 0o600)
    with atomic_write(tmp_path / "notes.txt") as fh:
        fh.write("y")
    assert (tmp_path / "notes.txt").stat().st_mode & 0o777 == 0o600


def test_a_lazy_recording_loads_in_a_fresh_process():
    # what a Dask worker does: unpickle a lazy recording in a process whose format table is empty
    import subprocess
    import sys

    lazy = mio.open(samples.path("bvh/cmu_12_01_walk.bvh"), up_axis="z")
    code = ("import pickle, sys; rec = pickle.loads(sys.stdin.buffer.read()); "
            "print(rec.motion.n_frames, rec.motion.up_axis)")
    out = subprocess.run([sys.executable, "-c", code], input=pickle.dumps(lazy), capture_output=True, timeout=120)
    assert out.returncode == 0, out.stderr.decode()
    assert out.stdout.decode().split() == ["524", "z"]

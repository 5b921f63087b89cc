"""The built-in node library: the catalog's contract, and each node on real recordings."""

from __future__ import annotations

import typing
from pathlib import Path

import numpy as np
import pytest

from mocapflow import analysis as A
from mocapflow import io, samples
from mocapflow.data.motion import Motion
from mocapflow.data.params import Params, parse_sweep
from mocapflow.data.table import Table
from mocapflow.errors import ParameterError
from mocapflow.flow import Catalog, Graph, run
from mocapflow.registry import default_registry
from mocapflow.nodes import convert, lifting, measures, noise, select, smoothing, sources
from mocapflow.nodes._common import parse_levels

BUILTIN = [s for s in Catalog(default_registry()) if s.origin == "mocapflow"]


@pytest.fixture(scope="module")
def walk():
    return io.read(samples.path("bvh/cmu_12_01_walk.bvh"))


@pytest.fixture(scope="module")
def knee(walk):
    return select.select_frames(select.select_joints(walk.motion, "LeftLeg"), 1, 512)


def test_catalog_has_the_library():
    ids = {s.id for s in BUILTIN}
    for wanted in ("mocapflow.io.read", "mocapflow.io.folder", "mocapflow.sweep", "mocapflow.synthetic.knee",
                   "mocapflow.noise.euler", "mocapflow.select.joints", "mocapflow.select.markers",
                   "mocapflow.select.frames", "mocapflow.select.time", "mocapflow.convert.resample",
                   "mocapflow.convert.to_euler", "mocapflow.convert.from_euler", "mocapflow.convert.continuity",
                   "mocapflow.convert.reorient",
                   "mocapflow.lifting.forward", "mocapflow.lifting.inverse", "mocapflow.lifting.compress",
                   "mocapflow.lifting.decompress", "mocapflow.denoise.lifting", "mocapflow.denoise.dwt_euler",
                   "mocapflow.denoise.butterworth", "mocapflow.denoise.tangent", "mocapflow.measure.distance",
                   "mocapflow.kinematics.positions", "mocapflow.sink.write", "mocapflow.sink.table",
                   "mocapflow.sink.figure", "mocapflow.sink.collect"):
        assert wanted in ids, wanted


@pytest.mark.parametrize("spec", BUILTIN, ids=lambda s: s.id)
def test_every_node_has_docs_typed_pins_and_valid_defaults(spec):
    assert spec.doc and len(spec.doc.split()) >= 5, "the editor shows the docstring"
    assert spec.category and spec.title
    for pin in spec.inputs + spec.outputs:
        if spec.id != "mocapflow.sink.collect":
            assert pin.type is not typing.Any, f"pin {pin.name} is untyped"
    for setting in spec.settings:
        assert setting.problems(setting.default) == [], setting.name
    assert spec.to_dict()["id"] == spec.id  # JSON-able for the catalog API


def test_read_and_sample_paths(walk):
    rec = sources.read_file(Path("sample:bvh/cmu_12_01_walk.bvh"))
    assert rec.motion.n_frames == 524
    with pytest.raises(ParameterError, match="set 'path'"):
        sources.read_file(Path(""))


def test_dataset_source_iterates_lazily():
    recs = list(sources.dataset("sample:bvh/*.bvh"))
    assert [Path(r.metadata["path"]).name for r in recs] == ["cmu_12_01_walk.bvh", "cmu_131_02_start_walk_stop.bvh"]
    assert not recs[0].loaded
    assert recs[0].motion.n_frames == 524 and recs[0].loaded
    with pytest.raises(ParameterError, match="no motion files"):
        list(sources.dataset("sample:nothing/*.xyz"))


def test_sweep_is_the_product_of_clauses():
    items = list(sources.sweep("sigma_deg=0.5,2,5; seed=0:3"))
    assert len(items) == 9 and items[0] == {"sigma_deg": 0.5, "seed": 0} and items[-1] == {"sigma_deg": 5, "seed": 2}
    assert parse_sweep("t=0:1:0.25") == [{"t": 0.0}, {"t": 0.25}, {"t": 0.5}, {"t": 0.75}]
    for bad in ("", "sigma", "x=", "x=1; x=2", "x=3:1"):
        with pytest.raises(ParameterError):
            parse_sweep(bad)


def test_synthetic_knee():
    m = sources.synthetic_knee(frames=256, rate_hz=100.0)
    assert m.rotations.shape == (1, 256, 4) and m.rate == 100.0
    flex = m.euler("knee", degrees=True)[:, 0]
    assert 0 < flex.min() < 6 and 55 < flex.max() < 70


def test_select_joints_keeps_rotations_and_remaps_parents(walk):
    m = select.select_joints(walk.motion, "LeftUpLeg, LeftLeg, LeftFoot")
    assert m.skeleton.names == ["LeftUpLeg", "LeftLeg", "LeftFoot"]
    assert list(m.skeleton.parents) == [-1, 0, 1]
    np.testing.assert_array_equal(m.rotations[1], walk.motion.rotations[walk.motion.skeleton.index("LeftLeg")])
    with pytest.raises(ParameterError):
        select.select_joints(walk.motion, "NoSuchJoint")


def test_select_frames_and_time(walk, knee):
    assert knee.n_frames == 512 and knee.start == pytest.approx(1 / walk.motion.rate)
    with pytest.raises(ParameterError, match="outside"):
        select.select_frames(walk.motion, 100, 512)
    assert select.select_frames(walk.motion, 100, 512, shorter=True).n_frames == 424
    part = select.select_time(walk.motion, 1.0, 2.0)
    t = walk.motion.times
    assert part.n_frames == np.count_nonzero((t >= 1.0) & (t <= 2.0)) == 120  # frame time .0083333 s
    np.testing.assert_allclose(part.times, t[(t >= 1.0) & (t <= 2.0)], rtol=0, atol=1e-12)
    with pytest.raises(ParameterError, match="no frames"):
        select.select_time(walk.motion, 10.0, 11.0)


def test_markers_of_a_c3d():
    rec = io.read(samples.path("c3d/c3dorg_Eb015pi.c3d"))
    some = select.markers_of(rec, rec.markers.labels[0] + "," + rec.markers.labels[3])
    assert some.labels == [rec.markers.labels[0], rec.markers.labels[3]]
    np.testing.assert_array_equal(some.positions[:, 1], rec.markers.positions[:, 3])
    with pytest.raises(ParameterError, match="no skeleton motion"):
        select.motion_of(rec)


def test_euler_round_trip_and_resample(knee):
    ch = convert.joint_channel(knee, "LeftLeg")
    euler = convert.to_euler(ch, "ZYX")
    assert euler.unit == "deg" and euler.values.shape == (512, 3)
    back = convert.from_euler(euler, "ZYX")
    assert np.max(A.distance(back.values, ch.values)) < 1e-12
    r = convert.resample(knee, 100.0)
    assert r.rate == 100.0 and r.n_frames == int((knee.n_frames - 1) / knee.rate * 100) + 1
    # resampling at the same instants returns the samples
    same = convert.resample(knee, knee.rate)
    assert np.max(A.distance(same.rotations, knee.rotations)) < 1e-9
    assert r.up_axis == knee.up_axis == "y"


def test_reorient_turns_the_lab_frame(walk):
    z = convert.reorient(walk, "z")
    assert z.up_axis == "z" and z.motion.up_axis == "z" and walk.up_axis == "y"
    np.testing.assert_allclose(z.motion.world_positions()[:, :, 2], walk.motion.world_positions()[:, :, 1],
                               atol=1e-9)


def test_lifting_nodes_round_trip_and_compress(knee):
    lifted = lifting.forward(knee)
    assert lifted.decomposition.levels[0] == 8
    assert np.max(A.distance(lifting.inverse(lifted).rotations, knee.rotations)) < 1e-12
    out = lifting.compress(knee, drop_levels="7,8")
    assert out.budget == 3 * 128 and 0 < out.nbytes < 512 * 32
    rec = lifting.decompress(out.compressed)
    assert rec.rotations.shape == knee.rotations.shape
    assert 0 < float(A.sum_distance(knee.rotations[0], rec.rotations[0])) < 5
    swept = lifting.compress(knee, Params(keep=10), drop_levels="")
    assert int(swept.compressed.compressed.n_kept[0]) == 10


def test_noise_node_is_seeded_and_swept(knee):
    a = noise.euler_noise(knee, sigma_deg=2.0, seed=3)
    b = noise.euler_noise(knee, Params(sigma_deg=2.0, seed=3), sigma_deg=0.0, seed=0)
    np.testing.assert_array_equal(a.rotations, b.rotations)
    d = np.rad2deg(a.euler("LeftLeg") - knee.euler("LeftLeg"))
    assert np.std(d) == pytest.approx(2.0, rel=0.1)


def test_denoisers_reduce_noise_on_the_knee(knee):
    noisy = noise.euler_noise(knee, sigma_deg=2.0, seed=0)
    base = float(A.sum_distance(knee.rotations, noisy.rotations)[0])
    for out in (smoothing.denoise(noisy, threshold="universal", mode="soft"),
                smoothing.dwt_euler(noisy, threshold_deg=4.0),
                smoothing.butterworth(noisy), smoothing.tangent(noisy),
                smoothing.butterworth_best(noisy, knee).motion):
        assert float(A.sum_distance(knee.rotations, out.rotations)[0]) < 0.95 * base
    best = smoothing.butterworth_best(noisy, knee)
    assert 4 <= best.cutoff_hz <= 12


def test_relative_levels():
    assert parse_levels("-3,-2,-1", frames=512) == [6, 7, 8]
    assert parse_levels("-1", frames=156) == [7]
    assert parse_levels("6,7,8") == [6, 7, 8]
    with pytest.raises(ParameterError, match="comma-separated"):
        parse_levels("six")


def test_distance_table_values(knee):
    rotated = Motion(knee.skeleton, A.add_euler_noise(knee.rotations[0], 0.0)[None], knee.rate)
    t = measures.distance(knee, rotated, Params(sigma_deg=0.0), label="same")
    assert len(t) == 1 and t.rows[0]["method"] == "same" and t.rows[0]["sigma_deg"] == 0.0
    assert t.rows[0]["sum_dq"] < 1e-9
    with pytest.raises(ParameterError, match="differ in shape"):
        measures.distance(knee, select.select_frames(knee, 0, 100))
    merged = measures.merge(t, None, t)
    assert len(merged) == 2


def test_forward_kinematics_node(walk):
    markers = measures.joint_positions(walk.motion)
    assert markers.labels == walk.motion.skeleton.names
    np.testing.assert_allclose(markers.positions, walk.motion.world_positions())


def test_sinks_write_files(tmp_path, knee):
    g = Graph()
    g.add("mocapflow.synthetic.knee", "knee", {"frames": 128})
    g.add("mocapflow.sweep", "sweep", {"values": "sigma_deg=1,3"})
    g.add("mocapflow.noise.euler", "noise")
    g.add("mocapflow.measure.distance", "dist")
    g.add("mocapflow.sink.table", "table", {"path": str(tmp_path / "rows.jsonl")})
    g.add("mocapflow.sink.write", "write", {"path": str(tmp_path / "noisy_{item}.bvh")})
    g.add("mocapflow.sink.figure", "fig", {"path": str(tmp_path / "fig_{item}.png"), "items": "all"})
    g.add("mocapflow.sink.collect", "keep")
    for a, b in [("knee.out", "noise.motion"), ("sweep.out", "noise.params"), ("knee.out", "dist.reference"),
                 ("noise.out", "dist.estimate"), ("dist.out", "table.rows"), ("sweep.out", "table.params"),
                 ("noise.out", "write.data"), ("knee.out", "fig.a"), ("noise.out", "fig.b"), ("noise.out", "keep.value")]:
        g.connect(a, b)
    result = run(g, executor="inline")
    assert result.status == "finished", result.failures
    rows = Table.read(tmp_path / "rows.jsonl")
    assert [r["sigma_deg"] for r in rows] == [1, 3] and rows.rows[1]["sum_dq"] > rows.rows[0]["sum_dq"]
    back = io.read(tmp_path / "noisy_1.bvh").motion
    assert back.n_frames == 128 and np.max(A.distance(back.rotations, result["keep.result"][1].rotations)) < 1e-6
    import matplotlib.image as mpimg
    img = mpimg.imread(tmp_path / "fig_0.png")
    assert img.shape[0] > 300 and np.std(img[..., :3]) > 0.05   # drew something, not a blank page
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig_0.png", "fig_1.png", "noisy_0.bvh", "noisy_1.bvh",
                                                          "rows.jsonl"]


@pytest.mark.parametrize("suffix", [".csv", ".jsonl", ".parquet"])
def test_table_formats_round_trip(tmp_path, suffix):
    t = Table([{"a": 1, "b": 2.5, "c": "x"}, {"a": 2, "b": None, "c": "y"}])
    t.write(tmp_path / f"t{suffix}")
    back = Table.read(tmp_path / f"t{suffix}")
    assert back.columns == ["a", "b", "c"] and back.rows == t.rows
    with pytest.raises(ParameterError, match="must end in"):
        t.write(tmp_path / "t.xlsx")


def test_table_group_stats():
    t = Table([{"g": "a", "v": 1.0}, {"g": "a", "v": 3.0}, {"g": "b", "v": 5.0}])
    s = t.group_stats(["g"], ["v"])
    assert s.rows[0] == {"g": "a", "v_mean": 2.0, "v_sd": pytest.approx(2 ** 0.5), "n": 2}
    assert s.rows[1]["v_sd"] == 0.0


# ---------------------------------------------------------------- every node on a real recording
def _inputs(walk, knee, tmp_path):
    """A value for every pin type the library uses, from the bundled CMU walk."""
    from mocapflow.data.channel import QuaternionChannel, VectorChannel
    from mocapflow.data.events import Events
    from mocapflow.data.markers import Markers
    from mocapflow.data.recording import Recording
    from mocapflow.data.wavelets import CompressedMotion, LiftedMotion
    from mocapflow.io.codec import encode_motion

    ch = knee.channel(0)
    return {Motion: knee, Recording: walk, QuaternionChannel: ch,
            VectorChannel: convert.to_euler(ch, "ZYX"), Table: measures.distance(knee, knee),
            LiftedMotion: lifting.forward(knee), CompressedMotion: lifting.compress(knee).compressed,
            Markers: measures.joint_positions(walk.motion), Events: Events([(0.5, "Foot Strike", "Left")]),
            Params: Params(sigma_deg=1.0), int: 300, float: 1.0,
            bytes: encode_motion(knee.slice_frames(0, 8), tolerance=1.0, search=False)}


def _value_for(tp, values):
    for cls in [tp, *typing.get_args(tp)]:
        if cls in values:
            return values[cls]
    if tp is typing.Any:
        return values[Motion]
    raise KeyError(tp)


@pytest.mark.parametrize("spec", [s for s in BUILTIN if s.kind != "source"], ids=lambda s: s.id)
def test_every_processor_and_sink_runs_on_the_walk(spec, walk, knee, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    values = _inputs(walk, knee, tmp_path)
    kwargs = {p.name: _value_for(p.type, values) for p in spec.inputs if not p.optional}
    if spec.id == "mocapflow.select.markers":
        kwargs["recording"] = io.read(samples.path("c3d/c3dorg_Eb015pi.c3d"))
    if spec.id in ("mocapflow.denoise.butterworth_best",):
        kwargs["reference"] = knee
    settings = spec.default_settings()
    if spec.kind == "sink":
        sink = spec.impl(**settings)
        from mocapflow.flow import JobContext
        ctx = {spec.context_param: JobContext(spec.id, 0, lambda *a: None)} if spec.context_param else {}
        sink.collect(**kwargs, **ctx)
        out = sink.result()
        assert out is not None
    else:
        if spec.id == "mocapflow.io.read":
            settings["path"] = Path("sample:bvh/cmu_12_01_walk.bvh")
        out = spec.impl(**kwargs, **settings)
        outs = out if isinstance(out, tuple) else (out,)
        assert len(outs) == len(spec.outputs)
        for pin, value in zip(spec.outputs, outs):
            from mocapflow.flow import is_assignable
            assert is_assignable(type(value), pin.type), (pin.name, type(value))


@pytest.mark.parametrize("spec", [s for s in BUILTIN if s.kind == "source"], ids=lambda s: s.id)
def test_every_source_emits(spec):
    settings = spec.default_settings()
    if spec.id == "mocapflow.io.folder":
        settings["pattern"] = "sample:bvh/*.bvh"
    items = list(spec.impl(**settings))
    assert items and all(item is not None for item in items)

"""Marker conditioning: NaN-aware filters for every signal, gap filling with flags, the nodes, C3D write-back."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from mocapflow import io
from mocapflow.analysis import filters as F
from mocapflow.analysis.gapfill import fill_positions, gaps_of
from mocapflow.data.analogs import Analogs
from mocapflow.data.channel import QuaternionChannel, ScalarChannel
from mocapflow.data.markers import Markers
from mocapflow.errors import GraphError, ParameterError
from mocapflow.io import FormatWarning
from mocapflow.flow import Graph, run

pytestmark = pytest.mark.shared_data


@pytest.fixture(scope="module")
def pig(shared_data):
    """The Plug-in Gait walk (Vicon, 100 Hz), its 16 lower-body markers."""
    rec = io.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    labels = ["LASI", "RASI", "LPSI", "RPSI", "LTHI", "LKNE", "LTIB", "LANK", "LHEE", "LTOE",
              "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE"]
    m = rec.markers
    idx = [m.index(x) for x in labels]
    return rec, Markers(labels, m.positions[:, idx], m.rate, m.start, m.unit,
                        residuals=m.residuals[:, idx], up_axis=m.up_axis)


def complete_stretch(markers: Markers, need: int) -> int:
    """The first frame from which every marker is seen for ``need`` frames."""
    ok = np.isfinite(markers.positions).all(axis=(1, 2))
    run_ = 0
    for i, good in enumerate(ok):
        run_ = run_ + 1 if good else 0
        if run_ == need:
            return i - need + 1
    pytest.skip("no complete stretch that long")


# ------------------------------------------------------------------------------------------- filters
def test_lowpass_equals_scipy_on_a_complete_signal_and_keeps_gaps(pig):
    _, m = pig
    s = complete_stretch(m, 150)
    x = m.positions[s:s + 150, 0]
    got = F.lowpass(x, rate=m.rate, cutoff_hz=6.0, order=4, correct=False)
    want = signal.sosfiltfilt(signal.butter(2, 6.0, fs=m.rate, output="sos"), x, axis=0)
    np.testing.assert_allclose(got, want, atol=1e-9)
    gappy = m.positions.copy()
    gappy[100:120, 3] = np.nan
    out = F.lowpass(gappy, rate=m.rate, cutoff_hz=6.0)
    assert np.array_equal(np.isnan(out), np.isnan(gappy))  # gaps stay gaps, nothing else goes
    # each side of the gap filtered on its own: the stretch before it equals that stretch filtered alone
    before = gappy[:100, 3]
    ok = np.isfinite(before).all(axis=1)
    a = int(np.flatnonzero(~ok)[-1]) + 1 if (~ok).any() else 0
    np.testing.assert_allclose(out[a:100, 3], F.lowpass(before[a:], rate=m.rate, cutoff_hz=6.0), atol=1e-9)


def test_lowpass_cutoff_is_minus_3_db_after_both_passes():
    rate, f = 1000.0, 50.0
    t = np.arange(20000) / rate
    y = F.lowpass(np.sin(2 * np.pi * f * t), rate=rate, cutoff_hz=f)
    gain = np.abs(y[5000:15000]).max()
    assert gain == pytest.approx(2 ** -0.5, abs=0.01)


def test_every_kind_of_signal_is_filtered_and_keeps_its_kind(pig):
    rec, m = pig
    assert isinstance(F.lowpass(m, cutoff_hz=6.0), Markers)
    ch = m["LHEE"]
    out = F.smooth_spline(ch)
    assert type(out) is type(ch) and out.name == "LHEE" and np.array_equal(np.isnan(out.values), np.isnan(ch.values))
    an = rec.analogs
    zeroed = F.remove_offset(an, baseline_s=0.05)
    assert isinstance(zeroed, Analogs) and np.allclose(np.nanmean(zeroed.values[:50], axis=0), 0, atol=1e-9)
    down = F.resample(zeroed, to_rate=m.rate)
    assert down.rate == m.rate and down.n_samples == m.n_frames and down.labels == an.labels
    sc = ScalarChannel(an.values[:, 2], rate=an.rate, name=an.labels[2])
    assert isinstance(F.moving_average(sc, window_s=0.01), ScalarChannel)
    with pytest.raises(ParameterError, match="component by component"):
        F.lowpass(QuaternionChannel(np.tile([1.0, 0, 0, 0], (10, 1)), rate=10.0), cutoff_hz=1.0)


def test_smoothing_spline_removes_noise_by_itself():
    rng = np.random.default_rng(3)
    t = np.arange(400) / 100.0
    clean = np.sin(2 * np.pi * 1.2 * t)
    noisy = clean + rng.normal(0, 0.05, t.size)
    noisy[150:170] = np.nan
    out = F.smooth_spline(noisy, rate=100.0)
    ok = np.isfinite(out)
    assert np.array_equal(ok, np.isfinite(noisy))
    assert np.sqrt(np.mean((out[ok] - clean[ok]) ** 2)) < 0.5 * np.sqrt(np.mean((noisy[ok] - clean[ok]) ** 2))


@pytest.mark.parametrize("call, message", [
    (lambda: F.lowpass(np.zeros(10), rate=100.0, cutoff_hz=60.0), "Nyquist"),
    (lambda: F.lowpass(np.zeros(10), rate=100.0, cutoff_hz=45.0), "corrected for two passes"),
    (lambda: F.lowpass(np.zeros(10), rate=100.0, cutoff_hz=6.0, order=3), "even"),
    (lambda: F.lowpass(np.zeros(10), cutoff_hz=6.0), "give rate="),
    (lambda: F.lowpass(np.array([0.0, np.inf]), rate=10.0, cutoff_hz=1.0), "infinite"),
    (lambda: F.moving_average(np.zeros(10), rate=10.0, window_s=0), "window_s"),
    (lambda: F.resample(np.zeros(10), rate=10.0, to_rate=-1), "to_rate"),
])
def test_impossible_filter_parameters_are_parameter_errors(call, message):
    with pytest.raises(ParameterError, match=message) as err:
        call()
    assert "\n" not in str(err.value)  # one line


@settings(max_examples=40, deadline=None)
@given(st.lists(st.one_of(st.floats(-1e3, 1e3), st.just(float("nan"))), min_size=1, max_size=80),
       st.floats(0.5, 20.0))
def test_filters_never_move_a_gap(values, cutoff):
    x = np.array(values)
    for out in (F.lowpass(x, rate=50.0, cutoff_hz=cutoff), F.moving_average(x, rate=50.0, window_s=0.1),
                F.smooth_spline(x, rate=50.0)):
        assert np.array_equal(np.isnan(out), np.isnan(x))
        assert np.isfinite(out[np.isfinite(x)]).all()


# ------------------------------------------------------------------------------------------- gap filling
@pytest.mark.parametrize("method, marker, bound_mm", [
    ("linear", "LKNE", 60.0), ("spline", "LKNE", 60.0), ("pattern", "LKNE", 40.0),
    ("rigid", "RPSI", 15.0), ("pca", "LHEE", 20.0), ("auto", "LHEE", 20.0)])
def test_each_method_fills_a_cut_gap_close_to_the_truth(pig, method, marker, bound_mm):
    _, m = pig
    s = complete_stretch(m, 50) + 10
    j = m.index(marker)
    cut = m.positions.copy()
    truth = cut[s:s + 30, j].copy()
    cut[s:s + 30, j] = np.nan
    out, mask, fills = fill_positions(cut, rate=m.rate, method=method, markers=[j])
    err = np.linalg.norm(out[s:s + 30, j] - truth, axis=1)
    assert np.sqrt(np.mean(err ** 2)) < bound_mm, method
    np.testing.assert_array_equal(out[np.isfinite(cut).all(axis=2)], cut[np.isfinite(cut).all(axis=2)])
    gap = [f for f in fills if f.start == s]
    assert len(gap) == 1 and gap[0].stop == s + 30 and gap[0].method and mask[s:s + 30, j].all()
    if method == "auto":
        assert gap[0].method in ("pca", "rigid", "pattern", "spline", "linear") and np.isfinite(gap[0].error)


def test_the_low_rank_fill_beats_the_spline_on_a_long_gap(pig):
    _, m = pig
    s = complete_stretch(m, 80) + 10
    j = m.index("RHEE")
    cut = m.positions.copy()
    truth = cut[s:s + 60, j].copy()
    cut[s:s + 60, j] = np.nan

    def rmse(method):
        out, _, _ = fill_positions(cut, rate=m.rate, method=method, markers=[j])
        return float(np.sqrt(np.mean(np.sum((out[s:s + 60, j] - truth) ** 2, axis=1))))

    assert rmse("pca") < 0.5 * rmse("spline")
    assert rmse("auto") < 0.5 * rmse("spline")


def test_markers_fill_gaps_flags_every_filled_sample_and_lists_every_gap(pig):
    _, m = pig
    cut = m.positions.copy()
    s = complete_stretch(m, 200)
    cut[s + 10:s + 20, 5] = np.nan       # 0.1 s
    cut[s + 40:s + 190, 8] = np.nan      # 1.5 s: longer than max_gap
    gappy = Markers(m.labels, cut, m.rate, m.start, m.unit, residuals=m.residuals, up_axis=m.up_axis)
    out = gappy.fill_gaps("auto", max_gap=1.0)
    newly = np.isnan(cut).any(axis=2) & np.isfinite(out.positions).all(axis=2)
    assert np.array_equal(out.filled, newly) and out.filled[s + 10:s + 20, 5].all()
    assert np.isnan(out.positions[s + 40:s + 190, 8]).all()
    rows = out.fills_table().rows
    left = [r for r in rows if r["marker"] == "LHEE" and r["first_frame"] == s + 40]
    assert left and left[0]["method"] == "" and "max_gap" in left[0]["left_because"]
    done = [r for r in rows if r["marker"] == "LKNE" and r["first_frame"] == s + 10]
    assert done and done[0]["last_frame"] == s + 19 and done[0]["duration_s"] == pytest.approx(0.1)
    assert (out.residuals[out.filled] == 0).all()


def test_filled_samples_are_written_to_c3d_with_residual_zero(pig, tmp_path):
    rec, m = pig
    cut = m.positions.copy()
    s = complete_stretch(m, 60)
    cut[s + 5:s + 25, 9] = np.nan
    gappy = Markers(m.labels, cut, m.rate, m.start, m.unit, residuals=m.residuals, up_axis=m.up_axis)
    filled = F.lowpass(gappy.fill_gaps("auto"), cutoff_hz=6.0)
    assert filled.filled[s + 5:s + 25, 9].all()
    io.write(rec.replaced(markers=filled), tmp_path / "walk.c3d")
    back = io.read(tmp_path / "walk.c3d").markers
    j = back.index("LTOE")
    np.testing.assert_allclose(back.positions[s + 5:s + 25, j], filled.positions[s + 5:s + 25, 9], atol=1e-3)
    assert (back.residuals[s + 5:s + 25, j] == 0).all()


@pytest.mark.parametrize("kwargs, message", [
    ({"max_gap": 0}, "max_gap"), ({"method": "magic"}, "method"),
    ({"method": "rigid", "cluster": [0, 1]}, "at least 3"),
    ({"method": "rigid", "cluster": [9, 14, 15], "markers": [1]}, "not rigid"),
])
def test_impossible_gap_fill_parameters_are_parameter_errors(pig, kwargs, message):
    _, m = pig
    cut = m.positions.copy()
    cut[50:60, 1] = np.nan
    with pytest.raises(ParameterError, match=message) as err:
        fill_positions(cut, rate=m.rate, **kwargs)
    assert "\n" not in str(err.value)  # one line


def test_a_marker_never_seen_is_an_error_when_asked_for_and_listed_otherwise():
    pos = np.random.default_rng(0).normal(size=(50, 3, 3))
    pos[:, 2] = np.nan
    with pytest.raises(ParameterError, match="no valid sample"):
        fill_positions(pos, rate=100.0, markers=[2])
    _, mask, fills = fill_positions(pos, rate=100.0)
    assert not mask.any() and fills[-1].reason == "no valid sample"


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["linear", "spline", "pattern", "rigid", "pca", "auto"]))
def test_gap_filling_never_changes_a_measured_sample_and_flags_exactly_what_it_fills(seed, method):
    rng = np.random.default_rng(seed)
    n, k = 120, 5
    t = np.arange(n) / 60.0
    base = np.stack([np.sin(t), np.cos(2 * t), t], axis=1)
    pos = base[:, None, :] + rng.normal(0, 1, (1, k, 3)) + rng.normal(0, 0.01, (n, k, 3))
    for _ in range(rng.integers(1, 6)):
        a = int(rng.integers(0, n - 2))
        pos[a:a + int(rng.integers(1, 30)), int(rng.integers(0, k))] = np.nan
    out, mask, fills = fill_positions(pos, rate=60.0, method=method)
    seen = np.isfinite(pos).all(axis=2)
    np.testing.assert_array_equal(out[seen], pos[seen])
    assert np.array_equal(mask, ~seen & np.isfinite(out).all(axis=2))
    for f in fills:
        assert f.method == "" or mask[f.start:f.stop, f.marker].all()
    for j in range(k):
        for a, b in gaps_of(seen[:, j]):
            assert any(f.marker == j and f.start == a and f.stop == b for f in fills)


# ------------------------------------------------------------------------------------------- the nodes
def test_read_fill_lowpass_and_write_back_as_one_graph(shared_data, tmp_path):
    g = Graph()
    g.add("mocapflow.io.read", "read", {"path": str(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")})
    g.add("mocapflow.condition.fill_gaps", "fill", {"method": "auto", "max_gap_s": 0.5})
    g.add("mocapflow.condition.lowpass", "lowpass", {"cutoff_hz": 6.0})
    g.add("mocapflow.sink.write", "write", {"path": str(tmp_path / "conditioned.c3d")})
    g.add("mocapflow.sink.table", "gaps", {"path": str(tmp_path / "gaps.csv")})
    g.connect("read", "fill.markers")
    g.connect("fill.filled", "lowpass.signal")
    g.connect("lowpass", "write.data")
    g.connect("fill.gaps", "gaps.rows")
    result = run(g, executor="inline")
    assert result.status == "finished", result.failures
    original = io.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    assert_filled_and_flagged_in_the_file(original.markers, io.read(tmp_path / "conditioned.c3d").markers)
    assert (tmp_path / "gaps.csv").read_text().splitlines()[0].startswith("marker,first_frame,last_frame")


def assert_filled_and_flagged_in_the_file(original: Markers, back: Markers) -> None:
    """``back`` (read from the file written) holds every sample of ``original`` it had, more, and flags
    exactly those it did not have (residual 0, C3D's mark of a computed sample)."""
    was, now = np.isfinite(original.positions).all(axis=2), np.isfinite(back.positions).all(axis=2)
    assert (now | ~was).all() and (now & ~was).sum() >= 20  # the walk's gaps up to 0.5 s: 24 samples
    assert back.filled is not None and np.array_equal(back.filled, now & ~was)
    assert (back.residuals[back.filled] == 0).all() and (back.residuals[~now] == -1).all()


def test_read_fill_lowpass_and_write_back_in_three_lines_of_python(shared_data, tmp_path):
    """The README's and docs/gapfill.md's three lines."""
    from mocapflow.analysis import fill_gaps, lowpass

    rec = io.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    markers = fill_gaps(rec.markers, max_gap=0.5)
    io.write(rec.replaced(markers=lowpass(markers, cutoff_hz=6)), tmp_path / "walk_conditioned.c3d")
    assert_filled_and_flagged_in_the_file(rec.markers, io.read(tmp_path / "walk_conditioned.c3d").markers)


def test_the_spline_node_smooths_by_gcv_or_by_the_lam_given(shared_data):
    path = shared_data / "c3d" / "qualisys_gait.c3d"  # raw markers at 200 Hz: GCV smooths them
    raw = io.read(path).markers

    def node_markers(settings):
        g = Graph()
        g.add("mocapflow.io.read", "read", {"path": str(path)})
        g.add("mocapflow.condition.spline", "spline", settings)
        g.connect("read", "spline.signal")
        result = run(g, executor="inline", cache=False)
        assert result.status == "finished", result.failures
        return result.outputs["spline.out"].markers.positions

    gcv, given = node_markers({}), node_markers({"lam": 1e-4})
    np.testing.assert_allclose(gcv, F.smooth_spline(raw).positions, atol=1e-9)
    np.testing.assert_allclose(given, F.smooth_spline(raw, lam=1e-4).positions, atol=1e-9)
    assert np.nanmean(np.abs(given - raw.positions)) > 2 * np.nanmean(np.abs(gcv - raw.positions))
    for bad in (-1.0, 2e6):
        with pytest.raises(GraphError, match="setting 'lam'"):
            Graph().add("mocapflow.condition.spline", "spline", {"lam": bad})


def test_markers_wire_into_the_filters_and_rotations_do_not():
    g = Graph()
    g.add("mocapflow.io.read", "read", {"path": "sample:bvh/cmu_12_01_walk.bvh"})
    g.add("mocapflow.select.markers", "markers")
    g.add("mocapflow.condition.lowpass", "lowpass")
    g.add("mocapflow.select.motion", "motion")
    g.connect("read", "markers.recording")
    g.connect("markers", "lowpass.signal")
    g.connect("read", "motion.recording")
    assert g.connection_problem(type(g.edges[0])("motion", "motion", "lowpass", "signal"))


def test_the_fill_flags_survive_a_c3d_round_trip(pig, tmp_path):
    rec, m = pig
    cut = m.positions.copy()
    s = complete_stretch(m, 60)
    cut[s + 5:s + 25, 9] = np.nan
    cut[s + 30:s + 33, 2] = np.nan
    gappy = Markers(m.labels, cut, m.rate, m.start, m.unit, residuals=m.residuals, up_axis=m.up_axis)
    filled = gappy.fill_gaps("auto")
    io.write(rec.replaced(markers=filled), tmp_path / "walk.c3d")
    back = io.read(tmp_path / "walk.c3d").markers
    idx = [back.index(x) for x in m.labels]
    assert back.filled is not None
    np.testing.assert_array_equal(back.filled[:, idx], filled.filled)
    assert io.read(rec.metadata["path"]).markers.filled is None  # a file never filled has no flags


def test_the_fill_flags_survive_a_trc_round_trip_in_the_list_beside_it(shared_data, tmp_path):
    m = io.read(shared_data / "opensim" / "gait2354_subject01_walk1.trc").markers  # OpenSim's walk, 60 Hz
    cut = m.positions.copy()
    cut[40:70, m.index("R.Thigh.Front")] = np.nan
    cut[100:103, m.index("V.Sacral")] = np.nan
    filled = Markers(m.labels, cut, m.rate, m.start, m.unit, up_axis=m.up_axis).fill_gaps("auto")
    path = tmp_path / "walk.trc"
    io.write(filled, path)
    listed = (tmp_path / "walk.trc.filled.csv").read_text().splitlines()
    assert listed[1:] == ["marker,first_frame,last_frame", "V.Sacral,101,103", "R.Thigh.Front,41,70"]
    back = io.read(path).markers
    np.testing.assert_array_equal(back.filled, filled.filled)
    np.testing.assert_allclose(back.positions, filled.positions, rtol=1e-9, equal_nan=True)
    # the TRC changed by another tool: its list no longer applies, and says so
    path.write_text(path.read_text().replace("\t1\t", "\t1\t", 1) + "\n")
    with pytest.warns(FormatWarning, match="another version"):
        assert io.read(path).markers.filled is None
    io.write(m, path)  # written again unfilled: the old list goes
    assert not (tmp_path / "walk.trc.filled.csv").exists() and io.read(path).markers.filled is None


def test_the_example_conditioning_graph_runs_from_the_cli(tmp_path):
    """``examples/graphs/condition_markers.json``: the bundled c3d.org walk filled, low-passed, its force
    plates zeroed and brought to the marker rate, written as C3D with the gaps table."""
    import subprocess
    import sys
    from pathlib import Path

    graph = Path(__file__).resolve().parents[1] / "examples" / "graphs" / "condition_markers.json"
    proc = subprocess.run([sys.executable, "-m", "mocapflow", "run", str(graph)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    out = io.read(tmp_path / "out" / "c3dorg_Eb015pi_conditioned.c3d")
    assert out.analogs.rate == out.markers.rate == 50.0
    assert out.markers.filled is not None and out.markers.filled.any()
    rows = (tmp_path / "out" / "gaps.csv").read_text().splitlines()
    methods = [r.split(",")[5] for r in rows[1:]]
    assert methods and set(methods) <= {"pca", "rigid", "pattern", "spline", "linear", ""} and any(methods)

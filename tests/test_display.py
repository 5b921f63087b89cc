"""Rich notebook display: summaries (values), the inline PNG (decoded, its pixels), graphs and runs."""

from __future__ import annotations

import base64
import io
import re

import numpy as np
import pytest

from mocapflow import io as mio
from mocapflow import samples
from mocapflow.data import Analogs, Events, Markers, Motion, QuaternionChannel, ScalarChannel, Skeleton, VectorChannel
from mocapflow.data.table import Table
from mocapflow.display import html, png, summary_text
from mocapflow.display.figures import MAX_CURVES, series
from mocapflow.display.summary import gap_runs, summarize
from mocapflow.errors import ParameterError


def _image(markup: str) -> np.ndarray:
    """The one inline PNG of ``markup`` decoded to an (H, W, 4) array."""
    from matplotlib.image import imread

    found = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', markup)
    assert len(found) == 1
    return imread(io.BytesIO(base64.b64decode(found[0])), format="png")


def _row(markup: str, key: str) -> str:
    m = re.search(rf"<th[^>]*>{re.escape(key)}</th><td[^>]*>(.*?)</td>", markup)
    assert m, f"no row {key!r}"
    return m.group(1)


@pytest.fixture(scope="module")
def walk():
    return mio.read(samples.path("bvh/cmu_12_01_walk.bvh"))


@pytest.fixture(scope="module")
def c3d():
    return mio.read(samples.path("c3d/c3dorg_Eb015pi.c3d"))


def test_motion_html_states_sizes_rate_duration_up_and_joints(walk):
    m = walk.motion
    out = m._repr_html_()
    assert f"{m.n_joints} joints × {m.n_frames} frames" in out
    assert _row(out, "rate") == "120 Hz"
    assert _row(out, "duration") == f"{(m.n_frames - 1) / 120:.3f} s"
    assert _row(out, "up axis") == "y"
    assert _row(out, "gaps") == "none"
    assert "Hips, LHipJoint" in _row(out, "joints (31)")
    img = _image(out)
    assert 120 <= img.shape[0] <= 200 and 380 <= img.shape[1] <= 480       # small
    assert (img[..., :3] < 0.9).any(axis=2).mean() > 0.02                   # curves and text drawn


def test_motion_plot_picks_the_joints_that_move_most(walk):
    s = series(walk.motion)
    assert len(s.labels) == MAX_CURVES and s.values.shape == (walk.motion.n_frames, MAX_CURVES)
    assert "LeftLeg" in s.labels and "RightLeg" in s.labels                 # the knees swing most in a walk
    i = walk.motion.skeleton.index("LeftLeg")
    w = np.abs(walk.motion.rotations[i, :, 0])
    np.testing.assert_allclose(s.values[:, s.labels.index("LeftLeg")], np.degrees(2 * np.arccos(np.clip(w, 0, 1))))


def test_recording_html_counts_marker_gaps_from_the_data(c3d):
    mk = c3d.markers
    missing = np.isnan(mk.positions).any(axis=2)
    runs = [b - a for k in range(mk.n_markers) for a, b in gap_runs(missing[:, k])]
    out = c3d._repr_html_()
    assert "Recording · c3d · c3dorg_Eb015pi.c3d" in out
    assert _row(out, "up axis") == "z (from the file)"
    gaps = _row(out, "markers")
    assert f"{len(runs)} gaps, longest {max(runs)} frames ({max(runs) / mk.rate:.3f} s)" in gaps
    assert f"{100 * missing.mean():.1f}% of samples" in gaps
    assert "16 channels × 1800 samples @ 200 Hz" in _row(out, "analogs")
    _image(out)


def test_lazy_recording_is_displayed_without_reading_its_samples():
    rec = mio.open(samples.path("bvh/cmu_12_01_walk.bvh"))
    out = html(rec)
    assert not rec.loaded
    assert "not loaded yet" in out and "data:image/png" not in out


def test_markers_gaps_and_never_seen_labels():
    pos = np.zeros((100, 3, 3))
    pos[:, 0, 2] = np.linspace(0, 1, 100)
    pos[10:20, 1] = np.nan
    pos[50:53, 1] = np.nan
    pos[:, 2] = np.nan
    mk = Markers(["A", "B<b>", "C"], pos, rate=100, unit="m", up_axis="z")
    s = summarize(mk)
    rows = dict(s.rows)
    assert rows["gaps"] == f"3 gaps, longest 100 frames (1.000 s), {100 * (13 + 100) / 300:.1f}% of samples"
    assert rows["never seen"] == "C"
    out = mk._repr_html_()
    assert "B&lt;b&gt;" in out and "B<b>" not in out                         # labels are escaped
    assert series(mk).labels[0] == "A"                                      # the one that moves


def test_channels_of_each_kind_plot_their_components():
    t = np.arange(200) / 100
    q = QuaternionChannel(np.stack([np.cos(t / 2), np.sin(t / 2), 0 * t, 0 * t], axis=1), rate=100, name="q")
    v = VectorChannel(np.stack([t, t, t], axis=1), rate=100, name="v", unit="mm")
    s = ScalarChannel(np.sin(t), times=t + 0.5, name="s", unit="N")
    assert series(q).labels == ["w", "x", "y", "z"] and series(v).labels == ["x", "y", "z"]
    assert series(s).labels == ["s"] and series(s).ylabel == "N"
    assert dict(summarize(s).rows)["rate"] == "explicit times"
    vals = np.sin(t)
    vals[5:9] = np.nan
    gap = ScalarChannel(vals, rate=100)
    assert dict(summarize(gap).rows)["missing (s)"] == "0.050–0.080"
    for c in (q, v, s, gap):
        _image(c._repr_html_())


def test_analogs_and_events_and_table():
    an = Analogs(["Fz", "EMG"], np.ones((50, 2)), rate=1000, units=["N", "V"])
    assert "Fz [N], EMG [V]" in an._repr_html_()
    ev = Events([(0.5, "Foot Strike", "Left"), (1.5, "Foot Strike", "Left"), (1.0, "Foot Off", "Right")])
    assert dict(summarize(ev).rows)["Left Foot Strike"] == "2"
    rows = [{"method": f"m{i}", "d": i / 3, "ok": i % 2 == 0} for i in range(30)]
    out = Table(rows)._repr_html_()
    assert "Table · 30 rows × 3 columns" in out
    assert "10 more rows" in out and ">m0<" in out and ">m29<" in out and ">m20<" not in out
    assert ">0.333333<" in out
    assert png(Table(rows)) is None


def test_summary_text_and_unknown_types():
    m = Motion(Skeleton(["a"], [-1], np.zeros((1, 3))), np.tile([1.0, 0, 0, 0], (1, 10, 1)), rate=10)
    assert summary_text(m).splitlines()[0] == "Motion · 1 joints × 10 frames"
    with pytest.raises(ParameterError, match="cannot summarize a dict"):
        html({})


def test_graph_and_run_result_display(tmp_path):
    from mocapflow.display.flow import graph_html, layers, node_states, run_html
    from mocapflow.flow import Graph, run
    from mocapflow.nodes import noise, sources

    g = Graph("demo")
    g.add(sources.synthetic_knee, "knee", {"frames": 64})
    g.add(noise.euler_noise, "noise", {"sigma_deg": 1.0, "seed": 0})
    g.connect("knee.out", "noise.motion")
    assert layers(g) == {"knee": 0, "noise": 1}
    out = graph_html(g)
    assert "Graph · demo · 2 nodes, 1 edges" in out and "<svg" in out and "mocapflow.synthetic.knee" in out
    assert _row(out, "problems") == "none"
    result = run(g, executor="inline", cache=False)
    assert result.ok
    states = node_states(result)
    assert states["knee"]["finished"] == 1 and states["noise"]["finished"] == 1
    out = run_html(result)
    assert f"Run {result.run_id} · finished" in out
    assert "Motion" in _row(out, "noise.out")


def test_run_result_display_names_failures():
    from mocapflow.display.flow import node_states, run_html
    from mocapflow.flow import Graph, run
    from mocapflow.nodes import select, sources

    g = Graph("broken")
    g.add(sources.synthetic_knee, "knee", {"frames": 32})
    g.add(select.select_joints, "pick", {"joints": "NoSuchJoint"})
    g.connect("knee.out", "pick.motion")
    result = run(g, executor="inline", cache=False)
    assert not result.ok and result.failures
    assert node_states(result)["pick"]["failed"] == 1
    out = run_html(result)
    assert _row(out, "failures") == str(len(result.failures))
    assert "NoSuchJoint" in out and "not produced" in _row(out, "pick.out")


def test_events_display_their_table_and_a_useful_repr(shared_data):
    ev = mio.read(shared_data / "c3d/vicon_PiG_Motion3_FF.c3d").events
    assert repr(ev) == ("Events(12 from 7.31 to 10.14 s: Left Foot Off ×3, Left Foot Strike ×3, "
                        "Right Foot Off ×3, Right Foot Strike ×3)")
    out = ev._repr_html_()
    assert "Events · 12" in out and _row(out, "Left Foot Strike") == "3"
    assert "<th" in out and ">time_s<" in out and ">side<" in out and ">event<" in out
    cells = re.findall(r"<tr><td[^>]*>([^<]*)</td><td[^>]*>([^<]*)</td><td[^>]*>([^<]*)</td></tr>", out)
    assert len(cells) == 12 and cells[0] == (f"{ev[0].time:.6g}", ev[0].context, ev[0].label)
    assert "data:image/png" not in out
    assert repr(Events()) == "Events(0)"


def test_show_events_gives_their_table():
    pytest.importorskip("IPython")
    import mocapflow

    ev = Events([(1.5, "Foot Off", "Right"), (0.5, "Foot Strike", "Left")])
    shown = mocapflow.show(ev)
    assert shown.data == html(ev) and ">Foot Off<" in shown.data and ">Right<" in shown.data
    with pytest.raises(ParameterError, match="result= is for a graph"):
        mocapflow.show(ev, result=object())


def test_markers_display_counts_filled_samples(c3d):
    mk = c3d.markers
    assert "filled" not in dict(summarize(mk).rows)
    filled = mk.fill_gaps("linear")
    n, markers = int(filled.filled.sum()), int(filled.filled.any(axis=0).sum())
    assert n > 0 and n == int((np.isnan(mk.positions).any(axis=2) & ~np.isnan(filled.positions).any(axis=2)).sum())
    want = f"{n} samples filled ({markers} marker{'' if markers == 1 else 's'})"
    assert (n, markers) == (12, 1) and dict(summarize(filled).rows)["filled"] == want
    assert _row(filled._repr_html_(), "filled") == want

"""OpenSim TRC and MOT/STO: real files, edge files, round trips."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import mocapflow.io as mio
from mocapflow.data import Markers, Recording, ScalarChannel
from mocapflow.errors import FormatError
from mocapflow.io import FormatWarning


@pytest.mark.parametrize("rel,n_markers,frames,rate", [
    ("opensim/gait2354_subject01_walk1.trc", 41, 151, 60.0),
    ("opensim/gait2354_subject01_static.trc", 49, 300, 60.0),
])
def test_real_trc(shared_data, rel, n_markers, frames, rate):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = mio.read(shared_data / rel)
    m = rec.markers
    assert rec.format == "trc" and (m.n_markers, m.n_frames, m.rate, m.unit) == (n_markers, frames, rate, "mm")
    assert m.labels[:2] == ["R.ASIS", "L.ASIS"]
    assert np.isfinite(m.positions).all()
    h = mio.open_header(shared_data / rel)
    assert (h["n_frames"], h["n_markers"], h["rate"]) == (frames, n_markers, rate)


def test_trc_values(shared_data):
    m = mio.read(shared_data / "opensim" / "gait2354_subject01_walk1.trc").markers
    np.testing.assert_allclose(m.positions[0, 0], [617.247620, 1055.275020, 170.781980])
    np.testing.assert_allclose(m.positions[1, 1], [641.236210, 1042.278560, -90.932130])


@pytest.mark.parametrize("rel,cols,rows,rate,start,knee", [
    ("opensim/gait2354_subject01_walk1_ik.mot", 24, 73, 60.0, 0.4, ["knee_angle_r", "knee_angle_l"]),
    ("opensim/gait2354_subject01_walk1_grf.mot", 19, 1501, 600.0, 0.0, []),
])
def test_real_mot(shared_data, rel, cols, rows, rate, start, knee):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = mio.read(shared_data / rel)
    assert rec.format == "mot" and len(rec.channels) == cols - 1 and rec.metadata["n_frames"] == rows
    assert rec.metadata["in_degrees"] is True
    ch = next(iter(rec.channels.values()))
    assert ch.rate == rate and ch.start == pytest.approx(start) and len(ch) == rows
    for k in knee:
        assert rec.channels[k].unit == "deg"  # stored degrees stay degrees, unit says so
    if knee:
        assert rec.channels["knee_angle_r"].values[0] == pytest.approx(-55.24623342)
        assert rec.channels["pelvis_tx"].unit == "m"


def test_edge_comma_short_trc_warns_and_reads_rows_present(shared_data):
    with pytest.warns(FormatWarning, match="NumFrames=652 but 93"):
        rec = mio.read(shared_data / "edge" / "trc" / "pyomeca_markers_comma_short.trc")
    m = rec.markers
    assert (m.n_markers, m.n_frames, m.rate) == (51, 93, 100.0)
    assert m.labels[0] == "ASISl" and m.start == 0.0
    np.testing.assert_allclose(m.positions[0, 0], [733.7041, 80.9832, 191.8668])


def test_edge_ragged_trc_reads_unnamed_markers(shared_data):
    """NumMarkers=66 but 33 names, rows of varying length: all columns present are read, with a warning."""
    with pytest.warns(FormatWarning, match="NumMarkers=66"):
        rec = mio.read(shared_data / "edge" / "trc" / "motion_analysis_Gait_ragged.trc")
    m = rec.markers
    assert m.n_frames == 487 and m.rate == 100 and m.labels[:2] == ["R.Shoulder", "R.Offset"]
    assert m.labels[33] == "unnamed_34" and m.n_markers >= 66
    assert np.isnan(m.positions[0, 0]).all()  # blank fields are NaN, not 0
    np.testing.assert_allclose(m.positions[0, 66], [4012.05127, 112.96879, 1347.57288])


@pytest.mark.parametrize("name,match,line", [("Empty.trc", "empty", None), ("Truncated.trc", "truncated", 2)])
def test_edge_broken_trc(shared_data, name, match, line):
    with pytest.raises(FormatError, match=match) as info:
        mio.read(shared_data / "edge" / "trc" / name)
    assert name in info.value.path
    if line:
        assert info.value.line == line


def test_edge_comma_short_mot(shared_data):
    with pytest.warns(FormatWarning, match="nRows=250 but 88"):
        rec = mio.read(shared_data / "edge" / "mot" / "pyomeca_inverse_kin_comma_short.mot")
    assert len(rec.channels) == 25 and rec.metadata["n_frames"] == 88
    ch = rec.channels["thorax_tilt"]
    assert ch.start == pytest.approx(1.56) and ch.rate == pytest.approx(100)
    assert ch.values[0] == pytest.approx(-27.90807185)


def test_trc_roundtrip(tmp_path, shared_data):
    a = mio.read(shared_data / "opensim" / "gait2354_subject01_walk1.trc").markers
    pos = a.positions.copy()
    pos[3, 2] = np.nan  # a gap survives as blank fields
    rec = Recording(markers=Markers(a.labels, pos, a.rate, start=a.start, unit=a.unit))
    mio.write(rec, tmp_path / "w.trc")
    b = mio.read(tmp_path / "w.trc").markers
    assert b.labels == a.labels and b.rate == a.rate and b.unit == "mm"
    np.testing.assert_allclose(b.positions, pos, rtol=1e-9, equal_nan=True)
    assert "nan" not in (tmp_path / "w.trc").read_text().lower()


def test_mot_roundtrip(tmp_path, shared_data):
    a = mio.read(shared_data / "opensim" / "gait2354_subject01_walk1_ik.mot")
    mio.write(a, tmp_path / "w.mot")
    b = mio.read(tmp_path / "w.mot")
    assert list(b.channels) == list(a.channels) and b.metadata["in_degrees"] is True
    for k in a.channels:
        np.testing.assert_array_equal(b.channels[k].values, a.channels[k].values)
    chans = {"x": ScalarChannel(np.arange(5.0), times=[0, 0.1, 0.3, 0.35, 1.0])}
    mio.write(Recording(channels=chans), tmp_path / "n.sto", in_degrees=False)
    c = mio.read(tmp_path / "n.sto")
    np.testing.assert_allclose(c.channels["x"].times, [0, 0.1, 0.3, 0.35, 1.0])
    assert c.metadata["in_degrees"] is False


def test_bad_mot(tmp_path):
    p = tmp_path / "bad.mot"
    p.write_text("name\nversion=1\nendheader\ntime\ta\n0\t1\n0.1\tx\n")
    with pytest.raises(FormatError, match="not a number") as info:
        mio.read(p)
    assert info.value.line == 6
    p.write_text("name\nversion=1\nnRows=2\n")
    with pytest.raises(FormatError, match="endheader"):
        mio.read(p, format="mot")
    p.write_text("name\nendheader\ntime\ta\n0\t1\n0\t2\n")
    with pytest.raises(FormatError, match="increase") as info:
        mio.read(p)
    assert info.value.line == 5

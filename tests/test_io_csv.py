"""CSV tables and Vicon Nexus exports."""

from __future__ import annotations

import numpy as np
import pytest

import mocapflow.io as mio
from mocapflow.data import Recording, ScalarChannel, VectorChannel
from mocapflow.errors import FormatError


def test_vicon_nexus_csv(shared_data):
    rec = mio.read(shared_data / "csv" / "vicon_nexus_markers.csv")
    m = rec.markers
    assert (m.n_markers, m.n_frames, m.rate, m.unit) == (51, 580, 100.0, "mm")  # 155 fields = 2 + 51 x 3
    assert m.labels[0] == "boite:gauche_ext"  # Subject: prefixes kept
    np.testing.assert_allclose(m.positions[0, 0], [44.1628, -276.862, 675.697])
    assert np.isnan(m.positions[206, 0]).all()  # frame 207 has blank fields: NaN
    assert 0 < m.nan_fraction < 0.05
    assert mio.open_header(shared_data / "csv" / "vicon_nexus_markers.csv")["n_markers"] == 51


def test_plain_csv_roundtrip(tmp_path):
    t = np.arange(6) / 50.0
    chans = {"knee": ScalarChannel(np.sin(t), rate=50.0, unit="rad"),
             "hip": ScalarChannel(np.where(t > 0.05, np.cos(t), np.nan), rate=50.0)}
    mio.write(Recording(channels=chans), tmp_path / "a.csv")
    back = mio.read(tmp_path / "a.csv")
    assert list(back.channels) == ["knee", "hip"] and back.channels["knee"].rate == 50.0
    np.testing.assert_array_equal(back.channels["knee"].values, chans["knee"].values)
    np.testing.assert_array_equal(back.channels["hip"].values, chans["hip"].values)


def test_csv_vector_and_explicit_times(tmp_path):
    v = VectorChannel(np.arange(12.0).reshape(4, 3), times=[0, 0.5, 0.7, 2.0])
    mio.write(Recording(channels={"p": v}), tmp_path / "v.csv")
    text = (tmp_path / "v.csv").read_text().splitlines()
    assert text[0] == "time,p_X,p_Y,p_Z"
    back = mio.read(tmp_path / "v.csv")
    np.testing.assert_allclose(back.channels["p_Y"].times, [0, 0.5, 0.7, 2.0])
    np.testing.assert_allclose(back.channels["p_Z"].values, [2, 5, 8, 11])


def test_csv_time_column_anywhere_and_semicolons(tmp_path):
    p = tmp_path / "s.csv"
    p.write_text("a;Time;b\n1;0.0;2\n3;0.1;\n")
    rec = mio.read(p)
    assert list(rec.channels) == ["a", "b"] and rec.metadata["time_column"] == "Time"
    assert np.isnan(rec.channels["b"].values[1])


def test_csv_errors(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("time,a\n0,1\n0.1,oops\n")
    with pytest.raises(FormatError, match="not a number") as info:
        mio.read(p)
    assert info.value.line == 3
    p.write_text("time,a\n0,1\n0.1\n")
    with pytest.raises(FormatError, match="expected 2 values") as info:
        mio.read(p)
    assert info.value.line == 3
    p.write_text("")
    with pytest.raises(FormatError, match="empty"):
        mio.read(p)

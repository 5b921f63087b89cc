"""OpenSim TRC and MOT/STO: real files, edge files, the layouts OpenSim reads, round trips.

The small files under ``tests/corpus/opensim/`` are written by hand in the layouts of
OpenSim's examples and readers (``tests/corpus/README.md`` says which OpenSim reader
accepts each).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import mocapflow.io as mio
from mocapflow import quaternion as Q
from mocapflow.data import Channel, Markers, QuaternionChannel, Recording, ScalarChannel, VectorChannel
from mocapflow.errors import FormatError, ParameterError
from mocapflow.io import FormatWarning

CORPUS = Path(__file__).resolve().parent / "corpus" / "opensim"


def _quiet(name: str) -> Recording:
    """Read a corpus file, failing on any warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return mio.read(CORPUS / name)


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
    p.write_text("name\nendheader\ntime\ta\n0\t1\n\n0.2\t2\n0.1\t3\n")
    with pytest.raises(FormatError, match="increase: 0.1 after 0.2") as info:
        mio.read(p)
    assert info.value.line == 7  # the row's own line, blank lines counted
    p.write_text("name\nendheader\ntime\ta\n0\t1\nnan\t2\n")
    with pytest.raises(FormatError, match="finite") as info:
        mio.read(p)
    assert info.value.line == 5


# ------------------------------------------------------------------ repeated time stamps
def test_repeated_last_row_keeps_the_last_and_warns_once():
    """RRA/CMC write their last row twice; OpenSim's Storage keeps the second."""
    with pytest.warns(FormatWarning, match=r"1 repeated time stamp \(first: t=0.53 again on line 18\)") as rec_w:
        rec = mio.read(CORPUS / "rra_last_row_twice.sto")
    assert len([w for w in rec_w if issubclass(w.category, FormatWarning)]) == 1
    fx, mz = rec.channels["FX"], rec.channels["MZ"]
    assert rec.metadata["n_frames"] == 4 and len(fx) == 4 and fx.rate == 100.0 and fx.start == 0.5
    np.testing.assert_allclose(fx.values, [12.5, 13.0, 13.5, 14.25])
    np.testing.assert_allclose(mz.values, [-3.25, -3.5, -3.75, -4.1])
    assert rec.metadata["name"] == "subject01_RRA_Actuation_force" and rec.metadata["in_degrees"] is False
    assert "Units are S.I. units (second, meters, Newtons, ...)" in rec.metadata["description"]


def test_repeated_times_counted_in_one_warning(tmp_path):
    p = tmp_path / "fwd.sto"
    p.write_text("states\nversion=1\nnRows=6\nnColumns=2\nendheader\ntime\tq\n"
                 "0.8\t1\n0.8\t2\n0.81\t3\n0.81\t4\n0.81\t5\n0.82\t6\n")
    with pytest.warns(FormatWarning, match="3 repeated time stamps") as w:
        rec = mio.read(p)
    assert len(w) == 1
    np.testing.assert_allclose(rec.channels["q"].values, [2, 5, 6])
    np.testing.assert_allclose(rec.channels["q"].times, [0.8, 0.81, 0.82])


# ------------------------------------------------------------------ TRC headers as OpenSim splits them
def test_trc_double_tab_header_values():
    """``  100.0\\t\\t  100.0\\t\\t 3 ...``: OpenSim drops empty fields and trims each one."""
    rec = _quiet("trc_double_tab_header.trc")
    m = rec.markers
    assert (m.labels, m.rate, m.n_frames, m.unit) == (["Top.Head", "R.Toe"], 100.0, 3, "mm")
    assert rec.metadata["header"]["OrigNumFrames"] == "3" and rec.metadata["declared_markers"] == 2
    np.testing.assert_allclose(m.positions[0], [[-652.63, 1729.542, -94.52], [-629.159, 54.957, -137.336]])
    assert np.isnan(m.positions[1, 0]).all()  # blank fields inside the row: a gap
    np.testing.assert_allclose(m.positions[1, 1], [-628.5, 55.25, -137.0])
    h = mio.open_header(CORPUS / "trc_double_tab_header.trc")
    assert (h["rate"], h["n_frames"], h["n_markers"]) == (100.0, 3, 2)


def test_trc_double_tabs_in_key_and_value_lines():
    m = _quiet("trc_tab_header_spaces.trc").markers
    assert (m.labels, m.rate, m.n_frames, m.unit) == (["C7"], 100.0, 2, "mm")
    np.testing.assert_allclose(m.positions[:, 0], [[10.5, 1400.25, -3], [11, 1400.5, -2.5]])


def test_trc_blank_value_field_keeps_its_place(tmp_path):
    """A blank Units between tabs: every field counts when that matches the keys (as before)."""
    p = tmp_path / "u.trc"
    p.write_text("PathFileType\t4\t(X/Y/Z)\tu.trc\n"
                 "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
                 "60\t60\t1\t1\t\t60\t1\t1\nFrame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n1\t0\t1\t2\t3\n")
    rec = mio.read(p)
    assert rec.markers.unit == "" and rec.metadata["header"]["OrigDataRate"] == "60"


# ------------------------------------------------------------------ OpenSense orientations and other DataTypes
def test_opensense_quaternions():
    rec = _quiet("opensense_orientations.sto")
    assert rec.metadata["data_type"] == "Quaternion" and rec.metadata["header"]["DataRate"] == "100.000000"
    assert list(rec.channels) == ["pelvis_imu", "tibia_r_imu"]
    pelvis, tibia = rec.channels["pelvis_imu"], rec.channels["tibia_r_imu"]
    assert isinstance(pelvis, QuaternionChannel) and pelvis.values.shape == (4, 4)
    assert pelvis.rate == 100.0 and pelvis.start == 0.0
    np.testing.assert_allclose(np.linalg.norm(pelvis.values, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(pelvis.values[0], [0.5150999034850758, 0.4570350111478301,
                                                  -0.6567566498355804, 0.3073463696084815])
    raw = np.array([0.5151, 0.457, -0.6567, 0.3074])
    np.testing.assert_allclose(pelvis.values[1], raw / np.linalg.norm(raw))
    np.testing.assert_allclose(pelvis.values[2], raw / np.linalg.norm(raw))  # stored twice as long: normalised
    np.testing.assert_allclose(pelvis.values[3], raw / np.linalg.norm(raw))  # stored negated: made continuous
    h = np.sqrt(0.5)
    np.testing.assert_allclose(tibia.values, [[1, 0, 0, 0], [h, 0, h, 0], [h, 0, h, 0], [0, 0, 1, 0]], atol=1e-15)
    assert (Q.dot(tibia.values[1:], tibia.values[:-1]) >= 0).all()
    np.testing.assert_allclose(tibia.euler("XYZ", degrees=True)[1], [0, 90, 0], atol=1e-9)


def test_opensense_header_function():
    h = mio.open_header(CORPUS / "opensense_orientations.sto")
    assert h["data_type"] == "Quaternion" and h["columns"] == ["pelvis_imu", "tibia_r_imu"]
    assert h["version"] == 3 and (h["up_axis"], h["up_axis_source"]) == ("y", "convention")


def test_vec3_imu_channels():
    rec = _quiet("imu_accelerometer_vec3.sto")
    acc = rec.channels["pelvis_imu"]
    assert isinstance(acc, VectorChannel) and acc.values.shape == (3, 3) and rec.metadata["data_type"] == "Vec3"
    np.testing.assert_allclose(acc.values[1], [0.15, 9.79, -0.28])
    assert np.isnan(rec.channels["torso_imu"].values[2]).all()  # nan,nan,nan as OpenSim writes a gap


def test_spatialvec_cells():
    rec = _quiet("spatialvec_reaction.sto")
    ch = rec.channels["/model/slider|reaction_on_child"]
    assert type(ch) is Channel and ch.values.shape == (2, 2, 3)
    np.testing.assert_allclose(ch.values[1], [[0.1, 0.2, 0.3], [1, 2, 3]])  # rotational, then translational


def test_packed_cell_errors(tmp_path):
    p = tmp_path / "q.sto"
    p.write_text("DataType=Quaternion\nversion=3\nendheader\ntime\ta\n0\t1,0,0,0\n0.01\t1,0,0\n")
    with pytest.raises(FormatError, match="4 comma-separated values, found 3") as info:
        mio.read(p)
    assert info.value.line == 6
    p.write_text("DataType=Quaternion\nversion=3\nendheader\ntime\ta\n0\t1,0,x,0\n")
    with pytest.raises(FormatError, match="not a number: 'x'") as info:
        mio.read(p)
    assert info.value.line == 5
    p.write_text("DataType=Mat33\nversion=3\nendheader\ntime\ta\n0\t1\n")
    with pytest.raises(FormatError, match="DataType 'Mat33'") as info:
        mio.read(p)
    assert info.value.line == 1


def test_zero_quaternion_is_a_gap(tmp_path):
    p = tmp_path / "z.sto"
    p.write_text("DataType=Quaternion\nversion=3\nendheader\ntime\ta\n0\t0,1,0,0\n0.01\t0,0,0,0\n0.02\t0,-1,0,0\n")
    q = mio.read(p).channels["a"].values
    assert np.isnan(q[1]).all()
    np.testing.assert_allclose(q[[0, 2]], [[0, 1, 0, 0], [0, 1, 0, 0]])  # continuous across the gap


def test_opensense_roundtrip_in_opensense_layout(tmp_path):
    a = _quiet("opensense_orientations.sto")
    mio.write(a, tmp_path / "o.sto")
    text = (tmp_path / "o.sto").read_text().splitlines()
    assert text[:4] == ["DataRate=100.000000", "DataType=Quaternion", "version=3", "endheader"]
    assert text[4] == "time\tpelvis_imu\ttibia_r_imu"
    row = text[5].split("\t")
    assert len(row) == 3 and all(len(cell.split(",")) == 4 for cell in row[1:])
    b = _quiet(str(tmp_path / "o.sto"))
    for k in a.channels:
        assert isinstance(b.channels[k], QuaternionChannel) and b.channels[k].rate == 100.0
        np.testing.assert_array_equal(b.channels[k].values, a.channels[k].values)


def test_vector_and_quaternion_channels_written(tmp_path):
    q = QuaternionChannel.from_euler([[0, 0, 0], [0, 0.5, 0], [np.nan] * 3], "XYZ", times=[0, 0.5, 0.7])
    mio.write(Recording(channels={"knee imu": q}), tmp_path / "q.sto")
    text = (tmp_path / "q.sto").read_text()
    assert "DataRate" not in text and "NaN,NaN,NaN,NaN" in text
    back = mio.read(tmp_path / "q.sto").channels["knee imu"]
    np.testing.assert_allclose(back.times, [0, 0.5, 0.7])
    np.testing.assert_allclose(back.values, q.values, atol=1e-15)
    v = {"acc": VectorChannel(np.arange(6.0).reshape(2, 3), rate=50.0)}
    mio.write(Recording(channels=v), tmp_path / "v.sto")
    back = mio.read(tmp_path / "v.sto")
    assert back.metadata["data_type"] == "Vec3"
    np.testing.assert_array_equal(back.channels["acc"].values, v["acc"].values)


def test_write_refuses_what_opensim_would_not_read(tmp_path):
    q = QuaternionChannel(np.tile([1.0, 0, 0, 0], (3, 1)), rate=100.0)
    with pytest.raises(ParameterError, match=r"\.mot files as tables of numbers"):
        mio.write(Recording(channels={"a": q}), tmp_path / "q.mot")
    with pytest.raises(ParameterError, match="one DataType"):
        mio.write(Recording(channels={"a": q, "b": ScalarChannel(np.zeros(3), rate=100.0)}), tmp_path / "m.sto")
    with pytest.raises(ParameterError, match="tab"):
        mio.write(Recording(channels={"a\tb": ScalarChannel(np.zeros(3), rate=100.0)}), tmp_path / "t.sto")


def test_scalar_nan_or_spaced_labels_use_the_adapter_layout(tmp_path):
    """Storage's reader splits on whitespace and cannot parse NaN; the STOFileAdapter layout can."""
    chans = {"hip flexion": ScalarChannel([0.1, np.nan, 0.3], rate=100.0, unit="deg")}
    mio.write(Recording(channels=chans), tmp_path / "n.mot", in_degrees=True)
    text = (tmp_path / "n.mot").read_text().splitlines()
    assert text[:5] == ["n", "inDegrees=yes", "DataType=double", "version=3", "endheader"]
    back = _quiet(str(tmp_path / "n.mot"))
    assert back.metadata["in_degrees"] is True and list(back.channels) == ["hip flexion"]
    np.testing.assert_array_equal(back.channels["hip flexion"].values, [0.1, np.nan, 0.3])


# ------------------------------------------------------------------ header and column variants
def test_adapter_version3_double_with_spaced_labels():
    rec = _quiet("adapter_v3_double_label_spaces.sto")
    assert list(rec.channels) == ["ground force vx", "ground_force_vy"] and rec.metadata["version"] == 3
    assert rec.metadata["data_type"] == "double" and rec.channels["ground_force_vy"].rate == 2000.0
    np.testing.assert_allclose(rec.channels["ground force vx"].values, [0.8897200226783752, np.nan, 0.8452340364456177])
    assert np.isnan(rec.channels["ground_force_vy"].values[2])


def test_storage_version1_space_delimited():
    rec = _quiet("storage_v1_spaces.sto")
    ch = rec.channels["PlantarFlexAssist"]
    np.testing.assert_allclose(ch.values, [0, 0.125, 0.25])
    assert ch.rate == pytest.approx(100.0) and ch.start == pytest.approx(0.654092)
    assert rec.metadata["name"] == "Malcolm2013_exoskeleton_moment" and rec.metadata["delimiter"] is None


def test_simm_header_without_version_is_in_degrees():
    """No version, a row count, .mot: OpenSim's Storage takes SIMM's degrees; SIMM keys without '='."""
    rec = _quiet("simm_header_no_version.mot")
    meta = rec.metadata
    assert meta["in_degrees"] is True and meta["name"] == "Coordinates" and meta["version"] == 0
    assert meta["header"]["datarows"] == "3" and meta["header"]["range"] == "0.500000 0.520000"
    assert "# SIMM Motion File Header:" in meta["description"] and meta["declared_frames"] == 3
    assert rec.channels["pelvis_tilt"].unit == "deg" and rec.channels["pelvis_tx"].unit == "m"
    np.testing.assert_allclose(rec.channels["knee_angle_r"].values, [-5.25, -6, -7])
    assert rec.channels["knee_angle_r"].rate == 100.0


def test_header_with_only_endheader():
    rec = _quiet("only_endheader.sto")
    assert rec.metadata["name"] == "" and rec.metadata["header"] == {} and rec.metadata["in_degrees"] is False
    np.testing.assert_allclose(rec.channels["b"].values, [2, 4])
    assert rec.channels["a"].rate == 10.0


def test_file_name_first_line_crlf_padded_header():
    rec = _quiet("filename_first_line_crlf.mot")
    meta = rec.metadata
    assert meta["name"] == "walk_grf.mot" and meta["declared_frames"] == 3 and meta["header"]["datacolumns"] == "3"
    assert meta["in_degrees"] is True  # no version, a row count, .mot: degrees, as OpenSim's Storage says
    assert list(rec.channels) == ["R_ground_force_vx", "R_ground_force_vy"]
    np.testing.assert_allclose(rec.channels["R_ground_force_vy"].values, [1194.667969, 1190.25, 1185.5])
    assert rec.channels["R_ground_force_vx"].rate == 100.0


def test_indegrees_no_without_counts_and_blank_lines():
    rec = _quiet("indegrees_no_counts.mot")
    assert rec.metadata["in_degrees"] is False and rec.metadata["declared_frames"] is None
    assert rec.metadata["name"] == "ik_result" and rec.channels["hip_flexion_r"].unit == ""
    np.testing.assert_allclose(rec.channels["pelvis_ty"].values, [0.95, 0.96, 0.97])


def test_storage_splits_on_any_whitespace():
    """opensim-core's testDiff.sto layout: 'time<TAB>v1 v2', rows mixing tabs and spaces."""
    rec = _quiet("storage_mixed_whitespace.sto")
    assert list(rec.channels) == ["v1", "v2"]
    np.testing.assert_allclose(rec.channels["v1"].values, [10, 20])
    np.testing.assert_allclose(rec.channels["v2"].values, [20, 40])


def test_storage_label_with_a_space_between_tabs():
    rec = _quiet("storage_label_with_space.mot")
    assert list(rec.channels) == ["knee angle r", "knee_angle_l"]
    np.testing.assert_allclose(rec.channels["knee angle r"].values, [-5.5, -5.75])


def test_empty_label_fields_dropped():
    rec = _quiet("storage_empty_label_field.sto")
    assert list(rec.channels) == ["r1_z", "r1_z_u"]
    assert rec.channels["r1_z"].values.tolist() == [1.0] and rec.channels["r1_z_u"].values.tolist() == [0.0]


def test_table_without_rows_reads_empty():
    with pytest.warns(FormatWarning, match="no data rows"):
        rec = mio.read(CORPUS / "empty_controls.sto")
    assert rec.channels == {} and rec.metadata["n_frames"] == 0 and rec.metadata["columns"] == []


# ------------------------------------------------------------------ up axis
@pytest.mark.parametrize("name", ["trc_double_tab_header.trc", "opensense_orientations.sto",
                                  "simm_header_no_version.mot"])
def test_up_axis_is_y_by_convention(name):
    for meta in (mio.open_header(CORPUS / name), mio.read(CORPUS / name).metadata):
        assert (meta["up_axis"], meta["up_axis_source"]) == ("y", "convention")
    rec = mio.read(CORPUS / name)
    if rec.markers is not None:
        assert rec.markers.up_axis == "y"


def _opensim_tokens(line: str) -> list[str]:
    """OpenSim's FileAdapter::tokenize on tabs: a last empty field (after the last tab) is dropped."""
    tokens = line.split("\t")
    if tokens[-1] == "":
        tokens.pop()
    return tokens


def test_trc_rows_keep_their_width_for_opensim(tmp_path):
    pos = np.arange(12.0).reshape(2, 2, 3)
    pos[1, 1] = np.nan  # the last marker missing: the row ends in blank fields
    mio.write(Recording(markers=Markers(["A", "B"], pos, 100.0, unit="mm")), tmp_path / "g.trc")
    rows = (tmp_path / "g.trc").read_text().splitlines()[6:]
    assert [len(_opensim_tokens(r)) for r in rows] == [8, 8]
    back = mio.read(tmp_path / "g.trc").markers
    np.testing.assert_array_equal(back.positions, pos)


def test_layouts_named_and_ncolumns_checked_where_opensim_uses_it(tmp_path):
    assert _quiet("storage_v1_spaces.sto").metadata["layout"] == "storage"
    assert _quiet("opensense_orientations.sto").metadata["layout"] == "adapter"
    p = tmp_path / "c.sto"
    p.write_text("states\nnRows=1\nnColumns=4\nendheader\ntime\ta\tb\tc\td\n0\t1\t2\t3\t4\n")
    with pytest.warns(FormatWarning, match="nColumns=4 but the labels name 5 columns"):
        rec = mio.read(p)
    assert list(rec.channels) == ["a", "b", "c", "d"]  # Storage would read 3 values a row: the labels win
    p.write_text("states\nnRows=1\nnColumns=40\nDataType=double\nversion=3\nendheader\ntime\ta\n0\t1\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the STOFileAdapter ignores a stale nColumns (OpenSim copies it along)
        assert mio.read(p).channels["a"].values.tolist() == [1.0]


def test_storage_row_with_a_blank_field_keeps_its_columns(tmp_path):
    p = tmp_path / "b.mot"
    p.write_text("ik\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\nendheader\ntime\ta\tb\n0\t\t2\n0.01\t3\t4\t\n")
    rec = mio.read(p)
    np.testing.assert_array_equal(rec.channels["a"].values, [np.nan, 3])
    np.testing.assert_array_equal(rec.channels["b"].values, [2, 4])
    p.write_text("ik\nversion=1\nnRows=2\nnColumns=3\nendheader\ntime\ta\tb\n0\t1\n")
    with pytest.raises(FormatError, match="expected 3 values, found 2") as info:
        mio.read(p)
    assert info.value.line == 7

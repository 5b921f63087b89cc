"""C3D through ezc3d: the real recordings, the encodings, the edge files, round trips."""

from __future__ import annotations

import gzip
import hashlib
import re
import struct
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import mocapflow.io as mio
from mocapflow.data import Analogs, Event, Events, Markers, Recording
from mocapflow.errors import FormatError, ParameterError
from mocapflow.io import FormatWarning

REPO = Path(__file__).resolve().parents[1]

# file, points (MANIFEST.md), markers (the points not typed as model outputs), frames, rate, analog channels,
# analog rate, NaN % of the marker samples
REAL = [
    ("c3d/c3dorg_sample01/Eb015pi.c3d", 26, 26, 450, 50, 16, 200, 1.9),
    ("c3d/c3dorg_sample01/Eb015pr.c3d", 26, 26, 450, 50, 16, 200, 1.9),
    ("c3d/c3dorg_sample01/Eb015vi.c3d", 26, 26, 450, 50, 16, 200, 1.9),
    ("c3d/c3dorg_sample01/Eb015vr.c3d", 26, 26, 450, 50, 16, 200, 1.9),
    ("c3d/vicon_FunctionalWalk.c3d", 146, 110, 438, 120, 36, 1080, 29.1),
    ("c3d/qualisys_gait.c3d", 55, 55, 340, 200, 69, 2000, None),
    ("c3d/motion_analysis_Gait.c3d", 33, 33, 487, 100, 28, 1000, 60.2),
    ("c3d/vicon_PiG_Motion3_FF.c3d", 97, 61, 293, 100, 34, 1000, 11.4),
    ("c3d/coda_ADemo1_pc_integer.c3d", 24, 24, 512, 200, 16, 400, 0.7),
    ("c3d/coda_ADemo1_pc_float.c3d", 24, 24, 512, 200, 16, 400, 0.7),
]


def md5(p):
    return hashlib.md5(p.read_bytes()).hexdigest()


@pytest.mark.parametrize("rel,n_points,n_markers,frames,rate,n_analog,analog_rate,nan_pct", REAL,
                         ids=[r[0] for r in REAL])
def test_real_files(shared_data, rel, n_points, n_markers, frames, rate, n_analog, analog_rate, nan_pct):
    path = shared_data / rel
    before = md5(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = mio.read(path)
    m, a = rec.markers, rec.analogs
    assert rec.format == "c3d"
    assert (m.n_markers, m.n_frames, m.rate) == (n_markers, frames, rate)
    assert rec.metadata["n_points"] == n_points and len(rec.channels) == n_points - n_markers
    assert rec.metadata["n_markers"] == n_markers and rec.metadata["markers"] == m.labels
    assert (a.n_channels, a.rate) == (n_analog, analog_rate)
    assert a.n_samples == frames * analog_rate // rate
    if nan_pct is not None:
        assert 100 * m.nan_fraction == pytest.approx(nan_pct, abs=0.06)
    # NaN exactly where the residual is negative
    assert np.array_equal(np.isnan(m.positions).any(axis=2), m.residuals < 0)
    assert md5(path) == before
    h = mio.open_header(path)
    assert (h["n_frames"], h["n_points"], h["n_markers"], h["rate"]) == (frames, n_points, n_markers, rate)
    assert h.get("model_outputs") == rec.metadata.get("model_outputs")
    if h.get("up_axis_source") == "file":  # the header tells what the full read tells, without ezc3d
        assert (h["up_axis"], h["y_screen"]) == (rec.metadata["up_axis"], rec.metadata["y_screen"])


def test_intel_and_dec_decode_identically(shared_data):
    d = shared_data / "c3d" / "c3dorg_sample01"
    pi, vi, pr, vr = (mio.read(d / f"Eb015{k}.c3d") for k in ("pi", "vi", "pr", "vr"))
    for x, y in ((pi, vi), (pr, vr)):  # same storage type, different processor: identical
        assert x.markers.labels == y.markers.labels
        np.testing.assert_array_equal(x.markers.positions, y.markers.positions)
        np.testing.assert_array_equal(x.analogs.values, y.analogs.values)
    # integer vs float storage: same values to the integer quantisation (POINT:SCALE ~ 0.08 mm)
    assert np.array_equal(np.isnan(pi.markers.positions), np.isnan(pr.markers.positions))
    np.testing.assert_allclose(pi.markers.positions, pr.markers.positions, atol=1e-3)
    np.testing.assert_allclose(pi.analogs.values, pr.analogs.values, atol=1e-3)
    assert pi.markers.labels[:3] == ["RFT1", "RFT2", "RFT3"] and pi.markers.unit == "mm"
    assert pi.analogs.units[0] == "nt"


@pytest.mark.parametrize("name", ["Eb015si.c3d", "Eb015sr.c3d"])
def test_mips_files_read(shared_data, name):
    """ezc3d 1.7 refuses SGI/MIPS files; they read from a byte-swapped copy (equal to their Intel twins:
    tests/test_io_c3d_peers.py), and the header (parsed without ezc3d) gives the same figures."""
    path = shared_data / "c3d" / "c3dorg_sample01" / name
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = mio.read(path)
    m = rec.markers
    assert (rec.metadata["processor"], m.n_markers, m.n_frames, m.rate) == ("MIPS", 26, 450, 50.0)
    h = mio.open_header(path)
    assert (h["processor"], h["n_markers"], h["n_frames"], h["rate"]) == ("MIPS", 26, 450, 50.0)


def test_analog_offsets_and_scales_applied(shared_data):
    """Eb015pi stores 12-bit integers with OFFSET 2048: scaled values are physical, near zero at rest."""
    a = mio.read(shared_data / "c3d" / "c3dorg_sample01" / "Eb015pi.c3d").analogs
    assert np.abs(np.median(a.values[:20, 0])) < 100  # raw counts would be ~2048
    # (raw - 2048) * SCALE * GEN_SCALE is a multiple of SCALE * GEN_SCALE = -0.86 * 0.5
    q = a.values[:, 0] / (-0.86000001 * 0.5)
    np.testing.assert_allclose(q, np.round(q), atol=1e-4)


def test_events_minutes_plus_seconds_and_first_frame(shared_data):
    rec = mio.read(shared_data / "c3d" / "vicon_FunctionalWalk.c3d")
    ev = rec.events
    assert len(ev) == 11 and ev.times.tolist() == sorted(ev.times.tolist())
    assert ev[0].label == "Foot Strike" and ev[0].context == "Right" and ev[0].icon == 1
    assert ev[0].time == pytest.approx(4.525, abs=1e-6)
    assert rec.metadata["first_frame"] == 479
    m = rec.markers
    assert m.start == pytest.approx(479 / 120)
    assert (ev.times >= m.start).all() and (ev.times <= m.times[-1]).all()  # events inside the trial
    assert any(":" not in x for x in m.labels)


def test_roundtrip_real(shared_data, tmp_path):
    a = mio.read(shared_data / "c3d" / "vicon_FunctionalWalk.c3d")
    out = tmp_path / "fw.c3d"
    mio.write(a, out)
    b = mio.read(out)
    assert b.markers.labels == a.markers.labels and b.markers.unit == "mm"
    assert np.array_equal(np.isnan(a.markers.positions), np.isnan(b.markers.positions))
    np.testing.assert_allclose(b.markers.positions, a.markers.positions, rtol=1e-6, atol=1e-4)
    np.testing.assert_allclose(b.analogs.values, a.analogs.values, rtol=1e-6, atol=1e-5)
    assert b.analogs.labels == a.analogs.labels and b.analogs.units == a.analogs.units
    assert b.events == Events(Event(e.time, e.label, e.context, e.icon) for e in a.events) or \
        np.allclose(b.events.times, a.events.times, atol=1e-5)
    assert b.markers.start == pytest.approx(a.markers.start)


def test_roundtrip_many_labels_prefix_and_nan(tmp_path):
    rng = np.random.default_rng(0)
    labels = [f"Subject:M{i}" for i in range(300)]  # > 255: LABELS2
    pos = rng.uniform(-1000, 1000, (7, 300, 3))
    pos[2, 5] = np.nan
    pos[0, 299] = np.nan
    an = Analogs(["Fz", "EMG"], rng.normal(size=(28, 2)), 400.0, units=["N", "V"])
    rec = Recording(markers=Markers(labels, pos, 100.0, unit="mm"), analogs=an,
                    events=Events([Event(61.25, "Foot Strike", "Left", 1), Event(0.5, "Foot Off", "Right", 2)]))
    out = tmp_path / "many.c3d"
    mio.write(rec, out)
    back = mio.read(out)
    assert back.markers.labels == labels
    assert np.isnan(back.markers.positions[2, 5]).all() and np.isnan(back.markers.positions[0, 299]).all()
    np.testing.assert_allclose(back.markers.positions, pos, rtol=1e-6, atol=1e-3)
    np.testing.assert_allclose(back.analogs.values, an.values, rtol=1e-6, atol=1e-6)
    assert back.analogs.units == ["N", "V"] and back.analogs.rate == 400
    np.testing.assert_allclose(back.events.times, [0.5, 61.25], atol=1e-5)  # past 60 s: minutes + seconds
    assert [e.label for e in back.events] == ["Foot Off", "Foot Strike"]


# edge files: decision per case
EDGE_READS = {
    # file: (markers, frames, rate, warns)
    "optotrak_header_frames_mismatch.c3d": (54, 29, 30, True),   # header claims 1149 frames: warning, 29 read
    "parameterOverflow.c3d": (106, 101, 100, False),               # + 36 model outputs (142 points)
    "qualisys_duplicate_labels.c3d": (48, 1050, 100, False),       # duplicate labels kept as in the file
    "read_NOTworking2.c3d": (23, 670, 25, False),
    "sample08_TESTDPI_extra_blocks.c3d": (26, 450, 50, False),    # header pointers followed
    "sample21_wrong_rates.c3d": (14, 574, 60, False),              # the stated (wrong) rates are all we know
    # ezc3d refuses (or misreads) these; read from a repaired copy as BTK/Mokka reads them (test_io_c3d_peers.py)
    "badParameterOffset.c3d": (41, 111, 250, True),                # POINT:LABELS without its description byte
    "mocap36_optitrack_labels_bug.c3d": (36, 1380, 100, True),     # the same
    "sample13_Dance_phoenix.c3d": (40, 499, 65.0533447265625, True),  # ANALOG:OFFSET stored as floats
    "sample06_MACsample_sgi_odd_groups.c3d": (33, 180, 60, True),  # SGI/MIPS, POINT:SCALE unlike the header's
    "sample20_phasespace_no_parameters.c3d": (40, 701, 30, True),  # points from the header
    "sample28_bts_dynamic_missing_params.c3d": (34, 296, 100, True),  # ezc3d misreads it: the header's frame layout
}
EDGE_ERRORS = {
    "Empty.c3d": "empty",
    "sample18_bad_parameter_section.c3d": "corrupt parameter section",  # refused before ezc3d's 20 s scan
}


@pytest.mark.parametrize("name", sorted(EDGE_READS))
def test_edge_files_that_read(shared_data, name):
    n_markers, frames, rate, warns = EDGE_READS[name]
    path = shared_data / "edge" / "c3d" / name
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec = mio.read(path)
    assert any(issubclass(w.category, FormatWarning) for w in caught) == warns
    m = rec.markers
    assert (m.n_markers, m.n_frames, m.rate) == (n_markers, frames, rate)
    if name == "qualisys_duplicate_labels.c3d":
        assert len(set(m.labels)) == 22 and 100 * m.nan_fraction == pytest.approx(73.8, abs=0.1)


@pytest.mark.parametrize("name", sorted(EDGE_ERRORS))
def test_edge_files_that_raise(shared_data, name):
    path = shared_data / "edge" / "c3d" / name
    with pytest.raises(FormatError, match=EDGE_ERRORS[name]) as info:
        mio.read(path)
    assert info.value.path == str(path) and info.value.offset is not None


def test_wrong_magic_and_truncated(tmp_path, shared_data):
    src = (shared_data / "c3d" / "c3dorg_sample01" / "Eb015pi.c3d").read_bytes()
    bad = tmp_path / "magic.c3d"
    bad.write_bytes(src[:1] + b"\x00" + src[2:])
    with pytest.raises(FormatError, match="content is not C3D") as info:
        mio.read(bad)
    assert info.value.offset == 0
    from mocapflow.io.c3d import read_c3d
    with pytest.raises(FormatError, match="byte 1") as info:
        read_c3d(bad)
    assert info.value.offset == 1
    short = tmp_path / "short.c3d"
    short.write_bytes(src[:300])
    with pytest.raises(FormatError, match="too short"):
        mio.read(short)
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(src[:1024 + 100])
    with pytest.raises(FormatError):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mio.read(cut)


def test_lazy_c3d(shared_data, monkeypatch):
    from mocapflow.io import c3d as c3dmod
    calls = []
    real = c3dmod._open_ezc3d
    monkeypatch.setattr(c3dmod, "_open_ezc3d", lambda *a, **k: calls.append(1) or real(*a, **k))
    rec = mio.open(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    assert rec.metadata["n_frames"] == 293 and rec.metadata["n_points"] == 97 and calls == []
    assert rec.metadata["n_markers"] == 61 and rec.up_axis == "z" and calls == []  # from the parameters
    assert rec.markers.n_markers == 61 and len(rec.channels) == 36 and calls == [1]


def test_more_than_65535_frames_and_non_ascii_path(tmp_path):
    """The header saturates at 65535 frames: the writer records LONG_FRAMES/ACTUAL_END_FIELD and the
    reader decodes every frame (ezc3d alone stops at 65535)."""
    n = 70000
    rng = np.random.default_rng(3)
    pos = rng.uniform(-500, 500, (n, 2, 3))
    pos[66000, 1] = np.nan
    an = Analogs(["Fz"], rng.normal(size=(2 * n, 1)), 2000.0, units=["N"])
    out = tmp_path / "essai é long.c3d"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mio.write(Recording(markers=Markers(["A", "B"], pos, 1000.0, unit="mm"), analogs=an), out)
        back = mio.read(out)
    assert back.markers.n_frames == n and back.analogs.n_samples == 2 * n
    assert np.isnan(back.markers.positions[66000, 1]).all() and not np.isnan(back.markers.positions[66000, 0]).any()
    np.testing.assert_allclose(back.markers.positions, pos, rtol=1e-6, atol=1e-4)
    np.testing.assert_allclose(back.analogs.values, an.values, rtol=1e-6, atol=1e-6)
    cut = tmp_path / "cut.c3d"
    data = out.read_bytes()
    start = (struct.unpack("<H", data[16:18])[0] - 1) * 512  # header word 9
    cut.write_bytes(data[:start + 68000 * 40 + 20])  # frames of 2 points x 4 floats and 2 analog floats
    with pytest.warns(FormatWarning, match=r"declares 70000 frames .* but holds 68000; cut short\?"):
        short = mio.read(cut)
    assert short.markers.n_frames == 68000 and short.analogs.n_samples == 2 * 68000
    np.testing.assert_array_equal(short.markers.positions, back.markers.positions[:68000])


def test_write_bare_markers_and_descriptions(tmp_path):
    m = Markers(["A", "B"], np.zeros((3, 2, 3)), 50.0, unit="mm", descriptions=["left", ""])
    mio.write(m, tmp_path / "m.c3d")
    import ezc3d
    c = ezc3d.c3d(str(tmp_path / "m.c3d"))
    assert c["parameters"]["POINT"]["DESCRIPTIONS"]["value"] == ["left", "B"]
    assert c["parameters"]["POINT"]["RATE"]["value"][0] == 50
    back = mio.read(tmp_path / "m.c3d").markers
    np.testing.assert_array_equal(back.positions, 0.0)  # zeros with a valid residual are not missing
    mio.write(m, tmp_path / "m.csv")
    assert (tmp_path / "m.csv").read_text().splitlines()[0] == "time,A_X,A_Y,A_Z,B_X,B_Y,B_Z"


ROTATION_CASES = [  # ({ROTATION parameter, "header rate" or "file size": value}, None: reads / the error's text)
    ({"USED": 2, "file size": 2560 + 68 * 2 * 10}, None),  # 10 frames of 2 rotations from block 6
    ({"USED": 2, "file size": 2560 + 68 * 2 * 10 - 68}, "declares"),
    ({"RATE": 100.0}, None), ({"RATE": 0.0}, None), ({"RATE": 1e30}, None), ({"USED": 30000}, "declares"),
    ({"USED": 22528, "DATA_START": 6}, "declares"),
    ({"RATE": float("nan")}, "RATE is nan"), ({"RATE": float("inf")}, "RATE is inf"),
    ({"RATE": -100.0}, "RATE is -100"), ({"USED": -1}, "USED is -1"), ({"DATA_START": 0}, "DATA_START is 0"),
    ({"DATA_START": -3}, "DATA_START is -3"), ({"header rate": 0.0}, "needs a positive frame rate"),
    ({"header rate": float("nan")}, "needs a positive frame rate"), ({"RATE": 1e9, "USED": 10}, "declares"),
]


def test_rotation_groups_ezc3d_would_misread_are_refused(tmp_path):
    """ROTATION values that ezc3d 1.7 casts to sizes unchecked (a fuzzer found a NaN RATE to segfault it)
    are a FormatError at the value's byte; sane ones read. Read out of process: a regression crashes."""
    from mocapflow.io.c3d import _raw_header, _scan_parameters

    sys.path.insert(0, str(REPO / "fuzz"))
    import runner

    crash = gzip.decompress((REPO / "tests/corpus/regressions/c3d/atheris-d8ed810fd6ae.c3d.gz").read_bytes())
    probe = tmp_path / "probe.c3d"
    probe.write_bytes(crash)
    (found_crash,) = runner.read_many([("c3d", probe)])
    assert found_crash["outcome"] == "format_error" and "ROTATION:RATE is nan" in found_crash["msg"], found_crash
    at_rate = int(re.search(r"byte (\d+)", found_crash["msg"]).group(1))
    sane = bytearray(crash)
    sane[at_rate:at_rate + 4] = struct.pack("<f", 100.0)
    probe.write_bytes(sane)
    raw = _raw_header(str(probe))
    found, _ = _scan_parameters(str(probe), raw)
    assert raw["parameter_offset"] + found[("ROTATION", "RATE")].at == at_rate
    items = []
    for k, (patches, _) in enumerate(ROTATION_CASES):
        data = bytearray(sane)
        for name, value in patches.items():
            if name == "header rate":
                data[20:24] = struct.pack("<f", value)
            elif name == "file size":
                data.extend(bytes(value - len(data)))
            else:
                ptype, at = found[("ROTATION", name)].type, found[("ROTATION", name)].at
                at += raw["parameter_offset"]
                data[at:at + ptype] = struct.pack({2: "<h", 4: "<f"}[ptype], value)
        path = tmp_path / f"rotation{k}.c3d"
        path.write_bytes(bytes(data))
        items.append(("c3d", path))
    for (patches, want), r in zip(ROTATION_CASES, runner.read_many(items)):
        assert r["outcome"] in runner.GOOD, (patches, r)
        if want is None:
            assert r["outcome"] == "ok", (patches, r)
        else:
            assert r["outcome"] == "format_error" and want in r["msg"], (patches, r)


def test_analog_subframes_the_file_cannot_hold_follow_the_file_size(tmp_path, shared_data):
    """Header word 10 (analog subframes a frame) at 65535 with no analog data: ezc3d 1.7 built 1.8 GB of
    empty subframes for a 630-byte file (a fuzzer finding, refused: tests/corpus/regressions/c3d). In a real
    file the data section's length says which layout is right: the parameters' (16 channels of 4 samples,
    450 frames of 336 bytes), so the file reads as before the damage, with a warning that says why."""
    good = shared_data / "c3d" / "c3dorg_sample01" / "Eb015pi.c3d"
    src = good.read_bytes()
    assert struct.unpack("<H", src[18:20])[0] == 4  # 200 Hz analogs at 50 Hz frames
    bad = tmp_path / "subframes.c3d"
    bad.write_bytes(src[:18] + struct.pack("<H", 65535) + src[20:])
    with pytest.warns(mio.FormatWarning, match=r"0 analog channels of 65535 samples.*16 analog channels of 4 "
                                               r"samples.*450 frames of 336 bytes.*parameters' layout is read"):
        rec = mio.read(bad)
    ref = mio.read(good)
    np.testing.assert_array_equal(rec.markers.positions, ref.markers.positions)
    np.testing.assert_array_equal(rec.analogs.values, ref.analogs.values)
    assert rec.analogs.rate == 200.0


def test_header_data_start_block_0_is_refused(tmp_path, shared_data):
    """ezc3d reads the samples from the header's data start block (word 9), whatever POINT:DATA_START says:
    at 0 it read zeros for every marker of a real file, and, with the header's last frame at 65535, frames
    without end (2.8 GB for a 629-byte file, a fuzzer finding)."""
    src = (shared_data / "c3d" / "c3dorg_sample01" / "Eb015pi.c3d").read_bytes()
    assert struct.unpack("<H", src[16:18])[0] == 11
    bad = tmp_path / "start0.c3d"
    bad.write_bytes(src[:16] + struct.pack("<H", 0) + src[18:])
    with pytest.raises(FormatError, match=r"data start block \(word 9\) is 0") as info:
        mio.read(bad)
    assert info.value.offset == 16


# ------------------------------------------------------------------ the up axis
# file: (POINT:Y_SCREEN, POINT:X_SCREEN, up axis, its source). Without Y_SCREEN the axis is detected from
# the markers: CODA and Optotrak (NDI's frame has X up) and BTS (Y up) files say nothing.
UP = {
    "c3d/c3dorg_sample01/Eb015pi.c3d": ("+Z", "+Y", "z", "file"),
    "c3d/c3dorg_sample01/Eb015pr.c3d": ("+Z", "+Y", "z", "file"),
    "c3d/c3dorg_sample01/Eb015vi.c3d": ("+Z", "+Y", "z", "file"),
    "c3d/c3dorg_sample01/Eb015vr.c3d": ("+Z", "+Y", "z", "file"),
    "c3d/coda_ADemo1_pc_integer.c3d": (None, None, "z", "data"),
    "c3d/coda_ADemo1_pc_float.c3d": (None, None, "z", "data"),
    "c3d/motion_analysis_Gait.c3d": ("+Z", "+Y", "z", "file"),
    "c3d/qualisys_gait.c3d": ("-Z", "-X", "z", "file"),
    "c3d/vicon_FunctionalWalk.c3d": ("+Z", "+X", "z", "file"),
    "c3d/vicon_PiG_Motion3_FF.c3d": ("+Z", "+X", "z", "file"),
    "edge/c3d/optotrak_header_frames_mismatch.c3d": (None, None, "x", "data"),
    "edge/c3d/parameterOverflow.c3d": ("+Z", "+X", "z", "file"),
    "edge/c3d/qualisys_duplicate_labels.c3d": ("+Z", "+X", "z", "file"),
    "edge/c3d/read_NOTworking2.c3d": ("+Z", "+X", "z", "file"),
    "edge/c3d/sample08_TESTDPI_extra_blocks.c3d": ("+Z", "+Y", "z", "file"),
    "edge/c3d/sample21_wrong_rates.c3d": ("+Z", "+Y", "z", "file"),
    "edge/c3d/sample28_bts_dynamic_missing_params.c3d": (None, None, "y", "data"),
}


def _quiet_read(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FormatWarning)  # the Optotrak header lies about its frames
        return mio.read(path)


@pytest.mark.parametrize("rel", sorted(UP))
def test_up_axis_of_real_files(shared_data, rel):
    y_screen, x_screen, up, source = UP[rel]
    rec = _quiet_read(shared_data / rel)
    md = rec.metadata
    assert (md.get("y_screen"), md.get("x_screen"), md["up_axis"], md["up_axis_source"]) == UP[rel]
    assert rec.markers.up_axis == up and rec.up_axis == up
    h = mio.open_header(shared_data / rel)
    if source == "file":
        assert (h["up_axis"], h["up_axis_source"], h["y_screen"], h["x_screen"]) == (up, "file", y_screen, x_screen)
    else:  # the header cannot tell: a lazy recording loads to answer
        assert "up_axis" not in h and "y_screen" not in h
        lazy = mio.open(shared_data / rel)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FormatWarning)
            assert lazy.up_axis == up and lazy.loaded


def test_header_of_mips_files_names_the_up_axis(shared_data):
    """The (big-endian) parameters of SGI/MIPS files say Z up, read without ezc3d."""
    h = mio.open_header(shared_data / "c3d" / "c3dorg_sample01" / "Eb015si.c3d")
    assert (h["up_axis"], h["up_axis_source"], h["y_screen"], h["x_screen"]) == ("z", "file", "+Z", "+Y")


@pytest.mark.parametrize("rel", sorted(r for r, v in UP.items() if v[0]))
def test_detection_agrees_with_y_screen(shared_data, rel):
    from mocapflow.data.axes import detect_up_axis

    markers = _quiet_read(shared_data / rel).markers
    if not np.nanmax(np.abs(markers.positions)) > 0:  # parameterOverflow.c3d holds no point data
        with pytest.raises(ParameterError, match="cannot detect"):
            detect_up_axis(markers.positions, markers.labels)
        return
    # the Plug-in Gait trial's unlabelled static points *1 and *2 (a walkway's) do not count
    assert detect_up_axis(markers.positions, markers.labels) == UP[rel][2]


def test_y_up_corpus_files_with_and_without_y_screen():
    said = mio.read(REPO / "tests/corpus/c3d/yup_screen_model_outputs.c3d")
    assert (said.up_axis, said.metadata["up_axis_source"], said.metadata["y_screen"]) == ("y", "file", "+Y")
    assert said.markers.up_axis == "y"
    silent = mio.read(REPO / "tests/corpus/c3d/yup_no_screen.c3d")
    assert (silent.up_axis, silent.metadata["up_axis_source"]) == ("y", "data")
    assert "y_screen" not in silent.metadata and "up_axis" not in mio.open_header(silent.path)


def _with_parameters(tmp_path, name, src, **params):
    """A copy of the C3D ``src`` with POINT parameters added or replaced (through ezc3d)."""
    import ezc3d

    c = ezc3d.c3d(str(src))
    for key, value in params.items():
        c.add_parameter("POINT", key, value)
    out = tmp_path / name
    c.write(str(out))
    return out


@pytest.mark.parametrize("y,x", [(["up"], ["+X"]), (["+Z"], ["-Z"]), (["+Q"], None)])
def test_y_screen_that_names_no_axis_warns_and_detects(tmp_path, y, x):
    params = {"Y_SCREEN": y} | ({"X_SCREEN": x} if x else {})
    path = _with_parameters(tmp_path, "screen.c3d", REPO / "tests/corpus/c3d/yup_no_screen.c3d", **params)
    with pytest.warns(FormatWarning, match="Y_SCREEN"):
        rec = mio.read(path)
    assert (rec.up_axis, rec.metadata["up_axis_source"], rec.metadata["y_screen"]) == ("y", "data", y[0])
    assert "up_axis" not in mio.open_header(path)


def test_file_without_points_is_z_up_by_convention(tmp_path):
    out = tmp_path / "analogs.c3d"
    mio.write(Recording(analogs=Analogs(["Fz"], np.zeros((10, 1)), 100.0, units=["N"])), out)
    rec = mio.read(out)
    assert rec.markers is None and (rec.up_axis, rec.metadata["up_axis_source"]) == ("z", "convention")
    h = mio.open_header(out)
    assert (h["up_axis"], h["up_axis_source"]) == ("z", "convention")


def test_header_survives_damaged_parameters_without_ezc3d(shared_data, tmp_path, monkeypatch):
    """read_c3d_header walks the parameters in Python only: on a damaged file it gives the header's figures
    or a FormatError, never another error, and leaves out what it cannot tell."""
    import random

    from mocapflow.io import c3d as c3dmod

    sys.path.insert(0, str(REPO / "fuzz"))
    import mutations

    monkeypatch.setattr(c3dmod, "_open_ezc3d", lambda *a: pytest.fail("the header called ezc3d"))
    h = c3dmod.read_c3d_header(shared_data / "edge" / "c3d" / "sample18_bad_parameter_section.c3d")
    assert h["n_points"] == 45 and "up_axis" not in h  # the parameter walk refuses the section
    rng = random.Random(13)
    src = (shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d").read_bytes()[:16384]
    told = 0
    for k in range(300):
        data = [mutations.c3d_param_bytes, mutations.c3d_param_entry, mutations.c3d_header_word][k % 3](src, rng)
        path = tmp_path / f"{k}.c3d"
        path.write_bytes(data)
        try:
            h = c3dmod.read_c3d_header(path)
        except FormatError as exc:
            assert exc.offset is not None
            continue
        assert 0 <= h["n_markers"] <= h["n_points"]
        told += h.get("up_axis_source") == "file"
    assert told > 100


# ------------------------------------------------------------------ model outputs
PIG_GROUPS = {"angles": 12, "forces": 10, "moments": 8, "powers": 6}
PIG_UNITS = {"angles": "deg", "forces": "N", "moments": "Nmm", "powers": "W"}


@pytest.mark.parametrize("rel,n_markers", [("c3d/vicon_PiG_Motion3_FF.c3d", 61), ("c3d/vicon_FunctionalWalk.c3d", 110),
                                           ("edge/c3d/parameterOverflow.c3d", 106)])
def test_model_outputs_are_channels_not_markers(shared_data, rel, n_markers):
    import ezc3d

    from mocapflow.data.channel import VectorChannel

    path = shared_data / rel
    rec = mio.read(path)
    groups = rec.metadata["model_outputs"]
    assert {k: len(v) for k, v in groups.items()} == PIG_GROUPS  # SCALAR_UNITS without SCALARS: no kind
    outputs = [name for names in groups.values() for name in names]
    assert set(rec.channels) == set(outputs) and len(outputs) == 36
    assert rec.markers.n_markers == n_markers and not set(outputs) & set(rec.markers.labels)
    for kind, names in groups.items():
        for name in names:
            ch = rec.channels[name]
            assert isinstance(ch, VectorChannel) and ch.name == name and ch.unit == PIG_UNITS[kind]
            assert (ch.rate, ch.start, ch.values.shape) == (rec.markers.rate, rec.markers.start,
                                                            (rec.markers.n_frames, 3))
    # the values are the points as stored, not converted; NaN where the residual is negative
    c = ezc3d.c3d(str(path))
    labels = [x.strip() for x in c["parameters"]["POINT"]["LABELS"]["value"]]
    pts, res = c["data"]["points"], c["data"]["meta_points"]["residuals"][0]
    for name in outputs:
        i = labels.index(name)
        ok = res[i] >= 0
        np.testing.assert_array_equal(rec.channels[name].values[ok], pts[:3, i, ok].T)
        assert np.isnan(rec.channels[name].values[~ok]).all()
    if "PiG" in rel:
        assert groups["angles"][:2] == ["LHipAnglesV", "LKneeAnglesV"]
        assert rec.markers.labels[:4] == ["LASI", "RASI", "LPSI", "RPSI"] and "PELO" in rec.markers.labels
        knee = rec.channels["LKneeAnglesV"].values[:, 0]
        assert -10 < np.nanmin(knee) and np.nanmax(knee) < 80  # flexion in degrees
        assert np.isnan(rec.channels["RGroundReactionForce"].values).any(axis=1).sum() == 225
    if "FunctionalWalk" in rel:
        assert {"LeftHipCenter", "RightHipCenterScore"} <= set(rec.markers.labels)  # virtual points stay markers


def test_model_output_groups_of_the_corpus_file():
    """A label a group lists that is no point is ignored; POINT:REACTIONS (BTK's Reaction type) is read."""
    path = REPO / "tests/corpus/c3d/yup_screen_model_outputs.c3d"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = mio.read(path)
    assert rec.metadata["model_outputs"] == {"angles": ["LKneeAngles"], "moments": ["LKneeMoment"],
                                             "reactions": ["LGroundReaction"]}
    assert rec.markers.labels == ["HEAD", "LASI", "RASI", "LANK", "RANK"]
    assert {k: c.unit for k, c in rec.channels.items()} == {"LKneeAngles": "deg", "LKneeMoment": "Nmm",
                                                             "LGroundReaction": "N"}
    knee = rec.channels["LKneeAngles"].values
    assert np.isnan(knee[3]).all() and not np.isnan(np.delete(knee, 3, axis=0)).any()
    np.testing.assert_allclose(knee[:, 2], np.where(np.arange(20) == 3, np.nan, 2.5))
    h = mio.open_header(path)
    assert (h["n_points"], h["n_markers"], h["model_outputs"]) == (8, 5, rec.metadata["model_outputs"])


def test_duplicate_labels_and_type_groups(tmp_path):
    """Of duplicate labels the first is the output (as BTK's FindPoint); POINT:TYPE_GROUPS adds the groups
    it declares, but never a standard parameter such as LABELS."""
    src = REPO / "tests/corpus/c3d/yup_screen_model_outputs.c3d"
    labels = ["HEAD", "LASI", "LASI", "LANK", "RANK", "LKneeAngles", "PELO", "LGroundReaction"]
    path = _with_parameters(tmp_path, "dup.c3d", src, LABELS=labels, ANGLES=["LASI"],
                            TYPE_GROUPS=["ANGLES", "ANGLE", "BONES", "BONE", "LABELS", "LABEL"],
                            BONES=["PELO"], BONE_UNITS=["mm"])
    rec = mio.read(path)
    assert rec.metadata["model_outputs"] == {"angles": ["LASI"], "reactions": ["LGroundReaction"],
                                             "bones": ["PELO"]}
    assert rec.markers.labels == ["HEAD", "LASI", "LANK", "RANK", "LKneeAngles"]  # the second LASI
    np.testing.assert_allclose(rec.channels["LASI"].values[0], [60.0, 950.0, -120.0], atol=1e-3)
    assert rec.channels["PELO"].unit == "mm"
    assert mio.open_header(path)["model_outputs"] == rec.metadata["model_outputs"]


# ------------------------------------------------------------------ writing them back
def test_roundtrip_plug_in_gait(shared_data, tmp_path):
    a = mio.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    out = tmp_path / "pig.c3d"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mio.write(a, out)
        b = mio.read(out)
    assert b.markers.labels == a.markers.labels and b.markers.n_markers == 61
    np.testing.assert_array_equal(np.isnan(b.markers.positions), np.isnan(a.markers.positions))
    np.testing.assert_allclose(b.markers.positions, a.markers.positions, rtol=1e-6, atol=1e-4)
    assert b.metadata["model_outputs"] == a.metadata["model_outputs"] and list(b.channels) == list(a.channels)
    for name, ch in a.channels.items():
        back = b.channels[name]
        assert back.unit == ch.unit and (back.rate, back.start) == (ch.rate, ch.start)
        np.testing.assert_array_equal(np.isnan(back.values), np.isnan(ch.values))
        np.testing.assert_allclose(back.values, ch.values.astype(np.float32), rtol=1e-7, atol=1e-6)
    assert (b.up_axis, b.metadata["up_axis_source"], b.metadata["y_screen"], b.metadata["x_screen"]) == \
        ("z", "file", "+Z", "+X")
    assert b.metadata["n_points"] == 97
    import ezc3d
    point = ezc3d.c3d(str(out))["parameters"]["POINT"]
    assert point["TYPE_GROUPS"]["value"] == ["ANGLES", "ANGLE", "FORCES", "FORCE", "MOMENTS", "MOMENT",
                                             "POWERS", "POWER"]
    assert [point[f"{k}_UNITS"]["value"] for k in ("ANGLE", "FORCE", "MOMENT", "POWER")] == \
        [["deg"], ["N"], ["Nmm"], ["W"]]


def test_write_y_screen_from_the_up_axis(shared_data, tmp_path):
    pos = np.array([[[0.0, 0.0, 0.0], [100.0, 1700.0, 50.0]]] * 3)
    for up, screens in (("y", ("+Y", "+X")), ("x", ("+X", "+Y")), ("z", ("+Z", "+X"))):
        out = tmp_path / f"{up}.c3d"
        mio.write(Markers(["A", "B"], pos, 100.0, unit="mm", up_axis=up), out)
        back = mio.read(out)
        assert (back.up_axis, back.metadata["up_axis_source"]) == (up, "file")
        assert (back.metadata["y_screen"], back.metadata["x_screen"]) == screens
    out = tmp_path / "unknown.c3d"
    mio.write(Markers(["A", "B"], pos, 100.0), out)
    assert "y_screen" not in mio.read(out).metadata  # nothing to say: not written
    # a file's own values are kept while they name the axis (Qualisys: -Z, -X); the markers' axis wins
    q = mio.read(shared_data / "c3d" / "qualisys_gait.c3d")
    mio.write(q, tmp_path / "q.c3d")
    assert (mio.read(tmp_path / "q.c3d").metadata["y_screen"], mio.read(tmp_path / "q.c3d").metadata["x_screen"]) == \
        ("-Z", "-X")
    mio.write(Recording(markers=q.markers.reoriented("y"), metadata=q.metadata), tmp_path / "qy.c3d")
    back = mio.read(tmp_path / "qy.c3d")
    assert (back.up_axis, back.metadata["y_screen"], back.metadata["x_screen"]) == ("y", "+Y", "-X")


def test_write_vector_channels_on_the_point_time_axis(tmp_path):
    """Channels not named in metadata["model_outputs"]: 3-vector channels on the markers' time axis are
    written in the kind their unit says, others are not written."""
    from mocapflow.data.channel import Channel, VectorChannel

    rng = np.random.default_rng(5)
    m = Markers(["A"], rng.normal(size=(6, 1, 3)), 50.0, start=0.2, unit="mm", up_axis="z")
    knee = rng.normal(size=(6, 3))
    knee[2] = np.nan
    chans = {"Knee": VectorChannel(knee, rate=50.0, start=0.2, unit="deg"),
             "Hip": VectorChannel(rng.normal(size=(6, 3)), rate=50.0, start=0.2, unit="Nmm"),
             "COM": VectorChannel(rng.normal(size=(6, 3)), rate=50.0, start=0.2, unit="mm"),
             "slow": VectorChannel(rng.normal(size=(3, 3)), rate=25.0, start=0.2, unit="deg"),
             "flat": Channel(rng.normal(size=6), rate=50.0, start=0.2, unit="V")}
    out = tmp_path / "chans.c3d"
    mio.write(Recording(markers=m, channels=chans), out)
    back = mio.read(out)
    assert back.metadata["model_outputs"] == {"angles": ["Knee"], "moments": ["Hip"], "scalars": ["COM"]}
    assert back.markers.labels == ["A"] and set(back.channels) == {"Knee", "Hip", "COM"}
    np.testing.assert_allclose(back.channels["Knee"].values, knee, rtol=1e-6)
    assert back.channels["COM"].unit == "mm" and back.channels["Knee"].start == pytest.approx(0.2)


def test_write_refuses_outputs_it_cannot_write(tmp_path):
    from mocapflow.data.channel import VectorChannel

    m = Markers(["A"], np.zeros((4, 1, 3)), 100.0)
    v = VectorChannel(np.zeros((4, 3)), rate=100.0, unit="deg")
    cases = [({"K": VectorChannel(np.zeros((5, 3)), rate=100.0)}, {"angles": ["K"]}, "time axis"),
             ({"K": v, "L": VectorChannel(np.zeros((4, 3)), rate=100.0, unit="rad")}, {"angles": ["K", "L"]},
              "one unit"),
             ({"A": v}, {}, "label of a marker"),
             ({"K": v}, {"labels": ["K"]}, "cannot name a POINT parameter"),
             ({"K": v}, {"x screen": ["K"]}, "cannot name a POINT parameter")]
    for channels, listed, match in cases:
        with pytest.raises(ParameterError, match=match):
            mio.write(Recording(markers=m, channels=channels, metadata={"model_outputs": listed}),
                      tmp_path / "bad.c3d")
    assert not (tmp_path / "bad.c3d").exists()


def test_write_more_than_255_outputs_continues_the_group(tmp_path):
    from mocapflow.data.channel import VectorChannel

    m = Markers(["A"], np.zeros((3, 1, 3)), 100.0)
    chans = {f"Angle{i}": VectorChannel(np.full((3, 3), float(i)), rate=100.0, unit="deg") for i in range(300)}
    out = tmp_path / "many.c3d"
    mio.write(Recording(markers=m, channels=chans), out)
    back = mio.read(out)
    assert back.metadata["model_outputs"] == {"angles": list(chans)} and back.markers.labels == ["A"]
    np.testing.assert_array_equal(back.channels["Angle299"].values, 299.0)


# ------------------------------------------------------------------ header events, cut files (issue 29)

@pytest.mark.parametrize("name", ["Eb015pi", "Eb015pr", "Eb015vi", "Eb015vr", "Eb015si", "Eb015sr"])
def test_header_events_are_read_when_the_event_group_has_none(shared_data, name):
    """The six encodings of c3d.org sample01 keep three events in the header's event block only (no EVENT group);
    BTK and ezc3d read them: RIC at 2.72 s, RHS at 5.40 s, RTO at 7.32 s, all displayed."""
    rec = mio.read(shared_data / "c3d" / "c3dorg_sample01" / f"{name}.c3d")
    assert [(e.label, round(e.time, 6), e.context) for e in rec.events] == \
        [("RIC", 2.72, ""), ("RHS", 5.4, ""), ("RTO", 7.32, "")]
    assert [e["displayed"] for e in rec.metadata["header_events"]] == [True] * 3
    assert rec.metadata["n_events"] == 3


def test_header_events_defer_to_the_event_group(shared_data):
    """Vicon writes its events in both places: the EVENT group's (with their contexts) are the ones read."""
    rec = mio.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    assert len(rec.events) == 12 and "header_events" not in rec.metadata
    assert {e.context for e in rec.events} == {"Left", "Right"}


def test_a_header_event_without_a_finite_time_is_dropped_with_a_warning(shared_data, tmp_path):
    src = bytearray((shared_data / "c3d" / "c3dorg_sample01" / "Eb015pr.c3d").read_bytes())
    src[308:312] = struct.pack("<f", float("nan"))  # the second event's time
    bad = tmp_path / "event_nan.c3d"
    bad.write_bytes(bytes(src))
    with pytest.warns(FormatWarning, match=r"header event 2 \('RHS'\) has no finite time; dropped"):
        rec = mio.read(bad)
    assert [e.label for e in rec.events] == ["RIC", "RTO"]


def _cut(src: Path, dst: Path, frames: int, first_frame: int | None = None) -> Path:
    """``src`` (an Intel file) cut after ``frames`` whole frames of the header's layout, plus half a frame."""
    data = bytearray(src.read_bytes())
    points, analog, first, last, start = (struct.unpack("<H", data[2 * w - 2:2 * w])[0] for w in (2, 3, 4, 5, 9))
    size = (4 * points + analog) * (4 if struct.unpack("<f", data[12:16])[0] < 0 else 2)
    if first_frame is not None:
        data[6:8] = struct.pack("<H", first_frame)
    dst.write_bytes(bytes(data[:(start - 1) * 512 + frames * size + size // 2]))
    return dst


@pytest.mark.parametrize("first_frame", [None, 0], ids=["as stored", "header first frame 0"])
def test_a_cut_file_warns_with_the_frames_declared_and_present(shared_data, tmp_path, first_frame):
    """A Qualisys walk cut to 136 of its 340 frames (as a BTS walk cut to 136 of 675 read "done" in the
    workbench): a FormatWarning names the file and both counts, also when the header says first frame 0 (the
    check was skipped), and the frames present are read as in the whole file."""
    src = shared_data / "c3d" / "qualisys_gait.c3d"
    cut = _cut(src, tmp_path / "cut.c3d", 136, first_frame)
    with pytest.warns(FormatWarning, match=rf"{re.escape(str(cut))}: the file declares 340 frames .* but holds "
                                           r"136; cut short\?") as caught:
        rec = mio.read(cut)
    assert all(issubclass(w.category, FormatWarning) for w in caught)
    assert rec.markers.n_frames == 136 and rec.analogs.n_samples == 1360
    whole = mio.read(src)
    np.testing.assert_array_equal(rec.markers.positions, whole.markers.positions[:136])
    np.testing.assert_array_equal(rec.analogs.values, whole.analogs.values[:1360])


def test_a_cut_file_without_points_warns_too(tmp_path):
    """An analog-only file (Kistler force plates, tests/corpus/c3d_public) cut to 1000 of its 3969 frames."""
    src = REPO / "tests" / "corpus" / "c3d_public" / "ezc3d_Kistler.c3d"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FormatWarning)
        whole = mio.read(src)
    cut = _cut(src, tmp_path / "kistler_cut.c3d", 1000)
    with pytest.warns(FormatWarning) as caught:  # (and the header's layout, which the file is cut short of)
        rec = mio.read(cut)
    assert any(re.search(r"declares 3969 frames .* but holds 1000", str(w.message)) for w in caught)
    assert rec.markers is None and rec.analogs.n_samples == 10000
    np.testing.assert_array_equal(rec.analogs.values, whole.analogs.values[:10000])

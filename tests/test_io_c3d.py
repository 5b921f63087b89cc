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
from mocapflow.errors import FormatError
from mocapflow.io import FormatWarning

REPO = Path(__file__).resolve().parents[1]

# file, markers, frames, rate, analog channels, analog rate, NaN %   (MANIFEST.md)
REAL = [
    ("c3d/c3dorg_sample01/Eb015pi.c3d", 26, 450, 50, 16, 200, 1.9),
    ("c3d/c3dorg_sample01/Eb015pr.c3d", 26, 450, 50, 16, 200, 1.9),
    ("c3d/c3dorg_sample01/Eb015vi.c3d", 26, 450, 50, 16, 200, 1.9),
    ("c3d/c3dorg_sample01/Eb015vr.c3d", 26, 450, 50, 16, 200, 1.9),
    ("c3d/vicon_FunctionalWalk.c3d", 146, 438, 120, 36, 1080, 26.1),
    ("c3d/qualisys_gait.c3d", 55, 340, 200, 69, 2000, None),
    ("c3d/motion_analysis_Gait.c3d", 33, 487, 100, 28, 1000, 60.2),
    ("c3d/vicon_PiG_Motion3_FF.c3d", 97, 293, 100, 34, 1000, 15.6),
    ("c3d/coda_ADemo1_pc_integer.c3d", 24, 512, 200, 16, 400, 0.7),
    ("c3d/coda_ADemo1_pc_float.c3d", 24, 512, 200, 16, 400, 0.7),
]


def md5(p):
    return hashlib.md5(p.read_bytes()).hexdigest()


@pytest.mark.parametrize("rel,n_markers,frames,rate,n_analog,analog_rate,nan_pct", REAL, ids=[r[0] for r in REAL])
def test_real_files(shared_data, rel, n_markers, frames, rate, n_analog, analog_rate, nan_pct):
    path = shared_data / rel
    before = md5(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = mio.read(path)
    m, a = rec.markers, rec.analogs
    assert rec.format == "c3d"
    assert (m.n_markers, m.n_frames, m.rate) == (n_markers, frames, rate)
    assert (a.n_channels, a.rate) == (n_analog, analog_rate)
    assert a.n_samples == frames * analog_rate // rate
    if nan_pct is not None:
        assert 100 * m.nan_fraction == pytest.approx(nan_pct, abs=0.06)
    # NaN exactly where the residual is negative
    assert np.array_equal(np.isnan(m.positions).any(axis=2), m.residuals < 0)
    assert md5(path) == before
    h = mio.open_header(path)
    assert (h["n_frames"], h["n_markers"], h["rate"]) == (frames, n_markers, rate)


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
def test_mips_files_raise_clear_format_error(shared_data, name):
    with pytest.raises(FormatError, match="SGI/MIPS") as info:
        mio.read(shared_data / "c3d" / "c3dorg_sample01" / name)
    assert info.value.offset == 515 and name in info.value.path
    # the header (parsed without ezc3d) still gives the MANIFEST's figures
    h = mio.open_header(shared_data / "c3d" / "c3dorg_sample01" / name)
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
    "parameterOverflow.c3d": (142, 101, 100, False),
    "qualisys_duplicate_labels.c3d": (48, 1050, 100, False),       # duplicate labels kept as in the file
    "read_NOTworking2.c3d": (23, 670, 25, False),
    "sample08_TESTDPI_extra_blocks.c3d": (26, 450, 50, False),    # header pointers followed
    "sample21_wrong_rates.c3d": (14, 574, 60, False),              # the stated (wrong) rates are all we know
    "sample28_bts_dynamic_missing_params.c3d": (34, 296, 100, False),
}
EDGE_ERRORS = {
    "Empty.c3d": "empty",
    "badParameterOffset.c3d": "LABELS.*overruns the next entry",  # found before ezc3d is called
    "mocap36_optitrack_labels_bug.c3d": "LABELS.*overruns the next entry",  # the missing description byte
    "sample18_bad_parameter_section.c3d": "corrupt parameter section",  # refused before ezc3d's 20 s scan
    "sample13_Dance_phoenix.c3d": "OFFSET",
    "sample06_MACsample_sgi_odd_groups.c3d": "SGI/MIPS",
    "sample20_phasespace_no_parameters.c3d": "no POINT parameters",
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
    assert rec.metadata["n_frames"] == 293 and rec.metadata["n_markers"] == 97 and calls == []
    assert rec.markers.n_markers == 97 and calls == [1]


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
    found = _scan_parameters(str(probe), raw)
    assert raw["parameter_offset"] + found[("ROTATION", "RATE")][2] == at_rate
    items = []
    for k, (patches, _) in enumerate(ROTATION_CASES):
        data = bytearray(sane)
        for name, value in patches.items():
            if name == "header rate":
                data[20:24] = struct.pack("<f", value)
            elif name == "file size":
                data.extend(bytes(value - len(data)))
            else:
                ptype, _, at = found[("ROTATION", name)]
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


def test_analog_subframes_the_file_cannot_hold_are_refused(tmp_path, shared_data):
    """Header word 10 (analog subframes a frame) at 65535 with no analog data: ezc3d 1.7 built 1.8 GB of
    empty subframes for a 630-byte file (a fuzzer finding). Refused before ezc3d (the real value reads:
    test_real_files)."""
    src = (shared_data / "c3d" / "c3dorg_sample01" / "Eb015pi.c3d").read_bytes()
    assert struct.unpack("<H", src[18:20])[0] == 4  # 200 Hz analogs at 50 Hz frames
    bad = tmp_path / "subframes.c3d"
    bad.write_bytes(src[:18] + struct.pack("<H", 65535) + src[20:])
    with pytest.raises(FormatError, match="65535 analog samples a frame") as info:
        mio.read(bad)
    assert info.value.offset is not None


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

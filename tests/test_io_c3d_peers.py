"""C3D files that ezc3d 1.7 refuses, misreads or hangs on, and that a peer reader (BTK/Mokka, py-c3d) reads.

mocapflow reads them from the copy :mod:`mocapflow.io.c3d_transcode` makes. The
figures are those of BTK's own tests (BTKCore ``Testing/C++/C3DFileReaderTest.h``)
where it has them, else of py-c3d (``c3d`` 0.6.0, ``c3d.Reader``, run by hand) and of
BTK's reader as its code reads (``Code/IO/btkC3DFileIO.cpp``). Small files are derived
in ``tmp_path`` from the bundled ``c3dorg_Eb015pi.c3d`` (Intel) and the shared DEC twins.
Native code that may hang or crash runs out of process (``fuzz/runner.py``).
"""

from __future__ import annotations

import gzip
import random
import re
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import mocapflow.io as mio
from mocapflow.errors import FormatError
from mocapflow.io._common import FormatWarning
from mocapflow.io.c3d import read_c3d, read_c3d_header
from mocapflow.io.c3d_parameters import Parameter, decode_numbers, encode_numbers, find, read_section, write_section
from mocapflow.io.c3d_transcode import plan, transcode, transcoded

REPO = Path(__file__).resolve().parents[1]
SAMPLE01 = ("c3d", "c3dorg_sample01")

# file under shared/data/edge/c3d: peer readers, (points, frames, point rate, analog channels, analog rate,
# first labels), what the warning must say
PEER_READS = {
    "sample06_MACsample_sgi_odd_groups.c3d": (
        "BTK/Mokka", (33, 180, 60.0, 16, 1020.0, ["RSHO", "RHIP", "RTHI"]),
        r"ANALOG:OFFSET is missing for 16 channels.*POINT:SCALE 0\.0215.* differs from the header's 0\.0551"),
    "sample20_phasespace_no_parameters.c3d": (
        "BTK/Mokka, py-c3d", (40, 701, 30.0, 0, None, ["point1", "point2", "point3"]),
        r"header announces 40 points but POINT:USED is missing"),
    "sample13_Dance_phoenix.c3d": (
        "BTK/Mokka, py-c3d", (40, 499, 65.0533447265625, 8, 65.0533447265625, ["Channel101", "Channel102"]),
        r"ANALOG:OFFSET is stored as floats.*POINT:FRAMES 500 differs from the header's 499"),
    "badParameterOffset.c3d": (
        "BTK/Mokka", (41, 111, 250.0, 0, None, ["Point    1", "Point    2"]),
        r"POINT:LABELS has no description-length byte.*ANALOG:UNITS .*overruns the next entry"),
    "mocap36_optitrack_labels_bug.c3d": (
        "BTK/Mokka", (36, 1380, 100.0, 0, None, ["Skeleton_Hip2", "Skeleton_Hip1"]),
        r"POINT:LABELS has no description-length byte"),
    "sample28_bts_dynamic_missing_params.c3d": (  # ezc3d reads it, but every frame shifted
        "BTK/Mokka, py-c3d", (34, 296, 100.0, 6, 100.0, ["r should", "r asis", "r thigh"]),
        r"6 analog channels of 1 sample.*6 analog channels of 0 samples.*every frame shifted: ANALOG:RATE 100"),
}


def _via_copy(src: Path, tmp_path: Path):
    """(recording read from the transcoded copy, repairs, FormatWarnings of the read)."""
    copy = tmp_path / src.name
    repairs = transcode(src, copy)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec = read_c3d(copy)
    return rec, repairs, [w for w in caught if issubclass(w.category, FormatWarning)]


def _assert_same_recording(a, b):
    assert a.markers.labels == b.markers.labels
    np.testing.assert_array_equal(a.markers.positions, b.markers.positions)
    np.testing.assert_array_equal(a.markers.residuals, b.markers.residuals)
    assert (a.markers.rate, a.markers.start, a.markers.unit, a.markers.up_axis) == \
        (b.markers.rate, b.markers.start, b.markers.unit, b.markers.up_axis)
    assert (a.analogs.labels, a.analogs.units, a.analogs.rate) == (b.analogs.labels, b.analogs.units, b.analogs.rate)
    np.testing.assert_array_equal(a.analogs.values, b.analogs.values)
    assert [(e.time, e.label) for e in a.events] == [(e.time, e.label) for e in b.events]
    skip = {"path", "processor"}
    assert {k: v for k, v in a.metadata.items() if k not in skip} == \
        {k: v for k, v in b.metadata.items() if k not in skip}


BUNDLED = REPO / "src" / "mocapflow" / "samples" / "c3d" / "c3dorg_Eb015pi.c3d"  # Intel integer, 26 points, 16 channels


def _derive(src: Path, dst: Path, edit=None, words=None, floats=None) -> Path:
    """Write ``src`` to ``dst`` with its parameter section changed by ``edit(section)``, header words
    (``{1-based word: value}``) and header floats (``{byte: value}``) set; the data as stored."""
    data = src.read_bytes()
    base = (data[0] - 1) * 512
    processor = {84: "Intel", 85: "DEC"}[data[base + 3]]
    start = (int(decode_numbers(data[16:18], 2, processor)[0]) - 1) * 512
    section = read_section(data[base:start], processor, str(src), base, False)
    if edit is not None:
        edit(section)
    body = write_section(section.entries, processor)
    assert base + len(body) <= start
    head = bytearray(data[:512])
    for word, value in (words or {}).items():
        head[2 * word - 2:2 * word] = encode_numbers([value], 2, processor)
    for at, value in (floats or {}).items():
        head[at:at + 4] = encode_numbers([value], 4, processor)
    dst.write_bytes(bytes(head) + data[512:base] + body + b"\x00" * (start - base - len(body)) + data[start:])
    return dst


def _set(section, group: str, name: str, values, type_: int | None = None) -> None:
    """Give ``group:name`` the numbers ``values`` (of its own type unless ``type_``), one dimension."""
    p = find(section, group, name)
    p.type = type_ or p.type
    p.values = np.asarray(values, dtype={1: np.int8, 2: np.int16, 4: np.float32}[p.type])
    p.dims = (p.values.size,) if p.values.size != 1 else ()


def _drop(section, group: str, name: str) -> None:
    section.entries.remove(find(section, group, name))


def _add_empty(section, type_: int, dims: tuple) -> None:
    """Append POINT:ODD, a parameter of ``type_`` without values, of dimensions ``dims``."""
    values = b"" if type_ == -1 else np.zeros(0, dtype={1: np.int8, 2: np.int16, 4: np.float32}[type_])
    section.entries.append(Parameter(find(section, "POINT", "USED").group_id, "ODD", type_, dims, values))


# ------------------------------------------------------------------ SGI/MIPS


@pytest.mark.parametrize("mips,intel", [("Eb015si", "Eb015pi"), ("Eb015sr", "Eb015pr")])
def test_mips_trial_decodes_as_its_intel_twin(shared_data, tmp_path, mips, intel):
    """c3d.org sample01: the same trial stored big-endian and little-endian gives identical values."""
    d = shared_data.joinpath(*SAMPLE01)
    rec, repairs, warned = _via_copy(d / f"{mips}.c3d", tmp_path)
    assert repairs == [] and warned == []  # a MIPS file is standard: nothing to announce
    assert rec.metadata["processor"] == "Intel"  # the copy; the hook keeps the source's "MIPS"
    _assert_same_recording(rec, mio.read(d / f"{intel}.c3d"))


@pytest.mark.parametrize("name", ["Eb015si", "Eb015sr"])
def test_mips_trial_gives_btk_figures(shared_data, tmp_path, name):
    """BTK C3DFileReaderTest Sample01_Eb015si / Eb015sr (positions and analogs; frame k is row k)."""
    rec, _, _ = _via_copy(shared_data.joinpath(*SAMPLE01, f"{name}.c3d"), tmp_path)
    m, a = rec.markers, rec.analogs
    assert (m.rate, m.n_markers, a.rate, a.n_channels, m.labels[0]) == (50.0, 26, 200.0, 16, "RFT1")
    assert m.positions[8, 0, 0] == pytest.approx(250.4166, abs=1e-4)
    np.testing.assert_allclose(m.positions[16, 17], [285.0, 222.4166, 564.4166], atol=1e-4)
    np.testing.assert_allclose(a.values[:2, 0], [-26.6599, -25.8], atol=1e-3)


def test_mips_header_block_is_swapped_word_by_word(shared_data):
    """The copy's header equals the Intel twin's except word 152, which the c3d.org files leave unused."""
    d = shared_data.joinpath(*SAMPLE01)
    p = plan(d / "Eb015si.c3d")
    intel = (d / "Eb015pi.c3d").read_bytes()[:512]
    words, twin = np.frombuffer(p.header, "<u2"), np.frombuffer(intel, "<u2")
    assert list(np.nonzero(words != twin)[0]) == [151]
    assert decode_numbers(p.header[12:16], 4, "Intel")[0] == np.float32(1 / 12)  # point scale 0.0833
    assert p.swap == 2 and p.data_block == 11 and p.processor == "MIPS"
    assert plan(d / "Eb015sr.c3d").swap == 4  # float storage: 4-byte values


def test_broken_mips_file_is_a_format_error_at_the_source_byte(shared_data, tmp_path):
    src = (shared_data.joinpath(*SAMPLE01, "Eb015si.c3d")).read_bytes()
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(src[:512 + 700])
    with pytest.raises(FormatError, match="ends inside the parameter section") as info:
        plan(cut)
    assert info.value.path == str(cut) and 512 <= info.value.offset < 512 + 700
    late = bytearray(src)
    late[16:18] = (3).to_bytes(2, "big")  # data block 3, inside the parameter section (BTK: "Bad data first block")
    (tmp_path / "late.c3d").write_bytes(bytes(late))
    with pytest.raises(FormatError, match="does not follow the parameter section") as info:
        plan(tmp_path / "late.c3d")
    assert info.value.offset == 16


def test_errors_about_the_copy_name_the_source(shared_data):
    """A FormatError raised about the temporary copy comes out naming the source, at the source's byte."""
    src = shared_data.joinpath(*SAMPLE01, "Eb015si.c3d")
    for at, expected in ((16, 16), (600, 512), (10 * 512 + 8, 10 * 512 + 8)):
        with pytest.raises(FormatError) as info:
            with transcoded(src) as copy:
                assert copy != str(src) and Path(copy).stat().st_size == src.stat().st_size
                raise FormatError(f"bad thing in {copy}", copy, offset=at)
        assert info.value.path == str(src) and info.value.offset == expected
        assert str(src) in info.value.message and "byte-swapped from SGI/MIPS" in info.value.message
    assert not Path(copy).exists()  # the temporary folder is gone
    with pytest.raises(ValueError):  # other errors pass unchanged
        with transcoded(src):
            raise ValueError("not ours")


# ------------------------------------------------------------------ parameter quirks that BTK reads


@pytest.mark.parametrize("name", sorted(PEER_READS))
def test_files_a_peer_reads_read_with_its_figures(shared_data, tmp_path, name):
    _, (points, frames, rate, channels, arate, labels), said = PEER_READS[name]
    rec, repairs, warned = _via_copy(shared_data / "edge" / "c3d" / name, tmp_path)
    assert re.search(said, "; ".join(repairs)), repairs
    assert warned == []  # the copy itself is clean
    m = rec.markers
    assert (m.n_markers, m.n_frames, m.rate) == (points, frames, rate)
    assert m.labels[:len(labels)] == labels
    if channels:
        assert (rec.analogs.n_channels, rec.analogs.rate, rec.analogs.n_samples) == \
            (channels, arate, frames * round(arate / rate))
    else:
        assert rec.analogs is None


def test_bad_parameter_offset_values_match_btk(shared_data, tmp_path):
    """BTK C3DFileReaderTest BadParameterOffset: frames 1-111 at 250 Hz, labels and three coordinates."""
    rec, _, _ = _via_copy(shared_data / "edge" / "c3d" / "badParameterOffset.c3d", tmp_path)
    m = rec.markers
    assert (m.labels[0], m.labels[40]) == ("Point    1", "Point   41")
    assert (rec.metadata["first_frame"], len(rec.events)) == (0, 0)
    assert m.positions[0, 0, 0] == pytest.approx(168.093002, abs=1e-5)
    assert m.positions[10, 29, 1] == pytest.approx(731.903015, abs=1e-5)
    assert np.isnan(m.positions[110, 40]).all()  # BTK's 0 with residual -1: missing


def test_sgi_odd_groups_use_the_header_scale(shared_data, tmp_path):
    """MACsample: the header's point scale (BTK's choice) puts the shoulder marker at a standing height;
    POINT:SCALE would put it at 0.58 m."""
    rec, _, _ = _via_copy(shared_data / "edge" / "c3d" / "sample06_MACsample_sgi_odd_groups.c3d", tmp_path)
    m = rec.markers
    assert m.labels[0] == "RSHO" and 1400 < np.nanmax(m.positions[:, 0, 2]) < 1600 and m.unit == "mm"
    assert (rec.metadata["up_axis"], rec.metadata["up_axis_source"]) == ("z", "file")
    assert rec.analogs.labels[:3] == ["F1X", "F1Y", "F1Z"]


def test_sample18_stays_refused(shared_data):
    """c3d.org sample18 (a garbage group after the events): BTK ("Bad data first block"), py-c3d and ezc3d all
    refuse it; no repair applies, so the reader's own check refuses it at the byte."""
    path = shared_data / "edge" / "c3d" / "sample18_bad_parameter_section.c3d"
    assert plan(path) is None
    with pytest.raises(FormatError, match="corrupt parameter section") as info:
        mio.read(path)
    assert info.value.path == str(path) and info.value.offset is not None


def test_files_ezc3d_reads_are_not_transcoded(shared_data):
    """Every other real C3D file, the bundled samples and the corpus files go to ezc3d as they are."""
    refused = {"Eb015si.c3d", "Eb015sr.c3d", *PEER_READS}
    paths = [p for p in sorted(shared_data.rglob("*.c3d")) if p.name not in refused and p.stat().st_size >= 512]
    paths += sorted((REPO / "src" / "mocapflow" / "samples").rglob("*.c3d"))
    paths += sorted((REPO / "tests" / "corpus" / "c3d").glob("*.c3d"))
    assert len(paths) > 20
    for p in paths:
        if p.name == "sample18_bad_parameter_section.c3d":
            continue
        assert plan(p) is None, p
    with transcoded(paths[0]) as readable:  # no copy: the file itself
        assert readable == str(paths[0])


@pytest.mark.parametrize("name", ["Eb015vi", "Eb015vr"])
def test_dec_file_with_float_analog_offset_keeps_its_processor(shared_data, tmp_path, name):
    """sample13's quirk (ANALOG:OFFSET stored as floats) on the DEC files: repaired in DEC order, the data
    copied as stored; the values are those of the untouched file."""
    src = shared_data.joinpath(*SAMPLE01, f"{name}.c3d")
    data = src.read_bytes()
    base = (data[0] - 1) * 512
    section = read_section(data[base:base + 512 * data[base + 2]], "DEC", str(src), base, False)
    offset = find(section, "ANALOG", "OFFSET")
    offset.type, offset.values = 4, offset.values.astype(np.float32)
    body = write_section(section.entries, "DEC")
    start = (int(decode_numbers(data[16:18], 2, "DEC")[0]) - 1) * 512
    assert base + len(body) <= start
    quirky = tmp_path / f"{name}_float_offset.c3d"
    quirky.write_bytes(data[:base] + body + b"\x00" * (start - base - len(body)) + data[start:])
    rec, repairs, _ = _via_copy(quirky, tmp_path / "copy")
    assert repairs == ["ANALOG:OFFSET is stored as floats (ezc3d needs integers): converted to integers"]
    assert (tmp_path / "copy" / quirky.name).read_bytes()[base + 3] == 85  # still DEC
    _assert_same_recording(rec, mio.read(src))


# ------------------------------------------------------------------ the parameter section codec


@pytest.mark.parametrize("name", ["Eb015pi", "Eb015vr", "Eb015si", "Eb015sr"])
def test_parameter_section_round_trip(shared_data, name):
    """read_section then write_section (little-endian) then read_section gives the same entries."""
    src = shared_data.joinpath(*SAMPLE01, f"{name}.c3d")
    data = src.read_bytes()
    processor = {84: "Intel", 85: "DEC", 86: "MIPS"}[data[515]]
    first = read_section(data[512:512 * 10], processor, str(src), 512, False)
    assert first.repairs == [] and first.notes == []
    out = "DEC" if processor == "DEC" else "Intel"
    again = read_section(write_section(first.entries, out), out, "copy", 0, True)
    assert again.repairs == [] and len(again.entries) == len(first.entries) > 40
    for a, b in zip(first.entries, again.entries):
        va, vb = getattr(a, "values", None), getattr(b, "values", None)
        assert type(a) is type(b) and (a.name, a.locked, a.description) == (b.name, b.locked, b.description)
        if isinstance(a, Parameter):
            assert (a.group_id, a.type, a.dims) == (b.group_id, b.type, b.dims)
            assert va == vb if a.type == -1 else np.array_equal(va, vb)


def test_number_codecs_round_trip():
    values = np.array([0.0, 1.0, -0.0833333, 250.41667, 1e-3, -1e6], dtype=np.float32)
    for processor in ("Intel", "DEC", "MIPS"):
        for t, v in ((4, values), (2, np.array([0, -1, 2048, -32768, 32767])), (1, np.array([0, -1, 127, -128]))):
            np.testing.assert_array_equal(decode_numbers(encode_numbers(v, t, processor), t, processor), v)
    assert encode_numbers([1.0], 4, "DEC") == bytes([0x80, 0x40, 0, 0])  # VAX F-float 1.0
    assert encode_numbers([1.0], 4, "MIPS") == bytes([0x3F, 0x80, 0, 0])


def test_empty_text_parameters_get_no_dimensions(tmp_path):
    """A text parameter with seven dimensions, one of them 0 (a fuzzer's find on parameterOverflow.c3d, which
    hung ezc3d), and without its description byte: the copy gives it the dimensions (0,). The same parameter
    in a standard section is a repair of its own."""
    crash = gzip.decompress((REPO / "tests/corpus/regressions/c3d/parameterOverflow-70ac89f822eb.c3d.gz")
                            .read_bytes())
    (tmp_path / "hang.c3d").write_bytes(crash)
    repairs = transcode(tmp_path / "hang.c3d", tmp_path / "copy.c3d")
    assert any("VERSION_LABEL has no description-length byte" in r for r in repairs)
    copy = (tmp_path / "copy.c3d").read_bytes()
    section = read_section(copy[512:512 * (copy[514] + 1)], "DEC", "copy", 512, False)
    assert find(section, "MANUFACTURER", "VERSION_LABEL").dims == (0,)
    # the same parameter in a file whose section is otherwise standard (ezc3d hangs on it as well)
    src = REPO / "src" / "mocapflow" / "samples" / "c3d" / "c3dorg_Eb015pi.c3d"
    data = src.read_bytes()
    section = read_section(data[512:512 * 10], "Intel", str(src), 512, False)
    section.entries.append(Parameter(find(section, "POINT", "USED").group_id, "ODD", -1, (5, 53, 46, 50, 46, 57, 0),
                                     b""))
    body = write_section(section.entries, "Intel")
    assert len(body) <= 9 * 512
    (tmp_path / "odd.c3d").write_bytes(data[:512] + body + b"\x00" * (9 * 512 - len(body)) + data[10 * 512:])
    assert transcode(tmp_path / "odd.c3d", tmp_path / "odd_copy.c3d") == [
        "text parameter POINT:ODD has no values but dimensions 5x53x46x50x46x57x0 (ezc3d loops 1626767960 times over "
        "them): written without dimensions"]
    sys.path.insert(0, str(REPO / "fuzz"))
    import runner

    results = runner.read_many([("c3d", tmp_path / "copy.c3d"), ("c3d", tmp_path / "odd_copy.c3d")])
    assert all(r["outcome"] == "ok" and r["seconds"] < 5.0 for r in results), results


# ------------------------------------------------------------------ frames laid out otherwise than the header


def test_bts_sample28_reads_with_the_header_frame_layout(shared_data):
    """c3d.org sample28 (BTS): the header lays out 6 analog samples a frame (word 3, one of each of the 6
    channels ANALOG:USED and LABELS name) but ANALOG:RATE is missing, so ezc3d reads frames of 4 x 34 values,
    each frame after the first shifted by 6 more, and its markers jump by metres. With the header's layout, as
    BTK reads it, the walking subject's pelvis markers move less than 30 mm a frame at 100 Hz. BTK's test
    (``Sample28_dynamic``) only reads the file; the values are those of py-c3d, which lays frames out as BTK."""
    import ezc3d

    path = shared_data / "edge" / "c3d" / "sample28_bts_dynamic_missing_params.c3d"
    core = ezc3d.ezc3d.c3d(str(path))  # what ezc3d reads by itself
    raw = np.asarray(core.get_points())[:3, 1, :5].T
    assert np.asarray(core.get_analogs()).shape[1] == 0 and np.nanmax(np.abs(np.diff(raw, axis=0))) > 1000
    with pytest.warns(FormatWarning, match=r"every frame shifted: ANALOG:RATE 100 \(the point rate x 1\)"):
        rec = mio.read(path)
    m, a = rec.markers, rec.analogs
    assert (m.n_markers, m.n_frames, m.rate, m.labels[:2]) == (34, 296, 100.0, ["r should", "r asis"])
    assert (a.labels, a.rate, a.n_samples) == (["Fx1", "Fy1", "Fz1", "Px1", "Py1", "Mz1"], 100.0, 296)
    pelvis = [1, 23, 24, 25, 29, 30]
    assert [m.labels[i] for i in pelvis] == ["r asis", "sacrum", "r asis", "r hip", "l asis", "l hip"]
    steps = np.linalg.norm(np.diff(m.positions[:, pelvis], axis=0), axis=2)  # mm a frame, NaN across gaps
    assert np.nanmax(steps) < 30.0 and np.isfinite(steps).sum(axis=0).min() > 120
    x = m.positions[:, pelvis, 0]
    assert (np.nanmax(x, axis=0) - np.nanmin(x, axis=0)).min() > 1800  # each walks along X
    np.testing.assert_allclose(m.positions[50, 1], [-509.18066, 901.92981, 319.21405], atol=1e-4)
    np.testing.assert_allclose(m.positions[150, 23], [807.96484, 953.67969, 193.81386], atol=1e-4)
    np.testing.assert_allclose(a.values.min(axis=0), [-130.61523, -32.95898, -731.25391, -14.47531, -42.47839,
                                                      -1245.22961], atol=1e-4)
    np.testing.assert_allclose(a.values.max(axis=0), [146.48438, 31.12793, 0.0, 161.08844, 0.0, 1994.43335],
                               atol=1e-4)
    assert 100 * m.nan_fraction == pytest.approx(35.49, abs=0.01)


# edit of the bundled Eb015pi (26 points, 16 channels of 4 samples at 50 Hz), what the warning says
LAYOUTS = {
    "analog rate missing": (lambda s: _drop(s, "ANALOG", "RATE"),
                            r"16 analog channels of 0 samples.*ANALOG:RATE 200 \(the point rate x 4\)"),
    "analog rate 199.9 Hz": (lambda s: _set(s, "ANALOG", "RATE", [199.9]),
                             r"16 analog channels of 3 samples.*ANALOG:RATE 200 "),
    "8 channels used": (lambda s: _set(s, "ANALOG", "USED", [8]), r"as 26 points and 8 analog.*ANALOG:USED 16,"),
    "20 points used": (lambda s: _set(s, "POINT", "USED", [20]), r"the parameters as 20 points.*POINT:USED 26,"),
    "float scale": (lambda s: _set(s, "POINT", "SCALE", [-1 / 12]),
                    r"4 samples, in floats, and the data section's 151552 bytes hold 450 frames of 336 bytes "
                    r"\(the parameters' layout needs 302400\), so.*POINT:SCALE 0\.0833"),
}


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_parameters_that_lay_frames_out_otherwise_follow_the_header(tmp_path, name):
    """Whenever the parameters lay a frame out otherwise than the header (points, channels, samples a frame,
    storage) and the file's length supports the header's layout, the frames are read as the header lays them out,
    as BTK reads them, with a warning: here the values of the untouched file."""
    edit, said = LAYOUTS[name]
    quirky = _derive(BUNDLED, tmp_path / "quirky.c3d", edit)
    with pytest.warns(FormatWarning, match=said):
        rec = mio.read(quirky)
    _assert_same_recording(rec, mio.read(BUNDLED))


def test_frames_no_repair_lays_out_are_refused(tmp_path):
    """POINT:RATE and the header's rate NaN, with analog data: ezc3d's count of samples a frame is undefined and
    no rate can fix it; refused before ezc3d, at header word 3."""
    quirky = _derive(BUNDLED, tmp_path / "nan.c3d", lambda s: _set(s, "POINT", "RATE", [np.nan]),
                     floats={20: np.nan})
    assert plan(quirky) is None
    with pytest.raises(FormatError, match="ezc3d would read every frame shifted") as info:
        mio.read(quirky)
    assert info.value.path == str(quirky) and info.value.offset == 4


# ------------------------------------------------------------------ parameters without values that hang ezc3d


def test_parameters_without_values_that_hang_ezc3d_are_repaired(tmp_path):
    """A parameter without values, of seven dimensions ending in 0 (text, as a fuzzer found, or numbers), hangs
    ezc3d 1.7, which loops over the dimensions; BTK reads it empty. In a standard file it is a repair of its own,
    and the file reads (out of process) within 5 s. Dimensions whose 0 comes early cost ezc3d 5 loops: no repair."""
    dims = (5, 53, 46, 50, 46, 57, 0)
    paths = []
    for type_ in (-1, 1, 2, 4):
        p = _derive(BUNDLED, tmp_path / f"odd{type_}.c3d", lambda s, t=type_: _add_empty(s, t, dims))
        kind = "text parameter" if type_ == -1 else "parameter"
        assert plan(p).repairs == [f"{kind} POINT:ODD has no values but dimensions 5x53x46x50x46x57x0 (ezc3d loops "
                                   "1626767960 times over them): written without dimensions"]
        paths.append(p)
    early = _derive(BUNDLED, tmp_path / "early.c3d", lambda s: _add_empty(s, -1, (5, 0, 46, 50, 46, 57, 50)))
    assert plan(early) is None
    sys.path.insert(0, str(REPO / "fuzz"))
    import runner

    results = runner.read_many([("c3d", p) for p in paths + [early]])
    assert all(r["outcome"] == "ok" and r["seconds"] < 5.0 for r in results), results


def test_hanging_parameter_in_a_file_no_copy_repairs_is_refused_at_its_byte(tmp_path):
    """The same parameter in a file the transcoder cannot repair (POINT:USED stored as the float 1e6, no 16-bit
    integer): refused before ezc3d at the byte of its dimensions, out of process within 5 s."""
    def edit(section):
        _add_empty(section, 2, (50, 53, 46, 50, 46, 57, 0))
        _set(section, "POINT", "USED", [1e6], type_=4)

    p = _derive(BUNDLED, tmp_path / "broken.c3d", edit)
    assert plan(p) is None
    dims_at = p.read_bytes().index(b"ODD") + 3 + 2 + 2  # name, next-entry offset, type and dimension count
    sys.path.insert(0, str(REPO / "fuzz"))
    import runner

    [r] = runner.read_many([("c3d", p)])
    assert r["outcome"] == "format_error" and r["seconds"] < 5.0, r
    assert f"byte {dims_at}: parameter POINT:ODD has no values" in r["msg"], r


# ------------------------------------------------------------------ analog data without ANALOG:OFFSET or SCALE


@pytest.mark.parametrize("name", ["c3dorg_Eb015pi", "Eb015vi"])
def test_analog_data_without_offset_or_scale_read_with_btk_defaults(request, tmp_path, name):
    """Intel and DEC files without ANALOG:OFFSET and with ANALOG:SCALE for 10 of 16 channels (ezc3d 1.7
    segfaults on them): BTK reads them with offsets 0 and scales 1; so does mocapflow, with a warning. The analog
    values follow from the untouched file's: ``(raw - 0) * SCALE * GEN_SCALE``, SCALE 1 past channel 10."""
    if name == "Eb015vi":
        src = request.getfixturevalue("shared_data").joinpath(*SAMPLE01, f"{name}.c3d")
    else:
        src = BUNDLED

    def edit(section):
        _drop(section, "ANALOG", "OFFSET")
        _set(section, "ANALOG", "SCALE", find(section, "ANALOG", "SCALE").values[:10])

    data = src.read_bytes()
    processor = {84: "Intel", 85: "DEC"}[data[515]]
    section = read_section(data[512:512 * 10], processor, str(src), 512, False)
    offset, scale = (find(section, "ANALOG", n).values.astype(np.float64)[:16] for n in ("OFFSET", "SCALE"))
    gen = float(find(section, "ANALOG", "GEN_SCALE").values[0])
    quirky = _derive(src, tmp_path / f"{name}_no_offset.c3d", edit)
    with pytest.warns(FormatWarning, match=r"ANALOG:OFFSET is missing for 16 channels \(ezc3d reads one a channel\): "
                                           r"0 for each.*ANALOG:SCALE holds 10 values for 16 channels.*1 for the "
                                           r"other 6, as BTK reads them"):
        rec = mio.read(quirky)
    before = mio.read(src)
    raw = before.analogs.values / (scale * gen) + offset  # (N, 16) as stored
    expected = raw * np.where(np.arange(16) < 10, scale, 1.0) * gen
    np.testing.assert_allclose(rec.analogs.values, expected, rtol=1e-9, atol=1e-6)
    assert rec.analogs.labels == before.analogs.labels
    np.testing.assert_array_equal(rec.markers.positions, before.markers.positions)


# ------------------------------------------------------------------ damaged inputs


def test_mutated_files_transcode_safely(shared_data, tmp_path):
    """Mutations of the MIPS and quirky files: transcoding answers with a copy no larger than the file and a
    few parameter blocks, or a FormatError naming the file; the copies read (out of process, as ezc3d is
    native code) to a Recording or a FormatError within 5 s."""
    sys.path.insert(0, str(REPO / "fuzz"))
    import mutations
    import runner

    seeds = [shared_data.joinpath(*SAMPLE01, "Eb015si.c3d"), shared_data.joinpath(*SAMPLE01, "Eb015sr.c3d")]
    seeds += [shared_data / "edge" / "c3d" / n for n in sorted(PEER_READS)]
    cache = {p: p.read_bytes() for p in seeds}
    rng = random.Random("c3d-peers-20261217")
    copies, errors = [], 0
    t0 = time.monotonic()
    for k in range(240):
        src = seeds[k % len(seeds)]
        data, _ = mutations.mutate(cache[src], rng, binary=True)
        p = tmp_path / f"{k}_{src.name}"
        p.write_bytes(data)
        out = tmp_path / f"{k}_copy.c3d"
        try:
            transcode(p, out)
        except FormatError as exc:
            errors += 1
            assert exc.path == str(p) and exc.offset is not None, exc
            continue
        assert out.stat().st_size <= len(data) + 8 * 512
        copies.append(("c3d", out))
    assert time.monotonic() - t0 < 60
    results = runner.read_many(copies)
    bad = [r for r in results if r["outcome"] not in runner.GOOD or r["seconds"] > 5.0]
    assert not bad, bad[:5]
    assert errors > 0 and sum(r["outcome"] == "ok" for r in results) > 0


# ------------------------------------------------------------------ end to end, through mocapflow.io.read


@pytest.mark.parametrize("mips,intel", [("Eb015si", "Eb015pi"), ("Eb015sr", "Eb015pr")])
def test_read_mips_file(shared_data, mips, intel):
    d = shared_data.joinpath(*SAMPLE01)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = mio.read(d / f"{mips}.c3d")
    assert rec.metadata["processor"] == "MIPS" and rec.metadata["path"] == str(d / f"{mips}.c3d")
    _assert_same_recording(rec, mio.read(d / f"{intel}.c3d"))


@pytest.mark.parametrize("name", sorted(PEER_READS))
def test_read_files_a_peer_reads(shared_data, name):
    _, (points, frames, rate, channels, _, labels), said = PEER_READS[name]
    path = shared_data / "edge" / "c3d" / name
    with pytest.warns(FormatWarning, match="repaired as BTK/Mokka reads it") as caught:
        rec = mio.read(path)
    assert any(re.search(said, str(w.message)) and str(path) in str(w.message) for w in caught)
    m = rec.markers
    assert (m.n_markers, m.n_frames, m.rate, m.labels[:len(labels)]) == (points, frames, rate, labels)
    assert (rec.analogs.n_channels if rec.analogs is not None else 0) == channels
    assert rec.metadata["path"] == str(path)


# ------------------------------------------------------------------ the public C3D test files (tests/corpus/c3d_public)

PUBLIC = REPO / "tests" / "corpus" / "c3d_public"


def test_motion_monitor_reads_the_layout_its_length_holds():
    """c3d.org sample24: the header lays out 2 analog channels a frame, the parameters 16; the data section's
    483,840 bytes are 840 frames of the parameters' 576 (the header's would be 154,560). Read with 16 channels,
    as ezc3d reads it: no marker sample missing, a median step of about a millimetre at 140 Hz (read with the
    header's layout: 48 % NaN, steps of 39 m)."""
    path = PUBLIC / "c3dorg_sample24_MotionMonitorC3D.c3d"
    with pytest.warns(FormatWarning, match=r"2 analog channels of 7 samples.*16 analog channels of 7 samples.*"
                                           r"483840 bytes hold 840 frames of 576 bytes \(the header's layout needs "
                                           r"154560\): the parameters' layout is read"):
        rec = mio.read(path)
    m, a = rec.markers, rec.analogs
    assert (m.n_markers, m.n_frames, m.rate, m.unit) == (8, 840, 140.0, "m")
    assert m.nan_fraction == 0.0
    assert 0.0005 < np.nanmedian(np.linalg.norm(np.diff(m.positions, axis=0), axis=2)) < 0.002
    assert (a.n_channels, a.n_samples, a.rate) == (16, 5880, 980.0)
    assert a.labels[:3] == ["A1", "A2", "A3"]


def test_no_layout_is_chosen_against_the_file_size(shared_data, tmp_path):
    """Every public C3D whose header and parameters lay a frame out otherwise is read from a copy whose layout,
    times its frames, the copy's data section holds with less than a 512-byte block to spare; and ezc3d reads
    exactly the declared frames from it."""
    import ezc3d

    from mocapflow.io.c3d_transcode import _read_header, btk_frame

    files = sorted(PUBLIC.glob("*.[cC]3[dD]")) + sorted((shared_data / "c3d").rglob("*.c3d")) + \
        sorted((shared_data / "edge" / "c3d").glob("*.c3d"))
    checked = []
    for src in files:
        if src.stat().st_size == 0 or src.name.startswith("sample18"):
            continue
        p = plan(src)
        if p is None or not any("lays out each frame" in r for r in p.repairs):
            continue
        copy = tmp_path / src.name
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FormatWarning)
            transcode(src, copy)
        with open(copy, "rb") as fh:
            h = _read_header(str(copy), fh)
        frame = btk_frame(h.points, h.analog_per_frame, h.subframes, h.scale)
        frames = h.last_frame - h.first_frame + 1
        spare = copy.stat().st_size - (h.data_start - 1) * 512 - frames * frame.bytes
        assert 0 <= spare < 512, (src.name, spare)
        assert ezc3d.ezc3d.c3d(str(copy)).header().nbFrames() == frames, src.name
        checked.append(src.name)
    assert {"c3dorg_sample24_MotionMonitorC3D.c3d", "c3dorg_sample28_type1.C3D", "btk_561xxa01_anonym.C3D",
            "ezc3d_Kistler.c3d", "sample28_bts_dynamic_missing_params.c3d", "c3dorg_sample11_evart.c3d",
            "c3dorg_sample27_kyowadengyo.c3d"} == set(checked), checked


def test_fitting_layout_prefers_what_the_data_holds():
    from mocapflow.io.c3d_transcode import Frame, fitting_layout

    header, params = Frame(8, 2, 7, True), Frame(8, 16, 7, True)  # 184 and 576 bytes a frame
    assert fitting_layout(header, params, 840, 483840) is params
    assert fitting_layout(header, params, 840, 154624) is header  # the parameters' frames do not fit
    assert fitting_layout(header, params, 840, 100000) is header  # cut short: neither fits, BTK's
    assert fitting_layout(header, Frame(8, 16, -1, True), 840, 483840) is header  # undefined count


@pytest.mark.parametrize("encoding", ["int", "real"])
def test_sgi_sample02_reads_with_btk_figures(encoding):
    """c3d.org sample02's SGI files: the last parameter entry points into the data section (BTK stops there);
    the figures of BTK's ``Sample02_sgi_int``/``Sample02_sgi_real``, and the values of the Intel twin."""
    path = PUBLIC / f"c3dorg_sample02_sgi_{encoding}.c3d"
    with pytest.warns(FormatWarning, match=r"entry 'LABELS' points to byte 21558, inside the data section \(from "
                                           r"byte 6144\): the parameter section ends there"):
        rec = mio.read(path)
    m, a = rec.markers, rec.analogs
    assert (m.rate, m.n_markers, m.n_frames, a.rate, a.n_channels, a.n_samples) == (50, 36, 89, 200, 16, 89 * 4)
    assert m.labels[3] == "RSK1" and a.labels[2] == "FZ1"
    want = {"int": (384.0944, 523.5606, 311.2683), "real": (384.0944, 523.8417, 311.2683)}[encoding]
    np.testing.assert_allclose(m.positions[16, 3], want, atol=1e-4)
    np.testing.assert_allclose(a.values[[15, 39], 2], [8.9280, 5.952], atol=1e-4)
    twin = mio.read(PUBLIC / f"c3dorg_sample02_pc_{encoding}.c3d")
    np.testing.assert_array_equal(m.positions, twin.markers.positions)
    np.testing.assert_array_equal(a.values, twin.analogs.values)
    assert [(e.time, e.label) for e in rec.events] == [(e.time, e.label) for e in twin.events]
    header = read_c3d_header(path)  # (without ezc3d: the walk stops where BTK stops)
    assert (header["up_axis"], header["up_axis_source"], header["n_markers"]) == ("z", "file", 36) == \
        (rec.up_axis, rec.metadata["up_axis_source"], 36)


def test_bkin_sample22_reads_with_btk_figures():
    """A 163-byte parameter description (ezc3d reads its length byte as -93 and refuses the file) and events in an
    EVENTS group; BTK's ``Sample22_BKINtechnologies``: 2 events, STAY_CENTRE at 0 s and TARGET_ON at 1.614 s."""
    path = PUBLIC / "c3dorg_sample22_BKINtechnologies.c3d"
    with pytest.warns(FormatWarning) as caught:
        rec = mio.read(path)
    said = " ".join(str(w.message) for w in caught)
    assert "EXPERIMENT:SESSION has a description of more than 127 bytes" in said
    assert "events are in an EVENTS group" in said
    assert [(e.label, round(e.time, 4)) for e in rec.events] == [("STAY_CENTRE", 0.0), ("TARGET_ON", 1.614)]
    assert (rec.markers.n_markers, rec.markers.n_frames, rec.markers.rate) == (2, 5065, 1000.0)
    assert (rec.analogs.n_channels, rec.analogs.n_samples) == (20, 5065)


def test_long_descriptions_are_written_back_cut_to_127_bytes():
    data = (PUBLIC / "c3dorg_sample22_BKINtechnologies.c3d").read_bytes()
    section = read_section(data[512:31 * 512], "Intel", "bkin", 512, False)  # (30 blocks from block 2)
    session = find(section, "EXPERIMENT", "SESSION")
    assert len(session.description) == 163
    again = read_section(write_section(section.entries, "Intel"), "Intel", "copy", 0, False)
    assert find(again, "EXPERIMENT", "SESSION").description == session.description[:127]
    assert not again.repairs


# ------------------------------------------------------------------ absurd scales (issue 29, item 4)

PR = ("c3d", "c3dorg_sample01", "Eb015pr.c3d")  # Intel float


@pytest.mark.parametrize("value", [0.0, float("nan")])
def test_a_bad_point_scale_takes_the_headers(tmp_path, value):
    """POINT:SCALE 0 or NaN on an integer file: ezc3d gave every marker as 0 or NaN; the header's 1/12 is used,
    as BTK does, with a warning naming POINT:SCALE: the values of the untouched file."""
    bad = _derive(BUNDLED, tmp_path / "scale.c3d", lambda s: _set(s, "POINT", "SCALE", [value]))
    with pytest.warns(FormatWarning, match=rf"POINT:SCALE is {value:g} \(every marker would read "
                                           rf"{'0' if value == 0 else 'NaN'}\): the header's 0\.0833333 is used"):
        rec = mio.read(bad)
    _assert_same_recording(rec, mio.read(BUNDLED))


@pytest.mark.parametrize("value", [0.0, float("nan")])
def test_no_usable_point_scale_is_refused(tmp_path, value):
    bad = _derive(BUNDLED, tmp_path / "scale.c3d", lambda s: _set(s, "POINT", "SCALE", [value]), floats={12: 0.0})
    with pytest.raises(FormatError, match=rf"POINT:SCALE is {value:g} .*the header's scale \(0\) gives none") as info:
        mio.read(bad)
    assert info.value.path == str(bad) and info.value.offset is not None


def test_a_header_scale_of_0_on_a_float_file_takes_point_scale(shared_data, tmp_path):
    """BTK refuses the file and ezc3d read its frames shifted (marker values off by 3 m); POINT:SCALE is written
    to the copy's header, with a warning naming the header's scale."""
    src = shared_data.joinpath(*PR)
    bad = _derive(src, tmp_path / "header0.c3d", floats={12: 0.0})
    with pytest.warns(FormatWarning, match=r"header's point scale is 0 .*POINT:SCALE's -0\.0833333 is written"):
        rec = mio.read(bad)
    _assert_same_recording(rec, mio.read(src))


@pytest.mark.parametrize("value", [float("inf"), float("nan"), 0.0])
def test_analog_gen_scale_that_scales_nothing_leaves_the_analogs_out(tmp_path, value):
    bad = _derive(BUNDLED, tmp_path / "gen.c3d", lambda s: _set(s, "ANALOG", "GEN_SCALE", [value]))
    with pytest.warns(FormatWarning, match=rf"ANALOG:GEN_SCALE is {value:g}, so every analog sample would be"):
        rec = mio.read(bad)
    assert rec.analogs is None
    np.testing.assert_array_equal(rec.markers.positions, mio.read(BUNDLED).markers.positions)


def test_a_channel_without_a_finite_scale_reads_nan(tmp_path):
    def edit(section):
        p = find(section, "ANALOG", "SCALE")
        p.values = np.where(np.arange(p.values.size) == 2, np.float32(np.inf), p.values).astype(np.float32)

    bad = _derive(BUNDLED, tmp_path / "scale3.c3d", edit)
    with pytest.warns(FormatWarning, match=r"ANALOG:SCALE is not finite for analog channel\(s\) 3; their samples"):
        rec = mio.read(bad)
    good = mio.read(BUNDLED).analogs.values
    assert np.isnan(rec.analogs.values[:, 2]).all()
    np.testing.assert_array_equal(np.delete(rec.analogs.values, 2, axis=1), np.delete(good, 2, axis=1))


@pytest.mark.parametrize("name,header,params,frames,spare", [
    ("c3dorg_sample11_evart.c3d", "28 analog channels of 17 samples", "28 analog channels of 16 samples", 243, 328),
    ("c3dorg_sample27_kyowadengyo.c3d", "11 points and 24", "12 points and 24", 152, 320)])
def test_the_header_layout_the_file_length_holds_is_read(name, header, params, frames, spare):
    """c3d.org sample11 (EVaRT) and sample27 (Kyowa Dengyo): the header's layout fills the data section to the
    last block, the parameters' does not (sample27: it needs more bytes than the file has); ezc3d reads the
    parameters', every frame shifted (99th percentile of the marker steps: 2 m and 1.7 m a frame)."""
    path = PUBLIC / name
    from mocapflow.io.c3d_transcode import _read_header, btk_frame

    with pytest.warns(FormatWarning, match=rf"lays out each frame as .*{header}.*the parameters as .*{params}"):
        rec = mio.read(path)
    assert rec.markers.n_frames == frames
    steps = np.linalg.norm(np.diff(rec.markers.positions, axis=0), axis=2)
    assert np.nanpercentile(steps, 99) < 100.0  # mm a frame
    with open(path, "rb") as fh:
        h = _read_header(str(path), fh)
    held = path.stat().st_size - (h.data_start - 1) * 512
    assert held - frames * btk_frame(h.points, h.analog_per_frame, h.subframes, h.scale).bytes == spare


def test_a_point_frames_one_past_the_header_is_no_cut(recwarn):
    """PhoeniX's corrected Dance1 (c3d.org sample13): header frames 2-499, POINT:FRAMES 499, 498 frames held.
    The header's count is the one declared (as BTK counts): no warning that the file was cut."""
    rec = mio.read(PUBLIC / "c3dorg_sample13_Dance1.c3d")
    assert rec.markers.n_frames == 498 and rec.metadata["first_frame"] == 1
    assert not [w for w in recwarn if issubclass(w.category, FormatWarning)]


def test_a_file_whose_points_are_all_invalid_says_so():
    """c3d.org sample16 (SIMI): every residual word is -1, so every point is invalid, as c3d.org's readme says."""
    path = PUBLIC / "c3dorg_sample16_golf.c3d"
    with pytest.warns(FormatWarning, match=r"every sample of the 21 markers is marked missing"):
        rec = mio.read(path)
    assert rec.markers.nan_fraction == 1.0 and rec.markers.n_frames == 137

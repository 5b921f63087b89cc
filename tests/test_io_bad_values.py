"""Non-finite or absurd values and files cut mid-frame, in the text readers (issue 29, items 4 and 5).

Every case mutates a real recording in ``tmp_path``: an infinite value is a FormatError naming its
line (and column or channel); NaN is a gap; a file that ends inside its last frame reads without it,
with a FormatWarning naming the file and the line.
"""

from __future__ import annotations

import re
import shutil
import warnings

import numpy as np
import pytest

from mocapflow import io as mio, samples
from mocapflow.errors import FormatError
from mocapflow.io import FormatWarning

WALK_BVH = samples.path("bvh/cmu_12_01_walk.bvh")


def _lines(path) -> list[str]:
    return path.read_bytes().decode("latin-1").splitlines(keepends=True)


def _write(tmp_path, name: str, lines: list[str]):
    p = tmp_path / name
    p.write_bytes("".join(lines).encode("latin-1"))
    return p


def _replace_field(line: str, k: int, value: str, sep: str | None) -> str:
    """``line`` with its ``k``-th field (0-based; split on ``sep``, or runs of whitespace) set to ``value``."""
    if sep is None:
        spans = [m.span() for m in re.finditer(r"\S+", line)]
        a, b = spans[k]
        return line[:a] + value + line[b:]
    end = line[len(line.rstrip("\r\n")):]
    f = line.rstrip("\r\n").split(sep)
    f[k] = value
    return sep.join(f) + end


def _read_quietly(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FormatWarning)
        return mio.read(path)


# ------------------------------------------------------------------ BVH
def _bvh_line(lines: list[str], start: str, nth: int = 0) -> int:
    return [i for i, ln in enumerate(lines) if ln.strip().startswith(start)][nth]


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e400"])
def test_bvh_offset_must_be_finite(tmp_path, value):
    lines = _lines(WALK_BVH)
    k = _bvh_line(lines, "OFFSET", 3)
    lines[k] = _replace_field(lines[k], 2, value, None)
    with pytest.raises(FormatError, match="OFFSET must be three finite numbers") as info:
        mio.read(_write(tmp_path, "walk.bvh", lines))
    assert info.value.line == k + 1 and info.value.path.endswith("walk.bvh")


def test_bvh_absurd_frame_time(tmp_path):
    lines = _lines(WALK_BVH)
    k = _bvh_line(lines, "Frame Time")
    lines[k] = "Frame Time: 1e300\r\n"
    with pytest.raises(FormatError, match="Frame Time 1e[+]300 s is more than 3600 s") as info:
        mio.read(_write(tmp_path, "walk.bvh", lines))
    assert info.value.line == k + 1
    lines[k] = "Frame Time: 3600\r\n"  # one frame an hour still reads
    assert mio.read(_write(tmp_path, "slow.bvh", lines)).motion.rate == pytest.approx(1 / 3600)


@pytest.mark.parametrize("value", ["1e400", "inf", "-INF"])
def test_bvh_infinite_data_value_names_line_and_channel(tmp_path, value):
    lines = _lines(WALK_BVH)
    k = _bvh_line(lines, "Frame Time") + 11            # the 11th frame
    lines[k] = _replace_field(lines[k], 4, value, None)  # the 5th channel: Hips Yrotation
    with pytest.raises(FormatError, match=r"value 5 of the frame \(Hips Yrotation\) is infinite") as info:
        mio.read(_write(tmp_path, "walk.bvh", lines))
    assert info.value.line == k + 1


def test_bvh_nan_data_value_is_a_gap(tmp_path):
    lines = _lines(WALK_BVH)
    k = _bvh_line(lines, "Frame Time") + 11
    lines[k] = _replace_field(lines[k], 4, "nan", None)
    m = mio.read(_write(tmp_path, "walk.bvh", lines)).motion
    good = mio.read(WALK_BVH).motion
    assert np.isnan(m.rotations[0, 10]).all() and np.isfinite(m.rotations[0, 9]).all()
    np.testing.assert_array_equal(m.rotations[1:], good.rotations[1:])


def test_bvh_cut_mid_frame_drops_that_frame_with_a_warning(tmp_path):
    raw = WALK_BVH.read_bytes()
    cut = raw[:raw.rstrip().rfind(b"\n") + 200]          # 200 bytes into the last frame's line
    p = tmp_path / "cut.bvh"
    p.write_bytes(cut)
    line = cut.count(b"\n") + 1
    assert line == 711
    with pytest.warns(FormatWarning, match=rf"cut.bvh: line {line}: the file ends inside this frame \(27 of 96") as rec:
        m = mio.read(p).motion
    assert any("Frames: 524" in str(w.message) for w in rec)
    good = mio.read(WALK_BVH).motion
    assert m.n_frames == 523
    np.testing.assert_array_equal(m.rotations, good.rotations[:, :523])


# ------------------------------------------------------------------ TRC / MOT / CSV
def _table_case(shared_data, name):
    """A real file, its delimiter (None: whitespace) and the 0-based index of its first data line."""
    return {"trc": (shared_data / "opensim" / "gait2354_subject01_walk1.trc", "\t", 6),
            "mot": (shared_data / "opensim" / "gait2354_subject01_walk1_ik.mot", "\t", 11),
            "csv": (shared_data / "csv" / "vicon_nexus_markers.csv", ",", 5)}[name]


@pytest.mark.parametrize("fmt,field,column", [("trc", 7, r"column 8 \('L.ASIS.Z'\)"),
                                               ("mot", 10, r"column 11 \('knee_angle_r'\)"),
                                               ("csv", 3, r"column 4 \('.*\.Y'\)")])
@pytest.mark.parametrize("value", ["1e400", "-inf"])
def test_tables_refuse_infinite_values_with_line_and_column(shared_data, tmp_path, fmt, field, column, value):
    src, sep, first = _table_case(shared_data, fmt)
    lines = _lines(src)
    k = first + 20                                        # a data row
    lines[k] = _replace_field(lines[k], field, value, sep)
    with pytest.raises(FormatError, match=column + r" holds '.*', which is infinite") as info:
        mio.read(_write(tmp_path, src.name, lines))
    assert info.value.line == k + 1 and info.value.path.endswith(src.name)


@pytest.mark.parametrize("fmt", ["trc", "mot", "csv"])
def test_tables_keep_nan_as_a_gap(shared_data, tmp_path, fmt):
    src, sep, first = _table_case(shared_data, fmt)
    lines = _lines(src)
    lines[first + 20] = _replace_field(lines[first + 20], 3, "nan", sep)
    rec = _read_quietly(_write(tmp_path, src.name, lines))
    good = _read_quietly(src)
    if fmt == "mot":
        name = list(rec.channels)[2]
        assert np.isnan(rec.channels[name].values[20]) and np.isfinite(good.channels[name].values[20])
    else:
        assert np.isnan(rec.markers.positions[20, 0, 1]) and np.isfinite(good.markers.positions[20, 0, 1])


@pytest.mark.parametrize("fmt,rows", [("trc", 151), ("mot", 73), ("csv", 580)])
def test_tables_cut_mid_row_drop_it_with_a_warning(shared_data, tmp_path, fmt, rows):
    src, sep, first = _table_case(shared_data, fmt)
    raw = src.read_bytes()
    body = raw.rstrip()
    cut = body[:body.rfind(b"\n") + 1 + 60]               # 60 bytes into the last row
    p = tmp_path / src.name
    p.write_bytes(cut)
    last_line = cut.count(b"\n") + 1
    with pytest.warns(FormatWarning, match=rf"{src.name}: line {last_line}: the file ends inside this row") as w:
        rec = mio.read(p)
    assert len(w) >= 1
    good = _read_quietly(src)
    if fmt == "mot":
        assert rec.metadata["n_frames"] == rows - 1
        a, b = next(iter(rec.channels.values())), next(iter(good.channels.values()))
        np.testing.assert_array_equal(a.values, b.values[:rows - 1])
    else:
        assert rec.markers.n_frames == rows - 1
        np.testing.assert_array_equal(rec.markers.positions, good.markers.positions[:rows - 1])
    # a short row that is not at the end of the file: the reader's own rule (ragged TRC, an error elsewhere)
    lines = _lines(src)
    k = first + 5
    lines[k] = lines[k][:60] + lines[k][len(lines[k].rstrip("\r\n")):]
    if fmt == "trc":
        rec = _read_quietly(_write(tmp_path, "short.trc", lines))
        assert rec.markers.n_frames == rows and np.isnan(rec.markers.positions[5, -1]).all()
    elif fmt == "mot":
        with pytest.raises(FormatError, match="truncated") as info:
            mio.read(_write(tmp_path, "short.mot", lines))
        assert info.value.line == k + 1
    else:  # Vicon: NaN-padded, as before
        rec = _read_quietly(_write(tmp_path, "short.csv", lines))
        assert rec.markers.n_frames == rows and np.isnan(rec.markers.positions[5, -1]).all()


def test_plain_csv_cut_and_infinite(tmp_path):
    good = mio.read(samples.path("opensim/pyomeca_inverse_kin.mot"))
    src = tmp_path / "ik.csv"
    mio.write(good, src)
    raw = src.read_bytes()
    body = raw.rstrip()
    (tmp_path / "cut.csv").write_bytes(body[:body.rfind(b"\n") + 30])
    with pytest.warns(FormatWarning, match=r"cut.csv: line 89: the file ends inside this row"):
        rec = mio.read(tmp_path / "cut.csv")
    assert rec.metadata["n_frames"] == good.metadata["n_frames"] - 1 == 87
    lines = _lines(src)
    lines[10] = _replace_field(lines[10], 2, "1e400", ",")
    with pytest.raises(FormatError, match="column 3") as info:
        mio.read(_write(tmp_path, "inf.csv", lines))
    assert info.value.line == 11


# ------------------------------------------------------------------ AMC
@pytest.fixture
def amc_copy(tmp_path):
    for name in ("cmu_02.asf", "cmu_02_01.amc"):
        shutil.copy(samples.path(f"amc/{name}"), tmp_path / name)
    return tmp_path / "cmu_02_01.amc"


@pytest.mark.parametrize("where", ["line_end", "mid_line"])
def test_amc_cut_mid_frame_drops_that_frame_with_a_warning(amc_copy, where):
    good = mio.read(amc_copy).motion
    lines = _lines(amc_copy)
    frame = [i for i, ln in enumerate(lines) if ln.strip() == "343"][0]
    keep = lines[:frame + 12]                              # frame 343's number line and 11 of its 29 bones
    if where == "mid_line":
        keep[-1] = keep[-1][:len(keep[-1]) // 2]          # and the file ends inside the 11th bone's line
    amc_copy.write_bytes("".join(keep).encode("latin-1"))
    with pytest.warns(FormatWarning, match=rf"cmu_02_01.amc: line {frame + 1}: the last frame \(343\) is cut short"):
        m = mio.read(amc_copy).motion
    assert m.n_frames == 342
    np.testing.assert_array_equal(m.rotations, good.rotations[:, :342])
    assert np.isfinite(m.rotations).all()


def test_amc_whole_file_and_cut_at_a_frame_boundary_read_without_warning(amc_copy):
    lines = _lines(amc_copy)
    frame = [i for i, ln in enumerate(lines) if ln.strip() == "343"][0]
    amc_copy.write_bytes("".join(lines[:frame]).encode("latin-1"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", FormatWarning)
        assert mio.read(amc_copy).motion.n_frames == 342


def test_amc_infinite_value_names_its_line(amc_copy):
    lines = _lines(amc_copy)
    k = [i for i, ln in enumerate(lines) if ln.startswith("lfemur")][5]
    lines[k] = _replace_field(lines[k], 2, "1e400", None)
    amc_copy.write_bytes("".join(lines).encode("latin-1"))
    with pytest.raises(FormatError, match="finite") as info:
        mio.read(amc_copy)
    assert info.value.line == k + 1


def test_packed_sto_cells_infinite_and_cut(tmp_path):
    """OpenSense orientations (comma-packed Quaternion cells) follow the same rules as double columns."""
    from pathlib import Path

    src = Path(__file__).parent / "corpus" / "opensim" / "opensense_orientations.sto"
    lines = _lines(src)
    lines[8] = lines[8].replace("1.0302", "1e400")
    with pytest.raises(FormatError, match=r"column 2 \('pelvis_imu'\) holds '1e400', which is infinite") as info:
        mio.read(_write(tmp_path, "inf.sto", lines))
    assert info.value.line == 9
    raw = src.read_bytes()
    (tmp_path / "cut.sto").write_bytes(raw[:raw.rstrip().rfind(b"\n") + 12])
    with pytest.warns(FormatWarning, match=r"cut.sto: line 10: the file ends inside this row \(2 of 3 fields"):
        rec = mio.read(tmp_path / "cut.sto")
    good = mio.read(src)
    assert rec.metadata["n_frames"] == good.metadata["n_frames"] - 1 == 3
    np.testing.assert_array_equal(rec.channels["pelvis_imu"].values, good.channels["pelvis_imu"].values[:3])

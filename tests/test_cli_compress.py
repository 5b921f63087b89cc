"""``mocapflow compress`` / ``mocapflow decompress``: files, folders, exit codes, one-line errors."""

from __future__ import annotations

import shutil

import pytest

from mocapflow import io as mio, samples
from mocapflow.io.codec import max_world_error, read_header, skeleton_height
from mocapflow.cli import main
from mocapflow.cli.compress import parse_length
from mocapflow.errors import ParameterError


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    """A short BVH clip (60 frames of the bundled walk) in a temporary folder."""
    folder = tmp_path_factory.mktemp("clip")
    m = mio.read(str(samples.path("bvh/cmu_12_01_walk.bvh"))).motion.slice_frames(0, 60)
    path = folder / "walk.bvh"
    mio.write(m, str(path))
    return path, mio.read(str(path)).motion


@pytest.fixture(scope="module")
def corrupt(clip, tmp_path_factory):
    """A compressed clip with one byte of its payload flipped."""
    from mocapflow.io.codec import encode_motion

    path = tmp_path_factory.mktemp("corrupt") / "bad.mfc"
    data = bytearray(encode_motion(clip[1], tolerance=0.5))
    data[-3] ^= 0xFF
    path.write_bytes(bytes(data))
    return path


def test_compress_then_decompress_a_file(clip, tmp_path, capsys):
    path, m = clip
    out = tmp_path / "walk.mfc"
    assert main(["compress", str(path), str(out), "--tolerance-share", "0.001"]) == 0
    line = capsys.readouterr().out
    assert "bytes per joint per second" in line and "<= tolerance" in line
    tol = 0.001 * skeleton_height(m.skeleton)
    assert read_header(out.read_bytes())["tolerance"] == pytest.approx(tol)
    back = tmp_path / "back.bvh"
    assert main(["decompress", str(out), str(back)]) == 0
    assert max_world_error(m, mio.read(str(back)).motion) <= tol * (1 + 1e-6)
    assert main(["info", str(out)]) == 0
    info = capsys.readouterr().out
    assert "Format:    MFC" in info and "Frames:    60" in info and "stream version 3" in info
    assert "Tolerance: " in info and "0.1% of the skeleton height" in info


def test_tolerance_as_a_length(clip, tmp_path):
    path, m = clip
    out = tmp_path / "a.mfc"
    assert main(["compress", str(path), str(out), "--tolerance", "0.2"]) == 0
    assert read_header(out.read_bytes())["tolerance"] == 0.2
    assert main(["compress", str(path), str(out), "--tolerance", "2mm", "--unit", "cm"]) == 0
    assert read_header(out.read_bytes())["tolerance"] == pytest.approx(0.2)


def test_parse_length():
    assert parse_length("0.5", None) == 0.5
    assert parse_length("0.85mm", "cm") == pytest.approx(0.085)
    assert parse_length("1in", "in") == 1.0
    for bad, unit in (("0.85mm", None), ("-1", None), ("abc", None), ("1furlong", "m")):
        with pytest.raises(ParameterError):
            parse_length(bad, unit)


@pytest.mark.parametrize("argv,message", [
    (["compress", "{missing}", "{out}"], "no such file"),
    (["compress", "{clip}", "{out}", "--tolerance", "1mm"], "--unit"),
    (["compress", "{clip}", "{out}", "--tolerance", "0"], "positive"),
    (["compress", "{clip}", "{out}", "--tolerance", "1", "--tolerance-share", "0.1"], "not both"),
    (["compress", "{clip}", "{out}", "--tolerance-share", "2"], "(0, 1)"),
    (["decompress", "{corrupt}", "{tmp}/x.bvh"], "checksum"),
    (["decompress", "{clip}", "{tmp}/x.bvh"], "magic"),
    (["decompress", "{corrupt}", "{tmp}/noext"], "extension"),
])
def test_bad_input_exits_2_with_one_line(clip, corrupt, tmp_path, capsys, argv, message):
    names = {"missing": tmp_path / "nope.bvh", "out": tmp_path / "o.mfc", "clip": clip[0], "corrupt": corrupt,
             "tmp": tmp_path}
    assert main([a.format(**names) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"mocapflow {argv[0]}: error:") and message in err[0]


def test_folders(clip, tmp_path, capsys):
    src = tmp_path / "in"
    (src / "sub").mkdir(parents=True)
    shutil.copy(clip[0], src / "a.bvh")
    shutil.copy(clip[0], src / "sub" / "b.bvh")
    shutil.copy(samples.path("amc/cmu_02_01.amc"), src / "sub" / "c.amc")
    shutil.copy(samples.path("amc/cmu_02.asf"), src / "sub" / "cmu_02.asf")
    (src / "broken.bvh").write_text("HIERARCHY\nROOT x\n{\n")
    (src / "notes.txt").write_text("not a motion")
    out = tmp_path / "out"
    assert main(["compress", str(src), str(out), "--tolerance-share", "0.002"]) == 2  # broken.bvh is bad
    cap = capsys.readouterr()
    assert "3 of 4 files written" in cap.out
    assert [line for line in cap.err.splitlines() if "broken.bvh" in line][0].startswith("mocapflow compress: error:")
    written = sorted(p.relative_to(out).as_posix() for p in out.rglob("*.mfc"))
    assert written == ["a.mfc", "sub/b.mfc", "sub/c.mfc"]
    back = tmp_path / "back"
    assert main(["decompress", str(out), str(back)]) == 0
    assert "3 files written" in capsys.readouterr().out
    assert sorted(p.relative_to(back).as_posix() for p in back.rglob("*.bvh")) == ["a.bvh", "sub/b.bvh", "sub/c.bvh"]
    amc = mio.read(str(src / "sub" / "c.amc")).motion
    tol = 0.002 * skeleton_height(amc.skeleton)
    assert max_world_error(amc, mio.read(str(back / "sub" / "c.bvh")).motion) <= tol * (1 + 1e-6)


def test_empty_folder(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["compress", str(tmp_path / "empty"), str(tmp_path / "o")]) == 2
    assert "no .bvh/.amc files" in capsys.readouterr().err

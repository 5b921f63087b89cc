"""``mocapflow info FILE``."""

from __future__ import annotations

import pytest

from mocapflow import samples
from mocapflow.cli import main


def test_info_bvh(capsys):
    assert main(["info", str(samples.path("bvh/cmu_12_01_walk.bvh"))]) == 0
    out = capsys.readouterr().out
    assert "Format:    BVH" in out and "Frames:    524" in out and "Rate:      120 Hz" in out
    assert "Joints:    31 (7 end sites" in out and "LeftLeg" in out and "Duration:  4.358 s" in out
    assert "Gaps:      0.0%" in out
    assert "Up axis:   Y (the format's convention)" in out


def test_info_c3d_with_events(shared_data, capsys):
    assert main(["info", str(shared_data / "c3d" / "vicon_FunctionalWalk.c3d")]) == 0
    out = capsys.readouterr().out
    assert "Markers:   110 (mm)" in out and "Analogs:   36 channels @ 1080 Hz" in out
    assert "Events:    11" in out and "Gaps:      29.1%" in out and "first frame 479" in out
    assert "Up axis:   Z (from the file)" in out
    assert "Outputs:   12 angles (deg), 10 forces (N), 8 moments (Nmm), 6 powers (W)" in out


@pytest.mark.parametrize("name,expect", [("c3d/c3dorg_Eb015pi.c3d", "Markers:   26"),
                                         ("amc/cmu_02_01.amc", "Frames:    343"),
                                         ("amc/cmu_02.asf", "Joints:    31"),
                                         ("opensim/pyomeca_markers.trc", "Warning:   NumFrames=652"),
                                         ("opensim/pyomeca_inverse_kin.mot", "Channels:  25 @ 100 Hz")])
def test_info_samples(capsys, name, expect):
    assert main(["info", str(samples.path(name))]) == 0
    assert expect in capsys.readouterr().out


def test_info_sgi_mips_c3d(shared_data, capsys):
    # ezc3d refuses big-endian files; mocapflow reads them (BTK does) through an Intel copy
    assert main(["info", str(shared_data / "c3d" / "c3dorg_sample01" / "Eb015si.c3d")]) == 0
    out = capsys.readouterr().out
    assert "Processor: MIPS" in out and "Markers:   26 (mm)" in out and "Up axis:   Z (from the file)" in out


def test_info_csv(shared_data, capsys):
    assert main(["info", str(shared_data / "csv" / "vicon_nexus_markers.csv")]) == 0
    out = capsys.readouterr().out
    assert "Markers:   51 (mm)" in out and "Up axis:   Z (detected from the data)" in out


@pytest.mark.parametrize("rel,match", [("edge/c3d/Empty.c3d", "empty"),
                                       ("edge/c3d/sample18_bad_parameter_section.c3d", "byte 5770"),
                                       ("edge/trc/Truncated.trc", "line 2"),
                                       ("edge/trc/Empty.trc", "empty")])
def test_info_bad_file_one_line_exit_2(shared_data, capsys, rel, match):
    assert main(["info", str(shared_data / rel)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mocapflow info: error:") and match in err[0]


def test_info_missing_file(tmp_path, capsys):
    assert main(["info", str(tmp_path / "nope.bvh")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_info_warns_of_a_file_cut_mid_frame(shared_data, tmp_path, capsys):
    """A Vicon CSV cut inside its last frame: read without it, and the warning names the line."""
    raw = (shared_data / "csv" / "vicon_nexus_markers.csv").read_bytes().rstrip()
    cut = tmp_path / "cut.csv"
    cut.write_bytes(raw[:raw.rfind(b"\n") + 100])
    assert main(["info", str(cut)]) == 0
    out = capsys.readouterr().out
    assert "Frames:    579" in out
    assert "Warning:   line 585: the file ends inside this row (14 of 155 fields; cut short?)" in out

"""BVH reader and writer: the real recordings, the edge files and hand-made bad inputs."""

from __future__ import annotations

import hashlib
import os
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import mocapflow.io as mio
from mocapflow import quaternion as Q
from mocapflow.data import Motion, Skeleton
from mocapflow.errors import FormatError
from mocapflow.io import bvh as bvhmod
from mocapflow.io.bvh import FormatWarning, parse_bvh

# file, joints, end sites, frames, rate, rotation orders, knee joint   (MANIFEST.md)
REAL = [
    ("bvh/cmu_12_01_walk.bvh", 31, 7, 524, 1 / .0083333, {"ZYX"}, "LeftLeg"),
    ("bvh/cmu_131_01_start_walk_stop.bvh", 31, 7, 994, 1 / .0083333, {"ZYX", "ZXY"}, "LeftKnee"),
    ("bvh/cmu_131_02_start_walk_stop.bvh", 31, 7, 1247, 1 / .0083333, {"ZYX", "ZXY"}, "LeftKnee"),
    ("bvh/cmu_02_01_walk_std_skeleton.bvh", 31, 7, 343, 1 / 0.008333, {"ZYX"}, "LeftLeg"),
    ("bvh/cmu_01_01_playground_jumps.bvh", 31, 7, 2752, 1 / .0083333, {"ZYX"}, "LeftLeg"),
    ("bvh/cmu_07_01_walk_iclone_cc3_60fps.bvh", 101, 41, 157, 1 / 0.016667, {"ZYX"}, "CC_Base_L_Calf"),
    ("bvh/walk_AV_8Walk_Meredith_HVHA_Rep1.bvh", 23, 7, 1064, 1 / 0.008333, {"XYZ"}, "LeftLeg"),
    ("edge/bvh/npybvh_cmu_example_75frames.bvh", 31, 7, 75, 1 / .0083333, {"ZYX"}, "LeftLeg"),
    ("edge/bvh/mocapbank_tabs_zxy_30fps.bvh", 19, 5, 455, 1 / 0.033333, {"ZXY"}, "LeftKnee"),
    ("edge/bvh/mixamo_colon_names_30fps.bvh", 55, 15, 69, 1 / 0.0333333, {"ZYX"}, "mixamorig:LeftLeg"),
    ("edge/bvh/pybvh_mixed_rotation_orders.bvh", 24, 5, 75, 1 / 0.033333, {"XZY", "YZX", "ZYX", "XYZ"},
     "LeftLeg"),
    ("edge/bvh/pybvh_rotation_first_root.bvh", 4, 2, 4, 25.0, {"ZXY", "ZYX", "XYZ"}, "LeftLeg"),
    ("edge/bvh/pybvh_full_precision_frame_time.bvh", 2, 1, 3, 1 / 0.0417083750417, {"ZYX"}, None),
]


def md5(p):
    return hashlib.md5(p.read_bytes()).hexdigest()


@pytest.mark.parametrize("rel,joints,sites,frames,rate,orders,knee", REAL, ids=[r[0] for r in REAL])
def test_real_files(shared_data, rel, joints, sites, frames, rate, orders, knee):
    path = shared_data / rel
    before = md5(path), os.stat(path).st_mtime_ns
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = mio.read(path)
    m = rec.motion
    assert rec.format == "bvh"
    assert (m.n_joints, len(m.skeleton.end_sites), m.n_frames) == (joints, sites, frames)
    assert m.rate == pytest.approx(rate)
    assert set(m.skeleton.orders) == orders
    if knee:
        assert knee in m.skeleton.names
    assert np.isfinite(m.rotations).all()
    np.testing.assert_allclose(np.linalg.norm(m.rotations, axis=-1), 1, atol=1e-12)
    assert (md5(path), os.stat(path).st_mtime_ns) == before  # readers never modify input
    h = mio.open_header(path)
    assert (h["n_frames"], h["n_joints"]) == (frames, joints)


def test_euler_matches_file_columns(shared_data):
    """Euler angles per joint, in the joint's own order, reproduce the file's columns."""
    path = shared_data / "bvh" / "cmu_131_01_start_walk_stop.bvh"
    m = mio.read(path).motion
    text = path.read_text().replace("\r\n", "\n")
    rows = np.array([ln.split() for ln in text.split("Frame Time:")[1].split("\n")[1:] if ln.strip()], float)
    col = 0
    for i, chans in enumerate(m.skeleton.channels):
        rot = [k for k, c in enumerate(chans) if c.endswith("rotation")]
        if len(rot) == 3:
            seq = "".join(chans[k][0] for k in rot)
            assert seq == m.skeleton.orders[i]
            file_q = Q.from_euler(rows[:, [col + k for k in rot]], seq, degrees=True)
            np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", file_q, m.rotations[i])), 1, atol=1e-12)
            e = m.euler(i, degrees=True, unwrap=False)
            again = Q.from_euler(e, seq, degrees=True)
            np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", again, file_q)), 1, atol=1e-12)
        col += len(chans)
    knee = m.skeleton.index("LeftKnee")
    assert m.skeleton.orders[knee] in ("ZXY", "ZYX")


def same_rotations(a, b, tol=1e-9):
    return np.allclose(np.abs(np.einsum("...i,...i->...", a, b)), 1, atol=tol) and \
        np.allclose(Q.to_matrix(a), Q.to_matrix(b), atol=tol)


@pytest.mark.parametrize("rel", ["bvh/cmu_12_01_walk.bvh", "bvh/cmu_131_01_start_walk_stop.bvh",
                                 "edge/bvh/pybvh_mixed_rotation_orders.bvh",
                                 "edge/bvh/pybvh_rotation_first_root.bvh",
                                 "edge/bvh/mixamo_colon_names_30fps.bvh"])
def test_write_read_roundtrip(shared_data, tmp_path, rel):
    a = mio.read(shared_data / rel)
    out = tmp_path / "out.bvh"
    mio.write(a, out)
    b = mio.read(out)
    ma, mb = a.motion, b.motion
    assert mb.skeleton.names == ma.skeleton.names
    assert mb.skeleton.channels == ma.skeleton.channels
    assert mb.skeleton.orders == ma.skeleton.orders
    np.testing.assert_array_equal(mb.skeleton.parents, ma.skeleton.parents)
    np.testing.assert_allclose(mb.skeleton.offsets, ma.skeleton.offsets, atol=1e-12)
    assert mb.n_frames == ma.n_frames and mb.rate == pytest.approx(ma.rate, rel=1e-12)
    assert same_rotations(ma.rotations, mb.rotations, 1e-9)
    assert sorted(ma.translations) == sorted(mb.translations)
    for k in ma.translations:
        np.testing.assert_allclose(mb.translations[k], ma.translations[k], atol=1e-9)
    np.testing.assert_allclose(mb.world_positions(), ma.world_positions(), atol=1e-7)
    assert not list(tmp_path.glob(".*tmp*"))  # the atomic writer left no temp file


ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]


@st.composite
def motions(draw):
    j = draw(st.integers(1, 5))
    n = draw(st.integers(1, 8))
    parents = [-1] + [draw(st.integers(0, i - 1)) for i in range(1, j)]
    names = [draw(st.sampled_from(["Hips", "Left Leg", "mixamorig:Arm", "a.b", "J"])) + f"_{i}" for i in range(j)]
    orders = [draw(st.sampled_from(ORDERS)) for _ in range(j)]
    chans = []
    for i in range(j):
        pos = ("Xposition", "Yposition", "Zposition") if i == 0 or draw(st.booleans()) else ()
        rot = tuple(f"{a}rotation" for a in orders[i])
        chans.append(pos + rot if draw(st.booleans()) else rot + pos)
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    offsets = rng.uniform(-10, 10, (j, 3))
    sk = Skeleton(names, parents, offsets, orders=orders, channels=chans)
    q = Q.normalize(rng.normal(size=(j, n, 4)))
    trans = {i: rng.uniform(-100, 100, (n, 3)) for i in range(j) if chans[i][0].endswith("position")
             or chans[i][-1].endswith("position")}
    rate = draw(st.sampled_from([24.0, 30.0, 60.0, 120.0, 1 / 0.0083333, 23.976]))
    return Motion(sk, q, rate, translations=trans)


@given(m=motions())
@settings(max_examples=40, deadline=None)
def test_writer_reader_roundtrip_property(m):
    text = bvhmod.format_bvh(m)
    _, back, meta = parse_bvh(text)
    # BVH nests joints depth-first: compare by name
    assert sorted(back.skeleton.names) == sorted(m.skeleton.names)
    perm = [back.skeleton.index(n) for n in m.skeleton.names]
    assert same_rotations(m.rotations, back.rotations[perm], 1e-9)
    for i, p in enumerate(m.skeleton.parents):
        bp = back.skeleton.parents[perm[i]]
        assert (p == -1 and bp == -1) or back.skeleton.names[bp] == m.skeleton.names[p]
    for k, v in m.translations.items():
        np.testing.assert_allclose(back.translations[perm[k]], v, atol=1e-9)
    np.testing.assert_allclose(back.world_positions()[:, perm], m.world_positions(), atol=1e-8)
    assert back.rate == pytest.approx(m.rate, rel=1e-12)


# ------------------------------------------------------------------ hand-made inputs
HEAD = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Left Up Leg
  {
    OFFSET 1 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -2 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
"""
ROWS = "0 1 2 10 20 30 5 6 7\n1 2 3 11 21 31 8 9 10\n"


def write(tmp_path, text, name="t.bvh", newline="\n"):
    p = tmp_path / name
    p.write_bytes(text.replace("\n", newline).encode())
    return p


@pytest.mark.parametrize("newline", ["\n", "\r\n", "\r"], ids=["LF", "CRLF", "CR"])
def test_line_endings_and_names_with_spaces(tmp_path, newline):
    m = mio.read(write(tmp_path, HEAD + ROWS, newline=newline)).motion
    assert m.skeleton.names == ["Hips", "Left Up Leg"] and m.n_frames == 2
    np.testing.assert_allclose(m.euler("Hips", degrees=True)[0], [10, 20, 30], atol=1e-12)
    np.testing.assert_allclose(m.translations[0][1], [1, 2, 3])
    assert m.rate == 25


def test_glued_numbers_and_exponents(tmp_path):
    rows = "0.0-1 2e0 10 20 30 5 6 7\n1 2 3 1.1e1 21 31 8E0 9 1e+1\n"
    m = mio.read(write(tmp_path, HEAD + rows)).motion
    np.testing.assert_allclose(m.translations[0][0], [0, -1, 2])
    np.testing.assert_allclose(m.euler(1, degrees=True)[1], [8, 9, 10], atol=1e-12)


@pytest.mark.parametrize("spelling", ["End Site", "End site", "end site", "END SITE", "End Site toe_end", "EndSite"])
def test_end_site_spellings(tmp_path, spelling):
    m = mio.read(write(tmp_path, (HEAD + ROWS).replace("End Site", spelling))).motion
    assert len(m.skeleton.end_sites) == 1 and m.skeleton.end_sites[0].offset == (0, -2, 0)
    if spelling.endswith("toe_end"):
        assert m.skeleton.end_sites[0].name == "toe_end"


@pytest.mark.parametrize("chans,order", [("1 Xrotation", "XZY"), ("2 Yrotation Xrotation", "YXZ")])
def test_one_or_two_rotation_channels(tmp_path, chans, order):
    text = HEAD.replace("CHANNELS 3 Zrotation Xrotation Yrotation", f"CHANNELS {chans}")
    k = int(chans[0])
    rows = "\n".join(" ".join(["0 0 0 10 20 30"] + [str(40 + i) for i in range(k)]) for _ in range(2)) + "\n"
    m = mio.read(write(tmp_path, text + rows)).motion
    assert m.skeleton.orders[1] == order
    e = m.euler(1, degrees=True)
    np.testing.assert_allclose(e[:, :k], [[40 + i for i in range(k)]] * 2, atol=1e-12)
    np.testing.assert_allclose(e[:, k:], 0, atol=1e-12)  # absent axes are zero, not the last value
    back = mio.read(write(tmp_path, bvhmod.format_bvh(m), "b.bvh")).motion
    assert back.skeleton.channels == m.skeleton.channels
    assert same_rotations(back.rotations, m.rotations)


def test_colon_names_and_brace_on_name_line(tmp_path):
    text = HEAD.replace("JOINT Left Up Leg\n  {", "JOINT mixamorig:Left.Leg {")
    m = mio.read(write(tmp_path, text + ROWS)).motion
    assert m.skeleton.names[1] == "mixamorig:Left.Leg"


def test_frame_count_mismatch_warns_and_uses_rows(tmp_path):
    with pytest.warns(FormatWarning, match="Frames: 3.*2 data rows"):
        m = mio.read(write(tmp_path, HEAD.replace("Frames: 2", "Frames: 3") + ROWS)).motion
    assert m.n_frames == 2
    with pytest.warns(FormatWarning):
        m = mio.read(write(tmp_path, HEAD.replace("Frames: 2", "Frames: 1") + ROWS, "b.bvh")).motion
    assert m.n_frames == 2


def test_several_roots(tmp_path):
    second = "ROOT Prop\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n}\n"
    text = HEAD.replace("MOTION", second + "MOTION")
    rows = "0 1 2 10 20 30 5 6 7 1 1 1\n1 2 3 11 21 31 8 9 10 2 2 2\n"
    m = mio.read(write(tmp_path, text + rows)).motion
    assert m.skeleton.roots == [0, 2] and m.skeleton.orders[2] == "ZXY"
    np.testing.assert_allclose(m.world_positions()[1, 2], [2, 2, 2])


BAD = {
    "short_row": (HEAD + ROWS[:-12] + "\n", "expected 9 values.*truncated", 20),
    "truncated_header": (HEAD[:120], "ends inside the HIERARCHY", None),
    "missing_close_brace": (HEAD.replace("    }\n  }\n}", "    }\n}"), "brace is missing", 15),
    "missing_open_brace": (HEAD.replace("  JOINT Left Up Leg\n  {", "  JOINT Left Up Leg"), "expected '{'", 7),
    "bad_token": (HEAD + ROWS.replace("21", "abc"), "not a number: 'abc'", 20),
    "no_motion": (HEAD.split("MOTION")[0], "no MOTION", None),
    "not_bvh": ("HELLO\nworld\n", "HIERARCHY", 1),
    "bad_frames": (HEAD.replace("Frames: 2", "Frames: two"), "bad value", 17),
    "bad_channel": (HEAD.replace("Zrotation Xrotation Yrotation\n    End", "Zrotation Xrotation Wrotation\n    End"),
                    "unknown channel", 9),
    "channel_count": (HEAD.replace("CHANNELS 3", "CHANNELS 4"), "says 4 channels", 9),
    "bad_offset": (HEAD.replace("OFFSET 1 0 0", "OFFSET 1 0"), "three numbers", 8),
    "no_frame_time": (HEAD.replace("Frame Time: 0.04\n", ""), "Frame Time", 17),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_inputs_raise_format_error_with_line(tmp_path, name):
    text, match, line = BAD[name]
    p = write(tmp_path, text)
    with pytest.raises(FormatError, match=match) as info:
        bvhmod.read_bvh(p)
    assert info.value.path == str(p)
    if line is not None:
        assert info.value.line == line, str(info.value)
    else:
        assert info.value.line is not None


def test_wrong_content_and_empty(tmp_path):
    p = tmp_path / "x.bvh"
    p.write_bytes(b"\x00\x01binary")
    with pytest.raises(FormatError, match="content is not BVH"):
        mio.read(p)
    e = tmp_path / "e.bvh"
    e.write_bytes(b"")
    with pytest.raises(FormatError, match="empty"):
        mio.read(e)
    with pytest.raises(FormatError, match="no such file"):
        mio.read(tmp_path / "missing.bvh")


def test_lazy_read_parses_samples_on_first_access(shared_data, monkeypatch):
    calls = []
    real = bvhmod._parse_numbers
    monkeypatch.setattr(bvhmod, "_parse_numbers", lambda *a, **k: calls.append(1) or real(*a, **k))
    rec = mio.open(shared_data / "bvh" / "cmu_12_01_walk.bvh")
    assert rec.metadata["n_frames"] == 524 and rec.metadata["n_joints"] == 31 and "LeftLeg" in rec.metadata["joints"]
    assert not rec.loaded and calls == []
    import pickle
    rec2 = pickle.loads(pickle.dumps(rec))
    assert rec.motion.n_frames == 524 and rec.loaded and calls == [1]
    _ = rec.motion
    assert calls == [1]
    assert rec2.motion.n_frames == 524


@given(order=st.sampled_from(ORDERS), seed=st.integers(0, 2**32 - 1))
def test_fast_euler_matches_quaternion_module(order, seed):
    ang = np.random.default_rng(seed).uniform(-360, 360, (20, 3))
    a = bvhmod.euler_intrinsic_to_quaternion(ang, order)
    b = Q.from_euler(ang, order, degrees=True)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", a, b)), 1, atol=1e-13)

"""ASF/AMC: CMU skeleton + motion, checked against an independent Acclaim FK."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as R

import mocapflow.io as mio
from mocapflow.errors import FormatError
from mocapflow.io.amc import parse_asf, read_amc
from mocapflow.io._table import read_lines


@pytest.mark.parametrize("rel,frames", [("amc/cmu_02_01.amc", 343), ("amc/cmu_02_02.amc", 298),
                                        ("edge/amc/cmu_11_01_commented.amc", 597)])
def test_real_amc(shared_data, rel, frames):
    rec = mio.read(shared_data / rel)
    m = rec.motion
    assert rec.format == "amc" and m.n_frames == frames and m.n_joints == 31 and rec.metadata["n_bones"] == 30
    assert m.rate == 120 and np.isfinite(m.rotations).all()
    assert {"lfemur", "ltibia", "rfoot", "head"} <= set(m.skeleton.names)
    assert mio.open_header(shared_data / rel)["n_frames"] == frames


@pytest.mark.parametrize("rel", ["amc/cmu_02.asf", "edge/amc/cmu_11_commented.asf"])
def test_real_asf(shared_data, rel):
    rec = mio.read(shared_data / rel)
    assert rec.format == "asf" and rec.metadata["n_bones"] == 30 and rec.metadata["length_scale"] == 0.45
    assert rec.motion.n_frames == 0 and len(rec.motion.skeleton) == 31


def acclaim_fk(asf, frame_values):
    """Bone end points by the textbook Acclaim recursion (matrices, scipy), for one frame."""
    ends = {}

    def mat(angles_xyz):
        return R.from_euler("xyz", angles_xyz, degrees=True).as_matrix()

    root = frame_values["root"]
    order = [x.lower() for x in asf.root_order]
    t = np.array([root[order.index(a)] for a in ("tx", "ty", "tz")])
    rr = np.array([root[order.index(a)] for a in ("rx", "ry", "rz")])
    c = mat(asf.root_orientation)
    world = {"root": c @ mat(rr) @ c.T}
    pos = {"root": t + asf.root_position}
    stack = ["root"]
    while stack:
        p = stack.pop()
        for b in asf.children.get(p, []):
            bone = asf.bones[b]
            ang = np.zeros(3)
            for d, v in zip(bone["dof"], frame_values.get(b, [])):
                ang["xyz".index(d[1])] = v
            cb = mat(bone["axis"])
            world[b] = world[p] @ cb @ mat(ang) @ cb.T
            pos[b] = pos[p] + world[b] @ (bone["length"] * bone["direction"])
            ends[b] = pos[b]
            stack.append(b)
    return ends


def test_fk_matches_independent_acclaim(shared_data):
    asf = parse_asf(read_lines(shared_data / "amc" / "cmu_02.asf"), "cmu_02.asf")
    m = read_amc(shared_data / "amc" / "cmu_02_01.amc").motion
    lines = (shared_data / "amc" / "cmu_02_01.amc").read_text().splitlines()
    # frame 100's values straight from the text
    k = lines.index("100")
    vals = {}
    for ln in lines[k + 1:]:
        t = ln.split()
        if len(t) == 1:
            break
        vals[t[0]] = [float(x) for x in t[1:]]
    ends = acclaim_fk(asf, vals)
    rot, pos = m.world_transforms()
    sk = m.skeleton
    sites = {sk.names[s.parent]: i for i, s in enumerate(sk.end_sites)}
    es = m.end_site_positions()
    for b, p in ends.items():
        kids = sk.children(b)
        got = pos[99, kids[0]] if kids else es[99, sites[b]]
        np.testing.assert_allclose(got, p, atol=1e-9, err_msg=b)


def test_same_trial_as_bvh_has_same_root_path(shared_data):
    """The BVH copy of 02_01 is retargeted (root x ~1.063 of the AMC's, in other units): shapes match."""
    amc = mio.read(shared_data / "amc" / "cmu_02_01.amc").motion
    bvh = mio.read(shared_data / "bvh" / "cmu_02_01_walk_std_skeleton.bvh").motion
    assert amc.n_frames == bvh.n_frames == 343
    a = amc.translations[0] - amc.translations[0][0]
    b = bvh.translations[0] - bvh.translations[0][0]
    scale = np.linalg.norm(b[-1]) / np.linalg.norm(a[-1])
    np.testing.assert_allclose(np.linalg.norm(b, axis=1), scale * np.linalg.norm(a, axis=1), atol=0.05 * np.abs(b).max())


def test_bad_amc(tmp_path, shared_data):
    shutil.copy(shared_data / "amc" / "cmu_02.asf", tmp_path / "s.asf")
    p = tmp_path / "s_01.amc"
    p.write_text(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\nlfemur 1 2 3\nwing 1 2\n")
    with pytest.raises(FormatError, match="unknown bone 'wing'") as info:
        mio.read(p)
    assert info.value.line == 6 and info.value.path == str(p)
    p.write_text(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\nlfemur 1 2\n")
    with pytest.raises(FormatError, match="3 dofs, found 2") as info:
        mio.read(p)
    assert info.value.line == 5
    p.write_text(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 x\n")
    with pytest.raises(FormatError, match="expected numbers") as info:
        mio.read(p)
    assert info.value.line == 4
    p.write_text(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\n3\nroot 0 0 0 0 0 0\n")
    with pytest.raises(FormatError, match="jump"):
        mio.read(p)
    p.write_text(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\n2\nroot 1 0 0 0 0 0\n")
    m = mio.read(p).motion  # bones missing from a frame are NaN, never 0
    assert m.n_frames == 2 and np.isnan(m.channel("lfemur").values).all()
    lone = tmp_path / "alone" / "x.amc"
    lone.parent.mkdir()
    lone.write_text(":FULLY-SPECIFIED\n1\nroot 0 0 0 0 0 0\n")
    with pytest.raises(FormatError, match="no ASF"):
        mio.read(lone)


def test_bad_asf(tmp_path, shared_data):
    text = (shared_data / "amc" / "cmu_02.asf").read_text()
    p = tmp_path / "b.asf"
    p.write_text(text.replace("    lfemur ltibia", "    lfemur lknee"))
    with pytest.raises(FormatError, match="unknown bone 'lknee'") as info:
        mio.read(p)
    assert info.value.line is not None
    p.write_text(text[:600])
    with pytest.raises(FormatError):
        mio.read(p)


def test_amc_to_bvh_conversion_keeps_positions(shared_data, tmp_path):
    m = mio.read(shared_data / "amc" / "cmu_02_01.amc").motion
    mio.write(m, tmp_path / "converted.bvh")
    b = mio.read(tmp_path / "converted.bvh").motion
    assert b.skeleton.names == m.skeleton.names and b.n_frames == 343
    np.testing.assert_allclose(b.world_positions(), m.world_positions(), atol=1e-9)
    np.testing.assert_allclose(b.end_site_positions(), m.end_site_positions(), atol=1e-9)

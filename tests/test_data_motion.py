"""Skeleton and Motion: structure, forward kinematics, Euler per joint."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from mocapflow import quaternion as Q
from mocapflow.data import Motion, QuaternionChannel, Skeleton
from mocapflow.errors import ParameterError


def arm():
    return Skeleton(["root", "upper", "lower"], [-1, 0, 1],
                    [[0, 0, 0], [1, 0, 0], [0, 2, 0]], orders=["ZXY", "XYZ", "YZX"])


def test_skeleton_structure():
    sk = arm()
    assert sk.roots == [0] and sk.children("upper") == [2] and sk.chain("lower") == [0, 1, 2]
    np.testing.assert_allclose(sk.rest_positions(), [[0, 0, 0], [1, 0, 0], [1, 2, 0]])
    assert pickle.loads(pickle.dumps(sk)) == sk
    assert pickle.loads(pickle.dumps(sk)).index("lower") == 2


@pytest.mark.parametrize("kw,match", [
    (dict(names=["a", "a"], parents=[-1, 0], offsets=np.zeros((2, 3))), "unique"),
    (dict(names=["a", "b"], parents=[-1, 1], offsets=np.zeros((2, 3))), "earlier joint"),
    (dict(names=["a"], parents=[-1], offsets=np.zeros((1, 2))), "offsets"),
    (dict(names=["a"], parents=[-1], offsets=np.zeros((1, 3)), orders=["ZZY"]), "rotation order"),
])
def test_skeleton_checks(kw, match):
    with pytest.raises(ParameterError, match=match):
        Skeleton(**kw)


def test_forward_kinematics_by_hand():
    sk = arm()
    n = 3
    rot = np.tile(Q.identity(), (3, n, 1))
    rot[0, 1] = Q.from_euler([np.pi / 2, 0, 0], "ZXY")          # root turns 90 deg about z
    rot[1, 2] = Q.from_euler([0, 0, -np.pi / 2], "XYZ")         # elbow -90 deg about z
    m = Motion(sk, rot, rate=100, translations={0: np.array([[0, 0, 0], [0, 0, 0], [5, 0, 0]])})
    p = m.world_positions()
    assert p.shape == (n, 3, 3)
    np.testing.assert_allclose(p[0], [[0, 0, 0], [1, 0, 0], [1, 2, 0]], atol=1e-12)
    np.testing.assert_allclose(p[1], [[0, 0, 0], [0, 1, 0], [-2, 1, 0]], atol=1e-12)
    np.testing.assert_allclose(p[2], [[5, 0, 0], [6, 0, 0], [8, 0, 0]], atol=1e-12)


def test_channel_is_a_view_and_euler_roundtrip():
    sk = arm()
    rng = np.random.default_rng(1)
    ang = rng.uniform(-1.2, 1.2, (3, 50, 3))
    m = Motion.from_euler(sk, ang, rate=60)
    ch = m.channel("upper")
    assert isinstance(ch, QuaternionChannel) and np.shares_memory(ch.values, m.rotations)
    for j in range(3):
        np.testing.assert_allclose(m.euler(j), ang[j], atol=1e-12)
    before = m.rotations[2].copy()
    m.set_euler("lower", np.degrees(ang[2]), degrees=True)
    np.testing.assert_allclose(m.rotations[2], before, atol=1e-12)
    m.set_euler("lower", ang[1])  # same angles in another joint's order: another rotation
    assert not np.allclose(m.rotations[2], m.rotations[1])
    with pytest.raises(ParameterError):
        m.euler("elbow")


def test_motion_checks_and_pickle():
    with pytest.raises(ParameterError, match=r"\(3, N, 4\)"):
        Motion(arm(), np.zeros((2, 5, 4)), rate=10)
    with pytest.raises(ParameterError, match="rate"):
        Motion(arm(), np.zeros((3, 5, 4)), rate=0)
    m = Motion(arm(), np.tile(Q.identity(), (3, 4, 1)), rate=10)
    m2 = pickle.loads(pickle.dumps(m))
    np.testing.assert_array_equal(m2.rotations, m.rotations)
    assert m.slice_frames(1, 3).start == pytest.approx(0.1)


def test_fk_on_real_walk_keeps_bone_lengths(shared_data):
    from mocapflow.io import read

    m = read(shared_data / "bvh" / "cmu_12_01_walk.bvh").motion
    p = m.world_positions()
    assert p.shape == (524, 31, 3) and np.isfinite(p).all()
    sk = m.skeleton
    for j in range(1, len(sk)):
        if j in m.translations:
            continue
        d = np.linalg.norm(p[:, j] - p[:, sk.parents[j]], axis=-1)
        np.testing.assert_allclose(d, np.linalg.norm(sk.offsets[j]), atol=1e-9)
    knee = sk.index("LeftLeg")
    # knee flexes over a gait cycle: its Euler angles (own order) vary by tens of degrees
    e = m.euler(knee, degrees=True)
    assert np.ptp(e, axis=0).max() > 30
    np.testing.assert_allclose(m.end_site_positions().shape, (524, 7, 3))


def test_motion_resample(shared_data):
    from mocapflow.io import read

    m = read(shared_data / "bvh" / "cmu_12_01_walk.bvh").motion
    half = m.resample(m.rate / 2)  # Frame Time .0083333: the rate is 120.0005 Hz
    assert half.n_frames == 262
    np.testing.assert_allclose(np.abs(np.einsum("jni,jni->jn", half.rotations, m.rotations[:, ::2])), 1,
                               atol=1e-12)
    np.testing.assert_allclose(half.translations[0], m.translations[0][::2], atol=1e-9)
    up = m.resample(240.0, "squad")
    assert up.n_frames in (1046, 1047) and np.isfinite(up.rotations).all()

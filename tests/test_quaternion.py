"""The quaternion algebra: identities, conversions against scipy, accuracy at the edges, bad input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from mocapflow import quaternion as Q
from mocapflow.errors import ParameterError

TAIT_BRYAN = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
PROPER = ["XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ"]
ALL_SEQUENCES = TAIT_BRYAN + PROPER + [s.lower() for s in TAIT_BRYAN + PROPER]


def random_unit(rng, shape):
    return Q.normalize(rng.normal(size=shape + (4,)))


def same_rotation(a, b, atol=1e-12):
    return np.all(np.abs(np.abs(np.sum(a * b, axis=-1)) - 1) < atol)


unit_quats = arrays(np.float64, (5, 4), elements=st.floats(-1, 1, allow_nan=False)).filter(
    lambda a: np.all(np.linalg.norm(a, axis=-1) > 0.1)).map(Q.normalize)


def test_multiply_matches_scipy_composition():
    rng = np.random.default_rng(0)
    a, b = random_unit(rng, (50,)), random_unit(rng, (50,))
    ours = Q.multiply(a, b)
    ref = (Rotation.from_quat(a, scalar_first=True) * Rotation.from_quat(b, scalar_first=True)).as_quat(
        scalar_first=True)
    assert same_rotation(ours, ref)


def test_hamilton_units():
    i, j, k = np.eye(4)[1], np.eye(4)[2], np.eye(4)[3]
    np.testing.assert_allclose(Q.multiply(i, j), k)
    np.testing.assert_allclose(Q.multiply(j, i), -k)
    np.testing.assert_allclose(Q.multiply(i, i), -np.eye(4)[0])


def test_inverse_and_conjugate():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(3, 7, 4))
    np.testing.assert_allclose(Q.multiply(q, Q.inverse(q)), Q.identity((3, 7)), atol=1e-14)
    u = Q.normalize(q)
    np.testing.assert_allclose(Q.inverse(u), Q.conjugate(u), atol=1e-15)


@pytest.mark.parametrize("seq", ALL_SEQUENCES)
def test_euler_round_trip_and_scipy_agreement(seq):
    rng = np.random.default_rng(2)
    angles = rng.uniform(-np.pi, np.pi, size=(4, 9, 3))
    angles[..., 1] = rng.uniform(0.1, np.pi - 0.1, size=(4, 9)) if seq in PROPER + [s.lower() for s in PROPER] \
        else rng.uniform(-1.4, 1.4, size=(4, 9))
    q = Q.from_euler(angles, seq)
    assert q.shape == (4, 9, 4)
    ref = Rotation.from_euler(seq, angles.reshape(-1, 3)).as_quat(scalar_first=True).reshape(4, 9, 4)
    assert same_rotation(q, ref)
    back = Q.to_euler(q, seq)
    np.testing.assert_allclose(back, angles, atol=1e-10)
    deg = Q.to_euler(q, seq, degrees=True)
    np.testing.assert_allclose(Q.from_euler(deg, seq, degrees=True), q, atol=1e-12)


def test_bvh_zxy_is_intrinsic_and_equals_reversed_extrinsic():
    rng = np.random.default_rng(3)
    z, x, y = rng.uniform(-1, 1, size=(3, 20))
    intrinsic = Q.from_euler(np.stack([z, x, y], -1), "ZXY")
    extrinsic = Q.from_euler(np.stack([y, x, z], -1), "yxz")
    assert same_rotation(intrinsic, extrinsic)
    # intrinsic ZXY = Rz(z) Rx(x) Ry(y) as a matrix product
    rz = Q.from_euler(np.stack([z, 0 * z, 0 * z], -1), "ZXY")
    rx = Q.from_euler(np.stack([0 * x, x, 0 * x], -1), "ZXY")
    ry = Q.from_euler(np.stack([0 * y, 0 * y, y], -1), "ZXY")
    assert same_rotation(intrinsic, Q.multiply(Q.multiply(rz, rx), ry))


@pytest.mark.parametrize("theta", [0.0, 1e-15, 1e-12, 1e-9, 1e-6, 0.3, np.pi / 2 - 1e-9, np.pi / 2,
                                   np.pi / 2 + 1e-9, np.pi - 1e-6])
def test_exp_log_accurate_near_identity_and_half_turn(theta):
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    v = theta * axis
    q = Q.exp(v)
    # exact reference: cos and sin of theta, computed directly
    np.testing.assert_allclose(q, np.r_[np.cos(theta), np.sin(theta) * axis], rtol=0, atol=1e-15)
    back = Q.log(q)
    assert np.linalg.norm(back - v) <= 1e-12 * theta  # relative accuracy, exact at the identity


@pytest.mark.parametrize("theta", [1e-10, 1e-7, np.pi / 2 - 1e-10, np.pi / 2 + 1e-10])
@pytest.mark.parametrize("t", [0.5, -0.5, 0.25, 2.0])
def test_power_accurate(theta, t):
    axis = np.array([0.0, 0.6, 0.8])
    q = Q.exp(theta * axis)
    expected = np.r_[np.cos(t * theta), np.sin(t * theta) * axis]
    assert np.max(np.abs(Q.power(q, t) - expected)) <= 1e-12


def test_power_half_squared_is_identity_map():
    rng = np.random.default_rng(4)
    q = Q.canonicalize(random_unit(rng, (100,)))
    h = Q.power(q, 0.5)
    np.testing.assert_allclose(Q.multiply(h, h), q, atol=1e-13)


def test_log_of_minus_one_is_defined():
    np.testing.assert_allclose(Q.log([-1.0, 0, 0, 0]), [np.pi, 0, 0])


def test_slerp_endpoints_midpoint_and_shorter_arc():
    a = Q.from_euler([0, 0, 0], "XYZ")
    b = Q.from_euler([0, 0, np.pi / 2], "XYZ")
    np.testing.assert_allclose(Q.slerp(a, b, 0.0), a, atol=1e-15)
    np.testing.assert_allclose(Q.slerp(a, b, 1.0), b, atol=1e-15)
    mid = Q.slerp(a, -b, 0.5)  # -b is the same rotation: must take the short way
    assert same_rotation(mid, Q.from_euler([0, 0, np.pi / 4], "XYZ"))
    ts = Q.slerp(a, b, np.array([0.0, 0.25, 1.5]))
    assert ts.shape == (3, 4)
    np.testing.assert_allclose(Q.angle(ts), [0, np.pi / 8, 3 * np.pi / 4], atol=1e-14)


@given(unit_quats, unit_quats)
def test_half_slerp_is_normalised_sum(a, b):
    from mocapflow.quaternion import _half_slerp
    np.testing.assert_allclose(_half_slerp(a, b), Q.slerp(a, b, 0.5), atol=1e-10)


def test_squad_interpolates_key_frames_and_reduces_to_slerp():
    rng = np.random.default_rng(5)
    q0, q1, s0, s1 = Q.canonicalize(random_unit(rng, (4,)))
    np.testing.assert_allclose(Q.squad(q0, q1, s0, s1, 0.0), q0, atol=1e-14)
    assert same_rotation(Q.squad(q0, q1, s0, s1, 1.0), q1)
    # with the key frames as their own control points squad is slerp
    np.testing.assert_allclose(Q.squad(q0, q1, q0, q1, 0.3), Q.slerp(q0, q1, 0.3), atol=1e-14)


def test_control_points_of_uniform_rotation_are_the_samples():
    # constant angular velocity: the two tangents cancel exactly
    q = Q.from_euler(np.c_[np.linspace(0, 2, 12), np.zeros((12, 2))], "ZXY")
    np.testing.assert_allclose(Q.control_points(q), q, atol=1e-14)


def test_control_points_formula():
    rng = np.random.default_rng(6)
    q = Q.make_continuous(Q.normalize(np.cumsum(rng.normal(scale=0.2, size=(6, 4)), axis=0) + [3, 0, 0, 0]))
    s = Q.control_points(q)
    i = 2
    inv = Q.conjugate(q[i])
    t1 = Q.log(Q.canonicalize(Q.multiply(inv, q[i + 1])))
    t2 = Q.log(Q.canonicalize(Q.multiply(inv, q[i - 1])))
    np.testing.assert_allclose(s[i], Q.multiply(q[i], Q.exp(-(t1 + t2) / 4)), atol=1e-15)
    np.testing.assert_allclose(s[0], q[0], atol=1e-14)  # geodesic extension at the ends


def test_make_continuous_removes_flips_keeps_rotations():
    q = Q.from_euler(np.c_[np.linspace(0, 3, 30), np.zeros((30, 2))], "ZXY")
    flipped = q.copy()
    flipped[[3, 4, 10, 29]] *= -1
    fixed = Q.make_continuous(flipped)
    assert np.all(np.sum(fixed[1:] * fixed[:-1], axis=-1) > 0)
    np.testing.assert_allclose(fixed, q, atol=1e-15)
    batch = np.stack([flipped, -flipped])
    out = Q.make_continuous(batch)
    np.testing.assert_allclose(out[0], q, atol=1e-15)
    np.testing.assert_allclose(out[1], -q, atol=1e-15)


def test_matrix_and_rotvec_round_trips():
    rng = np.random.default_rng(7)
    q = Q.canonicalize(random_unit(rng, (3, 5)))
    np.testing.assert_allclose(Q.from_matrix(Q.to_matrix(q)), q, atol=1e-14)
    np.testing.assert_allclose(Q.from_rotvec(Q.to_rotvec(q)), q, atol=1e-14)
    np.testing.assert_allclose(Q.to_rotvec(q), Rotation.from_quat(q.reshape(-1, 4), scalar_first=True)
                               .as_rotvec().reshape(3, 5, 3), atol=1e-13)
    np.testing.assert_allclose(Q.to_rotvec(q, degrees=True), np.rad2deg(Q.to_rotvec(q)))


def test_rotate_vectors():
    q = Q.from_euler([0, 0, 90], "XYZ", degrees=True)
    np.testing.assert_allclose(Q.rotate(q, [1.0, 0, 0]), [0, 1, 0], atol=1e-15)
    rng = np.random.default_rng(8)
    qs, v = random_unit(rng, (10,)), rng.normal(size=(10, 3))
    np.testing.assert_allclose(Q.rotate(qs, v), np.einsum("nij,nj->ni", Q.to_matrix(qs), v), atol=1e-13)


@pytest.mark.parametrize("func", [Q.log, Q.to_euler, Q.to_matrix, Q.to_rotvec, Q.control_points, Q.angle])
def test_nan_and_non_unit_inputs_name_the_sample(func):
    q = Q.identity((2, 5))
    q[1, 3] = np.nan
    args = (q, "XYZ") if func is Q.to_euler else (q,)
    with pytest.raises(ParameterError, match=r"sample \(1, 3\) is NaN"):
        func(*args)
    q = Q.identity((6,))
    q[4] *= 1.01
    args = (q, "XYZ") if func is Q.to_euler else (q,)
    with pytest.raises(ParameterError, match=r"sample 4 is not unit"):
        func(*args)


def test_normalize_documents_that_it_normalises_but_rejects_zero():
    np.testing.assert_allclose(Q.normalize([2.0, 0, 0, 0]), [1, 0, 0, 0])
    with pytest.raises(ParameterError, match="sample 1"):
        Q.normalize([[1.0, 0, 0, 0], [0, 0, 0, 0]])


@pytest.mark.parametrize("bad", [np.zeros((3, 3)), np.zeros(()), "abc", [[1, 2], [3, 4]]])
def test_wrong_shapes_are_parameter_errors(bad):
    with pytest.raises(ParameterError, match=r"shape|numeric"):
        Q.multiply(bad, Q.identity())


@pytest.mark.parametrize("seq", ["XYZW", "XXY", "XyZ", "ABC", "", 3])
def test_bad_euler_sequences(seq):
    with pytest.raises(ParameterError, match="Euler sequence"):
        Q.from_euler([0.0, 0, 0], seq)


def test_all_twelve_sequences_are_accepted_in_both_cases():
    names = {"".join(p) for p in itertools.product("XYZ", repeat=3) if p[0] != p[1] and p[1] != p[2]}
    assert names == set(TAIT_BRYAN + PROPER)
    for s in ALL_SEQUENCES:
        Q.from_euler([0.1, 0.2, 0.3], s)

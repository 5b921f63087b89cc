"""Channel: interpolation, extrapolation, resample, slice, gaps."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from hypothesis import given, strategies as st
from hypothesis.extra import numpy as hnp

from mocapflow import quaternion as Q
from mocapflow.data import QuaternionChannel, ScalarChannel, TypeRegistry, VectorChannel
from mocapflow.errors import ParameterError


def ramp(n=5, rate=10.0):
    return ScalarChannel(np.arange(n, dtype=float), rate=rate, name="r", unit="m")


def test_registered_types_and_parents():
    types = TypeRegistry()
    assert types.by_name("mocapflow.QuaternionChannel").parent == "mocapflow.Channel"
    assert types.by_name("mocapflow.VectorChannel").parent == "mocapflow.Channel"
    assert types.by_name("mocapflow.ScalarChannel").cls is ScalarChannel
    for name in ["Skeleton", "Motion", "Markers", "Analogs", "Recording", "Events"]:
        assert f"mocapflow.{name}" in types


def test_uniform_times_and_duration():
    c = ScalarChannel(np.zeros(5), rate=100, start=0.5)
    np.testing.assert_allclose(c.times, [0.5, 0.51, 0.52, 0.53, 0.54])
    assert c.duration == pytest.approx(0.04)
    assert c.uniform


def test_explicit_times():
    c = ScalarChannel([0.0, 10.0, 30.0], times=[0.0, 1.0, 3.0])
    np.testing.assert_allclose(c.at([0.5, 2.0, 3.0]), [5.0, 20.0, 30.0])
    assert not c.uniform and c.rate is None


@pytest.mark.parametrize("kwargs", [dict(), dict(rate=10, times=[0, 1, 2, 3, 4]), dict(rate=0),
                                    dict(rate=-1), dict(times=[0, 2, 1, 3, 4]), dict(times=[0, 1])])
def test_bad_construction(kwargs):
    with pytest.raises(ParameterError):
        ScalarChannel(np.zeros(5), **kwargs)


def test_shapes_checked():
    with pytest.raises(ParameterError, match=r"\(N, 3\)"):
        VectorChannel(np.zeros((4, 2)), rate=1)
    with pytest.raises(ParameterError, match=r"\(N, 4\)"):
        QuaternionChannel(np.zeros((4, 3)), rate=1)


def test_nearest_linear_cubic():
    c = ramp()
    np.testing.assert_allclose(c.at([0.04, 0.06, 0.4], "nearest"), [0, 1, 4])
    np.testing.assert_allclose(c.at([0.05, 0.25], "linear"), [0.5, 2.5])
    sq = ScalarChannel(np.arange(6.0) ** 2, rate=1)
    np.testing.assert_allclose(sq.at([0.5, 2.5, 4.5], "cubic"), [0.25, 6.25, 20.25], atol=1e-12)
    assert c.at(0.25) == pytest.approx(2.5)  # scalar time -> scalar value


def test_extrapolation_modes():
    c = ramp()
    t = [-0.1, 0.5]
    np.testing.assert_allclose(c.at(t, extrapolation="hold"), [0, 4])
    np.testing.assert_allclose(c.at(t, extrapolation="linear"), [-1, 5])
    assert np.isnan(c.at(t, extrapolation="nan")).all()
    with pytest.raises(ParameterError, match="outside"):
        c.at(t, extrapolation="error")
    # periodic: period N/rate = 0.5 s; 0.5 -> sample 0, 0.6 -> 1, -0.1 -> 0.4 -> 4
    np.testing.assert_allclose(c.at([0.5, 0.6, -0.1], extrapolation="periodic"), [0, 1, 4])
    # between the last sample and the wrap-around: halfway from 4 back to 0
    assert c.at(0.45, extrapolation="periodic") == pytest.approx(2.0)


def test_bad_methods():
    c = ramp()
    with pytest.raises(ParameterError, match="interpolation must be one of"):
        c.at(0.1, interpolation="slerp")
    with pytest.raises(ParameterError, match="extrapolation must be one of"):
        c.at(0.1, extrapolation="mirror")
    with pytest.raises(ParameterError):
        c.resample(0)


def test_nan_gaps_stay_nan_unless_filled():
    c = ScalarChannel([0.0, 1.0, np.nan, 3.0, 4.0], rate=10)
    out = c.at([0.1, 0.15, 0.2, 0.25, 0.3], "linear")
    assert out[0] == 1 and out[4] == 3 and np.isnan(out[1:4]).all()
    assert np.isnan(c.at([0.15, 0.25], "cubic")).all()
    assert np.isnan(c.resample(20).values[3:6]).all()
    filled = c.fill_gaps("linear")
    np.testing.assert_allclose(filled.values, [0, 1, 2, 3, 4])
    assert np.isnan(c.values[2])  # original untouched
    assert c.gaps() == [(0.2, 0.2)]


def test_fill_gaps_keeps_leading_trailing_and_long_gaps():
    c = ScalarChannel([np.nan, 1.0, np.nan, np.nan, np.nan, 5.0, 6, np.nan, 8, np.nan], rate=1)
    f = c.fill_gaps("linear", max_gap=2.5)
    assert np.isnan(f.values[0]) and np.isnan(f.values[-1])
    assert np.isnan(f.values[2:5]).all()  # gap spans 4 s between valid samples
    assert f.values[7] == pytest.approx(7)


def test_resample_and_slice():
    c = ramp(11, rate=10)
    r = c.resample(20)
    assert len(r) == 21 and r.rate == 20
    np.testing.assert_allclose(r.values, np.arange(21) / 2)
    s = c.slice(0.2, 0.5)
    assert s.start == pytest.approx(0.2) and len(s) == 4
    np.testing.assert_allclose(s.values, [2, 3, 4, 5])
    assert c[::2].rate == 5
    e = ScalarChannel([0.0, 1, 2], times=[0, 1, 3]).slice(0.5, 3)
    np.testing.assert_allclose(e.times, [1, 3])


def test_vector_channel_linear():
    v = VectorChannel(np.array([[0, 0, 0], [2, 4, 6.0]]), rate=1)
    np.testing.assert_allclose(v.at([0.5]), [[1, 2, 3]])


def test_pickle_roundtrip():
    c = ramp()
    assert pickle.loads(pickle.dumps(c)) == c


# ------------------------------------------------------------------ quaternions
def qz(angles):
    a = np.asarray(angles, float)
    return Q.from_euler(np.stack([a, 0 * a, 0 * a], -1), "ZXY")


def angle_z(q):
    return 2 * np.arctan2(q[..., 3], q[..., 0])


def test_quaternion_slerp_squad_linear_extrapolation():
    c = QuaternionChannel(qz(np.linspace(0, 1, 6)), rate=10)
    for m in ("slerp", "squad", "linear", "cubic"):
        out = c.at([0.05, 0.25], m)
        np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1, atol=1e-12)
        # slerp and squad follow the constant-rate arc exactly; component-wise methods nearly
        np.testing.assert_allclose(angle_z(out), [0.1, 0.5], atol=1e-9 if m in ("slerp", "squad") else 1e-5)
    np.testing.assert_allclose(angle_z(c.at([-0.1, 0.6], "slerp", "linear")), [-0.2, 1.2], atol=1e-12)
    np.testing.assert_allclose(angle_z(c.at([-0.1, 0.6], "slerp", "hold")), [0, 1.0], atol=1e-12)


def test_quaternion_sign_flip_is_harmless():
    q = qz(np.linspace(0, 1, 11))
    flipped = q.copy()
    flipped[5] *= -1
    a = QuaternionChannel(q, rate=10).at(np.linspace(0, 1, 41), "squad")
    b = QuaternionChannel(flipped, rate=10).at(np.linspace(0, 1, 41), "squad")
    d = np.abs(np.einsum("ij,ij->i", a, b))
    np.testing.assert_allclose(d, 1, atol=1e-12)


def test_quaternion_gap_and_fill():
    q = qz(np.linspace(0, 1, 6))
    q[2] = np.nan
    c = QuaternionChannel(q, rate=10)
    assert np.isnan(c.at(0.15, "slerp")).all() and np.isnan(c.at(0.25, "squad")).all()
    np.testing.assert_allclose(angle_z(c.at(0.1, "squad")), 0.2, atol=1e-12)
    f = c.fill_gaps("slerp")
    np.testing.assert_allclose(angle_z(f.values), np.linspace(0, 1, 6), atol=1e-12)


def test_quaternion_euler_roundtrip():
    ang = np.array([[0.1, 0.2, 0.3], [-0.5, 0.4, 1.2]])
    c = QuaternionChannel.from_euler(ang, "ZXY", rate=1)
    np.testing.assert_allclose(c.euler("ZXY"), ang, atol=1e-12)


# ------------------------------------------------------------------ properties
@given(values=hnp.arrays(np.float64, st.integers(2, 30), elements=st.floats(-1e3, 1e3)),
       rate=st.floats(0.5, 500), start=st.floats(-10, 10), frac=st.floats(0, 1))
def test_linear_interpolation_properties(values, rate, start, frac):
    c = ScalarChannel(values, rate=rate, start=start)
    # exact at the samples
    np.testing.assert_allclose(c.at(c.times, "linear"), values, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(c.at(c.times, "nearest"), values)
    # bounded by the neighbouring samples
    i = int(frac * (len(values) - 2))
    t = c.times[i] + frac / rate
    v = c.at(t, "linear")
    lo, hi = sorted((values[i], values[i + 1]))
    assert lo - 1e-6 <= v <= hi + 1e-6
    # hold extrapolation equals the end values
    assert c.at(c.end + 1.0) == values[-1] and c.at(c.start - 1.0) == values[0]


@given(values=hnp.arrays(np.float64, st.integers(4, 30), elements=st.floats(-100, 100)),
       t=st.lists(st.floats(0, 1), min_size=1, max_size=10))
def test_cubic_matches_linear_on_lines_and_stays_within_extrapolation(values, t):
    n = values.size
    line = ScalarChannel(3.0 * np.arange(n) - 2.0, rate=1)
    tt = np.asarray(t) * (n - 1)
    np.testing.assert_allclose(line.at(tt, "cubic"), 3 * tt - 2, atol=1e-9)
    c = ScalarChannel(values, rate=1)
    assert np.isfinite(c.at(tt, "cubic")).all()
    assert np.isfinite(c.at(tt - n, "linear", "periodic")).all()


@given(angles=hnp.arrays(np.float64, st.tuples(st.integers(2, 12), st.just(3)), elements=st.floats(-3, 3)),
       frac=st.floats(0, 1))
def test_slerp_properties(angles, frac):
    q = Q.from_euler(angles, "ZXY")
    c = QuaternionChannel(q, rate=10)
    out = c.at(c.times, "slerp")
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", out, q)), 1, atol=1e-9)
    # interpolant lies on the arc: angle to neighbours adds up
    i = int(frac * (len(q) - 2))
    m = c.at(c.times[i] + frac / 10, "slerp")
    def ang(a, b):
        return 2 * np.arccos(np.clip(abs(np.dot(a, b)), 0, 1))
    assert ang(q[i], m) + ang(m, q[i + 1]) == pytest.approx(ang(q[i], q[i + 1]), abs=1e-6)
    s = c.at(c.times[i] + frac / 10, "squad")
    assert np.linalg.norm(s) == pytest.approx(1, abs=1e-9)


@given(values=hnp.arrays(np.float64, st.integers(2, 40), elements=st.floats(-1e3, 1e3)),
       rate=st.floats(1, 1000), start=st.floats(-5, 5), k=st.integers(1, 4))
def test_resample_same_rate_and_decimation_properties(values, rate, start, k):
    c = ScalarChannel(values, rate=rate, start=start)
    same = c.resample(rate)
    assert len(same) == len(c) and not np.isnan(same.values).any()
    np.testing.assert_allclose(same.values, values, rtol=1e-9, atol=1e-6)
    sub = c[::k]
    np.testing.assert_allclose(sub.at(sub.times), values[::k], rtol=1e-9, atol=1e-6)


def test_cubic_and_gap_filling_use_time_not_index():
    t = np.array([0.0, 1.0, 3.0, 4.0, 7.0, 8.0])
    c = ScalarChannel(t ** 2, times=t)
    np.testing.assert_allclose(c.at([2.0, 5.5], "cubic"), [4.0, 30.25], atol=1e-9)
    g = ScalarChannel(np.where(t == 3.0, np.nan, t ** 2), times=t).fill_gaps("cubic")
    assert g.values[2] == pytest.approx(9.0)
    lin = ScalarChannel(np.where(t == 4.0, np.nan, 2 * t), times=t).fill_gaps("linear")
    assert lin.values[3] == pytest.approx(8.0)

"""Distances, compression (with its byte stream), denoising, noise and baselines."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mocapflow import analysis as A
from mocapflow import lifting as L
from mocapflow import quaternion as Q
from mocapflow.cli.demo import synthetic_knee
from mocapflow.errors import FormatError, ParameterError


@pytest.fixture(scope="module")
def knee():
    return synthetic_knee(512)


# ---------------------------------------------------------------- distances
def test_distance_is_half_angle_sign_invariant_and_accurate_near_zero():
    a = Q.identity()
    for angle in (1e-12, 1e-8, 1e-4, 0.5, np.pi):
        b = Q.from_euler([angle, 0, 0], "XYZ")
        assert A.distance(a, b) == pytest.approx(angle / 2, rel=1e-12)
        assert A.distance(a, -b) == pytest.approx(angle / 2, rel=1e-12)
    assert A.distance(a, a) == 0.0


@given(st.floats(-3, 3), st.floats(-1.5, 1.5), st.floats(-3, 3))
def test_distance_matches_arccos_form_away_from_zero(z, x, y):
    a = Q.from_euler([z, x, y], "ZXY")
    b = Q.from_euler([0.3, -0.2, 0.5], "ZXY")
    ref = np.arccos(min(1.0, abs(float(np.dot(a, b)))))
    assert float(A.distance(a, b)) == pytest.approx(ref, abs=1e-7)


def test_signal_distances(knee):
    other = Q.multiply(knee, Q.from_euler([0.02, 0, 0], "XYZ"))  # a constant 0.02 rad offset
    assert A.sum_distance(knee, other) == pytest.approx(512 * 0.01, rel=1e-9)
    assert A.signal_distance(knee, other) == pytest.approx(0.01 ** 2, rel=1e-9)
    batch = np.stack([knee, other])
    np.testing.assert_allclose(A.sum_distance(batch, np.stack([knee, knee])), [0, 5.12], atol=1e-9)
    with pytest.raises(ParameterError, match="match"):
        A.signal_distance(knee, knee[:10])


# ---------------------------------------------------------------- noise
def test_euler_noise_is_seeded_and_has_the_right_spread(knee):
    a = A.add_euler_noise(knee, 2.0, "ZXY", seed=4)
    np.testing.assert_array_equal(a, A.add_euler_noise(knee, 2.0, "ZXY", seed=4))
    assert not np.array_equal(a, A.add_euler_noise(knee, 2.0, "ZXY", seed=5))
    diff = Q.to_euler(a, "ZXY", degrees=True) - Q.to_euler(knee, "ZXY", degrees=True)
    assert np.std(diff) == pytest.approx(2.0, rel=0.08)
    assert abs(np.mean(diff)) < 0.2
    np.testing.assert_array_equal(A.add_euler_noise(knee, 0.0, seed=1), Q.make_continuous(
        Q.from_euler(Q.to_euler(knee, "ZXY", degrees=True), "ZXY", degrees=True)))
    with pytest.raises(ParameterError, match="sigma_deg"):
        A.add_euler_noise(knee, -1.0)


# ---------------------------------------------------------------- denoising
def test_hard_threshold_follows_eq8_exactly():
    dec = L.forward(Q.make_continuous(Q.normalize(np.random.default_rng(0).normal(size=(64, 4)))))
    threshold = float(np.rad2deg(np.median(A.denoising.detail_angles(dec.details[5]))))
    out = A.threshold_details(dec, threshold, [5, 4], "hard")
    for lv in (5, 4):
        a = dec.details[lv][:, 0]
        v = np.arccos(a) / np.pi
        alpha = threshold / 360
        keep = (alpha < v) & (v < 1 - alpha)
        assert 0 < keep.sum() < keep.size
        np.testing.assert_array_equal(out.details[lv][keep], dec.details[lv][keep])
        np.testing.assert_array_equal(out.details[lv][~keep], Q.identity((int((~keep).sum()),)))
    np.testing.assert_array_equal(out.details[3], dec.details[3])


def test_soft_threshold_shrinks_kept_angles_by_the_threshold():
    dec = L.forward(Q.make_continuous(Q.normalize(np.random.default_rng(1).normal(size=(64, 4)))))
    soft = A.threshold_details(dec, 20.0, [5], "soft")
    phi = A.denoising.detail_angles(dec.details[5])
    kept = phi > np.deg2rad(20)
    np.testing.assert_allclose(A.denoising.detail_angles(soft.details[5])[kept],
                               phi[kept] - np.deg2rad(20), atol=1e-12)
    np.testing.assert_allclose(soft.details[5][~kept], Q.identity((int((~kept).sum()),)))


def test_zero_threshold_keeps_everything(knee):
    np.testing.assert_allclose(A.distance(A.denoise(knee, 0.0), knee), 0, atol=1e-12)


@pytest.mark.parametrize("kwargs", [dict(threshold_deg=2.0), dict(threshold_deg=2.0, mode="soft"),
                                    dict(threshold_deg="universal"), dict(threshold_deg="level"),
                                    dict(threshold_deg=2.0, shifts=4),
                                    dict(threshold_deg=2.0, update="symmetric")])
def test_denoising_brings_a_noisy_signal_closer(knee, kwargs):
    noisy = A.add_euler_noise(knee, 0.5, "ZXY", seed=0)
    den = A.denoise(noisy, levels=[6, 7, 8], **kwargs)
    assert den.shape == knee.shape
    assert A.sum_distance(knee, den) < 0.8 * A.sum_distance(knee, noisy)


def test_universal_threshold_tracks_the_noise_level(knee):
    t = [A.universal_threshold_deg(L.forward(A.add_euler_noise(knee, s, "ZXY", seed=2), 1)) for s in (1, 4)]
    assert 3.0 < t[1] / t[0] < 5.0


@pytest.mark.parametrize("kwargs, match", [
    (dict(threshold_deg=-1), "threshold_deg"), (dict(threshold_deg=float("nan")), "threshold_deg"),
    (dict(mode="medium"), "mode"), (dict(levels=[9]), "detail levels"), (dict(levels=[]), "at least one"),
    (dict(shifts=0), "shifts"), (dict(threshold_deg="magic"), "universal"), (dict(update="x"), "update"),
])
def test_denoise_bad_parameters(knee, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        A.denoise(knee, **kwargs)


# ---------------------------------------------------------------- compression
def test_dropping_levels_counts_and_error_grow(knee):
    errors = []
    for drop, share in (((8,), 0.5), ((7, 8), 0.25), ((6, 7, 8), 0.125)):
        c = A.compress(knee, drop)
        assert float(c.kept_share) == pytest.approx(share)
        for lv in drop:
            np.testing.assert_array_equal(c.decomposition.details[lv], Q.identity((512 >> (9 - lv),)))
        errors.append(float(A.sum_distance(knee, A.decompress(c))))
    assert 0 < errors[0] < errors[1] < errors[2]


def test_keep_k_largest_details(knee):
    noisy = A.add_euler_noise(knee, 1.0, seed=3)
    c = A.compress(noisy, None, keep=40)
    assert int(c.n_kept) == 40
    dec = L.forward(noisy)
    all_angles = np.concatenate([A.denoising.detail_angles(dec.details[lv]) for lv in dec.levels])
    kept_angles = np.concatenate([A.denoising.detail_angles(dec.details[lv])[c.kept[lv]] for lv in dec.levels])
    assert np.min(kept_angles) >= np.sort(all_angles)[-40] - 1e-15
    # keeping more never hurts
    d = [float(A.sum_distance(noisy, A.decompress(A.compress(noisy, None, keep=k)))) for k in (10, 100, 511)]
    assert d[0] > d[1] > d[2] and d[2] < 1e-9


def test_byte_stream_round_trip_and_size(knee):
    c = A.compress(knee, (7, 8))
    for codec in A.compression.CODECS:
        data = A.encode(c, precision_deg=0.01, codec=codec)
        back = A.decode(data)
        assert back.decomposition.length == 512 and back.decomposition.levels == c.decomposition.levels
        for lv in back.kept:
            np.testing.assert_array_equal(back.kept[lv], c.kept[lv])
        rec = A.decompress(data)
        # quantisation adds at most √3·0.01°/2 of rotation per coefficient, and errors stay small
        assert np.max(2 * A.distance(rec, A.decompress(c))) < np.deg2rad(0.2)
    assert len(A.encode(c)) < 0.35 * 512 * 4 * 8   # well below the raw float64 quaternions
    assert len(A.encode(A.compress(knee, (6, 7, 8)))) < len(A.encode(c))
    assert len(A.encode(c, precision_deg=0.1)) < len(A.encode(c, precision_deg=0.001))


def test_byte_stream_batch(knee):
    batch = np.stack([knee, A.add_euler_noise(knee, 1.0, seed=1)])
    c = A.compress(batch, (8,), keep=30)
    rec = A.decompress(A.encode(c))
    assert rec.shape == batch.shape
    np.testing.assert_array_equal(c.n_kept, [30, 30])


def test_corrupt_streams_are_format_errors(knee):
    data = A.encode(A.compress(knee, (8,)))
    with pytest.raises(FormatError, match="magic"):
        A.decode(b"XXXX" + data[4:])
    with pytest.raises(FormatError, match="corrupt"):
        A.decode(data[:-10])


def test_compress_bad_parameters(knee):
    with pytest.raises(ParameterError, match="cannot drop levels"):
        A.compress(knee, (9,))
    with pytest.raises(ParameterError, match="keep"):
        A.compress(knee, None, keep=-2)
    with pytest.raises(ParameterError, match="precision_deg"):
        A.encode(A.compress(knee), precision_deg=0)


# ---------------------------------------------------------------- baselines
def test_dwt_euler_denoise_and_butterworth_reduce_noise(knee):
    noisy = A.add_euler_noise(knee, 2.0, "ZXY", seed=0)
    base = float(A.sum_distance(knee, noisy))
    assert A.sum_distance(knee, A.dwt_euler_denoise(noisy, "ZXY", 2.0, (6, 7, 8))) < base
    assert A.sum_distance(knee, A.butterworth_euler(noisy, 6.0, 100.0, "ZXY")) < 0.6 * base
    assert A.sum_distance(knee, A.tangent_lowpass(noisy, 6.0, 100.0)) < 0.6 * base


def test_dwt_euler_compress_counts(knee):
    out = A.dwt_euler_compress(knee, "ZXY", (8,))
    assert out.signal.shape == knee.shape
    assert out.kept < out.total
    assert float(A.sum_distance(knee, out.signal)) < 0.5
    small = A.dwt_euler_compress(knee, "ZXY", None, keep=60)
    large = A.dwt_euler_compress(knee, "ZXY", None, keep=600)
    approx = small.total - (large.total - large.kept) - 600  # scalar approximation coefficients
    assert small.kept == approx + 60 and large.kept == approx + 600
    assert A.sum_distance(knee, large.signal) < A.sum_distance(knee, small.signal)


def test_butterworth_is_rotation_correct_only_in_tangent_space():
    # a rotation about an axis near the gimbal-lock pose: Euler filtering distorts it,
    # tangent-space filtering does not (both on a noise-free signal)
    n, rate = 400, 100.0
    t = np.arange(n) / rate
    q = Q.from_euler(np.c_[0.3 * np.sin(2 * np.pi * t), np.full(n, np.deg2rad(89.5)) + 0.02 * np.sin(
        2 * np.pi * t), 0.3 * np.cos(2 * np.pi * t)], "ZXY")
    euler = float(A.sum_distance(q, A.butterworth_euler(q, 6.0, rate, "ZXY")))
    tangent = float(A.sum_distance(q, A.tangent_lowpass(q, 6.0, rate)))
    assert tangent < euler


@pytest.mark.parametrize("call, match", [
    (lambda q: A.butterworth_euler(q, 80.0, 100.0, "ZXY"), "Nyquist"),
    (lambda q: A.butterworth_euler(q, 6.0, -1.0, "ZXY"), "rate_hz"),
    (lambda q: A.dwt_euler_denoise(q, "ZXY", 2.0, (9,)), "detail levels"),
    (lambda q: A.dwt_euler_denoise(q, "ZXY", 2.0, (8,), wavelet="nope"), "wavelet"),
    (lambda q: A.butterworth_euler(q[:5], 6.0, 100.0, "ZXY"), "too short"),
])
def test_baseline_bad_parameters(knee, call, match):
    with pytest.raises(ParameterError, match=match):
        call(knee)

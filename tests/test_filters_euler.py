"""The Euler-angle Butterworth baseline on rotations with missing samples (NaN rows)."""

from __future__ import annotations

import numpy as np
import pytest

from mocapflow import analysis as A
from mocapflow import io
from mocapflow.errors import ParameterError

pytestmark = pytest.mark.shared_data


@pytest.fixture(scope="module")
def walk(shared_data):
    """CMU walk 12_01 (120 Hz): every joint's rotations, (31, 524, 4), and the rate."""
    motion = io.read(shared_data / "bvh" / "cmu_12_01_walk.bvh").motion
    return motion.rotations, motion.rate


def test_nan_rows_stay_gaps_and_each_run_is_filtered_on_its_own(walk):
    q, rate = walk
    knee = q[3]  # LeftLeg
    gappy = knee.copy()
    gappy[200:230] = np.nan
    gappy[400, 2] = np.nan  # one NaN component makes its row missing
    out = A.butterworth_euler(gappy, 6.0, rate, "ZXY")
    missing = np.zeros(len(knee), bool)
    missing[200:230] = missing[400] = True
    assert np.array_equal(np.isnan(out).any(axis=1), missing)
    assert np.isnan(out[missing]).all()
    for a, b in ((0, 200), (230, 400), (401, len(knee))):
        alone = A.butterworth_euler(knee[a:b], 6.0, rate, "ZXY")
        np.testing.assert_allclose(np.abs(np.sum(out[a:b] * alone, axis=1)), 1.0, atol=1e-12)
    # the filter still does its job on each run: most of the added noise removed
    noisy = A.add_euler_noise(knee, 2.0, "ZXY", seed=1)
    noisy[200:230] = np.nan
    smooth = A.butterworth_euler(noisy, 6.0, rate, "ZXY")
    ok = ~np.isnan(smooth).any(axis=1)
    assert A.sum_distance(knee[ok], smooth[ok]) < 0.6 * A.sum_distance(knee[ok], noisy[ok])


def test_every_joint_at_once_with_gaps_on_some(walk):
    q, rate = walk
    gappy = q.copy()
    gappy[[3, 8], 100:110] = np.nan
    out = A.butterworth_euler(gappy, 6.0, rate, "ZXY")
    assert out.shape == q.shape
    assert np.array_equal(np.isnan(out).any(axis=-1), np.isnan(gappy).any(axis=-1))
    whole = A.butterworth_euler(q[0], 6.0, rate, "ZXY")  # a joint without gaps is filtered as before
    np.testing.assert_allclose(out[0], whole, atol=1e-12)


def test_parameters_are_checked_with_gaps_too(walk):
    q, rate = walk
    gappy = q[3].copy()
    gappy[10:20] = np.nan
    with pytest.raises(ParameterError, match="Nyquist"):
        A.butterworth_euler(gappy, rate, rate, "ZXY")
    with pytest.raises(ParameterError, match="order"):
        A.butterworth_euler(gappy, 6.0, rate, "ZXY", order=9)

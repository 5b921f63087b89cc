"""The NaN-aware low-pass against scipy's sosfiltfilt run by run, on a real walk's gaps."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from mocapflow import io
from mocapflow.analysis import filters as F

pytestmark = pytest.mark.shared_data


@pytest.mark.parametrize("order, cutoff", [(4, 6.0), (2, 12.0), (8, 3.0)])
def test_every_run_of_a_gappy_walk_is_scipys_sosfiltfilt_of_that_run(shared_data, order, cutoff):
    m = io.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d").markers  # 100 Hz, 35 % of samples missing
    x = m.positions
    got = F.lowpass(x, rate=m.rate, cutoff_hz=cutoff, order=order)
    sos = signal.butter(order // 2, cutoff / (2 ** 0.5 - 1) ** (1 / order), fs=m.rate, output="sos")
    taps = 2 * len(sos) + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum())
    flat, out = x.reshape(len(x), -1), got.reshape(len(x), -1)
    runs = 0
    for j in range(flat.shape[1]):
        for a, b in F.valid_runs(flat[:, j]):
            want = signal.sosfiltfilt(sos, flat[a:b, j], padlen=min(3 * taps, b - a - 1))
            np.testing.assert_allclose(out[a:b, j], want, rtol=0, atol=1e-9)
            runs += 1
    assert runs > flat.shape[1]  # the walk has gaps: more runs than columns
    assert np.array_equal(np.isnan(got), np.isnan(x))

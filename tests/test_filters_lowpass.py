"""The NaN-aware low-pass against scipy's sosfiltfilt run by run: a real walk's gaps, and any shape,
memory layout and pattern of gaps (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy import signal

from mocapflow import io
from mocapflow.analysis import filters as F


def runs_by_scipy(x, sos):
    """Each column's runs of finite samples through ``sosfiltfilt`` one at a time; NaN elsewhere."""
    taps = 2 * len(sos) + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum())
    flat = x.reshape(len(x), -1)
    out = np.full(flat.shape, np.nan)
    for j in range(flat.shape[1]):
        for a, b in F.valid_runs(flat[:, j]):
            out[a:b, j] = signal.sosfiltfilt(sos, flat[a:b, j], padlen=min(3 * taps, b - a - 1))
    return out.reshape(x.shape)


@pytest.mark.shared_data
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
            np.testing.assert_array_equal(out[a:b, j], want)  # the same arithmetic
            runs += 1
    assert runs > flat.shape[1]  # the walk has gaps: more runs than columns
    assert np.array_equal(np.isnan(got), np.isnan(x))


shapes = st.tuples(st.integers(1, 80), st.lists(st.integers(1, 3), max_size=2)).map(lambda s: (s[0], *s[1]))
signals = hnp.arrays(np.float64, shapes, elements=st.floats(-1e3, 1e3, allow_nan=False, width=32) | st.just(np.nan))


@given(signals, st.sampled_from([2, 4, 6]), st.booleans())
def test_any_shape_layout_and_gaps_are_filtered_run_by_run_as_scipy_does(x, order, markers_first):
    if markers_first and x.ndim > 1:  # laid out as ezc3d lays points out: time not outermost
        x = np.ascontiguousarray(np.moveaxis(x, 0, -1)).transpose((x.ndim - 1,) + tuple(range(x.ndim - 1)))
    got = F.lowpass(x, rate=100.0, cutoff_hz=10.0, order=order)
    sos = signal.butter(order // 2, 10.0 / (2 ** 0.5 - 1) ** (1 / order), fs=100.0, output="sos")
    assert got.shape == x.shape
    np.testing.assert_array_equal(got, runs_by_scipy(x, sos))


@pytest.mark.parametrize("shape", [(0,), (0, 3), (10, 0)])
def test_an_empty_signal_comes_back_empty(shape):
    assert F.lowpass(np.zeros(shape), rate=100.0, cutoff_hz=10.0).shape == shape

"""The GCV smoothing spline (mocapflow.analysis.spline): scipy's spline and an exact GCV minimum,
on random signals, the bundled samples and the shared walks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.interpolate import make_smoothing_spline
from scipy.optimize import brentq

from mocapflow import io, samples
from mocapflow.analysis import filters as F
from mocapflow.analysis import spline as S
from mocapflow.errors import ParameterError


def complete_columns(path, frames: int | None = None) -> tuple[np.ndarray, float]:
    """The coordinates (mm) of a recording's markers seen on 90 % of its frames, over the longest
    stretch of frames where all of them are seen (at most ``frames``), ``(n, k)``, and the rate."""
    m = io.read(path).markers
    flat = m.positions.reshape(m.positions.shape[0], -1)
    flat = flat[:, np.isfinite(flat).mean(axis=0) >= 0.9]
    a, b = max(F.valid_runs(np.where(np.isfinite(flat).all(axis=1), 0.0, np.nan)), key=lambda r: r[1] - r[0])
    return flat[a:b][:frames], m.rate


def dense_gcv(t: np.ndarray, y: np.ndarray, lam: float) -> np.ndarray:
    """GCV from scipy's own fit: its influence matrix ``A`` is the fit of the identity's columns."""
    n = t.size
    a = make_smoothing_spline(t, np.eye(n), lam=lam)(t)
    r = y - a @ y
    return n * (r * r).sum(axis=0) / (n - np.trace(a)) ** 2


def scipy_choice(t: np.ndarray, y: np.ndarray) -> float:
    """The ``lam`` scipy's GCV search chose for ``y`` (1-D): its fit's residual sum of squares
    grows with ``lam``, so the one ``lam`` with that sum is it."""
    rss = float(np.sum((y - make_smoothing_spline(t, y)(t)) ** 2))
    h = t[1] - t[0]

    def gap(log_lam: float) -> float:
        return float(np.sum((y - S.smooth(y, spacing=h, lam=10.0 ** log_lam)[0]) ** 2)) - rss

    return 10.0 ** brentq(gap, -16.0, 4.0, xtol=1e-10)


def noisy(n: int, rate: float, seed: int, sd: float = 0.2) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    return np.sin(2 * np.pi * t * rate / 40) + 0.5 * np.cos(2 * np.pi * t * rate / 17) + rng.normal(0, sd, n)


# ----------------------------------------------------------------------------------------- scipy's spline
@pytest.mark.parametrize("lam", [1e-10, 1e-7, 1e-5, 1e-3, 0.1, 10.0])
def test_gcv_is_that_of_scipys_own_influence_matrix(lam):
    rate, n = 100.0, 60
    t = np.arange(n) / rate
    y = np.column_stack([noisy(n, rate, 0), noisy(n, rate, 1, sd=1.0), t ** 3])
    y = np.column_stack([y, complete_columns(samples.path("c3d/c3dorg_Eb015pi.c3d"), n)[0][:, :3]])
    np.testing.assert_allclose(S.gcv(y, spacing=1 / rate, lam=[lam])[0], dense_gcv(t, y, lam), rtol=1e-8)


@pytest.mark.parametrize("name, rate", [("c3d/c3dorg_Eb015pi.c3d", None), ("opensim/pyomeca_markers.trc", None),
                                        ("random", 20.0), ("random", 1000.0)])
@pytest.mark.parametrize("lam", [0.0, 1e-9, 1e-6, 1e-3, 1.0])
def test_the_fit_at_a_given_lam_is_scipys(name, rate, lam):
    if name == "random":
        y = np.column_stack([noisy(300, rate, s) for s in range(4)])
    else:
        y, rate = complete_columns(samples.path(name))
    t = np.arange(y.shape[0]) / rate
    f, lam_out = S.smooth(y, spacing=1 / rate, lam=lam)
    scale = np.abs(y).max()
    cond = 1 + 48 * lam * rate ** 3              # of either's banded system: eps * cond bounds both errors
    np.testing.assert_allclose(f, make_smoothing_spline(t, y, lam=lam)(t), rtol=0,
                               atol=scale * max(1e-9, 1e-16 * cond))
    np.testing.assert_allclose(lam_out, lam, rtol=1e-12)
    np.testing.assert_allclose(F.smooth_spline(y, rate=rate, lam=lam), f, rtol=0, atol=1e-12 * scale)


# ----------------------------------------------------------------------------------------- the GCV choice
@pytest.mark.parametrize("rate", [2.0, 10.0, 20.0])
def test_where_scipys_search_converges_the_choices_agree(rate):
    y = np.column_stack([noisy(150, rate, s) for s in range(3)])
    t = np.arange(150) / rate
    _, lam = S.smooth(y, spacing=1 / rate)
    for c in range(3):
        theirs = scipy_choice(t, y[:, c])
        assert lam[c] == pytest.approx(theirs, rel=0.005)
        ours_gcv, their_gcv = S.gcv(y[:, c], spacing=1 / rate, lam=[lam[c], theirs])[:, 0]
        assert ours_gcv <= their_gcv * (1 + 1e-7)


@pytest.mark.shared_data
@pytest.mark.parametrize("walk", ["qualisys_gait.c3d", "coda_ADemo1_pc_float.c3d", "vicon_PiG_Motion3_FF.c3d"])
def test_on_real_walks_the_gcv_is_the_minimum_and_no_worse_than_scipys(shared_data, walk):
    y, rate = complete_columns(shared_data / "c3d" / walk)
    h = 1 / rate
    _, lam = S.smooth(y, spacing=h)
    ours = S.gcv(y, spacing=h, lam=lam)[np.arange(lam.size), np.arange(lam.size)]
    # a fine grid over the whole search range, every column: none better than the choice
    grid = np.concatenate(([0.0], 10.0 ** np.arange(-4.0, 10.0 + 1e-9, 0.05))) * h ** 3
    assert (ours <= S.gcv(y, spacing=h, lam=grid).min(axis=0) * (1 + 1e-7)).all()   # 1e-7: refinement's end
    # where the minimum is inside the range, the grid's best lam is the choice (within its step)
    inner = np.flatnonzero(lam > 1e-3 * h ** 3)
    for c in inner[:: max(1, inner.size // 6)]:
        near = lam[c] * 10.0 ** np.linspace(-0.2, 0.2, 401)
        assert near[np.argmin(S.gcv(y[:, c], spacing=h, lam=near)[:, 0])] == pytest.approx(lam[c], rel=0.01)
    # scipy's search, on three columns (170 ms each): never a better GCV
    t = np.arange(y.shape[0]) * h
    for c in np.linspace(0, y.shape[1] - 1, 3).astype(int):
        theirs = scipy_choice(t, y[:, c])
        assert ours[c] <= S.gcv(y[:, c], spacing=h, lam=[theirs])[0, 0] * (1 + 1e-9)


@pytest.mark.shared_data
def test_a_raw_walk_is_smoothed_and_a_filtered_one_is_left_alone(shared_data):
    # Qualisys exports raw positions: GCV smooths (lam/h^3 inside the range for nearly every column);
    # the Plug-in Gait trial was filtered in Nexus: GCV's minimum is interpolation, lam = 0
    raw, rate = complete_columns(shared_data / "c3d" / "qualisys_gait.c3d")
    f, lam = S.smooth(raw, spacing=1 / rate)
    assert np.mean(lam > 0) > 0.9
    assert 0.01 < np.median(np.sqrt(np.mean((f - raw) ** 2, axis=0))) < 1.0      # mm
    done, rate = complete_columns(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    f, lam = S.smooth(done[:, :30], spacing=1 / rate)
    assert (lam == 0).all() and np.array_equal(f, done[:, :30])


def test_each_column_is_chosen_on_its_own():
    rate = 50.0
    y = np.column_stack([noisy(200, rate, s, sd) for s, sd in enumerate([0.01, 0.1, 1.0])])
    f, lam = S.smooth(y, spacing=1 / rate)
    assert lam[0] < lam[1] < lam[2]
    for c in range(3):
        fc, lc = S.smooth(y[:, c], spacing=1 / rate)
        assert lc == pytest.approx(lam[c], rel=1e-9) and np.allclose(fc, f[:, c], atol=1e-9)


# ----------------------------------------------------------------------------------------- properties
rates = st.sampled_from([1.0, 30.0, 100.0, 120.0, 1000.0])
lengths = st.integers(5, 150)


@given(lengths, rates, st.floats(-1e3, 1e3), st.floats(-1e3, 1e3))
def test_constant_and_linear_signals_are_returned_unchanged(n, rate, a, b):
    t = np.arange(n) / rate
    y = np.column_stack([np.full(n, a), a + b * t])
    f, _ = S.smooth(y, spacing=1 / rate)
    assert np.array_equal(f[:, 0], y[:, 0])
    np.testing.assert_allclose(f[:, 1], y[:, 1], rtol=0, atol=1e-9 * (abs(a) + abs(b) * t[-1] + 1))


@given(lengths, rates, st.integers(0, 2 ** 32 - 1), st.sampled_from([(), (1,), (3,), (2, 3)]))
def test_the_output_is_finite_and_keeps_its_shape(n, rate, seed, trailing):
    x = np.random.default_rng(seed).normal(0, 10.0, (n,) + trailing).cumsum(axis=0)
    out = F.smooth_spline(x, rate=rate)
    assert out.shape == x.shape and np.isfinite(out).all()


@given(st.integers(8, 150), rates, st.integers(0, 2 ** 32 - 1), st.floats(0.01, 10.0))
def test_no_lam_of_the_range_scores_below_the_choice(n, rate, seed, noise):
    rng = np.random.default_rng(seed)
    y = rng.normal(0, 1.0, (n, 2)).cumsum(axis=0) + rng.normal(0, noise, (n, 2))
    h = 1 / rate
    _, lam = S.smooth(y, spacing=h)
    grid = np.concatenate(([0.0], 10.0 ** np.arange(-4.0, 10.0 + 1e-9, 0.1))) * h ** 3
    chosen = np.diag(S.gcv(y, spacing=h, lam=lam))
    assert (chosen <= S.gcv(y, spacing=h, lam=grid).min(axis=0) * (1 + 1e-7)).all()


@given(lengths, rates, st.integers(0, 2 ** 32 - 1))
def test_lam_zero_interpolates(n, rate, seed):
    y = np.random.default_rng(seed).normal(0, 1.0, (n, 2))
    f, lam = S.smooth(y, spacing=1 / rate, lam=0.0)
    assert (lam == 0).all() and np.array_equal(f, y)


def test_each_run_between_gaps_is_smoothed_on_its_own():
    rate = 100.0
    x = noisy(120, rate, 7)
    x[40:43] = np.nan
    x[[110, 114]] = np.nan
    out = F.smooth_spline(x, rate=rate)
    for a, b in [(0, 40), (43, 110), (115, 120)]:
        np.testing.assert_allclose(out[a:b], S.smooth(x[a:b], spacing=0.01)[0], atol=1e-12)
    assert np.isnan(out[[40, 41, 42, 110, 114]]).all()
    np.testing.assert_array_equal(out[111:114], x[111:114])                 # 3 samples: no spline
    short = np.array([1.0, 5.0, np.nan, 2.0, 3.0, 9.0, 0.0])
    np.testing.assert_array_equal(F.smooth_spline(short, rate=10.0)[3:], short[3:])


@pytest.mark.parametrize("call, message", [
    (lambda: S.smooth(np.zeros(4), spacing=0.01), "n >= 5"),
    (lambda: S.smooth(np.zeros((10, 2, 2)), spacing=0.01), "shape"),
    (lambda: S.smooth(np.r_[np.zeros(9), np.nan], spacing=0.01), "finite"),
    (lambda: S.smooth(np.zeros(10), spacing=0.0), "spacing"),
    (lambda: S.smooth(np.zeros(10), spacing=0.01, lam=-1.0), "lam"),
    (lambda: S.smooth(np.zeros((10, 2)), spacing=0.01, lam=[1.0, 2.0, 3.0]), "one per column"),
    (lambda: S.gcv(np.zeros(10), spacing=0.01, lam=[np.inf]), "lam"),
    (lambda: F.smooth_spline(np.zeros(10), rate=100.0, lam=-1.0), "lam"),
])
def test_impossible_arguments_are_parameter_errors(call, message):
    with pytest.raises(ParameterError, match=message):
        call()


# ---- the kernel's solves and traces against the numpy reference --------------------------------
needs_kernel = pytest.mark.skipif(__import__("mocapflow.native", fromlist=["kernel"]).kernel is None,
                                  reason="the Rust kernel is not built")


def _numpy_residuals(chol, dy):
    return np.array([np.einsum("ij,ij->j", r, r) for r in
                     (S._second_differences_t(S._solve(c, dy)) for c in chol)])


@needs_kernel
@given(m=st.integers(3, 300), k=st.integers(1, 12), seed=st.integers(0, 2**31 - 1),
       decades=st.lists(st.floats(-4, 10), min_size=1, max_size=6), zero=st.booleans())
def test_the_kernels_solves_and_traces_are_the_numpy_references(m, k, seed, decades, zero):
    from mocapflow.native import kernel

    rng = np.random.default_rng(seed)
    dy = S._second_differences(np.cumsum(rng.normal(size=(m + 2, k)), axis=0))
    alpha = np.concatenate(([0.0] if zero else [], 10.0 ** np.asarray(decades)))
    chol = S._factor(alpha, m)
    np.testing.assert_allclose(kernel.spline_traces(chol, threads=1), S._trace_numpy(chol), rtol=1e-9)
    want = _numpy_residuals(chol, dy)
    np.testing.assert_allclose(kernel.spline_residuals(chol, dy, threads=2), want, rtol=1e-9, atol=1e-300)
    each = S._factor(alpha[np.arange(k) % alpha.size], m)
    got = kernel.spline_residuals_each(each, dy, threads=0)
    np.testing.assert_allclose(got, [_numpy_residuals(each[c:c + 1], dy[:, c:c + 1])[0, 0] for c in range(k)],
                               rtol=1e-9, atol=1e-300)


@needs_kernel
def test_the_kernel_refuses_shapes_that_do_not_fit():
    from mocapflow.native import kernel

    chol = S._factor(np.array([1.0, 2.0]), 10)
    with pytest.raises(ValueError, match=r"dy must have 10 rows"):
        kernel.spline_residuals(chol, np.zeros((9, 3)))
    with pytest.raises(ValueError, match=r"one factor a column: 2 factors for 3 columns"):
        kernel.spline_residuals_each(chol, np.zeros((10, 3)))
    with pytest.raises(ValueError, match=r"chol must have shape \(P, 3, m >= 3\)"):
        kernel.spline_traces(np.zeros((2, 2, 10)))


def test_the_choice_is_the_same_with_and_without_the_kernel(monkeypatch):
    rng = np.random.default_rng(3)
    t = np.arange(1200) / 100.0
    y = np.sin(2 * np.pi * 0.7 * t)[:, None] * rng.uniform(5, 50, 6) + rng.normal(0, 0.4, (t.size, 6))
    f, lam = S.smooth(y, spacing=0.01)
    monkeypatch.setattr(S.native, "kernel", None)
    f0, lam0 = S.smooth(y, spacing=0.01)
    np.testing.assert_allclose(lam, lam0, rtol=1e-6)
    np.testing.assert_allclose(f, f0, rtol=0, atol=1e-9 * np.abs(y).max())

"""auto_denoise and the automatic baselines (Winter's Butterworth, Savitzky-Golay on SO(3))."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mocapflow import analysis as A, io, quaternion as Q
from mocapflow.analysis.auto_denoising import sure_block_threshold
from mocapflow.data.table import Table
from mocapflow.errors import ParameterError
from mocapflow.nodes import smoothing
from mocapflow.nodes.sources import resolve


def _synthetic(n: int = 480, rate: float = 120.0) -> np.ndarray:
    t = np.arange(n) / rate
    return Q.from_euler(np.c_[0.6 * np.sin(2 * np.pi * t), 0.3 * np.cos(np.pi * t + 0.4),
                              0.15 * np.sin(2 * np.pi * 1.7 * t)], "ZXY")


@pytest.fixture(scope="module")
def walk():
    motion = io.read(resolve("sample:bvh/cmu_12_01_walk.bvh")).motion
    return motion, motion.rotations[:, 1:513]


def _unit_error(q: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.norm(q, axis=-1) - 1.0)))


# ------------------------------------------------------------------ auto_denoise
def test_deterministic_and_unit(walk):
    _, clean = walk
    noisy = A.add_euler_noise(clean[:6], 2.0, "ZYX", seed=3)
    a, ca = A.auto_denoise(noisy, return_choice=True)
    b, cb = A.auto_denoise(noisy.copy(), return_choice=True)
    assert np.array_equal(a, b)
    assert np.array_equal(ca.thresholds_deg, cb.thresholds_deg)
    assert a.shape == noisy.shape
    assert _unit_error(a) < 1e-12


def test_clean_signals_almost_untouched(walk):
    smooth = _synthetic()
    assert float(A.sum_distance(smooth, A.auto_denoise(smooth))) < 1e-4  # rad over 480 samples
    _, clean = walk
    out, choice = A.auto_denoise(clean, return_choice=True)
    moved = A.sum_distance(clean, out)  # rad over 512 samples, per joint
    # a recorded walk carries its own jitter (estimated ≤ 0.25°), which is all that is removed:
    # on average under 0.15° of rotation per sample, a sixth of the protocol's smallest noise
    assert float(np.max(choice.noise_deg)) < 0.25
    assert float(np.max(2 * np.rad2deg(moved) / clean.shape[-2])) < 0.15
    noise = A.sum_distance(clean, A.add_euler_noise(clean, 0.5, "ZYX", seed=0))
    assert float(np.max(moved / noise)) < 0.2


@pytest.mark.parametrize("sigma", [0.5, 2.0, 5.0])
def test_reduces_known_noise(sigma):
    clean = _synthetic()
    noisy = A.add_euler_noise(clean, sigma, "ZXY", seed=7)
    out, choice = A.auto_denoise(noisy, return_choice=True)
    assert A.sum_distance(clean, out) < 0.35 * A.sum_distance(clean, noisy)
    # Euler noise of σ per angle: rotation-vector components of about 1.2–1.3 σ
    assert 1.0 * sigma < float(choice.noise_deg) < 1.6 * sigma
    assert choice.levels == [8, 7, 6, 5, 4]  # 465-sample windows: the coarsest holds 15 details
    assert choice.update == "symmetric" and choice.shifts == 16 and choice.garrote.all()
    assert np.all(choice.thresholds_deg >= 0)


def test_close_to_oracle_butterworth(walk):
    motion, clean = walk
    j = motion.skeleton.index("LeftLeg")
    noisy = A.add_euler_noise(clean[j], 2.0, "ZYX", seed=1)
    oracle, cut = A.butterworth_oracle(noisy, clean[j], rate_hz=motion.rate, sequence="ZYX")
    ratio = A.sum_distance(clean[j], A.auto_denoise(noisy)) / A.sum_distance(clean[j], oracle)
    assert 2.0 <= float(cut) <= 20.0
    assert float(ratio) < 1.1


def test_joints_are_independent(walk):
    _, clean = walk
    noisy = A.add_euler_noise(clean[:4], 2.0, "ZYX", seed=2)
    together = A.auto_denoise(noisy)
    alone = A.auto_denoise(noisy[2])
    assert np.allclose(np.abs(np.sum(together[2] * alone, axis=-1)), 1.0, atol=1e-12)


def test_sign_follows_input():
    noisy = A.add_euler_noise(_synthetic(200), 1.0, "ZXY", seed=0)
    flipped = noisy.copy()
    flipped[50:] *= -1
    out = A.auto_denoise(flipped)
    assert np.all(np.sum(out * flipped, axis=-1) > 0)


def test_still_joint_stays_still():
    q = np.tile(Q.from_euler([0.3, -0.2, 0.1], "ZXY"), (100, 1))  # details exactly the identity
    out = A.auto_denoise(q)
    assert np.all(np.isfinite(out)) and float(np.max(A.distance(q, out))) < 1e-12


def test_short_signal_returned_unchanged():
    q = _synthetic(15)  # fewer than 2 min_details = 16 samples
    out, choice = A.auto_denoise(q, return_choice=True)
    assert np.array_equal(out, q)
    assert choice.levels == [] and choice.thresholds_deg.shape == (0,)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(n=st.integers(1, 140), shifts=st.integers(1, 20), seed=st.integers(0, 2**16))
def test_any_length(n, shifts, seed):
    q = A.add_euler_noise(_synthetic(max(n, 2))[:n], 2.0, "ZXY", seed=seed)
    out, choice = A.auto_denoise(q, shifts=shifts, return_choice=True)
    assert out.shape == q.shape
    assert _unit_error(out) < 1e-12
    assert np.all(np.isfinite(choice.thresholds_deg))
    assert len(choice.levels) == choice.thresholds_deg.shape[-1]
    assert 1 <= choice.shifts <= shifts


@pytest.mark.parametrize("kwargs", [dict(shifts=0), dict(shifts=2.5), dict(update="haar"), dict(min_details=2),
                                    dict(return_choice="yes")])
def test_parameter_errors(kwargs):
    with pytest.raises(ParameterError):
        A.auto_denoise(_synthetic(64), **kwargs)


def test_not_unit_is_refused():
    q = _synthetic(64)
    q[3] *= 2
    with pytest.raises(ParameterError):
        A.auto_denoise(q)


# ------------------------------------------------------------------ pieces
def test_noise_gains_match_a_fresh_measurement():
    gains = A.noise_gains("symmetric", 4)
    rng = np.random.default_rng(99)
    from mocapflow import lifting as L
    dec = L.forward(Q.exp(rng.normal(0, 1e-3, size=(4, 2048, 3))), levels=4, update="symmetric")
    fresh = [np.sqrt(np.mean(Q.log(dec.details[11 - k]) ** 2)) / 1e-3 for k in range(1, 5)]
    assert np.allclose(gains, fresh, rtol=0.05)
    assert not np.allclose(gains, gains[0])  # not orthogonal: the noise changes size by level


def test_sure_threshold_against_brute_force():
    rng = np.random.default_rng(5)
    x = rng.normal(size=(300, 3)) + np.where(rng.random((300, 1)) < 0.1, 6.0, 0.0)
    r = np.linalg.norm(x, axis=-1)
    lam = float(sure_block_threshold(r, 1.0))

    def sure(t):
        return (-300 * 3 + np.sum(np.minimum(r, t) ** 2) + 2 * np.sum(np.where(r > t, 3 - 2 * t / r, 0.0)))

    grid = np.concatenate([[0.0], r])
    assert sure(lam) <= min(sure(t) for t in grid) + 1e-9


def test_sure_threshold_errors():
    with pytest.raises(ParameterError):
        sure_block_threshold([-1.0, 2.0], 1.0)
    with pytest.raises(ParameterError):
        sure_block_threshold([1.0, 2.0], -1.0)
    with pytest.raises(ParameterError):
        sure_block_threshold([1.0], 1.0, dim=0)


# ------------------------------------------------------------------ baselines
def test_residual_cutoff_finds_the_band():
    rng = np.random.default_rng(0)
    t = np.arange(1200) / 120.0
    slow = 20 * np.sin(2 * np.pi * 0.8 * t) + rng.normal(0, 0.5, t.size)
    fast = 20 * np.sin(2 * np.pi * 4.0 * t) + rng.normal(0, 0.5, t.size)
    cut = A.residual_cutoff(np.c_[slow, fast], rate_hz=120.0)
    assert cut[0] < cut[1]
    assert 1.0 < cut[0] < 8.0 and 4.0 < cut[1] < 15.0


def test_winter_butterworth_and_savgol_reduce_noise(walk):
    motion, clean = walk
    noisy = A.add_euler_noise(clean[:8], 2.0, "ZYX", seed=4)
    base = A.sum_distance(clean[:8], noisy)
    winter = A.butterworth_winter(noisy, rate_hz=motion.rate, sequence="ZYX")
    sg = A.savgol_so3_auto(noisy, rate_hz=motion.rate)
    assert np.all(A.sum_distance(clean[:8], winter) < 0.6 * base)
    assert np.all(A.sum_distance(clean[:8], sg) < 0.6 * base)
    assert _unit_error(winter) < 1e-12 and _unit_error(sg) < 1e-12


def test_savgol_keeps_polynomial_paths():
    t = np.linspace(-1, 1, 101)
    q = Q.from_rotvec(np.c_[0.4 * t, 0.2 * t, 0 * t])  # a geodesic: degree 1 in local coordinates
    out = A.savgol_so3(q, window=15, order=1)
    assert float(np.max(A.distance(q, out))) < 1e-12


@settings(max_examples=15, deadline=None, derandomize=True)
@given(n=st.integers(15, 90), half=st.integers(1, 7))
def test_savgol_any_length(n, half):
    q = A.add_euler_noise(_synthetic(n), 1.0, "ZXY", seed=n)
    window = min(2 * half + 1, n if n % 2 else n - 1)
    out = A.savgol_so3(q, window=window, order=min(2, window - 1))
    assert out.shape == q.shape and _unit_error(out) < 1e-12


def test_baseline_parameter_errors():
    q = _synthetic(64)
    with pytest.raises(ParameterError):
        A.savgol_so3(q, window=10)
    with pytest.raises(ParameterError):
        A.savgol_so3(q, window=3, order=3)
    with pytest.raises(ParameterError):
        A.butterworth_winter(q, rate_hz=0.0, sequence="ZXY")
    with pytest.raises(ParameterError):
        A.residual_cutoff(np.zeros((5, 1)), rate_hz=120.0)
    with pytest.raises(ParameterError):
        A.butterworth_oracle(q, q[:10], rate_hz=120.0, sequence="ZXY")


# ------------------------------------------------------------------ nodes
def test_nodes_on_a_whole_motion(walk):
    motion, _ = walk
    out = smoothing.auto(motion)
    assert out.motion.rotations.shape == motion.rotations.shape
    assert len(out.choice) == motion.rotations.shape[0] * len({r["level"] for r in out.choice})
    assert {r["joint"] for r in out.choice} == set(motion.skeleton.names)
    assert smoothing.butterworth_winter(motion).rotations.shape == motion.rotations.shape
    assert smoothing.savgol_so3(motion).rotations.shape == motion.rotations.shape
    assert smoothing.savgol_so3(motion, window=9).rotations.shape == motion.rotations.shape


# ------------------------------------------------------------------ the report's section
def test_report_section_measures_and_appends(tmp_path, monkeypatch):
    from mocapflow.experiments import auto_denoising as E
    files = E.walking_recordings()
    assert {"cmu_12_01_walk.bvh", "cmu_02_01.amc"} <= {f.name for f in files}
    one = next(f for f in files if f.name == "cmu_12_01_walk.bvh")
    rows = E.measure([one], sigmas=(2.0,), seeds=1, log=lambda s: None)
    methods = {r["method"] for r in rows}
    assert {*E.METHODS, E.ORACLE, "noisy"} == methods
    assert all(r["ratio"] == 1.0 for r in rows if r["method"] == E.ORACLE)
    summary = E.summarise(rows)
    auto = next(r for r in summary if r["method"] == "auto_denoise" and r["sigma_deg"] == "all")
    assert 0.8 < auto["median"] < 1.2 and auto["worst"] >= auto["p90"] >= auto["median"]
    winter = next(r for r in summary if r["method"] == "Winter Butterworth" and r["sigma_deg"] == "all")
    assert winter["no_worse_than_winter"] == 1.0
    assert list(E.measure([one], sigmas=(2.0,), seeds=1, executor="processes", log=lambda s: None)) == list(rows)
    monkeypatch.setattr(E, "measure", lambda files, seeds, log, **kw: rows)
    report = tmp_path / "report.md"
    report.write_text("# Report\n\n## Table 1: noise reduction\n", encoding="utf-8")
    E.append_section(report, seeds=1, log=lambda s: None)
    text = report.read_text(encoding="utf-8")
    assert text.startswith("# Report\n\n## Table 1: noise reduction\n")
    assert "## Automatic denoising" in text and "Targets for `auto_denoise`" in text
    assert "| GCV spline (tangent) | all |" in text and "no worse than GCV (tangent)" in text
    assert (tmp_path / "auto_denoising.png").stat().st_size > 10_000
    assert len(list(Table.read(tmp_path / "auto_denoising_runs.csv"))) == len(rows)


def test_report_says_why_a_missed_target_is_missed():
    from mocapflow.experiments import auto_denoising as E

    def summary(median, gcv_share):
        return [{"method": "auto_denoise", "sigma_deg": "all", "median": median, "worst": 1.03,
                 "no_worse_than_gcv": gcv_share, "no_worse_than_winter": 1.0},
                {"method": E.GCV_TANGENT, "sigma_deg": "all", "median": 0.927, "worst": 1.267,
                 "no_worse_than_gcv": 1.0, "no_worse_than_winter": 0.9}]

    missed = E._why(summary(0.917, 0.49))
    assert missed.startswith("**Why the median and the GCV targets are missed.**")
    assert "median 0.927, worst 1.267" in missed and "not tuned to these cases" in missed
    assert "**missed**" in E._verdict(summary(0.917, 0.49))
    assert E._why(summary(0.89, 0.85)) == ""                   # nothing to explain when both are met


# ------------------------------------------------------------------ Woltring's GCV spline baseline
def _walk_joint(seed=3, sigma=2.0):
    t = np.arange(600) / 120.0
    clean = Q.from_euler(np.c_[0.7 * np.sin(2 * np.pi * t), 0.25 * np.sin(4 * np.pi * t + 1), 0.1 * np.cos(np.pi * t)],
                         "ZXY")
    return clean, A.add_euler_noise(clean, sigma, "ZXY", seed=seed)


@pytest.mark.parametrize("space", ["tangent", "euler", "quaternion"])
def test_gcv_spline_is_close_to_the_oracle_butterworth_on_a_smooth_joint(space):
    clean, noisy = _walk_joint()
    out = A.gcv_spline(noisy, rate_hz=120.0, space=space, sequence="ZXY")
    oracle, _ = A.butterworth_oracle(noisy, clean, rate_hz=120.0, sequence="ZXY")
    ratio = A.sum_distance(clean, out) / A.sum_distance(clean, oracle)
    assert 0.6 < ratio < 1.15
    assert np.allclose(np.linalg.norm(out, axis=-1), 1.0)


def test_gcv_spline_leaves_gaps_as_gaps_and_smooths_each_run_on_its_own():
    clean, noisy = _walk_joint()
    noisy[200:210] = np.nan
    noisy[400:403] = np.nan
    out, lam = A.gcv_spline(noisy, rate_hz=120.0, return_lam=True)
    gaps = np.isnan(out).any(axis=-1)
    assert np.array_equal(gaps, np.isnan(noisy).any(axis=-1))
    alone = A.gcv_spline(noisy[210:400], rate_hz=120.0)
    assert np.allclose(out[210:400], alone)
    assert lam.shape == (3,) and np.all(lam > 0)


def test_gcv_spline_refuses_what_it_cannot_do():
    _, noisy = _walk_joint()
    with pytest.raises(ParameterError, match="space must be one of"):
        A.gcv_spline(noisy, rate_hz=120.0, space="wavelet")
    with pytest.raises(ParameterError, match="needs the Euler sequence"):
        A.gcv_spline(noisy, rate_hz=120.0, space="euler")
    with pytest.raises(ParameterError, match="rate_hz"):
        A.gcv_spline(noisy, rate_hz=0)
    with pytest.raises(ParameterError, match="at least 5 samples"):
        A.gcv_spline(noisy[:4], rate_hz=120.0)


def test_gcv_spline_node_smooths_a_real_walk():
    motion = io.read(resolve("sample:bvh/cmu_12_01_walk.bvh")).motion
    for space in ("tangent", "euler"):
        out = smoothing.gcv_spline(motion, space=space)
        assert out.rotations.shape == motion.rotations.shape
        moved = np.nanmax(A.distance(out.rotations, motion.rotations))
        assert 0 < moved < np.deg2rad(5)

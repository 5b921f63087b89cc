"""Denoising nodes: the lifting-scheme threshold (eq. 8), the automatic denoiser, and the classical
and automatic baselines (Winter's Butterworth, Woltring's GCV spline, Savitzky-Golay on SO(3))."""

from __future__ import annotations

from typing import Annotated, Literal, NamedTuple

import numpy as np

from mocapflow import analysis as A
from mocapflow.data.motion import Motion
from mocapflow.data.params import Params, merged
from mocapflow.data.table import Table
from mocapflow.errors import ParameterError
from mocapflow.flow import Doc, Range, node
from mocapflow.nodes._common import parse_levels, per_order, with_rotations


@node("mocapflow.denoise.lifting", category="denoise", title="Lifting denoise")
def denoise(motion: Annotated[Motion, Doc("the motion to denoise")],
            params: Annotated[Params | None, Doc("a sweep's entry; its threshold_deg overrides the setting")] = None,
            threshold: Annotated[Literal["fixed", "universal", "level"],
                                 Doc("fixed: threshold_deg; universal: from the finest level; level: per level")]
            = "fixed",
            threshold_deg: Annotated[float, Range(0, 179), Doc("φ_t in degrees (α = φ_t/360), for 'fixed'")] = 2.0,
            levels: Annotated[str, Doc("levels to threshold, e.g. 6,7,8 (8 = finest of 512 samples), "
                                       "or -3,-2,-1 (the three finest of any length)")] = "6,7,8",
            mode: Annotated[Literal["hard", "soft"], Doc("hard: keep or drop a detail; soft: also shrink it")]
            = "hard",
            update: Annotated[Literal["paper", "symmetric"],
                              Doc("the update step: the paper's, or symmetric in both neighbours")] = "paper",
            shifts: Annotated[int, Range(1, 64), Doc("cycle spinning: average over this many shifts")] = 1
            ) -> Motion:
    """Threshold the lifting details of every joint (eq. 8: a detail survives if its rotation angle
    exceeds φ_t), hard or soft, with a fixed angle or one chosen from the data ('universal' from
    the finest level, 'level' per level), optionally translation-invariant (cycle spinning).
    A sweep's ``threshold_deg`` replaces the setting."""
    s = merged(params, threshold_deg=threshold_deg)
    value = float(s["threshold_deg"]) if threshold == "fixed" else threshold
    out = A.denoise(motion.rotations, value, parse_levels(levels, frames=motion.n_frames), mode=mode,
                    update=update, shifts=shifts)
    return with_rotations(motion, out, " denoised")


@node("mocapflow.denoise.dwt_euler", category="denoise", title="DWT denoise (Euler)")
def dwt_euler(motion: Annotated[Motion, Doc("the motion to denoise")],
              params: Annotated[Params | None, Doc("a sweep's entry; its threshold_deg overrides the setting")]
              = None,
              threshold_deg: Annotated[float, Range(0, 179), Doc("details below it are thresholded (degrees)")]
              = 2.0,
              levels: Annotated[str, Doc("levels to threshold, numbered as for lifting (-1 = finest)")] = "6,7,8",
              wavelet: Annotated[str, Doc("a PyWavelets name: db4, sym8, haar...")] = "db4",
              mode: Annotated[Literal["hard", "soft"], Doc("hard: keep or drop a detail; soft: also shrink it")]
              = "hard") -> Motion:
    """Baseline: PyWavelets DWT of each unwrapped Euler angle (degrees), details thresholded."""
    s = merged(params, threshold_deg=threshold_deg)
    out = per_order(motion, lambda q, seq: A.dwt_euler_denoise(q, seq, float(s["threshold_deg"]),
                                                               parse_levels(levels, frames=motion.n_frames),
                                                               wavelet, mode))
    return with_rotations(motion, out, " dwt")


@node("mocapflow.denoise.butterworth", category="denoise", title="Butterworth (Euler)")
def butterworth(motion: Annotated[Motion, Doc("the motion to denoise")],
                params: Annotated[Params | None, Doc("a sweep's entry; its cutoff_hz overrides the setting")] = None,
                cutoff_hz: Annotated[float, Range(0.01, None), Doc("cut-off frequency (Hz)")] = 6.0,
                order: Annotated[int, Range(1, 8), Doc("per pass; zero-phase doubles it")] = 2) -> Motion:
    """Baseline: zero-phase Butterworth low-pass of each unwrapped Euler angle, as biomechanists do."""
    s = merged(params, cutoff_hz=cutoff_hz)
    out = per_order(motion, lambda q, seq: A.butterworth_euler(q, float(s["cutoff_hz"]), motion.rate, seq, order))
    return with_rotations(motion, out, " butterworth")


class BestCutoff(NamedTuple):
    """Butterworth, best cut-off's outputs: the filtered ``motion`` and the chosen ``cutoff_hz`` (Hz)."""
    motion: Motion
    cutoff_hz: float


@node("mocapflow.denoise.butterworth_best", category="denoise", title="Butterworth, best cut-off (Euler)")
def butterworth_best(motion: Annotated[Motion, Doc("the motion to denoise")],
                     reference: Annotated[Motion, Doc("the clean motion the cut-off is chosen against")],
                     lo_hz: Annotated[float, Range(0.01, None), Doc("lowest cut-off tried (Hz)")] = 4.0,
                     hi_hz: Annotated[float, Range(0.01, None), Doc("highest cut-off tried (Hz)")] = 12.0,
                     step_hz: Annotated[float, Range(0.01, None), Doc("between the cut-offs tried (Hz)")] = 1.0,
                     order: Annotated[int, Range(1, 8), Doc("per pass; zero-phase doubles it")] = 2) -> BestCutoff:
    """Baseline with an oracle: the Euler-angle Butterworth whose cut-off in ``lo_hz … hi_hz`` brings
    the signal closest (eq. 10, all joints) to the clean ``reference``; an upper bound on what a
    tuned filter can do. ``cutoff_hz`` is the chosen frequency."""
    if hi_hz < lo_hz:
        raise ParameterError(f"hi_hz ({hi_hz}) must not be below lo_hz ({lo_hz})")
    best = None
    for f in np.arange(lo_hz, hi_hz + step_hz / 2, step_hz):
        out = per_order(motion, lambda q, seq: A.butterworth_euler(q, float(f), motion.rate, seq, order))
        score = float(np.sum(A.signal_distance(reference.rotations, out)))
        if best is None or score < best[0]:
            best = (score, float(f), out)
    return BestCutoff(with_rotations(motion, best[2], f" butterworth {best[1]:g} Hz"), best[1])


@node("mocapflow.denoise.tangent", category="denoise", title="Tangent-space low-pass")
def tangent(motion: Annotated[Motion, Doc("the motion to denoise")],
            params: Annotated[Params | None, Doc("a sweep's entry; its cutoff_hz overrides the setting")] = None,
            cutoff_hz: Annotated[float, Range(0.01, None), Doc("cut-off frequency (Hz)")] = 6.0,
            order: Annotated[int, Range(1, 8), Doc("per pass; zero-phase doubles it")] = 2) -> Motion:
    """Rotation-correct baseline (after Lee & Shin 2002): Butterworth low-pass in the tangent
    space around a running mean; no Euler axes, no gimbal lock."""
    s = merged(params, cutoff_hz=cutoff_hz)
    out = A.tangent_lowpass(motion.rotations, float(s["cutoff_hz"]), motion.rate, order)
    return with_rotations(motion, out, " tangent")


class AutoDenoiseOutputs(NamedTuple):
    """Automatic denoise's outputs: the denoised ``motion`` and the ``choice`` table (one row
    per joint and level).
    """
    motion: Motion
    choice: Table


@node("mocapflow.denoise.auto", category="denoise", title="Automatic denoise (lifting)")
def auto(motion: Annotated[Motion, Doc("the motion to denoise")],
         shifts: Annotated[int, Range(1, 64), Doc("cycle spinning: average over this many shifts")] = 16,
         update: Annotated[Literal["symmetric", "paper"],
                           Doc("the update step: symmetric in both neighbours, or the paper's")] = "symmetric",
         spline_share: Annotated[float, Range(0.0, 1.0), Doc("share of Woltring's GCV spline in the result "
                                                             "(0: the lifting estimate alone)")] = 0.5
         ) -> AutoDenoiseOutputs:
    """Denoise every joint with levels and thresholds chosen from the data alone: lifting
    details shrunk as blocks with per-level thresholds by Stein's unbiased risk estimate, the
    noise scale from the finest level carried to the others by the transform's own gains,
    cycle spinning, then averaged with Woltring's GCV spline. Needs no noise level, no clean
    signal and no sample rate. ``choice`` has one row per joint and level: the threshold
    chosen (degrees) and the noise estimated."""
    out, choice = A.auto_denoise(motion.rotations, shifts=shifts, update=update, spline_share=spline_share,
                                 return_choice=True)
    rows = Table([dict(joint=name, level=int(level), threshold_deg=float(choice.thresholds_deg[j, i]),
                       noise_deg=float(choice.noise_deg[j]), update=choice.update, shifts=choice.shifts)
                  for j, name in enumerate(motion.skeleton.names) for i, level in enumerate(choice.levels)])
    return AutoDenoiseOutputs(with_rotations(motion, out, " auto-denoised"), rows)


@node("mocapflow.denoise.butterworth_winter", category="denoise", title="Butterworth, Winter's cut-off (Euler)")
def butterworth_winter(motion: Annotated[Motion, Doc("the motion to denoise")]) -> Motion:
    """Automatic baseline: zero-phase Butterworth (2nd order per pass) of each unwrapped Euler
    angle, each angle's cut-off from Winter's residual analysis."""
    out = per_order(motion, lambda q, seq: A.butterworth_winter(q, rate_hz=motion.rate, sequence=seq))
    return with_rotations(motion, out, " butterworth (Winter)")


@node("mocapflow.denoise.gcv_spline", category="denoise", title="GCV spline (Woltring)")
def gcv_spline(motion: Annotated[Motion, Doc("the motion to denoise")],
               space: Annotated[Literal["tangent", "euler", "quaternion"],
                                Doc("coordinates smoothed: rotation vector around the mean rotation, "
                                    "unwrapped Euler angles, or quaternion components")] = "tangent") -> Motion:
    """Automatic baseline: Woltring's generalised cross-validation cubic smoothing spline, each
    coordinate of each joint with its own penalty, told only the sample rate (the "Woltring
    filter" of Vicon Nexus). NaN rows are gaps: each run of valid frames is smoothed on its own."""
    if space == "euler":
        out = per_order(motion, lambda q, seq: A.gcv_spline(q, rate_hz=motion.rate, space="euler", sequence=seq))
    else:
        out = A.gcv_spline(motion.rotations, rate_hz=motion.rate, space=space)
    return with_rotations(motion, out, " GCV spline")


@node("mocapflow.denoise.savgol_so3", category="denoise", title="Savitzky-Golay on SO(3)")
def savgol_so3(motion: Annotated[Motion, Doc("the motion to denoise")],
               order: Annotated[int, Range(0, 6), Doc("degree of the local polynomial")] = 2,
               window: Annotated[int, Range(0, None), Doc("odd window length in samples; 0 = chosen per "
                                                          "joint by residual analysis")] = 0) -> Motion:
    """Savitzky-Golay filtering on SO(3) (Jongeneel & Saccon 2022): a polynomial fitted in local
    coordinates around each sample. With ``window`` 0 each joint's window comes from Winter's
    residual analysis of its dominant tangent component (automatic baseline)."""
    if window:
        out = A.savgol_so3(motion.rotations, window=window, order=order)
    else:
        out = A.savgol_so3_auto(motion.rotations, rate_hz=motion.rate, order=order)
    return with_rotations(motion, out, " savitzky-golay")


class DwtCompressOutputs(NamedTuple):
    """DWT compress's outputs: the reconstructed ``motion``, the scalars ``kept`` per joint and
    their share of all coefficients (``kept_share``).
    """
    motion: Motion
    kept: int
    kept_share: float


@node("mocapflow.compress.dwt_euler", category="lifting", title="DWT compress (Euler)")
def dwt_compress(motion: Annotated[Motion, Doc("the motion to compress")],
                 budget: Annotated[int | None, Doc("scalars kept per joint in all (e.g. Compress's budget); "
                                                   "instead of keep")] = None,
                 drop_levels: Annotated[str, Doc("levels whose details are all discarded")] = "8",
                 keep: Annotated[int, Range(0, None), Doc("scalar detail coefficients kept per joint; 0 = all")]
                 = 0,
                 wavelet: Annotated[str, Doc("a PyWavelets name: db4, sym8, haar...")] = "db4") -> DwtCompressOutputs:
    """Baseline: discard DWT details of the unwrapped Euler angles (3 real signals per joint).

    ``budget`` (e.g. from Compress) is the number of scalar coefficients to keep per joint in
    all, approximation included, so that both methods keep as many numbers."""
    kept = {}

    def run(q, seq):
        out = A.dwt_euler_compress(q, seq, parse_levels(drop_levels) or None,
                                   None if budget is not None else keep or None, wavelet, budget=budget)
        kept[seq] = (out.kept, out.total)
        return out.signal

    rotations = per_order(motion, run)
    n_kept = max(k for k, _ in kept.values())
    return DwtCompressOutputs(with_rotations(motion, rotations, " dwt"), n_kept,
                              n_kept / max(t for _, t in kept.values()))



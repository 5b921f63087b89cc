"""Speed of ``auto_denoise`` on a whole motion (``python benchmarks/bench_auto_denoise.py``).

A synthetic 31-joint motion of 4096 frames (120 Hz) with Euler noise of 2°. Timed in
the same run, as peers: scipy's zero-phase Butterworth (``butter`` + ``sosfiltfilt``,
2nd order, 6 Hz) on the 93 unwrapped Euler angles (with the quaternion ↔ Euler
conversions it needs), Winter's residual analysis with that filter
(``butterworth_winter``), Woltring's GCV cubic smoothing spline (``gcv_spline``, on the
rotation vector and on Euler angles), Savitzky-Golay on SO(3) (``savgol_so3_auto``), and the
lifting transform itself (one forward and inverse, the Rust kernel). Best of
``--repeat`` runs; the target (issue 28) is ``auto_denoise`` under 0.5 s.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mocapflow import analysis as A, lifting as L, native, quaternion as Q


def motion(joints: int = 31, frames: int = 4096, rate: float = 120.0) -> np.ndarray:
    t = np.arange(frames) / rate
    rng = np.random.default_rng(0)
    f = rng.uniform(0.5, 2.0, size=(joints, 1, 3))
    a = rng.uniform(0.05, 0.8, size=(joints, 1, 3))
    clean = Q.from_euler(a * np.sin(2 * np.pi * f * t[None, :, None] + rng.uniform(0, 6, (joints, 1, 3))), "ZXY")
    return A.add_euler_noise(clean, 2.0, "ZXY", seed=1)


def best_of(fn, repeat: int) -> float:
    fn()  # warm up (noise gains are measured once and cached)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--joints", type=int, default=31)
    ap.add_argument("--frames", type=int, default=4096)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    q = motion(args.joints, args.frames)
    print(f"{args.joints} joints x {args.frames} frames, native kernel: {native.kernel is not None}, "
          f"threads: {native.threads() or 'all'}")
    rows = {
        "auto_denoise (16 shifts)": lambda: A.auto_denoise(q),
        "Butterworth 6 Hz on Euler (scipy sosfiltfilt)": lambda: A.butterworth_euler(q, 6.0, 120.0, "ZXY"),
        "Butterworth, Winter's cut-off": lambda: A.butterworth_winter(q, rate_hz=120.0, sequence="ZXY"),
        "GCV spline (tangent)": lambda: A.gcv_spline(q, rate_hz=120.0),
        "GCV spline (Euler)": lambda: A.gcv_spline(q, rate_hz=120.0, space="euler", sequence="ZXY"),
        "Savitzky-Golay SO(3), automatic window": lambda: A.savgol_so3_auto(q, rate_hz=120.0),
        "lifting forward + inverse (symmetric)": lambda: L.inverse(L.forward(q, update="symmetric")),
    }
    times = {name: best_of(fn, args.repeat) for name, fn in rows.items()}
    ref = times["Butterworth 6 Hz on Euler (scipy sosfiltfilt)"]
    for name, t in times.items():
        print(f"  {name:48s} {t * 1e3:8.1f} ms   {t / ref:6.2f}x the Butterworth")
    verdict = "meets" if times["auto_denoise (16 shifts)"] < 0.5 else "MISSES"
    print(f"auto_denoise {verdict} the 0.5 s target")


if __name__ == "__main__":
    main()

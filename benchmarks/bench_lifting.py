"""Speed of the SQUAD lifting transform beside PyWavelets, in the same run.

Forward + inverse on a 31-joint × 4096-frame batch of smooth orientations, as
quaternions per second, beside PyWavelets ``wavedec`` + ``waverec`` (``db4``,
8 levels) of the same data's 4 components (real-valued, not rotation-correct).

Run: ``.venv/bin/python benchmarks/bench_lifting.py``
"""

from __future__ import annotations

import time

import numpy as np
import pywt

from mocapflow import lifting as L
from mocapflow import quaternion as Q

JOINTS, FRAMES, REPEATS = 31, 4096, 5


def best_of(fn, repeats=REPEATS):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    rng = np.random.default_rng(0)
    t = np.linspace(0, 30, FRAMES)[None, :, None]
    angles = rng.uniform(0.2, 1.0, (JOINTS, 1, 3)) * np.sin(2 * np.pi * rng.uniform(0.3, 2, (JOINTS, 1, 3)) * t)
    q = Q.from_euler(angles, "ZXY")
    n = JOINTS * FRAMES

    def lifting():
        L.inverse(L.forward(q))

    def wavelets():
        coeffs = pywt.wavedec(q, "db4", level=8, axis=-2)
        pywt.waverec(coeffs, "db4", axis=-2)

    lifting()
    wavelets()
    t_lift, t_pywt = best_of(lifting), best_of(wavelets)
    print(f"batch {JOINTS} joints x {FRAMES} frames = {n} quaternions, best of {REPEATS}")
    print(f"SQUAD lifting forward+inverse (all {L.max_levels(FRAMES)} levels): {t_lift * 1e3:8.1f} ms "
          f"{n / t_lift / 1e6:8.2f} M quaternions/s")
    print(f"PyWavelets wavedec+waverec db4, 8 levels, 4 components: {t_pywt * 1e3:8.1f} ms "
          f"{n / t_pywt / 1e6:8.2f} M quaternions/s")
    print(f"ratio lifting time / PyWavelets time: {t_lift / t_pywt:.2f}")


if __name__ == "__main__":
    main()

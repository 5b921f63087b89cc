"""The GCV smoothing spline against scipy's, on the markers of real walks.

For each walk (the shared C3D walks by default), the first ``--markers`` markers are smoothed by
:func:`mocapflow.analysis.filters.smooth_spline` (each run of valid samples on its own, the penalty
chosen by GCV for every column together, :mod:`mocapflow.analysis.spline`) and by the peer: the same
runs through :func:`scipy.interpolate.make_smoothing_spline` with ``lam=None``, one column at a time
(what ``smooth_spline`` did before). Both run in interleaved rounds in the same process, each keeping
its best; printed: milliseconds per column, the ratio (target >= 20x), ours on all the walk's markers,
and how far apart the two fits are (their penalties differ: scipy's search stops near
``lam = 1e-5`` s³, GCV's minimum for markers is far smaller).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_spline.py [--data ../shared/data] [--markers 5]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from mocapflow import io
from mocapflow.analysis import filters

WALKS = ("c3d/vicon_PiG_Motion3_FF.c3d", "c3d/qualisys_gait.c3d", "c3d/coda_ADemo1_pc_float.c3d",
         "c3d/motion_analysis_Gait.c3d", "c3d/vicon_FunctionalWalk.c3d")


def scipy_peer(samples: np.ndarray, rate: float) -> np.ndarray:
    """The runs of each column through ``make_smoothing_spline(t, y)``, one column at a time."""
    from scipy.interpolate import make_smoothing_spline

    def run(block: np.ndarray) -> np.ndarray:
        if block.shape[0] < 5:
            return block
        t = np.arange(block.shape[0]) / rate
        return np.column_stack([make_smoothing_spline(t, block[:, c])(t) for c in range(block.shape[1])])

    return filters._by_runs(samples, run)


def best_of(fns: dict, repeat: int) -> dict[str, float]:
    best = {name: np.inf for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return best


def main(argv=None) -> int:
    here = Path(__file__).resolve().parents[1]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=here.parent / "shared" / "data")
    parser.add_argument("--markers", type=int, default=5, help="markers per walk timed against scipy")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    ratios = []
    print(f"{'walk':34s} {'frames':>6s} {'cols':>4s} {'ours ms/col':>11s} {'scipy ms/col':>12s} {'ratio':>6s} "
          f"{'all markers':>12s} {'fit diff RMS':>12s}")
    for name in WALKS:
        markers = io.read(args.data / name).markers
        seen = np.isfinite(markers.positions).all(axis=2).mean(axis=0)
        keep = [i for i in np.argsort(-seen, kind="stable") if seen[i] > 0][:args.markers]
        sub = markers.positions[:, sorted(keep)]
        cols = sub.shape[1] * 3
        rate = markers.rate
        t = best_of({"ours": lambda: filters.smooth_spline(sub, rate=rate),
                     "scipy": lambda: scipy_peer(sub, rate)}, args.repeat)
        whole = best_of({"all": lambda: filters.smooth_spline(markers)}, args.repeat)["all"]
        diff = filters.smooth_spline(sub, rate=rate) - scipy_peer(sub, rate)
        rms = float(np.sqrt(np.nanmean(diff ** 2)))
        ratio = t["scipy"] / t["ours"]
        ratios.append(ratio)
        print(f"{name:34s} {markers.n_frames:6d} {cols:4d} {1e3 * t['ours'] / cols:11.2f} "
              f"{1e3 * t['scipy'] / cols:12.1f} {ratio:5.0f}x {whole:10.3f} s {rms:9.3f} {markers.unit}"
              f"  ({markers.n_markers} markers)")
    print(f"ratio scipy / ours per column: median {np.median(ratios):.0f}x, least {min(ratios):.0f}x "
          f"(target >= 20x); best of {args.repeat} interleaved rounds")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

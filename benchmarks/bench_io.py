"""I/O benchmarks: BVH read speed beside the `bvh` package, C3D overhead over bare ezc3d.

Run: ``.venv/bin/python benchmarks/bench_io.py`` (uses ../shared/data, or
``$MOCAPFLOW_SHARED_DATA``). Prints one line per figure. Each timing is the best
of several runs, in one process, after a warm-up.
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("MOCAPFLOW_SHARED_DATA", REPO.parent / "shared" / "data"))


def best(fn, repeat: int = 7) -> float:
    fn()  # warm-up (imports, caches)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def bench_bvh() -> None:
    from mocapflow.io.bvh import read_bvh

    bvhs = sorted(DATA.glob("bvh/*.bvh"), key=lambda p: p.stat().st_size)
    path = bvhs[-1]
    size_mb = path.stat().st_size / 1e6
    frames = read_bvh(path).motion.n_frames

    def ours():
        rec = read_bvh(path)
        return rec.motion.rotations  # Euler -> quaternions for every joint and frame included

    t_ours = best(ours)
    print(f"BVH  {path.name}: {size_mb:.2f} MB, {frames} frames, 31 joints")
    print(f"BVH  mocapflow.io.bvh.read_bvh: {t_ours * 1e3:8.1f} ms  {size_mb / t_ours:7.1f} MB/s  "
          f"{frames / t_ours:9.0f} frames/s  (parse + Euler->quaternion)")
    try:
        from bvh import Bvh
    except ImportError:
        print("BVH  bvh (PyPI) not installed: no comparison")
        return

    def theirs():
        with open(path) as fh:
            mocap = Bvh(fh.read())
        return [[float(v) for v in f] for f in mocap.frames]  # all frames' channel values as numbers

    t_theirs = best(theirs, repeat=3)
    print(f"BVH  bvh.Bvh (PyPI) parse + float frames: {t_theirs * 1e3:8.1f} ms  {size_mb / t_theirs:7.1f} MB/s  "
          f"{frames / t_theirs:9.0f} frames/s")
    print(f"BVH  speed ratio mocapflow / bvh: {t_theirs / t_ours:.1f}x faster")


def bench_c3d() -> None:
    import ezc3d

    from mocapflow.io.c3d import read_c3d

    path = DATA / "c3d" / "vicon_FunctionalWalk.c3d"
    t_bare = best(lambda: ezc3d.c3d(str(path)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t_ours = best(lambda: read_c3d(path))
    print(f"C3D  {path.name}: bare ezc3d.c3d {t_bare * 1e3:.1f} ms, mocapflow read_c3d {t_ours * 1e3:.1f} ms, "
          f"overhead ratio {t_ours / t_bare:.2f}x")


def main() -> int:
    if not (DATA / "MANIFEST.md").exists():
        print(f"shared data not found at {DATA}; nothing to benchmark")
        return 0
    bench_bvh()
    bench_c3d()
    return 0


if __name__ == "__main__":
    sys.exit(main())

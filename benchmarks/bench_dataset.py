"""A dataset on every executor (``python benchmarks/bench_scale.py [--items N] [--executors ...]``).

The graph of the scale issue, ``Dataset folder -> Motion of recording -> Tangent-space low-pass ->
Lifting denoise -> Distance -> Results table``, over a folder of ``N`` BVH clips (default 28: every
BVH clip bundled and in ``../shared/data`` linked again under new names until there are N). Each
executor runs in a fresh process, so each line's start-up, wall time and peak memory of the driver
(``ru_maxrss``) are its own; the ratio is against inline in the same run. Dask runs on a
``LocalCluster`` of one single-threaded worker process per core.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"


def clips() -> list[Path]:
    from mocapflow import samples

    bundled = sorted(Path(samples.path("bvh/cmu_12_01_walk.bvh")).parent.glob("*.bvh"))
    return bundled + sorted((SHARED / "bvh").glob("*.bvh"))


def dataset(folder: Path, n: int) -> None:
    found = clips()
    for i in range(n):
        src = found[i % len(found)]
        (folder / f"{i:04d}_{src.name}").symlink_to(src)


def one(folder: str, executor: str) -> dict:
    """Run the graph once on ``executor`` in this process; its wall time, rows and peak memory."""
    import resource

    from mocapflow.flow import Graph, run

    t0 = time.perf_counter()
    g = Graph("scale")
    g.add("mocapflow.io.folder", "ds", {"pattern": f"{folder}/*.bvh", "lazy": True})
    g.add("mocapflow.select.motion", "m")
    g.add("mocapflow.denoise.tangent", "lp", {"cutoff_hz": 6.0})
    g.add("mocapflow.denoise.lifting", "ld", {"threshold_deg": 1.0})
    g.add("mocapflow.measure.distance", "d", {"label": "lifting after low-pass"})
    g.add("mocapflow.sink.table", "t", {"path": f"{folder}/rows-{executor}.csv"})
    for a, b in [("ds", "m.recording"), ("m", "lp.motion"), ("lp", "ld.motion"), ("m", "d.reference"),
                 ("ld", "d.estimate"), ("d", "t.rows")]:
        g.connect(a, b)
    result = run(g, executor, cache=False)
    wall = time.perf_counter() - t0
    return {"executor": executor, "wall_s": wall, "rows": len(result["t.result"]), "failures": len(result.failures),
            "first_failure": str(result.failures[0]) if result.failures else "",
            "rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--items", type=int, default=28)
    parser.add_argument("--executors", nargs="+", default=["inline", "threads", "processes", "dask"])
    parser.add_argument("--one", nargs=2, metavar=("FOLDER", "EXECUTOR"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(one(*args.one)))
        return
    with tempfile.TemporaryDirectory() as tmp:
        dataset(Path(tmp), args.items)
        print(f"{args.items} BVH clips ({len(clips())} distinct), {os.cpu_count()} CPUs; each executor in its own "
              "process, start-up included")
        base = None
        for executor in args.executors:
            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, __file__, "--one", tmp, executor], capture_output=True, text=True)
            total = time.perf_counter() - t0
            if out.returncode:
                print(f"  {executor:10s} failed: {out.stderr.strip().splitlines()[-1]}")
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            base = base or r["wall_s"]
            print(f"  {executor:10s} {r['wall_s']:7.2f} s run  {total:7.2f} s with start-up  "
                  f"{base / r['wall_s']:5.2f} x inline  {r['rows']} rows  {r['failures']} failures  "
                  f"driver peak {r['rss_mib']:.0f} MiB")
            if r["first_failure"]:
                print(f"             first failure: {r['first_failure'][:150]}")


if __name__ == "__main__":
    main()

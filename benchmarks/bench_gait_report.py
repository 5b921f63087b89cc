"""The gait report of a session of 20 trials, end to end, against reading the same files.

The session is a temporary folder of ``--trials`` symbolic links (default 20) to the shared C3D walks
(``../shared/data/c3d/*.c3d``, taken in turn: ``t01_coda_ADemo1_pc_float.c3d``, ...). Timed, in
interleaved rounds in the same run, each keeping every round:

- ``report``: ``mocapflow gait report SESSION --make-reference REF --executor processes --workers 2
  --out DIR`` as a new process (interpreter start, imports, the trials on two worker processes, the
  reference from the session, the HTML and PDF report and the CSVs), the goal being <= 10 s on 2 cores;
- ``inline``: the same command with ``--executor inline`` (the trials one after the other);
- ``read``: the peer, only reading the 20 files with ezc3d in this process (points and analogs).

Printed: the seconds of each round and their median, the CPU seconds the command's processes used
(so a busy machine shows), the ratio of the report to the read, and ``uptime``.

    .venv/bin/python benchmarks/bench_gait_report.py [--data ../shared/data/c3d] [--trials 20] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOAL_S = 10.0


def session_folder(data: Path, n: int, dest: Path) -> list[Path]:
    """``n`` links in ``dest`` to the C3D files of ``data``, taken in turn; returns the links."""
    walks = sorted(data.glob("*.c3d"))
    if not walks:
        raise SystemExit(f"no C3D walks in {data}")
    links = []
    for k in range(n):
        link = dest / f"t{k + 1:02d}_{walks[k % len(walks)].name}"
        link.symlink_to(walks[k % len(walks)].resolve())
        links.append(link)
    return links


def report(session: Path, out: Path, executor: str, workers: int) -> tuple[float, float]:
    """Wall and CPU seconds of one ``mocapflow gait report`` (a new process and its workers)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "mocapflow", "gait", "report", str(session), "--make-reference",
                           str(out / "reference.json"), "--executor", executor, "--workers", str(workers),
                           "--out", str(out)], capture_output=True, text=True, env=dict(os.environ, MPLBACKEND="Agg"))
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode:
        raise SystemExit(f"mocapflow gait report failed:\n{done.stdout}\n{done.stderr}")
    if not (out / "report.html").is_file() or not (out / "report.pdf").is_file():
        raise SystemExit(f"no report in {out}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def read_all(links: list[Path]) -> float:
    """Seconds to read every file with ezc3d (header, parameters, points and analogs)."""
    import ezc3d

    t0 = time.perf_counter()
    for link in links:
        c = ezc3d.c3d(str(link))
        assert c["data"]["points"].shape[2] > 0
    return time.perf_counter() - t0


def main(argv=None) -> int:
    here = Path(__file__).resolve().parents[1]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=here.parent / "shared" / "data" / "c3d")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    times: dict[str, list[float]] = {"report": [], "inline": [], "read": []}
    cpu: dict[str, list[float]] = {"report": [], "inline": []}
    with tempfile.TemporaryDirectory(prefix="bench_gait_") as tmp:
        session = Path(tmp) / "session"
        session.mkdir()
        links = session_folder(args.data, args.trials, session)
        distinct = len({p.resolve() for p in links})
        read_all(links)  # the files in the page cache, ezc3d imported: every round reads them warm
        for r in range(args.rounds):
            for name, executor in (("report", "processes"), ("inline", "inline")):
                out = Path(tmp) / f"{name}{r}"
                wall, used = report(session, out, executor, args.workers)
                times[name].append(wall)
                cpu[name].append(used)
            times["read"].append(read_all(links))
        size = sum(p.stat().st_size for p in (Path(tmp) / "report0").iterdir())
    median = {k: statistics.median(v) for k, v in times.items()}
    print(f"gait report of a session of {args.trials} trials ({distinct} distinct walks "
          f"of {args.data}), {args.rounds} rounds, {os.cpu_count()} CPUs")
    for name, label in (("report", f"mocapflow gait report, processes executor, {args.workers} workers"),
                        ("inline", "mocapflow gait report, inline (one trial after the other)"),
                        ("read", "peer: read the files with ezc3d only")):
        rounds = ", ".join(f"{t:.2f}" for t in times[name])
        used = f"; CPU {statistics.median(cpu[name]):.2f} s" if name in cpu else ""
        print(f"  {label:<66} median {median[name]:6.2f} s  (rounds {rounds}{used})")
    print(f"  report / read: {median['report'] / median['read']:.1f}x; inline / report: "
          f"{median['inline'] / median['report']:.2f}x; files written {size / 1e6:.1f} MB")
    met = median["report"] <= GOAL_S
    print(f"  goal <= {GOAL_S:.0f} s: {'met' if met else 'NOT met'} ({median['report']:.2f} s)")
    print("  uptime:" + subprocess.run(["uptime"], capture_output=True, text=True).stdout.rstrip())
    return 0


if __name__ == "__main__":
    sys.exit(main())

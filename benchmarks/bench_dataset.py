"""A dataset on every executor (``python benchmarks/bench_dataset.py [--items 72 720] [--executors ...]``).

The graph of the scale issue, ``Dataset folder -> Motion of recording -> Tangent-space low-pass ->
Lifting denoise -> Distance -> Results table``, over a folder of ``N`` BVH clips (every BVH clip
bundled and in ``../shared/data``, linked again under new names until there are N), on:

* ``inline``, ``threads`` and ``processes`` (pools of one worker per CPU);
* ``dask``: a ``LocalCluster`` of one single-threaded worker process per CPU, started by the run;
* ``cluster``: ``dask scheduler`` and ``dask worker --nworkers CPUs --nthreads 1`` started here as
  separate processes before the runs (on loopback, with the worker setting of ``docs/cluster.md``),
  which the run joins with ``--scheduler``;
* ``halves``, the peer that says what the machine gives: the folder cut into one part per CPU, each
  run inline at the same time in its own process, the kernel on one thread (as in a process
  worker); its wall time is the slowest part's. No executor can beat it by much: it has no
  scheduling, no pickling and no driver, only the machine's cores running side by side.

Each run is a fresh process, which keeps what ``mocapflow run --sinks-only`` keeps (the results table;
``run(..., keep_items=False, keep_events=False)``), so each line's wall time, the driver's peak memory
(``ru_maxrss``), its CPU time (``driver CPU s``: the scheduler, pickling, and on a LocalCluster Dask's
own scheduler too; for ``halves`` both processes') and the bytes that went through the driver (pickled
jobs sent, results received: ``Executor.traffic``) are its own; ``items/s`` is the rate at which the
table collected the second half of the items, once every worker has started and imported what the nodes
need (the start-up, about 3 s here, mostly importing ``scipy.signal`` in each worker, is paid once per
worker and bounds the speed-up of a short run); ``table MiB`` is what the results table itself holds
(its rows' dicts, keys and values), which grows with the items by nature. ``--repeat R`` runs every
executor R times, interleaved (inline, threads, ..., inline, threads, ...), and prints each one's
fastest run and the spread of its runs (slowest / fastest), as a shared machine's timings vary by tens
of percent from one minute to the next. The speed-up is of the fastest runs, against inline at the same
size in the same invocation; ``same`` says whether the table is identical to inline's. The goal on 2
cores: processes and Dask at least 1.8 x inline, and the driver's memory, less the table, the same for
72 and 720 items.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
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
    folder.mkdir(parents=True, exist_ok=True)
    found = clips()
    for i in range(n):
        src = found[i % len(found)]
        (folder / f"{i:04d}_{src.name}").symlink_to(src)


def halves(folder: Path, parts: int) -> list[Path]:
    """``folder``'s clips linked into ``parts`` folders of (almost) equal counts, beside it."""
    found = sorted(folder.iterdir())
    out = []
    for k in range(parts):
        part = folder.with_name(f"{folder.name}.part{k}")
        part.mkdir(exist_ok=True)
        for clip in found[k::parts]:
            if not (part / clip.name).exists():
                (part / clip.name).symlink_to(clip.resolve())
        out.append(part)
    return out


def at_once(folders: list[Path]) -> dict:
    """The dataset graph inline on each of ``folders`` at the same time, in separate processes."""
    env = dict(os.environ, MOCAPFLOW_THREADS="1")
    procs = [subprocess.Popen([sys.executable, __file__, "--one", str(f), "inline", "-"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env) for f in folders]
    parts = []
    for proc in procs:
        out, err = proc.communicate()
        if proc.returncode:
            raise RuntimeError(err.strip().splitlines()[-1])
        parts.append(json.loads(out.strip().splitlines()[-1]))
    return {"wall_s": max(p["wall_s"] for p in parts), "rows": sum(p["rows"] for p in parts),
            "failures": sum(p["failures"] for p in parts), "digest": "-", "sent": 0, "received": 0,
            "first_failure": "", "rss_mib": max(p["rss_mib"] for p in parts),
            "cpu_s": sum(p["cpu_s"] for p in parts),
            "table_mib": sum(p["table_mib"] for p in parts), "rate": sum(p["rate"] for p in parts)}


def one(folder: str, executor: str, scheduler: str | None) -> dict:
    """Run the graph once in this process; its wall time, rows, traffic and peak memory."""
    import resource

    from mocapflow.flow import Graph, make_executor, run

    t0 = time.perf_counter()
    g = Graph("dataset")
    g.add("mocapflow.io.folder", "ds", {"pattern": folder})
    g.add("mocapflow.select.motion", "m")
    g.add("mocapflow.denoise.tangent", "lp", {"cutoff_hz": 6.0})
    g.add("mocapflow.denoise.lifting", "ld", {"threshold_deg": 1.0, "levels": "-3,-2,-1"})
    g.add("mocapflow.measure.distance", "d", {"label": "lifting after low-pass"})
    g.add("mocapflow.sink.table", "t", {"path": f"{folder}.{executor}.csv"})
    for a, b in [("ds", "m.recording"), ("m", "lp.motion"), ("lp", "ld.motion"), ("m", "d.reference"),
                 ("ld", "d.estimate"), ("d", "t.rows")]:
        g.connect(a, b)
    pool = make_executor("dask" if executor == "cluster" else executor, scheduler=scheduler)
    collected: list[float] = []  # when the table collected each item (the events' clock)

    def on_event(event) -> None:
        if event.node == "t" and event.kind == "finished" and event.item is not None:
            collected.append(event.time)

    result = run(g, pool, cache=False, keep_items=False, keep_events=False, on_event=on_event)
    wall = time.perf_counter() - t0
    usage = resource.getrusage(resource.RUSAGE_SELF)
    half = len(collected) // 2
    rate = (len(collected) - 1 - half) / (collected[-1] - collected[half]) if len(collected) > 3 else 0.0
    rows = json.dumps([dict(r) for r in result["t.result"]], sort_keys=True, default=str)
    table = sum(sys.getsizeof(r) + sum(sys.getsizeof(k) + sys.getsizeof(v) for k, v in r.items())
                for r in result["t.result"].rows)
    return {"wall_s": wall, "rows": len(result["t.result"]), "failures": len(result.failures),
            "table_mib": table / 2**20, "rate": rate,
            "digest": hashlib.sha256(rows.encode()).hexdigest()[:12], "sent": pool.traffic["sent"],
            "received": pool.traffic["received"],
            "first_failure": str(result.failures[0]) if result.failures else "",
            "rss_mib": usage.ru_maxrss / 1024, "cpu_s": usage.ru_utime + usage.ru_stime}


@contextlib.contextmanager
def separate_cluster(where: Path, workers: int):
    """``dask scheduler`` and ``dask worker`` as their own processes on loopback; yields the address."""
    address_file = where / "scheduler.json"
    config = where / "dask-config"  # what docs/cluster.md tells a lab to give its workers
    config.mkdir()
    (config / "mocapflow.yaml").write_text("distributed:\n  nanny:\n    pre-spawn-environ:\n"
                                           "      MALLOC_TRIM_THRESHOLD_: null\n")
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "cwd": where,
             "env": dict(os.environ, DASK_CONFIG=str(config))}
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file", str(address_file)], **quiet)
    worker = None
    try:
        while not (address_file.exists() and address_file.stat().st_size):
            time.sleep(0.1)
        address = json.loads(address_file.read_text())["address"]
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers",
                                   str(workers), "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"], **quiet)
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(workers, timeout=120)
        yield address
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
                proc.wait(30)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--items", type=int, nargs="+", default=[72, 720])
    parser.add_argument("--executors", nargs="+",
                        default=["inline", "threads", "processes", "dask", "cluster", "halves"])
    parser.add_argument("--repeat", type=int, default=1, help="runs of each executor, interleaved (default 1)")
    parser.add_argument("--one", nargs=3, metavar=("FOLDER", "EXECUTOR", "SCHEDULER"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        folder, executor, scheduler = args.one
        print(json.dumps(one(folder, executor, None if scheduler == "-" else scheduler)))
        return
    cpus = os.cpu_count() or 1
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        address = stack.enter_context(separate_cluster(Path(tmp), cpus)) if "cluster" in args.executors else "-"
        print(f"BVH clips ({len(clips())} distinct), {cpus} CPUs; each run in its own process, start-up included "
              f"in 'total'; 'through driver' = pickled jobs sent + results received")
        print(f"{'items':>5s} {'executor':10s} {'run s':>7s} {'spread':>6s} {'total s':>7s} {'speed-up':>8s} "
              f"{'items/s':>7s} {'x':>5s} {'rows':>5s} {'same':>4s} {'fail':>4s} {'driver MiB':>10s} {'table MiB':>9s} {'through driver':>14s} {'driver CPU s':>12s}")
        for n in args.items:
            folder = Path(tmp) / f"clips{n}"
            dataset(folder, n)
            runs: dict[str, list] = {e: [] for e in args.executors}
            for _ in range(args.repeat):
                for executor in args.executors:
                    t0 = time.perf_counter()
                    if executor == "halves":
                        r = at_once(halves(folder, cpus))
                    else:
                        out = subprocess.run([sys.executable, __file__, "--one", str(folder), executor,
                                              address if executor == "cluster" else "-"], capture_output=True,
                                             text=True)
                        if out.returncode:
                            print(f"{n:5d} {executor:10s} failed: {out.stderr.strip().splitlines()[-1]}")
                            continue
                        r = json.loads(out.stdout.strip().splitlines()[-1])
                    runs[executor].append(r | {"total_s": time.perf_counter() - t0})
            base = digest = rate = None

            def same(done: list, digest: str) -> str:
                if done[0]["digest"] == "-":
                    return "-"  # halves: two tables
                return "yes" if all(d["digest"] == digest for d in done) else "NO"

            for executor, done in runs.items():
                if not done:
                    continue
                r = min(done, key=lambda r: r["wall_s"])
                base, digest = base or r["wall_s"], digest or r["digest"]
                best_rate = max(d["rate"] for d in done)
                rate = rate or best_rate
                spread = max(d["wall_s"] for d in done) / r["wall_s"]
                moved = r["sent"] + r["received"]
                print(f"{n:5d} {executor:10s} {r['wall_s']:7.2f} {spread:6.2f} {r['total_s']:7.2f} "
                      f"{base / r['wall_s']:7.2f}x {best_rate:7.1f} {best_rate / rate:4.2f}x {r['rows']:5d} "
                      f"{same(done, digest):>4s} {r['failures']:4d} "
                      f"{max(d['rss_mib'] for d in done):10.0f} {r['table_mib']:9.1f} {moved / 1e6:11.1f} MB "
                      f"{r['cpu_s']:12.1f}")
                if r["first_failure"]:
                    print(f"      first failure: {r['first_failure'][:150]}")


if __name__ == "__main__":
    main()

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
``run(..., keep_items=False, keep_events=False)``) and tunes its heap as that command does
(:mod:`mocapflow.flow.executors.heap`; ``MOCAPFLOW_HEAP=system`` measures without), so each line's wall time, the driver's peak memory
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
size in the same invocation; ``same`` says whether the table is identical to inline's; ``x halves`` is the
speed-up as a multiple of the peer's. The goals on 2 cores (issue 32, ``--items 288 720``): processes at
least 0.95 x halves and the separate cluster 0.90 x, and the driver's memory, less the table, the same for
72 and 720 items.

``--sleep MS`` measures the control plane instead (``docs/cluster.md``): each item's work is the node
:func:`sleep_rows` sleeping ``MS`` milliseconds (no CPU), ``Dataset folder -> sleep -> Results table``, so
that ``--workers N`` workers (default 32: one-thread Dask workers, or processes) can be simulated on 2
cores. It prints the items/s the driver sustained once the workers had started, the driver's CPU per item
(``ru_utime + ru_stime`` of the driver's process during the run, its executor's start and its connection
to the cluster included, ``import distributed`` not: a process pays it once, not per item or run, over the
items) and the events the run delivered per item
(the progress the workbench shows: every item must be counted). ``halves`` has no meaning there.

``--output`` sends the table's rows to a partitioned Parquet dataset (``run(..., output=...)``): on Dask each
task's worker writes its part, so the rows do not pass through the driver (``through driver`` shows it);
``same`` compares the rows read back. ``--scheduler ADDRESS`` runs ``cluster`` on a scheduler already
running (its workers started with ``PYTHONPATH=benchmarks`` for sleep mode) instead of starting one here.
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

from mocapflow.data.recording import Recording
from mocapflow.data.table import Table
from mocapflow.flow import JobContext, node

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"


@node("bench.sleep", category="test", register=False)
def sleep_rows(recording: Recording, ctx: JobContext, ms: float = 10.0) -> Table:
    """Sleep ``ms`` milliseconds without reading ``recording``; one row naming the item (the sleep mode's work).

    Imported by its module's name (``bench_dataset``) so that workers find it: the benchmark's folder is on
    their ``sys.path`` (``PYTHONPATH`` for a separate cluster's)."""
    time.sleep(ms / 1000)
    return Table([{"item": ctx.item, "name": recording.metadata.get("name", "")}])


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
    procs = [subprocess.Popen([sys.executable, __file__, "--one", str(f), "inline", "-", "-", "-", "-"],
                              stdout=subprocess.PIPE,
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


def graph(folder: str, executor: str, sleep_ms: float | None):
    """The scale issue's graph over ``folder``, or with ``sleep_ms`` the sleep mode's (module docstring)."""
    from mocapflow.flow import Graph

    g = Graph("dataset")
    g.add("mocapflow.io.folder", "ds", {"pattern": folder})
    if sleep_ms is not None:
        import bench_dataset  # this module by its name, as the workers import it (not __main__)

        g.add(bench_dataset.sleep_rows, "s", {"ms": sleep_ms})
        g.add("mocapflow.sink.table", "t", {"path": ""})
        g.connect("ds", "s.recording")
        g.connect("s", "t.rows")
        return g
    g.add("mocapflow.select.motion", "m")
    g.add("mocapflow.denoise.tangent", "lp", {"cutoff_hz": 6.0})
    g.add("mocapflow.denoise.lifting", "ld", {"threshold_deg": 1.0, "levels": "-3,-2,-1"})
    g.add("mocapflow.measure.distance", "d", {"label": "lifting after low-pass"})
    g.add("mocapflow.sink.table", "t", {"path": f"{folder}.{executor}.csv"})
    for a, b in [("ds", "m.recording"), ("m", "lp.motion"), ("lp", "ld.motion"), ("m", "d.reference"),
                 ("ld", "d.estimate"), ("d", "t.rows")]:
        g.connect(a, b)
    return g


def one(folder: str, executor: str, scheduler: str | None, sleep_ms: float | None = None,
        workers: int | None = None, output: str | None = None) -> dict:
    """Run the graph once in this process; its wall time, rows, traffic, peak memory and driver CPU. With
    ``output`` the table's rows go to that partitioned Parquet dataset (its rows read back for the digest)."""
    import resource

    from mocapflow.flow import make_executor, run
    from mocapflow.flow.executors.heap import reuse_freed_memory

    reuse_freed_memory()  # as `mocapflow run` does (its process worker, LocalCluster and --preload workers too)
    t0 = time.perf_counter()
    g = graph(folder, executor, sleep_ms)
    pool = make_executor("dask" if executor == "cluster" else executor, scheduler=scheduler,
                         workers=None if executor in ("inline", "cluster") else workers)
    collected: list[float] = []  # when the table collected each item (the events' clock)
    counted = {"events": 0, "items": set()}

    def on_event(event) -> None:
        counted["events"] += 1
        if event.item is not None and event.kind in ("finished", "failed", "skipped", "cancelled"):
            counted["items"].add((event.node, event.item))
        if event.node == "t" and event.kind == "finished" and event.item is not None:
            collected.append(event.time)

    if executor in ("dask", "cluster"):
        import distributed  # noqa: F401 - imported once per process, before the run's clock (module docstring)
    before = resource.getrusage(resource.RUSAGE_SELF)
    result = run(g, pool, cache=False, keep_items=False, keep_events=False, on_event=on_event, output=output)
    wall = time.perf_counter() - t0
    usage = resource.getrusage(resource.RUSAGE_SELF)
    if output is not None:  # (after the clock: reading the rows back is not the run's)
        from mocapflow.io import partitioned

        result.outputs["t.result"] = partitioned.read(output, "t")
    half = len(collected) // 2
    rate = (len(collected) - 1 - half) / (collected[-1] - collected[half]) if len(collected) > 3 else 0.0
    rows = json.dumps([dict(r) for r in result["t.result"]], sort_keys=True, default=str)
    table = sum(sys.getsizeof(r) + sum(sys.getsizeof(k) + sys.getsizeof(v) for k, v in r.items())
                for r in result["t.result"].rows)
    return {"wall_s": wall, "rows": len(result["t.result"]), "failures": len(result.failures),
            "table_mib": table / 2**20, "rate": rate, "items": result.items,
            "digest": hashlib.sha256(rows.encode()).hexdigest()[:12], "sent": pool.traffic["sent"],
            "received": pool.traffic["received"], "events": counted["events"],
            "ended": len(counted["items"]),  # (node, item) pairs that ended: every item on every node
            "first_failure": str(result.failures[0]) if result.failures else "",
            "rss_mib": usage.ru_maxrss / 1024, "cpu_s": usage.ru_utime + usage.ru_stime,
            "run_cpu_s": usage.ru_utime + usage.ru_stime - before.ru_utime - before.ru_stime}


@contextlib.contextmanager
def separate_cluster(where: Path, workers: int):
    """``dask scheduler`` and ``dask worker`` as their own processes on loopback; yields the address."""
    address_file = where / "scheduler.json"
    config = where / "dask-config"  # what docs/cluster.md tells a lab to give its workers
    config.mkdir()
    (config / "mocapflow.yaml").write_text("distributed:\n  nanny:\n    pre-spawn-environ:\n"
                                           "      MALLOC_TRIM_THRESHOLD_: null\n")
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "cwd": where,
             "env": dict(os.environ, DASK_CONFIG=str(config),  # the workers import bench_dataset (sleep mode)
                         PYTHONPATH=os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")]))}
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file", str(address_file)], **quiet)
    worker = None
    try:
        while not (address_file.exists() and address_file.stat().st_size):
            time.sleep(0.1)
        address = json.loads(address_file.read_text())["address"]
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers",
                                   str(workers), "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1",
                                   "--preload", "mocapflow.flow.executors.heap"], **quiet)
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(workers, timeout=120)
        yield address
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
                proc.wait(30)


def run_one(folder: Path, executor: str, address: str, sleep_ms: float | None, workers: int | None,
            output: bool = False) -> dict | str:
    """One run of ``executor`` in a fresh process: its figures, or the last line of its error. With ``output``
    the rows go to a fresh Parquet dataset beside ``folder``."""
    where = "-"
    if output:
        where = str(folder.with_name(f"{folder.name}.{executor}.{time.monotonic_ns()}.parquet"))
    out = subprocess.run([sys.executable, __file__, "--one", str(folder), executor,
                          address if executor == "cluster" else "-", "-" if sleep_ms is None else str(sleep_ms),
                          "-" if workers is None else str(workers), where], capture_output=True, text=True)
    if out.returncode:
        return out.stderr.strip().splitlines()[-1]
    return json.loads(out.stdout.strip().splitlines()[-1])


def sleep_mode(args, tmp: str, address: str, workers: int) -> None:
    """The control plane's figures (module docstring): items/s and driver CPU per item, fastest of the repeats."""
    print(f"sleep mode: {args.sleep:g} ms an item, {workers} workers (one thread each); load average "
          f"{os.getloadavg()[0]:.1f} at the start; each run in its own process")
    print(f"{'items':>6s} {'executor':10s} {'run s':>7s} {'items/s':>8s} {'ceiling':>8s} {'driver CPU ms/item':>18s} "
          f"{'events/item':>11s} {'all counted':>11s} {'rows':>6s} {'fail':>4s}")
    for n in args.items:
        folder = Path(tmp) / f"clips{n}"
        dataset(folder, n)
        runs: dict[str, list] = {e: [] for e in args.executors if e != "halves"}
        for _ in range(args.repeat):
            for executor in runs:
                r = run_one(folder, executor, address, args.sleep, workers, args.output)
                if isinstance(r, str):
                    print(f"{n:6d} {executor:10s} failed: {r}")
                    continue
                runs[executor].append(r)
        for executor, done in runs.items():
            if not done:
                continue
            r = max(done, key=lambda r: r["rate"])
            lanes = 1 if executor == "inline" else workers
            counted = "yes" if all(d["ended"] == 3 * d["items"] for d in done) else "NO"
            print(f"{n:6d} {executor:10s} {r['wall_s']:7.2f} {r['rate']:8.0f} {lanes * 1000 / args.sleep:8.0f} "
                  f"{1000 * min(d['run_cpu_s'] for d in done) / n:18.2f} {r['events'] / n:11.1f} {counted:>11s} "
                  f"{r['rows']:6d} {r['failures']:4d}")
            if r["first_failure"]:
                print(f"      first failure: {r['first_failure'][:150]}")
    print(f"load average {os.getloadavg()[0]:.1f} at the end")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--items", type=int, nargs="+", default=None,
                        help="items per dataset (default 72 720; 4000 in sleep mode)")
    parser.add_argument("--executors", nargs="+", default=None,
                        help="default inline threads processes dask cluster halves; processes cluster in sleep mode")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each executor, interleaved (default 1)")
    parser.add_argument("--sleep", type=float, metavar="MS", default=None,
                        help="sleep mode: each item's work is a sleep of MS milliseconds (the control plane's cost)")
    parser.add_argument("--workers", type=int, default=None,
                        help="workers of processes, dask and the cluster (default: one per CPU; 32 in sleep mode)")
    parser.add_argument("--scheduler", metavar="ADDRESS", default=None,
                        help="run 'cluster' on this running Dask scheduler instead of starting one here (its workers "
                             "must import bench_dataset in sleep mode: PYTHONPATH=benchmarks)")
    parser.add_argument("--output", action="store_true",
                        help="the table's rows to a partitioned Parquet dataset (run(..., output=...)): on Dask "
                             "written by the workers, not through the driver")
    parser.add_argument("--one", nargs=6, metavar=("FOLDER", "EXECUTOR", "SCHEDULER", "SLEEP", "WORKERS", "OUTPUT"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        folder, executor, scheduler, sleep_ms, workers, output = args.one
        print(json.dumps(one(folder, executor, None if scheduler == "-" else scheduler,
                             None if sleep_ms == "-" else float(sleep_ms), None if workers == "-" else int(workers),
                             None if output == "-" else output)))
        return
    cpus = os.cpu_count() or 1
    sleeping = args.sleep is not None
    args.items = args.items or ([4000] if sleeping else [72, 720])
    args.executors = args.executors or (["processes", "cluster"] if sleeping else
                                        ["inline", "threads", "processes", "dask", "cluster", "halves"])
    workers = args.workers or (32 if sleeping else cpus)
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        address = args.scheduler or (stack.enter_context(separate_cluster(Path(tmp), workers))
                                     if "cluster" in args.executors else "-")
        if args.scheduler:
            from distributed import Client

            with Client(args.scheduler, timeout=60) as client:
                workers = args.workers or sum(client.nthreads().values())
        if sleeping:
            sleep_mode(args, tmp, address, workers)
            return
        print(f"BVH clips ({len(clips())} distinct), {cpus} CPUs, {workers} workers; load average "
              f"{os.getloadavg()[0]:.1f} at the start; each run in its own process, start-up included "
              f"in 'total'; 'through driver' = pickled jobs sent + results received; 'x halves' = speed-up / "
              f"halves' speed-up")
        print(f"{'items':>5s} {'executor':10s} {'run s':>7s} {'spread':>6s} {'total s':>7s} {'speed-up':>8s} "
              f"{'x halves':>8s} {'items/s':>7s} {'x':>5s} {'rows':>5s} {'same':>4s} {'fail':>4s} {'driver MiB':>10s} "
              f"{'table MiB':>9s} {'through driver':>14s} {'driver CPU s':>12s}")
        for n in args.items:
            folder = Path(tmp) / f"clips{n}"
            dataset(folder, n)
            runs: dict[str, list] = {e: [] for e in args.executors}
            for _ in range(args.repeat):
                for executor in args.executors:
                    t0 = time.perf_counter()
                    r = at_once(halves(folder, cpus)) if executor == "halves" else \
                        run_one(folder, executor, address, None, args.workers, args.output)
                    if isinstance(r, str):
                        print(f"{n:5d} {executor:10s} failed: {r}")
                        continue
                    runs[executor].append(r | {"total_s": time.perf_counter() - t0})
            base = digest = rate = None
            fastest = {e: min(done, key=lambda r: r["wall_s"]) for e, done in runs.items() if done}
            ceiling = fastest["halves"]["wall_s"] if "halves" in fastest else None

            def same(done: list, digest: str) -> str:
                if done[0]["digest"] == "-":
                    return "-"  # halves: two tables
                return "yes" if all(d["digest"] == digest for d in done) else "NO"

            for executor, done in runs.items():
                if not done:
                    continue
                r = fastest[executor]
                base, digest = base or r["wall_s"], digest or r["digest"]
                best_rate = max(d["rate"] for d in done)
                rate = rate or best_rate
                spread = max(d["wall_s"] for d in done) / r["wall_s"]
                moved = r["sent"] + r["received"]
                of_halves = f"{ceiling / r['wall_s']:7.2f}x" if ceiling else f"{'-':>8s}"
                print(f"{n:5d} {executor:10s} {r['wall_s']:7.2f} {spread:6.2f} {r['total_s']:7.2f} "
                      f"{base / r['wall_s']:7.2f}x {of_halves} {best_rate:7.1f} {best_rate / rate:4.2f}x {r['rows']:5d} "
                      f"{same(done, digest):>4s} {r['failures']:4d} "
                      f"{max(d['rss_mib'] for d in done):10.0f} {r['table_mib']:9.1f} {moved / 1e6:11.1f} MB "
                      f"{r['cpu_s']:12.1f}")
                if r["first_failure"]:
                    print(f"      first failure: {r['first_failure'][:150]}")
        print(f"load average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()

"""Benchmarks of the data-flow engine (``python benchmarks/bench_flow.py [--items N]``).

(a) Overhead per node firing: a source and a 10-node chain of trivial nodes
    over N items (default 10,000, so 100,000 firings), inline and on the thread
    executor, beside ``dask.threaded.get`` on the equivalent task graph
    (10 x N tasks) in the same run; wall time and this process's CPU time (on a
    shared, loaded machine the CPU time is the steadier figure).
(b) Pipeline overlap: 4 stages of GIL-releasing numpy work (matrix products,
    BLAS restricted to one thread so the engine provides the parallelism) over
    40 items, thread executor vs inline, on this machine's cores.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: one BLAS thread per job
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402
from typing import Iterator  # noqa: E402

import dask.threaded  # noqa: E402
import numpy as np  # noqa: E402

from mocapflow.flow import Graph, node, run  # noqa: E402


@node("bench.items", register=False)
def items(n: int = 10) -> Iterator[int]:
    yield from range(n)


@node("bench.inc", register=False)
def inc(x: int) -> int:
    return x + 1


def inc_plain(x: int) -> int:
    return x + 1


def chain_graph(n_items: int, length: int = 10) -> Graph:
    g = Graph()
    g.add(items, "src", {"n": n_items})
    prev = "src"
    for i in range(length):
        g.add(inc, f"n{i}")
        g.connect(prev, f"n{i}.x")
        prev = f"n{i}"
    return g


def best_of(fn, repeat: int) -> float:
    return best_of_with_cpu(fn, repeat)[0]


def best_of_with_cpu(fn, repeat: int) -> tuple[float, float]:
    """The least wall time and the least CPU time (of this process, all its threads) of ``repeat`` calls."""
    walls, cpus = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return min(walls), min(cpus)


def bench_overhead(n_items: int, repeat: int) -> None:
    firings = 10 * n_items
    g = chain_graph(n_items)
    check = run(g, "inline", cache=False, keep_events=False)
    assert check["n9.out"] == [i + 10 for i in range(n_items)]
    rows = []
    for executor in ("inline", "threads"):
        for keep in (True, False):
            t = best_of_with_cpu(lambda: run(g, executor, cache=False, keep_events=keep), repeat)
            rows.append((f"mocapflow {executor}, events {'kept' if keep else 'streamed only'}", t))
    dsk = {}
    for i in range(n_items):
        dsk[("n0", i)] = (inc_plain, i)
        for k in range(1, 10):
            dsk[(f"n{k}", i)] = (inc_plain, (f"n{k - 1}", i))
    keys = [("n9", i) for i in range(n_items)]
    assert dask.threaded.get(dsk, keys[:3]) == (10, 11, 12)
    t_dask, c_dask = best_of_with_cpu(lambda: dask.threaded.get(dsk, keys, num_workers=os.cpu_count()), repeat)
    print(f"(a) overhead per node firing: 10-node chain x {n_items} items = {firings} firings, "
          f"best of {repeat}, {os.cpu_count()} CPUs")
    for name, (t, c) in rows:
        print(f"    {name:<40} {t:7.2f} s  {1e6 * t / firings:6.1f} us/firing  {t / t_dask:5.2f} x dask"
              f"   CPU {1e6 * c / firings:6.1f} us/firing  {c / c_dask:5.2f} x dask")
    print(f"    {'dask.threaded.get (same task graph)':<40} {t_dask:7.2f} s  {1e6 * t_dask / firings:6.1f} us/task"
          f"                   CPU {1e6 * c_dask / firings:6.1f} us/task")


def bench_pipeline(n_items: int, size: int, repeat: int) -> None:
    rng = np.random.default_rng(0)
    m = rng.normal(size=(size, size)) / np.sqrt(size)

    @node("bench.make", register=False)
    def make(i: int) -> np.ndarray:
        return np.random.default_rng(i).normal(size=(size, size))

    @node("bench.stage", register=False)
    def stage(x: np.ndarray, power: int = 1) -> np.ndarray:
        for _ in range(power):
            x = np.tanh(x @ m)
        return x

    g = Graph()
    g.add(items, "src", {"n": n_items})
    g.add(make, "make")
    g.connect("src", "make.i")
    prev = "make"
    for k in range(4):
        g.add(stage, f"stage{k}", {"power": 2})
        g.connect(prev, f"stage{k}.x")
        prev = f"stage{k}"
    inline = run(g, "inline", cache=False)
    threads = run(g, "threads", cache=False)
    assert all(np.array_equal(a, b) for a, b in zip(inline["stage3.out"], threads["stage3.out"]))
    t_inline = best_of(lambda: run(g, "inline", cache=False), repeat)
    t_threads = best_of(lambda: run(g, "threads", cache=False), repeat)
    print(f"(b) 4-stage numpy pipeline ({size}x{size} products, 2 per stage), {n_items} items, best of {repeat}")
    print(f"    inline  {t_inline:6.2f} s")
    print(f"    threads {t_threads:6.2f} s  ({os.cpu_count()} workers)  speed-up {t_inline / t_threads:4.2f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--items", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    bench_overhead(args.items, args.repeat)
    bench_pipeline(40, 400, args.repeat)


if __name__ == "__main__":
    main()

"""Test-only data types and nodes for the flow tests and ``mocapflow run --import flow_nodes``."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Iterator, Literal, NamedTuple

import numpy as np

from mocapflow.data.registry import TypeRegistry, register_type
from mocapflow.flow import Graph, JobContext, Range, node

types = TypeRegistry()
if "test.Signal" not in types:
    @register_type("test.Signal", "a test signal")
    class Signal:
        def __init__(self, data):
            self.data = np.asarray(data, dtype=float)

    @register_type("test.Angle", "a test angle signal")
    class Angle(Signal):
        pass
else:
    Signal, Angle = types.by_name("test.Signal").cls, types.by_name("test.Angle").cls

RUNS: list[str] = []
"""Names of the nodes that ran in this process (inline and threads only)."""


@node("test.count", category="sources")
def count(n: Annotated[int, Range(0, 10_000)] = 3, start: int = 0) -> Iterator[int]:
    """Emit start, start+1, ... (n items)."""
    yield from range(start, start + n)


@node("test.ramp")
def ramp(k: int, length: Annotated[int, Range(1, 1000)] = 4) -> np.ndarray:
    """An array k, k+1, ... of ``length`` values."""
    RUNS.append("ramp")
    return np.arange(k, k + length, dtype=float)


@node("test.scale", category="maths")
def scale(x: np.ndarray, factor: Annotated[float, Range(-100, 100)] = 2.0) -> np.ndarray:
    """Multiply by ``factor``."""
    RUNS.append("scale")
    return x * factor


@node("test.offset", category="maths")
def offset(x: np.ndarray, by: float = 1.0) -> np.ndarray:
    RUNS.append("offset")
    return x + by


class Stats(NamedTuple):
    mean: float
    peak: float


@node("test.stats", category="analysis")
def stats(x: np.ndarray) -> Stats:
    RUNS.append("stats")
    return Stats(float(np.mean(x)), float(np.max(x)))


@node("test.add", category="maths")
def add(a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """a + b (b optional)."""
    return a if b is None else a + b


@node("test.constant", category="sources")
def constant(value: float = 10.0) -> np.ndarray:
    RUNS.append("constant")
    return np.array([value])


@node("test.fail_on", category="test")
def fail_on(k: int, bad: int = 1) -> int:
    """Raise on item value ``bad``."""
    if k == bad:
        raise ValueError(f"bad item {k}")
    return k * 10


@node("test.slow", category="test")
def slow(k: int, ctx: JobContext, seconds: float = 30.0) -> int:
    """Sleep cooperatively, reporting progress; return early when cancelled."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        if ctx.cancelled:
            return -1
        ctx.progress(time.monotonic() - t0, seconds)
        time.sleep(0.01)
    return k


@node("test.chatty", category="test")
def chatty(k: int, ctx: JobContext) -> int:
    ctx.log.info("working on %d", k)
    return k


@node("test.make_signal")
def make_signal(k: int, mode: Literal["signal", "angle"] = "signal") -> Signal:
    return (Angle if mode == "angle" else Signal)([k])


@node("test.make_angle")
def make_angle(k: int) -> Angle:
    return Angle([k])


@node("test.use_angle")
def use_angle(a: Angle) -> float:
    return float(a.data[0])


@node("test.files", category="sources")
class Files:
    """One item per file matching ``pattern`` in ``folder``, sorted."""

    def __init__(self, folder: Path = Path("."), pattern: str = "*.npy") -> None:
        self.folder, self.pattern = folder, pattern

    def items(self) -> Iterator[Path]:
        return iter(sorted(self.folder.glob(self.pattern)))


@node("test.load_npy", category="io")
def load_npy(path: Path) -> np.ndarray:
    return np.load(path)


@node("test.total", category="sinks")
class Total:
    """Sum the means of all items, in item order; also the list of them."""

    def __init__(self, scale: float = 1.0) -> None:
        self.scale, self.seen = scale, []

    def collect(self, x: float) -> None:
        self.seen.append(x)

    def result(self) -> list:
        return [v * self.scale for v in self.seen]


# ---- faults (tests/test_flow_faults.py) ------------------------------------------------------
def _kill_this_worker() -> None:
    """SIGKILL the current process, which must be a worker process (never the test run itself)."""
    import multiprocessing
    import os
    import signal

    if multiprocessing.parent_process() is None:
        raise RuntimeError("refusing to kill the main process: use the process or Dask executor")
    os.kill(os.getpid(), signal.SIGKILL)


@node("test.hang", category="test")
def hang(k: int, bad: int = 1, seconds: float = 30.0) -> int:
    """Sleep ``seconds`` (not cooperatively) on item value ``bad``; else return k."""
    if k == bad:
        time.sleep(seconds)
    return k


@node("test.wrong_type", category="test")
def wrong_type(k: int, bad: int = 1) -> int:
    """Return a str instead of the declared int on item value ``bad``."""
    return f"{k}" if k == bad else k  # type: ignore[return-value]


@node("test.save_item", category="test")
def save_item(k: int, folder: Path = Path("."), die_on: int = -1, always: bool = False) -> Path:
    """Write ``item<k>.npy`` (1000 values) atomically into ``folder``; on item value ``die_on``
    kill the worker process halfway through the write: on the first attempt only (a marker
    file in ``folder`` remembers it) or, with ``always``, on every attempt."""
    from mocapflow.atomic import atomic_path

    data = np.arange(1000, dtype=float) + k
    target = folder / f"item{k}.npy"
    with atomic_path(target) as tmp:
        raw = data.tobytes()
        with open(tmp, "wb") as fh:
            fh.write(raw[: len(raw) // 2])
            fh.flush()
            if k == die_on:
                marker = folder / f".attempted-{k}"
                if always or not marker.exists():
                    marker.touch()
                    _kill_this_worker()
            fh.write(raw[len(raw) // 2:])
    return target


@node("test.load_raw", category="test")
def load_raw(path: Path) -> float:
    """The mean of the values in a file written by ``test.save_item``."""
    return float(np.mean(np.fromfile(path)))


# ---- graphs ----------------------------------------------------------------------------------
def chain_graph(n: int = 5) -> Graph:
    """``n`` items through a chain of four per-item nodes, each passing on an 8 kB array:
    ``src -> r (ramp of 1000) -> s (scale) -> o (offset) -> st (stats)``."""
    g = Graph()
    g.add(count, "src", {"n": n})
    g.add(ramp, "r", {"length": 1000})
    g.add(scale, "s")
    g.add(offset, "o")
    g.add(stats, "st")
    for a, b in [("src", "r.k"), ("r", "s.x"), ("s", "o.x"), ("o", "st.x")]:
        g.connect(a, b)
    return g

"""The thread executor's window: wide for short jobs (a hand-over costs more than they do), narrow for long
ones (the memory in use stays that of a few items per thread); the other executors keep the scheduler's
default; a run's ``window`` still bounds the items in work."""

from __future__ import annotations

import threading
import time
from typing import Iterator

import pytest

from mocapflow.flow import Graph, node, run
from mocapflow.flow.executors import InlineExecutor, ProcessExecutor, ThreadExecutor
from mocapflow.flow.executors.threads import FED_S


@node("t4.items", register=False)
def items(n: int = 10) -> Iterator[int]:
    yield from range(n)


class _InWork:
    """Counts the items between their first and last job (``enter``, ``leave``), and the most at once."""

    def __init__(self) -> None:
        self.now = self.most = 0
        self._lock = threading.Lock()

    def enter(self) -> None:
        with self._lock:
            self.now += 1
            self.most = max(self.most, self.now)

    def leave(self) -> None:
        with self._lock:
            self.now -= 1


def _chain(n_items: int, seconds: float, length: int = 4) -> tuple[Graph, _InWork]:
    """``items`` and a chain of ``length`` jobs per item, each of which sleeps ``seconds`` (0: none)."""
    seen = _InWork()

    @node("t4.first", register=False)
    def first(x: int, seconds: float = 0.0) -> int:
        seen.enter()
        if seconds:
            time.sleep(seconds)
        return x

    @node("t4.step", register=False)
    def step(x: int, seconds: float = 0.0) -> int:
        if seconds:
            time.sleep(seconds)
        return x + 1

    @node("t4.last", register=False)
    def last(x: int) -> int:
        seen.leave()
        return x

    g = Graph()
    g.add(items, "src", {"n": n_items})
    g.add(first, "n0", {"seconds": seconds})
    g.connect("src", "n0.x")
    prev = "n0"
    for i in range(1, length):
        g.add(step, f"n{i}", {"seconds": seconds})
        g.connect(prev, f"n{i}.x")
        prev = f"n{i}"
    g.add(last, "end")
    g.connect(prev, "end.x")
    return g, seen


def test_short_jobs_widen_the_window_to_16_items_a_thread():
    executor = ThreadExecutor(2)
    assert executor.window == 4  # 2 a thread before a job has run
    g, seen = _chain(2000, 0.0)
    result = run(g, executor, cache=False, keep_events=False)
    assert result["end.out"] == [i + 3 for i in range(2000)]
    assert seen.now == 0
    assert seen.most > 8  # more than the 2 a thread of the jobs that are not short


def test_long_jobs_keep_2_items_a_thread_in_work():
    executor = ThreadExecutor(2)
    g, seen = _chain(24, 0.002)  # 2 ms a job: well over FED_S / 16
    assert 0.002 > FED_S / 2
    result = run(g, executor, cache=False, keep_events=False)
    assert result["end.out"] == [i + 3 for i in range(24)]
    assert 2 <= seen.most <= 4
    assert executor.window == 4


def test_a_run_window_still_bounds_the_items_in_work_on_threads():
    g, seen = _chain(500, 0.0)
    result = run(g, ThreadExecutor(2), cache=False, keep_events=False, window=3)
    assert result["end.out"][-1] == 499 + 3
    assert seen.most <= 3


@pytest.mark.parametrize("executor, window", [(InlineExecutor(), 4), (ProcessExecutor(1), 4), (ProcessExecutor(2), 6),
                                             (ProcessExecutor(3), 9)])
def test_the_other_executors_windows(executor, window):
    """Inline: two tasks; processes: the two a worker holds (DEPTH) and one waiting for each."""
    assert executor.window == window

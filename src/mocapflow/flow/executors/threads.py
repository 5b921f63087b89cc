"""The thread executor: a pool of threads sized to ``os.cpu_count()``, fed by one queue (the default:
numpy and native code release the GIL).

A hand-over between threads (a thread woken, the GIL passed: about 10 µs) costs more than a short job. With
the 2 items per thread of the scheduler's default window, a pool running jobs of a few µs runs dry at each
round of items and each job pays a hand-over; so :attr:`ThreadExecutor.window` keeps :data:`FED_S` of work
per thread in the window, from the mean time its jobs have taken so far: 2 items per thread for jobs of
100 µs or more (the memory in use stays that of a few items per thread), up to 16 for short ones (as on
Dask).

Jobs see the live context: their events are emitted from the pool's threads as they happen, and
``ctx.cancelled`` is the run's token. A job past its ``timeout`` (enforced from :meth:`ThreadExecutor.poll`,
which the scheduler calls about every 50 ms while a run has timed jobs) is delivered as failed, ``"timed
out after N s"``; a hung Python thread cannot be killed, so the pool abandons it (its result and events are
dropped, it is never joined) and starts a replacement thread.
"""

from __future__ import annotations

import os
import queue
import threading
import time
from dataclasses import dataclass

from mocapflow.flow.executors.base import Executor, JobCall, Outcome, execute_call, muted, timed_out

__all__ = ["ThreadExecutor", "FED_S"]

FED_S = 2e-4
"""Seconds of jobs per thread the default window holds: at 10 µs a hand-over, a job of 0.1 ms or more (2
items a thread) loses under a tenth of its time to it. Jobs of a few µs get 16 items a thread
(``benchmarks/bench_flow.py``, 2 cores: a firing on threads 0.23 x ``dask.threaded.get``'s task with 2
items a thread, 0.12 x with 16, inline 0.10 x)."""


@dataclass(slots=True)
class _Running:
    """A timed job on a thread of :class:`ThreadExecutor`: abandoned with its ``thread`` past ``deadline``."""

    call: JobCall
    deadline: float
    thread: threading.Thread


class ThreadExecutor(Executor):
    """A pool of ``workers`` threads (default ``os.cpu_count()``) fed by one queue.

    A job that outlives its timeout is abandoned with its thread (which is never
    joined and exits when the job returns) and a new thread takes its place."""

    name = "threads"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or os.cpu_count() or 1
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._threads: list[threading.Thread] = []
        self._timed: dict[int, _Running] = {}
        self._abandoned: set[int] = set()
        self._lock = threading.Lock()
        self._spawned = 0
        self._job_s = FED_S / 2
        """The mean time of a job in this run so far (an exponential mean, over the last 16 or so)."""

    @property
    def window(self) -> int:
        """Items the scheduler keeps in work (asked at each admission): per thread, :data:`FED_S` over the
        mean time of a job, at least 2 and at most 16."""
        return self.workers * min(16, max(2, int(FED_S / max(self._job_s, 1e-9))))  # a clock may tell 0

    def start(self, deliver, emit, token, *, recipe=None) -> None:
        super().start(deliver, emit, token, recipe=recipe)
        self._job_s = FED_S / 2
        self._threads = [self._spawn() for _ in range(self.workers)]

    def _spawn(self) -> threading.Thread:
        thread = threading.Thread(target=self._work, name=f"mocapflow-worker-{self._spawned}", daemon=True)
        self._spawned += 1
        thread.start()
        return thread

    def _work(self) -> None:
        get, deliver, emit, token, clock = self._queue.get, self._deliver, self._emit, self._token, time.perf_counter
        while (call := get()) is not None:
            if token.cancelled:
                deliver(Outcome.cancelled(call.job_id))
                continue
            emit("started", call.node, call.item)
            if call.timeout is None:
                began = clock()
                outcome = execute_call(call, emit, token)
                self._job_s += (clock() - began - self._job_s) / 16  # by any thread: an update lost is harmless
                deliver(outcome)
                continue
            with self._lock:
                self._timed[call.job_id] = _Running(call, time.monotonic() + call.timeout,
                                                    threading.current_thread())
            outcome = execute_call(call, muted(emit, self._abandoned, call.job_id), token)
            with self._lock:
                if self._timed.pop(call.job_id, None) is None:  # timed out: abandoned and replaced
                    return
            deliver(outcome)

    def poll(self) -> None:
        if not self._timed:
            return
        now = time.monotonic()
        with self._lock:
            expired = [job for job in self._timed.values() if job.deadline <= now]
            for job in expired:
                del self._timed[job.call.job_id]
                self._abandoned.add(job.call.job_id)
        for job in expired:
            self._threads.remove(job.thread)
            self._threads.append(self._spawn())
            self._deliver(timed_out(job.call))

    def submit(self, call: JobCall) -> None:
        self._queue.put(call)

    def shutdown(self, cancel: bool = False) -> None:
        for _ in self._threads:
            self._queue.put(None)
        if not cancel:
            for t in self._threads:
                t.join()

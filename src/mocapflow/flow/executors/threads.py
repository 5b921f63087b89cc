"""The thread executor: a pool of threads sized to ``os.cpu_count()``, fed by one queue (the default:
numpy and native code release the GIL).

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

__all__ = ["ThreadExecutor"]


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

    def start(self, deliver, emit, token, *, recipe=None) -> None:
        super().start(deliver, emit, token, recipe=recipe)
        self._threads = [self._spawn() for _ in range(self.workers)]

    def _spawn(self) -> threading.Thread:
        thread = threading.Thread(target=self._work, name=f"mocapflow-worker-{self._spawned}", daemon=True)
        self._spawned += 1
        thread.start()
        return thread

    def _work(self) -> None:
        get, deliver, emit, token = self._queue.get, self._deliver, self._emit, self._token
        while (call := get()) is not None:
            if token.cancelled:
                deliver(Outcome.cancelled(call.job_id))
                continue
            emit("started", call.node, call.item)
            if call.timeout is None:
                deliver(execute_call(call, emit, token))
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

"""The inline executor: each job at once in the scheduler's thread, one at a time (tests, debugging).

Events are emitted live and ``started`` means "running". A job with a ``timeout`` runs in a helper thread
that the scheduler waits for at most that long; past it the job is delivered as failed, ``"timed out after
N s"``, and the thread is abandoned (it goes on, its result and events are dropped).
"""

from __future__ import annotations

import queue
import threading

from mocapflow.flow.executors.base import Executor, JobCall, Outcome, execute_call, muted, timed_out

__all__ = ["InlineExecutor"]


class InlineExecutor(Executor):
    """Runs each job at once in the scheduler's thread (a job with a timeout in a helper thread)."""

    name = "inline"

    def __init__(self) -> None:
        self._abandoned: set[int] = set()

    def submit(self, call: JobCall) -> None:
        self._emit("started", call.node, call.item)
        if call.timeout is None:
            self._deliver(execute_call(call, self._emit, self._token))
            return
        result: queue.SimpleQueue[Outcome] = queue.SimpleQueue()
        emit = muted(self._emit, self._abandoned, call.job_id)
        threading.Thread(target=lambda: result.put(execute_call(call, emit, self._token)),
                         name=f"mocapflow-inline-{call.node}", daemon=True).start()
        try:
            self._deliver(result.get(timeout=call.timeout))
        except queue.Empty:  # abandoned: the thread goes on, its result is dropped
            self._abandoned.add(call.job_id)
            self._deliver(timed_out(call))

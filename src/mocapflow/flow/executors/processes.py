"""The process executor: a pool of worker processes, one pipe each, run by a dispatcher thread.

Node functions must be importable (the calls are pickled); a job's context events are buffered and arrive
with its result, ``started`` means "sent to a worker", and ``ctx.cancelled`` works through a shared
``multiprocessing.Event``. Each worker rebuilds the run's registry from its recipe and runs the kernel on
its own thread (``MOCAPFLOW_THREADS=1``).

Faults on processes
-------------------
* **A node hangs**: a job past its ``timeout`` has the worker process running it killed (``SIGKILL``) and
  is delivered as failed, ``"timed out after N s"``; a new worker takes its place. The clock starts once
  the worker has said it is ready (set up and importing nothing more), so a worker's start-up on a loaded
  machine is not counted against the job. A timed-out job is not retried.
* **A worker process dies** (killed, crashed): the job it was running is resubmitted up to ``retries``
  times (default 1; a ``log`` event at level ``warning`` says so), then delivered as failed, ``"worker
  process died (signal 9)"``. The executor runs its own pool (no ``concurrent.futures``), so it knows which
  job each worker runs: a death costs that job an attempt and no other job is lost or re-run.
* **Ctrl-C** (``SIGINT``, which a terminal sends to the workers too): the workers ignore it, and the driver
  cancels the run (``mocapflow run``); a worker that dies once the run is cancelled ends its job
  ``cancelled``.
"""

from __future__ import annotations

import collections
import dataclasses
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import threading
import time
import traceback
from dataclasses import dataclass
from typing import Any

from mocapflow.flow.context import CancelToken
from mocapflow.flow.executors.base import Executor, JobCall, Outcome, OutcomeKind, execute_call, timed_out
from mocapflow.registry import Recipe, adopt

__all__ = ["ProcessExecutor", "KEPT"]


def _died(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        return f"worker process died (signal {-exitcode})"
    return f"worker process died (exit code {exitcode})"


_worker_token: CancelToken | None = None
"""In a process-pool worker: the run's cancellation flag, shared with the parent."""


class _SharedToken(CancelToken):
    """A :class:`CancelToken` over a ``multiprocessing.Event``, visible across processes."""

    def __init__(self, event: Any) -> None:
        self._event = event


def _init_worker(event: Any, recipe: Recipe | None) -> None:
    """Set up a forked worker process: the run's cancellation flag, its registry, and the kernel on this
    process's own thread (``MOCAPFLOW_THREADS=1``): the pool's processes are the parallelism, and the
    kernel's rayon threads, if the parent had started them, do not survive a fork (a call would hang).
    A Ctrl-C (``SIGINT`` to the terminal's process group) is left to the parent, which cancels the run
    through that flag: a worker does not die of it in the middle of a job."""
    global _worker_token
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ["MOCAPFLOW_THREADS"] = "1"
    _worker_token = _SharedToken(event)
    adopt(recipe)


def _remote(call: JobCall) -> Outcome:
    return execute_call(call, token=_worker_token)


@dataclass(slots=True)
class _Attempt:
    """A job of :class:`ProcessExecutor`, waiting or on a worker: ``attempt`` 0 is the first run,
    1 the first rerun after its worker process died."""

    call: JobCall
    attempt: int = 0


KEPT = 8
"""Outcomes a process worker keeps the values of (its last ones that finished), so that the jobs after them
that it runs are sent references to those values instead of the values."""


@dataclass(frozen=True, slots=True)
class _Kept:
    """In a call sent to a process worker: output ``pos`` of job ``job_id``, which that worker kept."""

    job_id: int
    pos: int


class _Worker:
    """One worker process of :class:`ProcessExecutor`, the job it runs, whether it has said it is
    ``ready`` (set up; an empty message, the first it sends), and a mirror of what it keeps: ``kept``
    (job id -> its values, the worker's last :data:`KEPT` finished jobs, oldest first) and ``where``
    (``id(value)`` -> ``(job id, position)`` of each of those values)."""

    __slots__ = ("process", "conn", "job", "deadline", "dead", "ready", "kept", "where")

    def __init__(self, context: Any, event: Any, recipe: Recipe | None) -> None:
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child, event, recipe), daemon=True,
                                       name="mocapflow-process-worker")
        self.process.start()
        child.close()
        self.job: _Attempt | None = None
        self.deadline: float | None = None
        self.dead = self.ready = False
        self.kept: collections.OrderedDict[int, tuple] = collections.OrderedDict()
        self.where: dict[int, tuple[int, int]] = {}

    def keep(self, outcome: Outcome) -> None:
        """Mirror what the worker does with a finished job's values: keep them, forget the oldest beyond
        :data:`KEPT`."""
        self.kept[outcome.job_id] = outcome.values
        for pos, value in enumerate(outcome.values):
            self.where[id(value)] = (outcome.job_id, pos)
        if len(self.kept) > KEPT:
            _, old = self.kept.popitem(last=False)
            for value in old:
                self.where.pop(id(value), None)

    def refer(self, call: JobCall) -> JobCall:
        """``call`` with the values this worker keeps replaced by references to them."""
        if not any(id(v) in self.where for v in call.kwargs.values()):
            return call
        kwargs = {pin: _Kept(*self.where[id(v)]) if id(v) in self.where else v for pin, v in call.kwargs.items()}
        return dataclasses.replace(call, kwargs=kwargs)


def _deadline(call: JobCall) -> float | None:
    """When ``call``, starting now, times out (``None``: never)."""
    return None if call.timeout is None else time.monotonic() + call.timeout


def _worker_main(conn: Any, event: Any, recipe: Recipe | None) -> None:
    """A worker process: run the calls received on ``conn`` until ``None`` or the pipe closes."""
    _init_worker(event, recipe)
    kept: collections.OrderedDict[int, tuple] = collections.OrderedDict()  # as _Worker.keep mirrors it
    try:
        conn.send_bytes(b"")  # ready
        while (call := pickle.loads(conn.recv_bytes())) is not None:
            call.kwargs = {pin: kept[v.job_id][v.pos] if type(v) is _Kept else v for pin, v in call.kwargs.items()}
            outcome = _remote(call)
            try:
                data = pickle.dumps(outcome, protocol=pickle.HIGHEST_PROTOCOL)
            except Exception as exc:  # noqa: BLE001 - a result that cannot be pickled
                outcome = Outcome.failed(call.job_id, f"cannot send the result back: {type(exc).__name__}: {exc}",
                                         events=outcome.events)
                data = pickle.dumps(outcome)
            if outcome.kind is OutcomeKind.DONE:
                kept[call.job_id] = outcome.values
                if len(kept) > KEPT:
                    kept.popitem(last=False)
            conn.send_bytes(data)
    except (EOFError, OSError):
        pass


class ProcessExecutor(Executor):
    """A pool of ``workers`` processes (default ``os.cpu_count()``), one pipe each.

    A worker keeps the values of its last :data:`KEPT` finished jobs (as it sends them back); a job that
    takes some of them goes to that worker when it is idle, and is sent references instead of those
    values, so an item's chain mostly stays on one worker and its data crosses the pipes once. A worker
    that dies loses nothing the driver needs: the values came back with each outcome.

    A dispatcher thread sends each job to an idle worker and waits for results,
    worker deaths and timeouts at once: a job whose worker died is resubmitted
    (``retries``, default 1) or failed with the reason; a job past its timeout
    gets its worker killed; a dead or killed worker is replaced at once (``replaced`` counts them)."""

    name = "processes"
    fuses = True
    retries = 1

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or os.cpu_count() or 1
        self._thread: threading.Thread | None = None

    def start(self, deliver, emit, token, *, recipe=None) -> None:
        super().start(deliver, emit, token, recipe=recipe)
        self._context = multiprocessing.get_context()
        self._cancelled = self._context.Event()
        self._pending: collections.deque[_Attempt] = collections.deque()
        self._lock = threading.Lock()
        self._wake_r, self._wake_w = os.pipe()
        self._stopping = self._abort = False
        self._pool = [_Worker(self._context, self._cancelled, self._recipe) for _ in range(self.workers)]
        self.replaced = 0
        self._thread = threading.Thread(target=self._dispatch, name="mocapflow-process-dispatcher", daemon=True)
        self._thread.start()

    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b"x")
        except OSError:
            pass

    def submit(self, call: JobCall) -> None:
        with self._lock:
            self._pending.append(_Attempt(call))
        self._wake()

    def cancel(self) -> None:
        self._cancelled.set()

    # ---- the dispatcher thread: owns the pool ------------------------------------------------
    def _dispatch(self) -> None:
        try:
            while True:
                self._assign()
                busy = [w for w in self._pool if w.job is not None]
                with self._lock:
                    if self._abort or (self._stopping and not busy and not self._pending):
                        return
                deadlines = [w.deadline for w in busy if w.deadline is not None]
                wait_for = None if not deadlines else max(0.0, min(deadlines) - time.monotonic())
                ready = multiprocessing.connection.wait(
                    [self._wake_r] + [w.conn for w in busy] + [w.process.sentinel for w in busy], wait_for)
                if self._wake_r in ready:
                    os.read(self._wake_r, 4096)
                for w in busy:
                    if w.conn in ready:
                        try:
                            data = w.conn.recv_bytes()
                        except (EOFError, OSError):
                            self._lost(w)
                            continue
                        if not data:  # the worker is ready: its job's clock starts now
                            w.ready = True
                            w.deadline = _deadline(w.job.call)
                            continue
                        self.traffic["received"] += len(data)
                        outcome = pickle.loads(data)
                        if outcome.kind is OutcomeKind.DONE:
                            w.keep(outcome)
                        w.job, w.deadline = None, None
                        self._deliver(outcome)
                for w in busy:
                    if not w.dead and w.job is not None and w.process.sentinel in ready:
                        self._lost(w)
                now = time.monotonic()
                for w in busy:
                    if not w.dead and w.job is not None and w.deadline is not None and w.deadline <= now:
                        call = w.job.call
                        w.job = None
                        self._kill(w)
                        self._deliver(timed_out(call))
        except BaseException as exc:  # noqa: BLE001 - never leave the scheduler waiting
            error = f"process executor failed: {type(exc).__name__}: {exc}"
            for w in self._pool:
                if w.job is not None:
                    self._deliver(Outcome.failed(w.job.call.job_id, error))
            with self._lock:
                pending, self._pending = list(self._pending), collections.deque()
            for job in pending:
                self._deliver(Outcome.failed(job.call.job_id, error))

    def _take(self, w: _Worker) -> _Attempt | None:
        """The next job for idle worker ``w``: the first waiting one that takes values ``w`` keeps, else the
        first waiting one (caller holds the lock)."""
        for i, job in enumerate(self._pending):
            if any(id(v) in w.where for v in job.call.kwargs.values()):
                del self._pending[i]
                return job
        return self._pending.popleft()

    def _assign(self) -> None:
        for w in self._pool:
            if w.job is not None:
                continue
            with self._lock:
                if not self._pending or self._abort:
                    return
                job = self._take(w)
            call = job.call
            if self._cancelled.is_set():
                self._deliver(Outcome.cancelled(call.job_id))
                continue
            try:
                data = pickle.dumps(w.refer(call), protocol=pickle.HIGHEST_PROTOCOL)
            except Exception as exc:  # noqa: BLE001 - the call cannot be pickled
                self._deliver(Outcome.failed(call.job_id, f"cannot send the job to a worker process: "
                                                          f"{type(exc).__name__}: {exc}", traceback.format_exc()))
                continue
            try:
                w.conn.send_bytes(data)
            except (BrokenPipeError, EOFError, ConnectionError):  # died while idle: replace, try again
                with self._lock:
                    self._pending.appendleft(job)
                self._kill(w)
                continue
            self.traffic["sent"] += len(data)
            if job.attempt == 0:
                self._emit("started", call.node, call.item)
            w.job = job
            w.deadline = _deadline(call) if w.ready else None

    def _replace(self, w: _Worker) -> None:
        w.dead = True
        w.conn.close()
        if not self._stopping or self._pending:
            self._pool[self._pool.index(w)] = _Worker(self._context, self._cancelled, self._recipe)
            self.replaced += 1
        else:
            self._pool.remove(w)

    def _kill(self, w: _Worker) -> None:
        if w.process.is_alive():
            w.process.kill()
        w.process.join(5)
        self._replace(w)

    def _lost(self, w: _Worker) -> None:
        """Worker ``w`` died: retry its job or fail it with the reason (its job is cancelled if the run is)."""
        w.process.join(5)
        reason = _died(w.process.exitcode)
        job = w.job
        w.job = w.deadline = None
        self._replace(w)
        if job is None:
            return
        call, attempt = job.call, job.attempt
        if self._cancelled.is_set():  # ended with the run
            self._deliver(Outcome.cancelled(call.job_id))
        elif attempt < self.retries:
            job.attempt += 1
            self._emit("log", call.node, call.item,
                       {"level": "warning", "message": f"{reason}; running the job again "
                                                       f"(attempt {attempt + 2} of {self.retries + 1})"})
            with self._lock:
                self._pending.appendleft(job)
        else:
            self._deliver(Outcome.failed(call.job_id, reason if attempt == 0 else
                                         f"{reason} on each of {attempt + 1} attempts"))

    def shutdown(self, cancel: bool = False) -> None:
        if self._thread is None:
            return
        with self._lock:
            self._stopping = True
            self._abort = cancel
        self._wake()
        self._thread.join(None if not cancel else 5)
        for w in list(self._pool):
            if not w.dead:
                try:
                    if cancel:
                        w.process.kill()
                    else:
                        w.conn.send_bytes(pickle.dumps(None))
                except OSError:
                    pass
        for w in list(self._pool):
            w.process.join(None if not cancel else 1)
            if w.process.is_alive():
                w.process.kill()
                w.process.join(1)
            w.conn.close()
        os.close(self._wake_r)
        os.close(self._wake_w)
        self._thread = None

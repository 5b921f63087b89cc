"""The process executor: a pool of worker processes, one pipe each, run from the scheduler's thread.

Node functions must be importable (the calls are pickled); a job's context events are buffered and arrive
with its result, ``started`` means "sent to a worker", and ``ctx.cancelled`` works through a shared
``multiprocessing.Event``. Each worker rebuilds the run's registry from its recipe and runs the kernel on
its own thread (``MOCAPFLOW_THREADS=1``).

Faults on processes
-------------------
* **A node hangs**: a job past its ``timeout`` has the worker process running it killed (``SIGKILL``) and
  is delivered as failed, ``"timed out after N s"``; a new worker takes its place, and the job queued
  behind it there is sent again (it had not started). The clock starts once the worker has said it is
  ready (set up and importing nothing more), so a worker's start-up on a loaded machine is not counted
  against the job, and for a queued job once the job before it has come back. A timed-out job is not
  retried.
* **A worker process dies** (killed, crashed): the job it was running is resubmitted up to ``retries``
  times (default 1; a ``log`` event at level ``warning`` says so), then delivered as failed, ``"worker
  process died (signal 9)"``. The executor runs its own pool (no ``concurrent.futures``), so it knows which
  job each worker runs (a worker runs its jobs in the order sent, so the first not come back): a death
  costs that job an attempt, the job queued behind it is sent again as it was, and no other job is lost
  or re-run.
* **Ctrl-C** (``SIGINT``, which a terminal sends to the workers too): the workers ignore it, and the driver
  cancels the run (``mocapflow run``); a worker that dies once the run is cancelled ends its job
  ``cancelled``.
"""

from __future__ import annotations

import collections
import dataclasses
import multiprocessing
import os
import pickle
import selectors
import signal
import time
import traceback
from dataclasses import dataclass
from typing import Any

from mocapflow.flow.context import CancelToken
from mocapflow.flow.executors.base import Executor, JobCall, Outcome, OutcomeKind, execute_call, timed_out
from mocapflow.flow.executors.heap import reuse_freed_memory
from mocapflow.flow.fusion import Fused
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
    through that flag: a worker does not die of it in the middle of a job. Its heap keeps what a job
    frees for the next (:func:`~mocapflow.flow.executors.heap.reuse_freed_memory`)."""
    global _worker_token
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    reuse_freed_memory()
    os.environ["MOCAPFLOW_THREADS"] = "1"
    _worker_token = _SharedToken(event)
    adopt(recipe)


def _remote(call: JobCall) -> Outcome:
    if _worker_token is not None and _worker_token.cancelled:  # queued here, and the run was cancelled first
        return Outcome.cancelled(call.job_id)
    return execute_call(call, token=_worker_token)


@dataclass(slots=True)
class _Attempt:
    """A job of :class:`ProcessExecutor`, waiting or on a worker: ``attempt`` 0 is the first run,
    1 the first rerun after its worker process died; ``sent`` once it has been sent to a worker (and said
    ``started``: a job sent again, queued on a worker that died, does not say it twice)."""

    call: JobCall
    attempt: int = 0
    sent: bool = False


KEPT = 8
"""Outcomes a process worker keeps the values of (its last ones that finished), so that the jobs after them
that it runs are sent references to those values instead of the values."""

DEPTH = 2
"""Jobs a process worker holds at most: the one it runs and those queued behind it, sent ahead so that it
never waits for the driver between two jobs (on a machine whose every core runs a worker, the driver is
there only once one of them yields it a core). A worker keeps ``KEPT + DEPTH`` outcomes, so that the
:data:`KEPT` ones the driver refers to when it sends a job are still there once the jobs ahead of it have
finished."""


@dataclass(frozen=True, slots=True)
class _Template:
    """In a call sent to a process worker, for its ``impl``: the :class:`~mocapflow.flow.fusion.Fused` chain
    numbered ``key``, sent to that worker once, with the first call that runs it (an item's call then
    carries only what is its own: its id, item and source values)."""

    key: int


@dataclass(frozen=True, slots=True)
class _Kept:
    """In a call sent to a process worker: output ``pos`` of job ``job_id``, which that worker kept."""

    job_id: int
    pos: int


class _Worker:
    """One worker process of :class:`ProcessExecutor`: the ``jobs`` sent to it and not come back, in order
    (the first runs, at most :data:`DEPTH`), when the first times out (``deadline``), whether it has said it
    is ``ready`` (set up; an empty message, the first it sends), and a mirror of what it keeps: ``kept``
    (job id -> its values, the worker's last :data:`KEPT` finished jobs, oldest first), ``where``
    (``id(value)`` -> ``(job id, position)`` of each of those values) and ``known`` (the keys of the
    :class:`_Template` chains it has been sent)."""

    __slots__ = ("process", "conn", "jobs", "deadline", "dead", "ready", "kept", "where", "known")

    def __init__(self, context: Any, event: Any, recipe: Recipe | None) -> None:
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child, event, recipe), daemon=True,
                                       name="mocapflow-process-worker")
        self.process.start()
        child.close()
        self.jobs: collections.deque[_Attempt] = collections.deque()
        self.deadline: float | None = None
        self.dead = self.ready = False
        self.kept: collections.OrderedDict[int, tuple] = collections.OrderedDict()
        self.where: dict[int, tuple[int, int]] = {}
        self.known: set[int] = set()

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
    """A worker process: run the calls received on ``conn`` (each ``(call, new chains)``) until ``None`` or
    the pipe closes."""
    _init_worker(event, recipe)
    kept: collections.OrderedDict[int, tuple] = collections.OrderedDict()  # what _Worker.keep mirrors, and more
    chains: dict[int, Fused] = {}  # by _Template key
    try:
        conn.send_bytes(b"")  # ready
        while (message := pickle.loads(conn.recv_bytes())) is not None:
            call, new = message
            chains.update(new)
            if type(call.impl) is _Template:
                call.impl = chains[call.impl.key]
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
                if len(kept) > KEPT + DEPTH:
                    kept.popitem(last=False)
            conn.send_bytes(data)
    except (EOFError, OSError):
        pass


class ProcessExecutor(Executor):
    """A pool of ``workers`` processes (default ``os.cpu_count()``), one pipe each, run from the scheduler's
    thread (:attr:`~mocapflow.flow.executors.Executor.drives`: no thread of its own).

    A worker keeps the values of its last :data:`KEPT` finished jobs (as it sends them back); a job that
    takes some of them goes to that worker when it has room, and is sent references instead of those
    values, so an item's chain mostly stays on one worker and its data crosses the pipes once. A worker
    that dies loses nothing the driver needs: the values came back with each outcome.

    Each worker holds up to :data:`DEPTH` jobs (the one it runs and the next): :meth:`submit` sends a job
    at once to a worker with room, and :meth:`wait` waits, on one selector over every worker's pipe and
    process, for results, worker deaths and timeouts at once, and sends the waiting jobs to the workers
    that have room again: a job whose worker died is resubmitted (``retries``, default 1) or failed with
    the reason; a job past its timeout gets its worker killed; a dead or killed worker is replaced at once
    (``replaced`` counts them), and the job it held queued is sent again. Doing this on the scheduler's
    thread, not on one of its own, spares a thread switch and a hand-over of the GIL for each job: on a
    machine whose every core runs a worker, each costs the driver its caches."""

    name = "processes"
    fuses = True
    drives = True
    retries = 1

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or os.cpu_count() or 1
        self._pool: list[_Worker] = []

    @property
    def window(self) -> int:
        """Items the scheduler keeps in work: :data:`DEPTH` on each worker and one more each waiting here,
        so that a worker whose job comes back is sent the next at once, at least 4."""
        return max(4, (DEPTH + 1) * self.workers)

    def start(self, deliver, emit, token, *, recipe=None) -> None:
        super().start(deliver, emit, token, recipe=recipe)
        self._context = multiprocessing.get_context()
        self._cancelled = self._context.Event()
        self._pending: collections.deque[_Attempt] = collections.deque()
        self._stopping = False
        self._selector = selectors.DefaultSelector()
        self._chains: dict[int, tuple[int, Fused]] = {}  # id(chain) -> (its _Template key, the chain, kept alive)
        self._pool = []
        for _ in range(self.workers):
            self._add(_Worker(self._context, self._cancelled, self._recipe))
        self.replaced = 0

    def submit(self, call: JobCall) -> None:
        self._pending.append(_Attempt(call))
        self._guarded(self._assign)

    def cancel(self) -> None:
        self._cancelled.set()

    def wait(self, timeout: float) -> None:
        """Wait up to ``timeout`` s (less if a job's timeout comes first) for the workers: deliver what came
        back, replace the workers that died or hung, send the waiting jobs to those with room.

        Parameters
        ----------
        timeout : float
            Seconds at most.
        """
        self._guarded(lambda: self._step(timeout))

    # ---- the pool and its selector ----------------------------------------------------------
    def _guarded(self, work) -> None:
        """Run ``work``; if the executor's own machinery breaks, fail every job it holds (never leave the
        scheduler waiting)."""
        try:
            work()
        except Exception as exc:  # noqa: BLE001 - its own fault: the jobs it holds fail, the run goes on
            error = f"process executor failed: {type(exc).__name__}: {exc}"
            held = [job for w in self._pool for job in w.jobs] + list(self._pending)
            for w in self._pool:
                w.jobs.clear()
                w.deadline = None
            self._pending.clear()
            for job in held:
                self._deliver(Outcome.failed(job.call.job_id, error))

    def _add(self, w: _Worker, at: int | None = None) -> None:
        """Put ``w`` in the pool (at index ``at``, else at the end) and its pipe and process in the selector."""
        if at is None:
            self._pool.append(w)
        else:
            self._pool[at] = w
        self._selector.register(w.conn, selectors.EVENT_READ, (w, False))
        self._selector.register(w.process.sentinel, selectors.EVENT_READ, (w, True))

    def _step(self, timeout: float | None) -> None:
        deadlines = [w.deadline for w in self._pool if w.deadline is not None]
        if deadlines:
            soonest = max(0.0, min(deadlines) - time.monotonic())
            timeout = soonest if timeout is None else min(timeout, soonest)
        for key, _ in self._selector.select(timeout):
            w, ended = key.data
            if w.dead:  # replaced earlier in this step
                continue
            if not ended:
                self._receive(w)
                continue
            while not w.dead and w.conn.poll():  # what it sent before it died counts
                self._receive(w)
            if not w.dead:
                self._lost(w)
        now = time.monotonic()
        for w in list(self._pool):
            if not w.dead and w.deadline is not None and w.deadline <= now:
                job = w.jobs.popleft()
                self._requeue(w)
                self._kill(w)
                self._deliver(timed_out(job.call))
        self._assign()

    def _receive(self, w: _Worker) -> None:
        """Take one message from ``w``: that it is ready, or the outcome of its first job (the next starts)."""
        try:
            data = w.conn.recv_bytes()
        except (EOFError, OSError):
            self._lost(w)
            return
        if not data:  # the worker is ready: its first job's clock starts now
            w.ready = True
        else:
            self.traffic["received"] += len(data)
            outcome = pickle.loads(data)
            w.jobs.popleft()
            if outcome.kind is OutcomeKind.DONE:
                w.keep(outcome)
            self._deliver(outcome)
        w.deadline = _deadline(w.jobs[0].call) if w.jobs else None

    def _requeue(self, w: _Worker) -> None:
        """Put the jobs queued on ``w`` (none of them started) back at the head of the waiting ones."""
        self._pending.extendleft(reversed(w.jobs))
        w.jobs.clear()
        w.deadline = None

    def _take(self, w: _Worker) -> _Attempt:
        """The next job for worker ``w``: the first waiting one that takes values ``w`` keeps, else the
        first waiting one."""
        for i, job in enumerate(self._pending):
            if any(id(v) in w.where for v in job.call.kwargs.values()):
                del self._pending[i]
                return job
        return self._pending.popleft()

    def _assign(self) -> None:
        """Fill the workers' queues, a job to each with room in turn, until :data:`DEPTH` or none waits."""
        for slot in range(DEPTH):
            for w in list(self._pool):
                if not self._pending:
                    return
                if not w.dead and len(w.jobs) <= slot:
                    self._send(w, self._take(w))

    def _send(self, w: _Worker, job: _Attempt) -> None:
        call = job.call
        if self._cancelled.is_set():
            self._deliver(Outcome.cancelled(call.job_id))
            return
        try:
            sent, new = self._shortened(w, w.refer(call))
            data = pickle.dumps((sent, new), protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as exc:  # noqa: BLE001 - the call cannot be pickled
            self._deliver(Outcome.failed(call.job_id, f"cannot send the job to a worker process: "
                                                      f"{type(exc).__name__}: {exc}", traceback.format_exc()))
            return
        try:
            w.conn.send_bytes(data)
        except (BrokenPipeError, EOFError, ConnectionError):  # it died: this job waits again, not counted
            self._pending.appendleft(job)
            self._lost(w)
            return
        self.traffic["sent"] += len(data)
        w.known.update(key for key, _ in new)
        if not job.sent:
            job.sent = True
            self._emit("started", call.node, call.item)
        w.jobs.append(job)
        if len(w.jobs) == 1 and w.ready:
            w.deadline = _deadline(call)

    def _shortened(self, w: _Worker, call: JobCall) -> tuple[JobCall, tuple]:
        """``call`` as sent to ``w``: a fused chain as its :class:`_Template`, and the chains ``w`` lacks,
        ``((key, chain),)``, to send with it."""
        if type(call.impl) is not Fused:
            return call, ()
        key, _ = self._chains.setdefault(id(call.impl), (len(self._chains), call.impl))
        new = () if key in w.known else ((key, call.impl),)
        return dataclasses.replace(call, impl=_Template(key)), new

    def _replace(self, w: _Worker) -> None:
        w.dead = True
        self._selector.unregister(w.conn)
        self._selector.unregister(w.process.sentinel)
        w.conn.close()
        if not self._stopping or self._pending:
            self._add(_Worker(self._context, self._cancelled, self._recipe), at=self._pool.index(w))
            self.replaced += 1
        else:
            self._pool.remove(w)

    def _kill(self, w: _Worker) -> None:
        if w.process.is_alive():
            w.process.kill()
        w.process.join(5)
        self._replace(w)

    def _lost(self, w: _Worker) -> None:
        """Worker ``w`` died: retry the job it ran or fail it with the reason (cancelled if the run is), and
        send the jobs queued behind it again."""
        w.process.join(5)
        reason = _died(w.process.exitcode)
        job = w.jobs.popleft() if w.jobs else None
        self._requeue(w)
        again = job is not None and not self._cancelled.is_set() and job.attempt < self.retries
        if again:  # (waiting before the worker is replaced: a pool that is stopping keeps one for it)
            job.attempt += 1
            self._emit("log", job.call.node, job.call.item,
                       {"level": "warning", "message": f"{reason}; running the job again "
                                                       f"(attempt {job.attempt + 1} of {self.retries + 1})"})
            self._pending.appendleft(job)
        self._replace(w)
        if job is None or again:
            return
        if self._cancelled.is_set():  # ended with the run
            self._deliver(Outcome.cancelled(job.call.job_id))
        else:
            self._deliver(Outcome.failed(job.call.job_id, reason if job.attempt == 0 else
                                         f"{reason} on each of {job.attempt + 1} attempts"))

    def shutdown(self, cancel: bool = False) -> None:
        if not self._pool:
            return
        self._stopping = True
        if cancel:
            for w in self._pool:
                if not w.dead and w.process.is_alive():
                    w.process.kill()
        else:
            while self._pending or any(w.jobs for w in self._pool):  # (nothing, after a run that ended)
                self.wait(None)
            for w in self._pool:
                try:
                    w.conn.send_bytes(pickle.dumps(None))
                except OSError:
                    pass
        for w in self._pool:
            w.process.join(None if not cancel else 1)
            if w.process.is_alive():
                w.process.kill()
                w.process.join(1)
            w.conn.close()
        self._selector.close()
        self._pool = []

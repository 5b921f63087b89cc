"""Executors: interchangeable strategies that run jobs for the one scheduler.

The scheduler (:mod:`mocapflow.flow.execute`) decides *what* runs and *when*;
an executor only runs a :class:`JobCall` somewhere and hands back an
:class:`Outcome` through the ``deliver`` callback given to :meth:`Executor.start`
(from any thread). Four strategies:

* :class:`InlineExecutor` — in the scheduler's thread, one job at a time (tests, debugging);
* :class:`ThreadExecutor` — a pool of threads sized to ``os.cpu_count()`` (the
  default: numpy and native code release the GIL); jobs see the live context;
* :class:`ProcessExecutor` — a pool of worker processes; node
  functions must be importable, context events are buffered per job, and
  ``ctx.cancelled`` works through a shared ``multiprocessing.Event``;
* :class:`DaskExecutor` — ``dask.distributed``: jobs are submitted to a cluster
  (an address, an existing ``Client``, or a ``LocalCluster`` it starts), so the
  same graph is mapped over the items of a dataset on many machines; the values
  stay on the workers (:class:`Remote`), the driver fetches only what it needs.

With the last two, ``started`` means "sent to a worker", and a job's progress
and log events arrive with its result.

Faults
------
* **A node raises**: the outcome carries the error and traceback (every executor).
* **A node hangs**: a :class:`JobCall` with a ``timeout`` (the node's
  ``timeout_s``) that runs longer is delivered as failed, ``"timed out after N s"``,
  counted from when the job started on a worker. Inline, such a job runs in a
  helper thread that the scheduler waits for at most that long. In threads a
  hung Python thread cannot be killed: the pool abandons it (its result and
  events are dropped, it is never joined) and starts a replacement thread.
  The process executor kills the worker process running it (``SIGKILL``) and
  starts a new one; its clock starts once the worker has said it is ready (set
  up and importing nothing more), so a worker's start-up on a loaded machine
  is not counted against the job. Dask counts the time from when the scheduler shows the task
  on a worker (polled every 50 ms), cancels the future and, as Dask cannot
  interrupt a running task, ends the worker process running it (its nanny
  starts a new one; tasks the scheduler had just given that worker are
  rescheduled, their clocks started again).
  A timed-out job is not retried.
* **A worker process dies** (killed, crashed; process and Dask executors): the
  job it was running is resubmitted up to ``retries`` times (default 1; a
  ``log`` event at level ``warning`` says so), then delivered as failed,
  ``"worker process died (signal 9)"``. The process executor runs its own pool
  (one pipe per worker process, no ``concurrent.futures``), so it knows which
  job each worker runs: a death costs that job an attempt and no other job is
  lost or re-run. On Dask the scheduler reschedules the tasks of a dead worker
  itself (``distributed.scheduler.allowed-failures``, set to ``retries`` on
  the ``LocalCluster`` this executor starts) and reports ``KilledWorker`` beyond
  that, which becomes ``"worker process died (KilledWorker: ...)"``. As the
  executor sends no more tasks of first jobs of items' chains than the cluster
  has threads (the rest of a chain waits on the cluster for its input), a worker
  holds one task to run at a time, and its death makes no other task a suspect;
  a task of several short jobs (:attr:`DaskExecutor.batch`) that dies on each
  attempt is split, its jobs sent again one per task, so only the one that
  kills its worker fails.

* **Ctrl-C** (``SIGINT``, which a terminal sends to the workers too): process workers and the workers
  of the local cluster a Dask executor starts ignore it, and the driver cancels the run
  (``mocapflow run``); a process worker that dies once the run is cancelled ends its job ``cancelled``.

Threads and Dask enforce timeouts from :meth:`Executor.poll`, which the
scheduler calls about every 50 ms while a run has timed jobs (and always for
an executor with ``needs_poll``, as Dask, which sends waiting jobs from it).
"""

from __future__ import annotations

import collections
import dataclasses
import multiprocessing
import multiprocessing.connection
import os
import pickle
import queue
import signal
import threading
import time
import traceback
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Callable

from mocapflow.errors import ParameterError
from mocapflow.flow.context import CancelToken, JobContext, warnings_as_events
from mocapflow.flow.fusion import Fused
from mocapflow.registry import Recipe, adopt

__all__ = ["JobCall", "OutcomeKind", "Outcome", "Remote", "Executor", "InlineExecutor", "ThreadExecutor",
           "ProcessExecutor", "DaskExecutor", "make_executor", "execute_call", "value_class"]


@dataclass(slots=True)
class JobCall:
    """One firing of a node: call ``impl(**kwargs)`` for ``node`` (path) and ``item``."""

    job_id: int
    node: str
    item: int | None
    impl: Callable
    kwargs: dict
    n_outputs: int
    context_param: str | None = None
    timeout: float | None = None
    """Seconds the job may run once started (``None``: no limit)."""
    checks: tuple = ()
    """``(position, pin, type)`` of the outputs whose values' types are checked (the step's ``checks``)."""
    here: bool = False
    """Its values are all needed where the scheduler is (by sinks, as results): an executor that keeps values
    on its workers brings them with the outcome instead."""
    source: str | None = None
    """The trial its item came from (a file's path or name), for its context (:attr:`JobContext.source`)."""


class OutcomeKind(Enum):
    """How a job ended on its executor."""

    DONE = "done"
    """It returned: the outcome has its ``values``."""
    FAILED = "failed"
    """It raised, timed out, lost its worker process or could not be sent: the outcome has the ``error``."""
    CANCELLED = "cancelled"
    """It never started: the run was cancelled first."""
    SKIPPED = "skipped"
    """It did not run, as an input of it failed (an :attr:`Executor.eager` one's: the scheduler, which
    skips it when it handles that failure, ignores this outcome)."""


@dataclass(slots=True)
class Outcome:
    """What a job produced: ``values`` (one per output pin) or ``error`` and ``traceback``, as ``kind``
    says; ``events`` buffered by a remote context as ``(kind, data)`` pairs. A :class:`Fused` call's
    outcome has ``members``: how each member ended (an outcome without values, in the group's order),
    and as ``values`` the group's wanted ones (``None`` for a member that did not produce them)."""

    job_id: int
    kind: OutcomeKind
    values: tuple = ()
    error: str = ""
    traceback: str = ""
    events: list = field(default_factory=list)
    members: tuple = ()
    noticed: bool = False
    """Its job saw the run cancelled (its context's ``cancelled`` was true): its values may be cut short."""

    @classmethod
    def failed(cls, job_id: int, error: str, traceback: str = "", events: list | None = None) -> "Outcome":
        """A failed job's outcome, ``error`` saying why."""
        return cls(job_id, OutcomeKind.FAILED, error=error, traceback=traceback, events=events or [])

    @classmethod
    def cancelled(cls, job_id: int) -> "Outcome":
        """The outcome of a job that was not started because the run was cancelled."""
        return cls(job_id, OutcomeKind.CANCELLED)


@dataclass(frozen=True, slots=True)
class Remote:
    """An output value that stays on the cluster: output ``pos`` of the job whose Dask ``future`` it is,
    of class ``cls``. The scheduler passes it on to the jobs that need it (Dask hands the value from
    worker to worker) and asks :meth:`Executor.fetch` for it only where the driver needs the value."""

    future: Any
    pos: int
    cls: type


def value_class(value: Any) -> type:
    """The class of ``value``, or of the value a :class:`Remote` stands for."""
    return value.cls if type(value) is Remote else type(value)


def timed_out(call: JobCall) -> Outcome:
    """The outcome of a job that ran longer than its timeout."""
    return Outcome.failed(call.job_id, f"timed out after {call.timeout:g} s")


def _died(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        return f"worker process died (signal {-exitcode})"
    return f"worker process died (exit code {exitcode})"


def _as_outputs(result: Any, n: int, node: str) -> tuple:
    if n == 0:
        return ()
    if n == 1:
        return (result,)
    if not isinstance(result, tuple) or len(result) != n:
        raise TypeError(f"node {node!r} must return a tuple of {n} outputs, got {type(result).__name__}")
    return tuple(result)


def execute_call(call: JobCall, emit: Callable | None = None, token: CancelToken | None = None) -> Outcome:
    """Run ``call``; never raises. Without ``emit`` the context's events, and the ``log`` events of the
    warnings it raises (:func:`~mocapflow.flow.context.warnings_as_events`), are buffered in the outcome."""
    if type(call.impl) is Fused:
        return _execute_fused(call, emit, token)
    buffered: list = []

    def sink(kind, node, item, data):
        buffered.append((kind, data))

    kwargs, ctx = call.kwargs, None
    if call.context_param is not None:
        kwargs = dict(kwargs)
        kwargs[call.context_param] = ctx = JobContext(call.node, call.item, emit or sink, token, call.source)
    try:
        with warnings_as_events(emit or sink, call.node, call.item):
            values = _as_outputs(call.impl(**kwargs), call.n_outputs, call.node)
    except Exception as exc:  # noqa: BLE001 - a node's failure is data for the run
        return Outcome.failed(call.job_id, f"{type(exc).__name__}: {exc}", traceback.format_exc(), buffered)
    return Outcome(call.job_id, OutcomeKind.DONE, values, events=buffered, noticed=ctx is not None and ctx.noticed)


def _checked(call: JobCall, outcome: Outcome) -> Outcome:
    """``outcome``, failed if one of its values does not fit the type ``call.checks`` declares for it."""
    if outcome.kind is OutcomeKind.DONE and call.checks:
        from mocapflow.flow.types import output_mismatch, value_fits

        for pos, pin, tp in call.checks:
            if not value_fits(type(outcome.values[pos]), tp):
                return Outcome.failed(call.job_id, output_mismatch(type(outcome.values[pos]), tp, pin),
                                      events=outcome.events)
    return outcome


def _execute_fused(call: JobCall, emit: Callable | None, token: CancelToken | None) -> Outcome:
    """Run the members of a :class:`Fused` call in order (see :mod:`mocapflow.flow.fusion`) for its item: a
    member whose input was not produced (an earlier member's, or a source item missing from the call's
    ``kwargs``: its source failed) is skipped, and once the run is cancelled the rest are."""
    fused: Fused = call.impl
    produced: list[tuple | None] = [None] * len(fused.calls)
    ends = []
    for i, (member, feeds) in enumerate(zip(fused.calls, fused.feeds)):
        if token is not None and token.cancelled:
            ends.append(Outcome.cancelled(call.job_id))
            continue
        if any(where not in call.kwargs if type(where) is str else produced[where[0]] is None for _, where in feeds):
            ends.append(Outcome(call.job_id, OutcomeKind.SKIPPED))
            continue
        kwargs = dict(member.kwargs)
        for pin, where in feeds:
            kwargs[pin] = call.kwargs[where] if type(where) is str else produced[where[0]][where[1]]
        outcome = _checked(member, execute_call(dataclasses.replace(member, item=call.item, kwargs=kwargs,
                                                                    source=call.source), emit, token))
        if outcome.kind is OutcomeKind.DONE:
            produced[i], outcome.values = outcome.values, ()
        ends.append(outcome)
    values = tuple(None if produced[m] is None else produced[m][pos] for m, pos in fused.wanted)
    return Outcome(call.job_id, OutcomeKind.DONE, values, members=tuple(ends))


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


class _DaskEventToken(CancelToken):
    """A run's cancellation flag on a Dask worker: the ``distributed.Event`` named after the run,
    asked of the scheduler at most every 0.2 s (and never again once it is set)."""

    def __init__(self, name: str) -> None:
        self._name, self._set, self._next = name, False, 0.0

    @property
    def cancelled(self) -> bool:
        if not self._set and time.monotonic() >= self._next:
            from distributed import Event

            self._next = time.monotonic() + 0.2
            try:
                self._set = Event(self._name).is_set()
            except Exception:  # noqa: BLE001 - the scheduler is unreachable: not cancelled as far as we know
                pass
        return self._set


class _WorkerSetup:
    """A Dask worker plug-in, run when the worker starts (or when the plug-in is registered): the kernel on
    each task's own thread (``MOCAPFLOW_THREADS=1``: the worker's threads and processes are the parallelism;
    kernel threads besides them would compete for the same cores), and the run's registry rebuilt now, not
    in its first job, whose time limit would count the imports. On the executor's own local cluster
    (``local``) a Ctrl-C, which the terminal sends to the workers too, is left to the driver, which cancels
    the run: the worker does not die of it in the middle of a task."""

    def __init__(self, recipe: Recipe | None, local: bool = False) -> None:
        self.recipe, self.local = recipe, local

    def setup(self, worker: Any) -> None:
        os.environ["MOCAPFLOW_THREADS"] = "1"
        if self.local and threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        adopt(self.recipe)


def _on_dask_worker(call: bytes, inputs: dict, recipe: Recipe | None, cancel_event: str) -> Outcome:
    """A job on a Dask worker, in the registry of the run's recipe (rebuilt once per worker and recipe).

    The call arrives pickled, and is unpickled only once the registry is there: its node may come
    from a plug-in or a module (``mocapflow run --import``) that the recipe imports. ``inputs`` are
    its inputs computed on the cluster, ``{pin: (outcome of the upstream job, output position)}``
    (Dask brought them here as the upstream jobs' results). Its context's ``cancelled`` is the run's
    event on the scheduler."""
    adopt(recipe)
    job = pickle.loads(call)
    for pin, (upstream, pos) in inputs.items():
        if upstream.kind is not OutcomeKind.DONE:  # the scheduler skips this job when it hears of that
            return Outcome(job.job_id, OutcomeKind.SKIPPED)
        job.kwargs[pin] = upstream.values[pos]
    # checked here, so that the jobs after it never run on a wrong value
    return _checked(job, execute_call(job, token=_DaskEventToken(cancel_event)))


def _on_dask_worker_batch(calls: list[bytes], recipe: Recipe | None, cancel_event: str) -> list[Outcome]:
    """Several jobs, each with all its inputs in its call, as one task on a Dask worker (see
    :attr:`DaskExecutor.batch`): their outcomes in order; once the run is cancelled the rest are."""
    adopt(recipe)
    token, outcomes = _DaskEventToken(cancel_event), []
    for call in calls:
        job = pickle.loads(call)
        outcomes.append(Outcome.cancelled(job.job_id) if token.cancelled
                        else _checked(job, execute_call(job, token=token)))
    return outcomes


def _status_of(outcome: Outcome) -> Outcome:
    """Run on the worker that holds ``outcome``: all of it but its values, which stay there, and the
    values' classes instead (the scheduler checks them against the node's declared output types)."""
    return Outcome(outcome.job_id, outcome.kind, tuple(type(v) for v in outcome.values), outcome.error,
                   outcome.traceback, outcome.events, outcome.members, outcome.noticed)


class Executor:
    """The strategy interface.

    ``retries``: how many times a job whose worker process died is run again
    (the scheduler sets it from the run's ``retries`` option)."""

    name = "executor"
    workers = 1
    retries = 0
    needs_poll = False
    eager = False
    """Whether the executor takes jobs whose inputs are still running on it (as :class:`Remote` values that
    :meth:`submit` returned): it holds such a job until they are done, and runs it where they are."""
    batch = 1
    """Calls it may send to a worker as one task; the scheduler's default window holds enough items for two
    such tasks per worker."""
    fuses = False
    """Whether the scheduler gives it each item's chain as one call (:mod:`mocapflow.flow.fusion`): a job costs
    a round trip to a worker there, and values passed between jobs cross it."""
    traffic: dict[str, int]
    """Bytes of pickled jobs sent to workers (``"sent"``) and of results brought back (``"received"``) in the
    last run; zero for the executors that run in this process."""

    def start(self, deliver: Callable[[Outcome], None], emit: Callable, token: CancelToken, *,
              recipe: Recipe | None = None) -> None:
        """Get ready for a run: ``deliver`` takes each :class:`Outcome`, ``emit`` the events, and worker
        processes rebuild the run's registry from ``recipe``."""
        self._deliver, self._emit, self._token, self._recipe = deliver, emit, token, recipe
        self.traffic = {"sent": 0, "received": 0}

    def submit(self, call: JobCall) -> tuple | None:
        """Run ``call``; an :attr:`eager` executor returns its output values as promised :class:`Remote` ones."""
        raise NotImplementedError

    def fetch(self, values: tuple) -> tuple:
        """``values`` with each :class:`Remote` replaced by its value, brought here (the others as they are)."""
        return values

    def poll(self) -> None:
        """Called by the scheduler about every 50 ms while jobs with a timeout run: enforce them."""

    def cancel(self) -> None:
        """The run was cancelled: tell running jobs where the token cannot reach them."""

    def shutdown(self, cancel: bool = False) -> None:
        """Stop the workers; with ``cancel`` do not wait for running jobs."""


def _muted(emit: Callable, dropped: set, job_id: int) -> Callable:
    """``emit`` that stops forwarding once ``job_id`` is in ``dropped`` (an abandoned job)."""
    def guarded(*args: Any) -> None:
        if job_id not in dropped:
            emit(*args)
    return guarded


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
        emit = _muted(self._emit, self._abandoned, call.job_id)
        threading.Thread(target=lambda: result.put(execute_call(call, emit, self._token)),
                         name=f"mocapflow-inline-{call.node}", daemon=True).start()
        try:
            self._deliver(result.get(timeout=call.timeout))
        except queue.Empty:  # abandoned: the thread goes on, its result is dropped
            self._abandoned.add(call.job_id)
            self._deliver(timed_out(call))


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
            outcome = execute_call(call, _muted(emit, self._abandoned, call.job_id), token)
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


def _running_of(tag: str, dask_worker: Any = None) -> list[str]:
    """Run on a Dask worker: the keys of run ``tag`` its threads are still executing (cancelled ones too:
    the scheduler forgets a cancelled task at once, the thread running it goes on)."""
    return [str(ts.key) for ts in dask_worker.state.executing if str(ts.key).startswith(tag)]


async def _exit_worker() -> None:
    """Run on a Dask worker, in its event loop (beside a hung task): end the worker process. A coroutine, as
    ``Client.run(..., wait=False)`` takes only those."""
    os._exit(1)


LOCAL_CLUSTER_CONFIG = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                        "distributed.scheduler.worker-saturation": 1.0,
                        "distributed.scheduler.no-workers-timeout": "120s"}
"""Dask settings of the ``LocalCluster`` a :class:`DaskExecutor` starts (for a cluster started by hand,
the same settings in a Dask configuration file, ``docs/cluster.md``):

* the nanny does not set glibc's ``MALLOC_TRIM_THRESHOLD_`` in its workers. Set, it turns off glibc's
  dynamic mmap threshold, so that every array over 128 kB is a fresh ``mmap`` and its pages fault in
  again: the nodes' numpy work ran twice as slow (measured: 2.0 s against 1.05 s for the same 20 clips);
* a worker holds no more tasks than it has threads (Dask's default saturation, 1.1, gives a one-thread
  worker two): a task queued behind one that kills its worker is not counted as a suspect of that death
  (on a loaded machine, an innocent job failed with ``KilledWorker`` beside the guilty one);
* a task that has had no worker to run on for 2 minutes fails (the run ends with the reason) instead of
  waiting for ever: seen when the nannies of a loaded machine did not bring killed workers back."""


class _Slot:
    """Where the Dask future of a job will be once it is sent (it may wait here first): what the
    :class:`Remote` values promised for it point to."""

    __slots__ = ("future",)

    def __init__(self) -> None:
        self.future: Any = None


def _cancel_futures(placed: Any) -> None:
    """Cancel each ``(job, status)`` pair of Dask futures."""
    for job, status in placed:
        job.cancel()
        if status is not job:
            status.cancel()


def _future_of(value: "Remote") -> Any:
    """The Dask future holding ``value`` (``None``: its job has not been sent yet)."""
    return value.future.future if type(value.future) is _Slot else value.future


@dataclass(slots=True)
class _Placed:
    """A timed job of :class:`DaskExecutor` on the cluster: its clock starts when a worker shows it
    executing (``deadline`` is ``None`` until then) and starts again if it moves to another."""

    call: JobCall
    future: Any
    deadline: float | None = None
    worker: str | None = None


class DaskExecutor(Executor):
    """Runs jobs on a ``dask.distributed`` cluster, the data staying there.

    Parameters
    ----------
    scheduler : str or distributed.Client, optional
        A scheduler address (``"tcp://host:8786"``) or a connected client. Without
        one a ``LocalCluster`` of ``workers`` single-threaded processes is started
        for the run and closed after it.
    workers : int, optional
        Size of that local cluster (default ``os.cpu_count()``); once started, the
        cluster's worker threads (what the scheduler sizes its window by).

    Each job is one Dask task, and a second, tiny one on the same worker reports how
    it went (:func:`_status_of`). Its output values stay on the worker as the task's
    result: the outcome delivered here holds :class:`Remote` values, and the jobs that
    use them get the task's future as input, so Dask moves the data from worker to
    worker, or leaves it where it is. The executor is :attr:`eager`: the scheduler
    submits a job as soon as its inputs are submitted (not finished), so that a whole
    item's chain waits on the cluster and runs without a round trip through this
    process between its stages. Only what :meth:`fetch` is asked for (the inputs of
    sinks, the run's results) comes here, and a job whose values are all needed here
    (``JobCall.here``: an item's fused chain that ends in sinks) is a single task whose
    result, with its values, is its outcome.

    Jobs whose inputs are all here (the first of each item's chain) go to the cluster
    while fewer than :attr:`capacity` of them (the cluster's worker threads) are there,
    the others wait here; a job that takes another's values goes as soon as that one
    has gone. So a worker holds one such task at a time besides the chains that wait
    for it, and a worker's death touches the task it runs, not a queue of innocent ones.

    Between two tasks on a worker the result goes to the scheduler and this process, and
    the next task comes back: about 20 ms on a 2-core machine, against 50 ms of work for an
    item of the scale benchmark. So first jobs that bring all their values here
    (``JobCall.here``, no time limit: a dataset item's fused chain ending in sinks) go up
    to :attr:`batch` in one task, as many as take about :attr:`task_s` seconds by the
    time the earlier ones took (one alone until one has returned; fewer when few wait, so
    that the last items spread over the workers). A task of several whose worker died
    on each attempt is not failed as a whole: its jobs go again one per task, so that
    only the one that kills its worker fails.

    Cancelling a run sets its ``distributed.Event`` (what ``ctx.cancelled`` asks on the
    workers), cancels its futures on the cluster that have not started and delivers them as
    cancelled; a task that has finished or runs delivers its outcome (the scheduler keeps the
    values of the jobs that did not see the cancel). A task still running :attr:`grace`
    seconds later (one that never looks at ``ctx.cancelled``) has its worker process ended,
    as Dask cannot stop a running task. A timed job's
    clock starts when a worker executes it (asked of the workers every 50 ms while
    timed jobs are out).
    """

    name = "dask"
    fuses = True
    retries = 1
    needs_poll = True
    eager = True
    capacity = 1
    batch = 8
    task_s = 0.4
    """Seconds of work a task of several jobs is made to hold (see :attr:`batch`)."""
    grace = 1.0
    """Seconds a cancelled task may go on running before its worker is ended."""

    def __init__(self, scheduler: Any = None, workers: int | None = None) -> None:
        self.scheduler = scheduler
        self.workers = workers or os.cpu_count() or 1
        self._client = self._cluster = None
        self._timed: dict[int, _Placed] = {}
        self._lock = threading.Lock()
        self._next_poll = 0.0
        self._placed: dict[int, Any] = {}
        self._placed_keys: set[str] = set()
        self._cancelled_at: float | None = None
        self._pending: collections.deque = collections.deque()
        self._held: list = []
        self._outstanding = 0
        self._alone: set[int] = set()
        self._per_call: float | None = None

    def start(self, deliver, emit, token, *, recipe=None) -> None:
        import dask
        from distributed import Client, LocalCluster

        super().start(deliver, emit, token, recipe=recipe)
        self._timed, self._placed, self._cancelled_at, self._placed_keys = {}, {}, None, set()
        self._pending, self._held, self._outstanding = collections.deque(), [], 0
        self._alone, self._per_call = set(), None
        self._run_tag = f"mocapflow-{os.getpid()}-{id(self):x}-{time.monotonic_ns():x}"
        if isinstance(self.scheduler, Client):
            self._client, self._own = self.scheduler, False
        else:
            if self.scheduler is None:
                with dask.config.set({"distributed.scheduler.allowed-failures": self.retries, **LOCAL_CLUSTER_CONFIG}):
                    self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                                 dashboard_address=":0")
            self._client, self._own = Client(self._cluster or self.scheduler), True
        self.workers = self.capacity = max(1, sum(self._client.nthreads().values()))
        from distributed.diagnostics.plugin import WorkerPlugin

        # a WorkerPlugin subclass made here, so that importing this module does not import distributed
        plugin = type("MocapflowWorkerSetup", (_WorkerSetup, WorkerPlugin), {})(recipe, self._cluster is not None)
        self._client.register_plugin(plugin, name=f"mocapflow-setup-{hash(recipe) & 0xFFFFFFFF:08x}")

    def submit(self, call: JobCall) -> tuple:
        """Take ``call``; its output values as promised :class:`Remote` ones."""
        slot = _Slot()
        chained = any(type(v) is Remote for v in call.kwargs.values())
        with self._lock:
            (self._held.append if chained else self._pending.append)((call, slot))
        self._refill()
        return tuple(Remote(slot, pos, object) for pos in range(call.n_outputs))

    def _refill(self) -> None:
        """Send the first jobs of chains while fewer than :attr:`capacity` tasks are on the cluster (several
        in one task where they may: :meth:`_take`), and every held job whose inputs' jobs have gone
        (scheduler's thread)."""
        while True:
            with self._lock:
                if not self._pending or self._outstanding >= self.capacity:
                    break
                taken = self._take()
                self._outstanding += 1
            if len(taken) == 1:
                self._send(*taken[0], first=True)
            else:
                self._send_batch(taken)
        while True:
            with self._lock:
                ready, held = [], []
                for entry in self._held:
                    gone = all(_future_of(v) is not None for v in entry[0].kwargs.values() if type(v) is Remote)
                    (ready if gone else held).append(entry)
                self._held = held
            if not ready:
                return
            for call, slot in ready:
                self._send(call, slot, first=False)

    def _batchable(self, call: JobCall) -> bool:
        return call.here and call.timeout is None and call.job_id not in self._alone

    def _take(self) -> list:
        """The waiting first jobs the next task runs (under the lock): the first, and after it as many
        :meth:`_batchable` ones as make :attr:`task_s` seconds at the time a job has taken so far (at most
        :attr:`batch`, and no more than the waiting ones spread over the free worker threads)."""
        taken = [self._pending.popleft()]
        if self._per_call is None or not self._batchable(taken[0][0]):
            return taken
        free = self.capacity - self._outstanding
        size = min(self.batch, max(1, round(self.task_s / max(self._per_call, 1e-3))),
                   max(1, (len(self._pending) + 1) // free))
        while len(taken) < size and self._pending and self._batchable(self._pending[0][0]):
            taken.append(self._pending.popleft())
        return taken

    def _send(self, call: JobCall, slot: _Slot, *, first: bool) -> None:
        self._emit("started", call.node, call.item)
        kwargs, inputs = {}, {}
        for pin, value in call.kwargs.items():
            if type(value) is Remote:
                inputs[pin] = (_future_of(value), value.pos)
            else:
                kwargs[pin] = value
        call.kwargs = kwargs
        data = pickle.dumps(call, protocol=pickle.HIGHEST_PROTOCOL)
        self.traffic["sent"] += len(data)
        key = f"{self._run_tag}-{call.node}-{call.item}-{call.job_id}"
        future = self._client.submit(_on_dask_worker, data, inputs, self._recipe, self._run_tag, pure=False,
                                     key=key)
        status = future if call.here else self._client.submit(_status_of, future, pure=False, key=f"{key}-status")
        slot.future = future
        with self._lock:
            self._placed[call.job_id] = (future, status)
            if call.timeout is not None:
                self._timed[call.job_id] = _Placed(call, future)
        upstream, sent = tuple(f for f, _ in inputs.values()), time.monotonic()
        status.add_done_callback(lambda f, call=call, job=future: self._done(call, job, f, upstream, first, sent))

    def _send_batch(self, taken: list) -> None:
        """Send the jobs of ``taken`` (``(call, slot)`` pairs, each with all its inputs here and its values
        needed here, so no other job waits on its slot) as one task."""
        calls = [call for call, _ in taken]
        for call in calls:
            self._emit("started", call.node, call.item)
        data = [pickle.dumps(call, protocol=pickle.HIGHEST_PROTOCOL) for call in calls]
        self.traffic["sent"] += sum(map(len, data))
        key = f"{self._run_tag}-batch-{calls[0].job_id}-{len(calls)}"
        future = self._client.submit(_on_dask_worker_batch, data, self._recipe, self._run_tag, pure=False, key=key)
        with self._lock:
            for call in calls:
                self._placed[call.job_id] = (future, future)
        sent = time.monotonic()
        future.add_done_callback(lambda f: self._batch_done(taken, f, sent))

    def _batch_done(self, taken: list, future: Any, sent: float) -> None:
        """Deliver the outcomes of a task of several jobs; if its worker died on each attempt, put its jobs
        back to go one per task."""
        with self._lock:
            self._outstanding -= 1
            live = [(call, slot) for call, slot in taken if self._placed.pop(call.job_id, None) is not None]
        if not live:
            return  # cancelled: already delivered
        try:
            outcomes = future.result()
        except BaseException as exc:  # the worker died on each attempt, or the task could not be sent
            if type(exc).__name__ == "KilledWorker":
                for call, _ in live:
                    self._emit("log", call.node, call.item,
                               {"level": "warning", "message": f"worker process died running a task of {len(taken)} "
                                                               f"jobs ({exc}); running each in a task of its own"})
                with self._lock:
                    self._alone.update(call.job_id for call, _ in live)
                    self._pending.extendleft(reversed(live))
                return  # sent again from the scheduler's next poll
            error = f"{type(exc).__name__}: {exc}"
            for call, _ in live:
                self._deliver(Outcome.failed(call.job_id, error, "".join(traceback.format_exception(exc))))
            return
        self._timed_call(time.monotonic() - sent, len(taken))
        size = len(pickle.dumps(outcomes, protocol=pickle.HIGHEST_PROTOCOL))
        with self._lock:
            self.traffic["received"] += size
        wanted = {call.job_id for call, _ in live}
        for outcome in outcomes:
            if outcome.job_id in wanted:
                self._deliver(outcome)

    def _timed_call(self, seconds: float, calls: int) -> None:
        """Note that a task of ``calls`` first jobs took ``seconds`` from its sending to its result (the
        running mean of a job's time, which sizes the next tasks)."""
        per_call = seconds / calls
        with self._lock:
            self._per_call = per_call if self._per_call is None else 0.7 * self._per_call + 0.3 * per_call

    def _done(self, call: JobCall, job: Any, status: Any, upstream: tuple, first: bool,
              sent: float) -> None:
        with self._lock:
            self._outstanding -= first
            if self._placed.pop(call.job_id, None) is None:
                return  # cancelled: already delivered
            if call.timeout is not None and self._timed.pop(call.job_id, None) is None:
                return  # timed out and cancelled: already delivered
        outcome = self._outcome(call, job, status, upstream)
        if first and call.here and call.timeout is None and outcome.kind is OutcomeKind.DONE:
            self._timed_call(time.monotonic() - sent, 1)
        if call.here and outcome.values:
            size = len(pickle.dumps(outcome.values, protocol=pickle.HIGHEST_PROTOCOL))
            with self._lock:
                self.traffic["received"] += size
        self._deliver(outcome)

    def fetch(self, values: tuple) -> tuple:
        """Bring the :class:`Remote` ones among ``values`` here from the cluster, in one gather."""
        remote = [v for v in values if type(v) is Remote]
        if not remote:
            return values
        outcomes = dict(zip([v.future.key for v in remote], self._client.gather([v.future for v in remote])))
        got = tuple(outcomes[v.future.key].values[v.pos] if type(v) is Remote else v for v in values)
        self.traffic["received"] += sum(len(pickle.dumps(v, protocol=pickle.HIGHEST_PROTOCOL))
                                        for v, r in zip(got, values) if type(r) is Remote)
        return got

    def cancel(self) -> None:
        """Cancel the run's jobs on the cluster (module docstring of this class)."""
        from distributed import Event

        try:
            Event(self._run_tag, client=self._client).set()
            executing = {key for keys in self._client.run(_running_of, self._run_tag).values() for key in keys}
        except Exception:  # noqa: BLE001 - the scheduler is gone: nothing runs there any more
            executing = set()
        with self._lock:  # a task that has finished or runs delivers its outcome (what it did before the cancel)
            placed = {job_id: p for job_id, p in self._placed.items() if job_id in self._timed
                      or (p[1].status != "finished" and p[0].key not in executing)}
            self._placed = {job_id: p for job_id, p in self._placed.items() if job_id not in placed}
            waiting = [call for call, _ in self._pending] + [call for call, _ in self._held]
            self._pending, self._held = collections.deque(), []
            self._timed.clear()
            self._cancelled_at = time.monotonic()
        _cancel_futures(placed.values())
        for job_id in [call.job_id for call in waiting] + list(placed):
            self._deliver(Outcome.cancelled(job_id))
        self._placed_keys = {job.key for job, _ in placed.values()} | executing

    def _forget(self) -> None:
        """Cancel the futures still placed (tasks let run on after a cancel): the run needs them no more."""
        with self._lock:
            placed, self._placed = self._placed, {}
        _cancel_futures(placed.values())

    def _end_running(self) -> None:
        """End the worker processes still running a cancelled task of this run, ``grace`` s after the cancel."""
        deadline = (self._cancelled_at or 0.0) + self.grace
        while self._placed_keys:
            try:
                busy = [w for w, keys in self._client.run(_running_of, self._run_tag).items() if keys]
            except Exception:  # noqa: BLE001
                return
            if not busy:
                return
            if time.monotonic() >= deadline:
                self._forget()  # else the cluster would run them again on another worker
                try:
                    self._client.run(_exit_worker, workers=busy, wait=False)
                except Exception:  # noqa: BLE001
                    pass
                return
            time.sleep(0.05)

    @staticmethod
    def _outcome(call: JobCall, job: Any, status: Any, upstream: tuple) -> Outcome:
        """The job's outcome, its values left on the cluster as :class:`Remote` ones; skipped if what broke
        was one of the ``upstream`` tasks it takes its inputs from (the scheduler hears of that one)."""
        try:
            outcome = status.result()
            if status is not job:
                outcome.values = tuple(Remote(job, pos, cls) for pos, cls in enumerate(outcome.values))
            return outcome
        except BaseException as exc:  # the worker died or the job could not be sent
            if getattr(exc, "task", job.key) != job.key or any(f.status in ("error", "cancelled") for f in upstream):
                return Outcome(call.job_id, OutcomeKind.SKIPPED)
            error = f"{type(exc).__name__}: {exc}"
            if type(exc).__name__ == "KilledWorker":
                error = f"worker process died ({error})"
            return Outcome.failed(call.job_id, error, "".join(traceback.format_exception(exc)))

    def poll(self) -> None:
        """Send waiting jobs; start a timed job's clock when a worker shows it executing (asked at most every
        50 ms; again if it moves to another worker); past its limit cancel it and end that worker."""
        self._refill()
        now = time.monotonic()
        if not self._timed or now < self._next_poll:
            return
        self._next_poll = now + 0.05
        try:
            running = {key: worker for worker, keys in self._client.run(_running_of, self._run_tag).items()
                       for key in keys}
        except Exception:  # noqa: BLE001 - the scheduler is unreachable this time
            return
        expired = []
        with self._lock:
            for job in list(self._timed.values()):
                where = running.get(job.future.key)
                if where != job.worker:  # started, moved (its worker died) or back in the queue
                    job.deadline, job.worker = (None if where is None else now + job.call.timeout), where
                elif job.deadline is not None and job.deadline <= now:
                    del self._timed[job.call.job_id]
                    expired.append(job)
        for job in expired:
            job.future.cancel()
            try:  # Dask cannot stop a running task: end its worker process (a nanny restarts it)
                self._client.run(_exit_worker, workers=[job.worker], wait=False)
            except Exception:  # noqa: BLE001
                pass
            self._deliver(timed_out(job.call))

    def shutdown(self, cancel: bool = False) -> None:
        if self._cancelled_at is not None:
            self._end_running()
            self._forget()
        if self._own:
            self._client.close()
            if self._cluster is not None:
                self._cluster.close()


def make_executor(name: str | Executor = "threads", *, workers: int | None = None,
                  scheduler: Any = None) -> Executor:
    """An executor by name: ``"inline"``, ``"threads"``, ``"processes"`` or ``"dask"``."""
    if isinstance(name, Executor):
        return name
    if scheduler is not None and name != "dask":
        raise ParameterError(f"a scheduler address is only used by the dask executor, not {name!r}")
    if name == "inline":
        return InlineExecutor()
    if name == "threads":
        return ThreadExecutor(workers)
    if name == "processes":
        return ProcessExecutor(workers)
    if name == "dask":
        return DaskExecutor(scheduler, workers)
    raise ParameterError(f"unknown executor {name!r}: expected inline, threads, processes or dask")

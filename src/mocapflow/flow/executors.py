"""Executors: interchangeable strategies that run jobs for the one scheduler.

The scheduler (:mod:`mocapflow.flow.execute`) decides *what* runs and *when*;
an executor only runs a :class:`JobCall` somewhere and hands back an
:class:`Outcome` through the ``deliver`` callback given to :meth:`Executor.start`
(from any thread). Four strategies:

* :class:`InlineExecutor` — in the scheduler's thread, one job at a time (tests, debugging);
* :class:`ThreadExecutor` — a pool of threads sized to ``os.cpu_count()`` (the
  default: numpy and native code release the GIL); jobs see the live context;
* :class:`ProcessExecutor` — a ``concurrent.futures`` process pool; node
  functions must be importable, context events are buffered per job, and
  ``ctx.cancelled`` works through a shared ``multiprocessing.Event``;
* :class:`DaskExecutor` — ``dask.distributed``: jobs are submitted to a cluster
  (an address, an existing ``Client``, or a ``LocalCluster`` it starts), so the
  same graph is mapped over the items of a dataset on many machines.

With the last two, ``started`` means "sent to a worker", and a job's progress
and log events arrive with its result.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import queue
import threading
import traceback
from dataclasses import dataclass, field
from typing import Any, Callable

from mocapflow.errors import ParameterError
from mocapflow.flow.context import CancelToken, JobContext

__all__ = ["JobCall", "Outcome", "Executor", "InlineExecutor", "ThreadExecutor", "ProcessExecutor",
           "DaskExecutor", "make_executor", "execute_call"]


@dataclass
class JobCall:
    """One firing of a node: call ``impl(**kwargs)`` for ``node`` (path) and ``item``."""

    job_id: int
    node: str
    item: int | None
    impl: Callable
    kwargs: dict
    n_outputs: int
    context_param: str | None = None


@dataclass
class Outcome:
    """What a job produced: ``values`` (one per output pin) or ``error`` and ``traceback``;
    ``events`` buffered by a remote context as ``(kind, data)`` pairs."""

    job_id: int
    values: tuple | None = None
    error: str | None = None
    traceback: str | None = None
    events: list = field(default_factory=list)


def _as_outputs(result: Any, n: int, node: str) -> tuple:
    if n == 0:
        return ()
    if n == 1:
        return (result,)
    if not isinstance(result, tuple) or len(result) != n:
        raise TypeError(f"node {node!r} must return a tuple of {n} outputs, got {type(result).__name__}")
    return tuple(result)


def execute_call(call: JobCall, emit: Callable | None = None, token: CancelToken | None = None) -> Outcome:
    """Run ``call``; never raises. Without ``emit`` the context's events are buffered in the outcome."""
    buffered: list = []
    kwargs = call.kwargs
    if call.context_param is not None:
        def sink(kind, node, item, data):
            buffered.append((kind, data))

        kwargs = dict(kwargs)
        kwargs[call.context_param] = JobContext(call.node, call.item, emit or sink, token)
    try:
        values = _as_outputs(call.impl(**kwargs), call.n_outputs, call.node)
    except Exception as exc:  # noqa: BLE001 - a node's failure is data for the run
        return Outcome(call.job_id, error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc(),
                       events=buffered)
    return Outcome(call.job_id, values, events=buffered)


_worker_token: CancelToken | None = None
"""In a process-pool worker: the run's cancellation flag, shared with the parent."""


class _SharedToken(CancelToken):
    """A :class:`CancelToken` over a ``multiprocessing.Event``, visible across processes."""

    def __init__(self, event: Any) -> None:
        self._event = event


def _init_worker(event: Any) -> None:
    global _worker_token
    _worker_token = _SharedToken(event)


def _remote(call: JobCall) -> Outcome:
    return execute_call(call, token=_worker_token)


class Executor:
    """The strategy interface. ``live`` executors pass the run's context to jobs directly."""

    name = "executor"
    live = True
    workers = 1

    def start(self, deliver: Callable[[Outcome], None], emit: Callable, token: CancelToken) -> None:
        self._deliver, self._emit, self._token = deliver, emit, token

    def submit(self, call: JobCall) -> None:
        raise NotImplementedError

    def cancel(self) -> None:
        """The run was cancelled: tell running jobs where the token cannot reach them."""

    def shutdown(self, cancel: bool = False) -> None:
        """Stop the workers; with ``cancel`` do not wait for running jobs."""


class InlineExecutor(Executor):
    """Runs each job at once in the scheduler's thread."""

    name = "inline"

    def submit(self, call: JobCall) -> None:
        self._emit("started", call.node, call.item)
        self._deliver(execute_call(call, self._emit, self._token))


class ThreadExecutor(Executor):
    """A pool of ``workers`` threads (default ``os.cpu_count()``) fed by one queue."""

    name = "threads"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or os.cpu_count() or 1
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._threads: list[threading.Thread] = []

    def start(self, deliver, emit, token) -> None:
        super().start(deliver, emit, token)
        self._threads = [threading.Thread(target=self._work, name=f"mocapflow-worker-{i}", daemon=True)
                         for i in range(self.workers)]
        for t in self._threads:
            t.start()

    def _work(self) -> None:
        get, deliver, emit, token = self._queue.get, self._deliver, self._emit, self._token
        while (call := get()) is not None:
            if token.cancelled:
                deliver(Outcome(call.job_id, error="cancelled"))
                continue
            emit("started", call.node, call.item)
            deliver(execute_call(call, emit, token))

    def submit(self, call: JobCall) -> None:
        self._queue.put(call)

    def shutdown(self, cancel: bool = False) -> None:
        for _ in self._threads:
            self._queue.put(None)
        if not cancel:
            for t in self._threads:
                t.join()


class _FutureExecutor(Executor):
    """Shared by the process and Dask executors: jobs become futures, results come back buffered."""

    live = False

    def _track(self, call: JobCall, future: Any) -> None:
        self._emit("started", call.node, call.item)
        future.add_done_callback(lambda f: self._deliver(self._outcome(call, f)))

    @staticmethod
    def _outcome(call: JobCall, future: Any) -> Outcome:
        try:
            return future.result()
        except BaseException as exc:  # the worker died or the job could not be sent
            return Outcome(call.job_id, error=f"{type(exc).__name__}: {exc}",
                           traceback="".join(traceback.format_exception(exc)))


class ProcessExecutor(_FutureExecutor):
    """A process pool of ``workers`` processes (default ``os.cpu_count()``)."""

    name = "processes"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or os.cpu_count() or 1
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None

    def start(self, deliver, emit, token) -> None:
        super().start(deliver, emit, token)
        context = multiprocessing.get_context()
        self._cancelled = context.Event()
        self._pool = concurrent.futures.ProcessPoolExecutor(self.workers, mp_context=context,
                                                            initializer=_init_worker, initargs=(self._cancelled,))

    def cancel(self) -> None:
        self._cancelled.set()

    def submit(self, call: JobCall) -> None:
        self._track(call, self._pool.submit(_remote, call))

    def shutdown(self, cancel: bool = False) -> None:
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)


class DaskExecutor(_FutureExecutor):
    """Runs jobs on a ``dask.distributed`` cluster.

    Parameters
    ----------
    scheduler : str or distributed.Client, optional
        A scheduler address (``"tcp://host:8786"``) or a connected client. Without
        one a ``LocalCluster`` of ``workers`` single-threaded processes is started
        for the run and closed after it.
    workers : int, optional
        Size of that local cluster (default ``os.cpu_count()``).
    """

    name = "dask"

    def __init__(self, scheduler: Any = None, workers: int | None = None) -> None:
        self.scheduler = scheduler
        self.workers = workers or os.cpu_count() or 1
        self._client = self._cluster = None

    def start(self, deliver, emit, token) -> None:
        from distributed import Client, LocalCluster

        super().start(deliver, emit, token)
        if isinstance(self.scheduler, Client):
            self._client, self._own = self.scheduler, False
            return
        if self.scheduler is None:
            self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                         dashboard_address=":0")
        self._client, self._own = Client(self._cluster or self.scheduler), True

    def submit(self, call: JobCall) -> None:
        self._track(call, self._client.submit(_remote, call, pure=False, key=f"{call.node}-{call.item}-{call.job_id}"))

    def shutdown(self, cancel: bool = False) -> None:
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

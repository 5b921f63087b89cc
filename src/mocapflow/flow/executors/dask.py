"""The Dask executor: jobs go to a ``dask.distributed`` cluster (an address, an existing ``Client``, or a
``LocalCluster`` it starts), so the same graph is mapped over the items of a dataset on many machines; the
values stay on the workers (:class:`~mocapflow.flow.executors.base.Remote`), the driver fetches only what
it needs. ``distributed`` is imported only when a run starts on it.

Node functions must be importable; a job's context events arrive with its result, ``started`` means
"sent to a worker", and ``ctx.cancelled`` asks the run's ``distributed.Event`` on the scheduler.

Faults
------
* **A node hangs**: a job's ``timeout`` is counted from when the scheduler shows the task on a worker
  (polled every 50 ms from :meth:`DaskExecutor.poll`); past it the executor cancels the future and, as
  Dask cannot interrupt a running task, ends the worker process running it (its nanny starts a new one;
  tasks the scheduler had just given that worker are rescheduled, their clocks started again). A timed-out
  job is not retried.
* **A worker process dies**: the scheduler reschedules the tasks of a dead worker itself
  (``distributed.scheduler.allowed-failures``, set to ``retries`` on the ``LocalCluster`` this executor
  starts) and reports ``KilledWorker`` beyond that, which becomes ``"worker process died (KilledWorker:
  ...)"``. As the executor sends no more tasks of first jobs of items' chains than the cluster has threads
  (the rest of a chain waits on the cluster for its input), a worker holds one task to run at a time, and
  its death makes no other task a suspect; a task of several short jobs (:attr:`DaskExecutor.batch`) that
  dies on each attempt is split, its jobs sent again one per task, so only the one that kills its worker
  fails.
* **Ctrl-C**: the workers of the local cluster this executor starts ignore it, and the driver cancels the
  run.
"""

from __future__ import annotations

import collections
import os
import pickle
import signal
import threading
import time
import traceback
from dataclasses import dataclass
from typing import Any

from mocapflow.flow.context import CancelToken
from mocapflow.flow.executors.base import (Executor, JobCall, Outcome, OutcomeKind, Remote, checked, execute_call,
                                           timed_out)
from mocapflow.flow.executors import heap
from mocapflow.flow.parts import write_parts
from mocapflow.registry import Recipe, adopt

__all__ = ["DaskExecutor", "KeptCluster", "local_cluster", "LOCAL_CLUSTER_CONFIG"]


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
    return checked(job, execute_call(job, token=_DaskEventToken(cancel_event)))


def _on_dask_worker_batch(calls: bytes, recipe: Recipe | None, cancel_event: str) -> bytes:
    """Several jobs, each with all its inputs in its call (``calls``: their list, pickled once), as one task on
    a Dask worker (see :attr:`DaskExecutor.batch`): their outcomes in order, pickled once, which is the one
    message the driver unpickles for all of them (and counts as received); once the run is cancelled the
    rest are cancelled. The sinks that write their rows where the jobs run (``JobCall.parts``) write one part of
    the task's rows here (:func:`~mocapflow.flow.parts.write_parts`). The worker's seconds on them come first (what sizes the next tasks: the round trip
    around a task is not work)."""
    adopt(recipe)
    token, outcomes, t0 = _DaskEventToken(cancel_event), [], time.perf_counter()
    jobs = pickle.loads(calls)
    for job in jobs:
        outcomes.append(Outcome.cancelled(job.job_id) if token.cancelled
                        else checked(job, execute_call(job, token=token)))
    if any(job.parts is not None for job in jobs):
        write_parts(jobs, outcomes)
    return pickle.dumps((time.perf_counter() - t0, outcomes), protocol=pickle.HIGHEST_PROTOCOL)


def _status_of(outcome: Outcome) -> Outcome:
    """Run on the worker that holds ``outcome``: all of it but its values, which stay there, and the
    values' classes instead (the scheduler checks them against the node's declared output types)."""
    return Outcome(outcome.job_id, outcome.kind, tuple(type(v) for v in outcome.values), outcome.error,
                   outcome.traceback, outcome.events, outcome.members, outcome.noticed)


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


def local_cluster(workers: int, retries: int = 1) -> Any:
    """A ``LocalCluster`` of ``workers`` single-threaded worker processes with :data:`LOCAL_CLUSTER_CONFIG`,
    a worker's death rerunning its task ``retries`` times, each worker's heap keeping what a task frees
    for the next (preloaded :mod:`mocapflow.flow.executors.heap`).

    Parameters
    ----------
    workers : int
        Worker processes (one thread each).
    retries : int, default 1
        Times a task whose worker died is run again (Dask's ``allowed-failures``).

    Returns
    -------
    distributed.LocalCluster
        The started cluster; the caller closes it.
    """
    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.scheduler.allowed-failures": retries, **LOCAL_CLUSTER_CONFIG}):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                            preload=[heap.__name__])


class KeptCluster:
    """A Dask cluster that outlives runs, for a process that runs many (the workbench, ``mocapflow serve``):
    give it as a :class:`DaskExecutor`'s ``scheduler``.

    Parameters
    ----------
    scheduler : str, optional
        A scheduler's address; without one a :func:`local_cluster` of ``workers`` processes (default
        ``os.cpu_count()``), its workers ignoring Ctrl-C as the executor's own do.

    The cluster (or the connection) is made by the first run that asks for it, in that run's thread, so
    its start-up (seconds: each worker imports mocapflow) is paid once, not per run; :meth:`close` ends it.
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None) -> None:
        self.scheduler, self.workers = scheduler, workers or os.cpu_count() or 1
        self.local = scheduler is None
        self._lock = threading.Lock()
        self._cluster = self._client = None

    def client(self) -> Any:
        """The connected ``distributed.Client``, the cluster started first if it is not yet."""
        from distributed import Client

        with self._lock:
            if self._client is None:
                if self.local:
                    self._cluster = local_cluster(self.workers)
                self._client = Client(self._cluster or self.scheduler)
            return self._client

    @property
    def started(self) -> bool:
        """Whether a run has started (or connected to) the cluster."""
        return self._client is not None

    def close(self) -> None:
        """Close the connection, and the cluster if this started it (a later run starts it again)."""
        with self._lock:
            client, cluster, self._client, self._cluster = self._client, self._cluster, None, None
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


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
    scheduler : str, distributed.Client or KeptCluster, optional
        A scheduler address (``"tcp://host:8786"``), a connected client, or a
        :class:`KeptCluster` (started by its first run, kept after it). Without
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
    (``JobCall.here``, no time limit: a dataset item's chain ending in sinks) go up to
    :attr:`batch` in one task, as many as take about :attr:`task_s` seconds by the time
    the earlier ones took (one alone until one has returned; fewer when the queue spread
    over all the workers holds fewer, or no more have come for :attr:`linger` seconds): the partitions are sized
    to the cluster and the work, a task is one message each way (its calls pickled
    together, its outcomes with their events likewise) and no status task. A task of several whose worker died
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
    batch = 64
    task_s = 1.0
    """Seconds of work a task of several jobs is made to hold (see :attr:`batch`)."""
    linger = 0.02
    """Seconds first jobs wait for others to make a full task (see :meth:`_take`)."""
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
        self._moved = 0.0

    def start(self, deliver, emit, token, *, recipe=None) -> None:
        from distributed import Client

        super().start(deliver, emit, token, recipe=recipe)
        self._timed, self._placed, self._cancelled_at, self._placed_keys = {}, {}, None, set()
        self._pending, self._held, self._outstanding = collections.deque(), [], 0
        self._alone, self._per_call, self._moved = set(), None, 0.0
        self._run_tag = f"mocapflow-{os.getpid()}-{id(self):x}-{time.monotonic_ns():x}"
        local = self.scheduler is None
        if isinstance(self.scheduler, KeptCluster):
            self._client, self._own, local = self.scheduler.client(), False, self.scheduler.local
        elif isinstance(self.scheduler, Client):
            self._client, self._own = self.scheduler, False
        else:
            if self.scheduler is None:
                self._cluster = local_cluster(self.workers, self.retries)
            self._client, self._own = Client(self._cluster or self.scheduler), True
        self.workers = self.capacity = max(1, sum(self._client.nthreads().values()))
        from distributed.diagnostics.plugin import WorkerPlugin

        # a WorkerPlugin subclass made here, so that importing this module does not import distributed
        plugin = type("MocapflowWorkerSetup", (_WorkerSetup, WorkerPlugin), {})(recipe, local)
        self._client.register_plugin(plugin, name=f"mocapflow-setup-{hash(recipe) & 0xFFFFFFFF:08x}")

    def submit(self, call: JobCall) -> tuple:
        """Take ``call``; its output values as promised :class:`Remote` ones.

        Parameters
        ----------
        call : JobCall
            The job to run on the cluster.

        Returns
        -------
        tuple of Remote
            One promised value per output of the job, which later jobs may take as inputs.
        """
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
                taken = self._take(time.monotonic())
                if not taken:
                    break
                self._outstanding += 1
            if len(taken) == 1 and not self._batchable(taken[0][0]):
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

    def _take(self, now: float) -> list:
        """The waiting first jobs the next task runs (under the lock), maybe none yet: one alone until a task
        has returned, else the :meth:`_batchable` ones at the head of the queue, as many as make
        :attr:`task_s` seconds at the time a job has taken so far (at most :attr:`batch`), and no more than
        the queue spread over all the worker threads, down to half of :attr:`task_s` (so that the last
        items of a run end together, without a tail of tasks too short to be worth their round trip). Fewer
        wait for :attr:`linger` seconds since the queue last moved (the scheduler admits items as others
        end, so they come a few at a time)."""
        pending = self._pending
        if self._per_call is None or not self._batchable(pending[0][0]):
            self._moved = now
            return [pending.popleft()]
        per_call = max(self._per_call, 1e-4)
        full = min(self.batch, max(1, round(self.task_s / per_call)))
        # the last items spread over all the workers, in tasks of half the full time at least
        size = min(full, max(round(self.task_s / 2 / per_call), -(-len(pending) // self.capacity)))
        ready = 0
        while ready < size and ready < len(pending) and self._batchable(pending[ready][0]):
            ready += 1
        if ready < full and now - self._moved < self.linger:
            return []
        self._moved = now
        return [pending.popleft() for _ in range(ready)]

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
        upstream = tuple(f for f, _ in inputs.values())
        status.add_done_callback(lambda f, call=call, job=future: self._done(call, job, f, upstream, first))

    def _send_batch(self, taken: list) -> None:
        """Send the jobs of ``taken`` (``(call, slot)`` pairs, each with all its inputs here and its values
        needed here, so no other job waits on its slot) as one task."""
        calls = [call for call, _ in taken]
        for call in calls:
            self._emit("started", call.node, call.item)
        data = pickle.dumps(calls, protocol=pickle.HIGHEST_PROTOCOL)
        self.traffic["sent"] += len(data)
        key = f"{self._run_tag}-batch-{calls[0].job_id}-{len(calls)}"
        future = self._client.submit(_on_dask_worker_batch, data, self._recipe, self._run_tag, pure=False, key=key)
        with self._lock:
            for call in calls:
                self._placed[call.job_id] = (future, future)
        future.add_done_callback(lambda f: self._batch_done(taken, f))

    def _batch_done(self, taken: list, future: Any) -> None:
        """Deliver the outcomes of a task of several jobs; if its worker died on each attempt, put its jobs
        back to go one per task (a task of one fails)."""
        with self._lock:
            self._outstanding -= 1
            live = [(call, slot) for call, slot in taken if self._placed.pop(call.job_id, None) is not None]
        if not live:
            return  # cancelled: already delivered
        try:
            data = future.result()
        except BaseException as exc:  # the worker died on each attempt, or the task could not be sent
            if type(exc).__name__ == "KilledWorker" and len(taken) > 1:
                for call, _ in live:
                    self._emit("log", call.node, call.item,
                               {"level": "warning", "message": f"worker process died running a task of {len(taken)} "
                                                               f"jobs ({exc}); running each in a task of its own"})
                with self._lock:
                    self._alone.update(call.job_id for call, _ in live)
                    self._pending.extendleft(reversed(live))
                return  # sent again from the scheduler's next poll
            error = f"{type(exc).__name__}: {exc}"
            if type(exc).__name__ == "KilledWorker":
                error = f"worker process died ({error})"
            for call, _ in live:
                self._deliver(Outcome.failed(call.job_id, error, "".join(traceback.format_exception(exc))))
            return
        try:
            seconds, outcomes = pickle.loads(data)
        except Exception as exc:  # noqa: BLE001 - a value of a class this process cannot import: fail, not hang
            for call, _ in live:
                self._deliver(Outcome.failed(call.job_id, f"its outcome could not be read here: {type(exc).__name__}: "
                                                          f"{exc}", "".join(traceback.format_exception(exc))))
            return
        self._timed_call(seconds, len(taken))
        with self._lock:
            self.traffic["received"] += len(data)
        wanted = {call.job_id for call, _ in live}
        for outcome in outcomes:
            if outcome.job_id in wanted:
                self._deliver(outcome)

    def _timed_call(self, seconds: float, calls: int) -> None:
        """Note that a task of ``calls`` first jobs took ``seconds`` of its worker's time (the running mean of a
        job's time, which sizes the next tasks; a task of four or more replaces it, as the first item of a
        worker may have paid its imports)."""
        per_call, weight = seconds / calls, min(1.0, 0.3 * calls)  # a task of several says more than one of one
        with self._lock:
            self._per_call = per_call if self._per_call is None else (1 - weight) * self._per_call + weight * per_call

    def _done(self, call: JobCall, job: Any, status: Any, upstream: tuple, first: bool) -> None:
        with self._lock:
            self._outstanding -= first
            if self._placed.pop(call.job_id, None) is None:
                return  # cancelled: already delivered
            if call.timeout is not None and self._timed.pop(call.job_id, None) is None:
                return  # timed out and cancelled: already delivered
        outcome = self._outcome(call, job, status, upstream)
        if call.here and outcome.values:
            size = len(pickle.dumps(outcome.values, protocol=pickle.HIGHEST_PROTOCOL))
            with self._lock:
                self.traffic["received"] += size
        self._deliver(outcome)

    def fetch(self, values: tuple) -> tuple:
        """Bring the :class:`Remote` ones among ``values`` here from the cluster, in one gather.

        Parameters
        ----------
        values : tuple
            Values, some of them :class:`Remote`.

        Returns
        -------
        tuple
            ``values`` with each :class:`Remote` replaced by the value it promised.
        """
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

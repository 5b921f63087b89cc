"""The Python API for running graphs: :func:`run`, :func:`start`, :func:`cancel`.

::

    result = run(graph, executor="threads")       # blocks; returns a RunResult
    handle = start(graph, executor="dask")        # runs in a background thread
    cancel(handle.id)                             # cooperative, per run
    handle.wait().outputs["mean1.out"]            # one value per item
    run(graph, executor="processes", retries=2)   # a job whose worker process died runs again, twice at most

A node's time limit is graph data (``graph.add(fn, "n", timeout_s=5)``), not a run option.
"""

from __future__ import annotations

import threading
import uuid
from typing import Any, Callable, Iterable

from mocapflow.errors import MocapflowError, ParameterError
from mocapflow.flow.cache import MemoryCache, NoCache
from mocapflow.flow.context import CancelToken
from mocapflow.flow.events import EventStream, RunEvent
from mocapflow.flow.execute import RunResult, Scheduler
from mocapflow.flow.executors import Executor, make_executor
from mocapflow.flow.graph import Graph
from mocapflow.flow.plan import Plan, make_plan

__all__ = ["Run", "run", "start", "cancel", "active_runs", "default_cache"]

default_cache = MemoryCache()
"""The cache that runs share unless given another (``cache=False`` switches caching off)."""

_active: dict[str, "Run"] = {}
_lock = threading.Lock()


class Run:
    """One run of a graph: its ``id``, ``events`` and, once over, its :class:`RunResult`."""

    def __init__(self, plan: Plan, executor: Executor, cache: Any, *, window: int | None,
                 stop_on_error: bool, on_event: Callable[[RunEvent], Any] | None, keep_events: bool,
                 retries: int | None = None, keep_items: bool = True, output: Any = None) -> None:
        self.id = uuid.uuid4().hex[:12]
        self.token = CancelToken()
        self.events = EventStream(self.id, keep=keep_events)
        if on_event is not None:
            self.events.subscribe(on_event)
        self._scheduler = Scheduler(plan, executor, self.events, self.token, cache, window=window,
                                    stop_on_error=stop_on_error, retries=retries, keep_items=keep_items,
                                    output=output)
        self._thread: threading.Thread | None = None
        self.result: RunResult | None = None
        self.error: BaseException | None = None
        """What stopped the scheduler itself, if anything did (a bug, not a node's failure)."""

    def execute(self) -> RunResult:
        """Run in the calling thread."""
        with _lock:
            _active[self.id] = self
        self.events.emit("run-started")
        try:
            result = self._scheduler.run()
        except BaseException as exc:
            self.error = exc
            self.events.emit("run-finished", data={"status": "failed", "error": f"{type(exc).__name__}: {exc}"})
            raise
        finally:
            with _lock:
                _active.pop(self.id, None)
        self.events.emit("run-finished", data={"status": result.status,
                                               "items": {"total": result.items, **result.item_counts},
                                               "collected": dict(result.collected)})
        self.result = result
        return result

    def cancel(self) -> None:
        """Ask the run to stop: no job is started any more and running jobs see ``ctx.cancelled``."""
        self.token.cancel()

    def wait(self, timeout: float | None = None) -> RunResult | None:
        """Wait for a started run; its result, or ``None`` if ``timeout`` passed first.

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait at most (``None``: until the run ends).

        Returns
        -------
        RunResult or None

        Raises
        ------
        MocapflowError
            If the scheduler itself stopped on an error.
        """
        if self._thread is not None:
            self._thread.join(timeout)
        if self.error is not None:
            raise MocapflowError(f"run {self.id} stopped: {type(self.error).__name__}: {self.error}") from self.error
        return self.result


def _prepare(graph: Graph, executor: str | Executor, *, workers: int | None = None, scheduler: Any = None,
             cache: Any = None, targets: Iterable[str] | None = None, window: int | None = None,
             stop_on_error: bool = False, on_event: Callable | None = None, keep_events: bool = True,
             retries: int | None = None, keep_items: bool = True, output: Any = None) -> Run:
    if retries is not None and (isinstance(retries, bool) or not isinstance(retries, int) or retries < 0):
        raise ParameterError(f"retries must be a whole number of at least 0, got {retries!r}")
    plan = make_plan(graph, targets)
    store = NoCache() if cache is False else default_cache if cache is None or cache is True else cache
    return Run(plan, make_executor(executor, workers=workers, scheduler=scheduler), store, window=window,
               stop_on_error=stop_on_error, on_event=on_event, keep_events=keep_events, retries=retries,
               keep_items=keep_items, output=output)


def run(graph: Graph, executor: str | Executor = "threads", *, workers: int | None = None,
        scheduler: Any = None, cache: Any = None, targets: Iterable[str] | None = None,
        window: int | None = None, stop_on_error: bool = False,
        on_event: Callable[[RunEvent], Any] | None = None, keep_events: bool = True,
        retries: int | None = None, keep_items: bool = True, output: Any = None) -> RunResult:
    """Run ``graph`` and wait for it.

    Parameters
    ----------
    graph : Graph
        The graph to run (validated first).
    executor : {"threads", "inline", "processes", "dask"} or Executor
        Where jobs run (default: a thread pool sized to the CPUs).
    workers : int, optional
        Pool size (default: the CPU count).
    scheduler : str or distributed.Client, optional
        For ``"dask"``: a scheduler's address or a ``Client`` (default: a local cluster).
    cache : MemoryCache, False or None
        The store (default :data:`default_cache`; ``False``: no caching). With a cache, a run on
        the processes executor does not fuse each item's chain into one call
        (:mod:`mocapflow.flow.fusion`): pass ``False`` for a dataset.
    targets : node paths, optional
        Run only what these nodes need.
    window : int, optional
        Items in flight at once (default: the executor's ``window``, ``max(4, 2 * workers * batch)``, where
        ``batch`` is how many jobs it may send as one task; on threads 2 to 16 per thread, as short as
        its jobs have been: :attr:`~mocapflow.flow.executors.ThreadExecutor.window`).
    stop_on_error : bool
        Cancel the rest of the run at the first failure.
    on_event : callable, optional
        Called with each :class:`RunEvent` as it happens.
    keep_events : bool
        Keep every event in the result's ``events`` (default); ``False`` only forwards them to ``on_event``,
        for very long runs.
    retries : int, optional
        How many times a job whose worker process died (process and Dask
        executors) runs again before it is reported failed (default 1 there).
        A node that raises or times out is not retried. Per-node time limits
        are part of the graph: ``Node.timeout_s`` (see :mod:`mocapflow.flow.graph`).
    keep_items : bool
        Keep the per-item values of the outputs nothing consumes as the run's results (default).
        ``False`` keeps only sinks' results and once-only values, so that the memory of this
        process does not grow with the number of items (a whole dataset through a results table).
    output : str or path, optional
        A folder for a partitioned Parquet dataset (``"results.parquet"``): the rows of the run's *Results
        table* sinks go there, written by the Dask workers that computed them (one file per task) or, on
        the other executors, by this process a part at a time (:mod:`mocapflow.flow.parts`); such a sink's
        result is then the list of its parts. Read it back with :func:`mocapflow.io.partitioned.read`.

    Raises
    ------
    GraphError
        If the graph is invalid (nothing runs).
    ParameterError
        If ``output`` is given and no sink of the graph can write there.

    Returns
    -------
    RunResult
        The status, the outputs by ``"node.pin"``, the events and the items' counts.
    """
    return _prepare(graph, executor, workers=workers, scheduler=scheduler, cache=cache, targets=targets,
                    window=window, stop_on_error=stop_on_error, on_event=on_event, keep_events=keep_events,
                    retries=retries, keep_items=keep_items, output=output).execute()


def start(graph: Graph, executor: str | Executor = "threads", **options: Any) -> Run:
    """Like :func:`run` but returns a :class:`Run` at once, running in a background thread.

    Parameters
    ----------
    graph : Graph
        The graph to run.
    executor : {"threads", "inline", "processes", "dask"} or Executor
        Where jobs run.
    **options
        The keyword options of :func:`run` (``workers``, ``cache``, ``on_event``, ``output``...).

    Returns
    -------
    Run
        Its handle: :meth:`Run.wait` for the result, :meth:`Run.cancel` to stop it.

    Raises
    ------
    TypeError
        An option :func:`run` does not know.
    GraphError
        If the graph is invalid (nothing runs).
    """
    known = {"workers", "scheduler", "cache", "targets", "window", "stop_on_error", "on_event", "keep_events",
             "retries", "keep_items", "output"}
    if set(options) - known:
        raise TypeError(f"unknown run options {sorted(set(options) - known)}")
    handle = _prepare(graph, executor, **options)
    handle._thread = threading.Thread(target=handle.execute, name=f"mocapflow-run-{handle.id}", daemon=True)
    with _lock:
        _active[handle.id] = handle
    handle._thread.start()
    return handle


def cancel(run_id: str) -> bool:
    """Ask run ``run_id`` to stop; whether such a run was active.

    Parameters
    ----------
    run_id : str
        The run's id (:attr:`Run.id`).

    Returns
    -------
    bool
        Whether a run of that id was active in this process.
    """
    with _lock:
        handle = _active.get(run_id)
    if handle is not None:
        handle.cancel()
    return handle is not None


def active_runs() -> list[str]:
    """The ids of the runs of this process that have not finished yet."""
    with _lock:
        return list(_active)

"""The run registry: runs started from the editor, their state and notes, and the results of recent runs.

Runs execute in the flow engine's background thread (:func:`mocapflow.flow.start`),
never on the event loop. Each run's state is aggregated as its events come
(:class:`~mocapflow.server.tally.RunTally`: per node, counts of its jobs by state;
per run, the items through), so a WebSocket that joins late gets the state, not
every event since the start. The events themselves are kept as JSON-able dicts up
to ``MAX_EVENTS``; after that only the *notes* (``failed``, ``log``, ``items`` and the
run's own events, up to ``MAX_NOTES`` of failures and logs) are. Each record knows its
``plan`` (which nodes fire per item, which once), so that with the engine's ``items``
event every node's total is known before the run ends. At most ``max_active`` runs
execute at once (a further start is 429); the records (with their
:class:`~mocapflow.flow.RunResult`) of the last ``keep`` finished runs, and of any that
ended in the last ``grace`` seconds (at most ``cap``), stay in memory for results and previews. An output that another
node consumes is not among a run's results; :meth:`RunRecord.value` gets it by
re-running the graph culled to its node, which the engine's cache makes cheap.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections import OrderedDict
from typing import Any

from mocapflow.flow import DaskExecutor, Graph, Run, RunEvent, RunResult, start
from mocapflow.flow.executors.dask import KeptCluster
from mocapflow.flow.plan import make_plan
from mocapflow.server.errors import ApiError
from mocapflow.server.tally import RunTally
from mocapflow.display.previews import jsonable

__all__ = ["RunRecord", "RunRegistry", "event_dict", "EXECUTORS"]

PREVIEW_TIMEOUT = 60.0
"""Seconds a preview of a consumed output may take to recompute."""

ENDS = ("finished", "cached", "failed", "skipped", "cancelled")
"""The event kinds that end a job, counted per run."""

EXECUTORS = ("threads", "inline", "processes", "dask")
"""Executors the editor may ask for; ``dask`` runs on the server's one cluster (:class:`RunRegistry`)."""

NOTES = ("run-started", "items", "failed", "log", "run-finished")
"""The event kinds kept for the whole run (the others are in the run's aggregated state)."""

MAX_EVENTS = 20_000
"""Events a run keeps in full; later ones only if they are notes."""

MAX_NOTES = 2_000
"""``failed`` and ``log`` events a run keeps; later ones are only counted (``notes_dropped``)."""


def event_dict(event: RunEvent) -> dict:
    """A run event as the JSON object the WebSocket sends.

    Parameters
    ----------
    event : RunEvent
        An event of a run's stream.

    Returns
    -------
    dict
        ``{"kind", "run_id", "node", "item", "time", "data"}``, JSON-able.
    """
    return {"kind": event.kind, "run_id": event.run_id, "node": event.node, "item": event.item,
            "time": event.time, "data": jsonable(event.data)}


def plan_of(graph: Graph, targets: list[str] | None) -> dict[str, list[str]]:
    """What will run, by how each node fires: ``{"per_item": [...], "once": [...], "results": [...]}``.

    ``per_item`` are the node paths with one job per item (sources and nodes fed by a stream),
    ``once`` those with one job for the run, ``results`` the per-item sinks, which have one more job
    (their result) once the stream has ended. With the run's item total this gives every node's
    job total before the run ends, which the editor's progress shows.
    """
    steps = make_plan(graph, targets).steps
    return {"per_item": [s.path for s in steps if s.per_item or s.kind == "source"],
            "once": [s.path for s in steps if not (s.per_item or s.kind == "source")],
            "results": [s.path for s in steps if s.per_item and s.kind == "sink"]}


class RunRecord:
    """One run: its events so far (dicts) and the listeners waiting for more."""

    def __init__(self, graph: Graph) -> None:
        self.graph = graph
        self.run: Run | None = None
        self.events: list[dict] = []
        self.notes: list[dict] = []
        self.notes_kept = 0  # failed and log events among the notes
        self.notes_dropped = 0
        self.count = 0
        self.tally = RunTally([])
        self.started = time.time()
        self.ended: float | None = None
        self.jobs: dict[str, int] = dict.fromkeys(ENDS, 0)
        self.items = 0
        self.total: int | None = None
        self.total_final = False
        self.plan: dict[str, list[str]] = {"per_item": [], "once": [], "results": []}
        self.finished = False
        self.finished_at = 0.0
        self.final_status = "running"
        self._lock = threading.Lock()
        self._extra: dict[str, tuple[Any, bool]] = {}
        self._extra_lock = threading.Lock()
        self._listeners: set[tuple[asyncio.AbstractEventLoop, asyncio.Event]] = set()

    @property
    def id(self) -> str:
        """The run's id (once it has started)."""
        assert self.run is not None
        return self.run.id

    @property
    def status(self) -> str:
        """``running``, then the run's final status (``finished``, ``failed``, ``cancelled``)."""
        return self.final_status

    def set_plan(self, plan: dict[str, list[str]]) -> None:
        """The run's plan (:func:`plan_of`), before its first event.

        Parameters
        ----------
        plan : dict of str to list of str
            ``{"per_item", "once", "results"}`` node paths, as :func:`plan_of` gives them.
        """
        self.plan = plan
        self.tally = RunTally(plan["per_item"])

    def on_event(self, event: RunEvent) -> None:
        """Subscriber of the run's event stream (called in the engine's threads).

        Parameters
        ----------
        event : RunEvent
            The event, counted in the tally and kept while there is room.
        """
        kind, note = event.kind, event.kind in NOTES
        with self._lock:
            self.count += 1
            counted = kind in ("failed", "log")
            keep = note and (not counted or self.notes_kept < MAX_NOTES)
            self.notes_kept += keep and counted
            if keep or len(self.events) < MAX_EVENTS:
                as_dict = event_dict(event)
                self.events.append(as_dict)
                if keep:
                    self.notes.append(as_dict)
            if note and not keep:
                self.notes_dropped += 1
            self.tally.add(kind, event.node, event.item, event.data)
            if kind in self.jobs:
                self.jobs[kind] += 1
            if event.item is not None and event.item >= self.items:
                self.items = event.item + 1
            if kind == "items":
                data = event.data or {}
                if data.get("final") or data.get("total") is not None:
                    self.total, self.total_final = data.get("total"), bool(data.get("final"))
                if self.total_final and self.total is not None:
                    # an item whose source failed has its events but is not in the engine's count
                    self.total = self.items = max(self.items, self.total)
            if event.kind == "run-finished":
                self.ended = event.time
                self.finished, self.final_status = True, (event.data or {}).get("status", "failed")
                self.finished_at = time.monotonic()
            listeners = list(self._listeners)
        for loop, flag in listeners:
            if not flag.is_set():  # one wake-up per wait, not one per event
                loop.call_soon_threadsafe(flag.set)

    def since(self, index: int) -> tuple[list[dict], bool]:
        """The events kept from ``index`` on, and whether the run has ended.

        Parameters
        ----------
        index : int
            The number of kept events a client has seen.

        Returns
        -------
        events : list of dict
            As :func:`event_dict` gives them.
        finished : bool
        """
        with self._lock:
            return self.events[index:], self.finished

    def changes(self, version: int, note: int) -> tuple[dict[str, Any], list[dict], bool]:
        """The run's state changed after tally version ``version`` (:meth:`state`, only the nodes that
        changed), the notes from ``note`` on, and whether the run has ended.

        Parameters
        ----------
        version : int
            The tally version a client has (0: none).
        note : int
            The number of notes it has seen.

        Returns
        -------
        state : dict
        notes : list of dict
        finished : bool
        """
        with self._lock:
            return self._state(version), self.notes[note:], self.finished

    def _state(self, since: int = 0) -> dict[str, Any]:
        return {**self.tally.state(since), "status": self.final_status, "items": self.items, "total": self.total,
                "total_final": self.total_final, "jobs": dict(self.jobs), "event_count": self.count,
                "notes_dropped": self.notes_dropped}

    def summary(self) -> dict[str, Any]:
        """``{"run_id", "status", "name", "started", "ended", "jobs", "items", "total", "total_final",
        "through", "event_count"}``: how the run went so far.

        ``started``/``ended`` are epoch seconds (``ended`` is ``None`` while running); ``jobs``
        counts the jobs that ended, by how (``finished``, ``cached``, ``failed``, ``skipped``,
        ``cancelled``: cancelled jobs apart from finished ones); ``items`` is the number of items
        the sources gave so far (the stream's length once the stream has ended); ``total`` the
        number of items the stream has in all, as soon as it is known (from the sources' ``items``
        event when they know their count, e.g. a parameter sweep; else when the stream has ended),
        ``None`` until then; ``total_final`` whether the stream has ended (``total`` is its length; an
        item whose source failed counts); ``through`` the items every per-item node is done with
        (:mod:`mocapflow.server.tally`); ``event_count`` how many events the run has sent.
        """
        with self._lock:
            return {"run_id": self.id, "status": self.status, "name": self.graph.name, "started": self.started,
                    "ended": self.ended, "jobs": dict(self.jobs), "items": self.items, "total": self.total,
                    "total_final": self.total_final, "through": self.tally.through, "event_count": self.count}

    def to_dict(self, events: bool = True) -> dict[str, Any]:
        """The summary with the run's ``plan``, its aggregated ``state`` (:meth:`changes`), its ``notes``
        and, with ``events``, the events kept.

        Parameters
        ----------
        events : bool
            Include the kept events.

        Returns
        -------
        dict
            JSON-able.
        """
        with self._lock:
            state, notes, kept = self._state(), list(self.notes), list(self.events) if events else None
        return {**self.summary(), "plan": self.plan, "state": state, "notes": notes,
                **({"events": kept} if events else {})}

    def result(self) -> RunResult:
        """The run's result; 409 while it is still running."""
        result = self.run.wait(1.0) if self.finished and self.run is not None else None
        if result is None:
            raise ApiError(409, f"run {self.id} is still running")
        return result

    def streams(self) -> dict[str, bool]:
        """For each result ``"node.pin"``, whether it holds one value per item (a list) or one value;
        409 while the run is still running."""
        result = self.result()
        return {name: result.per_item[name] for name in result.outputs}

    def value(self, output: str) -> tuple[Any, bool]:
        """The value of output ``"node.pin"`` (a list for per-item outputs) and whether it is per item.

        Results come from the run; another output of the run's graph from a run
        culled to its node (results from the cache), done once; 404 for no such output.

        Parameters
        ----------
        output : str
            ``"node.pin"``, node path and output pin.

        Returns
        -------
        value : object
        per_item : bool

        Raises
        ------
        ApiError
            404 for no such output.
        """
        result = self.result()
        output = self.graph.source_of(output)
        if output in result.outputs:
            return result.outputs[output], result.per_item[output]
        if output not in result.per_item:
            raise ApiError(404, f"run {self.id} has no output {output!r}")
        with self._extra_lock:
            if output not in self._extra:
                sub = start(self.graph, "threads", targets=[output.rpartition(".")[0]], keep_events=False)
                outcome = sub.wait(PREVIEW_TIMEOUT)
                if outcome is None:
                    sub.cancel()
                    raise ApiError(409, f"computing {output!r} took more than {PREVIEW_TIMEOUT:g} s")
                self._extra[output] = outcome.outputs[output], outcome.per_item[output]
            return self._extra[output]

    def listen(self, flag: asyncio.Event) -> None:
        """Set ``flag`` (on the calling event loop) when the next events arrive.

        Parameters
        ----------
        flag : asyncio.Event
            Set from the engine's threads through the calling loop.
        """
        with self._lock:
            self._listeners.add((asyncio.get_running_loop(), flag))

    def unlisten(self, flag: asyncio.Event) -> None:
        """Stop setting ``flag`` on new events.

        Parameters
        ----------
        flag : asyncio.Event
            A flag given to :meth:`listen`.
        """
        with self._lock:
            self._listeners = {(loop, f) for loop, f in self._listeners if f is not flag}


class RunRegistry:
    """Starts runs and finds them by id; bounded in concurrency and in memory. Runs on ``dask`` share
    ``cluster`` (default: a ``LocalCluster`` of one worker process per CPU), started by the first of them
    and kept until :meth:`close`, so its start-up is paid once per server, not per run."""

    def __init__(self, max_active: int = 4, keep: int = 8, grace: float = 30.0, cap: int = 2000,
                 cluster: KeptCluster | None = None) -> None:
        self.cluster = cluster or KeptCluster()
        self.max_active = max_active
        self.keep = keep
        self.grace = grace
        self.cap = cap
        self._runs: OrderedDict[str, RunRecord] = OrderedDict()
        self._lock = threading.Lock()

    def start(self, graph: Graph, executor: str = "threads", targets: list[str] | None = None) -> RunRecord:
        """Start ``graph`` (already validated), only what the node paths ``targets`` need if given;
        429 when ``max_active`` runs are executing.

        Parameters
        ----------
        graph : Graph
            The graph to run.
        executor : {"inline", "threads", "processes", "dask"}
            Where its jobs run (``"dask"``: on the registry's kept cluster).
        targets : list of str, optional
            Node paths; ``None``: every node.

        Returns
        -------
        RunRecord

        Raises
        ------
        ApiError
            400 for an unknown executor, 429 when ``max_active`` runs are executing.
        """
        if executor not in EXECUTORS:
            raise ApiError(400, f"executor must be one of {list(EXECUTORS)}, got {executor!r}")
        with self._lock:
            active = sum(not r.finished for r in self._runs.values())
            if active >= self.max_active:
                raise ApiError(429, f"{active} runs are executing (at most {self.max_active}); "
                                    "wait for one to finish or cancel one")
            record = RunRecord(graph)
            record.set_plan(plan_of(graph, list(targets) if targets else None))
            record.run = start(graph, DaskExecutor(self.cluster) if executor == "dask" else executor,
                               on_event=record.on_event, keep_events=False,
                               **({"targets": list(targets)} if targets else {}))
            self._runs[record.id] = record
            self._forget_old()
        return record

    def _forget_old(self) -> None:
        """Forget finished runs beyond the last ``keep``, unless they ended less than ``grace``
        seconds ago (so a client can still fetch what it just ran), and never keep more than ``cap``."""
        done = [rid for rid, r in self._runs.items() if r.finished]
        now = time.monotonic()
        for i, rid in enumerate(done[:max(0, len(done) - self.keep)]):
            if now - self._runs[rid].finished_at > self.grace or len(done) - i > self.cap:
                del self._runs[rid]

    def get(self, run_id: str) -> RunRecord:
        """The record of ``run_id``; 404 if unknown or forgotten.

        Parameters
        ----------
        run_id : str
            The run's id.

        Returns
        -------
        RunRecord

        Raises
        ------
        ApiError
            404 if unknown or forgotten.
        """
        with self._lock:
            record = self._runs.get(run_id)
        if record is None:
            raise ApiError(404, f"no run {run_id!r} (unknown, or older than the last {self.keep} runs)")
        return record

    def recent(self) -> list[dict[str, Any]]:
        """The summaries of the runs kept, newest first."""
        with self._lock:
            records = list(self._runs.values())
        return [r.summary() for r in reversed(records)]

    def cancel_all(self) -> None:
        """Cancel every run that has not finished (the server is stopping)."""
        with self._lock:
            records = list(self._runs.values())
        for r in records:
            if r.run is not None and not r.finished:
                r.run.cancel()

    def close(self) -> None:
        """Cancel every run and end the Dask cluster the runs shared, if one was started (the server stops)."""
        self.cancel_all()
        self.cluster.close()


"""The scheduler: runs a :class:`~mocapflow.flow.plan.Plan` on an executor, item by item.

Semantics
---------
* Sources emit streams of items, pulled lazily in the scheduler's thread.
  Streams of several sources are zipped by item index; the shortest ends the run.
  A source whose iterator raises for one item (a file of a dataset that cannot be read) fails that
  item on the source node, and the stream goes on if the iterator moved past it (its length hint went
  down, as the *Dataset folder*'s does), else it ends there. Each item has a ``source``: the trial it
  came from (a recording's path or URL, or a path the source gave; for a failed one, the path its error
  names), in its jobs' context, its failures and the rows of a results table.
* Warnings raised by a job's function, a source's read or a sink's call become ``log`` events of that
  node and item (:func:`~mocapflow.flow.context.warnings_as_events`).
* A node fires once per set of inputs: once per item if any input is per item,
  else once for the run; single-valued inputs broadcast to every item.
* At most ``window`` items are in work (admitted, with a job other than a sink's
  collect not ended), the bounded queue between the sources and the rest of the
  graph; within that window each job starts as soon as its own inputs are ready,
  so the stages of a pipeline work on different items at the same time. An item
  that waits only for its turn at a sink (sinks collect in item order) leaves
  the window, so one long item does not hold back the others; at most
  ``HELD * window`` items are admitted in all.
* A sink's ``collect`` is called in the scheduler's thread, in item order; its
  ``result`` when the stream has ended.
* Values stay where they were computed: on an executor whose outcomes hold
  :class:`~mocapflow.flow.executors.Remote` values (Dask) they are passed on as
  they are, and brought here (``executor.fetch``) only for a sink's inputs and the
  run's results, which are not cached. An *eager* executor (Dask) is given a job
  as soon as the jobs it takes its inputs from are given (unless it has a time
  limit or is a sink): an item's chain waits on the cluster, not here.
* On an executor that :attr:`~mocapflow.flow.executors.Executor.fuses` (processes, Dask), each item's
  chains of per-item functions run as one call each (:mod:`mocapflow.flow.fusion`), which gives back
  only the values used outside the chain; each of its nodes still has its own events, type checks and
  failures. Not in a run with a cache on a non-eager executor (the cache needs every value here), nor
  in one with fewer items than workers (the chain's branches would no longer run side by side).
* ``keep_items=False`` keeps no per-item results (only sinks' results and
  once-only values): the driver's memory does not grow with the item count.
* A failing job marks its node and item (``failed`` event, a :class:`Failure`
  in the results); the jobs that need it are ``skipped``; other items and
  branches go on, unless ``stop_on_error``.
* Cancellation (the run's :class:`CancelToken`) stops admitting items and
  starting jobs at once; running jobs see ``ctx.cancelled``. After ``grace``
  seconds the scheduler stops waiting for them: they and every job not ended are ``cancelled``.
  What a job returns is kept unless it saw the run cancelled (``ctx.cancelled`` was true:
  ``Outcome.noticed``), or, in a fused call, a member it takes values from did: a value that reaches
  a sink is collected, also after the cancel.
* Whatever ends the run, every sink gives its result from the items it collected (a results table
  writes its file): after a failure, a cancel or ``stop_on_error`` too. ``RunResult.collected`` says how
  many items each one's result covers, ``RunResult.item_counts`` how each item ended (they add up to
  ``RunResult.items``, the items the sources emitted).

Faults (what each executor does is in :mod:`mocapflow.flow.executors`):

* a node that raises: its job is ``failed`` with the exception and traceback;
* a node that hangs: a node's ``timeout_s`` (graph data, see
  :mod:`mocapflow.flow.graph`) travels with each of its jobs
  (``JobCall.timeout``); a job past it is ``failed`` with ``"timed out after N s"``,
  which the executor enforces (the scheduler calls ``executor.poll()`` after each
  outcome and at least every 50 ms while the run has timed jobs, or always if
  ``executor.needs_poll``) and a late result is dropped;
* a node that returns the wrong type: every value leaving through an output pin
  with a declared type other than ``Any`` is checked
  (:func:`~mocapflow.flow.types.value_fits`, cached per value class and pin);
  a mismatch fails the job: ``"TypeError: returned X, expected Y for pin P"``;
  a sink's ``result`` is checked the same way, a source's items are not;
* a worker process that dies: the executor runs the job again up to
  ``retries`` times (run option; default 1 on processes and Dask), then it is
  ``failed`` with ``"worker process died (signal 9)"``.

In every case the job's item has its downstream ``skipped`` and every other item
and branch goes on; results are only ever whole values, never partial ones.

Scheduler state (only the scheduler's thread touches it; a :class:`Job` is one firing of a
step, for one item or once for the run, and holds its own state: inputs, count of inputs
not yet resolved, and how it ended with what it left)::

    sources         -> (step, iterator of its items) per source, pulled in step order
    sinks[s]        -> the object of sink s that collects its items and gives its result
    by_path[path]   -> the step of that node path
    once[step]      -> Job of the step for the run (a once-only node, or a sink's result),
                       None for a per-item function or a source
    open[i]         -> _Item: the jobs of item i by step (None until counted in), how many
                       of its per-item jobs have not ended (``left``; ``busy``: those that are not a
                       sink's collect), its ``source`` and how it is ending so far (``state``); gone with
                       its values once none is left, counted in item_counts
    item_counts     -> items ended, by how: done, failed, skipped, cancelled
    collected[s]    -> items sink s (its path) collected
    in_work         -> items in open whose ``busy`` is not 0 (what the window bounds)
    running[id]     -> Job submitted to the executor as job ``id`` (on an eager one, maybe before its
                       inputs are done: ``Job.promised`` holds its values to come), or the _FusedJob of
                       a group's members for an item (they are held, never fired on their own)
    fused           -> per group that fuses in this run: its _FusedPlan (decided once sources are open)
    checks[step]    -> (position, pin, type, {value class: fits}) per type-checked output
    sink_buffer[s]  -> per-item jobs of sink s with their inputs, waiting for their turn to be
                       collected (None: a skipped item)
    sink_next[s]    -> the next item that sink s collects
    results[name]   -> the value of a result ``"node.pin"``; {item: value} for a per-item one
    done            -> the outcomes the executor delivered, not yet handled (any thread puts)
    items, next_id  -> items admitted so far; the id of the next job submitted
    hints[k]        -> the length hint of source k's iterator before its last item (-1: it cannot say)
    pending_once    -> once-only jobs not yet ended
    exhausted       -> the sources have no more items (or one failed to open, or raised and cannot go on)
    stopping        -> no item is admitted and no job started any more (cancelled, stop_on_error)
    ended           -> the end of the stream was passed to the sinks
"""

from __future__ import annotations

import logging
import operator
import os
import queue
import time
import traceback
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from mocapflow.errors import ParameterError
from mocapflow.flow.cache import MISS, item_key, job_key
from mocapflow.flow.context import CancelToken, JobContext, warnings_as_events
from mocapflow.flow.events import EventStream
from mocapflow.flow.executors import Executor, JobCall, Outcome, OutcomeKind, Remote, value_class
from mocapflow.flow.fusion import Fused, Group, groups
from mocapflow.flow.parts import DriverParts, Part, Parts, check_empty
from mocapflow.flow.plan import Plan, Step
from mocapflow.flow.types import output_mismatch, value_fits

__all__ = ["End", "Job", "Failure", "RunResult", "Scheduler", "HELD", "ITEM_ENDS", "item_source"]

HELD = 8
"""Items admitted at most, as a multiple of the window: those past the window wait only for their turn
at a sink, holding what the sink will collect."""

ITEM_ENDS = ("done", "skipped", "cancelled", "failed")
"""How an item ends, from the least to the most telling: its state is that of the job that ended worst."""

log = logging.getLogger("mocapflow.flow.execute")


def item_source(value: Any) -> str | None:
    """The trial an item came from: a recording's ``metadata`` path, URL or name, or a path itself.

    Parameters
    ----------
    value : object
        An item's first value (a :class:`~mocapflow.Recording`, a file reference, a path, ...).

    Returns
    -------
    str or None
        The path, URL or name; ``None`` when ``value`` names no trial.
    """
    meta = getattr(value, "metadata", None)
    if isinstance(meta, dict):
        for key in ("path", "url", "name"):
            if meta.get(key):
                return str(meta[key])
    if isinstance(value, (str, os.PathLike)):
        return os.fspath(value)
    return None


def _error_source(exc: BaseException) -> str | None:
    """The file an error names (a :class:`~mocapflow.errors.FormatError`'s path, an ``OSError``'s)."""
    path = getattr(exc, "path", None) or getattr(exc, "filename", None)
    return None if path is None else os.fspath(path)


class End(Enum):
    """How a job ended; the value is the kind of the event that says so."""

    FINISHED = "finished"
    CACHED = "cached"
    FAILED = "failed"
    SKIPPED = "skipped"
    """An input was not produced: an upstream job of the same item failed or was skipped."""
    CANCELLED = "cancelled"
    """The run was cancelled before the job ran, or while it ran, or upstream of it."""


_RANK = {End.FINISHED: 0, End.CACHED: 0, End.SKIPPED: 1, End.CANCELLED: 2, End.FAILED: 3}
"""The position in :data:`ITEM_ENDS` of the state an item is in once a job of it ended so."""


@dataclass(frozen=True)
class Failure:
    """Stands for a value that was not produced: ``node`` failed (or ``cause`` did upstream) on ``item``."""

    node: str
    item: int | None
    error: str
    traceback: str = ""
    cause: str | None = None
    source: str | None = None
    """The trial ``item`` came from (a file's path or name), if known."""

    def __str__(self) -> str:
        where = f"node {self.node!r}" + ("" if self.item is None else f" item {self.item}") + \
            ("" if self.source is None else f" ({self.source})")
        return f"{where}: {self.error}"


@dataclass
class RunResult:
    """What a run produced.

    ``outputs`` maps ``"node.pin"`` (node path) of every unconnected output and
    sink result to a list with one value per item (per-item outputs) or a single
    value; a :class:`Failure` stands in for a value that was not produced.
    ``per_item`` maps every output pin of the nodes the run planned, consumed or
    not, to whether it holds one value per item (a list in ``outputs``).
    ``items`` is the number of items the sources emitted (failed ones included), ``item_counts``
    how they ended (``done``, ``failed``: one of its jobs failed, else ``cancelled``, else ``skipped``:
    a once-only input failed; they add up to ``items``), and ``collected`` how many items the result of
    each sink that collects per item covers (also after a failure or a cancel).
    """

    run_id: str
    status: str
    outputs: dict[str, Any]
    events: EventStream
    failures: list[Failure] = field(default_factory=list)
    items: int = 0
    per_item: dict[str, bool] = field(default_factory=dict)
    item_counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(ITEM_ENDS, 0))
    collected: dict[str, int] = field(default_factory=dict)

    def _repr_html_(self) -> str:
        """Per-node states, outputs and failures, for a notebook (:mod:`mocapflow.display`)."""
        from mocapflow.display import html

        return html(self)

    def __getitem__(self, name: str) -> Any:
        return self.outputs[name]

    @property
    def ok(self) -> bool:
        """Whether the run finished (not failed, not cancelled)."""
        return self.status == "finished"

    def ran(self) -> set[str]:
        """Nodes that ran at least once (not from the cache); sources and sinks always run."""
        return self.events.nodes("finished") | self.events.nodes("failed")

    def cached(self) -> set[str]:
        """Nodes with at least one result from the cache."""
        return self.events.nodes("cached")


@dataclass(slots=True, eq=False)
class Job:
    """One firing of ``step``: for ``item``, or once for the run (``item is None``).

    Parameters
    ----------
    step : Step
        What fires.
    item : int or None
        The item index in the stream; ``None`` for a once-only job.
    inputs : tuple of (pin, Job, position)
        Where each input pin's value comes from: that output position of that job.
    waiting : int
        Inputs not yet resolved (+1 on a sink's result: the end of the stream); it fires at 0.
    end : End or None
        How it ended; ``None`` while it waits or runs.
    values : tuple
        Once it has ended with values: one per output pin (kept while its item is in flight).
    key : str or None
        Its cache key (``None`` when the run has no cache).
    failure : Failure or None
        Once it has failed, been skipped or cancelled: what stands for its values.
    job_id : int or None
        Its id on the executor, once submitted.
    promised : tuple
        While it runs on an :attr:`~mocapflow.flow.executors.Executor.eager` executor: its values
        to come, as :class:`~mocapflow.flow.executors.Remote` ones, which the jobs after it may take.
    """

    step: Step
    item: int | None
    inputs: tuple = ()
    waiting: int = 0
    end: End | None = None
    values: tuple = ()
    key: str | None = None
    failure: Failure | None = None
    job_id: int | None = None
    promised: tuple = ()


@dataclass(frozen=True, slots=True)
class _FusedPlan:
    """How a :class:`~mocapflow.flow.fusion.Group` runs: the :class:`Fused` call (the same for every item),
    the ``inputs`` it takes, ``(name in the call's kwargs, source step, position)``, per member the
    ``slots`` of its outputs among the call's values (``-1``: used only inside the group), and whether
    those values are all needed ``here`` (by sinks, as results: ``JobCall.here``)."""

    group: Group
    fused: Fused
    inputs: tuple[tuple[str, int, int], ...]
    slots: tuple[tuple[int, ...], ...]
    here: bool
    parts: Parts | None = None


@dataclass(slots=True, eq=False)
class _FusedJob:
    """A group's members for one item, submitted as one call."""

    plan: _FusedPlan
    item: int
    jobs: list


@dataclass(slots=True, eq=False)
class _Item:
    """An item in flight: its ``jobs`` by step index, how many per-item ones are ``left`` to end and how many
    of those are ``busy`` ones (not a sink's collect), its ``source``, its ``state`` so far (a position
    in :data:`ITEM_ENDS`) and how written sinks took it on a worker (:mod:`mocapflow.flow.parts`)."""

    jobs: list
    left: int
    busy: int
    source: str | None = None
    state: int = 0
    written: dict | None = None
    """``{sink: (error, traceback)}`` of the written sinks that collected it where its job ran."""


@dataclass(frozen=True, slots=True)
class _Raised:
    """What a source's iterator raised instead of giving an item."""

    error: Exception


def _described(exc: BaseException) -> tuple[str, str]:
    """The error and traceback of a :class:`Failure` for ``exc``."""
    return f"{type(exc).__name__}: {exc}", "".join(traceback.format_exception(exc))


class Scheduler:
    """Runs one plan once. Create, then call :meth:`run` (in any one thread)."""

    def __init__(self, plan: Plan, executor: Executor, stream: EventStream, token: CancelToken,
                 cache: Any, *, window: int | None = None, stop_on_error: bool = False,
                 grace: float = 0.5, retries: int | None = None, keep_items: bool = True,
                 output: str | None = None) -> None:
        self.steps, self.executor, self.recipe = plan.steps, executor, plan.recipe
        if retries is not None:
            executor.retries = retries
        self.timed = any(s.timeout is not None for s in plan.steps) or executor.needs_poll
        self.keyed = bool(cache.enabled)  # keys are only for the cache: not computed without one
        self.checks = [tuple((pos, pin, tp, {}) for pos, pin, tp in s.checks) for s in plan.steps]
        self.stream, self.emit, self.token, self.cache = stream, stream.emit, token, cache
        self.window = window  # None: the executor's (Executor.window), asked at each admission
        self.stop_on_error, self.grace, self.keep_items = stop_on_error, grace, keep_items
        self.sources: list[tuple[Step, Any]] = []
        self.sinks: dict[int, Any] = {}
        self.once: list[Job | None] = [None] * len(self.steps)
        self.open: dict[int, _Item] = {}
        self.running: dict[int, Job] = {}
        self.sink_buffer: dict[int, dict] = {}
        self.sink_next: dict[int, int] = {}
        self.results: dict[str, Any] = {}
        self.failures: list[Failure] = []
        self.item_counts = dict.fromkeys(ITEM_ENDS, 0)
        self.collected: dict[str, int] = {}
        self.hints: list[int] = []
        self.done: "queue.SimpleQueue[Outcome]" = queue.SimpleQueue()
        self.per_item = [s for s in self.steps if s.per_item]
        self.busy_steps = sum(s.kind != "sink" for s in self.per_item)
        self.in_work = 0
        self.fused: list[_FusedPlan] = []
        self.held = [False] * len(self.steps)  # members of a group that fuses: fired by their group
        # the steps that may be submitted while their inputs still run (on an eager executor)
        self.eager = [executor.eager and s.kind == "function" and s.timeout is None for s in plan.steps]
        self.settings = [s.call_settings() for s in self.steps]
        # per-item functions whose values only sinks take: an executor that keeps values on its workers brings
        # them back with the outcome (``JobCall.here``), and may send several such jobs as one task
        self.here = [s.kind == "function" and s.per_item and bool(s.consumers)
                     and all(self.steps[c].kind == "sink" for c in s.consumers) for s in self.steps]
        self.feeds = [tuple((pin, src, pos, self.steps[src].stream_out) for pin, src, pos in s.inputs)
                      for s in self.steps]
        self.named = [tuple((pos, f"{s.path}.{s.spec.outputs[pos].name}") for pos in s.results) for s in self.steps]
        self.output = None if output is None else os.fspath(output)
        self.written = self._written_sinks()  # sinks whose rows go to output's parts
        self.by_path = {s.path: s.index for s in self.steps}
        self.parts = [self._parts_of((s.index,), {(s.index, pos): pos for pos in range(len(s.spec.outputs))})
                      if self.here[s.index] else None for s in self.steps]
        self.items = 0
        self.pending_once = 0
        self.stopping = False
        self.exhausted = False
        self.ended = False
        self.next_id = 0

    # ---- written sinks (mocapflow.flow.parts) ------------------------------------------------
    def _written_sinks(self) -> set[int]:
        """The sinks whose rows go to the run's ``output`` (per-item ones with ``part()`` and a context, fed by
        per-item functions); :class:`ParameterError` if the run has an output and no such sink."""
        if self.output is None:
            return set()
        written = {s.index for s in self.steps if s.kind == "sink" and s.per_item and hasattr(s.spec.impl, "part")
                   and s.spec.context_param is not None
                   and all(self.steps[src].kind == "function" and self.steps[src].per_item for _, src, _ in s.inputs)}
        if not written:
            raise ParameterError(f"output {self.output!r}: the graph has no results sink fed per item by a function "
                                 f"node (a Results table) whose rows could go there")
        check_empty(self.output, [self.steps[i].path for i in sorted(written)])
        return written

    def _parts_of(self, members: tuple, slots: dict) -> Parts | None:
        """The written sinks that take all their inputs from the steps ``members`` (one job of each item), with
        ``slots`` giving each ``(step, output position)``'s position among that job's values."""
        sinks = [self.steps[c] for c in sorted(self.written) if all(src in members for _, src, _ in self.steps[c].inputs)]
        if not sinks:
            return None
        taken = {c.index for c in sinks}
        used_elsewhere = {slots[(src, pos)] for m in members for c in self.steps[m].consumers if c not in taken
                          and c not in members for _, src, pos in self.steps[c].inputs if (src, pos) in slots}
        if self.keep_items:
            used_elsewhere |= {slots[(m, pos)] for m in members for pos, _ in self.named[m] if (m, pos) in slots}
        feeds = {slots[(src, pos)] for c in sinks for _, src, pos in c.inputs}
        return Parts(tuple(Part(c.path, c.spec.impl, self.settings[c.index], c.spec.context_param,
                                tuple((pin, slots[(src, pos)]) for pin, src, pos in c.inputs)) for c in sinks),
                     self.output, tuple(sorted(feeds - used_elsewhere)))

    def _note_written(self, item: int | None, outcome: Outcome) -> None:
        """Keep, on ``item``, how its written sinks took ``outcome``'s values on the worker, and tell each sink
        the part they went to."""
        if outcome.written and item is not None:
            self.open[item].written = {sink: (error, tb) for sink, error, tb, _ in outcome.written}
            for sink, _, _, part in outcome.written:
                if part:
                    self.sinks[self.by_path[sink]].accept(part)

    # ---- the loop ----------------------------------------------------------------------------
    def run(self) -> RunResult:
        """Run to the end; the result's status is ``finished``, ``failed`` or ``cancelled``."""
        self.executor.start(self.done.put, self.emit, self.token, recipe=self.recipe)
        log.debug("run %s: %d steps on %s, window %d", self.stream.run_id, len(self.steps), self.executor.name,
                  self.window or self.executor.window)
        cancelled_at = None
        try:
            total = self._open_sources_and_sinks()
            if self.executor.fuses and (self.executor.eager or not self.keyed) and \
                    (total is None or total >= self.executor.workers):
                self.fused = [self._fused_plan(g) for g in groups(self.steps)]
            self._init_once_jobs()
            while True:
                if self.token.cancelled and cancelled_at is None:
                    self.stopping, cancelled_at = True, time.monotonic()
                    self.executor.cancel()
                self._admit()
                if self._all_done():
                    break
                if self.timed:
                    self.executor.poll()
                try:
                    if self.executor.drives:  # it works on this thread, while the scheduler would wait
                        self.executor.wait(0.05)
                        outcome = self.done.get_nowait()
                    else:
                        outcome = self.done.get(timeout=0.05)
                except queue.Empty:
                    if cancelled_at is not None and time.monotonic() - cancelled_at > self.grace:
                        self._abandon_running()
                        self._all_done()  # the sinks give what they collected
                        break
                    continue
                self._handle_all(outcome)
            outputs = self._outputs()  # before the executor goes: some may still be on its workers
        finally:
            self.executor.shutdown(cancel=self.token.cancelled)
        log.debug("run %s: %d items, %d failures%s", self.stream.run_id, self.items, len(self.failures),
                  ", cancelled" if self.token.cancelled else "")
        status = "cancelled" if self.token.cancelled else "failed" if self.failures else "finished"
        return RunResult(self.stream.run_id, status, outputs, self.stream, list(self.failures), self.items,
                         {f"{s.path}.{pin.name}": s.stream_out for s in self.steps for pin in s.spec.outputs},
                         dict(self.item_counts), dict(self.collected))

    def _outputs(self) -> dict[str, Any]:
        """The run's results by ``"node.pin"``, per-item ones as lists in item order, brought here
        from the cluster (in one gather) if they are still there."""
        outputs = {}
        for step in self.steps:
            for _, name in self.named[step.index]:
                value = self.results.get(name, {} if step.stream_out else None)
                outputs[name] = [value[i] for i in sorted(value)] if step.stream_out else value
        remote = [(name, i) for name, v in outputs.items() for i, x in
                  (enumerate(v) if isinstance(v, list) else [(None, v)]) if type(x) is Remote]
        if remote:
            values = tuple(outputs[n] if i is None else outputs[n][i] for n, i in remote)
            try:
                got = self.executor.fetch(values)
            except Exception as exc:  # noqa: BLE001 - lost on the cluster (cancelled, its worker gone)
                error, tb = _described(exc)
                got = tuple(Failure(n.rpartition(".")[0], i, error, tb) for n, i in remote)
            for (name, i), value in zip(remote, got):
                if i is None:
                    outputs[name] = value
                else:
                    outputs[name][i] = value
        return outputs

    def _all_done(self) -> bool:
        if (self.exhausted or self.stopping) and not self.open and not self.running:
            if not self.ended:  # the stream has ended: sinks may give their results
                self.ended = True
                for s in self.steps:
                    job = self.once[s.index]
                    if s.kind == "sink" and job.end is None:  # not skipped already
                        self._decrement(job)
            return not self.running and self.pending_once == 0
        return False

    def _abandon_running(self) -> None:
        """Past the grace after a cancel: the running jobs are abandoned and, with every other job not ended,
        ``cancelled``, so that each item ends and the sinks may give their results."""
        running = list(self.running.values())
        self.running.clear()
        jobs = [one for job in running for one in (job.jobs if type(job) is _FusedJob else (job,))]
        jobs += [job for entry in list(self.open.values()) for job in entry.jobs if job is not None]
        jobs += [job for job in self.once if job is not None and job.step.kind != "sink"]
        for job in jobs:
            if job.end is None:
                self._resolve(job, End.CANCELLED, failure=Failure(job.step.path, job.item, "cancelled"))

    # ---- sources, sinks, admission -----------------------------------------------------------
    def _open_sources_and_sinks(self) -> int | None:
        """Open the sources and make the sinks; the number of items, if the sources know it."""
        totals: list[int] = []
        for s in self.steps:
            try:
                if s.kind == "source":
                    items = iter(self._call_impl(s, {}, None, s.spec.impl))
                    totals.append(operator.length_hint(items, -1))
                    self.sources.append((s, items))
                elif s.kind == "sink" and s.index in self.written:
                    self.sinks[s.index] = DriverParts(s.spec.impl, self.settings[s.index], self.output, s.path)
                    self.sink_buffer[s.index], self.sink_next[s.index] = {}, 0
                    self.collected[s.path] = 0
                elif s.kind == "sink":
                    self.sinks[s.index] = s.spec.impl(**self.settings[s.index])
                    self.sink_buffer[s.index], self.sink_next[s.index] = {}, 0
                    if s.per_item:
                        self.collected[s.path] = 0
            except Exception as exc:  # noqa: BLE001 - nothing can run without it
                self._record(s, None, *_described(exc))
                self.exhausted = self.stopping = True
        if not self.sources:
            self.exhausted = True
            return 0
        self.hints = totals
        total = min(totals) if min(totals) >= 0 else None
        if total is not None or max(totals) < 0:  # the shortest source is known, or none is
            self.emit("items", None, None, {"total": total, "final": False})
        return total

    def _call_impl(self, step: Step, kwargs: dict, item: int | None, fn: Any) -> Any:
        """Call a source's or a sink's ``fn`` here, its warnings as ``log`` events of ``step`` and ``item``."""
        if step.spec.context_param is not None:
            source = None if item is None else self.open[item].source
            kwargs = dict(kwargs, **{step.spec.context_param: JobContext(step.path, item, self.emit, self.token,
                                                                         source)})
        with warnings_as_events(self.emit, step.path, item):
            if step.kind == "source" and isinstance(fn, type):
                return fn(**self.settings[step.index]).items()
            return fn(**kwargs, **(self.settings[step.index] if step.kind != "sink" else {}))

    def _next_values(self, item: int) -> list | None:
        """The sources' next values for ``item`` (a :class:`_Raised` for a source that raised on it), or ``None``
        once the stream has ended. A source that raised ends the stream after this item unless its
        iterator moved past it (its length hint went down)."""
        values, ends = [], False
        for k, (s, it) in enumerate(self.sources):
            before = self.hints[k]
            try:
                with warnings_as_events(self.emit, s.path, item):  # a header read's warnings
                    values.append(next(it))
            except StopIteration:
                return None
            except Exception as exc:  # noqa: BLE001 - this item fails on its source
                values.append(_Raised(exc))
                self.hints[k] = operator.length_hint(it, -1)
                ends = ends or not 0 <= self.hints[k] < before
                continue
            if before >= 0:
                self.hints[k] = before - 1
        self.exhausted = ends
        return values

    def _admit(self) -> None:
        window = self.window or self.executor.window
        while (not self.exhausted and not self.stopping and self.in_work < window
               and len(self.open) < HELD * window):
            item = self.items
            values = self._next_values(item)
            if values is None:
                self.exhausted = True
            else:
                self._open_item(item, values)
            if self.exhausted:
                self.emit("items", None, None, {"total": self.items, "final": True})
                return

    def _open_item(self, item: int, values: list) -> None:
        """Count ``item`` in with the sources' ``values`` for it (a :class:`_Raised`: that source failed on it),
        and fire its jobs that are ready."""
        self.items += 1
        jobs: list[Job | None] = [None] * len(self.steps)
        source = next((name for name in (_error_source(v.error) if type(v) is _Raised else item_source(v)
                                         for v in values) if name is not None), None)
        self.open[item] = _Item(jobs, len(self.per_item), self.busy_steps, source)
        self.in_work += self.busy_steps > 0
        for (s, _), value in zip(self.sources, values):
            if type(value) is _Raised:
                job = jobs[s.index] = Job(s, item)
                self._fail(job, *_described(value.error))
                continue
            job = jobs[s.index] = Job(s, item, key=item_key(s.key, item, value) if self.keyed else None)
            self._resolve(job, End.FINISHED, (value,))
        ready = [job for job in [self._init_job(s, item, jobs) for s in self.per_item]
                 if job.end is None and job.waiting == 0]
        for job in ready:
            self._fire(job)
        for plan in self.fused:
            self._fire_fused(plan, item, jobs)
        if not self.per_item:
            self._item_done(item)

    def _init_job(self, step: Step, item: int | None, jobs: list) -> Job:
        """The job of ``step`` for ``item`` (in ``jobs``, that item's) or once (``item is None``), counted in:
        its inputs found, those not yet resolved counted, skipped at once if one of them broke."""
        finalize = step.kind == "sink" and item is None
        once = self.once
        inputs = tuple([(pin, jobs[src] if streamed else once[src], pos) for pin, src, pos, streamed
                        in (() if finalize and step.per_item else self.feeds[step.index])])
        job = jobs[step.index] = Job(step, item, inputs)
        for _, dep, _ in inputs:
            if dep.failure is not None:
                self._skip(job, dep)
                return job
        # one upstream job may feed several pins: it resolves once; a running one may do on an eager executor
        eager = self.eager[step.index]
        job.waiting = len({dep for _, dep, _ in inputs if dep.end is None and not (eager and dep.promised)}) \
            + finalize + self.held[step.index]
        return job

    def _init_once_jobs(self) -> None:
        once = [s for s in self.steps if s.kind == "sink" or (not s.per_item and s.kind != "source")]
        self.pending_once = len(once)
        for job in [job for job in [self._init_job(s, None, self.once) for s in once] if job.waiting == 0]:
            self._fire(job)

    # ---- firing and resolving ----------------------------------------------------------------
    def _fire(self, job: Job) -> None:
        step = job.step
        if self.stopping and step.kind != "sink":  # a sink still collects what reaches it, and gives its result
            self._resolve(job, End.CANCELLED, failure=Failure(step.path, job.item, "cancelled"))
            return
        if self.keyed:
            job.key = job_key(step.key, tuple([f"{dep.key}:{pos}" for _, dep, pos in job.inputs]))
        if step.kind == "sink" and job.item is not None and step.index in self.written:
            written = (self.open[job.item].written or {}).get(step.path)
            if written is not None:  # collected on the worker that ran the item's job
                self._written(job, *written)
                return
        if step.kind == "sink":  # its settings went to the sink object; its inputs are brought here
            try:
                values = self.executor.fetch(tuple([dep.values[pos] for _, dep, pos in job.inputs]))
            except Exception as exc:  # noqa: BLE001 - the cluster lost them
                self._fail(job, *_described(exc))
                return
            self._collect_in_order(job, {pin: value for (pin, _, _), value in zip(job.inputs, values)})
            return
        if self.keyed:
            hit = self.cache.get(job.key)
            if hit is not MISS:
                self._resolve(job, End.CACHED, hit)
                return
        kwargs = self.settings[step.index].copy()
        for pin, dep, pos in job.inputs:
            kwargs[pin] = dep.values[pos] if dep.end is not None else dep.promised[pos]
        job.job_id = job_id = self.next_id
        self.next_id += 1
        self.running[job_id] = job
        self.emit("queued", step.path, job.item)
        promised = self.executor.submit(JobCall(job_id, step.path, job.item, step.spec.impl, kwargs,
                                                len(step.spec.outputs), step.spec.context_param, step.timeout,
                                                step.checks if self.executor.eager else (), self.here[step.index],
                                                source=None if job.item is None else self.open[job.item].source,
                                                parts=self.parts[step.index]))
        if promised:  # the jobs that wait only for it may go to the executor now
            job.promised = promised
            for target in self._targets(job):
                if target is not None and target.end is None and self.eager[target.step.index]:
                    self._decrement(target)

    def _handle_all(self, outcome: Outcome) -> None:
        """Handle ``outcome`` and every outcome already delivered after it; one at a time while
        the run has timed jobs, so that the executor is polled after each."""
        get = self.done.get_nowait
        while True:
            self._handle(outcome)
            if self.timed:
                return
            try:
                outcome = get()
            except queue.Empty:
                return

    def _handle(self, outcome: Outcome) -> None:
        if outcome.kind is OutcomeKind.SKIPPED:  # it stays running until the failure of its input is handled
            return
        job = self.running.pop(outcome.job_id, None)
        if job is None:  # abandoned after cancellation
            return
        if type(job) is _FusedJob:
            self._handle_fused(job, outcome)
            return
        step = job.step
        for kind, data in outcome.events:
            self.emit(kind, step.path, job.item, data)
        if outcome.kind is OutcomeKind.CANCELLED or outcome.noticed:
            # what a job returns once it has seen the run cancelled is not a result
            self._resolve(job, End.CANCELLED, failure=Failure(step.path, job.item, "cancelled"))
            return
        if outcome.kind is OutcomeKind.FAILED:
            self._fail(job, outcome.error, outcome.traceback)
            return
        self._note_written(job.item, outcome)
        if self.checks[step.index] and not outcome.written:  # (else checked on the worker, some values gone)
            wrong = self._wrong_type(step, outcome.values)
            if wrong:
                self._fail(job, wrong)
                return
        if self.keyed and not any(type(v) is Remote for v in outcome.values):  # values on a cluster stay there
            self.cache.put(job.key, outcome.values)
        self._resolve(job, End.FINISHED, outcome.values)

    # ---- fused groups (mocapflow.flow.fusion) ------------------------------------------------
    def _fused_plan(self, group: Group) -> _FusedPlan:
        """How ``group`` runs in this run; its members are held from now on."""
        at = {index: k for k, index in enumerate(group.members)}
        calls, feeds, inputs, wanted, slots, here = [], [], {}, [], [], True
        for index in group.members:
            step = self.steps[index]
            self.held[index] = True
            calls.append(JobCall(0, step.path, None, step.spec.impl, self.settings[index], len(step.spec.outputs),
                                 step.spec.context_param, None, step.checks))
            where = []
            for pin, src, pos in step.inputs:
                if src in at:
                    where.append((pin, (at[src], pos)))
                else:
                    name = inputs.setdefault((src, pos), f"{src}:{pos}")
                    where.append((pin, name))
            feeds.append(tuple(where))
            used = {pos for c in step.consumers if c not in at for _, src, pos in self.steps[c].inputs
                    if src == index}
            here = here and all(self.steps[c].kind == "sink" for c in step.consumers if c not in at)
            if self.keep_items:
                used |= {pos for pos, _ in self.named[index]}
            slots.append(tuple(len(wanted) + sorted(used).index(pos) if pos in used else -1
                               for pos in range(len(step.spec.outputs))))
            wanted += [(at[index], pos) for pos in sorted(used)]
        at_slot = {(index, pos): slot for index, member in zip(group.members, slots)
                   for pos, slot in enumerate(member) if slot >= 0}
        return _FusedPlan(group, Fused(tuple(calls), tuple(feeds), tuple(wanted)),
                          tuple((name, src, pos) for (src, pos), name in inputs.items()), tuple(slots), here,
                          self._parts_of(group.members, at_slot) if here else None)

    def _fire_fused(self, plan: _FusedPlan, item: int, jobs: list) -> None:
        """Submit the members of ``plan`` for ``item`` (in ``jobs``, its jobs) as one call; those skipped
        already (a source failed on the item) stay so, and the call lacks that source's value."""
        members = [jobs[index] for index in plan.group.members]
        if all(job.end is not None for job in members):
            return
        if self.stopping:
            for job in members:
                if job.end is None:
                    self._resolve(job, End.CANCELLED, failure=Failure(job.step.path, item, "cancelled"))
            return
        if self.keyed:  # the jobs after them take their keys from these (nothing here is cached: an eager run)
            for job in members:
                job.key = job_key(job.step.key, tuple([f"{dep.key}:{pos}" for _, dep, pos in job.inputs]))
        job_id = self.next_id
        self.next_id += 1
        self.running[job_id] = _FusedJob(plan, item, members)
        for job in members:
            if job.end is None:
                self.emit("queued", job.step.path, item)
        kwargs = {name: jobs[src].values[pos] for name, src, pos in plan.inputs if jobs[src].failure is None}
        self.executor.submit(JobCall(job_id, members[0].step.path, item, plan.fused, kwargs, len(plan.fused.wanted),
                                     here=plan.here, source=self.open[item].source, parts=plan.parts))

    def _handle_fused(self, fused: _FusedJob, outcome: Outcome) -> None:
        """Each member of ``fused`` ended as its part of ``outcome`` says (in order, so one that failed has
        skipped those after it that need it before their turn)."""
        members, item = fused.jobs, fused.item
        if outcome.kind is OutcomeKind.CANCELLED:
            for job in members:
                if job.end is None:
                    self._resolve(job, End.CANCELLED, failure=Failure(job.step.path, item, "cancelled"))
            return
        if outcome.kind is OutcomeKind.FAILED:  # the whole call: its worker died, it could not be sent
            for kind, data in outcome.events:
                self.emit(kind, members[0].step.path, item, data)
            for job in members:
                if job.end is None:
                    self._fail(job, outcome.error, outcome.traceback)
            return
        self._note_written(item, outcome)
        # a member's values are not results if it, or a member it takes values from, saw the run cancelled
        noticed = [False] * len(members)
        for k, (job, end) in enumerate(zip(members, outcome.members)):
            if job.end is not None:  # skipped: a member before it failed
                continue
            path = job.step.path
            if k:
                self.emit("started", path, item)
            for kind, data in end.events:
                self.emit(kind, path, item, data)
            noticed[k] = end.noticed or any(type(where) is not str and noticed[where[0]]
                                            for _, where in fused.plan.fused.feeds[k])
            if end.kind is OutcomeKind.DONE and noticed[k]:
                self._resolve(job, End.CANCELLED, failure=Failure(path, item, "cancelled"))
            elif end.kind is OutcomeKind.DONE:
                self._resolve(job, End.FINISHED, tuple(None if at < 0 else outcome.values[at]
                                                       for at in fused.plan.slots[k]))
            elif end.kind is OutcomeKind.FAILED:
                self._fail(job, end.error, end.traceback)
            else:  # cancelled on the worker
                self._resolve(job, End.CANCELLED, failure=Failure(path, item, "cancelled"))

    def _record(self, step: Step, item: int | None, error: str, tb: str = "") -> Failure:
        """Count a failure of ``step`` on ``item`` in the run and say so (``failed``); the run stops
        with ``stop_on_error``."""
        entry = None if item is None else self.open.get(item)
        source = None if entry is None else entry.source
        failure = Failure(step.path, item, error, tb, source=source)
        self.failures.append(failure)
        self.emit("failed", step.path, item, {"error": error, "traceback": tb, "source": source})
        if self.stop_on_error:
            self.stopping = True
        return failure

    def _fail(self, job: Job, error: str, tb: str = "") -> None:
        """``job`` failed with ``error``: recorded, and the jobs that need it skipped."""
        self._resolve(job, End.FAILED, failure=self._record(job.step, job.item, error, tb))

    def _wrong_type(self, step: Step, values: tuple) -> str | None:
        """Why ``values`` do not fit ``step``'s declared output types, or ``None``."""
        for pos, pin, tp, memo in self.checks[step.index]:
            cls = value_class(values[pos])
            ok = memo.get(cls)
            if ok is None:
                ok = memo[cls] = value_fits(cls, tp)
            if not ok:
                return output_mismatch(cls, tp, pin)
        return None

    def _skip(self, job: Job, cause: Job) -> None:
        """``job`` cannot run: its input ``cause`` broke (cancelled, if ``cause`` was)."""
        if job.job_id is not None:  # submitted before its input broke (an eager executor): forget it
            self.running.pop(job.job_id, None)
        why = cause.failure
        self._resolve(job, End.CANCELLED if cause.end is End.CANCELLED else End.SKIPPED,
                      failure=Failure(job.step.path, job.item, why.error, why.traceback, why.cause or why.node,
                                      why.source))

    def _resolve(self, job: Job, end: End, values: tuple = (), *, failure: Failure | None = None) -> None:
        """``job`` ended as ``end``, with ``values`` or ``failure``: say so (unless it failed, already
        said), record its results and pass it on to the jobs that wait for it."""
        step, item = job.step, job.item
        job.end = end
        if failure is None:
            self.emit(end.value, step.path, item)
            job.values = values
            self._store_results(step, item, values)
        else:
            job.failure = failure
            if step.kind == "sink" and item is not None and item >= self.sink_next[step.index]:
                self.sink_buffer[step.index][item] = None
                self._drain_sink(step)
            if end is not End.FAILED:
                self.emit(end.value, step.path, item, {"cause": failure.cause} if failure.cause else None)
            self._store_results(step, item, [failure] * len(step.spec.outputs))
        for target in self._targets(job):
            if target is None or target.end is not None:  # not counted in yet, or skipped already
                continue
            if failure is not None:
                self._skip(target, job)
            elif not (job.promised and self.eager[target.step.index]):  # else counted when it was submitted
                self._decrement(target)
        if item is None:
            self.pending_once -= 1
            return
        entry = self.open[item]
        entry.state = max(entry.state, _RANK[end])
        if step.per_item:
            entry.left -= 1
            if step.kind != "sink":
                entry.busy -= 1
                self.in_work -= entry.busy == 0
            if entry.left == 0:
                self._item_done(item)

    def _targets(self, job: Job) -> list:
        """The jobs that take ``job``'s values (``None`` for one not counted in yet)."""
        step = job.step
        if job.item is None:
            targets = []
            for c in step.consumers:
                if self.steps[c].per_item:  # broadcast to the items in flight
                    targets += [it.jobs[c] for it in self.open.values()]
                else:
                    targets.append(self.once[c])
            return targets
        if step.stream_out:
            jobs = self.open[job.item].jobs
            return [jobs[c] for c in step.consumers]
        return []  # a sink's collect job: its consumers wait for the sink's result

    def _decrement(self, job: Job) -> None:
        job.waiting -= 1
        if job.waiting == 0:
            self._fire(job)

    def _item_done(self, item: int) -> None:
        self.item_counts[ITEM_ENDS[self.open.pop(item).state]] += 1

    def _store_results(self, step: Step, item: int | None, values: Any) -> None:
        if step.kind == "sink" and item is not None:  # a collect step; the result comes at the end
            return
        if item is not None and not self.keep_items:
            return
        for pos, name in self.named[step.index]:
            if step.stream_out:
                self.results.setdefault(name, {})[item] = values[pos]
            else:
                self.results[name] = values[pos]

    # ---- sinks -------------------------------------------------------------------------------
    def _collect_in_order(self, job: Job, kwargs: dict) -> None:
        """Collect per-item inputs in item order; a sink's once job gives its result."""
        step = job.step
        if job.item is None:
            sink = self.sinks.get(step.index)
            try:
                if not step.per_item:
                    self._call_impl(step, kwargs, None, sink.collect)
                out = (sink.result(),) if step.spec.outputs else ()
            except Exception as exc:  # noqa: BLE001
                self._fail(job, *_described(exc))
                return
            wrong = self._wrong_type(step, out) if step.checks else None
            if wrong:
                self._fail(job, wrong)
                return
            self._resolve(job, End.FINISHED, out)
            return
        self.sink_buffer[step.index][job.item] = (job, kwargs)
        self._drain_sink(step)

    def _written(self, job: Job, error: str, tb: str) -> None:
        """A written sink's collect of ``job``'s item ran on the worker: it failed with ``error``, or it counts."""
        if error:
            self._fail(job, error, tb)
            return
        step = job.step
        self.sink_buffer[step.index][job.item] = None  # nothing to collect here: the items after it may go
        self._drain_sink(step)
        self.collected[step.path] += 1
        self._resolve(job, End.FINISHED, ())

    def _drain_sink(self, step: Step) -> None:
        sink, buffer = self.sinks.get(step.index), self.sink_buffer[step.index]
        while self.sink_next[step.index] in buffer:
            i = self.sink_next[step.index]
            self.sink_next[step.index] += 1
            entry = buffer.pop(i)
            if entry is None:  # skipped item, already resolved
                continue
            job, kwargs = entry
            try:
                self._call_impl(step, kwargs, i, sink.collect)
            except Exception as exc:  # noqa: BLE001
                self._fail(job, *_described(exc))
                continue
            self.collected[step.path] += 1
            self._resolve(job, End.FINISHED, ())

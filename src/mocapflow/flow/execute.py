"""The scheduler: runs a :class:`~mocapflow.flow.plan.Plan` on an executor, item by item.

Semantics
---------
* Sources emit streams of items, pulled lazily in the scheduler's thread.
  Streams of several sources are zipped by item index; the shortest ends the run.
* A node fires once per set of inputs: once per item if any input is per item,
  else once for the run; single-valued inputs broadcast to every item.
* At most ``window`` items are in flight (admitted but not finished), the
  bounded queue between the sources and the rest of the graph; within that
  window each job starts as soon as its own inputs are ready, so the stages of
  a pipeline work on different items at the same time.
* A sink's ``collect`` is called in the scheduler's thread, in item order; its
  ``result`` when the stream has ended.
* A failing job marks its node and item (``failed`` event, a :class:`Failure`
  in the results); the jobs that need it are ``skipped``; other items and
  branches go on, unless ``stop_on_error``.
* Cancellation (the run's :class:`CancelToken`) stops admitting items and
  starting jobs at once; running jobs see ``ctx.cancelled``. After ``grace``
  seconds the scheduler stops waiting for them.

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

Scheduler state (only the scheduler's thread touches it; a job is ``(step, item)``,
``item is None`` for a once-only job)::

    values[job]    -> tuple of output values (kept while the item is in flight)
    keys[job]      -> cache key (None when the run has no cache)
    waiting[job]   -> number of inputs not yet resolved (+1 on a sink's result: the stream's end)
    broken[job]    -> Failure of a failed, skipped or cancelled job
    running[id]    -> (job, key) of a submitted job
    checks[step]   -> (position, pin, type, {value class: fits}) per type-checked output
    open_items[i]  -> per-item jobs of item i not yet resolved
    sink_buffer[s] -> per-item inputs waiting for their turn to be collected
"""

from __future__ import annotations

import logging
import queue
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

from mocapflow.flow.cache import MISS, item_key, job_key
from mocapflow.flow.context import CancelToken, JobContext
from mocapflow.flow.events import EventStream
from mocapflow.flow.executors import Executor, JobCall, Outcome
from mocapflow.flow.plan import Plan, Step
from mocapflow.flow.types import type_name, value_fits

__all__ = ["Failure", "RunResult", "Scheduler"]

log = logging.getLogger("mocapflow.flow.execute")

@dataclass(frozen=True)
class Failure:
    """Stands for a value that was not produced: ``node`` failed (or ``cause`` did upstream) on ``item``."""

    node: str
    item: int | None
    error: str
    traceback: str = ""
    cause: str | None = None

    def __str__(self) -> str:
        where = f"node {self.node!r}" + ("" if self.item is None else f" item {self.item}")
        return f"{where}: {self.error}"


@dataclass
class RunResult:
    """What a run produced.

    ``outputs`` maps ``"node.pin"`` (node path) of every unconnected output and
    sink result to a list with one value per item (per-item outputs) or a single
    value; a :class:`Failure` stands in for a value that was not produced.
    """

    run_id: str
    status: str
    outputs: dict[str, Any]
    events: EventStream
    failures: list[Failure] = field(default_factory=list)
    items: int = 0

    def __getitem__(self, name: str) -> Any:
        return self.outputs[name]

    @property
    def ok(self) -> bool:
        return self.status == "finished"

    def ran(self) -> set[str]:
        """Nodes that ran at least once (not from the cache); sources and sinks always run."""
        return self.events.nodes("finished") | self.events.nodes("failed")

    def cached(self) -> set[str]:
        """Nodes with at least one result from the cache."""
        return self.events.nodes("cached")


def _name(tp: Any) -> str:
    try:
        return "None" if tp is type(None) else type_name(tp)
    except Exception:  # noqa: BLE001 - a type without a stable name
        return getattr(tp, "__qualname__", repr(tp))


class Scheduler:
    """Runs one plan once. Create, then call :meth:`run` (in any one thread)."""

    def __init__(self, plan: Plan, executor: Executor, stream: EventStream, token: CancelToken,
                 cache: Any, *, window: int | None = None, stop_on_error: bool = False,
                 grace: float = 0.5, retries: int | None = None) -> None:
        self.plan, self.steps, self.executor = plan, plan.steps, executor
        if retries is not None:
            executor.retries = retries
        self.timed = any(s.timeout is not None for s in plan.steps) or getattr(executor, "needs_poll", False)
        self.keyed = bool(cache.enabled)  # keys are only for the cache: not computed without one
        self.checks = [tuple((pos, pin, tp, {}) for pos, pin, tp in s.checks) for s in plan.steps]
        self.stream, self.emit, self.token, self.cache = stream, stream.emit, token, cache
        self.window = window or max(4, 2 * executor.workers)
        self.stop_on_error, self.grace = stop_on_error, grace
        self.values: dict = {}
        self.keys: dict = {}
        self.waiting: dict = {}
        self.broken: dict = {}
        self.running: dict = {}
        self.open_items: dict[int, int] = {}
        self.sink_buffer: dict[int, dict] = {}
        self.sink_next: dict[int, int] = {}
        self.results: dict[tuple[int, int], Any] = {}
        self.failures: list[Failure] = []
        self.done: "queue.SimpleQueue[Outcome]" = queue.SimpleQueue()
        self.per_item = [s for s in self.steps if s.per_item]
        self.settings = [s.call_settings() for s in self.steps]
        self.items = 0
        self.pending_once = 0
        self.stopping = False
        self.exhausted = False
        self.ended = False
        self.next_id = 0

    # ---- the loop ----------------------------------------------------------------------------
    def run(self) -> str:
        """Run to the end; returns the status: ``finished``, ``failed`` or ``cancelled``."""
        self.executor.start(self.done.put, self.emit, self.token)
        log.debug("run %s: %d steps on %s, window %d", self.stream.run_id, len(self.steps), self.executor.name,
                  self.window)
        cancelled_at = None
        try:
            self._open_sources_and_sinks()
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
                    outcome = self.done.get(timeout=0.05)
                except queue.Empty:
                    if cancelled_at is not None and time.monotonic() - cancelled_at > self.grace:
                        self._abandon_running()
                        break
                    continue
                self._handle(outcome)
        finally:
            self.executor.shutdown(cancel=self.token.cancelled)
        log.debug("run %s: %d items, %d failures%s", self.stream.run_id, self.items, len(self.failures),
                  ", cancelled" if self.token.cancelled else "")
        if self.token.cancelled:
            return "cancelled"
        return "failed" if self.failures else "finished"

    def _all_done(self) -> bool:
        if (self.exhausted or self.stopping) and not self.open_items and not self.running:
            if not self.ended:  # the stream has ended: sinks may give their results
                self.ended = True
                for s in self.steps:
                    if s.kind == "sink" and (s.index, None) in self.waiting:  # not skipped already
                        self._decrement((s.index, None))
            return not self.running and self.pending_once == 0
        return False

    def _abandon_running(self) -> None:
        for (job, _) in self.running.values():
            self.emit("cancelled", self.steps[job[0]].path, job[1])
        self.running.clear()

    # ---- sources, sinks, admission -----------------------------------------------------------
    def _open_sources_and_sinks(self) -> None:
        self.sources, self.sinks = [], {}
        for s in self.steps:
            try:
                if s.kind == "source":
                    self.sources.append((s, iter(self._call_impl(s, {}, None, s.spec.impl))))
                elif s.kind == "sink":
                    self.sinks[s.index] = s.spec.impl(**self.settings[s.index])
                    self.sink_buffer[s.index], self.sink_next[s.index] = {}, 0
            except Exception as exc:  # noqa: BLE001 - nothing can run without it
                error = f"{type(exc).__name__}: {exc}"
                tb = "".join(traceback.format_exception(exc))
                self.failures.append(Failure(s.path, None, error, tb))
                self.emit("failed", s.path, None, {"error": error, "traceback": tb})
                self.exhausted = self.stopping = True
        if not self.sources:
            self.exhausted = True

    def _call_impl(self, step: Step, kwargs: dict, item: int | None, fn: Any) -> Any:
        if step.spec.context_param is not None:
            kwargs = dict(kwargs, **{step.spec.context_param: JobContext(step.path, item, self.emit, self.token)})
        if step.kind == "source" and isinstance(fn, type):
            return fn(**self.settings[step.index]).items()
        return fn(**kwargs, **(self.settings[step.index] if step.kind != "sink" else {}))

    def _admit(self) -> None:
        while not self.exhausted and not self.stopping and len(self.open_items) < self.window:
            item = self.items
            values = []
            for s, it in self.sources:
                try:
                    values.append(next(it))
                except StopIteration:
                    self.exhausted = True
                except Exception as exc:  # noqa: BLE001
                    self._fail(s, item, exc)
                    self.exhausted = True
            if self.exhausted:
                return
            self.items += 1
            self.open_items[item] = len(self.per_item)
            for (s, _), value in zip(self.sources, values):
                self.values[(s.index, item)] = (value,)
                self.keys[(s.index, item)] = item_key(s.key, item, value) if self.keyed else None
                self.emit("finished", s.path, item)
                self._store_results(s, item, (value,))
            ready = [s for s in self.per_item if self._init_waiting(s, item) == 0]
            for s in ready:
                self._fire((s.index, item))
            if not self.per_item:
                self._item_done(item)

    def _dep(self, src: int, item: int | None) -> tuple:
        return (src, item if self.steps[src].stream_out else None)

    def _init_waiting(self, step: Step, item: int | None) -> int:
        job = (step.index, item)
        finalize = step.kind == "sink" and item is None
        deps = set()  # one upstream job may feed several pins: it resolves once
        for _, src, _ in (() if finalize and step.per_item else step.inputs):
            dep = self._dep(src, item)
            if dep in self.broken:
                self.waiting[job] = 0
                self._skip(job, self.broken[dep])
                return -1
            if dep not in self.values:
                deps.add(dep)
        self.waiting[job] = len(deps) + finalize
        return self.waiting[job]

    def _init_once_jobs(self) -> None:
        once = [s for s in self.steps if s.kind == "sink" or (not s.per_item and s.kind != "source")]
        self.pending_once = len(once)
        for s in [s for s in once if self._init_waiting(s, None) == 0]:
            self._fire((s.index, None))

    # ---- firing and resolving ----------------------------------------------------------------
    def _fire(self, job: tuple) -> None:
        step_i, item = job
        step = self.steps[step_i]
        if self.stopping:
            self._resolve(job, failure=Failure(step.path, item, "cancelled"), kind="cancelled")
            return
        kwargs, in_keys, keyed = {}, [], self.keyed
        for pin, src, pos in (() if step.kind == "sink" and item is None and step.per_item else step.inputs):
            dep = self._dep(src, item)
            kwargs[pin] = self.values[dep][pos]
            if keyed:
                in_keys.append(f"{self.keys[dep]}:{pos}")
        key = job_key(step.key, tuple(in_keys)) if keyed else None
        if step.kind == "sink":
            self._collect_in_order(step, item, kwargs, key)
            return
        if self.cache.enabled:
            hit = self.cache.get(key)
            if hit is not MISS:
                self.emit("cached", step.path, item)
                self._resolve(job, hit, key=key)
                return
        job_id = self.next_id
        self.next_id += 1
        self.running[job_id] = (job, key)
        self.emit("queued", step.path, item)
        self.executor.submit(JobCall(job_id, step.path, item, step.spec.impl, kwargs | self.settings[step_i],
                                     len(step.spec.outputs), step.spec.context_param, step.timeout))

    def _handle(self, outcome: Outcome) -> None:
        entry = self.running.pop(outcome.job_id, None)
        if entry is None:  # abandoned after cancellation
            return
        job, key = entry
        step = self.steps[job[0]]
        for kind, data in outcome.events:
            self.emit(kind, step.path, job[1], data)
        if self.token.cancelled:  # what a job returns after noticing cancellation is not a result
            self._resolve(job, failure=Failure(step.path, job[1], "cancelled"), kind="cancelled")
            return
        if outcome.error is not None:
            self._fail(step, job[1], None, outcome.error, outcome.traceback)
            return
        if self.checks[job[0]]:
            wrong = self._wrong_type(step, outcome.values)
            if wrong:
                self._fail(step, job[1], None, wrong)
                return
        self.emit("finished", step.path, job[1])
        if self.cache.enabled:
            self.cache.put(key, outcome.values)
        self._resolve(job, outcome.values, key=key)

    def _fail(self, step: Step, item: int | None, exc: BaseException | None, error: str = "",
              tb: str = "") -> None:
        if exc is not None:
            error, tb = f"{type(exc).__name__}: {exc}", "".join(traceback.format_exception(exc))
        tb = tb or ""
        failure = Failure(step.path, item, error, tb)
        self.failures.append(failure)
        self.emit("failed", step.path, item, {"error": error, "traceback": tb})
        if self.stop_on_error:
            self.stopping = True
        if step.kind != "source":
            self._resolve((step.index, item), failure=failure, kind=None)

    def _wrong_type(self, step: Step, values: tuple) -> str | None:
        """Why ``values`` do not fit ``step``'s declared output types, or ``None``."""
        for pos, pin, tp, memo in self.checks[step.index]:
            cls = type(values[pos])
            ok = memo.get(cls)
            if ok is None:
                ok = memo[cls] = value_fits(cls, tp)
            if not ok:
                return f"TypeError: returned {_name(cls)}, expected {_name(tp)} for pin {pin!r}"
        return None

    def _skip(self, job: tuple, cause: Failure) -> None:
        step = self.steps[job[0]]
        kind = "cancelled" if cause.error == "cancelled" else "skipped"
        self._resolve(job, failure=Failure(step.path, job[1], cause.error, cause.traceback,
                                           cause.cause or cause.node), kind=kind)

    def _resolve(self, job: tuple, values: tuple | None = None, *, key: str | None = None,
                 failure: Failure | None = None, kind: str | None = None) -> None:
        """Record a job's values or failure and pass it on to the jobs that wait for it."""
        step_i, item = job
        step = self.steps[step_i]
        self.waiting.pop(job, None)
        if failure is not None:
            self.broken[job] = failure
            if step.kind == "sink" and item is not None and item >= self.sink_next[step_i]:
                self.sink_buffer[step_i][item] = None
                self._drain_sink(step)
            if kind is not None:
                self.emit(kind, step.path, item, {"cause": failure.cause} if failure.cause else None)
            self._store_results(step, item, [failure] * len(step.spec.outputs))
        else:
            self.values[job], self.keys[job] = values, key
            self._store_results(step, item, values)
        for c in step.consumers:
            consumer = self.steps[c]
            if item is None and consumer.per_item:
                targets = [(c, i) for i in self.open_items if (c, i) in self.waiting]
            else:
                targets = [(c, item)]
            for target in targets:
                if target not in self.waiting:
                    continue
                if failure is not None:
                    self._skip(target, self.broken[job])
                else:
                    self._decrement(target)
        if item is None:
            self.pending_once -= 1
        elif step.per_item:
            self.open_items[item] -= 1
            if self.open_items[item] == 0:
                self._item_done(item)

    def _decrement(self, job: tuple) -> None:
        self.waiting[job] -= 1
        if self.waiting[job] == 0:
            self._fire(job)

    def _item_done(self, item: int) -> None:
        del self.open_items[item]
        for s in self.steps:
            self.values.pop((s.index, item), None)
            self.keys.pop((s.index, item), None)
            self.broken.pop((s.index, item), None)

    def _store_results(self, step: Step, item: int | None, values: Any) -> None:
        if step.kind == "sink" and item is not None:  # a collect step; the result comes at the end
            return
        for pos in step.results:
            if step.stream_out:
                self.results.setdefault((step.index, pos), {})[item] = values[pos]
            else:
                self.results[(step.index, pos)] = values[pos]

    # ---- sinks -------------------------------------------------------------------------------
    def _collect_in_order(self, step: Step, item: int | None, kwargs: dict, key: str) -> None:
        """Collect per-item inputs in item order; a sink's once job gives its result."""
        sink = self.sinks.get(step.index)
        if item is None:
            try:
                if not step.per_item:
                    self._call_impl(step, kwargs, None, sink.collect)
                out = (sink.result(),) if step.spec.outputs else ()
            except Exception as exc:  # noqa: BLE001
                self._fail(step, None, exc)
                return
            wrong = self._wrong_type(step, out) if step.checks else None
            if wrong:
                self._fail(step, None, None, wrong)
                return
            self.emit("finished", step.path, None)
            self._resolve((step.index, None), out, key=key)
            return
        self.sink_buffer[step.index][item] = (kwargs, key)
        self._drain_sink(step)

    def _drain_sink(self, step: Step) -> None:
        sink, buffer = self.sinks.get(step.index), self.sink_buffer[step.index]
        while self.sink_next[step.index] in buffer:
            i = self.sink_next[step.index]
            self.sink_next[step.index] += 1
            entry = buffer.pop(i)
            if entry is None:  # skipped item, already resolved
                continue
            try:
                self._call_impl(step, entry[0], i, sink.collect)
            except Exception as exc:  # noqa: BLE001
                self._fail(step, i, exc)
                continue
            self.emit("finished", step.path, i)
            self._resolve((step.index, i), (), key=entry[1])

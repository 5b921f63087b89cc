"""Run events: one stream per run, read by the CLI progress display, the server and tests.

Kinds, in the order a job meets them: ``queued`` (the run accepted the job),
``started``, ``progress`` (``data = {"value", "max"}``), ``log``
(``data = {"level", "message"}``, ``level`` in lower case: ``"info"``, ``"warning"``...; a Python
warning raised by the job, e.g. a reader's ``FormatWarning``, is a ``log`` at level ``"warning"`` with
``"category"``, the warning's class name: see :func:`~mocapflow.flow.context.warnings_as_events`),
then one of ``finished``, ``cached`` (the result came from the cache, the node did not run), ``failed``
(``data = {"error", "traceback", "source"}``: ``source`` is the trial the item came from, a file's
path or name, ``None`` if unknown), ``skipped`` (an upstream job of the same item failed) or
``cancelled`` (both with ``data = {"cause": node}`` when an upstream job broke).
Run-level events have ``node = None``: ``run-started``, ``items`` (``data = {"total", "final"}``: how
many items the sources will emit, ``None`` if they cannot say; sent once the sources are open if
they know, and again with ``final`` true when the stream has ended: then every item emitted, failed
ones included) and ``run-finished`` (``data = {"status", "items": {"total", "done", "failed",
"skipped", "cancelled"}, "collected": {sink: items}}``: how the items ended, adding up to ``total``,
and how many items each sink's result covers).
``item`` is the item index in the stream, ``None`` for once-only jobs. ``docs/web-api.md`` gives
the same contract to the workbench.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Callable, Iterator, NamedTuple

__all__ = ["RunEvent", "EventStream", "KINDS"]

#: The kinds of :class:`RunEvent` a run emits, from ``run-started`` to ``run-finished``.
KINDS = ("run-started", "items", "queued", "started", "progress", "log", "finished", "cached", "failed",
         "skipped", "cancelled", "run-finished")


class RunEvent(NamedTuple):
    """One event: ``kind``, ``run_id``, ``node`` (its path, ``group/inner``), ``item``, ``time``, ``data``."""

    kind: str
    run_id: str
    node: str | None = None
    item: int | None = None
    time: float = 0.0
    data: dict | None = None


_new_event = tuple.__new__
"""Builds a :class:`RunEvent` from all its fields at C speed (one is built per job state change)."""


class EventStream:
    """The events of one run, kept in order and pushed to subscribers.

    Subscribers are called in the thread that emits (the scheduler or a
    worker), so they must be quick and thread-safe. ``keep=False`` only
    forwards, for very long runs.
    """

    def __init__(self, run_id: str, keep: bool = True) -> None:
        self.run_id = run_id
        self.keep = keep
        self._events: list[RunEvent] = []
        self._subscribers: list[Callable[[RunEvent], Any]] = []
        self._lock = threading.Lock()

    def subscribe(self, callback: Callable[[RunEvent], Any]) -> None:
        """Call ``callback(event)`` for every event emitted from now on, on the emitting thread.

        Parameters
        ----------
        callback : callable
            ``callback(event)`` with each :class:`RunEvent`.
        """
        self._subscribers.append(callback)

    def emit(self, kind: str, node: str | None = None, item: int | None = None,
             data: dict | None = None) -> None:
        """Send an event to the subscribers (and keep it, if the stream keeps events).

        Parameters
        ----------
        kind : str
            One of :data:`KINDS`.
        node : str, optional
            The node (``group/node`` inside groups) the event is about.
        item : int, optional
            The stream item it is about.
        data : dict, optional
            The kind's payload (``progress``'s fraction, ``log``'s message...).
        """
        if not self.keep and not self._subscribers:  # nobody would see it: build nothing
            return
        event = _new_event(RunEvent, (kind, self.run_id, node, item, time.time(), data))
        if self.keep:
            self._events.append(event)
        for callback in self._subscribers:
            callback(event)

    def __iter__(self) -> Iterator[RunEvent]:
        return iter(list(self._events))

    def __len__(self) -> int:
        return len(self._events)

    def of(self, kind: str) -> list[RunEvent]:
        """The kept events of one kind.

        Parameters
        ----------
        kind : str
            An event kind (``"finished"``, ``"failed"``, ``"log"``, ...).

        Returns
        -------
        list of RunEvent
        """
        return [e for e in self._events if e.kind == kind]

    def nodes(self, kind: str) -> set[str]:
        """The nodes that had at least one event of ``kind`` (``"finished"`` = the nodes that ran).

        Parameters
        ----------
        kind : str
            An event kind.

        Returns
        -------
        set of str
        """
        return {e.node for e in self._events if e.kind == kind and e.node is not None}

"""What a running job sees: :class:`JobContext` (progress, cancellation, log) and :class:`CancelToken`.

A node function asks for the context by annotating a parameter with
:class:`JobContext`::

    @node("demo.slow")
    def slow(x: Signal, ctx: JobContext) -> Signal:
        for i in range(100):
            if ctx.cancelled:
                return x
            ctx.progress(i, 100)
        ctx.log.info("done with %d samples", len(x))
        return x

In threads and inline the events reach the run's stream at once; in worker
processes and on Dask they are buffered and delivered with the job's result.
``cancelled`` works inline, in threads and in worker processes; on Dask a
cancelled run stops submitting and lets running tasks end.
"""

from __future__ import annotations

import logging
import threading
from typing import Any, Callable

__all__ = ["CancelToken", "JobContext", "NodeLogger"]


class CancelToken:
    """A cancellation flag shared by one run's scheduler and jobs."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def cancel(self) -> None:
        self._event.set()

    @property
    def cancelled(self) -> bool:
        return self._event.is_set()


class NodeLogger(logging.LoggerAdapter):
    """A logger tagged with the node and item; each record also becomes a ``log`` run event."""

    def __init__(self, node: str, item: int | None, emit: Callable[..., None]) -> None:
        super().__init__(logging.getLogger(f"mocapflow.flow.node.{node.replace('/', '.')}"),
                         {"node": node, "item": item})
        self._emit = emit

    def process(self, msg: Any, kwargs: Any) -> tuple[Any, Any]:
        return f"[{self.extra['node']} item {self.extra['item']}] {msg}", kwargs

    def log(self, level: int, msg: Any, *args: Any, **kwargs: Any) -> None:
        self._emit("log", self.extra["node"], self.extra["item"],
                   {"level": logging.getLevelName(level), "message": str(msg) % args if args else str(msg)})
        super().log(level, msg, *args, **kwargs)


class JobContext:
    """Passed to a node that asks for it: :meth:`progress`, :attr:`cancelled`, :attr:`log`.

    ``emit(kind, node, item, data)`` delivers an event; ``token`` is the run's
    :class:`CancelToken` (``None`` where it cannot be shared, e.g. in another process).
    """

    def __init__(self, node: str, item: int | None, emit: Callable[..., None],
                 token: CancelToken | None = None) -> None:
        self.node = node
        self.item = item
        self._emit = emit
        self._token = token
        self.log = NodeLogger(node, item, emit)

    @property
    def cancelled(self) -> bool:
        """Whether the run was cancelled: a long job should check it and return early."""
        return self._token is not None and self._token.cancelled

    def progress(self, value: float, maximum: float | None = None) -> None:
        """Report progress ``value`` of ``maximum`` (``None``: unknown total)."""
        self._emit("progress", self.node, self.item, {"value": value, "max": maximum})

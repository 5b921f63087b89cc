"""What a running job sees: :class:`JobContext` (progress, cancellation, log), :class:`CancelToken`, and
:func:`warnings_as_events`, which turns the warnings a job raises into its ``log`` events.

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

Every executor runs a job's function inside :func:`warnings_as_events`, and the scheduler its sources'
reads and its sinks' calls: a ``warnings.warn`` there (a reader's ``FormatWarning``, a repair) is not
printed but becomes a ``log`` event of the job's node and item, ``{"level": "warning", "message", "category"}``.
``warnings.catch_warnings`` cannot do this in threads (it swaps the process's warning state, which the
other threads share), so the capture is per thread: one filter that matches only in a capturing thread
(``always``: a warning repeated on every file is reported on every file) and one ``showwarning`` that hands
a capturing thread's warnings to its job, and the others' to the one it replaced.
"""

from __future__ import annotations

import logging
import threading
import warnings
from typing import Any, Callable

__all__ = ["CancelToken", "JobContext", "NodeLogger", "warnings_as_events"]


class CancelToken:
    """A cancellation flag shared by one run's scheduler and jobs."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def cancel(self) -> None:
        """Ask the jobs that check this token to stop (idempotent, from any thread)."""
        self._event.set()

    @property
    def cancelled(self) -> bool:
        """Whether :meth:`cancel` was called."""
        return self._event.is_set()


class NodeLogger(logging.LoggerAdapter):
    """A logger tagged with the node and item; each record also becomes a ``log`` run event."""

    def __init__(self, node: str, item: int | None, emit: Callable[..., None]) -> None:
        super().__init__(logging.getLogger(f"mocapflow.flow.node.{node.replace('/', '.')}"),
                         {"node": node, "item": item})
        self._emit = emit

    def process(self, msg: Any, kwargs: Any) -> tuple[Any, Any]:
        """The message prefixed with ``[node item i]``.

        Parameters
        ----------
        msg : object
            The message.
        kwargs : dict
            The logging call's keyword arguments, passed on as they are.

        Returns
        -------
        tuple
            ``(message, kwargs)``.
        """
        return f"[{self.extra['node']} item {self.extra['item']}] {msg}", kwargs

    def log(self, level: int, msg: Any, *args: Any, **kwargs: Any) -> None:
        """Emit a ``log`` run event (level name and message), then log as a :class:`logging.LoggerAdapter`.

        Parameters
        ----------
        level : int
            A :mod:`logging` level.
        msg : object
            The message, ``%``-formatted with ``args``.
        *args, **kwargs
            As for :meth:`logging.Logger.log`.
        """
        self._emit("log", self.extra["node"], self.extra["item"],
                   {"level": logging.getLevelName(level).lower(), "message": str(msg) % args if args else str(msg)})
        super().log(level, msg, *args, **kwargs)


class JobContext:
    """Passed to a node that asks for it: :meth:`progress`, :attr:`cancelled`, :attr:`log`.

    ``emit(kind, node, item, data)`` delivers an event; ``token`` is the run's
    :class:`CancelToken` (``None`` where it cannot be shared, e.g. in another process); ``source`` the
    trial the item came from (a file's path or URL, or its name; ``None`` if unknown or once for the run).
    """

    def __init__(self, node: str, item: int | None, emit: Callable[..., None],
                 token: CancelToken | None = None, source: str | None = None) -> None:
        self.node = node
        self.item = item
        self.source = source
        self.noticed = False
        """Whether :attr:`cancelled` was true when asked: what the job returns may be cut short."""
        self._emit = emit
        self._token = token
        self.log = NodeLogger(node, item, emit)

    @property
    def cancelled(self) -> bool:
        """Whether the run was cancelled: a long job should check it and return early (its result is then
        not taken as one)."""
        if self._token is not None and self._token.cancelled:
            self.noticed = True
        return self.noticed

    def progress(self, value: float, maximum: float | None = None) -> None:
        """Report progress ``value`` of ``maximum`` (``None``: unknown total).

        Parameters
        ----------
        value : float
            How far the job is.
        maximum : float, optional
            The value at the end; ``None`` when unknown.
        """
        self._emit("progress", self.node, self.item, {"value": value, "max": maximum})


_capture = threading.local()
"""Per thread: ``emits``, the stack of the ``(emit, node, item)`` its warnings go to while it captures."""


class _Capturing:
    """The message pattern of the filter :func:`warnings_as_events` adds: matches any warning, but only in a
    thread that captures (the warnings machinery calls ``match`` on a filter's message pattern)."""

    def match(self, text: str) -> bool:
        return bool(getattr(_capture, "emits", None))


_FILTER = ("always", _Capturing(), Warning, None, 0)
_lock = threading.Lock()
_shown: list = []
"""The ``showwarning`` that :func:`_show` replaced, for the warnings of threads that do not capture."""


def _show(message: Any, category: type, filename: str, lineno: int, file: Any = None, line: Any = None) -> None:
    emits = getattr(_capture, "emits", None)
    if not emits:
        if getattr(_capture, "showing", False):  # the one replaced wraps this one and called it back
            _print_warning(message, category, filename, lineno, file, line)
            return
        _capture.showing = True
        try:
            _shown[-1](message, category, filename, lineno, file, line)
        finally:
            _capture.showing = False
        return
    emit, node, item = emits[-1]
    emit("log", node, item, {"level": "warning", "message": str(message), "category": category.__name__})


def _print_warning(message: Any, category: type, filename: str, lineno: int, file: Any = None,
                   line: Any = None) -> None:
    """Python's own printing of a warning (``warnings._showwarning_orig``, private: its public
    equivalent, ``formatwarning`` to standard error, where a Python lacks it)."""
    orig = getattr(warnings, "_showwarning_orig", None)
    if orig is not None:
        orig(message, category, filename, lineno, file, line)
        return
    import sys

    stream = file if file is not None else sys.stderr
    if stream is not None:
        try:
            stream.write(warnings.formatwarning(message, category, filename, lineno, line))
        except OSError:
            pass


class _Unused(Warning):
    """Never raised: its filter is the public way to make the warnings machinery re-read its filters."""


def _install() -> None:
    """Put the filter first and :func:`_show` in place, unless they are (``catch_warnings`` blocks, e.g.
    pytest's per test, restore the state they found, and a ``simplefilter`` since the last capture may have
    gone in front of it: this runs again at every capture)."""
    if warnings.showwarning is _show and warnings.filters and warnings.filters[0] == _FILTER:
        return
    with _lock:
        if not (warnings.filters and warnings.filters[0] == _FILTER):
            warnings.filters[:] = [f for f in warnings.filters if f != _FILTER]
            warnings.filters.insert(0, _FILTER)
            # the filters changed behind warnings' back: one public call makes it read them again (the
            # private _filters_mutated, which filterwarnings calls, is gone in Python 3.14)
            warnings.simplefilter("ignore", _Unused, append=True)
        if warnings.showwarning is not _show:
            _shown[:] = [warnings.showwarning]
            warnings.showwarning = _show


def warnings_as_events(emit: Callable[..., None], node: str, item: int | None) -> "_Capture":
    """Within (``with warnings_as_events(...):``), every warning raised in this thread becomes
    ``emit("log", node, item, {"level": "warning", "message", "category"})`` (the warning's class name), and
    is not printed.

    Code inside may still silence warnings with its own ``warnings.catch_warnings`` and
    ``simplefilter("ignore")``; other threads' warnings are shown as before.

    Parameters
    ----------
    emit : callable
        ``emit(kind, node, item, data)`` delivers a run event.
    node : str
        The node path the events name.
    item : int, optional
        The item they name; ``None`` for a once-only job.

    Returns
    -------
    context manager
    """
    return _Capture((emit, node, item))


class _Capture:
    """The context manager :func:`warnings_as_events` gives: a class, not a ``contextlib.contextmanager``
    generator, as every job enters one: the generator costs twice as much, about a short job's time (1.6 against
    0.8 µs)."""

    __slots__ = ("_entry", "_emits")

    def __init__(self, entry: tuple) -> None:
        self._entry = entry

    def __enter__(self) -> None:
        _install()
        emits = getattr(_capture, "emits", None)
        if emits is None:
            emits = _capture.emits = []
        emits.append(self._entry)
        self._emits = emits

    def __exit__(self, *exc: Any) -> None:
        self._emits.pop()

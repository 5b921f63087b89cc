"""What every executor shares: the contract, the records that cross it, and running a call.

The :class:`Executor` contract (the state an executor holds, the calls the scheduler makes and what each
must guarantee) is stated once, in :mod:`mocapflow.flow.executors`. Here are its pieces:

* :class:`JobCall` — one firing of a node, what the scheduler submits;
* :class:`Outcome` and :class:`OutcomeKind` — how it ended, what an executor delivers;
* :class:`Remote` — an output value left on a cluster's worker, for :meth:`Executor.fetch`;
* :func:`execute_call` — runs a call wherever the executor puts it (this thread, a pool thread, a
  worker process, a Dask worker) and never raises: a node's exception becomes a failed outcome, its
  context's events are emitted live or buffered in the outcome; a :class:`~mocapflow.flow.fusion.Fused`
  call runs its members in order;
* :func:`checked`, :func:`muted`, :func:`timed_out` — the helpers of more than one executor.
"""

from __future__ import annotations

import contextlib
import dataclasses
import traceback
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Callable

from mocapflow.flow.context import CancelToken, JobContext, warnings_as_events
from mocapflow.flow.fusion import Fused
from mocapflow.registry import Recipe

__all__ = ["JobCall", "OutcomeKind", "Outcome", "Remote", "Executor", "execute_call", "value_class", "checked",
           "muted", "timed_out"]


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
    parts: Any = None
    """The sinks its values feed that write their rows where it runs (a :class:`~mocapflow.flow.parts.Parts`;
    ``None``: none): an executor that runs several calls as one task may run them there
    (:func:`~mocapflow.flow.parts.write_parts`), else it ignores them."""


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
    written: tuple = ()
    """``(sink, error, traceback, part)`` per sink of ``JobCall.parts`` that collected this job's values where it
    ran (``error`` empty: it did, into the part file named ``part``), whose values it then lacks
    (:mod:`mocapflow.flow.parts`)."""

    def __reduce__(self) -> tuple:
        # pickled as its fields and its kind's value: an outcome crosses a pipe for each job of a worker
        # process, and dataclass slots' state and the enum's own reduction cost several times more to load
        return _outcome, (self.job_id, self.kind.value, self.values, self.error, self.traceback, self.events,
                          self.members, self.noticed, self.written)

    @classmethod
    def failed(cls, job_id: int, error: str, traceback: str = "", events: list | None = None) -> "Outcome":
        """A failed job's outcome, ``error`` saying why.

        Parameters
        ----------
        job_id : int
            The job's id (:attr:`JobCall.job_id`).
        error : str
            Why it failed, one line (``"ValueError: ..."``).
        traceback : str
            The formatted traceback, if there is one.
        events : list of tuple, optional
            ``(kind, data)`` events its context buffered.

        Returns
        -------
        Outcome
            Of kind :attr:`OutcomeKind.FAILED`.
        """
        return cls(job_id, OutcomeKind.FAILED, error=error, traceback=traceback, events=events or [])

    @classmethod
    def cancelled(cls, job_id: int) -> "Outcome":
        """The outcome of a job that was not started because the run was cancelled.

        Parameters
        ----------
        job_id : int
            The job's id (:attr:`JobCall.job_id`).

        Returns
        -------
        Outcome
            Of kind :attr:`OutcomeKind.CANCELLED`.
        """
        return cls(job_id, OutcomeKind.CANCELLED)


_KINDS = {kind.value: kind for kind in OutcomeKind}


def _outcome(job_id: int, kind: str, *rest: Any) -> Outcome:
    """An :class:`Outcome` unpickled (:meth:`Outcome.__reduce__`)."""
    return Outcome(job_id, _KINDS[kind], *rest)


@dataclass(frozen=True, slots=True)
class Remote:
    """An output value that stays on the cluster: output ``pos`` of the job whose Dask ``future`` it is,
    of class ``cls``. The scheduler passes it on to the jobs that need it (Dask hands the value from
    worker to worker) and asks :meth:`Executor.fetch` for it only where the driver needs the value."""

    future: Any
    pos: int
    cls: type


def value_class(value: Any) -> type:
    """The class of ``value``, or of the value a :class:`Remote` stands for.

    Parameters
    ----------
    value : object
        An output value, or a :class:`Remote` one.

    Returns
    -------
    type
    """
    return value.cls if type(value) is Remote else type(value)


def timed_out(call: JobCall) -> Outcome:
    """The outcome of a job that ran longer than its timeout.

    Parameters
    ----------
    call : JobCall
        The job, its :attr:`~JobCall.timeout` set (s).

    Returns
    -------
    Outcome
        A failed one, ``"timed out after <timeout> s"``.
    """
    return Outcome.failed(call.job_id, f"timed out after {call.timeout:g} s")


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
    warnings it raises (:func:`~mocapflow.flow.context.warnings_as_events`), are buffered in the outcome.

    Parameters
    ----------
    call : JobCall
        The job to run (a :class:`~mocapflow.flow.fusion.Fused` one runs its members in order).
    emit : callable, optional
        ``emit(kind, node, item, data=None)``, which sends the context's events as they happen; ``None``
        buffers them in the outcome's ``events``.
    token : CancelToken, optional
        The run's cancellation, which the job's context reads.

    Returns
    -------
    Outcome
        Done with one value per output pin, or failed with the node's exception as ``error`` and
        ``traceback``.
    """
    if type(call.impl) is Fused:
        return _execute_fused(call, emit, token)
    buffered: list = []
    if emit is None:
        emit = _Buffer(buffered)
    kwargs, ctx = call.kwargs, None
    if call.context_param is not None:
        kwargs = dict(kwargs)
        kwargs[call.context_param] = ctx = JobContext(call.node, call.item, emit, token, call.source)
    try:
        with warnings_as_events(emit, call.node, call.item):
            result = call.impl(**kwargs)
        values = (result,) if call.n_outputs == 1 else _as_outputs(result, call.n_outputs, call.node)
    except Exception as exc:  # noqa: BLE001 - a node's failure is data for the run
        return Outcome.failed(call.job_id, f"{type(exc).__name__}: {exc}", traceback.format_exc(), buffered)
    return Outcome(call.job_id, OutcomeKind.DONE, values, events=buffered, noticed=ctx is not None and ctx.noticed)


class _Buffer:
    """An ``emit(kind, node, item, data=None)`` that keeps ``(kind, data)`` in ``events`` (a remote job's)."""

    __slots__ = ("events",)

    def __init__(self, events: list) -> None:
        self.events = events

    def __call__(self, kind: str, node: str, item: int | None, data: dict | None = None) -> None:
        self.events.append((kind, data))


_FITS: dict[tuple, bool] = {}
"""Whether a value of a class fits a declared type, by ``(class, type)``: asking
:func:`~mocapflow.flow.types.value_fits` costs more than a short job."""


def checked(call: JobCall, outcome: Outcome) -> Outcome:
    """``outcome``, failed if one of its values does not fit the type ``call.checks`` declares for it.

    Parameters
    ----------
    call : JobCall
        The job, whose :attr:`~JobCall.checks` name the outputs to check.
    outcome : Outcome
        What the job produced.

    Returns
    -------
    Outcome
        ``outcome`` itself, or a failed one naming the pin and the types.
    """
    if outcome.kind is OutcomeKind.DONE and call.checks:
        for pos, pin, tp in call.checks:
            cls = type(outcome.values[pos])
            try:
                fits = _FITS.get((cls, tp))
            except TypeError:  # an unhashable declared type: asked each time
                fits = None
            if fits is None:
                from mocapflow.flow.types import value_fits

                fits = value_fits(cls, tp)
                with contextlib.suppress(TypeError):
                    _FITS[cls, tp] = fits
            if not fits:
                from mocapflow.flow.types import output_mismatch

                return Outcome.failed(call.job_id, output_mismatch(cls, tp, pin), events=outcome.events)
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
        outcome = checked(member, execute_call(dataclasses.replace(member, item=call.item, kwargs=kwargs,
                                                                    source=call.source), emit, token))
        if outcome.kind is OutcomeKind.DONE:
            produced[i], outcome.values = outcome.values, ()
        ends.append(outcome)
    values = tuple(None if produced[m] is None else produced[m][pos] for m, pos in fused.wanted)
    return Outcome(call.job_id, OutcomeKind.DONE, values, members=tuple(ends))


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
    @property
    def window(self) -> int:
        """Items the scheduler keeps in work when the run does not say (asked at each admission, after
        :meth:`start`): enough for two of its tasks per worker, at least 4."""
        return max(4, 2 * self.workers * self.batch)

    drives = False
    """Whether it has no thread of its own: the scheduler's thread drives it, calling :meth:`wait` where it
    would wait for outcomes."""
    fuses = False
    """Whether the scheduler gives it each item's chain as one call (:mod:`mocapflow.flow.fusion`): a job costs
    a round trip to a worker there, and values passed between jobs cross it."""
    traffic: dict[str, int]
    """Bytes of pickled jobs sent to workers (``"sent"``) and of results brought back (``"received"``) in the
    last run; zero for the executors that run in this process."""

    def start(self, deliver: Callable[[Outcome], None], emit: Callable, token: CancelToken, *,
              recipe: Recipe | None = None) -> None:
        """Get ready for a run: ``deliver`` takes each :class:`Outcome`, ``emit`` the events, and worker
        processes rebuild the run's registry from ``recipe``.

        Parameters
        ----------
        deliver : callable
            ``deliver(outcome)``, called once per submitted job (from any thread).
        emit : callable
            ``emit(kind, node, item, data=None)``: the run's event sink.
        token : CancelToken
            The run's cancellation.
        recipe : Recipe, optional
            How a worker process rebuilds the run's registry (``None``: the default registry).
        """
        self._deliver, self._emit, self._token, self._recipe = deliver, emit, token, recipe
        self.traffic = {"sent": 0, "received": 0}

    def submit(self, call: JobCall) -> tuple | None:
        """Run ``call``; an :attr:`eager` executor returns its output values as promised :class:`Remote` ones.

        Parameters
        ----------
        call : JobCall
            The job; its outcome goes to ``deliver``.

        Returns
        -------
        tuple of Remote or None
            The promised output values (an :attr:`eager` executor), else ``None``.
        """
        raise NotImplementedError

    def fetch(self, values: tuple) -> tuple:
        """``values`` with each :class:`Remote` replaced by its value, brought here (the others as they are).

        Parameters
        ----------
        values : tuple
            Output values, some of them :class:`Remote`.

        Returns
        -------
        tuple
            The same values, each here.
        """
        return values

    def poll(self) -> None:
        """Called by the scheduler about every 50 ms while jobs with a timeout run: enforce them."""

    def wait(self, timeout: float) -> None:
        """A :attr:`drives` executor's work: wait up to ``timeout`` s for its jobs, delivering what ends.

        Parameters
        ----------
        timeout : float
            Seconds at most.
        """

    def cancel(self) -> None:
        """The run was cancelled: tell running jobs where the token cannot reach them."""

    def shutdown(self, cancel: bool = False) -> None:
        """Stop the workers; with ``cancel`` do not wait for running jobs.

        Parameters
        ----------
        cancel : bool
            Do not wait for running jobs (a cancelled run).
        """


def muted(emit: Callable, dropped: set, job_id: int) -> Callable:
    """``emit`` that stops forwarding once ``job_id`` is in ``dropped`` (an abandoned job).

    Parameters
    ----------
    emit : callable
        ``emit(kind, node, item, data=None)``, the run's event sink.
    dropped : set of int
        The ids of the jobs abandoned (timed out), read at each event.
    job_id : int
        The job whose events it forwards.

    Returns
    -------
    callable
        An ``emit`` of the same signature.
    """
    def guarded(*args: Any) -> None:
        if job_id not in dropped:
            emit(*args)
    return guarded

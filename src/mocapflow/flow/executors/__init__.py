"""Executors: interchangeable strategies that run jobs for the one scheduler.

The scheduler (:mod:`mocapflow.flow.execute`) decides *what* runs and *when*; an executor only runs a
:class:`JobCall` somewhere and hands back an :class:`Outcome` through the ``deliver`` callback given to
:meth:`Executor.start` (from any thread). Four strategies, one module each, picked by name with
:func:`make_executor`:

* :mod:`~mocapflow.flow.executors.inline` — :class:`InlineExecutor`, in the scheduler's thread, one job
  at a time (tests, debugging);
* :mod:`~mocapflow.flow.executors.threads` — :class:`ThreadExecutor`, a pool of threads sized to
  ``os.cpu_count()`` (the default: numpy and native code release the GIL); jobs see the live context, and
  the window widens for short jobs;
* :mod:`~mocapflow.flow.executors.processes` — :class:`ProcessExecutor`, a pool of worker processes driven
  from the scheduler's thread, two jobs on each; node functions must be importable, context events are
  buffered per job;
* :mod:`~mocapflow.flow.executors.dask` — :class:`DaskExecutor`, ``dask.distributed``: the values stay on
  the workers (:class:`Remote`), the driver fetches only what it needs.

:mod:`~mocapflow.flow.executors.base` holds what they share: :class:`Executor`, the records that cross
the contract below, and :func:`execute_call`, which runs a call wherever an executor puts it;
:mod:`~mocapflow.flow.executors.heap`, the malloc thresholds of the processes that run jobs. Each
module's docstring says how its executor meets the contract's faults.

The contract
------------
**State.** Between :meth:`~Executor.start` and :meth:`~Executor.shutdown` an executor holds:

* ``_deliver`` — the scheduler's callback for each :class:`Outcome` (it puts on a queue: callable from
  any thread, never blocks);
* ``_emit`` — the run's ``emit(kind, node, item, data=None)`` for events (thread-safe);
* ``_token`` — the run's :class:`~mocapflow.flow.context.CancelToken`;
* ``_recipe`` — what a worker process rebuilds the run's registry from (:func:`mocapflow.registry.adopt`);
* ``traffic`` — bytes of pickled jobs sent to workers and of results received, this run;
* its own bookkeeping of the jobs it has taken and not delivered yet (a queue, a pool, futures), as
  small records;

and the attributes the scheduler reads: ``name``, ``workers``, ``window`` (the items it keeps in work when
the run does not say, asked at each admission: two tasks of ``batch`` jobs per worker, but on threads and
processes),
``fuses`` (give it each item's chain as one call), ``drives`` (it has no thread of its own: the scheduler calls
``wait(timeout)`` where it would wait for an outcome),
``eager`` (it takes jobs whose inputs are still running on it), ``needs_poll`` and ``retries`` (which the
scheduler sets from the run's option before ``start``).

**Calls**, all from the scheduler's one thread, in this order:

1. ``start(deliver, emit, token, recipe=...)`` — once per run, before any other;
2. ``submit(call)`` — once per job, any number, interleaved with ``poll()`` (after each handled outcome
   and about every 50 ms while the run has timed jobs, always with ``needs_poll``), ``wait(timeout)`` (a
   ``drives`` executor: whenever the scheduler has nothing else to do, for 50 ms at most) and
   ``fetch(values)`` (a sink's inputs, on an eager executor);
3. ``cancel()`` — at most once, when the run's token is set; ``submit`` and ``poll`` may follow;
4. ``fetch(values)`` of the run's results, then ``shutdown(cancel=...)`` — once, in a ``finally``, so
   after an error too; ``cancel=True`` means do not wait for running jobs.

**Guarantees.**

* *One outcome per job*: every submitted ``job_id`` is delivered exactly once (a late result of an
  abandoned or timed-out job is dropped, not delivered again); ``submit`` does not raise for a job's
  fault and (but inline) does not wait for the job. An eager executor may deliver ``SKIPPED`` for a job
  whose input failed on it; the scheduler ignores it, having skipped that job itself.
* *Events*: ``started`` once for a job that runs (or, on processes and Dask, is sent to a worker), before
  its outcome; the job's context events (``progress``, ``log``, its warnings as ``log``) either emitted as
  they happen (inline, threads) or buffered in ``Outcome.events``, which the scheduler emits when it
  handles the outcome. A job cancelled before it ran or was sent is delivered ``CANCELLED`` with no
  ``started``.
* *Cancellation*: once the token is set, jobs not started are delivered ``CANCELLED``; running ones see
  ``ctx.cancelled`` (the token, a shared ``multiprocessing.Event``, a ``distributed.Event``), and
  ``cancel()`` reaches what the token cannot; an outcome whose job saw the cancel has ``noticed`` set.
* *Failure isolation*: a job that raises, outlives its ``timeout`` (the node's ``timeout_s``) or loses its
  worker process is that job's ``FAILED`` outcome, with the reason; no other job is lost or failed for
  it. A worker's death reruns the job up to ``retries`` times first (a ``log`` warning says so);
  a timed-out job is not retried. An executor whose own machinery breaks fails the jobs it holds rather
  than leave the scheduler waiting.
* *Values*: a ``DONE`` outcome holds one value per output pin (an eager executor checks them against
  ``JobCall.checks`` where they are); a :class:`Remote` value stands for one kept on a worker, may be
  passed in a later ``submit``'s kwargs, and is brought here only by ``fetch``, valid until ``shutdown``.
"""

from __future__ import annotations

from typing import Any

from mocapflow.errors import ParameterError
from mocapflow.flow.executors.base import (Executor, JobCall, Outcome, OutcomeKind, Remote, execute_call,
                                           value_class)
from mocapflow.flow.executors.dask import LOCAL_CLUSTER_CONFIG, DaskExecutor
from mocapflow.flow.executors.inline import InlineExecutor
from mocapflow.flow.executors.processes import ProcessExecutor
from mocapflow.flow.executors.threads import ThreadExecutor

__all__ = ["JobCall", "OutcomeKind", "Outcome", "Remote", "Executor", "InlineExecutor", "ThreadExecutor",
           "ProcessExecutor", "DaskExecutor", "make_executor", "execute_call", "value_class", "LOCAL_CLUSTER_CONFIG"]


def make_executor(name: str | Executor = "threads", *, workers: int | None = None,
                  scheduler: Any = None) -> Executor:
    """An executor by name: ``"inline"``, ``"threads"``, ``"processes"`` or ``"dask"``.

    Parameters
    ----------
    name : str or Executor
        The executor's name; an :class:`Executor` is returned as it is.
    workers : int, optional
        Worker threads or processes (Dask: of the local cluster); default: the machine's CPU count.
    scheduler : str, optional
        The address of a Dask scheduler (``"tcp://host:8786"``), for ``"dask"`` only; ``None``: a local cluster.

    Returns
    -------
    Executor

    Raises
    ------
    ParameterError
        An unknown name, or a scheduler given to another executor than ``"dask"``.
    """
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

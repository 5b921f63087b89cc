"""Results written where they are computed: a run's ``output`` as a partitioned Parquet dataset.

With ``run(graph, ..., output="results.parquet")`` a per-item sink whose class has a ``part()`` method (the
*Results table*: the rows it collected, as one part of the whole, nothing written) and whose inputs all come
from one job of each item (a function node, or one chain of fused ones) is *written*: its rows go to
:mod:`mocapflow.io.partitioned` and never through the driver's memory as a whole table.

* On Dask (a task of several first jobs) the worker runs the sink's ``collect`` for each item of its task on
  a fresh sink object, then writes its ``part()`` as one file (:func:`write_parts`); the outcome of each job
  comes back without the values only those sinks took, and says per sink how its collect went and in which
  part (``Outcome.written``), which the scheduler counts as that sink's collect of the item.
* Elsewhere (inline, threads, processes, or a Dask job sent alone) the values come to the driver as
  usual, and :class:`DriverParts` collects them, writing a part every :data:`PART_ITEMS` items.

The sink's result is then the list of its parts (:func:`mocapflow.io.partitioned.listing`), not the rows;
its own ``path`` setting is not written. The dataset ends holding the parts of the outcomes the run took and
no other: a part whose task's outcome never came (its worker died after writing it, and the task ran again
split in smaller ones) is removed at the end, and a run does not start on an output that already holds parts
of its sinks (:func:`check_empty`), so no item's rows are there twice.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from typing import Any

from mocapflow.errors import ParameterError
from mocapflow.flow.context import JobContext

__all__ = ["Part", "Parts", "DriverParts", "write_parts", "check_empty", "PART_ITEMS"]

PART_ITEMS = 1000
"""Items per part that the driver writes itself (:class:`DriverParts`)."""


@dataclass(frozen=True, slots=True)
class Part:
    """A written sink as its job's call sees it: its node path, class, settings, context parameter, and
    ``pins``, ``(pin, position among the call's values)`` of each of its inputs."""

    sink: str
    impl: type
    settings: dict
    context_param: str | None
    pins: tuple[tuple[str, int], ...]


@dataclass(frozen=True, slots=True)
class Parts:
    """The written sinks a job's values feed (``JobCall.parts``), the ``root`` of the dataset, and ``drop``:
    the positions of the call's values that only those sinks take (not sent back)."""

    sinks: tuple[Part, ...]
    root: str
    drop: tuple[int, ...]


def _collect(sink: Any, part: Part, item: int, source: str | None, values: tuple) -> tuple[str, str, str, str]:
    """Call ``sink.collect`` with ``values`` for ``item``: ``(sink path, error, traceback, "")``, error empty
    when it went through (the part's name comes once it is written)."""
    kwargs = {pin: values[pos] for pin, pos in part.pins}
    if part.context_param is not None:
        kwargs[part.context_param] = JobContext(part.sink, item, lambda *event: None, None, source)
    try:
        sink.collect(**kwargs)
    except Exception as exc:  # noqa: BLE001 - the sink's failure on this item, as the driver would record it
        return part.sink, f"{type(exc).__name__}: {exc}", traceback.format_exc(), ""
    return part.sink, "", "", ""


def write_parts(calls: list, outcomes: list) -> None:
    """Run the written sinks of ``calls`` (a task's, in item order) on their ``outcomes`` and write one part
    per sink; each outcome gets ``written`` (``(sink, error, traceback, part file name)`` per sink) and loses
    its values in ``drop``. Never raises: a sink whose part cannot be written fails each item it took.

    Parameters
    ----------
    calls : list of JobCall
        The task's calls, in item order; those with :attr:`~mocapflow.flow.executors.JobCall.parts` feed
        written sinks.
    outcomes : list of Outcome
        Their outcomes, one per call, changed in place (``written`` set, the dropped values ``None``).
    """
    from mocapflow.flow.executors.base import OutcomeKind
    from mocapflow.io.partitioned import write_part

    sinks: dict[str, list] = {}  # sink path -> [sink object, root, first item, last item, [(outcome, k)]]
    for call, outcome in zip(calls, outcomes):
        parts = call.parts
        if parts is None or outcome.kind is not OutcomeKind.DONE:
            continue
        written = []
        for part in parts.sinks:
            values = outcome.values
            if any(values[pos] is None for _, pos in part.pins):
                continue  # a fused member did not produce it: the scheduler skips the sink's job
            entry = sinks.get(part.sink)
            if entry is None:
                entry = sinks[part.sink] = [part.impl(**part.settings), parts.root, call.item, call.item, []]
            entry[3] = call.item
            entry[4].append((outcome, len(written)))
            written.append(_collect(entry[0], part, call.item, call.source, values))
        outcome.written = tuple(written)
        if written:
            outcome.values = tuple(None if pos in parts.drop else v for pos, v in enumerate(outcome.values))
    for path, (sink, root, first, last, taken) in sinks.items():
        try:
            name = write_part(sink.part(), root, path, first, last).name
        except Exception as exc:  # noqa: BLE001 - a disk full, a folder not writable: each item's collect fails
            error, tb, name = f"{type(exc).__name__}: {exc}", traceback.format_exc(), ""
        for outcome, k in taken:
            written = list(outcome.written)
            if name:
                written[k] = written[k][:3] + (name,) if not written[k][1] else written[k]
            else:
                written[k] = (path, error, tb, "")
            outcome.written = tuple(written)


def check_empty(root: str, sinks: list[str]) -> None:
    """Refuse an output that already holds parts of one of ``sinks`` (an earlier run's: its rows would mix
    with this run's).

    Parameters
    ----------
    root : str
        The run's output dataset.
    sinks : list of str
        The paths of the sinks the run writes there.

    Raises
    ------
    ParameterError
        Naming the sink and how many parts it holds.
    """
    from pathlib import Path

    from mocapflow.io.partitioned import parts

    if not Path(root).is_dir():  # (a new output: nothing there yet)
        return
    for sink in sinks:
        found = parts(root, sink)
        if found:
            raise ParameterError(f"output {root!r} already holds {len(found)} part{'s' * (len(found) != 1)} of sink "
                                 f"{sink!r} (an earlier run's): remove it or give another output")


class DriverParts:
    """A written sink collected on the driver: the items' values come here, and every :data:`PART_ITEMS`
    items (and at the end) what a fresh sink object collected of them is written as one part. Its
    ``result()`` is the sink's list of parts, with the ones the workers wrote."""

    def __init__(self, impl: type, settings: dict, root: str, sink: str) -> None:
        self.impl, self.settings, self.root, self.sink = impl, settings, root, sink
        self._open: Any = None
        self._first = self._last = 0
        self._items = 0
        self._taken: set[str] = set()  # the names of the parts of this run's outcomes, and of its own

    def accept(self, part: str) -> None:
        """Keep a part a worker wrote, of an outcome the run took.

        Parameters
        ----------
        part : str
            Its file name (:func:`mocapflow.io.partitioned.part_name`).
        """
        self._taken.add(part)

    def collect(self, **kwargs: Any) -> None:
        """Collect one item's inputs (the sink's own ``collect`` arguments, its context among them)."""
        ctx = next((v for v in kwargs.values() if isinstance(v, JobContext)), None)
        item = 0 if ctx is None or ctx.item is None else ctx.item
        if self._open is not None and item != self._last + 1:
            self._flush()  # a part covers consecutive items: the items between went to the workers' parts
        if self._open is None:
            self._open, self._first, self._items = self.impl(**self.settings), item, 0
        self._open.collect(**kwargs)
        self._last, self._items = item, self._items + 1
        if self._items >= PART_ITEMS:
            self._flush()

    def _flush(self) -> None:
        from mocapflow.io.partitioned import write_part

        if self._open is not None:
            sink, self._open = self._open, None
            self._taken.add(write_part(sink.part(), self.root, self.sink, self._first, self._last).name)

    def result(self) -> Any:
        """The list of the sink's parts (``file``, ``rows``), once the last one is written and those of no
        outcome the run took are removed."""
        from mocapflow.io.partitioned import listing, parts

        self._flush()
        for path in parts(self.root, self.sink):
            if path.name not in self._taken:  # a task's whose worker died after writing it
                path.unlink(missing_ok=True)
        return listing(self.root, self.sink)

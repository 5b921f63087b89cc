"""The data-flow engine: typed pins, node specs, graphs, groups, the file format, execution.

Define nodes with :func:`node`, build a :class:`Graph` (or :func:`load` one),
:func:`run` it on an executor and read the :class:`RunResult`::

    @node("demo.scale", category="maths")
    def scale(x: np.ndarray, factor: Annotated[float, Range(0, 10)] = 2.0) -> np.ndarray:
        return x * factor

    g = Graph()
    g.add(numbers, "src"); g.add(scale, "s", {"factor": 3.0})
    g.connect("src.out", "s.x")
    save(g, "g.json"); result = run(load("g.json"), executor="threads")
    result["s.out"]          # one value per item of the source

Execution semantics (details in :mod:`mocapflow.flow.execute`): sources emit
streams of items; a node fires once per set of inputs; single-valued inputs
broadcast; at most ``window`` items are in flight, so pipeline stages overlap;
a failing item marks its node and item and the rest goes on unless
``stop_on_error``; cancellation is per run id, cooperative, effective within a
second for jobs that check ``ctx.cancelled``. Executors (inline, threads —
the default, processes, Dask) are strategies under one scheduler.

Faults: a node may be given a time limit in the graph (``timeout_s``, next to
its settings; ``g.add(fn, "n", timeout_s=5)``, ``mocapflow run --timeout n=5``);
what a node returns is checked against its declared output types; a job whose
worker process died runs again (``run(..., retries=1)``, the default on
processes and Dask). Each ends as a ``failed`` job of one item, with the reason,
and the rest of the run goes on (details in :mod:`mocapflow.flow.execute` and
:mod:`mocapflow.flow.executors`).
"""

from mocapflow.flow.cache import MemoryCache, NoCache
from mocapflow.flow.catalog import Catalog
from mocapflow.flow.context import CancelToken, JobContext
from mocapflow.flow.events import EventStream, RunEvent
from mocapflow.flow.execute import Failure, RunResult
from mocapflow.flow.executors import (DaskExecutor, Executor, InlineExecutor, ProcessExecutor, ThreadExecutor,
                                      make_executor)
from mocapflow.flow.fileformat import dumps, load, loads, save
from mocapflow.flow.graph import Edge, Graph, Group, Node, Problem
from mocapflow.flow.run import Run, active_runs, cancel, run, start
from mocapflow.flow.spec import Choices, Doc, NodeSpec, PinSpec, Range, SettingSpec, node
from mocapflow.flow.types import is_assignable, type_from_name, type_name, value_fits

__all__ = ["MemoryCache", "NoCache", "Catalog", "CancelToken", "JobContext", "EventStream",
           "RunEvent", "Failure", "RunResult", "DaskExecutor", "Executor", "InlineExecutor", "ProcessExecutor",
           "ThreadExecutor", "make_executor", "dumps", "load", "loads", "save", "Edge", "Graph", "Group", "Node",
           "Problem", "Run", "active_runs", "cancel", "run", "start", "Choices", "Doc", "NodeSpec", "PinSpec",
           "Range", "SettingSpec", "node", "is_assignable", "type_from_name", "type_name", "value_fits"]

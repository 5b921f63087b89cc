"""``mocapflow run``: run a saved graph file and print or save its results.

::

    mocapflow run GRAPH.json [--set NODE.SETTING=VALUE ...] [--executor threads|inline|processes|dask]
                  [--scheduler ADDRESS] [--workers N] [--stop-on-error]
                  [--timeout NODE=SECONDS ...] [--retries N]
                  [--import MODULE_OR_FILE.py ...] [--sinks-only] [--output results.json|results.parquet]

The built-in nodes (``mocapflow.nodes``) are loaded; ``--import`` adds a module
of your own nodes, by dotted name or as a ``.py`` file. ``--set`` changes a
setting for this run only (``group/node.setting=value`` inside groups); the
graph file is never written. ``--sinks-only`` keeps only the sinks' results (and
once-only values), not every item's value of the outputs nothing consumes, so that
a run over a whole dataset holds no more in memory at the end than at the start.
Nothing is cached: a result cache lives in memory, and the run's process ends with
the run (so on processes and Dask each item's chain runs as one call, see
:mod:`mocapflow.flow.fusion`).
A progress bar shows on a terminal, plain lines
otherwise; each failure and each warning a node raised (a reader's ``FormatWarning``, once per item
and message) is printed as it happens. A run goes on past a failed item (a file of a dataset that
cannot be read), and at the end the summary lists every failed item with its file and error, then how
the items ended (done, failed, skipped, cancelled: they add up to the items the sources emitted), the
jobs, the warnings, and how many items each sink's result covers; the sinks' results are written also
when some items failed or the run was cancelled (Ctrl-C). ``--output results.json`` writes the results as
JSON; ``--output results.parquet`` writes the rows of the graph's results tables into that folder as a
partitioned Parquet dataset, each Dask task's rows written by its worker, never passing through this
process (:mod:`mocapflow.flow.parts`; a folder per sink, one file per task). The process's heap keeps the memory
a job frees for the next (:mod:`mocapflow.flow.executors.heap`). Exit codes: 0 success, 1 a node failed or
the run was cancelled, 2 invalid graph or arguments.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
import threading
import time
from typing import Any

from mocapflow.atomic import atomic_write
from mocapflow.errors import GraphError, ParameterError
from mocapflow.flow import Catalog, Failure, Graph, Node, RunEvent, load, start
from mocapflow.flow.executors.heap import reuse_freed_memory
from mocapflow.registry import default_registry
from mocapflow.flow.graph import Problem
from mocapflow.flow.plan import make_plan

_DONE = ("finished", "cached", "failed", "skipped", "cancelled")


def apply_settings(graph: Graph, assignments: list[str]) -> None:
    """Apply ``NODE.SETTING=VALUE`` assignments (checked by :meth:`Graph.set`); :class:`GraphError`
    listing every bad one.

    Parameters
    ----------
    graph : Graph
        The graph to change, in place.
    assignments : list of str
        The ``--set`` values, ``NODE.SETTING=VALUE`` (node path, setting name, value as text).

    Raises
    ------
    GraphError
        Listing every malformed assignment, unknown node or setting, or bad value.
    """
    problems = []
    for text in assignments:
        target, eq, value = text.partition("=")
        path, dot, name = target.rpartition(".")
        if not eq or not dot:
            problems.append(Problem(None, None, f"--set {text!r}: expected NODE.SETTING=VALUE"))
            continue
        try:
            graph.set_from_text(path, {name: value})
        except GraphError as exc:
            problems += [Problem(p.node, p.pin, f"--set: {p.message}") for p in exc.problems] or \
                [Problem(path, name, f"--set: {exc}")]
    if problems:
        raise GraphError("invalid --set", problems)


def apply_timeouts(graph: Graph, assignments: list[str]) -> None:
    """Apply ``NODE=SECONDS`` time limits; :class:`GraphError` listing every bad one.

    Parameters
    ----------
    graph : Graph
        The graph to change, in place.
    assignments : list of str
        The ``--timeout`` values, ``NODE=SECONDS`` (node path, a time limit in s).

    Raises
    ------
    GraphError
        Listing every malformed assignment, unknown node or bad time limit.
    """
    from mocapflow.flow.graph import timeout_problem

    problems = []
    for text in assignments:
        path, eq, value = text.rpartition("=")
        try:
            seconds = float(value)
        except ValueError:
            seconds = None
        if not eq or not path or seconds is None:
            problems.append(Problem(None, None, f"--timeout {text!r}: expected NODE=SECONDS"))
            continue
        try:
            node = graph.node_at(path)
        except GraphError as exc:
            problems.append(Problem(path, None, f"--timeout: {exc}"))
            continue
        if not isinstance(node, Node):
            problems.append(Problem(path, None, "--timeout: the node is a group; give one of its nodes"))
        elif timeout_problem(seconds):
            problems.append(Problem(path, None, f"--timeout: {timeout_problem(seconds)}"))
        else:
            node.timeout_s = seconds
    if problems:
        raise GraphError("invalid --timeout", problems)


def to_json(value: Any) -> Any:
    """A JSON-able form of a result value (arrays as lists, failures as objects).

    Parameters
    ----------
    value : object
        A run's output value.

    Returns
    -------
    object
        Lists, dicts with string keys, scalars; a :class:`~mocapflow.flow.Failure` as ``{"failed", "node",
        "item", "source"}``; anything else as its ``repr``.
    """
    if isinstance(value, Failure):
        return {"failed": value.error, "node": value.node, "item": value.item, "source": value.source}
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [to_json(v) for v in value]
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return repr(value)


class Progress:
    """Counts finished jobs from the event stream; draws a rich bar on a terminal, plain lines otherwise.

    ``per_item`` and ``once``: the plan's jobs per item (sources included) and for the run; once the
    sources announce how many items they hold (the ``items`` event), the bar has a total and the
    lines say ``done/total``. Failures and warnings (``log`` events at level ``warning``) are printed
    as they come; a warning once per item and message (a file's header read and its samples' read may
    say the same), counted in ``warnings``."""

    def __init__(self, tty: bool, per_item: int = 0, once: int = 0) -> None:
        self.tty = tty
        self.per_item, self.once = per_item, once
        self.total: int | None = None
        self.counts = dict.fromkeys(_DONE, 0)
        self.warned: set[tuple] = set()
        self.lock = threading.Lock()
        self.last = 0.0
        self.bar = self.task = None
        if tty:
            from rich.progress import BarColumn, Progress as Bar, SpinnerColumn, TextColumn, TimeElapsedColumn

            self.bar = Bar(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(),
                           transient=True)
            self.task = self.bar.add_task("running", total=None)
            self.bar.start()

    def summary(self) -> str:
        """One line: the jobs finished, cached, failed, skipped and cancelled so far."""
        c = self.counts
        return (f"{c['finished']} jobs done, {c['cached']} cached, {c['failed']} failed, "
                f"{c['skipped']} skipped, {c['cancelled']} cancelled")

    @classmethod
    def of(cls, graph: Graph, tty: bool) -> "Progress":
        """The progress of a run of ``graph``: its plan's jobs per item (sources and per-item steps, sinks'
        collects included) and once (once-only functions and sinks' results).

        Parameters
        ----------
        graph : Graph
            The graph about to run (planned here).
        tty : bool
            Draw a bar (stderr is a terminal); else print plain lines.

        Returns
        -------
        Progress

        Raises
        ------
        GraphError
            If the graph cannot run.
        """
        steps = make_plan(graph).steps
        return cls(tty, per_item=sum(s.per_item or s.kind == "source" for s in steps),
                   once=sum(s.kind == "sink" or (s.kind == "function" and not s.per_item) for s in steps))

    def line(self) -> str:
        """The summary, after ``done/total jobs`` when the total is known."""
        if self.total is None:
            return self.summary()
        return f"{sum(self.counts.values())}/{self.total} jobs: {self.summary()}"

    def __call__(self, event: RunEvent) -> None:
        if event.kind == "items" and event.data["total"] is not None and self.per_item:
            with self.lock:
                self.total = event.data["total"] * self.per_item + self.once
                if self.bar is not None:
                    self.bar.update(self.task, total=self.total)
            return
        if event.kind == "log" and event.data.get("level") == "warning":
            with self.lock:
                if (event.item, event.data["message"]) not in self.warned:
                    self.warned.add((event.item, event.data["message"]))
                    self._print(f"warning: {_where(event.node, event.item)}: {event.data['message']}")
            return
        if event.kind not in _DONE:
            return
        with self.lock:
            self.counts[event.kind] += 1
            if event.kind == "failed":
                self._print(f"failed: {_where(event.node, event.item, event.data.get('source'))}: "
                            f"{event.data['error']}")
            if self.bar is not None:
                self.bar.update(self.task, description=self.summary(), completed=sum(self.counts.values()))
            elif time.monotonic() - self.last > 1.0:
                self.last = time.monotonic()
                print(self.line(), flush=True)

    @property
    def warnings(self) -> int:
        """The number of distinct warnings printed (one per item and message)."""
        return len(self.warned)

    def _print(self, text: str) -> None:
        (self.bar.console.print if self.bar is not None else print)(text)

    def close(self) -> None:
        """Stop the terminal's progress bar (nothing without one)."""
        if self.bar is not None:
            self.bar.stop()


def _where(node: str, item: int | None, source: str | None = None) -> str:
    """``node item N (source)``, as the CLI names a job."""
    return node + ("" if item is None else f" item {item}") + ("" if source is None else f" ({source})")


def summary(result: Any, progress: Progress) -> list[str]:
    """The lines said at the end of a run: each failure (one line), then how the items ended, the jobs
    and the warnings, then how many items each sink's result covers.

    Parameters
    ----------
    result : RunResult
        The run's result.
    progress : Progress
        The run's progress, which counted its jobs and warnings.

    Returns
    -------
    list of str
    """
    lines = [f"{len(result.failures)} failed:"] if result.failures else []
    lines += [f"  {_where(f.node, f.item, f.source)}: {f.error.splitlines()[0] if f.error else ''}"
              for f in result.failures]
    ends = ", ".join(f"{result.item_counts[k]} {k}" for k in ("done", "failed", "skipped", "cancelled"))
    warned = progress.warnings
    lines.append(f"{result.status}: {result.items} items ({ends}); {progress.summary()}; "
                 f"{warned} warning{'' if warned == 1 else 's'}")
    lines += [f"  {sink} collected {n} of {result.items} items" for sink, n in result.collected.items()]
    return lines


def run(args: argparse.Namespace) -> int:
    """Run ``mocapflow run GRAPH.json``: run a saved graph, print its outputs and optionally save them as JSON.

    Parameters
    ----------
    args : argparse.Namespace
        ``graph``, ``set``, ``timeout``, ``executor``, ``scheduler``, ``workers``, ``retries``,
        ``stop_on_error``, ``imports``, ``sinks_only`` and ``output`` (``.json``: the results; ``.parquet``: the
        folder of the results tables' rows) as parsed by :func:`add_parser`.

    Returns
    -------
    int
        0 when the run finished, 1 when it failed or was cancelled (Ctrl-C cancels it).
    """
    catalog = Catalog(default_registry())
    for module in args.imports:
        catalog.load_module(module)
    graph = load(args.graph)
    apply_settings(graph, args.set)
    apply_timeouts(graph, args.timeout)
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers must be at least 1, got {args.workers}")
    if args.retries is not None and args.retries < 0:
        raise ParameterError(f"--retries must be at least 0, got {args.retries}")
    parquet = bool(args.output) and args.output.rstrip("/").lower().endswith(".parquet")
    if parquet and Path(args.output).exists() and not Path(args.output).is_dir():
        raise ParameterError(f"--output {args.output!r}: a file is there, not a results folder")
    progress = Progress.of(graph, sys.stdout.isatty())
    reuse_freed_memory()
    handle = start(graph, args.executor, workers=args.workers, scheduler=args.scheduler,
                   cache=False, stop_on_error=args.stop_on_error,
                   on_event=progress, keep_events=False, retries=args.retries, keep_items=not args.sinks_only,
                   output=args.output if parquet else None)
    try:
        while handle.wait(0.2) is None:
            pass
    except KeyboardInterrupt:  # Ctrl-C cancels: the sinks still write what they collected
        handle.cancel()
        while handle.wait(0.2) is None:  # not one join(): an interrupted join may not wait again (3.11)
            pass
    finally:
        progress.close()
    result = handle.result
    print("\n".join(summary(result, progress)))
    for name, value in result.outputs.items():
        shown = to_json(value)
        text = json.dumps(shown)
        print(f"  {name} = {text if len(text) <= 200 else text[:197] + '...'}")
    if parquet:
        print(f"rows written to {args.output} (a partitioned Parquet dataset: "
              f"mocapflow.io.partitioned.read or pyarrow.dataset)")
    elif args.output:
        with atomic_write(args.output, "w") as fh:
            json.dump({"status": result.status, "items": result.items, "item_counts": result.item_counts,
                       "collected": result.collected, "warnings": progress.warnings,
                       "outputs": to_json(result.outputs),
                       "failures": [to_json(f) | {"traceback": f.traceback} for f in result.failures]},
                      fh, indent=2, sort_keys=True)
            fh.write("\n")
    return 0 if result.status == "finished" else 1


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``run`` sub-parser to ``sub`` (the ``mocapflow`` command's sub-parsers).

    Parameters
    ----------
    sub : argparse._SubParsersAction
        What :func:`mocapflow.cli.build_parser` adds the commands to.
    """
    p = sub.add_parser("run", help="run a saved data-flow graph",
                       description="Run a saved data-flow graph file; print or save its results.")
    p.add_argument("graph", metavar="GRAPH.json", help="the graph file (only read)")
    p.add_argument("--set", action="append", default=[], metavar="NODE.SETTING=VALUE",
                   help="change a setting for this run (repeatable; group/node.setting inside groups)")
    p.add_argument("--executor", default="threads", choices=["inline", "threads", "processes", "dask"],
                   help="where jobs run (default: threads, one per CPU)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address (with --executor dask); "
                                                          "without it a local cluster is started")
    p.add_argument("--workers", type=int, help="threads, processes or local Dask workers (default: CPUs)")
    p.add_argument("--stop-on-error", action="store_true", help="cancel the run at the first failure")
    p.add_argument("--timeout", action="append", default=[], metavar="NODE=SECONDS",
                   help="fail a job of NODE that runs longer than SECONDS (repeatable; group/node inside groups)")
    p.add_argument("--retries", type=int, metavar="N",
                   help="run a job whose worker process died again up to N times (processes, dask; default 1)")
    p.add_argument("--import", dest="imports", action="append", default=[], metavar="MODULE",
                   help="import a module of your own nodes (dotted name or .py file; repeatable)")
    p.add_argument("--sinks-only", action="store_true",
                   help="keep only the sinks' results, not every item's values (flat memory over a dataset)")
    p.add_argument("--output", metavar="RESULTS.json|RESULTS.parquet",
                   help="write the results as JSON, or (.parquet) the results tables' rows as a partitioned Parquet "
                        "dataset written by the workers")
    p.set_defaults(func=run)

"""Sink nodes: where data leave a graph (files, tables, figures, memory)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

from mocapflow import io
from mocapflow.analysis.figures import plot_euler
from mocapflow.data.analogs import Analogs
from mocapflow.data.channel import ScalarChannel, VectorChannel
from mocapflow.data.markers import Markers
from mocapflow.data.motion import Motion
from mocapflow.data.params import Params
from mocapflow.data.recording import Recording
from mocapflow.data.table import Table
from mocapflow.errors import ParameterError
from mocapflow.flow import Doc, JobContext, node


def _item_path(pattern: str, item: int | None, name: str = "") -> Path:
    """``pattern`` with ``{item}`` and ``{name}`` filled in."""
    if not pattern:
        raise ParameterError("set the output 'path'")
    try:
        return Path(pattern.format(item=0 if item is None else item, name=name or "motion"))
    except (KeyError, IndexError, ValueError) as exc:
        raise ParameterError(f"path pattern {pattern!r} may use only {{item}} and {{name}}: {exc}") from None


@node("mocapflow.sink.write", category="sinks", title="Write recording")
class WriteRecording:
    """Write each item (a recording, a motion, markers, analogs or a channel) to a file; the format
    follows the extension (BVH, C3D, TRC, MOT, CSV). ``{item}`` and ``{name}`` in the path number or
    name the files. Files are written atomically. The result lists the paths written."""

    def __init__(self, path: Annotated[str, Doc("e.g. out/{name}_{item}.bvh")] = "out/{name}_{item}.bvh"):
        self.pattern = path
        self.written: list[str] = []

    def collect(self, data: Annotated[Recording | Motion | Markers | Analogs | VectorChannel | ScalarChannel,
                                      Doc("one item: a recording, a motion, markers, analogs or a channel")],
                ctx: JobContext) -> None:
        """Write one item's ``data`` to the file the path pattern names for it."""
        if isinstance(data, Recording):
            recording = data
        elif isinstance(data, Motion):
            recording = Recording(motion=data, metadata={"name": data.name})
        elif isinstance(data, Markers):
            recording = Recording(markers=data)
        elif isinstance(data, Analogs):
            recording = Recording(analogs=data)
        else:
            recording = Recording(channels={data.name or "value": data}, metadata={"name": data.name})
        name = Path(str(recording.metadata.get("path", ""))).stem or recording.metadata.get("name", "")
        path = _item_path(self.pattern, ctx.item, name.replace(" ", "_"))
        io.write(recording, path)
        self.written.append(str(path))

    def result(self) -> list:
        """The paths written, in item order."""
        return self.written


@node("mocapflow.sink.table", category="sinks", title="Results table")
class ResultsTable:
    """Append every item's rows (and a sweep's parameters, as columns) to one table, written at
    the end of the stream as CSV, JSON lines or Parquet (by the file's extension), atomically.
    Rows of an item that came from a file (a dataset's) start with its ``source``, the file's path.
    The table is written also when the run failed on some items or was cancelled: it holds the
    items that reached it."""

    def __init__(self, path: Annotated[str, Doc("a .csv, .jsonl or .parquet file; empty: memory only")]
                 = "results.csv"):
        self.path = path
        self.table = Table()

    def collect(self, rows: Annotated[Table, Doc("one item's rows")], ctx: JobContext,
                params: Annotated[Params | None, Doc("a sweep's entry, written as columns")] = None) -> None:
        """Append one item's rows, with the sweep's parameters and the item's ``source`` as columns."""
        columns = dict(params or {})
        if ctx.source is not None and "source" not in rows.columns and "source" not in columns:
            columns = {"source": ctx.source, **columns}
        self.table.extend_table(rows, **columns)

    def result(self) -> Table:
        """The table of every item's rows, written to ``path`` first if one is set."""
        if self.path:
            self.table.write(self.path)
        return self.table

    def part(self) -> Table:
        """The rows collected so far, nothing written: one part of a run's partitioned output, which the
        worker that computed them writes (``run(..., output=...)``, :mod:`mocapflow.flow.parts`)."""
        return self.table


@node("mocapflow.sink.figure", category="sinks", title="Euler-angle figure")
class EulerFigure:
    """Plot one joint's Euler angles (degrees, in the joint's own order) over time (seconds), up to
    three motions overlaid, as in the paper's Figures 3 and 5. Writes PNG or SVG (by extension)
    for the items listed; ``{item}`` in the path numbers them."""

    def __init__(self, path: Annotated[str, Doc("a .png or .svg file; may contain {item}")] = "figure.png",
                 joint: Annotated[str, Doc("joint name; empty = the first")] = "",
                 labels: Annotated[str, Doc("comma-separated legend labels for a, b, c")] = "a,b,c",
                 title: Annotated[str, Doc("the figure's title; empty = the joint and its order")] = "",
                 items: Annotated[str, Doc("which items to draw: 'first', 'all', or numbers '0,3'")] = "first"):
        self.path, self.joint, self.title = path, joint, title
        self.labels = [t.strip() for t in labels.split(",")]
        self.items = items.strip()
        self.written: list[str] = []

    def _wanted(self, item: int | None) -> bool:
        i = 0 if item is None else item
        if self.items == "all":
            return True
        if self.items == "first":
            return i == 0
        try:
            return i in {int(t) for t in self.items.split(",") if t.strip()}
        except ValueError:
            raise ParameterError(f"Euler-angle figure: items must be 'first', 'all' or numbers, got "
                                 f"{self.items!r}") from None

    def collect(self, a: Annotated[Motion, Doc("the first motion; its joint is drawn")], ctx: JobContext,
                b: Annotated[Motion | None, Doc("a second motion, overlaid")] = None,
                c: Annotated[Motion | None, Doc("a third motion, overlaid")] = None) -> None:
        """Draw the figure of one item if ``items`` asks for it: the joint of ``a`` in ``a``, ``b`` and ``c``."""
        if not self._wanted(ctx.item):
            return
        j = a.skeleton.index(self.joint or 0)
        signals = {}
        for k, m in enumerate((a, b, c)):
            if m is not None:
                label = self.labels[k] if k < len(self.labels) and self.labels[k] else f"signal {k + 1}"
                signals[label] = m.rotations[m.skeleton.index(a.skeleton.names[j])]
        title = self.title or f"{a.skeleton.names[j]} ({a.skeleton.orders[j]})"
        path = _item_path(self.path, ctx.item, a.name)
        plot_euler(signals, a.rate, a.skeleton.orders[j], path, title=title, start_s=a.start)
        self.written.append(str(path))

    def result(self) -> list:
        """The paths of the figures written."""
        return self.written


@node("mocapflow.sink.collect", category="sinks", title="Collect")
class Collect:
    """Keep every item's value in memory; the result is the list (for the Python API)."""

    def __init__(self) -> None:
        self.values: list = []

    def collect(self, value: Annotated[Any, Doc("one item's value, of any type")]) -> None:
        """Keep one item's value."""
        self.values.append(value)

    def result(self) -> list:
        """Every item's value, in the order they came."""
        return self.values

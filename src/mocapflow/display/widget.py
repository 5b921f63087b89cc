"""Interactive views in notebooks: the workbench's own 3D player, time plots and graph drawing, inline.

:func:`show` returns a widget that a notebook displays as the workbench draws: a
:class:`~mocapflow.data.motion.Motion`, :class:`~mocapflow.data.markers.Markers` or
:class:`~mocapflow.data.recording.Recording` (also a channel or analogs, as plots only) in the 3D player
(three.js) beside a time plot (uPlot), both on one time cursor; a :class:`~mocapflow.flow.graph.Graph`
read-only (React Flow), with the per-node states of a run (``result=``). The front end is not a copy:
``web/src/widget/index.tsx`` imports the editor's own ``views/Player3D``, ``views/TimePlot``,
``NodeView``, ``hooks/useFlowProjection`` and ``runStore`` and is built by Vite (``web/vite.widget.config.ts``,
``make widget``) into ``static/widget.js`` and ``static/widget.css`` beside this module (package data, built,
not committed, like the editor in ``mocapflow/server/static``; in the wheel and the sdist).

What a saved notebook keeps: anywidget syncs a widget's ``_esm`` (its front-end code) as a trait, and a
notebook saved with its widgets' state (nbclient's and ``jupyter nbconvert --execute``'s default) stores
every trait of every widget, so the 1.5 MB bundle and a recording's samples were stored once per output
(notebook 01 grew from 6 KB to 9 MB). So the synced ``_esm`` is ``loader.js`` (under 2 KB), which asks the
kernel for the bundle by an anywidget command (``_code``, once per page and bundle version, keyed by
``_bundle``, its SHA-256) and the bundle asks for its data (``_payload``: ``previews`` or ``graph``, plain
Python traits, asked again when ``_revision`` changes). A saved notebook keeps the small traits and,
beside each widget view, a PNG of it (:mod:`mocapflow.display.still`) that pages without a kernel (the
docs, nbviewer, GitHub) show, and so does JupyterLab for a reopened notebook (its widgets are not in the new
kernel); the live view needs its kernel, which is where its data is anyway (running the cell again).

Why anywidget: it is the front-end standard for Jupyter widgets today (the "AnyWidget Front-End Module"
spec): a widget is one ES module with a ``render({model, el})`` function, shipped as a file in the Python
package, and the same file runs in JupyterLab, Notebook 7, VS Code, Colab and marimo without a
JupyterLab extension to build, version and install per host (what a classic ``ipywidgets`` custom widget
needs). The state is plain traitlets synced over the Jupyter comm, so the payload can be checked from
Python. It is an optional dependency (``pip install "mocapflow[notebook]"``); without it :func:`show`
raises a one-line :class:`~mocapflow.errors.MocapflowError` and everything else works.

What is sent is the workbench's own preview payload: :func:`mocapflow.display.previews.preview`, the
function behind the server's ``GET /api/runs/{id}/preview`` (``docs/web-api.md``), called here directly
(no server runs). Long recordings are downsampled as the server does it (``max_points`` kept frames, gaps kept), and samples are rounded to 6 significant digits,
which halves the JSON for no visible difference. A graph sends its file-format document
(:func:`mocapflow.flow.fileformat.to_dict`), the specs of the node types it uses (as ``GET /api/catalog``
lists them), its problems and, after a run, for every node how many jobs ended in each state (one entry
per node and state, so the payload does not grow with the items of a long run).

Traits: ``view`` (``"timed"`` or ``"graph"``), ``previews`` and ``labels`` (one preview per track),
``graph``, ``height`` (pixels) and ``time``, the shared time cursor in seconds, both ways: moving the
cursor in the browser sets ``widget.time``; setting ``widget.time`` from Python moves the views.
``previews`` and ``graph`` go to the browser by the ``_payload`` command, the others are synced.
"""

from __future__ import annotations

import base64
import hashlib
import math
from pathlib import Path
from typing import Any

from mocapflow.errors import MocapflowError, ParameterError

__all__ = ["show", "timed_payload", "graph_payload", "STATIC", "LOADER", "MAX_POINTS"]

STATIC = Path(__file__).resolve().parent / "static"
"""The built front end: ``widget.js`` (the ES module) and ``widget.css``."""
LOADER = Path(__file__).resolve().parent / "loader.js"
"""The widget's ``_esm``: the small module that fetches the built front end from the kernel."""

MAX_POINTS = 1000
"""Frames kept of a long recording by default (the workbench asks for 2000; a notebook stores its widgets'
state, so it keeps half)."""

_ENDINGS = ("finished", "cached", "failed", "skipped", "cancelled")
_ERROR_CHARS = 4000
_widget_class: Any = None


def _rounded(value: Any, sampled: bool = False) -> Any:
    """``value`` (a JSON-able payload) with every float of its lists (the samples) rounded to 6 significant
    digits; single numbers (rate, start) are kept as they are."""
    if isinstance(value, float):
        return value if not sampled else float(f"{value:.6g}") if math.isfinite(value) else None
    if isinstance(value, list):
        return [_rounded(v, True) for v in value]
    if isinstance(value, dict):
        return {k: _rounded(v, sampled) for k, v in value.items()}
    return value


def _label(obj: Any) -> str:
    from mocapflow.data.recording import Recording

    if isinstance(obj, Recording):
        return Path(obj.path).name if obj.path else "recording"
    return str(getattr(obj, "name", "") or type(obj).__name__.lower())


def timed_payload(obj: Any, *, max_points: int = MAX_POINTS) -> dict:
    """``{"previews", "labels", "views"}`` of a motion, marker set, recording, channel or analogs: the
    workbench's preview payload (``kind`` ``motion``, ``markers`` or ``channels``) and the views it opens
    in (``["player", "plot"]`` for what has positions, ``["plot"]`` for signals).

    Parameters
    ----------
    obj : Motion, Markers, Recording, Channel or Analogs
        What to show.
    max_points : int, keyword-only
        At most this many frames (samples) are kept, evenly spaced, first and last included, gaps kept.

    Raises
    ------
    ParameterError
        If ``obj`` is none of these, a recording holds nothing to draw, or ``max_points < 2``.
    """
    from mocapflow.data.analogs import Analogs
    from mocapflow.data.channel import Channel
    from mocapflow.data.markers import Markers
    from mocapflow.data.motion import Motion
    from mocapflow.data.recording import Recording

    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 2:
        raise ParameterError(f"max_points must be an integer of at least 2; got {max_points!r}")
    if not isinstance(obj, (Motion, Markers, Recording, Channel, Analogs)):
        raise ParameterError(f"mocapflow.show takes a Motion, Markers, Recording, channel, Analogs, Events or Graph; "
                             f"got {type(obj).__name__}")
    from mocapflow.display.previews import preview

    pv = preview(obj, max_points)
    if pv["kind"] not in ("motion", "markers", "channels"):
        raise ParameterError(f"nothing to show: this {type(obj).__name__} holds no motion, markers or signals")
    views = ["player", "plot"] if pv["kind"] in ("motion", "markers") else ["plot"]
    return {"previews": [_rounded(pv)], "labels": [_label(obj)], "views": views}


def _nodes_specs(graph, prefix: str, specs: dict, leaves: list) -> None:
    from mocapflow.flow.graph import Group

    for node_id, node in graph.nodes.items():
        if isinstance(node, Group):
            _nodes_specs(node.graph, f"{prefix}{node_id}/", specs, leaves)
            continue
        leaves.append(prefix + node_id)
        if node.spec is not None and node.type not in specs:
            specs[node.type] = node.spec.to_dict(graph.registry)


def run_states(result) -> dict[str, dict]:
    """For each node path of a run: ``{"per_item", "counts", "once", "error"}``: how many of its items'
    jobs ended last in each state (``finished``, ``cached``, ``failed``, ``skipped``, ``cancelled``),
    whether it fired per item, how its once-only job ended (a once-only node, or a per-item sink's
    result; ``None`` if it has none) and the first failure's message."""
    last: dict[str, dict] = {}
    errors: dict[str, str] = {}
    for e in result.events:
        if e.node is None or e.kind not in _ENDINGS:
            continue
        last.setdefault(e.node, {})[e.item] = e.kind
        if e.kind == "failed" and e.node not in errors:
            errors[e.node] = str((e.data or {}).get("error", "failed"))[:_ERROR_CHARS]
    out = {}
    for node, items in last.items():
        counts = {k: 0 for k in _ENDINGS}
        for item, kind in items.items():
            if item is not None:
                counts[kind] += 1
        out[node] = {"per_item": any(item is not None for item in items), "counts": counts,
                     "once": items.get(None), "error": errors.get(node)}
    return out


def graph_payload(graph, *, result=None) -> dict:
    """The ``graph`` trait of :func:`show` for a graph: ``{"doc", "specs", "problems", "leaves", "run"}``.

    ``doc`` is the graph's file-format document, ``specs`` the specs of the node types it uses (as the
    catalog lists them), ``problems`` what :meth:`~mocapflow.flow.graph.Graph.validate` finds, ``leaves`` the
    paths of its nodes (inside groups too); ``run`` is ``None`` or, for a
    :class:`~mocapflow.flow.execute.RunResult`, ``{"run_id", "status", "items", "states"}`` with
    :func:`run_states`.

    Parameters
    ----------
    graph : Graph
        The graph to draw.
    result : RunResult, optional, keyword-only
        A run of it, whose per-node states the drawing shows.

    Returns
    -------
    dict

    Raises
    ------
    ParameterError
        If ``result`` is given and is not a run result.
    """
    from mocapflow.flow import fileformat
    from mocapflow.flow.execute import RunResult

    if result is not None and not isinstance(result, RunResult):
        raise ParameterError(f"result must be the RunResult of a run of this graph; got {type(result).__name__}")
    specs: dict[str, dict] = {}
    leaves: list[str] = []
    _nodes_specs(graph, "", specs, leaves)
    problems = [{"node": p.node, "pin": p.pin, "message": p.message} for p in graph.validate()]
    run = None
    if result is not None:
        run = {"run_id": result.run_id, "status": result.status, "items": result.items,
               "states": run_states(result)}
    return {"doc": fileformat.to_dict(graph), "specs": list(specs.values()), "problems": problems,
            "leaves": leaves, "run": run}


def widget_class():
    """The widget class (an ``anywidget.AnyWidget``), made on first use.

    Raises
    ------
    MocapflowError
        If anywidget is not installed, or the front end was not built.
    """
    global _widget_class
    if _widget_class is not None:
        return _widget_class
    try:
        import anywidget
        import anywidget.experimental
        import traitlets
    except ImportError:
        raise MocapflowError('mocapflow.show needs anywidget: pip install "mocapflow[notebook]"') from None
    esm, css = STATIC / "widget.js", STATIC / "widget.css"
    if not esm.is_file():
        raise MocapflowError(f"the notebook widget is not built ({esm} is missing): run 'make widget'")
    code = [esm.read_bytes(), css.read_bytes() if css.is_file() else b""]
    version = hashlib.sha256(b"\0".join(code)).hexdigest()[:16]

    class MocapflowWidget(anywidget.AnyWidget):
        """The workbench's player and time plot, or its graph drawing, in a notebook (see :func:`show`)."""

        _esm = LOADER
        _bundle = traitlets.Unicode(version).tag(sync=True)
        _revision = traitlets.Int(0).tag(sync=True)
        view = traitlets.Unicode("timed").tag(sync=True)
        previews = traitlets.List([])
        labels = traitlets.List([]).tag(sync=True)
        views = traitlets.List([]).tag(sync=True)
        graph = traitlets.Dict({})
        height = traitlets.Int(360).tag(sync=True)
        time = traitlets.Float(0.0).tag(sync=True)

        @traitlets.observe("previews", "graph")
        def _changed(self, change) -> None:
            self._revision += 1

        @anywidget.experimental.command
        def _code(self, msg, buffers):
            """The built front end, asked for by ``loader.js``: its version, and the module and CSS as bytes."""
            return {"version": version}, code

        @anywidget.experimental.command
        def _payload(self, msg, buffers):
            """What the views draw: ``{"previews", "graph"}``."""
            return {"previews": self.previews, "graph": self.graph}, []

        def _repr_mimebundle_(self, **kwargs):
            """anywidget's widget view, with the PNG of :mod:`mocapflow.display.still` beside it (``image/png``)."""
            bundle = super()._repr_mimebundle_(**kwargs)
            if bundle is None:
                return None
            data, metadata = bundle
            from mocapflow.display import still

            image = still.graph_png(self.graph) if self.view == "graph" else still.timed_png(self.previews, self.labels)
            data["image/png"] = base64.b64encode(image).decode("ascii")
            return data, metadata

        def __repr__(self) -> str:
            if self.view == "graph":
                doc = self.graph.get("doc", {})
                return f"MocapflowWidget(graph {doc.get('name', '')!r}, {len(doc.get('nodes', {}))} nodes)"
            return f"MocapflowWidget({', '.join(self.labels)}: {', '.join(self.views)}, t={self.time:g} s)"

    _widget_class = MocapflowWidget
    return _widget_class


def show(obj: Any, *, result=None, max_points: int = MAX_POINTS, height: int = 360):
    """An interactive view of ``obj`` for a notebook (displayed when it is a cell's value).

    Parameters
    ----------
    obj : Motion, Markers, Recording, Channel, Analogs, Events or Graph
        A motion or marker set (or a recording holding one) opens the 3D player beside a time plot on one
        time cursor; a channel or analogs a time plot; a graph is drawn read-only (nodes, wires, titles);
        events (instants, nothing to play) their table of ``time_s, side, event`` with a summary.
    result : RunResult, optional, keyword-only
        For a graph: the result of a run of it, whose per-node states the nodes show.
    max_points : int, keyword-only
        At most this many frames are sent (evenly spaced, first and last kept), default 1000.
    height : int, keyword-only
        Height of the view in pixels (120 to 2000).

    Returns
    -------
    MocapflowWidget or IPython.display.HTML
        An ``anywidget.AnyWidget``; ``widget.time`` is the time cursor (seconds), synced both ways. For
        events, an ``IPython.display.HTML`` of their table (:func:`mocapflow.display.html`).

    Raises
    ------
    ParameterError
        If ``obj`` cannot be shown, ``result`` is given for something else than a graph or is not a run
        result, or ``height`` is out of range.
    MocapflowError
        If anywidget is not installed (``pip install "mocapflow[notebook]"``).
    """
    from mocapflow.data.events import Events
    from mocapflow.flow.execute import RunResult
    from mocapflow.flow.graph import Graph

    if isinstance(height, bool) or not isinstance(height, int) or not 120 <= height <= 2000:
        raise ParameterError(f"height must be an integer number of pixels from 120 to 2000; got {height!r}")
    if isinstance(obj, RunResult):
        raise ParameterError("a RunResult does not hold its graph: mocapflow.show(graph, result=result)")
    if isinstance(obj, Events):
        if result is not None:
            raise ParameterError("result= is for a graph's run; got events")
        try:
            from IPython.display import HTML
        except ImportError:
            raise MocapflowError('mocapflow.show needs IPython: pip install "mocapflow[notebook]"') from None
        from mocapflow.display.render import html

        return HTML(html(obj))
    if isinstance(obj, Graph):
        payload = {"view": "graph", "graph": graph_payload(obj, result=result)}
    else:
        if result is not None:
            raise ParameterError(f"result= is for a graph's run; got a {type(obj).__name__}")
        payload = {"view": "timed", **timed_payload(obj, max_points=max_points)}
    cls = widget_class()
    widget = cls(height=height, **payload)
    if payload["view"] == "timed":
        t = payload["previews"][0].get("t") or [0.0]
        widget.time = float(t[0] or 0.0)
    return widget

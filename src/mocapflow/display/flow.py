"""Notebook display of data-flow graphs and run results.

A :class:`~mocapflow.flow.graph.Graph` shows its nodes (id, type, settings), its wiring and the
problems :meth:`~mocapflow.flow.graph.Graph.validate` finds, with a static drawing: nodes in
columns by their depth from the sources (longest path), edges as lines, as inline SVG written
here (a graph of the paper has ~30 nodes: no layout library is needed for a read-only picture;
the editor of ``mocapflow serve`` is the interactive view). A
:class:`~mocapflow.flow.execute.RunResult` shows its status, item count, per-node states from
its events (finished, cached, failed, skipped, cancelled, per item), its outputs (type and size
of each) and its failures.
"""

from __future__ import annotations

import html as _html
from collections import Counter, defaultdict

from mocapflow.display.render import summary_html, table_rows_html
from mocapflow.display.summary import Summary

__all__ = ["graph_summary", "graph_html", "graph_svg", "layers", "run_summary", "run_html", "node_states"]

_STATES = ("finished", "cached", "failed", "skipped", "cancelled")


def _esc(text: object) -> str:
    return _html.escape(str(text), quote=True)


def _settings_text(settings: dict, width: int = 60) -> str:
    text = ", ".join(f"{k}={v!r}" for k, v in settings.items())
    return text if len(text) <= width else text[: width - 1] + "…"


def _type_of(node) -> str:
    from mocapflow.flow.graph import Group

    if isinstance(node, Group):
        return f"group of {len(node.graph.nodes)}"
    return node.type + ("" if node.spec is not None else " (not installed)")


def layers(graph) -> dict[str, int]:
    """Column of each top-level node: 0 for nodes without inputs, else 1 + the deepest upstream
    node's column (edges that would close a cycle are ignored).

    Parameters
    ----------
    graph : Graph
        Anything with ``nodes`` (ids) and ``edges`` (with ``src`` and ``dst`` node ids).

    Returns
    -------
    dict of str to int
        Node id -> column.
    """
    ins: dict[str, set[str]] = defaultdict(set)
    for e in graph.edges:
        if e.src in graph.nodes and e.dst in graph.nodes:
            ins[e.dst].add(e.src)
    depth: dict[str, int] = {}
    visiting: set[str] = set()

    def visit(n: str) -> int:
        if n in depth:
            return depth[n]
        if n in visiting:
            return 0
        visiting.add(n)
        d = 1 + max((visit(m) for m in ins[n]), default=-1)
        visiting.discard(n)
        depth[n] = d
        return d

    for n in graph.nodes:
        visit(n)
    return depth


def graph_summary(graph) -> Summary:
    """Facts about ``graph``: counts, sources, sinks, problems.

    Parameters
    ----------
    graph : Graph
        The graph (not run).

    Returns
    -------
    Summary
    """
    problems = graph.validate()
    s = Summary(f"Graph{' · ' + graph.name if graph.name else ''} · {len(graph.nodes)} nodes, "
                f"{len(graph.edges)} edges")
    fed = {e.dst for e in graph.edges}
    feeding = {e.src for e in graph.edges}
    s.rows.append(("inputs from", ", ".join(n for n in graph.nodes if n not in fed) or "—"))
    s.rows.append(("ends", ", ".join(n for n in graph.nodes if n not in feeding) or "—"))
    s.rows.append(("problems", "none" if not problems else "; ".join(str(p) for p in problems[:5])
                   + (f" … and {len(problems) - 5} more" if len(problems) > 5 else "")))
    return s


def graph_svg(graph, *, states: dict[str, str] | None = None) -> str:
    """A read-only drawing of ``graph`` as an SVG element: one column per :func:`layers` depth, boxes
    labelled with the node id and type, a line per edge.

    Parameters
    ----------
    graph : Graph
        The graph.
    states : dict of str to str, optional, keyword-only
        Node id -> how it ended (``finished``, ``failed``, ...), which colours its box.

    Returns
    -------
    str
        An ``<svg>`` element.
    """
    depth = layers(graph)
    columns: dict[int, list[str]] = defaultdict(list)
    for n in graph.nodes:
        columns[depth[n]].append(n)
    bw, bh, gx, gy = 150, 34, 46, 12
    pos = {}
    for c, ids in columns.items():
        for r, n in enumerate(ids):
            pos[n] = (8 + c * (bw + gx), 8 + r * (bh + gy))
    width = 16 + (max(columns, default=0) + 1) * (bw + gx) - gx
    height = 16 + max((len(v) for v in columns.values()), default=0) * (bh + gy) - gy
    fill = {"finished": "#d9f2dc", "cached": "#dde8f7", "failed": "#f8d7d7", "skipped": "#eeeeee",
            "cancelled": "#f7ecd0"}
    height = max(height, 20)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" width="{width}" '
           f'height="{height}" font-family="system-ui,sans-serif" font-size="10" '
           f'style="display:block;margin-top:6px;max-width:100%;height:auto">']
    for e in graph.edges:
        if e.src in pos and e.dst in pos:
            (x1, y1), (x2, y2) = pos[e.src], pos[e.dst]
            out.append(f'<line x1="{x1 + bw}" y1="{y1 + bh / 2}" x2="{x2}" y2="{y2 + bh / 2}" '
                       f'stroke="#8a929c" stroke-width="1"><title>{_esc(e)}</title></line>')
    for n, (x, y) in pos.items():
        node = graph.nodes[n]
        colour = fill.get((states or {}).get(n, ""), "#ffffff")
        kind = _type_of(node)
        out.append(f'<g><title>{_esc(n)}: {_esc(kind)}</title>'
                   f'<rect x="{x}" y="{y}" width="{bw}" height="{bh}" rx="4" fill="{colour}" stroke="#6b7480"/>'
                   f'<text x="{x + 6}" y="{y + 14}" font-weight="600">{_esc(_clip(n, 24))}</text>'
                   f'<text x="{x + 6}" y="{y + 27}" fill="#555">{_esc(_clip(kind, 28))}</text></g>')
    out.append("</svg>")
    return "".join(out)


def _clip(text: str, n: int) -> str:
    return text if len(text) <= n else text[: n - 1] + "…"


def graph_html(graph) -> str:
    """The notebook HTML of a graph: summary, drawing, and a table of its nodes.

    Parameters
    ----------
    graph : Graph
        The graph.

    Returns
    -------
    str
    """
    rows = [{"node": n, "type": _type_of(node), "label": getattr(node, "label", ""),
             "settings": _settings_text(getattr(node, "settings", {}) or {})} for n, node in graph.nodes.items()]
    return summary_html(graph_summary(graph), extra=graph_svg(graph)
                        + table_rows_html(["node", "type", "label", "settings"], rows))


def node_states(result) -> dict[str, Counter]:
    """For each node of a run, how many of its jobs ended in each state (``finished``, ``cached``,
    ``failed``, ``skipped``, ``cancelled``), from the run's events.

    Parameters
    ----------
    result : RunResult
        What :func:`mocapflow.flow.run` returned.

    Returns
    -------
    dict of str to Counter
        Node path -> state -> jobs.
    """
    out: dict[str, Counter] = defaultdict(Counter)
    for e in result.events:
        if e.kind in _STATES and e.node is not None:
            out[e.node][e.kind] += 1
    return dict(out)


def _value_text(value) -> str:
    from mocapflow.flow.execute import Failure

    if isinstance(value, Failure):
        return f"not produced: {value}"
    if isinstance(value, list):
        kinds = Counter(type(v).__name__ for v in value)
        return f"{len(value)} items: " + ", ".join(f"{k} × {c}" for k, c in kinds.items())
    text = repr(value)
    return text if len(text) <= 90 else text[:89] + "…"


def run_summary(result) -> Summary:
    """Facts about a run result: status, items, failures, outputs.

    Parameters
    ----------
    result : RunResult
        What :func:`mocapflow.flow.run` returned.

    Returns
    -------
    Summary
    """
    s = Summary(f"Run {result.run_id} · {result.status}")
    s.rows.append(("items", str(result.items)))
    s.rows.append(("failures", str(len(result.failures))))
    for name, value in result.outputs.items():
        s.rows.append((name, _value_text(value)))
    return s


def run_html(result) -> str:
    """The notebook HTML of a run result: summary, per-node states and the failures.

    Parameters
    ----------
    result : RunResult
        What :func:`mocapflow.flow.run` returned.

    Returns
    -------
    str
    """
    states = node_states(result)
    rows = [{"node": n, **{k: c.get(k, 0) for k in _STATES}} for n, c in sorted(states.items())]
    extra = table_rows_html(["node", *_STATES], rows)
    if result.failures:
        extra += table_rows_html(["node", "item", "error"],
                                 [{"node": f.node, "item": f.item, "error": f.error} for f in result.failures])
    return summary_html(run_summary(result), extra=extra)

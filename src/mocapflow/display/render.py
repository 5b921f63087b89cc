"""HTML for notebooks: a summary table, the time plot inlined as a base64 PNG, a table's rows.

:func:`html` is what the data classes' ``_repr_html_`` hooks return; :func:`png` gives the plot
alone (bytes, or ``None`` for an object that is not a time series); :func:`summary_text` the
same facts as plain text. The markup is a self-contained ``<div>`` with inline styles only
(no scripts, no external files), so it shows the same in JupyterLab, Notebook 7, VS Code and
in a notebook exported to HTML; every text from the data is escaped.
"""

from __future__ import annotations

import base64
import html as _html
import math

from mocapflow.display.figures import plot_png, series
from mocapflow.display.summary import MAX_NAMES, Summary, summarize

__all__ = ["html", "png", "summary_text", "table_rows_html", "MAX_ROWS"]

MAX_ROWS = 20
"""Rows of a :class:`~mocapflow.data.table.Table` shown at most (first 15 and last 5)."""

_BOX = ("font-family:var(--jp-ui-font-family,system-ui,sans-serif);font-size:12px;line-height:1.35;"
        "border:1px solid #c8ccd2;border-radius:4px;padding:6px 8px;display:inline-block;max-width:100%")
_KEY = "text-align:left;padding:1px 10px 1px 0;color:#555;font-weight:normal;vertical-align:top;white-space:nowrap"
_VAL = "text-align:left;padding:1px 0;vertical-align:top"


def _esc(text: object) -> str:
    return _html.escape(str(text), quote=True)


def names_text(names: list[str]) -> str:
    """``names`` joined with commas, at most :data:`MAX_NAMES` of them and ``… and N more``."""
    shown = ", ".join(names[:MAX_NAMES])
    return shown + (f" … and {len(names) - MAX_NAMES} more" if len(names) > MAX_NAMES else "")


def summary_html(s: Summary, *, extra: str = "", image: bytes | None = None) -> str:
    """The HTML box of a :class:`Summary`, with ``extra`` markup and a PNG ``image`` under it."""
    rows = [(k, _esc(v)) for k, v in s.rows]
    rows += [(f"{label} ({len(items)})", _esc(names_text(items))) for label, items in s.names]
    body = "".join(f'<tr><th style="{_KEY}">{_esc(k)}</th><td style="{_VAL}">{v}</td></tr>' for k, v in rows)
    parts = [f'<div class="mocapflow-repr" style="{_BOX}">',
             f'<div style="font-weight:600;margin-bottom:3px">{_esc(s.title)}</div>',
             f'<table style="border-collapse:collapse;margin:0">{body}</table>' if body else "", extra]
    if image is not None:
        data = base64.b64encode(image).decode("ascii")
        parts.append(f'<img alt="time plot" style="display:block;margin-top:4px" '
                     f'src="data:image/png;base64,{data}"/>')
    parts.append("</div>")
    return "".join(parts)


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.6g}"
    return str(value)


def table_rows_html(columns: list[str], rows: list[dict]) -> str:
    """An HTML table of ``rows`` under ``columns``: all rows up to :data:`MAX_ROWS`, else the first 15, a
    row saying how many are left out, and the last 5. Numbers right-aligned, 6 digits.

    Parameters
    ----------
    columns : list of str
        The column names, in order (the keys read from each row).
    rows : list of dict
        The rows; a missing key is an empty cell.

    Returns
    -------
    str
        A ``<table>`` element (``""`` without columns).
    """
    if not columns:
        return ""
    if len(rows) > MAX_ROWS:
        shown = [*rows[:15], None, *rows[-5:]]
    else:
        shown = list(rows)
    th = "".join(f'<th style="text-align:left;padding:1px 6px;border-bottom:1px solid #c8ccd2">{_esc(c)}</th>'
                 for c in columns)
    out = [f'<table style="border-collapse:collapse;margin-top:4px;font-variant-numeric:tabular-nums">'
           f"<thead><tr>{th}</tr></thead><tbody>"]
    for row in shown:
        if row is None:
            out.append(f'<tr><td colspan="{len(columns)}" style="padding:1px 6px;color:#777">… '
                       f"{len(rows) - 20} more rows …</td></tr>")
            continue
        tds = []
        for c in columns:
            v = row.get(c)
            align = "right" if isinstance(v, (int, float)) and not isinstance(v, bool) else "left"
            tds.append(f'<td style="text-align:{align};padding:1px 6px">{_esc(_cell(v))}</td>')
        out.append(f"<tr>{''.join(tds)}</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def png(obj) -> bytes | None:
    """The small time plot of ``obj`` as PNG bytes.

    Parameters
    ----------
    obj : object
        Any of the types :func:`html` takes.

    Returns
    -------
    bytes or None
        The PNG; ``None`` when ``obj`` is not a time series (a table, events, a lazy recording not loaded
        yet, fewer than 2 samples).
    """
    s = series(obj)
    return None if s is None else plot_png(s)


def _flow_kind(obj) -> str | None:
    from mocapflow.flow.execute import RunResult
    from mocapflow.flow.graph import Graph

    if isinstance(obj, Graph):
        return "graph"
    if isinstance(obj, RunResult):
        return "run"
    return None


def html(obj) -> str:
    """The notebook HTML of a recording, motion, markers, analogs, channel, events, table, graph or run
    result (the ``_repr_html_`` of those types).

    Parameters
    ----------
    obj : Recording, Motion, Markers, Analogs, Channel, Events, Table, Graph or RunResult
        What to show.

    Returns
    -------
    str
        Self-contained HTML: the summary table and, for a time series, its plot inlined as a PNG.

    Raises
    ------
    ParameterError
        For anything else.
    """
    from mocapflow.data.events import Events
    from mocapflow.data.table import Table

    kind = _flow_kind(obj)
    if kind is not None:
        from mocapflow.display import flow

        return flow.graph_html(obj) if kind == "graph" else flow.run_html(obj)
    s = summarize(obj)
    if isinstance(obj, Table):
        return summary_html(s, extra=table_rows_html(obj.columns, obj.rows))
    if isinstance(obj, Events):
        from mocapflow.display.previews import preview

        table = preview(obj)     # the workbench's events table: time_s, side, event
        return summary_html(s, extra=table_rows_html(table["columns"], table["rows"]))
    return summary_html(s, image=png(obj))


def summary_text(obj) -> str:
    """The facts of :func:`html` as plain text, one per line (for a terminal or a log).

    Parameters
    ----------
    obj : object
        Any of the types :func:`html` takes.

    Returns
    -------
    str
        The title line, then ``key: value`` lines.
    """
    kind = _flow_kind(obj)
    if kind is not None:
        from mocapflow.display import flow

        s = flow.graph_summary(obj) if kind == "graph" else flow.run_summary(obj)
    else:
        s = summarize(obj)
    lines = [s.title] + [f"  {k}: {v}" for k, v in s.rows]
    lines += [f"  {label} ({len(items)}): {names_text(items)}" for label, items in s.names]
    return "\n".join(lines)

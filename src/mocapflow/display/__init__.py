"""Rich display of mocapflow objects in notebooks (Jupyter, VS Code): HTML summaries and small plots.

The data classes only hook in (``def _repr_html_(self): from mocapflow.display import html; return
html(self)``); what is shown is decided here, one concept per module:

- :mod:`mocapflow.display.summary`: the facts about an object, as a ``Summary`` (title, labelled rows, names)
  (sizes, rate, duration, up axis, gaps, joints or labels);
- :mod:`mocapflow.display.figures`: a small static time plot (matplotlib, Agg canvas, PNG),
  for objects that are time series;
- :mod:`mocapflow.display.render`: the HTML: a summary table, the plot inlined as base64 PNG,
  and the rows of a :class:`~mocapflow.data.table.Table`;
- :mod:`mocapflow.display.flow`: graphs and run results (nodes, edges, per-node states,
  outputs, failures).
- :mod:`mocapflow.display.previews`: values reduced to what the workbench's views draw, as JSON (what the
  server sends the editor, and the widget sends its views);
- :mod:`mocapflow.display.widget`: :func:`show`, the interactive views (an anywidget of the workbench's
  own 3D player, time plot and graph drawing; ``mocapflow.show`` is this function).

>>> import numpy as np
>>> from mocapflow.data import ScalarChannel
>>> from mocapflow.display import html
>>> "<table" in html(ScalarChannel(np.sin(np.arange(50) / 5), rate=100, name="s"))
True

Graphs and run results (``mocapflow.flow``) can also be shown through IPython's own registry of
formatters: ``%load_ext mocapflow.display`` in a notebook (or :func:`register_ipython`) registers
:func:`html` for them, the same HTML as a ``_repr_html_`` method gives; importing this package inside
a running IPython does it too.
"""

from __future__ import annotations

from mocapflow.display.render import html, png, summary_text
from mocapflow.display.widget import show

__all__ = ["html", "png", "summary_text", "register_ipython", "show"]


def register_ipython() -> bool:
    """Register :func:`html` as the ``text/html`` formatter of :class:`~mocapflow.flow.graph.Graph` and
    :class:`~mocapflow.flow.execute.RunResult` in the running IPython shell; ``False`` outside IPython."""
    import sys

    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None and hasattr(ipython, "get_ipython") else None
    if shell is None:
        return False
    formatter = shell.display_formatter.formatters["text/html"]
    for name in ("mocapflow.flow.graph.Graph", "mocapflow.flow.execute.RunResult"):
        module, _, cls = name.rpartition(".")
        formatter.for_type_by_name(module, cls, html)
    return True


def load_ipython_extension(ipython) -> None:
    """``%load_ext mocapflow.display``: register the formatters of :func:`register_ipython`."""
    register_ipython()


register_ipython()

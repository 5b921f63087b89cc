"""Rich display of mocapflow objects in notebooks (Jupyter, VS Code): HTML summaries and small plots.

The data classes only hook in (``def _repr_html_(self): from mocapflow.display import html; return
html(self)``); what is shown is decided here, one concept per module:

- :mod:`mocapflow.display.summary`: the facts about an object, as ``(title, rows, note)``
  (sizes, rate, duration, up axis, gaps, joints or labels);
- :mod:`mocapflow.display.figures`: a small static time plot (matplotlib, Agg canvas, PNG),
  for objects that are time series;
- :mod:`mocapflow.display.render`: the HTML: a summary table, the plot inlined as base64 PNG,
  and the rows of a :class:`~mocapflow.data.table.Table`;
- :mod:`mocapflow.display.flow`: graphs and run results (nodes, edges, per-node states,
  outputs, failures).

>>> import numpy as np
>>> from mocapflow.data import ScalarChannel
>>> from mocapflow.display import html
>>> "<table" in html(ScalarChannel(np.sin(np.arange(50) / 5), rate=100, name="s"))
True
"""

from __future__ import annotations

from mocapflow.display.render import html, png, summary_text

__all__ = ["html", "png", "summary_text"]

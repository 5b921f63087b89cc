"""The report's Markdown tables, one helper for every section.

>>> print(table(["method", "ratio"], [["auto", 0.917], ["GCV", 0.927]]))
| method | ratio |
|---|---|
| auto | 0.917 |
| GCV | 0.927 |
"""

from __future__ import annotations

__all__ = ["table"]


def table(header: list[str], rows: list[list]) -> str:
    """A Markdown table of ``rows`` (each cell shown with ``str``) under ``header``.

    Parameters
    ----------
    header : list of str
        The column titles.
    rows : list of list
        The rows, a cell per column.

    Returns
    -------
    str
        Its lines joined by newlines (no newline at the end).
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)

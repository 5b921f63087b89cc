"""The still image (PNG) of a :func:`mocapflow.show` widget, for where no kernel runs the live view.

A widget's output carries this image beside its widget view (``image/png`` in its mime bundle): the
docs site, nbviewer, GitHub and an exported HTML page show it, JupyterLab shows the live view. It is
drawn with matplotlib (its own Agg canvas, no ``pyplot`` state) from the widget's own payloads, so it
shows what the view opens on:

- a motion or marker set: the first frame seen from the side (the up axis vertical, the horizontal axis
  along which the body travels most across), bones as lines or markers as dots, beside a time plot of the
  5 curves that move most (Euler angles in degrees, or the markers' vertical coordinate);
- a channel or analogs: the time plot of their first 6 series;
- a graph: its nodes in columns by depth (:func:`mocapflow.display.flow.layers`, as the HTML drawing),
  titled as the editor titles them, coloured by a run's states, with a line per edge.
"""

from __future__ import annotations

import io
import warnings
from collections import defaultdict
from types import SimpleNamespace

import numpy as np

__all__ = ["timed_png", "graph_png", "MAX_CURVES"]

MAX_CURVES = 5
"""Curves drawn at most beside a motion or marker set (6 for signals alone)."""

_STATE_FILL = {"failed": "#f8d7d7", "finished": "#d9f2dc", "cached": "#dde8f7", "skipped": "#eeeeee",
               "cancelled": "#f7ecd0"}
_DPI = 80


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=_DPI)
    FigureCanvasAgg(fig)
    return fig


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def _floats(rows) -> np.ndarray:
    """A payload's nested lists (``None`` for a missing number or point) as a float array, NaN for missing."""
    def point(p):
        return [np.nan] * 3 if p is None else [np.nan if v is None else v for v in p]

    return np.asarray([[point(p) for p in frame] for frame in rows], dtype=np.float64)


def _spread(values: np.ndarray) -> np.ndarray:
    """Per column of ``values`` (N, C): max − min over the finite samples; −1 for a column without any."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nan_to_num(np.nanmax(values, axis=0) - np.nanmin(values, axis=0), nan=-1.0)


def _curves(pv: dict) -> tuple[list[str], np.ndarray, str]:
    """The labels, values (N, K) and y label of the curves drawn for one preview."""
    if pv["kind"] == "motion":
        labels, columns = [], []
        for joint, order in zip(pv["joints"], pv["orders"]):
            angles = np.asarray(pv["euler_deg"][joint], dtype=np.float64).reshape(len(pv["t"]), -1)
            for k in range(angles.shape[1]):
                labels.append(f"{joint} {order[k].lower() if k < len(order) else k}")
                columns.append(angles[:, k])
        values, unit, keep = np.column_stack(columns), "angle (deg)", MAX_CURVES
    elif pv["kind"] == "markers":
        up = "xyz".index(pv["up"])
        values = _floats(pv["positions"])[:, :, up]
        labels, unit, keep = list(pv["labels"]), f"{pv['up']} ({pv['unit']})" if pv["unit"] else pv["up"], MAX_CURVES
    else:
        labels = list(pv["series"])[:MAX_CURVES + 1]
        values = np.column_stack([np.asarray(pv["series"][name], dtype=np.float64) for name in labels])
        unit, keep = pv.get("unit") or "value", MAX_CURVES + 1
    pick = np.sort(np.argsort(-_spread(values), kind="stable")[:keep])
    return [labels[i] for i in pick], values[:, pick], unit


def _side_view(ax, pv: dict) -> None:
    """The first frame (with a finite point) from the side: the up axis vertical, the horizontal axis of
    the largest travel across."""
    pos = _floats(pv["positions"])                                        # (N, P, 3)
    up = "xyz".index(pv["up"])
    across = [k for k in range(3) if k != up]
    travel = [float(np.nan_to_num(np.nanmax(pos[..., k]) - np.nanmin(pos[..., k]), nan=0.0))
              if np.isfinite(pos[..., k]).any() else 0.0 for k in across]
    h = across[int(np.argmax(travel))]
    seen = np.flatnonzero(np.isfinite(pos).all(axis=2).any(axis=1))
    frame = int(seen[0]) if seen.size else 0
    x, y = pos[frame, :, h], pos[frame, :, up]
    if pv["kind"] == "motion":
        for child, parent in enumerate(pv["parents"]):
            if parent >= 0:
                ax.plot([x[parent], x[child]], [y[parent], y[child]], color="#2f6fd0", linewidth=1.6)
        ax.plot(x, y, "o", color="#1d3f73", markersize=2.5)
    else:
        ax.plot(x, y, "o", color="#d0452f", markersize=3)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"{'xyz'[h]} ({pv['unit']})" if pv.get("unit") else "xyz"[h], fontsize=8)
    ax.set_ylabel(f"{pv['up']} ({pv['unit']})" if pv.get("unit") else pv["up"], fontsize=8)
    ax.set_title(f"frame {frame + 1} of {pv['frames']}, t = {pv['t'][frame]:.2f} s", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, linewidth=0.3, alpha=0.6)


def timed_png(previews: list[dict], labels: list[str]) -> bytes:
    """The still of a timed widget: the first preview's first frame from the side beside its time plot,
    or the time plot alone for signals.

    Parameters
    ----------
    previews : list of dict
        The widget's ``previews`` (:func:`mocapflow.display.widget.timed_payload`); the first is drawn.
    labels : list of str
        The widget's ``labels``; the first titles the plot.

    Returns
    -------
    bytes
        The PNG, 720 × 240 pixels (528 × 240 for signals).
    """
    pv, label = previews[0], labels[0] if labels else ""
    player = pv["kind"] in ("motion", "markers")
    fig = _figure(9.0 if player else 6.6, 3.0)
    if player:
        _side_view(fig.add_axes((0.07, 0.16, 0.26, 0.72)), pv)
    ax = fig.add_axes((0.42, 0.16, 0.38, 0.72) if player else (0.1, 0.16, 0.62, 0.72))
    names, values, unit = _curves(pv)
    t = np.asarray(pv["t"], dtype=np.float64)
    for k, name in enumerate(names):
        ax.plot(t, values[:, k], linewidth=1.0, label=name)
    ax.set_xlabel("time (s)", fontsize=8)
    ax.set_ylabel(unit, fontsize=8)
    ax.set_title(label, fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, linewidth=0.3, alpha=0.6)
    if t.size:
        ax.set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    if names:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    return _png(fig)


def _state(states: dict, node: str) -> str:
    """The colour key of a top-level node after a run: ``failed`` if a job of it (or inside it, for a
    group) failed, else how its jobs ended; ``""`` before a run."""
    mine = [s for path, s in states.items() if path == node or path.startswith(node + "/")]
    ends = [s["once"] for s in mine if s["once"]] + [k for s in mine for k, n in s["counts"].items() if n]
    for kind in ("failed", "cancelled", "skipped", "finished", "cached"):
        if kind in ends:
            return kind
    return ""


def graph_png(payload: dict) -> bytes:
    """The still of a graph widget: boxes in columns by depth titled by label or node title, with their
    node id, coloured by the run's states.

    Parameters
    ----------
    payload : dict
        The widget's ``graph`` (:func:`mocapflow.display.widget.graph_payload`: document, specs, run).

    Returns
    -------
    bytes
        The PNG.
    """
    from matplotlib.patches import FancyBboxPatch

    from mocapflow.display.flow import layers

    doc = payload["doc"]
    titles = {s["id"]: s["title"] for s in payload["specs"]}
    edges = [SimpleNamespace(src=e["from"]["node"], dst=e["to"]["node"]) for e in doc["edges"]]
    depth = layers(SimpleNamespace(nodes=doc["nodes"], edges=edges))
    columns: dict[int, list[str]] = defaultdict(list)
    for node in doc["nodes"]:
        columns[depth[node]].append(node)
    n_cols, n_rows = max(columns, default=0) + 1, max((len(v) for v in columns.values()), default=1)
    fig = _figure(min(12.0, 0.6 + 2.4 * n_cols), min(9.0, 0.5 + 0.62 * n_rows))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(-0.1, n_cols * 2.4 - 0.3)
    ax.set_ylim(n_rows * 0.62 + 0.05, -0.15)
    ax.axis("off")
    bw, bh = 2.0, 0.46
    at = {node: (c * 2.4, r * 0.62) for c, ids in columns.items() for r, node in enumerate(ids)}
    for e in edges:
        if e.src in at and e.dst in at:
            (x1, y1), (x2, y2) = at[e.src], at[e.dst]
            ax.plot([x1 + bw, x2], [y1 + bh / 2, y2 + bh / 2], color="#8a929c", linewidth=1)
    states = (payload.get("run") or {}).get("states", {})
    for node, (x, y) in at.items():
        entry = doc["nodes"][node]
        title = entry.get("label") or ("group" if "group" in entry else titles.get(entry.get("type"), entry.get("type")))
        ax.add_patch(FancyBboxPatch((x, y), bw, bh, boxstyle="round,pad=0,rounding_size=0.06",
                                    facecolor=_STATE_FILL.get(_state(states, node), "#ffffff"), edgecolor="#6b7480"))
        ax.text(x + 0.08, y + 0.17, title, fontsize=8, fontweight="bold", va="center", clip_on=True)
        ax.text(x + 0.08, y + 0.35, node, fontsize=7, color="#555555", va="center", clip_on=True)
    return _png(fig)

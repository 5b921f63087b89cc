"""The small static time plot shown under a time series' summary in a notebook.

:func:`series` picks what to draw for an object (a few curves against time, with a y label) and
:func:`plot_png` draws it with matplotlib on its own Agg canvas (``matplotlib.figure.Figure``, not
``pyplot``: no global state, no change of the notebook's backend) into a small PNG (about
420 × 150 px). Long series are thinned to at most :data:`MAX_POINTS` points per curve; NaN gaps
stay gaps in the curves.

What is drawn:

- motion: the rotation angle ``2 arccos |w|`` (deg) of the joints that move most (up to 5);
- markers: the vertical coordinate (the up axis, ``z`` when unknown) of the markers that move most;
- analogs: the first channels; a channel: its components (``w x y z``, ``x y z``, or the first 6);
- a recording: its motion, else its markers, else its analogs, else its first channels.
"""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass

import numpy as np

__all__ = ["Series", "series", "plot_png", "MAX_POINTS", "MAX_CURVES"]

MAX_POINTS = 1500
"""Samples per curve at most (a stride thins longer ones)."""
MAX_CURVES = 5
"""Curves per plot at most."""


@dataclass
class Series:
    """Curves to draw: ``times`` (N,) s, ``values`` (N, K), one label per curve, a y-axis label."""

    times: np.ndarray
    values: np.ndarray
    labels: list[str]
    ylabel: str


def _most_moving(values: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` columns of ``values`` (N, C) with the largest spread, in column order."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)          # all-NaN columns: never seen
        spread = np.nan_to_num(np.nanmax(values, axis=0) - np.nanmin(values, axis=0), nan=-1.0) \
            if values.shape[0] else np.zeros(values.shape[1])
    return np.sort(np.argsort(-spread, kind="stable")[:k])


def _motion(m) -> Series | None:
    if m.n_frames < 2 or m.n_joints == 0:
        return None
    w = np.abs(np.clip(m.rotations[..., 0], -1.0, 1.0))                 # (J, N)
    angle = np.degrees(2.0 * np.arccos(w)).T                              # (N, J)
    pick = _most_moving(angle, MAX_CURVES)
    return Series(m.times, angle[:, pick], [m.skeleton.names[i] for i in pick], "joint rotation (deg)")


def _markers(mk) -> Series | None:
    if mk.n_frames < 2 or mk.n_markers == 0:
        return None
    up = mk.up_axis or "z"
    vertical = mk.positions[:, :, "xyz".index(up)]                         # (N, M)
    pick = _most_moving(vertical, MAX_CURVES)
    return Series(mk.times, vertical[:, pick], [mk.labels[i] for i in pick],
                  f"{up}{' (' + mk.unit + ')' if mk.unit else ''}")


def _analogs(an) -> Series | None:
    if an.n_samples < 2 or an.n_channels == 0:
        return None
    k = min(an.n_channels, MAX_CURVES)
    units = sorted({u for u in an.units[:k] if u})
    return Series(an.times, an.values[:, :k], an.labels[:k], ", ".join(units) or "value")


def _channel(c) -> Series | None:
    from mocapflow.data.channel import QuaternionChannel, VectorChannel

    if len(c) < 2:
        return None
    flat = c.values.reshape(len(c), -1)
    if isinstance(c, QuaternionChannel):
        labels = ["w", "x", "y", "z"]
    elif isinstance(c, VectorChannel):
        labels = ["x", "y", "z"]
    elif flat.shape[1] == 1:
        labels = [c.name or "value"]
    else:
        labels = [f"[{i}]" for i in range(flat.shape[1])]
    k = min(flat.shape[1], 6)
    return Series(c.times, flat[:, :k], labels[:k], c.unit or "value")


def series(obj) -> Series | None:
    """What to plot for ``obj``.

    Parameters
    ----------
    obj : Motion, Markers, Analogs, Channel or Recording
        A time series (a recording: its motion, else its markers, its analogs or its first channel).

    Returns
    -------
    Series or None
        Times, the curves that move most and their labels; ``None`` when ``obj`` is not a time series, has
        fewer than 2 samples, or is not loaded.
    """
    from mocapflow.data import Analogs, Channel, Markers, Motion, Recording

    if isinstance(obj, Recording):
        if not obj.loaded:
            return None
        for part in (obj.motion, obj.markers, obj.analogs):
            if part is not None:
                got = series(part)
                if got is not None:
                    return got
        for ch in list(obj.channels.values())[:1]:
            return series(ch)
        return None
    for cls, fn in ((Motion, _motion), (Markers, _markers), (Analogs, _analogs), (Channel, _channel)):
        if isinstance(obj, cls):
            return fn(obj)
    return None


def plot_png(s: Series, *, width: float = 5.4, height: float = 1.9, dpi: int = 80) -> bytes:
    """``s`` drawn as a PNG image, on a private Agg canvas.

    Parameters
    ----------
    s : Series
        What :func:`series` chose.
    width, height : float, keyword-only
        Size of the image in inches.
    dpi : int, keyword-only
        Pixels per inch.

    Returns
    -------
    bytes
        The PNG.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n = len(s.times)
    step = max(1, -(-n // MAX_POINTS))
    t = np.asarray(s.times)[::step]
    v = np.asarray(s.values, dtype=np.float64)[::step]
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.11, 0.22, 0.64, 0.72))
    for k, label in enumerate(s.labels):
        ax.plot(t, v[:, k], linewidth=1.0, label=label)
    ax.set_xlabel("time (s)", fontsize=8)
    ax.set_ylabel(s.ylabel, fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, linewidth=0.3, alpha=0.6)
    if t.size:
        ax.set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    if s.labels:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()

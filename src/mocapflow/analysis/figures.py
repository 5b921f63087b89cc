"""Figures of orientation signals and of results, through matplotlib (Agg, no display).

:func:`plot_euler` draws Euler angles in degrees over time in seconds, one panel per
angle, several signals overlaid (the layout of the paper's Figures 3 and 5:
original vs. noisy vs. denoised, original vs. decompressed). Angles are shown in
``(-180°, 180°]`` as the paper does. :func:`plot_curves` draws y-against-x
curves (a rate–distortion curve, a threshold sweep). Both write PNG or SVG,
chosen by the file suffix, atomically.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from mocapflow.atomic import atomic_write
from mocapflow.errors import ParameterError
from mocapflow.quaternion import to_euler

__all__ = ["plot_euler", "plot_curves", "FIGURE_FORMATS"]

#: The file suffixes a figure can be saved as.
FIGURE_FORMATS = (".png", ".svg")


def _figure_path(path: str | os.PathLike) -> Path:
    p = Path(path)
    if p.suffix.lower() not in FIGURE_FORMATS:
        raise ParameterError(f"figure file must end in one of {FIGURE_FORMATS}, got {p.name!r}")
    return p


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format=path.suffix[1:].lower(), dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_euler(signals: Mapping[str, ArrayLike], rate_hz: float, sequence: str,
               path: str | os.PathLike, title: str = "", start_s: float = 0.0) -> Path:
    """Plot Euler angles (degrees) of each signal ``(N, 4)`` against time (seconds).

    Parameters
    ----------
    signals : mapping label -> array (N, 4)
        Unit quaternions; drawn in order, the first one thickest.
    rate_hz, start_s : float
        Sampling rate and time of the first sample.
    sequence : str
        Euler sequence of the panels (scipy names; one panel per angle).
    path : path ending in .png or .svg
    title : str
        The figure's title.
    """
    out = _figure_path(path)
    if not signals:
        raise ParameterError("plot_euler needs at least one signal")
    if not rate_hz > 0:
        raise ParameterError(f"rate_hz must be > 0, got {rate_hz!r}")
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
    for k, (label, q) in enumerate(signals.items()):
        q = np.asarray(q, dtype=np.float64)
        if q.ndim != 2 or q.shape[-1] != 4:
            raise ParameterError(f"signal {label!r} must have shape (N, 4), got {q.shape}")
        angles = to_euler(q, sequence, degrees=True)
        t = start_s + np.arange(q.shape[0]) / rate_hz
        for i, ax in enumerate(axes):
            ax.plot(t, angles[:, i], lw=1.8 if k == 0 else 0.9, label=label, alpha=1.0 if k == 0 else 0.85)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"{sequence[i]} angle [deg]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    if title:
        axes[0].set_title(title)
    return _save(fig, out)


def plot_curves(x: Mapping[str, Sequence[float]] | Sequence[float], curves: Mapping[str, Sequence[float]],
                path: str | os.PathLike, xlabel: str, ylabel: str, title: str = "",
                logx: bool = False, logy: bool = False) -> Path:
    """Plot several y-curves against x; ``x`` is shared or given per curve (same keys).

    Parameters
    ----------
    x : sequence of float, or mapping of str to sequence of float
        The x values of every curve, or of each curve by its label.
    curves : mapping of str to sequence of float
        Label -> y values.
    path : str or os.PathLike
        The file to write, ending in ``.png`` or ``.svg``.
    xlabel, ylabel : str
        The axes' labels.
    title : str
        The figure's title.
    logx, logy : bool
        Logarithmic axes.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    out = _figure_path(path)
    if not curves:
        raise ParameterError("plot_curves needs at least one curve")
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, y in curves.items():
        xs = x[label] if isinstance(x, Mapping) else x
        ax.plot(np.asarray(xs, float), np.asarray(y, float), marker="o", ms=3, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    return _save(fig, out)

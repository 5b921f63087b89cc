"""The facts shown about an object in a notebook: sizes, rate, duration, up axis, gaps, names.

:func:`summarize` turns a recording, motion, markers, analogs, channel, events or table into a
:class:`Summary`: a title, ``(label, text)`` rows and the names it holds (joints, marker labels,
channels), each already formatted as text. It reads only what is loaded: a lazy recording whose
samples are not parsed yet shows its header and says so (displaying it does not read the file).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mocapflow.errors import ParameterError

__all__ = ["Summary", "summarize", "gap_runs"]

MAX_NAMES = 40
"""At most this many names are listed (the rest as ``… and N more``)."""


@dataclass
class Summary:
    """What is displayed about one object.

    Parameters
    ----------
    title : str
        One line: the type and its main size, e.g. ``"Motion · 31 joints × 343 frames"``.
    rows : list of (str, str)
        Labelled facts, in display order.
    names : list of (str, list of str)
        Named lists (``("joints", [...])``), each shown truncated to :data:`MAX_NAMES`.
    """

    title: str
    rows: list[tuple[str, str]] = field(default_factory=list)
    names: list[tuple[str, list[str]]] = field(default_factory=list)


def _hz(rate: float | None) -> str:
    return "explicit times" if rate is None else f"{rate:g} Hz"


def _seconds(t: float) -> str:
    return f"{t:.3f} s" if abs(t) < 100 else f"{t:.1f} s"


def gap_runs(missing: np.ndarray) -> list[tuple[int, int]]:
    """Half-open frame ranges ``[a, b)`` where ``missing`` is true, in order.

    Parameters
    ----------
    missing : numpy.ndarray of bool, shape (N,)
        Per frame, whether the sample is missing.

    Returns
    -------
    list of (int, int)
    """
    missing = np.asarray(missing, dtype=bool).reshape(-1)
    if not missing.any():
        return []
    d = np.diff(np.concatenate([[0], missing.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def _gaps_text(missing: np.ndarray, rate: float | None) -> str:
    """``"none"`` or ``"3 gaps, longest 12 frames (0.100 s), 4.2% of samples"``; ``missing`` (N, ...) bool."""
    missing = np.asarray(missing, dtype=bool)
    if missing.size == 0 or not missing.any():
        return "none"
    per_series = missing.reshape(missing.shape[0], -1)
    runs = [b - a for k in range(per_series.shape[1]) for a, b in gap_runs(per_series[:, k])]
    longest = max(runs)
    length = f"{longest} frames" + (f" ({_seconds(longest / rate)})" if rate else "")
    return (f"{len(runs)} gap{'s' * (len(runs) != 1)}, longest {length}, "
            f"{100 * missing.mean():.1f}% of samples")


def _up(obj) -> str:
    up = getattr(obj, "up_axis", None)
    return "unknown" if up is None else str(up)


def _recording(rec) -> Summary:
    meta = rec.metadata
    name = Path(rec.path).name if rec.path else "(in memory)"
    s = Summary(f"Recording · {rec.format or 'no format'} · {name}")
    if rec.rate is not None:
        s.rows.append(("rate", _hz(float(rec.rate))))
    if rec.n_frames is not None:
        s.rows.append(("frames", str(rec.n_frames)))
        if rec.rate:
            s.rows.append(("duration", _seconds(max(int(rec.n_frames) - 1, 0) / float(rec.rate))))
    if "up_axis" in meta:
        s.rows.append(("up axis", f"{meta['up_axis']} (from the {meta.get('up_axis_source', '?')})"))
    if not rec.loaded:
        s.rows.append(("samples", "not loaded yet (rec.load() parses them)"))
        return s
    if "up_axis" not in meta:
        s.rows.append(("up axis", _up(rec)))
    m, mk, an, ev, ch = rec.motion, rec.markers, rec.analogs, rec.events, rec.channels
    if m is not None:
        s.rows.append(("motion", f"{m.n_joints} joints × {m.n_frames} frames @ {_hz(m.rate)}"))
    if mk is not None:
        s.rows.append(("markers", f"{mk.n_markers} markers × {mk.n_frames} frames @ {_hz(mk.rate)}, "
                                  f"gaps: {_gaps_text(np.isnan(mk.positions).any(axis=2), mk.rate)}"))
    if an is not None:
        s.rows.append(("analogs", f"{an.n_channels} channels × {an.n_samples} samples @ {_hz(an.rate)}"))
    if ev is not None and len(ev):
        labels = sorted({f"{e.context} {e.label}".strip() for e in ev})
        s.rows.append(("events", f"{len(ev)}: " + ", ".join(labels)))
    if ch:
        s.names.append(("channels", list(ch)))
    if m is not None:
        s.names.append(("joints", list(m.skeleton.names)))
    if mk is not None:
        s.names.append(("markers", list(mk.labels)))
    return s


def _motion(m) -> Summary:
    s = Summary(f"Motion{' · ' + m.name if m.name else ''} · {m.n_joints} joints × {m.n_frames} frames")
    s.rows += [("rate", _hz(m.rate)), ("duration", _seconds(m.duration)), ("start", _seconds(m.start)),
               ("up axis", _up(m))]
    roots = [m.skeleton.names[i] for i in m.skeleton.roots]
    s.rows.append(("roots", ", ".join(roots)))
    if m.translations:
        s.rows.append(("translated joints", ", ".join(m.skeleton.names[i] for i in sorted(m.translations))))
    s.rows.append(("gaps", _gaps_text(np.isnan(m.rotations).any(axis=2).T, m.rate)))
    orders = sorted(set(m.skeleton.orders))
    s.rows.append(("Euler orders", ", ".join(orders)))
    if m.skeleton.unit:
        s.rows.append(("length unit", m.skeleton.unit))
    s.names.append(("joints", list(m.skeleton.names)))
    return s


def _markers(mk) -> Summary:
    s = Summary(f"Markers · {mk.n_markers} markers × {mk.n_frames} frames")
    s.rows += [("rate", _hz(mk.rate)), ("duration", _seconds(mk.duration)), ("start", _seconds(mk.start)),
               ("unit", mk.unit or "—"), ("up axis", _up(mk)),
               ("gaps", _gaps_text(np.isnan(mk.positions).any(axis=2), mk.rate))]
    if mk.n_markers and mk.n_frames:
        seen = (~np.isnan(mk.positions).any(axis=2)).mean(axis=0)
        never = [mk.labels[i] for i in np.flatnonzero(seen == 0)]
        if never:
            s.rows.append(("never seen", ", ".join(never)))
    if mk.filled is not None:
        n, markers = int(mk.filled.sum()), int(mk.filled.any(axis=0).sum())
        s.rows.append(("filled", f"{n} samples filled ({markers} marker{'' if markers == 1 else 's'})"))
    s.names.append(("labels", list(mk.labels)))
    return s


def _analogs(an) -> Summary:
    s = Summary(f"Analogs · {an.n_channels} channels × {an.n_samples} samples")
    duration = (an.n_samples - 1) / an.rate if an.n_samples else 0.0
    s.rows += [("rate", _hz(an.rate)), ("duration", _seconds(duration)), ("start", _seconds(an.start)),
               ("gaps", _gaps_text(np.isnan(an.values), an.rate))]
    s.names.append(("channels", [f"{lab} [{u}]" if u else lab for lab, u in zip(an.labels, an.units)]))
    return s


def _channel(c) -> Summary:
    shape = " × ".join(map(str, c.values.shape[1:])) or "1"
    s = Summary(f"{type(c).__name__}{' · ' + c.name if c.name else ''} · {len(c)} samples of {shape}")
    s.rows.append(("rate", _hz(c.rate)))
    if not c.uniform and len(c) > 1:
        dt = np.diff(c.times)
        s.rows.append(("sample spacing", f"{dt.min():.4g} to {dt.max():.4g} s"))
    s.rows += [("start", _seconds(c.start)), ("duration", _seconds(c.duration)), ("unit", c.unit or "—")]
    bad = np.isnan(c.values.reshape(len(c), -1)).any(axis=1)
    s.rows.append(("gaps", _gaps_text(bad, c.rate)))
    gaps = c.gaps()
    if gaps:
        shown = ", ".join(f"{a:.3f}–{b:.3f}" for a, b in gaps[:5]) + (" …" if len(gaps) > 5 else "")
        s.rows.append(("missing (s)", shown))
    return s


def _events(ev) -> Summary:
    s = Summary(f"Events · {len(ev)}")
    if len(ev):
        s.rows.append(("span", f"{_seconds(float(ev.times[0]))} to {_seconds(float(ev.times[-1]))}"))
        counts: dict[str, int] = {}
        for e in ev:
            key = f"{e.context} {e.label}".strip()
            counts[key] = counts.get(key, 0) + 1
        s.rows += [(k, str(v)) for k, v in sorted(counts.items())]
    return s


def _table(t) -> Summary:
    s = Summary(f"Table · {len(t)} rows × {len(t.columns)} columns")
    s.names.append(("columns", list(t.columns)))
    return s


def summarize(obj) -> Summary:
    """The facts shown of a mocapflow data object.

    Parameters
    ----------
    obj : Recording, Motion, Markers, Analogs, Channel, Events or Table
        The object.

    Returns
    -------
    Summary

    Raises
    ------
    ParameterError
        For another type.
    """
    from mocapflow.data import Analogs, Channel, Events, Markers, Motion, Recording
    from mocapflow.data.table import Table

    for cls, fn in ((Recording, _recording), (Motion, _motion), (Markers, _markers), (Analogs, _analogs),
                    (Channel, _channel), (Events, _events), (Table, _table)):
        if isinstance(obj, cls):
            return fn(obj)
    raise ParameterError(f"mocapflow.display cannot summarize a {type(obj).__name__}; it shows recordings, "
                         "motions, markers, analogs, channels, events, tables, graphs and run results")

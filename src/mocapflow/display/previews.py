"""Previews: result values reduced to what a visualiser draws, as JSON-able dicts (the workbench's run
previews and the notebook widget's payloads).

:func:`preview` dispatches on the value's type (``docs/web-api.md``, "Runs"):
a ``Motion`` gives Euler angles in degrees per joint (in the joint's own order),
its stored quaternions ``[w, x, y, z]`` per joint (sign as stored) and
forward-kinematics positions with their vertical axis ``up`` (the motion's, else
Y); a channel gives time series (a quaternion channel its ZXY Euler angles and,
apart, its stored quaternion components); ``Markers`` give positions and ``up``
(theirs, else detected from the positions); ``Analogs`` give one series per
channel; a ``Table`` gives columns and rows (objects keyed by column, every column
present); a ``Recording`` previews its motion, else its markers, else its analogs,
with the recording's up axis, and its named channels (an OpenSim MOT/STO's coordinates,
a C3D's model outputs) as a ``channels`` preview (alone, or under ``channels`` of its
motion's or markers' preview), its analogs (force plates, EMG) under ``analogs`` and its stored
events (a C3D's EVENT group) under ``events`` as rows ``time_s, side, event``; ``Events`` give a
table of ``time_s, side, event``; figure files a
sink wrote (a path, or a list of paths, of PNG/SVG/JPEG files inside the current
folder: the server's workspace) give an ``image``; a value whose class has a ``_mocapflow_preview_(max_points)``
method (a plug-in's type) gives what that returns (a dict with its own ``kind``); anything else is text. Long signals are downsampled to at
most ``max_points`` samples (evenly spaced, first and last kept); a channel's or a marker's gap stays a gap
(a kept sample is missing if any sample it stands for is, see :func:`gapped`).
NaN and infinities become ``null``.
"""

from __future__ import annotations

import base64
import copy
import math
from pathlib import Path
from typing import Any

import numpy as np

from mocapflow.data.analogs import Analogs
from mocapflow.data.axes import detect_up_axis
from mocapflow.data.channel import Channel, QuaternionChannel
from mocapflow.data.events import Events
from mocapflow.data.markers import Markers
from mocapflow.data.motion import Motion
from mocapflow.data.recording import Recording
from mocapflow.data.table import Table
from mocapflow.errors import ParameterError
from mocapflow.flow import Failure, type_name

__all__ = ["preview", "summary", "jsonable", "MAX_POINTS"]

MAX_POINTS = 200_000
"""The largest ``max_points`` a client may ask for."""

TEXT_LIMIT = 10_000


def jsonable(value: Any) -> Any:
    """Arrays and numpy scalars as lists and numbers; NaN/inf as ``None``; dict keys as text.

    Parameters
    ----------
    value : object
        Nested dicts, lists, tuples, arrays and numbers.

    Returns
    -------
    object
        The same structure, as JSON can hold it.
    """
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f":
            return np.where(np.isfinite(value), value, None).tolist()
        return value.tolist()
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if value is None or isinstance(value, (bool, int, str)):
        return value
    return repr(value)


def frames(n: int, max_points: int) -> np.ndarray:
    """At most ``max_points`` evenly spaced indices of ``range(n)``, first and last included."""
    if n <= max_points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, max(2, max_points)).round().astype(np.intp))


def gapped(values: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``values[idx]`` (float, samples on axis 0), NaN where any sample the kept one stands for is NaN.

    Sample ``idx[k]`` stands for those after ``idx[k - 1]`` up to itself, so a gap shorter than
    the downsampling step still shows as a gap instead of vanishing between two kept samples.
    """
    out = values[idx].astype(np.float64, copy=True)
    if len(idx) == len(values) or not len(idx):
        return out
    missing = np.isnan(values)
    if missing.ndim > 2:  # a point is missing if any of its coordinates is
        missing = missing.any(axis=tuple(range(2, missing.ndim)))
    starts = np.r_[0, idx[:-1] + 1]
    hit = np.logical_or.reduceat(missing, starts, axis=0)
    out[hit] = np.nan
    return out


def filled_runs(mask: np.ndarray, idx: np.ndarray) -> list[list[list[int]]]:
    """Per marker, the runs ``[first, last]`` (inclusive, numbered as the kept samples ``idx``) of kept
    samples that stand for a filled one.

    ``mask`` is the (N, M) fill mask (True: filled); kept sample ``k`` stands for the samples after
    ``idx[k - 1]`` up to ``idx[k]`` (as in :func:`gapped`), so a filled stretch shorter than the
    downsampling step still shows.
    """
    kept = mask[idx] if len(idx) == len(mask) or not len(idx) else \
        np.logical_or.reduceat(mask, np.r_[0, idx[:-1] + 1], axis=0)
    edges = np.diff(np.pad(kept.T.astype(np.int8), ((0, 0), (1, 1))), axis=1)  # (M, K + 1): +1 rise, -1 fall
    first, last = np.nonzero(edges == 1), np.nonzero(edges == -1)  # row-major: marker by marker, in time
    runs: list[list[list[int]]] = [[] for _ in range(mask.shape[1])]
    for j, a, b in zip(first[0].tolist(), first[1].tolist(), last[1].tolist()):
        runs[j].append([a, b - 1])
    return runs


def _frames_of(m: Motion, idx: np.ndarray) -> Motion:
    """The frames ``idx`` of ``m`` (for forward kinematics on the preview frames only)."""
    if len(idx) == m.n_frames:
        return m
    return Motion(m.skeleton, m.rotations[:, idx], m.rate, m.start,
                  translations={k: v[idx] for k, v in m.translations.items()}, name=m.name, up_axis=m.up_axis)


def _motion(m: Motion, max_points: int) -> dict:
    idx = frames(m.n_frames, max_points)
    sk = m.skeleton
    return {"kind": "motion", "name": m.name, "rate": m.rate, "start": m.start, "frames": m.n_frames,
            "t": jsonable(m.times[idx]), "joints": list(sk.names), "parents": sk.parents.tolist(),
            "orders": list(sk.orders),
            "euler_deg": {name: jsonable(m.euler(i, degrees=True)[idx]) for i, name in enumerate(sk.names)},
            "quat": {name: jsonable(m.rotations[i, idx]) for i, name in enumerate(sk.names)},
            "positions": jsonable(_frames_of(m, idx).world_positions()), "unit": sk.unit,
            "up": m.up_axis or "y"}


def _channel(c: Channel, max_points: int) -> dict:
    idx = frames(len(c), max_points)
    name = c.name or "value"
    unit = c.unit
    extra = {}
    if isinstance(c, QuaternionChannel):
        values, unit = c.euler("ZXY", degrees=True), "deg"
        series = {f"{name}.{axis}": values[idx, k] for k, axis in enumerate("zxy")}
        extra["quat_series"] = jsonable({f"{name}.{axis}": c.values[idx, k] for k, axis in enumerate("wxyz")})
    else:
        flat = c.values.reshape(len(c), -1)
        axes = "xyz" if flat.shape[1] == 3 else [str(k) for k in range(flat.shape[1])]
        kept = gapped(flat, idx)
        series = {name: kept[:, 0]} if c.values.ndim == 1 else \
            {f"{name}.{axes[k]}": kept[:, k] for k in range(flat.shape[1])}
    return {"kind": "channels", "t": jsonable(c.times[idx]), "series": jsonable(series), "unit": unit,
            "samples": len(c), **extra}


def _analogs(a: Analogs, max_points: int) -> dict:
    idx = frames(a.n_samples, max_points)
    t = a.start + idx / a.rate
    return {"kind": "channels", "t": jsonable(t), "series": {label: jsonable(a.values[idx, k])
                                                            for k, label in enumerate(a.labels)},
            "unit": a.units[0] if len(set(a.units)) == 1 else "", "units": dict(zip(a.labels, a.units)),
            "samples": a.n_samples}


def _event_rows(events: Events) -> list[dict]:
    """Rows ``time_s`` (s), ``side`` (the event's context), ``event`` (its label), in time order."""
    return [{"time_s": e.time, "side": e.context, "event": e.label} for e in events]


def _recording(rec: Recording, max_points: int) -> dict | None:
    """A recording's motion or markers preview with its channels, analogs and stored events beside;
    ``None`` when it has neither motion nor markers."""
    part = rec.motion if rec.motion is not None else rec.markers
    if part is None:
        return None
    if part.up_axis is None and rec.up_axis is not None:
        part = copy.copy(part)
        part.up_axis = rec.up_axis
    out = _motion(part, max_points) if isinstance(part, Motion) else _markers(part, max_points)
    channels = _recording_channels(rec.channels, max_points) if rec.channels else None
    if channels is not None:
        out["channels"] = channels
    if rec.analogs is not None and rec.analogs.n_samples:
        out["analogs"] = _analogs(rec.analogs, max_points)
    if rec.events is not None and len(rec.events):
        out["events"] = _event_rows(rec.events)
    return out


def _recording_channels(channels: dict, max_points: int) -> dict | None:
    """The channels of a recording on one time axis per channel, as one ``channels`` preview with
    ``units`` per series; ``None`` when it has none with samples."""
    series: dict[str, Any] = {}
    units: dict[str, str] = {}
    t: Any = None
    samples = 0
    for name, ch in channels.items():
        if not isinstance(ch, Channel) or not len(ch):
            continue
        if not ch.name:
            ch = copy.copy(ch)
            ch.name = str(name)
        one = _channel(ch, max_points)
        if t is None:
            t, samples = one["t"], one["samples"]
        elif len(one["t"]) != len(t):
            continue  # another time axis: only those on the first one's are drawn together
        for key, values in one["series"].items():
            series[key] = values
            units[key] = one["unit"] or ""
    if t is None:
        return None
    common = set(units.values())
    return {"kind": "channels", "t": t, "series": series, "unit": common.pop() if len(common) == 1 else "",
            "units": units, "samples": samples}


IMAGE_TYPES = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}
IMAGE_LIMIT = 10_000_000
"""The largest figure file (bytes) a preview sends inline."""


def _image(value: Any) -> dict | None:
    """An ``image`` preview of the first figure file named by ``value`` (a path or a list of paths) that
    exists inside the server's folder (the workspace); ``None`` if ``value`` names none."""
    paths = value if isinstance(value, (list, tuple)) else [value]
    if not paths or not all(isinstance(p, (str, Path)) and Path(p).suffix.lower() in IMAGE_TYPES for p in paths):
        return None
    root = Path.cwd().resolve()
    for p in paths:
        full = (root / p).resolve()
        if full.is_relative_to(root) and full.is_file() and full.stat().st_size <= IMAGE_LIMIT:
            more = f"{len(paths)} figures; the first shown" if len(paths) > 1 else ""
            return {"kind": "image", "mime": IMAGE_TYPES[full.suffix.lower()], "path": str(p),
                    "data": base64.b64encode(full.read_bytes()).decode("ascii"), "text": more}
    return None


def _markers(mk: Markers, max_points: int) -> dict:
    idx = frames(mk.n_frames, max_points)
    positions = gapped(mk.positions, idx)
    return {"kind": "markers", "rate": mk.rate, "start": mk.start, "frames": mk.n_frames,
            "t": jsonable(mk.times[idx]), "labels": list(mk.labels), "positions": jsonable(positions),
            "unit": mk.unit, "up": mk.up_axis or detect_up_axis(positions, mk.labels, default="z"),
            "filled": None if mk.filled is None else filled_runs(mk.filled, idx)}


def _table(columns: list[str], rows: list[dict]) -> dict:
    return {"kind": "table", "columns": columns,
            "rows": [{c: jsonable(row.get(c)) for c in columns} for row in rows]}


def preview(value: Any, max_points: int = 2000) -> dict:
    """The visualiser data of one result value (what the workbench's views and the widget draw).

    Parameters
    ----------
    value : object
        A result value: motion, markers, analogs, channel, recording, table, figure, events, ...
    max_points : int
        At most this many frames (samples) are kept, evenly spaced, first and last included.

    Returns
    -------
    dict
        JSON-able, with a ``kind`` saying which view draws it.
    """
    if isinstance(value, Recording):
        whole = _recording(value, max_points)
        if whole is not None:
            return whole
        channels = _recording_channels(value.channels, max_points) if value.channels else None
        if channels is not None:
            return channels
        if value.analogs is not None:
            value = value.analogs
    if isinstance(value, Motion):
        return _motion(value, max_points)
    if isinstance(value, Channel):
        return _channel(value, max_points)
    if isinstance(value, Markers):
        return _markers(value, max_points)
    if isinstance(value, Analogs):
        return _analogs(value, max_points)
    if isinstance(value, Table):
        return _table(list(value.columns), value.rows)
    if isinstance(value, Events):
        return _table(["time_s", "side", "event"], _event_rows(value))
    own = getattr(type(value), "_mocapflow_preview_", None)
    if callable(own):
        return jsonable(own(value, max_points))
    image = _image(value)
    if image is not None:
        return image
    text = str(value) if isinstance(value, Failure) else repr(value)
    return {"kind": "text", "text": text[:TEXT_LIMIT]}


def summary(value: Any, stream: bool) -> dict:
    """``{"type", "summary", "items"}`` of an output: its type name, a one-line repr and the item count.

    Parameters
    ----------
    value : object
        The output's value (a per-item output: its list of values).
    stream : bool
        Whether the output is per item: then the type and repr are its first item's and ``items`` is the
        length of ``value``; else ``items`` is ``None``.

    Returns
    -------
    dict
    """
    first = (value[0] if value else None) if stream else value
    try:
        name = type_name(type(first)) if first is not None else "None"
    except ParameterError:
        name = type(first).__qualname__
    text = (repr(first).splitlines() or [""])[0][:200] if first is not None else "no items" if stream else "None"
    return {"type": name, "summary": text, "items": len(value) if stream else None}

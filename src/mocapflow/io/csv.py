"""CSV read and write: a time column plus named columns, and Vicon Nexus exports.

Plain CSV
    The first line holds the column names; the time column is the first column
    named ``time``, ``t``, ``Time`` or ``time (s)`` (else the first column).
    Every other column becomes a :class:`ScalarChannel` in
    ``recording.channels`` (uniform when the times are evenly spaced). Blank
    fields and ``nan`` are NaN. Comma, semicolon or tab delimited. Nothing in
    such a table is spatial: its up axis is the default ``"y"``.
Vicon Nexus ``Trajectories`` export
    ``Trajectories`` / rate / marker names (``Subject:Marker``, every third
    column) / ``Frame,Sub Frame,X,Y,Z...`` / units, then rows: read as
    :class:`Markers`, blank fields NaN; the up axis is detected from the markers
    (:func:`mocapflow.data.axes.detect_up_axis`): the export does not name it.
Bad values and cut files
    As :mod:`mocapflow.io._table` says: an infinite value is a :class:`FormatError`
    naming the line and column; a file that ends inside its last row (cut
    mid-frame) reads without that row, with a :class:`FormatWarning` naming the line.
Writing
    Channels (or markers, as ``label_X``, ``label_Y``, ``label_Z`` columns)
    with a ``time`` column; NaN written as empty fields.
"""

from __future__ import annotations

import numpy as np

from mocapflow.atomic import atomic_write
from mocapflow.data.axes import detect_up_axis
from mocapflow.data.markers import Markers
from mocapflow.data.recording import Recording
from mocapflow.errors import FormatError, ParameterError
from mocapflow.io._table import (channels_from_columns, parse_rows, read_text_lines, split, time_axis,
                                 unique)

__all__ = ["read_csv", "write_csv", "read_csv_header"]

_TIME_NAMES = ("time", "t", "time (s)", "time_s", "times", "time(s)")


def _delim(line: str) -> str:
    counts = {d: line.count(d) for d in (",", ";", "\t")}
    return max(counts, key=counts.get) if max(counts.values()) else ","


def _is_nexus(lines: list[str]) -> bool:
    return bool(lines) and lines[0].split(",")[0].strip() in ("Trajectories", "Model Outputs")


def _nexus(lines: list[str], path: str, header_only: bool = False, cut: bool = False):
    if len(lines) < 5:
        raise FormatError(f"truncated Vicon CSV header: {len(lines)} lines, 5 needed", path, line=len(lines))
    try:
        rate = float(lines[1].split(",")[0])
    except ValueError:
        raise FormatError(f"expected the rate on line 2, found {lines[1][:30]!r}", path, line=2) from None
    if not (np.isfinite(rate) and rate > 0 and np.isfinite(1.0 / rate)):
        raise FormatError(f"the rate on line 2 must be a positive number, found {lines[1][:30]!r}", path, line=2)
    names_f = lines[2].split(",")
    cols_f = lines[3].split(",")
    if len(cols_f) < 2 or cols_f[0].strip() != "Frame":
        raise FormatError(f"expected 'Frame,Sub Frame,...' on line 4, found {lines[3][:30]!r}", path, line=4)
    names = [n.strip() for n in names_f[2:] if n.strip()]
    units = [u.strip() for u in lines[4].split(",")[2:] if u.strip()]
    unit = units[0] if units else ""
    meta = {"format": "csv", "flavour": "vicon-nexus", "path": path, "rate": rate, "n_markers": len(names),
            "markers": names, "unit": unit}
    if header_only:
        meta["n_frames"] = None
        return meta, None
    ncols = 2 + 3 * len(names)
    body = lines[5:]
    end = next((k for k, ln in enumerate(body) if not ln.strip()), len(body))  # a blank line ends the block
    columns = ["Frame", "Sub Frame"] + [f"{m}.{a}" for m in names for a in "XYZ"]
    data = parse_rows(body[:end], 6, ncols, ",", path, columns=columns, cut=cut and end == len(body))
    if data.shape[0] == 0:
        raise FormatError("no data rows", path, line=6)
    first = int(data[0, 0]) if np.isfinite(data[0, 0]) else 1
    start = (first - 1) / rate
    positions = data[:, 2:].reshape(-1, len(names), 3)
    try:  # the export says nothing of its lab frame
        up, source = detect_up_axis(positions, names), "data"
    except ParameterError:  # no frame with two markers: Nexus' default lab frame
        up, source = "z", "default"
    markers = Markers(names, positions, rate, start=start, unit=unit, up_axis=up)
    meta.update(n_frames=markers.n_frames, first_frame=first - 1, duration=markers.duration,
                nan_fraction=markers.nan_fraction, up_axis=up, up_axis_source=source)
    return meta, markers


def _plain(lines: list[str], path: str, header_only: bool = False, cut: bool = False):
    k0 = next((k for k, ln in enumerate(lines) if ln.strip()), None)
    if k0 is None:
        raise FormatError("file is empty", path, line=1)
    delim = _delim(lines[k0])
    labels = [x.strip().strip('"') for x in split(lines[k0], delim)]
    while labels and not labels[-1]:
        labels.pop()
    if not labels:
        raise FormatError("no column names", path, line=k0 + 1)
    low = [x.lower() for x in labels]
    ti = next((i for i, x in enumerate(low) if x in _TIME_NAMES), 0)
    meta = {"format": "csv", "flavour": "table", "path": path, "columns": [x for i, x in enumerate(labels) if i != ti],
            "time_column": labels[ti], "delimiter": delim, "up_axis": "y", "up_axis_source": "default"}
    if header_only:
        meta["n_frames"] = None
        return meta, None
    data = parse_rows(lines[k0 + 1:], k0 + 2, len(labels), delim, path, pad=False, columns=labels, cut=cut)
    if data.shape[0] == 0:
        raise FormatError("no data rows", path, line=k0 + 2)
    t = data[:, ti]
    if not np.isfinite(t).all() or (t.size > 1 and np.any(np.diff(t) <= 0)):
        bad = int(np.argmax(~np.isfinite(t) | np.r_[False, np.diff(t) <= 0]))
        raise FormatError(f"the time column {labels[ti]!r} must increase strictly", path, line=k0 + 2 + bad)
    kw = time_axis(t)
    others = [i for i in range(len(labels)) if i != ti]
    chans = channels_from_columns(unique([labels[i] for i in others]), data[:, others], kw)
    meta.update(n_frames=data.shape[0], rate=kw.get("rate"), start=float(t[0]), duration=float(t[-1] - t[0]))
    return meta, chans


def read_csv_header(path) -> dict:
    """The metadata of a CSV file (plain columns or a Vicon Nexus export) from its first lines only.

    Parameters
    ----------
    path : str or os.PathLike
        A local file.

    Returns
    -------
    dict
        What :func:`read_csv` puts in ``Recording.metadata`` that the header says (rate, columns...).

    Raises
    ------
    FormatError
        An empty file or a header that cannot be read, with the line.
    """
    path = str(path)
    with open(path, "rb") as fh:
        lines = [fh.readline().decode("utf-8", "replace").rstrip("\r\n") for _ in range(5)]
    if _is_nexus(lines):
        return _nexus(lines, path, header_only=True)[0]
    return _plain(lines, path, header_only=True)[0]


def read_csv(path, **opts) -> Recording:
    """Read a CSV table (channels) or a Vicon Nexus trajectories export (markers).

    Parameters
    ----------
    path : str or os.PathLike
        A local CSV file.

    Returns
    -------
    Recording

    Raises
    ------
    FormatError
        If it is not a readable CSV file (the message says where).
    ParameterError
        If an option is given (none is taken).
    """
    if opts:
        raise ParameterError(f"read_csv takes no options; got {sorted(opts)}")
    path = str(path)
    lines, cut = read_text_lines(path)
    if _is_nexus(lines):
        meta, markers = _nexus(lines, path, cut=cut)
        return Recording(markers=markers, metadata=meta)
    meta, chans = _plain(lines, path, cut=cut)
    return Recording(channels=chans, metadata=meta)


def _cell(x: float) -> str:
    return "" if not np.isfinite(x) else repr(float(x))


def write_csv(recording, path, **opts) -> None:
    """Write channels (or markers) with a leading ``time`` column, atomically.

    Parameters
    ----------
    recording : Recording
        What to write: its channels, else its markers.
    path : str or os.PathLike
        The file to write.

    Raises
    ------
    ParameterError
        If there is nothing to write, the channels are not on one time axis, or an option is given.
    """
    if opts:
        raise ParameterError(f"write_csv takes no options; got {sorted(opts)}")
    if isinstance(recording, Markers):
        recording = Recording(markers=recording)
    chans = getattr(recording, "channels", None) or (recording if isinstance(recording, dict) else None)
    markers = getattr(recording, "markers", None)
    if chans:
        items = list(chans.items())
        times = items[0][1].times
        cols, names = [], []
        for lab, ch in items:
            if len(ch) != times.size or not np.allclose(ch.times, times, rtol=0, atol=1e-12):
                raise ParameterError(f"channel {lab!r} is not on the time axis of {items[0][0]!r}")
            v = ch.values.reshape(len(ch), -1)
            if v.shape[1] == 1:
                names.append(lab)
            else:
                names += [f"{lab}_{k}" for k in ("XYZ" if v.shape[1] == 3 else range(v.shape[1]))]
            cols.append(v)
        values = np.column_stack([times] + cols)
    elif markers is not None:
        names = [f"{lab}_{a}" for lab in markers.labels for a in "XYZ"]
        values = np.column_stack([markers.times, markers.positions.reshape(markers.n_frames, -1)])
    else:
        raise ParameterError("write_csv needs a Recording with channels or markers (or a dict of channels)")
    for n in names:
        if "," in n or '"' in n:
            raise ParameterError(f"column name {n!r} contains a comma or a quote")
    out = [",".join(["time"] + names)]
    out += [",".join(_cell(x) for x in row) for row in values]
    with atomic_write(path, "w", newline="\n") as fh:
        fh.write("\n".join(out) + "\n")


def _formats():
    from mocapflow.io import Format

    return [Format("csv", (".csv",), read_csv, write_csv, read_csv_header, None,
                   "CSV table (time + named columns) or Vicon Nexus trajectories export")]


def __getattr__(name):
    if name == "FORMATS":
        return _formats()
    raise AttributeError(name)

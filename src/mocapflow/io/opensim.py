"""OpenSim TRC (marker trajectories) and MOT/STO (coordinates, forces) read and write.

TRC
    Tab-, comma- or space-delimited. Marker names come from the 4th line (the
    header's NumMarkers may disagree: warning). Blank fields and short (ragged)
    rows are NaN. Fewer rows than NumFrames: :class:`FormatWarning` and the rows
    present. The writer writes NaN as blank fields, OpenSim's convention.
MOT / STO
    Header lines up to ``endheader`` (``key=value`` pairs kept in metadata),
    a column-label line, then rows. Values are returned as they are stored:
    with ``inDegrees=yes`` rotational coordinates stay in degrees (unit
    ``"deg"``) — the file does not say which columns are angles, and forces or
    translations must not be converted; ``metadata["in_degrees"]`` records the
    flag and the writer writes it back. Columns become :class:`ScalarChannel`s in
    ``recording.channels`` (uniform when the time column is evenly spaced).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from mocapflow.atomic import atomic_write
from mocapflow.data.markers import Markers
from mocapflow.data.recording import Recording
from mocapflow.errors import FormatError, ParameterError
from mocapflow.io._table import (channels_from_columns, guess_delimiter, parse_rows, read_lines,
                                 split, time_axis, unique)
from mocapflow.io._common import FormatWarning

__all__ = ["read_trc", "write_trc", "read_trc_header", "read_mot", "write_mot", "read_mot_header"]


# ------------------------------------------------------------------ TRC
def sniff_trc(head: bytes) -> bool:
    return head.lstrip(b"\xef\xbb\xbf").startswith(b"PathFileType")


def _trc_header(lines: list[str], path: str) -> dict:
    if not lines:
        raise FormatError("file is empty", path, line=1)
    if not lines[0].startswith("PathFileType"):
        raise FormatError(f"not a TRC file: the first line must start with 'PathFileType', found "
                          f"{lines[0][:30]!r}", path, line=1)
    if len(lines) < 5:
        raise FormatError(f"truncated TRC header: {len(lines)} lines, the header needs 5", path,
                          line=len(lines))
    delim = guess_delimiter(lines[1])
    keys = [k.strip() for k in split(lines[1], delim)]
    vals = [v.strip() for v in split(lines[2], delim)]
    info = dict(zip(keys, vals))
    for k in ("DataRate", "NumFrames", "NumMarkers"):
        if k not in info or not info[k]:
            raise FormatError(f"TRC header lacks {k}", path, line=3)
    try:
        rate = float(info["DataRate"])
        declared = int(float(info["NumFrames"]))
        nm_declared = int(float(info["NumMarkers"]))
    except ValueError:
        raise FormatError("TRC header values are not numbers", path, line=3) from None
    if not (np.isfinite(rate) and rate > 0 and np.isfinite(1.0 / rate)):
        raise FormatError(f"DataRate must be positive, found {info['DataRate']!r}", path, line=3)
    names_line = split(lines[3], delim)
    if len(names_line) < 2 or names_line[0].strip() not in ("Frame#", "Frame"):
        raise FormatError(f"expected 'Frame#' and 'Time' on line 4, found {lines[3][:30]!r}", path, line=4)
    names = [n.strip() for n in names_line[2:] if n.strip()]
    return {"format": "trc", "path": path, "rate": rate, "declared_frames": declared, "n_frames": declared,
            "declared_markers": nm_declared, "n_markers": len(names), "markers": names,
            "unit": info.get("Units", ""), "delimiter": delim, "header": info,
            "duration": (declared - 1) / rate if declared else 0.0}


def read_trc_header(path) -> dict:
    path = str(path)
    with open(path, "rb") as fh:
        head = [fh.readline().decode("utf-8", "replace") for _ in range(5)]
    return _trc_header([h.rstrip("\r\n") for h in head if h], path)


def read_trc(path, **opts) -> Recording:
    """Read a TRC file into a :class:`Recording` with :class:`Markers`."""
    if opts:
        raise ParameterError(f"read_trc takes no options; got {sorted(opts)}")
    path = str(path)
    lines = read_lines(path)
    meta = _trc_header(lines, path)
    names = list(meta["markers"])
    delim = meta["delimiter"]
    body = lines[5:]
    widest = 0
    for line in body:
        f = split(line, delim)
        k = len(f)
        while k and not f[k - 1].strip():
            k -= 1
        widest = max(widest, k)
    n_data = max(0, -(-(widest - 2) // 3))
    n = max(len(names), n_data)
    if meta["declared_markers"] != len(names) or n != len(names):
        warnings.warn(FormatWarning(f"{path}: NumMarkers={meta['declared_markers']}, line 4 names {len(names)} "
                                    f"markers and the rows hold up to {n_data}; reading {n} markers, the "
                                    f"unnamed ones as 'unnamed_<k>'"), stacklevel=2)
    names += [f"unnamed_{k + 1}" for k in range(len(names), n)]
    meta["markers"] = names
    meta["n_markers"] = n
    ncols = 2 + 3 * n
    data = parse_rows(body, 6, ncols, delim, path)
    if data.shape[0] != meta["declared_frames"]:
        warnings.warn(FormatWarning(f"{path}: NumFrames={meta['declared_frames']} but {data.shape[0]} data "
                                    f"rows; using the {data.shape[0]} rows present"), stacklevel=2)
    if data.shape[0] == 0:
        raise FormatError("no data rows", path, line=len(lines))
    t = data[:, 1]
    start = float(t[0]) if np.isfinite(t[0]) else 0.0
    pos = data[:, 2:].reshape(-1, len(names), 3)
    markers = Markers(names, pos, meta["rate"], start=start, unit=meta["unit"])
    meta.update(n_frames=markers.n_frames, duration=markers.duration, nan_fraction=markers.nan_fraction,
                first_frame=int(data[0, 0]) if np.isfinite(data[0, 0]) else 1, start=start)
    return Recording(markers=markers, metadata=meta)


def _num(x: float) -> str:
    return "" if not np.isfinite(x) else f"{x:.10g}"


def write_trc(recording, path, **opts) -> None:
    """Write the recording's markers as a tab-delimited TRC file, atomically."""
    markers = recording if isinstance(recording, Markers) else getattr(recording, "markers", None)
    if markers is None:
        raise ParameterError("write_trc needs a Recording with markers (or Markers)")
    m, n = markers.n_markers, markers.n_frames
    rate = markers.rate
    out = [f"PathFileType\t4\t(X/Y/Z)\t{Path(path).name}",
           "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
           f"{rate:.10g}\t{rate:.10g}\t{n}\t{m}\t{markers.unit or 'mm'}\t{rate:.10g}\t1\t{n}",
           "Frame#\tTime\t" + "\t".join(f"{lab}\t\t" for lab in markers.labels),
           "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(m)),
           ""]
    times = markers.times
    flat = markers.positions.reshape(n, 3 * m)
    for k in range(n):
        out.append(f"{k + 1}\t{times[k]:.10g}\t" + "\t".join(_num(x) for x in flat[k]))
    with atomic_write(path, "w", newline="\n") as fh:
        fh.write("\n".join(out) + "\n")


# ------------------------------------------------------------------ MOT / STO
def sniff_mot(head: bytes) -> bool:
    return b"endheader" in head.lower()


def _mot_header(lines: list[str], path: str) -> tuple[dict, int]:
    if not lines:
        raise FormatError("file is empty", path, line=1)
    end = None
    info: dict[str, str] = {}
    for k, line in enumerate(lines):
        s = line.strip().rstrip(",\t").strip()
        if s.lower() == "endheader":
            end = k
            break
        if "=" in s:
            key, _, val = s.partition("=")
            info[key.strip()] = val.strip().strip(",")
    if end is None:
        raise FormatError("no 'endheader' line (not a MOT/STO file, or truncated)", path, line=len(lines))
    k = end + 1
    while k < len(lines) and not lines[k].strip():
        k += 1
    if k >= len(lines):
        raise FormatError("no column labels after 'endheader'", path, line=len(lines))
    delim = guess_delimiter(lines[k])
    labels = [x.strip() for x in split(lines[k], delim)]
    while labels and not labels[-1]:
        labels.pop()
    if not labels or labels[0].lower() != "time":
        raise FormatError(f"the first column must be 'time', found {labels[:1]!r}", path, line=k + 1)
    in_deg = info.get("inDegrees", "").lower() in ("yes", "true", "1")
    meta = {"format": "mot", "path": path, "name": lines[0].strip().strip(",") if "=" not in lines[0] else "",
            "columns": labels[1:], "in_degrees": in_deg, "header": info, "delimiter": delim,
            "declared_frames": int(info["nRows"]) if info.get("nRows", "").isdigit() else None}
    meta["n_frames"] = meta["declared_frames"]
    return meta, k


def read_mot_header(path) -> dict:
    """The header and column labels of a MOT/STO file, without its rows."""
    path = str(path)
    lines: list[str] = []
    after_end = False
    with open(path, "rb") as fh:
        for _ in range(10000):
            ln = fh.readline()
            if not ln:
                break
            s = ln.decode("utf-8", "replace").rstrip("\r\n")
            lines.append(s)
            if after_end and s.strip():
                break
            if s.strip().rstrip(",\t").strip().lower() == "endheader":
                after_end = True
    meta, _ = _mot_header(lines, path)
    return meta


def _units(labels: list[str], in_deg: bool, kind: str) -> list[str]:
    if not in_deg or kind.lower() != "coordinates":
        return [""] * len(labels)
    return ["m" if lab.endswith(("_tx", "_ty", "_tz")) else "deg" for lab in labels]


def read_mot(path, **opts) -> Recording:
    """Read a MOT/STO file: one :class:`ScalarChannel` per column in ``recording.channels``."""
    if opts:
        raise ParameterError(f"read_mot takes no options; got {sorted(opts)}")
    path = str(path)
    lines = read_lines(path)
    meta, k = _mot_header(lines, path)
    labels = meta["columns"]
    data = parse_rows(lines[k + 1:], k + 2, 1 + len(labels), meta["delimiter"], path, pad=False)
    if data.shape[0] == 0:
        raise FormatError("no data rows", path, line=len(lines))
    if meta["declared_frames"] is not None and data.shape[0] != meta["declared_frames"]:
        warnings.warn(FormatWarning(f"{path}: nRows={meta['declared_frames']} but {data.shape[0]} data rows; "
                                    f"using the {data.shape[0]} rows present"), stacklevel=2)
    t = data[:, 0]
    if not np.isfinite(t).all() or (t.size > 1 and np.any(np.diff(t) <= 0)):
        bad = int(np.argmax(~np.isfinite(t) | np.r_[False, np.diff(t) <= 0]))
        raise FormatError("the time column must increase strictly", path, line=k + 2 + bad)
    kw = time_axis(t)
    units = _units(labels, meta["in_degrees"], meta["name"])
    chans = channels_from_columns(unique(labels), data[:, 1:], kw, units)
    meta.update(n_frames=data.shape[0], rate=kw.get("rate"), start=float(t[0]),
                duration=float(t[-1] - t[0]), times=None if "rate" in kw else t)
    return Recording(channels=chans, metadata=meta)


def write_mot(recording, path, in_degrees: bool | None = None, name: str | None = None) -> None:
    """Write ``recording.channels`` (all on one time axis) as a tab-delimited MOT file, atomically."""
    chans = getattr(recording, "channels", None) or (recording if isinstance(recording, dict) else None)
    if not chans:
        raise ParameterError("write_mot needs a Recording with channels (or a dict of channels)")
    items = list(chans.items())
    times = items[0][1].times
    for lab, ch in items:
        if len(ch) != times.size or not np.allclose(ch.times, times, rtol=0, atol=1e-12):
            raise ParameterError(f"channel {lab!r} is not on the time axis of {items[0][0]!r}")
        if ch.values.ndim != 1:
            raise ParameterError(f"channel {lab!r} is not scalar; MOT columns are scalar")
    meta = getattr(recording, "metadata", {}) or {}
    if in_degrees is None:
        in_degrees = bool(meta.get("in_degrees", False))
    name = name or meta.get("name") or Path(path).stem
    values = np.column_stack([times] + [ch.values for _, ch in items])
    out = [name, "version=1", f"nRows={values.shape[0]}", f"nColumns={values.shape[1]}",
           f"inDegrees={'yes' if in_degrees else 'no'}", "endheader",
           "time\t" + "\t".join(lab.split("#")[0] for lab, _ in items)]
    body = ["\t".join("NaN" if not np.isfinite(x) else repr(float(x)) for x in row) for row in values]
    with atomic_write(path, "w", newline="\n") as fh:
        fh.write("\n".join(out + body) + "\n")


def _formats():
    from mocapflow.io import Format

    return [Format("trc", (".trc",), read_trc, write_trc, read_trc_header, sniff_trc,
                   "OpenSim/Motion Analysis TRC marker trajectories"),
            Format("mot", (".mot", ".sto"), read_mot, write_mot, read_mot_header, sniff_mot,
                   "OpenSim MOT/STO table of coordinates or forces")]


def __getattr__(name):
    if name == "FORMATS":
        return _formats()
    raise AttributeError(name)

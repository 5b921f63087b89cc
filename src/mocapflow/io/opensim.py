"""OpenSim TRC (marker trajectories) and MOT/STO (tables over time) read and write.

Files are read as OpenSim 4 reads them: opensim-core's ``TRCFileAdapter``, its
``STOFileAdapter`` (``DelimFileAdapter``) and the legacy ``Storage`` reader, which
OpenSim uses for version-1 tables with a row count. Where other tools write
files OpenSim would not read (comma- or space-delimited TRC and comma-delimited
MOT exports, ragged TRC rows, blank packed cells), the reader is more lenient;
every such case is listed here.

Up axis
    OpenSim's ground frame is Y-up and neither format says otherwise, so every
    header and recording has ``metadata["up_axis"] = "y"`` with
    ``metadata["up_axis_source"] = "convention"``, and TRC markers have
    ``up_axis="y"``.
TRC
    Line 1 starts with ``PathFileType``. The key and value lines (2 and 3) are
    split on the delimiter of line 2 (tab as OpenSim; comma or whitespace from
    other tools), each field trimmed and empty fields dropped, as OpenSim does:
    ``100.0\\t\\t 100.0\\t\\t 238 ...`` reads. Marker names come from line 4
    (empty fields dropped; the header's NumMarkers may disagree: warning). Rows
    are split on the same delimiter: blank fields and short (ragged) rows are
    NaN. Fewer rows than NumFrames: :class:`FormatWarning` and the rows present.
    A file that ends inside its last row (cut mid-frame) reads without that row,
    with a warning naming the line; an infinite value is a :class:`FormatError`
    naming the line and column (both as :mod:`mocapflow.io._table` says, for MOT too).
    A DataRate that disagrees with the Time column's step by over 1 %
    (a file resampled without its header) gives way to the Time column, which
    OpenSim uses, with a warning. The writer writes NaN as blank fields and
    ends each row with a tab, as OpenSim's writer does: OpenSim's tokeniser
    drops the field after the last tab, so a row ending in blank fields needs it.
    TRC has no per-sample flag: filled samples (``Markers.filled``, from gap filling)
    are written as values and listed in ``<file>.filled.csv`` beside it (a ``#``
    line with the TRC's SHA-256, then ``marker,first_frame,last_frame`` runs in
    ``Frame#`` numbers), which the reader reads back into ``Markers.filled``; a list
    whose SHA-256 is not the file's (the TRC rewritten by another tool) is ignored
    with a warning. Other tools ignore the list.
MOT / STO header
    Lines up to ``endheader`` (any case, maybe padded by tabs or commas).
    ``key=value`` lines go to ``metadata["header"]``, and so do the ``Storage``
    keys written without ``=`` (``name``, ``datarows``, ``datacolumns``,
    ``range``, ... as SIMM wrote them); the first non-blank line, when it is no
    key, is the table's name (often the file name in old files); other lines
    (descriptions, ``#`` comments) go to ``metadata["description"]``. Blank lines
    and CRLF or CR line ends anywhere.
MOT / STO columns
    The layout is chosen as OpenSim chooses its reader. A ``version`` of at most
    1 with a row or column count (``nRows``/``nColumns``, ``datarows``/
    ``datacolumns``) is a ``Storage`` table: labels and values are separated by
    runs of whitespace (a label line split on tabs is used instead when only it
    matches the rows, so a label may hold a space; a row whose tab-separated
    fields match the labels only with its blank fields keeps them as NaN). Otherwise (``version=2``/
    ``3``, or no count) columns are separated by tabs, each field trimmed, so
    labels may hold spaces; a label line without tabs is split on whitespace.
    A label line without tabs but with commas is comma-separated (other tools'
    exports). Empty labels are dropped (both OpenSim readers do); blank fields
    are NaN (OpenSim's ``IO::stod`` makes them NaN); blank lines between rows
    are skipped; a short row is a :class:`FormatError`, unless the file ends
    inside it (that row is dropped, with a warning). ``metadata["layout"]`` says which: ``"storage"``, ``"adapter"``
    or ``"comma"``. Fewer rows than ``nRows``, or (``Storage`` layout, which
    reads by it) a ``nColumns`` that disagrees with the labels:
    :class:`FormatWarning`, and what the rows and labels hold.
MOT / STO values
    ``DataType`` (``metadata["data_type"]``, default ``double``) says what a cell
    holds: ``double`` columns become :class:`ScalarChannel`\\ s; the others are
    comma-packed cells, one channel per column: ``Quaternion`` (OpenSense
    orientations, ``w,x,y,z``) a :class:`QuaternionChannel` normalised to unit
    (a zero quaternion is NaN, as SimTK makes it) and made hemisphere-continuous;
    ``Vec3`` (accelerometer, gyroscope, marker tables) and ``UnitVec3``
    (normalised) a :class:`VectorChannel`; ``Vec2``, ``Vec4`` ... ``Vec12`` a
    :class:`Channel` of shape (N, M); ``SpatialVec`` a :class:`Channel` of shape
    (N, 2, 3), rotational then translational part. Other DataTypes are refused,
    as OpenSim refuses them. Values are returned as stored: with degrees
    (``inDegrees=yes``; a ``Storage`` ``.mot`` without ``version`` is degrees,
    as OpenSim assumes for SIMM files) rotational coordinates stay in degrees
    (unit ``"deg"``; the file does not say which columns are angles, and forces
    or translations must not be converted); ``metadata["in_degrees"]`` records
    the flag and the writer writes it back.
MOT / STO time
    The time column must increase. A time written twice in a row (RRA and CMC
    write their last row twice) keeps the last of those rows, as ``Storage``
    does, with one :class:`FormatWarning` giving the count; a time that goes
    back or is not finite is a :class:`FormatError` with its line. Channels are
    uniform when the times are evenly spaced. A table with no rows (the
    controls of a model without controls) reads as channels of no samples,
    with a warning.
MOT / STO writing
    Scalar channels: the ``Storage`` layout (``version=1``, ``nRows``,
    ``nColumns``, ``inDegrees``), or the ``STOFileAdapter`` layout
    (``DataType=double``, ``version=3``) when a value is not finite or a label
    holds a space, which ``Storage``'s whitespace-split reader would misread.
    Quaternion, vector and other multi-component channels: the
    ``STOFileAdapter`` (OpenSense) layout with ``DataRate`` when uniform,
    ``DataType``, ``version=3``, tab-separated columns and comma-packed cells,
    to ``.sto`` only (OpenSim reads ``.mot`` files as doubles).
"""

from __future__ import annotations

import csv
import hashlib
import re
import warnings
from pathlib import Path

import numpy as np

from mocapflow.atomic import atomic_write
from mocapflow.data.channel import Channel, QuaternionChannel, VectorChannel
from mocapflow.data.markers import Markers
from mocapflow.data.recording import Recording
from mocapflow.errors import FormatError, ParameterError
from mocapflow.io._common import FormatWarning
from mocapflow.io._table import (channels_from_columns, drop_cut_last_row, guess_delimiter, is_blank,
                                 parse_numbered_rows,
                                 parse_rows, read_text_lines, split, time_axis, unique)

__all__ = ["read_trc", "write_trc", "read_trc_header", "read_mot", "write_mot", "read_mot_header",
           "DATA_TYPES"]

#: OpenSim's ``DataType`` names and the shape of one cell (``()`` is one number).
DATA_TYPES: dict[str, tuple[int, ...]] = {
    "double": (), **{f"Vec{m}": (m,) for m in range(2, 13)}, "UnitVec3": (3,), "Quaternion": (4,),
    "SpatialVec": (2, 3)}

_UP = {"up_axis": "y", "up_axis_source": "convention"}


def _fields(line: str, delim: str | None) -> list[str]:
    """The trimmed fields of a header line, empty ones dropped (OpenSim's ``eraseEmptyElements``)."""
    return [x.strip() for x in split(line, delim) if x.strip()]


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
    keys = _fields(lines[1], delim)
    vals = _fields(lines[2], delim)
    every = [v.strip() for v in split(lines[2], delim)]
    if len(vals) != len(keys) and len(every) == len(keys):
        vals = every  # a blank value (Units, say) in its own field
    info = dict(zip(keys, vals))
    for k in ("DataRate", "NumFrames", "NumMarkers"):
        if k not in info or not info[k]:
            raise FormatError(f"TRC header lacks {k}", path, line=3)
    try:
        rate = float(info["DataRate"])
        declared = int(float(info["NumFrames"]))
        nm_declared = int(float(info["NumMarkers"]))
    except (ValueError, OverflowError):
        raise FormatError("TRC header values are not numbers", path, line=3) from None
    if not (np.isfinite(rate) and rate > 0 and np.isfinite(1.0 / rate)):
        raise FormatError(f"DataRate must be positive, found {info['DataRate']!r}", path, line=3)
    names_line = split(lines[3], delim)
    if len(names_line) < 2 or names_line[0].strip() not in ("Frame#", "Frame"):
        raise FormatError(f"expected 'Frame#' and 'Time' on line 4, found {lines[3][:30]!r}", path, line=4)
    names = _fields("\t".join(names_line[2:]), "\t")
    return {"format": "trc", "path": path, "rate": rate, "declared_frames": declared, "n_frames": declared,
            "declared_markers": nm_declared, "n_markers": len(names), "markers": names,
            "unit": info.get("Units", ""), "delimiter": delim, "header": info,
            "duration": (declared - 1) / rate if declared else 0.0, **_UP}


def read_trc_header(path) -> dict:
    """The header of a TRC file (rate, declared frames, marker names, unit), without its rows.

    Parameters
    ----------
    path : str or os.PathLike
        A local TRC file.

    Returns
    -------
    dict

    Raises
    ------
    FormatError
        If its header cannot be read.
    """
    path = str(path)
    with open(path, "rb") as fh:
        head = [fh.readline().decode("utf-8", "replace") for _ in range(5)]
    return _trc_header([h.rstrip("\r\n") for h in head if h], path)


def read_trc(path, **opts) -> Recording:
    """Read a TRC file into a :class:`Recording` with Y-up :class:`Markers` (positions (N, M, 3)).

    Parameters
    ----------
    path : str or os.PathLike
        A local TRC file.

    Returns
    -------
    Recording

    Raises
    ------
    FormatError
        If it is not a readable TRC file (the message says where).
    ParameterError
        If an option is given (none is taken).
    """
    if opts:
        raise ParameterError(f"read_trc takes no options; got {sorted(opts)}")
    path = str(path)
    lines, cut = read_text_lines(path)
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
    columns = ["Frame#", "Time"] + [f"{m}.{a}" for m in names for a in "XYZ"]
    data = parse_rows(body, 6, ncols, delim, path, columns=columns, cut=cut)
    if data.shape[0] != meta["declared_frames"]:
        warnings.warn(FormatWarning(f"{path}: NumFrames={meta['declared_frames']} but {data.shape[0]} data "
                                    f"rows; using the {data.shape[0]} rows present"), stacklevel=2)
    if data.shape[0] == 0:
        raise FormatError("no data rows", path, line=len(lines))
    t = data[:, 1]
    start = float(t[0]) if np.isfinite(t[0]) else 0.0
    rate = meta["rate"] = _time_column_rate(t, meta["rate"], meta["header"]["DataRate"], path)
    pos = data[:, 2:].reshape(-1, len(names), 3)
    markers = Markers(names, pos, rate, start=start, unit=meta["unit"], up_axis="y",
                      filled=_read_filled(path, names, pos.shape[0]))
    meta.update(n_frames=markers.n_frames, duration=markers.duration, nan_fraction=markers.nan_fraction,
                first_frame=int(data[0, 0]) if np.isfinite(data[0, 0]) else 1, start=start)
    return Recording(markers=markers, metadata=meta)


def _read_filled(path: str, names: list[str], n: int) -> np.ndarray | None:
    """The filled-sample flags :func:`write_trc` listed beside ``path`` (None without a list); a list
    written for other bytes than the file's, or unreadable, is ignored with a warning."""
    sidecar = Path(path + FILLED_SUFFIX)
    if not sidecar.is_file():
        return None
    lines = sidecar.read_text(encoding="utf-8").splitlines()
    digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    if not lines or not lines[0].endswith(f"sha256 {digest}"):
        warnings.warn(FormatWarning(f"{sidecar}: lists the filled samples of another version of {path}; "
                                    "ignored"), stacklevel=3)
        return None
    mask = np.zeros((n, len(names)), dtype=bool)
    for k, row in enumerate(csv.reader(lines[2:]), start=3):
        try:
            j, a, b = names.index(row[0]), int(row[1]), int(row[2])
        except (ValueError, IndexError):
            warnings.warn(FormatWarning(f"{sidecar}: line {k} is no 'marker,first_frame,last_frame' of "
                                        f"{path}; the filled-sample list is ignored"), stacklevel=3)
            return None
        mask[max(a - 1, 0):b, j] = True
    return mask


def _time_column_rate(t: np.ndarray, rate: float, declared: str, path: str) -> float:
    """The Time column's rate when DataRate disagrees with it by over 1 %, else ``rate`` (Hz).

    OpenSim takes a TRC's times from its Time column; some files were resampled
    without their DataRate being changed. The column's rate is its mean step over
    the steps within 10 % of the median one (a short last step left out), so that
    times rounded to a few digits still give the rate they were rounded from.
    """
    d = np.diff(t)
    if t.size < 2 or not np.isfinite(t).all() or not (d > 0).all():
        return rate
    if abs((t.size - 1) / (t[-1] - t[0]) - rate) <= 0.01 * rate:
        return rate
    med = float(np.median(d))
    steps = 1.0 / float(np.mean(d[np.abs(d - med) <= 0.1 * med]))
    if not np.isfinite(steps) or abs(steps - rate) <= 0.01 * rate:
        return rate
    if abs(steps - round(steps)) < 1e-6 * steps:
        steps = float(round(steps))
    warnings.warn(FormatWarning(f"{path}: DataRate={declared} but the Time column steps {1 / steps:.6g} s "
                                f"({steps:.6g} Hz); using the Time column's rate, as OpenSim uses its times"),
                  stacklevel=3)
    return steps


def _num(x: float) -> str:
    return "" if not np.isfinite(x) else f"{x:.10g}"


def write_trc(recording, path, **opts) -> None:
    """Write the recording's markers as a tab-delimited TRC file, atomically (gaps as blank fields).

    TRC has no per-sample flag, so filled samples (``Markers.filled``) are written as values and
    listed beside the file in ``<path>.filled.csv`` (with the TRC's SHA-256), which :func:`read_trc`
    reads back; a stale list from an earlier write is removed.

    Parameters
    ----------
    recording : Recording or Markers
        What to write.
    path : str or os.PathLike
        The file to write.

    Raises
    ------
    ParameterError
        If there are no markers.
    """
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
        out.append(f"{k + 1}\t{times[k]:.10g}\t" + "".join(_num(x) + "\t" for x in flat[k]))
    data = ("\n".join(out) + "\n").encode("utf-8")
    sidecar = Path(str(path) + FILLED_SUFFIX)
    if markers.filled is not None and markers.filled.any():
        with atomic_write(sidecar, "w", newline="\n") as fh:  # first: a TRC never goes without its list
            fh.write(_filled_list(markers.labels, markers.filled, Path(path).name, data))
    with atomic_write(path, "wb") as fh:
        fh.write(data)
    if not (markers.filled is not None and markers.filled.any()):
        sidecar.unlink(missing_ok=True)


FILLED_SUFFIX = ".filled.csv"
"""What :func:`write_trc` appends to a TRC's path for the list of its filled samples."""


def _filled_list(labels, filled: np.ndarray, name: str, data: bytes) -> str:
    """The list of a TRC's filled samples: a ``#`` line naming the file and the SHA-256 of its bytes
    ``data``, then ``marker,first_frame,last_frame`` rows, one per run of filled frames of a marker
    (frames as in the TRC's ``Frame#`` column, from 1, inclusive)."""
    rows = [f"# mocapflow: samples of {name} filled, not measured; sha256 {hashlib.sha256(data).hexdigest()}",
            "marker,first_frame,last_frame"]
    for j, label in enumerate(labels):
        edges = np.flatnonzero(np.diff(np.concatenate(([0], filled[:, j].astype(np.int8), [0]))))
        rows += [f"{_csv_field(label)},{a + 1},{b}" for a, b in zip(edges[0::2], edges[1::2])]
    return "\n".join(rows) + "\n"


def _csv_field(text: str) -> str:
    return '"' + text.replace('"', '""') + '"' if any(c in text for c in ',"\n') else text


# ------------------------------------------------------------------ MOT / STO header
def sniff_mot(head: bytes) -> bool:
    return b"endheader" in head.lower()


# Storage::parseHeaders: keys it knows when written "key value" (SIMM) rather than "key=value".
_STORAGE_KEYS = {"name", "nr", "nRows", "datarows", "nc", "nColumns", "datacolumns", "units", "version",
                 "inDegrees", "range", "Range", "wrap", "Wrap", "WRAP", "event", "enforce_loops",
                 "enforce_constraints", "calc_derivatives"}
_YES = ("yes", "y", "true", "1")


def _is_endheader(line: str) -> bool:
    return line.strip().rstrip(",\t").strip().lower() == "endheader"


def _count(info: dict, *keys: str) -> int | None:
    """The first of ``keys`` present, read as C's ``atoi`` reads it (as ``Storage`` does): leading digits."""
    for k in keys:
        m = re.match(r"\s*([+-]?\d+)", info.get(k, ""))
        if m:
            return int(m.group(1))
    return None


def _mot_header(lines: list[str], path: str) -> tuple[dict, int]:
    """Header metadata and the index of the label line; ``lines`` may stop after the first data row."""
    if not lines:
        raise FormatError("file is empty", path, line=1)
    end = None
    info: dict[str, str] = {}
    lines_of: dict[str, int] = {}
    name = ""
    description: list[str] = []
    first = True
    for k, line in enumerate(lines):
        if _is_endheader(line):
            end = k
            break
        s = line.strip().rstrip(",\t").strip()
        if not s:
            continue
        word = s.split()[0]
        if "=" in s:
            key, _, val = s.partition("=")
        elif word in _STORAGE_KEYS:
            key, val = word, s[len(word):]
        else:
            key = val = ""
        if key.strip():
            key = key.strip()
            info[key] = val.strip().strip(",").strip()
            lines_of[key] = k + 1
        elif first and not s.startswith("#") and not s.startswith("Angles are in "):
            name = s
        else:
            description.append(s)
        first = False
    if end is None:
        raise FormatError("no 'endheader' line (not a MOT/STO file, or truncated)", path, line=len(lines))
    name = info.get("name") or name
    data_type = info.get("DataType", "double")
    if data_type not in DATA_TYPES:
        raise FormatError(f"DataType {data_type!r} is not one OpenSim reads ({', '.join(DATA_TYPES)})", path,
                          line=lines_of["DataType"])
    version = _count(info, "version") or 0
    n_rows = _count(info, "nRows", "nr", "datarows")
    n_cols = _count(info, "nColumns", "nc", "datacolumns")
    storage = version <= 1 and ((n_rows or 0) >= 1 or (n_cols or 0) >= 1) and data_type == "double"
    if "inDegrees" in info:
        in_deg = info["inDegrees"].lower() in _YES
    else:
        in_deg = "Angles are in degrees." in description  # Storage's version-0 wording
    if storage and version < 1 and Path(path).suffix.lower() == ".mot":
        in_deg = True  # Storage: "Motion files from SIMM are in degrees"
    k = end + 1
    while k < len(lines) and is_blank(lines[k], ","):
        k += 1
    if k >= len(lines):
        raise FormatError("no column labels after 'endheader'", path, line=len(lines))
    label_line = lines[k]
    first_row = next((ln for ln in lines[k + 1:] if ln.strip()), None)
    layout = "storage" if storage else "adapter"
    if "\t" not in label_line and "," in label_line and data_type == "double":
        delim: str | None = ","
        layout = "comma"
        labels = [x.strip() for x in label_line.split(",")]
        while labels and not labels[-1]:
            labels.pop()
    elif storage:
        delim = None
        labels = label_line.split()
        tabbed = _fields(label_line, "\t")
        if first_row is not None and len(labels) != len(first_row.split()) == len(tabbed):
            labels = tabbed  # a label with a space, the columns separated by tabs
    else:
        delim = "\t" if "\t" in label_line else None
        labels = _fields(label_line, delim)
    if not labels or labels[0].lower() != "time":
        raise FormatError(f"the first column must be 'time', found {labels[:1]!r}", path, line=k + 1)
    meta = {"format": "mot", "path": path, "name": name or "", "columns": labels[1:], "in_degrees": in_deg,
            "header": info, "description": description, "data_type": data_type, "version": version,
            "delimiter": delim, "layout": layout, "declared_frames": n_rows, "declared_columns": n_cols,
            "n_frames": n_rows, **_UP}
    return meta, k


def read_mot_header(path) -> dict:
    """The header and column labels of a MOT/STO file, without its rows.

    Parameters
    ----------
    path : str or os.PathLike
        A local MOT or STO file.

    Returns
    -------
    dict

    Raises
    ------
    FormatError
        If its header cannot be read.
    """
    path = str(path)
    lines: list[str] = []
    after_end = labels = False
    with open(path, "rb") as fh:
        for _ in range(10000):
            ln = fh.readline()
            if not ln:
                break
            s = ln.decode("utf-8", "replace").rstrip("\r\n")
            lines.append(s)
            if after_end and s.strip():
                if labels:
                    break  # the first row: Storage tables check their labels against it
                labels = True
            if _is_endheader(s):
                after_end = True
    meta, _ = _mot_header(lines, path)
    return meta


# ------------------------------------------------------------------ MOT / STO rows
def _units(labels: list[str], in_deg: bool, kind: str) -> list[str]:
    if not in_deg or kind.lower() != "coordinates":
        return [""] * len(labels)
    return ["m" if lab.endswith(("_tx", "_ty", "_tz")) else "deg" for lab in labels]


def _packed_rows(lines: list[str], first_line: int, labels: list[str], data_type: str, delim: str | None,
                 path: str, cut: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows of comma-packed cells: times (R,), values (R, ncols, *cell shape), line numbers (R,).

    As :func:`~mocapflow.io._table.parse_numbered_rows`: an infinite value is a FormatError naming its
    line and column, and a last row the file ends inside (``cut``) is dropped with a warning.
    """
    shape = DATA_TYPES[data_type]
    m = int(np.prod(shape))
    ncols = len(labels)
    if cut:
        lines = drop_cut_last_row(lines, first_line, ncols + 1, delim, path)
    times, values, numbers = [], [], []
    for k, line in enumerate(lines):
        if is_blank(line, delim):
            continue
        ln = first_line + k
        f = [x.strip() for x in split(line, delim)]
        while len(f) > ncols + 1 and not f[-1]:
            f.pop()
        if len(f) != ncols + 1:
            raise FormatError(f"expected the time and {ncols} {data_type} cells, found {len(f)} fields", path,
                              line=ln)
        row = []
        for cell in f[1:]:
            parts = cell.split(",") if cell else [""] * m
            if len(parts) != m:
                raise FormatError(f"a {data_type} cell holds {m} comma-separated values, found {len(parts)}: "
                                  f"{cell[:40]!r}", path, line=ln)
            row += parts
        try:
            nums = [float(x.strip() or "nan") for x in [f[0]] + row]
        except ValueError:
            bad = next(x for x in [f[0]] + row if not _is_number(x))
            raise FormatError(f"not a number: {bad.strip()[:30]!r}", path, line=ln) from None
        if np.isinf(nums).any():
            c = int(np.argmax(np.isinf(nums)))
            where = "the time" if c == 0 else f"column {1 + (c - 1) // m + 1} ({labels[(c - 1) // m]!r})"
            raise FormatError(f"{where} holds {([f[0]] + row)[c].strip()[:30]!r}, which is infinite in float64 "
                              f"(a gap is a blank field or nan)", path, line=ln)
        times.append(nums[0])
        values.append(nums[1:])
        numbers.append(ln)
    return (np.array(times, dtype=np.float64), np.array(values, dtype=np.float64).reshape((-1, ncols) + shape),
            np.array(numbers, dtype=np.int64))


def _is_number(x: str) -> bool:
    try:
        float(x.strip() or "nan")
    except ValueError:
        return False
    return True


def _blank_fields_as_nan(line: str, ncols: int) -> str:
    """A ``Storage`` row whose tab-separated fields, blanks included, are ``ncols``: blanks as ``nan``.

    Split on whitespace, as ``Storage`` reads, a blank field would shift the
    values after it; a row of the right width between tabs keeps its columns.
    """
    if "\t" not in line or len(line.split()) == ncols:
        return line
    fields = line.rstrip("\t").split("\t")
    if len(fields) != ncols:
        return line
    return "\t".join(f if f.strip() else "nan" for f in fields)


def _unique_times(t: np.ndarray, numbers: np.ndarray, path: str) -> np.ndarray:
    """Rows to keep: the last of each run of one repeated time; an error if time goes back or is not finite."""
    bad = ~np.isfinite(t)
    if bad.any():
        i = int(np.argmax(bad))
        raise FormatError(f"the time column must be finite, found {float(t[i])!r}", path, line=int(numbers[i]))
    d = np.diff(t)
    if (d < 0).any():
        i = int(np.argmax(d < 0)) + 1
        raise FormatError(f"the time column must increase: {float(t[i])!r} after {float(t[i - 1])!r}", path,
                          line=int(numbers[i]))
    keep = np.r_[d != 0, True] if t.size else np.zeros(0, dtype=bool)
    repeats = int(t.size - keep.sum())
    if repeats:
        i = int(np.argmax(~keep))
        warnings.warn(FormatWarning(f"{path}: {repeats} repeated time stamp{'s' if repeats > 1 else ''} (first: "
                                    f"t={float(t[i])!r} again on line {int(numbers[i + 1])}); keeping the last "
                                    f"row of each repeat, as OpenSim does"), stacklevel=3)
    return keep


def _cell_channel(data_type: str, values: np.ndarray, label: str, kw: dict) -> Channel:
    if data_type == "Quaternion":
        from mocapflow import quaternion as Q

        q = values.copy()
        good = np.isfinite(q).all(axis=1)
        norm = np.linalg.norm(q, axis=1)
        good &= norm > 0
        q[~good] = np.nan
        if good.any():
            q[good] = Q.make_continuous(q[good] / norm[good, None])
        return QuaternionChannel(q, name=label, **kw)
    if data_type == "UnitVec3":
        with np.errstate(invalid="ignore", divide="ignore"):
            values = values / np.linalg.norm(values, axis=1, keepdims=True)
        values[~np.isfinite(values).all(axis=1)] = np.nan
    if data_type in ("Vec3", "UnitVec3"):
        return VectorChannel(values, name=label, **kw)
    return Channel(values, name=label, **kw)


def read_mot(path, **opts) -> Recording:
    """Read a MOT/STO file: one channel per column in ``recording.channels``.

    ``double`` columns are :class:`ScalarChannel`\\ s (N,); OpenSense orientations
    (``DataType=Quaternion``) are unit, hemisphere-continuous
    :class:`QuaternionChannel`\\ s (N, 4), scalar first; ``Vec3`` columns are
    :class:`VectorChannel`\\ s (N, 3). Times in seconds. See the module docstring
    for the layouts and quirks handled.

    Parameters
    ----------
    path : str or os.PathLike
        A local MOT or STO file.

    Returns
    -------
    Recording

    Raises
    ------
    FormatError
        If it is not a readable MOT or STO file (the message says where).
    ParameterError
        If an option is given (none is taken).
    """
    if opts:
        raise ParameterError(f"read_mot takes no options; got {sorted(opts)}")
    path = str(path)
    lines, cut = read_text_lines(path)
    meta, k = _mot_header(lines, path)
    labels = meta["columns"]
    dtype = meta["data_type"]
    if dtype == "double":
        body = lines[k + 1:]
        if meta["layout"] == "storage":
            body = [_blank_fields_as_nan(line, 1 + len(labels)) for line in body]
        data, numbers = parse_numbered_rows(body, k + 2, 1 + len(labels), meta["delimiter"], path, pad=False,
                                            columns=["time"] + labels, cut=cut)
        t, values = data[:, 0], data[:, 1:]
    else:
        t, values, numbers = _packed_rows(lines[k + 1:], k + 2, labels, dtype, meta["delimiter"], path, cut)
    if t.size == 0:
        warnings.warn(FormatWarning(f"{path}: no data rows; the channels have no samples"), stacklevel=2)
    elif meta["declared_frames"] is not None and t.size != meta["declared_frames"]:
        warnings.warn(FormatWarning(f"{path}: nRows={meta['declared_frames']} but {t.size} data rows; "
                                    f"using the {t.size} rows present"), stacklevel=2)
    if meta["layout"] == "storage" and meta["declared_columns"] not in (None, 1 + len(labels)):
        warnings.warn(FormatWarning(f"{path}: nColumns={meta['declared_columns']} but the labels name "
                                    f"{1 + len(labels)} columns (time included); reading {1 + len(labels)}"),
                      stacklevel=2)
    keep = _unique_times(t, numbers, path)
    if not keep.all():
        t, values = t[keep], values[keep]
    kw = time_axis(t)
    names = unique(labels)
    if dtype == "double":
        chans = channels_from_columns(names, values, kw, _units(labels, meta["in_degrees"], meta["name"]))
    else:
        chans = {lab: _cell_channel(dtype, values[:, i], lab, kw) for i, lab in enumerate(names)}
    start = float(t[0]) if t.size else 0.0
    meta.update(n_frames=int(t.size), rate=kw.get("rate"), start=start,
                duration=float(t[-1] - t[0]) if t.size else 0.0, times=None if "rate" in kw else t)
    return Recording(channels=chans, metadata=meta)


# ------------------------------------------------------------------ MOT / STO writing
def _data_type(ch) -> str | None:
    if isinstance(ch, QuaternionChannel):
        return "Quaternion"
    if isinstance(ch, VectorChannel):
        return "Vec3"
    shape = ch.values.shape[1:]
    if shape == ():
        return "double"
    if shape == (2, 3):
        return "SpatialVec"
    if len(shape) == 1 and 2 <= shape[0] <= 12:
        return f"Vec{shape[0]}"
    return None


def _text(x: float) -> str:
    return "NaN" if np.isnan(x) else repr(float(x))


def write_mot(recording, path, in_degrees: bool | None = None, name: str | None = None) -> None:
    """Write ``recording.channels`` (all on one time axis) as a tab-delimited MOT/STO file, atomically.

    Parameters
    ----------
    recording : Recording or dict of str -> Channel
        Scalar channels, or channels of one multi-component kind (quaternion,
        vector, ...), which go to ``.sto`` as OpenSim's ``DataType`` tables.
    path : path-like
    in_degrees : bool, optional
        The ``inDegrees`` flag of a scalar table (default: the recording's
        ``metadata["in_degrees"]``, else no). Values are written as they are.
    name : str, optional
        The table's name on the first line (default: ``metadata["name"]`` or
        the file's stem).
    """
    chans = getattr(recording, "channels", None) or (recording if isinstance(recording, dict) else None)
    if not chans:
        raise ParameterError("write_mot needs a Recording with channels (or a dict of channels)")
    items = list(chans.items())
    times = items[0][1].times
    kinds = set()
    for lab, ch in items:
        if len(ch) != times.size or not np.allclose(ch.times, times, rtol=0, atol=1e-12):
            raise ParameterError(f"channel {lab!r} is not on the time axis of {items[0][0]!r}")
        kind = _data_type(ch)
        if kind is None:
            raise ParameterError(f"channel {lab!r} has samples of shape {ch.values.shape[1:]}; a MOT/STO cell "
                                 f"holds one of {', '.join(DATA_TYPES)}")
        kinds.add(kind)
        text = lab.split("#")[0]
        if not text.strip() or any(c in text for c in "\t\r\n"):
            raise ParameterError(f"channel label {lab!r} is empty or holds a tab or a line break")
    if len(kinds) > 1:
        raise ParameterError(f"an OpenSim table holds one DataType; these channels are {sorted(kinds)}: "
                             f"write each kind to its own file")
    kind = kinds.pop()
    if kind != "double" and Path(path).suffix.lower() == ".mot":
        raise ParameterError(f"OpenSim reads .mot files as tables of numbers; write {kind} channels to .sto")
    meta = getattr(recording, "metadata", {}) or {}
    if in_degrees is None:
        in_degrees = bool(meta.get("in_degrees", False))
    labels = [lab.split("#")[0] for lab, _ in items]
    out = []
    if kind == "double":
        values = np.column_stack([times] + [ch.values for _, ch in items])
        body = ["\t".join(_text(x) for x in row) for row in values]
        out.append(name or meta.get("name") or Path(path).stem)
        if np.isfinite(values).all() and not any(" " in lab for lab in labels):
            out += ["version=1", f"nRows={values.shape[0]}", f"nColumns={values.shape[1]}",
                    f"inDegrees={'yes' if in_degrees else 'no'}"]
        else:  # Storage's reader splits on spaces and cannot parse NaN; the adapter can
            out += [f"inDegrees={'yes' if in_degrees else 'no'}", "DataType=double", "version=3"]
    else:
        cells = [ch.values.reshape(len(ch), -1) for _, ch in items]
        body = [_text(t) + "".join("\t" + ",".join(_text(x) for x in c[i]) for c in cells)
                for i, t in enumerate(times)]
        rate = items[0][1].rate
        if rate is not None:
            out.append(f"DataRate={rate:.6f}")
        out += [f"DataType={kind}", "version=3"]
    out += ["endheader", "time\t" + "\t".join(labels)]
    with atomic_write(path, "w", newline="\n") as fh:
        fh.write("\n".join(out + body) + "\n")


def _formats():
    from mocapflow.io import Format

    return [Format("trc", (".trc",), read_trc, write_trc, read_trc_header, sniff_trc,
                   "OpenSim/Motion Analysis TRC marker trajectories"),
            Format("mot", (".mot", ".sto"), read_mot, write_mot, read_mot_header, sniff_mot,
                   "OpenSim MOT/STO table of coordinates, forces or orientations")]


def __getattr__(name):
    if name == "FORMATS":
        return _formats()
    raise AttributeError(name)

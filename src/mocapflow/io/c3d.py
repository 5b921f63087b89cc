"""C3D read and write through ezc3d.

Reading gives :class:`~mocapflow.data.Markers` (NaN where the residual word is
negative, and where a coordinate is the Cortex 9999999 missing value),
:class:`~mocapflow.data.Analogs` with ANALOG:OFFSET, SCALE and GEN_SCALE applied
(ezc3d applies them: ``(raw - OFFSET) * SCALE * GEN_SCALE``), and
:class:`~mocapflow.data.Events` from EVENT:TIMES, whose (minutes, seconds) pairs
are added (``60 * minutes + seconds``) (an EVENTS group instead of EVENT, as BKIN
writes it, is read with a :class:`FormatWarning`, as BTK reads it). A file whose
EVENT group holds no event gives the events of the header's event block (words
150-234: up to 18 times in seconds, 4-character labels, display flags, as BTK and
ezc3d read them; the flags in ``metadata["header_events"]``). Labels continue in
LABELS2, LABELS3...; prefixes such as ``Subject:`` are kept. Times: the first frame
of the file is at ``first_frame / rate`` seconds (``first_frame`` 0-based, from the
header), the time base of EVENT:TIMES and of the header's events, so events and
samples align.

Model outputs. Points listed in POINT:ANGLES, FORCES, MOMENTS, POWERS, SCALARS or
REACTIONS (the types of BTK, written by Vicon Nexus' Plug-in Gait), or in another
group POINT:TYPE_GROUPS declares, are not markers: each becomes a
:class:`~mocapflow.data.channel.VectorChannel` of ``recording.channels`` keyed by its
label, ``(N, 3)``, NaN where the residual is negative, in the unit of ANGLE_UNITS,
FORCE_UNITS... as stored (never converted), and ``metadata["model_outputs"]`` lists
them by kind (``{"angles": [...], "forces": [...]}``). The other points (labelled,
unlabelled ``*N``, model-built virtual points) are the markers, which
``metadata["markers"]`` and ``n_markers`` count; ``n_points`` counts all.

Up axis. POINT:Y_SCREEN (``"+Z"`` Vicon, ``"+Y"`` BTS, ``"-Z"`` some Qualisys files:
the axis counts, not its sign) gives ``metadata["up_axis"]`` with
``up_axis_source = "file"``, the raw values kept as ``y_screen`` and ``x_screen``. A
file that does not say (or whose Y_SCREEN names no axis, or the axis of X_SCREEN:
a :class:`FormatWarning`) has its axis detected from the markers
(:func:`~mocapflow.data.axes.detect_up_axis`, source ``"data"``); without markers to
detect from, ``"z"``, the C3D convention (source ``"convention"``). The markers
carry the same ``up_axis``. :func:`read_c3d_header` walks the parameter section in
Python (no ezc3d, no samples) for the up axis, the model outputs and the marker
count, and leaves the up axis out when the file does not name it.

Intel, DEC and SGI/MIPS files (integer or float) decode to identical values. Files
that ezc3d 1.7 refuses, misreads or hangs on but BTK/Mokka reads (SGI/MIPS, a header
announcing points that no POINT:USED describes, parameters that lay a data frame out
otherwise than the header, analog data without ANALOG:OFFSET/SCALE, and the other
quirks :mod:`mocapflow.io.c3d_transcode` lists) are read from a transcoded temporary
copy, as BTK reads them, with a :class:`FormatWarning` naming each repair; what no
repair fixes and would hang, crash or misalign ezc3d is a :class:`FormatError` at the
byte. Any error of ezc3d becomes a :class:`FormatError` naming the file. A file
that holds fewer frames than it declares (the header's count, else POINT:FRAMES;
cut short, or a header that lies) gives a :class:`FormatWarning` naming the file and
both counts, and the frames present. Scales that make every value 0, inf or NaN are
never applied silently: a POINT:SCALE of 0 or NaN gives way to the header's scale
and a header scale of 0 to POINT:SCALE (a warning each), and with neither the file
is a :class:`FormatError`; an ANALOG:GEN_SCALE of 0 or not finite leaves the analogs
out, and a channel whose ANALOG:SCALE is not finite reads NaN (a warning each).
Rotation data (the ROTATION group, an extension some exporters
write) is checked but not read, with a :class:`FormatWarning` when the file holds some.

Writing builds a new file through ezc3d (POINT, ANALOG and EVENT groups; missing
markers written as residual -1), atomically: the markers, then the model outputs
as points in their groups with their units and POINT:TYPE_GROUPS, and POINT:Y_SCREEN
and X_SCREEN from the up axis.
"""

from __future__ import annotations

import re
import struct
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import NamedTuple

import numpy as np

from mocapflow.atomic import atomic_path
from mocapflow.data.analogs import Analogs
from mocapflow.data.axes import detect_up_axis
from mocapflow.data.channel import VectorChannel
from mocapflow.data.events import Event, Events
from mocapflow.data.markers import Markers
from mocapflow.data.recording import Recording
from mocapflow.errors import FormatError, ParameterError
from mocapflow.io._common import FormatWarning
from mocapflow.io.c3d_transcode import btk_frame, ezc3d_frame, ezc3d_loops, transcoded

__all__ = ["read_c3d", "read_c3d_header", "write_c3d", "sniff_c3d", "FORMATS"]

_PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}


def sniff_c3d(head: bytes) -> bool:
    """C3D: byte 1 of the header is 0x50.

    Parameters
    ----------
    head : bytes
        The file's first bytes.

    Returns
    -------
    bool
    """
    return len(head) >= 2 and head[1] == 0x50


def _raw_header(path: str) -> dict:
    """Parse the 512-byte header and the processor byte, without ezc3d."""
    p = Path(path)
    try:
        size = p.stat().st_size
        with p.open("rb") as fh:
            head = fh.read(512)
            if len(head) < 512:
                raise FormatError(f"file too short for a C3D header ({len(head)} of 512 bytes)", path,
                                  offset=len(head))
            if head[1] != 0x50:
                raise FormatError(f"not a C3D file: byte 1 is 0x{head[1]:02x}, expected 0x50", path, offset=1)
            block = head[0]
            if block < 2:
                raise FormatError(f"parameter section pointer {block} (byte 0) must be at least 2", path, offset=0)
            pstart = (block - 1) * 512
            fh.seek(pstart)
            pblock = fh.read(4)
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", path) from None
    if len(pblock) < 4:
        raise FormatError(f"parameter section at byte {pstart} lies beyond the end of the file ({size} bytes)",
                          path, offset=pstart)
    proc = pblock[3]
    name = _PROCESSORS.get(proc)
    if name is None:
        raise FormatError(f"unknown processor type byte {proc} (expected 84 Intel, 85 DEC or 86 MIPS)",
                          path, offset=pstart + 3)
    endian = ">" if name == "MIPS" else "<"
    words = struct.unpack(endian + "256H", head)

    def real(b: bytes) -> float:
        return struct.unpack("<f", b[2:4] + b[0:2])[0] / 4.0 if name == "DEC" else struct.unpack(endian + "f", b)[0]

    return {"processor": name, "parameter_offset": pstart, "points": words[1],
            "analog_per_frame": words[2], "analog_subframes": words[9], "first_frame": words[3], "last_frame": words[4],
            "data_start": words[8], "rate": float(real(head[20:24])), "scale": float(real(head[12:16])), "size": size,
            "events": _header_events(head, words, real), "event_count": words[150]}


_HEADER_EVENTS = 18  # the header's event block: words 153-188 times, bytes 376-393 display flags, 396-467 labels


def _header_events(head: bytes, words: tuple, real) -> list[tuple[float, str, bool]]:
    """The header's events (the first word 151 of the 18 slots) as ``(time s, label, displayed)``.

    Labels are 4 characters when word 150 is 12345, else 2 (as BTK reads them).
    """
    width = 4 if words[149] == 12345 else 2
    return [(float(real(head[304 + 4 * i:308 + 4 * i])),
             head[396 + width * i:396 + width * (i + 1)].decode("latin-1").replace("\x00", "").strip(),
             head[376 + i] != 0) for i in range(min(words[150], _HEADER_EVENTS))]


def _value(params, group: str, name: str, default=None):
    try:
        return params[group][name]["value"]
    except (KeyError, TypeError):
        return default


def _continued(params, group: str, name: str) -> list:
    """The values of ``group:name`` followed by those of ``name2``, ``name3``... (how C3D continues
    a list past 255 entries, as in POINT:LABELS2)."""
    out = _list(_value(params, group, name))
    k = 2
    while _value(params, group, f"{name}{k}") is not None:
        out.extend(_list(_value(params, group, f"{name}{k}")))
        k += 1
    return out


def _labels(params, group: str, n: int) -> list[str]:
    out = [str(x).strip() for x in _continued(params, group, "LABELS")[:n]]
    while len(out) < n:
        out.append(f"{group.lower()}{len(out) + 1}")
    return out


def _text(v) -> str:
    """A text value as a clean string (NUL padding and surrounding blanks removed)."""
    return str(v).replace("\x00", "").strip()


def _list(v) -> list:
    if v is None:
        return []
    return list(np.asarray(v).reshape(-1)) if isinstance(v, np.ndarray) else list(v)


def _scalar(v, default):
    if v is None:
        return default
    arr = np.asarray(v).reshape(-1)
    return arr[0].item() if arr.size else default


# The groups of POINT that type points as model outputs (BTK's Angle, Force, Moment, Power, Scalar,
# Reaction): the group parameter listing the labels, and the stem of its unit parameter.
_OUTPUT_GROUPS = (("ANGLES", "ANGLE"), ("FORCES", "FORCE"), ("MOMENTS", "MOMENT"), ("POWERS", "POWER"),
                  ("SCALARS", "SCALAR"), ("REACTIONS", "REACTION"))
_NOT_OUTPUT_GROUPS = ("LABELS", "DESCRIPTIONS", "UNITS")  # never a list of model outputs
_POINT_STANDARD = {"USED", "SCALE", "RATE", "DATA_START", "FRAMES", "LONG_FRAMES", "X_SCREEN", "Y_SCREEN",
                   "TYPE_GROUPS", "MOVIE_DELAY", "MOVIE_ID"}


def _output_groups(params) -> list[tuple[str, str]]:
    """(group parameter, unit stem) pairs: :data:`_OUTPUT_GROUPS`, then the other pairs that
    POINT:TYPE_GROUPS (Vicon: ``ANGLES, ANGLE, POWERS, POWER, ...``) declares."""
    pairs = list(_OUTPUT_GROUPS)
    declared = [_text(x).upper() for x in _list(_value(params, "POINT", "TYPE_GROUPS"))]
    for group, stem in zip(declared[0::2], declared[1::2]):
        if (group and stem and group not in dict(pairs) and not group.startswith(_NOT_OUTPUT_GROUPS)
                and _value(params, "POINT", group) is not None):
            pairs.append((group, stem))
    return pairs


def _model_outputs(params, labels: list[str]) -> tuple[dict, dict, dict]:
    """Which points are model outputs: ``({kind: [labels]}, {kind: unit}, {point index: kind})``.

    ``kind`` is the group parameter in lower case (``"angles"``, ``"forces"``...), in the
    order of :func:`_output_groups`, with the labels in the group's order; the unit is the
    first value of ``<STEM>_UNITS`` (``""`` when absent). A listed label that is no point
    is ignored; of duplicate point labels the first is the output (as BTK's ``FindPoint``);
    a label listed in two groups belongs to the first.
    """
    first: dict[str, int] = {}
    for i, label in enumerate(labels):
        first.setdefault(label, i)
    groups: dict[str, list[str]] = {}
    units: dict[str, str] = {}
    kind_of: dict[int, str] = {}
    for group, stem in _output_groups(params):
        kind = group.lower()
        for label in (_text(x) for x in _continued(params, "POINT", group)):
            i = first.get(label)
            if i is None or i in kind_of:
                continue
            kind_of[i] = kind
            groups.setdefault(kind, []).append(label)
        if kind in groups:
            unit = _list(_value(params, "POINT", f"{stem}_UNITS"))
            units[kind] = _text(unit[0]) if unit else ""
    return groups, units, kind_of


def _screen_axis(value) -> str | None:
    """The axis a POINT:X_SCREEN / Y_SCREEN value names (``"+Z"``, ``"-Y"``... -> ``"z"``, ``"y"``),
    or None when it names none."""
    v = _list(value)
    name = _text(v[0]).upper() if len(v) else ""
    if len(name) == 2 and name[0] in "+-":
        name = name[1]
    return name.lower() if name in ("X", "Y", "Z") else None


def _file_up_axis(params) -> dict:
    """Metadata from POINT:Y_SCREEN and X_SCREEN: their raw values (``y_screen``, ``x_screen``)
    when present, and ``up_axis`` with ``up_axis_source = "file"`` when Y_SCREEN names an axis
    that X_SCREEN does not also name."""
    meta = {}
    for name in ("Y_SCREEN", "X_SCREEN"):
        v = _list(_value(params, "POINT", name))
        if v:
            meta[name.lower()] = _text(v[0])
    up = _screen_axis(_value(params, "POINT", "Y_SCREEN"))
    if up is not None and up != _screen_axis(_value(params, "POINT", "X_SCREEN")):
        meta.update(up_axis=up, up_axis_source="file")
    return meta


def _events(params, path: str = "") -> Events:
    """The events of the EVENT group (of EVENTS when there is no EVENT group, as BTK reads BKIN files)."""
    group = "EVENT"
    if _value(params, "EVENT", "USED") is None and _value(params, "EVENTS", "USED") is not None:
        group = "EVENTS"
        warnings.warn(FormatWarning(f"{path}: the events are in an EVENTS group, not EVENT; read from it, as BTK "
                                    "reads them"), stacklevel=3)
    times = _value(params, group, "TIMES")
    used = int(_scalar(_value(params, group, "USED"), 0) or 0)
    if times is None or used == 0:
        return Events()
    t = np.asarray(times, dtype=np.float64)
    if t.ndim == 2 and t.shape[0] == 2:
        secs = 60.0 * t[0] + t[1]
    else:
        t = t.reshape(-1, 2)
        secs = 60.0 * t[:, 0] + t[:, 1]
    labels = _list(_value(params, group, "LABELS"))
    contexts = _list(_value(params, group, "CONTEXTS"))
    icons = np.asarray(_list(_value(params, group, "ICON_IDS")), dtype=float).reshape(-1)
    out = []
    for i in range(min(used, secs.size)):
        if not np.isfinite(secs[i]):  # a damaged time: the event is dropped
            warnings.warn(FormatWarning(f"{path}: event {i + 1} has no finite time; dropped"), stacklevel=3)
            continue
        out.append(Event(float(secs[i]), str(labels[i]).strip() if i < len(labels) else "",
                         str(contexts[i]).strip() if i < len(contexts) else "",
                         int(icons[i]) if i < icons.size and np.isfinite(icons[i]) else 0))
    return Events(out)


def _header_event_list(raw: dict, path: str) -> tuple[Events, list[dict]]:
    """The events of the header's event block (:func:`_header_events`), for a file whose EVENT group has none.

    Returns the :class:`Events` (label, time; no context) and, in the header's order,
    ``{"time", "label", "displayed"}`` for ``metadata["header_events"]``. An event
    without a finite time is dropped, and a count above 18 (the block's slots) read
    as 18, each with a :class:`FormatWarning`.
    """
    if raw["event_count"] > _HEADER_EVENTS:
        warnings.warn(FormatWarning(f"{path}: the header counts {raw['event_count']} events (word 151) but holds "
                                    f"at most {_HEADER_EVENTS}; the {_HEADER_EVENTS} read"), stacklevel=3)
    kept, listed = [], []
    for i, (time, label, displayed) in enumerate(raw["events"]):
        if not np.isfinite(time):
            warnings.warn(FormatWarning(f"{path}: header event {i + 1} ({label!r}) has no finite time; dropped"),
                          stacklevel=3)
            continue
        kept.append(Event(time, label))
        listed.append({"time": time, "label": label, "displayed": displayed})
    return Events(kept), listed


_SCALARS = [("POINT", "USED"), ("POINT", "SCALE"), ("POINT", "RATE"), ("POINT", "FRAMES"), ("POINT", "DATA_START"),
            ("ANALOG", "USED"), ("ANALOG", "GEN_SCALE"), ("ANALOG", "RATE"), ("FORCE_PLATFORM", "USED"),
            ("ROTATION", "USED"), ("ROTATION", "DATA_START"), ("ROTATION", "RATIO"), ("ROTATION", "RATE")]


class _Entry(NamedTuple):
    """One parameter as :func:`_walk_parameters` finds it."""

    type: int  # -1 text, 1 byte, 2 int16, 4 float
    count: int  # values (the product of the dimensions; 1 for a scalar)
    at: int  # position of the first value in the section
    dims: tuple  # the dimensions as stored (for text: characters, then strings)


def _walk_parameters(path: str, raw: dict, stop_at_data: bool = False) -> tuple[dict, bytes]:
    """Walk the parameter section without ezc3d: ``({(group, name): _Entry}, section bytes)``.

    Refuses, as a :class:`FormatError` at the byte, a section whose structure is broken: a
    next-entry offset that points backwards (c3d.org sample18: ~20 s in ezc3d), names
    that are not ASCII, unknown value types, a section cut by the end of the file,
    negative description lengths, character parameters without dimensions, values
    that overrun the next entry. Reads at most 255 blocks and 64 KiB past them. With
    ``stop_at_data`` (for the header alone; ezc3d would follow it) the section ends at
    an entry pointing into the data section, as BTK reads it (c3d.org sample02's SGI files).
    """
    endian = ">" if raw["processor"] == "MIPS" else "<"
    base = raw["parameter_offset"]
    with open(path, "rb") as fh:
        fh.seek(base)
        sec = fh.read(512 * 255 + 65536)
    at_eof = len(sec) < 512 * 255 + 65536

    def truncated(at: int) -> FormatError:  # ezc3d reads on past the end and allocates what it finds: GBs
        return FormatError("the file ends inside the parameter section (truncated file?)", path, offset=base + at)

    groups: dict[int, str] = {}
    params: dict[tuple[int, str], int] = {}
    pos = 4
    for _ in range(100000):
        if pos + 2 > len(sec):
            if at_eof:
                raise truncated(pos)
            break
        nchar = struct.unpack("b", sec[pos:pos + 1])[0]
        gid = struct.unpack("b", sec[pos + 1:pos + 2])[0]
        if nchar == 0 or gid == 0:
            break
        name_b = sec[pos + 2:pos + 2 + abs(nchar)]
        off_pos = pos + 2 + abs(nchar)
        if off_pos + 2 > len(sec):
            raise FormatError("parameter section ends inside an entry", path, offset=base + pos)
        try:
            name = name_b.decode("ascii")
        except UnicodeDecodeError:
            raise FormatError(f"parameter name {name_b!r} is not ASCII (corrupt parameter section)", path,
                              offset=base + pos + 2) from None
        if not name.strip() or any(ord(ch) < 32 for ch in name):
            raise FormatError(f"parameter name {name_b!r} is not printable (corrupt parameter section)",
                              path, offset=base + pos + 2)
        off = struct.unpack(endian + "h", sec[off_pos:off_pos + 2])[0]
        if gid < 0:
            groups[-gid] = name  # exact case: ezc3d looks names up case-sensitively
            if off_pos + 3 > len(sec) and at_eof:
                raise truncated(off_pos)
            if off_pos + 3 <= len(sec) and struct.unpack("b", sec[off_pos + 2:off_pos + 3])[0] < 0:
                raise FormatError(f"corrupt parameter section: group {name!r} has a negative description "
                                  f"length", path, offset=base + off_pos + 2)
        else:
            if off_pos + 4 > len(sec):
                if at_eof:
                    raise truncated(off_pos)
                break
            ptype = struct.unpack("b", sec[off_pos + 2:off_pos + 3])[0]
            if ptype not in (-1, 1, 2, 4):
                raise FormatError(f"parameter {name!r} has unknown type {ptype}", path, offset=base + off_pos + 2)
            ndim = sec[off_pos + 3]
            if ndim > 7:
                raise FormatError(f"parameter {name!r} has {ndim} dimensions (at most 7)", path,
                                  offset=base + off_pos + 3)
            if ptype == -1 and ndim == 0:  # ezc3d 1.7 reads dims[0] of a character parameter: segfault
                raise FormatError(f"corrupt parameter section: character parameter {name!r} has no dimensions",
                                  path, offset=base + off_pos + 3)
            dims = list(sec[off_pos + 4:off_pos + 4 + ndim])
            count = int(np.prod(dims)) if ndim else 1
            size = abs(ptype) * count
            content_end = off_pos + 4 + ndim + size + 1
            if off > 0 and content_end > off_pos + off:
                raise FormatError(f"parameter {name!r} ({'x'.join(map(str, dims)) or 'scalar'} of {abs(ptype)}-byte "
                                  f"values) overruns the next entry", path, offset=base + off_pos + 3)
            if content_end > len(sec) and at_eof:
                raise truncated(off_pos)
            if content_end <= len(sec) and struct.unpack("b", sec[content_end - 1:content_end])[0] < 0:
                raise FormatError(f"corrupt parameter section: parameter {name!r} has a negative description "
                                  f"length", path, offset=base + content_end - 1)
            params[(gid, name)] = _Entry(ptype, count, off_pos + 4 + ndim, tuple(dims))
        if off == 0:
            break
        if off < 0:
            raise FormatError(f"corrupt parameter section: entry {name_b!r} points backwards "
                              f"(next-offset {off})", path, offset=base + off_pos)
        if stop_at_data and raw["data_start"] >= 1 and base + off_pos + off >= (raw["data_start"] - 1) * 512:
            break
        pos = off_pos + off
    return {(groups.get(g, f"#{g}"), n): t for (g, n), t in params.items()}, sec


def _scan_parameters(path: str, raw: dict) -> dict:
    """:func:`_walk_parameters`, then refuse what else sends ezc3d into a crash, a hang, gigabytes or a misreading.

    That is: parameters without values over whose dimensions ezc3d loops more than
    65535 times (:func:`~mocapflow.io.c3d_transcode.ezc3d_loops`: a hang), text or empty
    values of the parameters ezc3d reads as a number, parameters that lay out a data
    frame otherwise than the header (:func:`~mocapflow.io.c3d_transcode.ezc3d_frame`
    against :func:`~mocapflow.io.c3d_transcode.btk_frame`: ezc3d would read every frame
    shifted), more data declared than the file holds, a ROTATION group ezc3d would
    misread (:func:`_check_rotation_group`), and analog data without ANALOG:SCALE/OFFSET
    or with fewer of their values (continued in SCALE2, OFFSET2...) than ANALOG:USED
    channels (ezc3d 1.7 segfaults on those). The transcoder repairs the parameters that
    hang ezc3d, the frame layouts and the missing analog values in its copies (and
    leaves the ROTATION group out), as BTK reads them: a file that reaches these checks
    with one of those is a file it could not repair. A POINT:SCALE of 0 or not a number
    (every marker 0 or NaN; the transcoder takes the header's when it has one) is
    refused too. Returns ``({(group, name): _Entry}, frames)``, ``frames`` the count
    ezc3d reads the file for (POINT:FRAMES, else the header's).
    """
    endian = ">" if raw["processor"] == "MIPS" else "<"
    base = raw["parameter_offset"]
    found, sec = _walk_parameters(path, raw)
    for (group, name), e in found.items():
        loops = ezc3d_loops(e.dims)
        if e.count == 0 and loops > 65535:
            raise FormatError(f"parameter {group}:{name} has no values but dimensions {'x'.join(map(str, e.dims))}, "
                              f"over which ezc3d 1.7 loops {loops} times", path, offset=base + e.at - len(e.dims))
    for key in _SCALARS:  # ezc3d 1.7 reads the first value of these without a check: segfault when empty
        if key in found and (found[key][0] == -1 or found[key][1] == 0):
            raise FormatError(f"parameter {key[0]}:{key[1]} is {'text' if found[key][0] == -1 else 'empty'}, "
                              f"expected a number", path, offset=base)

    def stored(key, signed=False):
        """The first value of a numeric parameter as stored, NaN and inf included (integers unsigned, as
        C3D counts are, unless ``signed``); None when the parameter is absent, text or empty."""
        if key not in found:
            return None
        ptype, count, at, _ = found[key]
        if ptype == -1 or count == 0 or at + ptype > len(sec):
            return None
        b = sec[at:at + ptype]
        if ptype == 4 and raw["processor"] == "DEC":
            return struct.unpack("<f", b[2:4] + b[0:2])[0] / 4.0
        return struct.unpack(endian + {1: "bB", 2: "hH", 4: "ff"}[ptype][0 if signed else 1], b)[0]

    def first(key, default=0, signed=False):
        """:func:`stored`, or ``default`` when that is None, NaN or infinite."""
        v = stored(key, signed)
        return v if v is not None and np.isfinite(v) else default

    point_scale = stored(("POINT", "SCALE"))
    if point_scale is not None and not (np.isfinite(point_scale) and point_scale != 0) and \
            (raw["points"] or first(("POINT", "USED"))):
        raise FormatError(f"POINT:SCALE is {point_scale:g} (every marker would read "
                          f"{'0' if point_scale == 0 else 'NaN'}) and the header's scale ({raw['scale']:g}) gives "
                          "none to use instead", path, offset=base + found[("POINT", "SCALE")].at)
    if point_scale is None and not (np.isfinite(raw["scale"]) and raw["scale"] != 0) and raw["points"]:
        raise FormatError(f"the header's point scale is {raw['scale']:g} and there is no POINT:SCALE to use instead",
                          path, offset=12)
    if np.isfinite(raw["scale"]) and raw["scale"] != 0:  # (BTK refuses a scale of 0)
        want = btk_frame(raw["points"], raw["analog_per_frame"], raw["analog_subframes"], raw["scale"])
        have = ezc3d_frame(stored(("POINT", "USED"), True), stored(("POINT", "RATE")), stored(("POINT", "SCALE")),
                           stored(("ANALOG", "USED"), True), stored(("ANALOG", "RATE")), raw["rate"],
                           raw["analog_subframes"])
        if not have.agrees(want):
            at = 2 if have.points != want.points else 12 if have.floats != want.floats else 4
            raise FormatError(f"the header lays out each frame as {want.describe()} but the parameters as "
                              f"{have.describe()} (ezc3d would read every frame shifted), and no repair applies",
                              path, offset=at)
    # ezc3d takes the counts from POINT:USED, POINT:FRAMES and ANALOG:USED, not from the header, except
    # that a POINT:FRAMES of 0 (or none) means the header's last - first + 1, counted 0-based and unsigned
    points = int(first(("POINT", "USED"), raw["points"]))
    first0, last0 = max(raw["first_frame"] - 1, 0), max(raw["last_frame"] - 1, 0)
    frames = int(first(("POINT", "FRAMES"), 0)) or last0 - first0 + 1
    if frames < 0:  # ezc3d 1.7 would allocate for 2^64 - |frames| frames
        raise FormatError(f"the header's last frame {raw['last_frame']} precedes its first frame "
                          f"{raw['first_frame']} and POINT:FRAMES, absent or 0, gives no count", path, offset=6)
    analog_used = first(("ANALOG", "USED"))
    point_rate, analog_rate = first(("POINT", "RATE"), raw["rate"]), first(("ANALOG", "RATE"))
    per_frame = (analog_rate / point_rate * analog_used if point_rate > 0 and analog_rate > 0
                 else raw["analog_per_frame"])  # analog samples a frame, as ezc3d counts them
    # ezc3d also builds an analog subframe object for each of header word 10's subframes, channels or not
    per_frame = max(per_frame, raw["analog_subframes"])
    samples = frames * (points + per_frame)
    declared = int(2 * frames * (4 * points + per_frame))  # bytes, at 2 bytes a value at least
    if raw["data_start"] < 1 and samples > 0:  # ezc3d reads from the header's block, not POINT:DATA_START
        # (block 0 is before the file: zeros, or frames without end when the header's last frame is 65535)
        raise FormatError("the header's data start block (word 9) is 0", path, offset=16)
    held = max(raw["size"] - (raw["data_start"] - 1) * 512, 0)
    if samples > 2_000_000 and declared > 2 * held:  # ezc3d builds ~260 bytes a point sample
        raise FormatError(f"the header and parameters declare {frames} frames of {points} points and {per_frame:g} "
                          f"analog samples a frame ({declared} bytes of data at least) but the file holds {held} "
                          f"bytes after the data start", path, offset=base)
    _check_rotation_group(path, raw, found, stored, frames, base)
    if (raw["analog_per_frame"] > 0 or analog_used != 0) and any(k[0] == "ANALOG" for k in found):
        for need in ("SCALE", "OFFSET"):
            if ("ANALOG", need) not in found:
                raise FormatError(f"analog data without ANALOG:{need} (required by the C3D standard)", path,
                                  offset=base)
            held, k = found[("ANALOG", need)][1], 2
            while ("ANALOG", f"{need}{k}") in found:  # SCALE2, SCALE3...: ezc3d reads on in them
                held, k = held + found[("ANALOG", f"{need}{k}")][1], k + 1
            if held < analog_used:  # ezc3d 1.7 reads one value per channel without a check: segfault
                raise FormatError(f"ANALOG:{need} holds {held} values for {analog_used:g} analog channels "
                                  "(ANALOG:USED)", path, offset=base + found[("ANALOG", need)][2])
    return found, frames


def _check_rotation_group(path: str, raw: dict, found: dict, stored, frames: int, base: int) -> None:
    """Refuse a ROTATION group from which ezc3d 1.7 would read out of bounds or allocate without end.

    ezc3d reads ``USED`` rotations of 17 floats in ``frames * ratio`` subframes, with
    ``ratio = RATIO`` or, without RATIO, ``size_t(RATE / header frame rate)``, and casts
    USED and that ratio to unsigned sizes unchecked: a negative, NaN or infinite value
    there becomes a huge count (a segfault or gigabytes). Each must be finite and
    non-negative, the header rate positive when it divides RATE, and the rotations they
    declare must lie within the file (ezc3d segfaults on the subframes it did not read).
    """
    if not any(group == "ROTATION" for group, _ in found):
        return

    def refuse(key, why):
        raise FormatError(f"ROTATION:{key} {why}", path, offset=base + found[("ROTATION", key)][2])

    for key in ("USED", "RATIO", "RATE"):
        v = stored(("ROTATION", key), signed=True)
        if v is not None and not (np.isfinite(v) and v >= 0):
            refuse(key, f"is {v:g}, expected a finite number >= 0")
    start = stored(("ROTATION", "DATA_START"), signed=True)
    if start is not None and start < 1:  # ezc3d 1.7 seeks before the file: segfault
        refuse("DATA_START", f"is {start}, expected a block number of at least 1")
    ratio = stored(("ROTATION", "RATIO"), signed=True)
    if ratio is None:
        rate = stored(("ROTATION", "RATE")) or 0.0
        if rate > 0 and not (np.isfinite(raw["rate"]) and raw["rate"] > 0):
            refuse("RATE", f"({rate:g} Hz) needs a positive frame rate in the header, which gives {raw['rate']:g}")
        ratio = rate / raw["rate"] if rate > 0 else 0.0
    used, subframes = stored(("ROTATION", "USED")) or 0, max(frames, 0) * int(ratio)
    if start is not None and used * subframes > 0:  # (without DATA_START ezc3d raises an error of its own)
        end = (start - 1) * 512 + 68 * used * subframes  # 17 floats a rotation
        if end > raw["size"]:  # ezc3d stops at the end of the file, then indexes the subframes it skipped
            raise FormatError(f"the ROTATION group declares {used} rotations in {subframes} subframes from block "
                              f"{start}, up to byte {end}, but the file ends at byte {raw['size']} "
                              "(truncated file?)", path, offset=base + found[("ROTATION", "USED")][2])


class _Ezc3dRead(NamedTuple):
    """What the reader takes from ezc3d."""

    parameters: Mapping  # ezc3d's {group: {name: {"value": ...}}}
    points: np.ndarray  # (4, M, N): x, y, z, 1
    residuals: np.ndarray  # (1, M, N)
    analogs: np.ndarray  # (1, C, S), offsets and scales applied
    first_frame: int  # 0-based, from the header
    frames_declared: int  # the header's count (words 4-5), else POINT:FRAMES (when the header's first frame is 0)


def _open_ezc3d(path: str, raw: dict) -> _Ezc3dRead:
    """Read the file with ezc3d's core (``ezc3d.ezc3d.c3d``) after the pre-checks of the parameters.

    Not through ``ezc3d.c3d``: that wrapper also copies out rotations and camera masks,
    which mocapflow does not use, and its rotation copy indexes subframes unchecked
    (the fuzzers found three segfaults there). A file ezc3d 1.7 refuses or misreads but
    BTK reads (SGI/MIPS, parameter quirks, frames the parameters lay out otherwise than
    the header) is read from the copy :func:`~mocapflow.io.c3d_transcode.transcoded`
    makes; errors name ``path``.
    """
    import ezc3d

    with transcoded(path) as readable:  # what ezc3d refuses or misreads and BTK reads: an Intel/DEC copy
        if readable != path:
            raw = _raw_header(readable)
        _, frames = _scan_parameters(readable, raw)
        if raw["last_frame"] >= raw["first_frame"] >= 1:  # (BTK's count; PhoeniX's POINT:FRAMES is one too many)
            frames = raw["last_frame"] - raw["first_frame"] + 1
        try:
            core = ezc3d.ezc3d.c3d(readable)
            return _Ezc3dRead(ezc3d.c3d.Parameters(core.parameters()), core.get_points(),
                              core.get_point_residuals(), core.get_analogs(), int(core.header().firstFrame()),
                              frames)
        except (RuntimeError, OSError, ValueError, IndexError, TypeError, MemoryError) as exc:
            msg = str(exc).split(": iostream error")[0].split(". If you want")[0]
            raise FormatError(f"ezc3d cannot read the file: {msg}", readable,
                              offset=raw["parameter_offset"]) from None


def _long_frame_count(params) -> int | None:
    """The true frame count of a file longer than 65535 frames (the header saturates):
    POINT:LONG_FRAMES, or TRIAL:ACTUAL_END_FIELD - ACTUAL_START_FIELD + 1 (two uint16 words each)."""
    lf = _value(params, "POINT", "LONG_FRAMES")
    if lf is not None and np.asarray(lf).size:
        return int(round(float(np.asarray(lf).reshape(-1)[0])))
    end = _value(params, "TRIAL", "ACTUAL_END_FIELD")
    start = _value(params, "TRIAL", "ACTUAL_START_FIELD")
    if end is not None and np.asarray(end).size >= 2:
        e = np.asarray(end).reshape(-1).astype(np.int64) & 0xFFFF
        st = np.asarray(start).reshape(-1).astype(np.int64) & 0xFFFF if start is not None else np.array([1, 0])
        if st.size < 2:  # (a damaged ACTUAL_START_FIELD: from frame 1)
            st = np.array([1, 0])
        return int(e[0] + 65536 * e[1] - (st[0] + 65536 * st[1]) + 1)
    return None


def _decode_long_float(path: str, params, n_pts: int, n_frames: int, raw: dict):
    """Points, residuals and raw analogs of an Intel float file, read with numpy past frame 65535 (the whole
    frames present of the ``n_frames`` declared, with a :class:`FormatWarning` when they are fewer)."""
    start_block = int(_scalar(_value(params, "POINT", "DATA_START"), 0))
    scale = abs(float(_scalar(_value(params, "POINT", "SCALE"), -1.0)))
    n_an = raw["analog_per_frame"]
    per = 4 * n_pts + n_an
    offset = (start_block - 1) * 512
    data = np.fromfile(path, dtype="<f4", count=per * n_frames, offset=offset)
    if data.size < per * n_frames:
        warnings.warn(FormatWarning(f"{path}: the file declares {n_frames} frames (POINT:LONG_FRAMES or "
                                    f"TRIAL:ACTUAL_END_FIELD) but holds {data.size // per}; cut short? Using the "
                                    "frames present"), stacklevel=3)
        n_frames = data.size // per
        data = data[:n_frames * per]
    data = data.reshape(n_frames, per).astype(np.float64)
    pts = data[:, :4 * n_pts].reshape(n_frames, n_pts, 4)
    word = pts[..., 3]
    res = np.where(word < 0, -1.0, (word.astype(np.int64) & 0xFF) * scale)
    xyz = pts[..., :3].copy()
    return xyz, res, data[:, 4 * n_pts:]


def _point_parameters(path: str, raw: dict) -> dict | None:
    """The POINT group read without ezc3d, as ``{"POINT": {name: {"value": [...]}}}`` (text as
    strings, numbers as they are stored), or None when the parameter section is broken."""
    try:
        found, sec = _walk_parameters(path, raw, stop_at_data=True)
    except FormatError:
        return None
    endian = ">" if raw["processor"] == "MIPS" else "<"
    point = {}
    for (group, name), e in found.items():
        size = abs(e.type) * e.count
        b = sec[e.at:e.at + size]
        if group != "POINT" or len(b) < size:
            continue
        if e.type == -1:
            width = e.dims[0] if e.dims else 0
            value = [_text(b[i:i + width].decode("latin-1")) for i in range(0, size, width)] if width else []
        elif e.type == 4 and raw["processor"] == "DEC":
            value = [struct.unpack("<f", b[i + 2:i + 4] + b[i:i + 2])[0] / 4.0 for i in range(0, size, 4)]
        else:
            code = {1: "b", 2: "h", 4: "f"}[e.type]
            value = list(struct.unpack(f"{endian}{e.count}{code}", b))
        point[name] = {"value": value}
    return {"POINT": point}


def read_c3d_header(path) -> dict:
    """Metadata from the C3D header block and the POINT parameters, without samples or ezc3d.

    Gives ``n_points`` (header word 2), ``n_markers`` and ``model_outputs`` (the points
    the POINT groups type as model outputs do not count as markers) and, when
    POINT:Y_SCREEN names the vertical axis, ``up_axis`` with ``up_axis_source = "file"``
    (a file without points: ``"z"``, the C3D convention). When the parameter section is
    broken (the full read will say how) or the file does not name its up axis, those keys
    are left out and ``n_markers`` counts every point.

    Parameters
    ----------
    path : str or os.PathLike
        A local C3D file.

    Returns
    -------
    dict
    """
    path = str(path)
    raw = _raw_header(path)
    frames = max(raw["last_frame"] - raw["first_frame"] + 1, 0) if raw["last_frame"] else 0
    meta = {"format": "c3d", "path": path, "rate": raw["rate"], "n_frames": frames,
            "n_points": raw["points"], "n_markers": raw["points"], "first_frame": max(raw["first_frame"] - 1, 0),
            "processor": raw["processor"],
            "duration": (frames - 1) / raw["rate"] if frames and raw["rate"] > 0 else 0.0}
    params = _point_parameters(path, raw)
    if params is None:
        return meta
    groups, _, kind_of = _model_outputs(params, _labels(params, "POINT", raw["points"]))
    meta["n_markers"] = raw["points"] - len(kind_of)
    if groups:
        meta["model_outputs"] = groups
    meta.update(_file_up_axis(params))
    used = _list(_value(params, "POINT", "USED"))
    if "up_axis" not in meta and raw["points"] == 0 and (not used or used[0] == 0):
        meta.update(up_axis="z", up_axis_source="convention")
    return meta


def _detected_up_axis(positions: np.ndarray, labels: list[str]) -> dict:
    """``up_axis`` and ``up_axis_source`` for markers ``(N, M, 3)`` whose file does not name the
    vertical: :func:`~mocapflow.data.axes.detect_up_axis` (``"data"``), or ``"z"`` by the
    C3D convention when no frame has two markers (``"convention"``)."""
    try:
        return {"up_axis": detect_up_axis(positions, labels), "up_axis_source": "data"}
    except ParameterError:
        return {"up_axis": "z", "up_axis_source": "convention"}


def _scaled_analogs(an: np.ndarray, params, path: str) -> np.ndarray | None:
    """``an`` (ezc3d's ``(1, C, S)``, scaled by ANALOG:GEN_SCALE and SCALE), or None when ANALOG:GEN_SCALE is 0 or
    not finite (every sample 0, inf or NaN), and with NaN for the channels whose ANALOG:SCALE is not finite; each
    with a :class:`FormatWarning` naming the parameter."""
    gen = float(_scalar(_value(params, "ANALOG", "GEN_SCALE"), 1.0))
    if not (np.isfinite(gen) and gen != 0):
        warnings.warn(FormatWarning(f"{path}: ANALOG:GEN_SCALE is {gen:g}, so every analog sample would be "
                                    f"{'0' if gen == 0 else 'inf or NaN'}; the analogs are left out"), stacklevel=3)
        return None
    try:
        scales = np.asarray(_continued(params, "ANALOG", "SCALE")[:an.shape[1]], dtype=np.float64)
    except (TypeError, ValueError):  # (text: ezc3d read none of it)
        scales = np.ones(0)
    bad = np.flatnonzero(~np.isfinite(scales))
    if bad.size:
        warnings.warn(FormatWarning(f"{path}: ANALOG:SCALE is not finite for analog channel(s) "
                                    f"{', '.join(str(i + 1) for i in bad)}; their samples are NaN"), stacklevel=3)
        an = an.copy()
        an[:, bad] = np.nan
    return an


def read_c3d(path, **opts) -> Recording:
    """Read a C3D file: markers, analogs, events and metadata.

    Parameters
    ----------
    path : str or os.PathLike
        A local C3D file.

    Returns
    -------
    Recording

    Raises
    ------
    FormatError
        If it is not a readable C3D file (the message says where).
    ParameterError
        If an option is given (none is taken).
    """
    if opts:
        raise ParameterError(f"read_c3d takes no options; got {sorted(opts)}")
    path = str(path)
    raw = _raw_header(path)
    c = _open_ezc3d(path, raw)
    params = c.parameters
    pts = np.asarray(c.points, dtype=np.float64)
    n_pts, n_frames = pts.shape[1], pts.shape[2]
    if n_pts == 0 and raw["points"] > 0:
        raise FormatError(f"the header announces {raw['points']} points but no POINT parameters describe "
                          f"them (no POINT:USED/LABELS)", path, offset=raw["parameter_offset"])
    if c.frames_declared > n_frames:
        warnings.warn(FormatWarning(f"{path}: the file declares {c.frames_declared} frames (header frames "
                                    f"{raw['first_frame']}-{raw['last_frame']}) but holds {n_frames}; cut short? "
                                    "Using the frames present"), stacklevel=2)
    long_frames = _long_frame_count(params)
    long_data = None
    if n_pts and long_frames is not None and long_frames > n_frames >= 65535:
        scale = float(_scalar(_value(params, "POINT", "SCALE"), 1.0))
        if raw["processor"] == "Intel" and scale < 0:
            long_data = _decode_long_float(path, params, n_pts, long_frames, raw)
            n_frames = long_data[0].shape[0]
        else:
            warnings.warn(FormatWarning(f"{path}: the file holds {long_frames} frames but only {n_frames} "
                                        f"can be read (frames past 65535 are decoded for Intel float files "
                                        f"only)"), stacklevel=2)
    rate = float(_scalar(_value(params, "POINT", "RATE"), 0.0) or 0.0) or raw["rate"]
    first = c.first_frame
    if not np.isfinite(rate):  # a damaged POINT:RATE or header rate: as if missing
        rate = 0.0
    start = first / rate if rate > 0 else 0.0
    units = _list(_value(params, "POINT", "UNITS"))
    unit = str(units[0]).strip() if len(units) else ""
    meta = {"format": "c3d", "path": path, "processor": raw["processor"], "rate": rate,
            "n_frames": n_frames, "first_frame": first, "start": start, "unit": unit,
            "n_points": n_pts, "n_markers": 0, "duration": (n_frames - 1) / rate if n_frames and rate > 0 else 0.0}
    if len(units) > 1:
        meta["point_units"] = [str(u).strip() for u in units]
    manu = _value(params, "MANUFACTURER", "COMPANY")
    if manu:
        meta["manufacturer"] = str(manu[0]).strip()
    meta.update(_file_up_axis(params))
    if "y_screen" in meta and "up_axis" not in meta:
        warnings.warn(FormatWarning(f"{path}: POINT:Y_SCREEN {meta['y_screen']!r} (X_SCREEN "
                                    f"{meta.get('x_screen')!r}) names no vertical axis; detecting it from the "
                                    f"markers"), stacklevel=2)
    markers = None
    channels = {}
    if n_pts:
        if long_data is not None:
            xyz, res = long_data[0], long_data[1]
        else:
            xyz = np.transpose(pts[:3], (2, 1, 0)).copy()  # (N, M, 3)
            res = np.asarray(c.residuals, dtype=np.float64)[0].T.copy()  # (N, M)
        missing = (res < 0) | np.isnan(xyz).any(axis=2) | (np.abs(xyz) >= 9999999).any(axis=2)
        xyz[missing] = np.nan
        res[missing] = -1.0
        labels = _labels(params, "POINT", n_pts)
        descr = _list(_value(params, "POINT", "DESCRIPTIONS"))[:n_pts]
        descr = [str(d).strip() for d in descr] + [""] * (n_pts - len(descr))
        if rate <= 0:
            raise FormatError("POINT:RATE is missing, zero or not a finite number", path, offset=raw["parameter_offset"])
        groups, out_units, kind_of = _model_outputs(params, labels)
        for i, kind in sorted(kind_of.items()):
            channels[labels[i]] = VectorChannel(xyz[:, i], rate=rate, start=start, name=labels[i],
                                                unit=out_units[kind])
        if groups:
            meta["model_outputs"] = groups
        keep = [i for i in range(n_pts) if i not in kind_of]
        if keep:
            if "up_axis" not in meta:
                meta.update(_detected_up_axis(xyz[:, keep], [labels[i] for i in keep]))
            markers = Markers([labels[i] for i in keep], xyz[:, keep], rate, start=start, unit=unit,
                              residuals=res[:, keep], descriptions=[descr[i] for i in keep],
                              up_axis=meta["up_axis"], filled=_filled_mask(params, keep, xyz.shape[0], path))
            meta["markers"] = markers.labels
            meta["n_markers"] = markers.n_markers
            meta["nan_fraction"] = markers.nan_fraction
            if markers.n_frames and markers.nan_fraction == 1.0:
                warnings.warn(FormatWarning(f"{path}: every sample of the {markers.n_markers} markers is marked "
                                            "missing (a negative residual word, or no coordinates): all NaN"),
                              stacklevel=2)
    if "up_axis" not in meta:  # no markers to detect it from: the C3D convention (c3d.org, Vicon)
        meta.update(up_axis="z", up_axis_source="convention")
    an = np.asarray(c.analogs, dtype=np.float64)
    if long_data is not None and long_data[2].shape[1]:
        per_frame = long_data[2].shape[1]
        n_ch = an.shape[1]
        rawa = long_data[2].reshape(-1, per_frame // max(n_ch, 1), n_ch).reshape(-1, n_ch) if n_ch else None
        if rawa is not None:
            off = np.asarray(_list(_value(params, "ANALOG", "OFFSET")) or [0] * n_ch, float)[:n_ch]
            sc = np.asarray(_list(_value(params, "ANALOG", "SCALE")) or [1.0] * n_ch, float)[:n_ch]
            gen = float(_scalar(_value(params, "ANALOG", "GEN_SCALE"), 1.0)) or 1.0
            an = ((rawa - off) * sc * gen).T[None]
    analogs = None
    if an.size and an.shape[1]:
        an = _scaled_analogs(an, params, path)
    if an is not None and an.size and an.shape[1]:
        arate = float(_scalar(_value(params, "ANALOG", "RATE"), 0.0) or 0.0)
        if not (np.isfinite(arate) and arate > 0):
            arate = rate * (raw["analog_per_frame"] / max(an.shape[1], 1)) if rate else 0.0
        alabels = _labels(params, "ANALOG", an.shape[1])
        aunits = _list(_value(params, "ANALOG", "UNITS"))
        aunits = [str(u).strip() for u in aunits[:an.shape[1]]] + [""] * (an.shape[1] - len(aunits[:an.shape[1]]))
        if np.isfinite(arate) and arate > 0:
            analogs = Analogs(alabels, an[0].T.copy(), arate, start=start, units=aunits)
            meta["analog_rate"] = arate
            meta["analog_labels"] = alabels
    try:
        events = _events(params, path)
    except (ValueError, TypeError, OverflowError) as exc:  # EVENT:TIMES of an odd size or text, huge ICON_IDS
        warnings.warn(FormatWarning(f"{path}: the EVENT parameters cannot be decoded ({exc}); no events read"),
                      stacklevel=2)
        events = Events()
    if not len(events) and raw["events"]:  # (Vicon writes its events in both places; older files in the header)
        events, meta["header_events"] = _header_event_list(raw, path)
    meta["n_events"] = len(events)
    rotations = _scalar(_value(params, "ROTATION", "USED"), 0)
    if rotations:  # (a transcoded copy has no ROTATION group: its warning says so)
        warnings.warn(FormatWarning(f"{path}: the file holds {rotations:g} rotations (ROTATION group), which "
                                    "mocapflow does not read"), stacklevel=2)
    return Recording(markers=markers, analogs=analogs, events=events, metadata=meta, channels=channels)


_UNIT_KINDS = {"deg": "angles", "rad": "angles", "N": "forces", "N/kg": "forces", "Nmm": "moments",
               "N.mm": "moments", "Nm": "moments", "N.m": "moments", "Nmm/kg": "moments", "Nm/kg": "moments",
               "W": "powers", "W/kg": "powers"}


FILLED_GROUP = "MOCAPFLOW"
"""The parameter group that keeps which marker samples were filled (:meth:`Markers.fill_gaps`):
``FILLED`` (continued as ``FILLED2``, ``FILLED3``... past 255 runs) holds ``(3, runs)`` REAL values,
each run's point index (0-based, in POINT:LABELS order), first and last frame (0-based, inclusive).
Other software ignores the group; the filled samples' residuals are 0 as well, C3D's mark of a
computed sample (which many files also give every measured sample, hence this group)."""


def _filled_runs(mask: np.ndarray) -> list[tuple[int, int, int]]:
    """``(point, first, last)`` of the runs of True in each column of ``mask`` (N, M)."""
    runs = []
    for j in range(mask.shape[1]):
        edges = np.flatnonzero(np.diff(np.concatenate(([0], mask[:, j].astype(np.int8), [0]))))
        runs += [(j, int(a), int(b) - 1) for a, b in zip(edges[0::2], edges[1::2])]
    return runs


def _filled_mask(params, keep: list[int], n: int, path) -> np.ndarray | None:
    """The ``(N, len(keep))`` fill flags of the markers kept (point indices ``keep``), from
    :data:`FILLED_GROUP`; ``None`` when the file has none. Runs off the data are a warning."""
    chunks = [_value(params, FILLED_GROUP, "FILLED")]
    k = 2
    while _value(params, FILLED_GROUP, f"FILLED{k}") is not None:
        chunks.append(_value(params, FILLED_GROUP, f"FILLED{k}"))
        k += 1
    if chunks[0] is None:
        return None
    column = {p: i for i, p in enumerate(keep)}
    mask = np.zeros((n, len(keep)), dtype=bool)
    bad = 0
    for chunk in chunks:
        runs = np.asarray(chunk, dtype=np.float64).reshape(3, -1) if np.size(chunk) % 3 == 0 else None
        if runs is None:
            bad += 1
            continue
        for p, a, b in runs.T:
            if not (np.isfinite([p, a, b]).all() and 0 <= a <= b < n and int(p) in column):
                bad += 1
                continue
            mask[int(a):int(b) + 1, column[int(p)]] = True
    if bad:
        warnings.warn(FormatWarning(f"{path}: {bad} run(s) of {FILLED_GROUP}:FILLED name no marker or frames of "
                                    "the file; those flags are ignored"), stacklevel=3)
    return mask


def _points_to_write(recording, markers, rate: float, start: float, n: int):
    """The points of a C3D to write: markers first, then the model outputs (in the order of the channels).

    The outputs are the :class:`VectorChannel` s of ``recording.channels`` sampled on the
    point time axis (``rate``, ``start``, ``n``): those named in ``metadata["model_outputs"]``
    in their kind, in its order (a :class:`ParameterError` when one is off the axis), then
    the others in the kind their unit says (:data:`_UNIT_KINDS`; ``"scalars"`` otherwise).
    Returns ``(labels, descriptions, positions (N, M, 3), residuals (N, M), {kind: [labels]},
    {kind: unit})``.
    """
    labels = list(markers.labels) if markers is not None else []
    descr = [d or lab for d, lab in zip(markers.descriptions, labels)] if markers is not None else []
    pos = [markers.positions] if markers is not None else []
    res = [np.zeros((n, len(labels))) if markers is None or markers.residuals is None
           else np.nan_to_num(markers.residuals, nan=-1.0)]
    channels = dict(getattr(recording, "channels", None) or {})
    listed = (getattr(recording, "metadata", None) or {}).get("model_outputs") or {}

    def on_axis(ch) -> bool:
        return (isinstance(ch, VectorChannel) and ch.uniform and len(ch) == n and abs(ch.rate - rate) <= 1e-9 * rate
                and abs(ch.start - start) <= 0.5 / rate)

    chosen: list[tuple[str, str]] = []  # (kind, name)
    for kind, names in listed.items():
        for name in names:
            if name in channels:
                if not on_axis(channels[name]):
                    raise ParameterError(f"model output {name!r} ({kind}) is not a 3-vector channel of {n} samples "
                                         f"at {rate:g} Hz from {start:g} s, the markers' time axis")
                chosen.append((str(kind), name))
    taken = {name for _, name in chosen}
    chosen += [(_UNIT_KINDS.get(ch.unit.strip(), "scalars"), name) for name, ch in channels.items()
               if name not in taken and on_axis(ch)]
    groups: dict[str, list[str]] = {}
    units: dict[str, str] = {}
    clash = set(labels)
    for kind, name in chosen:
        ch = channels[name]
        if name in clash:
            raise ParameterError(f"channel {name!r} has the label of a marker (or of another output); C3D "
                                 "would read one for the other")
        if units.setdefault(kind, ch.unit) != ch.unit:
            raise ParameterError(f"C3D keeps one unit for the {kind}: {groups[kind][0]!r} is in "
                                 f"{units[kind]!r}, {name!r} in {ch.unit!r}")
        clash.add(name)
        groups.setdefault(kind, []).append(name)
    order = list(channels)
    for name in sorted((name for _, name in chosen), key=order.index):  # points in the channels' order
        labels.append(name)
        descr.append(name)
        pos.append(channels[name].values[:, None])
        res.append(np.zeros((n, 1)))
    positions = np.concatenate(pos, axis=1) if pos else np.zeros((n, 0, 3))
    residuals = np.concatenate(res, axis=1)
    residuals[np.isnan(positions).any(axis=2)] = -1.0
    return labels, descr, positions, residuals, groups, units


def _screen_values(recording, markers) -> tuple[str, str] | None:
    """POINT:Y_SCREEN and X_SCREEN for the up axis of ``markers`` (else ``metadata["up_axis"]``):
    the values read from the file when they still name that axis, else ``"+<UP>"`` with
    ``"+X"`` across (``"+Y"`` when X is up); None when the up axis is unknown."""
    meta = getattr(recording, "metadata", None) or {}
    up = getattr(markers, "up_axis", None) or meta.get("up_axis")
    if up not in ("x", "y", "z"):
        return None
    y = meta.get("y_screen")
    y = y if _screen_axis([y]) == up else f"+{up.upper()}"
    x = meta.get("x_screen")
    if _screen_axis([x]) in (None, up):
        x = "+Y" if up == "x" else "+X"
    return y, x


def _chunks(values: list, size: int = 255):
    """``values`` in runs of ``size`` (C3D parameter dimensions are single bytes)."""
    return [values[i:i + size] for i in range(0, len(values), size)]


def write_c3d(recording, path, **opts) -> None:
    """Write markers, model outputs, analogs and events to a C3D file through ezc3d, atomically.

    Missing marker samples (NaN) are written as zeros with residual -1, the
    convention that readers map back to NaN; filled ones (``markers.filled``) with
    residual 0 and listed in the :data:`FILLED_GROUP` parameters, which reading restores. Model outputs (3-vector channels on the
    markers' time axis, see :func:`_points_to_write`) are written as points after the
    markers and listed in POINT:ANGLES, FORCES, MOMENTS, POWERS, SCALARS... with
    their units in ANGLE_UNITS, FORCE_UNITS... and the pairs in TYPE_GROUPS, as Vicon
    Nexus and BTK write them. The up axis (``markers.up_axis``, else
    ``metadata["up_axis"]``) becomes POINT:Y_SCREEN and X_SCREEN.

    Parameters
    ----------
    recording : Recording or Markers
        What to write.
    path : str or os.PathLike
        The file to write.

    Raises
    ------
    ParameterError
        If there are neither markers nor analogs, or an option is given.
    """
    import ezc3d

    if opts:
        raise ParameterError(f"write_c3d takes no options; got {sorted(opts)}")
    if isinstance(recording, Markers):
        recording = Recording(markers=recording)
    markers = getattr(recording, "markers", None)
    analogs = getattr(recording, "analogs", None)
    events = getattr(recording, "events", None)
    if markers is None and analogs is None:
        raise ParameterError("write_c3d needs a Recording with markers or analogs")
    c = ezc3d.c3d()
    if markers is not None:
        rate, n, start = markers.rate, markers.n_frames, markers.start
    else:
        rate, n, start = analogs.rate, analogs.n_samples, analogs.start
    labels, descr, positions, residuals, groups, units = _points_to_write(recording, markers, rate, start, n)
    c["parameters"]["POINT"]["RATE"]["value"] = np.array([rate])
    if labels:
        pos = np.transpose(positions, (2, 1, 0))  # (3, M, N)
        missing = np.isnan(pos).any(axis=0)
        data = np.ones((4, len(labels), n))
        data[:3] = np.where(missing[None], 0.0, pos)
        c["parameters"]["POINT"]["LABELS"]["value"] = labels
        # never empty, as Vicon software crashes on empty POINT:DESCRIPTIONS (BTK wiki); but past
        # 255 points ezc3d 1.7 writes non-empty DESCRIPTIONS that it cannot read back, so leave them
        c["parameters"]["POINT"]["DESCRIPTIONS"]["value"] = descr if len(labels) <= 255 else [""] * len(labels)
        c["data"]["points"] = data
        c["data"]["meta_points"] = {"residuals": residuals.T[None].copy(),
                                    "camera_masks": np.zeros((7, len(labels), n), bool)}
    else:
        c["data"]["points"] = np.zeros((4, 0, n))
    if markers is not None and markers.unit:
        c.add_parameter("POINT", "UNITS", [markers.unit])
    if markers is not None and markers.filled is not None and markers.filled.any():
        for k, chunk in enumerate(_chunks(_filled_runs(markers.filled))):
            c.add_parameter(FILLED_GROUP, "FILLED" if k == 0 else f"FILLED{k + 1}",
                            np.asarray(chunk, dtype=np.float64).T.copy())
    stems = dict(_OUTPUT_GROUPS)
    type_groups = []
    for kind, names in groups.items():
        group = kind.upper()
        if not re.fullmatch(r"[A-Z][A-Z0-9_]*", group) or group in _POINT_STANDARD or \
                group.startswith(_NOT_OUTPUT_GROUPS):
            raise ParameterError(f"model output kind {kind!r} cannot name a POINT parameter (letters, digits, _; "
                                 f"not one of {sorted(_POINT_STANDARD)})")
        stem = stems.get(group, group[:-1] if group.endswith("S") and len(group) > 1 else group)
        for k, chunk in enumerate(_chunks(names)):
            c.add_parameter("POINT", group if k == 0 else f"{group}{k + 1}", chunk)
        c.add_parameter("POINT", f"{stem}_UNITS", [units[kind] or " "])
        type_groups += [group, stem]
    if type_groups:
        c.add_parameter("POINT", "TYPE_GROUPS", type_groups)
    screens = _screen_values(recording, markers)
    if screens is not None:
        c.add_parameter("POINT", "Y_SCREEN", [screens[0]])
        c.add_parameter("POINT", "X_SCREEN", [screens[1]])
    if analogs is not None:
        ratio = analogs.rate / rate
        if abs(ratio - round(ratio)) > 1e-9 or analogs.n_samples != round(ratio) * n:
            raise ParameterError(f"C3D needs analogs at a whole multiple of the point rate with "
                                 f"{round(ratio)} x {n} samples; got {analogs.n_samples} at {analogs.rate} Hz")
        c["parameters"]["ANALOG"]["RATE"]["value"] = np.array([analogs.rate])
        c["parameters"]["ANALOG"]["LABELS"]["value"] = list(analogs.labels)
        c["parameters"]["ANALOG"]["UNITS"]["value"] = list(analogs.units)
        c["parameters"]["ANALOG"]["SCALE"]["value"] = np.ones(analogs.n_channels)
        c["parameters"]["ANALOG"]["OFFSET"]["value"] = np.zeros(analogs.n_channels, int)
        c["parameters"]["ANALOG"]["GEN_SCALE"]["value"] = np.array([1.0])
        c["data"]["analogs"] = analogs.values.T[None].copy()
    if events is not None:
        for e in events:
            minutes = float(np.floor(e.time / 60.0))
            c.add_event([minutes, e.time - 60.0 * minutes], context=e.context, label=e.label, icon_id=e.icon)
    first = int(round(start * rate))
    if first > 0:
        c["header"]["points"]["first_frame"] = first
    if n > 65535:  # the header and POINT:FRAMES saturate: record the true count as Vicon does
        c.add_parameter("POINT", "LONG_FRAMES", np.array([float(n)]))
        c.add_parameter("TRIAL", "ACTUAL_START_FIELD", [(first + 1) & 0xFFFF, (first + 1) >> 16])
        end = first + n
        c.add_parameter("TRIAL", "ACTUAL_END_FIELD", [end & 0xFFFF, end >> 16])
    with atomic_path(path, suffix=".c3d") as tmp:
        try:
            c.write(str(tmp))
        except (RuntimeError, ValueError, TypeError) as exc:
            raise FormatError(f"ezc3d cannot write the file: {exc}", str(path)) from None


def _formats():
    from mocapflow.io import Format

    return [Format("c3d", (".c3d",), read_c3d, write_c3d, read_c3d_header, sniff_c3d,
                   "C3D biomechanics file: markers, analogs, events (through ezc3d)")]


def __getattr__(name):
    if name == "FORMATS":
        return _formats()
    raise AttributeError(name)

"""Transcode the C3D files that ezc3d 1.7 refuses, misreads or hangs on, and BTK reads, into files ezc3d reads.

mocapflow reads C3D through ezc3d. ezc3d 1.7 refuses files that BTK/Mokka
(``Code/IO/btkC3DFileIO.cpp``) and the other peer readers open, and reads others
otherwise than they do; this module writes such a file again, as a file ezc3d reads
with BTK's figures, in a temporary folder (:func:`transcoded`) or where asked
(:func:`transcode`). The reader then reads the copy through its usual path, with all
its checks.

What is transcoded, and how:

- **SGI/MIPS (big-endian) files**, a processor type of the standard that ezc3d 1.7
  does not support: the header (its words, the float scale and rate, the header
  event times), every parameter value by its type, and the data section (int16
  or float32 by the sign of the point scale) are byte-swapped into an Intel file.
  Reading the c3d.org trial in both orders (``Eb015si``/``Eb015sr`` and
  ``Eb015pi``/``Eb015pr``) gives identical values. No warning: the file is standard.
- **Intel and DEC files that ezc3d refuses, misreads or hangs on**, repaired as BTK
  reads them, with a :class:`~mocapflow.io._common.FormatWarning` listing each
  repair; the processor (and so the data section) is kept. The repairs that make a
  file need this are:

  - those of :func:`~mocapflow.io.c3d_parameters.read_section` (a missing
    description-length byte, values overrunning the next entry, unused bytes between
    entries: "format is not standard");
  - parameters without values over whose dimensions ezc3d loops more than 65535
    times (:func:`ezc3d_loops`; seven dimensions of about 50 ending in 0 hang it), text
    or numbers: written without dimensions (BTK reads them empty);
  - numbers stored with the type ezc3d does not take for POINT:USED, FRAMES, RATE,
    SCALE and ANALOG:USED, RATE, GEN_SCALE, SCALE, OFFSET ("OFFSET parameter is not an
    INT"): converted (a float ANALOG:OFFSET is rounded to an integer);
  - a header that announces points which no POINT:USED describes: POINT:USED, SCALE,
    RATE and FRAMES taken from the header;
  - parameters that lay a data frame out otherwise than the header (:class:`Frame`):
    BTK reads the frames as the header lays them out (words 2, 3 and 10, the sign of
    the scale: :func:`btk_frame`), ezc3d as the parameters do (POINT:USED, the sign of
    POINT:SCALE, ANALOG:USED and ``int(ANALOG:RATE / POINT:RATE)``: :func:`ezc3d_frame`),
    so where they differ one of them reads every frame shifted, without an error. The
    length of the data section decides (:func:`fitting_layout`), never against it:
    the header's layout (c3d.org sample28, a BTS file without ANALOG:RATE: frames of
    136 values instead of 142) sets POINT:USED, POINT:SCALE, ANALOG:USED and
    ANALOG:RATE; the parameters' (c3d.org sample24, MotionMonitor: a header of 2
    analog channels for 16) sets the copy's header words 2, 3 and 10 and its scale's
    sign;
  - a point scale of 0 or NaN in POINT:SCALE (ezc3d gives every marker 0 or NaN) or
    in the header (BTK refuses the file, ezc3d reads a float file's frames shifted),
    when the other is usable: the usable one is written to both;
  - analog data without ANALOG:OFFSET or SCALE, or with fewer values than channels
    (ezc3d 1.7 segfaults): completed with BTK's 0 and 1 (continued in OFFSET2,
    SCALE2... past 255).

In a transcoded file, as in BTK, the header is the authority for the point scale,
the frame count, the data block and (where the file's length agrees) the frame
layout: POINT:SCALE, FRAMES and DATA_START are set from it (with a warning when they
disagreed), and header words 3 and 10 are written as BTK reads them (whole samples of
each channel). The ROTATION group, which mocapflow does not read, is left out (the
warning says how many rotations), and every parameter without values gets the
dimensions ``(0,)``. A file that no repair above makes readable is
not transcoded: a broken MIPS file is a :class:`~mocapflow.errors.FormatError` at the
byte, a broken Intel or DEC file is left to the reader's own checks (which refuse, at
the byte, what would hang, crash or misalign ezc3d).

Sizes: the header and at most :data:`~mocapflow.io.c3d_parameters.MAX_SECTION_BYTES`
of parameters are read; the data are streamed in 1 MiB chunks from the header's data
block to the end of the file, so a copy is never larger than the file plus a few
parameter blocks.

Why by hand: no library converts C3D processor types or repairs a parameter
section (ezc3d refuses these files whole or misreads them, py-c3d reads MIPS but not
the repaired quirks, BTK has no Python 3 package); the data are moved with numpy.
"""

from __future__ import annotations

import os
import re
import tempfile
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from mocapflow.atomic import atomic_path
from mocapflow.errors import FormatError
from mocapflow.io._common import FormatWarning
from mocapflow.io.c3d_parameters import (MAX_SECTION_BYTES, PROCESSORS, Group, Parameter, Section, decode_numbers,
                                         encode_numbers, find, read_section, write_section)

__all__ = ["transcoded", "transcode", "Plan", "plan", "Frame", "btk_frame", "ezc3d_frame", "fitting_layout",
           "ezc3d_loops"]

_CHUNK = 1 << 20  # bytes of data moved at a time (a multiple of 4)

# Header layout (byte ranges of the 512-byte header block): 32-bit floats and 16-bit words; the other
# bytes (0-1: parameter block and key, 376-393: event display flags, 396-467: event labels) are bytes.
_HEADER_FLOATS = ((12, 16), (20, 24), (304, 376))  # point scale, frame rate, 18 header event times
_HEADER_WORDS = ((2, 12), (16, 20), (24, 304), (394, 396), (468, 512))
_INT16_MAX = 32767  # counts written as 16-bit parameters (ezc3d reads them signed)

# Parameters ezc3d 1.7 reads as integers or as floats (and refuses when stored as the other).
_WANTS_INT = {"POINT": r"USED|FRAMES", "ANALOG": r"USED|OFFSET\d*"}
_WANTS_FLOAT = {"POINT": r"RATE|SCALE\d*", "ANALOG": r"RATE|GEN_SCALE|SCALE\d*"}


@dataclass
class _Header:
    """The header fields a transcoding needs."""

    block: bytes  # the 512 bytes as stored
    processor: str
    points: int
    analog_per_frame: int
    first_frame: int
    last_frame: int
    scale: float
    data_start: int  # block number, 1-based
    subframes: int  # word 10: samples of each analog channel a frame
    rate: float


@dataclass
class Plan:
    """What :func:`transcode` writes for a file: the header, the parameter section and where the data go.

    ``repairs`` are the sentences of the warning (empty for a clean MIPS file);
    ``data_from`` and ``data_block`` the byte offset of the data in the source and
    the block they start at in the copy; ``swap`` the bytes of a data value to
    reverse (0: copied as stored).
    """

    processor: str  # of the source
    header: bytes
    section: bytes
    repairs: list
    data_from: int
    data_block: int
    swap: int
    parameter_offset: int  # in the source

    def source_offset(self, offset: int | None) -> int | None:
        """The byte of the source that ``offset`` of the copy comes from (a parameter: the section start).

        Parameters
        ----------
        offset : int or None
            A byte offset in the transcoded copy (as a :class:`~mocapflow.errors.FormatError` gives it).

        Returns
        -------
        int or None
            The offset in the source file; ``None`` for ``None``.
        """
        if offset is None or offset < 512:
            return offset
        if offset < (self.data_block - 1) * 512:
            return self.parameter_offset
        return offset - (self.data_block - 1) * 512 + self.data_from


def _read_header(path: str, fh) -> _Header:
    head = fh.read(512)
    if len(head) < 512:
        raise FormatError(f"file too short for a C3D header ({len(head)} of 512 bytes)", path, offset=len(head))
    if head[1] != 0x50:
        raise FormatError(f"not a C3D file: byte 1 is 0x{head[1]:02x}, expected 0x50", path, offset=1)
    if head[0] < 2:
        raise FormatError(f"parameter section pointer {head[0]} (byte 0) must be at least 2", path, offset=0)
    base = (head[0] - 1) * 512
    fh.seek(base)
    four = fh.read(4)
    if len(four) < 4:
        raise FormatError(f"parameter section at byte {base} lies beyond the end of the file", path, offset=base)
    processor = PROCESSORS.get(four[3])
    if processor is None:
        raise FormatError(f"unknown processor type byte {four[3]} (expected 84 Intel, 85 DEC or 86 MIPS)", path,
                          offset=base + 3)
    words = decode_numbers(head[:24], 2, processor).astype(np.int64) & 0xFFFF
    scale, rate = (float(decode_numbers(head[a:b], 4, processor)[0]) for a, b in _HEADER_FLOATS[:2])
    return _Header(head, processor, int(words[1]), int(words[2]), int(words[3]), int(words[4]), scale,
                   int(words[8]), int(words[9]), rate)


def _intel_header(h: _Header) -> bytearray:
    """The header block in little-endian order (a MIPS header swapped; others as stored)."""
    out = bytearray(h.block)
    if h.processor == "MIPS":
        for a, b in _HEADER_WORDS:
            out[a:b] = np.frombuffer(h.block[a:b], ">u2").astype("<u2").tobytes()
        for a, b in _HEADER_FLOATS:
            out[a:b] = np.frombuffer(h.block[a:b], ">f4").astype("<f4").tobytes()
    return out


def _first(p) -> float | None:
    """The first value of a numeric parameter, or None (absent, text, empty)."""
    if p is None or p.type == -1 or not len(p.values):
        return None
    return float(p.values[0])


def _group_id(section: Section, group: str) -> int:
    """The id of ``group``, added at the end when the file has none."""
    for e in section.entries:
        if isinstance(e, Group) and e.name == group:
            return e.id
    used = {e.id for e in section.entries if isinstance(e, Group)}
    new = next((i for i in range(1, 128) if i not in used), None)
    if new is None:
        raise FormatError(f"no group id is left for a {group} group")
    section.entries.append(Group(new, group))
    return new


def _put(section: Section, group: str, name: str, type_: int, values, dims: tuple = ()) -> None:
    """Set ``group:name`` to ``values`` (replacing it in place, or appended)."""
    arr = np.asarray(values).reshape(-1)
    p = find(section, group, name)
    if p is None:
        section.entries.append(Parameter(_group_id(section, group), name, type_, dims, arr))
    else:
        p.type, p.dims, p.values = type_, dims, arr


def _numeric_types(section: Section) -> list[str]:
    """Convert the parameters ezc3d reads as int (float) that are stored as float (int); the repairs."""
    repairs = []
    names = {e.id: e.name for e in section.entries if isinstance(e, Group)}
    for p in section.entries:
        if not isinstance(p, Parameter) or p.type == -1:
            continue
        group = names.get(p.group_id)
        label = f"{group}:{p.name}"
        if p.type == 4 and re.fullmatch(_WANTS_INT.get(group, "(?!)"), p.name):
            v = np.asarray(p.values, dtype=np.float64)
            if not np.all(np.isfinite(v)) or np.any(np.abs(v) > 32767):
                raise FormatError(f"{label} is stored as floats that are not 16-bit integers ({v[:4]}...)")
            r = np.rint(v)
            how = "rounded" if np.any(r != v) else "converted"
            p.type, p.values = 2, r.astype(np.int16)
            repairs.append(f"{label} is stored as floats (ezc3d needs integers): {how} to integers")
        elif p.type in (1, 2) and re.fullmatch(_WANTS_FLOAT.get(group, "(?!)"), p.name):
            p.type, p.values = 4, np.asarray(p.values, dtype=np.float32)
            repairs.append(f"{label} is stored as integers (ezc3d needs floats): converted to floats")
    return repairs


def ezc3d_loops(dims: tuple) -> int:
    """How many times ezc3d 1.7 loops to read the values of a parameter of dimensions ``dims``.

    It reads a parameter recursively, one loop per dimension, before it finds a zero
    among them: ``d0 + d0*d1 + ... + d0*...*dk`` up to the first ``dk`` of 0. Seven
    dimensions of about 50 and a 0, with no value to read, take it hours.

    Parameters
    ----------
    dims : tuple of int
        The parameter's dimensions, as stored.

    Returns
    -------
    int
    """
    total, run = 0, 1
    for d in dims:
        run *= int(d)
        if run == 0:
            break
        total += run
    return total


def _empty_dims(section: Section) -> list[str]:
    """Give the parameters without values the dimensions ``(0,)``; the repairs that ezc3d needs.

    A parameter (text or numbers) over whose dimensions ezc3d loops more than 65535
    times (:func:`ezc3d_loops`) is a repair; the others are changed silently.
    """
    repairs = []
    names = {e.id: e.name for e in section.entries if isinstance(e, Group)}
    for p in section.entries:
        if isinstance(p, Parameter) and p.count == 0 and p.dims != (0,):
            loops = ezc3d_loops(p.dims)
            if loops > 65535:
                kind = "text parameter" if p.type == -1 else "parameter"
                repairs.append(f"{kind} {names.get(p.group_id)}:{p.name} has no values but dimensions "
                               f"{'x'.join(map(str, p.dims))} (ezc3d loops {loops} times over them): written "
                               "without dimensions")
            p.dims = (0,)
            p.values = b"" if p.type == -1 else np.zeros(0, dtype=np.asarray(p.values).dtype)
    return repairs


def _point_from_header(section: Section, h: _Header) -> list[str]:
    """POINT:USED (and SCALE, RATE, FRAMES if absent) from a header announcing points no POINT:USED describes."""
    used = find(section, "POINT", "USED")
    if h.points == 0 or (_first(used) or 0) > 0:
        return []
    if h.points > _INT16_MAX:
        raise FormatError(f"the header announces {h.points} points, more than POINT:USED can hold", offset=2)
    _put(section, "POINT", "USED", 2, [h.points])
    taken = ["USED"]
    for name, type_, value in (("SCALE", 4, h.scale), ("RATE", 4, h.rate)):
        if _first(find(section, "POINT", name)) is None:
            _put(section, "POINT", name, type_, [value])
            taken.append(name)
    count = h.last_frame - h.first_frame + 1
    if _first(find(section, "POINT", "FRAMES")) is None and h.first_frame >= 1 and 0 < count <= _INT16_MAX:
        _put(section, "POINT", "FRAMES", 2, [count])  # (else ezc3d counts the header's frames)
        taken.append("FRAMES")
    why = "is 0" if used is not None else "is missing"
    return [f"the header announces {h.points} points but POINT:USED {why}: POINT:{', '.join(taken)} taken from "
            "the header, as BTK reads it"]


def _point_scale(section: Section, h: _Header) -> list[str]:
    """The repair of a point scale of 0 or not a number, in the header or in POINT:SCALE, when the other is usable
    (:func:`_header_authority` then writes it in both); none when both are bad (the reader refuses the file).

    A bad POINT:SCALE gives every marker as 0 or NaN in ezc3d; a bad header scale makes
    BTK refuse the file ("Incorrect 3D scale factor") and ezc3d read a float file's
    frames shifted.
    """
    stored = _first(find(section, "POINT", "SCALE"))
    header_ok = bool(np.isfinite(h.scale) and h.scale != 0)
    if stored is None or (np.isfinite(stored) and stored != 0):
        if header_ok or stored is None:
            return []
        return [f"the header's point scale is {h.scale:g} (BTK refuses such a file, ezc3d misreads a float one): "
                f"POINT:SCALE's {stored:g} is written to the header"]
    if not header_ok:
        return []
    return [f"POINT:SCALE is {stored:g} (every marker would read {'0' if stored == 0 else 'NaN'}): the header's "
            f"{h.scale:g} is used, as BTK does"]


def _header_authority(section: Section, h: _Header, floats: bool | None = None) -> tuple[float, list[str]]:
    """Set POINT:SCALE and FRAMES from the header (BTK's authority); the scale and the notes.

    ``floats`` (when the data follow the parameters' layout, :func:`_frame_layout`)
    gives the sign of the scale. POINT:DATA_START is added or reset to 0, to be set
    once the copy's data block is known."""
    notes = []
    p = find(section, "POINT", "SCALE")
    stored = _first(p)
    scale = h.scale if np.isfinite(h.scale) and h.scale != 0 else stored
    if scale is None or not np.isfinite(scale) or scale == 0:
        raise FormatError(f"neither the header ({h.scale:g}) nor POINT:SCALE gives a point scale")
    if floats is not None:
        scale = -abs(scale) if floats else abs(scale)
    if stored is None:
        notes.append(f"POINT:SCALE is missing: the header's {scale:g} is used")
    elif np.isfinite(stored) and stored != 0 and np.float32(stored) != np.float32(scale):  # (else: _point_scale)
        notes.append(f"POINT:SCALE {stored:g} differs from the header's {scale:g}: the header's is used, as BTK "
                     "does")
    _put(section, "POINT", "SCALE", 4, [scale])
    frames = _first(find(section, "POINT", "FRAMES"))
    count = h.last_frame - h.first_frame + 1
    if h.first_frame >= 1 and 0 < count <= _INT16_MAX:
        if frames is not None and frames != count and 0 < frames < _INT16_MAX:
            notes.append(f"POINT:FRAMES {frames:g} differs from the header's {count} frames ({h.first_frame}-"
                         f"{h.last_frame}): the header's count is used, as BTK does")
            _put(section, "POINT", "FRAMES", 2, [count])
    start = _first(find(section, "POINT", "DATA_START"))
    if start is not None and not (np.isfinite(start) and int(start) & 0xFFFF == h.data_start):
        notes.append(f"POINT:DATA_START {start:g} differs from the header's data block {h.data_start}: the header's "
                     "is used, as BTK and ezc3d do")
    _put(section, "POINT", "DATA_START", 2, [0])
    return scale, notes


class Frame(NamedTuple):
    """How a frame of the data section is laid out, as one reader takes it.

    ``points`` of 4 values (x, y, z, residual word), then ``channels`` analog values
    ``subframes`` times; ``floats``: 4-byte floats, else 2-byte integers.
    ``subframes`` is -1 when the reader's count is undefined (a rate that is NaN or
    negative).
    """

    points: int
    channels: int
    subframes: int
    floats: bool

    @property
    def analog(self) -> int:
        """Analog values a frame (0 when the count is undefined)."""
        return self.channels * max(self.subframes, 0)

    @property
    def bytes(self) -> int:
        """Bytes of one frame in the data section (0 when the count is undefined)."""
        return (4 * self.points + self.analog) * (4 if self.floats else 2)

    @property
    def empty(self) -> bool:
        """Whether a frame holds no analog value (no channel, or 0 samples of each)."""
        return self.channels == 0 or self.subframes == 0

    def agrees(self, other: "Frame") -> bool:
        """Whether ``other`` puts the same values in the same places.

        Parameters
        ----------
        other : Frame
            The layout another reader takes.

        Returns
        -------
        bool
        """
        if (self.points, self.floats) != (other.points, other.floats):
            return False
        return (self.empty and other.empty) or (self.channels, self.subframes) == (other.channels, other.subframes)

    def describe(self) -> str:
        """The layout in words, as the warnings give it."""
        samples = (f"{self.subframes} sample{'s' if self.subframes != 1 else ''}" if self.subframes >= 0
                   else "an undefined number of samples")
        return (f"{self.points} points and {self.channels} analog channels of {samples}, in "
                f"{'floats' if self.floats else 'integers'}")


def btk_frame(points: int, analog_per_frame: int, subframes: int, scale: float) -> Frame:
    """The frame that BTK reads, from the header alone.

    Parameters
    ----------
    points, analog_per_frame, subframes : int
        Header words 2, 3 and 10 (points, analog samples a frame, samples of each
        channel a frame; 0 samples read as 1).
    scale : float
        The header's point scale (words 7-8): negative for floats.
    """
    sub = subframes or 1
    return Frame(points, analog_per_frame // sub, sub, scale < 0)


def ezc3d_frame(point_used, point_rate, point_scale, analog_used, analog_rate, header_rate: float,
                header_subframes: int) -> Frame:
    """The frame that ezc3d 1.7 reads, from the parameters (its ``c3d::updateHeader``).

    The parameters are their first values, None when absent. ezc3d takes the points
    from POINT:USED, the channels from ANALOG:USED, the storage from the sign of
    POINT:SCALE (absent: -1, floats) and the samples a frame from
    ``int(ANALOG:RATE / point rate)`` (point rate: POINT:RATE, or the header's when it is
    0 and there are points); below 1 Hz it keeps header word 10.

    Parameters
    ----------
    point_used, point_rate, point_scale, analog_used, analog_rate : float or None
        The first values of POINT:USED, POINT:RATE, POINT:SCALE, ANALOG:USED and ANALOG:RATE.
    header_rate : float
        The header's point rate (Hz, words 11-12).
    header_subframes : int
        Header word 10: the samples of each channel a frame.

    Returns
    -------
    Frame
        Its samples a frame -1 where ezc3d's count is undefined (a NaN or negative rate).
    """
    def count(v) -> int:  # (a count stored as a float that is no number matches no header word: -1)
        return 0 if v is None else int(v) if np.isfinite(v) else -1

    points = count(point_used)
    rate = float(point_rate or 0.0)
    if rate == 0 and points:
        rate = header_rate
    if not np.isfinite(rate) or rate <= -1:  # a size_t of NaN or of a negative number: undefined
        sub = -1
    elif rate < 1:
        sub = header_subframes
    else:
        q = float(analog_rate or 0.0) / rate
        sub = int(q) if np.isfinite(q) and 0 <= q < 2 ** 31 else -1
    return Frame(points, count(analog_used), sub, point_scale is None or point_scale < 0)


def _ezc3d_frame_of(section: Section, h: _Header, subframes: int) -> Frame:
    """:func:`ezc3d_frame` for the parameters of ``section`` and the header ``h`` (word 10 ``subframes``)."""
    def get(group, name):
        return _first(find(section, group, name))
    return ezc3d_frame(get("POINT", "USED"), get("POINT", "RATE"), get("POINT", "SCALE"), get("ANALOG", "USED"),
                       get("ANALOG", "RATE"), h.rate, subframes)


def _analog_rate(point_rate: float, subframes: int) -> np.float32:
    """The float32 ANALOG:RATE closest to ``point_rate * subframes`` from which ezc3d counts ``subframes``."""
    rate = np.float32(point_rate * subframes)
    while int(float(rate) / float(point_rate)) < subframes:
        rate = np.nextafter(rate, np.float32(np.inf))
    return rate


def fitting_layout(header: Frame, parameters: Frame, frames: int, held: int) -> Frame:
    """Of two frame layouts, the one that the length of the data section supports.

    Parameters
    ----------
    header, parameters : Frame
        The layouts the header (:func:`btk_frame`) and the parameters
        (:func:`ezc3d_frame`) give.
    frames : int
        The frames the file declares.
    held : int
        Bytes from the data block to the end of the file.

    Returns
    -------
    Frame
        The layout whose ``frames`` frames the file holds with the fewest bytes to
        spare (files end at a 512-byte block, or hold more after the frames); the
        header's, as BTK reads, when the file holds neither's (cut short) or both
        equally, and when the parameters' count is undefined.
    """
    spare = {k: held - frames * f.bytes for k, f in (("header", header), ("parameters", parameters))
             if f.subframes >= 0 and frames * f.bytes <= held}
    if "parameters" in spare and spare["parameters"] < spare.get("header", held + 1):
        return parameters
    return header


def _frames_declared(section: Section, h: _Header) -> int:
    """The frame count of the data section: the header's (words 4 and 5), else POINT:FRAMES, else 0."""
    count = h.last_frame - h.first_frame + 1
    if h.first_frame >= 1 and count > 0:
        return count
    frames = _first(find(section, "POINT", "FRAMES"))
    return int(frames) & 0xFFFF if frames is not None and np.isfinite(frames) else 0


def _frame_layout(section: Section, h: _Header, held: int) -> tuple[list[str], Frame | None]:
    """Make the header and the parameters lay a data frame out alike, as the file's length says; the repairs
    and the layout the copy's header must give (None: the header's, unchanged).

    BTK reads a frame as the header lays it out (:func:`btk_frame`), ezc3d as the
    parameters do (:func:`ezc3d_frame`); where they differ one of them reads every frame
    shifted. The layout whose frames fill the data section (``held`` bytes,
    :func:`fitting_layout`) is the file's: never a repair against the file's size.
    When it is the header's, POINT:USED, POINT:SCALE, ANALOG:USED and ANALOG:RATE (and
    POINT:RATE when it is not a number) are set so that ezc3d reads it, in a copy whose
    header words 3 and 10 say it plainly (:func:`plan`); when it is the parameters'
    (c3d.org sample24, MotionMonitor: a header of 2 analog channels, parameters and
    data of 16), the copy's header words 2, 3 and 10 and the sign of its scale are
    written from the parameters.
    """
    want = btk_frame(h.points, h.analog_per_frame, h.subframes, h.scale)
    if not (np.isfinite(h.scale) and h.scale != 0):  # BTK refuses the file ("Incorrect 3D scale factor")
        return [], None
    have = _ezc3d_frame_of(section, h, h.subframes)
    if have.agrees(want):
        return [], None
    frames = _frames_declared(section, h)

    def size(mine: Frame, other: Frame) -> str:
        whose = "the header's" if other is want else "the parameters'"
        return (f"the data section's {held} bytes hold {frames} frames of {mine.bytes} bytes ({whose} layout "
                f"needs {frames * other.bytes})")

    if fitting_layout(want, have, frames, held) is have:
        if have.points > _INT16_MAX or have.analog > 65535:
            raise FormatError(f"the parameters lay out {have.describe()}, more than the header can hold", offset=2)
        return [f"the header lays out each frame as {want.describe()} (words 2, 3 and 10, the sign of the scale) but "
                f"the parameters as {have.describe()}, and {size(have, want)}: the "
                "parameters' layout is read, and the header's words set to it"], have
    if want.points > _INT16_MAX or want.channels > _INT16_MAX:
        raise FormatError(f"the header lays out {want.describe()}, more than POINT:USED and ANALOG:USED can hold",
                          offset=2)
    changes = []

    def put(group, name, type_, value, shown):
        _put(section, group, name, type_, [value])
        changes.append(f"{group}:{name} {shown}")

    if have.points != want.points:
        put("POINT", "USED", 2, want.points, f"{want.points}")
    if have.floats != want.floats:
        put("POINT", "SCALE", 4, h.scale, f"{h.scale:g}")
    if want.empty:
        if not have.empty:
            put("ANALOG", "USED", 2, 0, "0")
    elif (have.channels, have.subframes) != (want.channels, want.subframes):
        if have.channels != want.channels:
            put("ANALOG", "USED", 2, want.channels, f"{want.channels}")
        rate = _first(find(section, "POINT", "RATE")) or 0.0
        if rate == 0 and want.points:
            rate = h.rate
        if not np.isfinite(rate) or rate <= -1:
            if not (np.isfinite(h.rate) and h.rate >= 1):
                raise FormatError(f"neither POINT:RATE ({rate:g}) nor the header ({h.rate:g} Hz) gives a point rate "
                                  "to lay the analog samples out by", offset=20)
            rate = h.rate
            put("POINT", "RATE", 4, rate, f"{rate:g} (the header's)")
        if rate >= 1:
            analog = _analog_rate(rate, want.subframes)
        else:  # ezc3d keeps the copy's word 10; the rate is for the reader
            analog = np.float32((rate if rate > 0 else h.rate) * want.subframes)
        stored = _first(find(section, "ANALOG", "RATE"))
        if np.isfinite(analog) and analog > 0 and (stored is None or np.float32(stored) != analog):
            put("ANALOG", "RATE", 4, analog, f"{float(analog):g} (the point rate x {want.subframes})")
    if not _ezc3d_frame_of(section, h, want.subframes).agrees(want):
        raise FormatError(f"no repair of the parameters lays the frames out as the header does ({want.describe()})",
                          offset=4)
    fits = (f", and {size(want, have)}" if frames * want.bytes <= held
            else f" (the data section's {held} bytes hold neither layout's {frames} frames: cut short?)")
    return [f"the header lays out each frame as {want.describe()} (words 2, 3 and 10, the sign of the scale) but "
            f"the parameters as {have.describe()}{fits}, so ezc3d would read every frame shifted: "
            f"{', '.join(changes)}, as BTK reads the data"], None


def _continued(section: Section, group: str, name: str) -> list:
    """The parameters ``name``, ``name2``, ``name3``... of ``group`` that exist, in order (as ezc3d and BTK
    read a list continued past 255 values)."""
    out, p, k = [], find(section, group, name), 2
    while p is not None:
        out.append(p)
        p, k = find(section, group, f"{name}{k}"), k + 1
    return out


def _analog_defaults(section: Section) -> list[str]:
    """ANALOG:OFFSET and SCALE completed with BTK's 0 and 1 for the channels that have none; the repairs.

    ezc3d 1.7 reads one value a channel of ANALOG:USED without a check (a segfault
    when they are fewer); BTK takes 0 and 1 for the missing ones. The values go on in
    OFFSET2, SCALE2... past 255.
    """
    used = _first(find(section, "ANALOG", "USED"))
    used = int(used) if used is not None and np.isfinite(used) else 0
    if used <= 0:
        return []
    notes = []
    for name, type_, default in (("OFFSET", 2, 0), ("SCALE", 4, 1.0)):
        parts = _continued(section, "ANALOG", name)
        if any(p.type == -1 for p in parts):  # text: ezc3d's own error says so
            continue
        have = sum(p.count for p in parts)
        if have >= used:
            continue
        missing = used - have
        if parts and parts[-1].count < 255:  # the last part takes what it can hold
            last = parts[-1]
            more = min(255 - last.count, missing)
            vals = np.asarray(last.values).reshape(-1)
            last.values = np.concatenate([vals, np.full(more, default, dtype=vals.dtype)])
            last.dims = (last.values.size,)
            missing -= more
        k = len(parts)
        while missing > 0:
            more = min(255, missing)
            _put(section, "ANALOG", name if k == 0 else f"{name}{k + 1}", type_, np.full(more, default), (more,))
            missing -= more
            k += 1
        what = "is missing" if not parts else f"holds {have} values"
        others = "each" if not parts else f"the other {used - have}"
        notes.append(f"ANALOG:{name} {what} for {used} channels (ezc3d reads one a channel): {default:g} for "
                     f"{others}, as BTK reads them")
    return notes


def plan(path) -> Plan | None:
    """Decide how to transcode ``path``: a :class:`Plan`, or None when ezc3d reads the file as it is.

    Parameters
    ----------
    path : str or os.PathLike
        A C3D file.

    Returns
    -------
    Plan or None
        None for an Intel or DEC file that needs no repair, or whose parameter
        section no repair makes readable (the reader's checks then say why).

    Raises
    ------
    FormatError
        For a file that is not C3D, and for a MIPS file that cannot be transcoded
        (at the byte of the source).
    """
    path = str(path)
    try:
        size = os.path.getsize(path)
        with open(path, "rb") as fh:
            h = _read_header(path, fh)
            base = (h.block[0] - 1) * 512
            fh.seek(base)
            sec = fh.read(MAX_SECTION_BYTES)
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", path) from None
    mips = h.processor == "MIPS"
    try:
        data_from = (h.data_start - 1) * 512
        section = read_section(sec, h.processor, path, base, len(sec) < MAX_SECTION_BYTES,
                               data_from if h.data_start >= 1 else None)
        needed = list(section.repairs)
        needed += _empty_dims(section)
        needed += _numeric_types(section)
        needed += _point_from_header(section, h)
        needed += _point_scale(section, h)
        layout_repairs, layout = _frame_layout(section, h, max(size - data_from, 0) if h.data_start >= 1 else 0)
        needed += layout_repairs
        needed += _analog_defaults(section)
        if not (mips or needed):
            return None
        if h.data_start < 1 or data_from < base + section.end:
            raise FormatError(f"the header's data block {h.data_start} (word 9) does not follow the parameter "
                              f"section, which ends at byte {base + section.end}", path, offset=16)
        rotations = _first(find(section, "ROTATION", "USED"))
        section.entries = [e for e in section.entries if not _in_rotation(e, section)]
        out_processor = "Intel" if mips else h.processor
        scale, notes = _header_authority(section, h, None if layout is None else layout.floats)
        notes += section.notes
        if rotations:
            notes.append(f"the ROTATION group's {rotations:g} rotations are left out (mocapflow does not read them)")
        blocks = len(write_section(section.entries, out_processor)) // 512  # DATA_START's value does not change it
        data_block = max(h.data_start, 2 + blocks) if data_from <= size else 2 + blocks
        find(section, "POINT", "DATA_START").values = np.array([data_block], np.uint16).astype(np.int16)
        body = write_section(section.entries, out_processor)
    except FormatError as exc:
        if not mips:
            return None
        raise FormatError(exc.message, path, offset=exc.offset if exc.offset is not None else base) from None
    head = _intel_header(h)
    head[0] = 2
    head[16:18] = encode_numbers(np.array([data_block], np.uint16).astype(np.int16), 2, out_processor)
    head[12:16] = encode_numbers([scale], 4, out_processor)
    frame = btk_frame(h.points, h.analog_per_frame, h.subframes, scale) if layout is None else layout
    if layout is not None:  # the parameters' layout, which the data follow
        head[2:4] = encode_numbers(np.array([layout.points], np.uint16).astype(np.int16), 2, out_processor)
        head[4:6] = encode_numbers(np.array([layout.analog], np.uint16).astype(np.int16), 2, out_processor)
    if frame.channels:  # words 3 and 10 as BTK reads them (ezc3d keeps word 10 below a point rate of 1 Hz)
        words = np.array([frame.analog, frame.subframes], np.uint16).astype(np.int16)
        head[4:6], head[18:20] = (encode_numbers(words[k:k + 1], 2, out_processor) for k in (0, 1))
    return Plan(h.processor, bytes(head), body, needed + notes, min(data_from, size), data_block,
                (4 if scale < 0 else 2) if mips else 0, base)


def _in_rotation(e, section: Section) -> bool:
    """Whether entry ``e`` is the ROTATION group or one of its parameters."""
    ids = {g.id for g in section.entries if isinstance(g, Group) and g.name == "ROTATION"}
    return (isinstance(e, Group) and e.id in ids) or (isinstance(e, Parameter) and e.group_id in ids)


def _write(src: str, p: Plan, fh) -> None:
    """Write the copy that ``p`` describes to the open binary file ``fh``."""
    fh.write(p.header)
    fh.write(p.section)
    fh.write(b"\x00" * ((p.data_block - 1) * 512 - 512 - len(p.section)))
    with open(src, "rb") as s:
        s.seek(p.data_from)
        while chunk := s.read(_CHUNK):
            if p.swap:
                whole = len(chunk) - len(chunk) % p.swap
                kind = "u2" if p.swap == 2 else "u4"
                fh.write(np.frombuffer(chunk[:whole], ">" + kind).astype("<" + kind).tobytes())
                fh.write(chunk[whole:])
            else:
                fh.write(chunk)


def transcode(src, dst) -> list[str]:
    """Write ``src`` to ``dst`` as a C3D file that ezc3d reads, atomically.

    Parameters
    ----------
    src : str or os.PathLike
        A C3D file.
    dst : str or os.PathLike
        Where to write the copy (a file ezc3d reads as it is is copied unchanged).

    Returns
    -------
    list of str
        The repairs made (see the module docstring); empty for a clean MIPS file and
        for a file copied unchanged.
    """
    src = str(src)
    p = plan(src)
    with atomic_path(dst, suffix=".c3d") as tmp, open(tmp, "wb") as fh:
        if p is None:
            with open(src, "rb") as s:
                while chunk := s.read(_CHUNK):
                    fh.write(chunk)
            return []
        _write(src, p, fh)
    return list(p.repairs)


@contextmanager
def transcoded(path) -> Iterator[str]:
    """The path of a file ezc3d reads for ``path``: ``path`` itself, or a temporary transcoded copy.

    For a copy, warns (:class:`~mocapflow.io._common.FormatWarning`) with the repairs
    made, if any, and turns a :class:`~mocapflow.errors.FormatError` raised about the
    copy inside the ``with`` block into one about ``path`` (at the source's byte).

    Parameters
    ----------
    path : str or pathlib.Path
        A local C3D file.

    Yields
    ------
    str
        The path to give ezc3d.

    Raises
    ------
    FormatError
        For a file that is not C3D or cannot be transcoded (at the byte of the source).

    Examples
    --------
    >>> with transcoded("Eb015si.c3d") as readable:      # doctest: +SKIP
    ...     core = ezc3d.ezc3d.c3d(readable)
    """
    path = str(path)
    p = plan(path)
    if p is None:
        yield path
        return
    if p.repairs:
        warnings.warn(FormatWarning(f"{path}: repaired as BTK/Mokka reads it: " + "; ".join(p.repairs)),
                      stacklevel=3)
    with tempfile.TemporaryDirectory(prefix="mocapflow-c3d-") as folder:
        copy = str(Path(folder) / Path(path).name)
        with open(copy, "wb") as fh:
            _write(path, p, fh)
        try:
            yield copy
        except FormatError as exc:
            if exc.path != copy:
                raise
            what = "byte-swapped from SGI/MIPS order" if p.processor == "MIPS" else "with its parameters repaired"
            raise FormatError(f"{exc.message.replace(copy, path)} (in the file {what})", path,
                              offset=p.source_offset(exc.offset)) from None

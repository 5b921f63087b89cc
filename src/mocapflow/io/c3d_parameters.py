"""The parameter section of a C3D file as a list of entries: read tolerantly, written cleanly.

A C3D parameter section is a chain of entries, each pointing to the next with a
16-bit offset. :func:`read_section` walks the chain into :class:`Group` and
:class:`Parameter` objects (numbers decoded from the file's processor: Intel and
DEC little-endian, SGI/MIPS big-endian, DEC floats as VAX F-floats) and tolerates
what BTK/Mokka's reader (``Code/IO/btkC3DFileIO.cpp``) tolerates, recording each
repair in words:

- a parameter whose values end exactly where the next entry begins has lost its
  description-length byte (OptiTrack's POINT:LABELS, BTKData ``others/mocap36.c3d``):
  read with an empty description;
- a parameter whose values overrun the next entry cannot be decoded (BTK keeps it
  without values): dropped;
- unused bytes between an entry and the next (ezc3d 1.7 refuses them as "format is
  not standard"): skipped, as the offsets say;
- a description of 128 to 255 bytes that fits its entry (c3d.org sample22,
  BKINtechnologies' TRIAL:SESSION; ezc3d reads the length byte signed and refuses
  it): read, and written back cut to 127 bytes;
- a next-entry offset that points into the data section (c3d.org sample02's SGI
  files, whose last offset is stored in the other byte order): the section ends
  with that entry, as BTK stops there ("The next parameter is pointing in the Data
  section").

Parameters of a group id that no group has are dropped, as BTK drops them (a note,
not a repair: ezc3d reads them into a group without a name). Everything else that
is broken in the chain (a group id of 0 or -128, names
that are not printable ASCII, unknown value types, more than 7 dimensions, text
without dimensions, descriptions that overrun their entry, entries cut by the end of
the file) is a :class:`~mocapflow.errors.FormatError` at the byte, as in
:func:`mocapflow.io.c3d._walk_parameters`. :func:`write_section` writes entries
back as a standard section that ezc3d reads: exact offsets, the last entry's offset
0, whole 512-byte blocks, in Intel or DEC order.

Why by hand: no library on PyPI gives a C3D parameter section as entries that can
be written back. ezc3d 1.7 refuses SGI/MIPS files and sections with the quirks above
outright; the ``c3d`` package (py-c3d) reads MIPS but raises on the missing byte;
BTK has no Python 3 binding on PyPI.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

from mocapflow.errors import FormatError

__all__ = ["PROCESSORS", "Group", "Parameter", "Section", "read_section", "write_section", "decode_numbers",
           "encode_numbers", "find", "MAX_SECTION_BYTES"]

#: The C3D processor types by their code in the parameter section's header (byte 4).
PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}
_CODES = {name: code for code, name in PROCESSORS.items()}
#: The largest parameter section read (bytes): 255 blocks of 512 and the values overflowing them.
MAX_SECTION_BYTES = 512 * 255 + 65536  # as c3d._walk_parameters: 255 blocks, and values overflowing them
_NUMPY = {1: "i1", 2: "i2", 4: "f4"}


def decode_numbers(b: bytes, type_: int, processor: str) -> np.ndarray:
    """Numbers stored as ``type_`` (1 int8, 2 int16, 4 float32) by ``processor``.

    Parameters
    ----------
    b : bytes
        ``abs(type_) * n`` bytes.
    type_ : int
        The C3D value type.
    processor : str
        ``"Intel"``, ``"DEC"`` or ``"MIPS"``.

    Returns
    -------
    numpy.ndarray
        Shape ``(n,)``, int8, int16 or float32 (DEC F-floats converted to IEEE:
        swap the two 16-bit halves, divide by 4).
    """
    if processor == "DEC" and type_ == 4:
        halves = np.frombuffer(b, dtype="<u2").reshape(-1, 2)[:, ::-1].copy()
        return halves.view("<f4").reshape(-1) / np.float32(4.0)
    order = ">" if processor == "MIPS" else "<"
    return np.frombuffer(b, dtype=order + _NUMPY[type_]).astype(_NUMPY[type_])


def encode_numbers(values, type_: int, processor: str) -> bytes:
    """Inverse of :func:`decode_numbers`: ``values`` (any shape, cast to the type) as bytes.

    Parameters
    ----------
    values : array_like
        The values.
    type_ : int
        The C3D parameter type: 1 (bytes), 2 (int16) or 4 (float32).
    processor : {"INTEL", "DEC", "MIPS"}
        The file's processor type (byte order, DEC floats).

    Returns
    -------
    bytes
    """
    arr = np.asarray(values).reshape(-1).astype(_NUMPY[type_])
    if processor == "DEC" and type_ == 4:
        ieee = (arr * np.float32(4.0)).astype("<f4")
        return ieee.view("<u2").reshape(-1, 2)[:, ::-1].tobytes()
    order = ">" if processor == "MIPS" else "<"
    return arr.astype(order + _NUMPY[type_]).tobytes()


@dataclass
class Group:
    """A group entry: ``id`` (1-127), name, lock flag, description bytes."""

    id: int
    name: str
    locked: bool = False
    description: bytes = b""


@dataclass
class Parameter:
    """A parameter entry of group ``group_id``.

    ``values`` holds the decoded numbers (``(prod(dims),)`` int8, int16 or float32)
    or, for text (``type == -1``), the raw characters (``prod(dims)`` bytes, the
    first dimension the string length).
    """

    group_id: int
    name: str
    type: int
    dims: tuple
    values: object
    locked: bool = False
    description: bytes = b""

    @property
    def count(self) -> int:
        """Number of values (characters for text): the product of ``dims``, 1 for a scalar."""
        return int(np.prod(self.dims)) if self.dims else 1


@dataclass
class Section:
    """The entries of a parameter section in file order, and what reading it changed.

    ``repairs`` are what ezc3d 1.7 refuses; ``notes`` what it reads but the entries
    leave out.
    """

    entries: list = field(default_factory=list)
    repairs: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    end: int = 4  # bytes of the section that the chain covers, from its first byte


def find(section: Section, group: str, name: str):
    """The parameter ``group:name`` (names in their exact case, as ezc3d looks them up), or None.

    Parameters
    ----------
    section : Section
        The parsed parameter section.
    group, name : str
        The group's and the parameter's names.

    Returns
    -------
    Parameter or None
    """
    ids = [g.id for g in section.entries if isinstance(g, Group) and g.name == group]
    for e in section.entries:
        if isinstance(e, Parameter) and e.group_id in ids and e.name == name:
            return e
    return None


def _name(sec: bytes, at: int, n: int, path: str, base: int) -> str:
    raw = sec[at:at + n]
    try:
        name = raw.decode("ascii")
    except UnicodeDecodeError:
        name = ""
    if len(raw) < n or not name.strip() or any(ord(ch) < 32 or ord(ch) > 126 for ch in name):
        raise FormatError(f"parameter name {raw!r} is not printable ASCII (corrupt parameter section)", path,
                          offset=base + at)
    return name


def read_section(sec: bytes, processor: str, path: str, base: int, at_eof: bool,
                 data_from: int | None = None) -> Section:
    """Walk a parameter section into entries, with BTK's repairs (see the module docstring).

    Parameters
    ----------
    sec : bytes
        The section from its first byte (the 4-byte block header), at most
        :data:`MAX_SECTION_BYTES`.
    processor : str
        ``"Intel"``, ``"DEC"`` or ``"MIPS"``: how numbers are stored.
    path : str
        The file, for errors.
    base : int
        Byte offset of ``sec`` in the file, for errors.
    at_eof : bool
        Whether ``sec`` reaches the end of the file (else the chain may go on past it).
    data_from : int, optional
        Byte offset in the file of the data section (the header's data block): an
        entry whose next-entry offset points there or beyond ends the section.

    Returns
    -------
    Section
        Its ``repairs`` list each repair as ``"POINT:LABELS has no description-length
        byte ..."``.

    Raises
    ------
    FormatError
        At the byte where the chain is broken beyond what BTK reads.
    """
    order = ">" if processor == "MIPS" else "<"
    out = Section()
    names: dict[int, str] = {}
    notes: list[tuple[int, str, str]] = []  # (group id, parameter, what was repaired), worded at the end
    gaps = 0
    long_desc: list[str] = []  # entries whose description is longer than 127 bytes
    into_data = None  # (entry, byte) when the chain points into the data section
    pos = 4

    def cut(at: int) -> FormatError:
        return FormatError("the file ends inside the parameter section (truncated file?)", path, offset=base + at)

    while True:  # each entry moves pos forward by at least 4 bytes, and sec is finite
        if pos + 2 > len(sec):
            if at_eof:
                raise cut(pos)
            break
        nchar, gid = struct.unpack("bb", sec[pos:pos + 2])
        if nchar == 0:
            break
        if gid in (0, -128):  # -128: no parameter can name it (ids are signed bytes)
            raise FormatError(f"corrupt parameter section: an entry has group id {gid}", path, offset=base + pos + 1)
        name = _name(sec, pos + 2, abs(nchar), path, base)
        off_pos = pos + 2 + abs(nchar)
        if off_pos + 2 > len(sec):
            raise cut(off_pos)
        off = struct.unpack(order + "H", sec[off_pos:off_pos + 2])[0]  # unsigned, as BTK and ezc3d read it
        nxt = off_pos + off if off else None
        if gid < 0:
            if off_pos + 3 > len(sec):
                raise cut(off_pos)
            dlen = sec[off_pos + 2]
            end = off_pos + 3 + dlen
            if nxt is not None and end > nxt:
                raise FormatError(f"corrupt parameter section: group {name!r} has a description of {dlen} bytes "
                                  "that does not fit its entry", path, offset=base + off_pos + 2)
            if end > len(sec):
                raise cut(off_pos)
            names[-gid] = name
            if dlen > 127:
                long_desc.append(f"group {name}")
            out.entries.append(Group(-gid, name, nchar < 0, bytes(sec[off_pos + 3:end])))
        else:
            if off_pos + 4 > len(sec):
                raise cut(off_pos)
            ptype = struct.unpack("b", sec[off_pos + 2:off_pos + 3])[0]
            ndim = sec[off_pos + 3]
            if ptype not in (-1, 1, 2, 4):
                raise FormatError(f"parameter {name!r} has unknown type {ptype}", path, offset=base + off_pos + 2)
            if ndim > 7:
                raise FormatError(f"parameter {name!r} has {ndim} dimensions (at most 7)", path,
                                  offset=base + off_pos + 3)
            if ptype == -1 and ndim == 0:
                raise FormatError(f"corrupt parameter section: character parameter {name!r} has no dimensions",
                                  path, offset=base + off_pos + 3)
            at = off_pos + 4 + ndim
            if at > len(sec):
                raise cut(off_pos)
            dims = tuple(sec[off_pos + 4:at])
            vend = at + abs(ptype) * (int(np.prod(dims)) if ndim else 1)
            if nxt is not None and vend > nxt:
                notes.append((gid, name, f"({'x'.join(map(str, dims))} values of {abs(ptype)} bytes) overruns the "
                                         "next entry: dropped (BTK reads it without values)"))
                pos = nxt
                continue
            if vend > len(sec):
                raise cut(off_pos)
            values = bytes(sec[at:vend]) if ptype == -1 else decode_numbers(sec[at:vend], ptype, processor)
            if nxt is not None and vend == nxt:
                notes.append((gid, name, "has no description-length byte (its values end where the next entry "
                                         "begins): read without a description, as BTK does"))
                desc, end = b"", vend
            else:
                if vend + 1 > len(sec):
                    raise cut(vend)
                dlen = sec[vend]
                end = vend + 1 + dlen
                if nxt is not None and end > nxt:
                    raise FormatError(f"corrupt parameter section: parameter {name!r} has a description of {dlen} "
                                      "bytes that does not fit its entry", path, offset=base + vend)
                if end > len(sec):
                    raise cut(vend)
                desc = bytes(sec[vend + 1:end])
                if dlen > 127:
                    long_desc.append(f"parameter {names.get(gid, f'(group {gid})')}:{name}")
            out.entries.append(Parameter(gid, name, ptype, dims, values, nchar < 0, desc))
        out.end = end
        if nxt is None:
            break
        if data_from is not None and base + nxt >= data_from:  # BTK stops there
            into_data = (name, base + nxt)
            break
        gaps += nxt > end
        pos = nxt
    out.repairs = [f"parameter {names.get(g, f'(group {g})')}:{n} {what}" for g, n, what in notes]
    if gaps:
        out.repairs.append(f"{gaps} parameter entries are followed by unused bytes (ezc3d refuses them): skipped")
    if long_desc:
        has = "has a description" if len(long_desc) == 1 else "have descriptions"
        out.repairs.append(f"{', '.join(long_desc)} {has} of more than 127 bytes (ezc3d reads the length as "
                           "negative): cut to 127 bytes")
    if into_data is not None:
        out.repairs.append(f"the entry {into_data[0]!r} points to byte {into_data[1]}, inside the data section (from "
                           f"byte {data_from}): the parameter section ends there, as BTK reads it")
    orphans = sorted({e.name for e in out.entries if isinstance(e, Parameter) and e.group_id not in names})
    if orphans:  # ezc3d reads them into a group without name: no repair, but no group to write them in
        out.entries = [e for e in out.entries if not (isinstance(e, Parameter) and e.group_id not in names)]
        out.notes.append(f"parameters {', '.join(orphans)} belong to no group: dropped, as BTK drops them")
    return out


def _entry_bytes(e, processor: str) -> tuple[bytes, bytes]:
    """(the bytes before the offset word, the bytes after it) of one entry."""
    name = e.name.encode("ascii")
    nchar = -len(name) if e.locked else len(name)
    desc = e.description[:127]  # (ezc3d reads the length byte signed)
    if isinstance(e, Group):
        return struct.pack("bb", nchar, -e.id) + name, bytes([len(desc)]) + desc
    if e.type == -1:
        payload = bytes(e.values)
    else:
        payload = encode_numbers(e.values, e.type, processor)
    body = struct.pack("bB", e.type, len(e.dims)) + bytes(e.dims) + payload
    return struct.pack("bb", nchar, e.group_id) + name, body + bytes([len(desc)]) + desc


def write_section(entries: list, processor: str) -> bytes:
    """A standard parameter section holding ``entries``, in whole 512-byte blocks.

    Parameters
    ----------
    entries : list of Group and Parameter
        In the order to write. Names of at most 127 ASCII characters, values
        matching ``dims``; descriptions past 127 bytes are cut there.
    processor : str
        ``"Intel"`` or ``"DEC"`` (the processor byte and how numbers are written).

    Returns
    -------
    bytes
        ``1, 0x50, blocks, processor`` then the entries, each offset pointing exactly
        to the next and the last one's offset 0, zero padded.

    Raises
    ------
    FormatError
        When the entries need more than 255 blocks.
    """
    code = _CODES[processor]
    order = ">" if processor == "MIPS" else "<"
    parts = []
    for k, e in enumerate(entries):
        head, tail = _entry_bytes(e, processor)
        off = 0 if k == len(entries) - 1 else 2 + len(tail)
        parts.append(head + struct.pack(order + "H", off) + tail)
    body = b"".join(parts)
    blocks = max(1, -(-(4 + len(body) + 1) // 512))
    if blocks > 255:
        raise FormatError(f"the parameter section would need {blocks} blocks (at most 255)")
    out = bytes([1, 0x50, blocks, code]) + body
    return out + b"\x00" * (512 * blocks - len(out))

"""The byte layout of a compressed motion (``.mfc``): framing, checksum, header and integer stream.

A stream of version 3 (:data:`VERSION`, written) or 2 is, in order (integers little-endian)::

    offset  size  field
    0       4     magic  b"MFMC"
    4       1     format version, 3 (or 2)
    5       4     CRC-32 (zlib.crc32) of the body, every byte that follows
    9       ...   body: raw LZMA2 (no container; preset 9e, 1 MiB window, lc 1, lp 0, pb 0) of
                  the binary header (:func:`header_bytes`) followed by the integer stream

The header is a sequence of LEB128 varints (signed ones zig-zag mapped), UTF-8 names behind
their length, and reals written exactly as their shortest decimal (``zigzag(m)·32 + e + 16``
for ``m·10^e``; 31 and the 8 IEEE bytes when there is none): one LZMA2 stream for header and
payload costs less than two, and the names and the skeleton compress with the samples. Version 3
differs from version 2 in four fields only: a name is its namespace when it changes, then its index
in the table of well-known joint names (:mod:`mocapflow.io.codec_names`) or its text; a joint whose
channels are the usual BVH layout (its rotations in its Euler order, after the three positions or
not) has one code for them; the rate may be written as its frame time, negated (``_rate_bytes``);
step exponents are written less :data:`STEP_BASE`. Version 2 streams are still read, and
version 1 streams (a 17-byte prefix with both lengths, a DEFLATE JSON header, a separate LZMA2
payload).

The integer stream holds ``tracks x 3 x n`` quantised values (which tracks, in which
order, is fixed by :mod:`mocapflow.io.codec`; the counts follow from the header)
in two parts: a significance map, one bit per (track, sample) in that order saying
whether any of the sample's three values is non-zero (``numpy.packbits``, most
significant bit first, zero padding), then the values of the significant samples only,
every x, then every y, then every z, each zig-zag mapped (``0, -1, 1, -2 … → 0, 1, 2,
3 …``) and written as an unsigned LEB128 varint (7 bits a byte, high bit set on all
bytes but a value's last). Most residuals of a smooth clip are zero on the finest levels;
the map keeps them out of the values (measured 4-6 % smaller than varints of every value).

Every corruption is caught before any value is used: a wrong magic or version and any
flipped, missing or added byte (the CRC covers the whole body) raise :class:`FormatError`
with the byte offset; so do a header that is not what the decoder expects (cut, a code out
of range, then every field checked in one place, :func:`check_header`), a body whose LZMA2
stream does not end or has bytes after its end, and a payload that holds more or fewer values
than the header announces, set padding bits, or a significant sample whose values are all
zero. The body is inflated with size limits (:data:`HEADER_LIMIT`, then one derived from the
header), so a forged stream cannot make the decoder allocate without bound.

Standard-library codecs only (lzma, zlib for the CRC and version 1): every Python has them.
"""

from __future__ import annotations

import json
import lzma
import math
import struct
import zlib

import numpy as np
from numpy.typing import NDArray

from mocapflow.errors import FormatError, ParameterError
from mocapflow.io import codec_names as _names

__all__ = ["MAGIC", "VERSION", "VERSIONS", "PREFIX", "PREFIX_V1", "HEADER_LIMIT", "CHANNELS", "ORDERS", "CODEC_NAME",
           "GRID", "STEP_EXPONENTS", "STEP_BASE", "MAX_TRACK_SAMPLES", "pack", "unpack", "read_header", "check_header",
           "header_bytes", "parse_header", "zigzag_varint", "varint_zigzag", "encode_values", "decode_values", "sniff"]

#: The four bytes a ``.mfc`` stream starts with.
MAGIC = b"MFMC"
#: The version of the stream written (see :data:`VERSIONS` for those read).
VERSION = 3
VERSIONS = (1, 2, 3)
"""The versions this module reads (it writes :data:`VERSION`)."""
PREFIX = struct.Struct("<4sBI")
"""Versions 2 and 3: magic, version, CRC-32 of the body (everything after the prefix)."""
PREFIX_V1 = struct.Struct("<4sBIII")
"""Version 1: magic, version, header length, payload length, CRC-32."""
HEADER_LIMIT = 1 << 24
"""Largest binary header (bytes inflated) a version-2 or -3 stream may have: names of 16 MiB are not a motion."""
CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
"""Channel names a binary header stores as one byte (others as text)."""
ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
"""Intrinsic Euler orders, by their one-byte code in a binary header."""
#: The codec's name, written in the stream's header.
CODEC_NAME = "mocapflow-motion"
GRID = 16
"""Quantisation steps are ``2^(-k/GRID)``; the header stores the integers ``k``."""
STEP_EXPONENTS = (-1024, 4096)
"""The range of ``k`` (steps from 2^64 down to 2^-256): the encoder clips to it, the decoder refuses the rest."""
STEP_BASE = 128
"""Version 3 writes each step exponent ``k`` as ``k - STEP_BASE`` (steps near 2^-8: one byte, not two)."""
MAX_TRACK_SAMPLES = 2 * 10 ** 8
"""The decoder refuses a header announcing more (tracks x frames; an hour of 100 joints at 120 Hz is
4.3e7): a forged stream of a few kB that inflates to zeros cannot make it allocate without bound."""
_FILTERS = [{"id": lzma.FILTER_LZMA2, "preset": 9 | lzma.PRESET_EXTREME, "dict_size": 1 << 20}]
"""LZMA2 at its strongest preset but a 1 MiB window (part of the format: the decoder uses the same
filter chain); encoding then needs tens of MB of memory, not preset 9's 674 MiB."""
_FILTERS_V2 = [{"id": lzma.FILTER_LZMA2, "preset": 9 | lzma.PRESET_EXTREME, "dict_size": 1 << 20,
                "lc": 1, "lp": 0, "pb": 0}]
"""Versions 2 and 3: one literal context bit and no position bits (measured 0.5-4 % smaller on the bench clips)."""


def sniff(head: bytes) -> bool:
    """True when ``head`` starts like a compressed motion stream.

    Parameters
    ----------
    head : bytes
        A file's or stream's first bytes (4 or more to match :data:`MAGIC`).

    Returns
    -------
    bool
    """
    return bytes(head[:4]) == MAGIC


def zigzag_varint(values: NDArray) -> bytes:
    """Zig-zag + LEB128 bytes of an integer array (any shape, flattened), vectorised.

    Parameters
    ----------
    values : array_like of int
        Any shape, read in C order; each within ``(-2**62, 2**62)``.

    Returns
    -------
    bytes
        One varint of 1-9 bytes per value.

    Raises
    ------
    ParameterError
        For a value that does not fit 63 bits (a tolerance too small for the data).
    """
    v = np.asarray(values, dtype=np.int64).reshape(-1)
    if v.size and (int(v.max()) >= 2 ** 62 or int(v.min()) <= -2 ** 62):
        raise ParameterError("a quantised value does not fit 63 bits: the tolerance is too small for these data")
    u = ((v << 1) ^ (v >> 63)).astype(np.uint64)
    # bytes per value: 1 + number of extra 7-bit groups
    nbytes = np.ones(u.shape, dtype=np.int64)
    rest = u >> np.uint64(7)
    while rest.any():
        nz = rest != 0
        nbytes += nz
        rest = rest >> np.uint64(7)
    total = int(nbytes.sum())
    out = np.empty(total, dtype=np.uint8)
    starts = np.concatenate([[0], np.cumsum(nbytes)[:-1]]).astype(np.int64)
    cur = u.copy()
    for k in range(int(nbytes.max()) if nbytes.size else 0):
        live = nbytes > k
        idx = starts[live] + k
        chunk = (cur[live] & np.uint64(0x7F)).astype(np.uint8)
        more = nbytes[live] > k + 1
        out[idx] = chunk | (more.astype(np.uint8) << 7)
        cur[live] = cur[live] >> np.uint64(7)
    return out.tobytes()


def varint_zigzag(data: bytes, count: int, offset: int = 0) -> NDArray[np.int64]:
    """Read exactly ``count`` values written by :func:`zigzag_varint`.

    Parameters
    ----------
    data : bytes
        The varints, nothing before or after them.
    count : int
        The number of values the header announces.
    offset : int, default 0
        The byte offset a :class:`FormatError` names.

    Returns
    -------
    ndarray of int64, shape (count,)

    Raises
    ------
    FormatError
        For more or fewer values than ``count``, a last value cut short, or a value longer than 63 bits.
    """
    b = np.frombuffer(data, dtype=np.uint8)
    last = (b & 0x80) == 0
    n = int(np.count_nonzero(last))
    if n != count or (b.size and not last[-1]):
        raise FormatError(f"corrupt payload: {n} values where the header announces {count}", offset=offset)
    if count == 0:
        return np.zeros(0, dtype=np.int64)
    ends = np.flatnonzero(last)
    starts = np.concatenate([[0], ends[:-1] + 1])
    length = ends - starts + 1
    if int(length.max()) > 9:
        raise FormatError("corrupt payload: a value longer than 63 bits", offset=offset)
    shift = (np.arange(b.size) - np.repeat(starts, length)) * 7
    parts = (b & 0x7F).astype(np.uint64) << shift.astype(np.uint64)
    u = np.bitwise_or.reduceat(parts, starts).astype(np.int64)
    return (u >> 1) ^ -(u & 1)


def encode_values(values: NDArray) -> bytes:
    """The integer stream of ``values``: significance bits, then the non-zero samples' values.

    Parameters
    ----------
    values : array_like of int, shape (tracks, 3, n)
        The quantised residuals, three components for each track and sample.

    Returns
    -------
    bytes
        The significance map (``ceil(tracks * n / 8)`` bytes), then the varints of :func:`zigzag_varint`.

    Raises
    ------
    ParameterError
        For a value that does not fit 63 bits.
    """
    a = np.asarray(values, dtype=np.int64)
    nz = np.any(a != 0, axis=1)                       # (tracks, n): a sample with any non-zero component
    rest = a.transpose(1, 0, 2)[:, nz]               # (3, K): x of every such sample, then y, then z
    return np.packbits(nz.reshape(-1)).tobytes() + zigzag_varint(rest)


def decode_values(raw: bytes, tracks: int, n: int, offset: int = 0) -> NDArray[np.int64]:
    """Invert :func:`encode_values` for ``tracks`` tracks of ``n`` samples.

    Parameters
    ----------
    raw : bytes
        The integer stream, inflated.
    tracks, n : int
        The tracks and the samples of each, from the header.
    offset : int, default 0
        The byte offset a :class:`FormatError` names.

    Returns
    -------
    ndarray of int64, shape (tracks, 3, n)

    Raises
    ------
    FormatError
        For a map shorter than ``tracks * n`` bits, set padding bits, a significant sample of zeros, or
        more or fewer values than the map marks.
    """
    nbits = tracks * n
    nb = (nbits + 7) // 8
    if len(raw) < nb:
        raise FormatError(f"corrupt payload: {len(raw)} bytes, the significance map alone needs {nb}", offset=offset)
    bits = np.unpackbits(np.frombuffer(raw[:nb], dtype=np.uint8))
    if bits[nbits:].any():
        raise FormatError("corrupt payload: padding bits of the significance map are set", offset=offset)
    nz = bits[:nbits].astype(bool).reshape(tracks, n)
    k = int(nz.sum())
    rest = varint_zigzag(raw[nb:], 3 * k, offset).reshape(3, k)
    if k and not np.any(rest != 0, axis=0).all():
        raise FormatError("corrupt payload: a sample marked non-zero holds zeros", offset=offset)
    out = np.zeros((3, tracks, n), dtype=np.int64)
    out[:, nz] = rest
    return out.transpose(1, 0, 2)


def pack(header: dict, values: NDArray) -> bytes:
    """The stream (version :data:`VERSION`) of a header and integer values: the binary header and the
    integer stream through one LZMA2 stream, behind the prefix.

    Parameters
    ----------
    header : dict
        The fields of :func:`check_header`.
    values : array_like of int, shape (tracks, 3, n)
        The quantised residuals (:func:`encode_values`).

    Returns
    -------
    bytes

    Raises
    ------
    ParameterError
        For a negative count in ``header`` or a value that does not fit 63 bits.
    """
    body = lzma.compress(header_bytes(header) + encode_values(values), format=lzma.FORMAT_RAW,
                         filters=_FILTERS_V2)
    return PREFIX.pack(MAGIC, VERSION, zlib.crc32(body)) + body


# ---------------------------------------------------------------- the binary header (versions 2 and 3)
def _uvarint(v: int) -> bytes:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ParameterError(f"a header field must be a non-negative integer here; got {v!r}")
    out = bytearray()
    while True:
        b, v = v & 0x7F, v >> 7
        out.append(b | (0x80 if v else 0))
        if not v:
            return bytes(out)


def _svarint(v: int) -> bytes:
    return _uvarint(2 * v if isinstance(v, int) and v >= 0 else -2 * v - 1)


def _text(v: str) -> bytes:
    b = v.encode("utf-8")
    return _uvarint(len(b)) + b


def _decimal(x: float) -> tuple[int, int] | None:
    """``(m, e)`` with ``float(f"{m}e{e}") == x`` from the shortest repr, or None (-0.0, no short form)."""
    if not math.isfinite(x):
        return None
    if x == 0.0:
        return (0, 0) if math.copysign(1.0, x) > 0 else None
    digits = repr(float(x)).lower()
    mant, _, exp = digits.partition("e")
    whole, _, frac = mant.partition(".")
    m, e = int(whole + frac), int(exp or 0) - len(frac)
    while m and m % 10 == 0:
        m, e = m // 10, e + 1
    return (m, e) if -16 <= e < 15 and abs(m) < 1 << 53 and float(f"{m}e{e}") == x else None


def _real_bytes(x: float) -> bytes:
    """A float64, exactly: its shortest decimal as ``zigzag(m)·32 + e + 16`` (2.40183: 4 bytes, 0: 1),
    or 31 and the 8 IEEE bytes."""
    d = _decimal(x)
    if d is None:
        return _uvarint(31) + struct.pack("<d", x)
    m, e = d
    return _uvarint((2 * m if m >= 0 else -2 * m - 1) * 32 + e + 16)


def _rate_bytes(rate: float) -> bytes:
    """Version 3's rate: the rate (Hz) as a real, or when shorter its frame time (s) negated, a short
    decimal whose inverse is the rate exactly (a BVH's ``Frame Time: 0.0417083``: 4 bytes, not 9)."""
    best = _real_bytes(rate)
    if rate > 0 and math.isfinite(rate):
        for digits in range(1, 17):
            period = float(f"{1.0 / rate:.{digits}g}")
            if period > 0 and 1.0 / period == rate:
                return min(best, _real_bytes(-period), key=len)
    return best


def _default_channels(order: str, position: bool) -> list[str]:
    """The channels of a joint in the usual BVH layout: its rotations in its Euler order, after the
    three positions when it has them."""
    return (list(CHANNELS[:3]) if position else []) + [f"{axis}rotation" for axis in order]


class _Names:
    """Joint and end-site names of a version-3 header: the namespace (up to the last colon) written
    when it changes, then the rest as its index in :data:`~mocapflow.io.codec_names.NAMES` or as text."""

    def __init__(self):
        self.space = ""

    def write(self, name: str) -> bytes:
        cut = name.rfind(":") + 1
        space, rest = name[:cut], name[cut:]
        out = b"\x00" if space == self.space else _uvarint(1 + len(space.encode("utf-8"))) + space.encode("utf-8")
        self.space = space
        i = _names.INDEX.get(rest)
        return out + (_uvarint(2 * i + 1) if i is not None else _uvarint(2 * len(rest.encode("utf-8"))) +
                      rest.encode("utf-8"))

    def read(self, r: "_Reader") -> str:
        size = r.count("a namespace's length", len(r.data) - r.pos + 1)
        if size:
            self.space = r.utf8(size - 1)
        t = r.uvarint()
        if t & 1:
            if t >> 1 >= len(_names.NAMES):
                raise _Bad(f"name code {t >> 1} is not in the table of {len(_names.NAMES)} names")
            return self.space + _names.NAMES[t >> 1]
        if t >> 1 > len(r.data) - r.pos:
            raise _Bad("a name runs past the header")
        return self.space + r.utf8(t >> 1)


def header_bytes(h: dict, version: int = VERSION) -> bytes:
    """The binary header of version 2 or 3: varints, exact decimal reals, names (``docs/codec.md``).

    Version 3 writes well-known names and repeated namespaces as numbers and the usual channel layouts
    as one code per joint; version 2 writes every name and channel in full.

    Parameters
    ----------
    h : dict
        The fields of :func:`check_header`.
    version : {3, 2}
        The stream version to write the header for.

    Returns
    -------
    bytes
        Uncompressed; :func:`parse_header` reads it back.

    Raises
    ------
    ParameterError
        For a count or index in ``h`` that is negative.
    """
    sk = h["skeleton"]
    j = len(sk["names"])
    name = _Names().write if version >= 3 else _text
    out = [_text(h.get("name", "")), _rate_bytes(h["rate"]) if version >= 3 else _real_bytes(h["rate"]),
           _real_bytes(h["start"]),
           bytes([(None, "x", "y", "z").index(h.get("up_axis"))]), _uvarint(h["n_frames"]),
           _real_bytes(h["tolerance"]), _real_bytes(h["max_error"]), _text(sk["unit"]), _uvarint(j)]
    for i in range(j):
        out.append(name(sk["names"][i]) + _uvarint(i - sk["parents"][i]) + bytes([ORDERS.index(sk["orders"][i])]))
        out += [_real_bytes(v) for v in sk["offsets"][i]]
    chans = sk["channels"]
    out.append(_uvarint(1 if chans else 0))
    for i, c in enumerate(chans):
        layout = [_default_channels(sk["orders"][i], p) for p in (False, True)] if version >= 3 else []
        if list(c) in layout:
            out.append(_uvarint(layout.index(list(c))))
            continue
        out.append(_uvarint(len(c) + (2 if version >= 3 else 0)))
        out += [bytes([CHANNELS.index(x)]) if x in CHANNELS else bytes([255]) + _text(x) for x in c]
    out.append(_uvarint(len(sk["end_sites"])))
    for parent, offset, site in sk["end_sites"]:
        out.append(_uvarint(parent) + name(site))
        out += [_real_bytes(v) for v in offset]
    tj = h["translations"]
    out.append(_uvarint(len(tj)) + b"".join(_uvarint(t) for t in tj))
    base = STEP_BASE if version >= 3 else 0
    out += [_svarint(k - base) for k in h["steps"]["rotation"]] + [_svarint(k - base) for k in h["steps"]["translation"]]
    for key in ("rotation", "translation"):
        runs = h["gaps"].get(key, [])
        out.append(_uvarint(len(runs)) + b"".join(_uvarint(a) + _uvarint(b) + _uvarint(c) for a, b, c in runs))
    return b"".join(out)


class _Reader:
    """Reads the fields of a binary header; running off its end is a :class:`_Bad`."""

    def __init__(self, data: bytes):
        self.data, self.pos = data, 0

    def byte(self) -> int:
        if self.pos >= len(self.data):
            raise _Bad("the header ends early")
        self.pos += 1
        return self.data[self.pos - 1]

    def uvarint(self) -> int:
        v = shift = 0
        while True:
            b = self.byte()
            v |= (b & 0x7F) << shift
            if not b & 0x80:
                return v
            shift += 7
            if shift > 63:
                raise _Bad("a header number longer than 64 bits")

    def svarint(self) -> int:
        u = self.uvarint()
        return u >> 1 if not u & 1 else -(u >> 1) - 1

    def count(self, what: str, limit: int = HEADER_LIMIT) -> int:
        v = self.uvarint()
        if v > limit:
            raise _Bad(f"{what} ({v}) is more than the header holds")
        return v

    def text(self) -> str:
        return self.utf8(self.count("a name's length", len(self.data) - self.pos))

    def utf8(self, size: int) -> str:
        if size > len(self.data) - self.pos:
            raise _Bad("a name runs past the header")
        self.pos += size
        try:
            return self.data[self.pos - size:self.pos].decode("utf-8")
        except UnicodeDecodeError:
            raise _Bad("a name is not UTF-8") from None

    def real(self) -> float:
        t = self.uvarint()
        if t % 32 == 31:
            if t != 31 or self.pos + 8 > len(self.data):
                raise _Bad("a real number is cut or malformed")
            self.pos += 8
            return struct.unpack_from("<d", self.data, self.pos - 8)[0]
        u = t // 32
        m = u >> 1 if not u & 1 else -(u >> 1) - 1
        return float(f"{m}e{t % 32 - 16}")


def parse_header(data: bytes, version: int = VERSION) -> tuple[dict, int]:
    """The header dict of a version-2 or -3 body (the same fields as version 1) and its length in bytes.

    Parameters
    ----------
    data : bytes
        The inflated body: the binary header, then anything (the integer stream).
    version : {3, 2}
        The stream's version, from its prefix.

    Returns
    -------
    header : dict
        The fields of :func:`check_header` (not yet checked).
    size : int
        The header's length in ``data`` (bytes).

    Raises
    ------
    _Bad
        For a header that ends early or holds a code out of range (:func:`read_header` turns it into a
        :class:`FormatError`).
    """
    r = _Reader(data)
    coder = _Names()
    name = (lambda: coder.read(r)) if version >= 3 else r.text
    h = {"codec": CODEC_NAME, "grid": GRID, "name": r.text(), "rate": r.real()}
    if version >= 3 and h["rate"] < 0:     # the frame time, negated
        h["rate"] = 1.0 / -h["rate"]
    h["start"] = r.real()
    axis = r.byte()
    if axis > 3:
        raise _Bad(f"up axis code {axis} is not 0-3")
    h.update(up_axis=(None, "x", "y", "z")[axis], n_frames=r.uvarint(), tolerance=r.real(), max_error=r.real())
    sk = {"unit": r.text()}
    j = r.count("the joint count", len(data))
    names, parents, orders, offsets = [], [], [], []
    for i in range(j):
        names.append(name())
        parents.append(i - r.uvarint())
        o = r.byte()
        if o >= len(ORDERS):
            raise _Bad(f"Euler order code {o} of joint {i} is not 0-5")
        orders.append(ORDERS[o])
        offsets.append([r.real(), r.real(), r.real()])
    channels = []
    if r.uvarint():
        for i in range(j):
            count = r.count("a channel count", 66 if version >= 3 else 64)
            if version >= 3 and count < 2:
                channels.append(_default_channels(orders[i], count == 1))
                continue
            row = []
            for _ in range(count - (2 if version >= 3 else 0)):
                c = r.byte()
                row.append(CHANNELS[c] if c < len(CHANNELS) else r.text() if c == 255 else _bad(f"channel code {c}"))
            channels.append(row)
    ends = []
    for _ in range(r.count("the end-site count", len(data))):
        parent = r.uvarint()
        site = name()
        ends.append([parent, [r.real(), r.real(), r.real()], site])
    sk.update(names=names, parents=parents, offsets=offsets, orders=orders, channels=channels, end_sites=ends)
    h["skeleton"] = sk
    tj = [r.uvarint() for _ in range(r.count("the translation track count", len(data)))]
    h["translations"] = tj
    base = STEP_BASE if version >= 3 else 0
    h["steps"] = {"rotation": [base + r.svarint() for _ in range(j)], "translation": [base + r.svarint() for _ in tj]}
    h["gaps"] = {key: [[r.uvarint(), r.uvarint(), r.uvarint()] for _ in range(r.count("the gap count", len(data)))]
                 for key in ("rotation", "translation")}
    return h, r.pos


def _bad(why: str):
    raise _Bad(why)


class _Bad(Exception):
    """A header field that is not what the decoder expects (its dotted name and why)."""


def _field(h: dict, key: str, where: str = ""):
    if not isinstance(h, dict) or key not in h:
        raise _Bad(f"{where}{key} is missing")
    return h[key]


def _int(v, name: str, lo: int, hi: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo or (hi is not None and v > hi):
        span = f"{lo}..{hi}" if hi is not None else f">= {lo}"
        raise _Bad(f"{name} must be an integer {span}; got {v!r}")
    return v


def _real(v, name: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or (positive and v <= 0) or (nonnegative and v < 0):
        need = "a positive" if positive else "a non-negative" if nonnegative else "a"
        raise _Bad(f"{name} must be {need} finite number; got {v!r}")
    return float(v)


def _list(v, name: str, length: int | None = None) -> list:
    if not isinstance(v, list) or (length is not None and len(v) != length):
        raise _Bad(f"{name} must be a list" + (f" of {length}" if length is not None else "")
                   + f"; got {type(v).__name__}" + (f" of {len(v)}" if isinstance(v, list) else ""))
    return v


def _str(v, name: str) -> str:
    if not isinstance(v, str):
        raise _Bad(f"{name} must be a string; got {v!r}")
    return v


def _vector(v, name: str) -> None:
    for i, x in enumerate(_list(v, name, 3)):
        _real(x, f"{name}[{i}]")


def _skeleton(sk) -> int:
    """Check ``skeleton`` (the rules of :class:`~mocapflow.data.Skeleton`, plus finite offsets); its joints."""
    names = _list(_field(sk, "names", "skeleton."), "skeleton.names")
    j = len(names)
    for i, n in enumerate(names):
        _str(n, f"skeleton.names[{i}]")
    if j == 0 or len(set(names)) != j:
        raise _Bad(f"skeleton.names must be one or more unique names; got {j} names, {len(set(names))} distinct")
    for i, p in enumerate(_list(_field(sk, "parents", "skeleton."), "skeleton.parents", j)):
        if p != -1:
            _int(p, f"skeleton.parents[{i}] (-1 or an earlier joint)", 0, i - 1)
    for i, off in enumerate(_list(_field(sk, "offsets", "skeleton."), "skeleton.offsets", j)):
        _vector(off, f"skeleton.offsets[{i}]")
    for i, o in enumerate(_list(_field(sk, "orders", "skeleton."), "skeleton.orders", j)):
        if not isinstance(o, str) or o not in ORDERS:
            raise _Bad(f"skeleton.orders[{i}] must be an Euler order such as 'ZXY'; got {o!r}")
    channels = _list(_field(sk, "channels", "skeleton."), "skeleton.channels")
    if channels:
        for i, c in enumerate(_list(channels, "skeleton.channels", j)):
            for k, name in enumerate(_list(c, f"skeleton.channels[{i}]")):
                _str(name, f"skeleton.channels[{i}][{k}]")
    for i, e in enumerate(_list(_field(sk, "end_sites", "skeleton."), "skeleton.end_sites")):
        parent, offset, name = _list(e, f"skeleton.end_sites[{i}] ([parent, offset, name])", 3)
        _int(parent, f"skeleton.end_sites[{i}] parent joint", 0, j - 1)
        _vector(offset, f"skeleton.end_sites[{i}] offset")
        _str(name, f"skeleton.end_sites[{i}] name")
    _str(_field(sk, "unit", "skeleton."), "skeleton.unit")
    return j


def check_header(h, offset: int = PREFIX.size) -> None:
    """Check every field of a header that the decoder and :mod:`mocapflow.io.mfc` use (``docs/codec.md``).

    Parameters
    ----------
    h : dict
        A parsed header (any object: one that is not a dict is refused).
    offset : int, default PREFIX.size
        The header's byte offset in the stream, which the error names (version 1: ``PREFIX_V1.size``).

    Raises
    ------
    FormatError
        Naming the first bad field (at the header's byte offset): a missing key, a wrong type, a
        non-finite or out-of-range number (rate ≤ 0, a NaN offset, a step exponent outside
        :data:`STEP_EXPONENTS`), an end site or track on a joint that does not exist, a gap outside
        its track, or more than :data:`MAX_TRACK_SAMPLES` samples.
    """
    try:
        if not isinstance(h, dict):
            raise _Bad("not a JSON object")
        if _field(h, "codec") != CODEC_NAME:
            raise _Bad(f"codec {h['codec']!r} is not {CODEC_NAME!r}")
        _int(_field(h, "grid"), "grid", GRID, GRID)
        _str(h.get("name", ""), "name")
        if h.get("up_axis") not in (None, "x", "y", "z"):
            raise _Bad(f"up_axis must be 'x', 'y', 'z' or null; got {h['up_axis']!r}")
        rate = _real(_field(h, "rate"), "rate (Hz)", positive=True)
        if not math.isfinite(1.0 / rate):
            raise _Bad(f"rate (Hz) {rate!r} is too small: its frame time overflows")
        _real(_field(h, "start"), "start (s)")
        _real(_field(h, "tolerance"), "tolerance", positive=True)
        _real(_field(h, "max_error"), "max_error", nonnegative=True)
        if "height" in h:  # version 1 only (later readers compute it from the skeleton)
            _real(h["height"], "height", nonnegative=True)
        n = _int(_field(h, "n_frames"), "n_frames", 0)
        j = _skeleton(_field(h, "skeleton"))
        tj = _list(_field(h, "translations"), "translations")
        for i, t in enumerate(tj):
            _int(t, f"translations[{i}] (a joint)", 0, j - 1)
        if sorted(set(tj)) != tj:
            raise _Bad(f"translations must be sorted distinct joints; got {tj}")
        if (j + len(tj)) * n > MAX_TRACK_SAMPLES:
            raise _Bad(f"implausible sizes ({j} joints, {len(tj)} translation tracks, {n} frames; at most "
                       f"{MAX_TRACK_SAMPLES} track samples are decoded)")
        steps = _field(h, "steps")
        for key, count in (("rotation", j), ("translation", len(tj))):
            for i, k in enumerate(_list(_field(steps, key, "steps."), f"steps.{key}", count)):
                _int(k, f"steps.{key}[{i}] (step exponent)", *STEP_EXPONENTS)
        gaps = h.get("gaps", {})
        if not isinstance(gaps, dict) or set(gaps) - {"rotation", "translation"}:
            raise _Bad(f"gaps must map 'rotation' and 'translation' to runs; got {gaps!r:.80}")
        for key, tracks in (("rotation", set(range(j))), ("translation", set(tj))):
            for i, run in enumerate(_list(gaps.get(key, []), f"gaps.{key}")):
                jnt, start, length = _list(run, f"gaps.{key}[{i}] ([joint, first frame, length])", 3)
                _int(jnt, f"gaps.{key}[{i}] joint", 0, j - 1)
                _int(start, f"gaps.{key}[{i}] first frame", 0)
                _int(length, f"gaps.{key}[{i}] length", 1)
                if jnt not in tracks or start + length > n:
                    raise _Bad(f"gap {run} is outside the {key} tracks ({n} frames)")
    except _Bad as exc:
        raise FormatError(f"corrupt compressed motion header: {exc}", offset=offset) from None


def _frame(data) -> tuple[dict, bytes, int, object]:
    """Check the framing and CRC; return the header, what follows it and its offset, and how to
    inflate that (version 1: the raw LZMA2 payload; versions 2 and 3: the rest of the body already
    inflated, with the decompressor to go on)."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise FormatError(f"a compressed motion is bytes, got {type(data).__name__}")
    data = bytes(data)
    if len(data) < PREFIX.size:
        raise FormatError(f"truncated compressed motion: {len(data)} bytes, the fixed prefix alone has "
                          f"{PREFIX.size}", offset=len(data))
    magic, version = data[:4], data[4]
    if magic != MAGIC:
        raise FormatError(f"not a mocapflow compressed motion (magic {magic!r}, expected {MAGIC!r})", offset=0)
    if version not in VERSIONS:
        raise FormatError(f"unsupported compressed motion version {version} (this mocapflow reads "
                          f"{', '.join(map(str, VERSIONS))})", offset=4)
    if version == 1:
        return _frame_v1(data)
    body = data[PREFIX.size:]
    if zlib.crc32(body) != PREFIX.unpack_from(data)[2]:
        raise FormatError("corrupt compressed motion: checksum mismatch (a changed, missing or trailing byte; "
                          "CRC-32 of the body)", offset=5)
    dec = lzma.LZMADecompressor(format=lzma.FORMAT_RAW, filters=_FILTERS_V2)
    try:
        raw = dec.decompress(body, max_length=HEADER_LIMIT)
    except lzma.LZMAError as exc:
        raise FormatError(f"corrupt compressed motion: {exc}", offset=PREFIX.size) from None
    try:
        header, size = parse_header(raw, version)
    except _Bad as exc:
        raise FormatError(f"corrupt compressed motion header: {exc}", offset=PREFIX.size) from None
    check_header(header)
    header["version"] = version
    return header, raw[size:], PREFIX.size, dec


def _frame_v1(data: bytes) -> tuple[dict, bytes, int, None]:
    """Version 1: lengths in the prefix, a DEFLATE JSON header, then the LZMA2 payload."""
    if len(data) < PREFIX_V1.size:
        raise FormatError(f"truncated compressed motion: {len(data)} bytes, the fixed prefix alone has "
                          f"{PREFIX_V1.size}", offset=len(data))
    _, _, hlen, plen, crc = PREFIX_V1.unpack_from(data)
    end = PREFIX_V1.size + hlen + plen
    if len(data) != end:
        what = "truncated" if len(data) < end else f"{len(data) - end} bytes of trailing garbage in"
        raise FormatError(f"{what} compressed motion: the prefix announces {end} bytes, found {len(data)}",
                          offset=min(len(data), end))
    body = data[PREFIX_V1.size:]
    if zlib.crc32(body) != crc:
        raise FormatError("corrupt compressed motion: checksum mismatch (CRC-32 of header and payload)",
                          offset=13)
    try:
        text = zlib.decompress(body[:hlen], -15)
        header = json.loads(text)
    except (zlib.error, ValueError, UnicodeDecodeError) as exc:
        raise FormatError(f"corrupt compressed motion header: {exc}", offset=PREFIX_V1.size) from None
    check_header(header, PREFIX_V1.size)
    header["version"] = 1
    return header, body[hlen:], PREFIX_V1.size + hlen, None


def read_header(data) -> dict:
    """The header of a stream (framing, checksum and every field verified, samples not decoded).

    Parameters
    ----------
    data : bytes, bytearray or memoryview
        A whole stream, any version of :data:`VERSIONS`.

    Returns
    -------
    dict
        The fields of :func:`check_header`, plus ``version``.

    Raises
    ------
    FormatError
        For anything that is not an intact stream: not bytes, bad magic or version, truncated, checksum
        mismatch, a header field out of range; at its byte offset.
    """
    return _frame(data)[0]


def unpack(data, shape_of) -> tuple[dict, NDArray[np.int64]]:
    """Header and integer values of a stream, every byte checked.

    Parameters
    ----------
    data : bytes, bytearray or memoryview
        A whole stream, any version of :data:`VERSIONS`.
    shape_of : callable
        ``shape_of(header) -> (tracks, n)``: the tracks and samples the header announces (which tracks
        there are is the codec's, :mod:`mocapflow.io.codec`).

    Returns
    -------
    header : dict
        As :func:`read_header` gives it.
    values : ndarray of int64, shape (tracks, 3, n)

    Raises
    ------
    FormatError
        For anything that is not an intact stream (:func:`read_header`), a header ``shape_of`` cannot
        read, or a payload that does not hold the values it announces.
    """
    header, rest, offset, dec = _frame(data)
    try:
        tracks, n = (int(v) for v in shape_of(header))
        if tracks < 0 or n < 0:
            raise ValueError(f"negative sizes ({tracks} tracks, {n} frames)")
    except FormatError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError, ParameterError) as exc:
        raise FormatError(f"corrupt compressed motion header: {exc}", offset=offset) from None
    limit = (tracks * n + 7) // 8 + 30 * tracks * n + 1
    try:
        if dec is None:
            dec = lzma.LZMADecompressor(format=lzma.FORMAT_RAW, filters=_FILTERS)
            raw = dec.decompress(rest, max_length=limit)
        else:
            raw = rest if len(rest) >= limit or dec.eof else rest + dec.decompress(b"", max_length=limit - len(rest))
        if not dec.eof and len(raw) >= limit:
            raise FormatError(f"corrupt payload: more than {limit - 1} bytes for {tracks} x {n} samples",
                              offset=offset)
        if not dec.eof:
            raise FormatError("truncated compressed motion: the LZMA2 stream does not end", offset=len(data))
        if dec.unused_data:
            raise FormatError(f"{len(dec.unused_data)} bytes of trailing garbage after the LZMA2 stream",
                              offset=len(data) - len(dec.unused_data))
    except lzma.LZMAError as exc:
        raise FormatError(f"corrupt payload: {exc}", offset=offset) from None
    return header, decode_values(raw, tracks, n, offset)

"""The byte layout of a compressed motion (``.mfc``): framing, checksum, header and integer stream.

A stream is, in order (all integers little-endian)::

    offset  size  field
    0       4     magic  b"MFMC"
    4       1     format version (VERSION)
    5       4     h: length of the compressed header (bytes)
    9       4     p: length of the compressed payload (bytes)
    13      4     CRC-32 (zlib.crc32) of the h + p bytes that follow
    17      h     header: UTF-8 JSON, raw DEFLATE (zlib, wbits -15)
    17+h    p     payload: raw LZMA2 (no container; preset 9e, 1 MiB window) of the integer stream
                  (end of stream: nothing may follow)

The integer stream holds ``tracks x 3 x n`` quantised values (which tracks, in which
order, is fixed by :mod:`mocapflow.io.codec`; the counts follow from the header)
in two parts: a significance map, one bit per (track, sample) in that order saying
whether any of the sample's three values is non-zero (``numpy.packbits``, most
significant bit first, zero padding), then the values of the significant samples only,
every x, then every y, then every z, each zig-zag mapped (``0, -1, 1, -2 … → 0, 1, 2,
3 …``) and written as an unsigned LEB128 varint (7 bits a byte, high bit set on all
bytes but a value's last). Most residuals of a smooth clip are zero on the finest levels;
the map keeps them out of the values (measured 4-6 % smaller than varints of every value).

Every corruption is caught before any value is used: a wrong magic, version or length
and any flipped bit (the CRC covers header and payload) raise :class:`FormatError`
with the byte offset; so do a header that is not the JSON the decoder expects (every field is
checked in one place, :func:`check_header`) and a
payload that holds more or fewer values than the header announces, set padding bits, or
a significant sample whose values are all zero. The payload is inflated with a size
limit derived from the header, so a
forged stream cannot make the decoder allocate without bound.

Standard-library codecs only (zlib, lzma): every Python has them, and LZMA2 over this
layout was measured within a few percent of the values' zeroth-order entropy per
track (see ``docs/codec.md``); a hand-written arithmetic coder in Python would decode
orders of magnitude slower than the numpy varint reader here.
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

__all__ = ["MAGIC", "VERSION", "PREFIX", "CODEC_NAME", "GRID", "STEP_EXPONENTS", "MAX_TRACK_SAMPLES", "pack",
           "unpack", "read_header", "check_header", "zigzag_varint", "varint_zigzag", "encode_values",
           "decode_values", "sniff"]

MAGIC = b"MFMC"
VERSION = 1
PREFIX = struct.Struct("<4sBIII")
"""magic, version, header length, payload length, CRC-32."""
CODEC_NAME = "mocapflow-motion"
GRID = 16
"""Quantisation steps are ``2^(-k/GRID)``; the header stores the integers ``k``."""
STEP_EXPONENTS = (-1024, 4096)
"""The range of ``k`` (steps from 2^64 down to 2^-256): the encoder clips to it, the decoder refuses the rest."""
MAX_TRACK_SAMPLES = 2 * 10 ** 8
"""The decoder refuses a header announcing more (tracks x frames; an hour of 100 joints at 120 Hz is
4.3e7): a forged stream of a few kB that inflates to zeros cannot make it allocate without bound."""
_ORDERS = {a + b + c for a in "XYZ" for b in "XYZ" for c in "XYZ" if len({a, b, c}) == 3}
_FILTERS = [{"id": lzma.FILTER_LZMA2, "preset": 9 | lzma.PRESET_EXTREME, "dict_size": 1 << 20}]
"""LZMA2 at its strongest preset but a 1 MiB window (part of the format: the decoder uses the same
filter chain); encoding then needs tens of MB of memory, not preset 9's 674 MiB."""


def sniff(head: bytes) -> bool:
    """True when ``head`` starts like a compressed motion stream."""
    return bytes(head[:4]) == MAGIC


def zigzag_varint(values: NDArray) -> bytes:
    """Zig-zag + LEB128 bytes of an integer array (any shape, flattened), vectorised."""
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
    """Read exactly ``count`` values written by :func:`zigzag_varint`; any other length is a FormatError."""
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
    """The integer stream of ``values`` (tracks, 3, n): significance bits, then the non-zero samples' values."""
    a = np.asarray(values, dtype=np.int64)
    nz = np.any(a != 0, axis=1)                       # (tracks, n): a sample with any non-zero component
    rest = a.transpose(1, 0, 2)[:, nz]               # (3, K): x of every such sample, then y, then z
    return np.packbits(nz.reshape(-1)).tobytes() + zigzag_varint(rest)


def decode_values(raw: bytes, tracks: int, n: int, offset: int = 0) -> NDArray[np.int64]:
    """Invert :func:`encode_values` for ``tracks`` tracks of ``n`` samples; a malformed stream is a FormatError."""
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
    """The stream of ``header`` (JSON-able dict) and the integer ``values`` (tracks, 3, n)."""
    text = json.dumps(header, separators=(",", ":"), allow_nan=False).encode()
    comp = zlib.compressobj(9, zlib.DEFLATED, -15)
    hbytes = comp.compress(text) + comp.flush()
    payload = lzma.compress(encode_values(values), format=lzma.FORMAT_RAW, filters=_FILTERS)
    crc = zlib.crc32(payload, zlib.crc32(hbytes))
    return PREFIX.pack(MAGIC, VERSION, len(hbytes), len(payload), crc) + hbytes + payload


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
        if not isinstance(o, str) or o not in _ORDERS:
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


def check_header(h) -> None:
    """Check every field of a header that the decoder and :mod:`mocapflow.io.mfc` use (``docs/codec.md``).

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
        _real(_field(h, "height"), "height", nonnegative=True)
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
        raise FormatError(f"corrupt compressed motion header: {exc}", offset=PREFIX.size) from None


def _frame(data) -> tuple[dict, bytes, int]:
    """Check the framing and CRC; return the header, the compressed payload and its offset."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise FormatError(f"a compressed motion is bytes, got {type(data).__name__}")
    data = bytes(data)
    if len(data) < PREFIX.size:
        raise FormatError(f"truncated compressed motion: {len(data)} bytes, the fixed prefix alone has "
                          f"{PREFIX.size}", offset=len(data))
    magic, version, hlen, plen, crc = PREFIX.unpack_from(data)
    if magic != MAGIC:
        raise FormatError(f"not a mocapflow compressed motion (magic {magic!r}, expected {MAGIC!r})", offset=0)
    if version != VERSION:
        raise FormatError(f"unsupported compressed motion version {version} (this mocapflow reads {VERSION})",
                          offset=4)
    end = PREFIX.size + hlen + plen
    if len(data) != end:
        what = "truncated" if len(data) < end else f"{len(data) - end} bytes of trailing garbage in"
        raise FormatError(f"{what} compressed motion: the prefix announces {end} bytes, found {len(data)}",
                          offset=min(len(data), end))
    body = data[PREFIX.size:]
    if zlib.crc32(body) != crc:
        raise FormatError("corrupt compressed motion: checksum mismatch (CRC-32 of header and payload)",
                          offset=13)
    try:
        text = zlib.decompress(body[:hlen], -15)
        header = json.loads(text)
    except (zlib.error, ValueError, UnicodeDecodeError) as exc:
        raise FormatError(f"corrupt compressed motion header: {exc}", offset=PREFIX.size) from None
    check_header(header)
    return header, body[hlen:], PREFIX.size + hlen


def read_header(data) -> dict:
    """The header of a stream (framing, checksum and every field verified, payload not decoded)."""
    return _frame(data)[0]


def unpack(data, shape_of) -> tuple[dict, NDArray[np.int64]]:
    """Header and integer values (tracks, 3, n) of a stream; ``shape_of(header)`` gives ``(tracks, n)``."""
    header, payload, offset = _frame(data)
    try:
        tracks, n = (int(v) for v in shape_of(header))
        if tracks < 0 or n < 0:
            raise ValueError(f"negative sizes ({tracks} tracks, {n} frames)")
    except FormatError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError, ParameterError) as exc:
        raise FormatError(f"corrupt compressed motion header: {exc}", offset=PREFIX.size) from None
    limit = (tracks * n + 7) // 8 + 30 * tracks * n + 1
    try:
        dec = lzma.LZMADecompressor(format=lzma.FORMAT_RAW, filters=_FILTERS)
        raw = dec.decompress(payload, max_length=limit)
        if not dec.eof and len(raw) >= limit:
            raise FormatError(f"corrupt payload: more than {limit - 1} bytes for {tracks} x {n} samples",
                              offset=offset)
    except lzma.LZMAError as exc:
        raise FormatError(f"corrupt payload: {exc}", offset=offset) from None
    return header, decode_values(raw, tracks, n, offset)

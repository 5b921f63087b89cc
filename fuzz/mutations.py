"""Mutations of real motion files, shared by the tests and the long campaigns.

Every mutator takes ``(data: bytes, rng: random.Random)`` and returns new bytes.
Text mutators work on lines (truncation, byte flips, duplicated/removed/swapped
lines, numbers in the header replaced by huge, zero, negative or garbage values);
C3D mutators also edit the header words and the parameter section (names,
group ids, next-entry offsets, types, dimensions, counts).
"""

from __future__ import annotations

import random
import re
import struct

SPECIAL = list(b"{}-+.eE:x \t\n\r,;0123456789#\x00\xff")
HUGE = [b"999999999", b"0", b"-1", b"1e308", b"nan", b"inf", b"-0", b"2147483648", b"18446744073709551617",
        b"65535", b"", b"abc", b"1.5", b"1e-300", b"99999999999999999999999999"]
_NUMBER = re.compile(rb"[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


def truncate(data: bytes, rng: random.Random) -> bytes:
    return data[:rng.randrange(len(data) + 1)]


def flip(data: bytes, rng: random.Random) -> bytes:
    b = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        if not b:
            break
        i = rng.randrange(len(b))
        b[i] = rng.choice(SPECIAL) if rng.random() < 0.5 else rng.randrange(256)
    return bytes(b)


def delete_span(data: bytes, rng: random.Random) -> bytes:
    if not data:
        return data
    i = rng.randrange(len(data))
    return data[:i] + data[i + rng.randint(1, 300):]


def insert_span(data: bytes, rng: random.Random) -> bytes:
    i = rng.randrange(len(data) + 1)
    j = rng.randrange(len(data) + 1)
    return data[:i] + data[j:j + rng.randint(1, 300)] + data[i:]


def _lines(data: bytes) -> list[bytes]:
    return data.splitlines(keepends=True)


def line_edit(data: bytes, rng: random.Random) -> bytes:
    lines = _lines(data)
    if not lines:
        return data
    # the header is where the structure is: pick a line near the top more often
    k = rng.randrange(min(len(lines), 40)) if rng.random() < 0.7 else rng.randrange(len(lines))
    op = rng.choice(["dup", "del", "swap", "join", "split", "crlf", "cr"])
    if op == "dup":
        lines.insert(k, lines[k] * rng.choice([1, 1, 2, 50]))
    elif op == "del":
        del lines[k:k + rng.choice([1, 1, 2, 5])]
    elif op == "swap":
        j = rng.randrange(len(lines))
        lines[k], lines[j] = lines[j], lines[k]
    elif op == "join":
        lines[k] = lines[k].rstrip(b"\r\n") + b" "
    elif op == "split":
        s = lines[k]
        c = rng.randrange(len(s) + 1)
        lines[k] = s[:c] + b"\n" + s[c:]
    elif op == "crlf":
        return b"".join(ln.rstrip(b"\r\n") + b"\r\n" for ln in lines)
    else:
        return b"".join(ln.rstrip(b"\r\n") + b"\r" for ln in lines)
    return b"".join(lines)


def number_edit(data: bytes, rng: random.Random) -> bytes:
    """Replace a number in the first lines (the header counts) by a huge, zero or garbage value."""
    head_end = len(data)
    lines = _lines(data)
    if len(lines) > 60:
        head_end = sum(len(ln) for ln in lines[:rng.choice([8, 60, len(lines)])])
    nums = list(_NUMBER.finditer(data, 0, head_end))
    if not nums:
        return flip(data, rng)
    out = data
    for _ in range(rng.randint(1, 3)):
        m = rng.choice(nums)
        new = rng.choice(HUGE) if rng.random() < 0.8 else str(rng.randint(-10, 10 ** 6)).encode()
        if len(out) != len(data):
            break
        out = out[:m.start()] + new + out[m.end():]
    return out


TEXT_MUTATORS = [truncate, flip, delete_span, insert_span, line_edit, number_edit]


# ------------------------------------------------------------------ C3D
def c3d_header_word(data: bytes, rng: random.Random) -> bytes:
    """Overwrite one of the header's 16-bit words (pointers, counts, frames) or the rate."""
    if len(data) < 512:
        return flip(data, rng)
    b = bytearray(data)
    w = rng.choice([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 149, 150, 152, 153])
    if w == 0:  # the parameter-block pointer byte
        b[0] = rng.choice([0, 1, 2, 3, 7, 255, rng.randrange(256)])
    else:
        v = rng.choice([0, 1, 2, 255, 256, 32767, 32768, 65535, rng.randrange(65536)])
        b[2 * w:2 * w + 2] = struct.pack("<H", v)
    if rng.random() < 0.2:
        b[20:24] = struct.pack("<f", rng.choice([0.0, -1.0, float("nan"), float("inf"), 1e-30, 1e30]))
    return bytes(b)


def _param_base(data: bytes) -> int:
    return (max(data[0], 2) - 1) * 512 if data else 0


def c3d_param_bytes(data: bytes, rng: random.Random) -> bytes:
    """Overwrite bytes of the parameter section (names, ids, offsets, types, dims, counts)."""
    base = _param_base(data)
    if base + 8 >= len(data):
        return flip(data, rng)
    b = bytearray(data)
    end = min(len(b), base + 512 * max(b[base + 2], 1))
    for _ in range(rng.randint(1, 6)):
        i = rng.randrange(base, end)
        b[i] = rng.choice([0, 1, 2, 4, 7, 0x7F, 0x80, 0xFF, 0xFE, 0xFF, rng.randrange(256)])
    if rng.random() < 0.3:
        b[base + 2] = rng.choice([0, 1, 255, rng.randrange(256)])  # number of parameter blocks
    if rng.random() < 0.1:
        b[base + 3] = rng.choice([83, 84, 85, 86, 87, 0])  # processor type
    return bytes(b)


def c3d_param_entry(data: bytes, rng: random.Random) -> bytes:
    """Walk the parameter entries and damage one: its dimensions, type, offset or name length."""
    base = _param_base(data)
    if base + 8 >= len(data):
        return flip(data, rng)
    b = bytearray(data)
    pos = base + 4
    entries = []
    for _ in range(2000):
        if pos + 4 > len(b):
            break
        nchar = struct.unpack("b", b[pos:pos + 1])[0]
        gid = struct.unpack("b", b[pos + 1:pos + 2])[0]
        if nchar == 0 or gid == 0:
            break
        off_pos = pos + 2 + abs(nchar)
        if off_pos + 2 > len(b):
            break
        entries.append((pos, off_pos, gid))
        off = struct.unpack("<h", b[off_pos:off_pos + 2])[0]
        if off <= 0:
            break
        pos = off_pos + off
    if not entries:
        return c3d_param_bytes(data, rng)
    pos, off_pos, gid = rng.choice(entries)
    what = rng.choice(["nchar", "gid", "offset", "type", "ndim", "dim", "value"])
    if what == "nchar":
        b[pos] = rng.choice([0, 1, 0x7F, 0x80, 0xFF, rng.randrange(256)])
    elif what == "gid":
        b[pos + 1] = rng.choice([0, 1, 0x7F, 0x80, 0xFF, 0x81, rng.randrange(256)])
    elif what == "offset":
        b[off_pos:off_pos + 2] = struct.pack("<h", rng.choice([0, 1, 2, -1, -2, 32767, -32768,
                                                               rng.randrange(-32768, 32768)]))
    elif gid > 0 and off_pos + 4 <= len(b):
        if what == "type":
            b[off_pos + 2] = rng.choice([0, 1, 2, 3, 4, 0xFF, 0xFE, 0x80])
        elif what == "ndim":
            b[off_pos + 3] = rng.choice([0, 1, 2, 3, 7, 8, 255])
        elif what == "dim" and off_pos + 5 <= len(b):
            b[off_pos + 4 + rng.randrange(max(b[off_pos + 3], 1))] = rng.choice([0, 1, 255, rng.randrange(256)])
        else:
            i = off_pos + 4 + b[off_pos + 3]
            if i + 2 <= len(b):
                b[i:i + 2] = struct.pack("<H", rng.choice([0, 1, 255, 32767, 65535, rng.randrange(65536)]))
    return bytes(b)


C3D_MUTATORS = [truncate, flip, delete_span, c3d_header_word, c3d_param_bytes, c3d_param_entry,
                c3d_param_entry]


def mutate(data: bytes, rng: random.Random, binary: bool, rounds: int | None = None) -> tuple[bytes, list[str]]:
    """Apply 1-3 random mutators; return the bytes and the mutators' names."""
    muts = C3D_MUTATORS if binary else TEXT_MUTATORS
    names = []
    for _ in range(rounds or rng.choice([1, 1, 1, 2, 3])):
        m = rng.choice(muts)
        data = m(data, rng)
        names.append(m.__name__)
    return data, names

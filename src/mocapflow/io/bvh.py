"""BVH (Biovision Hierarchy) read and write.

Reading
    Any channel order per joint, 1-6 channels (1-2 rotation channels are padded
    to a 3-axis order with zero angles for the absent axes), position channels on
    any joint, ``End Site`` in any capitalisation (a name after it is kept),
    joint names with spaces or colons, several ROOTs, exponents, LF/CRLF/CR line
    endings, tabs. The MOTION block is parsed in one call, by the Rust kernel
    (``mocapflow._native.parse_numbers``, without the GIL: files read on threads
    in parallel) or numpy (``np.fromstring``) without it, falling back to a regex
    tokenizer that splits glued numbers such as ``0.0-7.5``.

    BVH rotation channels are intrinsic in the listed order: ``Zrotation
    Xrotation Yrotation`` is scipy's ``"ZXY"``. Position channels replace the
    joint's OFFSET (the root's give the root translation).

Frame-count mismatches
    When the data rows differ in number from ``Frames:``, a :class:`FormatWarning`
    is issued and the rows present are used. A row with the wrong number of
    values (a bad token, a short row) is a :class:`FormatError` naming the line,
    except the last row when the file ends inside it (no line break after it: the
    file was cut mid-frame): that frame is dropped with a :class:`FormatWarning`
    naming the line, as the table readers do (``io._table``).

Values
    An OFFSET must be finite and the ``Frame Time`` at most :data:`MAX_FRAME_TIME`
    (a larger one is no capture's frame time; its rate would be near zero): both are
    a :class:`FormatError` on their line. In the MOTION data ``nan`` is a gap (NaN
    rotations, as other readers make them); an infinite value (``inf``, ``1e400``)
    is a :class:`FormatError` naming its line and channel.
"""

from __future__ import annotations

import io as _io
import re
import warnings
from pathlib import Path

import numpy as np

from mocapflow.atomic import atomic_write
from mocapflow.data.channel import _q
from mocapflow.data.motion import Motion
from mocapflow.data.recording import Recording
from mocapflow.data.skeleton import EndSite, Skeleton
from mocapflow.errors import FormatError, ParameterError
from mocapflow.io._common import FormatWarning
from mocapflow.native import kernel

__all__ = ["read_bvh", "read_bvh_header", "write_bvh", "parse_bvh", "FormatWarning", "sniff_bvh", "MAX_FRAME_TIME"]

MAX_FRAME_TIME = 3600.0
"""Largest ``Frame Time`` read (s): one frame an hour."""


_NUM = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:nan|inf)", re.I)
_FRAMES = re.compile(r"^\s*Frames\s*:\s*(\S+)\s*$", re.I)
_FTIME = re.compile(r"^\s*Frame\s+Time\s*:\s*(\S+)\s*$", re.I)
_CHANNEL_NAMES = {"xposition", "yposition", "zposition", "xrotation", "yrotation", "zrotation"}


def sniff_bvh(head: bytes) -> bool:
    """True when the first bytes look like a BVH file (``HIERARCHY``).

    Parameters
    ----------
    head : bytes
        The file's first bytes.

    Returns
    -------
    bool
    """
    return head.lstrip(b"\xef\xbb\xbf \t\r\n").upper().startswith(b"HIERARCHY")


def _normalise_newlines(text: str) -> str:
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text


class _Header:
    """Result of parsing the HIERARCHY section."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[list[float]] = []
        self.channels: list[tuple[str, ...]] = []
        self.end_sites: list[EndSite] = []
        self.frames: int | None = None
        self.frame_time: float | None = None
        self.data_line = 0  # 1-based line number of the first data row
        self.data_pos = 0   # character offset of the first data row


def _parse_header(text: str, path: str) -> _Header:
    """Parse the HIERARCHY and the MOTION header lines of normalised ``text``."""
    h = _Header()
    pos = 0
    lineno = 0
    stack: list[tuple[str, int, int]] = []   # (kind, joint index or -1 for end site, line)
    pending: tuple[str, int, int] | None = None
    end_offset: list[float] | None = None
    seen_hierarchy = False
    n = len(text)

    def err(msg: str) -> FormatError:
        return FormatError(msg, path, line=lineno)

    def open_brace() -> None:
        nonlocal pending
        if pending is None:
            raise err("'{' without a ROOT, JOINT or End Site before it")
        stack.append(pending)
        pending = None

    def close_brace() -> None:
        nonlocal end_offset
        if pending is not None:
            raise err(f"'}}' where '{{' was expected after line {pending[2]}")
        if not stack:
            raise err("'}' without a matching '{'")
        kind, idx, _ = stack.pop()
        if kind == "end":
            parent, _, name = end_pending_list.pop()
            h.end_sites.append(EndSite(parent, tuple(end_offset or (0.0, 0.0, 0.0)), name))
            end_offset = None

    end_pending_list: list[tuple[int, int, str]] = []
    while pos < n:
        nl = text.find("\n", pos)
        if nl < 0:
            nl = n
        line = text[pos:nl]
        lineno += 1
        pos = nl + 1
        s = line.strip()
        if not s:
            continue
        parts = s.split()
        word = parts[0]
        up = word.upper()
        if pending is not None and not s.startswith("{"):
            what = "End Site" if pending[0] == "end" else f"joint {h.names[pending[1]]!r}"
            raise err(f"expected '{{' after {what} (line {pending[2]}), found {s[:40]!r}")
        if up == "HIERARCHY":
            seen_hierarchy = True
            continue
        if not seen_hierarchy:
            raise err(f"not a BVH file: expected 'HIERARCHY', found {s[:40]!r}")
        if up in ("ROOT", "JOINT"):
            if pending is not None:
                raise err(f"'{word}' where '{{' was expected after line {pending[2]}")
            name = s[len(word):].strip()
            brace = name.endswith("{")
            if brace:
                name = name[:-1].strip()
            if not name:
                raise err(f"{word} without a name")
            if up == "ROOT":
                if stack:
                    raise err(f"ROOT {name!r} inside joint {h.names[stack[-1][1]]!r}: a '}}' is missing")
                parent = -1
            else:
                if not stack or stack[-1][0] != "joint":
                    raise err(f"JOINT {name!r} outside any joint: a '{{' is missing or a '}}' is extra")
                parent = stack[-1][1]
            if name in h.names:
                raise err(f"joint name {name!r} appears twice")
            h.names.append(name)
            h.parents.append(parent)
            h.offsets.append([0.0, 0.0, 0.0])
            h.channels.append(())
            pending = ("joint", len(h.names) - 1, lineno)
            if brace:
                open_brace()
        elif up in ("END", "ENDSITE", "ENDSITE{"):
            if up.startswith("ENDSITE"):  # "EndSite" written without a space
                parts = ["End", "Site" + up[7:]] + parts[1:]
                s = "End Site" + s[7:]
            if len(parts) < 2 or parts[1].upper().rstrip("{") != "SITE":
                raise err(f"expected 'End Site', found {s[:40]!r}")
            if not stack or stack[-1][0] != "joint":
                raise err("End Site outside any joint")
            tail = s.split(None, 2)[2].strip() if len(parts) > 2 else ""
            brace = tail.endswith("{") or parts[1].endswith("{")
            if tail.endswith("{"):
                tail = tail[:-1].strip()
            end_pending_list.append((stack[-1][1], lineno, tail))
            pending = ("end", -1, lineno)
            if brace:
                open_brace()
        elif set(s) <= {"{", "}", " ", "\t"}:
            for ch in s:
                if ch == "{":
                    open_brace()
                elif ch == "}":
                    close_brace()
        elif up == "OFFSET":
            if not stack:
                raise err("OFFSET outside any joint")
            try:
                vals = [float(x) for x in parts[1:4]]
            except ValueError:
                vals = []
            if len(parts) != 4 or len(vals) != 3:
                raise err(f"OFFSET needs three numbers, found {s[6:].strip()[:40]!r}")
            if not np.isfinite(vals).all():
                raise err(f"OFFSET must be three finite numbers, found {s[6:].strip()[:40]!r}")
            if stack[-1][0] == "end":
                end_offset = vals
            else:
                h.offsets[stack[-1][1]] = vals
        elif up == "CHANNELS":
            if not stack or stack[-1][0] != "joint":
                raise err("CHANNELS outside a joint")
            try:
                count = int(parts[1])
            except (IndexError, ValueError):
                raise err("CHANNELS needs a channel count") from None
            names = tuple(parts[2:])
            if count != len(names):
                raise err(f"CHANNELS says {count} channels but names {len(names)}")
            if not 0 <= count <= 6:
                raise err(f"CHANNELS count must be 0..6, found {count}")
            for c in names:
                if c.lower() not in _CHANNEL_NAMES:
                    raise err(f"unknown channel {c!r} (expected X/Y/Z position or rotation)")
            if len({c.lower() for c in names}) != len(names):
                raise err(f"a channel is listed twice in {' '.join(names)}")
            h.channels[stack[-1][1]] = tuple(c[0].upper() + c[1:].lower() for c in names)
        elif up == "MOTION":
            if pending is not None:
                raise err(f"'{{' expected after line {pending[2]}")
            if stack:
                kind, idx, opened = stack[-1]
                what = f"joint {h.names[idx]!r}" if kind == "joint" else "an End Site"
                raise err(f"MOTION before the '}}' closing {what} (opened at line {opened}): a brace is missing")
            break
        else:
            raise err(f"unexpected {s[:40]!r} in the HIERARCHY section")
    else:
        if not seen_hierarchy:
            raise FormatError("not a BVH file: empty or no 'HIERARCHY'", path, line=max(lineno, 1))
        if stack or pending:
            raise FormatError("file ends inside the HIERARCHY section (truncated or a '}' missing)",
                              path, line=lineno)
        raise FormatError("no MOTION section (truncated file?)", path, line=lineno)
    if not h.names:
        raise FormatError("no ROOT joint in the HIERARCHY section", path, line=lineno)
    # Frames: and Frame Time:
    for key in ("frames", "frame_time"):
        while True:
            if pos >= n:
                raise FormatError(f"file ends before the '{'Frames:' if key == 'frames' else 'Frame Time:'}' line",
                                  path, line=lineno)
            nl = text.find("\n", pos)
            if nl < 0:
                nl = n
            line = text[pos:nl]
            lineno += 1
            pos = nl + 1
            if line.strip():
                break
        m = (_FRAMES if key == "frames" else _FTIME).match(line)
        if not m:
            raise FormatError(f"expected '{'Frames: N' if key == 'frames' else 'Frame Time: T'}', "
                              f"found {line.strip()[:40]!r}", path, line=lineno)
        try:
            if key == "frames":
                h.frames = int(float(m.group(1)))
                if h.frames < 0:
                    raise ValueError
            else:
                h.frame_time = float(m.group(1))
                if not (np.isfinite(h.frame_time) and h.frame_time > 0 and np.isfinite(1.0 / h.frame_time)):
                    raise ValueError
                if h.frame_time > MAX_FRAME_TIME:
                    raise FormatError(f"Frame Time {h.frame_time:g} s is more than {MAX_FRAME_TIME:g} s (one frame "
                                      f"an hour): not a frame time", path, line=lineno)
        except ValueError:
            raise FormatError(f"bad value {m.group(1)!r} in {line.strip()[:40]!r}", path, line=lineno) from None
    h.data_line = lineno + 1
    h.data_pos = pos
    return h


def _locate_bad_row(data: str, nch: int, first_line: int, path: str) -> FormatError:
    """Find the first data line whose values are not ``nch`` numbers; build the error."""
    for k, line in enumerate(data.split("\n")):
        s = line.strip()
        if not s:
            continue
        toks = _NUM.findall(s)
        left = _NUM.sub(" ", s).split()
        if left:
            return FormatError(f"not a number: {left[0][:30]!r} in the MOTION data", path,
                               line=first_line + k)
        if len(toks) != nch:
            return FormatError(f"expected {nch} values on a MOTION line, found {len(toks)}"
                               + (" (truncated file?)" if len(toks) < nch else ""), path, line=first_line + k)
    return FormatError("MOTION data could not be parsed", path, line=first_line)


def _parse_numbers(data: str, nch: int, first_line: int, path: str) -> np.ndarray:
    """Parse the MOTION rows into an (F, nch) array, numpy-vectorised."""
    lines = [ln for ln in data.split("\n") if ln.strip()]
    rows = len(lines)
    if nch == 0:
        return np.zeros((rows, 0))
    values = None
    if kernel is not None:
        values = kernel.parse_numbers(data)
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("error", DeprecationWarning)
            try:
                values = np.fromstring(data, dtype=np.float64, sep=" ")
            except (DeprecationWarning, ValueError):
                values = None
    if values is None or values.size != rows * nch:
        # glued numbers ("0.0-7.5") or bad tokens: the regex tokenizer
        if _NUM.sub(" ", data).split():
            raise _locate_bad_row(data, nch, first_line, path)
        toks = _NUM.findall(data)
        if len(toks) != rows * nch:
            raise _locate_bad_row(data, nch, first_line, path)
        values = np.array(toks, dtype=np.float64)
        # each row must hold exactly nch values (a short row plus a long row must not pass)
        counts = [len(_NUM.findall(ln)) for ln in lines]
        if any(c != nch for c in counts):
            raise _locate_bad_row(data, nch, first_line, path)
    return values.reshape(rows, nch)


def _without_cut_last_row(data: str, nch: int, first_line: int, path: str) -> str:
    """The MOTION data without its last row when the file ends inside it short of ``nch`` values (warned)."""
    if not data or data.endswith("\n") or nch == 0:
        return data
    start = data.rfind("\n") + 1
    found = len(_NUM.findall(data[start:]))
    if not data[start:].strip() or found >= nch:
        return data
    line = first_line + data.count("\n", 0, start)
    warnings.warn(FormatWarning(f"{path}: line {line}: the file ends inside this frame ({found} of {nch} values; "
                                f"cut short?); the frame is dropped, the frames before it are read"), stacklevel=4)
    return data[:start]


def _check_finite(values: np.ndarray, data: str, h: _Header, path: str) -> None:
    """An infinite value in the MOTION data is a FormatError naming its line and channel (NaN is a gap)."""
    inf = np.isinf(values)
    if not inf.any():
        return
    row, col = (int(x) for x in np.argwhere(inf)[0])
    text = data.split("\n")
    k = [i for i, ln in enumerate(text) if ln.strip()][row]
    owner = next(i for i in range(len(h.channels)) if col < sum(len(c) for c in h.channels[:i + 1]))
    channel = h.channels[owner][col - sum(len(c) for c in h.channels[:owner])]
    raise FormatError(f"value {col + 1} of the frame ({h.names[owner]} {channel}) is infinite "
                      f"({_NUM.findall(text[k])[col]!r}); a gap is nan", path, line=h.data_line + k)


def euler_intrinsic_to_quaternion(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """Quaternions ``(..., 4)`` of intrinsic Euler angles in degrees, ``q = q_a q_b q_c``.

    Same result as ``quaternion.from_euler(angles, order, degrees=True)`` (up to
    rounding and sign) built from elementary rotations with
    :func:`mocapflow.quaternion.multiply`: scipy's ``from_euler`` is about 15x
    slower on a 2 MB BVH file.
    """
    Q = _q()
    half = np.radians(angles_deg) * 0.5
    c, s = np.cos(half), np.sin(half)
    parts = []
    for k, axis in enumerate(order):
        e = np.zeros(angles_deg.shape[:-1] + (4,))
        e[..., 0] = c[..., k]
        e[..., 1 + "XYZ".index(axis)] = s[..., k]
        parts.append(e)
    return Q.multiply(Q.multiply(parts[0], parts[1]), parts[2])


def _layout(channels: list[tuple[str, ...]]):
    """Per joint: rotation order (padded to 3 axes), rotation and position column indices."""
    orders, rot_cols, pos_cols = [], [], []
    col = 0
    for chans in channels:
        axes, rc, pc = [], [], {}
        for c in chans:
            ax = c[0].upper()
            if c.lower().endswith("rotation"):
                axes.append(ax)
                rc.append(col)
            else:
                pc["XYZ".index(ax)] = col
            col += 1
        padded = "".join(axes) + "".join(a for a in "ZXY" if a not in axes)
        orders.append(padded)
        rot_cols.append(rc)
        pos_cols.append(pc)
    return orders, rot_cols, pos_cols, col


def parse_bvh(text: str, path: str = "<string>", *, header_only: bool = False):
    """Parse BVH ``text``; returns ``(skeleton, motion or None, metadata)``.

    Parameters
    ----------
    text : str
        The file's text.
    path : str
        The file's name, in error messages.
    header_only : bool, keyword-only
        Whether to stop after the header (then there is no motion).

    Returns
    -------
    tuple
        ``(skeleton, motion or None, metadata)``.

    Raises
    ------
    FormatError
        Naming the line that cannot be read.
    """
    text = _normalise_newlines(text)
    h = _parse_header(text, path)
    orders, rot_cols, pos_cols, nch = _layout(h.channels)
    skeleton = Skeleton(h.names, h.parents, h.offsets, orders=orders, channels=h.channels,
                        end_sites=h.end_sites)
    rate = 1.0 / h.frame_time
    meta = {"format": "bvh", "path": path, "rate": rate, "frame_time": h.frame_time,
            "n_frames": h.frames, "declared_frames": h.frames, "n_joints": len(h.names),
            "joints": list(h.names), "n_channels": nch, "n_end_sites": len(h.end_sites),
            "rotation_orders": orders, "up_axis": "y", "up_axis_source": "convention"}
    if header_only:
        return skeleton, None, meta
    data = _without_cut_last_row(text[h.data_pos:], nch, h.data_line, path)
    values = _parse_numbers(data, nch, h.data_line, path)
    _check_finite(values, data, h, path)
    rows = values.shape[0]
    if rows != h.frames:
        warnings.warn(FormatWarning(f"{path}: 'Frames: {h.frames}' but {rows} data rows; using the "
                                    f"{rows} rows present"), stacklevel=3)
    meta["n_frames"] = rows
    j = len(h.names)
    rot = np.empty((j, rows, 4))
    angles = np.zeros((j, rows, 3))
    for i in range(j):
        for k, c in enumerate(rot_cols[i]):
            angles[i, :, k] = values[:, c]
    by_order: dict[str, list[int]] = {}
    for i, o in enumerate(orders):
        by_order.setdefault(o, []).append(i)
    for o, idx in by_order.items():
        a = angles[idx]
        rot[idx] = euler_intrinsic_to_quaternion(a, o)  # NaN angles give NaN quaternions
    translations = {}
    for i in range(j):
        if pos_cols[i]:
            t = np.repeat(np.asarray(h.offsets[i], float)[None], rows, axis=0)
            for ax, c in pos_cols[i].items():
                t[:, ax] = values[:, c]
            translations[i] = t
    motion = Motion(skeleton, rot, rate, translations=translations, name=Path(path).stem, up_axis="y")
    return skeleton, motion, meta


def _read_text(path) -> str:
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", str(path)) from None
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def read_bvh(path, **opts) -> Recording:
    """Read a BVH file into a :class:`Recording` holding a :class:`Motion`.

    Parameters
    ----------
    path : str or os.PathLike
        A local BVH file.

    Returns
    -------
    Recording

    Raises
    ------
    FormatError
        If it is not a readable BVH file (the message says where).
    ParameterError
        If an option is given (none is taken).
    """
    if opts:
        raise ParameterError(f"read_bvh takes no options; got {sorted(opts)}")
    text = _read_text(path)
    skeleton, motion, meta = parse_bvh(text, str(path))
    meta["duration"] = motion.duration
    return Recording(motion=motion, metadata=meta)


def read_bvh_header(path) -> dict:
    """The header of a BVH file (joints, rate, declared frames) without parsing the samples.

    Parameters
    ----------
    path : str or os.PathLike
        A local BVH file.

    Returns
    -------
    dict

    Raises
    ------
    FormatError
        If its header cannot be read.
    """
    chunks = []
    with open(path, "rb") as fh:
        while True:
            block = fh.read(1 << 16)
            chunks.append(block)
            head = b"".join(chunks)
            if not block or re.search(rb"Frame\s+Time\s*:[^\r\n]*[\r\n]", head, re.I):
                break
    text = head.decode("utf-8", "replace").lstrip("\ufeff")
    cut = re.search(r"Frame\s+Time\s*:[^\r\n]*[\r\n]", text, re.I)
    if cut:
        text = text[:cut.end()]
    _, _, meta = parse_bvh(text, str(path), header_only=True)
    if meta["frame_time"]:
        meta["duration"] = max((meta["n_frames"] or 1) - 1, 0) * meta["frame_time"]
    return meta


def _fmt(x: float) -> str:
    return repr(float(x))


def _depth_first(motion: Motion) -> Motion:
    """``motion`` with its joints in depth-first order (the order BVH nests them)."""
    sk = motion.skeleton
    children: dict[int, list[int]] = {}
    for i, p in enumerate(sk.parents):
        children.setdefault(int(p), []).append(i)
    order: list[int] = []
    stack = list(reversed(children.get(-1, [])))
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(children.get(i, [])))
    if order == list(range(len(sk))):
        return motion
    new_index = {old: k for k, old in enumerate(order)}
    parents = [-1 if sk.parents[o] < 0 else new_index[int(sk.parents[o])] for o in order]
    new_sk = Skeleton([sk.names[o] for o in order], parents, sk.offsets[order],
                      orders=[sk.orders[o] for o in order],
                      channels=[sk.channels[o] for o in order] if sk.channels else [],
                      end_sites=[EndSite(new_index[e.parent], e.offset, e.name) for e in sk.end_sites],
                      unit=sk.unit)
    return Motion(new_sk, motion.rotations[order], motion.rate, motion.start,
                  translations={new_index[k]: v for k, v in motion.translations.items()}, name=motion.name)


def format_bvh(motion: Motion, precision: int = 15) -> str:
    """BVH text of ``motion`` (rotations written in each joint's order, degrees).

    Joints are written depth-first, as BVH nests them; a skeleton stored in another
    order reads back in depth-first order.
    """
    motion = _depth_first(motion)
    sk = motion.skeleton
    j, n = len(sk), motion.n_frames
    chans = list(sk.channels) if sk.channels else []
    if not chans:
        for i in range(j):
            pos = ("Xposition", "Yposition", "Zposition") if (i in motion.translations or sk.parents[i] < 0) else ()
            chans.append(pos + tuple(f"{a}rotation" for a in sk.orders[i]))
    orders, rot_cols, pos_cols, nch = _layout(chans)
    for i in range(j):
        if rot_cols[i] and orders[i] != sk.orders[i] and len(rot_cols[i]) == 3:
            raise ParameterError(f"joint {sk.names[i]!r}: channels {chans[i]} disagree with order {sk.orders[i]}")
    values = np.zeros((n, nch))
    for i in range(j):
        if rot_cols[i]:
            ang = motion.euler(i, degrees=True, unwrap=False)
            for k, c in enumerate(rot_cols[i]):
                values[:, c] = ang[:, k]
        if pos_cols[i]:
            t = motion.translations.get(i)
            if t is None:
                t = np.broadcast_to(sk.offsets[i], (n, 3))
            for ax, c in pos_cols[i].items():
                values[:, c] = t[:, ax]
    out = ["HIERARCHY"]
    children: dict[int, list[int]] = {}
    for i, p in enumerate(sk.parents):
        children.setdefault(int(p), []).append(i)
    sites: dict[int, list[EndSite]] = {}
    for s in sk.end_sites:
        sites.setdefault(s.parent, []).append(s)

    def emit(i: int, depth: int) -> None:
        ind = "\t" * depth
        out.append(f"{ind}{'ROOT' if sk.parents[i] < 0 else 'JOINT'} {sk.names[i]}")
        out.append(f"{ind}{{")
        out.append(f"{ind}\tOFFSET {' '.join(_fmt(v) for v in sk.offsets[i])}")
        out.append(f"{ind}\tCHANNELS {len(chans[i])}" + "".join(" " + c for c in chans[i]))
        for c in children.get(i, []):
            emit(c, depth + 1)
        for s in sites.get(i, []):
            out.append(f"{ind}\tEnd Site" + (f" {s.name}" if s.name else ""))
            out.append(f"{ind}\t{{")
            out.append(f"{ind}\t\tOFFSET {' '.join(_fmt(v) for v in s.offset)}")
            out.append(f"{ind}\t}}")
        out.append(f"{ind}}}")

    for r in children.get(-1, []):
        emit(r, 0)
    out.append("MOTION")
    out.append(f"Frames: {n}")
    out.append(f"Frame Time: {_fmt(1.0 / motion.rate)}")
    buf = _io.StringIO()
    buf.write("\n".join(out) + "\n")
    if n and nch:
        np.savetxt(buf, values, fmt=f"%.{precision}g", delimiter=" ")
    return buf.getvalue()


def write_bvh(recording, path, precision: int = 15) -> None:
    """Write the recording's motion (or a :class:`Motion`) to ``path`` as BVH, atomically.

    Parameters
    ----------
    recording : Recording or Motion
        What to write.
    path : str or os.PathLike
        The file to write.
    precision : int
        Significant digits of the written numbers.

    Raises
    ------
    ParameterError
        If there is no motion to write.
    """
    motion = recording if isinstance(recording, Motion) else getattr(recording, "motion", None)
    if motion is None:
        raise ParameterError("write_bvh needs a Recording with a motion (or a Motion)")
    text = format_bvh(motion, precision)
    with atomic_write(path, "w", newline="\n") as fh:
        fh.write(text)


def __getattr__(name):
    if name == "FORMATS":
        from mocapflow.io import Format

        return [Format("bvh", (".bvh",), read_bvh, write_bvh, read_bvh_header, sniff_bvh,
                       "Biovision hierarchy: skeleton + joint rotations")]
    raise AttributeError(name)

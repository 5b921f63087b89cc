"""Acclaim ASF (skeleton) and AMC (motion) read, as used by the CMU database.

Skeleton mapping
    One joint for the root and one per bone, placed at the bone's start (its
    parent bone's end); the offset of bone ``b``'s joint is its parent bone's
    vector ``length * direction`` (zero for the root's children), and a leaf
    bone's end is an :class:`EndSite`. Lengths stay in ASF units
    (``metadata["length_scale"]`` keeps ``:units length``).
Rotations
    A bone's local rotation is ``C M C^-1`` (Acclaim): ``C`` from the bone's
    ``axis`` angles and ``M`` from its AMC dof angles, both composed as
    ``Rz Ry Rx`` for axis order ``XYZ`` (scipy extrinsic ``"xyz"``; other orders
    likewise). The joint's Euler order in the skeleton is the intrinsic
    equivalent (``"ZYX"``); because of ``C`` those Euler angles are not the AMC
    dof values unless the axis is zero.
AMC
    ``:FULLY-SPECIFIED``/``:DEGREES`` header, then frames: a frame number line and
    one line per bone. AMC stores no rate: ``rate=120`` (CMU) unless given. The
    ASF is found beside the AMC (``asf=`` overrides): ``<subject>.asf`` for
    ``<subject>_<trial>.amc``, or the only ``.asf`` in the folder. A bone missing
    from a frame is NaN in that frame; ``nan`` among its values too; ``inf`` (or a
    value that overflows, ``1e400``) is a :class:`FormatError` with its line.
Truncated AMC
    A file cut mid-frame (its last frame lacks bones that every earlier frame has,
    or the file ends inside a bone line that is short of values) is read without
    that frame, with a :class:`FormatWarning` naming the file and the frame's line:
    the frames before it are whole, and a half frame would read as a frame of
    NaN joints.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from mocapflow.data.channel import _q
from mocapflow.data.motion import Motion
from mocapflow.data.recording import Recording
from mocapflow.data.skeleton import EndSite, Skeleton
from mocapflow.errors import FormatError, ParameterError
from mocapflow.io._common import FormatWarning
from mocapflow.io._table import read_lines, read_text_lines

__all__ = ["read_asf", "read_amc", "parse_asf", "ASFSkeleton"]


class ASFSkeleton:
    """A parsed ASF: bones with direction, length, axis, dofs; the hierarchy; units."""

    def __init__(self) -> None:
        self.units: dict[str, str] = {}
        self.root_order: list[str] = ["TX", "TY", "TZ", "RX", "RY", "RZ"]
        self.root_axis = "XYZ"
        self.root_position = np.zeros(3)
        self.root_orientation = np.zeros(3)
        self.bones: dict[str, dict] = {}
        self.children: dict[str, list[str]] = {}
        self.name = ""

    @property
    def degrees(self) -> bool:
        """Whether the file's angles are in degrees (its ``:units angle``, degrees when absent)."""
        return self.units.get("angle", "deg").lower().startswith("deg")


def _nums(tokens, path, line, what, count=None, allow_nan=False):
    if count is not None and len(tokens) < count:
        raise FormatError(f"{what}: expected {count} numbers, found {len(tokens)}", path, line=line)
    try:
        vals = [float(x) for x in tokens]
    except ValueError:
        raise FormatError(f"{what}: expected numbers, found {' '.join(tokens)[:40]!r}", path, line=line) from None
    if not all(np.isfinite(v) or (allow_nan and np.isnan(v)) for v in vals):
        raise FormatError(f"{what}: expected finite numbers, found {' '.join(tokens)[:40]!r}", path, line=line)
    return vals


_AXIS_ORDERS = {a + b + c for a in "XYZ" for b in "XYZ" for c in "XYZ" if len({a, b, c}) == 3}


def _order(tok: str, path, line) -> str:
    o = tok.upper()
    if o not in _AXIS_ORDERS:
        raise FormatError(f"axis order must be a permutation of XYZ, found {tok!r}", path, line=line)
    return o


def parse_asf(lines: list[str], path: str) -> ASFSkeleton:
    """Parse ASF lines.

    Parameters
    ----------
    lines : list of str
        The file's lines.
    path : str
        The file's name, in error messages.

    Returns
    -------
    ASFSkeleton

    Raises
    ------
    FormatError
        Naming the line that cannot be read.
    """
    asf = ASFSkeleton()
    section = None
    bone: dict | None = None
    bone_line = 0
    seen_hier = False
    for k, raw in enumerate(lines, start=1):
        s = raw.split("#", 1)[0].strip()
        if not s:
            continue
        if s.startswith(":"):
            if bone is not None:
                raise FormatError(f"bone begun at line {bone_line} has no 'end'", path, line=k)
            parts = s.split(None, 1)
            section = parts[0][1:].lower()
            if section == "name" and len(parts) > 1:
                asf.name = parts[1]
            if section == "hierarchy":
                seen_hier = True
            continue
        t = s.split()
        key = t[0].lower()
        if section == "units":
            if len(t) >= 2:
                if key == "length":
                    _nums(t[1:2], path, k, "units length", 1)
                asf.units[key] = t[1]
        elif section == "root":
            if key == "order":
                asf.root_order = [x.upper() for x in t[1:]]
            elif key == "axis":
                asf.root_axis = _order(t[1], path, k) if len(t) > 1 else "XYZ"
            elif key == "position":
                asf.root_position = np.array(_nums(t[1:4], path, k, "root position", 3))
            elif key == "orientation":
                asf.root_orientation = np.array(_nums(t[1:4], path, k, "root orientation", 3))
        elif section == "bonedata":
            if key == "begin":
                bone = {"dof": [], "axis": np.zeros(3), "axis_order": "XYZ", "direction": np.zeros(3),
                        "length": 0.0}
                bone_line = k
            elif key == "end":
                if bone is None:
                    raise FormatError("'end' without 'begin'", path, line=k)
                if "name" not in bone:
                    raise FormatError(f"bone begun at line {bone_line} has no name", path, line=k)
                if bone["name"] in asf.bones:
                    raise FormatError(f"bone {bone['name']!r} defined twice", path, line=k)
                asf.bones[bone["name"]] = bone
                bone = None
            elif bone is None:
                raise FormatError(f"{t[0]!r} outside a bone's begin/end", path, line=k)
            elif key == "name":
                bone["name"] = t[1] if len(t) > 1 else ""
            elif key == "direction":
                bone["direction"] = np.array(_nums(t[1:4], path, k, "direction", 3))
            elif key == "length":
                bone["length"] = _nums(t[1:2], path, k, "length", 1)[0]
            elif key == "axis":
                bone["axis"] = np.array(_nums(t[1:4], path, k, "axis", 3))
                bone["axis_order"] = _order(t[4], path, k) if len(t) > 4 else "XYZ"
            elif key == "dof":
                bone["dof"] = [x.lower() for x in t[1:]]
                for d in bone["dof"]:
                    if d not in ("rx", "ry", "rz", "tx", "ty", "tz", "l"):
                        raise FormatError(f"unknown dof {d!r}", path, line=k)
        elif section == "hierarchy":
            if key in ("begin", "end"):
                continue
            parent = t[0]
            for c in t[1:]:
                if c not in asf.bones:
                    raise FormatError(f"hierarchy names unknown bone {c!r}", path, line=k)
                asf.children.setdefault(parent, []).append(c)
            if parent != "root" and parent not in asf.bones:
                raise FormatError(f"hierarchy names unknown bone {parent!r}", path, line=k)
    if not asf.bones:
        raise FormatError("no :bonedata (not an ASF file, or truncated)", path, line=len(lines))
    if not seen_hier:
        raise FormatError("no :hierarchy section (truncated file?)", path, line=len(lines))
    return asf


def _bone_rotation(axis_deg, order: str, angles: np.ndarray, degrees: bool) -> np.ndarray:
    """``C M C^-1`` for dof angles ``angles`` (N, 3) arranged x, y, z."""
    Q = _q()
    seq = order.lower()
    idx = ["xyz".index(a) for a in seq]
    c = Q.from_euler(np.asarray(axis_deg, float)[idx], seq, degrees=True)
    m = Q.from_euler(angles[:, idx], seq, degrees=degrees)
    return Q.multiply(Q.multiply(c, m), Q.conjugate(c))


def _skeleton(asf: ASFSkeleton):
    names = ["root"]
    parents = [-1]
    offsets = [np.zeros(3)]
    stack = [(c, 0) for c in reversed(asf.children.get("root", []))]
    while stack:
        b, p = stack.pop()
        if b in names:
            raise FormatError(f"bone {b!r} appears twice in the hierarchy", None)
        pname = names[p]
        off = np.zeros(3) if pname == "root" else asf.bones[pname]["length"] * asf.bones[pname]["direction"]
        names.append(b)
        parents.append(p)
        offsets.append(off)
        i = len(names) - 1
        stack.extend((c, i) for c in reversed(asf.children.get(b, [])))
    sites = []
    for i, n in enumerate(names[1:], start=1):
        if not asf.children.get(n):
            b = asf.bones[n]
            sites.append(EndSite(i, tuple(float(x) for x in b["length"] * b["direction"]), f"{n}_end"))
    orders = [asf.root_axis[::-1]] + [asf.bones[n]["axis_order"][::-1] for n in names[1:]]
    sk = Skeleton(names, parents, np.array(offsets), orders=orders, end_sites=sites,
                  unit=f"asf length {asf.units.get('length', '1')}")
    return sk


def read_asf(path, **opts) -> Recording:
    """Read an ASF skeleton: a :class:`Recording` whose motion has the skeleton and no frames.

    Parameters
    ----------
    path : str or os.PathLike
        A local ASF file.
    **opts
        Only ``rate`` (Hz, default 120) is taken.

    Returns
    -------
    Recording

    Raises
    ------
    FormatError
        If it is not a readable ASF file.
    ParameterError
        If another option is given.
    """
    rate = float(opts.pop("rate", 120.0))
    if opts:
        raise ParameterError(f"read_asf takes only rate=; got {sorted(opts)}")
    path = str(path)
    asf = parse_asf(read_lines(path), path)
    sk = _skeleton(asf)
    motion = Motion(sk, np.zeros((len(sk), 0, 4)), rate, up_axis="y")
    return Recording(motion=motion, metadata=_meta_asf(asf, sk, path, "asf"))


def _meta_asf(asf, sk, path, fmt):
    return {"format": fmt, "path": path, "n_joints": len(sk), "n_bones": len(asf.bones), "joints": sk.names,
            "length_scale": float(asf.units.get("length", 1.0)), "angle_unit": asf.units.get("angle", "deg"),
            "n_frames": 0, "rate": None, "up_axis": "y", "up_axis_source": "convention"}


def _find_asf(amc: Path) -> Path:
    stem = amc.stem
    cands = []
    m = re.match(r"^(.*?)[_-]\d+$", stem)
    if m:
        cands.append(amc.with_name(m.group(1) + ".asf"))
        cands.append(amc.with_name(m.group(1) + ".ASF"))
    for c in cands:
        if c.is_file():
            return c
    found = sorted(amc.parent.glob("*.asf")) + sorted(amc.parent.glob("*.ASF"))
    if len(found) == 1:
        return found[0]
    raise FormatError("no ASF skeleton found beside the AMC file; pass asf=PATH", str(amc))


def read_amc(path, asf=None, rate: float = 120.0) -> Recording:
    """Read an AMC motion with its ASF skeleton into a :class:`Recording` with a :class:`Motion`.

    Parameters
    ----------
    path : str or os.PathLike
        A local AMC file.
    asf : str or os.PathLike, optional
        Its ASF skeleton; ``None`` looks beside it (``07_01.amc`` → ``07.asf``).
    rate : float
        Frames per second (AMC does not say; CMU's are 120 Hz).

    Returns
    -------
    Recording

    Raises
    ------
    FormatError
        If a file is not readable, or no ASF is found.
    """
    path = str(path)
    asf_path = Path(asf) if asf is not None else _find_asf(Path(path))
    skel = parse_asf(read_lines(asf_path), str(asf_path))
    sk = _skeleton(skel)
    lines, cut = read_text_lines(path)
    last = max((k for k, ln in enumerate(lines, start=1) if ln.strip()), default=0)
    degrees = skel.degrees
    frames: list[int] = []
    frame_lines: list[int] = []
    values: dict[str, list] = {n: [] for n in sk.names}
    dofs = {n: skel.bones[n]["dof"] for n in sk.names[1:]}
    dofs["root"] = [x.lower() for x in skel.root_order]
    current: set[str] | None = None
    always: set[str] | None = None  # the bones with dofs that every finished frame holds
    short_end = False               # the file ends inside a bone line short of values
    for k, raw in enumerate(lines, start=1):
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        if s.startswith(":"):
            if s.upper().startswith(":RADIANS"):
                degrees = False
            elif s.upper().startswith(":DEGREES"):
                degrees = True
            continue
        t = s.split()
        if len(t) == 1 and t[0].isdigit():
            if current is not None:
                _close_frame(values, current, dofs)
                held = {b for b in current if dofs[b]}
                always = held if always is None else always & held
            frames.append(int(t[0]))
            frame_lines.append(k)
            current = set()
            continue
        if current is None:
            raise FormatError(f"bone data {s[:30]!r} before the first frame number", path, line=k)
        name = t[0]
        if name not in values:
            raise FormatError(f"unknown bone {name!r} (not in {asf_path.name})", path, line=k)
        if name in current:
            raise FormatError(f"bone {name!r} twice in frame {frames[-1]}", path, line=k)
        nums = _nums(t[1:], path, k, f"bone {name!r}", allow_nan=True)
        if cut and k == last and len(nums) < len(dofs[name]):
            short_end = True
            break
        if len(nums) != len(dofs[name]):
            raise FormatError(f"bone {name!r} has {len(dofs[name])} dofs, found {len(nums)} values",
                              path, line=k)
        values[name].append(nums)
        current.add(name)
    if current is None:
        raise FormatError("no frames in the AMC file", path, line=len(lines))
    missing = sorted((always or set()) - current)
    if short_end or missing:
        if short_end:
            why = f"the file ends inside line {last}"
        else:
            shown = ", ".join(missing[:3]) + (", ..." if len(missing) > 3 else "")
            why = f"{len(missing)} of the bones every other frame holds are missing: {shown}"
        warnings.warn(FormatWarning(f"{path}: line {frame_lines[-1]}: the last frame ({frames[-1]}) is cut short "
                                    f"({why}; truncated file?); it is dropped, {len(frames) - 1} frames read"),
                      stacklevel=2)
        for name in current:
            values[name].pop()
        frames.pop()
        frame_lines.pop()
        if not frames:
            raise FormatError("no whole frame in the AMC file (truncated?)", path, line=last)
    else:
        _close_frame(values, current, dofs)
    if frames != list(range(frames[0], frames[0] + len(frames))):
        bad = next(i for i in range(1, len(frames)) if frames[i] != frames[i - 1] + 1)
        raise FormatError(f"frame numbers jump from {frames[bad - 1]} to {frames[bad]}", path, line=frame_lines[bad])
    n = len(frames)
    rot = np.empty((len(sk), n, 4))
    trans = np.zeros((n, 3))
    for i, name in enumerate(sk.names):
        arr = np.array(values[name], dtype=np.float64).reshape(n, len(dofs[name]))
        ang = np.zeros((n, 3))
        for c, d in enumerate(dofs[name]):
            if d[0] == "r":
                ang[:, "xyz".index(d[1])] = arr[:, c]
            elif d[0] == "t" and name == "root":
                trans[:, "xyz".index(d[1])] = arr[:, c]
        if name == "root":
            axis, order = skel.root_orientation, skel.root_axis
        else:
            axis, order = skel.bones[name]["axis"], skel.bones[name]["axis_order"]
        if np.isnan(ang).any():
            rot[i] = np.nan
            good = ~np.isnan(ang).any(axis=1)
            rot[i, good] = _bone_rotation(axis, order, ang[good], degrees)
        else:
            rot[i] = _bone_rotation(axis, order, ang, degrees)
    motion = Motion(sk, rot, rate, start=(frames[0] - 1) / rate,
                    translations={0: trans + skel.root_position}, name=Path(path).stem, up_axis="y")
    meta = _meta_asf(skel, sk, path, "amc")
    meta.update(asf=str(asf_path), n_frames=n, rate=rate, first_frame=frames[0] - 1,
                duration=motion.duration)
    return Recording(motion=motion, metadata=meta)


def _close_frame(values, current, dofs) -> None:
    """End a frame: a bone absent from it gets NaN (none needed for a bone without dofs)."""
    for name, vals in values.items():
        if name not in current:
            vals.append([np.nan] * len(dofs[name]))


def read_amc_header(path) -> dict:
    """Frame count by scanning the frame-number lines (no bone values parsed)."""
    path = str(path)
    n = 0
    first = None
    with open(path, "rb") as fh:
        for raw in fh:
            s = raw.strip()
            if s.isdigit():
                n += 1
                if first is None:
                    first = int(s)
    return {"format": "amc", "path": path, "n_frames": n, "rate": 120.0,
            "first_frame": (first or 1) - 1, "duration": (n - 1) / 120.0 if n else 0.0,
            "up_axis": "y", "up_axis_source": "convention"}


def sniff_asf(head: bytes) -> bool:
    return b":bonedata" in head.lower() or b":root" in head.lower() or b":units" in head.lower()


def sniff_amc(head: bytes) -> bool:
    h = head.upper()
    return b":FULLY-SPECIFIED" in h or b":DEGREES" in h or b":RADIANS" in h


def _formats():
    from mocapflow.io import Format

    return [Format("asf", (".asf",), read_asf, None, None, sniff_asf, "Acclaim ASF skeleton (CMU)"),
            Format("amc", (".amc",), read_amc, None, read_amc_header, sniff_amc,
                   "Acclaim AMC motion with its ASF skeleton (CMU)")]


def __getattr__(name):
    if name == "FORMATS":
        return _formats()
    raise AttributeError(name)

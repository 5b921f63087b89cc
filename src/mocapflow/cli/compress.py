"""``mocapflow compress IN OUT`` and ``mocapflow decompress IN OUT``: the error-bounded motion codec.

``compress`` reads any motion file (BVH, ASF/AMC...) and writes a ``.mfc`` stream in which
every joint and end site stays within the tolerance of the original on every frame, in
world space: ``--tolerance`` as a length (a bare number is in the skeleton's unit;
``0.85mm``, ``0.1cm``... need ``--unit``, the length of one skeleton unit) or
``--tolerance-share`` of the skeleton's height (default 0.0005, i.e. 0.05 %).
``decompress`` writes a ``.mfc`` back as a motion file (BVH by default; the format follows
OUT's extension). With a folder as IN, every file in it (recursively) is converted into
the folder OUT, keeping relative paths, with a progress bar on a terminal; a file that
fails is reported on one line and the others go on. Exit status 2 when any input was bad.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from mocapflow.errors import FormatError, ParameterError

_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "in": 0.0254}
_MOTION_SUFFIXES = (".bvh", ".amc")


def parse_length(text: str, unit: str | None) -> float:
    """A tolerance in skeleton units from ``"0.5"`` (skeleton units) or ``"0.85mm"`` with ``unit`` the
    length of one skeleton unit (``"cm"``, ``"mm"``, ``"m"``, ``"in"``).

    Parameters
    ----------
    text : str
        ``--tolerance``: a positive number, optionally with a unit suffix (``mm``, ``cm``, ``m``, ``in``).
    unit : str or None
        ``--unit``: what one skeleton unit is; needed only when ``text`` has a suffix.

    Returns
    -------
    float
        The tolerance in skeleton units.

    Raises
    ------
    ParameterError
        Not a positive length, an unknown unit, or a suffix without ``unit``.
    """
    m = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-z]*)\s*", str(text))
    if not m:
        raise ParameterError(f"--tolerance must be a length such as 0.05 or 0.85mm; got {text!r}")
    value, suffix = float(m.group(1)), m.group(2)
    if value <= 0:
        raise ParameterError(f"--tolerance must be positive; got {text!r}")
    if not suffix:
        return value
    if suffix not in _UNITS:
        raise ParameterError(f"unknown length unit {suffix!r} in --tolerance; known: {sorted(_UNITS)}")
    if unit is None:
        raise ParameterError(f"--tolerance {text} has a unit: say what one skeleton unit is with --unit "
                             f"({', '.join(sorted(_UNITS))}), or give a bare number in skeleton units")
    if unit not in _UNITS:
        raise ParameterError(f"--unit must be one of {sorted(_UNITS)}; got {unit!r}")
    return value * _UNITS[suffix] / _UNITS[unit]


class _Bar:
    """A rich progress bar on a terminal, nothing otherwise (the per-file lines say enough)."""

    def __init__(self, total: int, what: str) -> None:
        self.bar = None
        if total > 1 and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self.bar = Progress(TextColumn(what), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                                console=Console(stderr=True), transient=True)
            self.task = self.bar.add_task(what, total=total)
            self.bar.start()

    def advance(self) -> None:
        if self.bar is not None:
            self.bar.advance(self.task)

    def print(self, text: str, err: bool = False) -> None:
        if self.bar is not None:
            self.bar.console.print(text, markup=False, highlight=False)
        else:
            print(text, file=sys.stderr if err else sys.stdout)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def _pairs(src: Path, dst: Path, suffixes: tuple[str, ...], out_suffix: str) -> list[tuple[Path, Path]]:
    if not src.exists():
        raise ParameterError(f"{src}: no such file or folder")
    if src.is_dir():
        if dst.exists() and not dst.is_dir():
            raise ParameterError(f"{dst}: IN is a folder, so OUT must be a folder")
        files = sorted(p for p in src.rglob("*") if p.is_file() and p.suffix.lower() in suffixes)
        if not files:
            raise ParameterError(f"{src}: no {'/'.join(suffixes)} files in this folder")
        return [(p, (dst / p.relative_to(src)).with_suffix(out_suffix)) for p in files]
    if dst.is_dir():
        return [(src, (dst / src.name).with_suffix(out_suffix))]
    return [(src, dst)]


def _each(pairs, what: str, convert) -> int:
    bar = _Bar(len(pairs), what)
    bad = 0
    try:
        for src, dst in pairs:
            try:
                bar.print(convert(src, dst))
            except (ParameterError, FormatError) as exc:
                if len(pairs) == 1:
                    raise
                bad += 1
                bar.print(f"mocapflow {what}: error: {src}: {str(exc).splitlines()[0]}", err=True)
            bar.advance()
    finally:
        bar.close()
    if len(pairs) > 1:
        print(f"{len(pairs) - bad} of {len(pairs)} files written")
    return 2 if bad else 0


def _write_bytes(path: Path, data: bytes) -> None:
    from mocapflow.atomic import atomic_write

    with atomic_write(path, "wb") as fh:
        fh.write(data)


def run_compress(args: argparse.Namespace) -> int:
    """Run ``mocapflow compress``: encode each motion file as a ``.mfc`` within its tolerance.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``tolerance`` (a length), ``tolerance_share`` (of the skeleton's height)
        and ``unit`` as parsed by :func:`add_parser`.

    Returns
    -------
    int
        The exit status: 0, or 2 when a file could not be converted.

    Raises
    ------
    ParameterError
        Both tolerances given, a share outside (0, 1) or a length that cannot be read.
    """
    from mocapflow import io as mio
    from mocapflow.io.codec import encode_motion, read_header, reference_length

    if args.tolerance is not None and args.tolerance_share is not None:
        raise ParameterError("give --tolerance or --tolerance-share, not both")
    share = 0.0005 if args.tolerance_share is None else float(args.tolerance_share)
    if not 0 < share < 1:
        raise ParameterError(f"--tolerance-share must be in (0, 1); got {share}")
    tol_arg = None if args.tolerance is None else parse_length(args.tolerance, args.unit)

    def convert(src: Path, dst: Path) -> str:
        motion = mio.read(str(src)).motion
        if motion is None or motion.n_frames == 0:
            raise FormatError("holds no motion frames to compress", str(src))
        tol = tol_arg if tol_arg is not None else share * reference_length(motion)
        data = encode_motion(motion, tolerance=tol)
        _write_bytes(dst, data)
        h = read_header(data)
        seconds = motion.n_frames / motion.rate
        return (f"{src} -> {dst}: {len(data)} bytes ({len(data) / motion.n_joints / seconds:.1f} bytes per joint "
                f"per second, {src.stat().st_size / len(data):.1f}:1 against the file), max error "
                f"{h['max_error']:.4g} <= tolerance {tol:.4g}")

    pairs = _pairs(Path(args.input), Path(args.output), _MOTION_SUFFIXES, ".mfc")
    return _each(pairs, "compress", convert)


def run_decompress(args: argparse.Namespace) -> int:
    """Run ``mocapflow decompress``: write each ``.mfc`` back as a motion file (BVH by default).

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output`` and ``to`` (the format of files written into a folder).

    Returns
    -------
    int
        The exit status: 0, or 2 when a file could not be converted.
    """
    from mocapflow import io as mio
    from mocapflow.data.recording import Recording
    from mocapflow.io.mfc import read_mfc

    out_suffix = "." + args.to.lower().lstrip(".")

    def convert(src: Path, dst: Path) -> str:
        rec = read_mfc(str(src))
        motion = rec.motion
        mio.write(Recording(motion=motion, metadata={"name": motion.name}), str(dst))
        return f"{src} -> {dst}: {motion.n_joints} joints, {motion.n_frames} frames @ {motion.rate:g} Hz"

    src, dst = Path(args.input), Path(args.output)
    if not src.is_dir() and not dst.is_dir() and dst.suffix == "":
        raise ParameterError(f"{dst}: give OUT an extension (.bvh) or an existing folder")
    return _each(_pairs(src, dst, (".mfc",), out_suffix), "decompress", convert)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``compress`` and ``decompress`` sub-parsers to ``sub`` (the ``mocapflow`` command's sub-parsers).

    Parameters
    ----------
    sub : argparse._SubParsersAction
        What :func:`mocapflow.cli.build_parser` adds the commands to.
    """
    p = sub.add_parser("compress", help="compress motion files with a guaranteed world-space error bound (.mfc)",
                       description=__doc__)
    p.add_argument("input", help="a motion file (BVH, AMC...) or a folder of them")
    p.add_argument("output", help="the .mfc file, or a folder for a folder")
    p.add_argument("--tolerance", default=None, metavar="LENGTH",
                   help="largest error of any joint or end site: a number in skeleton units, or 0.85mm with --unit")
    p.add_argument("--tolerance-share", type=float, default=None, metavar="SHARE",
                   help="tolerance as a share of the skeleton's height (default 0.0005 = 0.05%%)")
    p.add_argument("--unit", default=None, choices=sorted(_UNITS), help="the length of one skeleton unit")
    p.set_defaults(func=run_compress)
    d = sub.add_parser("decompress", help="decode .mfc files back to motion files (BVH)", description=__doc__)
    d.add_argument("input", help="a .mfc file or a folder of them")
    d.add_argument("output", help="the motion file to write (.bvh), or a folder for a folder")
    d.add_argument("--to", default="bvh", help="format of the files written into a folder (default bvh)")
    d.set_defaults(func=run_decompress)

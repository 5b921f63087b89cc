"""``mocapflow info FILE``: a readable summary of a motion file.

Prints the format, duration, rate, frame count, joints or markers, analog
channels, model outputs stored as points, events, the share of missing samples
and the vertical axis with where it came from. A file that cannot be read
gives one line on stderr and exit code 2 (through the CLI frame).
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np


_SOURCES = {"file": "from the file", "convention": "the format's convention", "data": "detected from the data",
            "default": "default: nothing in the file to tell", "user": "as given"}


def _names(names, limit=8) -> str:
    names = list(names)
    shown = ", ".join(names[:limit])
    return shown + (f", ... (+{len(names) - limit})" if len(names) > limit else "")


def summarize(rec) -> list[str]:
    """The summary lines of a :class:`~mocapflow.data.Recording`.

    Parameters
    ----------
    rec : Recording
        A recording as read (its motion, markers, analogs, channels, events and metadata).

    Returns
    -------
    list of str
        The lines ``mocapflow info`` prints, without line ends.
    """
    md = rec.metadata
    out = [f"File:      {md.get('path', '')}", f"Format:    {rec.format.upper()}"]
    m, mk, an, ch = rec.motion, rec.markers, rec.analogs, rec.channels
    rate = md.get("rate")
    frames = md.get("n_frames")
    if m is not None:
        rate, frames = m.rate, m.n_frames
    elif mk is not None:
        rate, frames = mk.rate, mk.n_frames
    if frames is not None:
        out.append(f"Frames:    {frames}")
    if rate:
        out.append(f"Rate:      {rate:.6g} Hz")
    if md.get("duration") is not None or (rate and frames):
        dur = md.get("duration")
        if dur is None:
            dur = (frames - 1) / rate if frames else 0.0
        out.append(f"Duration:  {dur:.3f} s")
    if "start" in md and md["start"]:
        first = f" (first frame {md['first_frame']})" if "first_frame" in md else ""
        out.append(f"Start:     {md['start']:.4g} s{first}")
    if m is not None:
        sk = m.skeleton
        orders = sorted(set(sk.orders))
        out.append(f"Joints:    {len(sk)} ({len(sk.end_sites)} end sites; rotation orders {', '.join(orders)})")
        out.append(f"           {_names(sk.names)}")
        if m.n_frames:
            gap = float(np.isnan(m.rotations).any(axis=-1).mean())
            out.append(f"Gaps:      {100 * gap:.1f}% of joint samples missing")
    if mk is not None:
        out.append(f"Markers:   {mk.n_markers}" + (f" ({mk.unit})" if mk.unit else ""))
        out.append(f"           {_names(mk.labels)}")
        out.append(f"Gaps:      {100 * mk.nan_fraction:.1f}% of marker samples missing")
    if an is not None:
        out.append(f"Analogs:   {an.n_channels} channels @ {an.rate:.6g} Hz, {an.n_samples} samples")
        out.append(f"           {_names(an.labels)}")
    if ch:
        first = next(iter(ch.values()))
        when = f"@ {first.rate:.6g} Hz" if first.uniform else "at explicit times"
        nan = float(np.mean([np.isnan(c.values).mean() for c in ch.values()]))
        out.append(f"Channels:  {len(ch)} {when}, {len(first)} samples"
                   + (" (stored in degrees)" if md.get("in_degrees") else ""))
        out.append(f"           {_names(ch)}")
        out.append(f"Gaps:      {100 * nan:.1f}% of channel samples missing")
    groups = md.get("model_outputs") or {}
    if groups:
        kinds = [f"{len(names)} {kind}" + (f" ({ch[names[0]].unit})" if names[0] in ch and ch[names[0]].unit else "")
                 for kind, names in groups.items() if names]
        out.append(f"Outputs:   {', '.join(kinds)} (model outputs, as channels)")
    if rec.up_axis:
        out.append(f"Up axis:   {rec.up_axis.upper()} ({_SOURCES.get(md.get('up_axis_source'), 'source unknown')})")
    ev = rec.events
    if len(ev):
        labels = sorted({f"{e.context} {e.label}".strip() for e in ev})
        out.append(f"Events:    {len(ev)} ({_names(labels, 4)}), {ev.times.min():.3f}-{ev.times.max():.3f} s")
    else:
        out.append("Events:    none")
    for key, label in (("processor", "Processor:"), ("manufacturer", "Maker:"), ("unit", "Unit:")):
        if md.get(key):
            out.append(f"{label:<11}{md[key]}")
    return out


def _is_mfc(args: argparse.Namespace) -> bool:
    from mocapflow.io.mfc import sniff_mfc

    if args.format not in (None, "mfc"):
        return False
    try:
        with open(args.file, "rb") as fh:
            return sniff_mfc(fh.read(4))
    except OSError:
        return False


def _read_mfc(path):
    from mocapflow.io.mfc import read_mfc

    return read_mfc(path)


def run(args: argparse.Namespace) -> int:
    """Run ``mocapflow info FILE``: print the summary of a file and the format warnings met reading it.

    Parameters
    ----------
    args : argparse.Namespace
        ``file`` (a path or fsspec URL) and ``format`` (``None``: chosen from the file).

    Returns
    -------
    int
        0.
    """
    from mocapflow import io as mio

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec = mio.read(args.file, format=args.format) if not _is_mfc(args) else _read_mfc(args.file)
        lines = summarize(rec)
        if rec.format == "mfc":  # a compressed motion: its stream header (mocapflow.io.mfc)
            from mocapflow.io.mfc import header_lines

            lines += header_lines(rec.metadata)
    for line in lines:
        print(line)
    for w in caught:
        if issubclass(w.category, mio.FormatWarning):
            print(f"Warning:   {str(w.message).split(': ', 1)[-1]}")
    return 0


def add_parser(subparsers) -> None:
    """Add the ``info`` sub-parser to ``subparsers`` (the ``mocapflow`` command's sub-parsers).

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = subparsers.add_parser("info", help="summarise a motion file (BVH, C3D, TRC, MOT, CSV, ASF/AMC)",
                              description=__doc__.splitlines()[0])
    p.add_argument("file", help="path or fsspec URL of the file")
    p.add_argument("--format", default=None, help="force a format (bvh, c3d, trc, mot, csv, amc, asf)")
    p.set_defaults(func=run)

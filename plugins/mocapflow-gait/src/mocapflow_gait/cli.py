"""``mocapflow gait report SESSION... --out DIR``: the gait report of a session of walks.

SESSION is a folder, a glob or a list of trial files (C3D; TRC with its OpenSim MOT).
Writes ``report.html``, ``report.pdf``, ``cycles.csv`` and ``spatiotemporal.csv`` into DIR.
``--executor processes`` analyses the trials on worker processes (the session's nodes on
mocapflow's executor), side by side; the report is drawn here once they are done.
``--reference REF.json`` draws a normal band and scores the session against it (GPS,
GVS, MAP); ``--make-reference OUT.json`` saves the session's own mean +/- SD as a
reference (and, without ``--reference``, the report is drawn against it).

A plug-in sub-command (entry point ``gait`` in the group ``mocapflow.commands``).
Errors print as one line; exit status 2 for bad input.
"""

from __future__ import annotations

import argparse
import glob
from pathlib import Path

from mocapflow.errors import ParameterError

__all__ = ["run", "add_parser"]


def _trials(items: list[str]):
    for item in items:
        if not glob.has_magic(item) and not Path(item).exists():
            raise ParameterError(f"{item}: no such file or folder")
    return items[0] if len(items) == 1 else [Path(p) for p in items]


def run(args: argparse.Namespace) -> int:
    """Run ``mocapflow gait report`` with the parsed ``args``; prints what was written and returns 0.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    from mocapflow_gait.reference import Reference
    from mocapflow_gait.report import write_report
    from mocapflow_gait.session import analyse

    trials = _trials(args.session)
    reference = Reference.load(args.reference) if args.reference else None
    executor = None if args.executor == "inline" else args.executor
    session = analyse(trials, events=args.events, body_mass=args.body_mass, executor=executor, workers=args.workers)
    if args.make_reference:
        made = Reference.from_session(session)
        made.save(args.make_reference)
        print(f"reference: {args.make_reference} ({len(made.variables)} variables, "
              f"{max(made.n_cycles.values())} cycles of {len(made.trials)} trials)")
        reference = reference if reference is not None else made
    paths = write_report(session, args.out, reference=reference)
    found, curves = (t[["trial", "side", "cycle"]].drop_duplicates() for t in (session.spatiotemporal, session.cycles))
    print(f"{len(session.trials)} trials, cycles left {int((found['side'] == 'L').sum())} right "
          f"{int((found['side'] == 'R').sum())} (with curves {int((curves['side'] == 'L').sum())} and "
          f"{int((curves['side'] == 'R').sum())}), {len(session.excluded)} excluded, {len(session.warnings)} warnings")
    if reference is not None:
        from mocapflow_gait.reference import gait_scores

        gps = gait_scores(session, reference).gps.set_index("side")["gps"]
        print("GPS " + ", ".join(f"{side} {value:.2f} deg" for side, value in gps.items()))
    for kind, path in paths.items():
        print(f"{kind}: {path}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``gait`` command (and its ``report`` sub-command) to mocapflow's ``sub`` parsers.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        mocapflow's sub-command parsers.
    """
    p = sub.add_parser("gait", help="gait analysis of a session of walks (plug-in mocapflow-gait)",
                       description="Gait analysis of a session of walks.")
    commands = p.add_subparsers(dest="gait_command", metavar="COMMAND", required=True)
    r = commands.add_parser("report", help="write the HTML/PDF report and the CSV tables of a session",
                            description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("session", nargs="+", metavar="SESSION", help="a folder, a glob, or trial files")
    r.add_argument("--out", required=True, metavar="DIR", help="the folder to write the report into")
    r.add_argument("--reference", metavar="REF.json", help="a normal reference (from --make-reference)")
    r.add_argument("--make-reference", metavar="OUT.json", help="save this session's mean +/- SD as a reference")
    r.add_argument("--events", default="auto", choices=["auto", "stored", "detected", "both"],
                   help="which events to cut cycles at (default auto: stored, then detected)")
    r.add_argument("--body-mass", type=float, default=None, metavar="KG",
                   help="body mass for the kinetics (default: the file's PROCESSING:Bodymass)")
    r.add_argument("--executor", default="inline", choices=["inline", "threads", "processes", "dask"],
                   help="where the trials are analysed (default inline: one after the other in this process; "
                        "processes: the session's nodes on worker processes)")
    r.add_argument("--workers", type=int, default=None, metavar="N",
                   help="threads or processes of the executor (default: one per CPU)")
    r.set_defaults(func=run)

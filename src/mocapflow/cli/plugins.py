"""``mocapflow plugins``: the installed plug-ins, their versions, what each registered, and failures."""

from __future__ import annotations

import argparse
import json


def run(args: argparse.Namespace) -> int:
    """Run ``mocapflow plugins``: list the installed plug-ins, their state and what they registered.

    Parameters
    ----------
    args : argparse.Namespace
        ``json`` (print JSON) and ``verbose`` (the traceback of a plug-in that failed).

    Returns
    -------
    int
        0 when every plug-in loaded, else 1.
    """
    from mocapflow.plugins import plugins

    found = plugins()
    if args.json:
        print(json.dumps([p.to_dict() for p in found], indent=2))
        return 0 if all(p.ok for p in found) else 1
    if not found:
        print("No plug-ins installed (entry point group 'mocapflow.plugins').")
        return 0
    for p in found:
        state = "ok" if p.ok else "FAILED"
        print(f"{p.name}  {p.distribution or '?'} {p.version or ''}  [{state}]  ({p.value})")
        for kind, ids in sorted(p.registered.items()):
            print(f"    {kind}s: {', '.join(ids)}")
        if not p.ok:
            print(f"    error: {p.error}")
            if args.verbose:
                print("    " + p.traceback.rstrip().replace("\n", "\n    "))
    return 0 if all(p.ok for p in found) else 1


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``plugins`` sub-parser to ``sub`` (the ``mocapflow`` command's sub-parsers).

    Parameters
    ----------
    sub : argparse._SubParsersAction
        What :func:`mocapflow.cli.build_parser` adds the commands to.
    """
    p = sub.add_parser("plugins", help="list installed plug-ins and what they registered", description=__doc__)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("-v", "--verbose", action="store_true", help="show the traceback of failed plug-ins")
    p.set_defaults(func=run)

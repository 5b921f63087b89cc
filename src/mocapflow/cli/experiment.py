"""``mocapflow experiment paper``: reproduce the paper's Tables 1 and 2 (and more) and write a report."""

from __future__ import annotations

import argparse
from pathlib import Path

from mocapflow.errors import ParameterError

#: The folder of further recordings used when ``--data`` is not given (if it exists).
DEFAULT_SHARED = Path("../shared/data")
AUTO_SEEDS_QUICK, AUTO_SEEDS_FULL = 1, 4
"""Noise seeds of the report's automatic-denoising section: the quick run (``make run``) and ``--full``."""


def run(args: argparse.Namespace) -> int:
    """Run ``mocapflow experiment paper``: reproduce the paper's experiments and write the report.

    Parameters
    ----------
    args : argparse.Namespace
        ``data`` (folders), ``out``, ``seeds`` (at least 2), ``executor`` and ``full``.

    Returns
    -------
    int
        0 once the report is written.
    """
    from mocapflow.experiments.paper import run_paper

    data = list(args.data or [])
    if not data and DEFAULT_SHARED.is_dir():
        data = [DEFAULT_SHARED]
    for d in data:
        if not Path(d).is_dir():
            raise ParameterError(f"--data {d}: not a folder")
    if args.seeds < 2:
        raise ParameterError(f"--seeds must be at least 2 (for a standard deviation), got {args.seeds}")
    report = run_paper(args.out, data=data, seeds=args.seeds, executor=args.executor,
                       auto_seeds=AUTO_SEEDS_FULL if args.full else AUTO_SEEDS_QUICK)
    print(f"Report written to {report}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``experiment`` sub-parser to ``sub`` (the ``mocapflow`` command's sub-parsers).

    Parameters
    ----------
    sub : argparse._SubParsersAction
        What :func:`mocapflow.cli.build_parser` adds the commands to.
    """
    p = sub.add_parser("experiment", help="reproduce the paper's experiments and write a report",
                       description=__doc__)
    p.add_argument("name", choices=["paper"], help="which experiment (paper: section 2.5 and beyond)")
    p.add_argument("--data", action="append", type=Path, metavar="PATH",
                   help="a folder of further recordings for the all-joints protocol (repeatable; "
                        f"default: {DEFAULT_SHARED} when it exists)")
    p.add_argument("--out", type=Path, default=Path("out/paper"), help="output folder (default out/paper)")
    p.add_argument("--seeds", type=int, default=20, help="noise seeds per Table 1 row (default 20)")
    p.add_argument("--executor", choices=["inline", "threads", "processes"], default="threads",
                   help="how the graphs run (default threads; the automatic-denoising cases run on "
                        "processes unless inline)")
    p.add_argument("--full", action="store_true",
                   help=f"the full run: {AUTO_SEEDS_FULL} noise seeds in the automatic-denoising section "
                        f"(default {AUTO_SEEDS_QUICK}, a few times faster)")
    p.set_defaults(func=run)

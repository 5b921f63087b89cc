"""The ``mocapflow`` command line.

Each sub-command lives in its own module of this package, named in
:data:`COMMANDS`, exposing ``add_parser(subparsers)`` that registers the
sub-command and sets ``func`` (``args -> int`` exit code) as its default.

Exit codes: 0 success, 1 a job failed, 2 invalid input or arguments. Errors
derived from :class:`mocapflow.errors.MocapflowError` print as one line on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from mocapflow import __version__
from mocapflow.errors import FormatError, GraphError, MocapflowError, ParameterError

COMMANDS = ["demo", "info", "experiment", "run", "serve", "plugins", "compress"]
"""Sub-command modules, in the order ``--help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mocapflow", description="Process motion-capture data: transforms, parsers, data-flow graphs.")
    parser.add_argument("--version", action="version", version=f"mocapflow {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"mocapflow.cli.{name}").add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (ParameterError, FormatError, GraphError) as exc:
        print(f"mocapflow {args.command}: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        for line in str(exc).splitlines()[1:]:
            print(line, file=sys.stderr)
        return 2
    except MocapflowError as exc:
        print(f"mocapflow {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"mocapflow {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""The ``mocapflow`` command line.

Each sub-command lives in its own module of this package, named in
:data:`COMMANDS`, exposing ``add_parser(subparsers)`` that registers the
sub-command and sets ``func`` (``args -> int`` exit code) as its default.

Plug-ins add sub-commands through the entry-point group ``mocapflow.commands``
(:data:`COMMAND_GROUP`): each entry point names a module with the same
``add_parser(subparsers)``, registering a sub-command named as the entry point.
A plug-in command that fails to load, or whose name a built-in already has, is
skipped with one line on stderr; the other commands work.

Exit codes: 0 success, 1 a job failed, 2 invalid input or arguments. Errors
derived from :class:`mocapflow.errors.MocapflowError` print as one line on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata as metadata
import sys

from mocapflow import __version__
from mocapflow.errors import FormatError, GraphError, MocapflowError, ParameterError

COMMANDS = ["demo", "info", "experiment", "run", "serve", "plugins", "compress"]
"""Sub-command modules, in the order ``--help`` lists them."""

COMMAND_GROUP = "mocapflow.commands"
"""Entry-point group of plug-ins' sub-command modules (listed after the built-in ones)."""


def _add_plugin_commands(sub: argparse._SubParsersAction) -> None:
    for ep in sorted(metadata.entry_points(group=COMMAND_GROUP), key=lambda e: e.name):
        if ep.name in sub.choices:
            print(f"mocapflow: plug-in command {ep.name!r} ({ep.value}) skipped: the name is taken", file=sys.stderr)
            continue
        try:
            ep.load().add_parser(sub)
        except Exception as exc:  # noqa: BLE001 - a broken plug-in must not break the CLI
            print(f"mocapflow: plug-in command {ep.name!r} ({ep.value}) failed to load: "
                  f"{type(exc).__name__}: {exc}", file=sys.stderr)


def build_parser() -> argparse.ArgumentParser:
    """The ``mocapflow`` argument parser: every built-in command and those the plug-ins add.

    Returns
    -------
    argparse.ArgumentParser
        With one sub-parser per command; each sets ``func``, the function that runs it.
    """
    parser = argparse.ArgumentParser(
        prog="mocapflow", description="Process motion-capture data: transforms, parsers, data-flow graphs.")
    parser.add_argument("--version", action="version", version=f"mocapflow {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"mocapflow.cli.{name}").add_parser(sub)
    _add_plugin_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the process exit code.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``mocapflow`` (``None``: ``sys.argv[1:]``).

    Returns
    -------
    int
        The command's own (0: success); 2 for bad input or no command (a one-line error on stderr), 1 for
        another mocapflow error, 130 when interrupted.
    """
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

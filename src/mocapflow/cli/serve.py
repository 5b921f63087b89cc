"""``mocapflow serve``: the web workbench (editor and API) on a loopback port.

::

    mocapflow serve [--workspace DIR] [--host 127.0.0.1] [--port N] [--no-browser] [--token T]
                    [--allow-remote] [--scheduler ADDRESS]

Prints ``mocapflow workbench: http://127.0.0.1:PORT/?token=TOKEN`` and opens
it in the browser unless ``--no-browser``. ``--port 0`` (the default is
8765) takes a free port. Without ``--workspace`` the default workspace is used
(``$MOCAPFLOW_WORKSPACE`` or ``~/.local/share/mocapflow/workspace``, created
with the example graphs). The server runs in the workspace folder, so relative
paths in node settings (results files, figures) land there. A host that is not
loopback is refused unless ``--allow-remote`` (see ``docs/security.md``). Runs the editor starts on ``dask``
share one cluster while the server runs: the scheduler at ``--scheduler``, or a ``LocalCluster`` that the first
of them starts (its start-up paid once) and the server ends when it stops.
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import secrets
import socket
import sys
import threading
import webbrowser
from pathlib import Path

from mocapflow.errors import ParameterError
from mocapflow.flow.executors.heap import reuse_freed_memory

#: The port ``mocapflow serve`` listens on by default.
DEFAULT_PORT = 8765


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an IP address) is this machine only.

    Parameters
    ----------
    host : str
        ``localhost``, ``127.0.0.1``, ``::1``... or any address.

    Returns
    -------
    bool
        ``True`` for the loopback names and any loopback IP address.
    """
    from mocapflow.server.security import LOOPBACK

    if host in LOOPBACK:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def bind(host: str, port: int) -> socket.socket:
    """A listening socket on ``host:port`` (``port`` 0: a free one); :class:`ParameterError` if impossible.

    Parameters
    ----------
    host : str
        The address to bind (IPv6 if it has a ``:``).
    port : int
        The TCP port; 0 for a free one.

    Returns
    -------
    socket.socket
        Bound and listening.

    Raises
    ------
    ParameterError
        The address cannot be bound (in use, not this machine's).
    """
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise ParameterError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    sock.listen(128)
    return sock


def serve(args: argparse.Namespace) -> int:
    """Run ``mocapflow serve``: start the web workbench on a port and open the browser.

    Parameters
    ----------
    args : argparse.Namespace
        ``workspace``, ``host``, ``port`` (0: a free one), ``no_browser``, ``token``, ``allow_remote``
        and ``max_runs``.

    Returns
    -------
    int
        0 when the server stops.

    Raises
    ------
    ParameterError
        A host that is not loopback without ``--allow-remote``, a token under 8 characters or
        ``--max-runs`` below 1.
    """
    import uvicorn

    from mocapflow.server import create_app
    from mocapflow.server.workspace import prepare

    if not is_loopback(args.host):
        if not args.allow_remote:
            raise ParameterError(f"--host {args.host} is not a loopback address; anyone who can reach it and "
                                 "learns the token can run graphs as you. Add --allow-remote to do it anyway")
        print(f"mocapflow serve: warning: listening on {args.host}, reachable from other machines "
              "(no TLS: the token travels in clear)", file=sys.stderr, flush=True)
    if args.token is not None and len(args.token) < 8:
        raise ParameterError("--token must have at least 8 characters")
    token = args.token or secrets.token_urlsafe(24)
    workspace = prepare(Path(args.workspace) if args.workspace else None)
    sock = bind(args.host, args.port)
    port = sock.getsockname()[1]
    if args.max_runs < 1:
        raise ParameterError(f"--max-runs must be at least 1, got {args.max_runs}")
    app = create_app(workspace, token, args.host, port, max_runs=args.max_runs,
                     keep_runs=max(8, 2 * args.max_runs), scheduler=args.scheduler)
    os.chdir(workspace)
    reuse_freed_memory()  # its runs' jobs, on threads here (mocapflow.flow.executors.heap)
    shown = f"[{args.host}]" if ":" in args.host else args.host
    url = f"http://{shown}:{port}/?token={token}"
    print(f"mocapflow workbench: {url}", flush=True)
    print(f"workspace: {workspace}", flush=True)
    if not args.no_browser:
        threading.Thread(target=webbrowser.open, args=(url,), daemon=True).start()
    config = uvicorn.Config(app, log_level="warning", timeout_graceful_shutdown=3)
    uvicorn.Server(config).run(sockets=[sock])
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``serve`` sub-parser to ``sub`` (the ``mocapflow`` command's sub-parsers).

    Parameters
    ----------
    sub : argparse._SubParsersAction
        What :func:`mocapflow.cli.build_parser` adds the commands to.
    """
    p = sub.add_parser("serve", help="start the web workbench (graph editor and visualisers)",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("--workspace", metavar="DIR", help="the folder of graphs and data (default: the default workspace)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT}; 0: a free port)")
    p.add_argument("--no-browser", action="store_true", help="do not open the browser")
    p.add_argument("--token", help="the access token (default: a random one)")
    p.add_argument("--allow-remote", action="store_true", help="allow a --host that is not loopback")
    p.add_argument("--max-runs", type=int, default=4,
                   help="runs executing at once (default 4; a further start is refused with 429)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="the Dask scheduler the editor's dask runs use (default: a local cluster, started once)")
    p.set_defaults(func=serve)

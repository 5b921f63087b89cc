"""Request checks: token, Host and Origin (DNS rebinding), body size, and workspace path confinement.

:class:`Guard` is a pure ASGI middleware, so it covers HTTP and WebSocket
requests alike, before any route runs. :func:`confine` turns a
workspace-relative path from a request into a real path inside the workspace
or refuses it.
"""

from __future__ import annotations

import json
import secrets
from pathlib import Path, PurePosixPath
from typing import Any, Awaitable, Callable
from urllib.parse import parse_qs

from starlette.concurrency import run_in_threadpool

from mocapflow.server.errors import ApiError, error_response

__all__ = ["Guard", "confine", "load_json", "read_json", "request_json", "allowed_hosts", "MAX_BODY", "MAX_DEPTH",
           "LOOPBACK"]

MAX_BODY = 10 * 1024 * 1024
"""The largest request body accepted (bytes); beyond it, 413. Graph files the server saves and opens too."""

MAX_DEPTH = 100
"""The deepest nesting of arrays and objects a JSON document may have (a graph with 30 levels of groups
nested in groups is about 90 deep); deeper is a 400. Python's parser and encoder recurse, so a body
nested 10^5 deep would otherwise end in a ``RecursionError``."""

#: The host names and addresses that are this machine only.
LOOPBACK = ("127.0.0.1", "localhost", "::1")

Scope = dict[str, Any]
ASGIApp = Callable[[Scope, Callable, Callable], Awaitable[None]]


def allowed_hosts(host: str, port: int) -> set[str]:
    """The ``Host`` header values of the served address: the bind host and, for loopback, its other names.

    Parameters
    ----------
    host : str
        The address the server binds (``"127.0.0.1"``, ``"::1"``, a host name).
    port : int
        Its TCP port.

    Returns
    -------
    set of str
        ``"host:port"`` values (``"[::1]:port"`` for IPv6).
    """
    names = {host} | (set(LOOPBACK) if host in LOOPBACK else set())
    return {f"[{n}]:{port}" if ":" in n else f"{n}:{port}" for n in names}


class Guard:
    """Refuse requests that fail a check, before the application sees them.

    * ``Host`` not one of ``hosts`` → 403; an ``Origin`` header that is not
      ``http://`` + one of them → 403 (both also for WebSockets);
    * a path under ``/api`` without ``token`` (``Authorization: Bearer`` or
      ``?token=``) → 401;
    * a body above ``max_body`` bytes → 413 (by ``Content-Length`` or while reading), read whole before
      the app runs; under ``streamed`` (a path prefix: the uploads) the body goes to the app as it
      arrives, and a ``Content-Length`` above ``max_streamed`` is a 413 (the route counts the rest).
    """

    def __init__(self, app: ASGIApp, token: str, hosts: set[str], max_body: int = MAX_BODY,
                 streamed: str | None = None, max_streamed: int = 0) -> None:
        self.app = app
        self.token = token.encode()
        self.hosts = hosts
        self.origins = {f"http://{h}" for h in hosts}
        self.max_body = max_body
        self.streamed = streamed
        self.max_streamed = max_streamed

    def _streams(self, scope: Scope) -> bool:
        return self.streamed is not None and scope["type"] == "http" and scope["path"].startswith(self.streamed)

    def refusal(self, scope: Scope) -> tuple[int, str] | None:
        """``(status, message)`` if the request must be refused, else ``None``.

        Parameters
        ----------
        scope : dict
            The ASGI scope of an HTTP request or a WebSocket.

        Returns
        -------
        tuple of (int, str) or None
            The HTTP status (400, 401, 403 or 413) and a one-line message.
        """
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        if headers.get("host") not in self.hosts:
            return 403, f"Host {headers.get('host')!r} is not the served address"
        if "origin" in headers and headers["origin"] not in self.origins:
            return 403, f"Origin {headers['origin']!r} is not the served origin"
        if scope["path"] == "/api" or scope["path"].startswith("/api/"):
            auth = headers.get("authorization", "")
            given = auth[7:].strip() if auth.lower().startswith("bearer ") else \
                (parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token") or [""])[0]
            if not secrets.compare_digest(given.encode(), self.token):
                return 401, "missing or wrong token" if given else "missing token"
        if scope["type"] == "http":
            length = headers.get("content-length", "0")
            if not length.isdigit():
                return 400, "bad Content-Length"
            limit = self.max_streamed if self._streams(scope) else self.max_body
            if int(length) > limit:
                return 413, f"request body above {limit} bytes"
        return None

    async def __call__(self, scope: Scope, receive: Callable, send: Callable) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        refused = self.refusal(scope)
        if refused is not None:
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008, "reason": refused[1]})
            else:
                await error_response(*refused)(scope, receive, send)
            return
        if scope["type"] == "websocket" or self._streams(scope):
            await self.app(scope, receive, send)
            return
        await self._bounded(scope, receive, send)

    async def _bounded(self, scope: Scope, receive: Callable, send: Callable) -> None:
        """Read the whole body (at most ``max_body`` bytes, also when chunked), then run the app on it."""
        chunks, size, more = [], 0, True
        while more:
            message = await receive()
            if message["type"] != "http.request":
                return  # the client went away
            chunks.append(message.get("body", b""))
            size += len(chunks[-1])
            if size > self.max_body:
                await error_response(413, f"request body above {self.max_body} bytes")(scope, receive, send)
                return
            more = message.get("more_body", False)
        replayed = False

        async def replay() -> dict:
            nonlocal replayed
            if replayed:
                return await receive()
            replayed = True
            return {"type": "http.request", "body": b"".join(chunks), "more_body": False}

        await self.app(scope, replay, send)


def confine(root: Path, rel: str) -> Path:
    """The real path of workspace-relative ``rel`` under ``root``.

    Refuses (403) absolute paths, ``..`` parts, backslashes, NUL, and paths
    whose resolution (symlinks followed) leaves ``root``. The result may not exist.

    Parameters
    ----------
    root : pathlib.Path
        The workspace folder.
    rel : str
        A POSIX path relative to it.

    Returns
    -------
    pathlib.Path
        Resolved, inside ``root``.

    Raises
    ------
    ApiError
        403 for a path that is not relative, has ``..``, cannot be resolved or leaves ``root``.
    """
    if not isinstance(rel, str) or "\x00" in rel or "\\" in rel:
        raise ApiError(403, f"bad path {rel!r}")
    pure = PurePosixPath(rel)
    if pure.is_absolute() or ".." in pure.parts or (pure.parts and ":" in pure.parts[0]):
        raise ApiError(403, f"path {rel!r} must be relative to the workspace, without '..'")
    base = root.resolve()
    try:
        target = (base / pure).resolve()
    except (OSError, RuntimeError):  # a symlink loop
        raise ApiError(403, f"path {rel!r} cannot be resolved") from None
    if not target.is_relative_to(base):
        raise ApiError(403, f"path {rel!r} leaves the workspace")
    return target


def _too_deep(doc: Any, limit: int) -> bool:
    """True when arrays and objects nest deeper than ``limit`` in ``doc`` (walked without recursion)."""
    stack = [(doc, 1)]
    while stack:
        value, depth = stack.pop()
        children = value.values() if isinstance(value, dict) else value
        inner = [c for c in children if isinstance(c, (dict, list))]
        if inner:
            if depth >= limit:
                return True
            stack.extend((c, depth + 1) for c in inner)
    return False


def load_json(data: bytes) -> Any:
    """The JSON document in ``data``; :class:`ValueError` saying why if it is not UTF-8 JSON nested at
    most :data:`MAX_DEPTH` deep.

    Parameters
    ----------
    data : bytes
        UTF-8 JSON.

    Returns
    -------
    object
        The parsed document.

    Raises
    ------
    ValueError
        Not UTF-8, malformed JSON, or nested deeper than :data:`MAX_DEPTH`.
    """
    try:
        doc = json.loads(data.decode("utf-8"))
    except RecursionError:
        raise ValueError(f"JSON nested deeper than {MAX_DEPTH} levels") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"not UTF-8: {exc}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"malformed JSON: {exc}") from None
    if isinstance(doc, (dict, list)) and _too_deep(doc, MAX_DEPTH):
        raise ValueError(f"JSON nested deeper than {MAX_DEPTH} levels")
    return doc


def read_json(body: bytes) -> Any:
    """The JSON document of a request body; 400 if it is not UTF-8 JSON or nests deeper than :data:`MAX_DEPTH`.

    Parameters
    ----------
    body : bytes
        The request's body.

    Returns
    -------
    object
        The parsed document.

    Raises
    ------
    ApiError
        400, saying why the body is not such JSON.
    """
    try:
        return load_json(body)
    except ValueError as exc:
        raise ApiError(400, f"bad JSON body: {exc}") from None


async def request_json(request) -> Any:
    """:func:`read_json` of a request's body, parsed in a worker thread.

    Parsing a body of up to :data:`MAX_BODY` bytes takes up to a second; on the event loop it would stop
    every other request (``/api/catalog`` took 5.8 s beside such uploads).

    Parameters
    ----------
    request : fastapi.Request
        The request whose body to read.

    Returns
    -------
    object
        The parsed document.

    Raises
    ------
    ApiError
        400, as :func:`read_json`.
    """
    return await run_in_threadpool(read_json, await request.body())

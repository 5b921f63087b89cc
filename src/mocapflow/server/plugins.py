"""Plug-ins in the workbench: their browser visualisers and their services (``docs/plugins.md``).

A visualiser's folder (the one holding its ES module) is served at
``/plugins/<origin>/`` without a token, like the editor's own files; the
catalog lists each visualiser with its module URL. The folders are read once, when
the app is made (:class:`Assets`): the server serves the files of the plug-in
version whose Python code it imported, and a plug-in moved, re-installed or
rewritten on disk while it runs changes nothing it serves (a folder looked up and
read per request answered 404, or half a file, meanwhile). Services are created
with the workspace and started when the server starts, stopped when it stops; one
that fails is logged and the server goes on.
"""

from __future__ import annotations

import hashlib
import logging
import mimetypes
from pathlib import Path
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response

from mocapflow import plugins
from mocapflow.registry import Registry
from mocapflow.server.errors import ApiError

__all__ = ["router", "visualiser_dicts", "Assets", "Services", "MAX_ASSETS"]

log = logging.getLogger(__name__)

router = APIRouter()

MAX_ASSETS = 32 * 2 ** 20
"""The most bytes of files one plug-in's visualiser folder may hold; a larger folder is not served (logged)."""


def visualiser_dicts(registry: Registry) -> list[dict]:
    """``{"name", "title", "types", "module", "origin"}`` of every plug-in visualiser; ``module`` is its URL.

    Parameters
    ----------
    registry : Registry
        The server's registry (its plug-ins loaded).

    Returns
    -------
    list of dict
    """
    return [{"name": v.name, "title": v.title, "types": list(v.types), "origin": v.origin,
             "module": f"/plugins/{v.origin}/{v.module.name}"} for v in plugins.visualisers(registry)]


def _media_type(path: Path) -> str:
    if path.suffix in (".js", ".mjs"):
        return "text/javascript"
    return mimetypes.guess_type(path.name)[0] or "application/octet-stream"


class Assets:
    """The files of every plug-in's visualiser folder, read from a loaded ``registry`` once.

    Hidden files and folders, ``__pycache__`` and links leading out of the folder are left out.
    """

    def __init__(self, registry: Registry) -> None:
        self.files: dict[tuple[str, str], tuple[bytes, str, str]] = {}
        """``(origin, path inside the folder)`` → ``(bytes, media type, ETag)``."""
        folders: dict[str, Path] = {}
        for v in plugins.visualisers(registry):
            folders.setdefault(v.origin, v.module.parent)
        for origin, folder in folders.items():
            self._read(origin, folder)

    def _read(self, origin: str, folder: Path) -> None:
        base, found, total = folder.resolve(), {}, 0
        for path in sorted(base.rglob("*")):
            rel = path.relative_to(base)
            if any(p.startswith(".") or p == "__pycache__" for p in rel.parts):
                continue
            try:
                if not path.is_file() or not path.resolve().is_relative_to(base):
                    continue
                data = path.read_bytes()
            except (OSError, RuntimeError) as exc:  # unreadable, a symlink loop
                log.warning("plug-in %s: cannot read %s: %s", origin, path, exc)
                continue
            total += len(data)
            if total > MAX_ASSETS:
                log.error("plug-in %s: its visualiser folder %s holds more than %d bytes; not served",
                          origin, base, MAX_ASSETS)
                return
            found[(origin, rel.as_posix())] = (data, _media_type(path), f'"{hashlib.sha1(data).hexdigest()}"')
        self.files.update(found)

    def response(self, origin: str, path: str, if_none_match: str | None = None) -> Response:
        """The file ``path`` of plug-in ``origin``'s folder (304 if ``if_none_match`` is its ETag); 404 if
        the folder held no such file at start.

        Parameters
        ----------
        origin : str
            The plug-in (distribution) name.
        path : str
            The file's POSIX path inside the plug-in's visualiser folder.
        if_none_match : str, optional
            The request's ``If-None-Match`` header.

        Returns
        -------
        fastapi.responses.Response
            The file, with its ETag and ``Cache-Control: no-cache``, or an empty 304.

        Raises
        ------
        ApiError
            404: no such plug-in with a visualiser, or no such file in its folder.
        """
        hit = self.files.get((origin, path))
        if hit is None:
            if not any(o == origin for o, _ in self.files):
                raise ApiError(404, f"no plug-in {origin!r} with a visualiser")
            raise ApiError(404, f"no file {path!r} in plug-in {origin!r} (as the server found it when it started)")
        data, media_type, etag = hit
        headers = {"Cache-Control": "no-cache", "ETag": etag}
        if if_none_match == etag:
            return Response(status_code=304, headers=headers)
        return Response(data, media_type=media_type, headers=headers)


@router.get("/plugins/{origin}/{path:path}", include_in_schema=False)
def plugin_file(request: Request, origin: str, path: str) -> Response:
    return request.app.state.plugin_assets.response(origin, path, request.headers.get("if-none-match"))


class Services:
    """The plug-ins' services for one workspace: :meth:`start` them all, :meth:`stop` those that started."""

    def __init__(self, workspace: Path, registry: Registry) -> None:
        self.workspace = workspace
        self.registry = registry
        self.running: list[tuple[str, Any]] = []

    def start(self) -> None:
        """Start every registered service; one that fails is logged and skipped."""
        for service in plugins.services(self.registry):
            try:
                obj = service.factory(workspace=self.workspace)
                obj.start()
            except Exception:  # noqa: BLE001 - a broken plug-in must not stop the server
                log.exception("plug-in service %s (from %s) failed to start", service.name, service.origin)
                continue
            self.running.append((service.name, obj))

    def stop(self) -> None:
        """Stop the started services, last started first; a failure is logged."""
        while self.running:
            name, obj = self.running.pop()
            try:
                obj.stop()
            except Exception:  # noqa: BLE001
                log.exception("plug-in service %s failed to stop", name)

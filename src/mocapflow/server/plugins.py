"""Plug-ins in the workbench: their browser visualisers and their services (``docs/plugins.md``).

A visualiser's folder (the one holding its ES module) is served at
``/plugins/<origin>/`` without a token, like the editor's own files; the
catalog lists each visualiser with its module URL. Services are created with
the workspace and started when the server starts, stopped when it stops; one
that fails is logged and the server goes on.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse

from mocapflow import plugins
from mocapflow.registry import Registry
from mocapflow.server.errors import ApiError
from mocapflow.server.security import confine

__all__ = ["router", "visualiser_dicts", "Services"]

log = logging.getLogger(__name__)

router = APIRouter()


def visualiser_dicts(registry: Registry) -> list[dict]:
    """``{"name", "title", "types", "module", "origin"}`` of every plug-in visualiser; ``module`` is its URL."""
    return [{"name": v.name, "title": v.title, "types": list(v.types), "origin": v.origin,
             "module": f"/plugins/{v.origin}/{v.module.name}"} for v in plugins.visualisers(registry)]


def _folder(registry: Registry, origin: str) -> Path:
    for v in plugins.visualisers(registry):
        if v.origin == origin:
            return v.module.parent
    raise ApiError(404, f"no plug-in {origin!r} with a visualiser")


@router.get("/plugins/{origin}/{path:path}", include_in_schema=False)
def plugin_file(request: Request, origin: str, path: str) -> FileResponse:
    target = confine(_folder(request.app.state.registry, origin), path)
    if not target.is_file():
        raise ApiError(404, f"no file {path!r} in plug-in {origin!r}")
    return FileResponse(target, media_type="text/javascript" if target.suffix in (".js", ".mjs") else None,
                        headers={"Cache-Control": "no-cache"})


class Services:
    """The plug-ins' services for one workspace: :meth:`start` them all, :meth:`stop` those that started."""

    def __init__(self, workspace: Path, registry: Registry) -> None:
        self.workspace = workspace
        self.registry = registry
        self.running: list[tuple[str, Any]] = []

    def start(self) -> None:
        for service in plugins.services(self.registry):
            try:
                obj = service.factory(workspace=self.workspace)
                obj.start()
            except Exception:  # noqa: BLE001 - a broken plug-in must not stop the server
                log.exception("plug-in service %s (from %s) failed to start", service.name, service.origin)
                continue
            self.running.append((service.name, obj))

    def stop(self) -> None:
        while self.running:
            name, obj = self.running.pop()
            try:
                obj.stop()
            except Exception:  # noqa: BLE001
                log.exception("plug-in service %s failed to stop", name)

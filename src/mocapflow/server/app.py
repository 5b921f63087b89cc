"""The application factory: :func:`create_app` wires the routes, the error mapping and the guard."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import AsyncIterator

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException

from mocapflow import __version__
from mocapflow.errors import GraphError, MocapflowError
from mocapflow.flow.executors.dask import KeptCluster
from mocapflow.registry import Registry, default_registry
from mocapflow.server import api_catalog, api_graphs, api_runs, plugins, static, uploads
from mocapflow.server.errors import ApiError, error_response
from mocapflow.server.plugins import Services
from mocapflow.server.runs import RunRegistry
from mocapflow.server.security import Guard, allowed_hosts

__all__ = ["create_app"]


def _add_error_handlers(app: FastAPI) -> None:
    """Typed errors become 4xx with a one-line ``error`` (and ``problems`` for graphs)."""

    @app.exception_handler(ApiError)
    async def api_error(request: Request, exc: ApiError):
        return error_response(exc.status, exc.message, exc.problems)

    @app.exception_handler(GraphError)
    async def graph_error(request: Request, exc: GraphError):
        return error_response(400, exc.message, exc.problems)

    @app.exception_handler(MocapflowError)
    async def mocapflow_error(request: Request, exc: MocapflowError):
        return error_response(400, str(exc))

    @app.exception_handler(RequestValidationError)
    async def bad_request(request: Request, exc: RequestValidationError):
        first = exc.errors()[0] if exc.errors() else {}
        where = ".".join(str(p) for p in first.get("loc", ()))
        return error_response(400, f"{where}: {first.get('msg', 'invalid request')}")

    @app.exception_handler(HTTPException)
    async def http_error(request: Request, exc: HTTPException):
        return error_response(exc.status_code, str(exc.detail), headers=getattr(exc, "headers", None))


def create_app(workspace: Path, token: str, host: str = "127.0.0.1", port: int = 8765, *,
               max_runs: int = 4, keep_runs: int = 8, registry: Registry | None = None,
               max_upload: int = uploads.MAX_UPLOAD, scheduler: str | None = None) -> Guard:
    """The workbench ASGI app serving ``workspace`` to clients holding ``token`` at ``http://host:port``.

    The returned app is the FastAPI application wrapped in the :class:`Guard`
    (token, Host, Origin, body size); the FastAPI app is its ``.app``.

    Parameters
    ----------
    workspace : pathlib.Path
        The folder served (graphs, data, uploads).
    token : str
        The access token every ``/api`` request must carry.
    host : str
        The served address, for the ``Host`` and ``Origin`` checks.
    port : int
        The served port, for the same checks.
    max_runs : int
        Runs executing at once (more: 429).
    keep_runs : int
        Finished runs kept for their results.
    registry : Registry, optional
        The node types, data types, formats, visualisers and services it offers (default: the process's
        default registry, with every installed plug-in).
    max_upload : int
        The largest file (bytes) an upload may have (:mod:`mocapflow.server.uploads`).
    scheduler : str, optional
        Runs on the ``dask`` executor share one cluster for the app's life: the Dask scheduler at this
        address, or (``None``) a ``LocalCluster`` started by the first of them.

    Returns
    -------
    Guard
        The ASGI app.
    """
    registry = (registry if registry is not None else default_registry()).ensure_loaded()
    runs = RunRegistry(max_active=max_runs, keep=keep_runs, cluster=KeptCluster(scheduler))
    services = Services(Path(workspace).resolve(), registry)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        services.start()
        try:
            yield
        finally:
            runs.close()
            services.stop()

    api = FastAPI(title="mocapflow workbench", version=__version__, docs_url=None, redoc_url=None,
                  openapi_url=None, lifespan=lifespan)
    api.state.workspace = Path(workspace).resolve()
    api.state.registry = registry
    api.state.assignable = None
    api.state.runs = runs
    api.state.max_upload = max_upload
    api.state.plugin_assets = plugins.Assets(registry)
    _add_error_handlers(api)
    for module in (api_catalog, api_graphs, api_runs, uploads, plugins, static):
        api.include_router(module.router)
    return Guard(api, token, allowed_hosts(host, port), streamed=uploads.PREFIX, max_streamed=max_upload)

"""The workbench server behind ``mocapflow serve``: the browser editor and its JSON API.

The contract with the editor is ``docs/web-api.md``; what the server protects
against is ``docs/security.md``. :func:`create_app` builds the ASGI application
for one workspace and token; :mod:`mocapflow.cli.serve` runs it under uvicorn.
"""

from mocapflow.server.app import create_app

__all__ = ["create_app"]

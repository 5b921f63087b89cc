"""The built editor: files of ``static/`` (the Vite build of ``web/``), or a page saying it is not built."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse, HTMLResponse, Response

from mocapflow.server.errors import ApiError
from mocapflow.server.security import confine

__all__ = ["router", "STATIC", "NOT_BUILT"]

#: The folder of the built editor (``make web`` writes it).
STATIC = Path(__file__).parent / "static"

#: The page served instead of the editor when it is not built, saying how to build it.
NOT_BUILT = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>mocapflow workbench: editor not built</title></head>
<body style="font-family: sans-serif; max-width: 40em; margin: 3em auto">
<h1>The editor is not built</h1>
<p>This mocapflow installation has the workbench server but not the browser editor
(<code>src/mocapflow/server/static/index.html</code> is missing). Build it from a source checkout:</p>
<pre>cd web
npm ci
npm run build    # writes src/mocapflow/server/static/</pre>
<p>then reload this page. The JSON API under <code>/api</code> works without it (see <code>docs/web-api.md</code>).</p>
</body></html>
"""

router = APIRouter()


@router.get("/{path:path}", include_in_schema=False)
def editor_file(path: str = "") -> Response:
    """``/`` is the editor's ``index.html``; other paths are its assets."""
    if path == "api" or path.startswith("api/"):
        raise ApiError(404, f"no API route /{path}")
    if not (STATIC / "index.html").is_file():
        if path:
            raise ApiError(404, "the editor is not built")
        return HTMLResponse(NOT_BUILT)
    target = confine(STATIC, path or "index.html")
    if not target.is_file():
        raise ApiError(404, f"no file /{path}")
    return FileResponse(target, headers={"Cache-Control": "no-cache"})

"""Graph and file routes: list, open, save and validate graph files; browse workspace folders.

Graph files are ``mocapflow-graph`` JSON documents anywhere in the workspace;
saving writes the canonical text (:func:`mocapflow.flow.dumps`) atomically, also
for a graph with problems (running it is refused instead).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response

from mocapflow.atomic import atomic_write
from mocapflow.errors import GraphError
from mocapflow.flow import Graph, dumps
from mocapflow.flow.fileformat import FORMAT, from_dict
from mocapflow.server.errors import ApiError, problem_dicts
from mocapflow.server.security import MAX_BODY, confine, read_json

__all__ = ["router", "parse_graph", "list_graphs"]

router = APIRouter()

MAX_LISTED = 2000
"""Files looked at by a graph listing, at most."""


def parse_graph(doc: Any) -> tuple[Graph, list]:
    """The graph of a document and its problems; :class:`GraphError` (400) if it is not a readable graph.

    Unknown node types stay as placeholders (listed among the problems).
    """
    try:
        graph = from_dict(doc, validate=False)
        return graph, graph.validate()
    except (AttributeError, TypeError, ValueError, KeyError) as exc:
        raise GraphError(f"malformed graph document: {exc}") from None


def _relative(root: Path, path: Path) -> str:
    """The workspace-relative POSIX path of ``path`` (``""`` for the root)."""
    return "" if path == root else path.relative_to(root).as_posix()


def _graph_name(path: Path) -> str | None:
    """The graph's name if ``path`` holds a mocapflow graph, else ``None``."""
    try:
        if path.stat().st_size > MAX_BODY:
            return None
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        return None
    return str(doc.get("name") or path.stem)


def list_graphs(root: Path) -> list[dict]:
    """Every graph file under ``root`` (hidden folders and links leaving the workspace skipped)."""
    found, seen = [], 0
    for folder, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        for name in sorted(f for f in files if f.endswith(".json") and not f.startswith(".")):
            seen += 1
            if seen > MAX_LISTED:
                return found
            path = Path(folder) / name
            try:
                inside = path.resolve().is_relative_to(root)
            except (OSError, RuntimeError):  # a symlink loop
                continue
            title = _graph_name(path) if inside else None
            if title is not None:
                found.append({"path": _relative(root, path), "name": title, "modified": path.stat().st_mtime})
    return found


def _graph_file(request: Request, path: str) -> Path:
    if not path.endswith(".json"):
        raise ApiError(400, f"a graph file name ends with .json, got {path!r}")
    return confine(request.app.state.workspace, path)


@router.get("/api/graphs")
def get_graphs(request: Request) -> dict:
    return {"graphs": list_graphs(request.app.state.workspace)}


@router.post("/api/graphs/validate")
async def validate_graph(request: Request) -> dict:
    _, problems = parse_graph(read_json(await request.body()))
    return {"problems": problem_dicts(problems)}


@router.get("/api/graphs/{path:path}")
def get_graph(request: Request, path: str) -> Response:
    target = _graph_file(request, path)
    if not target.is_file():
        raise ApiError(404, f"no graph file {path!r}")
    if _graph_name(target) is None:
        raise ApiError(400, f"{path!r} is not a mocapflow graph")
    return Response(target.read_bytes(), media_type="application/json")


@router.put("/api/graphs/{path:path}")
async def put_graph(request: Request, path: str) -> dict:
    target = _graph_file(request, path)
    graph, problems = parse_graph(read_json(await request.body()))
    if target.is_dir():
        raise ApiError(400, f"{path!r} is a folder")
    try:
        with atomic_write(target) as fh:
            fh.write(dumps(graph))
    except OSError as exc:
        raise ApiError(409, f"cannot write {path!r}: {exc.strerror or exc}") from None
    return {"path": _relative(request.app.state.workspace, target), "problems": problem_dicts(problems)}


@router.get("/api/files")
def get_files(request: Request, path: str = "") -> dict:
    root: Path = request.app.state.workspace
    folder = confine(root, path) if path else root
    if not folder.is_dir():
        raise ApiError(404, f"no folder {path!r} in the workspace")
    entries = []
    for child in sorted(folder.iterdir(), key=lambda p: p.name):
        try:
            if child.name.startswith(".") or not child.resolve().is_relative_to(root):
                continue
            is_dir = child.is_dir()
            size = None if is_dir else child.stat().st_size
        except (OSError, RuntimeError):  # a broken link or a loop
            continue
        entries.append({"name": child.name, "path": _relative(root, folder / child.name), "dir": is_dir,
                        "size": size})
    return {"path": _relative(root, folder), "entries": entries}

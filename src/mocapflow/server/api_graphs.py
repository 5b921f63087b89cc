"""Graph and file routes: list, open, save and validate graph files; browse workspace folders and the
bundled samples.

Graph files are ``mocapflow-graph`` JSON documents anywhere in the workspace;
saving writes the canonical text (:func:`mocapflow.flow.dumps`) atomically, also
for a graph with problems (running it is refused instead). What is saved can always
be opened again: the canonical text is indented and names every setting, so it is
larger than the body that was sent (a 10.1 MiB body of one annotation holding 600,000
points was 37.6 MiB of file), and a graph whose text would exceed :data:`MAX_BODY`
is refused with 413 before anything is written. Bodies are parsed, checked and
written in worker threads, never on the event loop.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from mocapflow import samples
from mocapflow.atomic import atomic_write
from mocapflow.errors import GraphError
from mocapflow.flow import Graph, dumps
from mocapflow.flow.fileformat import FORMAT, from_dict
from mocapflow.server.errors import ApiError, problem_dicts
from mocapflow.server.security import MAX_BODY, confine, load_json, request_json
from mocapflow.server.uploads import UPLOADS

__all__ = ["router", "parse_graph", "list_graphs"]

router = APIRouter()

MAX_LISTED = 2000
"""Files looked at by a graph listing, at most."""


def parse_graph(doc: Any) -> tuple[Graph, list]:
    """The graph of a document and its problems; :class:`GraphError` (400) if it is not a readable graph.

    Unknown node types stay as placeholders (listed among the problems).

    Parameters
    ----------
    doc : object
        A graph document as parsed from JSON (:mod:`mocapflow.flow.fileformat`).

    Returns
    -------
    graph : Graph
    problems : list of Problem
        What :meth:`Graph.validate` found (empty: it can run).

    Raises
    ------
    GraphError
        If the document is not a readable graph.
    """
    try:
        graph = from_dict(doc, validate=False)
        return graph, graph.validate()
    except (AttributeError, TypeError, ValueError, KeyError) as exc:
        raise GraphError(f"malformed graph document: {exc}") from None


def _relative(root: Path, path: Path) -> str:
    """The workspace-relative POSIX path of ``path`` (``""`` for the root)."""
    return "" if path == root else path.relative_to(root).as_posix()


def _megabytes(size: int) -> str:
    return f"{size / 2 ** 20:.1f} MiB"


def _graph_name(path: Path) -> tuple[str | None, str | None]:
    """``(name, None)`` if ``path`` holds a mocapflow graph; ``(None, why)`` if it cannot be read as JSON
    (too large, not UTF-8, malformed, nested too deep); ``(None, None)`` for JSON that is no graph."""
    try:
        size = path.stat().st_size
        if size > MAX_BODY:
            return None, f"{_megabytes(size)}, above the {_megabytes(MAX_BODY)} a graph file may have"
        doc = load_json(path.read_bytes())
    except OSError as exc:
        return None, f"cannot read: {exc.strerror or exc}"
    except ValueError as exc:
        return None, str(exc)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        return None, None
    return str(doc.get("name") or path.stem), None


def list_graphs(root: Path) -> tuple[list[dict], list[dict]]:
    """Every graph file under ``root`` (hidden folders and links leaving the workspace skipped), and the
    ``.json`` files that could not be read, each with the reason.

    Parameters
    ----------
    root : pathlib.Path
        The workspace folder (resolved); at most :data:`MAX_LISTED` ``.json`` files are looked at.

    Returns
    -------
    graphs : list of dict
        ``{"path", "name", "modified"}``: workspace-relative POSIX path, graph name, mtime (s since the epoch).
    skipped : list of dict
        ``{"path", "reason"}`` of the ``.json`` files that are not readable graphs.
    """
    found, skipped, seen = [], [], 0
    for folder, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        for name in sorted(f for f in files if f.endswith(".json") and not f.startswith(".")):
            seen += 1
            if seen > MAX_LISTED:
                return found, skipped
            path = Path(folder) / name
            try:
                inside = path.resolve().is_relative_to(root)
            except (OSError, RuntimeError):  # a symlink loop
                continue
            if not inside:
                continue
            title, why = _graph_name(path)
            if title is not None:
                found.append({"path": _relative(root, path), "name": title, "modified": path.stat().st_mtime})
            elif why is not None:
                skipped.append({"path": _relative(root, path), "reason": why})
    return found, skipped


def _graph_file(request: Request, path: str) -> Path:
    if not path.endswith(".json"):
        raise ApiError(400, f"a graph file name ends with .json, got {path!r}")
    return confine(request.app.state.workspace, path)


@router.get("/api/graphs")
def get_graphs(request: Request) -> dict:
    found, skipped = list_graphs(request.app.state.workspace)
    return {"graphs": found, "skipped": skipped}


@router.post("/api/graphs/validate")
async def validate_graph(request: Request) -> dict:
    _, problems = await run_in_threadpool(parse_graph, await request_json(request))
    return {"problems": problem_dicts(problems)}


@router.get("/api/graphs/{path:path}")
def get_graph(request: Request, path: str) -> Response:
    target = _graph_file(request, path)
    if not target.is_file():
        raise ApiError(404, f"no graph file {path!r}")
    title, why = _graph_name(target)
    if title is None:
        status = 413 if target.stat().st_size > MAX_BODY else 400
        raise ApiError(status, f"{path!r} is not a mocapflow graph that can be opened" + (f": {why}" if why else ""))
    return Response(target.read_bytes(), media_type="application/json")


def _save(target: Path, path: str, doc: Any) -> list:
    """Check ``doc``, write its canonical text to ``target`` if that can be opened again; its problems."""
    graph, problems = parse_graph(doc)
    text = dumps(graph).encode("utf-8")
    if len(text) > MAX_BODY:
        raise ApiError(413, f"the saved graph would be {_megabytes(len(text))} (indented, every setting "
                            f"written), above the {_megabytes(MAX_BODY)} a graph file may have; nothing was "
                            f"written (keep bulky data in data files, not in settings or annotations)")
    try:
        with atomic_write(target, "wb") as fh:
            fh.write(text)
    except OSError as exc:
        raise ApiError(409, f"cannot write {path!r}: {exc.strerror or exc}") from None
    return problems


@router.put("/api/graphs/{path:path}")
async def put_graph(request: Request, path: str) -> dict:
    target = _graph_file(request, path)
    doc = await request_json(request)
    if target.is_dir():
        raise ApiError(400, f"{path!r} is a folder")
    problems = await run_in_threadpool(_save, target, path, doc)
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
        rel = _relative(root, folder / child.name)
        entries.append({"name": child.name, "path": rel, "dir": is_dir, "size": size,
                        "origin": "uploaded" if (rel + "/").startswith(UPLOADS + "/") else "workspace"})
    return {"path": _relative(root, folder), "entries": entries}


@router.get("/api/samples")
def get_samples() -> dict:
    """The recordings bundled with mocapflow, as graphs name them (``sample:c3d/...``), with their sizes."""
    return {"samples": [{"name": n, "path": f"sample:{n}", "size": samples.path(n).stat().st_size}
                        for n in samples.names()]}

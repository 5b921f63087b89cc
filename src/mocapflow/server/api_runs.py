"""Run routes: start, status, cancel, events over a WebSocket, results and previews."""

from __future__ import annotations

import asyncio
import json
from typing import Any

from fastapi import APIRouter, Request, WebSocket, WebSocketDisconnect
from starlette.concurrency import run_in_threadpool

from mocapflow.data.table import Table
from mocapflow.errors import GraphError
from mocapflow.server.api_graphs import parse_graph
from mocapflow.server.errors import ApiError
from mocapflow.display.previews import MAX_POINTS, preview, summary
from mocapflow.server.runs import RunRecord
from mocapflow.server.security import request_json

__all__ = ["router"]

router = APIRouter()


def _record(request: Request, run_id: str) -> RunRecord:
    return request.app.state.runs.get(run_id)


@router.post("/api/runs")
async def start_run(request: Request) -> dict:
    body = await request_json(request)
    if not isinstance(body, dict) or "graph" not in body:
        raise ApiError(400, 'expected {"graph": GRAPH DOCUMENT, "executor": "threads"}')
    graph, problems = await run_in_threadpool(parse_graph, body["graph"])
    if problems:
        raise GraphError(f"the graph has {len(problems)} problem(s); it cannot run", problems)
    targets = body.get("targets")
    if targets is not None:
        if not isinstance(targets, list) or not targets or not all(isinstance(t, str) for t in targets):
            raise ApiError(400, '"targets" must be a non-empty list of node paths ("node" or "group/node")')
        for t in targets:
            try:
                graph.node_at(t)
            except GraphError as exc:
                raise ApiError(400, f"{exc} to run up to") from None
    record = request.app.state.runs.start(graph, body.get("executor", "threads"), targets)
    return {"run_id": record.id, "plan": record.plan}


@router.get("/api/runs")
def list_runs(request: Request) -> dict:
    """The runs the server keeps, newest first, with how each went (the editor's run history)."""
    return {"runs": request.app.state.runs.recent()}


@router.get("/api/runs/{run_id}")
def get_run(request: Request, run_id: str, events: bool = True) -> dict:
    """The run's summary, plan, state and notes, and (unless ``events=false``) the events kept."""
    return _record(request, run_id).to_dict(events)


@router.post("/api/runs/{run_id}/cancel")
def cancel_run(request: Request, run_id: str) -> dict:
    record = _record(request, run_id)
    if record.run is not None:
        record.run.cancel()
    return {"ok": True}


@router.get("/api/runs/{run_id}/results")
def get_results(request: Request, run_id: str) -> dict:
    record = _record(request, run_id)
    result = record.result()
    streams = record.streams()
    return {"run_id": run_id, "status": result.status, "items": result.items,
            "outputs": {name: summary(value, streams.get(name, False)) for name, value in result.outputs.items()},
            "per_item": dict(result.per_item),
            "failures": [{"node": f.node, "item": f.item, "error": f.error} for f in result.failures]}


def item_source(value: Any) -> str | None:
    """The file an item's value came from, when the value says: a recording's ``path``, or the one
    value of a table's ``source`` column."""
    meta = getattr(value, "metadata", None)
    if isinstance(meta, dict) and meta.get("path"):
        return str(meta["path"])
    if isinstance(value, Table):
        sources = {row.get("source") for row in value.rows}
        if len(sources) == 1 and None not in sources:
            return str(sources.pop())
    return None


@router.get("/api/runs/{run_id}/preview")
def get_preview(request: Request, run_id: str, output: str, item: int = 0, max_points: int = 2000) -> dict:
    if not 2 <= max_points <= MAX_POINTS:
        raise ApiError(400, f"max_points must be between 2 and {MAX_POINTS}, got {max_points}")
    value, stream = _record(request, run_id).value(output)
    if not stream:
        return preview(value, max_points)
    if not 0 <= item < len(value):
        raise ApiError(404, f"output {output!r} has {len(value)} item(s); no item {item}")
    return {**preview(value[item], max_points), "item": item, "items": len(value), "source": item_source(value[item])}


BATCH_S = 0.1
"""Seconds between two messages of a batched event stream, at least."""


@router.websocket("/api/runs/{run_id}/events")
async def run_events(websocket: WebSocket, run_id: str, batch: int = 0) -> None:
    """Every event kept of the run from its start, then the live ones, one per message; with
    ``batch=1``, at most one message per :data:`BATCH_S`: the run's state that changed and the new
    notes. Closes after ``run-finished``."""
    await websocket.accept()
    try:
        record = websocket.app.state.runs.get(run_id)
    except ApiError as exc:
        await websocket.close(code=4404, reason=exc.message[:120])
        return
    flag = asyncio.Event()
    record.listen(flag)
    incoming = asyncio.ensure_future(websocket.receive())  # notices a client that goes away
    sent = version = 0
    try:
        while True:
            flag.clear()
            if batch:
                state, notes, done = record.changes(version, sent)
                if state["nodes"] or notes or state["version"] == version == 0 or done:
                    await websocket.send_text(json.dumps({"state": state, "events": notes}))
                version = state["version"]
            else:
                notes, done = record.since(sent)
                for event in notes:
                    await websocket.send_text(json.dumps(event))
            sent += len(notes)
            if done:
                await websocket.close()
                return
            waiting = asyncio.ensure_future(flag.wait())
            await asyncio.wait({waiting, incoming}, return_when=asyncio.FIRST_COMPLETED)
            waiting.cancel()
            if incoming.done():
                if incoming.result()["type"] == "websocket.disconnect":
                    return
                incoming = asyncio.ensure_future(websocket.receive())  # messages from the client are ignored
            elif batch:  # let the events of the next BATCH_S gather into one message
                await asyncio.wait({incoming}, timeout=BATCH_S)
    except (WebSocketDisconnect, RuntimeError):
        return  # the client went away while we were sending
    finally:
        incoming.cancel()
        record.unlisten(flag)

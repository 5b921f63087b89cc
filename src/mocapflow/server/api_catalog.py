"""Catalog routes: node types, data types and the assignability table the editor uses while dragging."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request

from mocapflow.data.registry import TypeRegistry
from mocapflow.flow import Catalog, is_assignable, type_from_name, type_name
from mocapflow.registry import Registry
from mocapflow.server.errors import ApiError
from mocapflow.server.plugins import visualiser_dicts
from mocapflow.server.security import request_json

__all__ = ["router", "catalog_dict", "assignable_pairs"]

router = APIRouter()


def catalog_dict(registry: Registry) -> dict:
    """``{"nodes", "types", "categories", "visualisers", "plugins"}`` of ``GET /api/catalog``
    (``plugins``: each installed plug-in, what it registered and its error if it failed).

    Parameters
    ----------
    registry : Registry
        The server's registry (its plug-ins loaded).

    Returns
    -------
    dict
        JSON-able: node specs, data types, categories, visualisers and plug-ins.
    """
    nodes = Catalog(registry).describe()
    return {"nodes": nodes,
            "types": [{"name": t.name, "parent": t.parent, "description": t.description, "origin": t.origin}
                      for t in TypeRegistry(registry)],
            "categories": sorted({n["category"] for n in nodes}), "visualisers": visualiser_dicts(registry),
            "plugins": [p.to_dict() for p in registry.ensure_loaded().plugins]}


def assignable_pairs(registry: Registry) -> dict[str, list[str]]:
    """For every pin type of the registry's nodes, the pin types it may be connected to (by ``is_assignable``):
    the one connection rule, as a table the editor looks up while dragging.

    Parameters
    ----------
    registry : Registry
        The server's registry.

    Returns
    -------
    dict of str to list of str
        Output pin type name → the input pin type names it may feed, sorted.
    """
    pins: dict[str, Any] = {}
    for spec in Catalog(registry):
        for pin in (*spec.inputs, *spec.outputs):
            pins.setdefault(type_name(pin.type, registry), pin.type)
    return {src: sorted(dst for dst, d in pins.items() if is_assignable(s, d)) for src, s in sorted(pins.items())}


@router.get("/api/catalog")
def get_catalog(request: Request) -> dict:
    return catalog_dict(request.app.state.registry)


@router.get("/api/types/assignable")
def get_assignable(request: Request) -> dict:
    state = request.app.state
    if state.assignable is None:
        state.assignable = assignable_pairs(state.registry)
    return {"pairs": state.assignable}


@router.post("/api/types/assignable")
async def post_assignable(request: Request) -> dict:
    body = await request_json(request)
    if not isinstance(body, dict) or not isinstance(body.get("src"), str) or not isinstance(body.get("dst"), str):
        raise ApiError(400, 'expected {"src": TYPE NAME, "dst": TYPE NAME}')
    registry = request.app.state.registry
    return {"ok": is_assignable(type_from_name(body["src"], registry), type_from_name(body["dst"], registry))}

"""Plug-ins: data types, formats, nodes, visualisers and services from other packages.

A plug-in is an installed distribution that declares an entry point in the group
``mocapflow.plugins`` naming a ``register(registry)`` function::

    [project.entry-points."mocapflow.plugins"]
    gait = "mocapflow_gait:register"

:func:`load` (called by the CLI, the server and ``Catalog.load_builtin``) imports
every such entry point once and calls its function with a :class:`PluginRegistry`
through which it adds what it brings. Everything a plug-in registers is tagged
with its distribution's name, so the catalog, saved graphs and ``mocapflow
plugins`` can say where each piece comes from.

A plug-in that fails to import or to register is recorded as failed, with its
error, and everything else goes on; whatever it registered before failing is
kept. Two plug-ins claiming the same id (node, type, format, visualiser or
service) are a conflict: the second fails with an error naming both.
Entry points are the packaging standard (``importlib.metadata``): no directory
scanning, no import-time side effects until :func:`load` is called.
"""

from __future__ import annotations

import importlib.metadata as metadata
import threading
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from mocapflow.errors import MocapflowError, ParameterError

__all__ = ["GROUP", "Plugin", "PluginRegistry", "Visualiser", "Service", "load", "plugins", "visualisers",
           "services", "PluginError"]

GROUP = "mocapflow.plugins"


class PluginError(MocapflowError):
    """A plug-in could not be loaded or conflicts with another."""


@dataclass(frozen=True)
class Visualiser:
    """A browser module that draws values of some data types.

    ``module`` is a JavaScript ES module file inside the plug-in's package; the server
    serves its folder at ``/plugins/<plugin>/`` and the editor imports it and calls its
    ``render(element, preview, context)`` export for outputs whose type is in ``types``.
    """

    name: str
    types: tuple[str, ...]
    module: Path
    title: str = ""
    origin: str = ""


@dataclass(frozen=True)
class Service:
    """A long-lived component: ``factory(workspace=Path)`` returns an object with ``start()`` and
    ``stop()``, which the server calls when it starts and stops."""

    name: str
    factory: Callable[..., Any]
    description: str = ""
    origin: str = ""


@dataclass
class Plugin:
    """One discovered plug-in: its entry point, distribution, version, what it registered
    (``"node"``/``"type"``/``"format"``/``"visualiser"``/``"service"`` → ids) and its error."""

    name: str
    value: str
    distribution: str = ""
    version: str = ""
    registered: dict[str, list[str]] = field(default_factory=dict)
    error: str = ""
    traceback: str = ""

    @property
    def ok(self) -> bool:
        return not self.error

    def to_dict(self) -> dict:
        return {"name": self.name, "entry_point": self.value, "distribution": self.distribution,
                "version": self.version, "registered": self.registered, "error": self.error}


_VISUALISERS: dict[str, Visualiser] = {}
_SERVICES: dict[str, Service] = {}
_PLUGINS: dict[str, Plugin] = {}
_lock = threading.Lock()
_loaded = False


class PluginRegistry:
    """What a plug-in's ``register(registry)`` function receives."""

    def __init__(self, plugin: Plugin) -> None:
        self.plugin = plugin
        self.origin = plugin.distribution or plugin.name

    def _note(self, kind: str, ident: str) -> None:
        self.plugin.registered.setdefault(kind, []).append(ident)

    def add_type(self, cls: type, name: str, description: str = "") -> None:
        """Register a data type (its parent is its nearest registered base class)."""
        from mocapflow.data.registry import types

        old = types.by_name(name) if name in types else None
        if old is not None and old.cls is not cls:
            raise PluginError(f"type {name!r} is already registered by {old.origin}; "
                              f"plug-in {self.origin} cannot register it again")
        types.register(cls, name, description or (cls.__doc__ or "").strip(), origin=self.origin)
        self._note("type", name)

    def add_node(self, obj: Any) -> None:
        """Register a node (a ``@node(..., register=False)`` function or class, or its spec)."""
        from dataclasses import replace as _replace

        from mocapflow.flow import default_catalog
        from mocapflow.flow.spec import spec_of

        spec = _replace(spec_of(obj), origin=self.origin)
        old = default_catalog.get(spec.id)
        if old is not None and old.impl is not spec.impl:
            raise PluginError(f"node {spec.id!r} is already registered by {old.origin}; "
                              f"plug-in {self.origin} cannot register it again")
        default_catalog.register(spec)
        self._note("node", spec.id)

    def add_format(self, fmt: Any) -> None:
        """Register a reader/writer (a :class:`mocapflow.io.Format`)."""
        from dataclasses import replace as _replace

        from mocapflow import io

        existing = {f.name: f for f in io.formats()}
        if fmt.name in existing and existing[fmt.name].origin != self.origin:
            raise PluginError(f"format {fmt.name!r} is already registered by {existing[fmt.name].origin}; "
                              f"plug-in {self.origin} cannot register it again")
        io.register_format(_replace(fmt, origin=self.origin), replace=fmt.name in existing)
        self._note("format", fmt.name)

    def add_visualiser(self, name: str, types: list[str] | tuple[str, ...], module: str | Path,
                       title: str = "") -> None:
        """Register a browser visualiser: ``module`` is a ``.js`` file path (or one relative to the
        plug-in's package folder)."""
        path = Path(module)
        if not path.is_file():
            raise PluginError(f"visualiser {name!r}: module file {path} not found")
        self._add(_VISUALISERS, "visualiser", name,
                  Visualiser(name, tuple(types), path.resolve(), title or name, self.origin))

    def add_service(self, name: str, factory: Callable[..., Any], description: str = "") -> None:
        """Register a service that the server starts and stops with itself."""
        if not callable(factory):
            raise ParameterError(f"service {name!r}: factory must be callable, got {factory!r}")
        self._add(_SERVICES, "service", name, Service(name, factory, description, self.origin))

    def _add(self, table: dict, kind: str, name: str, entry: Any) -> None:
        old = table.get(name)
        if old is not None and old.origin != self.origin:
            raise PluginError(f"{kind} {name!r} is already registered by {old.origin}; "
                              f"plug-in {self.origin} cannot register it again")
        table[name] = entry
        self._note(kind, name)


def _load_one(ep: metadata.EntryPoint) -> Plugin:
    dist = getattr(ep, "dist", None)
    plugin = Plugin(ep.name, ep.value, dist.name if dist else "", dist.version if dist else "")
    try:
        register = ep.load()
        if not callable(register):
            raise PluginError(f"entry point {ep.value!r} is not a function")
        register(PluginRegistry(plugin))
    except Exception as exc:  # noqa: BLE001 - a broken plug-in must not break mocapflow
        plugin.error = f"{type(exc).__name__}: {exc}"
        plugin.traceback = traceback.format_exc()
    return plugin


def load(reload: bool = False) -> list[Plugin]:
    """Discover and register every installed plug-in (once; ``reload`` retries new ones)."""
    global _loaded
    with _lock:
        if _loaded and not reload:
            return list(_PLUGINS.values())
        _loaded = True
        for ep in sorted(metadata.entry_points(group=GROUP), key=lambda e: e.name):
            key = f"{ep.name}={ep.value}"
            if key not in _PLUGINS:
                _PLUGINS[key] = _load_one(ep)
        return list(_PLUGINS.values())


def plugins() -> list[Plugin]:
    """The plug-ins loaded so far (see :func:`load`)."""
    return list(_PLUGINS.values())


def visualisers() -> list[Visualiser]:
    return sorted(_VISUALISERS.values(), key=lambda v: v.name)


def services() -> list[Service]:
    return sorted(_SERVICES.values(), key=lambda s: s.name)


def distribution_versions() -> dict[str, str]:
    """Version of each loaded plug-in distribution, for saved graphs to record."""
    return {p.distribution: p.version for p in _PLUGINS.values() if p.distribution}

"""Plug-ins: data types, formats, nodes, visualisers and services from other packages.

A plug-in is an installed distribution that declares an entry point in the group
``mocapflow.plugins`` naming a ``register(registry)`` function::

    [project.entry-points."mocapflow.plugins"]
    gait = "mocapflow_gait:register"

:func:`load` (run by ``mocapflow.session`` when it fills a registry) imports each
such entry point and calls its function with a :class:`PluginRegistry`, through
which it adds what it brings to one :class:`~mocapflow.registry.Registry`.
Everything a plug-in registers is tagged with its distribution's name, so the
catalog, saved graphs and ``mocapflow plugins`` can say where each piece comes from.

A plug-in that fails to import or to register is recorded as failed, with its
error, and everything else goes on; whatever it registered before failing is
kept. An id claimed by a second origin (node, type, format, visualiser or
service) is a conflict, by the registry's one rule: the second plug-in fails
with an error naming both.
Entry points are the packaging standard (``importlib.metadata``): no directory
scanning, no import-time side effects until :func:`load` is called.
"""

from __future__ import annotations

import importlib.metadata as metadata
import traceback
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterable

from mocapflow.data.registry import TypeRegistry
from mocapflow.errors import MocapflowError, ParameterError
from mocapflow.flow.spec import spec_of
from mocapflow.registry import Registry, default_registry

__all__ = ["GROUP", "Plugin", "PluginRegistry", "Visualiser", "Service", "load", "plugins", "visualisers",
           "services", "PluginError"]

#: The entry-point group plug-ins declare themselves in.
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
        """Whether the plug-in loaded without an error."""
        return not self.error

    def to_dict(self) -> dict:
        """The plug-in as a JSON-able dict (``mocapflow plugins --json``)."""
        return {"name": self.name, "entry_point": self.value, "distribution": self.distribution,
                "version": self.version, "registered": self.registered, "error": self.error}


class PluginRegistry:
    """What a plug-in's ``register(registry)`` function receives: one registry, seen as this plug-in."""

    def __init__(self, plugin: Plugin, registry: Registry) -> None:
        self.plugin = plugin
        self.registry = registry
        self.origin = plugin.distribution or plugin.name

    def _add(self, kind: str, ident: str, obj: Any) -> None:
        self.registry.register(kind, ident, obj, origin=self.origin)
        self.plugin.registered.setdefault(kind, []).append(ident)

    def add_type(self, cls: type, name: str, description: str = "") -> None:
        """Register a data type (its parent is its nearest registered base class).

        Parameters
        ----------
        cls : type
            The class.
        name : str
            Its data type name, by convention prefixed with the plug-in's (``"gait.GaitTrial"``).
        description : str
            One line on what it holds.
        """
        TypeRegistry(self.registry).register(cls, name, description or (cls.__doc__ or "").strip(),
                                             origin=self.origin)
        self.plugin.registered.setdefault("type", []).append(name)

    def add_node(self, obj: Any) -> None:
        """Register a node (a ``@node(..., register=False)`` function or class, or its spec).

        Parameters
        ----------
        obj : NodeSpec or callable
            The node.
        """
        spec = replace(spec_of(obj), origin=self.origin)
        self._add("node", spec.id, spec)

    def add_format(self, fmt: Any) -> None:
        """Register a reader/writer (a :class:`mocapflow.io.Format`).

        Parameters
        ----------
        fmt : Format
            The format.
        """
        self._add("format", fmt.name, replace(fmt, origin=self.origin))

    def add_visualiser(self, name: str, types: list[str] | tuple[str, ...], module: str | Path,
                       title: str = "") -> None:
        """Register a browser visualiser: ``module`` is a ``.js`` file path (or one relative to the
        plug-in's package folder).

        Parameters
        ----------
        name : str
            Its id.
        types : sequence of str
            The data type names it draws.
        module : str or pathlib.Path
            The ES module.
        title : str
            Its title in the editor (default: ``name``).
        """
        path = Path(module)
        if not path.is_file():
            raise PluginError(f"visualiser {name!r}: module file {path} not found")
        self._add("visualiser", name, Visualiser(name, tuple(types), path.resolve(), title or name, self.origin))

    def add_service(self, name: str, factory: Callable[..., Any], description: str = "") -> None:
        """Register a service that the server starts and stops with itself.

        Parameters
        ----------
        name : str
            Its id.
        factory : callable
            Makes the service when the server starts.
        description : str
            One line on what it does.
        """
        if not callable(factory):
            raise ParameterError(f"service {name!r}: factory must be callable, got {factory!r}")
        self._add("service", name, Service(name, factory, description, self.origin))


def _load_one(ep: metadata.EntryPoint, registry: Registry) -> Plugin:
    dist = getattr(ep, "dist", None)
    plugin = Plugin(ep.name, ep.value, dist.name if dist else "", dist.version if dist else "")
    try:
        register = ep.load()
        if not callable(register):
            raise PluginError(f"entry point {ep.value!r} is not a function")
        register(PluginRegistry(plugin, registry))
    except Exception as exc:  # noqa: BLE001 - a broken plug-in must not break mocapflow
        plugin.error = f"{type(exc).__name__}: {exc}"
        plugin.traceback = traceback.format_exc()
    return plugin


def load(registry: Registry, names: Iterable[str] | None = None) -> list[Plugin]:
    """Load the installed plug-ins (all, or those whose entry-point names are in ``names``) into ``registry``,
    in name order; each is recorded in ``registry.plugins``, failed ones with their error.

    Parameters
    ----------
    registry : Registry
        Where the plug-ins register what they add.
    names : iterable of str, optional
        Entry-point names to load; ``None`` loads every installed plug-in.

    Returns
    -------
    list of Plugin
        The plug-ins tried, each with what it added or its error.
    """
    wanted = None if names is None else set(names)
    done = {p.name for p in registry.plugins}
    for ep in sorted(metadata.entry_points(group=GROUP), key=lambda e: e.name):
        if ep.name not in done and (wanted is None or ep.name in wanted):
            registry.plugins.append(_load_one(ep, registry))
            done.add(ep.name)
    return list(registry.plugins)


def plugins(registry: Registry | None = None) -> list[Plugin]:
    """The plug-ins loaded into ``registry`` (default: the process's default registry).

    Parameters
    ----------
    registry : Registry, optional
        Which registry (default: the process's default registry).

    Returns
    -------
    list of Plugin
    """
    reg = registry if registry is not None else default_registry()
    return list(reg.ensure_loaded().plugins)


def visualisers(registry: Registry | None = None) -> list[Visualiser]:
    """The visualisers registered in ``registry`` (default: the process's), sorted by name.

    Parameters
    ----------
    registry : Registry, optional
        Which registry (default: the process's default registry).

    Returns
    -------
    list of Visualiser
    """
    reg = registry if registry is not None else default_registry()
    return sorted(reg.objects("visualiser"), key=lambda v: v.name)


def services(registry: Registry | None = None) -> list[Service]:
    """The services registered in ``registry`` (default: the process's), sorted by name.

    Parameters
    ----------
    registry : Registry, optional
        Which registry (default: the process's default registry).

    Returns
    -------
    list of Service
    """
    reg = registry if registry is not None else default_registry()
    return sorted(reg.objects("service"), key=lambda s: s.name)

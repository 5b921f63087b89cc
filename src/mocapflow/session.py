"""Where registries are made: the built-ins of every layer, then plug-ins and node modules.

This is the top layer's side of :mod:`mocapflow.registry`: :func:`registry_for` turns a
:class:`~mocapflow.registry.Recipe` into a registry whose loaders register, on its first lookup,

1. the built-in data types (``mocapflow.data``), formats (``mocapflow.io``) and nodes
   (``mocapflow.nodes``), as origin ``"mocapflow"``;
2. the installed plug-ins the recipe names (all of them when it names none), in name order;
3. the recipe's node modules (``mocapflow run --import``).

``mocapflow/__init__.py`` installs it as the builder of the default registry, so the CLI,
the server and a notebook share one registry per process unless they ask for another
(:func:`open_registry`); worker processes rebuild a run's registry from its recipe.

Examples
--------
>>> reg = open_registry(plugins=[])          # built-ins only, isolated from the default registry
>>> reg.get("node", "mocapflow.io.read").title
'Read file'
>>> sorted(f.name for f in reg.objects("format"))[:3]
['amc', 'asf', 'bvh']
"""

from __future__ import annotations

from typing import Iterable

from mocapflow.registry import Recipe, Registry

__all__ = ["open_registry", "registry_for"]


def _builtins(registry: Registry) -> None:
    from mocapflow import data, io, nodes

    data.registry.register_builtins(registry)
    io.register_builtins(registry)
    nodes.register_builtins(registry)


def registry_for(recipe: Recipe) -> Registry:
    """A registry that loads what ``recipe`` names, on its first lookup.

    Parameters
    ----------
    recipe : Recipe
        The plug-ins and node modules to load.

    Returns
    -------
    Registry
    """

    def plugins(registry: Registry) -> None:
        from mocapflow.plugins import load

        load(registry, recipe.plugins)

    def modules(registry: Registry) -> None:
        from mocapflow.flow.catalog import Catalog

        for module in recipe.modules:
            Catalog(registry).load_module(module)

    return Registry(loaders=[_builtins, plugins, modules], recipe=recipe)


def open_registry(*, plugins: Iterable[str] | None = None, modules: Iterable[str] = ()) -> Registry:
    """A new registry with the built-ins, the installed plug-ins named in ``plugins`` (entry-point
    names; ``None``: all) and the node ``modules``, independent of every other registry.

    Parameters
    ----------
    plugins : iterable of str, optional, keyword-only
        Entry-point names of the installed plug-ins to load; ``None`` loads all.
    modules : iterable of str, keyword-only
        Dotted names of modules whose ``@node`` functions are added (as ``mocapflow run --import``).

    Returns
    -------
    Registry
    """
    return registry_for(Recipe(None if plugins is None else tuple(plugins), tuple(modules)))

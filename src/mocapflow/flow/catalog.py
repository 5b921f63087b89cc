"""The node catalog: the node specs of one registry by stable id, for graphs, the CLI and the palette.

A :class:`Catalog` is a view of the ``"node"`` table of a :class:`~mocapflow.registry.Registry`
(the process's default unless one is given): ``@node`` registers into the default registry as
it decorates, the top layer (``mocapflow.session``) fills other registries with the built-in
library and the plug-ins, and :meth:`Catalog.load_module` adds a researcher's module
(``mocapflow run --import``). The id rule (one origin per id) is the registry's.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Any, Iterator

from mocapflow.errors import ParameterError
from mocapflow.flow.spec import NodeSpec, spec_of
from mocapflow.registry import Registry

__all__ = ["Catalog", "specs_in"]


def specs_in(module: Any) -> list[NodeSpec]:
    """The node specs a module defines (decorated functions and classes whose code is its own).

    Parameters
    ----------
    module : module
        An imported module.

    Returns
    -------
    list of NodeSpec
    """
    found = []
    for obj in vars(module).values():
        spec = getattr(obj, "spec", None)
        if isinstance(spec, NodeSpec) and getattr(spec.impl, "__module__", None) == module.__name__:
            found.append(spec)
    return found


class Catalog:
    """A map from node-type id to :class:`NodeSpec`, over ``registry`` (default: a new empty one).

    ``Catalog(registry)`` shares the registry's table; ``Catalog()`` is a private, empty catalog.
    """

    def __init__(self, registry: Registry | None = None) -> None:
        self.registry = registry if registry is not None else Registry()

    def register(self, obj: Any) -> NodeSpec:
        """Add a spec (or a decorated function/class) under its origin.

        Re-registering the same implementation (a module imported twice) replaces it;
        anything else under a taken id is a :class:`~mocapflow.registry.RegistryConflict` naming both.

        Parameters
        ----------
        obj : NodeSpec or callable
            A spec, or a function or class decorated with :func:`~mocapflow.flow.spec.node`.

        Returns
        -------
        NodeSpec

        Raises
        ------
        RegistryConflict
            If another node holds the id.
        """
        spec = spec_of(obj)
        return self.registry.register("node", spec.id, spec, origin=spec.origin)

    def get(self, node_id: str) -> NodeSpec | None:
        """The spec of node type ``node_id``, or ``None`` if no such node is registered.

        Parameters
        ----------
        node_id : str
            A node type's id.

        Returns
        -------
        NodeSpec or None
        """
        return self.registry.get("node", node_id)

    def __getitem__(self, node_id: str) -> NodeSpec:
        spec = self.registry.get("node", node_id)
        if spec is None:
            raise ParameterError(f"unknown node type {node_id!r}")
        return spec

    def __contains__(self, node_id: object) -> bool:
        return isinstance(node_id, str) and self.registry.has("node", node_id)

    def __iter__(self) -> Iterator[NodeSpec]:
        return iter(sorted(self.registry.objects("node"), key=lambda s: s.id))

    def __len__(self) -> int:
        return len(self.registry.entries("node"))

    def describe(self) -> list[dict]:
        """Every spec as a JSON-able dict, for the editor's palette."""
        return [s.to_dict(self.registry) for s in self]

    def load_module(self, name: str) -> list[NodeSpec]:
        """Import a module of nodes by dotted name, or a ``.py`` file by path, and register its nodes.

        Parameters
        ----------
        name : str
            A dotted module name, or the path of a ``.py`` file.

        Returns
        -------
        list of NodeSpec
            The specs it defines.
        """
        path, given = Path(name), name
        if name.endswith(".py"):
            if not path.is_file():
                raise ParameterError(f"node module file not found: {name}")
            folder = str(path.resolve().parent)
            if folder not in sys.path:
                sys.path.insert(0, folder)
            name = path.stem
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            raise ParameterError(f"cannot import node module {name!r}: {exc}") from None
        specs = [self.register(spec) for spec in specs_in(module)]
        self.registry.remember_module(str(path.resolve()) if given.endswith(".py") else given)
        return specs

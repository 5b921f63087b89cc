"""The node catalog: node specs by stable id, for graphs, the CLI and the editor's palette.

:data:`default_catalog` is filled by ``@node`` (which registers as it
decorates) when the modules that define nodes are imported: the built-in
library ``mocapflow.nodes`` through :meth:`Catalog.load_builtin`, plug-ins
through their own import, a researcher's file through :meth:`Catalog.load_module`
(``mocapflow run --import``). Nothing is imported when this module is.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Any, Iterator

from mocapflow.errors import ParameterError
from mocapflow.flow.spec import NodeSpec, spec_of

__all__ = ["Catalog", "default_catalog", "BUILTIN_MODULE"]

BUILTIN_MODULE = "mocapflow.nodes"


def _where(spec: NodeSpec) -> str:
    impl = spec.impl
    name = f"{getattr(impl, '__module__', '?')}.{getattr(impl, '__qualname__', '?')}"
    return f"{name} (from {spec.origin})"


class Catalog:
    """A map from node-type id to :class:`NodeSpec`."""

    def __init__(self) -> None:
        self._specs: dict[str, NodeSpec] = {}

    def register(self, obj: Any) -> NodeSpec:
        """Add a spec (or a decorated function/class).

        Re-registering the same implementation (a module imported twice) replaces
        it; another implementation under a taken id is a :class:`ParameterError`
        naming both.
        """
        spec = spec_of(obj)
        old = self._specs.get(spec.id)
        if old is not None and _where(old) != _where(spec):
            raise ParameterError(f"node id {spec.id!r} is already registered by {_where(old)}; "
                                 f"cannot register {_where(spec)}")
        self._specs[spec.id] = spec
        return spec

    def get(self, node_id: str) -> NodeSpec | None:
        return self._specs.get(node_id)

    def __getitem__(self, node_id: str) -> NodeSpec:
        try:
            return self._specs[node_id]
        except KeyError:
            raise ParameterError(f"unknown node type {node_id!r}") from None

    def __contains__(self, node_id: object) -> bool:
        return node_id in self._specs

    def __iter__(self) -> Iterator[NodeSpec]:
        return iter(sorted(self._specs.values(), key=lambda s: s.id))

    def __len__(self) -> int:
        return len(self._specs)

    def describe(self) -> list[dict]:
        """Every spec as a JSON-able dict, for the editor's palette."""
        return [s.to_dict() for s in self]

    def load_builtin(self) -> bool:
        """Import the built-in node library (``mocapflow.nodes``) if it is installed, then the
        installed plug-ins (:func:`mocapflow.plugins.load`; a broken one is recorded, not raised).

        Returns whether the library was found. Only the library's own absence is
        ignored; an import error inside it propagates.
        """
        try:
            importlib.import_module(BUILTIN_MODULE)
        except ModuleNotFoundError as exc:
            if exc.name not in (BUILTIN_MODULE, "mocapflow"):
                raise
            return False
        from mocapflow.plugins import load as load_plugins

        load_plugins()
        return True

    def load_module(self, name: str) -> None:
        """Import a module of nodes by dotted name, or a ``.py`` file by path."""
        path = Path(name)
        if name.endswith(".py"):
            if not path.is_file():
                raise ParameterError(f"node module file not found: {name}")
            sys.path.insert(0, str(path.resolve().parent))
            importlib.import_module(path.stem)
            return
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as exc:
            raise ParameterError(f"cannot import node module {name!r}: {exc}") from None


default_catalog = Catalog()
"""The process-wide catalog that ``@node`` registers into."""

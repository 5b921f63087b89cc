"""The data-type registry: stable names for the Python classes that flow through graphs.

Types are plain Python classes; subtyping is Python subclassing. The type table of a
:class:`~mocapflow.registry.Registry` adds
what a class alone lacks for saving and for the web editor: a stable dotted name
(``"mocapflow.QuaternionChannel"``), the registered parent type and a one-line
description. Compatibility of pins is decided elsewhere, in one place
(``mocapflow.flow.types.is_assignable``), from the classes themselves.

Examples
--------
>>> from mocapflow.registry import Registry
>>> reg = TypeRegistry(Registry())
>>> class Signal: ...
>>> class Angle(Signal): ...
>>> _ = reg.register(Signal, "demo.Signal", "any signal")
>>> reg.register(Angle, "demo.Angle", "an angle signal").parent
'demo.Signal'
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator, TypeVar

from mocapflow.errors import ParameterError
from mocapflow.registry import Registry, default_registry

__all__ = ["DataType", "TypeRegistry", "register_type", "register_builtins"]

T = TypeVar("T", bound=type)


@dataclass(frozen=True)
class DataType:
    """One registered type: its stable ``name``, Python ``cls``, ``parent`` name
    (``None`` for a root type), one-line ``description`` and ``origin`` (the
    distribution that registered it, ``"mocapflow"`` for built-ins)."""

    name: str
    cls: type
    parent: str | None
    description: str
    origin: str = "mocapflow"


class TypeRegistry:
    """The data types of one :class:`~mocapflow.registry.Registry`: a two-way map between stable
    names and Python classes (the default registry's when none is given)."""

    def __init__(self, registry: Registry | None = None) -> None:
        self.registry = registry if registry is not None else default_registry()

    def register(self, cls: type, name: str, description: str, *,
                 origin: str = "mocapflow") -> DataType:
        """Register ``cls`` under ``name``; its parent is the nearest registered base class.

        Parameters
        ----------
        cls : type
            The class.
        name : str
            Its data type name (``"Motion"``, ``"gait.GaitTrial"``).
        description : str
            One line on what it holds.
        origin : str, keyword-only
            Who registers it.

        Returns
        -------
        DataType

        Raises
        ------
        ParameterError
            If ``cls`` is not a class or ``name`` is empty; :class:`~mocapflow.registry.RegistryConflict`
            if ``name`` is taken by another class.
        """
        if not isinstance(cls, type):
            raise ParameterError(f"expected a class to register, got {cls!r}")
        if not name or not isinstance(name, str):
            raise ParameterError(f"a type name must be a non-empty string, got {name!r}")
        old = self.registry.get("type", name, load=False)
        if old is not None and old.cls is cls:
            return old
        index = {e.obj.cls: e.obj for e in self.registry.entries("type", load=False)}
        parent = next((index[b].name for b in cls.__mro__[1:] if b in index), None)
        entry = DataType(name, cls, parent, description.strip().splitlines()[0] if description else "", origin)
        return self.registry.register("type", name, entry, origin=origin)

    def _by_cls(self) -> dict[type, DataType]:
        return self.registry.derived("types by class", lambda reg: {e.obj.cls: e.obj for e in reg.entries("type")})

    def by_name(self, name: str) -> DataType:
        """The entry registered under ``name``; :class:`ParameterError` if unknown.

        Parameters
        ----------
        name : str
            A registered data type name.

        Returns
        -------
        DataType

        Raises
        ------
        ParameterError
            If no type has that name.
        """
        entry = self.registry.get("type", name)
        if entry is None:
            known = sorted(e.ident for e in self.registry.entries("type"))
            raise ParameterError(f"unknown data type {name!r}; known: {known}")
        return entry

    def of(self, cls: type) -> DataType | None:
        """The entry of ``cls`` itself, or of its nearest registered base class, or ``None``."""
        index = self._by_cls()
        for base in getattr(cls, "__mro__", (cls,)):
            if base in index:
                return index[base]
        return None

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and self.registry.has("type", name)

    def __iter__(self) -> Iterator[DataType]:
        return iter(sorted(self.registry.objects("type"), key=lambda t: t.name))

    def __len__(self) -> int:
        return len(self.registry.entries("type"))


_DECLARED: list[tuple[type, str, str]] = []
"""Every class declared with :func:`register_type`, in order (what :func:`register_builtins` registers)."""


def register_type(name: str, description: str | None = None) -> Callable[[T], T]:
    """Class decorator: declare the class as data type ``name`` and register it in the default registry.

    The description defaults to the first line of the class docstring; the origin is the
    class's top-level package.

    Parameters
    ----------
    name : str
        The data type name.
    description : str, optional
        One line on what it holds.

    Returns
    -------
    callable
        The decorator; it returns the class unchanged.
    """

    def decorate(cls: T) -> T:
        text = description or (cls.__doc__ or "").strip()
        _DECLARED.append((cls, name, text))
        TypeRegistry().register(cls, name, text, origin=cls.__module__.split(".")[0])
        return cls

    return decorate


def register_builtins(registry: Registry) -> None:
    """Register mocapflow's own data types (every ``mocapflow.data`` module's) into ``registry``.

    Parameters
    ----------
    registry : Registry
        Where to register them.
    """
    import mocapflow.data  # noqa: F401  (its modules declare the types)

    view = TypeRegistry(registry)
    for cls, name, text in _DECLARED:
        if cls.__module__.startswith("mocapflow."):
            view.register(cls, name, text, origin="mocapflow")

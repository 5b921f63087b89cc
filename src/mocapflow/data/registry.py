"""The data-type registry: stable names for the Python classes that flow through graphs.

Types are plain Python classes; subtyping is Python subclassing. The registry adds
what a class alone lacks for saving and for the web editor: a stable dotted name
(``"mocapflow.QuaternionChannel"``), the registered parent type and a one-line
description. Compatibility of pins is decided elsewhere, in one place
(``mocapflow.flow.types.is_assignable``), from the classes themselves.

Examples
--------
>>> from mocapflow.data.registry import TypeRegistry
>>> reg = TypeRegistry()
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

__all__ = ["DataType", "TypeRegistry", "types", "register_type"]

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
    """A two-way map between stable type names and Python classes."""

    def __init__(self) -> None:
        self._by_name: dict[str, DataType] = {}
        self._by_cls: dict[type, DataType] = {}

    def register(self, cls: type, name: str, description: str, *,
                 origin: str = "mocapflow") -> DataType:
        """Register ``cls`` under ``name``; its parent is the nearest registered base class.

        Raises
        ------
        ParameterError
            If ``name`` is taken by another class, or ``cls`` is registered under another name.
        """
        if not isinstance(cls, type):
            raise ParameterError(f"expected a class to register, got {cls!r}")
        if not name or not isinstance(name, str):
            raise ParameterError(f"a type name must be a non-empty string, got {name!r}")
        old = self._by_name.get(name)
        if old is not None and old.cls is not cls:
            raise ParameterError(
                f"type name {name!r} is already registered for {old.cls.__qualname__} "
                f"(by {old.origin}); cannot register {cls.__qualname__} (by {origin})")
        if cls in self._by_cls and self._by_cls[cls].name != name:
            raise ParameterError(
                f"{cls.__qualname__} is already registered as {self._by_cls[cls].name!r}")
        parent = next((self._by_cls[b].name for b in cls.__mro__[1:] if b in self._by_cls), None)
        entry = DataType(name, cls, parent, description.strip().splitlines()[0] if description else "",
                         origin)
        self._by_name[name] = entry
        self._by_cls[cls] = entry
        return entry

    def by_name(self, name: str) -> DataType:
        """The entry registered under ``name``; :class:`ParameterError` if unknown."""
        try:
            return self._by_name[name]
        except KeyError:
            raise ParameterError(f"unknown data type {name!r}; known: {sorted(self._by_name)}") from None

    def of(self, cls: type) -> DataType | None:
        """The entry of ``cls`` itself, or of its nearest registered base class, or ``None``."""
        for base in getattr(cls, "__mro__", (cls,)):
            if base in self._by_cls:
                return self._by_cls[base]
        return None

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def __iter__(self) -> Iterator[DataType]:
        return iter(sorted(self._by_name.values(), key=lambda t: t.name))

    def __len__(self) -> int:
        return len(self._by_name)


types = TypeRegistry()
"""The process-wide registry that built-in types and plug-ins register into."""


def register_type(name: str, description: str | None = None) -> Callable[[T], T]:
    """Class decorator: register the class in :data:`types` under ``name``.

    The description defaults to the first line of the class docstring.
    """

    def decorate(cls: T) -> T:
        types.register(cls, name, description or (cls.__doc__ or "").strip())
        return cls

    return decorate

"""Pin types: the one place that decides which value may flow into which pin.

Types are Python classes. A pin of type ``dst`` accepts an output of type
``src`` when :func:`is_assignable` says so:

* ``dst`` is ``Any`` (accepts everything) or ``src`` is ``Any`` (a dynamic
  output, checked by the node that receives it);
* both are classes and ``issubclass(src, dst)`` (``Angle`` into ``Signal``),
  or ``int`` into ``float`` and ``int``/``float`` into ``complex`` (PEP 484's numeric tower);
* ``dst`` is a union (``A | B``, ``Optional[A]``) and ``src`` fits one member;
  ``src`` is a union and every member fits ``dst``;
* both are ``list[...]`` (or ``tuple[...]``, ``dict[...]``) with the same origin
  and assignable arguments; a bare ``list`` accepts any ``list[T]``.

Types are named for the JSON format and the web catalog by
:func:`type_name`: the data-type registry name when the class is registered
(``"mocapflow.Channel"``), ``"Any"``, ``"builtins.float"`` for built-ins,
``"module.Qualname"`` otherwise; unions as ``"A | B"``, containers as
``"list[A]"``. :func:`type_from_name` reverses it without importing anything.
"""

from __future__ import annotations

import builtins
import numbers
import sys
import types as _pytypes
import typing
from typing import Any

from mocapflow.data.registry import TypeRegistry
from mocapflow.errors import ParameterError
from mocapflow.registry import Registry

__all__ = ["is_assignable", "value_fits", "type_name", "type_from_name", "union_members"]

_NUMERIC_TOWER = {float: (int,), complex: (int, float)}
_CONTAINERS = {list: "list", tuple: "tuple", dict: "dict", set: "set", frozenset: "frozenset"}


def union_members(tp: Any) -> tuple | None:
    """The members of a union type (``A | B`` or ``typing.Union``), else ``None``.

    Parameters
    ----------
    tp : type
        Any type.

    Returns
    -------
    tuple of type or None
    """
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is _pytypes.UnionType:
        return typing.get_args(tp)
    return None


def _strip(tp: Any) -> Any:
    """Drop ``Annotated`` metadata."""
    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def is_assignable(src: Any, dst: Any) -> bool:
    """Whether a value of type ``src`` may be connected to a pin of type ``dst``.

    Parameters
    ----------
    src : type
        The output pin's type.
    dst : type
        The input pin's type.

    Returns
    -------
    bool

    Examples
    --------
    >>> is_assignable(bool, int), is_assignable(float, int), is_assignable(int, int | str)
    (True, False, True)
    >>> is_assignable(list[bool], list[int]), is_assignable(list[int], list)
    (True, True)
    """
    src, dst = _strip(src), _strip(dst)
    if dst is Any or src is Any or src is dst:
        return True
    members = union_members(src)
    if members is not None:
        return all(is_assignable(m, dst) for m in members)
    members = union_members(dst)
    if members is not None:
        return any(is_assignable(src, m) for m in members)
    s_origin, d_origin = typing.get_origin(src), typing.get_origin(dst)
    if d_origin is not None or s_origin is not None:
        s_base, d_base = s_origin or src, d_origin or dst
        if not (isinstance(s_base, type) and isinstance(d_base, type) and issubclass(s_base, d_base)):
            return False
        if d_origin is None:  # bare list accepts list[T]
            return True
        s_args, d_args = typing.get_args(src), typing.get_args(dst)
        if s_origin is None or len(s_args) != len(d_args):
            return False
        return all(is_assignable(s, d) for s, d in zip(s_args, d_args))
    if dst in _NUMERIC_TOWER and isinstance(src, type) and any(issubclass(src, t) for t in _NUMERIC_TOWER[dst]):
        return True
    return isinstance(src, type) and isinstance(dst, type) and issubclass(src, dst)


_NUMBER_ABCS = {int: numbers.Integral, float: numbers.Real, complex: numbers.Complex}


def value_fits(cls: type, tp: Any) -> bool:
    """Whether a value of class ``cls`` may leave through an output pin of type ``tp`` (run-time check).

    Parameters
    ----------
    cls : type
        The class of the value.
    tp : type
        The output pin's type.

    Returns
    -------
    bool

    Examples
    --------
    >>> value_fits(int, float), value_fits(str, int), value_fits(list, list[float]), value_fits(type(None), int | None)
    (True, False, True, True)
    """
    tp = _strip(tp)
    if tp is Any or cls is tp:
        return True
    members = union_members(tp)
    if members is not None:
        return any(value_fits(cls, m) for m in members)
    origin = typing.get_origin(tp)
    if origin is not None:  # list[float]: the container only
        return not isinstance(origin, type) or issubclass(cls, origin)
    if not isinstance(tp, type):  # a TypeVar, a NewType...: not checked
        return True
    number = _NUMBER_ABCS.get(tp)
    if number is not None and issubclass(cls, number):
        return True
    return is_assignable(cls, tp)


def output_mismatch(cls: type, tp: Any, pin: str) -> str:
    """The failure of a job that returned a value of class ``cls`` for output ``pin`` of type ``tp``.

    >>> output_mismatch(str, float, "out")
    "TypeError: returned builtins.str, expected builtins.float for pin 'out'"
    """
    return f"TypeError: returned {_short_name(cls)}, expected {_short_name(tp)} for pin {pin!r}"


def _short_name(tp: Any) -> str:
    try:
        return "None" if tp is type(None) else type_name(tp)
    except Exception:  # noqa: BLE001 - a type without a stable name
        return getattr(tp, "__qualname__", repr(tp))


def type_name(tp: Any, registry: Registry | None = None) -> str:
    """The stable name of a pin type, for JSON files and the editor's catalog (names of data types
    from ``registry``, default: the process's default registry).

    Parameters
    ----------
    tp : type
        A pin type: a class, a union, a generic such as ``list[float]``, or ``Any``.
    registry : Registry, optional
        Whose data type names (default: the process's default registry).

    Returns
    -------
    str
    """
    tp = _strip(tp)
    if tp is Any:
        return "Any"
    if tp is None or tp is type(None):
        return "None"
    members = union_members(tp)
    if members is not None:
        return " | ".join(type_name(m, registry) for m in members)
    origin = typing.get_origin(tp)
    if origin is not None:
        base = _CONTAINERS.get(origin) or type_name(origin, registry)
        return f"{base}[{', '.join(type_name(a, registry) for a in typing.get_args(tp))}]"
    entry = TypeRegistry(registry).of(tp) if isinstance(tp, type) else None
    if entry is not None and entry.cls is tp:
        return entry.name
    if isinstance(tp, type):
        if tp in _CONTAINERS:
            return _CONTAINERS[tp]
        return f"{tp.__module__}.{tp.__qualname__}"
    raise ParameterError(f"cannot name pin type {tp!r}: expected a class, Any, a union or a container")


def _split_top(text: str, sep: str) -> list[str]:
    """Split ``text`` on ``sep`` outside square brackets."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        depth += (ch == "[") - (ch == "]")
        if depth == 0 and text.startswith(sep, i):
            parts.append(text[start:i])
            start = i + len(sep)
    parts.append(text[start:])
    return [p.strip() for p in parts]


def type_from_name(name: str, registry: Registry | None = None) -> Any:
    """The type named ``name`` (inverse of :func:`type_name`, data types looked up in ``registry``).

    Only registered types, built-ins and classes of already imported modules
    resolve; nothing is imported. :class:`ParameterError` if unknown.

    Parameters
    ----------
    name : str
        A name :func:`type_name` gave.
    registry : Registry, optional
        Whose data type names (default: the process's default registry).

    Returns
    -------
    type

    Raises
    ------
    ParameterError
        If the name is unknown.
    """
    name = name.strip()
    parts = _split_top(name, "|")
    if len(parts) > 1:
        return typing.Union[tuple(type_from_name(p, registry) for p in parts)]
    if name == "Any":
        return Any
    if name == "None":
        return type(None)
    if name.endswith("]") and "[" in name:
        head, args = name[:-1].split("[", 1)
        origin = next((c for c, n in _CONTAINERS.items() if n == head), None) or type_from_name(head, registry)
        resolved = tuple(type_from_name(a, registry) for a in _split_top(args, ","))
        return origin[resolved if len(resolved) > 1 else resolved[0]]
    types = TypeRegistry(registry)
    if name in types:
        return types.by_name(name).cls
    for cls, short in _CONTAINERS.items():
        if name == short:
            return cls
    module, _, qualname = name.rpartition(".")
    if module == "builtins" and isinstance(getattr(builtins, qualname, None), type):
        return getattr(builtins, qualname)
    obj: Any = sys.modules.get(module)
    for part in qualname.split(".") if obj is not None else ():
        obj = getattr(obj, part, None)
    if isinstance(obj, type):
        return obj
    raise ParameterError(f"unknown pin type {name!r}: not a registered data type, a built-in "
                         "or a class of an imported module")

"""Node specs: what a node type declares (pins, settings, id, version), and ``@node``.

``@node`` turns a typed function (or a class, for stateful sources and sinks)
into a :class:`NodeSpec`, attaches it as ``obj.spec`` and registers it in the
default registry. The object itself is returned unchanged, so it stays callable
from a notebook and picklable by reference (process pools, Dask).

How parameters are read, in order:

1. a parameter annotated :class:`~mocapflow.flow.context.JobContext` receives
   the job's context (progress, cancellation, log); it is neither pin nor setting;
2. a parameter **with a default** whose type is a setting kind is a setting:
   ``float``, ``int``, ``bool``, ``str``, ``pathlib.Path``, a ``Literal[...]``
   or an ``enum.Enum`` (kind ``"enum"``). Ranges, choices and help text come
   from ``typing.Annotated``: ``gain: Annotated[float, Range(0, 10), Doc("dB")] = 1.0``,
   ``mode: Annotated[str, Choices("a", "b")] = "a"`` or ``mode: Literal["a", "b"] = "a"``;
3. every other parameter is an input pin of its annotated type; a pin whose
   default is ``None`` (``x: Signal | None = None``) is optional.

The return annotation gives the output pins: a ``NamedTuple`` class gives one
pin per field, ``None`` gives none, any other type one pin named ``"out"``.

Kinds of node:

* ``"function"``: fires once per set of inputs (per item of a stream);
* ``"source"``: a generator function whose return annotation is
  ``Iterator[T]`` (settings only), or a class with ``items(self) -> Iterator[T]``;
  the items become a stream on the output pin ``"out"``;
* ``"sink"``: a class with ``collect(self, <input pins>)``, called once per
  item in item order, and optionally ``result(self) -> R`` (output pin
  ``"result"``, a single value available when the stream ends).

A class's settings are the parameters of its ``__init__``.
"""

from __future__ import annotations

import collections.abc
import enum
import inspect
import pathlib
import typing
from dataclasses import dataclass, field
from typing import Any, Callable, Literal

from mocapflow.errors import ParameterError
from mocapflow.flow.types import type_name
from mocapflow.registry import Registry

__all__ = ["Range", "Choices", "Doc", "PinSpec", "SettingSpec", "NodeSpec", "node", "spec_of"]

SETTING_KINDS = ("float", "int", "bool", "str", "enum", "path")


@dataclass(frozen=True)
class Range:
    """``Annotated`` marker: inclusive bounds of a numeric setting (``None`` for open)."""

    min: float | None = None
    max: float | None = None


class Choices:
    """``Annotated`` marker: the allowed values of a setting."""

    def __init__(self, *values: Any) -> None:
        self.values = tuple(values)


@dataclass(frozen=True)
class Doc:
    """``Annotated`` marker: the help text of a setting or pin."""

    text: str


@dataclass(frozen=True)
class PinSpec:
    """An input or output pin: ``name``, Python ``type``, ``optional`` (inputs), ``doc``."""

    name: str
    type: Any = Any
    optional: bool = False
    doc: str = ""

    def to_dict(self, registry: Registry | None = None) -> dict:
        """The pin as a JSON-able dict, its type named by :func:`~mocapflow.flow.types.type_name` in ``registry``.

        Parameters
        ----------
        registry : Registry, optional
            Whose names the types get (:func:`~mocapflow.flow.types.type_name`); ``None`` for the
            process's default registry.

        Returns
        -------
        dict
        """
        return {"name": self.name, "type": type_name(self.type, registry), "optional": self.optional,
                "doc": self.doc}


@dataclass(frozen=True)
class SettingSpec:
    """A setting: ``kind`` (one of :data:`SETTING_KINDS`), ``default``, bounds, choices, ``doc``.

    Values are stored as JSON scalars: a path as ``str``, an enum by its value.
    ``enum_cls`` converts back for the call.
    """

    name: str
    kind: str
    default: Any
    min: float | None = None
    max: float | None = None
    choices: tuple | None = None
    doc: str = ""
    enum_cls: type | None = None

    def problems(self, value: Any) -> list[str]:
        """Every reason ``value`` is not acceptable (empty when it is).

        Parameters
        ----------
        value : object
            A stored value (JSON-able: a number, text, bool, list, ...).

        Returns
        -------
        list of str
        """
        expected = {"float": (int, float), "int": int, "bool": bool, "str": str, "path": str}.get(self.kind)
        if expected is not None and (not isinstance(value, expected)
                                     or (self.kind in ("int", "float") and isinstance(value, bool))):
            return [f"expected {self.kind}, got {type(value).__name__} {value!r}"]
        if self.choices is not None and value not in self.choices:
            return [f"{value!r} is not one of {list(self.choices)}"]
        if self.min is not None and value < self.min:
            return [f"{value!r} is below the minimum {self.min}"]
        if self.max is not None and value > self.max:
            return [f"{value!r} is above the maximum {self.max}"]
        return []

    def parse(self, text: str) -> Any:
        """Convert command-line text to a stored value; :class:`ParameterError` if impossible.

        Parameters
        ----------
        text : str
            The value as typed.

        Returns
        -------
        object
            The stored value.
        """
        try:
            if self.kind == "float":
                return float(text)
            if self.kind == "int":
                return int(text)
            if self.kind == "bool":
                return {"true": True, "1": True, "yes": True, "false": False, "0": False, "no": False}[text.lower()]
        except (ValueError, KeyError):
            raise ParameterError(f"setting {self.name!r}: cannot read {text!r} as {self.kind}") from None
        for choice in self.choices or ():
            if str(choice) == text:
                return choice
        return text

    def to_call(self, value: Any) -> Any:
        """The value as the node's function receives it (``Path``, enum member, float).

        Parameters
        ----------
        value : object
            A stored value that has no :meth:`problems`.

        Returns
        -------
        object
        """
        if self.kind == "path":
            return pathlib.Path(value)
        if self.enum_cls is not None:
            return self.enum_cls(value)
        if self.kind == "float":
            return float(value)
        return value

    def to_dict(self) -> dict:
        """The setting as a JSON-able dict (kind, default, bounds, choices, doc)."""
        return {"name": self.name, "kind": self.kind, "default": self.default, "min": self.min,
                "max": self.max, "choices": None if self.choices is None else list(self.choices),
                "doc": self.doc}


@dataclass(eq=False)
class NodeSpec:
    """A node type: stable ``id`` (``"mocapflow.lifting.forward"``), ``version``,
    ``category``, ``doc``, pins, settings, ``kind`` and the implementation ``impl``."""

    id: str
    version: int
    category: str
    doc: str
    inputs: tuple[PinSpec, ...]
    outputs: tuple[PinSpec, ...]
    settings: tuple[SettingSpec, ...]
    kind: str = "function"
    impl: Any = None
    title: str = ""
    context_param: str | None = None
    migrate_fn: Callable[[dict, int], dict] | None = None
    origin: str = "mocapflow"
    _index: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self._index = {("in", p.name): p for p in self.inputs} | {("out", p.name): p for p in self.outputs} \
            | {("set", s.name): s for s in self.settings}

    def input(self, name: str) -> PinSpec | None:
        """The input pin ``name``, or ``None``.

        Parameters
        ----------
        name : str
            The pin's name.

        Returns
        -------
        PinSpec or None
        """
        return self._index.get(("in", name))

    def output(self, name: str) -> PinSpec | None:
        """The output pin ``name``, or ``None``.

        Parameters
        ----------
        name : str
            The pin's name.

        Returns
        -------
        PinSpec or None
        """
        return self._index.get(("out", name))

    def setting(self, name: str) -> SettingSpec | None:
        """The setting ``name``, or ``None``.

        Parameters
        ----------
        name : str
            The setting's name.

        Returns
        -------
        SettingSpec or None
        """
        return self._index.get(("set", name))

    def default_settings(self) -> dict:
        """Every setting's default, by name."""
        return {s.name: s.default for s in self.settings}

    def migrate(self, settings: dict, from_version: int) -> dict:
        """Settings saved by version ``from_version`` of this node type, brought to :attr:`version`.

        Parameters
        ----------
        settings : dict
            The settings as saved.
        from_version : int
            The node type's version they were saved by.

        Returns
        -------
        dict
        """
        if from_version == self.version or self.migrate_fn is None:
            return dict(settings)
        return dict(self.migrate_fn(dict(settings), from_version))

    def to_dict(self, registry: Registry | None = None) -> dict:
        """The catalog entry the web editor shows (JSON-able; type names from ``registry``).

        Parameters
        ----------
        registry : Registry, optional
            Whose names the types get (:func:`~mocapflow.flow.types.type_name`); ``None`` for the
            process's default registry.

        Returns
        -------
        dict
        """
        return {"id": self.id, "version": self.version, "category": self.category, "title": self.title,
                "doc": self.doc, "kind": self.kind, "origin": self.origin,
                "inputs": [p.to_dict(registry) for p in self.inputs],
                "outputs": [p.to_dict(registry) for p in self.outputs],
                "settings": [s.to_dict() for s in self.settings]}


def spec_of(obj: Any) -> NodeSpec:
    """The spec of a decorated function or class, or the spec itself.

    Parameters
    ----------
    obj : NodeSpec or callable
        A spec, or a function or class decorated with :func:`node`.

    Returns
    -------
    NodeSpec

    Raises
    ------
    ParameterError
        If ``obj`` is neither.
    """
    if isinstance(obj, NodeSpec):
        return obj
    spec = getattr(obj, "spec", None)
    if not isinstance(spec, NodeSpec):
        raise ParameterError(f"{obj!r} is not a node: decorate it with @node")
    return spec


def _setting_kind(tp: Any) -> tuple[str, tuple | None, type | None] | None:
    """``(kind, choices, enum_cls)`` if ``tp`` is a setting type, else ``None``."""
    if typing.get_origin(tp) is Literal:
        return "enum", typing.get_args(tp), None
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return "enum", tuple(m.value for m in tp), tp
    simple = {bool: "bool", int: "int", float: "float", str: "str"}
    if tp in simple:
        return simple[tp], None, None
    if isinstance(tp, type) and issubclass(tp, pathlib.PurePath):
        return "path", None, None
    return None


def _markers(annotation: Any) -> tuple[Any, list]:
    if typing.get_origin(annotation) is typing.Annotated:
        base, *meta = typing.get_args(annotation)
        return base, meta
    return annotation, []


def _make_setting(name: str, tp: Any, meta: list, default: Any, where: str) -> SettingSpec:
    kind, choices, enum_cls = _setting_kind(tp)
    rng = next((m for m in meta if isinstance(m, Range)), Range())
    choice_marker = next((m for m in meta if isinstance(m, Choices)), None)
    if choice_marker is not None:
        kind, choices = "enum", choice_marker.values
    doc = next((m.text for m in meta if isinstance(m, Doc)), "")
    if isinstance(default, enum.Enum):
        default = default.value
    if isinstance(default, pathlib.PurePath):
        default = str(default)
    setting = SettingSpec(name, kind, default, rng.min, rng.max, choices, doc, enum_cls)
    bad = setting.problems(default)
    if bad:
        raise ParameterError(f"{where}: default of setting {name!r}: {bad[0]}")
    return setting


def _read_params(fn: Callable, where: str, skip_self: bool = False):
    """Split a signature into input pins, settings and the context parameter."""
    from mocapflow.flow.context import JobContext

    hints = typing.get_type_hints(fn, include_extras=True)
    inputs, settings, ctx = [], [], None
    params = list(inspect.signature(fn).parameters.values())[1 if skip_self else 0:]
    for p in params:
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            raise ParameterError(f"{where}: *args/**kwargs cannot become pins or settings ({p.name!r})")
        annotation = hints.get(p.name, Any)
        base, meta = _markers(annotation)
        if base is JobContext:
            ctx = p.name
        elif p.default is not p.empty and p.default is not None and _setting_kind(base) is not None:
            settings.append(_make_setting(p.name, base, meta, p.default, where))
        else:
            doc = next((m.text for m in meta if isinstance(m, Doc)), "")
            inputs.append(PinSpec(p.name, base, optional=p.default is None, doc=doc))
    return tuple(inputs), tuple(settings), ctx


def _outputs(annotation: Any, single_name: str = "out") -> tuple[PinSpec, ...]:
    if annotation is None or annotation is type(None) or annotation is inspect.Signature.empty:
        return ()
    if isinstance(annotation, type) and issubclass(annotation, tuple) and hasattr(annotation, "_fields"):
        hints = typing.get_type_hints(annotation)
        return tuple(PinSpec(f, hints.get(f, Any)) for f in annotation._fields)
    return (PinSpec(single_name, annotation),)


def _iterated(annotation: Any) -> Any | None:
    """``T`` if ``annotation`` is ``Iterator[T]``/``Iterable[T]``/``Generator[T, ...]``, else ``None``."""
    origin = typing.get_origin(annotation)
    if origin in (collections.abc.Iterator, collections.abc.Iterable, collections.abc.Generator):
        args = typing.get_args(annotation)
        return args[0] if args else Any
    return None


def _build(obj: Any, id: str, version: int, category: str, title: str | None,
           migrate: Callable | None, origin: str | None) -> NodeSpec:
    where = f"node {id!r}"
    doc = inspect.cleandoc(obj.__doc__ or "")
    common = dict(id=id, version=version, category=category, doc=doc, impl=obj, migrate_fn=migrate,
                  title=title or obj.__name__.replace("_", " "),
                  origin=origin or obj.__module__.split(".")[0])
    if inspect.isclass(obj):
        _, settings, _ = _read_params(obj.__init__, where, skip_self=True) if "__init__" in vars(obj) \
            else ((), (), None)
        if hasattr(obj, "items"):
            item = _iterated(typing.get_type_hints(obj.items).get("return", Any))
            return NodeSpec(inputs=(), outputs=(PinSpec("out", Any if item is None else item),),
                            settings=settings, kind="source", **common)
        if hasattr(obj, "collect"):
            inputs, _, ctx = _read_params(obj.collect, where, skip_self=True)
            result = typing.get_type_hints(obj.result).get("return", Any) if hasattr(obj, "result") else None
            return NodeSpec(inputs=inputs, outputs=_outputs(result, "result"), settings=settings,
                            kind="sink", context_param=ctx, **common)
        raise ParameterError(f"{where}: a node class needs items() (a source) or collect() (a sink)")
    if not callable(obj):
        raise ParameterError(f"{where}: @node decorates a function or a class, got {obj!r}")
    inputs, settings, ctx = _read_params(obj, where)
    ret = typing.get_type_hints(obj, include_extras=True).get("return", inspect.Signature.empty)
    item = _iterated(ret)
    if item is not None:
        if inputs:
            raise ParameterError(f"{where}: a source takes settings only, not pins {[p.name for p in inputs]}")
        return NodeSpec(inputs=(), outputs=(PinSpec("out", item),), settings=settings, kind="source",
                        context_param=ctx, **common)
    return NodeSpec(inputs=inputs, outputs=_outputs(ret), settings=settings, context_param=ctx, **common)


def node(id: str | None = None, *, version: int = 1, category: str = "", title: str | None = None,
         migrate: Callable[[dict, int], dict] | None = None, origin: str | None = None,
         register: bool = True) -> Callable:
    """Decorator: build the :class:`NodeSpec` of a function or class and register it.

    Parameters
    ----------
    id : str, optional
        Stable dotted id; defaults to ``"<module>.<name>"``. Saved graphs refer to it.
    version : int
        Bump when settings change meaning; ``migrate(settings, from_version)``
        converts settings saved by older versions.
    category : str
        Palette category (``"sources"``, ``"filters"``...).
    title : str, optional
        Display name; defaults to the function name.
    migrate : callable, optional
        ``migrate(settings, from_version)``: the settings saved by an older version, brought to
        ``version``; ``None`` keeps them as they are.
    origin : str, optional
        The distribution or plug-in that provides the node (default: top-level package).
    register : bool
        Register into the process's default registry (:func:`mocapflow.registry.default_registry`;
        default ``True``).

    Examples
    --------
    >>> from typing import Annotated
    >>> @node("demo.scale", category="maths", register=False)
    ... def scale(x: float, factor: Annotated[float, Range(0, 10)] = 2.0) -> float:
    ...     "Multiply by a factor."
    ...     return x * factor
    >>> [p.name for p in scale.spec.inputs], [s.name for s in scale.spec.settings], scale(3.0)
    (['x'], ['factor'], 6.0)
    """

    def decorate(obj: Any) -> Any:
        node_id = id or f"{obj.__module__}.{obj.__qualname__}"
        if not isinstance(version, int) or version < 1:
            raise ParameterError(f"node {node_id!r}: version must be a positive int, got {version!r}")
        obj.spec = _build(obj, node_id, version, category, title, migrate, origin)
        if register:
            from mocapflow.registry import default_registry

            default_registry().register("node", node_id, obj.spec, origin=obj.spec.origin)
        return obj

    return decorate

"""The registry: everything a process knows by id (data types, file formats, node types, visualisers, services).

One :class:`Registry` holds one table per *kind* (:data:`KINDS`) and owns the one rule for ids
(:meth:`Registry.register`): an id belongs to the first origin (a distribution: ``"mocapflow"``
for the built-ins, a plug-in's name, a researcher's module) that registers it; the same origin
may register it again with the same code (a module imported twice, a reload) and replaces it;
anything else is a :class:`RegistryConflict` naming both. The layers read their own kind through
small views (``mocapflow.data.registry.TypeRegistry``, ``mocapflow.flow.catalog.Catalog``,
``mocapflow.io.formats``) that take a registry; nothing here knows what the entries are.

A registry is filled by *loaders* (callables ``loader(registry)``) that run once, in order, on
its first lookup; :meth:`Registry.register` never waits for them. The top layer
(``mocapflow.session``) makes registries from a :class:`Recipe`: the built-ins, then the named
plug-ins and node modules. A worker process rebuilds the registry of a run from that recipe
(:func:`adopt`), so plug-in types, formats and nodes are the same on every executor.

State, per process: the default registry (:func:`default_registry`, made from the full recipe
on first use) and the builder that turns a recipe into a registry (installed by
``mocapflow/__init__.py``, so that the layers below never import the layers that fill it).

Examples
--------
>>> reg = Registry()
>>> reg.register("format", "xyz", "an XYZ reader", origin="lab-tools")
'an XYZ reader'
>>> reg.get("format", "xyz"), reg.origin("format", "xyz")
('an XYZ reader', 'lab-tools')
>>> reg.register("format", "xyz", "another reader", origin="other-lab")
Traceback (most recent call last):
...
mocapflow.registry.RegistryConflict: format 'xyz' is already registered by lab-tools; other-lab cannot register it again
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

from mocapflow.errors import ParameterError

__all__ = ["KINDS", "Entry", "Recipe", "Registry", "RegistryConflict", "default_registry", "adopt",
           "install_builder"]

KINDS = ("type", "format", "node", "visualiser", "service")
"""The kinds of entry a registry holds."""

_CODE = {"type": ("cls",), "format": ("reader", "writer", "header", "sniff"), "node": ("impl",),
         "visualiser": ("module",), "service": ("factory",)}
"""For each kind, the attributes of an entry that are its code (what "the same code" compares)."""


class RegistryConflict(ParameterError):
    """An id is claimed by a second origin, or by other code of its own origin."""


@dataclass(frozen=True, slots=True)
class Entry:
    """One registered object: its ``kind``, ``ident``, the object and the ``origin`` that registered it."""

    kind: str
    ident: str
    obj: Any
    origin: str


@dataclass(frozen=True)
class Recipe:
    """What a registry is made of, small enough to send to a worker.

    ``plugins``: names of the installed plug-ins (entry points) to load, or ``None`` for all of them;
    ``modules``: node modules (dotted names or ``.py`` paths) imported on top, in order.
    """

    plugins: tuple[str, ...] | None = None
    modules: tuple[str, ...] = ()


def _qualified(code: Any) -> str:
    if hasattr(code, "__qualname__"):
        return f"{getattr(code, '__module__', '?')}.{code.__qualname__}"
    return repr(code)


def _code(kind: str, obj: Any) -> str:
    """The qualified names of the code behind ``obj`` (classes, functions, a module path)."""
    parts = [getattr(obj, name) for name in _CODE[kind] if hasattr(obj, name)]
    return ", ".join(_qualified(c) for c in parts if c is not None) if parts else _qualified(obj)


@dataclass(eq=False)
class Registry:
    """Tables of entries by kind and id, filled by loaders on first lookup.

    Parameters
    ----------
    loaders : list of callables, optional
        Each is called once with the registry, in order, before the first lookup.
    recipe : Recipe, optional
        What the loaders load, for worker processes to rebuild the same registry (:func:`adopt`);
        ``None`` for a registry filled by hand.
    """

    loaders: list[Callable[["Registry"], None]] = field(default_factory=list, repr=False)
    recipe: Recipe | None = None
    plugins: list[Any] = field(default_factory=list, repr=False)
    """Records of the plug-ins loaded into this registry (``mocapflow.plugins.Plugin``), failed ones too."""

    def __post_init__(self) -> None:
        self._tables: dict[str, dict[str, Entry]] = {kind: {} for kind in KINDS}
        self._lock = threading.RLock()
        self._loading = False
        self.version = 0
        """Bumped by every change, so views can cache what they derive from a table."""
        self._derived: dict[Any, tuple[int, Any]] = {}

    def ensure_loaded(self) -> "Registry":
        """Run the pending loaders (once, in order); returns the registry. Other threads wait for them;
        a loader that looks something up meanwhile sees what is registered so far. A loader leaves the
        list only once it has run, so that no other thread takes the registry for loaded before then."""
        if not self.loaders:
            return self
        with self._lock:
            if self._loading:
                return self
            self._loading = True
            try:
                while self.loaders:
                    try:
                        self.loaders[0](self)
                    finally:
                        self.loaders.pop(0)
            finally:
                self._loading = False
        return self

    def register(self, kind: str, ident: str, obj: Any, *, origin: str, replace: bool = False) -> Any:
        """Add ``obj`` under ``(kind, ident)`` for ``origin``; returns ``obj``.

        The same object again is a no-op; the same origin with the same code (or with
        ``replace=True``) replaces the entry; anything else raises :class:`RegistryConflict`.

        Parameters
        ----------
        kind : str
            One of :data:`KINDS` (``"node"``, ``"format"``, ``"type"``, ...).
        ident : str
            Its id within the kind.
        obj : object
            What to register.
        origin : str, keyword-only
            Who registers it: ``"mocapflow"``, a plug-in's distribution, a module.
        replace : bool, keyword-only
            Whether to replace an entry of another origin or code.

        Returns
        -------
        object
            ``obj``.

        Raises
        ------
        RegistryConflict
            If another origin, or other code, holds ``(kind, ident)`` and ``replace`` is false.
        ParameterError
            If ``kind`` is not one of :data:`KINDS`.
        """
        if kind not in self._tables:
            raise ParameterError(f"unknown registry kind {kind!r}; known: {', '.join(KINDS)}")
        if not isinstance(ident, str) or not ident:
            raise ParameterError(f"a {kind} id must be a non-empty string, got {ident!r}")
        with self._lock:
            table = self._tables[kind]
            old = table.get(ident)
            if old is not None and old.obj is not obj and not (
                    old.origin == origin and (replace or _code(kind, old.obj) == _code(kind, obj))):
                who = origin if origin != old.origin else f"{_code(kind, obj)} (from {origin})"
                was = old.origin if origin != old.origin else f"{_code(kind, old.obj)} (from {old.origin})"
                raise RegistryConflict(f"{kind} {ident!r} is already registered by {was}; "
                                       f"{who} cannot register it again")
            table[ident] = Entry(kind, ident, obj, origin)
            self.version += 1
        return obj

    def get(self, kind: str, ident: str, default: Any = None, *, load: bool = True) -> Any:
        """The object registered under ``(kind, ident)``, or ``default`` (``load=False``: without
        running the loaders first, for code that registers while they run).

        Parameters
        ----------
        kind : str
            One of :data:`KINDS` (``"node"``, ``"format"``, ``"type"``, ...).
        ident : str
            Its id within the kind.
        default : object
            What to return when nothing is registered there.
        load : bool, keyword-only
            Whether to run the pending loaders (plug-ins) first.

        Returns
        -------
        object
        """
        if load:
            self.ensure_loaded()
        entry = self._tables[kind].get(ident)
        return default if entry is None else entry.obj

    def origin(self, kind: str, ident: str) -> str | None:
        """Who registered ``(kind, ident)``, or ``None``.

        Parameters
        ----------
        kind : str
            One of :data:`KINDS` (``"node"``, ``"format"``, ``"type"``, ...).
        ident : str
            Its id within the kind.

        Returns
        -------
        str or None
        """
        self.ensure_loaded()
        entry = self._tables[kind].get(ident)
        return None if entry is None else entry.origin

    def has(self, kind: str, ident: str) -> bool:
        """Whether an object of ``kind`` is registered under ``ident`` (loads the registry first).

        Parameters
        ----------
        kind : str
            One of :data:`KINDS` (``"node"``, ``"format"``, ``"type"``, ...).
        ident : str
            Its id within the kind.

        Returns
        -------
        bool
        """
        self.ensure_loaded()
        return ident in self._tables[kind]

    def entries(self, kind: str, *, load: bool = True) -> list[Entry]:
        """The entries of one kind, in registration order (``load``: as in :meth:`get`).

        Parameters
        ----------
        kind : str
            One of :data:`KINDS`.
        load : bool, keyword-only
            Whether to run the pending loaders first.

        Returns
        -------
        list of Entry
        """
        if load:
            self.ensure_loaded()
        return list(self._tables[kind].values())

    def objects(self, kind: str) -> Iterator[Any]:
        """The objects registered under ``kind``, in registration order.

        Parameters
        ----------
        kind : str
            One of :data:`KINDS`.

        Returns
        -------
        iterator
        """
        return (e.obj for e in self.entries(kind))

    def derived(self, key: Any, make: Callable[["Registry"], Any]) -> Any:
        """``make(self)``, computed again only after the registry changed (for views' indexes).

        Parameters
        ----------
        key : hashable
            Names what ``make`` computes (one cached value per key).
        make : callable
            ``make(registry)`` computes the value.

        Returns
        -------
        object
        """
        self.ensure_loaded()
        hit = self._derived.get(key)
        if hit is None or hit[0] != self.version:
            hit = self._derived[key] = (self.version, make(self))
        return hit[1]

    def remember_module(self, module: str) -> None:
        """Note a node module imported into this registry, so that workers import it too.

        Parameters
        ----------
        module : str
            The module's dotted name.
        """
        if self.recipe is not None and module not in self.recipe.modules:
            self.recipe = Recipe(self.recipe.plugins, self.recipe.modules + (module,))

    def worker_recipe(self) -> Recipe | None:
        """The recipe a worker process rebuilds this registry from: the plug-ins it loaded (by entry-point
        name, failed ones left out) and its node modules; ``None`` for a registry filled by hand."""
        if self.recipe is None:
            return None
        self.ensure_loaded()
        loaded = tuple(p.name for p in self.plugins if getattr(p, "ok", False))
        return Recipe(loaded, self.recipe.modules)

    def distributions(self) -> dict[str, str]:
        """Version of each loaded plug-in distribution, for saved graphs to record."""
        self.ensure_loaded()
        return {p.distribution: p.version for p in self.plugins if getattr(p, "distribution", "")}


_default: Registry | None = None
_builder: Callable[[Recipe], Registry] | None = None
_adopted: dict[Recipe, Registry] = {}
_state_lock = threading.Lock()


def install_builder(builder: Callable[[Recipe], Registry]) -> None:
    """Set the function that makes a registry from a recipe (``mocapflow/__init__.py`` installs
    ``mocapflow.session.registry_for``).

    Parameters
    ----------
    builder : callable
        ``builder(recipe)`` returns a loaded :class:`Registry`.
    """
    global _builder
    _builder = builder


def _build(recipe: Recipe) -> Registry:
    return _builder(recipe) if _builder is not None else Registry(recipe=recipe)


def default_registry() -> Registry:
    """The process's default registry: the built-ins and every installed plug-in, loaded on first lookup.

    ``@node`` and ``@register_type`` register into it; graphs, readers and runs use it when no
    registry is given.
    """
    global _default
    if _default is None:
        with _state_lock:
            if _default is None:
                _default = _build(Recipe())
    return _default


def adopt(recipe: Recipe | None) -> Registry:
    """Make the registry of ``recipe`` this process's default, loaded (in a worker: once per recipe), so
    that the plug-ins and node modules it names are imported before any job of the run is unpickled.

    ``None`` keeps the default registry as it is.

    Parameters
    ----------
    recipe : Recipe or None
        The plug-ins and modules of the driver's registry.

    Returns
    -------
    Registry
        The default registry.
    """
    global _default
    if recipe is None:
        return default_registry()
    with _state_lock:
        reg = _adopted.get(recipe)
        if reg is None:
            reg = _adopted[recipe] = _build(recipe)
        _default = reg
    return reg.ensure_loaded()

"""numpydoc Parameters sections: in every module of mocapflow and of the gait plug-in, every public function
or method that takes parameters names each of them under ``Parameters`` (issue 31, item 6).

The public names are those of tests/test_reference.py (``__all__``, else what a module defines without a
leading ``_``; a public class's own public methods). ``self``, ``cls``, ``*args`` and ``**kwargs`` are not
asked for; ``a, b : float`` documents both. The docstring is parsed by numpydoc itself
(``numpydoc.docscrape.NumpyDocString``), as the docs build renders it.

A node's function (``@node``) and a sink node's ``collect`` are documented by their node spec instead:
an input pin or setting with help text (``Annotated[..., Doc("...")]``) counts as named, and the job
context parameter is supplied by the engine. Their reference is the node page (docs/api/build.py), which
renders the whole docstring above the pin and setting tables: a Parameters section there would say the
same twice, and the help text is also what the editor shows.

The modules are tests/test_reference.py's walk (a new module is held the day it is written). The walk's
own behaviour is tested on a module made for it.
"""

from __future__ import annotations

import importlib.util
import inspect
import types

import pytest

from mocapflow.flow.spec import NodeSpec
from test_reference import _members, _modules, _public

numpydoc = pytest.importorskip("numpydoc.docscrape")


def _parameters(fn) -> list[str]:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return []
    return [p.name for p in sig.parameters.values()
            if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]


def _by_spec(owner, member: str | None) -> set[str]:
    """The parameters a node spec documents: of a ``@node`` function (``owner``, ``member`` ``None``) or
    of a sink node class's ``collect``, its pins and settings with help text and its context parameter."""
    spec = getattr(owner, "spec", None)
    if not isinstance(spec, NodeSpec) or spec.impl is not owner:
        return set()
    if member != ("collect" if spec.kind == "sink" and inspect.isclass(owner) else None):
        return set()
    named = {p.name for p in (*spec.inputs, *spec.settings) if p.doc.strip()}
    return named | ({spec.context_param} if spec.context_param else set())


def _callables(module: types.ModuleType):
    """``(qualified name, function, names its node spec documents)`` of a module's public functions and its
    public classes' methods."""
    for name, obj in _public(module):
        if inspect.isfunction(obj) and obj.__module__ == module.__name__:
            yield f"{module.__name__}.{name}", obj, _by_spec(obj, None)
        elif inspect.isclass(obj) and obj.__module__ == module.__name__:
            for member, fn in _members(obj):
                if inspect.isfunction(fn) or inspect.ismethod(fn):
                    yield f"{module.__name__}.{name}.{member}", fn, _by_spec(obj, member)


def undocumented_parameters(modules) -> list[str]:
    """``module.function: a, b`` for each public function of ``modules`` whose docstring's Parameters
    section (or, for a node, its node spec) does not name all of its parameters."""
    missing = []
    for module in modules:
        for where, fn, by_spec in _callables(module):
            wanted = _parameters(fn)
            if not wanted:
                continue
            doc = numpydoc.NumpyDocString(inspect.getdoc(fn) or "")
            named = by_spec | {n.strip().lstrip("*") for p in doc["Parameters"] for n in p.name.split(",")}
            absent = [p for p in wanted if p not in named]
            if absent:
                missing.append(f"{where}: {', '.join(absent)}")
    return sorted(missing)


def test_every_module_documents_every_parameter():
    modules = _modules()
    assert {"mocapflow", "mocapflow.flow.executors.dask", "mocapflow_gait.detect"} <= {m.__name__ for m in modules}
    missing = undocumented_parameters(modules)
    assert not missing, f"{len(missing)} public functions with undocumented parameters:\n" + "\n".join(missing)


def test_the_walk_names_what_is_missing(tmp_path):
    source = '''"""A module for the walk."""


def documented(a, b, *args, c=1, **kwargs):
    """Both.

    Parameters
    ----------
    a, b : float
        Two numbers.
    c : int, keyword-only
        A count.
    """


def partly(a, b):
    """One.

    Parameters
    ----------
    a : float
        A number.
    """


def none(x):
    """No section."""


def nothing():
    """No parameters to name."""


class Thing:
    """A class."""

    def method(self, y):
        """No section."""

    def _private(self, z):
        pass
'''
    path = tmp_path / "walk_params_module.py"
    path.write_text(source, encoding="utf-8")
    spec = importlib.util.spec_from_file_location("walk_params_module", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert undocumented_parameters([module]) == ["walk_params_module.Thing.method: y", "walk_params_module.none: x",
                                                 "walk_params_module.partly: b"]


def test_a_node_is_documented_by_its_spec(tmp_path):
    source = '''"""A module of nodes for the walk."""

from typing import Annotated

from mocapflow.flow import Doc, node
from mocapflow.flow.context import JobContext


@node("walk.scale", register=False)
def scale(x: Annotated[float, Doc("the value")], y: float, ctx: JobContext,
          factor: Annotated[float, Doc("times")] = 2.0, offset: float = 0.0) -> float:
    """Scaled."""


@node("walk.keep", register=False)
class Keep:
    """A sink."""

    def __init__(self, limit: int = 1):
        self.limit = limit

    def collect(self, value: Annotated[float, Doc("an item")], other: float) -> None:
        """One item."""

    def result(self) -> list:
        """The items."""

    def clear(self, value: Annotated[float, Doc("not collect: no spec pin")]):
        """Not a pin."""


def plain(x: Annotated[float, Doc("not a node: the annotation does not count")]):
    """No section."""
'''
    path = tmp_path / "walk_nodes_module.py"
    path.write_text(source, encoding="utf-8")
    spec = importlib.util.spec_from_file_location("walk_nodes_module", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert undocumented_parameters([module]) == ["walk_nodes_module.Keep.clear: value",
                                                 "walk_nodes_module.Keep.collect: other",
                                                 "walk_nodes_module.plain: x", "walk_nodes_module.scale: y, offset"]

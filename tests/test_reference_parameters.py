"""numpydoc Parameters sections: in the modules held to it, every public function or method that takes
parameters names each of them under ``Parameters`` (issue 31, item 6).

The public names are those of tests/test_reference.py (``__all__``, else what a module defines without a
leading ``_``; a public class's own public methods). ``self``, ``cls``, ``*args`` and ``**kwargs`` are not
asked for; ``a, b : float`` documents both. The docstring is parsed by numpydoc itself
(``numpydoc.docscrape.NumpyDocString``), as the docs build renders it.

A node's function (``@node``) and a sink node's ``collect`` are documented by their node spec instead:
an input pin or setting with help text (``Annotated[..., Doc("...")]``) counts as named, and the job
context parameter is supplied by the engine. Their reference is the node page (docs/api/build.py), which
renders the whole docstring above the pin and setting tables: a Parameters section there would say the
same twice, and the help text is also what the editor shows.

Not every module is held yet (most of the package was written before this rule): :data:`HELD` lists the
ones that are, and a module joins it when its functions are documented, so the list only grows. The
walk's own behaviour is tested on a module made for it.
"""

from __future__ import annotations

import importlib.util
import inspect
import types

import pytest

from mocapflow.flow.spec import NodeSpec
from test_reference import _members, _modules, _public

numpydoc = pytest.importorskip("numpydoc.docscrape")

HELD = frozenset({
    "mocapflow.analysis", "mocapflow.analysis.auto_denoising", "mocapflow.analysis.noise", "mocapflow.analysis.spline",
    "mocapflow.cli.experiment", "mocapflow.cli.plugins", "mocapflow.data", "mocapflow.data.events",
    "mocapflow.data.frames", "mocapflow.display", "mocapflow.display.figures", "mocapflow.display.flow",
    "mocapflow.display.optional", "mocapflow.display.previews", "mocapflow.display.render", "mocapflow.display.still",
    "mocapflow.display.summary", "mocapflow.display.widget", "mocapflow.errors", "mocapflow.experiments",
    "mocapflow.flow", "mocapflow.io.dataset", "mocapflow.server", "mocapflow.server.api_runs",
    "mocapflow.server.static", "mocapflow_gait.model", "mocapflow_gait.report", "mocapflow.quaternion",
    "mocapflow.lifting", "mocapflow.data.channel", "mocapflow.data.motion", "mocapflow.data.markers",
    "mocapflow.data.table", "mocapflow.registry", "mocapflow.flow.graph", "mocapflow.flow.spec",
    "mocapflow.data.analogs", "mocapflow.data.axes", "mocapflow.data.checks", "mocapflow.data.params",
    "mocapflow.data.recording", "mocapflow.data.registry", "mocapflow.data.skeleton", "mocapflow.data.wavelets",
    "mocapflow.io", "mocapflow.plugins", "mocapflow.flow.cache", "mocapflow.flow.fileformat",
    "mocapflow.analysis.distance", "mocapflow.analysis.compression", "mocapflow.analysis.denoising",
    "mocapflow.analysis.baselines", "mocapflow.analysis.figures", "mocapflow.analysis.auto_baselines",
    "mocapflow", "mocapflow.session", "mocapflow.atomic", "mocapflow.samples", "mocapflow.native",
    "mocapflow.experiments.markdown", "mocapflow.experiments.paper", "mocapflow.experiments.graphs",
    "mocapflow.experiments.auto_denoising", "mocapflow.flow.catalog", "mocapflow.flow.context",
    "mocapflow.flow.events", "mocapflow.flow.types", "mocapflow.io.bvh", "mocapflow.io.c3d", "mocapflow.io.opensim",
    "mocapflow.io.amc", "mocapflow.io.csv", "mocapflow.io.c3d_parameters", "mocapflow.io.sources",
    "mocapflow_gait.reference", "mocapflow_gait.cycles", "mocapflow_gait.eventfile", "mocapflow_gait.markersets",
    "mocapflow_gait.preview", "mocapflow_gait.spatiotemporal", "mocapflow_gait.variables", "mocapflow_gait.session",
    "mocapflow_gait", "mocapflow_gait.cli", "mocapflow.nodes",
    "mocapflow.nodes.codec", "mocapflow.nodes.conditioning", "mocapflow.nodes.convert", "mocapflow.nodes.lifting",
    "mocapflow.nodes.measures", "mocapflow.nodes.noise", "mocapflow.nodes.select", "mocapflow.nodes.sinks",
    "mocapflow.nodes.smoothing", "mocapflow.nodes.sources", "mocapflow_gait.nodes", "mocapflow_gait.session_nodes",
    "mocapflow.flow.executors", "mocapflow.flow.executors.base", "mocapflow.flow.executors.inline",
    "mocapflow.flow.executors.processes", "mocapflow.flow.executors.threads", "mocapflow.flow.fusion",
    "mocapflow.flow.parts", "mocapflow.flow.plan", "mocapflow.flow.run",
    "mocapflow.server.api_catalog", "mocapflow.server.api_graphs", "mocapflow.server.errors",
    "mocapflow.server.plugins", "mocapflow.server.security", "mocapflow.server.tally", "mocapflow.server.uploads",
    "mocapflow.server.workspace", "mocapflow.analysis.filters", "mocapflow.analysis.gapfill", "mocapflow_gait.detect",
    "mocapflow_gait.evaluation", "mocapflow.cli", "mocapflow.cli.compress", "mocapflow.cli.demo", "mocapflow.cli.info",
    "mocapflow.cli.run", "mocapflow.cli.serve", "mocapflow.io.c3d_transcode", "mocapflow.experiments.codec_curve",
    "mocapflow.io.codec", "mocapflow.io.codec_format", "mocapflow.io.codec_names", "mocapflow.io.mfc",
})
"""The modules whose public functions and methods document every parameter."""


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


def test_the_held_modules_document_every_parameter():
    modules = {m.__name__: m for m in _modules()}
    assert HELD <= set(modules), sorted(HELD - set(modules))
    missing = undocumented_parameters([modules[name] for name in sorted(HELD)])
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

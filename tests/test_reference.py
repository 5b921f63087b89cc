"""The reference is complete: every public name of mocapflow and of the gait plug-in has a docstring,
the docs have a page per registered node, and the Kinetics Toolkit / pyomeca page's examples run.

A module's public names are its ``__all__`` where it has one, else every name not starting with ``_``
that the module itself defines (functions, classes, and module-level constants, whose doc is a ``#:``
comment before the assignment or a string right after it, as Sphinx's autodoc reads them). A public
class's own public methods and properties count too (a method may inherit its docstring from the
method it overrides, as autodoc shows it). Private modules (a dotted part starting with ``_``) and
``__main__`` modules are not walked.
"""

from __future__ import annotations

import ast
import dataclasses
import doctest
import enum
import importlib
import importlib.util
import inspect
import pkgutil
import re
import textwrap
import types
import warnings
from functools import lru_cache
from pathlib import Path

import mocapflow
import mocapflow_gait
from mocapflow.io import FormatWarning
from mocapflow.flow.catalog import Catalog

REPO = Path(__file__).resolve().parents[1]
PACKAGES = (mocapflow, mocapflow_gait)


def _modules() -> list[types.ModuleType]:
    found = []
    for package in PACKAGES:
        found.append(package)
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            parts = info.name.split(".")
            if any(p.startswith("_") for p in parts[1:]):
                continue
            found.append(importlib.import_module(info.name))
    return found


def _assigned(stmt: ast.stmt) -> list[str]:
    """The names a top-level statement assigns (``A = ...``, ``A: T = ...``, ``A, B = ...``)."""
    if isinstance(stmt, ast.Assign):
        targets = stmt.targets
    elif isinstance(stmt, ast.AnnAssign):
        targets = [stmt.target]
    else:
        return []
    names = []
    for target in targets:
        for t in (target.elts if isinstance(target, ast.Tuple) else [target]):
            if isinstance(t, ast.Name):
                names.append(t.id)
    return names


@lru_cache(maxsize=None)
def _documented_data(module_name: str) -> frozenset[str]:
    """Module-level names assigned with a ``#:`` comment before them or a string literal after them."""
    module = importlib.import_module(module_name)
    path = getattr(module, "__file__", None)
    if not path or not path.endswith(".py"):
        return frozenset()
    source = Path(path).read_text(encoding="utf-8")
    lines = source.splitlines()
    tree = ast.parse(source)
    names = set()
    body = tree.body
    for i, stmt in enumerate(body):
        targets = _assigned(stmt)
        if not targets:
            continue
        before = lines[stmt.lineno - 2].strip() if stmt.lineno >= 2 else ""
        after = body[i + 1] if i + 1 < len(body) else None
        string_after = (isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
                        and isinstance(after.value.value, str) and after.value.value.strip())
        inline = "#:" in lines[stmt.end_lineno - 1]
        if before.startswith("#:") or string_after or inline:
            names.update(targets)
    return frozenset(names)


@lru_cache(maxsize=None)
def _module_data(module_name: str) -> frozenset[str]:
    """The names a module assigns at its top level (constants, aliases)."""
    module = importlib.import_module(module_name)
    path = getattr(module, "__file__", None)
    if not path or not path.endswith(".py"):
        return frozenset()
    return frozenset(name for stmt in ast.parse(Path(path).read_text(encoding="utf-8")).body
                     for name in _assigned(stmt))


def _own_doc(obj) -> str:
    """The docstring an object was given itself (not a base class's, not a dataclass's generated one)."""
    if inspect.isclass(obj):
        doc = obj.__dict__.get("__doc__") or ""
        generated = doc.startswith(obj.__name__ + "(") and (dataclasses.is_dataclass(obj) or hasattr(obj, "_fields"))
        return "" if generated or (issubclass(obj, enum.Enum) and doc == "An enumeration.") else doc.strip()
    return (inspect.getdoc(obj) or "").strip()


def _members(cls) -> list[tuple[str, object]]:
    """A class's own public methods and properties, as ``(name, function)``."""
    found = []
    for name, attr in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(attr, (staticmethod, classmethod)):
            attr = attr.__func__
        if isinstance(attr, property):
            found.append((name, attr))
        elif inspect.isfunction(attr):
            # inherited docs count: inspect.getdoc looks the name up along the MRO
            found.append((name, getattr(cls, name)))
    return found


def _public(module: types.ModuleType) -> list[tuple[str, object]]:
    if hasattr(module, "__all__"):
        return [(name, getattr(module, name)) for name in module.__all__]
    found = []
    for name, obj in vars(module).items():
        if name.startswith("_"):
            continue
        if inspect.isfunction(obj) or inspect.isclass(obj):
            if getattr(obj, "__module__", None) == module.__name__:
                found.append((name, obj))
        elif name in _module_data(module.__name__) and not inspect.ismodule(obj):
            found.append((name, obj))
    return found


def undocumented(modules: list[types.ModuleType]) -> list[str]:
    """Every public name of ``modules`` without a docstring, as ``module.name`` (``module.Class.member``)."""
    missing, seen = [], set()
    for module in modules:
        if not (module.__doc__ or "").strip():
            missing.append(module.__name__)
        for name, obj in _public(module):
            if inspect.isfunction(obj) or inspect.isclass(obj) or isinstance(obj, property):
                home = getattr(obj, "__module__", module.__name__) or module.__name__
                key = (home, getattr(obj, "__qualname__", name))
                if key in seen:
                    continue
                seen.add(key)
                ours = home.split(".")[0] == module.__name__.split(".")[0]   # not a re-exported numpy name
                where = f"{home}.{key[1]}" if ours else f"{module.__name__}.{name}"
                if not _own_doc(obj):
                    missing.append(where)
                if inspect.isclass(obj) and ours:
                    for member, fn in _members(obj):
                        if not _own_doc(fn):
                            missing.append(f"{where}.{member}")
            elif callable(obj) and not inspect.ismodule(obj):
                continue                                     # a partial or an instance: documented by its type
            elif name not in _documented_data(module.__name__) and (module.__name__, name) not in seen:
                seen.add((module.__name__, name))
                if name in _module_data(module.__name__):
                    missing.append(f"{module.__name__}.{name}")
    return sorted(set(missing))


def test_every_public_name_has_a_docstring():
    missing = undocumented(_modules())
    assert not missing, f"{len(missing)} public names without a docstring:\n" + "\n".join(missing)


def test_the_walk_flags_what_has_no_docstring_of_its_own(tmp_path, monkeypatch):
    (tmp_path / "refcheck_sample.py").write_text(textwrap.dedent('''
        """A module."""
        import dataclasses
        LIMIT = 3
        #: Documented.
        KNOWN = 4
        PAIR_A, PAIR_B = 1, 2

        class Failure(Exception):
            pass

        @dataclasses.dataclass
        class Point:
            x: float

            @property
            def norm(self):
                return abs(self.x)

        class Base:
            """A base."""

            def run(self):
                """Run."""

        class Child(Base):
            """A child."""

            def run(self):
                return 1

            def _hidden(self):
                return 2

        def helper():
            return 0
    '''), encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("refcheck_sample")
    assert undocumented([module]) == sorted(f"refcheck_sample.{name}" for name in (
        "LIMIT", "PAIR_A", "PAIR_B", "Failure", "Point", "Point.norm", "helper"))


def test_the_walk_finds_the_known_names():
    # the walk reaches the package, the plug-in, the nodes and class members
    modules = {m.__name__ for m in _modules()}
    assert {"mocapflow", "mocapflow.io", "mocapflow.nodes.smoothing", "mocapflow.flow.spec",
            "mocapflow_gait.detect", "mocapflow_gait.nodes"} <= modules
    assert not any(part.startswith("_") for name in modules for part in name.split(".")[1:])
    names = dict(_public(mocapflow))
    assert names["show"] is mocapflow.show and names["open_registry"] is mocapflow.open_registry
    assert dict(_public(mocapflow.io))["read"] is mocapflow.io.read
    members = dict(_members(mocapflow.flow.spec.NodeSpec))
    assert {"input", "output", "setting", "to_dict"} <= set(members)


def _docs_build():
    spec = importlib.util.spec_from_file_location("mocapflow_docs_build", REPO / "docs" / "api" / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_docs_have_a_page_per_node(tmp_path):
    registry = mocapflow.open_registry()
    ids = [spec.id for spec in Catalog(registry)]
    src = _docs_build().assemble(tmp_path / "src")
    assert "api/nodes" in (src / "index.md").read_text(encoding="utf-8")
    index = (src / "api" / "nodes.md").read_text(encoding="utf-8")
    assert len(ids) >= 57 and {"gait.detect_events_markers", "mocapflow.condition.lowpass"} <= set(ids)
    for node_id in ids:                                        # every node listed, linked and on its own page
        assert f"[`{node_id}`](nodes/{node_id}.md)" in index, node_id
        assert f"- id: `{node_id}`" in (src / "api" / "nodes" / f"{node_id}.md").read_text(encoding="utf-8")
    lowpass = (src / "api" / "nodes" / "mocapflow.condition.lowpass.md").read_text(encoding="utf-8")
    assert "| `order` | int | `4` | 2 … 8 | of the combined zero-lag filter (even) |" in lowpass
    assert "| `cutoff_hz` | float | `6.0` | ≥ 0.001 | -3 dB frequency of the two passes (Hz) |" in lowpass
    assert ("| `part` | enum | `\"markers\"` | one of `\"markers\"`, `\"analogs\"`, `\"markers and analogs\"` | "
            in lowpass)
    assert "`mocapflow.Markers \\| mocapflow.VectorChannel" in lowpass          # union types kept in one cell
    folder = (src / "api" / "nodes" / "mocapflow.io.folder.md").read_text(encoding="utf-8")
    assert "say which file they came from (``source``)" in folder  # the whole docstring, to its end
    assert "data/\\*\\*/\\*.bvh" in folder and "None: the node makes its items" in folder
    gait = (src / "api" / "nodes" / "gait.detect_events_markers.md").read_text(encoding="utf-8")
    assert "provided by: `mocapflow-gait`" in gait and "`mocapflow.Markers \\| mocapflow.Recording`" in gait


def test_the_ktk_pyomeca_page_examples_run_as_written():
    page = (REPO / "docs" / "from-ktk-pyomeca.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", page, flags=re.S)
    assert len(blocks) == 4
    parser, runner = doctest.DocTestParser(), doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    test = parser.get_doctest("\n".join(blocks), {}, "from-ktk-pyomeca.md", str(REPO / "docs"), 0)
    assert len(test.examples) >= 20
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FormatWarning)
        runner.run(test)
    assert runner.failures == 0, f"{runner.failures} of {runner.tries} examples differ from the page"
    index = (REPO / "docs" / "api" / "index.md").read_text(encoding="utf-8")
    assert ":glob:" in index and "\n*\n" in index              # the guides' toctree lists the page

"""The registry: one rule for ids, isolated registries, layers that import only downwards, and workers
that rebuild a run's registry from its recipe (plug-ins and node modules) on every executor."""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

import pytest

from mocapflow import io, open_registry
from mocapflow.data import Recording, ScalarChannel, TypeRegistry
from mocapflow.errors import FormatError, ParameterError
from mocapflow.flow import Catalog, Graph, node, run, type_name
from mocapflow.io import Format, register_format
from mocapflow.registry import Recipe, Registry, RegistryConflict, default_registry

SRC = Path(__file__).resolve().parents[1] / "src" / "mocapflow"


class Lab:
    """A lab's own data type, known to one registry only."""


@node("lab.double", register=False)
def double(x: float) -> float:
    """Twice ``x``."""
    return 2 * x


def _xyz_reader(path, **opts):
    values = [float(v) for v in Path(path).read_text().split()[1:]]
    return Recording(channels={"v": ScalarChannel(values, rate=10)}, metadata={"format": "xyz"})


XYZ = Format("labxyz", (".labxyz",), _xyz_reader, None, None, lambda head: head.startswith(b"XYZ"),
             "a lab's format", origin="lab-tools")


def test_two_registries_in_one_process_are_isolated(tmp_path):
    a, b = open_registry(plugins=[]), open_registry(plugins=[])
    TypeRegistry(a).register(Lab, "lab.Lab", "a lab type", origin="lab-tools")
    Catalog(a).register(double)
    register_format(XYZ, registry=a)
    a.register("visualiser", "lab.view", object(), origin="lab-tools")

    assert TypeRegistry(a).by_name("lab.Lab").cls is Lab and "lab.Lab" not in TypeRegistry(b)
    assert type_name(Lab, a) == "lab.Lab" and type_name(Lab, b) == f"{__name__}.Lab"
    assert Graph(registry=a).add("lab.double").spec is double.spec
    with pytest.raises(ParameterError, match="unknown node type 'lab.double'"):
        Graph(registry=b).add("lab.double")
    path = tmp_path / "t.labxyz"
    path.write_text("XYZ 1 2 3")
    assert io.read(path, registry=a).channels["v"].values.tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(FormatError, match="unknown format"):
        io.read(path, registry=b)
    assert b.get("visualiser", "lab.view") is None
    # nothing leaked into the process's default registry
    default = default_registry()
    assert not default.has("node", "lab.double") and not default.has("format", "labxyz")
    assert "lab.Lab" not in TypeRegistry()
    # both still have every built-in
    assert {"bvh", "c3d", "trc"} <= {f.name for f in io.formats(b)}
    assert Catalog(a)["mocapflow.io.read"] is Catalog(b)["mocapflow.io.read"]


def test_one_rule_for_every_kind_of_id():
    reg = Registry()
    for kind in ("type", "format", "node", "visualiser", "service"):
        first = type("First", (), {})
        reg.register(kind, "x.id", first, origin="one")
        reg.register(kind, "x.id", first, origin="one")                      # the same object: nothing happens
        with pytest.raises(RegistryConflict, match=f"{kind} 'x.id' is already registered by one; two cannot"):
            reg.register(kind, "x.id", type("First", (), {}), origin="two")  # another origin
        assert reg.get(kind, "x.id") is first
    # the same origin with other code is refused too, naming both implementations
    reg.register("node", "n", Catalog().register(double), origin="lab")

    @node("n", register=False)
    def other(x: float) -> float:
        return x

    with pytest.raises(RegistryConflict, match=r"test_registry\.double \(from lab\).*other \(from lab\)"):
        reg.register("node", "n", other.spec, origin="lab")
    with pytest.raises(ParameterError, match="unknown registry kind"):
        reg.register("widget", "w", object(), origin="lab")


def test_a_registry_loads_on_first_lookup_and_registering_does_not_wait():
    calls = []
    reg = Registry(loaders=[lambda r: calls.append("builtins") or r.register("node", "a", 1, origin="o")])
    reg.register("node", "b", 2, origin="p")
    assert calls == []
    assert reg.get("node", "a") == 1 and calls == ["builtins"]
    reg.get("node", "b")
    assert calls == ["builtins"]


# ---- layers ------------------------------------------------------------------------------------
LOWER = ("quaternion", "lifting", "native", "analysis", "data", "io", "flow", "registry", "errors", "atomic")
UPPER = ("nodes", "experiments", "plugins", "session", "server", "cli")


def _imports(path: Path) -> list[tuple[int, str]]:
    """Every module a file imports, statically or through ``importlib.import_module("...")``, anywhere in it."""
    found = []
    for n in ast.walk(ast.parse(path.read_text())):
        if isinstance(n, ast.Import):
            found += [(n.lineno, a.name) for a in n.names]
        elif isinstance(n, ast.ImportFrom) and n.level == 0 and n.module:
            found += [(n.lineno, n.module)] + [(n.lineno, f"{n.module}.{a.name}") for a in n.names
                                                if n.module == "mocapflow"]
        elif isinstance(n, ast.Call) and getattr(n.func, "attr", getattr(n.func, "id", None)) == "import_module":
            arg = n.args[0] if n.args else None
            if isinstance(arg, ast.Constant):
                found.append((n.lineno, arg.value))
            elif isinstance(arg, ast.JoinedStr):
                found.append((n.lineno, "".join(v.value for v in arg.values if isinstance(v, ast.Constant))))
    return found


def test_the_lower_layers_import_nothing_above_them():
    bad = []
    for layer in LOWER:
        files = sorted((SRC / layer).rglob("*.py")) if (SRC / layer).is_dir() else [SRC / f"{layer}.py"]
        for f in files:
            for line, target in _imports(f):
                if any(target == f"mocapflow.{u}" or target.startswith(f"mocapflow.{u}.") for u in UPPER):
                    bad.append(f"{f.relative_to(SRC.parent)}:{line} imports {target}")
    assert bad == []


# The library layers in order (design.md): each may import those before it, never one after it. `native`
# (the Rust kernel's loader) serves the maths; `display` is left out: data types hook their notebook views
# in with imports inside `_repr_html_`, the one sanctioned upward call.
ORDERED = ("native", "quaternion", "lifting", "analysis", "data", "io", "flow")


def test_each_library_layer_imports_only_the_layers_before_it():
    bad = []
    for i, layer in enumerate(ORDERED):
        files = sorted((SRC / layer).rglob("*.py")) if (SRC / layer).is_dir() else [SRC / f"{layer}.py"]
        later = ORDERED[i + 1:]
        for f in files:
            for line, target in _imports(f):
                if any(target == f"mocapflow.{u}" or target.startswith(f"mocapflow.{u}.") for u in later):
                    bad.append(f"{f.relative_to(SRC.parent)}:{line} imports {target}")
    assert bad == []


def test_the_import_walk_sees_imports_inside_functions_and_through_importlib(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("def f():\n    from mocapflow.plugins import load\n    importlib.import_module(f'mocapflow.nodes')\n")
    assert [t for _, t in _imports(f)] == ["mocapflow.plugins", "mocapflow.nodes"]


# ---- workers -----------------------------------------------------------------------------------
LAB_NODES = '''
from mocapflow.data import Motion
from mocapflow.flow import node


@node("lab.offset", register=False)
def offset(motion: Motion, by: float = 0.5) -> float:
    """The motion's frame count + by, from a module that is on no worker's path."""
    return motion.n_frames + by
'''


def test_a_node_module_imported_for_a_run_works_on_dask_workers(tmp_path):
    distributed = pytest.importorskip("distributed")
    folder = tmp_path / "lab"
    folder.mkdir()
    (folder / "lab_offset_nodes.py").write_text(textwrap.dedent(LAB_NODES))
    reg = open_registry()
    Catalog(reg).load_module(str(folder / "lab_offset_nodes.py"))
    assert reg.worker_recipe().modules == (str(folder / "lab_offset_nodes.py"),)
    g = Graph(registry=reg)
    g.add("mocapflow.synthetic.knee", "src", {"frames": 100})
    g.add("lab.offset", "o", {"by": 0.25})
    g.add("mocapflow.sink.collect", "c")
    g.connect("src", "o.motion")
    g.connect("o", "c.value")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as lc, \
            distributed.Client(lc) as client:
        from mocapflow.flow import DaskExecutor

        result = run(g, DaskExecutor(client), cache=False)
    assert result.failures == [] and result["c.result"] == [100.25]


def test_the_dataset_graph_gives_the_same_rows_on_every_executor(tmp_path):
    pytest.importorskip("distributed")
    from test_flow_scale import dataset_graph

    g = dataset_graph("sample:bvh/*.bvh", tmp_path / "rows.csv")
    rows = {}
    for executor in ("inline", "threads", "processes", "dask"):
        result = run(g, executor, workers=2, cache=False)
        assert result.failures == [], executor
        table = result["t.result"]
        rows[executor] = sorted(tuple(sorted(r.items())) for r in table)
    assert len(rows["inline"]) == 2 * 31   # a row per joint of each of the two bundled walks
    assert sum(dict(r)["D_eq10"] > 0 for r in rows["inline"]) > 40
    assert rows["threads"] == rows["processes"] == rows["dask"] == rows["inline"]


def test_recipes_are_small_and_compare_by_value():
    assert Recipe(("gait",), ("m.py",)) == Recipe(("gait",), ("m.py",))
    assert open_registry(plugins=[]).worker_recipe() == Recipe((), ())
    assert Registry().worker_recipe() is None

"""Plug-ins: the example gait plug-in installed in the test environment, and broken ones."""

from __future__ import annotations

import importlib.metadata
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from mocapflow import default_registry, io, open_registry, plugins
from mocapflow.data.registry import TypeRegistry
from mocapflow.flow import Catalog, Graph, save

types = TypeRegistry(default_registry())
catalog = Catalog(default_registry())

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module", autouse=True)
def loaded():
    try:
        importlib.metadata.distribution("mocapflow-gait")
    except importlib.metadata.PackageNotFoundError:
        pytest.fail("the example plug-in is not installed: pip install -e plugins/mocapflow-gait "
                    "(make test does it)")


def gait():
    return next(p for p in plugins.plugins() if p.distribution == "mocapflow-gait")


def test_gait_plugin_registers_its_types_nodes_format_and_visualiser():
    p = gait()
    assert p.ok and p.version == "0.1.0"
    assert types.by_name("gait.GaitEvents").parent == "mocapflow.Events"
    assert types.by_name("gait.GaitEvents").origin == "mocapflow-gait"
    spec = catalog["gait.detect_events"]
    assert spec.origin == "mocapflow-gait" and spec.doc.startswith("Heel strikes")
    assert "gaitevents" in {f.name for f in io.formats()}
    vis = {v.name: v for v in plugins.visualisers()}["gait.events"]
    assert "gait.GaitEvents" in vis.types and vis.module.suffix == ".js" and vis.module.is_file()


def test_the_plugin_reader_is_found_by_extension_and_content(tmp_path):
    path = tmp_path / "trial.gaitevents"
    path.write_text("time_s,side,event\n0.5,Left,Foot Strike\n1.1,Left,Foot Off\n")
    rec = io.read(path)
    assert rec.metadata["format"] == "gaitevents" and [e.label for e in rec.events] == ["Foot Strike", "Foot Off"]


def test_cli_lists_the_plugin():
    out = subprocess.run([sys.executable, "-m", "mocapflow", "plugins", "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    listed = {p["distribution"]: p for p in json.loads(out.stdout)}
    assert "gait.detect_events" in listed["mocapflow-gait"]["registered"]["node"]


def test_a_graph_using_the_plugin_runs_from_the_cli(tmp_path):
    g = Graph("gait events")
    g.add("mocapflow.io.read", "read", {"path": "sample:bvh/cmu_12_01_walk.bvh"})
    g.add("mocapflow.select.motion", "motion")
    g.add("mocapflow.select.frames", "walk", {"first": 1})
    g.add("gait.detect_events", "events")
    g.add("gait.events_table", "rows")
    g.add("mocapflow.sink.table", "table", {"path": "events.csv"})
    g.add("gait.parameters", "params")
    g.add("mocapflow.sink.table", "params_table", {"path": "gait.csv"})
    for a, b in [("read.out", "motion.recording"), ("motion.out", "walk.motion"), ("walk.out", "events.motion"),
                 ("events.out", "rows.events"), ("rows.out", "table.rows"), ("events.out", "params.events"),
                 ("params.out", "params_table.rows")]:
        g.connect(a, b)
    save(g, tmp_path / "gait.json")
    saved = json.loads((tmp_path / "gait.json").read_text())
    assert saved["nodes"]["events"]["origin"] == "mocapflow-gait"
    proc = subprocess.run([sys.executable, "-m", "mocapflow", "run", "gait.json"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    from mocapflow.data.table import Table
    assert len(Table.read(tmp_path / "events.csv")) >= 10
    stride = {r["side"]: r["stride_time_s"] for r in Table.read(tmp_path / "gait.csv")}
    assert 1.0 < stride["Left"] < 1.6


def _fake_plugin(root: Path, dist: str, module: str, body: str) -> None:
    """A distribution on ``root`` with a ``mocapflow.plugins`` entry point (no pip needed)."""
    info = root / f"{dist}-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[mocapflow.plugins]\n{dist} = {module}:register\n")
    (root / f"{module}.py").write_text(textwrap.dedent(body))


def test_broken_and_conflicting_plugins_are_reported_and_the_rest_works(tmp_path, monkeypatch):
    _fake_plugin(tmp_path, "broken_import", "broken_import_mod", "import no_such_module_anywhere\n")
    _fake_plugin(tmp_path, "broken_register", "broken_register_mod", """
        def register(registry):
            raise RuntimeError("this plug-in is broken on purpose")
        """)
    # plug-ins load in entry-point name order, so this one comes after "gait" and is the second claimant
    _fake_plugin(tmp_path, "later_conflicting", "conflicting_mod", """
        from mocapflow.flow import node

        @node("gait.detect_events", register=False)
        def other(x: float) -> float:
            "Claims an id that the gait plug-in owns."
            return x

        def register(registry):
            registry.add_node(other)
        """)
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    registry = open_registry()
    found = {p.distribution: p for p in plugins.plugins(registry)}
    assert "ModuleNotFoundError" in found["broken_import"].error
    assert "broken on purpose" in found["broken_register"].error
    conflict = found["later_conflicting"].error
    assert "gait.detect_events" in conflict and "mocapflow-gait" in conflict and "later_conflicting" in conflict
    assert found["mocapflow-gait"].ok
    assert Catalog(registry)["gait.detect_events"].origin == "mocapflow-gait"   # not replaced
    assert "broken_register" not in {p.name for p in plugins.plugins()}   # the default registry was not touched
    # the CLI reports them and exits 1, listing everything else
    env_path = f"{tmp_path}"
    proc = subprocess.run([sys.executable, "-m", "mocapflow", "plugins"], capture_output=True, text=True,
                          env={**__import__("os").environ, "PYTHONPATH": env_path})
    assert proc.returncode == 1
    assert "broken_register" in proc.stdout and "FAILED" in proc.stdout and "[ok]" in proc.stdout


def test_saved_graph_records_plugins_and_names_them_when_missing(tmp_path):
    from mocapflow.flow import dumps, loads
    from mocapflow.registry import Registry

    g = Graph("uses gait")
    g.add("mocapflow.synthetic.knee", "knee")
    g.add("gait.parameters", "params")
    doc = json.loads(dumps(g))
    assert doc["plugins"] == {"mocapflow-gait": "0.1.0"}
    # opened where the plug-in is absent: the node is a placeholder that says what to install
    bare = Registry()
    Catalog(bare).register(catalog["mocapflow.synthetic.knee"])
    missing = loads(dumps(g), bare, validate=False)
    problems = [p for p in missing.validate() if p.node == "params"]
    assert problems and "mocapflow-gait 0.1.0" in problems[0].message
    assert json.loads(dumps(missing))["plugins"] == {"mocapflow-gait": "0.1.0"}   # kept on save


def test_zeni_events_agree_with_the_labelled_events_of_a_vicon_trial(shared_data):
    # vicon_PiG_Motion3_FF.c3d carries events labelled in Vicon Nexus: the markers-only method, with
    # the markers and the up axis it finds in the file by itself, must find each of them (same foot,
    # same kind) within 80 ms (the plug-in's own tests hold it to 3 frames)
    from mocapflow_gait import detect_from_markers

    rec = io.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    found = detect_from_markers(rec.markers)
    labelled = rec.events
    assert len(found) >= 10
    for e in found:
        same = labelled.select(e.label, e.context).times
        assert same.size and abs(same - e.time).min() < 0.08, (e.time, e.context, e.label)

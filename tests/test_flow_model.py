"""Types, specs, catalog, graphs, validation and the JSON format of mocapflow.flow."""

from __future__ import annotations

import json
from typing import Annotated, Any

import numpy as np
import pytest
from hypothesis import given, strategies as st

import flow_nodes as fn
from mocapflow.errors import GraphError, ParameterError
from mocapflow.flow import (Catalog, Choices, Graph, Range, dumps, is_assignable, load, loads, node,
                            save, type_from_name, type_name)
from mocapflow.registry import default_registry


# ---- types ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("src, dst, ok", [
    (fn.Angle, fn.Signal, True), (fn.Signal, fn.Angle, False), (int, Any, True), (Any, fn.Angle, True),
    (fn.Angle, fn.Signal | None, True), (fn.Angle | fn.Signal, fn.Signal, True), (int | str, int, False),
    (list[fn.Angle], list[fn.Signal], True), (list[fn.Signal], list[fn.Angle], False),
    (list[int], list, True), (list, list[int], False), (bool, int, True), (int, float, True), (float, int, False),
    (np.ndarray, np.ndarray | None, True), (Annotated[int, "x"], int, True),
])
def test_is_assignable(src, dst, ok):
    assert is_assignable(src, dst) is ok


@pytest.mark.parametrize("tp", [fn.Signal, fn.Angle, int, Any, np.ndarray, list[fn.Angle], fn.Angle | None,
                                dict[str, list[int]]])
def test_type_names_round_trip(tp):
    name = type_name(tp)
    assert type_from_name(name) == tp
    if tp is fn.Angle:
        assert name == "test.Angle"


def test_unknown_type_name_is_a_parameter_error():
    with pytest.raises(ParameterError, match="unknown pin type"):
        type_from_name("nowhere.Nothing")


# ---- specs ---------------------------------------------------------------------------------------
def test_node_reads_pins_settings_and_outputs():
    spec = fn.scale.spec
    assert spec.id == "test.scale" and spec.category == "maths" and spec.doc == "Multiply by ``factor``."
    assert [(p.name, p.type) for p in spec.inputs] == [("x", np.ndarray)]
    (factor,) = spec.settings
    assert (factor.kind, factor.default, factor.min, factor.max) == ("float", 2.0, -100, 100)
    assert [p.name for p in spec.outputs] == ["out"]
    assert [p.name for p in fn.stats.spec.outputs] == ["mean", "peak"]
    assert fn.add.spec.input("b").optional and not fn.add.spec.input("a").optional
    assert fn.slow.spec.context_param == "ctx" and [p.name for p in fn.slow.spec.inputs] == ["k"]
    assert fn.make_signal.spec.setting("mode").choices == ("signal", "angle")
    assert fn.count.spec.kind == "source" and fn.count.spec.outputs[0].type is int
    assert fn.Files.spec.kind == "source" and fn.Files.spec.setting("folder").kind == "path"
    assert fn.Total.spec.kind == "sink" and [p.name for p in fn.Total.spec.outputs] == ["result"]
    assert fn.scale(np.ones(2), factor=3.0).tolist() == [3.0, 3.0]  # still a plain function


def test_setting_checks_and_parsing():
    factor = fn.scale.spec.setting("factor")
    assert factor.problems(3) == [] and factor.problems(True) and factor.problems("3")
    assert "above the maximum" in factor.problems(1000.0)[0]
    assert factor.parse("2.5") == 2.5
    with pytest.raises(ParameterError, match="cannot read"):
        factor.parse("much")
    mode = fn.make_signal.spec.setting("mode")
    assert mode.problems("angle") == [] and "not one of" in mode.problems("radians")[0]


def test_choices_marker_and_bad_default():
    @node("t.choice", register=False)
    def choice(x: int, how: Annotated[str, Choices("a", "b")] = "a") -> int:
        return x

    assert choice.spec.setting("how").kind == "enum"
    with pytest.raises(ParameterError, match="default of setting 'gain'"):
        @node("t.bad", register=False)
        def bad(x: int, gain: Annotated[float, Range(0, 1)] = 5.0) -> int:
            return x


def test_migrate_settings_from_older_version():
    @node("t.migrating", version=2, register=False,
          migrate=lambda s, v: {"gain": s.pop("factor", 1.0)} if v == 1 else s)
    def migrating(x: int, gain: float = 1.0) -> int:
        return x

    assert migrating.spec.migrate({"factor": 4.0}, 1) == {"gain": 4.0}


def test_catalog_duplicate_id_names_both_origins():
    cat = Catalog()

    @node("t.dup", register=False)
    def one(x: int) -> int:
        return x

    @node("t.dup", register=False)
    def two(x: int) -> int:
        return x

    cat.register(one)
    cat.register(one)  # same implementation again: fine
    with pytest.raises(ParameterError, match="test_flow_model.*one.*test_flow_model.*two"):
        cat.register(two)
    assert [d["id"] for d in cat.describe()] == ["t.dup"]


def test_catalog_describe_is_json():
    catalog = Catalog(default_registry())
    entry = next(d for d in catalog.describe() if d["id"] == "test.make_signal")
    assert entry["outputs"][0]["type"] == "test.Signal"
    json.dumps(catalog.describe())


# ---- graphs --------------------------------------------------------------------------------------
def chain() -> Graph:
    g = Graph("chain")
    g.add(fn.count, "src", {"n": 4})
    g.add(fn.ramp, "r")
    g.add(fn.scale, "s", {"factor": 3.0})
    g.add(fn.stats, "st")
    g.connect("src.out", "r.k")
    g.connect("r", "s.x")
    g.connect("s", "st.x")
    return g


def test_connect_refuses_with_reasons():
    g = chain()
    g.add(fn.make_signal, "sig")
    g.add(fn.use_angle, "ua")
    g.connect("src", "sig.k")
    with pytest.raises(GraphError, match="type mismatch: sig.out gives test.Signal, ua.a takes test.Angle"):
        g.connect("sig", "ua.a")
    with pytest.raises(GraphError, match="already connected"):
        g.connect("src", "r.k")
    with pytest.raises(GraphError, match="no input pin 'y'"):
        g.connect("r", "s.y")
    g.add(fn.add, "a1")
    g.add(fn.add, "a2")
    g.connect("s", "a1.a")
    g.connect("a1", "a2.a")
    with pytest.raises(GraphError, match="would make a cycle"):
        g.connect("a2", "a1.b")
    g.add(fn.make_angle, "ma")
    g.connect("src", "ma.k")
    g.connect("ma", "ua.a")  # Angle into Angle
    g.disconnect("ma", "ua.a")
    assert not any(e.dst == "ua" for e in g.edges)


def test_add_with_wrong_setting_is_refused():
    g = Graph()
    with pytest.raises(GraphError) as err:
        g.add(fn.scale, "s", {"factor": "big", "nope": 1})
    text = str(err.value)
    assert "node 's' pin 'factor'" in text and "node 's' pin 'nope': unknown setting" in text


def test_validate_lists_every_problem():
    g = chain()
    g.add(fn.add, "a")                               # required input 'a' missing
    g.nodes["s"].settings["factor"] = 1000.0         # out of range (set behind the API's back)
    g.nodes["r"].settings["length"] = "four"         # wrong type
    g.edges.append(type(g.edges[0])("st", "mean", "a", "b"))  # float into ndarray
    problems = [str(p) for p in g.validate()]
    assert "node 'a' pin 'a': required input is not connected" in problems
    assert any(p.startswith("node 's' pin 'factor'") and "maximum" in p for p in problems)
    assert any(p.startswith("node 'r' pin 'length'") and "expected int" in p for p in problems)
    assert any(p.startswith("node 'a' pin 'b': type mismatch") for p in problems)
    assert len(problems) == 4


def test_validate_finds_cycles_and_unknown_types():
    text = dumps(chain()).replace('"test.stats"', '"plugin.gone"')
    doc = json.loads(text)
    doc["edges"].append({"from": {"node": "s", "pin": "out"}, "to": {"node": "r", "pin": "k"}})
    with pytest.raises(GraphError) as err:
        loads(json.dumps(doc))
    text = str(err.value)
    assert "cycle through nodes ['r', 's']" in text and "node 'r' pin 'k': input has 2 connections" in text
    graph = loads(json.dumps(doc), validate=False)
    assert any("unknown node type 'plugin.gone'" in str(p) for p in graph.validate())


def test_group_and_ungroup():
    g = chain()
    group = g.group(["r", "s"], "grp", label="ramp and scale")
    assert set(g.nodes) == {"src", "grp", "st"} and group.inputs == {"k": [("r", "k")]}
    assert group.outputs == {"out": ("s", "out")}
    assert g.validate() == []
    flat = g.flatten()
    assert set(flat.nodes) == {"src", "grp/r", "grp/s", "st"}
    assert {str(e) for e in flat.edges} == {"src.out -> grp/r.k", "grp/r.out -> grp/s.x", "grp/s.out -> st.x"}
    outer = g.group(["grp", "st"], "outer")        # nested
    assert set(outer.graph.nodes) == {"grp", "st"} and g.validate() == []
    assert set(g.flatten().nodes) == {"src", "outer/grp/r", "outer/grp/s", "outer/st"}
    g.ungroup("outer")
    g.ungroup("grp")
    assert set(g.nodes) == {"src", "r", "s", "st"}
    assert {str(e) for e in g.edges} == {str(e) for e in chain().edges}


# ---- the file format -----------------------------------------------------------------------------
def test_save_is_canonical_and_round_trips(tmp_path):
    g = chain()
    g.nodes["s"].ui = {"pos": [10, 20]}
    g.group(["r", "s"], "grp")
    g.annotations.append({"text": "hello", "ui": {"pos": [0, 0]}})
    path = tmp_path / "g.json"
    save(g, path)
    text = path.read_text()
    assert text.endswith("}\n") and text == json.dumps(json.loads(text), sort_keys=True, indent=2) + "\n"
    doc = json.loads(text)
    assert doc["format"] == "mocapflow-graph" and doc["version"] == 1
    assert doc["nodes"]["grp"]["group"]["nodes"]["s"]["settings"] == {"factor": 3.0}
    assert doc["nodes"]["grp"]["group"]["nodes"]["s"]["ui"] == {"pos": [10, 20]}
    assert doc["nodes"]["src"]["origin"] == "flow_nodes"
    assert dumps(load(path)) == text


def test_unknown_node_types_survive_a_round_trip():
    doc = json.loads(dumps(chain()))
    doc["nodes"]["st"] = {"type": "plugin.fancy", "type_version": 3, "origin": "mocapflow-fancy",
                          "settings": {"alpha": [1, 2], "mode": "x"}, "ui": {"pos": [1, 2]}, "colour": "red"}
    doc["edges"].append({"from": {"node": "st", "pin": "weird"}, "to": {"node": "r", "pin": "length_pin"}})
    doc["edges"] = [e for e in doc["edges"] if e["to"]["node"] != "r" or e["to"]["pin"] != "length_pin"]
    doc["edges"].append({"from": {"node": "st", "pin": "extra_out"}, "to": {"node": "st2", "pin": "in"}})
    doc["nodes"]["st2"] = {"type": "plugin.other", "settings": {}}
    doc["future_key"] = {"kept": True}
    text = json.dumps(doc, sort_keys=True, indent=2) + "\n"
    graph = loads(text)
    assert graph.nodes["st"].spec is None and graph.nodes["st"].settings == {"alpha": [1, 2], "mode": "x"}
    again = json.loads(dumps(graph))
    assert again["nodes"]["st"] == doc["nodes"]["st"] and again["future_key"] == {"kept": True}
    assert sorted(map(json.dumps, again["edges"])) == sorted(map(json.dumps, doc["edges"]))


def test_load_migrates_old_node_versions():
    @node("t.versioned", version=2, migrate=lambda s, v: {"gain": s["factor"] * 10})
    def versioned(x: int, gain: float = 1.0) -> int:
        return x

    g = Graph()
    g.add(versioned, "v")
    doc = json.loads(dumps(g))
    doc["nodes"]["v"].update(type_version=1, settings={"factor": 0.5})
    g2 = loads(json.dumps(doc), validate=False)
    assert g2.nodes["v"].settings == {"gain": 5.0} and g2.nodes["v"].type_version == 2
    doc["nodes"]["v"]["type_version"] = 3
    with pytest.raises(GraphError, match="node 'v': saved by version 3"):
        loads(json.dumps(doc), validate=False)


@pytest.mark.parametrize("text, message", [
    ("{not json", "malformed JSON at line 1"),
    ("[" * 10 ** 5 + "]" * 10 ** 5, "nested too deep"),
    ('{"format": "other"}', "not a mocapflow graph"),
    ('{"format": "mocapflow-graph", "version": 99}', "format version 99, newer"),
    ('{"format": "mocapflow-graph", "version": 1, "nodes": []}', "'nodes' must be a JSON object"),
    ('{"format": "mocapflow-graph", "version": 1, "nodes": {"a/b": {"type": "x"}}}', "node 'a/b': invalid node id"),
])
def test_bad_documents_are_graph_errors(text, message):
    with pytest.raises(GraphError, match=message):
        loads(text)


def test_bad_pins_and_settings_are_listed_with_node_and_pin():
    doc = json.loads(dumps(chain()))
    doc["edges"][0]["to"]["pin"] = "kk"
    doc["nodes"]["s"]["settings"]["factor"] = "three"
    doc["nodes"]["st"]["settings"]["bogus"] = 1
    with pytest.raises(GraphError) as err:
        loads(json.dumps(doc))
    problems = {str(p) for p in err.value.problems}
    assert "node 'r' pin 'kk': no such input pin (edge src.out -> r.kk)" in problems
    assert any(p.startswith("node 's' pin 'factor': setting 'factor': expected float") for p in problems)
    assert any(p.startswith("node 'st' pin 'bogus': unknown setting") for p in problems)
    assert "node 'r' pin 'k': required input is not connected" in problems


# ---- properties ----------------------------------------------------------------------------------
@st.composite
def random_dags(draw):
    n = draw(st.integers(1, 8))
    g = Graph()
    g.add(fn.count, "n0", {"n": draw(st.integers(0, 3))})
    g.add(fn.ramp, "n1")
    g.connect("n0", "n1.k")
    for i in range(2, n + 2):
        if draw(st.booleans()):
            g.add(fn.add, f"n{i}")
            g.connect(f"n{draw(st.integers(1, i - 1))}.out", f"n{i}.a")
            if draw(st.booleans()):
                g.connect(f"n{draw(st.integers(1, i - 1))}.out", f"n{i}.b")
        else:
            g.add(fn.scale, f"n{i}", {"factor": draw(st.floats(-5, 5, allow_nan=False))})
            g.connect(f"n{draw(st.integers(1, i - 1))}.out", f"n{i}.x")
        g.nodes[f"n{i}"].ui = {"pos": [draw(st.integers(0, 500)), i]}
    return g


@given(random_dags())
def test_json_round_trip_is_identity(g):
    text = dumps(g)
    assert dumps(loads(text)) == text
    assert loads(text).validate() == []


json_values = st.recursive(st.none() | st.booleans() | st.integers(-3, 3) | st.text(max_size=4),
                           lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner,
                                                                                       max_size=3), max_leaves=12)


@given(st.fixed_dictionaries({"format": st.just("mocapflow-graph"), "version": st.just(1)},
                             optional={"nodes": st.dictionaries(st.sampled_from(["a", "b", "s"]), json_values
                                                                | st.fixed_dictionaries({"type": st.sampled_from(
                                                                    ["test.scale", "x.y"])},
                                                                    optional={"settings": json_values,
                                                                              "ui": json_values,
                                                                              "label": json_values,
                                                                              "group": json_values})),
                                       "edges": json_values, "annotations": json_values, "name": json_values}))
def test_garbage_documents_give_graph_errors_only(doc):
    try:
        graph = loads(json.dumps(doc))
    except GraphError:
        return
    assert dumps(loads(dumps(graph))) == dumps(graph)

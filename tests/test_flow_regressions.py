"""Engine bugs found by using it, kept as tests."""

from __future__ import annotations

from mocapflow.flow import Graph, run


def test_a_sink_skipped_by_an_upstream_failure_ends_the_run():
    # 256 frames have no level 8: the denoiser fails, the distance and the sink are skipped,
    # and the run must still end (it used to wait for the skipped sink forever)
    g = Graph()
    g.add("mocapflow.synthetic.knee", "k", {"frames": 256})
    g.add("mocapflow.denoise.lifting", "den", {"levels": "6,7,8"})
    g.add("mocapflow.measure.distance", "d")
    g.add("mocapflow.sink.table", "t", {"path": ""})
    for a, b in [("k.out", "den.motion"), ("k.out", "d.reference"), ("den.out", "d.estimate"), ("d.out", "t.rows")]:
        g.connect(a, b)
    for executor in ("inline", "threads"):
        result = run(g, executor=executor)
        assert result.status == "failed"
        assert [f.node for f in result.failures] == ["den"] and "levels" in result.failures[0].error


def test_one_upstream_node_feeding_two_pins_of_one_node():
    g = Graph()
    g.add("mocapflow.synthetic.knee", "k", {"frames": 64})
    g.add("mocapflow.measure.distance", "d")
    g.add("mocapflow.sink.table", "t", {"path": ""})
    for a, b in [("k.out", "d.reference"), ("k.out", "d.estimate"), ("d.out", "t.rows")]:
        g.connect(a, b)
    result = run(g, executor="inline")
    assert result.status == "finished" and result["t.result"].rows[0]["sum_dq"] == 0.0


def test_a_per_item_sink_cannot_use_another_sinks_result():
    # the second sink would wait for the end of its own stream to get the first sink's result: refused when
    # planned (it raised KeyError mid-run, then hung the typed scheduler)
    import pytest

    import flow_nodes as fn
    from mocapflow.errors import GraphError
    from mocapflow.flow import node
    from mocapflow.flow.plan import make_plan

    @node("test.pair_sink", category="sinks", register=False)
    class PairSink:
        """Collect each item beside a list that exists only at the end of the stream."""

        def __init__(self) -> None:
            self.seen = []

        def collect(self, k: int, totals: list) -> None:
            self.seen.append((k, totals))

        def result(self) -> list:
            return self.seen

    g = Graph()
    g.add(fn.count, "src", {"n": 3})
    g.add(fn.Total, "tot")
    g.add(PairSink, "pair")
    g.connect("src", "tot.x")
    g.connect("src", "pair.k")
    g.connect("tot", "pair.totals")
    with pytest.raises(GraphError) as err:
        make_plan(g)
    assert any("sink's result (tot)" in p.message and p.node == "pair" for p in err.value.problems)

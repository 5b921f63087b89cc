"""Execution: executors agree, caching, per-item failures, cancellation, events and logs."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import flow_nodes as fn
from mocapflow.errors import GraphError
from mocapflow.flow import Graph, MemoryCache, cancel, dumps, loads, run, start


def pipeline(n: int = 5) -> Graph:
    g = Graph()
    g.add(fn.count, "src", {"n": n})
    g.add(fn.ramp, "r")
    g.add(fn.scale, "s", {"factor": 3.0})
    g.add(fn.offset, "o")
    g.add(fn.stats, "st")
    g.add(fn.Total, "tot")
    g.connect("src", "r.k")
    g.connect("r", "s.x")
    g.connect("s", "o.x")
    g.connect("o", "st.x")
    g.connect("st.mean", "tot.x")
    return g


EXPECTED_MEAN = [3 * (k + 1.5) + 1 for k in range(5)]


@pytest.mark.parametrize("executor", ["inline", "threads", "processes"])
def test_executors_give_the_same_results(executor):
    result = run(pipeline(), executor, cache=False)
    assert result.status == "finished" and result.items == 5
    assert result["tot.result"] == EXPECTED_MEAN
    assert result["st.peak"] == [3 * (k + 3) + 1 for k in range(5)]
    assert result.ran() == {"src", "r", "s", "o", "st", "tot"}


def test_broadcast_single_values_and_optional_pins():
    g = Graph()
    g.add(fn.count, "src", {"n": 3})
    g.add(fn.ramp, "r", {"length": 1})
    g.add(fn.constant, "c", {"value": 100.0})
    g.add(fn.add, "plus")
    g.add(fn.add, "alone")
    g.connect("src", "r.k")
    g.connect("r", "plus.a")
    g.connect("c", "plus.b")
    g.connect("r", "alone.a")
    result = run(g, "threads", cache=False)
    assert [v.tolist() for v in result["plus.out"]] == [[100.0], [101.0], [102.0]]
    assert [v.tolist() for v in result["alone.out"]] == [[0.0], [1.0], [2.0]]
    assert sum(1 for e in result.events.of("finished") if e.node == "c") == 1   # fired once


def test_graph_without_sources_fires_once():
    g = Graph()
    g.add(fn.constant, "c", {"value": 2.0})
    g.add(fn.scale, "s")
    g.connect("c", "s.x")
    assert run(g, "inline", cache=False)["s.out"].tolist() == [4.0]


def test_cache_recomputes_only_downstream_of_a_changed_setting():
    cache = MemoryCache(max_entries=1000)
    g = pipeline()
    first = run(g, "threads", cache=cache)
    assert first.cached() == set()
    again = run(g, "threads", cache=cache)
    assert again.ran() == {"src", "tot"} and again.cached() == {"r", "s", "o", "st"}
    g.set("o", by=2.0)
    changed = run(g, "threads", cache=cache)
    assert changed.ran() == {"src", "o", "st", "tot"} and changed.cached() == {"r", "s"}
    assert changed["tot.result"] == [m + 1 for m in EXPECTED_MEAN]
    off = run(g, "threads", cache=False)
    assert off.cached() == set() and off["tot.result"] == changed["tot.result"]


def test_cache_is_bounded():
    cache = MemoryCache(max_entries=3)
    run(pipeline(), "inline", cache=cache)
    assert len(cache) == 3
    small = MemoryCache(max_entries=None, max_bytes=200)
    run(pipeline(), "inline", cache=small)
    assert small.bytes <= 200


@pytest.mark.parametrize("executor", ["inline", "threads"])
def test_a_failing_item_marks_its_node_and_item(executor):
    g = Graph()
    g.add(fn.count, "src", {"n": 4})
    g.add(fn.fail_on, "f", {"bad": 2})
    g.add(fn.Total, "tot")
    g.add(fn.chatty, "side")
    g.connect("src", "f.k")
    g.connect("f", "tot.x")
    g.connect("src", "side.k")
    result = run(g, executor, cache=False)
    assert result.status == "failed"
    (failure,) = result.failures
    assert (failure.node, failure.item) == ("f", 2) and "bad item 2" in failure.error
    assert "Traceback" in failure.traceback and "ValueError" in failure.traceback
    (event,) = result.events.of("failed")
    assert (event.node, event.item) == ("f", 2) and "ValueError: bad item 2" in event.data["traceback"]
    assert result["tot.result"] == [0, 10, 30]          # the other items went on
    assert result["side.out"] == [0, 1, 2, 3]           # and so did the other branch
    assert [(e.node, e.item) for e in result.events.of("skipped")] == [("tot", 2)]


def test_stop_on_error_cancels_the_rest():
    g = Graph()
    g.add(fn.count, "src", {"n": 50})
    g.add(fn.fail_on, "f", {"bad": 0})
    g.connect("src", "f.k")
    result = run(g, "inline", cache=False, stop_on_error=True, window=1)
    assert result.status == "failed" and len(result.failures) == 1 and result.items < 50


def test_cancellation_is_per_run_and_within_a_second():
    g = Graph()
    g.add(fn.count, "src", {"n": 20})
    g.add(fn.slow, "slow", {"seconds": 30.0})
    g.connect("src", "slow.k")
    other = start(pipeline(3), "threads", cache=False)
    handle = start(g, "threads", cache=False)
    time.sleep(0.3)
    t0 = time.monotonic()
    assert cancel(handle.id)
    result = handle.wait(5)
    assert result is not None and time.monotonic() - t0 < 1.0
    assert result.status == "cancelled"
    assert result.events.of("progress") and result.events.of("cancelled")
    assert other.wait(10).status == "finished"          # the other run was not touched
    assert not cancel("no-such-run")


@pytest.mark.parametrize("executor", ["inline", "processes"])
def test_cancellation_reaches_inline_and_process_jobs(executor):
    g = Graph()
    g.add(fn.count, "src", {"n": 4})
    g.add(fn.slow, "slow", {"seconds": 30.0})
    g.connect("src", "slow.k")
    handle = start(g, executor, cache=False, workers=2)
    time.sleep(0.5)
    t0 = time.monotonic()
    handle.cancel()
    result = handle.wait(5)
    assert result is not None and result.status == "cancelled" and time.monotonic() - t0 < 1.0


def test_events_and_node_logs_reach_the_stream():
    g = Graph()
    g.add(fn.count, "src", {"n": 2})
    g.add(fn.chatty, "talk")
    g.connect("src", "talk.k")
    seen = []
    result = run(g, "threads", cache=False, on_event=seen.append)
    logs = result.events.of("log")
    assert sorted((e.node, e.item, e.data["message"]) for e in logs) == [("talk", 0, "working on 0"),
                                                                         ("talk", 1, "working on 1")]
    kinds = [e.kind for e in seen]
    assert kinds[0] == "run-started" and kinds[-1] == "run-finished"
    for item in (0, 1):
        order = [e.kind for e in seen if e.node == "talk" and e.item == item and e.kind != "log"]
        assert order == ["queued", "started", "finished"]


def test_processes_deliver_buffered_logs():
    g = Graph()
    g.add(fn.count, "src", {"n": 2})
    g.add(fn.chatty, "talk")
    g.connect("src", "talk.k")
    result = run(g, "processes", cache=False, workers=2)
    assert sorted(e.data["message"] for e in result.events.of("log")) == ["working on 0", "working on 1"]


def test_group_runs_like_its_flat_version():
    flat = run(pipeline(), "threads", cache=False)
    g = pipeline()
    g.group(["r", "s"], "inner")
    g.group(["inner", "o"], "outer")
    reloaded = loads(dumps(g))
    result = run(reloaded, "threads", cache=False)
    assert result["tot.result"] == flat["tot.result"]
    assert result["st.peak"] == flat["st.peak"]
    assert "outer/inner/s" in result.ran()


def test_invalid_graph_does_not_run():
    g = Graph()
    g.add(fn.scale, "s")
    with pytest.raises(GraphError, match="node 's' pin 'x': required input is not connected"):
        run(g)


def test_targets_cull_the_graph():
    g = pipeline()
    g.add(fn.constant, "unused")
    result = run(g, "inline", cache=False, targets=["s"])
    assert result.ran() == {"src", "r", "s"} and list(result.outputs) == ["s.out"]


@settings(max_examples=25)
@given(st.integers(1, 6), st.integers(1, 4), st.randoms(use_true_random=False))
def test_execution_order_respects_edges(width, items, rnd):
    g = Graph()
    g.add(fn.count, "src", {"n": items})
    g.add(fn.ramp, "n0")
    g.connect("src", "n0.k")
    for i in range(1, width + 1):
        g.add(fn.add, f"n{i}")
        g.connect(f"n{rnd.randrange(i)}", f"n{i}.a")
        if rnd.random() < 0.5:
            g.connect(f"n{rnd.randrange(i)}", f"n{i}.b")
    result = run(g, "threads", cache=False, workers=2)
    events = list(result.events)
    position = {(e.kind, e.node, e.item): n for n, e in enumerate(events)}
    for e in g.edges:
        for item in range(items):
            assert position[("finished", e.src, item)] < position[("started", e.dst, item)]
    inline = run(g, "inline", cache=False)
    for name, values in inline.outputs.items():
        assert [v.tolist() for v in values] == [v.tolist() for v in result[name]]
    assert np.all(np.isfinite(np.concatenate([v for vals in inline.outputs.values() for v in vals])))


def test_the_item_count_is_announced_when_the_sources_know_it_and_when_the_stream_ends():
    known = Graph()
    known.add("mocapflow.sweep", "s", {"values": "seed=0:4; k=1,2"})
    result = run(known, "inline", cache=False)
    assert [e.data for e in result.events.of("items")] == [{"total": 8, "final": False}, {"total": 8, "final": True}]
    streamed = Graph()  # a generator source cannot say up front: the count is unknown until the stream ends
    streamed.add(fn.count, "src", {"n": 3})
    result = run(streamed, "inline", cache=False)
    assert [e.data for e in result.events.of("items")] == [{"total": None, "final": False},
                                                           {"total": 3, "final": True}]

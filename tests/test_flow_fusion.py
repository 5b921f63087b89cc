"""Fusion (mocapflow.flow.fusion): on processes and Dask an item's chain of jobs is one call, and each of its
nodes still fires as itself: its events, its type checks, its failures."""

from __future__ import annotations

import time

import numpy as np
import pytest

import flow_nodes as fn
from mocapflow import samples
from mocapflow.flow import DaskExecutor, Graph, MemoryCache, ProcessExecutor, run, start
from mocapflow.flow.fusion import groups
from mocapflow.flow.plan import make_plan

distributed = pytest.importorskip("distributed")

_ENDS = ("finished", "failed", "skipped", "cancelled")


class Counting(ProcessExecutor):
    """A process pool that notes the node of each call it is given (a fused call goes by its first member's)."""

    def __init__(self, workers: int) -> None:
        super().__init__(workers)
        self.calls: list[str] = []

    def submit(self, call):
        self.calls.append(call.node)
        return super().submit(call)


class CountingDask(DaskExecutor):
    def __init__(self, client) -> None:
        super().__init__(client)
        self.calls: list[str] = []

    def submit(self, call):
        self.calls.append(call.node)
        return super().submit(call)


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as local, distributed.Client(local) as client:
        yield client


def test_groups_are_the_chains_of_per_item_functions_that_start_at_sources():
    g = Graph()
    g.add(fn.count, "src", {"n": 3})
    g.add(fn.ramp, "a")
    g.add(fn.scale, "b")
    g.add(fn.stats, "st")
    g.add(fn.constant, "const")
    g.add(fn.add, "c")          # takes a once-only value: not fused
    g.add(fn.offset, "d", timeout_s=5)  # timed: not fused, nor what comes after it
    g.add(fn.scale, "e")
    g.add(fn.ramp, "alone")     # a chain of one: nothing to fuse
    for a, b in [("src", "a.k"), ("a", "b.x"), ("a", "st.x"), ("b", "c.a"), ("const", "c.b"), ("b", "d.x"),
                 ("d", "e.x"), ("src", "alone.k")]:
        g.connect(a, b)
    steps = make_plan(g).steps
    assert [[steps[i].path for i in group.members] for group in groups(steps)] == [["a", "b", "st"]]


def test_a_fused_chain_is_one_call_per_item_with_every_nodes_events_and_results():
    pool = Counting(2)
    fused = run(fn.chain_graph(), pool, cache=False)
    here = run(fn.chain_graph(), "inline", cache=False)
    assert fused.status == "finished" and pool.calls == ["r"] * 5
    for pin in ("st.mean", "st.peak"):
        assert fused[pin] == here[pin]
    for node in ("r", "s", "o", "st"):
        for item in range(5):
            kinds = [e.kind for e in fused.events if e.node == node and e.item == item]
            assert kinds == ["queued", "started", "finished"], (node, item, kinds)
    # only the results (two floats an item) come back, not the three 8 kB arrays between the nodes
    assert pool.traffic["received"] < 5 * 8000


def test_a_chain_is_not_fused_with_a_cache_or_with_fewer_items_than_workers():
    cached = Counting(2)
    assert run(fn.chain_graph(3), cached, cache=MemoryCache()).status == "finished"
    assert sorted(cached.calls) == sorted(["r", "s", "o", "st"] * 3)  # each value comes here to be cached
    one = Graph()  # a source that says how many items it has: one
    one.add("mocapflow.io.folder", "ds", {"pattern": str(samples.path("bvh/cmu_12_01_walk.bvh"))})
    one.add("mocapflow.select.motion", "m")
    one.add("mocapflow.denoise.tangent", "lp")
    one.connect("ds", "m.recording")
    one.connect("m", "lp.motion")
    few = Counting(2)
    assert run(one, few, cache=False).status == "finished"
    assert few.calls == ["m", "lp"]


@pytest.mark.parametrize("where", ["processes", "dask"])
def test_a_member_that_fails_skips_only_the_members_that_need_it(where, request):
    g = Graph()
    g.add(fn.count, "src", {"n": 4})
    g.add(fn.fail_on, "f", {"bad": 2})
    g.add(fn.ramp, "after_f")
    g.add(fn.wrong_type, "w", {"bad": 1})
    g.add(fn.ramp, "after_w")
    g.add(fn.add, "both")
    for a, b in [("src", "f.k"), ("f", "after_f.k"), ("src", "w.k"), ("w", "after_w.k"), ("after_f", "both.a"),
                 ("after_w", "both.b")]:
        g.connect(a, b)
    pool = CountingDask(request.getfixturevalue("client")) if where == "dask" else Counting(2)
    result = run(g, pool, cache=False)
    assert pool.calls == ["f"] * 4  # one group: f, w and what follows them
    assert sorted(str(f) for f in result.failures) == [
        "node 'f' item 2: ValueError: bad item 2",
        "node 'w' item 1: TypeError: returned builtins.str, expected builtins.int for pin 'out'"]
    skipped = {(e.node, e.item): e.data["cause"] for e in result.events.of("skipped")}
    assert skipped == {("after_f", 2): "f", ("both", 2): "f", ("after_w", 1): "w", ("both", 1): "w"}
    finished = {(e.node, e.item) for e in result.events.of("finished")}
    assert {("w", 2), ("after_w", 2), ("f", 1), ("after_f", 1)} <= finished  # the other branch went on
    here = run(g, "inline", cache=False)
    for item in (0, 3):
        assert np.array_equal(result["both.out"][item], here["both.out"][item])


def test_dask_fuses_a_run_with_a_cache_since_it_caches_nothing_of_the_cluster(client):
    pool = CountingDask(client)
    result = run(fn.chain_graph(4), pool, cache=MemoryCache())
    assert result.status == "finished" and pool.calls == ["r"] * 4
    assert result["st.mean"] == run(fn.chain_graph(4), "inline", cache=False)["st.mean"]


def slow_chain(n: int, seconds: float) -> Graph:
    """``n`` items through ``slow`` (``seconds`` each, stopping when cancelled), then ``next``: one fused group."""
    g = Graph()
    g.add(fn.count, "src", {"n": n})
    g.add(fn.slow, "slow", {"seconds": seconds})
    g.add(fn.fail_on, "next", {"bad": -1})
    g.connect("src", "slow.k")
    g.connect("slow", "next.k")
    return g


def test_cancelling_a_fused_run_ends_every_member_once():
    handle = start(slow_chain(6, 30), Counting(2), cache=False)
    deadline = time.monotonic() + 30
    while not any(e.kind == "started" for e in handle.events) and time.monotonic() < deadline:
        time.sleep(0.02)
    t0 = time.monotonic()
    handle.cancel()
    result = handle.wait(30)
    assert result.status == "cancelled" and time.monotonic() - t0 < 10
    admitted = {e.item for e in result.events if e.node == "slow"}
    for node in ("slow", "next"):
        for item in admitted:
            ends = [e.kind for e in result.events if e.node == node and e.item == item and e.kind in _ENDS]
            assert ends == ["cancelled"], (node, item, ends)


class BatchingDask(DaskExecutor):
    """A Dask executor that notes how many jobs each task of several held."""

    def __init__(self, client) -> None:
        super().__init__(client)
        self.batches: list[int] = []

    def _send_batch(self, taken):
        self.batches.append(len(taken))
        super()._send_batch(taken)


def test_dask_sends_the_short_items_of_a_dataset_several_to_a_task(client):
    pool = CountingDask(client)
    pool.task_s = 1000.0  # tasks as full as batch allows, however long a job takes on a loaded machine
    with distributed.get_task_stream(client) as stream:
        result = run(fn.chain_graph(40), pool, cache=False)
    here = run(fn.chain_graph(40), "inline", cache=False)
    assert result.status == "finished" and pool.calls == ["r"] * 40
    assert result["st.mean"] == here["st.mean"] and result["st.peak"] == here["st.peak"]
    sizes = [int(t["key"].rsplit("-", 1)[1]) if "-batch-" in t["key"] else 1 for t in stream.data]
    # after the first, tasks of up to 8 (no more than the waiting jobs spread over the free worker threads)
    assert sum(sizes) == 40 and len(sizes) <= 20 and 1 < max(sizes) <= DaskExecutor.batch, sizes
    for node in ("r", "s", "o", "st"):
        for item in range(40):
            kinds = [e.kind for e in result.events if e.node == node and e.item == item]
            assert kinds == ["queued", "started", "finished"], (node, item, kinds)


def test_cancelling_items_sent_several_to_a_task_ends_each_once(client):
    pool = BatchingDask(client)
    handle = start(slow_chain(600, 0.03), pool, cache=False)  # more than the window: 2 workers x 2 x batch
    deadline = time.monotonic() + 60
    while not pool.batches and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.1)
    handle.cancel()
    result = handle.wait(30)
    assert result.status == "cancelled" and pool.batches
    admitted = {e.item for e in result.events if e.node == "slow"}
    ended: dict[str, set] = {}
    for node in ("slow", "next"):
        for item in admitted:
            ends = [e.kind for e in result.events if e.node == node and e.item == item and e.kind in _ENDS]
            assert ends in (["finished"], ["cancelled"]), (node, item, ends)
            ended.setdefault(ends[0], set()).add(item)
    assert ended.get("finished") and ended.get("cancelled") and len(admitted) < 600


def test_what_a_member_logs_is_its_own_event():
    g = Graph()
    g.add(fn.count, "src", {"n": 3})
    g.add(fn.fail_on, "first", {"bad": -1})
    g.add(fn.chatty, "talks")  # the second member: its context's events come back with the call
    g.connect("src", "first.k")
    g.connect("first", "talks.k")
    pool = Counting(2)
    result = run(g, pool, cache=False)
    assert result.status == "finished" and pool.calls == ["first"] * 3
    logs = sorted((e.item, e.data["message"]) for e in result.events.of("log") if e.node == "talks")
    assert logs == [(0, "working on 0"), (1, "working on 10"), (2, "working on 20")]


@pytest.mark.parametrize("where", ["processes", "dask"])
def test_a_node_after_the_group_takes_a_members_value_from_the_call(where, request):
    g = fn.chain_graph(4)
    g.add(fn.scale, "timed", {"factor": 3.0}, timeout_s=30)  # timed: a job of its own after the group
    g.connect("s", "timed.x")
    pool = CountingDask(request.getfixturevalue("client")) if where == "dask" else Counting(2)
    result = run(g, pool, cache=False)
    assert result.status == "finished"
    assert sorted(pool.calls) == sorted(["r"] * 4 + ["timed"] * 4)
    here = run(g, "inline", cache=False)
    for item in range(4):
        assert np.array_equal(result["timed.out"][item], here["timed.out"][item])
    assert result["st.mean"] == here["st.mean"]

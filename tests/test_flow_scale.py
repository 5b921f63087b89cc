"""A dataset on a cluster: the data stays where it is computed, workers read the files themselves,
and the driver keeps only what the sinks give (the scale issue)."""

from __future__ import annotations

import functools
import http.server
import os
import shutil
import threading
from pathlib import Path

import pytest

import flow_nodes as fn
from mocapflow import samples
from mocapflow.flow import DaskExecutor, Graph, MemoryCache, ProcessExecutor, run

distributed = pytest.importorskip("distributed")

CLIPS = sorted(Path(samples.path("bvh/cmu_12_01_walk.bvh")).parent.glob("*.bvh"))


def dataset_graph(pattern: str, table: Path) -> Graph:
    """The scale issue's graph: Dataset folder -> Motion -> Tangent low-pass -> Lifting denoise -> Distance -> table."""
    g = Graph("dataset")
    g.add("mocapflow.io.folder", "ds", {"pattern": pattern})
    g.add("mocapflow.select.motion", "m")
    g.add("mocapflow.denoise.tangent", "lp", {"cutoff_hz": 6.0})
    g.add("mocapflow.denoise.lifting", "ld", {"threshold_deg": 1.0, "levels": "-3,-2,-1"})
    g.add("mocapflow.measure.distance", "d", {"label": "lifting after low-pass"})
    g.add("mocapflow.sink.table", "t", {"path": str(table)})
    for a, b in [("ds", "m.recording"), ("m", "lp.motion"), ("lp", "ld.motion"), ("m", "d.reference"),
                 ("ld", "d.estimate"), ("d", "t.rows")]:
        g.connect(a, b)
    return g


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as local, distributed.Client(local) as client:
        yield client


@pytest.fixture
def clips(tmp_path) -> Path:
    folder = tmp_path / "clips"
    folder.mkdir()
    for i, clip in enumerate(CLIPS * 2):
        shutil.copy(clip, folder / f"{i:02d}_{clip.name}")
    return folder


def _rows(table) -> list:
    return [{k: v for k, v in row.items()} for row in table]


def test_only_what_the_sink_needs_comes_through_the_driver(client, clips, tmp_path):
    g = dataset_graph(str(clips), tmp_path / "rows.csv")
    unfused = ProcessExecutor(2)  # a run with a cache on processes: every value comes here to be cached
    cached = run(g, unfused, cache=MemoryCache(), keep_items=False)
    pool = ProcessExecutor(2)  # each item's chain is one call that gives back the rows
    local = run(g, pool, cache=False, keep_items=False)
    dask = DaskExecutor(client)
    remote = run(g, dask, cache=False, keep_items=False)
    assert cached.status == local.status == remote.status == "finished" and remote.items == 4
    assert _rows(remote["t.result"]) == _rows(local["t.result"]) == _rows(cached["t.result"])
    assert len(remote["t.result"]) > 4
    assert unfused.traffic["received"] > 4 * 1_000_000  # every motion, at each stage
    for executor in (pool, dask):
        assert executor.traffic["received"] < 50_000
        assert executor.traffic["sent"] < 4 * 10_000  # 4 items, each a few kB: references, not data


def test_a_dataset_on_an_http_store_is_fetched_by_the_workers_not_the_driver(clips, tmp_path, monkeypatch):
    handler = functools.partial(_QuietHandler, directory=str(clips))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    url = f"http://127.0.0.1:{server.server_address[1]}/"
    workers_cache, driver_cache = tmp_path / "workers-cache", tmp_path / "driver-cache"
    try:
        monkeypatch.setenv("MOCAPFLOW_CACHE", str(workers_cache))  # what the workers inherit when they start
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=":0") as local, distributed.Client(local) as c:
            monkeypatch.setenv("MOCAPFLOW_CACHE", str(driver_cache))
            remote = run(dataset_graph(url + "*.bvh", tmp_path / "remote.csv"), DaskExecutor(c), cache=False)
    finally:
        server.shutdown()
    here = run(dataset_graph(str(clips), tmp_path / "here.csv"), "inline", cache=False)
    assert remote.status == "finished" and remote.items == 4
    # the same rows, each naming its trial where it was read: the URL there, the path here
    assert {r["source"] for r in remote["t.result"]} == {url + p.name for p in clips.iterdir()}
    assert [{**r, "source": r["source"].rpartition("/")[2]} for r in _rows(remote["t.result"])] == \
        [{**r, "source": Path(r["source"]).name} for r in _rows(here["t.result"])]
    assert sorted(p.name for p in workers_cache.rglob("*.bvh")) == sorted(p.name for p in clips.iterdir())
    assert not driver_cache.exists()  # the driver listed the folder and read no file


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


def test_keep_items_false_keeps_the_sinks_results_and_no_item_values():
    g = Graph()
    g.add(fn.count, "src", {"n": 5})
    g.add(fn.ramp, "r")
    g.add(fn.stats, "st")
    g.add(fn.Total, "tot")
    g.connect("src", "r.k")
    g.connect("r", "st.x")
    g.connect("st.mean", "tot.x")
    kept = run(g, "inline", cache=False)
    flat = run(g, "inline", cache=False, keep_items=False)
    assert flat["tot.result"] == kept["tot.result"] and len(kept["st.peak"]) == 5
    assert flat["st.peak"] == []


def test_an_items_chain_is_on_the_cluster_before_its_first_job_ends(client):
    g = Graph()
    g.add(fn.count, "src", {"n": 3})
    g.add(fn.slow, "first", {"seconds": 0.4}, timeout_s=30)  # a timed node: its chain is not fused
    g.add(fn.ramp, "second")
    g.add(fn.scale, "third")
    g.connect("src", "first.k")
    g.connect("first", "second.k")
    g.connect("second", "third.x")
    result = run(g, DaskExecutor(client), cache=False)
    assert result.status == "finished" and [list(x) for x in result["third.out"]] == \
        [[2.0 * v for v in range(k, k + 4)] for k in range(3)]
    at = {(e.kind, e.node, e.item): e.time for e in result.events}
    for item in range(3):  # sent while the first job still ran: no round trip through the driver between them
        assert at["started", "third", item] < at["finished", "first", item]


def test_a_failure_on_the_cluster_skips_the_rest_of_its_chain(client):
    g = Graph()
    g.add(fn.count, "src", {"n": 4})
    g.add(fn.fail_on, "f", {"bad": 1})
    g.add(fn.ramp, "after_f")
    g.add(fn.wrong_type, "w", {"bad": 2})
    g.add(fn.ramp, "after_w")
    g.connect("src", "f.k")
    g.connect("f", "after_f.k")
    g.connect("src", "w.k")
    g.connect("w", "after_w.k")
    result = run(g, DaskExecutor(client), cache=False)
    assert sorted(str(f) for f in result.failures) == [
        "node 'f' item 1: ValueError: bad item 1",
        "node 'w' item 2: TypeError: returned builtins.str, expected builtins.int for pin 'out'"]
    skipped = {(e.node, e.item) for e in result.events.of("skipped")}
    assert skipped == {("after_f", 1), ("after_w", 2)}
    assert not {(e.node, e.item) for e in result.events.of("finished")} & skipped
    assert [len(x) for x in result["after_w.out"] if not hasattr(x, "error")] == [4, 4, 4]


def test_a_process_worker_is_sent_references_to_the_values_it_keeps():
    g = fn.chain_graph(4)
    pool = ProcessExecutor(1)  # one worker: every job after the first of an item finds its input kept there
    result = run(g, pool, cache=MemoryCache())  # with a cache on processes, the chain is not fused
    assert result["st.mean"] == run(g, "inline", cache=False)["st.mean"]
    # each 8 kB array comes back once (r, s, o of 4 items) and is never sent out again
    assert pool.traffic["received"] > 3 * 4 * 8000 and pool.traffic["sent"] < 4 * 4 * 1500

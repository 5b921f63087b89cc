"""The run routes the editor's daily habits need: running up to some nodes, the run history with
honest job counts (cancelled apart from finished), and figure files as previews."""

from __future__ import annotations

import json
import time

import pytest
from test_server_api import AUTH, TOKEN, WS, client, events_of, knee_graph, make_client, refused, start, wait_graph, workspace  # noqa: F401

from mocapflow.flow import Graph, dumps


def test_run_up_to_a_node_runs_only_what_it_needs(client):
    doc = knee_graph()
    r = client.post("/api/runs", json={"graph": doc, "targets": ["noisy"]}, headers=AUTH)
    assert r.status_code == 200, r.text
    events = events_of(client, r.json()["run_id"])
    ran = {e["node"] for e in events if e["kind"] in ("finished", "cached")}
    assert ran == {"knee", "noisy"}, ran
    for bad in ([], "noisy", [1], ["nope"]):
        refused(client.post("/api/runs", json={"graph": doc, "targets": bad}, headers=AUTH), 400)


def test_the_run_history_counts_jobs_by_how_they_ended(client):
    first = start(client, knee_graph())
    events = events_of(client, first)
    runs = client.get("/api/runs", headers=AUTH).json()["runs"]
    assert [r["run_id"] for r in runs] == [first]
    r = runs[0]
    assert r["status"] == "finished" and r["name"] == "knee" and r["items"] == 0  # no stream
    ends = {k: sum(e["kind"] == k for e in events) for k in ("finished", "cached", "failed", "skipped", "cancelled")}
    assert r["jobs"] == ends and ends["finished"] + ends["cached"] == 5
    assert r["started"] <= r["ended"]
    # a cancelled run: its cancelled jobs are counted apart, and it comes first
    second = start(client, wait_graph(30.0))
    client.post(f"/api/runs/{second}/cancel", headers=AUTH)
    events_of(client, second)
    runs = client.get("/api/runs", headers=AUTH).json()["runs"]
    assert [x["run_id"] for x in runs] == [second, first]
    assert runs[0]["status"] == "cancelled" and runs[0]["jobs"]["cancelled"] == 1 and runs[0]["jobs"]["finished"] == 0
    refused(client.get("/api/runs", headers={}), 401)


def test_a_figure_sink_previews_as_the_png_it_wrote(client, workspace):
    g = Graph("fig")
    g.add("mocapflow.synthetic.knee", "knee", {"frames": 64})
    g.add("mocapflow.sink.figure", "fig", {"path": "figs/k.png"})
    g.connect("knee.out", "fig.a")
    run_id = start(client, json.loads(dumps(g)))
    assert events_of(client, run_id)[-1]["data"]["status"] == "finished"
    p = client.get(f"/api/runs/{run_id}/preview", params={"output": "fig.result"}, headers=AUTH).json()
    assert p["kind"] == "image" and p["mime"] == "image/png" and p["path"] == "figs/k.png"
    import base64
    assert base64.b64decode(p["data"]) == (workspace / "figs" / "k.png").read_bytes()


@pytest.mark.parametrize("where", ["../outside.png", "/tmp/mocapflow-not-in-workspace.png"])
def test_figures_outside_the_workspace_are_not_sent(workspace, where):
    from mocapflow.display.previews import preview
    (workspace.parent / "outside.png").write_bytes(b"\x89PNG secret")
    assert preview([where])["kind"] == "text"


def test_the_run_summary_carries_the_item_total_before_the_run_ends(client):
    """A sweep knows its count: the summary (history and GET /api/runs/{id}) says 40 items in all while the
    first items still run, and the plan says which nodes fire per item."""
    g = Graph("sweep")
    g.add("mocapflow.sweep", "sweep", {"values": "seed=0:40"})
    g.add("mocapflow.synthetic.knee", "knee", {"frames": 64})
    g.add("mocapflow.noise.euler", "noisy", {"sigma_deg": 1.0})
    g.add("tests.server.wait", "w", {"seconds": 30.0})
    g.connect("knee.out", "noisy.motion")
    g.connect("sweep.out", "noisy.params")
    r = client.post("/api/runs", json={"graph": json.loads(dumps(g))}, headers=AUTH)
    assert r.status_code == 200, r.text
    body = r.json()
    run_id, plan = body["run_id"], body["plan"]
    assert sorted(plan["per_item"]) == ["noisy", "sweep"] and sorted(plan["once"]) == ["knee", "w"]
    assert plan["results"] == []
    deadline = time.monotonic() + 30
    while True:  # the sources are open: the total is there, the run is still going (w waits 30 s)
        summary = client.get(f"/api/runs/{run_id}", headers=AUTH).json()
        if summary["total"] is not None or time.monotonic() > deadline:
            break
        time.sleep(0.02)
    assert summary["status"] == "running" and summary["ended"] is None
    assert summary["total"] == 40 and summary["plan"] == plan
    history = client.get("/api/runs", headers=AUTH).json()["runs"][0]
    assert history["run_id"] == run_id and history["total"] == 40 and history["status"] == "running"
    client.post(f"/api/runs/{run_id}/cancel", headers=AUTH)
    events = events_of(client, run_id)
    items = [i for i, e in enumerate(events) if e["kind"] == "items"]
    assert events[items[0]]["data"] == {"total": 40, "final": False}  # announced before the first item
    assert items[0] < min(i for i, e in enumerate(events) if e["item"] is not None)
    done = client.get(f"/api/runs/{run_id}", headers=AUTH).json()
    assert done["status"] == "cancelled" and done["total"] == 40
    # cancelled jobs are counted apart from finished ones: the waiting node was cancelled, the sweep's items finished
    assert done["jobs"] == {k: sum(e["kind"] == k for e in events) for k in done["jobs"]}
    assert done["jobs"]["cancelled"] >= 1 and done["jobs"]["finished"] >= 1
    assert not any(e["kind"] == "finished" and e["node"] == "w" for e in events)



def test_a_stream_of_unknown_length_has_its_total_when_it_ends(client):
    import flow_nodes  # noqa: F401  (test.count: a generator, which cannot say its length)
    g = Graph("unknown")
    g.add("test.count", "src", {"n": 5})
    g.add("tests.server.wait", "w", {"seconds": 0.0})
    r = client.post("/api/runs", json={"graph": json.loads(dumps(g))}, headers=AUTH).json()
    assert r["plan"] == {"per_item": ["src"], "once": ["w"], "results": []}
    events = events_of(client, r["run_id"])
    assert [e["data"] for e in events if e["kind"] == "items"] == [{"total": None, "final": False},
                                                                   {"total": 5, "final": True}]
    summary = client.get(f"/api/runs/{r['run_id']}", headers=AUTH).json()
    assert (summary["total"], summary["total_final"], summary["items"]) == (5, True, 5)

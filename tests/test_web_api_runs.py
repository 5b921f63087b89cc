"""The run routes the editor's daily habits need: running up to some nodes, the run history with
honest job counts (cancelled apart from finished), and figure files as previews."""

from __future__ import annotations

import json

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
    from mocapflow.server.previews import preview
    (workspace.parent / "outside.png").write_bytes(b"\x89PNG secret")
    assert preview([where])["kind"] == "text"

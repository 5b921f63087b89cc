"""The run routes the editor's daily habits need: running up to some nodes, the run history with
honest job counts (cancelled apart from finished), figure files as previews, and batch runs (issue 29):
the aggregated state and the batched stream, bounded notes, the rows a cancelled run kept, items' files."""

from __future__ import annotations

import json
import time
import warnings

import pytest
from test_server_api import AUTH, TOKEN, WS, client, events_of, knee_graph, make_client, refused, start, wait_graph, workspace  # noqa: F401

from mocapflow.data.params import Params
from mocapflow.data.table import Table
from mocapflow.flow import Graph, JobContext, dumps, node


@node("tests.batch.row", category="test", title="Trial row")
def trial_row(params: Params, ctx: JobContext, fail: str = "", warn_every: int = 0, seconds: float = 0.0) -> Table:
    """The results row of sweep item ``seed``, standing for the trial file ``trial_<seed>.c3d``: fails on
    the seeds listed in ``fail`` (naming the file), warns on every ``warn_every``-th seed, and takes
    ``seconds`` (returning early when the run is cancelled)."""
    k = int(params["seed"])
    trial = f"trial_{k:02d}.c3d"
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds and not ctx.cancelled:
        time.sleep(0.005)
    if warn_every and k % warn_every == 0:
        warnings.warn(f"{trial}: 3 frames repaired", UserWarning)
    if str(k) in fail.split(","):
        raise ValueError(f"{trial}: not a C3D file")
    return Table([{"trial": trial, "seed": k, "source": trial}])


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


# ---- the aggregated state and the batched stream (issue 29) -------------------------------------
def batches_of(client, run_id: str) -> list[dict]:
    """The messages of the batched event stream, up to the one with ``run-finished``."""
    with client.websocket_connect(f"{WS}/api/runs/{run_id}/events?batch=1&token={TOKEN}") as ws:
        out = []
        while not out or not any(e["kind"] == "run-finished" for e in out[-1]["events"]):
            out.append(ws.receive_json())
    return out


def sweep_rows(n: int, fail: str = "", warn_every: int = 0, seconds: float = 0.0) -> dict:
    g = Graph("rows")
    g.add("mocapflow.sweep", "sweep", {"values": f"seed=0:{n}"})
    g.add("tests.batch.row", "rows", {"fail": fail, "warn_every": warn_every, "seconds": seconds})
    g.add("mocapflow.sink.table", "table", {"path": ""})
    g.connect("sweep.out", "rows.params")
    g.connect("rows.out", "table.rows")
    return json.loads(dumps(g))


def test_the_batched_stream_carries_the_state_and_the_notes_and_the_counts_add_up(client):
    run_id = start(client, sweep_rows(300, fail="7,23", warn_every=100))
    batches = batches_of(client, run_id)
    events = [e for b in batches for e in b["events"]]
    assert [e["kind"] for e in events if e["node"] is None][0] == "run-started"
    assert {e["kind"] for e in events} == {"run-started", "items", "failed", "log", "run-finished"}  # notes only
    failed = [(e["node"], e["item"], e["data"]["error"]) for e in events if e["kind"] == "failed"]
    assert failed == [("rows", 7, "ValueError: trial_07.c3d: not a C3D file"),
                      ("rows", 23, "ValueError: trial_23.c3d: not a C3D file")]
    warned = [(e["item"], e["data"]["category"], e["data"]["message"]) for e in events if e["kind"] == "log"]
    assert warned == [(k, "UserWarning", f"trial_{k:02d}.c3d: 3 frames repaired") for k in (0, 100, 200)]
    # the last state, as the messages' node updates leave it, is the whole run's: every item through
    nodes: dict = {}
    for b in batches:
        nodes.update(b["state"]["nodes"])
    last = batches[-1]["state"]
    assert (last["status"], last["items"], last["total"], last["through"]) == ("failed", 300, 300, 300)
    assert nodes["rows"]["counts"] == {"queued": 0, "started": 0, "finished": 298, "cached": 0, "failed": 2,
                                       "skipped": 0, "cancelled": 0}
    assert nodes["rows"]["warnings"] == 3 and nodes["table"]["counts"]["skipped"] == 2
    assert nodes["table"]["once"] == "finished" and nodes["sweep"]["counts"]["finished"] == 300
    # the same as the engine's events say, counted one by one
    full = client.get(f"/api/runs/{run_id}", headers=AUTH).json()
    assert full["state"]["nodes"] == nodes and full["event_count"] == len(full["events"]) > len(batches)
    light = client.get(f"/api/runs/{run_id}", params={"events": "false"}, headers=AUTH).json()
    assert "events" not in light and light["state"] == full["state"] and light["notes"] == full["notes"]
    for node, tally in nodes.items():
        for kind in ("finished", "failed", "skipped"):
            assert tally["counts"][kind] == sum(e["kind"] == kind and e["node"] == node and e["item"] is not None
                                                for e in full["events"]), (node, kind)
    # a late batched stream gets the whole state in its first message
    late = batches_of(client, run_id)
    assert len(late) == 1 and late[0]["state"]["nodes"] == nodes and late[0]["events"] == full["notes"]
    # the rows finished are the table's, each with the trial it came from
    rows = client.get(f"/api/runs/{run_id}/preview", params={"output": "table.result"}, headers=AUTH).json()["rows"]
    assert len(rows) == 298 and {r["trial"] for r in rows} == {f"trial_{k:02d}.c3d" for k in range(300)} - {
        "trial_07.c3d", "trial_23.c3d"}


def test_a_long_run_keeps_its_notes_and_state_not_every_event(client, monkeypatch):
    from mocapflow.server import runs

    monkeypatch.setattr(runs, "MAX_EVENTS", 200)
    monkeypatch.setattr(runs, "MAX_NOTES", 5)
    run_id = start(client, sweep_rows(400, fail="3", warn_every=10))
    batches_of(client, run_id)
    full = client.get(f"/api/runs/{run_id}", headers=AUTH).json()
    assert full["event_count"] > 2000  # about 8 per item
    notes = [e["kind"] for e in full["notes"]]
    # the run's own notes always; of the 41 failures and warnings, the first 5, the rest counted
    assert notes.count("run-started") == notes.count("run-finished") == 1 and notes.count("items") == 2
    assert notes.count("failed") + notes.count("log") == 5 and full["state"]["notes_dropped"] == 36
    assert len(full["events"]) == 200 + 1 + 1  # the first 200, then the final items and run-finished
    assert full["state"]["nodes"]["rows"]["warnings"] == 40 and full["state"]["through"] == 400


def test_the_results_of_a_cancelled_run_serve_the_rows_kept_and_each_item(client):
    run_id = start(client, sweep_rows(400, seconds=0.02))
    deadline = time.monotonic() + 60
    while client.get(f"/api/runs/{run_id}", headers=AUTH).json()["state"]["nodes"].get("table", {}).get(
            "counts", {}).get("finished", 0) < 5:
        assert time.monotonic() < deadline
        time.sleep(0.01)
    client.post(f"/api/runs/{run_id}/cancel", headers=AUTH)
    batches = batches_of(client, run_id)
    state = batches[-1]["state"]
    assert state["status"] == "cancelled"
    results = client.get(f"/api/runs/{run_id}/results", headers=AUTH).json()
    assert results["status"] == "cancelled" and results["per_item"]["rows.out"] is True
    assert results["per_item"]["sweep.out"] is True and results["items"] == state["items"], (results["items"], state)
    rows = client.get(f"/api/runs/{run_id}/preview", params={"output": "table.result"}, headers=AUTH).json()
    kept = client.get(f"/api/runs/{run_id}", headers=AUTH).json()["state"]["nodes"]["table"]["counts"]["finished"]
    assert rows["kind"] == "table" and len(rows["rows"]) == kept >= 5, (len(rows["rows"]), kept)
    assert [r["trial"] for r in rows["rows"]] == [f"trial_{k:02d}.c3d" for k in range(kept)]


def test_an_item_preview_says_which_item_of_how_many_and_its_file(client):
    g = Graph("trials")
    g.add("mocapflow.sweep", "sweep", {"values": "seed=0:5"})
    g.add("tests.batch.row", "rows")
    g.connect("sweep.out", "rows.params")
    run_id = start(client, json.loads(dumps(g)))
    events_of(client, run_id)
    p = client.get(f"/api/runs/{run_id}/preview", params={"output": "rows.out", "item": 3}, headers=AUTH).json()
    assert (p["kind"], p["item"], p["items"], p["source"]) == ("table", 3, 5, "trial_03.c3d")
    assert p["rows"] == [{"trial": "trial_03.c3d", "seed": 3, "source": "trial_03.c3d"}]
    refused(client.get(f"/api/runs/{run_id}/preview", params={"output": "rows.out", "item": 5}, headers=AUTH), 404)

"""The workbench HTTP API (docs/web-api.md) through FastAPI's TestClient: catalog, graphs, runs, previews, security."""

from __future__ import annotations

import json
import time
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

warnings.filterwarnings("ignore", message=".*httpx.*")
from starlette.testclient import TestClient  # noqa: E402
from starlette.websockets import WebSocketDisconnect  # noqa: E402

from mocapflow.flow import Graph, JobContext, dumps, is_assignable, node, type_from_name  # noqa: E402
from mocapflow.flow.fileformat import from_dict  # noqa: E402
from mocapflow.server import create_app  # noqa: E402
from mocapflow.server.workspace import populate  # noqa: E402

TOKEN = "test-token-123456"
PORT = 8765
BASE = f"http://127.0.0.1:{PORT}"
WS = f"ws://127.0.0.1:{PORT}"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@node("tests.server.wait", category="test", title="Wait")
def wait(ctx: JobContext, seconds: float = 10.0) -> float:
    """Waits until ``seconds`` have passed or the run is cancelled."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds and not ctx.cancelled:
        time.sleep(0.01)
    return seconds


@pytest.fixture
def workspace(tmp_path, monkeypatch) -> Path:
    root = tmp_path / "ws"
    root.mkdir()
    populate(root)
    monkeypatch.chdir(root)  # graphs write their relative result files here
    return root


def make_client(workspace: Path, **options) -> TestClient:
    return TestClient(create_app(workspace, TOKEN, "127.0.0.1", PORT, **options), base_url=BASE)


@pytest.fixture
def client(workspace) -> TestClient:
    with make_client(workspace) as c:
        yield c


def refused(response, status: int) -> dict:
    """Assert an error response: the status, a one-line message, never a 500."""
    assert response.status_code == status, (response.status_code, response.text)
    body = response.json()
    assert isinstance(body["error"], str) and body["error"] and "\n" not in body["error"]
    return body


def knee_graph(frames: int = 200) -> dict:
    """A small graph with a Motion, a QuaternionChannel and a Table among its unconnected outputs."""
    g = Graph("knee")
    g.add("mocapflow.synthetic.knee", "knee", {"frames": frames})
    g.add("mocapflow.select.frames", "sel")
    g.add("mocapflow.convert.joint_channel", "chan", {"joint": "knee"})
    g.add("mocapflow.noise.euler", "noisy", {"sigma_deg": 1.0})
    g.add("mocapflow.measure.distance", "dist", {"label": "noise"})
    for dst in ("sel.motion", "chan.motion", "noisy.motion", "dist.reference"):
        g.connect("knee.out", dst)
    g.connect("noisy.out", "dist.estimate")
    return json.loads(dumps(g))


def grouped_graph() -> dict:
    """The knee graph with the noise node inside a group exposing its output as ``noisy``."""
    g = from_dict(knee_graph())
    g.group(["noisy"], id="grp")
    return json.loads(dumps(g))


def wait_graph(seconds: float = 10.0) -> dict:
    g = Graph("wait")
    g.add("tests.server.wait", "w", {"seconds": seconds})
    return json.loads(dumps(g))


def events_of(client: TestClient, run_id: str) -> list[dict]:
    with client.websocket_connect(f"{WS}/api/runs/{run_id}/events?token={TOKEN}") as ws:
        events = []
        while not events or events[-1]["kind"] != "run-finished":
            events.append(ws.receive_json())
    return events


def start(client: TestClient, doc: dict) -> str:
    r = client.post("/api/runs", json={"graph": doc, "executor": "threads"}, headers=AUTH)
    assert r.status_code == 200, r.text
    return r.json()["run_id"]


# ---- catalog and types --------------------------------------------------------------------------
def test_catalog_lists_nodes_types_and_categories(client):
    body = client.get("/api/catalog", headers=AUTH).json()
    nodes = {n["id"]: n for n in body["nodes"]}
    knee = nodes["mocapflow.synthetic.knee"]
    assert knee["kind"] == "function" and knee["outputs"][0]["type"] == "mocapflow.Motion"
    assert {s["name"]: s["kind"] for s in knee["settings"]}["frames"] == "int"
    assert {"name": "mocapflow.QuaternionChannel", "parent": "mocapflow.Channel"}.items() <= \
        next(t for t in body["types"] if t["name"] == "mocapflow.QuaternionChannel").items()
    assert "sources" in body["categories"] and body["categories"] == sorted(body["categories"])


def test_assignable_pairs_agree_with_is_assignable(client):
    pairs = client.get("/api/types/assignable", headers=AUTH).json()["pairs"]
    assert "mocapflow.Motion" in pairs["mocapflow.Motion"]
    assert "mocapflow.Motion" not in pairs["mocapflow.Table"]
    names = list(pairs)
    for src in names:
        for dst in names:
            assert (dst in pairs[src]) == is_assignable(type_from_name(src), type_from_name(dst)), (src, dst)
    ask = client.post("/api/types/assignable", json={"src": "mocapflow.QuaternionChannel",
                                                     "dst": "mocapflow.Channel | None"}, headers=AUTH)
    assert ask.json() == {"ok": True}
    assert client.post("/api/types/assignable", json={"src": "mocapflow.Table", "dst": "mocapflow.Motion"},
                       headers=AUTH).json() == {"ok": False}
    refused(client.post("/api/types/assignable", json={"src": "no.Such", "dst": "Any"}, headers=AUTH), 400)
    refused(client.post("/api/types/assignable", json={"src": 3}, headers=AUTH), 400)


# ---- graphs --------------------------------------------------------------------------------------
def test_graphs_list_and_get_the_exact_file(client, workspace):
    listed = {g["path"]: g for g in client.get("/api/graphs", headers=AUTH).json()["graphs"]}
    assert "graphs/table2_compression.json" in listed and listed["graphs/table2_compression.json"]["name"]
    (workspace / "data" / "other.json").write_text('{"not": "a graph"}')
    assert "data/other.json" not in {g["path"] for g in client.get("/api/graphs", headers=AUTH).json()["graphs"]}
    r = client.get("/api/graphs/graphs/table2_compression.json", headers=AUTH)
    assert r.status_code == 200 and r.content == (workspace / "graphs/table2_compression.json").read_bytes()
    refused(client.get("/api/graphs/graphs/missing.json", headers=AUTH), 404)
    refused(client.get("/api/graphs/data/other.json", headers=AUTH), 400)


def test_put_saves_canonical_text_atomically(client, workspace):
    doc = json.loads((workspace / "graphs/table2_compression.json").read_text())
    doc["name"] = "renamed"
    doc["nodes"]["joint"]["ui"] = {"pos": [10, 20]}
    messy = json.dumps(doc)  # not canonical: no indent, unsorted keys kept as given
    r = client.put("/api/graphs/graphs/sub/new.json", content=messy, headers=AUTH)
    assert r.status_code == 200 and r.json() == {"path": "graphs/sub/new.json", "problems": []}
    text = (workspace / "graphs/sub/new.json").read_text()
    assert text == dumps(from_dict(doc, validate=False)) and text != messy
    assert json.loads(text)["nodes"]["joint"]["ui"] == {"pos": [10, 20]}
    assert [p.name for p in (workspace / "graphs/sub").iterdir()] == ["new.json"]  # no temporary file left
    assert client.get("/api/graphs/graphs/sub/new.json", headers=AUTH).text == text
    refused(client.put("/api/graphs/graphs/new.txt", json=doc, headers=AUTH), 400)


def test_unknown_node_type_is_kept_as_a_placeholder(client, workspace):
    doc = knee_graph()
    doc["nodes"]["plug"] = {"type": "someplugin.filter", "type_version": 3, "origin": "someplugin",
                            "settings": {"gain": 2.5}, "ui": {"pos": [1, 2]}}
    doc["edges"].append({"from": {"node": "knee", "pin": "out"}, "to": {"node": "plug", "pin": "x"}})
    r = client.put("/api/graphs/graphs/plug.json", json=doc, headers=AUTH)
    assert r.status_code == 200
    assert [(p["node"], "unknown node type" in p["message"]) for p in r.json()["problems"]] == [("plug", True)]
    saved = json.loads(client.get("/api/graphs/graphs/plug.json", headers=AUTH).text)
    assert saved["nodes"]["plug"] == doc["nodes"]["plug"]
    assert {"from": {"node": "knee", "pin": "out"}, "to": {"node": "plug", "pin": "x"}} in saved["edges"]
    again = client.put("/api/graphs/graphs/plug.json", json=saved, headers=AUTH)
    assert again.status_code == 200 and (workspace / "graphs/plug.json").read_text() == dumps(from_dict(saved, validate=False))
    body = refused(client.post("/api/runs", json={"graph": saved}, headers=AUTH), 400)
    assert any(p["node"] == "plug" and "unknown node type" in p["message"] for p in body["problems"])


def test_validate_lists_problems_per_node_and_pin(client):
    doc = knee_graph()
    assert client.post("/api/graphs/validate", json=doc, headers=AUTH).json() == {"problems": []}
    doc["edges"].append({"from": {"node": "knee", "pin": "nope"}, "to": {"node": "noisy", "pin": "params"}})
    doc["nodes"]["knee"]["settings"]["frames"] = "many"
    problems = client.post("/api/graphs/validate", json=doc, headers=AUTH).json()["problems"]
    assert {(p["node"], p["pin"]) for p in problems} >= {("knee", "nope"), ("knee", "frames")}
    refused(client.post("/api/graphs/validate", json={"format": "something else"}, headers=AUTH), 400)
    refused(client.post("/api/graphs/validate", json={"format": "mocapflow-graph", "version": 99}, headers=AUTH), 400)
    refused(client.post("/api/graphs/validate", json=[1, 2], headers=AUTH), 400)


@pytest.mark.parametrize("doc", [
    {"format": "mocapflow-graph", "version": 1, "nodes": []},
    {"format": "mocapflow-graph", "version": 1, "nodes": {"g": {"group": {"nodes": {}, "inputs": [1]}}}},
    {"format": "mocapflow-graph", "version": 1, "nodes": {"a": {"type": "mocapflow.synthetic.knee",
                                                                 "settings": [1]}}},
    {"format": "mocapflow-graph", "version": 1, "edges": [{"from": 1, "to": None}]},
    {"format": "mocapflow-graph", "version": "one"},
])
def test_malformed_graph_documents_are_400(client, doc):
    refused(client.post("/api/graphs/validate", json=doc, headers=AUTH), 400)
    refused(client.put("/api/graphs/graphs/bad.json", json=doc, headers=AUTH), 400)
    refused(client.post("/api/runs", json={"graph": doc}, headers=AUTH), 400)


# ---- runs ----------------------------------------------------------------------------------------
def test_run_events_results_and_previews(client):
    run_id = start(client, knee_graph(frames=300))
    events = events_of(client, run_id)
    assert events[0]["kind"] == "run-started" and events[-1]["kind"] == "run-finished"
    assert events[-1]["data"] == {"status": "finished", "collected": {},
                                  "items": {"total": 0, "done": 0, "failed": 0, "skipped": 0, "cancelled": 0}}
    assert {e["node"] for e in events if e["kind"] in ("finished", "cached")} == {"knee", "sel", "chan", "noisy",
                                                                                   "dist"}
    assert events_of(client, run_id) == events  # a late joiner gets every event
    status = client.get(f"/api/runs/{run_id}", headers=AUTH).json()
    assert status["status"] == "finished" and status["events"] == events

    results = client.get(f"/api/runs/{run_id}/results", headers=AUTH).json()
    outputs = results["outputs"]
    assert outputs["sel.out"]["type"] == "mocapflow.Motion" and outputs["dist.out"]["type"] == "mocapflow.Table"
    assert outputs["chan.out"]["type"] == "mocapflow.QuaternionChannel" and results["failures"] == []

    motion = client.get(f"/api/runs/{run_id}/preview", params={"output": "sel.out", "max_points": 100},
                        headers=AUTH).json()
    assert motion["kind"] == "motion" and motion["frames"] == 300 and motion["joints"] == ["knee"]
    assert motion["orders"] == ["ZXY"] and len(motion["t"]) == 100 and motion["t"][0] == 0.0
    flexion = [zxy[0] for zxy in motion["euler_deg"]["knee"]]
    assert len(flexion) == 100 and 0 < min(flexion) < 10 and 50 < max(flexion) < 70  # degrees, ZXY order
    assert len(motion["positions"]) == 100 and len(motion["positions"][0]) == 1 and len(motion["positions"][0][0]) == 3

    chan = client.get(f"/api/runs/{run_id}/preview", params={"output": "chan.out"}, headers=AUTH).json()
    assert chan["kind"] == "channels" and chan["unit"] == "deg" and len(chan["t"]) == 300
    assert len(chan["series"]) == 3 and all(len(v) == 300 for v in chan["series"].values())

    table = client.get(f"/api/runs/{run_id}/preview", params={"output": "dist.out"}, headers=AUTH).json()
    assert table["kind"] == "table" and table["rows"] and list(table["rows"][0]) == table["columns"]

    consumed = client.get(f"/api/runs/{run_id}/preview", params={"output": "knee.out", "max_points": 100},
                          headers=AUTH).json()  # an output another node consumes: recomputed from the cache
    assert consumed["kind"] == "motion" and consumed["euler_deg"] == motion["euler_deg"]
    noisy = client.get(f"/api/runs/{run_id}/preview", params={"output": "noisy.out", "max_points": 100},
                       headers=AUTH).json()
    assert noisy["kind"] == "motion" and noisy["euler_deg"] != motion["euler_deg"]
    refused(client.get(f"/api/runs/{run_id}/preview", params={"output": "knee.nope"}, headers=AUTH), 404)
    refused(client.get(f"/api/runs/{run_id}/preview", params={"output": "nope.out"}, headers=AUTH), 404)
    refused(client.get(f"/api/runs/{run_id}/preview", params={"output": "sel.out", "max_points": 1},
                       headers=AUTH), 400)
    refused(client.get(f"/api/runs/{run_id}/preview", params={"output": "sel.out", "max_points": "x"},
                       headers=AUTH), 400)
    refused(client.get("/api/runs/ffffffffffff/results", headers=AUTH), 404)


def test_previews_through_groups(client):
    doc = grouped_graph()
    (exposed,) = doc["nodes"]["grp"]["group"]["outputs"]
    run_id = start(client, doc)
    assert events_of(client, run_id)[-1]["data"]["status"] == "finished"
    via_group = client.get(f"/api/runs/{run_id}/preview", params={"output": f"grp.{exposed}"}, headers=AUTH)
    inner = client.get(f"/api/runs/{run_id}/preview", params={"output": "grp/noisy.out"}, headers=AUTH)
    assert via_group.status_code == 200 and via_group.json() == inner.json() and inner.json()["kind"] == "motion"
    refused(client.get(f"/api/runs/{run_id}/preview", params={"output": "grp.nope"}, headers=AUTH), 404)


def test_example_graph_runs_with_a_table_result(client, workspace):
    doc = json.loads((workspace / "graphs/table2_compression.json").read_text())
    run_id = start(client, doc)
    assert events_of(client, run_id)[-1]["data"]["status"] == "finished"
    table = client.get(f"/api/runs/{run_id}/preview", params={"output": "table.result"}, headers=AUTH).json()
    assert table["kind"] == "table" and "method" in table["columns"] and len(table["rows"]) >= 3
    assert (workspace / "table2.csv").is_file()  # relative result paths land in the workspace


def test_cancel_and_the_limit_on_concurrent_runs(workspace):
    with make_client(workspace, max_runs=1) as client:
        run_id = start(client, wait_graph(30))
        body = refused(client.post("/api/runs", json={"graph": wait_graph(1)}, headers=AUTH), 429)
        assert "at most 1" in body["error"]
        refused(client.get(f"/api/runs/{run_id}/results", headers=AUTH), 409)
        t0 = time.monotonic()
        assert client.post(f"/api/runs/{run_id}/cancel", headers=AUTH).json() == {"ok": True}
        events = events_of(client, run_id)
        assert events[-1]["data"]["status"] == "cancelled" and time.monotonic() - t0 < 5
        assert client.get(f"/api/runs/{run_id}", headers=AUTH).json()["status"] == "cancelled"
        start(client, wait_graph(0.01))  # a slot is free again
        refused(client.post("/api/runs/ffffffffffff/cancel", headers=AUTH), 404)


def test_run_refusals(client):
    doc = knee_graph()
    doc["nodes"]["knee"]["settings"]["frames"] = "lots"
    body = refused(client.post("/api/runs", json={"graph": doc}, headers=AUTH), 400)
    assert [(p["node"], p["pin"]) for p in body["problems"]] == [("knee", "frames")]
    doc["nodes"]["knee"]["settings"]["frames"] = 3  # below the minimum 16
    refused(client.post("/api/runs", json={"graph": doc}, headers=AUTH), 400)
    refused(client.post("/api/runs", json={"graph": knee_graph(), "executor": "rockets"}, headers=AUTH), 400)
    refused(client.post("/api/runs", json={"executor": "threads"}, headers=AUTH), 400)
    refused(client.post("/api/runs", json={"graph": "x"}, headers=AUTH), 400)


# ---- files ---------------------------------------------------------------------------------------
def test_file_browser(client, workspace):
    root = client.get("/api/files", headers=AUTH).json()
    assert root["path"] == ""
    assert {e["name"]: e["dir"] for e in root["entries"]} == {"data": True, "graphs": True}
    data = client.get("/api/files", params={"path": "data"}, headers=AUTH).json()
    assert data["entries"] == [{"name": "README.md", "path": "data/README.md", "dir": False,
                                "size": (workspace / "data/README.md").stat().st_size, "origin": "workspace"}]
    refused(client.get("/api/files", params={"path": "nowhere"}, headers=AUTH), 404)


# ---- security ------------------------------------------------------------------------------------
def test_token_is_required(client):
    refused(client.get("/api/catalog"), 401)
    refused(client.get("/api/catalog", headers={"Authorization": "Bearer wrong"}), 401)
    refused(client.get("/api/catalog", params={"token": "wrong"}), 401)
    refused(client.put("/api/graphs/graphs/x.json", json=knee_graph()), 401)
    assert client.get("/api/catalog", params={"token": TOKEN}).status_code == 200
    assert client.get("/").status_code == 200  # the editor page itself holds no data


def test_host_and_origin_are_checked(client):
    refused(client.get("/api/catalog", headers={**AUTH, "Host": "evil.example:8765"}), 403)
    refused(client.get("/api/catalog", headers={**AUTH, "Host": "127.0.0.1:9999"}), 403)
    refused(client.get("/", headers={"Host": "rebind.example"}), 403)
    refused(client.get("/api/catalog", headers={**AUTH, "Origin": "http://evil.example"}), 403)
    refused(client.get("/api/catalog", headers={**AUTH, "Origin": "null"}), 403)
    for origin in (BASE, f"http://localhost:{PORT}"):
        assert client.get("/api/catalog", headers={**AUTH, "Origin": origin}).status_code == 200
    assert client.get("/api/catalog", headers={**AUTH, "Host": f"localhost:{PORT}"}).status_code == 200


def test_websocket_checks(client):
    run_id = start(client, wait_graph(0.01))
    for url, headers in [(f"{WS}/api/runs/{run_id}/events", {}),
                         (f"{WS}/api/runs/{run_id}/events?token=wrong", {}),
                         (f"{WS}/api/runs/{run_id}/events?token={TOKEN}", {"Origin": "http://evil.example"}),
                         (f"ws://evil.example:{PORT}/api/runs/{run_id}/events?token={TOKEN}", {})]:
        with pytest.raises(WebSocketDisconnect) as info:
            with client.websocket_connect(url, headers=headers) as ws:
                ws.receive_json()
        assert info.value.code == 1008
    with pytest.raises(WebSocketDisconnect) as info:
        with client.websocket_connect(f"{WS}/api/runs/ffffffffffff/events?token={TOKEN}") as ws:
            ws.receive_json()
    assert info.value.code == 4404


@pytest.fixture
def outside(tmp_path) -> Path:
    """A folder beside the workspace with a graph file in it, and a link to it from the workspace."""
    out = tmp_path / "outside"
    out.mkdir()
    (out / "secret.json").write_text(dumps(Graph("secret")))
    (tmp_path / "ws" / "graphs" / "link").symlink_to(out, target_is_directory=True)
    (tmp_path / "ws" / "graphs" / "file-link.json").symlink_to(out / "secret.json")
    return out


@pytest.mark.parametrize("path", ["%2e%2e/outside/secret.json", "graphs/%2e%2e/%2e%2e/outside/secret.json",
                                  "%2Ftmp%2Fsecret.json", "/etc/passwd.json", "graphs/link/secret.json",
                                  "graphs/file-link.json", "graphs%5c..%5c..%5coutside%5csecret.json"])
def test_paths_cannot_leave_the_workspace(client, outside, path):
    before = sorted(p.name for p in outside.iterdir())
    r = client.get(f"/api/graphs/{path}", headers=AUTH)
    assert r.status_code in (403, 404), r.text
    refused(r, r.status_code)
    doc = json.loads(dumps(Graph("overwritten")))
    r = client.put(f"/api/graphs/{path}", json=doc, headers=AUTH)
    assert r.status_code in (403, 404), r.text
    assert sorted(p.name for p in outside.iterdir()) == before
    assert json.loads((outside / "secret.json").read_text())["name"] == "secret"


def test_file_browser_stays_in_the_workspace(client, outside):
    for path in ("..", "../outside", "/", "/etc", "graphs/link", "graphs/../.."):
        r = client.get("/api/files", params={"path": path}, headers=AUTH)
        assert r.status_code in (403, 404), (path, r.text)
        refused(r, r.status_code)
    names = {e["name"] for e in client.get("/api/files", params={"path": "graphs"}, headers=AUTH).json()["entries"]}
    assert "link" not in names and "file-link.json" not in names and "table1_denoising.json" in names
    assert all("secret" not in g["path"] for g in client.get("/api/graphs", headers=AUTH).json()["graphs"])


def test_odd_files_are_refused_or_skipped(client, workspace):
    (workspace / "graphs" / "broken.json").symlink_to(workspace / "nowhere.json")
    (workspace / "graphs" / "loop.json").symlink_to(workspace / "graphs" / "loop.json")
    names = {e["name"] for e in client.get("/api/files", params={"path": "graphs"}, headers=AUTH).json()["entries"]}
    assert "broken.json" not in names and "loop.json" not in names
    assert client.get("/api/graphs", headers=AUTH).status_code == 200
    assert client.get("/api/graphs/graphs/loop.json", headers=AUTH).status_code in (403, 404)
    refused(client.put("/api/graphs/data/README.md/x.json", json=knee_graph(), headers=AUTH), 409)
    refused(client.put("/api/graphs/graphs", json=knee_graph(), headers=AUTH), 400)


def test_body_limits_and_malformed_json(client, workspace):
    big = b'{"x": "' + b"a" * (11 * 1024 * 1024) + b'"}'
    refused(client.put("/api/graphs/graphs/big.json", content=big, headers=AUTH), 413)

    def chunks():
        for _ in range(11):
            yield b"a" * (1024 * 1024)

    refused(client.put("/api/graphs/graphs/big.json", content=chunks(), headers=AUTH), 413)
    assert not (workspace / "graphs/big.json").exists()
    refused(client.put("/api/graphs/graphs/x.json", content=b"{not json", headers=AUTH), 400)
    refused(client.post("/api/runs", content=b"\xff\xfe", headers=AUTH), 400)
    refused(client.post("/api/graphs/validate", content=b"", headers=AUTH), 400)


def _nested(depth: int) -> bytes:
    return b"[" * depth + b"]" * depth


def test_deeply_nested_json_is_400_everywhere(client):
    """A body nested 10^5 deep (a RecursionError in Python's parser) or just past MAX_DEPTH is a 400."""
    from mocapflow.server.security import MAX_DEPTH

    for depth in (10 ** 5, MAX_DEPTH + 1):
        body = _nested(depth)
        graph_body = b'{"format": "mocapflow-graph", "version": 1, "annotations": ' + body + b"}"
        for response in (client.post("/api/graphs/validate", content=graph_body, headers=AUTH),
                         client.put("/api/graphs/graphs/deep.json", content=graph_body, headers=AUTH),
                         client.post("/api/runs", content=b'{"graph": ' + graph_body + b"}", headers=AUTH),
                         client.post("/api/types/assignable", content=body, headers=AUTH)):
            assert f"nested deeper than {MAX_DEPTH} levels" in refused(response, 400)["error"]
    # as deep as allowed: a graph whose annotation nests to the limit is saved and opened again
    doc = knee_graph()
    doc["annotations"] = [{"text": "deep", "ui": json.loads(_nested(MAX_DEPTH - 4))}]
    assert client.put("/api/graphs/graphs/deep.json", json=doc, headers=AUTH).status_code == 200
    assert client.get("/api/graphs/graphs/deep.json", headers=AUTH).json()["annotations"][0]["text"] == "deep"


def test_a_bad_json_file_does_not_hide_the_other_graphs(client, workspace):
    before = {g["path"] for g in client.get("/api/graphs", headers=AUTH).json()["graphs"]}
    (workspace / "graphs" / "deep.json").write_bytes(_nested(10 ** 5))
    (workspace / "graphs" / "broken.json").write_text('{"format": "mocapflow-graph", ')
    (workspace / "data" / "other.json").write_text('{"not": "a graph"}')
    r = client.get("/api/graphs", headers=AUTH)
    assert r.status_code == 200
    assert {g["path"] for g in r.json()["graphs"]} == before and len(before) >= 3
    skipped = {s["path"]: s["reason"] for s in r.json()["skipped"]}
    assert set(skipped) == {"graphs/deep.json", "graphs/broken.json"}
    assert "nested deeper than 100 levels" in skipped["graphs/deep.json"]
    assert skipped["graphs/broken.json"].startswith("malformed JSON")
    refused(client.get("/api/graphs/graphs/deep.json", headers=AUTH), 400)


def _points_graph(n: int) -> dict:
    """The knee graph with one annotation holding ``n`` points: about 23 bytes a point sent compact,
    66 saved (indented)."""
    doc = knee_graph()
    doc["annotations"] = [{"text": "trace", "ui": {"points": [[i, i + 0.5] for i in range(n)]}}]
    return doc


def test_what_is_saved_can_be_opened_again(client, workspace):
    from mocapflow.server.security import MAX_BODY

    big = json.dumps(_points_graph(400_000), separators=(",", ":")).encode()
    assert len(big) < MAX_BODY < len(dumps(from_dict(json.loads(big), validate=False)).encode())
    r = client.put("/api/graphs/graphs/big.json", content=big, headers=AUTH)
    assert "above the 10.0 MiB a graph file may have; nothing was written" in refused(r, 413)["error"]
    assert not (workspace / "graphs" / "big.json").exists()
    assert not [p for p in (workspace / "graphs").iterdir() if p.name.startswith(".")]  # no temporary left
    fits = _points_graph(100_000)
    assert client.put("/api/graphs/graphs/fits.json", json=fits, headers=AUTH).status_code == 200
    assert (workspace / "graphs" / "fits.json").stat().st_size <= MAX_BODY
    assert client.get("/api/graphs/graphs/fits.json", headers=AUTH).json()["annotations"] == fits["annotations"]
    assert "graphs/fits.json" in {g["path"] for g in client.get("/api/graphs", headers=AUTH).json()["graphs"]}
    # a graph file made too large by other means is listed as skipped and refused with 413, not hidden
    (workspace / "graphs" / "huge.json").write_bytes(b" " * (MAX_BODY + 1) + b"{}")
    skipped = {s["path"]: s["reason"] for s in client.get("/api/graphs", headers=AUTH).json()["skipped"]}
    assert skipped["graphs/huge.json"] == "10.0 MiB, above the 10.0 MiB a graph file may have"
    refused(client.get("/api/graphs/graphs/huge.json", headers=AUTH), 413)


def test_the_catalog_answers_while_a_body_is_being_parsed(client, monkeypatch):
    """Graph bodies are parsed in worker threads: the catalog answers while a validation is held inside
    the parser (waiting for states: the parser waits until the catalog has answered)."""
    import threading

    from mocapflow.server import api_graphs

    parsing, answered = threading.Event(), threading.Event()
    real = api_graphs.parse_graph

    def held_parse(doc):
        parsing.set()
        assert answered.wait(60), "the catalog did not answer while a body was parsed"
        return real(doc)

    monkeypatch.setattr(api_graphs, "parse_graph", held_parse)
    out = {}
    t = threading.Thread(target=lambda: out.update(
        r=client.post("/api/graphs/validate", json=knee_graph(), headers=AUTH)))
    t.start()
    assert parsing.wait(60)
    assert client.get("/api/catalog", headers=AUTH).status_code == 200
    answered.set()
    t.join(60)
    assert out["r"].status_code == 200 and out["r"].json() == {"problems": []}


def test_unknown_routes_and_methods_are_json_4xx(client):
    refused(client.get("/api/nothing", headers=AUTH), 404)
    refused(client.delete("/api/catalog", headers=AUTH), 405)


def test_editor_files_or_the_not_built_page(client, tmp_path, monkeypatch):
    from mocapflow.server import static

    monkeypatch.setattr(static, "STATIC", tmp_path / "static")
    page = client.get("/")
    assert page.status_code == 200 and "not built" in page.text and "npm run build" in page.text
    refused(client.get("/assets/index.js"), 404)
    (tmp_path / "static" / "assets").mkdir(parents=True)
    (tmp_path / "static" / "index.html").write_text("<!doctype html><title>editor</title>")
    (tmp_path / "static" / "assets" / "index.js").write_text("console.log(1)")
    (tmp_path / "secret.txt").write_text("secret")
    page = client.get("/", params={"token": TOKEN})
    assert page.status_code == 200 and "editor" in page.text and page.headers["content-type"].startswith("text/html")
    script = client.get("/assets/index.js")
    assert script.status_code == 200 and "javascript" in script.headers["content-type"]
    assert client.get("/%2e%2e/secret.txt").status_code in (403, 404)
    refused(client.get("/assets/missing.js"), 404)


# ---- fuzz: no document makes the server fail -------------------------------------------------------
_scalars = st.none() | st.booleans() | st.integers(-3, 10**6) | st.floats() | st.text(max_size=8)
_json = st.recursive(_scalars, lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner,
                                                                                           max_size=3), max_leaves=8)
_ids = st.sampled_from(["knee", "sel", "g", "x/y", "", "a.b"])
_ref = st.fixed_dictionaries({"node": _ids, "pin": st.sampled_from(["out", "motion", "x", ""])}) | _json
_node = st.fixed_dictionaries({"type": st.sampled_from(["mocapflow.synthetic.knee", "mocapflow.select.frames",
                                                         "nope.x"]) | _json},
                              optional={"settings": st.dictionaries(st.sampled_from(["frames", "count", "q"]), _json,
                                                                    max_size=2) | _json,
                                        "type_version": _json, "ui": _json,
                                        "group": st.fixed_dictionaries({}, optional={"nodes": _json, "inputs": _json,
                                                                                     "outputs": _json})})
_doc = st.fixed_dictionaries({"format": st.just("mocapflow-graph"), "version": st.just(1) | _json},
                             optional={"nodes": st.dictionaries(_ids, _node, max_size=3) | _json,
                                       "edges": st.lists(st.fixed_dictionaries({"from": _ref, "to": _ref}) | _json,
                                                         max_size=3) | _json,
                                       "annotations": _json, "name": _json})


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=_doc)
def test_no_graph_document_gives_a_500(client, doc):
    text = json.dumps(doc)  # NaN and Infinity included, as Python's json reads them
    for response in (client.post("/api/graphs/validate", content=text, headers=AUTH),
                     client.put("/api/graphs/graphs/fuzz.json", content=text, headers=AUTH),
                     client.post("/api/runs", content=f'{{"graph": {text}, "executor": "inline"}}', headers=AUTH)):
        assert response.status_code in (200, 400, 429), response.text
        if response.status_code != 200:
            refused(response, response.status_code)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(path=st.text(st.sampled_from("ab./\\:~%\x00 é") , max_size=12))
def test_no_path_gives_a_500_or_leaves_the_workspace(client, workspace, path):
    from urllib.parse import quote

    for response in (client.get("/api/files", params={"path": path}, headers=AUTH),
                     client.get(f"/api/graphs/{quote(path, safe='')}.json", headers=AUTH),
                     client.put(f"/api/graphs/{quote(path, safe='')}.json", json=wait_graph(), headers=AUTH)):
        assert response.status_code in (200, 400, 403, 404, 409), response.text
        if response.status_code != 200:
            refused(response, response.status_code)
    assert not any(p.name.endswith(".json") for p in workspace.parent.iterdir())

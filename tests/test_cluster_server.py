"""The workbench's Dask cluster: started by the first run on ``dask``, shared by the next ones, ended with the
server (``mocapflow serve``), so its start-up is paid once, not per run."""

from __future__ import annotations

import json
import time
import warnings
from pathlib import Path

import pytest

warnings.filterwarnings("ignore", message=".*httpx.*")
from starlette.testclient import TestClient  # noqa: E402

from mocapflow.flow import Graph, dumps  # noqa: E402
from mocapflow.server import create_app  # noqa: E402

TOKEN = "test-token-cluster"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def _graph(folder: Path) -> dict:
    g = Graph("walks")
    g.add("mocapflow.io.folder", "ds", {"pattern": str(folder)})
    g.add("mocapflow.select.motion", "m")
    g.add("mocapflow.sink.collect", "c")
    g.connect("ds", "m.recording")
    g.connect("m", "c.value")
    return json.loads(dumps(g))


def _finished(client: TestClient, run_id: str, timeout: float = 240.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        body = client.get(f"/api/runs/{run_id}", params={"events": "false"}, headers=AUTH).json()
        if body["status"] not in ("running", "queued"):
            return body
        time.sleep(0.1)
    raise AssertionError(f"run {run_id} did not finish in {timeout} s")


def test_dask_runs_share_the_cluster_the_first_one_started(tmp_path):
    pytest.importorskip("distributed")
    from mocapflow import samples

    app = create_app(tmp_path, TOKEN, "127.0.0.1", 8765)
    runs = app.app.state.runs
    assert not runs.cluster.started  # nothing started before a run asks for it
    doc = _graph(Path(samples.path("bvh/cmu_12_01_walk.bvh")).parent)
    with TestClient(app, base_url="http://127.0.0.1:8765") as client:
        addresses = []
        for _ in range(2):
            r = client.post("/api/runs", json={"graph": doc, "executor": "dask"}, headers=AUTH)
            assert r.status_code == 200, r.text
            body = _finished(client, r.json()["run_id"])
            assert body["status"] == "finished", body
            addresses.append(runs.cluster.client().scheduler.address)
            results = client.get(f"/api/runs/{r.json()['run_id']}/results", headers=AUTH).json()
            assert results["status"] == "finished" and results["items"] >= 2
        assert addresses[0] == addresses[1]  # one cluster for both runs
        client_of_runs = runs.cluster.client()
    assert not runs.cluster.started and client_of_runs.status == "closed"  # the server's end closed it


def test_an_unknown_executor_is_refused(tmp_path):
    with TestClient(create_app(tmp_path, TOKEN, "127.0.0.1", 8765), base_url="http://127.0.0.1:8765") as client:
        r = client.post("/api/runs", json={"graph": json.loads(dumps(Graph("empty"))), "executor": "ray"},
                        headers=AUTH)
    assert r.status_code == 400 and "dask" in r.json()["error"]

"""Plug-ins in the workbench: visualiser modules served and listed in the catalog; services started and stopped."""

from __future__ import annotations

import warnings

import pytest

warnings.filterwarnings("ignore", message=".*httpx.*")
from starlette.testclient import TestClient  # noqa: E402

from mocapflow import open_registry, plugins  # noqa: E402
from mocapflow.server import create_app  # noqa: E402

TOKEN = "plugin-test-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


class Recorder:
    """A service that notes its calls in ``log``."""

    log: list = []

    def __init__(self, workspace):
        self.workspace = workspace

    def start(self):
        Recorder.log.append(("start", self.workspace))

    def stop(self):
        Recorder.log.append(("stop", self.workspace))


def broken(workspace):
    raise RuntimeError("cannot start")


@pytest.fixture
def fake_plugin(tmp_path, monkeypatch):
    web = tmp_path / "plugin" / "web"
    web.mkdir(parents=True)
    (web / "view.js").write_text("export function render(el, preview) {}\n")
    (tmp_path / "plugin" / "secret.py").write_text("SECRET = 1\n")
    registry = open_registry()
    registry.register("visualiser", "test.view", plugins.Visualiser("test.view", ("mocapflow.Table",), web / "view.js",
                                                                      "Test view", "test-plugin"), origin="test-plugin")
    registry.register("service", "test.recorder", plugins.Service("test.recorder", Recorder, "", "test-plugin"),
                      origin="test-plugin")
    registry.register("service", "test.broken", plugins.Service("test.broken", broken, "", "test-plugin"),
                      origin="test-plugin")
    Recorder.log = []
    return registry


def test_visualisers_are_listed_and_served(fake_plugin, tmp_path):
    with TestClient(create_app(tmp_path, TOKEN, "127.0.0.1", 8765, registry=fake_plugin), base_url="http://127.0.0.1:8765") as client:
        listed = {v["name"]: v for v in client.get("/api/catalog", headers=AUTH).json()["visualisers"]}
        view = listed["test.view"]
        assert view == {"name": "test.view", "title": "Test view", "types": ["mocapflow.Table"],
                        "origin": "test-plugin", "module": "/plugins/test-plugin/view.js"}
        module = client.get(view["module"])  # an ES module import carries no token
        assert module.status_code == 200 and "javascript" in module.headers["content-type"]
        assert "render" in module.text
        for url in ("/plugins/test-plugin/%2e%2e/secret.py", "/plugins/test-plugin/nope.js", "/plugins/nobody/view.js"):
            r = client.get(url)
            assert r.status_code in (403, 404) and "SECRET" not in r.text
        assert client.get(view["module"], headers={"Host": "evil.example"}).status_code == 403


def test_services_start_and_stop_with_the_server(fake_plugin, tmp_path):
    with TestClient(create_app(tmp_path, TOKEN, "127.0.0.1", 8765, registry=fake_plugin), base_url="http://127.0.0.1:8765") as client:
        assert Recorder.log == [("start", tmp_path.resolve())]  # the broken one is logged, the server goes on
        assert client.get("/api/catalog", headers=AUTH).status_code == 200
    assert Recorder.log == [("start", tmp_path.resolve()), ("stop", tmp_path.resolve())]


def test_a_broken_plugin_is_reported_and_the_server_serves(tmp_path):
    """A real ``mocapflow serve`` with a plug-in that fails to import: it starts, lists the
    failure in the catalog, and everything else (the gait plug-in's nodes included) works."""
    import json
    import urllib.request

    from serving import served

    info = tmp_path / "site" / "broken_viz-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken_viz\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[mocapflow.plugins]\nbroken_viz = broken_viz_mod:register\n")
    (tmp_path / "site" / "broken_viz_mod.py").write_text("raise ImportError('broken on purpose')\n")
    with served(tmp_path / "ws", env={"PYTHONPATH": str(tmp_path / "site")}) as (_, base, token):
        req = urllib.request.Request(base + "/api/catalog", headers={"Authorization": f"Bearer {token}"})
        catalog = json.load(urllib.request.urlopen(req, timeout=30))
    listed = {p["distribution"]: p for p in catalog["plugins"]}
    assert "broken on purpose" in listed["broken_viz"]["error"]
    assert listed["mocapflow-gait"]["error"] == ""
    ids = {n["id"] for n in catalog["nodes"]}
    assert {"gait.detect_events", "mocapflow.lifting.forward"} <= ids

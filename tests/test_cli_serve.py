"""``mocapflow serve`` as a real process: the URL line, the token over real HTTP, a clean stop."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
import urllib.error
import urllib.request

import pytest

URL_LINE = re.compile(r"^mocapflow workbench: (http://127\.0\.0\.1:(\d+))/\?token=(\S+)$")


@pytest.fixture
def server(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "mocapflow", "serve", "--no-browser", "--port", "0",
                             "--workspace", str(tmp_path / "ws")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline().strip()
        match = URL_LINE.match(line)
        assert match, (line, proc.poll(), proc.stderr.read() if proc.poll() is not None else "")
        yield match.group(1), match.group(3), tmp_path / "ws"
    finally:
        proc.terminate()
        try:
            assert proc.wait(timeout=10) is not None
        except subprocess.TimeoutExpired:  # pragma: no cover - a hung server fails the test, not the machine
            proc.kill()
            raise


def get(url: str, token: str | None = None, body: dict | None = None) -> tuple[int, dict]:
    """GET (or POST ``body``) over real HTTP; the status and the JSON answer."""
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(url, data=data, headers=headers)
    deadline = time.monotonic() + 5
    while True:
        try:
            with urllib.request.urlopen(request, timeout=5) as response:
                return response.status, json.loads(response.read())
        except urllib.error.HTTPError as exc:
            return exc.code, json.loads(exc.read())
        except ConnectionError:  # pragma: no cover - the socket listens before the URL is printed
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def test_serve_prints_its_url_and_requires_the_token(server):
    base, token, workspace = server
    status, body = get(f"{base}/api/catalog", token)
    assert status == 200 and any(n["id"] == "mocapflow.synthetic.knee" for n in body["nodes"])
    status, body = get(f"{base}/api/catalog")
    assert status == 401 and body["error"]
    status, body = get(f"{base}/api/graphs", token)
    assert "graphs/table2_compression.json" in {g["path"] for g in body["graphs"]}
    assert (workspace / "data" / "README.md").is_file()


def test_run_events_over_a_real_websocket(server):
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    base, token, _ = server
    graph = {"format": "mocapflow-graph", "version": 1,
             "nodes": {"knee": {"type": "mocapflow.synthetic.knee", "settings": {"frames": 64}}}, "edges": []}
    status, body = get(f"{base}/api/runs", token, {"graph": graph})
    assert status == 200
    ws_url = f"ws{base[4:]}/api/runs/{body['run_id']}/events?token={token}"
    with connect(ws_url, open_timeout=5) as ws:
        events = [json.loads(ws.recv(timeout=10))]
        while events[-1]["kind"] != "run-finished":
            events.append(json.loads(ws.recv(timeout=10)))
    assert events[0]["kind"] == "run-started" and events[-1]["data"]["status"] == "finished"
    for url, headers in [(ws_url, {"Origin": "http://evil.example"}), (ws_url.replace(token, "wrong"), {})]:
        with pytest.raises(InvalidStatus) as info:
            with connect(url, additional_headers=headers, open_timeout=5):
                pass
        assert info.value.response.status_code == 403


def test_serve_refuses_a_remote_host_without_allow_remote(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "mocapflow", "serve", "--no-browser", "--host", "0.0.0.0",
                           "--port", "0", "--workspace", str(tmp_path)], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2 and "--allow-remote" in proc.stderr and not proc.stdout

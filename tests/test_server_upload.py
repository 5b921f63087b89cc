"""Uploads into the workspace (``PUT /api/uploads/<path>``): real recordings arrive whole and read; limits,
traversal, the token, same-name races and truncated bodies leave nothing behind."""

from __future__ import annotations

import asyncio
import hashlib
import os
import socket
import time
import warnings
from pathlib import Path

import httpx
import pytest

warnings.filterwarnings("ignore", message=".*httpx.*")
from starlette.testclient import TestClient  # noqa: E402

from mocapflow import io, open_registry  # noqa: E402
from mocapflow.server import create_app  # noqa: E402
from mocapflow.server.errors import ApiError  # noqa: E402
from mocapflow.server.uploads import upload_target  # noqa: E402
from serving import served  # noqa: E402

TOKEN = "upload-test-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
BASE = "http://127.0.0.1:8765"


@pytest.fixture(scope="module")
def registry():
    return open_registry(plugins=[])


def client(workspace: Path, registry, **kw) -> TestClient:
    return TestClient(create_app(workspace, TOKEN, "127.0.0.1", 8765, registry=registry, **kw), base_url=BASE)


def leftovers(workspace: Path) -> list[str]:
    """Every file and folder under ``workspace`` (temporary files included), relative."""
    return sorted(p.relative_to(workspace).as_posix() for p in workspace.rglob("*"))


def test_a_c3d_walk_uploaded_arrives_whole_reads_and_is_listed_as_uploaded(tmp_path, shared_data, registry):
    src = shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d"
    body = src.read_bytes()
    with client(tmp_path, registry) as c:
        r = c.put("/api/uploads/walks/PiG Motion3.c3d", content=body, headers=AUTH)
        assert r.status_code == 200, r.text
        assert r.json() == {"path": "data/uploads/walks/PiG Motion3.c3d", "size": 862432, "replaced": False}
        listed = c.get("/api/files", params={"path": "data/uploads/walks"}, headers=AUTH).json()["entries"]
        assert listed == [{"name": "PiG Motion3.c3d", "path": "data/uploads/walks/PiG Motion3.c3d", "dir": False,
                           "size": 862432, "origin": "uploaded"}]
        top = {e["name"]: e["origin"] for e in c.get("/api/files", params={"path": "data"}, headers=AUTH).json()["entries"]}
        assert top == {"uploads": "uploaded"}
        again = c.put("/api/uploads/walks/PiG Motion3.c3d", content=body, headers=AUTH).json()
        assert again["replaced"] is True
        samples = c.get("/api/samples", headers=AUTH).json()["samples"]
        bundled = {s["name"]: s for s in samples}["c3d/c3dorg_Eb015pi.c3d"]
        assert bundled["path"] == "sample:c3d/c3dorg_Eb015pi.c3d" and bundled["size"] > 100_000
    stored = tmp_path / "data" / "uploads" / "walks" / "PiG Motion3.c3d"
    assert hashlib.sha256(stored.read_bytes()).digest() == hashlib.sha256(body).digest()
    rec = io.read(stored)
    assert rec.markers.rate == 100.0 and rec.markers.samples.shape == (293, 61, 3)
    assert leftovers(tmp_path) == ["data", "data/uploads", "data/uploads/walks", "data/uploads/walks/PiG Motion3.c3d"]


def test_names_are_sanitised_and_traversal_is_refused(tmp_path, registry):
    outside = tmp_path / "outside"
    outside.mkdir()
    ws = tmp_path / "ws"
    (ws / "data" / "uploads").mkdir(parents=True)
    (ws / "data" / "uploads" / "out").symlink_to(outside, target_is_directory=True)
    (ws / "data" / "uploads" / "file.c3d").symlink_to(outside / "victim.c3d")
    with client(ws, registry) as c:
        ok = c.put("/api/uploads/a%3Cb%3E%7C%3F.trc", content=b"x", headers=AUTH)
        assert ok.status_code == 200 and ok.json()["path"] == "data/uploads/a_b___.trc"
        for path in ("%2e%2e/x.c3d", "a/%2E%2E/%2e%2e/x.c3d", "%2Fetc%2Fx.c3d", "a%5C..%5Cx.c3d", ".bashrc",
                     "a/.git/config", "out/x.c3d", "out/deeper/x.c3d", "file.c3d", "x%00.c3d", "a" * 256 + ".c3d"):
            r = c.put(f"/api/uploads/{path}", content=b"payload", headers=AUTH)
            assert r.status_code == 403, (path, r.status_code, r.text)
        for path in ("../x.c3d", "a/../../x.c3d"):  # the client takes the dots out: not an upload at all
            assert c.put(f"/api/uploads/{path}", content=b"payload", headers=AUTH).status_code == 405
    for rel in ("../x.c3d", "a/../../x.c3d", "/etc/x.c3d", "a\\..\\x.c3d", "out/x.c3d"):  # as the route gets them
        with pytest.raises(ApiError) as refused:
            upload_target(ws, rel)
        assert refused.value.status == 403, rel
    assert list(outside.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["outside", "ws"]
    (ws / "data" / "uploads" / "out").unlink()
    (ws / "data" / "uploads" / "file.c3d").unlink()
    assert leftovers(ws) == ["data", "data/uploads", "data/uploads/a_b___.trc"]


def test_the_uploads_folder_itself_may_not_lead_out(tmp_path, registry):
    outside = tmp_path / "outside"
    outside.mkdir()
    (tmp_path / "ws" / "data").mkdir(parents=True)
    (tmp_path / "ws" / "data" / "uploads").symlink_to(outside, target_is_directory=True)
    with client(tmp_path / "ws", registry) as c:
        r = c.put("/api/uploads/x.c3d", content=b"payload", headers=AUTH)
    assert r.status_code == 403 and "leaves the workspace" in r.json()["error"]
    assert list(outside.iterdir()) == []


def test_a_name_taken_by_a_folder_or_a_file_in_the_way_is_a_conflict(tmp_path, registry):
    with client(tmp_path, registry) as c:
        assert c.put("/api/uploads/walks/a.c3d", content=b"one", headers=AUTH).status_code == 200
        folder = c.put("/api/uploads/walks", content=b"two", headers=AUTH)
        assert folder.status_code == 409 and folder.json() == {"error": "'data/uploads/walks' is a folder"}
        below = c.put("/api/uploads/walks/a.c3d/b.c3d", content=b"three", headers=AUTH)
        assert below.status_code == 409 and below.json()["error"].startswith("cannot write 'b.c3d'")
    assert leftovers(tmp_path) == ["data", "data/uploads", "data/uploads/walks", "data/uploads/walks/a.c3d"]
    assert (tmp_path / "data" / "uploads" / "walks" / "a.c3d").read_bytes() == b"one"


def test_the_token_is_required(tmp_path, registry):
    with client(tmp_path, registry) as c:
        assert c.put("/api/uploads/x.c3d", content=b"payload").status_code == 401
        assert c.put("/api/uploads/x.c3d", content=b"payload", headers={"Authorization": "Bearer nope"}).status_code == 401
        assert c.put("/api/uploads/x.c3d?token=nope", content=b"payload").status_code == 401
        assert c.put(f"/api/uploads/x.c3d?token={TOKEN}", content=b"payload").status_code == 200
    assert leftovers(tmp_path) == ["data", "data/uploads", "data/uploads/x.c3d"]


def test_files_above_the_limit_are_refused_whole_by_length_or_while_streaming(tmp_path, registry):
    with client(tmp_path, registry, max_upload=1000) as c:
        assert c.put("/api/uploads/exact.bin", content=b"x" * 1000, headers=AUTH).status_code == 200
        r = c.put("/api/uploads/big.bin", content=b"x" * 1001, headers=AUTH)
        assert r.status_code == 413 and r.json() == {"error": "request body above 1000 bytes"}

        def chunks():  # no Content-Length: counted as it arrives
            for _ in range(5):
                yield b"y" * 400

        r = c.put("/api/uploads/chunked.bin", content=chunks(), headers=AUTH)
        assert r.status_code == 413 and r.json() == {"error": "upload above 1000 bytes"}
        # the JSON API keeps its own 10 MiB limit: an upload-sized body elsewhere is still refused
        assert c.put("/api/graphs/g.json", content=b" " * (10 * 2 ** 20 + 1), headers=AUTH).status_code == 413
    assert leftovers(tmp_path) == ["data", "data/uploads", "data/uploads/exact.bin"]


def test_a_disk_that_takes_no_more_is_a_conflict_that_leaves_nothing(tmp_path, registry):
    """Files limited to 100 kB for this process (``RLIMIT_FSIZE``: writes beyond fail with ``EFBIG``, as on a
    full disk): a 3 MB upload is refused with the system's reason, its temporary file removed."""
    resource = pytest.importorskip("resource")
    import signal

    (tmp_path / "data" / "uploads").mkdir(parents=True)
    before = resource.getrlimit(resource.RLIMIT_FSIZE)
    old_handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    try:
        with client(tmp_path, registry) as c:
            resource.setrlimit(resource.RLIMIT_FSIZE, (100_000, before[1]))
            try:
                r = c.put("/api/uploads/big.c3d", content=b"x" * 3_000_000, headers=AUTH)
            finally:
                resource.setrlimit(resource.RLIMIT_FSIZE, before)
    finally:
        signal.signal(signal.SIGXFSZ, old_handler)
    assert r.status_code == 409 and r.json() == {"error": "cannot write 'big.c3d': File too large"}
    assert leftovers(tmp_path) == ["data", "data/uploads"]


def test_uploads_of_one_name_at_once_end_as_one_of_them_whole(tmp_path, registry):
    """Two uploads of ``same.c3d`` in flight together (both temporary files exist), the second finishing
    first: the file is the one renamed last, byte for byte, and no temporary file stays."""
    app = create_app(tmp_path, TOKEN, "127.0.0.1", 8765, registry=registry)
    folder = tmp_path / "data" / "uploads"
    first, second = b"A" * 300_000, b"B" * 200_000

    async def scenario():
        half_sent, second_done = asyncio.Event(), asyncio.Event()

        async def body_a():
            yield first[:150_000]
            half_sent.set()
            await second_done.wait()
            yield first[150_000:]

        async def body_b():
            await half_sent.wait()
            while len(list(folder.glob(".same.c3d.*"))) < 1:  # A's temporary file is there
                await asyncio.sleep(0)
            yield second

        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url=BASE, headers=AUTH) as ac:
            async def b():
                r = await ac.put("/api/uploads/same.c3d", content=body_b())
                second_done.set()
                return r

            ra, rb = await asyncio.gather(ac.put("/api/uploads/same.c3d", content=body_a()), b())
        return ra, rb

    ra, rb = asyncio.run(scenario())
    assert ra.status_code == rb.status_code == 200
    assert rb.json()["replaced"] is False and ra.json()["replaced"] is False  # both began before either ended
    assert (folder / "same.c3d").read_bytes() == first
    assert leftovers(tmp_path) == ["data", "data/uploads", "data/uploads/same.c3d"]


def test_a_body_cut_short_leaves_nothing(tmp_path, registry):
    """A client that leaves mid-body (``http.disconnect``) or a body shorter than its ``Content-Length``."""
    app = create_app(tmp_path, TOKEN, "127.0.0.1", 8765, registry=registry)

    async def put(messages: list[dict], length: int) -> list[dict]:
        scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "PUT",
                 "scheme": "http", "path": "/api/uploads/cut.c3d", "raw_path": b"/api/uploads/cut.c3d",
                 "query_string": b"", "root_path": "", "client": ("127.0.0.1", 1), "server": ("127.0.0.1", 8765),
                 "headers": [(b"host", b"127.0.0.1:8765"), (b"authorization", f"Bearer {TOKEN}".encode()),
                             (b"content-length", str(length).encode())]}
        sent, queue = [], list(messages)

        async def receive():
            if queue:
                return queue.pop(0)
            await asyncio.Event().wait()  # nothing more ever comes

        async def send(message):
            sent.append(message)

        await app(scope, receive, send)
        return sent

    left = asyncio.run(put([{"type": "http.request", "body": b"x" * 5000, "more_body": True},
                            {"type": "http.disconnect"}], 100_000))
    assert left[0]["status"] == 400 and b"the client left after 5000 bytes" in left[1]["body"]
    short = asyncio.run(put([{"type": "http.request", "body": b"x" * 5000, "more_body": False}], 100_000))
    assert short[0]["status"] == 400 and b"truncated: 5000 of 100000 bytes" in short[1]["body"]
    assert leftovers(tmp_path) == ["data", "data/uploads"]


def test_a_real_server_keeps_nothing_of_a_connection_dropped_mid_upload(tmp_path, shared_data):
    body = (shared_data / "c3d" / "qualisys_gait.c3d").read_bytes()
    folder = tmp_path / "ws" / "data" / "uploads"
    with served(tmp_path / "ws") as (_, base, token):
        host, port = base.removeprefix("http://").split(":")
        with socket.create_connection((host, int(port))) as sock:
            sock.sendall(f"PUT /api/uploads/cut.c3d HTTP/1.1\r\nHost: {host}:{port}\r\n"
                         f"Authorization: Bearer {token}\r\nContent-Length: {len(body)}\r\n\r\n".encode())
            sock.sendall(body[:400_000])
            deadline = time.monotonic() + 60
            while not list(folder.glob(".cut.c3d.*")):  # the server is writing the temporary file
                assert time.monotonic() < deadline, "no temporary file appeared"
                time.sleep(0.05)
        deadline = time.monotonic() + 60
        while os.listdir(folder):  # the connection is gone: so is the temporary file
            assert time.monotonic() < deadline, os.listdir(folder)
            time.sleep(0.05)
        whole = httpx.put(f"{base}/api/uploads/cut.c3d", content=body, headers={"Authorization": f"Bearer {token}"})
        assert whole.status_code == 200 and whole.json()["size"] == 1252352
    assert os.listdir(folder) == ["cut.c3d"] and (folder / "cut.c3d").read_bytes() == body

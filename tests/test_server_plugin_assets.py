"""The plug-in asset race (issue 30, item 6): a visualiser module the catalog lists is served, whatever happens
meanwhile: a registry still loading in another thread when the app is made, the plug-in's folder moved or
rewritten on disk while the server runs, requests that arrive while a real server starts."""

from __future__ import annotations

import inspect
import socket
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import httpx
import pytest

warnings.filterwarnings("ignore", message=".*httpx.*")
from starlette.testclient import TestClient  # noqa: E402

from mocapflow import plugins  # noqa: E402
from mocapflow.registry import Registry  # noqa: E402
from mocapflow.server import create_app  # noqa: E402

TOKEN = "plugin-assets-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
BASE = "http://127.0.0.1:8765"
VIEW = "export function render(el, preview) { el.textContent = 'drawn'; }\n"
GAIT = Path(plugins.__file__).resolve().parents[3] / "plugins" / "mocapflow-gait" / "src" / "mocapflow_gait" / "web"


@pytest.fixture
def plugin_folder(tmp_path):
    web = tmp_path / "plugin" / "web"
    web.mkdir(parents=True)
    (web / "view.js").write_text(VIEW)
    (web / "shared.js").write_text("export const X = 1;\n")
    return web


def visualiser(web: Path) -> plugins.Visualiser:
    return plugins.Visualiser("test.view", ("mocapflow.Table",), web / "view.js", "Test view", "test-plugin")


def blocked_on_lock(thread: threading.Thread) -> bool:
    """Whether ``thread`` waits at the lock of :meth:`Registry.ensure_loaded` (the line ``with self._lock:``)."""
    lines, first = inspect.getsourcelines(Registry.ensure_loaded)
    at = first + next(i for i, line in enumerate(lines) if "with self._lock:" in line)
    frame = sys._current_frames().get(thread.ident)
    while frame is not None:
        if frame.f_code is Registry.ensure_loaded.__code__:
            return frame.f_lineno == at
        frame = frame.f_back
    return False


def test_an_app_made_while_another_thread_loads_the_registry_serves_what_its_last_loader_registers(tmp_path, plugin_folder):
    """The registry's last loader (the plug-ins, here) still running in one thread when the app is made in
    another: the app waits for it, then lists and serves the visualiser. Before, the loader left the list as it
    began, so the other thread took the registry for loaded and the app knew no visualiser: 404."""
    started, release = threading.Event(), threading.Event()

    def slow_plugins(reg):
        started.set()
        release.wait()
        reg.register("visualiser", "test.view", visualiser(plugin_folder), origin="test-plugin")

    registry = Registry(loaders=[lambda reg: None, slow_plugins])
    loading = threading.Thread(target=registry.ensure_loaded)
    loading.start()
    started.wait()
    made: list = []
    maker = threading.Thread(target=lambda: made.append(create_app(tmp_path, TOKEN, "127.0.0.1", 8765, registry=registry)))
    maker.start()
    deadline = time.monotonic() + 60
    while maker.is_alive() and not blocked_on_lock(maker):  # the app is being made: it waits, or it went on
        assert time.monotonic() < deadline
        time.sleep(0.001)
    assert maker.is_alive(), "the app was made from a registry whose last loader had not finished"
    release.set()
    loading.join()
    maker.join()
    with TestClient(made[0], base_url=BASE) as client:
        listed = client.get("/api/catalog", headers=AUTH).json()["visualisers"]
        assert [v["module"] for v in listed] == ["/plugins/test-plugin/view.js"]
        module = client.get("/plugins/test-plugin/view.js")
        assert module.status_code == 200 and module.text == VIEW


def test_the_files_are_served_as_they_were_at_start_while_the_plugin_moves_or_is_rewritten(tmp_path, plugin_folder):
    registry = Registry()
    registry.register("visualiser", "test.view", visualiser(plugin_folder), origin="test-plugin")
    (plugin_folder / ".hidden.js").write_text("SECRET")
    (plugin_folder / "__pycache__").mkdir()
    (plugin_folder / "__pycache__" / "x.pyc").write_bytes(b"SECRET")
    with TestClient(create_app(tmp_path / "ws", TOKEN, "127.0.0.1", 8765, registry=registry), base_url=BASE) as client:
        first = client.get("/plugins/test-plugin/view.js")
        assert first.status_code == 200 and first.headers["content-type"].startswith("text/javascript")
        (plugin_folder / "view.js").write_text("export function ren")  # a writer half-way through it
        assert client.get("/plugins/test-plugin/view.js").text == VIEW
        plugin_folder.parent.rename(tmp_path / "moved")  # a re-install or a move of the plug-in
        assert not (plugin_folder / "view.js").exists()
        for name, text in (("view.js", VIEW), ("shared.js", "export const X = 1;\n")):
            r = client.get(f"/plugins/test-plugin/{name}")
            assert r.status_code == 200 and r.text == text, name
        again = client.get("/plugins/test-plugin/view.js", headers={"If-None-Match": first.headers["etag"]})
        assert again.status_code == 304 and again.content == b""
        for url in ("/plugins/test-plugin/.hidden.js", "/plugins/test-plugin/__pycache__/x.pyc",
                    "/plugins/test-plugin/%2e%2e/view.js", "/plugins/test-plugin/nope.js", "/plugins/nobody/view.js"):
            r = client.get(url)
            assert r.status_code == 404 and "SECRET" not in r.text, url


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_requests_arriving_while_a_real_server_starts_get_the_gait_view(tmp_path):
    """Four clients ask for the gait plug-in's events view (and the module it imports) from the moment
    ``mocapflow serve`` is launched: every answer they get is the file on disk, none a 404."""
    (tmp_path / "ws").mkdir()
    for _ in range(5):  # a port found free may be taken by another process before the server binds it
        answers = _ask_while_starting(tmp_path / "ws", free_port())
        if answers is not None:
            break
    assert answers is not None, "no free port could be bound in 5 tries"
    assert {(status, same) for _, status, same in answers} == {(200, True)}, [a for a in answers if a[1:] != (200, True)]
    assert {name for name, _, _ in answers} == {"events.js", "timeline.js"}


def _ask_while_starting(workspace: Path, port: int) -> list[tuple[str, int, bool]] | None:
    """The answers to four clients asking from the moment the server is launched; ``None`` when the
    server could not bind ``port``."""
    url = f"http://127.0.0.1:{port}/plugins/mocapflow-gait/"
    expected = {name: (GAIT / name).read_bytes() for name in ("events.js", "timeline.js")}
    answers: list[tuple[str, int, bool]] = []
    stop = threading.Event()

    def ask():
        with httpx.Client(timeout=120) as client:
            while not stop.is_set():
                for name, body in expected.items():
                    try:
                        r = client.get(url + name)
                    except httpx.TransportError:  # not listening yet: ask again soon
                        stop.wait(0.01)
                        continue
                    answers.append((name, r.status_code, r.content == body))

    proc = subprocess.Popen([sys.executable, "-m", "mocapflow", "serve", "--no-browser", "--port", str(port),
                             "--workspace", str(workspace)], cwd=workspace, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    askers = [threading.Thread(target=ask) for _ in range(4)]
    for t in askers:
        t.start()
    try:
        deadline = time.monotonic() + 120
        while len(answers) < 40:  # the first answers are those of requests sent while it started
            if proc.poll() is not None:
                output = proc.stdout.read()
                if "address already in use" in output.lower():
                    return None
                raise AssertionError(output)
            assert time.monotonic() < deadline, answers
            time.sleep(0.01)
    finally:
        stop.set()
        for t in askers:
            t.join()
        proc.terminate()
        proc.wait(30)
    return answers

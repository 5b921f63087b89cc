"""Batch runs in the workbench, in Debian's chromium against a real server: a dataset run where items
fail lists each failure with its file and goes on, the counts add up, warnings reach the node and
the log, the rows finished before a Cancel stay viewable, per-item outputs have an item chooser, and
a 2 000-item run reaches the page coalesced, without lag, and cancels at once.

The server runs in this process (uvicorn in a thread), so that the test nodes below are in its catalog.
"""

from __future__ import annotations

import json
import shutil
import threading
import time
import urllib.request
from pathlib import Path

import pytest

from test_web_api_runs import trial_row  # noqa: F401  (tests.batch.row, in the server's catalog: this process's)

CHROMIUM = "/usr/bin/chromium"
if not Path(CHROMIUM).exists():
    pytest.skip(f"{CHROMIUM} is absent (apt-get install chromium): the browser tests need it", allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api")
uvicorn = pytest.importorskip("uvicorn")

ROOT = Path(__file__).resolve().parents[1]
STATIC_INDEX = ROOT / "src" / "mocapflow" / "server" / "static" / "index.html"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]

pytestmark = pytest.mark.timeout(300)

TOKEN = "batch-test-token-0123"


# ---- the server, the page, and how a person acts on it ------------------------------------------
@pytest.fixture(scope="module")
def server(tmp_path_factory):
    if not STATIC_INDEX.is_file():
        pytest.fail(f"the editor is not built ({STATIC_INDEX} missing): run 'make web'")
    from mocapflow.cli.serve import bind
    from mocapflow.server import create_app
    from mocapflow.server.workspace import populate

    workspace = tmp_path_factory.mktemp("batch-ws")
    populate(workspace)
    sock = bind("127.0.0.1", 0)
    port = sock.getsockname()[1]
    app = create_app(workspace, TOKEN, "127.0.0.1", port)
    srv = uvicorn.Server(uvicorn.Config(app, log_level="warning", timeout_graceful_shutdown=3))
    thread = threading.Thread(target=srv.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not srv.started:  # a state, not a time: uvicorn says when it listens
        assert thread.is_alive() and time.monotonic() < deadline, "the server did not start"
        time.sleep(0.02)
    yield f"http://127.0.0.1:{port}", workspace
    srv.should_exit = True
    thread.join(15)


@pytest.fixture(scope="module")
def page(server):
    base, _ = server
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        context = browser.new_context(viewport={"width": 1500, "height": 950})
        pg = context.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.set_default_timeout(30000)
        pg.goto(f"{base}/?token={TOKEN}")
        pg.wait_for_selector(".react-flow__node")  # the first graph is in: the tests' graphs replace it
        pg.errors = errors  # type: ignore[attr-defined]
        yield pg
        context.close()
        browser.close()


def api(base: str, path: str) -> dict:
    req = urllib.request.Request(base + path, headers={"Authorization": f"Bearer {TOKEN}"})
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


def center(locator) -> tuple[float, float]:
    box = locator.bounding_box()
    assert box, "element not visible"
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def click(page, testid: str, double: bool = False) -> None:
    """Click the visible centre of the element, as a person does."""
    locator = page.get_by_test_id(testid)
    locator.wait_for()
    x, y = center(locator)
    (page.mouse.dblclick if double else page.mouse.click)(x, y)


def node_(type_id: str, x: float, y: float = 0, **settings) -> dict:
    return {"type": type_id, "settings": settings, "ui": {"pos": [x, y]}}


def wire(a: str, b: str) -> dict:
    (an, ap), (bn, bp) = a.split("."), b.split(".")
    return {"from": {"node": an, "pin": ap}, "to": {"node": bn, "pin": bp}}


def open_graph(page, name: str, nodes: dict, edges: list) -> None:
    """Close the views the last test left, and open a new graph."""
    while page.get_by_test_id("close-view").count():
        n = page.get_by_test_id("close-view").count()
        x, y = center(page.get_by_test_id("close-view").first)
        page.mouse.click(x, y)
        page.wait_for_function("(n) => document.querySelectorAll('[data-testid=close-view]').length < n", arg=n)
    d = {"format": "mocapflow-graph", "version": 1, "name": name, "annotations": [], "nodes": nodes, "edges": edges}
    page.evaluate("(d) => window.__mocapflow.openDoc(d, null)", d)
    page.wait_for_function("(n) => window.__mocapflow.getDoc().name === n", arg=name)
    for n in nodes:
        page.get_by_test_id(f"node-{n}").wait_for()


WATCH_STATUS = """() => {  // the status shown after this run was shown running (not the last run's)
    window.__ended = window.__running = null; let running = false;
    const seen = () => { const s = document.querySelector('[data-testid=run-status]')?.dataset.status;
        if (s === 'running') running = window.__running = true; else if (running && s && !window.__ended) window.__ended = s; };
    window.__watch?.disconnect();
    window.__watch = new MutationObserver(seen);
    window.__watch.observe(document.body, {subtree: true, childList: true, attributes: true}); }"""


def run_to_end(page) -> str:
    """Click Run and wait for this run to end; its status."""
    page.evaluate(WATCH_STATUS)
    click(page, "btn-run")
    page.wait_for_function("() => window.__ended", timeout=120000)
    return page.evaluate("() => window.__ended")


def last_run(base: str) -> dict:
    return api(base, f"/api/runs/{api(base, '/api/runs')['runs'][0]['run_id']}")


# ---- the tests ----------------------------------------------------------------------------------
def test_a_sweep_where_two_items_fail_lists_them_and_the_counts_add_up(page, server):
    base, _ = server
    open_graph(page, "two fail", {
        "sweep": node_("mocapflow.sweep", 0, values="seed=0:40"),
        "rows": node_("tests.batch.row", 300, fail="7,23", warn_every=10),
        "table": node_("mocapflow.sink.table", 600, path="")}, [wire("sweep.out", "rows.params"), wire("rows.out", "table.rows")])
    assert run_to_end(page) == "failed"
    badge = page.get_by_test_id("state-rows")
    page.wait_for_function("() => document.querySelector('[data-testid=state-rows]')?.dataset.done === '38'")
    assert (badge.get_attribute("data-state"), badge.get_attribute("data-total")) == ("failed", "40")
    assert badge.inner_text().strip() == "failed 38/40 · 2 of 40 items failed"
    # the toolbar's counts add up: every item is through, two of them failed
    assert page.get_by_test_id("run-progress-text").inner_text().startswith("40 of 40 item(s) through · ")
    assert page.get_by_test_id("run-failures").inner_text().strip() == "· 2 failed"
    # each failure in the log with its item and the file its error names, and the summary on the node
    failures = page.get_by_test_id("log-failure").all_inner_texts()
    assert len(failures) == 2 and "rows[7]" in failures[0] and "trial_07.c3d: not a C3D file" in failures[0], failures
    assert "rows[23]" in failures[1] and "trial_23.c3d" in failures[1], failures
    assert any(t.strip() == "rows 2 of 40 items failed" for t in page.get_by_test_id("log-line").all_inner_texts())
    # the node's badge opens every failed item's error, and the first one's traceback
    click(page, "state-rows")
    dialog = page.get_by_test_id("error-dialog")
    dialog.wait_for()
    assert "rows failed on 2 items" in dialog.inner_text()
    assert page.get_by_test_id("error-items").locator("li").all_inner_texts() == [
        "item 7: ValueError: trial_07.c3d: not a C3D file", "item 23: ValueError: trial_23.c3d: not a C3D file"]
    assert "Traceback" in page.get_by_test_id("error-traceback").inner_text()
    page.keyboard.press("Escape")
    dialog.wait_for(state="detached")
    # the warnings: a badge with their count and messages, and one log line each
    warn = page.get_by_test_id("warnings-rows")
    assert warn.inner_text().strip() == "⚠ 4" and warn.get_attribute("data-count") == "4"
    assert warn.get_attribute("title").split("\n") == [f"UserWarning: trial_{k:02d}.c3d: 3 frames repaired" for k in (0, 10, 20, 30)]
    lines = page.get_by_test_id("log-warning").all_inner_texts()
    assert len(lines) == 4 and "rows[10]" in lines[1] and "UserWarning: trial_10.c3d: 3 frames repaired" in lines[1], lines
    # the server says the same
    run = last_run(base)
    assert (run["items"], run["total"], run["through"], run["jobs"]["failed"]) == (40, 40, 40, 2)
    assert run["state"]["nodes"]["rows"]["counts"]["finished"] == 38 and run["state"]["nodes"]["rows"]["warnings"] == 4
    # the 38 rows are in the table, each with the trial it came from
    click(page, "node-title-table", double=True)
    page.wait_for_selector("[data-testid=view-table-data]")
    table = page.get_by_test_id("view-table-data")
    assert table.get_attribute("data-rows") == "38"
    text = table.inner_text()
    assert "trial_06.c3d" in text and "trial_08.c3d" in text and "trial_07.c3d" not in text
    # looked at again from the run history, the run shows the same (from the server's state and notes)
    page.evaluate("() => window.__mocapflow.runStore.reset()")
    page.get_by_test_id("state-rows").wait_for(state="detached")
    click(page, "tab-runs")
    click(page, f"history-{run['run_id']}")
    page.wait_for_function("() => document.querySelector('[data-testid=state-rows]')?.textContent === "
                           "'failed 38/40 · 2 of 40 items failed'")
    assert page.get_by_test_id("warnings-rows").get_attribute("data-count") == "4"
    assert page.get_by_test_id("run-progress-text").inner_text().startswith("40 of 40 item(s) through · ")
    click(page, "tab-log")
    assert len(page.get_by_test_id("log-failure").all_inner_texts()) == 2
    assert not page.errors, page.errors  # type: ignore[attr-defined]


def test_a_dataset_folder_goes_on_past_a_file_that_is_not_c3d(page, server, tmp_path, shared_data):
    """Real C3D files, one of them cut short (a FormatWarning) and one that is not a C3D (a failure
    naming it): every file is tried, and the workbench shows both."""
    base, _ = server
    c3d = shared_data / "c3d"
    folder = tmp_path / "trials"
    folder.mkdir()
    shutil.copy(c3d / "coda_ADemo1_pc_integer.c3d", folder / "a_coda.c3d")
    (folder / "b_broken.c3d").write_bytes(b"this is not a C3D file\n" * 40)
    whole = (c3d / "motion_analysis_Gait.c3d").read_bytes()
    (folder / "c_gait_cut.c3d").write_bytes(whole[:int(len(whole) * 0.6)])
    shutil.copy(c3d / "coda_ADemo1_pc_float.c3d", folder / "d_coda.c3d")
    open_graph(page, "dataset", {"files": node_("mocapflow.io.folder", 0, pattern=str(folder / "*.c3d")),
                                 "markers": node_("mocapflow.select.markers", 300)},
               [wire("files.out", "markers.recording")])
    assert run_to_end(page) == "failed"
    failures = page.get_by_test_id("log-failure").all_inner_texts()
    assert len(failures) == 1 and "[1]" in failures[0] and "b_broken.c3d" in failures[0], failures
    assert page.get_by_test_id("run-progress-text").inner_text().startswith("4 of 4 item(s) through · ")
    assert page.get_by_test_id("run-failures").inner_text().strip() == "· 1 failed"
    markers = page.get_by_test_id("state-markers")
    assert (markers.get_attribute("data-done"), markers.get_attribute("data-total")) == ("3", "4")  # the files after it too
    # the cut file's FormatWarning: on the node whose job raised it, and in the log
    run = last_run(base)
    warned = [e for e in run["notes"] if e["kind"] == "log" and e["data"].get("category") == "FormatWarning"]
    assert warned and all("c_gait_cut.c3d" in e["data"]["message"] for e in warned), run["notes"]
    where = warned[0]["node"]
    badge = page.get_by_test_id(f"warnings-{where}")
    assert int(badge.get_attribute("data-count")) == len(warned)
    assert "FormatWarning: " in badge.get_attribute("title") and "c_gait_cut.c3d" in badge.get_attribute("title")
    assert any("c_gait_cut.c3d" in t and "FormatWarning" in t for t in page.get_by_test_id("log-warning").all_inner_texts())
    # the per-item output has an item chooser that names each item's file
    click(page, "handle-markers-out-out")
    page.get_by_test_id("item-chooser").wait_for()
    assert "of 4" in page.get_by_test_id("item-chooser").inner_text()
    click(page, "item-next")
    page.wait_for_function("() => document.querySelector('[data-testid=item-input]')?.value === '1'")
    click(page, "item-next")
    page.wait_for_function("() => document.querySelector('[data-testid=item-input]')?.value === '2'")
    assert not page.errors, page.errors  # type: ignore[attr-defined]


def test_after_cancel_the_finished_rows_stay_viewable_and_items_can_be_chosen(page, server):
    base, _ = server
    open_graph(page, "cancel", {
        "sweep": node_("mocapflow.sweep", 0, values="seed=0:400"),
        "rows": node_("tests.batch.row", 300, seconds=0.05),
        "table": node_("mocapflow.sink.table", 600, path=""),
        "trial": node_("tests.batch.row", 300, 200, seconds=0.05)},
        [wire("sweep.out", "rows.params"), wire("rows.out", "table.rows"), wire("sweep.out", "trial.params")])
    page.evaluate(WATCH_STATUS)
    click(page, "btn-run")
    page.wait_for_function("() => window.__running && Number(document.querySelector('[data-testid=state-table]')?.dataset.done) >= 10",
                           timeout=120000)
    click(page, "btn-cancel")
    page.wait_for_function("() => window.__ended === 'cancelled'")
    run = last_run(base)
    kept = run["state"]["nodes"]["table"]["counts"]["finished"]
    assert 10 <= kept < 400
    table_badge = page.get_by_test_id("state-table")
    assert table_badge.get_attribute("data-done") == str(kept)
    # the table's rows kept: the sink's result holds them, the view shows them
    click(page, "node-title-table", double=True)
    page.wait_for_selector("[data-testid=view-table-data]")
    assert page.get_by_test_id("view-table-data").get_attribute("data-rows") == str(kept)
    assert page.get_by_test_id("table-rows").inner_text().strip() == f"{kept} row(s)"
    # a per-item output: an item chooser, each item with its source file
    x, y = center(page.get_by_test_id("close-view"))
    page.mouse.click(x, y)
    page.get_by_test_id("view-table-data").wait_for(state="detached")
    click(page, "handle-trial-out-out")
    chooser = page.get_by_test_id("item-chooser")
    chooser.wait_for()
    results = api(base, f"/api/runs/{run['run_id']}/results")
    n = results["outputs"]["trial.out"]["items"]
    assert f"of {n}" in chooser.inner_text() and n == results["items"]
    page.wait_for_function("() => document.querySelector('[data-testid=item-source]')?.textContent === 'trial_00.c3d'")
    click(page, "item-next")
    page.wait_for_function("() => document.querySelector('[data-testid=item-source]')?.textContent === 'trial_01.c3d'")
    assert page.get_by_test_id("item-input").input_value() == "1"
    click(page, "item-prev")
    page.wait_for_function("() => document.querySelector('[data-testid=item-source]')?.textContent === 'trial_00.c3d'")
    assert page.get_by_test_id("item-prev").is_disabled()
    assert not page.errors, page.errors  # type: ignore[attr-defined]


def test_a_long_run_reaches_the_page_coalesced_and_cancels_at_once(page, server):
    """2 000 sweep items (about 8 events each): the page gets a few batched messages, not one per event,
    shows the server's progress without falling behind, and shows 'cancelled' as soon as the server ends."""
    base, _ = server
    open_graph(page, "long", {
        "sweep": node_("mocapflow.sweep", 0, values="seed=0:2000"),
        "knee": node_("mocapflow.synthetic.knee", 0, 200, frames=16),
        "noise": node_("mocapflow.noise.euler", 300, sigma_deg=2.0),
        "dist": node_("mocapflow.measure.distance", 600, label="noise"),
        "table": node_("mocapflow.sink.table", 900, path="")},
        [wire("sweep.out", "noise.params"), wire("knee.out", "noise.motion"), wire("knee.out", "dist.reference"),
         wire("noise.out", "dist.estimate"), wire("dist.out", "table.rows")])
    page.evaluate("""() => { window.__mocapflow.wsStats.messages = 0; window.__shown = [];
        new MutationObserver(() => {
            const m = /^(\\d+) of/.exec(document.querySelector('[data-testid=run-progress-text]')?.textContent ?? '');
            const s = document.querySelector('[data-testid=run-status]')?.dataset.status;
            window.__shown.push([Date.now() / 1000, m ? Number(m[1]) : -1, s]);
        }).observe(document.body, {subtree: true, childList: true, characterData: true, attributes: true}); }""")
    page.evaluate(WATCH_STATUS)
    before = [r["run_id"] for r in api(base, "/api/runs")["runs"]]
    click(page, "btn-run")
    samples = []  # (epoch seconds, items through on the server)
    while True:
        t0 = time.time()
        summary = api(base, "/api/runs")["runs"][0]
        t = (t0 + time.time()) / 2  # when the server counted, about
        if summary["run_id"] in before:  # the page has not started it yet
            continue
        samples.append((t, summary["through"]))
        if summary["through"] >= 600 or summary["status"] != "running":
            break
    assert summary["status"] == "running", "the run ended before it could be cancelled"
    clicked = time.time()
    click(page, "btn-cancel")
    page.wait_for_function("() => window.__ended === 'cancelled'")
    run = last_run(base)
    shown = page.evaluate("() => window.__shown")
    messages = page.evaluate("() => window.__mocapflow.wsStats.messages")
    cancelled_at = min(t for t, _, s in shown if s == "cancelled")
    # coalesced: at most one message per 100 ms of the run (and a few more), not one per event (600 items or
    # more went through before the cancel, 8 events each)
    assert run["event_count"] > 4500 and messages <= (run["ended"] - run["started"]) / 0.1 + 5, (messages, run["event_count"])
    # the progress shown followed the server's: within 0.5 s half the time, within 2 s 19 times in 20 (the
    # machine is shared with the other tests; a page that fell behind, or showed the counts only at the end,
    # would lag by seconds, growing with the run)
    lags = sorted(min(ts for ts, n, _ in shown if n >= through) - t for t, through in samples if through > 0)
    assert lags and lags[len(lags) // 2] <= 0.5 and lags[int(0.95 * (len(lags) - 1))] <= 2.0, lags
    # 'cancelled' shown within 3 s of the click, and within 1.5 s of the server's end of the run (the machine is
    # shared with the other tests)
    assert cancelled_at - clicked <= 3.0 and cancelled_at - run["ended"] <= 1.5, (cancelled_at - clicked, cancelled_at - run["ended"])
    # and the counts agree with the server's
    assert page.get_by_test_id("run-progress-text").inner_text().startswith(f"{run['through']} of 2000 item(s) through")

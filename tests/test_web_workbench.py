"""The editor as a daily tool (issue 17) at a laptop's 1280x720, against a real ``mocapflow serve`` in
Debian's chromium: the layout, the shortcut help, search, the context menu, comments, wire-drop search,
wiring words, run up to a node, honest progress, the run history, and views of MOT channels and figures.

Each test starts from a fresh page of one module-wide server and browser; the graphs are set with
``window.__mocapflow.openDoc`` so that each test stands on its own.
"""

from __future__ import annotations

import contextlib
import json
import re
import shutil

import pytest
from test_web_e2e import (ARGS, CHROMIUM, FIRST_LOAD_MS, LOADED_MS, STATIC_INDEX, canvas_ink, center, doc,  # noqa: F401
                          drag_connection, fit_view, frames, selected_on_canvas, sync_api)
from serving import served

pytestmark = pytest.mark.timeout(300)
W, H = 1280, 720


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    if not STATIC_INDEX.is_file():
        pytest.fail(f"the editor is not built ({STATIC_INDEX} missing): run 'make web'")
    workspace = tmp_path_factory.mktemp("workspace")
    with served(workspace) as (_, base, token):
        yield base, token, workspace


@pytest.fixture(scope="module")
def browser(server):
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture
def page(server, browser):
    base, token, _ = server
    context = browser.new_context(viewport={"width": W, "height": H})
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.dialogs = []  # type: ignore[attr-defined]

    def on_dialog(d):
        pg.dialogs.append(d.type)  # type: ignore[attr-defined]
        d.accept() if d.type == "beforeunload" else d.dismiss()
    pg.on("dialog", on_dialog)
    pg.set_default_timeout(LOADED_MS)
    pg.requests = []  # type: ignore[attr-defined]
    pg.on("request", lambda r: pg.requests.append((r.method, r.url)))  # type: ignore[attr-defined]
    pg.goto(f"{base}/?token={token}")
    pg.wait_for_selector(".react-flow__node", timeout=FIRST_LOAD_MS)
    yield pg
    assert not errors, errors
    context.close()


@contextlib.contextmanager
def module_page(server, size: tuple[int, int], timeout_ms: float):
    """A page of its own browser on the workbench of ``server``, at ``size`` (px), once its first graph is
    drawn (a module's page: a graph its tests open is not replaced by it); no page error by its end."""
    base, token, _ = server
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        context = browser.new_context(viewport={"width": size[0], "height": size[1]})
        pg = context.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.on("dialog", lambda d: d.accept() if d.type == "beforeunload" else d.dismiss())
        pg.set_default_timeout(timeout_ms)
        pg.goto(f"{base}/?token={token}")
        pg.wait_for_selector(".react-flow__node", timeout=FIRST_LOAD_MS)
        yield pg
        assert not errors, errors
        context.close()
        browser.close()


def open_graph(page, graph: dict) -> None:
    """Open ``graph`` and wait until its nodes are drawn and fitted on screen (as the editor fits an opened one).

    Its own nodes, measured: the previous graph's, still drawn for a moment, would let the fit run before
    they are measured, where it does nothing (the view then stays where the previous graph was fitted)."""
    page.evaluate("(d) => window.__mocapflow.openDoc(d, null)", graph)
    page.wait_for_function("""(ids) => ids.every((id) => { const e = document.querySelector(`.react-flow__node-mf[data-id="${id}"]`);
        return e && getComputedStyle(e).visibility !== 'hidden'; })
        && document.querySelectorAll('.react-flow__node-mf').length === ids.length""", arg=list(graph["nodes"]))
    fit_view(page, padding=0.15)


def set_viewport(page, x: float, y: float, zoom: float) -> None:
    """Move the canvas's view to ``(x, y)`` at ``zoom`` and wait until the nodes are drawn there."""
    page.evaluate("(v) => window.__mocapflow.rf.setViewport(v)", {"x": x, "y": y, "zoom": zoom})
    page.wait_for_function("""([x, y, zoom]) => { const m = new DOMMatrix(getComputedStyle(
        document.querySelector('.react-flow__viewport')).transform);
        return Math.abs(m.a - zoom) < 1e-6 && Math.abs(m.e - x) < 1e-6 && Math.abs(m.f - y) < 1e-6; }""", arg=[x, y, zoom])


def run_and_wait(page, button: str = "btn-run", timeout_ms: float = 90000) -> None:
    page.get_by_test_id(button).click()
    page.wait_for_function("() => ['finished', 'failed', 'cancelled'].includes(document.querySelector('[data-testid=run-status]')?.dataset.status)",
                           timeout=timeout_ms)


def edges_of(d: dict) -> set[tuple[str, str, str, str]]:
    return {(e["from"]["node"], e["from"]["pin"], e["to"]["node"], e["to"]["pin"]) for e in d["edges"]}


def node_(type_id: str, x: float, y: float, **settings) -> dict:
    return {"type": type_id, "settings": settings, "ui": {"pos": [x, y]}}


def wire(a: str, ap: str, b: str, bp: str) -> dict:
    return {"from": {"node": a, "pin": ap}, "to": {"node": b, "pin": bp}}


CHAIN = {"format": "mocapflow-graph", "version": 1, "name": "chain", "annotations": [], "nodes": {
    "src": node_("mocapflow.synthetic.knee", 0, 0, frames=256),
    "noise": node_("mocapflow.noise.euler", 300, 0),
    "bw": node_("mocapflow.denoise.butterworth", 600, 0),
    "pos": node_("mocapflow.kinematics.positions", 600, 200)},
    "edges": [wire("src", "out", "noise", "motion"), wire("noise", "out", "bw", "motion"), wire("noise", "out", "pos", "motion")]}


# ---- the layout -----------------------------------------------------------------------------------------

def test_1280x720_has_no_horizontal_overflow_and_every_toolbar_control_on_screen(page):
    frames(page)
    assert page.evaluate("() => document.documentElement.scrollWidth") <= W
    assert page.evaluate("() => document.body.scrollWidth") <= W
    controls = page.get_by_test_id("toolbar").locator("button, .run-status, [data-testid=status]")
    assert controls.count() >= 14
    for i in range(controls.count()):
        box = controls.nth(i).bounding_box()
        assert box, f"toolbar control {i} is not shown"
        assert box["x"] >= 0 and box["x"] + box["width"] <= W + 0.5 and box["y"] + box["height"] <= H, (i, box)
    # the canvas keeps most of the screen: no minimap by default, and room for the graph
    canvas = page.get_by_test_id("canvas").bounding_box()
    assert canvas["width"] > 700 and canvas["height"] > 250, canvas
    assert page.locator(".react-flow__minimap").count() == 0
    page.get_by_test_id("toggle-minimap").click()
    page.locator(".react-flow__minimap").wait_for()
    # a run's status and the progress stay on screen too
    open_graph(page, CHAIN)
    run_and_wait(page)
    for tid in ("run-status", "run-progress", "status", "btn-cancel"):
        box = page.get_by_test_id(tid).bounding_box()
        assert box and box["x"] + box["width"] <= W + 0.5 and box["y"] + box["height"] <= H, (tid, box)
    assert page.evaluate("() => document.documentElement.scrollWidth") <= W


def test_panels_resize_collapse_and_are_remembered(page):
    side = page.locator(".side-col")
    w0 = side.bounding_box()["width"]
    x, y = center(page.get_by_test_id("split-side"))
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x - 120, y, steps=6)
    page.mouse.up()
    w1 = side.bounding_box()["width"]
    assert abs(w1 - (w0 + 120)) < 8, (w0, w1)
    bottom = page.locator(".bottom-wrap")
    h0 = bottom.bounding_box()["height"]
    x, y = center(page.get_by_test_id("split-bottom"))
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x, y + 80, steps=6)
    page.mouse.up()
    h1 = bottom.bounding_box()["height"]
    assert abs(h1 - (h0 - 80)) < 8, (h0, h1)
    canvas_w = page.get_by_test_id("canvas").bounding_box()["width"]
    page.get_by_test_id("toggle-side").click()
    page.wait_for_function("(w) => document.querySelector('[data-testid=canvas]').getBoundingClientRect().width > w",
                           arg=canvas_w + w1 - 10)
    page.reload()
    page.wait_for_selector(".react-flow__node", timeout=FIRST_LOAD_MS)
    assert page.locator(".side-col").bounding_box()["width"] < 2  # still collapsed
    page.get_by_test_id("toggle-side").click()
    assert abs(page.locator(".side-col").bounding_box()["width"] - w1) < 3
    assert abs(page.locator(".bottom-wrap").bounding_box()["height"] - h1) < 3
    page.evaluate("() => localStorage.removeItem('mocapflow.layout')")


def test_each_api_get_is_sent_once_on_load(page):
    gets = [u.split("/api/", 1)[1].split("?")[0] for m, u in page.requests if m == "GET" and "/api/" in u]  # type: ignore[attr-defined]
    for what in ("catalog", "types/assignable"):
        assert gets.count(what) == 1, gets
    graph_gets = [g for g in gets if g.startswith("graphs/")]
    assert len(graph_gets) == len(set(graph_gets)), gets


# ---- habits -------------------------------------------------------------------------------------------

def test_shortcut_help_lists_every_shortcut_and_esc_closes_it(page):
    page.locator(".react-flow__pane").click(position={"x": 30, "y": 30})
    page.keyboard.press("?")
    dialog = page.get_by_test_id("help-dialog")
    dialog.wait_for()
    text = dialog.inner_text()
    for keys in ("Ctrl+Z", "Ctrl+C", "Ctrl+V", "Ctrl+S", "Ctrl+G", "Ctrl+Shift+G", "Delete", "Ctrl+Enter", "Ctrl+Shift+Enter", "Shift+A", "Esc", "?"):
        assert keys in text, keys
    assert dialog.locator("[data-testid^=shortcut-]").count() >= 17
    page.keyboard.press("Escape")
    dialog.wait_for(state="detached")
    page.get_by_test_id("btn-help").click()
    page.get_by_test_id("help-dialog").wait_for()
    page.keyboard.press("Escape")
    page.get_by_test_id("help-dialog").wait_for(state="detached")


def test_palette_search_matches_titles_and_categories(page):
    search = page.get_by_test_id("palette-search")
    search.fill("filter")
    for type_id in ("mocapflow.denoise.butterworth", "mocapflow.denoise.tangent"):
        assert page.get_by_test_id(f"palette-item-{type_id}").is_visible(), type_id
    assert page.get_by_test_id("palette-item-mocapflow.io.read").count() == 0
    search.fill("sinks")  # a category
    assert page.get_by_test_id("palette-item-mocapflow.sink.table").is_visible()
    assert page.get_by_test_id("palette-item-mocapflow.denoise.butterworth").count() == 0
    search.fill("")


def test_context_menus_of_canvas_node_and_wire(page):
    open_graph(page, CHAIN)
    page.locator(".react-flow__pane").click(button="right", position={"x": 500, "y": 300})
    menu = page.get_by_test_id("context-menu")
    menu.wait_for()
    ids = [e.get_attribute("data-testid") for e in menu.locator(".context-item").all()]
    assert ids == ["ctx-add-node", "ctx-add-comment", "ctx-add-frame", "ctx-paste", "ctx-fit", "ctx-minimap"], ids
    page.keyboard.press("Escape")
    menu.wait_for(state="detached")
    # a node's menu deletes it
    page.get_by_test_id("node-pos").click(button="right")
    page.get_by_test_id("ctx-delete").click()
    page.wait_for_function("() => !('pos' in window.__mocapflow.getDoc().nodes)")
    # a wire's menu deletes it
    page.get_by_test_id("rf__edge-noise.out->bw.motion").click(button="right", force=True)
    page.get_by_test_id("ctx-delete").click()
    page.wait_for_function("() => window.__mocapflow.getDoc().edges.length === 1")
    assert edges_of(doc(page)) == {("src", "out", "noise", "motion")}


def test_comments_are_the_documents_annotations(page):
    open_graph(page, CHAIN)
    page.locator(".react-flow__pane").click(button="right", position={"x": 420, "y": 260})
    page.get_by_test_id("ctx-add-comment").click()
    area = page.get_by_test_id("note-text-0")
    area.wait_for()
    area.fill("Butterworth at 6 Hz, as in the paper")
    page.locator(".react-flow__pane").click(position={"x": 40, "y": 40})
    page.wait_for_function("() => window.__mocapflow.getDoc().annotations.length === 1")
    a = doc(page)["annotations"][0]
    assert a["text"] == "Butterworth at 6 Hz, as in the paper"
    assert isinstance(a["ui"]["pos"], list) and len(a["ui"]["pos"]) == 2
    assert "Butterworth at 6 Hz" in page.get_by_test_id("note-0").inner_text()
    # Ctrl+Z takes it back, and a saved file keeps it
    page.keyboard.press("Control+z")
    page.wait_for_function("() => window.__mocapflow.getDoc().annotations.length === 1 && window.__mocapflow.getDoc().annotations[0].text === ''")
    page.keyboard.press("Control+Shift+z")
    page.wait_for_function("() => window.__mocapflow.getDoc().annotations[0]?.text.startsWith('Butterworth')")
    page.get_by_test_id("note-0").click()
    selected_on_canvas(page, "annotation#0")
    page.keyboard.press("Delete")
    page.wait_for_function("() => window.__mocapflow.getDoc().annotations.length === 0")


def test_a_wire_dropped_on_the_canvas_searches_for_nodes_that_fit(page):
    open_graph(page, CHAIN)
    x0, y0 = center(page.get_by_test_id("handle-bw-out-out"))
    box = page.get_by_test_id("canvas").bounding_box()
    x1, y1 = box["x"] + box["width"] * 0.4, box["y"] + box["height"] - 30  # below the nodes, clear of the controls
    assert page.evaluate("([x, y]) => document.elementFromPoint(x, y).classList.contains('react-flow__pane')", [x1, y1])
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move(x1, y1, steps=8)
    page.mouse.up()
    quick = page.get_by_test_id("quick-add")
    quick.wait_for()
    assert "Motion" in page.get_by_test_id("quick-add-title").inner_text()
    page.get_by_test_id("quick-add-search").fill("")
    items = [t.get_attribute("data-testid") for t in quick.locator(".quick-add-item").all()]
    assert items and not any(i.endswith(("mocapflow.io.read", "mocapflow.sweep", "mocapflow.measure.merge")) for i in items), items
    page.get_by_test_id("quick-add-search").fill("joint positions")
    page.get_by_test_id("quick-add-item-mocapflow.kinematics.positions").click()
    page.wait_for_function("() => 'positions1' in window.__mocapflow.getDoc().nodes")
    assert ("bw", "out", "positions1", "motion") in edges_of(doc(page))


def test_run_up_to_the_selected_node_and_the_run_history(page):
    open_graph(page, CHAIN)
    page.get_by_test_id("node-noise").click()
    run_and_wait(page, "btn-run-selected")
    assert page.get_by_test_id("run-status").get_attribute("data-status") == "finished"
    for n in ("src", "noise"):
        assert page.get_by_test_id(f"state-{n}").get_attribute("data-state") in ("done", "cached"), n
    assert page.get_by_test_id("state-bw").count() == 0 and page.get_by_test_id("state-pos").count() == 0  # not needed, not run
    assert page.get_by_test_id("status").inner_text() == "run finished"  # no stale "running…"
    # the right-click menu runs up to a node too
    page.get_by_test_id("node-bw").click(button="right")
    page.get_by_test_id("ctx-run-to").click()
    page.wait_for_function("() => ['done', 'cached'].includes(document.querySelector('[data-testid=state-bw]')?.dataset.state)"
                           " && document.querySelector('[data-testid=run-status]')?.dataset.status === 'finished'", timeout=60000)
    page.get_by_test_id("tab-runs").click()
    hist = page.get_by_test_id("run-history")
    page.wait_for_function("() => document.querySelectorAll('[data-testid=run-history] .history-row').length >= 2")
    first = hist.locator(".history-row").first.inner_text()
    assert "finished" in first and "chain" in first, first
    # an earlier run can be looked at again: its states (bw did not run in it) and its results
    hist.locator(".history-row").nth(1).click()
    page.wait_for_function("() => !document.querySelector('[data-testid=state-bw]') && document.querySelector('[data-testid=state-noise]')")
    page.get_by_test_id("handle-noise-out-out").click()
    page.wait_for_selector("[data-testid=view-plot] canvas")


def test_progress_counts_are_honest(page):
    """The run store, fed the events of a cancelled stream: no total before the stream's end, cancelled
    jobs apart from finished ones, and a node that finished some items says so."""
    res = page.evaluate("""() => {
        const s = window.__mocapflow.runStore;
        s.reset(); s.plan(['a', 'b', 'c']);
        const ev = (kind, node, item) => s.apply({kind, run_id: 'r', node, item, time: 100 + (item ?? 0), data: null});
        ev('run-started', null, null);
        for (let i = 0; i < 7; i++) { ev('finished', 'a', i); ev('queued', 'b', i); ev('started', 'b', i); }
        for (let i = 0; i < 5; i++) ev('finished', 'b', i);
        const mid = {b: {...s.get('b')}, run: {...s.overallProgress()}};
        s.settle('cancelled', 110);
        return {mid, b: s.get('b'), c: s.get('c'), run: s.overallProgress()};
    }""")
    assert res["mid"]["b"]["state"] == "running" and res["mid"]["b"]["done"] == 5 and res["mid"]["b"]["total"] is None
    assert res["mid"]["run"]["fraction"] is None and res["mid"]["run"]["items"] == 7
    assert res["b"]["state"] == "done" and res["b"]["done"] == 5 and res["b"]["cancelled"] == 2 and res["b"]["total"] == 7
    assert res["c"]["state"] == "cancelled"
    assert res["run"]["fraction"] == 1 and res["run"]["ended"] == 110
    # and what a badge says about it
    open_graph(page, {"format": "mocapflow-graph", "version": 1, "name": "p", "annotations": [], "edges": [],
                      "nodes": {"b": node_("mocapflow.noise.euler", 0, 0)}})
    page.evaluate("""() => { const s = window.__mocapflow.runStore; s.reset(); s.plan(['b']);
        for (let i = 0; i < 7; i++) s.apply({kind: 'started', run_id: 'r', node: 'b', item: i, time: 1, data: null});
        for (let i = 0; i < 5; i++) s.apply({kind: 'finished', run_id: 'r', node: 'b', item: i, time: 2, data: null}); }""")
    assert page.get_by_test_id("state-b").inner_text().strip() == "running 5 done"
    page.evaluate("() => window.__mocapflow.runStore.settle('cancelled', 3)")
    page.wait_for_function("() => document.querySelector('[data-testid=state-b]')?.textContent.includes('cancelled')")
    assert page.get_by_test_id("state-b").inner_text().strip() == "done 5/7 · 2 cancelled"


def test_a_real_run_shows_overall_progress_with_elapsed_time(page):
    open_graph(page, CHAIN)
    run_and_wait(page)
    bar = page.get_by_test_id("run-progress")
    assert bar.get_attribute("data-fraction") == "1"
    text = page.get_by_test_id("run-progress-text").inner_text()
    assert text.startswith("4/4 nodes · ") and text.endswith(" s"), text
    assert page.get_by_test_id("state-bw").get_attribute("data-total") == "1"


def test_a_failed_run_says_cannot_run_once_and_esc_closes_the_error(page):
    bad = json.loads(json.dumps(CHAIN))
    bad["nodes"]["noise"]["settings"]["sigma_deg"] = 500
    open_graph(page, bad)
    page.get_by_test_id("btn-run").click()
    page.wait_for_function("() => document.querySelector('[data-testid=status]')?.textContent.includes('cannot run')")
    status = page.get_by_test_id("status").inner_text()
    assert status.count("cannot run") == 1, status
    # a runtime failure: the error dialog closes with Esc
    open_graph(page, {"format": "mocapflow-graph", "version": 1, "name": "f", "annotations": [], "edges": [],
                      "nodes": {"read": node_("mocapflow.io.read", 0, 0, path="data/missing.bvh")}})
    run_and_wait(page)
    page.get_by_test_id("state-read").click()
    page.get_by_test_id("error-dialog").wait_for()
    page.keyboard.press("Escape")
    page.get_by_test_id("error-dialog").wait_for(state="detached")


def test_closing_with_unsaved_edits_asks_first(page):
    open_graph(page, CHAIN)
    page.get_by_test_id("node-bw").click()
    page.get_by_test_id("setting-order").fill("3")
    page.get_by_test_id("dirty-marker").wait_for()
    assert page.dialogs == []  # type: ignore[attr-defined]
    page.reload()
    page.wait_for_selector(".react-flow__node", timeout=FIRST_LOAD_MS)
    assert page.dialogs == ["beforeunload"]  # type: ignore[attr-defined]
    page.evaluate("() => localStorage.removeItem('mocapflow.autosave')")


# ---- views --------------------------------------------------------------------------------------------

def plotted_labels(page, view_id: str) -> list[str]:
    return page.evaluate("""async (id) => { const u = (await window.__mocapflow.views()).plotOf(id);
        return u ? u.series.slice(1).map(s => s.label) : null; }""", view_id)


def test_mot_channels_plot_and_are_chosen_with_a_search(page, server, shared_data):
    _, _, workspace = server
    (workspace / "data").mkdir(exist_ok=True)
    shutil.copy(shared_data / "opensim" / "gait2354_subject01_walk1_ik.mot", workspace / "data" / "ik.mot")
    open_graph(page, {"format": "mocapflow-graph", "version": 1, "name": "ik", "annotations": [], "edges": [],
                      "nodes": {"ik": node_("mocapflow.io.read", 0, 0, path="data/ik.mot")}})
    run_and_wait(page)
    page.get_by_test_id("handle-ik-out-out").click()
    page.wait_for_selector("[data-testid=view-plot] canvas")
    view_id = page.locator("[data-testid=view-plot]").last.get_attribute("data-view")
    page.wait_for_function("async (id) => ((await window.__mocapflow.views()).plotOf(id)?.series.length ?? 0) > 1", arg=view_id)
    labels = plotted_labels(page, view_id)
    assert len(labels) == 6 and labels[0].endswith("pelvis_tilt"), labels
    assert canvas_ink(page, f"[data-view={view_id}] canvas") > 0.01
    page.get_by_test_id("plot-pick").click()
    page.get_by_test_id("plot-pick-search").fill("knee")
    assert page.get_by_test_id("plot-pick-pop").locator(".picker-item").count() == 2
    page.get_by_test_id("plot-pick-item-knee_angle_r").locator("input").check()
    page.wait_for_function("async (id) => (await window.__mocapflow.views()).plotOf(id)?.series.some(s => s.label?.endsWith('knee_angle_r'))", arg=view_id)
    assert len(plotted_labels(page, view_id)) == 7
    assert page.evaluate("async (id) => (await window.__mocapflow.views()).plotOf(id).axes[1].label", view_id).startswith("deg")


def test_a_figure_sink_shows_its_png_inline(page):
    open_graph(page, {"format": "mocapflow-graph", "version": 1, "name": "fig", "annotations": [],
                      "nodes": {"src": node_("mocapflow.synthetic.knee", 0, 0, frames=128),
                                "fig": node_("mocapflow.sink.figure", 300, 0, path="figs/knee.png")},
                      "edges": [wire("src", "out", "fig", "a")]})
    run_and_wait(page)
    assert page.get_by_test_id("run-status").get_attribute("data-status") == "finished"
    page.get_by_test_id("node-fig").dblclick()
    img = page.get_by_test_id("view-image-img")
    img.wait_for()
    page.wait_for_function("() => document.querySelector('[data-testid=view-image-img]')?.naturalWidth > 100")
    assert "figs/knee.png" in page.get_by_test_id("image-view").inner_text()


def test_bypass_a_node_and_its_input_passes_through(page):
    open_graph(page, CHAIN)
    page.get_by_test_id("node-noise").click(button="right")
    page.get_by_test_id("ctx-bypass").click()
    page.get_by_test_id("bypassed-noise").wait_for()
    assert doc(page)["nodes"]["noise"]["ui"]["bypass"] is True  # kept in the file
    run_and_wait(page)
    assert page.get_by_test_id("run-status").get_attribute("data-status") == "finished"
    assert page.get_by_test_id("state-noise").count() == 0  # it did not run
    for n in ("src", "bw", "pos"):
        assert page.get_by_test_id(f"state-{n}").get_attribute("data-state") in ("done", "cached"), n
    # Ctrl+B takes the bypass back; a source has nothing to pass through
    page.get_by_test_id("node-noise").click()
    selected_on_canvas(page, "noise")
    page.keyboard.press("Control+b")
    page.wait_for_function("() => !window.__mocapflow.getDoc().nodes.noise.ui.bypass")
    page.get_by_test_id("node-src").click()
    selected_on_canvas(page, "src")
    page.keyboard.press("Control+b")
    page.get_by_test_id("btn-run").click()
    page.wait_for_function("() => document.querySelector('[data-testid=status]')?.textContent.includes('cannot be bypassed')")


def test_joint_names_come_from_the_data_and_a_one_joint_player_says_why_it_is_empty(page):
    open_graph(page, {"format": "mocapflow-graph", "version": 1, "name": "names", "annotations": [],
                      "nodes": {"src": node_("mocapflow.synthetic.knee", 0, 0, frames=128),
                                "chan": node_("mocapflow.convert.joint_channel", 300, 0)},
                      "edges": [wire("src", "out", "chan", "motion")]})
    page.get_by_test_id("node-chan").click()
    assert page.get_by_test_id("pick-joint").count() == 0  # no run yet: free text only
    run_and_wait(page)
    page.get_by_test_id("node-src").click()
    page.get_by_test_id("node-chan").click()
    pick = page.get_by_test_id("pick-joint")
    pick.wait_for()
    assert [o for o in pick.locator("option").all_inner_texts() if o != "▾"] == ["knee"]
    pick.select_option("knee")
    page.wait_for_function("() => window.__mocapflow.getDoc().nodes.chan.settings.joint === 'knee'")
    page.get_by_test_id("setting-joint").fill("free text stays allowed")
    page.wait_for_function("() => window.__mocapflow.getDoc().nodes.chan.settings.joint === 'free text stays allowed'")
    # the one-joint motion in the player: a note instead of an empty grid
    page.get_by_test_id("handle-src-out-out").click()
    page.get_by_test_id("open-player").click()
    note = page.get_by_test_id("player-empty")
    note.wait_for()
    assert "1 joint (knee)" in note.inner_text() and "plot" in note.inner_text()


def test_markers_are_chosen_with_a_search_and_four_views_fit(page, server, shared_data):
    _, _, workspace = server
    (workspace / "data").mkdir(exist_ok=True)
    shutil.copy(shared_data / "opensim" / "gait2354_subject01_walk1.trc", workspace / "data" / "walk.trc")
    open_graph(page, {"format": "mocapflow-graph", "version": 1, "name": "trc", "annotations": [], "edges": [],
                      "nodes": {"trc": node_("mocapflow.io.read", 0, 0, path="data/walk.trc")}})
    run_and_wait(page)
    page.get_by_test_id("handle-trc-out-out").click()  # markers open in the player
    page.get_by_test_id("open-plot").click()
    page.wait_for_selector("[data-testid=view-plot] canvas")
    view_id = page.locator("[data-testid=view-plot]").last.get_attribute("data-view")
    page.wait_for_function("async (id) => ((await window.__mocapflow.views()).plotOf(id)?.series.length ?? 0) === 4", arg=view_id)
    first = plotted_labels(page, view_id)
    assert [lab.split()[-1] for lab in first] == ["x", "y", "z"]  # the first marker's coordinates
    view = page.locator(f"[data-view={view_id}]")
    view.get_by_test_id("plot-pick").click()
    view.get_by_test_id("plot-pick-search").fill("heel")
    heels = view.locator(".picker-item").all_inner_texts()
    assert heels and all("heel" in h.lower() for h in heels), heels
    view.locator(".picker-item input").first.check()
    page.wait_for_function("async (id) => (await window.__mocapflow.views()).plotOf(id)?.series.length === 7", arg=view_id)
    assert "heel" in " ".join(plotted_labels(page, view_id)[3:]).lower()
    # four views side by side stay on screen at 1280x720
    page.get_by_test_id("handle-trc-out-out").click()
    page.get_by_test_id("handle-trc-out-out").click()
    page.wait_for_function("() => document.querySelectorAll('.view').length === 4")
    for i in range(4):
        box = page.locator(".view").nth(i).bounding_box()
        assert box["x"] >= 0 and box["x"] + box["width"] <= W + 0.5, (i, box)
    assert page.evaluate("() => document.documentElement.scrollWidth") <= W


def test_a_stream_run_ends_with_known_totals_per_node_and_overall(page, server):
    from test_web_e2e import FLIP_BVH
    _, _, workspace = server
    folder = workspace / "data" / "many"
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(12):
        (folder / f"t{i:02d}.bvh").write_text(FLIP_BVH)
    open_graph(page, {"format": "mocapflow-graph", "version": 1, "name": "stream", "annotations": [],
                      "nodes": {"files": node_("mocapflow.io.folder", 0, 0, pattern="data/many/*.bvh"),
                                "motion": node_("mocapflow.select.motion", 300, 0),
                                "noise": node_("mocapflow.noise.euler", 600, 0)},
                      "edges": [wire("files", "out", "motion", "recording"), wire("motion", "out", "noise", "motion")]})
    run_and_wait(page)
    badge = page.get_by_test_id("state-noise")
    assert badge.get_attribute("data-state") == "done"
    assert (badge.get_attribute("data-done"), badge.get_attribute("data-total"), badge.get_attribute("data-cancelled")) == ("12", "12", "0")
    assert badge.inner_text().strip() == "done 12/12"
    assert page.get_by_test_id("run-progress-text").inner_text().startswith("12 of 12 item(s) through · ")
    page.get_by_test_id("tab-runs").click()
    page.wait_for_function("() => document.querySelector('[data-testid=run-history] .history-row')?.textContent.includes('36 finished')")


def test_coloured_frames_lie_behind_nodes_and_resize(page):
    open_graph(page, CHAIN)
    src = page.get_by_test_id("node-src").bounding_box()
    pane = page.locator(".react-flow__pane").bounding_box()
    page.locator(".react-flow__pane").click(button="right", position={"x": src["x"] - pane["x"] - 30, "y": src["y"] - pane["y"] - 30})
    page.get_by_test_id("ctx-add-frame").click()
    frame = page.get_by_test_id("note-0")
    frame.wait_for()
    a = doc(page)["annotations"][0]
    assert a["ui"]["frame"] is True and a["ui"]["size"] == [420, 260]
    box = frame.bounding_box()
    assert box["width"] > 40 and box["height"] > 25
    # the node inside the frame is still the one a click reaches
    page.get_by_test_id("node-src").click()
    page.get_by_test_id("settings-panel").wait_for()
    # colour it from its menu
    frame.click(button="right", position={"x": 5, "y": 5})
    page.get_by_test_id("ctx-colour-green").click()
    page.wait_for_function("() => window.__mocapflow.getDoc().annotations[0].ui.color === '#2ecc71'")
    # resize it by its corner
    frame.click(position={"x": 5, "y": 5})
    corner = page.locator(".react-flow__resize-control.bottom.right").first
    corner.wait_for()
    x, y = center(corner)
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 60, y + 40, steps=6)
    page.mouse.up()
    page.wait_for_function("() => { const s = window.__mocapflow.getDoc().annotations[0].ui.size; return s[0] > 420 && s[1] > 260; }")


def test_pins_stay_grabbable_when_zoomed_out(page):
    open_graph(page, CHAIN)
    handle = page.get_by_test_id("handle-bw-in-motion")
    set_viewport(page, 100, 100, 1)
    near = handle.bounding_box()
    set_viewport(page, 100, 100, 0.3)
    far = handle.bounding_box()
    assert near["width"] >= 10
    assert far["width"] >= 8 and far["width"] > 2 * 0.3 * near["width"], (near, far)  # not shrunk with the zoom


GRID_PIXELS = """([x, y]) => {
  const c = document.querySelector('[data-testid=canvas-grid]');
  const d = c.getContext('2d').getImageData(x, y, 1, 1).data;
  return [d[0], d[1], d[2], d[3], c.width, c.height, c.clientWidth];
}"""


def test_the_dot_grid_moves_and_scales_with_the_canvas(page):
    open_graph(page, CHAIN)
    set_viewport(page, 0, 0, 1)  # the grid is redrawn as the view moves, before the nodes are
    dot, gap = page.evaluate(GRID_PIXELS, [40, 60]), page.evaluate(GRID_PIXELS, [50, 70])
    assert dot[:4] == [106, 114, 128, 255], dot  # a dot every 20 flow units, on the opaque pane colour
    assert gap[3] == 255 and gap[:3] != dot[:3], gap
    assert dot[4] == dot[6] and dot[5] > 100  # the bitmap is the pane's size, at one device pixel per pixel
    set_viewport(page, 7, 3, 1)
    assert page.evaluate(GRID_PIXELS, [47, 63])[:3] == dot[:3]  # moved with the viewport
    assert page.evaluate(GRID_PIXELS, [40, 60])[:3] != dot[:3]
    set_viewport(page, 0, 0, 0.5)  # 10 px apart: doubled to 20
    assert page.evaluate(GRID_PIXELS, [40, 60])[:3] == dot[:3] and page.evaluate(GRID_PIXELS, [50, 60])[:3] != dot[:3]


def test_mute_a_node_and_what_needs_it_does_not_run(page):
    open_graph(page, CHAIN)
    page.get_by_test_id("node-noise").click(button="right")
    page.get_by_test_id("ctx-mute").click()
    page.get_by_test_id("muted-noise").wait_for()
    assert doc(page)["nodes"]["noise"]["ui"]["mute"] is True
    run_and_wait(page)
    assert page.get_by_test_id("run-status").get_attribute("data-status") == "finished"
    assert page.get_by_test_id("state-src").get_attribute("data-state") in ("done", "cached")
    for n in ("noise", "bw", "pos"):
        assert page.get_by_test_id(f"state-{n}").count() == 0, n
    page.get_by_test_id("node-noise").click()
    selected_on_canvas(page, "noise")
    page.keyboard.press("Control+m")
    page.wait_for_function("() => !window.__mocapflow.getDoc().nodes.noise.ui.mute")
    page.get_by_test_id("node-src").click()
    selected_on_canvas(page, "src")
    page.keyboard.press("Control+m")
    page.get_by_test_id("btn-run").click()
    page.wait_for_function("() => document.querySelector('[data-testid=status]')?.textContent.includes('nothing to run')")


def test_a_new_user_opens_an_example_and_runs_it_at_1280x720(page):
    page.get_by_test_id("btn-open").click()
    page.get_by_test_id("graph-graphs/table1_denoising.json").click()
    page.wait_for_function("() => window.__mocapflow.getDoc().name.includes('table1')")
    page.get_by_test_id("btn-run").click()
    page.get_by_test_id("run-progress").wait_for()
    page.wait_for_function("() => document.querySelector('[data-testid=run-status]')?.dataset.status === 'finished'", timeout=240000)
    assert page.get_by_test_id("run-progress").get_attribute("data-fraction") == "1"
    states = page.evaluate("() => [...document.querySelectorAll('[data-testid^=state-]')].map(e => e.dataset.state)")
    assert states and all(s in ("done", "cached") for s in states), states
    assert page.get_by_test_id("status").inner_text() == "run finished"
    assert page.evaluate("() => document.documentElement.scrollWidth") <= W


SWEEP = {"format": "mocapflow-graph", "version": 1, "name": "sweep", "annotations": [], "nodes": {
    "sweep": node_("mocapflow.sweep", 0, 0, values="seed=0:40"),
    "knee": node_("mocapflow.synthetic.knee", 0, 200, frames=65536),
    "noise": node_("mocapflow.noise.euler", 300, 0, sigma_deg=2.0),
    "auto": node_("mocapflow.denoise.auto", 600, 0)},
    "edges": [wire("sweep", "out", "noise", "params"), wire("knee", "out", "noise", "motion"), wire("noise", "out", "auto", "motion")]}


def test_a_sweep_shows_its_item_total_from_the_start_and_an_estimate(page):
    """A sweep knows its 40 items: every count a node shows while running is out of 40, the overall bar gives
    a share and an estimate before the stream ends; after a cancel, finished items are counted apart from
    cancelled ones."""
    open_graph(page, SWEEP)
    page.evaluate("""() => { window.__badges = []; const seen = new Set();
        new MutationObserver(() => { for (const id of ['noise', 'auto']) {
            const b = document.querySelector(`[data-testid=state-${id}]`);
            const t = b && `${id}: ${b.textContent}`; if (t && !seen.has(t)) { seen.add(t); window.__badges.push(t); } } })
          .observe(document.body, {subtree: true, childList: true, characterData: true}); }""")
    page.get_by_test_id("btn-run").click()
    page.wait_for_function("() => Number(document.querySelector('[data-testid=state-auto]')?.dataset.done) >= 2", timeout=120000)
    status = page.get_by_test_id("run-status").get_attribute("data-status")
    text = page.get_by_test_id("run-progress-text").inner_text()
    fraction = float(page.get_by_test_id("run-progress").get_attribute("data-fraction"))
    badge = page.get_by_test_id("state-auto")
    done = int(badge.get_attribute("data-done"))
    page.get_by_test_id("btn-cancel").click()
    assert status == "running"
    assert badge.get_attribute("data-total") == "40" and 2 <= done < 40
    m = re.fullmatch(r"(\d+) of 40 item\(s\) through · [\d.]+ s · (\d+)% · about (.+) left", text)
    assert m, text
    assert 2 <= int(m.group(1)) < 40 and 0 < fraction < 1 and int(m.group(2)) == int(fraction * 100)
    # every count shown while it ran was out of the final total: never a growing one, never "n done"
    badges = page.evaluate("() => window.__badges")
    counted = [b for b in badges if re.search(r"\d", b.split(": ", 1)[1])]
    assert counted and all(re.search(r" \d+/40( |$)", b) for b in counted), badges
    page.wait_for_function("() => document.querySelector('[data-testid=run-status]')?.dataset.status === 'cancelled'", timeout=60000)
    final = badge.inner_text().strip()
    m = re.fullmatch(r"done (\d+)/40 · (\d+) cancelled", final)
    assert m, final
    assert int(m.group(1)) >= done and int(m.group(1)) + int(m.group(2)) <= 40
    assert int(badge.get_attribute("data-cancelled")) == int(m.group(2)) >= 1
    assert page.get_by_test_id("state-knee").inner_text().strip() == "done"  # a once-only node: one job, no count

"""The editor's small habits (issue 30, item 5) at a laptop's 1280x720, in Debian's chromium against a real
``mocapflow serve``: Ctrl+Shift+Enter runs up to the selected node and keeps it selected; Ctrl+S saves while
a settings field or a comment being written has the focus, with what was just typed; Esc closes the plot's channel picker; New and Open
clear the previous graph's views, log and run status; "+plot" opens a plot after the last one was closed; a
wire dropped on an occupied input replaces its link (one undo step); a new comment covers no node's title;
a node's description is its docstring's whole first paragraph (its literals set as code); the toolbar stays one row during a run.

Every click is at the element's visible centre, after :func:`seen.click_seen` checked that
``document.elementFromPoint`` there is that element; keys are pressed as a person presses them.
"""

from __future__ import annotations

import json
import re

import pytest
from seen import click_seen, seen_centre
from test_web_batch import WATCH_STATUS
from test_web_e2e import doc, fit_view, selected_on_canvas, sync_api
from test_web_workbench import CHAIN, browser, edges_of, open_graph, page, server  # noqa: F401 (fixtures)

pytestmark = pytest.mark.timeout(300)
ENDED = "() => ['finished', 'failed', 'cancelled'].includes(document.querySelector('[data-testid=run-status]')?.dataset.status)"


def status(page) -> str:
    return page.get_by_test_id("status").inner_text()


def run_all(page) -> None:
    """Run the whole graph with the toolbar's button and wait until it has ended well (this run, not one before)."""
    page.evaluate(WATCH_STATUS)
    click_seen(page, page.get_by_test_id("btn-run"))
    page.wait_for_function("() => window.__ended", timeout=90000)
    assert page.evaluate("() => window.__ended") == "finished"


def select_node(page, node_id: str) -> None:
    """Click ``node_id``'s title and wait until it is drawn selected, its settings shown."""
    click_seen(page, page.get_by_test_id(f"node-title-{node_id}"))
    selected_on_canvas(page, node_id)
    page.get_by_test_id("settings-panel").wait_for()


# ---- 1. Ctrl+Shift+Enter ----------------------------------------------------------------------------------

def test_ctrl_shift_enter_runs_up_to_the_selected_node_and_keeps_it_selected(page):
    open_graph(page, CHAIN)
    select_node(page, "noise")
    page.evaluate(WATCH_STATUS)  # the status this run ends with, once it was shown running (not the last run's)
    page.keyboard.press("Control+Shift+Enter")
    page.wait_for_function("() => window.__ended", timeout=90000)
    assert page.evaluate("() => window.__ended") == "finished", status(page)
    for n in ("src", "noise"):
        assert page.get_by_test_id(f"state-{n}").get_attribute("data-state") in ("done", "cached"), n
    assert page.get_by_test_id("state-bw").count() == 0 and page.get_by_test_id("state-pos").count() == 0
    # the node is still the selection: the key did not toggle it off, and pressing it again runs again
    assert page.locator(".react-flow__node.selected").evaluate_all("(ns) => ns.map((n) => n.dataset.id)") == ["noise"]
    assert page.get_by_test_id("settings-panel").is_visible()
    page.evaluate(WATCH_STATUS)  # (waiting for 'run finished' passed at once on the first run's text)
    page.keyboard.press("Control+Shift+Enter")
    page.wait_for_function("() => window.__ended", timeout=90000)
    assert page.evaluate("() => window.__ended") == "finished", status(page)
    assert page.locator(".react-flow__node.selected").evaluate_all("(ns) => ns.map((n) => n.dataset.id)") == ["noise"]


# ---- 2. Ctrl+S in a settings field ------------------------------------------------------------------------

def test_ctrl_s_while_typing_in_a_setting_saves_what_was_typed(page, server):
    workspace = server[2]
    open_graph(page, {**CHAIN, "name": "typed"})
    page.get_by_test_id("btn-saveas").click()
    click_seen(page, page.get_by_test_id("prompt-input"))
    page.keyboard.press("Control+a")
    page.keyboard.type("graphs/typed.json")
    page.keyboard.press("Enter")
    sync_api.expect(page.get_by_test_id("status")).to_have_text("saved graphs/typed.json")
    select_node(page, "bw")
    field = page.get_by_test_id("setting-cutoff_hz")
    click_seen(page, field)
    page.keyboard.press("Control+a")
    page.keyboard.type("4.5")
    assert page.evaluate("() => document.activeElement.dataset.testid") == "setting-cutoff_hz"
    page.keyboard.press("Control+s")
    page.wait_for_function("() => !document.querySelector('[data-testid=dirty-marker]')")
    sync_api.expect(page.get_by_test_id("status")).to_have_text("saved graphs/typed.json")
    saved = json.loads((workspace / "graphs" / "typed.json").read_text())
    assert saved["nodes"]["bw"]["settings"]["cutoff_hz"] == 4.5
    # the field keeps the focus and the text typed; typing on and saving again saves that
    assert page.evaluate("() => document.activeElement.dataset.testid") == "setting-cutoff_hz"
    page.keyboard.type("5")
    page.keyboard.press("Control+s")
    page.wait_for_function("() => !document.querySelector('[data-testid=dirty-marker]')")
    assert json.loads((workspace / "graphs" / "typed.json").read_text())["nodes"]["bw"]["settings"]["cutoff_hz"] == 4.55


def test_ctrl_s_while_writing_a_comment_saves_its_text(page, server):
    workspace = server[2]
    open_graph(page, {**CHAIN, "name": "noted"})
    click_seen(page, page.get_by_test_id("btn-saveas"))
    click_seen(page, page.get_by_test_id("prompt-input"))
    page.keyboard.press("Control+a")
    page.keyboard.type("graphs/noted.json")
    page.keyboard.press("Enter")
    sync_api.expect(page.get_by_test_id("status")).to_have_text("saved graphs/noted.json")
    click_seen(page, page.locator(".react-flow__pane"))
    page.keyboard.press("c")
    area = page.get_by_test_id("note-text-0")
    area.wait_for()
    page.wait_for_function("(el) => el === document.activeElement", arg=area.element_handle(), timeout=5000)
    page.keyboard.type("cut-off lowered for the slow walk")
    page.keyboard.press("Control+s")
    page.wait_for_function("() => window.__mocapflow.getDoc().annotations[0]?.text === 'cut-off lowered for the slow walk'"
                           " && !document.querySelector('[data-testid=dirty-marker]')")
    saved = json.loads((workspace / "graphs" / "noted.json").read_text())
    assert [a["text"] for a in saved["annotations"]] == ["cut-off lowered for the slow walk"]


# ---- 4. New and Open start clean --------------------------------------------------------------------------

def views_log_and_status(page) -> dict:
    return page.evaluate("""() => ({
        views: document.querySelectorAll('[data-testid=views] .view').length,
        log: document.querySelectorAll('[data-testid=log-panel] .log-line').length,
        status: document.querySelector('[data-testid=run-status]')?.dataset.status ?? null,
        progress: !!document.querySelector('[data-testid=run-progress]'),
        states: document.querySelectorAll('[data-testid^=state-]').length})""")


def test_new_and_open_clear_the_previous_graphs_views_log_and_run_status(page):
    open_graph(page, CHAIN)
    run_all(page)
    click_seen(page, page.get_by_test_id("handle-noise-out-out"))
    page.wait_for_selector("[data-testid=view-plot] canvas")
    before = views_log_and_status(page)
    assert before["views"] == 1 and before["log"] >= 2 and before["status"] == "finished" and before["progress"], before
    click_seen(page, page.get_by_test_id("btn-new"))
    page.wait_for_function("() => document.querySelectorAll('.react-flow__node').length === 0")
    assert views_log_and_status(page) == {"views": 0, "log": 0, "status": None, "progress": False, "states": 0}
    assert not page.get_by_test_id("btn-run-selected").is_enabled()
    # an output pin of the new graph says to run first: no run is left to show it from
    # and Open: run the chain again, then open a saved graph from the dialog
    open_graph(page, CHAIN)
    run_all(page)
    click_seen(page, page.get_by_test_id("handle-bw-out-out"))
    page.wait_for_selector("[data-testid=view-plot] canvas")
    click_seen(page, page.get_by_test_id("btn-open"))
    dialog = page.get_by_test_id("open-dialog")
    dialog.locator(".file-row").first.wait_for()
    click_seen(page, dialog.locator(".file-row").first)
    page.wait_for_function("() => document.querySelector('[data-testid=status]').textContent.startsWith('opened ')")
    assert views_log_and_status(page) == {"views": 0, "log": 0, "status": None, "progress": False, "states": 0}


# ---- 5. +plot after the last plot closed ------------------------------------------------------------------

def test_plus_plot_opens_a_plot_after_the_last_one_was_closed(page):
    open_graph(page, CHAIN)
    run_all(page)
    select_node(page, "noise")
    click_seen(page, page.get_by_test_id("view-out"))
    page.wait_for_selector("[data-testid=view-plot] canvas")
    click_seen(page, page.get_by_test_id("close-view"))
    page.wait_for_function("() => !document.querySelector('[data-testid=views] .view')")
    click_seen(page, page.get_by_test_id("overlay-out"))
    page.wait_for_selector("[data-testid=view-plot] canvas")
    assert page.locator("[data-testid=views] .view").count() == 1
    assert page.locator(".view-title").inner_text() == "noise.out"
    # and "+plot" of another node adds to that plot, as it says
    select_node(page, "bw")
    click_seen(page, page.get_by_test_id("overlay-out"))
    sync_api.expect(page.locator(".view-title")).to_have_text("noise.out vs bw.out")
    assert page.locator("[data-testid=views] .view").count() == 1


# ---- 3. Esc closes the picker -----------------------------------------------------------------------------

def test_esc_closes_the_plots_picker_after_a_name_was_clicked_too(page):
    open_graph(page, {"format": "mocapflow-graph", "version": 1, "name": "c3d", "annotations": [], "edges": [],
                      "nodes": {"read": {"type": "mocapflow.io.read", "settings": {"path": "sample:c3d/c3dorg_Eb015pi.c3d"}, "ui": {"pos": [0, 0]}}}})
    run_all(page)
    click_seen(page, page.get_by_test_id("handle-read-out-out"))  # a recording opens in the player
    click_seen(page, page.get_by_test_id("view-player").get_by_test_id("open-plot"))
    plot = page.locator("[data-testid=view-plot]").last
    plot.locator(".u-over").wait_for()
    pick = plot.get_by_test_id("plot-pick")
    pop = page.get_by_test_id("plot-pick-pop")
    click_seen(page, pick)
    pop.wait_for()
    page.keyboard.press("Escape")
    pop.wait_for(state="detached")
    assert pick.evaluate("(el) => el === document.activeElement")
    # a name clicked (its box checked or unchecked), then Esc: still closes, and the editor's Esc did nothing else
    click_seen(page, pick)
    pop.wait_for()
    item = pop.locator(".picker-item").first
    was = item.locator("input").is_checked()
    click_seen(page, item)
    page.wait_for_function("([el, was]) => el.checked !== was", arg=[item.locator("input").element_handle(), was])
    page.keyboard.press("Escape")
    pop.wait_for(state="detached")
    assert page.locator("[data-testid=views] .view").count() == 2  # the player and the plot


# ---- 6. a wire dropped on an occupied input replaces its link ---------------------------------------------

def drag_wire(page, src, dst, check=None) -> None:
    """Drag a wire from pin ``src`` to pin ``dst`` as a person does: from and to their visible centres;
    ``check()`` runs with the pointer over ``dst``, before the button is let go."""
    x0, y0 = seen_centre(src)
    x1, y1 = seen_centre(dst)
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move((x0 + x1) / 2, (y0 + y1) / 2, steps=5)
    page.mouse.move(x1, y1, steps=5)
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    page.mouse.move(x1 + 1, y1, steps=1)
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    if check:
        check()
    page.mouse.up()


def test_a_wire_dropped_on_an_occupied_input_replaces_its_link_in_one_undo_step(page):
    open_graph(page, CHAIN)
    before = edges_of(doc(page))
    assert ("noise", "out", "bw", "motion") in before

    def marked():
        # the fed input says it takes the wire in place of its own; a free one that fits just glows; a Params one is dimmed
        assert {"compatible", "replaces"} <= set(page.get_by_test_id("handle-bw-in-motion").get_attribute("class").split())
        assert "incompatible" in page.get_by_test_id("handle-bw-in-params").get_attribute("class").split()
    drag_wire(page, page.get_by_test_id("handle-src-out-out"), page.get_by_test_id("handle-bw-in-motion"), marked)
    page.wait_for_function("() => window.__mocapflow.getDoc().edges.some(e => e.from.node === 'src' && e.to.node === 'bw')")
    assert edges_of(doc(page)) == before - {("noise", "out", "bw", "motion")} | {("src", "out", "bw", "motion")}
    assert "refused" not in status(page)
    sync_api.expect(page.locator("[data-testid='rf__edge-src.out->bw.motion']")).to_have_count(1)
    sync_api.expect(page.locator("[data-testid='rf__edge-noise.out->bw.motion']")).to_have_count(0)
    page.keyboard.press("Control+z")
    page.wait_for_function("() => !window.__mocapflow.getDoc().edges.some(e => e.from.node === 'src' && e.to.node === 'bw')")
    assert edges_of(doc(page)) == before
    # the help says so
    click_seen(page, page.get_by_test_id("btn-help"))
    assert "the new wire replaces it" in page.get_by_test_id("help-dialog").inner_text()


# ---- 7. a new comment covers no node's title --------------------------------------------------------------

BOXES = """() => [...document.querySelectorAll('.react-flow__node')].map((n) => {
    const r = n.getBoundingClientRect(); return {id: n.dataset.id, note: n.classList.contains('react-flow__node-note'),
    x: r.left, y: r.top, w: r.width, h: r.height}; })"""


def overlap(a: dict, b: dict) -> bool:
    return a["x"] < b["x"] + b["w"] and b["x"] < a["x"] + a["w"] and a["y"] < b["y"] + b["h"] and b["y"] < a["y"] + a["h"]


def gap(a: dict, b: dict) -> float:
    """The distance (px) between boxes ``a`` and ``b`` (0 when they touch or overlap)."""
    dx = max(b["x"] - (a["x"] + a["w"]), a["x"] - (b["x"] + b["w"]), 0)
    dy = max(b["y"] - (a["y"] + a["h"]), a["y"] - (b["y"] + b["h"]), 0)
    return (dx * dx + dy * dy) ** 0.5


def new_note(page, index: int) -> dict:
    """Wait for comment ``index`` to be drawn; the boxes of the nodes and of that comment (px)."""
    page.get_by_test_id(f"note-text-{index}").wait_for()
    page.wait_for_function("(i) => { const n = document.querySelector(`.react-flow__node[data-id='annotation#${i}']`);"
                           " return n && getComputedStyle(n).visibility !== 'hidden' && n.getBoundingClientRect().width > 200; }", arg=index)
    boxes = page.evaluate(BOXES)
    return {"note": next(b for b in boxes if b["id"] == f"annotation#{index}"), "nodes": [b for b in boxes if not b["note"]]}


TITLE_HIT = """(id) => { const n = document.querySelector(`.react-flow__node[data-id='${id}']`), r = n.getBoundingClientRect();
    const x = r.left + r.width / 2, y = r.top + Math.min(10, r.height / 4);
    return document.elementFromPoint(x, y)?.closest('.react-flow__node')?.dataset.id ?? null; }"""


def assert_titles_seen(page) -> None:
    """Each node's title bar (the middle of its top edge, however the node is drawn at this zoom) is the
    node's own, not a comment's."""
    for n in CHAIN["nodes"]:
        assert page.evaluate(TITLE_HIT, n) == n, n


def test_a_new_comment_covers_no_node_beside_the_selection_or_at_a_free_place(page):
    open_graph(page, CHAIN)
    # C with a node selected: beside it (the sides towards its neighbours are taken: above it), covering nothing
    select_node(page, "noise")
    page.keyboard.press("c")
    got = new_note(page, 0)
    note, nodes = got["note"], got["nodes"]
    assert not any(overlap(note, b) for b in nodes), got
    noise = next(b for b in nodes if b["id"] == "noise")
    assert gap(note, noise) < 60, (note, noise)
    page.keyboard.press("Escape")  # leaves the comment's text (empty: it stays, to be written later)
    assert_titles_seen(page)
    # C with nothing selected and a node at the middle of the canvas: the nearest free place, on screen
    click_seen(page, page.locator(".react-flow__pane"))
    page.wait_for_function("() => !document.querySelector('.react-flow__node.selected')")
    bw = next(b for b in nodes if b["id"] == "bw")
    canvas = page.get_by_test_id("canvas").bounding_box()
    page.evaluate("([x, y]) => { const v = window.__mocapflow.rf.getViewport(); window.__mocapflow.rf.setViewport({...v, x: v.x + x, y: v.y + y}); }",
                  [canvas["x"] + canvas["width"] / 2 - (bw["x"] + bw["w"] / 2), canvas["y"] + canvas["height"] / 2 - (bw["y"] + bw["h"] / 2)])
    page.wait_for_function("([x, y]) => document.elementFromPoint(x, y)?.closest('.react-flow__node')?.dataset.id === 'bw'",
                           arg=[canvas["x"] + canvas["width"] / 2, canvas["y"] + canvas["height"] / 2])
    page.keyboard.press("c")
    got = new_note(page, 1)
    note = got["note"]
    assert not any(overlap(note, b) for b in got["nodes"] if not b["id"].startswith("annotation")), got
    assert not overlap(note, next(b for b in page.evaluate(BOXES) if b["id"] == "annotation#0"))
    assert canvas["x"] <= note["x"] and note["x"] + note["w"] <= canvas["x"] + canvas["width"], (note, canvas)
    page.keyboard.press("Escape")
    # the canvas menu's comment, asked for just left of a node's title: moved off the node
    bw = next(b for b in page.evaluate(BOXES) if b["id"] == "bw")
    x, y = bw["x"] - 12, bw["y"] + 12
    assert page.evaluate("([x, y]) => document.elementFromPoint(x, y).classList.contains('react-flow__pane')", [x, y])
    page.mouse.click(x, y, button="right")
    click_seen(page, page.get_by_test_id("ctx-add-comment"))
    got = new_note(page, 2)
    assert not any(overlap(got["note"], b) for b in page.evaluate(BOXES) if b["id"] != "annotation#2"), got
    page.keyboard.press("Escape")
    fit_view(page, padding=0.15)  # every node and comment on screen: no comment over a node's title
    assert_titles_seen(page)
    assert len(doc(page)["annotations"]) == 3


# ---- 8. a node's description is its docstring's first paragraph ------------------------------------------

def test_a_nodes_description_is_its_docstrings_whole_first_paragraph(page):
    catalog = page.evaluate("""async () => (await fetch('/api/catalog', {headers: {Authorization:
        'Bearer ' + sessionStorage.getItem('mocapflow.token')}})).json()""")
    docs = {n["id"]: n["doc"].strip() for n in catalog["nodes"]}
    graph = {**CHAIN, "nodes": {**CHAIN["nodes"], "dist": {"type": "mocapflow.measure.distance", "settings": {}, "ui": {"pos": [300, 250]}}}}
    open_graph(page, graph)
    # noise: one paragraph wrapped over three lines in the source; distance: two paragraphs, the first wrapped
    for node, type_id in (("noise", "mocapflow.noise.euler"), ("dist", "mocapflow.measure.distance")):
        first = docs[type_id].split("\n\n")[0]
        assert first.count("\n") >= 1, first
        select_node(page, node)
        text = page.get_by_test_id("node-doc")
        shown = " ".join(line.strip() for line in first.splitlines())
        sync_api.expect(text).to_have_text(shown.replace("``", ""))  # reST literals set as code
        assert text.locator("code").all_inner_texts() == re.findall(r"``(.+?)``", shown)
        # all of it on screen: not clipped by the panel
        assert text.evaluate("(el) => el.scrollHeight <= el.clientHeight + 1 && el.scrollWidth <= el.clientWidth + 1")
        box, side = text.bounding_box(), page.locator(".side-col").bounding_box()
        assert side["x"] <= box["x"] and box["x"] + box["width"] <= side["x"] + side["width"] + 0.5, (box, side)
    second = docs["mocapflow.measure.distance"].split("\n\n")[1]
    assert second.split(",")[0] not in text.inner_text(), second  # the second paragraph is not shown


# ---- 9. the toolbar stays one row during a run ------------------------------------------------------------

ROWS = """() => { const t = document.querySelector('[data-testid=toolbar]'), r = t.getBoundingClientRect();
    const kids = [...t.children].map((c) => c.getBoundingClientRect()).filter((b) => b.width > 0);
    return {h: r.height, spread: Math.max(...kids.map((b) => Math.abs(b.top + b.height / 2 - (r.top + r.height / 2)))),
            right: Math.max(...kids.map((b) => b.right)), progress: !!document.querySelector('[data-testid=run-progress]'),
            status: document.querySelector('[data-testid=run-status]')?.dataset.status ?? null}; }"""


def test_the_toolbar_stays_one_row_during_a_run_at_1280x720(page):
    assert page.viewport_size == {"width": 1280, "height": 720}
    name = "gait_lab_walks_left_and_right_knee_filtered"
    page.evaluate("(d) => window.__mocapflow.openDoc(d, `graphs/${d.name}.json`)", {**CHAIN, "name": name})
    page.wait_for_function("(n) => document.querySelector('[data-testid=graph-title]').textContent.includes(n)", arg=name)
    idle = page.evaluate(ROWS)
    assert idle["spread"] < 4, idle
    # every frame from the click to the end of the run is measured in the page
    page.evaluate(f"""() => {{ window.__rows = []; window.__measure = true;
        const f = () => {{ window.__rows.push(({ROWS})()); if (window.__measure) requestAnimationFrame(f); }}; f(); }}""")
    click_seen(page, page.get_by_test_id("btn-run"))
    page.wait_for_function(ENDED, timeout=90000)
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    page.evaluate("() => { window.__measure = false; }")
    rows = page.evaluate("() => window.__rows")
    running = [r for r in rows if r["status"] == "running" and r["progress"]]
    assert running and rows[-1]["status"] == "finished", rows[-3:]
    for r in rows:
        assert abs(r["h"] - idle["h"]) < 0.5 and r["spread"] < 4 and r["right"] <= 1280 + 0.5, (r, idle)
    # what is cut for room keeps its whole text in its tooltip; the controls are where they are seen
    words = page.get_by_test_id("run-progress-text")
    assert words.get_attribute("title") == words.inner_text().replace("\n", " ")
    assert page.get_by_test_id("graph-title").get_attribute("title") == f"{name}: graphs/{name}.json"
    for tid in ("btn-run", "btn-cancel", "btn-help", "run-status", "status"):
        seen_centre(page.get_by_test_id(tid), timeout_ms=5000)

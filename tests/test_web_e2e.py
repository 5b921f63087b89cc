"""The browser editor against a real ``mocapflow serve``, driven by Playwright in Debian's chromium.

One server and one browser page for the module; the tests run in order and build on
each other like a user's session: open the workspace, build a graph by dragging nodes,
connect, change settings, group, save, reload, run, view the results.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from pixels import CANVAS_INK, wait_ink
from serving import served

CHROMIUM = "/usr/bin/chromium"
if not Path(CHROMIUM).exists():
    pytest.skip(f"{CHROMIUM} is absent (apt-get install chromium): the browser tests need it", allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api")

ROOT = Path(__file__).resolve().parents[1]
STATIC_INDEX = ROOT / "src" / "mocapflow" / "server" / "static" / "index.html"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SAMPLE = "sample:bvh/cmu_12_01_walk.bvh"

pytestmark = pytest.mark.timeout(300)
LOADED_MS = 30000
"""How long an action or a wait for a state may take (deadlines, not expected times: on a loaded machine the
page can take seconds to draw what it was told to)."""
FIRST_LOAD_MS = 90000
"""How long the editor's first graph may take to appear after a (re)load: catalog, type table and graph."""


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    if not STATIC_INDEX.is_file():
        pytest.fail(f"the editor is not built ({STATIC_INDEX} missing): run 'make web'")
    workspace = tmp_path_factory.mktemp("workspace")
    try:
        with served(workspace) as (_, base, token):
            yield base, token, workspace
    except RuntimeError as exc:
        pytest.fail(str(exc))


@pytest.fixture(scope="module")
def page(server):
    base, token, _ = server
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        context = browser.new_context(viewport={"width": 1500, "height": 950})
        pg = context.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        # leaving with unsaved edits asks first (beforeunload): the tests that reload say yes
        pg.on("dialog", lambda d: d.accept() if d.type == "beforeunload" else d.dismiss())
        pg.set_default_timeout(LOADED_MS)
        pg.goto(f"{base}/?token={token}")
        # the workspace's default graph opens once the catalog is in: a graph a test opens before that is replaced
        pg.wait_for_selector(".react-flow__node", timeout=FIRST_LOAD_MS)
        pg.errors = errors  # type: ignore[attr-defined]
        yield pg
        context.close()
        browser.close()


def doc(page) -> dict:
    return page.evaluate("() => window.__mocapflow.getDoc()")


def center(locator) -> tuple[float, float]:
    box = locator.bounding_box()
    assert box, "element not visible"
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def drag_node(page, type_id: str, x: float, y: float) -> None:
    """Drag a palette entry onto the canvas at (x, y) relative to the canvas."""
    page.get_by_test_id("palette-search").fill("")
    page.get_by_test_id(f"palette-item-{type_id}").drag_to(page.locator(".react-flow__pane"), target_position={"x": x, "y": y})


def drag_connection(page, src, dst, check=None) -> None:
    """Drag from handle ``src`` to handle ``dst`` with the mouse; ``check()`` runs mid-drag."""
    x0, y0 = center(src)
    x1, y1 = center(dst)
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move((x0 + x1) / 2, (y0 + y1) / 2, steps=5)
    page.mouse.move(x1, y1, steps=5)
    # let the editor see the pointer over the target before letting go (slow machines)
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    page.mouse.move(x1 + 1, y1, steps=1)
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    if check:
        check()
    page.mouse.up()


def frames(page, n: int = 2) -> None:
    """Wait until the page has drawn ``n`` more frames (what it was told to show is on screen)."""
    page.evaluate("(n) => new Promise(r => { const f = (k) => k ? requestAnimationFrame(() => f(k - 1)) : r(); f(n); })", n)


def fit_view(page, padding: float = 0.2) -> None:
    """Fit the level on screen as the editor does when it shows one (the same call: padding 0.2 on entering a
    group, 0.15 for an opened graph, so its own later fit changes nothing), and wait until the fitted view
    is drawn: pins are then where they stay."""
    page.evaluate("(p) => window.__mocapflow.rf.fitView({padding: p, maxZoom: 1.2})", padding)
    frames(page)


def selected_on_canvas(page, node_id: str) -> None:
    """Wait until ``node_id`` is on the canvas and drawn selected: what a key press then acts on."""
    page.locator(f".react-flow__node.selected[data-id='{node_id}']").wait_for()


def edges_of(d: dict) -> set[tuple[str, str, str, str]]:
    return {(e["from"]["node"], e["from"]["pin"], e["to"]["node"], e["to"]["pin"]) for e in d["edges"]}


def canvas_ink(page, selector: str) -> float:
    """The share of pixels of the canvases under ``selector`` that differ from their most common colour."""
    return page.evaluate(CANVAS_INK, selector)


# ---- the tests, in the order of a session -----------------------------------------------------

def test_opens_the_default_workspace_and_a_graph(page):
    page.wait_for_selector(".react-flow__node", timeout=FIRST_LOAD_MS)
    assert page.locator(".react-flow__node").count() > 5
    assert page.get_by_test_id("palette").locator(".palette-item").count() > 20
    # the token left the address bar but stays in the session
    assert "token=" not in page.url
    page.get_by_test_id("btn-open").click()
    dialog = page.get_by_test_id("open-dialog")
    dialog.locator(".file-row").first.wait_for()
    paths = [t.get_attribute("data-testid") for t in dialog.locator(".file-row").all()]
    assert any("table1_denoising" in p for p in paths), paths
    dialog.get_by_test_id("graph-graphs/table2_compression.json").click()
    page.wait_for_function("() => window.__mocapflow.getDoc().name.includes('table2')")
    assert page.locator(".react-flow__node").count() > 5
    # the palette search narrows the list
    page.get_by_test_id("palette-search").fill("butterworth")
    assert page.get_by_test_id("palette-item-mocapflow.denoise.butterworth").is_visible()
    assert page.get_by_test_id("palette-item-mocapflow.io.read").count() == 0
    page.get_by_test_id("palette-search").fill("")


def test_drag_nodes_from_the_palette(page):
    page.get_by_test_id("btn-new").click()
    page.wait_for_function("() => Object.keys(window.__mocapflow.getDoc().nodes).length === 0")
    drag_node(page, "mocapflow.io.read", 120, 120)
    drag_node(page, "mocapflow.select.motion", 360, 120)
    drag_node(page, "mocapflow.noise.euler", 600, 120)
    drag_node(page, "mocapflow.denoise.butterworth", 600, 300)
    for node_id in ("read1", "motion1", "euler1", "butterworth1"):
        page.get_by_test_id(f"node-{node_id}").wait_for()
    d = doc(page)
    assert set(d["nodes"]) == {"read1", "motion1", "euler1", "butterworth1"}
    assert d["nodes"]["euler1"]["type"] == "mocapflow.noise.euler"
    x, y = d["nodes"]["read1"]["ui"]["pos"]
    assert abs(x - d["nodes"]["motion1"]["ui"]["pos"][0]) > 100  # dropped where the mouse was
    assert page.get_by_test_id("dirty-marker").is_visible()
    # double-click on the canvas: search and add there
    page.locator(".react-flow__pane").dblclick(position={"x": 300, "y": 420})
    page.get_by_test_id("quick-add-search").fill("results table")
    page.get_by_test_id("quick-add-item-mocapflow.sink.table").click()
    page.wait_for_function("() => Object.values(window.__mocapflow.getDoc().nodes).some(n => n.type === 'mocapflow.sink.table')")


def test_connect_compatible_pins_and_refuse_incompatible(page):
    out = page.get_by_test_id("handle-read1-out-out")
    drag_connection(page, out, page.get_by_test_id("handle-motion1-in-recording"))
    drag_connection(page, page.get_by_test_id("handle-motion1-out-out"), page.get_by_test_id("handle-euler1-in-motion"))
    page.wait_for_function("() => window.__mocapflow.getDoc().edges.length === 2")

    def highlighted():
        # while dragging a Motion output, Motion inputs glow and a Table input is dimmed
        assert "compatible" in page.get_by_test_id("handle-butterworth1-in-motion").get_attribute("class").split()
        assert "incompatible" in page.get_by_test_id("handle-table1-in-rows").get_attribute("class").split()
    drag_connection(page, page.get_by_test_id("handle-euler1-out-out"), page.get_by_test_id("handle-butterworth1-in-motion"), highlighted)
    page.wait_for_function("() => window.__mocapflow.getDoc().edges.length === 3")
    # a Recording into a Motion input is refused
    drag_connection(page, out, page.get_by_test_id("handle-butterworth1-in-params"))
    drag_connection(page, page.get_by_test_id("handle-motion1-out-out"), page.get_by_test_id("handle-table1-in-rows"))
    sync_api.expect(page.get_by_test_id("status")).to_contain_text("that connection is refused")
    d = doc(page)
    assert edges_of(d) == {("read1", "out", "motion1", "recording"), ("motion1", "out", "euler1", "motion"),
                           ("euler1", "out", "butterworth1", "motion")}
    # one edge per input: a second edge into the same input replaces the first (undone in one step)
    drag_connection(page, page.get_by_test_id("handle-motion1-out-out"), page.get_by_test_id("handle-butterworth1-in-motion"))
    page.wait_for_function("() => window.__mocapflow.getDoc().edges.some(e => e.from.node === 'motion1' && e.to.node === 'butterworth1')")
    assert len(doc(page)["edges"]) == 3 and ("euler1", "out", "butterworth1", "motion") not in edges_of(doc(page))
    page.keyboard.press("Control+z")
    page.wait_for_function("() => window.__mocapflow.getDoc().edges.some(e => e.from.node === 'euler1' && e.to.node === 'butterworth1')")
    assert len(doc(page)["edges"]) == 3
    # the table sink is not needed: delete it
    page.get_by_test_id("node-table1").click()
    page.keyboard.press("Delete")
    page.wait_for_function("() => !('table1' in window.__mocapflow.getDoc().nodes)")


def test_change_settings_with_validation(page):
    page.get_by_test_id("node-read1").click()
    page.get_by_test_id("settings-panel").wait_for()
    # the workspace file browser fills a path setting
    page.get_by_test_id("browse-path").click()
    page.get_by_test_id("file-browser").wait_for()
    page.get_by_test_id("file-data").click()
    page.get_by_test_id("file-data/README.md").click()
    page.wait_for_function("() => window.__mocapflow.getDoc().nodes.read1.settings.path === 'data/README.md'")
    page.get_by_test_id("setting-path").fill(SAMPLE)
    page.get_by_test_id("node-euler1").click()
    sigma = page.get_by_test_id("setting-sigma_deg")
    sigma.fill("500")
    assert "≤ 90" in page.get_by_test_id("error-sigma_deg").inner_text()
    assert page.get_by_test_id("invalid-count").is_visible()
    sigma.fill("3")
    assert page.get_by_test_id("error-sigma_deg").count() == 0
    page.get_by_test_id("node-butterworth1").click()
    page.get_by_test_id("setting-cutoff_hz").fill("5")
    page.get_by_test_id("setting-order").fill("4")
    d = doc(page)
    assert d["nodes"]["read1"]["settings"]["path"] == SAMPLE
    assert d["nodes"]["euler1"]["settings"]["sigma_deg"] == 3
    assert d["nodes"]["butterworth1"]["settings"] == {"cutoff_hz": 5, "order": 4}
    assert "cutoff_hz=5" in page.get_by_test_id("summary-butterworth1").inner_text()
    # a setting edit is one undo step (keystrokes are coalesced)
    page.locator(".react-flow__pane").click(position={"x": 50, "y": 500})
    page.keyboard.press("Control+z")
    page.wait_for_function("() => window.__mocapflow.getDoc().nodes.butterworth1.settings.order === 2")
    page.keyboard.press("Control+Shift+z")
    page.wait_for_function("() => window.__mocapflow.getDoc().nodes.butterworth1.settings.order === 4")


def test_group_open_rename_undo(page):
    page.get_by_test_id("node-euler1").click()
    page.get_by_test_id("node-butterworth1").click(modifiers=["Control"])
    page.get_by_test_id("btn-group").click()
    page.wait_for_function("() => 'group1' in window.__mocapflow.getDoc().nodes")
    d = doc(page)
    g = d["nodes"]["group1"]["group"]
    assert set(g["nodes"]) == {"euler1", "butterworth1"}
    assert g["inputs"] == {"motion": [{"node": "euler1", "pin": "motion"}]}
    assert g["edges"] == [{"from": {"node": "euler1", "pin": "out"}, "to": {"node": "butterworth1", "pin": "motion"}}]
    assert ("motion1", "out", "group1", "motion") in edges_of(d)
    # the group shows its exposed pins; its output is not connected outside, so only the input
    page.get_by_test_id("handle-group1-in-motion").wait_for()
    # undo and redo the grouping as single steps
    page.keyboard.press("Control+z")
    page.wait_for_function("() => !('group1' in window.__mocapflow.getDoc().nodes)")
    page.get_by_test_id("node-euler1").wait_for()
    page.keyboard.press("Control+Shift+z")
    page.wait_for_function("() => 'group1' in window.__mocapflow.getDoc().nodes")
    # expose the filtered output: group it again with an outside consumer (a positions node)
    drag_node(page, "mocapflow.kinematics.positions", 900, 300)
    page.get_by_test_id("node-positions1").wait_for()
    # open the group, connect inside, come back
    page.get_by_test_id("node-group1").dblclick()
    page.get_by_test_id("crumb-1").wait_for()
    page.get_by_test_id("node-euler1").wait_for()
    page.get_by_test_id("node-__inputs__").wait_for()
    fit_view(page)  # as the editor does on entering a level, so the pins stay put while dragging
    # expose a new input (the filter's params) and a new output (the noisy motion) from inside
    drag_connection(page, page.get_by_test_id("handle-__inputs__-out-__new__"), page.get_by_test_id("handle-butterworth1-in-params"))
    page.wait_for_function("() => 'params' in window.__mocapflow.getDoc().nodes.group1.group.inputs")
    drag_connection(page, page.get_by_test_id("handle-euler1-out-out"), page.get_by_test_id("handle-__outputs__-in-__new__"))
    page.wait_for_function("() => 'out' in window.__mocapflow.getDoc().nodes.group1.group.outputs")
    assert doc(page)["nodes"]["group1"]["group"]["outputs"]["out"] == {"node": "euler1", "pin": "out"}
    # and take the input back: select its dashed edge, delete
    page.get_by_test_id("rf__edge-in:params->butterworth1.params").click(force=True)
    page.keyboard.press("Delete")
    page.wait_for_function("() => !('params' in window.__mocapflow.getDoc().nodes.group1.group.inputs)")
    page.get_by_test_id("crumb-0").click()
    page.get_by_test_id("handle-group1-out-out").wait_for()
    page.get_by_test_id("node-group1").wait_for()
    # rename
    page.get_by_test_id("node-group1").click()
    page.get_by_test_id("node-label").fill("Noise and filter")
    page.wait_for_function("() => document.querySelector('[data-testid=node-title-group1]')?.textContent === 'Noise and filter'", timeout=3000)
    # ungroup and group again with the positions node outside: the output becomes a pin
    page.get_by_test_id("ungroup-btn").click()
    page.wait_for_function("() => !('group1' in window.__mocapflow.getDoc().nodes)")
    drag_connection(page, page.get_by_test_id("handle-butterworth1-out-out"), page.get_by_test_id("handle-positions1-in-motion"))
    page.wait_for_function("() => window.__mocapflow.getDoc().edges.length === 4")
    page.locator(".react-flow__pane").click(position={"x": 50, "y": 500})
    page.get_by_test_id("node-euler1").click()
    page.get_by_test_id("node-butterworth1").click(modifiers=["Control"])
    page.keyboard.press("Control+g")
    page.wait_for_function("() => 'group1' in window.__mocapflow.getDoc().nodes")
    d = doc(page)
    assert d["nodes"]["group1"]["group"]["outputs"] == {"out": {"node": "butterworth1", "pin": "out"}}, (edges_of(d), d["nodes"]["group1"])
    assert ("group1", "out", "positions1", "motion") in edges_of(d)
    page.get_by_test_id("node-group1").click()
    page.get_by_test_id("node-label").fill("Noise and filter")


def test_copy_paste_delete(page):
    page.get_by_test_id("node-positions1").click()
    selected_on_canvas(page, "positions1")
    page.keyboard.press("Control+c")
    page.keyboard.press("Control+v")
    # the pasted node is in the document first and on the canvas (selected) a render later; Delete
    # deletes what the canvas has selected, so it waits for that (on a loaded machine the gap is long)
    selected_on_canvas(page, "positions2")
    page.keyboard.press("Delete")
    page.wait_for_function("() => !('positions2' in window.__mocapflow.getDoc().nodes)")
    assert "positions1" in doc(page)["nodes"]
    # select all, copy, paste: the whole graph twice, then undo the paste in one step
    page.locator(".react-flow__pane").click(position={"x": 50, "y": 500})
    page.keyboard.press("Control+a")
    selected_on_canvas(page, "group1")
    page.keyboard.press("Control+c")
    page.keyboard.press("Control+v")
    page.wait_for_function("() => Object.keys(window.__mocapflow.getDoc().nodes).length === 8")
    assert "group2" in doc(page)["nodes"]
    selected_on_canvas(page, "group2")
    page.keyboard.press("Control+z")
    page.wait_for_function("() => Object.keys(window.__mocapflow.getDoc().nodes).length === 4")
    # an edge: select it and delete it, then undo
    page.locator(".react-flow__pane").click(position={"x": 50, "y": 500})
    page.get_by_test_id("rf__edge-read1.out->motion1.recording").click(force=True)
    page.locator("[data-testid='rf__edge-read1.out->motion1.recording'].selected").wait_for(state="attached")
    page.keyboard.press("Delete")
    page.wait_for_function("() => window.__mocapflow.getDoc().edges.length === 2")
    page.keyboard.press("Control+z")
    page.wait_for_function("() => window.__mocapflow.getDoc().edges.length === 3")


def test_save_and_reload_keeps_the_graph(page, server):
    _, _, workspace = server
    before = doc(page)
    page.get_by_test_id("btn-saveas").click()
    page.get_by_test_id("prompt-input").fill("graphs/e2e_walk.json")
    page.get_by_test_id("prompt-ok").click()
    page.wait_for_function("() => !document.querySelector('[data-testid=dirty-marker]')")
    saved = json.loads((workspace / "graphs" / "e2e_walk.json").read_text())
    assert saved["format"] == "mocapflow-graph"
    assert set(saved["nodes"]) == set(before["nodes"])
    assert saved["nodes"]["group1"]["label"] == "Noise and filter"
    page.reload()
    page.get_by_test_id("node-group1").wait_for(timeout=FIRST_LOAD_MS)
    after = doc(page)
    assert set(after["nodes"]) == set(before["nodes"])
    assert edges_of(after) == edges_of(before)
    assert after["nodes"]["group1"]["group"]["nodes"]["euler1"]["settings"]["sigma_deg"] == 3
    assert after["nodes"]["read1"]["ui"]["pos"] == before["nodes"]["read1"]["ui"]["pos"]
    assert page.get_by_test_id("dirty-marker").count() == 0
    assert "e2e_walk" in page.get_by_test_id("graph-title").get_attribute("title")


def test_autosave_offers_restore_after_reload(page):
    page.get_by_test_id("node-read1").click()
    page.get_by_test_id("node-label").fill("Walk")
    # the autosave is debounced: wait until it holds the edit
    page.wait_for_function("""() => JSON.parse(localStorage.getItem('mocapflow.autosave') || 'null')
        ?.doc?.nodes?.read1?.label === 'Walk'""")
    page.reload()
    page.get_by_test_id("restore-banner").wait_for(timeout=FIRST_LOAD_MS)
    page.get_by_test_id("restore-yes").click()
    page.wait_for_function("() => window.__mocapflow.getDoc().nodes.read1.label === 'Walk'")
    assert page.get_by_test_id("dirty-marker").is_visible()
    page.get_by_test_id("btn-save").click()
    page.wait_for_function("() => !document.querySelector('[data-testid=dirty-marker]')")


def test_run_reaches_done(page):
    page.get_by_test_id("btn-run").click()
    page.wait_for_function("() => document.querySelector('[data-testid=run-status]')?.dataset.status === 'finished'", timeout=90000)
    for node_id in ("read1", "motion1", "group1", "positions1"):
        assert page.get_by_test_id(f"state-{node_id}").get_attribute("data-state") in ("done", "cached"), node_id
    assert page.get_by_test_id("log-panel").inner_text().count("run finished") == 1


def test_time_plot_and_3d_player_draw(page):
    page.get_by_test_id("handle-group1-out-out").click()
    page.get_by_test_id("view-plot").wait_for()
    assert wait_ink(page, "[data-testid=view-plot] canvas", 0.01) > 0.01
    # overlay the noise-free motion: shift+click adds it to the plot
    page.get_by_test_id("handle-motion1-out-out").click(modifiers=["Shift"])
    page.wait_for_function("() => document.querySelectorAll('[data-testid=view-plot] .u-legend .u-series').length >= 6")
    # quaternion components instead of Euler angles: 4 per motion
    page.get_by_test_id("plot-mode").select_option("quat")
    page.wait_for_function("() => [...document.querySelectorAll('[data-testid=view-plot] .u-legend .u-series')].filter(e => / qw$/.test(e.textContent)).length === 2")
    assert canvas_ink(page, "[data-testid=view-plot] canvas") > 0.01
    page.get_by_test_id("plot-mode").select_option("deg")
    # the 3D player of the same signals
    page.get_by_test_id("open-player").click()
    assert wait_ink(page, "[data-testid=player-canvas]", 0.002) > 0.002
    # scrubbing moves the shared time cursor
    page.get_by_test_id("player-scrub").fill("1.5")
    assert abs(page.evaluate("() => window.__mocapflow.timeCursor.get()") - 1.5) < 0.05
    shot = os.environ.get("MOCAPFLOW_WORKBENCH_SCREENSHOT")
    if shot:
        page.get_by_test_id("node-group1").click()
        page.wait_for_timeout(800)
        page.screenshot(path=shot)
    # markers (joint positions from FK) open in the player by themselves
    page.get_by_test_id("close-view").first.click()
    page.get_by_test_id("handle-positions1-out-out").click()
    page.wait_for_function("() => document.querySelectorAll('[data-testid=player-canvas]').length === 2")
    assert wait_ink(page, "[data-testid=player-canvas]", 0.002) > 0.002
    assert not page.errors, page.errors  # type: ignore[attr-defined]


def test_a_failing_node_shows_its_error_and_traceback(page):
    page.get_by_test_id("close-view").first.click()
    page.get_by_test_id("node-read1").click()
    page.get_by_test_id("setting-path").fill("data/missing.bvh")
    page.get_by_test_id("btn-run").click()
    page.wait_for_function("() => document.querySelector('[data-testid=state-read1]')?.dataset.state === 'failed'", timeout=60000)
    page.wait_for_function("() => document.querySelector('[data-testid=run-status]')?.dataset.status !== 'running'", timeout=60000)
    assert page.get_by_test_id("state-motion1").get_attribute("data-state") in ("skipped", "cancelled")
    assert page.get_by_test_id("log-failure").count() >= 1
    page.get_by_test_id("state-read1").click()
    dialog = page.get_by_test_id("error-dialog")
    dialog.wait_for()
    assert "missing" in dialog.inner_text()
    assert "Traceback" in page.get_by_test_id("error-traceback").inner_text() or page.get_by_test_id("error-traceback").inner_text().strip()
    page.keyboard.press("Escape")  # Esc closes it
    dialog.wait_for(state="detached")
    page.get_by_test_id("state-read1").click()
    dialog.locator("button").click()  # and so does its button
    dialog.wait_for(state="detached")
    assert not page.errors, page.errors  # type: ignore[attr-defined]


# The root turns about Z through 180 degrees, so the BVH reader stores the later frames on the
# other hemisphere than a continuous conversion of the (unwrapped) Euler angles would give.
FLIP_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Knee
  {
    OFFSET 0 -1 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -1 0
    }
  }
}
MOTION
Frames: 6
Frame Time: 0.1
0 0 0 0 0 0 0 0 0
0 0 0 60 10 0 20 0 0
0 0 0 120 20 0 40 0 0
0 0 0 170 10 0 60 0 0
0 0 0 -170 0 0 80 0 0
0 0 0 -120 -10 0 100 0 0
"""

FLIP = {"format": "mocapflow-graph", "version": 1, "name": "flip", "annotations": [], "nodes": {
    "read": {"type": "mocapflow.io.read", "settings": {"path": "data/flip.bvh"}, "ui": {"pos": [0, 0]}},
    "motion": {"type": "mocapflow.select.motion", "settings": {}, "ui": {"pos": [260, 0]}},
    "chan": {"type": "mocapflow.convert.joint_channel", "settings": {"joint": "Hips"}, "ui": {"pos": [520, 0]}}},
    "edges": [{"from": {"node": "read", "pin": "out"}, "to": {"node": "motion", "pin": "recording"}},
              {"from": {"node": "motion", "pin": "out"}, "to": {"node": "chan", "pin": "motion"}}]}


def plotted(page, view: str) -> dict:
    """The labels and values of the time plot of view ``view``, as handed to uPlot."""
    return page.evaluate("""async (id) => {
        const u = (await window.__mocapflow.views()).plotOf(id);
        return u ? {labels: u.series.slice(1).map(s => s.label), data: u.data.slice(1).map(v => Array.from(v))} : null;
    }""", view)


def open_plot(page, handle: str, last_label: str) -> tuple[str, object]:
    """Open the plot of an output; ``(view id, view locator)`` once its last series is ``last_label``."""
    before = page.locator("[data-testid=view-plot]").count()
    page.get_by_test_id(handle).click()
    page.wait_for_function("(n) => document.querySelectorAll('[data-testid=view-plot]').length > n", arg=before)
    view_id = page.locator("[data-testid=view-plot]").last.get_attribute("data-view")
    view = page.locator(f"[data-view={view_id}]")
    wait_labels(page, view_id, last_label)
    return view_id, view


def wait_labels(page, view_id: str, last_label: str) -> None:
    page.wait_for_function("""([id, end]) => { const s = [...document.querySelectorAll(`[data-view=${id}] .u-legend .u-series`)];
        return s.length > 1 && s[s.length - 1].textContent.trim().endsWith(end); }""", arg=[view_id, last_label])


def test_quaternion_plots_show_the_stored_quaternions(page, server):
    from mocapflow import io
    _, _, workspace = server
    path = workspace / "data" / "flip.bvh"
    path.write_text(FLIP_BVH)
    m = io.read(path).motion
    stored = m.rotations[0]
    assert stored[-1, 3] < -0.8  # stored as read, z < 0, where a continuous conversion gives z > 0
    while page.get_by_test_id("close-view").count():
        page.get_by_test_id("close-view").first.click()
    page.evaluate("(d) => window.__mocapflow.openDoc(d, null)", FLIP)
    page.get_by_test_id("node-chan").wait_for()
    page.get_by_test_id("btn-run").click()
    page.wait_for_function("() => document.querySelector('[data-testid=state-chan]')?.dataset.state === 'done'"
                           " && document.querySelector('[data-testid=run-status]')?.dataset.status === 'finished'", timeout=60000)

    # a motion: Euler angles first (as before), then the stored quaternions from the server
    view_id, view = open_plot(page, "handle-motion-out-out", "y")
    view.get_by_test_id("plot-joint").select_option("Hips")
    wait_labels(page, view_id, "Hips y")
    euler = plotted(page, view_id)
    assert [lab.split()[-2:] for lab in euler["labels"]] == [["Hips", "z"], ["Hips", "x"], ["Hips", "y"]]
    np.testing.assert_allclose(np.array(euler["data"], dtype=float).T, m.euler("Hips", degrees=True), atol=1e-9)
    view.get_by_test_id("plot-mode").select_option("quat")
    wait_labels(page, view_id, "Hips qz")
    quat = plotted(page, view_id)
    assert [lab.split()[-2:] for lab in quat["labels"]] == [["Hips", f"q{c}"] for c in "wxyz"]
    q = np.array(quat["data"], dtype=float).T
    np.testing.assert_allclose(q, stored, rtol=0, atol=1e-12)
    assert q[-1, 3] < -0.8 and q[-1, 0] > 0  # the sign as stored, not the Euler-derived hemisphere
    assert wait_ink(page, f"[data-view={view_id}] canvas", 0.01) > 0.01
    view.get_by_test_id("plot-mode").select_option("deg")
    wait_labels(page, view_id, "Hips y")
    assert plotted(page, view_id) == euler

    # a quaternion channel: its ZXY Euler series, and its components with the same select
    chan_id, chan = open_plot(page, "handle-chan-out-out", "Hips.y")
    assert [lab.split()[-1] for lab in plotted(page, chan_id)["labels"]] == ["Hips.z", "Hips.x", "Hips.y"]
    chan.get_by_test_id("plot-mode").select_option("quat")
    wait_labels(page, chan_id, "Hips.z")
    comps = plotted(page, chan_id)
    assert [lab.split()[-1] for lab in comps["labels"]] == ["Hips.w", "Hips.x", "Hips.y", "Hips.z"]
    np.testing.assert_allclose(np.array(comps["data"], dtype=float).T, stored, rtol=0, atol=1e-12)
    assert wait_ink(page, f"[data-view={chan_id}] canvas", 0.01) > 0.01
    assert not page.errors, page.errors  # type: ignore[attr-defined]


GAIT = {"format": "mocapflow-graph", "version": 1, "name": "gait", "annotations": [], "nodes": {
    "read": {"type": "mocapflow.io.read", "settings": {"path": SAMPLE}, "ui": {"pos": [0, 0]}},
    "motion": {"type": "mocapflow.select.motion", "settings": {}, "ui": {"pos": [260, 0]}},
    "events": {"type": "gait.detect_events", "settings": {}, "ui": {"pos": [520, 0]}}},
    "edges": [{"from": {"node": "read", "pin": "out"}, "to": {"node": "motion", "pin": "recording"}},
              {"from": {"node": "motion", "pin": "out"}, "to": {"node": "events", "pin": "motion"}}]}


def test_plugin_visualiser(page):
    catalog_vis = page.evaluate("""async () => (await (await fetch('/api/catalog', {headers: {Authorization:
        'Bearer ' + sessionStorage.getItem('mocapflow.token')}})).json()).visualisers || []""")
    if not any("gait.GaitEvents" in v["types"] for v in catalog_vis):
        pytest.skip("the mocapflow-gait plug-in (its visualiser) is not installed")
    page.evaluate("(d) => window.__mocapflow.openDoc(d, null)", GAIT)
    page.get_by_test_id("node-events").wait_for()
    page.get_by_test_id("btn-run").click()
    page.wait_for_function("() => document.querySelector('[data-testid=state-events]')?.dataset.state === 'done'"
                           " && document.querySelector('[data-testid=run-status]')?.dataset.status === 'finished'", timeout=60000)
    page.get_by_test_id("handle-events-out-out").click()
    page.wait_for_selector("[data-testid=gait-events-canvas]")
    assert wait_ink(page, "[data-testid=gait-events-canvas]", 0.005) > 0.005
    page.get_by_test_id("as-table").click()
    page.get_by_test_id("view-table-data").wait_for()
    assert "Foot" in page.get_by_test_id("view-table-data").inner_text()


SAMPLE_C3D = "sample:c3d/c3dorg_Eb015pi.c3d"  # c3d.org's gait trial, POINT:Y_SCREEN +Z
UPRIGHT = {"format": "mocapflow-graph", "version": 1, "name": "upright", "annotations": [], "nodes": {
    "trc": {"type": "mocapflow.io.read", "settings": {"path": "data/walk_yup.trc"}, "ui": {"pos": [0, 0]}},
    "c3d": {"type": "mocapflow.io.read", "settings": {"path": SAMPLE_C3D}, "ui": {"pos": [0, 160]}}},
    "edges": []}


INK_BOX = """([sel, hex]) => {
        const c = document.querySelector(sel);
        const off = document.createElement('canvas');
        off.width = c.width; off.height = c.height;
        const ctx = off.getContext('2d');
        ctx.drawImage(c, 0, 0);
        const d = ctx.getImageData(0, 0, c.width, c.height).data;
        const want = [1, 3, 5].map(k => parseInt(hex.slice(k, k + 2), 16));
        let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity, n = 0;
        for (let y = 0; y < c.height; y++) for (let x = 0; x < c.width; x++) {
            const i = 4 * (y * c.width + x);
            if (Math.abs(d[i] - want[0]) + Math.abs(d[i + 1] - want[1]) + Math.abs(d[i + 2] - want[2]) > 60) continue;
            n++; x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
        }
        return {pixels: n, width: x1 - x0 + 1, height: y1 - y0 + 1};
    }"""
"""JavaScript: ``([selector, "#rrggbb"])`` -> the pixels the canvas under ``selector`` draws in that colour,
and the width and height (pixels) of their bounding box."""


def ink_box(page, selector: str, colour: str) -> dict:
    """Width and height (pixels) of what the canvas under ``selector`` draws in ``colour`` (#rrggbb)."""
    return page.evaluate(INK_BOX, [selector, colour])


def test_player_stands_a_y_up_trc_and_a_z_up_c3d_upright(page, server, shared_data):
    """OpenSim's Y-up walk and c3d.org's Z-up walk overlaid in one player: each stands upright."""
    import shutil
    _, _, workspace = server
    shutil.copy(shared_data / "opensim" / "gait2354_subject01_walk1.trc", workspace / "data" / "walk_yup.trc")
    while page.get_by_test_id("close-view").count():
        page.get_by_test_id("close-view").first.click()
    page.evaluate("(d) => window.__mocapflow.openDoc(d, null)", UPRIGHT)
    page.get_by_test_id("node-c3d").wait_for()
    page.get_by_test_id("btn-run").click()
    page.wait_for_function("() => document.querySelector('[data-testid=run-status]')?.dataset.status === 'finished'",
                           timeout=60000)
    page.get_by_test_id("handle-trc-out-out").click()  # a recording of markers opens the player
    page.wait_for_selector("[data-testid=player-canvas]")
    page.get_by_test_id("handle-c3d-out-out").click(modifiers=["Shift"])  # overlaid on the same scene
    page.wait_for_function("() => document.querySelector('[data-testid=player-host]')?.dataset.up === 'y,z'")
    canvas = "[data-testid=player-canvas]"
    series = (("#4f9dff", "the Y-up TRC"), ("#ff6b6b", "the Z-up C3D"))  # series colours 1 and 2
    # both drawn (on an animation frame after the overlay, later on a loaded machine)
    page.wait_for_function(f"([sel, colours]) => colours.every(c => ({INK_BOX})([sel, c]).pixels > 20)",
                           arg=[canvas, [c for c, _ in series]], polling=200, timeout=30000)
    for colour, what in series:
        box = ink_box(page, canvas, colour)
        assert box["pixels"] > 20, (what, box)
        assert box["height"] > 1.2 * box["width"], f"{what} is not drawn upright: {box}"
    assert not page.errors, page.errors  # type: ignore[attr-defined]


HEAVY = {"format": "mocapflow-graph", "version": 1, "name": "heavy", "annotations": [], "nodes": {
    "src": {"type": "mocapflow.synthetic.knee", "settings": {"frames": 1000000}, "ui": {"pos": [0, 0]}},
    "noise": {"type": "mocapflow.noise.euler", "settings": {}, "ui": {"pos": [260, 0]}},
    "lift": {"type": "mocapflow.denoise.lifting", "settings": {"shifts": 16}, "ui": {"pos": [520, 0]}},
    "bw": {"type": "mocapflow.denoise.butterworth", "settings": {}, "ui": {"pos": [780, 0]}}},
    "edges": [{"from": {"node": "src", "pin": "out"}, "to": {"node": "noise", "pin": "motion"}},
              {"from": {"node": "noise", "pin": "out"}, "to": {"node": "lift", "pin": "motion"}},
              {"from": {"node": "lift", "pin": "out"}, "to": {"node": "bw", "pin": "motion"}}]}


def test_cancel_a_run(page):
    page.evaluate("(d) => window.__mocapflow.openDoc(d, null)", HEAVY)
    page.get_by_test_id("node-lift").wait_for()
    page.get_by_test_id("btn-run").click()
    page.wait_for_function("() => ['running', 'done'].includes(document.querySelector('[data-testid=state-src]')?.dataset.state)")
    page.get_by_test_id("btn-cancel").click()
    page.wait_for_function("() => document.querySelector('[data-testid=run-status]')?.dataset.status === 'cancelled'", timeout=60000)
    assert page.get_by_test_id("state-bw").get_attribute("data-state") in ("cancelled", "skipped")
    assert "run cancelled" in page.get_by_test_id("log-panel").inner_text()
    # the words of the run in flight give way to how it ended
    assert page.get_by_test_id("status").inner_text() == "run cancelled"
    # what finished before the cancel can still be looked at
    if page.get_by_test_id("state-src").get_attribute("data-state") == "done":
        page.get_by_test_id("handle-src-out-out").click()
        page.wait_for_selector("[data-testid=view-plot] canvas", timeout=60000)
        assert wait_ink(page, "[data-testid=view-plot] canvas", 0.01) > 0.01

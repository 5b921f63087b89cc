"""Every signal of a gait lab's C3D walk, seen in the workbench (issue 30, items 1, 3 and 4) at 1280x720, in
Debian's chromium against a real ``mocapflow serve``: a Vicon walk (``vicon_FunctionalWalk.c3d``: Plug-in Gait
angles, three force plates as analogs, stored foot events) read, its markers and the gait plug-in's detected
events; LKneeAngles and a force plate's vertical force picked from the plot's list (typed, arrows, Enter, Esc,
a click outside), one y axis per unit; labelled markers in 3D that the camera follows along the walk; the
stored and the detected events on one timeline with a time axis, a legend and their times, in a narrow view too.

Every click is at the element's visible centre, after :func:`click_seen` checked that
``document.elementFromPoint`` there is that element (or inside it): what a person can see is what is clicked.
One server, browser page and run for the module; the tests build on the views that run opened, in order.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from seen import click_seen, seen_centre
from test_web_workbench import module_page, node_, open_graph, run_and_wait, server, wire  # noqa: F401 (server: a fixture)

from mocapflow import io

pytestmark = [pytest.mark.timeout(300), pytest.mark.shared_data]
W, H = 1280, 720
WALK = "vicon_FunctionalWalk.c3d"
VIEWS = "window.__mocapflow.views()"

@pytest.fixture(scope="module")
def walk(server, shared_data):
    """The walk in the workspace's ``data/`` and the recording as mocapflow reads it."""
    (server[2] / "data").mkdir(exist_ok=True)
    shutil.copy(shared_data / "c3d" / WALK, server[2] / "data" / WALK)
    return io.read(shared_data / "c3d" / WALK)


@pytest.fixture(scope="module")
def page(server):
    with module_page(server, (W, H), 30000) as pg:
        yield pg


@pytest.fixture(scope="module")
def run(page, walk):
    """Read the walk -> its markers -> the gait plug-in's marker detector, run."""
    open_graph(page, {"format": "mocapflow-graph", "version": 1, "name": "walk", "annotations": [],
                      "nodes": {"read": node_("mocapflow.io.read", 0, 0, path=f"data/{WALK}"),
                                "markers": node_("mocapflow.select.markers", 300, 0),
                                "detect": node_("gait.detect_events_markers", 600, 0)},
                      "edges": [wire("read", "out", "markers", "recording"), wire("markers", "out", "detect", "markers")]})
    run_and_wait(page)
    assert page.get_by_test_id("run-status").get_attribute("data-status") == "finished"
    return page


def close_views(page) -> None:
    while page.get_by_test_id("close-view").count():
        click_seen(page, page.get_by_test_id("close-view").first)


def open_read(page, kind: str):
    """The walk's recording opened (in the player, as markers open), then as ``kind`` from its head; that view."""
    close_views(page)
    click_seen(page, page.get_by_test_id("handle-read-out-out"))
    player = page.locator("[data-testid=view-player]").last
    player.get_by_test_id("player-canvas").wait_for()
    if kind == "player":
        return player
    click_seen(page, player.get_by_test_id(f"open-{kind}"))
    return page.locator(f"[data-testid=view-{kind}]").last


def plot_state(page, view_id: str) -> dict:
    return page.evaluate(f"""async (id) => {{ const u = (await {VIEWS}).plotOf(id);
        return u ? {{labels: u.series.slice(1).map((s) => s.label), scales: u.series.slice(1).map((s) => s.scale),
                    axes: u.axes.map((a) => a.label), data: u.data.slice(1).map((v) => Array.from(v, (x) => x ?? null)),
                    t: Array.from(u.data[0])}} : null; }}""", view_id)


def wait_series(page, view_id: str, test: str) -> dict:
    page.wait_for_function(f"async (id) => {{ const u = (await {VIEWS}).plotOf(id); if (!u) return false;"
                           f" const labels = u.series.slice(1).map((s) => s.label); return {test}; }}", arg=view_id)
    return plot_state(page, view_id)


# ---- what the views are sent ---------------------------------------------------------------------------------

def test_a_recording_previews_its_analogs_and_stored_events_beside_its_markers(walk):
    from mocapflow.display.previews import preview

    pv = preview(walk, 2000)
    assert pv["kind"] == "markers" and pv["labels"] == list(walk.markers.labels)
    a, analogs = pv["analogs"], walk.analogs
    assert a["kind"] == "channels" and list(a["series"]) == list(analogs.labels) and a["samples"] == analogs.n_samples == 3942
    assert a["units"] == dict(zip(analogs.labels, analogs.units)) and len(a["t"]) == 2000
    assert a["t"][0] == analogs.start and a["t"][-1] == pytest.approx(analogs.start + (analogs.n_samples - 1) / analogs.rate)
    fz = np.array(a["series"]["PF1Fz"], dtype=float)
    idx = np.rint((np.array(a["t"]) - analogs.start) * analogs.rate).astype(int)
    np.testing.assert_array_equal(fz, analogs.values[idx, analogs.labels.index("PF1Fz")])
    assert pv["events"] == [{"time_s": e.time, "side": e.context, "event": e.label} for e in walk.events]
    assert len(pv["events"]) == 11 and pv["channels"]["units"]["LKneeAngles.x"] == "deg"


# ---- item 1: the picker -----------------------------------------------------------------------------------

def test_the_picker_lists_over_everything_filters_as_typed_and_picks_with_the_keys(run, walk):
    page = run
    plot = open_read(page, "plot")
    plot.locator(".u-over").wait_for()
    view_id = plot.get_attribute("data-view")
    click_seen(page, plot.get_by_test_id("plot-pick"))
    pop = page.get_by_test_id("plot-pick-pop")
    pop.wait_for()
    search = pop.get_by_test_id("plot-pick-search")
    assert search.evaluate("(el) => el === document.activeElement")  # typing goes to the search at once
    # the list is drawn over the plot and the canvas: its items are what is seen where they are
    items = pop.locator(".picker-item")
    n = items.count()
    assert n == len(walk.markers.labels) + len(walk.analogs.labels) + len(_series_keys(walk)), n
    for i in (0, 3, 6):
        seen_centre(items.nth(i))
    box = pop.bounding_box()
    assert box["y"] + box["height"] <= H and box["x"] + box["width"] <= W and box["height"] > 150, box
    # "none", then type to filter: two knees, arrows and Enter pick the left one
    click_seen(page, pop.get_by_role("button", name="none"))
    page.keyboard.type("kneeangles")
    page.wait_for_function("() => document.querySelectorAll('[data-testid=plot-pick-pop] .picker-item').length === 2")
    assert items.all_inner_texts()[0].split()[0] == "LKneeAngles"
    page.keyboard.press("ArrowDown")
    page.keyboard.press("ArrowUp")
    assert "active" in pop.get_by_test_id("plot-pick-item-LKneeAngles").get_attribute("class")
    page.keyboard.press("Enter")
    state = wait_series(page, view_id, "labels.length === 3")
    assert [lab.split()[-1] for lab in state["labels"]] == ["LKneeAngles.x", "LKneeAngles.y", "LKneeAngles.z"]
    knee = np.asarray(walk.channels["LKneeAngles"].values)
    np.testing.assert_allclose(np.array(state["data"][0], dtype=float), knee[:, 0], rtol=1e-6, atol=1e-6)
    # Esc closes the list and gives the focus back to its button
    page.keyboard.press("Escape")
    pop.wait_for(state="detached")
    assert plot.get_by_test_id("plot-pick").evaluate("(el) => el === document.activeElement")
    # opened again: a click outside it closes it
    click_seen(page, plot.get_by_test_id("plot-pick"))
    pop.wait_for()
    page.mouse.click(W / 2, 60)  # the canvas
    pop.wait_for(state="detached")


def _series_keys(rec) -> list[str]:
    return [name for name, ch in rec.channels.items() if len(ch)]


def test_a_force_plate_is_picked_from_the_same_list_on_an_axis_of_its_own(run, walk):
    page = run
    plot = page.locator("[data-testid=view-plot]").last
    view_id = plot.get_attribute("data-view")
    click_seen(page, plot.get_by_test_id("plot-pick"))
    pop = page.get_by_test_id("plot-pick-pop")
    page.keyboard.type("PF1F")
    page.wait_for_function("() => document.querySelectorAll('[data-testid=plot-pick-pop] .picker-item').length === 3")
    assert "analogs" in pop.locator(".picker-group").first.inner_text().lower()
    click_seen(page, pop.get_by_test_id("plot-pick-item-PF1Fz"))  # a click on the name checks it
    state = wait_series(page, view_id, "labels.length === 4")
    assert state["labels"][-1].endswith("PF1Fz")
    # one y axis per unit: the angles' degrees on the left, the plate's unit on the right, never "deg, V"
    unit = walk.analogs.units[walk.analogs.labels.index("PF1Fz")]
    assert state["axes"] == ["time (s)", "deg", unit] and state["scales"] == ["deg"] * 3 + [unit]
    assert not any("," in a for a in state["axes"])
    # the analog's samples, at its own rate, on the shared time axis
    a = walk.analogs
    fz = a.values[:, a.labels.index("PF1Fz")]
    t = np.array(state["t"])
    got = np.array([np.nan if v is None else v for v in state["data"][3]], dtype=float)
    at = np.isfinite(got)
    assert at.sum() >= 1000  # 2000 of its 3942 samples sent
    want = np.interp(t[at], a.start + np.arange(a.n_samples) / a.rate, fz)
    np.testing.assert_allclose(got[at], want, rtol=1e-4, atol=1e-3 * np.abs(fz).max())
    page.keyboard.press("Escape")
    pop.wait_for(state="detached")


# ---- item 3: markers labelled in 3D, followed along the walk ----------------------------------------------

def player_probe(page, view_id: str, what: str, *args):
    return page.evaluate(f"async ([id, args]) => (await {VIEWS}).playerOf(id).{what}(...args)", [view_id, list(args)])


def scrub_to(page, player, t: float) -> None:
    player.get_by_test_id("player-scrub").fill(str(t))
    page.wait_for_function(f"async ([id, t]) => Math.abs((await {VIEWS}).playerOf(id).time() - t) < 0.01",
                           arg=[player.get_attribute("data-view"), t])


def test_markers_are_labelled_on_hover_and_when_selected(run):
    page = run
    player = open_read(page, "player")
    view_id = player.get_attribute("data-view")
    canvas = player.get_by_test_id("player-canvas")
    box = canvas.bounding_box()
    x, y = player_probe(page, view_id, "screenOf", "LHEE")
    assert 0 <= x <= box["width"] and 0 <= y <= box["height"], (x, y, box)
    assert page.evaluate("([x, y]) => document.elementFromPoint(x, y)?.dataset.testid", [box["x"] + x, box["y"] + y]) == "player-canvas"
    page.mouse.move(box["x"] + x, box["y"] + y)
    label = player.locator("[data-testid=player-label].hovered")
    label.wait_for()
    assert label.inner_text() == "LHEE"  # the marker under the mouse (the first one drawn there)
    name = label.inner_text()
    page.mouse.click(box["x"] + x, box["y"] + y)  # selected: labelled after the mouse left
    page.mouse.move(box["x"] + 2, box["y"] + 2)
    player.locator(f"[data-testid=player-label][data-name={name}].selected").wait_for()
    assert player.get_by_test_id("player-host").get_attribute("data-selected") == name
    assert player.locator("[data-testid=player-label].hovered").count() == 0


def test_the_camera_follows_the_walk_and_the_labels_go_with_it(run, walk):
    page = run
    player = page.locator("[data-testid=view-player]").last
    view_id = player.get_attribute("data-view")
    box = player.get_by_test_id("player-canvas").bounding_box()
    m = walk.markers
    t0, t1 = m.start, m.start + (m.n_frames - 1) / m.rate
    # the walk covers 4.4 m in 3.6 s; followed, its centre stays near the middle of the view at every time
    off = []
    for t in np.linspace(t0, t1, 6):
        scrub_to(page, player, round(float(t), 3))
        cx, cy = player_probe(page, view_id, "centre")
        off.append(abs(cx - box["width"] / 2))
        assert off[-1] < box["width"] * 0.1 and 0 < cy < box["height"], (t, cx, cy, box)
        # the selected marker's label sits at its marker
        label = player.locator("[data-testid=player-label].selected")
        lx, ly = (float(label.evaluate("(el) => parseFloat(el.style[k])".replace("k", f"'{k}'"))) for k in ("left", "top"))
        sx, sy = player_probe(page, view_id, "screenOf", label.get_attribute("data-name"))
        assert abs(lx - sx) < 1 and abs(ly - sy) < 1
    # not followed, the camera stays at the end of the walk: its start is far from the middle (or out of view)
    click_seen(page, player.get_by_test_id("player-follow"))
    scrub_to(page, player, round(t0, 3))
    centre = player_probe(page, view_id, "centre")
    assert centre is None or abs(centre[0] - box["width"] / 2) > max(box["width"] * 0.1, 5 * max(off)), (centre, off)
    click_seen(page, player.get_by_test_id("player-follow"))
    page.wait_for_function(f"async (id) => Math.abs((await {VIEWS}).playerOf(id).centre()[0] - {box['width'] / 2}) < 20",
                           arg=view_id)  # followed again at once


# ---- item 4: stored and detected events on one timeline -----------------------------------------------------

def test_stored_and_detected_events_on_one_timeline_with_an_axis_a_legend_and_their_times(run, walk):
    page = run
    events = open_read(page, "events")
    timeline = events.get_by_test_id("events-timeline")
    timeline.wait_for()
    stored = list(walk.events)
    assert timeline.get_attribute("data-events") == str(len(stored)) and timeline.get_attribute("data-origins") == "stored"
    # the detected events added to the same view (the detector selected, "+plot" of its output in the side panel)
    click_seen(page, page.get_by_test_id("node-title-detect"))
    click_seen(page, page.get_by_test_id("overlay-out"))
    page.wait_for_function("(el) => el.dataset.origins === 'stored|detect.out'", arg=timeline.element_handle())
    detected = int(timeline.get_attribute("data-events")) - len(stored)
    assert detected >= 8, detected  # about as many as stored: 3.6 s of walking, two feet
    legend = events.get_by_test_id("events-legend").inner_text()
    for text in ("Left", "Right", "Foot Strike", "Foot Off", "filled: stored", "hollow: detect.out"):
        assert text in legend, legend
    assert timeline.get_attribute("data-sides") == "Left,Right"
    # every stored event listed with its time
    rows = events.get_by_test_id("events-table").locator("tbody tr").all_inner_texts()
    listed = {tuple(r.split("\t")) for r in rows}
    for e in stored:
        assert (f"{e.time:.3f}", e.context, e.label, "stored") in listed, (e, sorted(listed)[:4])
    # hovering a mark names it and its time
    first = stored[0]
    lo, hi = float(timeline.get_attribute("data-lo")), float(timeline.get_attribute("data-hi"))
    left, width = float(timeline.get_attribute("data-plot-left")), float(timeline.get_attribute("data-plot-width"))
    box = timeline.bounding_box()
    right_lane = 6 + 1 * 2 * 18 + 9  # Right's lane, its first row (stored)
    page.mouse.move(box["x"] + left + (first.time - lo) / (hi - lo) * width, box["y"] + right_lane)
    tip = events.get_by_test_id("events-tip")
    tip.wait_for()
    assert tip.inner_text() == f"Right Foot Strike at {first.time:.3f} s (stored)"
    # the ink of both sides' colours on the canvas: the marks are drawn
    ink = timeline.evaluate("""(c) => { const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let l = 0, r = 0; for (let o = 0; o < d.length; o += 4) {
        if (Math.abs(d[o] - 255) + Math.abs(d[o + 1] - 107) + Math.abs(d[o + 2] - 107) < 30) l++;
        if (Math.abs(d[o] - 46) + Math.abs(d[o + 1] - 204) + Math.abs(d[o + 2] - 113) < 30) r++; } return [l, r]; }""")
    assert ink[0] > 100 and ink[1] > 100, ink
    # a click on a listed event moves the shared time cursor there (the player and plots follow)
    row = events.get_by_test_id("events-table").locator("tbody tr", has_text=f"{stored[2].time:.3f}")
    click_seen(page, row)
    page.wait_for_function("(t) => Math.abs(window.__mocapflow.timeCursor.get() - t) < 1e-9", arg=stored[2].time)


def test_the_timeline_fits_a_narrow_view(run):
    page = run
    events = page.locator("[data-testid=view-events]").last
    timeline = events.get_by_test_id("events-timeline")
    # four views side by side: each about 300 px wide
    for _ in range(3):
        click_seen(page, page.get_by_test_id("handle-read-out-out"))
    page.wait_for_function("() => document.querySelectorAll('.view').length === 4")
    body = events.locator(".view-body").bounding_box()
    page.wait_for_function("([el, w]) => Math.abs(Number(el.dataset.width) - w) < 12", arg=[timeline.element_handle(), body["width"]])
    box = timeline.bounding_box()
    assert body["width"] < 400 and box["x"] >= body["x"] - 0.5 and box["x"] + box["width"] <= body["x"] + body["width"] + 0.5, (box, body)
    # the axis's title and the last tick are inside the canvas
    assert float(timeline.get_attribute("data-plot-left")) + float(timeline.get_attribute("data-plot-width")) <= box["width"]


def test_the_gait_detector_says_which_markers_auto_chose(run):
    log = run.get_by_test_id("log-panel")
    line = log.locator("[data-testid=log-line]", has_text="markers auto chose")
    assert line.count() == 1, log.inner_text()
    assert line.inner_text().split("markers auto chose: ")[1] == \
        "sacrum LPSI+RPSI, left_heel LHEE, left_toe LTOE, right_heel RHEE, right_toe RTOE"
    assert line.inner_text().startswith("detect")

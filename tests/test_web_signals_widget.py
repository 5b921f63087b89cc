"""The notebook widget's views on a gait lab's C3D walk (issue 30, items 1 and 3), in Debian's chromium: the
built front end (``src/mocapflow/display/static/widget.js``, what anywidget loads) rendered into a page with a
model that holds what ``mocapflow.show(recording)`` holds (``timed_payload``; the data answered as its ``_payload``
command answers it), at 1280x720, no notebook server.
The plot's picker lists over the widget (its element clips what overflows, a notebook's cell may clip what is
fixed inside it: the list is in a layer of its own on the page) and picks with the keys; a force
plate's vertical force is plotted on an axis of its own; the plot's cursor and the player's time agree after
hovering the plot, and the model's ``time`` (what Python reads) is the same; the camera follows the walk.

Clicks are at the element's visible centre, once ``document.elementFromPoint`` there is the element.
"""

from __future__ import annotations

import json
from urllib.parse import urlparse

import pytest
from test_web_e2e import ARGS, CHROMIUM, sync_api
from seen import click_seen, seen_centre

from mocapflow import io
from mocapflow.display import widget as W

pytestmark = [pytest.mark.timeout(180), pytest.mark.shared_data,
              pytest.mark.skipif(not (W.STATIC / "widget.js").is_file(), reason="the widget is not built: run 'make widget'")]
WALK = "vicon_FunctionalWalk.c3d"
ORIGIN = "http://widget.test"
PAGE = """<!doctype html><html><head><link rel="stylesheet" href="/widget.css"></head>
<body style="margin: 8px; background: #fff"><div id="cell" style="width: 1200px"></div>
<script type="module">
import widget from "/widget.js";
const state = {view: "timed", height: 420, time: 0, ...(await (await fetch("/payload.json")).json())};
const handlers = {};
const fire = (name) => (handlers[name] || []).forEach((cb) => cb());
window.saved = [];
window.model = {
  get: (k) => state[k],
  set: (k, v) => { state[k] = v; fire(`change:${k}`); },
  save_changes: () => window.saved.push(state.time),
  on: (name, cb) => (handlers[name] ||= []).push(cb),
  off: (name, cb) => { handlers[name] = (handlers[name] || []).filter((x) => x !== cb); },
};
// the kernel's side of anywidget's command call: `_payload` answers the data, as MocapflowWidget does
const experimental = {invoke: async (name) => [name === "_payload" ? {previews: state.previews, graph: {}} : {}, []]};
widget.render({model: window.model, el: document.getElementById("cell"), experimental});
</script></body></html>"""


@pytest.fixture(scope="module")
def walk(shared_data):
    return io.read(shared_data / "c3d" / WALK)


@pytest.fixture(scope="module")
def page(walk):
    payload = json.dumps(W.timed_payload(walk)).encode()
    files = {"/": (PAGE.encode(), "text/html"), "/payload.json": (payload, "application/json"),
             "/widget.js": ((W.STATIC / "widget.js").read_bytes(), "text/javascript"),
             "/widget.css": ((W.STATIC / "widget.css").read_bytes(), "text/css")}

    def serve(route):
        body, kind = files[urlparse(route.request.url).path]
        route.fulfill(body=body, content_type=kind)

    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        pg = browser.new_page(viewport={"width": 1280, "height": 720})
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.set_default_timeout(30000)
        pg.route(f"{ORIGIN}/**", serve)
        pg.goto(f"{ORIGIN}/")
        pg.wait_for_selector(".mocapflow-widget [data-testid=player-canvas]")
        pg.wait_for_selector(".mocapflow-widget [data-testid=mfw-plot] .u-over")
        yield pg
        assert not errors, errors
        browser.close()


def test_the_picker_lists_over_the_widget_and_picks_a_force_plate(page, walk):
    plot = page.get_by_test_id("mfw-plot")
    click_seen(page, plot.get_by_test_id("plot-pick"))
    pop = page.get_by_test_id("plot-pick-pop")
    pop.wait_for()
    # in a layer on the page's body (a notebook's cell may clip what is fixed inside it), styled as the widget
    assert pop.evaluate("(el) => el.parentElement.matches('body > .mocapflow-widget.mfw-layer')")
    assert pop.evaluate("(el) => getComputedStyle(el).position") == "fixed"
    # the list reaches below the widget's bottom edge (the widget clips what overflows it) and is seen there
    widget = page.locator("#cell").bounding_box()
    box = pop.bounding_box()
    assert box["y"] + box["height"] > widget["y"] + widget["height"], (box, widget)
    seen_centre(pop.locator(".picker-item").last)
    click_seen(page, pop.get_by_role("button", name="none"))
    page.keyboard.type("pf1fz")
    page.wait_for_function("() => document.querySelectorAll('[data-testid=plot-pick-pop] .picker-item').length === 1")
    page.keyboard.press("Enter")
    page.keyboard.press("Escape")
    pop.wait_for(state="detached")
    page.wait_for_function("""() => [...document.querySelectorAll('[data-testid=mfw-plot] .u-legend .u-series')]
        .filter((r) => r.offsetParent).map((r) => r.innerText.trim()).join('|') === 'vicon_FunctionalWalk.c3d PF1Fz'""")
    unit = walk.analogs.units[walk.analogs.labels.index("PF1Fz")]
    assert plot.get_by_test_id("plot").get_attribute("data-units") == unit  # its axis alone: the angles are gone


def test_after_hovering_the_plot_its_cursor_the_player_and_python_agree(page, walk):
    plot = page.get_by_test_id("mfw-plot")
    over = plot.locator(".u-over")
    box = over.bounding_box()
    x, y = box["x"] + box["width"] * 0.6, box["y"] + box["height"] / 2
    assert page.evaluate("([x, y]) => document.elementFromPoint(x, y)?.classList.contains('u-over')", [x, y])
    page.mouse.move(box["x"] + box["width"] * 0.3, y)
    page.mouse.move(x, y, steps=5)
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] + 150)  # away, below the plot
    clock = page.locator(".mocapflow-widget .player-controls .mono")
    cursor = plot.get_by_test_id("plot-cursor")
    # the model's time is the last one sent (at most every 100 ms, the last always)
    page.wait_for_function("() => Math.abs(window.model.get('time') - Number(document.querySelector("
                           "'[data-testid=mfw-plot] [data-testid=plot-cursor]').dataset.t)) < 1e-9")
    t = float(cursor.get_attribute("data-t"))
    m = walk.markers
    t0, t1 = m.start, m.start + (m.n_frames - 1) / m.rate
    assert t0 + 0.5 * (t1 - t0) < t < t0 + 0.7 * (t1 - t0), (t, t0, t1)
    assert clock.inner_text().strip() == f"{t:.2f} s"
    # the cursor line is drawn where the plot puts that time, and it is the line seen there
    left = float(cursor.evaluate("(el) => parseFloat(el.style.left)"))
    assert abs(box["x"] + left - x) <= 1.5, (left, x - box["x"])
    assert cursor.is_visible()


def test_the_widget_camera_follows_the_walk(page, walk):
    m = walk.markers
    t0, t1 = m.start, m.start + (m.n_frames - 1) / m.rate
    canvas = page.locator(".mocapflow-widget [data-testid=player-canvas]")
    box = canvas.bounding_box()
    # a time from Python at the start, then at the end of the walk: the subject stays near the middle
    for t in (t0, (t0 + t1) / 2, t1):
        page.evaluate("(t) => window.model.set('time', t)", t)
        page.wait_for_function("(t) => document.querySelector('.mocapflow-widget .player-controls .mono')"
                               ".innerText.trim() === t.toFixed(2) + ' s'", arg=t)
        centre = page.evaluate("""() => {
            const host = document.querySelector('.mocapflow-widget [data-testid=player-host]');
            return host.dataset.centre ? host.dataset.centre.split(',').map(Number) : null; }""")
        assert centre and abs(centre[0] - box["width"] / 2) < box["width"] * 0.1 and 0 < centre[1] < box["height"], (t, centre)

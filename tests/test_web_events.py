"""The gait plug-in's events timeline (``plugins/mocapflow-gait/.../web/timeline.js``, issue 30 item 4) in Debian's
chromium, as the workbench loads it (an ES module, ``render(element, preview, context)`` of ``events.js``), on
a trial of the Vicon walk (the *Trial events* node's preview): its stored events and the ones the plug-in detects
from its markers, and which markers it took. The timeline is as wide as its view, a narrow one too, and is drawn
again at the new width when the view is resized; hovering a mark names the event and its time.
"""

from __future__ import annotations

import json
from pathlib import Path
from urllib.parse import urlparse

import pytest
from test_web_e2e import ARGS, CHROMIUM, sync_api

import mocapflow_gait
from mocapflow import io
from mocapflow_gait import session

pytestmark = [pytest.mark.timeout(120), pytest.mark.shared_data]
WEB = Path(mocapflow_gait.__file__).parent / "web"
ORIGIN = "http://gait.test"
PAGE = """<!doctype html><html><body style="margin: 0"><div id="view" style="width: 260px"></div>
<script type="module">
import { render } from "/events.js";
const preview = await (await fetch("/trial.json")).json();
render(document.getElementById("view"), preview, {});
window.ready = true;
</script></body></html>"""


@pytest.fixture(scope="module")
def trial(shared_data):
    """The *Trial events* node's preview of the walk (events "both"): its stored events, those detected from its
    markers, and which markers detection took."""
    rec = io.read(shared_data / "c3d" / "vicon_FunctionalWalk.c3d")
    pv = session.trial_events(rec, "both")._mocapflow_preview_()
    assert {r["origin"] for r in pv["events"]} == {"stored", "detected"}
    assert sum(r["origin"] == "stored" for r in pv["events"]) == len(rec.events) == 11
    return pv


@pytest.fixture(scope="module")
def page(trial):
    files = {"/": (PAGE.encode(), "text/html"), "/trial.json": (json.dumps(trial).encode(), "application/json")}
    files.update({f"/{f.name}": (f.read_bytes(), "text/javascript") for f in WEB.glob("*.js")})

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
        pg.wait_for_function("() => window.ready === true")
        yield pg
        assert not errors, errors
        browser.close()


def test_a_narrow_view_has_the_whole_timeline_and_a_wider_one_redraws_it(page):
    canvas = page.get_by_test_id("gait-events-canvas")
    assert canvas.evaluate("(c) => c.width") == 260  # as wide as its view, not wider (it was at least 320)
    box = canvas.bounding_box()
    assert box["x"] + box["width"] <= 260
    # the axis's title is drawn inside: dark pixels at the bottom centre
    ink = canvas.evaluate("""(c) => { const d = c.getContext('2d').getImageData(0, c.height - 12, c.width, 10).data;
        let n = 0; for (let o = 0; o < d.length; o += 4) n += d[o] < 120; return n; }""")
    assert ink > 20, ink
    page.evaluate("() => { document.getElementById('view').style.width = '700px'; }")
    page.wait_for_function("() => document.querySelector('[data-testid=gait-events-canvas]').width === 700")
    assert canvas.evaluate("(c) => c.height") == 6 + 2 * 22 + 28  # one trial: a lane per side, the time axis


def test_hovering_a_mark_names_the_event_and_its_time(page, trial):
    canvas = page.get_by_test_id("gait-events-canvas")
    first = min((r for r in trial["events"] if r["origin"] == "stored"), key=lambda r: r["time_s"])
    times = [r["time_s"] for r in trial["events"]]
    lo, hi = min(times), max(times)
    pad = 0.02 * (hi - lo)
    width = canvas.evaluate("(c) => c.width")
    left = min(90, round(width * 0.35))
    x = left + (first["time_s"] - lo + pad) / (hi - lo + 2 * pad) * (width - left - 12)
    y = 6 + (1 if first["side"] == "R" else 0) * 22 + 0.3 * 22
    box = canvas.bounding_box()
    assert page.evaluate("([x, y]) => document.elementFromPoint(x, y)?.dataset.testid",
                         [box["x"] + x, box["y"] + y]) == "gait-events-canvas"
    page.mouse.move(box["x"] + x, box["y"] + y)
    side = "Right" if first["side"] == "R" else "Left"
    name = "foot strike" if first["event"] == "strike" else "foot off"
    page.wait_for_function("(want) => document.querySelector('[data-testid=gait-events-canvas]').title === want",
                           arg=f"{trial['trial']}: {side} {name} at {first['time_s']:.3f} s (stored)")


def test_the_trial_says_which_markers_detection_took(page, trial):
    assert trial["markers"] == {"sacrum": "LPSI+RPSI", "left_heel": "LHEE", "left_toe": "LTOE", "right_heel": "RHEE",
                                "right_toe": "RTOE"}
    assert page.get_by_test_id("gait-events-markers").inner_text() == \
        "detected from the markers sacrum LPSI+RPSI, left heel LHEE, left toe LTOE, right heel RHEE, right toe RTOE"

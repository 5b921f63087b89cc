"""The widget's loader (src/mocapflow/display/loader.js, what a saved notebook stores as each widget's
``_esm``) in Debian's chromium: a page renders it twice, as anywidget does, with models holding the synced
state of a real ``mocapflow.show(motion)`` and a command call answered the way MocapflowWidget answers it,
held back until the test lets the kernel answer.

Until then each view says what it waits for; the front end is asked for once for the page, and once it
is answered both views draw the live player, each having asked for its data. (A reopened notebook, whose
views no kernel answers, shows each output's image instead: tests/test_notebook_reopen.py.)
"""

from __future__ import annotations

import json
from urllib.parse import urlparse

import pytest
from test_web_e2e import ARGS, CHROMIUM, sync_api

import mocapflow
from mocapflow import io, samples
from mocapflow.display import widget as W

pytestmark = [pytest.mark.timeout(180),
              pytest.mark.skipif(not (W.STATIC / "widget.js").is_file(), reason="the widget is not built: make widget")]

ORIGIN = "http://loader.test"
PAGE = """<!doctype html><html><body style="margin: 8px; background: #fff">
<div id="a" style="width: 1200px"></div><div id="b" style="width: 1200px"></div>
<script type="module">
import loader from "/loader.js";
const given = await (await fetch("/state.json")).json();
const bytes = async (path) => new DataView(await (await fetch(path)).arrayBuffer());
const code = [await bytes("/widget.js"), await bytes("/widget.css")];
window.asked = [];
const held = [];
window.answer = () => { window.live = true; while (held.length) held.shift()(); };
// the kernel's side of anywidget's command call, as MocapflowWidget answers it
function invoke(name) {
  window.asked.push(name);
  const reply = name === "_code" ? [{version: given.state._bundle}, code] : [{previews: given.previews, graph: {}}, []];
  return new Promise((resolve) => (window.live ? resolve(reply) : held.push(() => resolve(reply))));
}
function model() {
  const state = {...given.state}, handlers = {};
  return {
    get: (k) => state[k],
    set: (k, v) => { state[k] = v; (handlers[`change:${k}`] || []).forEach((cb) => cb()); },
    save_changes: () => {},
    on: (name, cb) => (handlers[name] ||= []).push(cb),
    off: (name, cb) => { handlers[name] = (handlers[name] || []).filter((x) => x !== cb); },
  };
}
for (const id of ["a", "b"]) loader.render({model: model(), el: document.getElementById(id), experimental: {invoke}});
</script></body></html>"""


@pytest.fixture(scope="module")
def page():
    w = mocapflow.show(io.read(samples.path("bvh/cmu_12_01_walk.bvh")).motion)
    given = {"state": w.get_state(), "previews": w.previews}
    files = {"/": (PAGE.encode(), "text/html"), "/state.json": (json.dumps(given).encode(), "application/json"),
             "/loader.js": (W.LOADER.read_bytes(), "text/javascript"),
             "/widget.js": ((W.STATIC / "widget.js").read_bytes(), "application/octet-stream"),
             "/widget.css": ((W.STATIC / "widget.css").read_bytes(), "application/octet-stream")}

    def serve(route):
        body, kind = files[urlparse(route.request.url).path]
        route.fulfill(body=body, content_type=kind)

    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        pg = browser.new_page(viewport={"width": 1280, "height": 900})
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.set_default_timeout(30000)
        pg.route(f"{ORIGIN}/**", serve)
        pg.goto(f"{ORIGIN}/")
        yield pg
        assert not errors, errors
        browser.close()


def test_one_code_request_then_the_live_views(page):
    page.wait_for_function("() => window.asked?.length === 1")
    for view in ("#a", "#b"):
        assert page.inner_text(view) == "mocapflow: waiting for the kernel, which sends this view's code and data…"
    assert page.evaluate("() => window.asked") == ["_code"]       # one request for the page's two views
    page.evaluate("() => window.answer()")
    for view in ("#a", "#b"):
        page.wait_for_selector(f"{view}.mocapflow-widget [data-testid=player-canvas]")
        page.wait_for_selector(f"{view}.mocapflow-widget [data-testid=mfw-plot] .u-over")
        assert "waiting for the kernel" not in page.inner_text(view)
    assert page.evaluate("() => window.asked") == ["_code", "_payload", "_payload"]
    assert page.evaluate("() => document.querySelectorAll('style[data-mocapflow-widget]').length") == 1

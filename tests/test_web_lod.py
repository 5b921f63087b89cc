"""Node level of detail (issue 30): below a zoom of 0.5 a node is drawn simplified, its title alone, large and
legible on screen, in Debian's chromium at a laptop's 1280x720 against a real ``mocapflow serve``.

Checked where a person sees it: at the "fit" zoom of the paper's Table 1 graph (32 nodes) and of a 100-node
graph, and over a sweep of zooms: every node simplified, pin names and summaries not drawn, pins still drawn,
each title's font on screen >= 9 px, its lines inside the node's box and drawn on top there (hit-tested),
light text pixels on the box in a screenshot; boxes too small for a legible line show no text; zooming in
gives the full node back; at the 1000-node graph's fit zoom, boxes without scraps of titles. Far out (below
edges.tsx's EDGES_ZOOM) the wires are one layer on React Flow's own curves, following a moved node, with the
pins as squares on their handles, which come back, hit-tested, under the pointer and while a wire is drawn.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from test_web_e2e import FIRST_LOAD_MS, LOADED_MS, frames
from test_web_workbench import browser, server  # noqa: F401 (fixtures: the workbench's server and chromium)

pytestmark = pytest.mark.timeout(300)
W, H = 1280, 720
LOD_ZOOM, LEGIBLE_PX, PAD_X, MIN_CHARS = 0.5, 9, 17, 4  # web/src/lod.ts
EDGES_ZOOM = 0.25  # web/src/edges.tsx


def chains(n_chains: int, chain: int) -> dict:
    """``n_chains`` rows of ``chain`` nodes: a synthetic knee, then noise, filter, frames and denoising stages."""
    stages = ["mocapflow.noise.euler", "mocapflow.denoise.butterworth", "mocapflow.select.frames",
              "mocapflow.denoise.lifting", "mocapflow.convert.continuity"]
    nodes, edges = {}, []
    for c in range(n_chains):
        nodes[f"s{c}"] = {"type": "mocapflow.synthetic.knee", "settings": {}, "ui": {"pos": [0, c * 120]}}
        for k in range(1, chain):
            nodes[f"n{c}_{k}"] = {"type": stages[(k - 1) % len(stages)], "settings": {}, "ui": {"pos": [k * 260, c * 120]}}
            edges.append({"from": {"node": f"s{c}" if k == 1 else f"n{c}_{k - 1}", "pin": "out"},
                          "to": {"node": f"n{c}_{k}", "pin": "motion"}})
    return {"format": "mocapflow-graph", "version": 1, "name": f"chains-{n_chains}x{chain}", "nodes": nodes,
            "edges": edges, "annotations": []}


@pytest.fixture
def page(server, browser):
    base, token, _ = server
    context = browser.new_context(viewport={"width": W, "height": H})
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.on("dialog", lambda d: d.accept() if d.type == "beforeunload" else d.dismiss())
    pg.set_default_timeout(LOADED_MS)
    pg.goto(f"{base}/?token={token}&graph=graphs/table1_denoising.json")
    pg.wait_for_selector(".react-flow__node", timeout=FIRST_LOAD_MS)
    yield pg
    assert not errors, errors
    context.close()


SEEN = """() => {
  const zoom = window.__mocapflow.rf.getViewport().zoom;
  return {zoom, nodes: [...document.querySelectorAll('.react-flow__node .mf-node')].map((node) => {
    const box = node.getBoundingClientRect(), t = node.querySelector('.mf-lod-title');
    const pinText = [...node.querySelectorAll('.mf-pin span, .mf-node-summary, .mf-node-name')]
      .filter((e) => getComputedStyle(e).visibility !== 'hidden').length;
    const handles = [...node.querySelectorAll('.mf-handle')].filter((e) => getComputedStyle(e).visibility !== 'hidden').length;
    const out = {id: node.dataset.testid, lod: node.classList.contains('lod'), pinText, handles,
                 box: [box.left, box.top, box.right, box.bottom]};
    if (!t) return out;
    const lines = [...t.children].map((l) => {
      const range = document.createRange(); range.selectNodeContents(l);
      const r = range.getBoundingClientRect();
      const hit = document.elementFromPoint((r.left + r.right) / 2, (r.top + r.bottom) / 2);
      return {text: l.textContent, rect: [r.left, r.top, r.right, r.bottom], hit: !!hit && t.contains(hit)};
    });
    // the font's size on screen: its CSS size times the scale the canvas draws the node at
    return {...out, tooltip: t.title, lines, screenPx: parseFloat(getComputedStyle(t).fontSize) * box.width / node.offsetWidth};
  })};
}"""


def seen(page) -> dict:
    return page.evaluate(SEEN)


def wait_lod(page, on: bool) -> None:
    """Wait until every node is drawn simplified (``on``: its title laid out, once its box is measured) or in
    full, at the zoom it is at."""
    page.wait_for_function("""(on) => { const n = [...document.querySelectorAll('.react-flow__node .mf-node')];
        return n.length > 0 && n.every((e) => e.classList.contains('lod') === on
          && (!on || !!e.querySelector('.mf-lod-title'))); }""", arg=on)
    frames(page)


def open_graph(page, graph: dict) -> None:
    """Open ``graph`` and wait until its own nodes (not the previous graph's) are drawn and measured."""
    page.evaluate("(d) => window.__mocapflow.openDoc(d, null)", graph)
    page.wait_for_function("""(ids) => ids.every((id) => { const e = document.querySelector(`.react-flow__node-mf[data-id="${id}"]`);
        return e && getComputedStyle(e).visibility !== 'hidden'; })
        && document.querySelectorAll('.react-flow__node-mf').length === ids.length""", arg=list(graph["nodes"]))


SET_ZOOM = """async (z) => {
  const rf = window.__mocapflow.rf;
  let still = 0;
  for (let i = 0; i < 1200 && still < 10; i++) {
    const v = rf.getViewport();
    if (Math.abs(v.zoom - z) > 1e-9 || v.x !== 20 || v.y !== 20) { rf.setViewport({x: 20, y: 20, zoom: z}); still = 0; }
    else still++;
    await new Promise((r) => requestAnimationFrame(r));
  }
  return still >= 10;
}"""


def set_zoom(page, zoom: float) -> None:
    """Set the view to ``zoom`` and wait until it stays there for 10 frames (the editor's own fit of a graph
    just opened may come after the first set, and is undone)."""
    assert page.evaluate(SET_ZOOM, zoom), zoom


def light_share(page, box: list[float]) -> float:
    """The share of a screenshot's pixels inside ``box`` (CSS px) that are the title's light text."""
    from PIL import Image
    x0, y0, x1, y1 = box
    png = page.screenshot(clip={"x": x0, "y": y0, "width": x1 - x0, "height": y1 - y0})
    return float(np.mean(np.asarray(Image.open(io.BytesIO(png)).convert("L")) > 170))


def check_titles(nodes: list[dict], titles: dict[str, str], zoom: float) -> int:
    """Assert what every simplified node shows at ``zoom``; the number of nodes that show their whole title."""
    whole = 0
    for n in nodes:
        nid = n["id"].removeprefix("node-")
        assert n["lod"] and n["pinText"] == 0, n  # simplified: no pin names, summary or normal title drawn
        # the pins themselves stay (wires end there, they stay grabbable); below EDGES_ZOOM drawn by the wires' layer
        assert n["handles"] >= 1 if zoom >= EDGES_ZOOM else n["handles"] == 0, n
        assert n["tooltip"] == titles[nid], n
        if not n["lines"]:  # only a box lower than a legible line, or too narrow for 4 characters, shows none
            top = LEGIBLE_PX * 2 ** 0.25  # the largest floor on screen (the coarsest zoom of a step)
            inner = (n["box"][2] - n["box"][0]) * (1 - 2 * PAD_X / 220)
            assert n["box"][3] - n["box"][1] < top or inner < MIN_CHARS * 0.75 * top, n
            continue
        assert n["screenPx"] >= LEGIBLE_PX, n
        x0, y0, x1, y1 = n["box"]
        for line in n["lines"]:
            lx0, ly0, lx1, ly1 = line["rect"]
            assert x0 <= lx0 and lx1 <= x1 and y0 - 1 <= ly0 and ly1 <= y1 + 1, (n["id"], line, n["box"])
            assert line["hit"], (n["id"], line)  # drawn on top, not under a pin or a neighbour
            assert line["text"].removesuffix("…") in titles[nid], (line, titles[nid])
        shown = " ".join(line["text"] for line in n["lines"])
        whole += shown == " ".join(titles[nid].split())
        assert shown == " ".join(titles[nid].split()) or "…" in shown, (shown, titles[nid])
    return whole


def titles_of(page) -> dict[str, str]:
    """Each node's whole title, from its normal title (drawn or not; a long one is whole in its tooltip)."""
    return page.evaluate("""() => Object.fromEntries([...document.querySelectorAll('.react-flow__node')]
        .map((e) => { const n = e.querySelector('.mf-node-name'); return [e.dataset.id, n.title || n.textContent]; }))""")


def test_the_paper_graph_at_fit_zoom_shows_legible_titles(page):
    page.get_by_test_id("canvas").wait_for()
    page.evaluate("() => window.__mocapflow.rf.fitView({padding: 0.15, maxZoom: 1.2})")
    wait_lod(page, True)
    got = seen(page)
    assert got["zoom"] < LOD_ZOOM and len(got["nodes"]) == 32, got["zoom"]
    whole = check_titles(got["nodes"], titles_of(page), got["zoom"])
    assert whole >= 3, whole  # short titles ("Merge tables") whole, the others cut
    first = got["nodes"][0]
    assert light_share(page, first["box"]) > 0.04  # the title's light letters are on screen
    # the full node back when zoomed in, and simplified again when zoomed out
    set_zoom(page, 1.0)
    wait_lod(page, False)
    full = seen(page)["nodes"]
    assert all(not n["lod"] and n["pinText"] >= 2 for n in full)
    assert page.locator(".mf-lod-title").count() == 0
    set_zoom(page, 0.3)
    wait_lod(page, True)


@pytest.mark.parametrize("zoom", [0.49, 0.4, 0.32, 0.272, 0.2, 0.15])
def test_a_100_node_graph_is_legible_at_every_far_zoom(page, zoom):
    graph = chains(10, 10)
    open_graph(page, graph)
    set_zoom(page, zoom)
    wait_lod(page, True)
    got = seen(page)
    c = page.get_by_test_id("canvas").bounding_box()
    on_screen = [n for n in got["nodes"] if n["box"][0] >= c["x"] and n["box"][1] >= c["y"]
                 and n["box"][2] <= c["x"] + c["width"] and n["box"][3] <= c["y"] + c["height"]]
    assert on_screen
    titles = titles_of(page)
    whole = check_titles(on_screen, titles, zoom)
    assert max(n["screenPx"] for n in on_screen) <= 4.2 * LEGIBLE_PX  # large, not a poster
    if zoom >= 0.2:
        assert sum(bool(n["lines"]) for n in on_screen) >= 0.6 * len(on_screen)
    if zoom >= 0.45:
        assert whole == len(on_screen), zoom  # there, every title of this graph fits whole


def test_boxes_too_small_on_screen_show_no_text(page):
    graph = chains(10, 10)
    open_graph(page, graph)
    set_zoom(page, 0.08)  # a 97 px node is 8 px high: no legible line fits
    wait_lod(page, True)
    nodes = seen(page)["nodes"]
    assert nodes and all(not n.get("lines") and n["pinText"] == 0 for n in nodes)
    assert page.locator(".mf-lod-title div").count() == 0


def test_a_1000_node_graph_at_fit_zoom_is_boxes_without_cut_scraps(page):
    open_graph(page, chains(40, 25))  # benchmarks/bench_web.py's graph
    page.evaluate("() => window.__mocapflow.rf.fitView({padding: 0.02})")
    wait_lod(page, True)
    got = seen(page)
    assert got["zoom"] < 0.2 and len(got["nodes"]) == 1000, got["zoom"]
    check_titles(got["nodes"], titles_of(page), got["zoom"])  # a 27 px wide box holds 3 letters: no "Bu…" drawn


RF_WIRES = "() => [...document.querySelectorAll('.react-flow__edge-path')].map((p) => p.getAttribute('d')).sort()"
FAR_WIRES = """() => [...document.querySelectorAll('.react-flow__viewport [data-testid=far-edges] > path')]
  .flatMap((p) => p.getAttribute('d').split(/ (?=M)/)).sort()"""


def far_wires(page, before: list[str] | None = None) -> list[str]:
    """The far-zoom layer's wires (one SVG path per colour, split into one ``d`` per wire), once drawn (and not
    ``before``)."""
    page.wait_for_function(f"(before) => {{ const w = ({FAR_WIRES})(); return w.length > 0 "
                           "&& JSON.stringify(w) !== JSON.stringify(before); }", arg=before)
    return page.evaluate(FAR_WIRES)


def test_far_out_the_wires_are_one_layer_drawn_where_react_flow_draws_them(page):
    graph = chains(10, 10)
    open_graph(page, graph)
    set_zoom(page, 0.3)  # above edges.tsx's EDGES_ZOOM: React Flow's own edges
    wait_lod(page, True)
    page.wait_for_function("() => document.querySelectorAll('.react-flow__edge-path').length === 90")
    near = page.evaluate(RF_WIRES)
    assert page.get_by_test_id("far-edges").count() == 0
    set_zoom(page, 0.2)  # below it: React Flow's edges hidden, every wire in the layer, on the same curve
    far = far_wires(page)
    assert page.locator(".react-flow__edge").count() == 0
    assert far == near and len(set(far)) == 90
    assert page.locator("[data-testid=far-edges] > path").count() == 1  # all 90 wires have one type: one path
    # the pins too, one square each where its node's own (hidden) handle is, which comes back under the pointer
    squares = page.evaluate("""() => [...document.querySelectorAll('.mf-far-pins path')].flatMap((p) => p.getAttribute('d').split('z')
      .filter(Boolean).map((d) => { const [x, y] = d.slice(1).split(/[ h]/).map(Number); return [x + 17.5, y + 17.5]; }))""")
    handles = page.locator(".mf-handle")
    assert len(squares) == handles.count() >= 190  # every pin of the 100 nodes (some take two)
    h = page.get_by_test_id("handle-n4_2-out-out")
    assert h.evaluate("(e) => getComputedStyle(e).visibility") == "hidden"
    vp = page.evaluate("() => window.__mocapflow.rf.getViewport()")
    box = h.bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    canvas = page.locator(".react-flow").bounding_box()
    assert min(abs((canvas["x"] + vp["x"] + sx * vp["zoom"]) - cx) + abs((canvas["y"] + vp["y"] + sy * vp["zoom"]) - cy)
               for sx, sy in squares) < 1.5  # a square drawn on the hidden handle's centre
    node = page.get_by_test_id("node-n4_2").bounding_box()
    page.mouse.move(node["x"] + node["width"] / 2, node["y"] + node["height"] / 2)
    page.mouse.move(cx, cy)
    page.wait_for_function("(e) => getComputedStyle(e).visibility === 'visible'", arg=h.element_handle())
    assert page.evaluate("([x, y]) => document.elementFromPoint(x, y).dataset.testid", [cx, cy]) == "handle-n4_2-out-out"
    page.mouse.move(5, 5)
    # a node moved while far out takes its wires along (the layer follows the document)
    graph["nodes"]["n3_4"]["ui"]["pos"] = [4 * 260, 3 * 120 + 50]
    page.evaluate("(d) => window.__mocapflow.openDoc(d, null)", graph)
    set_zoom(page, 0.2)
    moved = far_wires(page, far)
    assert len(set(moved) - set(far)) == 2  # the wire into n3_4 and the one out of it
    set_zoom(page, 0.3)
    page.wait_for_function("() => document.querySelectorAll('.react-flow__edge-path').length === 90")
    assert page.evaluate(RF_WIRES) == moved


def test_far_out_a_wire_is_drawn_from_a_hidden_pin_to_another(page):
    graph = chains(10, 10)
    open_graph(page, graph)
    set_zoom(page, 0.2)
    far_wires(page)
    src, dst = page.get_by_test_id("handle-n4_2-out-out"), page.get_by_test_id("handle-n6_3-in-motion")
    node = page.get_by_test_id("node-n4_2").bounding_box()
    page.mouse.move(node["x"] + node["width"] / 2, node["y"] + node["height"] / 2)  # over the node: its pins come back
    page.wait_for_function("(e) => getComputedStyle(e).visibility === 'visible'", arg=src.element_handle())
    a, b = src.bounding_box(), dst.bounding_box()
    page.mouse.move(a["x"] + a["width"] / 2, a["y"] + a["height"] / 2)
    page.mouse.down()
    page.mouse.move(b["x"] + b["width"] / 2, b["y"] + b["height"] / 2 + 3, steps=8)
    # while the wire is drawn, every pin is drawn by its node again, saying whether it takes the wire
    assert dst.evaluate("(e) => getComputedStyle(e).visibility") == "visible"
    assert "compatible" in (dst.get_attribute("class") or "")
    page.mouse.move(b["x"] + b["width"] / 2, b["y"] + b["height"] / 2, steps=2)
    page.mouse.up()
    page.wait_for_function("""() => window.__mocapflow.getDoc().edges.some((e) => e.from.node === 'n4_2' && e.to.node === 'n6_3')""")
    page.mouse.move(5, 5)  # off the node: hidden again, drawn by the layer (with the new wire)
    page.wait_for_function("(e) => getComputedStyle(e).visibility === 'hidden'", arg=dst.element_handle())
    assert page.locator(".react-flow__edge").count() == 0

"""Gap-filled markers in the workbench (issue 27, item 4), in Debian's chromium against a real ``mocapflow serve``:
a Plug-in Gait walk with a heel gap cut in, read and gap-filled by a graph; the time plot draws the filled
stretch dashed in a lighter shade and leaves a gap too long to fill blank; the 3D player draws the heel as a
hollow white ring at a filled frame and as a dot elsewhere.

One server, browser page and run for the module; the tests look at the views that run opened.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_web_workbench import module_page, node_, open_graph, run_and_wait, server, wire  # noqa: F401 (server: a fixture)

from mocapflow import io
from mocapflow.data.markers import Markers

pytestmark = [pytest.mark.timeout(300), pytest.mark.shared_data]
W, H = 1280, 720
MARKER = "LHEE"
FILLED = (60, 100)  # frames cut and filled: 0.4 s
GAP = (160, 280)    # frames cut and left: 1.2 s, longer than max_gap_s


@pytest.fixture(scope="module")
def walk(server, shared_data):
    """``data/walk_gaps.c3d`` in the workspace: the walk with the two heel gaps cut; its start and rate."""
    workspace = server[2]
    rec = io.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    m = rec.markers
    j = m.index(MARKER)
    assert np.isfinite(m.positions[:, j]).all()  # the heel is seen throughout: both gaps are ours
    cut = m.positions.copy()
    cut[slice(*FILLED), j] = np.nan
    cut[slice(*GAP), j] = np.nan
    gappy = Markers(m.labels, cut, m.rate, m.start, m.unit, residuals=m.residuals, up_axis=m.up_axis)
    (workspace / "data").mkdir(exist_ok=True)
    io.write(rec.replaced(markers=gappy), workspace / "data" / "walk_gaps.c3d")
    return m.start, m.rate


@pytest.fixture(scope="module")
def page(server):
    with module_page(server, (W, H), 15000) as pg:
        yield pg


@pytest.fixture(scope="module")
def views(page, walk):
    """Read file -> Fill gaps, run; the filled output opened in the player and a plot of the heel alone:
    ``(player view id, plot view id)``."""
    open_graph(page, {"format": "mocapflow-graph", "version": 1, "name": "fill", "annotations": [],
                      "nodes": {"read": node_("mocapflow.io.read", 0, 0, path="data/walk_gaps.c3d"),
                                "fill": node_("mocapflow.condition.fill_gaps", 320, 0, method="auto", max_gap_s=1.0,
                                              fill_ends=False)},  # only interior gaps: 0.3 s in, nothing filled
                      "edges": [wire("read", "out", "fill", "markers")]})
    run_and_wait(page)
    assert page.get_by_test_id("run-status").get_attribute("data-status") == "finished"
    page.get_by_test_id("handle-fill-out-filled").click()  # markers open in the player
    player = page.locator("[data-testid=view-player]").last
    player.get_by_test_id("player-canvas").wait_for()
    player.get_by_test_id("open-plot").click()
    plot = page.locator("[data-testid=view-plot]").last
    plot.locator("canvas").first.wait_for()
    plot_id = plot.get_attribute("data-view")
    # the recording's model outputs are plotted first: none of them, the heel alone
    plot.get_by_test_id("plot-pick").click()
    plot.get_by_test_id("plot-pick-pop").get_by_role("button", name="none").click()
    plot.get_by_test_id("plot-pick-search").fill(MARKER)
    plot.get_by_test_id(f"plot-pick-item-{MARKER}").locator("input").check()
    plot.get_by_test_id("plot-pick").click()  # closed again
    plot.get_by_test_id("plot-pick-pop").wait_for(state="detached")
    # x, y, z measured and their filled stretches
    page.wait_for_function("async (id) => (await window.__mocapflow.views()).plotOf(id)?.series.length === 7", arg=plot_id)
    return player.get_attribute("data-view"), plot_id


PLOT_PIXELS = """async (id) => {
    const u = (await window.__mocapflow.views()).plotOf(id);
    const ratio = u.bbox.width / u.over.clientWidth;  // canvas pixels per CSS pixel
    const hex = (c) => [1, 3, 5].map((k) => parseInt(c.slice(k, k + 2), 16));
    const colour = (i) => hex(u.series[i].stroke(u, i));
    const measured = [], filled = [];
    u.series.forEach((s, i) => { if (i > 0) (s.class === 'mf-filled' ? filled : measured).push(colour(i)); });
    const {left, top, width, height} = u.bbox;
    const d = u.ctx.getImageData(left, top, width, height).data;
    const near = (cs, o) => cs.some((c) => Math.abs(d[o] - c[0]) + Math.abs(d[o + 1] - c[1]) + Math.abs(d[o + 2] - c[2]) <= 30);
    const out = {measured: [], filled: []};
    for (let y = 0; y < height; y++) for (let x = 0; x < width; x++) {
        const o = 4 * (y * width + x);
        const t = u.posToVal(x / ratio, 'x');
        if (near(filled, o)) out.filled.push(t); else if (near(measured, o)) out.measured.push(t);
    }
    return {...out, spanGaps: u.series.slice(1).map((s) => s.spanGaps), key: !!u.root.querySelector('[data-testid=plot-filled-key]'),
            dashed: u.series.slice(1).map((s) => !!s.dash)};
}"""


def test_the_plot_draws_the_filled_stretch_dashed_and_lighter_and_a_gap_as_a_gap(page, views, walk):
    start, rate = walk
    _, plot_id = views
    got = page.evaluate(PLOT_PIXELS, plot_id)
    assert got["spanGaps"] == [False] * 6 and got["dashed"] == [False] * 3 + [True] * 3 and got["key"]
    filled, measured = np.array(got["filled"]), np.array(got["measured"])
    # the filled style: inside the filled frames, joined to the measured samples on each side, nowhere else
    lo, hi = start + (FILLED[0] - 1) / rate, start + FILLED[1] / rate
    assert filled.size > 100 and lo - 0.01 <= filled.min() and filled.max() <= hi + 0.01, (filled.min(), filled.max())
    assert filled.min() < lo + 0.05 and filled.max() > hi - 0.05  # over the whole stretch
    # the measured style: before, between and after, never inside the filled stretch
    inside = (measured > lo + 0.02) & (measured < hi - 0.02)
    assert measured.size > 300 and not inside.any(), measured[inside][:5]
    # the gap left (longer than max_gap_s) is blank: no line of either style across it
    g0, g1 = start + (GAP[0] - 1) / rate + 0.02, start + GAP[1] / rate - 0.02
    assert not ((filled > g0) & (filled < g1)).any() and not ((measured > g0) & (measured < g1)).any()
    assert (measured > g1).any() and (measured < lo).any()  # the heel is drawn on either side
    # the legend has one entry for the filled style and none per companion
    legend = page.locator(f"[data-view={plot_id}] .u-legend")
    assert legend.get_by_test_id("plot-filled-key").inner_text().strip() == "filled"
    shown = legend.evaluate("(el) => [...el.querySelectorAll('.u-series')].filter((r) => r.offsetParent).map((r) => r.innerText.trim())")
    assert shown == [f"fill.filled {MARKER} {a}" for a in "xyz"] + ["filled"]


WHITE = """(sel) => {
    const c = document.querySelector(sel);
    const off = document.createElement('canvas');
    off.width = c.width; off.height = c.height;
    const ctx = off.getContext('2d');
    ctx.drawImage(c, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] > 235 && d[i + 1] > 235 && d[i + 2] > 235) n++;
    return n;
}"""


def hover_plot_at(page, plot_id: str, t: float) -> None:
    """Move the mouse over the plot at time ``t`` (the shared time cursor follows)."""
    x = page.evaluate("async ([id, t]) => (await window.__mocapflow.views()).plotOf(id).valToPos(t, 'x')", [plot_id, t])
    box = page.locator(f"[data-view={plot_id}] .u-over").bounding_box()
    page.mouse.move(box["x"] + x, box["y"] + box["height"] / 2)


def test_the_player_draws_a_filled_marker_as_a_ring(page, views, walk):
    start, rate = walk
    player_id, plot_id = views
    canvas = f"[data-view={player_id}] [data-testid=player-canvas]"
    assert page.locator(f"[data-view={player_id}]").get_by_test_id("player-filled-key").is_visible()
    hover_plot_at(page, plot_id, start + (FILLED[0] + FILLED[1]) / 2 / rate)  # the heel filled there
    page.wait_for_function(f"(sel) => ({WHITE})(sel) > 20", arg=canvas)
    ring = page.evaluate(WHITE, canvas)
    hover_plot_at(page, plot_id, start + 0.3)  # every marker measured there
    page.wait_for_function(f"(sel) => ({WHITE})(sel) === 0", arg=canvas)
    hover_plot_at(page, plot_id, start + (FILLED[0] + FILLED[1]) / 2 / rate)
    page.wait_for_function(f"(sel) => ({WHITE})(sel) === {ring}", arg=canvas)  # the same ring, drawn again

"""The gait plug-in's cycles view (issue 26, item 8) in Debian's chromium against a real ``mocapflow serve``:
``examples/graphs/gait_report.json`` opened on the shared walks and run; the *Gait session*'s result opens in
the plug-in's cycles view, which draws knee flexion against % of the cycle, left red and right green with
their SD bands over the reference's grey band, a line per trial after the toggle, and below it the events
of every trial, stored beside detected, on a time axis with a legend.

One server, browser page and run for the module; the tests look at the view that run opened.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_web_workbench import module_page, open_graph, run_and_wait, server  # noqa: F401 (server: a fixture)

from mocapflow_gait import analyse
from mocapflow_gait.reference import Reference

pytestmark = [pytest.mark.timeout(300), pytest.mark.shared_data]
W, H = 1280, 720
GRAPH = Path(__file__).resolve().parents[1] / "examples" / "graphs" / "gait_report.json"
SHIFT = 10.0
LEFT, RIGHT, GREY = (214, 39, 40), (44, 160, 44), (176, 176, 176)  # #d62728, #2ca02c, #b0b0b0
POSITIONS = {"walks": (0, 0), "events": (260, 0), "cycles": (520, 0), "normalise": (780, 0), "session": (520, 220),
             "report": (780, 220)}


def over_white(colour, alpha):
    return [round(255 * (1 - alpha) + c * alpha) for c in colour]


@pytest.fixture(scope="module")
def page(server):
    with module_page(server, (W, H), 30000) as pg:
        yield pg


@pytest.fixture(scope="module")
def expected(shared_data):
    return analyse(sorted((shared_data / "c3d").glob("*.c3d")), events="both")


@pytest.fixture(scope="module")
def reference(server, expected):
    """``data/reference.json`` in the workspace: the session's own band 10 units higher, apart from its curves."""
    ref = Reference.from_session(expected)
    ref.mean = {k: v + SHIFT for k, v in ref.mean.items()}
    return ref.save(server[2] / "data" / "reference.json")


@pytest.fixture(scope="module")
def view(page, server, shared_data, reference):
    """The example graph on the shared walks against :func:`reference`, run; the session's result opened: the
    cycles view's locator."""
    catalog = page.evaluate("""async () => (await (await fetch('/api/catalog', {headers: {Authorization:
        'Bearer ' + sessionStorage.getItem('mocapflow.token')}})).json()).visualisers || []""")
    assert any(v["name"] == "gait.cycles" and v["types"] == ["gait.GaitSession"] for v in catalog), catalog
    doc = json.loads(GRAPH.read_text())
    doc["nodes"]["walks"]["settings"]["pattern"] = str(shared_data / "c3d" / "*.c3d")
    doc["nodes"]["session"]["settings"]["reference"] = "data/reference.json"
    for name, pos in POSITIONS.items():
        doc["nodes"][name]["ui"] = {"pos": list(pos)}
    open_graph(page, doc)
    run_and_wait(page, timeout_ms=240000)  # six walks analysed and a PDF drawn: 20 s here, minutes on a loaded machine
    assert page.get_by_test_id("run-status").get_attribute("data-status") == "finished"
    assert (server[2] / "out" / "gait_report" / "report.html").is_file()  # the report sink wrote in the workspace
    page.get_by_test_id("handle-session-out-result").click()
    v = page.locator("[data-testid=view-plugin\\:gait\\.cycles]").last
    v.get_by_test_id("gait-cycles-canvas").wait_for()
    page.wait_for_function("() => document.querySelector('[data-testid=gait-cycles-canvas]')?.dataset.variable"
                           " === 'KneeAngles.sagittal'")
    return v


PIXELS = """([sel, targets, tol]) => {
    const c = document.querySelector(sel);
    const [x0, y0, w, h] = ['plotLeft', 'plotTop', 'plotWidth', 'plotHeight']
        .map((k) => Math.round(Number(c.dataset[k])));
    const d = c.getContext('2d').getImageData(x0 + 2, y0 + 2, w - 4, h - 4).data;
    const counts = targets.map(() => 0);
    for (let o = 0; o < d.length; o += 4) targets.forEach((t, k) => {
        if (Math.abs(d[o] - t[0]) + Math.abs(d[o + 1] - t[1]) + Math.abs(d[o + 2] - t[2]) <= tol) counts[k]++; });
    return counts;
}"""


def pixels(page, targets, tol=24):
    return page.evaluate(PIXELS, ["[data-testid=gait-cycles-canvas]", [list(t) for t in targets], tol])


def test_the_cycles_view_draws_left_red_right_green_their_bands_the_reference_band_and_a_legend(page, view):
    canvas = view.get_by_test_id("gait-cycles-canvas")
    assert canvas.get_attribute("data-reference") == "1" and canvas.get_attribute("data-trial-lines") == "0"
    width = int(canvas.get_attribute("data-plot-width"))
    left, right, left_band, right_band, grey_band = pixels(page, [
        LEFT, RIGHT, over_white(LEFT, 0.2), over_white(RIGHT, 0.2), over_white(GREY, 0.6)])
    # 2.5 px mean lines across the plot (the right one over the left where they meet); the bands where they
    # stand alone: the sides' a few pixels wide, the reference's 10 deg above them
    assert left > width / 2 and right > width, (left, right, width)
    assert left_band > width / 4 and right_band > width / 4, (left_band, right_band, width)
    assert grey_band > 5 * width, (grey_band, width)
    legend = view.get_by_test_id("gait-cycles-legend").inner_text()
    for text in ("Left mean ± SD (4 cycles)", "Right mean ± SD (4 cycles)", "Reference mean ± SD", "foot off"):
        assert text in legend, legend
    options = view.get_by_test_id("gait-cycles-variable").locator("option").all_inner_texts()
    assert len(options) == 27 and "Knee flexion — KneeAngles.sagittal" in options


def test_one_line_per_trial_on_request(page, view, expected):
    trial_colours = [over_white(LEFT, 0.55), over_white(RIGHT, 0.55)]
    before = pixels(page, trial_colours, tol=12)  # only where a mean line's edge blends into white
    view.get_by_test_id("gait-cycles-trials").check()
    c = expected.cycles
    knee = c[c.variable == "KneeAngles.sagittal"]
    n = knee[["trial", "side"]].drop_duplicates().shape[0]  # trials with curves, per side
    assert n == 4
    page.wait_for_function("(n) => document.querySelector('[data-testid=gait-cycles-canvas]').dataset.trialLines === n",
                           arg=str(n))
    left, right = pixels(page, trial_colours, tol=12)
    # each side's trial lines show where they leave the mean and its band: a tenth of a line's length at least
    width = int(view.get_by_test_id("gait-cycles-canvas").get_attribute("data-plot-width"))
    assert left >= before[0] + width // 10 and right >= before[1] + width // 10, (before, left, right, width)
    assert "(4 cycles, 2 trials)" in view.get_by_test_id("gait-cycles-legend").inner_text()
    view.get_by_test_id("gait-cycles-trials").uncheck()
    page.wait_for_function("() => document.querySelector('[data-testid=gait-cycles-canvas]').dataset.trialLines"
                           " === '0'")


def test_another_variable_redraws_with_its_own_bands(page, view):
    view.get_by_test_id("gait-cycles-variable").select_option("HipAngles.sagittal")
    page.wait_for_function("() => document.querySelector('[data-testid=gait-cycles-canvas]').dataset.variable"
                           " === 'HipAngles.sagittal'")
    width = int(view.get_by_test_id("gait-cycles-canvas").get_attribute("data-plot-width"))
    left, right = pixels(page, [LEFT, RIGHT])
    assert left > width / 2 and right > width / 2, (left, right, width)
    view.get_by_test_id("gait-cycles-variable").select_option("KneeAngles.sagittal")
    page.wait_for_function("() => document.querySelector('[data-testid=gait-cycles-canvas]').dataset.variable"
                           " === 'KneeAngles.sagittal'")


INK = """(sel) => {
    const c = document.querySelector(sel);
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    const near = (o, t) => Math.abs(d[o] - t[0]) + Math.abs(d[o + 1] - t[1]) + Math.abs(d[o + 2] - t[2]) <= 40;
    let left = 0, right = 0;
    for (let o = 0; o < d.length; o += 4) {
        if (near(o, [214, 39, 40])) left++; else if (near(o, [44, 160, 44])) right++; }
    return {left, right, height: c.height};
}"""


def test_the_timeline_shows_stored_beside_detected_events_with_a_time_axis_and_a_legend(page, view, expected):
    timeline = view.get_by_test_id("gait-events-timeline")
    timeline.wait_for()
    legend = view.get_by_test_id("gait-events-legend").inner_text()
    for text in ("Left", "Right", "foot strike", "foot off", "filled: stored", "hollow: detected"):
        assert text in legend, legend
    ink = page.evaluate(INK, "[data-view] [data-testid=gait-events-timeline]")
    assert ink["height"] == 6 + 2 * 22 * len(expected.trials) + 28  # a lane per trial and side, and the time axis
    assert ink["left"] > 200 and ink["right"] > 200, ink


def test_a_trial_shows_its_stored_and_detected_events_in_the_events_view(page, view):
    page.get_by_test_id("handle-events-out-out").click()
    trial = page.locator("[data-testid=view-plugin\\:gait\\.events]").last
    trial.get_by_test_id("gait-events-canvas").wait_for()
    assert "hollow: detected" in trial.get_by_test_id("gait-events-legend").inner_text()  # item 0: CODA, none stored
    trial.get_by_test_id("item-input").fill("3")  # qualisys_gait: its stored events and the detected ones
    page.wait_for_function("(el) => el.querySelector('[data-testid=gait-events-legend]')?.innerText"
                           ".includes('filled: stored')", arg=trial.element_handle())
    assert "hollow: detected" in trial.get_by_test_id("gait-events-legend").inner_text()

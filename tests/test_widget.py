"""mocapflow.show: the notebook widget (src/mocapflow/display/widget.py, web/src/widget/).

The Python side: the synced traits hold the workbench's preview payloads (a bundled BVH's motion, a C3D's
markers, bounded for a long recording) and a graph's document, specs and per-node states after a run; bad
input is a one-line ParameterError. The browser side: a real JupyterLab (``jupyter lab`` on a free
loopback port, a temporary root folder, config and settings) driven by Playwright in Debian's chromium
(the conventions of tests/test_web_e2e.py) runs a notebook cell with ``mocapflow.show(motion)``; the
3D player's canvas draws the skeleton, the uPlot plot draws lines, moving the cursor over the plot moves
the player to another frame and the time reaches Python, and a time set from Python moves the player.
"""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import mocapflow
from mocapflow import io, samples
from mocapflow.data import Markers, ScalarChannel
from mocapflow.display import widget as W
from mocapflow.errors import MocapflowError, ParameterError
from pixels import CANVAS_INK

pytest.importorskip("anywidget")

BVH = "bvh/cmu_12_01_walk.bvh"
C3D = "c3d/c3dorg_Eb015pi.c3d"
BUILT = (W.STATIC / "widget.js").is_file()
needs_build = pytest.mark.skipif(not BUILT, reason="the widget is not built: run 'make widget'")


@pytest.fixture(scope="module")
def motion():
    return io.read(samples.path(BVH)).motion


# ---- the Python side: what the front end receives ------------------------------------------------------

@needs_build
def test_a_motion_sends_the_workbench_preview(motion):
    w = mocapflow.show(motion)
    assert w.view == "timed" and w.views == ["player", "plot"] and w.labels == ["cmu_12_01_walk"]
    (pv,) = w.previews
    assert pv["kind"] == "motion" and pv["frames"] == motion.n_frames == 524
    assert pv["rate"] == pytest.approx(motion.rate, rel=1e-6) == pytest.approx(120, rel=1e-5)
    assert pv["joints"] == list(motion.skeleton.names) and len(pv["joints"]) == 31
    assert pv["parents"] == motion.skeleton.parents.tolist()
    assert np.asarray(pv["positions"], dtype=float).shape == (524, 31, 3)
    assert len(pv["t"]) == 524 and pv["t"][0] == 0 and pv["t"][-1] == pytest.approx(motion.times[-1], rel=1e-6)
    assert set(pv["euler_deg"]) == set(pv["joints"]) and np.asarray(pv["euler_deg"]["LeftLeg"]).shape == (524, 3)
    assert np.asarray(pv["quat"]["LeftLeg"]).shape == (524, 4)
    # the positions are forward kinematics of the motion, to the 6 significant digits sent
    np.testing.assert_allclose(np.asarray(pv["positions"], dtype=float), motion.world_positions(), rtol=1e-5, atol=1e-4)
    assert pv["up"] == "y" and w.time == 0.0
    # the same payload as the server's preview, keys and all (the views render either)
    from mocapflow.display.previews import preview

    assert set(pv) == set(preview(motion, 2000))
    assert motion.show().previews[0]["frames"] == 524


@needs_build
def test_a_c3d_sends_its_markers():
    rec = io.read(samples.path(C3D))
    w = rec.markers.show(height=300)
    (pv,) = w.previews
    assert pv["kind"] == "markers" and w.views == ["player", "plot"] and w.height == 300
    assert pv["labels"] == list(rec.markers.labels) and len(pv["labels"]) == 26
    assert pv["frames"] == rec.markers.n_frames and pv["rate"] == rec.markers.rate
    pos = np.asarray([[p if p is not None else [np.nan] * 3 for p in fr] for fr in pv["positions"]], dtype=float)
    assert pos.shape == (rec.markers.n_frames, 26, 3)
    np.testing.assert_allclose(pos, rec.markers.positions, rtol=1e-5, atol=1e-3, equal_nan=True)
    assert pv["up"] == "z"
    assert mocapflow.show(rec).previews[0]["kind"] == "markers"   # a recording shows its markers


@needs_build
def test_long_recordings_are_decimated_as_the_server_does():
    n = 50_000
    pos = np.random.default_rng(0).normal(size=(n, 2, 3))
    pos[1000:1003, 0] = np.nan                                     # a gap shorter than the step stays a gap
    mk = Markers(["A", "B"], pos, rate=1000.0)
    w = mocapflow.show(mk, max_points=500)
    pv = w.previews[0]
    assert pv["frames"] == n and len(pv["t"]) == len(pv["positions"]) == 500
    assert pv["t"][0] == 0 and pv["t"][-1] == pytest.approx((n - 1) / 1000)
    assert any(fr[0] is None or None in fr[0] for fr in pv["positions"])
    assert len(json.dumps(w.previews)) < 100_000
    signal = mocapflow.show(ScalarChannel(np.sin(np.arange(5000) / 50), rate=100, name="s"))
    assert signal.views == ["plot"] and signal.previews[0]["kind"] == "channels"
    assert len(signal.previews[0]["series"]["s"]) == W.MAX_POINTS


def _graph():
    from mocapflow.flow import Graph

    g = Graph(name="widget test")
    g.add("mocapflow.synthetic.knee", "src", {"frames": 256})
    g.add("mocapflow.noise.euler", "noise", {"sigma_deg": 2.0, "seed": 1})
    g.connect("src.out", "noise.motion")
    return g


@needs_build
def test_a_graph_and_its_run():
    from mocapflow.flow import run

    g = _graph()
    before = mocapflow.show(g)
    p = before.graph
    assert before.view == "graph" and set(p["doc"]["nodes"]) == {"src", "noise"}
    assert p["doc"]["edges"] == [{"from": {"node": "src", "pin": "out"}, "to": {"node": "noise", "pin": "motion"}}]
    assert {s["id"] for s in p["specs"]} == {"mocapflow.synthetic.knee", "mocapflow.noise.euler"}
    assert all(s["title"] and s["outputs"] for s in p["specs"]) and p["problems"] == [] and p["run"] is None
    assert sorted(p["leaves"]) == ["noise", "src"]
    result = run(g)
    assert result.ok
    after = mocapflow.show(g, result=result).graph["run"]
    assert after["status"] == "finished" and after["run_id"] == result.run_id
    assert set(after["states"]) == {"src", "noise"}
    for node in ("src", "noise"):
        s = after["states"][node]
        assert s["once"] in ("finished", "cached") and not s["per_item"] and sum(s["counts"].values()) == 0


@needs_build
def test_a_group_is_sent_whole_with_its_inner_states():
    from mocapflow.flow import run

    g = _graph()
    g.group(["noise"], "grp", label="noisy knee")
    result = run(g)
    p = mocapflow.show(g, result=result).graph
    assert set(p["doc"]["nodes"]) == {"src", "grp"} and set(p["doc"]["nodes"]["grp"]["group"]["nodes"]) == {"noise"}
    assert sorted(p["leaves"]) == ["grp/noise", "src"]
    assert set(p["run"]["states"]) == {"src", "grp/noise"}
    assert {s["id"] for s in p["specs"]} == {"mocapflow.synthetic.knee", "mocapflow.noise.euler"}


@needs_build
def test_a_failed_node_says_why():
    from mocapflow.flow import run

    g = _graph()
    g.add("mocapflow.select.joints", "fail", {"joints": "NoSuchJoint"})
    g.connect("noise.out", "fail.motion")
    result = run(g)
    states = mocapflow.show(g, result=result).graph["run"]["states"]
    assert states["fail"]["once"] == "failed" and "NoSuchJoint" in states["fail"]["error"]


def test_bad_input_is_a_one_line_parameter_error(motion):
    for bad, words in ((42, "got int"), ("walk.bvh", "got str")):
        with pytest.raises(ParameterError, match=words) as err:
            mocapflow.show(bad)
        assert "\n" not in str(err.value)
    with pytest.raises(ParameterError, match="max_points"):
        mocapflow.show(motion, max_points=1)
    with pytest.raises(ParameterError, match="height"):
        mocapflow.show(motion, height=5)
    with pytest.raises(ParameterError, match="result= is for a graph"):
        mocapflow.show(motion, result=object())
    with pytest.raises(ParameterError, match="RunResult"):
        mocapflow.show(_graph(), result="done")


def test_without_anywidget_it_says_what_to_install(monkeypatch, motion):
    monkeypatch.setattr(W, "_widget_class", None)
    monkeypatch.setitem(sys.modules, "anywidget", None)           # import anywidget raises ImportError
    with pytest.raises(MocapflowError, match=re.escape('pip install "mocapflow[notebook]"')) as err:
        mocapflow.show(motion)
    assert "\n" not in str(err.value)


# ---- the browser side: a real JupyterLab ---------------------------------------------------------------

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
TOKEN = "mocapflow-widget-test"

CELLS = [
    "import mocapflow\nfrom mocapflow import io, samples\n"
    f"motion = io.read(samples.path({BVH!r})).motion\nw = mocapflow.show(motion, height=320)\nw",
    "print('time from the browser:', round(w.time, 4))",
    "w.time = 2.5",
]
GRAPH_CELLS = [
    "import mocapflow\nfrom mocapflow.flow import Graph, run\ng = Graph(name='widget graph')\n"
    "g.add('mocapflow.synthetic.knee', 'src', {'frames': 256})\ng.add('mocapflow.noise.euler', 'noise', {})\n"
    "g.add('mocapflow.select.joints', 'pick', {'joints': 'NoSuchJoint'})\n"
    "g.connect('src.out', 'noise.motion')\ng.connect('noise.out', 'pick.motion')\n"
    "g.group(['noise'], 'grp', label='noisy knee')\n"
    "mocapflow.show(g, result=run(g), height=300)",
]
TITLES = {"src": "Synthetic knee", "grp": "noisy knee", "pick": "Select joints"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A JupyterLab on a free loopback port with a temporary root, config, settings and runtime folders,
    holding the test's notebooks; ``(base URL, root)``."""
    pytest.importorskip("jupyterlab")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"{CHROMIUM} is absent (apt-get install chromium): the browser test needs it")
    if not BUILT:
        pytest.fail(f"the widget is not built ({W.STATIC / 'widget.js'} missing): run 'make widget'")
    nbformat = pytest.importorskip("nbformat")
    tmp = tmp_path_factory.mktemp("lab")
    root = tmp / "root"
    root.mkdir()
    for name, cells in (("show.ipynb", CELLS), ("graph.ipynb", GRAPH_CELLS)):
        nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in cells])
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        nbformat.write(nb, root / name)
    env = {**os.environ, "JUPYTER_CONFIG_DIR": str(tmp / "config"), "JUPYTER_RUNTIME_DIR": str(tmp / "runtime"),
           "JUPYTERLAB_SETTINGS_DIR": str(tmp / "settings"), "JUPYTERLAB_WORKSPACES_DIR": str(tmp / "workspaces"),
           "IPYTHONDIR": str(tmp / "ipython"), "JUPYTER_PLATFORM_DIRS": "1", "MPLBACKEND": "Agg"}
    port = _free_port()
    log = open(tmp / "lab.log", "w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "jupyter", "lab", "--no-browser", f"--port={port}", "--ServerApp.ip=127.0.0.1",
         f"--IdentityProvider.token={TOKEN}", f"--ServerApp.root_dir={root}", "--ServerApp.port_retries=0",
         "--ServerApp.allow_root=True", "--ServerApp.terminals_enabled=False",
         "--LabApp.expose_app_in_browser=True", "--LabApp.news_url=",
         "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"],
        cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120  # a loaded machine starts it slowly
        while True:
            if proc.poll() is not None or time.monotonic() > deadline:
                log.flush()
                pytest.fail("jupyter lab did not start:\n" + (tmp / "lab.log").read_text()[-3000:])
            try:
                with urllib.request.urlopen(f"{base}/api/status?token={TOKEN}", timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                time.sleep(0.2)
        yield base, root
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()


PIXELS_OF = """([sel, hex]) => {
    const c = document.querySelector(sel);
    if (!c || !c.width || !c.height) return 0;
    const off = document.createElement('canvas');
    off.width = c.width; off.height = c.height;
    const ctx = off.getContext('2d');
    ctx.drawImage(c, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    const want = [1, 3, 5].map(k => parseInt(hex.slice(k, k + 2), 16));
    let n = 0;
    for (let i = 0; i < d.length; i += 4)
        if (Math.abs(d[i] - want[0]) + Math.abs(d[i + 1] - want[1]) + Math.abs(d[i + 2] - want[2]) <= 60) n++;
    return n;
}"""
"""How many pixels of the canvas under a selector are drawn in a colour (#rrggbb, within 60)."""


def _wait_at_least(page, js: str, arg, least: float) -> float:
    """Wait until ``js(arg)`` reaches ``least`` (it is drawn); its value."""
    page.wait_for_function(f"(a) => ({js})(a) >= {least}", arg=arg)
    return page.evaluate(js, arg)


def _picture(page, selector: str) -> str:
    return page.evaluate("(sel) => document.querySelector(sel).toDataURL()", selector)


NOTEBOOK = "(name) => [...(window.jupyterapp?.shell.widgets('main') ?? [])].find((w) => w.context?.path === name)"
"""The notebook panel of a path."""
RUN_CELL = f"""async ([name, i]) => {{
    const nb = ({NOTEBOOK})(name);
    window.jupyterapp.shell.activateById(nb.id);
    nb.content.activeCellIndex = i;
    await window.jupyterapp.commands.execute('notebook:run-cell');
}}"""


@pytest.fixture
def lab_page(lab):
    """``open(notebook)``: a chromium page on that notebook in the JupyterLab, once its kernel is idle;
    the page's uncaught errors are ``page.errors``."""
    sync_api = pytest.importorskip("playwright.sync_api")
    base, _ = lab
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.errors = []  # type: ignore[attr-defined]
        page.on("pageerror", lambda e: page.errors.append(str(e)))  # type: ignore[attr-defined]
        page.set_default_timeout(30000)

        def open_notebook(name: str):
            page.goto(f"{base}/lab/tree/{name}?reset&token={TOKEN}")   # a fresh workspace: only this notebook
            page.wait_for_function(f"(name) => ({NOTEBOOK})(name)?.sessionContext?.session?.kernel?.status === 'idle'",
                                   arg=name)
            page.run_cell = lambda i: page.evaluate(RUN_CELL, [name, i])  # type: ignore[attr-defined]
            return page

        try:
            yield open_notebook
        finally:
            browser.close()


@pytest.mark.timeout(120)
def test_the_player_and_plot_in_jupyterlab(lab_page):
    player = ".mocapflow-widget [data-testid=player-canvas]"
    plot = ".mocapflow-widget [data-testid=mfw-plot] canvas"
    clock = ".mocapflow-widget .player-controls .mono"
    page = lab_page("show.ipynb")
    page.run_cell(0)
    page.wait_for_selector(player)
    page.wait_for_selector(plot)
    # the skeleton is drawn (not a blank scene) and the plot has lines in the series colours
    assert _wait_at_least(page, CANVAS_INK, player, 0.002) < 0.5                  # a figure, not noise
    for colour in ("#4f9dff", "#ff6b6b", "#2ecc71"):                       # the three angles' lines
        assert _wait_at_least(page, PIXELS_OF, [plot, colour], 200) < 20000
    assert page.inner_text(clock).strip() == "0.00 s"
    first = _picture(page, player)
    # the cursor moved over the plot moves the player to another frame
    over = page.locator(".mocapflow-widget [data-testid=mfw-plot] .u-over")
    box = over.bounding_box()
    page.mouse.move(box["x"] + box["width"] * 0.6, box["y"] + box["height"] / 2)
    page.wait_for_function("(sel) => document.querySelector(sel).innerText.trim() !== '0.00 s'", arg=clock)
    shown = float(page.inner_text(clock).split()[0])
    assert 1.5 < shown < 3.5                                    # 60 % of 4.36 s, give or take the axes
    page.wait_for_function("([sel, before]) => document.querySelector(sel).toDataURL() !== before",
                           arg=[player, first])
    # the time reached Python (the kernel's widget), within the clock's rounding: once sent, a cell reads it
    page.mouse.move(0, 0)
    page.wait_for_function("""(shown) => {
        const sent = Number(document.querySelector('.mocapflow-widget [data-testid=mfw-timed]').dataset.sentTime);
        return Math.abs(sent - shown) < 0.006;
    }""", arg=shown)
    page.run_cell(1)
    out = page.locator(".jp-Cell").nth(1).locator(".jp-OutputArea-output")
    out.wait_for()
    assert abs(float(out.inner_text().split(":")[1]) - shown) < 0.006
    # a time set from Python moves the views
    before = _picture(page, player)
    page.run_cell(2)
    page.wait_for_function("(sel) => document.querySelector(sel).innerText.trim() === '2.50 s'", arg=clock)
    scrub = page.locator(".mocapflow-widget [data-testid=player-scrub]")
    assert float(scrub.input_value()) == pytest.approx(2.5, abs=0.01)   # the slider's step
    page.wait_for_function("([sel, before]) => document.querySelector(sel).toDataURL() !== before",
                           arg=[player, before])
    shot = os.environ.get("MOCAPFLOW_WIDGET_SCREENSHOT")
    if shot:
        page.locator(".jp-Cell").first.screenshot(path=shot)
    assert not page.errors, page.errors  # type: ignore[attr-defined]


@pytest.mark.timeout(120)
def test_a_graph_and_its_run_in_jupyterlab(lab_page):
    page = lab_page("graph.ipynb")
    page.run_cell(0)
    w = page.locator(".mocapflow-widget [data-testid=mfw-graph]")
    w.wait_for()
    # the nodes with their titles, the two wires, the run's states as the workbench's badges
    for node in TITLES:
        w.get_by_test_id(f"node-{node}").wait_for()
    page.wait_for_function("() => document.querySelectorAll('.mocapflow-widget .react-flow__edge').length === 2")
    assert w.get_by_test_id("state-src").get_attribute("data-state") == "done"
    assert w.get_by_test_id("state-grp").get_attribute("data-state") == "done"    # its inner nodes' summary
    assert w.get_by_test_id("state-pick").get_attribute("data-state") == "failed"
    assert "failed" in w.get_by_test_id("mfw-run-status").inner_text()
    titles = {n: w.get_by_test_id(f"node-title-{n}").inner_text() for n in TITLES}
    assert titles == TITLES, titles
    dots = w.get_by_test_id("canvas-grid").evaluate(  # the editor's dot grid, drawn into the pane's bitmap
        "c => { const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; let n = 0;"
        " for (let i = 0; i < d.length; i += 4) n += d[i] === 106 && d[i + 1] === 114 && d[i + 2] === 128; return n; }")
    assert dots > 100, dots
    # once fitted into view, the failure says why on a click of its badge
    page.wait_for_selector(".mocapflow-widget [data-testid=mfw-graph][data-fitted='/']")
    w.get_by_test_id("state-pick").click()
    assert "NoSuchJoint" in w.get_by_test_id("mfw-error").inner_text()

    # read-only: a node dragged does not move from its place among the others (the view may pan)
    def offset():
        a, b = w.get_by_test_id("node-grp").bounding_box(), w.get_by_test_id("node-src").bounding_box()
        return round(a["x"] - b["x"]), round(a["y"] - b["y"])

    before = offset()
    box = w.get_by_test_id("node-grp").bounding_box()
    page.mouse.move(box["x"] + 30, box["y"] + 8)
    page.mouse.down()
    page.mouse.move(box["x"] + 130, box["y"] + 80, steps=5)
    page.mouse.up()
    assert offset() == before
    # a double-click opens the group: its inner node with its own state, between the group's boundaries
    w.get_by_test_id("node-grp").dblclick()
    page.wait_for_selector(".mocapflow-widget [data-testid=mfw-graph][data-fitted='grp']")
    assert w.get_by_test_id("node-title-noise").inner_text() == "Euler-angle noise"
    assert w.get_by_test_id("state-noise").get_attribute("data-state") == "done"
    assert w.get_by_test_id("node-__inputs__").count() == 1 and w.get_by_test_id("node-__outputs__").count() == 1
    assert w.get_by_test_id("breadcrumb").inner_text() == "widget graph › noisy knee"
    w.get_by_test_id("crumb-0").click()
    w.get_by_test_id("node-pick").wait_for()
    shot = os.environ.get("MOCAPFLOW_WIDGET_GRAPH_SCREENSHOT")
    if shot:
        page.locator(".jp-Cell").first.screenshot(path=shot)
    assert not page.errors, page.errors  # type: ignore[attr-defined]

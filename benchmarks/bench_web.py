"""The browser editor's speed, measured in Debian's chromium against a real ``mocapflow serve``.

1. Load and render a 1000-node graph (``--nodes``: 40 chains of 25 nodes, ``--chain``): from the
   page navigation to all its nodes in the DOM and measured (the graph is opened with ``?graph=``;
   layout, React Flow's measuring and first paint included), median of 3 loads (target < 2 s),
   interleaved with 3 loads of the 100-node peer graph.
2. Panning and zooming that graph with every node in view (zoomed to fit): 90 frames each,
   every frame moving (pan) or scaling (zoom, 0.7x to 1.3x) the viewport, timed by
   ``requestAnimationFrame``; frames per second from the mean frame time (target >= 50),
   with the 95th percentile frame time. At that zoom nodes are drawn simplified (``web/src/lod.ts``:
   their titles alone, re-laid out as the zoom crosses its steps; ``NodeView.LodSteps``: one store selector for all
   nodes), and the wires one SVG layer (``web/src/edges.tsx``, below a zoom of 0.25). The peers, measured in the same
   page and run: the same pan and zoom of a 100-node graph (10 chains of 10) and of an empty canvas
   (what the editor costs without nodes), and a blank page's animation frames (what the browser
   and machine can do at that moment).
   Each is measured 3 times, interleaved; the median is printed with every run.
3. A uPlot time plot of 100,000 samples x 3 signals, built with the editor's own plot
   code: from the call to the next animation frame (the plot drawn), median of 5
   (target < 200 ms).

Headless chromium here renders in software (``--disable-gpu``) on 2 shared cores, so the
figures are upper bounds for a desktop browser.

Run: ``.venv/bin/python benchmarks/bench_web.py`` (needs ``/usr/bin/chromium``, the Python
``playwright`` package and the built editor: ``make web``). ``--src DIR`` serves the editor
of another checkout's ``src`` (with its own ``make web``), to compare builds on the same graph,
e.g. a ``git worktree`` of an older commit.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from serving import served  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
PEER = 100  # nodes of the peer graph (10 chains of 10), loaded, panned and zoomed in the same run
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def big_graph(n_nodes: int = 1000, chain: int = 25) -> dict:
    """``n_nodes`` nodes in chains of ``chain`` (the last one shorter): a synthetic source, then
    noise/filter/select stages, 260 x 120 flow units apart."""
    stages = [("mocapflow.noise.euler", "motion", {"sigma_deg": 2.0, "seed": 0}),
              ("mocapflow.denoise.butterworth", "motion", {"cutoff_hz": 6.0, "order": 2}),
              ("mocapflow.select.frames", "motion", {"first": 0, "count": 0, "shorter": False}),
              ("mocapflow.denoise.lifting", "motion", {}),
              ("mocapflow.convert.continuity", "motion", {})]
    nodes, edges = {}, []
    for c in range(-(-n_nodes // chain)):
        prev = f"src{c}"
        nodes[prev] = {"type": "mocapflow.synthetic.knee", "settings": {"frames": 256}, "ui": {"pos": [0, c * 120]}}
        for k in range(1, min(chain, n_nodes - c * chain)):
            t, pin, settings = stages[(k - 1) % len(stages)]
            nid = f"n{c}_{k}"
            nodes[nid] = {"type": t, "settings": settings, "ui": {"pos": [k * 260, c * 120]}}
            edges.append({"from": {"node": prev, "pin": "out"}, "to": {"node": nid, "pin": pin}})
            prev = nid
    return {"format": "mocapflow-graph", "version": 1, "name": f"bench-{n_nodes}", "nodes": nodes, "edges": edges,
            "annotations": []}


def put(base: str, token: str, path: str, doc: dict) -> dict:
    req = urllib.request.Request(f"{base}/api/graphs/{path}", data=json.dumps(doc).encode(), method="PUT",
                                 headers={"Authorization": f"Bearer {token}", "Content-Type": "application/json"})
    with urllib.request.urlopen(req) as r:
        return json.loads(r.read())


def load(browser, url: str, n: int) -> tuple[float, float]:
    """Seconds from navigating a fresh page to ``url`` until its ``n`` nodes are in the DOM and measured (shown),
    and the page's own time since navigation then."""
    ctx = browser.new_context(viewport={"width": 1600, "height": 1000})
    page = ctx.new_page()
    t0 = time.perf_counter()
    page.goto(url)
    page.wait_for_function("(n) => document.querySelectorAll('.react-flow__node').length >= n "
                           "&& !document.querySelector('.react-flow__node[style*=\"visibility: hidden\"]')",
                           arg=n, timeout=60000, polling="raf")
    took = time.perf_counter() - t0
    in_page = page.evaluate("() => performance.now()") / 1000
    ctx.close()
    return took, in_page


MOVE_JS = """async ([kind, n]) => {
  const rf = window.__mocapflow.rf;
  rf.fitView({ padding: 0.02 });
  await new Promise(r => setTimeout(r, 300));
  const v = rf.getViewport();
  const times = [];
  let last = await new Promise(r => requestAnimationFrame(r));
  for (let i = 0; i < n + 5; i++) {
    if (kind === 'zoom') rf.setViewport({ x: v.x, y: v.y, zoom: v.zoom * (1 + 0.3 * Math.sin(i / 8)) });
    else if (kind === 'pan') rf.setViewport({ x: v.x + 40 * Math.sin(i / 10), y: v.y + 3 * i % 40, zoom: v.zoom });
    const now = await new Promise(r => requestAnimationFrame(r));
    times.push(now - last);
    last = now;
  }
  rf.setViewport(v);
  return times.slice(5);
}"""
"""Frame times (ms) of ``n`` frames moving the viewport (``pan``, ``zoom``) or not at all (``idle``)."""

PLOT_JS = """async (n) => {
  const el = document.createElement('div');
  el.style.cssText = 'position:fixed;left:0;top:0;width:1000px;height:400px;z-index:9999;background:#000';
  document.body.appendChild(el);
  const t = new Float64Array(n), a = new Float64Array(n), b = new Float64Array(n), c = new Float64Array(n);
  for (let i = 0; i < n; i++) { t[i] = i / 100; a[i] = Math.sin(i / 50) * 40; b[i] = Math.cos(i / 70) * 30 + Math.sin(i / 3); c[i] = (i % 1000) / 20; }
  const data = [Array.from(t), Array.from(a), Array.from(b), Array.from(c)];
  const { makePlot } = await window.__mocapflow.views();
  const t0 = performance.now();
  const u = makePlot(el, ['a', 'b', 'c'], data, 1000, 360, 'bench');
  const t1 = performance.now();
  await new Promise(r => requestAnimationFrame(r));
  const t2 = performance.now();
  u.destroy(); el.remove();
  return [t1 - t0, t2 - t0];
}"""


def fps(frames: list[float]) -> float:
    return 1000 / statistics.mean(frames)


def p95(frames: list[float]) -> float:
    return sorted(frames)[int(0.95 * (len(frames) - 1))]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--src", type=Path, help="serve the editor of this checkout's src folder (default: this one)")
    parser.add_argument("--repeat", type=int, default=3, help="measurements of each figure (default 3; the median is printed)")
    parser.add_argument("--nodes", type=int, default=1000, help="nodes in the graph (default 1000)")
    parser.add_argument("--chain", type=int, default=25, help="nodes per chain, one chain a row (default 25)")
    parser.add_argument("--frames", type=int, default=90, help="frames per pan or zoom measurement (default 90)")
    args = parser.parse_args(argv)
    from playwright.sync_api import sync_playwright

    src = (args.src or ROOT / "src").resolve()
    if not Path(CHROMIUM).exists():
        print(f"bench_web: {CHROMIUM} is absent (apt-get install chromium); skipped")
        return 0
    if not (src / "mocapflow/server/static/index.html").is_file():
        print(f"bench_web: the editor in {src} is not built (make web); skipped")
        return 0
    env = {"PYTHONPATH": os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")])} if args.src else None
    moves: dict[str, list[list[float]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        with served(Path(tmp) / "workspace", env=env) as (_, base, token):
            doc = big_graph(args.nodes, args.chain)
            n = len(doc["nodes"])
            graph = f"graphs/bench{n}.json"
            put(base, token, graph, doc)
            put(base, token, f"graphs/bench{PEER}.json", big_graph(PEER, 10))
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
                loads: dict[int, list[float]] = {}
                nav_loads: dict[int, list[float]] = {}
                for _ in range(3):  # interleaved with the peer's loads
                    for size in (PEER, n):
                        took, in_page = load(browser, f"{base}/?token={token}&graph=graphs/bench{size}.json", size)
                        loads.setdefault(size, []).append(took)
                        nav_loads.setdefault(size, []).append(in_page)
                ctx = browser.new_context(viewport={"width": 1600, "height": 1000})
                page = ctx.new_page()
                blank = ctx.new_page()
                blank.set_content("<!doctype html><title>blank</title>")
                page.goto(f"{base}/?token={token}&graph={graph}")
                page.wait_for_function("(n) => document.querySelectorAll('.react-flow__node').length >= n", arg=n, timeout=60000)
                page.bring_to_front()  # a page behind another gets one animation frame a second
                big = page.evaluate("() => window.__mocapflow.getDoc()")
                empty = {"format": "mocapflow-graph", "version": 1, "name": "empty", "nodes": {}, "edges": [], "annotations": []}
                for _ in range(args.repeat):  # interleaved, so that each figure and its peers share the machine's moments
                    for name, d, size in ((f"{n}", None, n), (f"{PEER}", big_graph(PEER, 10), PEER), ("empty", empty, 0)):
                        if d is not None:
                            page.evaluate("(d) => window.__mocapflow.openDoc(d, null)", d)
                            page.wait_for_function("(n) => document.querySelectorAll('.react-flow__node').length === n", arg=size)
                            page.wait_for_timeout(300)
                        for kind in ("pan", "zoom"):
                            moves.setdefault(f"{name} {kind}", []).append(page.evaluate(MOVE_JS, [kind, args.frames]))
                    page.evaluate("(d) => window.__mocapflow.openDoc(d, null)", big)
                    page.wait_for_function("(n) => document.querySelectorAll('.react-flow__node').length >= n", arg=n)
                    page.wait_for_timeout(300)
                    blank.bring_to_front()
                    moves.setdefault("blank", []).append(blank.evaluate(
                        "async (n) => { const t = []; let last = await new Promise(r => requestAnimationFrame(r));"
                        " for (let i = 0; i < n; i++) { const now = await new Promise(r => requestAnimationFrame(r));"
                        " t.push(now - last); last = now; } return t; }", args.frames))
                    page.bring_to_front()
                plots = [page.evaluate(PLOT_JS, 100_000) for _ in range(5)]
                ctx.close()
                browser.close()

    def median_fps(name: str) -> tuple[float, str]:
        runs = [fps(f) for f in moves[name]]
        return statistics.median(runs), ", ".join(f"{x:.0f}" for x in runs)

    build = statistics.median(x[0] for x in plots)
    drawn = statistics.median(x[1] for x in plots)
    print("bench_web: the browser editor in headless chromium (software rendering, 2 shared cores)"
          + (f", editor of {src}" if args.src else ""))
    for size in (n, PEER):
        print(f"  {size}-node graph, load and render: median {statistics.median(loads[size]) * 1000:.0f} ms "
              f"(runs {', '.join(f'{x * 1000:.0f}' for x in loads[size])} ms; in-page since navigation "
              f"{statistics.median(nav_loads[size]) * 1000:.0f} ms)"
              + (f", target < 2000 ms: {'ok' if statistics.median(loads[n]) < 2 else 'MISSED'}; "
                 f"{statistics.median(loads[n]) / statistics.median(loads[PEER]):.2f}x the {PEER}-node graph's" if size == n else ""))
    blank_fps, blank_runs = median_fps("blank")
    print(f"  peer: a blank page's animation frames: median {blank_fps:.0f} frames/s (runs {blank_runs})")
    for kind in ("pan", "zoom"):
        big_fps, big_runs = median_fps(f"{n} {kind}")
        peer_fps, peer_runs = median_fps(f"{PEER} {kind}")
        empty_fps, empty_runs = median_fps(f"empty {kind}")
        frames = [t for f in moves[f"{n} {kind}"] for t in f]
        print(f"  {kind} with {n} nodes in view: median {big_fps:.0f} frames/s (runs {big_runs}; p95 frame "
              f"{p95(frames):.1f} ms), target >= 50: {'ok' if big_fps >= 50 else 'MISSED'}; "
              f"{PEER} nodes {peer_fps:.0f} frames/s (runs {peer_runs}): {big_fps / peer_fps:.2f}x its rate; "
              f"empty canvas {empty_fps:.0f} frames/s (runs {empty_runs}): {big_fps / empty_fps:.2f}x")
    print(f"  uPlot 100,000 samples x 3 signals: {drawn:.0f} ms to drawn (constructor {build:.0f} ms), "
          f"target < 200 ms: {'ok' if drawn < 200 else 'MISSED'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The browser editor's speed, measured in Debian's chromium against a real ``mocapflow serve``.

1. Load and render a 300-node graph: from the page navigation to all 300 nodes in the
   DOM (the graph is opened with ``?graph=``; layout, React Flow's measuring and first
   paint included), median of 3 loads (target: well under 2 s).
2. Frame time while panning that graph with every node in view: 120 frames, each moving
   the viewport, timed by ``requestAnimationFrame`` (mean and 95th percentile; 16.7 ms is
   60 frames per second), and as a ratio to the same pan of an empty canvas in the same
   page (the peer: what the browser costs by itself on this machine at this moment).
3. A uPlot time plot of 100,000 samples x 3 signals, built with the editor's own plot
   code: from the call to the next animation frame (the plot drawn), median of 5
   (target < 200 ms).

Headless chromium here renders in software (``--disable-gpu``) on 2 shared cores, so the
figures are upper bounds for a desktop browser.

Run: ``.venv/bin/python benchmarks/bench_web.py`` (needs ``/usr/bin/chromium``, the Python
``playwright`` package and the built editor: ``make web``).
"""

from __future__ import annotations

import json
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
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def big_graph(n_chains: int = 30, chain: int = 10) -> dict:
    """``n_chains`` chains of ``chain`` nodes: a synthetic source, then noise/filter/select stages."""
    stages = [("mocapflow.noise.euler", "motion", {"sigma_deg": 2.0, "seed": 0}),
              ("mocapflow.denoise.butterworth", "motion", {"cutoff_hz": 6.0, "order": 2}),
              ("mocapflow.select.frames", "motion", {"first": 0, "count": 0, "shorter": False}),
              ("mocapflow.denoise.lifting", "motion", {}),
              ("mocapflow.convert.continuity", "motion", {})]
    nodes, edges = {}, []
    for c in range(n_chains):
        prev = f"src{c}"
        nodes[prev] = {"type": "mocapflow.synthetic.knee", "settings": {"frames": 256}, "ui": {"pos": [0, c * 120]}}
        for k in range(1, chain):
            t, pin, settings = stages[(k - 1) % len(stages)]
            nid = f"n{c}_{k}"
            nodes[nid] = {"type": t, "settings": settings, "ui": {"pos": [k * 260, c * 120]}}
            edges.append({"from": {"node": prev, "pin": "out"}, "to": {"node": nid, "pin": pin}})
            prev = nid
    return {"format": "mocapflow-graph", "version": 1, "name": "bench-300", "nodes": nodes, "edges": edges,
            "annotations": []}


def put(base: str, token: str, path: str, doc: dict) -> dict:
    req = urllib.request.Request(f"{base}/api/graphs/{path}", data=json.dumps(doc).encode(), method="PUT",
                                 headers={"Authorization": f"Bearer {token}", "Content-Type": "application/json"})
    with urllib.request.urlopen(req) as r:
        return json.loads(r.read())


PAN_JS = """async () => {
  const rf = window.__mocapflow.rf;
  rf.fitView({ padding: 0.02 });
  await new Promise(r => setTimeout(r, 300));
  const v = rf.getViewport();
  const times = [];
  let last = await new Promise(r => requestAnimationFrame(r));
  for (let i = 0; i < 120; i++) {
    rf.setViewport({ x: v.x + 40 * Math.sin(i / 10), y: v.y + 3 * i % 40, zoom: v.zoom });
    const now = await new Promise(r => requestAnimationFrame(r));
    times.push(now - last);
    last = now;
  }
  return times;
}"""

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


def main() -> int:
    from playwright.sync_api import sync_playwright

    if not Path(CHROMIUM).exists():
        print(f"bench_web: {CHROMIUM} is absent (apt-get install chromium); skipped")
        return 0
    if not (ROOT / "src/mocapflow/server/static/index.html").is_file():
        print("bench_web: the editor is not built (make web); skipped")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        with served(Path(tmp) / "workspace") as (_, base, token):
            doc = big_graph()
            assert len(doc["nodes"]) == 300
            put(base, token, "graphs/bench300.json", doc)
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
                loads, nav_loads = [], []
                page = None
                for _ in range(3):
                    ctx = browser.new_context(viewport={"width": 1600, "height": 1000})
                    page = ctx.new_page()
                    t0 = time.perf_counter()
                    page.goto(f"{base}/?token={token}&graph=graphs/bench300.json")
                    page.wait_for_function("() => document.querySelectorAll('.react-flow__node').length >= 300 "
                                           "&& !document.querySelector('.react-flow__node[style*=\"visibility: hidden\"]')",
                                           timeout=60000, polling="raf")
                    loads.append(time.perf_counter() - t0)
                    nav_loads.append(page.evaluate("() => performance.now()") / 1000)
                    ctx.close()
                ctx = browser.new_context(viewport={"width": 1600, "height": 1000})
                page = ctx.new_page()
                page.goto(f"{base}/?token={token}&graph=graphs/bench300.json")
                page.wait_for_function("() => document.querySelectorAll('.react-flow__node').length >= 300", timeout=60000)
                frames = page.evaluate(PAN_JS)[5:]
                page.evaluate("() => window.__mocapflow.openDoc({format: 'mocapflow-graph', version: 1, name: 'empty',"
                              " nodes: {}, edges: [], annotations: []}, null)")
                page.wait_for_function("() => document.querySelectorAll('.react-flow__node').length === 0")
                empty = page.evaluate(PAN_JS)[5:]
                plots = [page.evaluate(PLOT_JS, 100_000) for _ in range(5)]
                ctx.close()
                browser.close()
    frames.sort()
    p95 = frames[int(0.95 * (len(frames) - 1))]
    build = statistics.median(x[0] for x in plots)
    drawn = statistics.median(x[1] for x in plots)
    print("bench_web: the browser editor in headless chromium (software rendering, 2 shared cores)")
    print(f"  300-node graph, load and render: median {statistics.median(loads) * 1000:.0f} ms "
          f"(runs {', '.join(f'{x * 1000:.0f}' for x in loads)} ms; in-page since navigation "
          f"{statistics.median(nav_loads) * 1000:.0f} ms)")
    print(f"  panning with 300 nodes in view: frame time mean {statistics.mean(frames):.1f} ms, "
          f"p95 {p95:.1f} ms ({1000 / statistics.mean(frames):.0f} frames/s); "
          f"{statistics.mean(frames) / statistics.mean(empty):.1f}x the empty canvas's {statistics.mean(empty):.1f} ms")
    print(f"  uPlot 100,000 samples x 3 signals: {drawn:.0f} ms to drawn (constructor {build:.0f} ms), "
          f"target < 200 ms: {'ok' if drawn < 200 else 'MISSED'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

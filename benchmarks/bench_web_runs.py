"""A long dataset run as the workbench shows it, measured in Debian's chromium against a real
``mocapflow serve``.

The graph is a parameter sweep of ``--items`` items (default 2 000) through a tiny per-item chain
(Euler noise on a 16-frame synthetic knee, its distance to the knee, a results table kept in memory):
about 10 events per item. The page runs it by clicking *Run*, and cancels it by clicking *Cancel*
once the server has ended ``--cancel-at`` of the jobs (0: let it finish). Printed:

1. WebSocket messages the page received, and the run's events on the server;
2. the lag of the progress the page shows behind the server's: the server's count of jobs that ended,
   sampled every 50 ms over HTTP (at the middle of each request), against the time the page first showed at least as many
   (median, 95th percentile and worst, seconds);
3. the time from the click on *Cancel* to the page showing "cancelled" (seconds), and from the
   click to the server's ``run-finished``.

Headless chromium renders in software (``--disable-gpu``) on 2 shared cores: upper bounds.

Measured 2026-12-23 (load average 10-17 from other work), 2 000 items, 16 008 events:
one message per event before the batched stream (16 008 messages, progress 6.8 s behind the
server at the median and 13.7 s at the 95th percentile, the end shown 20.9 s after Run), and with
it 20-57 messages, 0.05-0.10 s behind at the median, 0.11-0.32 s at the 95th percentile, worst
0.40 s, the whole run shown done 2.8-6.8 s after Run; Cancel at half way: "cancelled" shown
0.11-0.28 s after the click (the server ends 0.03-0.07 s after it). 20 000 items (160 008
events): 505 messages, 0.05 s median, 0.11 s p95, 0.29 s worst.
Run: ``.venv/bin/python benchmarks/bench_web_runs.py [--items 2000] [--cancel-at 0.5]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from serving import served  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def sweep_graph(items: int) -> dict:
    """``items`` sweep items through noise and a distance into an in-memory results table."""
    def node(t, x, **settings):
        return {"type": t, "settings": settings, "ui": {"pos": [x, 0]}}

    def wire(a, b):
        (an, ap), (bn, bp) = a.split("."), b.split(".")
        return {"from": {"node": an, "pin": ap}, "to": {"node": bn, "pin": bp}}
    return {"format": "mocapflow-graph", "version": 1, "name": "long sweep", "annotations": [],
            "nodes": {"sweep": node("mocapflow.sweep", 0, values=f"seed=0:{items}"),
                      "knee": {**node("mocapflow.synthetic.knee", 0, frames=16), "ui": {"pos": [0, 200]}},
                      "noise": node("mocapflow.noise.euler", 300, sigma_deg=2.0),
                      "dist": node("mocapflow.measure.distance", 600, label="noise"),
                      "table": node("mocapflow.sink.table", 900, path="")},
            "edges": [wire("sweep.out", "noise.params"), wire("knee.out", "noise.motion"),
                      wire("knee.out", "dist.reference"), wire("noise.out", "dist.estimate"),
                      wire("dist.out", "table.rows")]}


def get(base: str, token: str, path: str) -> dict:
    req = urllib.request.Request(base + path, headers={"Authorization": f"Bearer {token}"})
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


class Sampler(threading.Thread):
    """Samples the newest run's jobs that ended (server side) every ``period`` seconds."""

    def __init__(self, base: str, token: str, period: float = 0.05) -> None:
        super().__init__(daemon=True)
        self.base, self.token, self.period = base, token, period
        self.samples: list[tuple[float, int]] = []
        self.finished_at: float | None = None
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            t0 = time.time()
            runs = get(self.base, self.token, "/api/runs")["runs"]
            t = (t0 + time.time()) / 2  # when the server counted, about
            if runs:
                r = runs[0]
                self.samples.append((t, sum(r["jobs"].values())))
                if r["status"] != "running" and self.finished_at is None:
                    self.finished_at = r["ended"]
            time.sleep(self.period)


WATCH = """() => {
    window.__shown = [];  // (epoch seconds, jobs ended) each time the progress' title changes
    window.__statusAt = {};
    const seen = () => {
        const p = document.querySelector('[data-testid=run-progress]');
        const m = p && /^(\\d+) of/.exec(p.title || '');
        if (m) { const n = Number(m[1]); const last = window.__shown[window.__shown.length - 1];
                 if (!last || last[1] !== n) window.__shown.push([Date.now() / 1000, n]); }
        const s = document.querySelector('[data-testid=run-status]')?.dataset.status;
        if (s && !(s in window.__statusAt)) window.__statusAt[s] = Date.now() / 1000;
    };
    new MutationObserver(seen).observe(document.body, {subtree: true, childList: true, characterData: true, attributes: true});
}"""


def lag(samples: list[tuple[float, int]], shown: list[tuple[float, int]], until: float) -> list[float]:
    """For each server sample before ``until``, how long after it the page first showed as many jobs."""
    out = []
    for t, n in samples:
        if t >= until or n == 0:
            continue
        later = [ts for ts, m in shown if m >= n]
        if later:
            out.append(max(0.0, min(later) - t))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--items", type=int, default=2000)
    ap.add_argument("--cancel-at", type=float, default=0.5, help="cancel when the server has ended this share of the jobs (0: never)")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp, served(Path(tmp) / "ws") as (_, base, token):
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            page = browser.new_page(viewport={"width": 1500, "height": 950})
            frames = [0]
            page.on("websocket", lambda ws: ws.on("framereceived", lambda _: frames.__setitem__(0, frames[0] + 1)))
            page.goto(f"{base}/?token={token}")
            page.wait_for_selector(".react-flow__node")  # the first graph is in: ours replaces it
            page.evaluate("(d) => window.__mocapflow.openDoc(d, null)", sweep_graph(args.items))
            page.wait_for_function("() => window.__mocapflow.getDoc().name === 'long sweep'")
            page.get_by_test_id("node-table").wait_for()
            page.evaluate(WATCH)
            sampler = Sampler(base, token)
            sampler.start()
            t0 = time.time()
            page.get_by_test_id("btn-run").click()
            clicked = None
            if args.cancel_at > 0:  # once the server has ended that share of the jobs (4 per item)
                while not sampler.samples or sampler.samples[-1][1] < args.cancel_at * 4 * args.items:
                    time.sleep(0.02)
                box = page.get_by_test_id("btn-cancel").bounding_box()
                clicked = time.time()
                page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
            page.wait_for_function("() => ['finished', 'cancelled', 'failed'].includes("
                                   "document.querySelector('[data-testid=run-status]')?.dataset.status)",
                                   timeout=600_000, polling=50)
            t1 = time.time()
            while sampler.finished_at is None and time.time() - t1 < 30:
                time.sleep(0.05)
            sampler.stop.set()
            sampler.join()
            shown = page.evaluate("() => window.__shown")
            status_at = page.evaluate("() => window.__statusAt")
            run = get(base, token, "/api/runs")["runs"][0]
            events = run.get("event_count") or len(get(base, token, f"/api/runs/{run['run_id']}")["events"])
            browser.close()
    until = sampler.finished_at or t1
    lags = sorted(lag(sampler.samples, shown, until))
    through = f"{run['items']} item(s) admitted, status {run['status']}"
    print(f"{args.items} items, {through}, {t1 - t0:.1f} s from Run to the end shown")
    print(f"WebSocket messages to the page: {frames[0]}; run events on the server: {events}")
    if lags:
        print(f"progress lag behind the server: median {statistics.median(lags):.2f} s, "
              f"p95 {lags[int(0.95 * (len(lags) - 1))]:.2f} s, worst {lags[-1]:.2f} s ({len(lags)} samples)")
    if clicked is not None:
        shown_at = status_at.get("cancelled")
        print(f"Cancel click to 'cancelled' shown: {shown_at - clicked:.2f} s" if shown_at else "'cancelled' never shown",
              f"(server's run-finished {sampler.finished_at - clicked:.2f} s after the click)"
              if sampler.finished_at else "")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

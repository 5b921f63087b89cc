"""A load generator for a real ``mocapflow serve``: concurrent runs, WebSocket clients and API
requests for a fixed time, on loopback. Used by ``tests/test_server_load.py`` (short) and
``benchmarks/bench_server_load.py`` (60 s).

Every run started is followed over a WebSocket; the generator checks that each run's events
arrive complete (``run-started`` first, ``run-finished`` last, one per run) and in time order.
"""

from __future__ import annotations

import asyncio
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import websockets

from serving import served

def small_graph(seed: int) -> dict:
    """A graph that runs in tens of milliseconds: a noisy synthetic knee, denoised, measured."""
    nodes = {
        "knee": {"type": "mocapflow.synthetic.knee", "settings": {"frames": 512}},
        "noise": {"type": "mocapflow.noise.euler", "settings": {"sigma_deg": 2.0, "seed": seed}},
        "den": {"type": "mocapflow.denoise.lifting", "settings": {"threshold": "universal", "mode": "soft"}},
        "dist": {"type": "mocapflow.measure.distance", "settings": {}},
        "table": {"type": "mocapflow.sink.table", "settings": {"path": ""}},
    }
    edges = [("knee", "out", "noise", "motion"), ("noise", "out", "den", "motion"), ("knee", "out", "dist", "reference"),
             ("den", "out", "dist", "estimate"), ("dist", "out", "table", "rows")]
    return {"format": "mocapflow-graph", "version": 1, "name": f"load {seed}", "nodes": nodes,
            "edges": [{"from": {"node": a, "pin": p}, "to": {"node": b, "pin": q}} for a, p, b, q in edges]}


@dataclass
class Stats:
    latencies: list[float] = field(default_factory=list)   # seconds, every HTTP request
    errors: list[str] = field(default_factory=list)
    runs: int = 0
    runs_complete: int = 0          # runs whose every watcher saw all events in order
    ws_messages: int = 0
    duration: float = 0.0
    rss_start_mb: float = 0.0
    rss_end_mb: float = 0.0
    rss_peak_mb: float = 0.0

    def percentile(self, q: float) -> float:
        xs = sorted(self.latencies)
        return xs[min(len(xs) - 1, int(q / 100 * len(xs)))] * 1000 if xs else float("nan")

    def summary(self) -> str:
        n = len(self.latencies)
        return (f"{n} HTTP requests in {self.duration:.1f} s = {n / self.duration:.0f} req/s; latency p50 "
                f"{self.percentile(50):.1f} ms, p99 {self.percentile(99):.1f} ms; {self.runs} runs started, "
                f"{self.runs_complete} seen complete by all their WebSocket clients; {self.ws_messages} WebSocket events; "
                f"errors {len(self.errors)}; server RSS {self.rss_start_mb:.0f} → {self.rss_end_mb:.0f} MB "
                f"(peak {self.rss_peak_mb:.0f} MB)")


def rss_mb(pid: int) -> tuple[float, float]:
    """Current and peak resident memory of ``pid`` in MB (from /proc)."""
    fields = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        fields[key] = value
    return int(fields["VmRSS"].split()[0]) / 1024, int(fields["VmHWM"].split()[0]) / 1024


async def _follow(base: str, token: str, run_id: str, stats: Stats) -> bool:
    """Read one run's events to its end; whether they were complete and in order."""
    ws_url = base.replace("http://", "ws://") + f"/api/runs/{run_id}/events?token={token}"
    kinds, times = [], []
    async with websockets.connect(ws_url, max_size=2 ** 24) as ws:
        async for message in ws:
            event = json.loads(message)
            stats.ws_messages += 1
            kinds.append(event["kind"])
            times.append(event["time"])
            if event["kind"] == "run-finished":
                break
    if kinds[:1] != ["run-started"] or kinds[-1:] != ["run-finished"] or kinds.count("run-finished") != 1:
        stats.errors.append(f"run {run_id}: events {kinds[:3]}…{kinds[-3:]}")
        return False
    if any(b < a for a, b in zip(times, times[1:])):
        stats.errors.append(f"run {run_id}: events out of time order")
        return False
    return True


async def _timed(client: httpx.AsyncClient, stats: Stats, method: str, url: str, **kw) -> httpx.Response | None:
    t0 = time.perf_counter()
    try:
        r = await client.request(method, url, **kw)
    except httpx.HTTPError as exc:
        stats.errors.append(f"{method} {url}: {type(exc).__name__}: {exc}")
        return None
    stats.latencies.append(time.perf_counter() - t0)
    if r.status_code >= 400:
        stats.errors.append(f"{method} {url}: {r.status_code} {r.text[:200]}")
    return r


async def _runner(client, base, token, stats, seed, stop_at, watchers):
    """Start runs back to back; each one followed by ``watchers`` WebSocket clients."""
    k = 0
    while time.monotonic() < stop_at:
        r = await _timed(client, stats, "POST", "/api/runs", json={"graph": small_graph(seed * 1000 + k)})
        k += 1
        if r is None or r.status_code != 200:
            await asyncio.sleep(0.2)
            continue
        stats.runs += 1
        run_id = r.json()["run_id"]
        seen = await asyncio.gather(*(_follow(base, token, run_id, stats) for _ in range(watchers)))
        stats.runs_complete += all(seen)
        await _timed(client, stats, "GET", f"/api/runs/{run_id}/results")


async def _browser(client, stats, stop_at):
    """What an idle editor does: catalog, graph list, files."""
    while time.monotonic() < stop_at:
        for url in ("/api/catalog", "/api/graphs", "/api/files?path=graphs", "/api/types/assignable"):
            await _timed(client, stats, "GET", url)


async def _load(base: str, token: str, seconds: float, runs: int, ws_clients: int, browsers: int,
                pid: int) -> Stats:
    stats = Stats()
    stats.rss_start_mb, _ = rss_mb(pid)
    headers = {"Authorization": f"Bearer {token}"}
    # A pooled connection idle past uvicorn's keep-alive (5 s) is closed by the server; reusing one as it
    # closes fails the request (httpx ReadError), so the client lets them go first, as browsers do.
    limits = httpx.Limits(max_connections=runs + browsers + 4, keepalive_expiry=2.0)
    async with httpx.AsyncClient(base_url=base, headers=headers, timeout=60, limits=limits) as client:
        t0 = time.monotonic()
        stop_at = t0 + seconds
        watchers = [ws_clients // runs + (1 if i < ws_clients % runs else 0) for i in range(runs)]
        tasks = [_runner(client, base, token, stats, i, stop_at, max(1, w)) for i, w in enumerate(watchers)]
        tasks += [_browser(client, stats, stop_at) for _ in range(browsers)]
        await asyncio.gather(*tasks)
        stats.duration = time.monotonic() - t0
    stats.rss_end_mb, stats.rss_peak_mb = rss_mb(pid)
    return stats


def run_load(workspace: Path, seconds: float = 60.0, runs: int = 20, ws_clients: int = 50,
             browsers: int = 4) -> Stats:
    """Start a real server on loopback, load it for ``seconds``, stop it; return the figures."""
    with served(workspace, "--max-runs", str(runs)) as (proc, base, token):
        return asyncio.run(_load(base, token, seconds, runs, ws_clients, browsers, proc.pid))

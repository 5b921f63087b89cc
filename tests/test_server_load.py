"""The server under load: concurrent runs, WebSocket clients and API requests against a real
``mocapflow serve`` on loopback (a short run here; ``benchmarks/bench_server_load.py`` runs 60 s)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from loadgen import run_load  # noqa: E402


def test_concurrent_runs_and_websockets_without_errors(tmp_path):
    stats = run_load(tmp_path / "ws", seconds=8.0, runs=20, ws_clients=50, browsers=2)
    print(stats.summary())
    assert stats.errors == []
    assert stats.runs >= 20 and stats.runs_complete == stats.runs   # every run's events complete, in order
    assert stats.ws_messages > 20 * 10
    assert stats.rss_end_mb < 2048

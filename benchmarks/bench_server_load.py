"""Load a real ``mocapflow serve`` on loopback: 20 concurrent runs and 50 WebSocket clients for
60 s (``--seconds`` to change), printing requests per second, latency percentiles, run and event
counts, errors and the server's memory.

Run: ``.venv/bin/python benchmarks/bench_server_load.py [--seconds 60]``
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from loadgen import run_load  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--ws-clients", type=int, default=50)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        stats = run_load(Path(tmp) / "workspace", args.seconds, args.runs, args.ws_clients)
    print(stats.summary())
    for e in stats.errors[:10]:
        print("  error:", e)
    return 1 if stats.errors else 0


if __name__ == "__main__":
    sys.exit(main())

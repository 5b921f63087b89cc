"""Start a real ``mocapflow serve`` on a free loopback port for tests and benchmarks.

The server prints ``mocapflow workbench: http://127.0.0.1:PORT/?token=TOKEN`` once its
socket listens; :func:`served` waits for that line and stops the server afterwards.
"""

from __future__ import annotations

import contextlib
import os
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

URL_LINE = re.compile(r"mocapflow workbench: (http://[^/\s]+)/\?token=(\S+)")


@contextlib.contextmanager
def served(workspace: Path, *args: str, env: dict | None = None,
           startup_s: float = 120.0) -> Iterator[tuple[subprocess.Popen, str, str]]:
    """``(process, base URL, token)`` of a server on ``workspace`` (extra CLI ``args``)."""
    workspace.mkdir(parents=True, exist_ok=True)
    proc = subprocess.Popen([sys.executable, "-m", "mocapflow", "serve", "--no-browser", "--port", "0",
                             "--workspace", str(workspace), *args], cwd=workspace,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, **(env or {})})
    try:
        lines, deadline = [], time.monotonic() + startup_s
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                break
            lines.append(line)
            m = URL_LINE.search(line)
            if m:
                yield proc, m.group(1), m.group(2)
                return
        raise RuntimeError("mocapflow serve printed no URL:\n" + "".join(lines))
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()

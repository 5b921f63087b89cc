"""Read many files out of process, one JSON line of outcome per file.

Worker (``python fuzz/runner.py --worker MEM_MB TIMEOUT LIST``): reads file paths
from the file LIST, one per line (``<format>\\t<path>``, the format may be empty for detection by extension), and
for each prints ``{"i": k, "outcome": ..., ...}``. Before it reads a file it
prints ``{"i": k, "begin": true}``, so the parent knows which file was being
read when the worker died. The worker limits its address space (``RLIMIT_AS``)
to what the imports took plus 1 GiB, so an over-allocation becomes a
``MemoryError`` (an outcome ``"memory"``), and time-boxes each read with
``SIGALRM`` (``"timeout"``; a hang inside native code is caught by the parent).

Parent (:func:`read_many`): runs the worker, restarts it after a crash (a
signal: outcome ``"crash"``) or a hang (no output for ``hard_timeout`` seconds:
``"hang"``), and returns one outcome per path.

Outcomes: ``ok`` (a Recording), ``format_error`` (a FormatError: good),
``exception`` (any other exception), ``memory``, ``timeout``, ``hang``, ``crash``.
Only the first two are acceptable.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOOD = ("ok", "format_error")


def _worker(mem_mb: int, timeout: float, listing: str) -> None:  # pragma: no cover - runs in the subprocess
    import resource
    import traceback
    import warnings

    import mocapflow.io as mio
    import mocapflow.io.amc  # noqa: F401  (imports done before the memory limit)
    import mocapflow.io.c3d  # noqa: F401
    import mocapflow.io.csv  # noqa: F401
    import mocapflow.io.opensim  # noqa: F401
    from mocapflow.data.recording import Recording
    from mocapflow.errors import FormatError

    mio.formats()
    try:
        import ezc3d  # noqa: F401
    except ImportError:
        pass
    if mem_mb > 0:
        with open("/proc/self/status") as fh:
            vm_kb = int(fh.read().split("VmSize:")[1].split()[0])
        limit = vm_kb * 1024 + mem_mb * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    class _Timeout(BaseException):
        pass

    def _alarm(signum, frame):
        raise _Timeout()

    signal.signal(signal.SIGALRM, _alarm)
    out = sys.stdout
    with open(listing, encoding="utf-8") as fh:
        todo = fh.read().splitlines()
    for k, line in enumerate(todo):
        fmt, _, path = line.partition("\t")
        out.write(json.dumps({"i": k, "begin": True}) + "\n")
        out.flush()
        rec: dict = {"i": k}
        t0 = time.perf_counter()
        signal.setitimer(signal.ITIMER_REAL, timeout)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                r = mio.read(path, format=fmt or None)
            signal.setitimer(signal.ITIMER_REAL, 0)
            rec["outcome"] = "ok" if isinstance(r, Recording) else "exception"
            if not isinstance(r, Recording):
                rec["type"] = type(r).__name__
        except _Timeout:
            rec["outcome"] = "timeout"
        except FormatError as exc:
            signal.setitimer(signal.ITIMER_REAL, 0)
            ctx, mem = exc.__context__, False
            while ctx is not None:
                mem = mem or isinstance(ctx, MemoryError)
                ctx = ctx.__context__
            mem = mem or "bad_alloc" in str(exc)  # ezc3d's std::bad_alloc under the address-space limit
            rec["outcome"] = "memory" if mem else "format_error"
            rec["msg"] = str(exc)[-300:]
            if exc.line is None and exc.offset is None:
                rec["unlocated"] = True
        except MemoryError:
            signal.setitimer(signal.ITIMER_REAL, 0)
            rec["outcome"] = "memory"
        except BaseException as exc:  # noqa: BLE001 - the point is to catch everything
            signal.setitimer(signal.ITIMER_REAL, 0)
            rec["outcome"] = "exception"
            rec["type"] = type(exc).__name__
            rec["msg"] = str(exc)[:300]
            rec["tb"] = traceback.format_exc()[-1500:]
        rec["seconds"] = round(time.perf_counter() - t0, 4)
        rec["maxrss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
        out.write(json.dumps(rec) + "\n")
        out.flush()


def _take_lines(buf: str, start: int, results: dict, current):
    """Consume the complete JSON lines of ``buf`` from a worker: a ``begin`` line marks the input
    it is on (``current``), a result line stores its outcome. Returns the rest and ``current``."""
    *lines, rest = buf.split("\n")
    for line in lines:
        msg = json.loads(line)
        k = start + msg["i"]
        if msg.get("begin"):
            current = k
        else:
            results[k] = msg
            current = None
    return rest, current


def read_many(items, *, mem_mb: int = 1024, timeout: float = 5.0, hard_timeout: float = 15.0,
              python: str | None = None) -> list[dict]:
    """Read every ``(format_or_None, path)`` of ``items`` in worker subprocesses.

    Returns one dict per item (in order) with at least ``outcome``; ``path`` and
    ``format`` are added.
    """
    items = [(f or "", str(p)) for f, p in items]
    results: list[dict | None] = [None] * len(items)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
               PYTHONFAULTHANDLER="")
    start = 0
    while start < len(items):
        todo = items[start:]
        errf = tempfile.TemporaryFile("w+", encoding="utf-8", errors="replace")
        with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False, encoding="utf-8") as lf:
            lf.write("".join(f"{f}\t{p}\n" for f, p in todo))
        proc = subprocess.Popen([python or sys.executable, __file__, "--worker", str(mem_mb), str(timeout), lf.name],
                                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=errf,
                                env=env, text=True)
        assert proc.stdout is not None
        current = None
        last = time.monotonic()
        died = None
        fd = proc.stdout.fileno()
        buf = ""
        while True:
            ready, _, _ = select.select([fd], [], [], 0.5)
            if ready:
                chunk = os.read(fd, 65536).decode()
                if not chunk:
                    break
                buf, current = _take_lines(buf + chunk, start, results, current)
                last = time.monotonic()
            elif current is not None and time.monotonic() - last > hard_timeout:
                proc.kill()
                died = "hang"
                break
            elif proc.poll() is not None and not ready:
                # drain whatever is left
                rest = proc.stdout.read()
                if rest:
                    buf, current = _take_lines(buf + rest, start, results, current)
                break
        rc = proc.wait()
        os.unlink(lf.name)
        errf.seek(0)
        err = errf.read()
        errf.close()
        proc.stdout.close()
        if current is not None:
            if died is None:
                died = "crash"
            results[current] = {"outcome": died, "returncode": rc,
                                "signal": signal.Signals(-rc).name if rc < 0 else None,
                                "stderr": err[-1500:]}
            start = current + 1
            continue
        if rc != 0 and any(r is None for r in results[start:]):
            raise RuntimeError(f"read worker failed (exit {rc}) before reading a file:\n{err[-3000:]}")
        break
    out = []
    for (f, p), r in zip(items, results):
        r = dict(r or {"outcome": "missing"})
        r.pop("i", None)
        r["path"], r["format"] = p, f or None
        out.append(r)
    return out


def failures(results: list[dict]) -> list[dict]:
    """The results whose outcome is not a Recording or a FormatError."""
    return [r for r in results if r["outcome"] not in GOOD]


if __name__ == "__main__":
    if len(sys.argv) >= 2 and sys.argv[1] == "--worker":
        _worker(int(sys.argv[2]), float(sys.argv[3]), sys.argv[4])
    else:
        paths = sys.argv[1:]
        for r in read_many([(None, p) for p in paths]):
            print(json.dumps(r))

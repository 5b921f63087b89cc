"""The native lifting kernel: speed beside PyWavelets and the numpy reference, scaling, memory.

All figures are measured in the same run, through the public API
(``mocapflow.lifting.forward`` + ``inverse``, input checks included), and for the kernel
call alone (``mocapflow._native``, the same work without the Python around it). The
machine is shared and its speed drifts, so contenders run in interleaved rounds and each
keeps its best round:

1. Forward + inverse, full depth, on a 31-joint x 4096-frame batch of smooth
   orientations, one kernel thread (``MOCAPFLOW_THREADS=1``), in quaternions per
   second, beside PyWavelets ``wavedec`` + ``waverec`` (``db4``, 8 levels) of the same
   batch's 4 components (target ratio >= 1.0) and beside the numpy reference
   (``backend="numpy"``, target >= 20x).
2. All cores (``MOCAPFLOW_THREADS`` unset) against one thread (target >= 1.8x on 2 cores).
   Beside it, what the machine gives at that moment: two independent one-thread kernel
   processes at once against one alone (the cores of a shared host are not always all
   ours; when that figure is low, so is any parallel speed-up).
3. One joint at 2^10 ... 2^20 frames: time per sample, largest over smallest
   (target <= 1.5), through the API and for the kernel call alone; each figure is a loop
   of about 2^20 samples' worth of calls.
4. Interpolation between samples (``QuaternionChannel.at``, ``slerp`` and ``squad``):
   resampling the batch from 120 Hz to 100 Hz, the kernel against the numpy reference
   (``mocapflow.quaternion.interpolate`` and ``control_points``, ``backend=...``), and
   through ``QuaternionChannel.at`` (no target in the issue: figures only).
5. Peak extra memory of ``forward`` and of ``inverse`` (their outputs included) against
   3x the input size. tracemalloc cannot see the kernel's Rust allocations, so each
   figure is taken in a fresh subprocess from ``/proc/self/status``: the peak resident
   size ``VmHWM`` (reset through ``/proc/self/clear_refs`` just before the call) minus
   ``VmRSS`` just before the call, after ``malloc_trim(0)`` has returned freed heap
   memory to the system (else a reused free block would not show). Small inputs can
   still be undercounted (memory already resident is reused); the large ones are the
   meaningful figures.

numpy's OpenBLAS threads are limited to one (before numpy is imported): after a BLAS
call they spin for a while, on the core the kernel's second thread needs.

Run: ``.venv/bin/python benchmarks/bench_native.py``
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pywt  # noqa: E402

from mocapflow import _native  # noqa: E402
from mocapflow import lifting as L  # noqa: E402
from mocapflow import quaternion as Q  # noqa: E402

JOINTS, FRAMES, REPEATS = 31, 4096, 60
TOL = Q.UNIT_TOLERANCE


def best_of(fn, repeats=REPEATS):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def batch(joints=JOINTS, frames=FRAMES, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 30 * frames / FRAMES, frames)[None, :, None]
    angles = rng.uniform(0.2, 1.0, (joints, 1, 3)) * np.sin(2 * np.pi * rng.uniform(0.3, 2, (joints, 1, 3)) * t)
    return Q.from_euler(angles, "ZXY")


def with_threads(threads):
    if threads is None:
        os.environ.pop("MOCAPFLOW_THREADS", None)
    else:
        os.environ["MOCAPFLOW_THREADS"] = str(threads)


def verdict(ok):
    return "target holds" if ok else "TARGET MISSED"


def lifting(q, backend="native"):
    L.inverse(L.forward(q, backend=backend), backend=backend)


def speed():
    q = batch()
    n = q.shape[0] * q.shape[1]
    flat, levels = np.ascontiguousarray(q), L.max_levels(FRAMES)

    def api(threads):
        def run():
            with_threads(threads)
            lifting(q)
        return run

    def kernel(threads):
        return lambda: _native.inverse(_native.forward(flat, levels, False, threads, TOL), levels, False, threads, TOL)

    def wavelets():
        pywt.waverec(pywt.wavedec(q, "db4", level=8, axis=-2), "db4", axis=-2)

    contenders = {"one": api(1), "all": api(None), "pywt": wavelets, "k_one": kernel(1), "k_all": kernel(0)}
    best = {name: float("inf") for name in contenders}
    for fn in contenders.values():
        fn()  # warm up
    # interleaved rounds, best of each: the machine is shared, so the load drifts
    for _ in range(REPEATS):
        for name, fn in contenders.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    with_threads(None)
    t_numpy = best_of(lambda: lifting(q, "numpy"), 3)
    t_one, t_all, t_pywt, k_one, k_all = (best[k] for k in ("one", "all", "pywt", "k_one", "k_all"))

    rate = lambda t: n / t / 1e6  # noqa: E731
    print(f"batch {JOINTS} joints x {FRAMES} frames = {n} quaternions, full depth "
          f"({levels} levels), best of {REPEATS} interleaved rounds; {_native.max_threads()} cores, "
          f"kernel built for {_native.simd_level()}")
    print(f"  native, 1 thread          {t_one * 1e3:8.2f} ms {rate(t_one):8.2f} M quaternions/s")
    print(f"  native, all cores         {t_all * 1e3:8.2f} ms {rate(t_all):8.2f} M quaternions/s")
    print(f"  numpy reference           {t_numpy * 1e3:8.2f} ms {rate(t_numpy):8.2f} M quaternions/s")
    print(f"  PyWavelets db4, 8 levels  {t_pywt * 1e3:8.2f} ms {rate(t_pywt):8.2f} M quaternions/s (4 components)")
    print(f"  kernel alone, 1 thread    {k_one * 1e3:8.2f} ms {rate(k_one):8.2f} M quaternions/s "
          "(unit checks included)")
    print(f"  kernel alone, all cores   {k_all * 1e3:8.2f} ms {rate(k_all):8.2f} M quaternions/s")
    r_pywt, r_numpy, r_cores = t_pywt / t_one, t_numpy / t_one, t_one / t_all
    print(f"native 1 thread / PyWavelets (quaternions/s): {r_pywt:6.2f}  (target >= 1.0: {verdict(r_pywt >= 1.0)})")
    print(f"native 1 thread / numpy reference:            {r_numpy:6.1f}  (target >= 20: {verdict(r_numpy >= 20)})")
    print(f"native all cores / 1 thread:                  {r_cores:6.2f}  (target >= 1.8: {verdict(r_cores >= 1.8)})")
    print(f"  (the machine now: two one-thread processes together do {machine_capacity():.2f}x the work of one alone)")
    print(f"  (kernel alone: 1 thread / PyWavelets {t_pywt / k_one:.2f}, all cores / 1 thread {k_one / k_all:.2f})")


_SOLO = r"""
import sys, time
sys.path.insert(0, sys.argv[1])
from bench_native import batch, TOL
from mocapflow import _native
q = batch()
levels, best, end = 12, float("inf"), time.time() + float(sys.argv[2])
while time.time() < end:
    t0 = time.perf_counter()
    _native.inverse(_native.forward(q, levels, False, 1, TOL), levels, False, 1, TOL)
    best = min(best, time.perf_counter() - t0)
print(best)
"""


def machine_capacity(seconds=3.0):
    """Throughput of two independent one-thread kernel processes running together, against one
    running alone (2.0: both cores fully ours)."""
    here = os.path.dirname(os.path.abspath(__file__))
    cmd = [sys.executable, "-c", _SOLO, here, str(seconds)]

    def run(k):
        procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True) for _ in range(k)]
        return [float(p.communicate()[0]) for p in procs]
    solo = run(1)[0]
    pair = run(2)
    return sum(solo / t for t in pair)


def scaling(rounds=7):
    print("one joint, forward+inverse full depth, time per sample (ns), "
          f"best of {rounds} interleaved rounds:")
    cases = []
    for p in range(10, 21):
        n = 1 << p
        q = batch(1, n, seed=p)[0]
        flat, levels, calls = np.ascontiguousarray(q[None]), L.max_levels(n), max(1, (1 << 20) // n)

        def api(q=q, calls=calls):
            for _ in range(calls):
                lifting(q)

        def kernel(flat=flat, levels=levels, calls=calls):
            for _ in range(calls):
                _native.inverse(_native.forward(flat, levels, False, 0, TOL), levels, False, 0, TOL)
        api()
        cases.append((p, n * calls, api, kernel))
    best = {(p, col): float("inf") for p, *_ in cases for col in (0, 1)}
    for _ in range(rounds):
        for p, samples, api, kernel in cases:
            for col, fn in enumerate((api, kernel)):
                t0 = time.perf_counter()
                fn()
                best[p, col] = min(best[p, col], (time.perf_counter() - t0) / samples)
    for p, *_ in cases:
        print(f"  2^{p:<2d} = {1 << p:8d} frames: API {best[p, 0] * 1e9:7.1f}   kernel alone {best[p, 1] * 1e9:7.1f}")
    for name, col in (("API", 0), ("kernel alone", 1)):
        per = [best[p, col] for p, *_ in cases]
        ratio = max(per) / min(per)
        print(f"per-sample time, largest / smallest ({name}): {ratio:5.2f}  "
              f"(target <= 1.5: {verdict(ratio <= 1.5)})")


def interpolation(rate_in=120.0, rate_out=100.0):
    from mocapflow.data.channel import QuaternionChannel
    q = batch()
    pos = np.arange(0, (FRAMES - 1) / rate_in, 1 / rate_out) * rate_in
    i = np.minimum(pos.astype(np.int64), FRAMES - 2)
    t = pos - i
    cont = [Q.make_continuous(x) for x in q]
    ctrl = [Q.control_points(x, backend="numpy") for x in cont]
    m = JOINTS * len(pos)

    def resample(backend, squad):
        for x, s in zip(cont, ctrl):
            Q.interpolate(x, i, t, s if squad else None, backend=backend)

    def channels(squad):
        for x in q:
            QuaternionChannel(x, rate=rate_in).at(pos / rate_in, "squad" if squad else "slerp")
    contenders = {
        "slerp native": lambda: resample("native", False), "slerp numpy": lambda: resample("numpy", False),
        "squad native": lambda: resample("native", True), "squad numpy": lambda: resample("numpy", True),
        "controls native": lambda: Q.control_points(q, backend="native"),
        "controls numpy": lambda: Q.control_points(q, backend="numpy"),
        "Channel.at slerp": lambda: channels(False), "Channel.at squad": lambda: channels(True)}
    best = {k: float("inf") for k in contenders}
    for _ in range(5):
        for k, fn in contenders.items():
            t0 = time.perf_counter()
            fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    print(f"interpolation, {JOINTS} joints x {FRAMES} frames at {rate_in:g} Hz resampled to {rate_out:g} Hz "
          f"({m} samples), best of 5:")
    for what in ("slerp", "squad"):
        nat, ref = best[f"{what} native"], best[f"{what} numpy"]
        print(f"  {what}: kernel {nat * 1e9 / m:6.1f} ns/sample, numpy {ref * 1e9 / m:6.1f} ns/sample "
              f"({ref / nat:5.1f}x); QuaternionChannel.at {best[f'Channel.at {what}'] * 1e9 / m:6.1f} ns/sample")
    nat, ref = best["controls native"], best["controls numpy"]
    print(f"  control points: kernel {nat * 1e9 / q[..., 0].size:6.1f} ns/sample, numpy "
          f"{ref * 1e9 / q[..., 0].size:6.1f} ns/sample ({ref / nat:5.1f}x)")


_PROBE = r"""
import ctypes, json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from bench_native import batch
from mocapflow import lifting as L

def status(key):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    raise KeyError(key)

def peak_extra(fn):
    ctypes.CDLL("libc.so.6").malloc_trim(0)  # give freed heap back, so reuse cannot hide growth
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")                     # reset VmHWM to the current RSS
    before = status("VmRSS")
    out = fn()
    return status("VmHWM") - before, out

joints, frames = int(sys.argv[2]), int(sys.argv[3])
q = np.ascontiguousarray(batch(joints, frames))
L.inverse(L.forward(q[:, :100]))          # warm up: imports, thread pool
extra_fwd, dec = peak_extra(lambda: L.forward(q))
extra_inv, back = peak_extra(lambda: L.inverse(dec))
print(json.dumps({"input": q.nbytes, "forward": extra_fwd, "inverse": extra_inv}))
"""


def memory():
    print("peak extra memory (outputs included) in a fresh process, against 3x the input:")
    here = os.path.dirname(os.path.abspath(__file__))
    for joints, frames in ((JOINTS, FRAMES), (JOINTS, 1 << 16), (1, 1 << 22)):
        res = subprocess.run([sys.executable, "-c", _PROBE, here, str(joints), str(frames)],
                             capture_output=True, text=True, check=True)
        m = json.loads(res.stdout)
        size = m["input"]
        for step in ("forward", "inverse"):
            ratio = m[step] / size
            print(f"  {joints} x {frames} ({size / 2**20:6.1f} MiB) {step:8s}: {m[step] / 2**20:7.1f} MiB = "
                  f"{ratio:4.2f}x input  (target < 3: {verdict(ratio < 3)})")


def main() -> None:
    print("load average at start (the machine is shared): %.2f %.2f %.2f" % os.getloadavg())
    speed()
    scaling()
    interpolation()
    memory()


if __name__ == "__main__":
    main()

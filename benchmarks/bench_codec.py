"""The error-bounded motion codec on every BVH and ASF/AMC clip available, beside its baselines.

Run: ``.venv/bin/python benchmarks/bench_codec.py`` (bundled samples plus ../shared/data, or
``$MOCAPFLOW_SHARED_DATA``; ``--quick`` for the bundled clips only, ``--only TEXT`` for the clips
whose file name holds it, ``--help``). One core: numpy's thread pools are limited to one thread
before numpy loads. Exit status 1 when a clip is over the tolerance.

For each clip, at a tolerance of 0.05 % of the skeleton's height (the largest side of the
rest pose's bounding box):

* the stream's size in bytes per joint per second (``B/j/s``, all of it: prefix, header with
  the skeleton, payload) and its payload alone (``pay``); the ratio against float32 local
  quaternions plus a float32 root translation (``16 J + 12`` bytes a frame);
* the world-space error of every joint and end site on every frame: max and 99th percentile,
  as a share of the tolerance;
* encode and decode speed in CPU time of this one-thread process (frames/s; decode also in
  joint-frames/s, the best of 5 runs);
* baselines: ``gzip -9`` and ``xz -9`` of the file's text (lossless), and the paper's scheme
  (:mod:`mocapflow.analysis.compression`: the finest lifting level of every joint dropped,
  0.01° quantisation, lzma; root translation as float32 through lzma), with its world error;
* the same clip at 30 Hz (clips above 30 Hz resampled with ``Motion.resample(30)``, the others
  at their rate), ACL's home ground, coded at the same tolerance;
* beside ACL, measured elsewhere on these clips at the same bound (``../shared/docs/measurements.md``:
  ACL's whole buffer, every end site an ACL bone, its precision searched until its world error was
  within 0.05 % of the height): ``ACL/ours``, the ratio of its bytes to ours per clip, at the clip's
  own rate and at 30 Hz, and the median of those ratios (target: >= 2.0 at both rates).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "MOCAPFLOW_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import gzip  # noqa: E402
import hashlib  # noqa: E402
import lzma  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("MOCAPFLOW_SHARED_DATA", REPO.parent / "shared" / "data"))
SHARE = 0.0005
MEASUREMENTS = DATA.parent / "docs" / "measurements.md"
ACL = ("ACL (published; CMU, 2534 clips at 24 FPS): 19.8:1 against 40 bytes per bone and sample, max error "
       "0.07 cm in object space = about 48 bytes per bone per second")


def acl_figures() -> dict[str, tuple[float, float]]:
    """ACL's measured bytes per joint per second per clip: (own rate, 30 Hz), from measurements.md's table."""
    if not MEASUREMENTS.exists():
        return {}
    row = re.compile(r"^\| (\S+) \| \d+ \| \d+ \| ([\d.]+) \| [\d.]+ \| \d+ \| ([\d.]+) \|", re.M)
    return {m[1]: (float(m[2]), float(m[3])) for m in row.finditer(MEASUREMENTS.read_text())}


def at_30hz(motion):
    """The clip at 30 Hz as ACL was measured: resampled when faster, as it is otherwise."""
    return motion.resample(30.0) if motion.rate > 31.0 else motion


def clips(quick: bool = False, only: str = "") -> list[Path]:
    """Every BVH and AMC file, bundled and shared (``quick``: bundled only), once each (by content);
    ``only``: those whose file name holds it."""
    from mocapflow import samples

    found = [samples.path(n) for n in samples.names() if n.endswith((".bvh", ".amc"))]
    if not quick and DATA.exists():
        found += sorted(p for p in DATA.rglob("*") if p.suffix.lower() in (".bvh", ".amc"))
    seen, out = set(), []
    for p in found:
        digest = hashlib.md5(p.read_bytes()).hexdigest()
        if digest not in seen and only in p.name:
            seen.add(digest)
            out.append(p)
    return out


def text_bytes(path: Path) -> bytes:
    """The clip's text as stored: the BVH, or the AMC with its ASF."""
    data = path.read_bytes()
    if path.suffix.lower() == ".amc":
        from mocapflow.io.amc import _find_asf

        data = _find_asf(path).read_bytes() + data
    return data


def world_errors(a, b) -> np.ndarray:
    """Distances (frames x points) between the joints and end sites of two motions."""
    from mocapflow.io.codec import _points

    pa, ea = _points(a)
    pb, eb = _points(b)
    d = np.concatenate([np.linalg.norm(pa - pb, axis=-1), np.linalg.norm(ea - eb, axis=-1)], axis=1)
    return d[np.isfinite(d)]


def drop_levels_baseline(motion) -> tuple[int, float]:
    """The paper's scheme: bytes and world max error with the finest level of every joint dropped."""
    from mocapflow.analysis import compression as C
    from mocapflow.data.motion import Motion
    from mocapflow.lifting import top_level

    n = motion.n_frames
    if n < 4:
        return 0, float("nan")
    c = C.compress(motion.rotations, drop_levels=[top_level(n) - 1])
    data = C.encode(c, precision_deg=0.01, codec="lzma")
    rot = C.decompress(data)
    root = motion.skeleton.roots[0]
    t = motion.translations.get(root)
    nbytes = len(data) + (len(lzma.compress(t.astype(np.float32).tobytes(), preset=9)) if t is not None else 0)
    trans = dict(motion.translations)
    if t is not None:
        trans[root] = t.astype(np.float32).astype(np.float64)
    back = Motion(motion.skeleton, rot, motion.rate, translations=trans)
    return nbytes, float(world_errors(motion, back).max())


def payload_bytes(data: bytes) -> int:
    """The stream without its header: prefix and the integer stream alone through the same LZMA2."""
    from mocapflow.io import codec_format as fmt

    _, values = fmt.unpack(data, lambda h: (len(h["skeleton"]["names"]) + len(h["translations"]), h["n_frames"]))
    return fmt.PREFIX.size + len(lzma.compress(fmt.encode_values(values), format=lzma.FORMAT_RAW,
                                               filters=fmt._FILTERS_V2))


def measure(path: Path, acl: dict) -> dict:
    from mocapflow import io as mio
    from mocapflow.io.codec import decode_motion, encode_motion, read_header, skeleton_height

    m = mio.read(str(path)).motion
    j, n = m.n_joints, m.n_frames
    seconds = n / m.rate
    tol = SHARE * skeleton_height(m.skeleton)
    t0 = time.process_time()
    data = encode_motion(m, tolerance=tol)
    t_enc = time.process_time() - t0
    t_dec = min(_timed(decode_motion, data) for _ in range(5))
    d = world_errors(m, decode_motion(data))
    payload = payload_bytes(data)
    text = text_bytes(path)
    drop_bytes, drop_err = drop_levels_baseline(m)
    row = {"name": path.name, "joints": j, "frames": n, "rate": m.rate, "seconds": seconds, "tol": tol,
           "bytes": len(data), "header": len(data) - payload, "bjs": len(data) / j / seconds,
           "pay_bjs": payload / j / seconds, "ratio": n * (16 * j + 12) / len(data),
           "max": float(d.max()) / tol, "p99": float(np.percentile(d, 99)) / tol,
           "claimed": read_header(data)["max_error"],
           "enc_fps": n / t_enc, "dec_fps": n / t_dec, "dec_jfps": n * j / t_dec,
           "gzip_bjs": len(gzip.compress(text, 9)) / j / seconds,
           "xz_bjs": len(lzma.compress(text, preset=9 | lzma.PRESET_EXTREME)) / j / seconds,
           "drop_bjs": drop_bytes / j / seconds, "drop_err": drop_err / tol, "real": seconds >= 1.0}
    m30 = at_30hz(m)
    d30 = encode_motion(m30, tolerance=tol) if m30 is not m else data
    row["bjs30"] = len(d30) / j / (m30.n_frames / m30.rate)
    row["max30"] = float(world_errors(m30, decode_motion(d30)).max()) / tol
    if path.name in acl:
        row["acl"], row["acl30"] = acl[path.name][0] / row["bjs"], acl[path.name][1] / row["bjs30"]
    return row


def ten_seconds() -> str:
    """CPU time to encode 10 s of a 120 Hz, 31-joint clip (the first 1200 frames of CMU 01_01), as text."""
    from mocapflow import io as mio
    from mocapflow.io.codec import encode_motion, skeleton_height

    path = DATA / "bvh" / "cmu_01_01_playground_jumps.bvh"
    if not path.exists():
        return "CMU 01_01 not found: no 10 s encode"
    m = mio.read(str(path)).motion.slice_frames(0, 1200)
    seconds = _timed(lambda: encode_motion(m, tolerance=SHARE * skeleton_height(m.skeleton)))
    return f"10 s of 120 Hz, 31 joints (CMU 01_01) in {seconds:.2f} s of CPU (target <= 2 s)"


def _timed(fn, *args) -> float:
    """CPU seconds of one call (this process, one thread: the machine may be shared)."""
    t = time.process_time()
    fn(*args)
    return time.process_time() - t


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="The .mfc codec on every BVH and ASF/AMC clip, beside gzip, "
                                     "xz, the paper's drop-levels scheme and ACL's measured sizes.")
    parser.add_argument("--quick", action="store_true", help="the bundled clips only")
    parser.add_argument("--only", default="", metavar="TEXT", help="only the clips whose file name holds TEXT")
    args = parser.parse_args(argv)
    rows = []
    print(f"Codec at tolerance {SHARE * 100:g}% of the skeleton height; sizes in bytes per joint per second "
          f"(B/j/s); errors as a share of the tolerance")
    head = (f"{'clip':42s} {'J':>3s} {'frames':>6s} {'Hz':>5s} {'B/j/s':>7s} {'pay':>6s} {'ratio':>6s} "
            f"{'max':>5s} {'p99':>5s} {'enc f/s':>8s} {'dec f/s':>8s} {'dec jf/s':>9s} {'gzip':>7s} {'xz':>7s} "
            f"{'drop':>6s} {'dropErr':>8s} {'@30Hz':>6s} {'max30':>5s} {'ACL/ours':>8s} {'@30Hz':>6s}")
    print(head)
    acl = acl_figures()
    for path in clips(args.quick, args.only):
        r = measure(path, acl)
        rows.append(r)
        print(f"{r['name'][:42]:42s} {r['joints']:3d} {r['frames']:6d} {r['rate']:5.0f} {r['bjs']:7.1f} "
              f"{r['pay_bjs']:6.1f} {r['ratio']:6.1f} {r['max']:5.3f} {r['p99']:5.3f} {r['enc_fps']:8.0f} "
              f"{r['dec_fps']:8.0f} {r['dec_jfps']:9.0f} {r['gzip_bjs']:7.1f} {r['xz_bjs']:7.1f} "
              f"{r['drop_bjs']:6.1f} {r['drop_err']:8.1f} {r['bjs30']:6.1f} {r['max30']:5.3f} "
              f"{r.get('acl', float('nan')):8.2f} {r.get('acl30', float('nan')):6.2f}", flush=True)
    real = [r for r in rows if r["real"]]

    def med(key, rs=rows):
        vals = [r[key] for r in rs if key in r and np.isfinite(r[key])]
        return float(np.median(vals)) if vals else float("nan")

    print()
    print(f"clips: {len(rows)} ({len(real)} of at least 1 s; the others are parser fixtures of 3-75 frames)")
    print(f"median B/j/s, all clips: {med('bjs'):.1f}  (clips >= 1 s: {med('bjs', real):.1f}; payload only, "
          f"without the skeleton: {med('pay_bjs', real):.1f}); target <= 24")
    print(f"median at 30 Hz (resampled when faster, same tolerance), clips >= 1 s: {med('bjs30', real):.1f} B/j/s")
    print(f"median ratio against float32 quaternions + root translation: {med('ratio', real):.1f}:1 (clips >= 1 s)")
    worst = max(r["max"] for r in rows)
    worst30 = max(r["max30"] for r in rows)
    over = sum(r["max"] > 1.0 for r in rows) + sum(r["max30"] > 1.0 for r in rows)
    print(f"over tolerance: {over} clips; worst max error {worst:.6f} of the tolerance (30 Hz: {worst30:.6f}); "
          f"median p99 {med('p99'):.3f}")
    print(f"decode joint-frames/s on one core: median {med('dec_jfps', real):.0f}, slowest "
          f"{min(r['dec_jfps'] for r in real):.0f} (clips >= 1 s); target >= 1000000")
    print(f"encode frames/s: median {med('enc_fps', real):.0f}; {ten_seconds()}")
    print(f"baselines, median B/j/s (clips >= 1 s): gzip -9 of the text {med('gzip_bjs', real):.1f}, xz -9 "
          f"{med('xz_bjs', real):.1f} (both lossless); paper's drop-levels (finest level, 0.01 deg, lzma) "
          f"{med('drop_bjs', real):.1f} with max world error {med('drop_err', real):.1f}x the tolerance")
    with_acl = [r for r in rows if "acl" in r]
    if with_acl:
        print(f"ACL measured on {len(with_acl)} of these clips at the same bound ({MEASUREMENTS.name}): median ACL/ours "
              f"{med('acl', with_acl):.2f} at the clips' own rates, {med('acl30', with_acl):.2f} at 30 Hz (target >= 2.0 "
              f"at both); clips smaller with ACL: {sum(r['acl'] < 1 for r in with_acl)} at own rates, "
              f"{sum(r['acl30'] < 1 for r in with_acl)} at 30 Hz")
    else:
        print(f"ACL figures not found ({MEASUREMENTS}); {ACL}")
    return 0 if over == 0 else 1


if __name__ == "__main__":
    sys.exit(main())

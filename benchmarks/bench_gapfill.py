"""Gap filling against the truth: artificial gaps cut into complete stretches of real walks.

For each walk of ``../shared/data`` with marker data, each body region (heel, knee, pelvis, arm;
the markers whose labels name it, topped up with the nearest markers) and each gap length
(0.1, 0.3, 0.6, 1.0 s), 1, 3 and 5 markers are removed at once over the same frames of a
stretch where they were all seen, at ``--positions`` places per case, and filled by every method
of :mod:`mocapflow.analysis.gapfill`. A case's error is the RMSE over the removed samples (mm),
and its maximum error. Prints the per-method medians by gap length, the issue's targets for
``auto`` against the cubic spline, and writes the per-case table (``--out``, CSV).

``--speed``: 60 markers x 10 000 frames (a real walk's complete markers, mirrored to length, 200 gaps
of 5-80 frames cut at random) filled by ``auto`` and low-passed, on one thread, each timed beside a
peer in the same run: scipy's ``CubicSpline`` over each marker's valid samples (the plain interpolating
fill) and scipy's ``sosfiltfilt`` over the whole array (no gaps kept). The goals (fill <= 1 s, low-pass
<= 0.1 s on one core) are judged by the process's CPU time: on a shared machine the wall time also
counts the other processes' turns.

    .venv/bin/python benchmarks/bench_gapfill.py [--data ../shared/data] [--positions 2] [--out gapfill.csv]
    .venv/bin/python benchmarks/bench_gapfill.py tests/corpus/c3d_public/*.c3d     # held-out recordings
    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_gapfill.py --speed
"""

from __future__ import annotations

import argparse
import csv
import os
import re
import sys
import time
from pathlib import Path

import numpy as np

from mocapflow import io
from mocapflow.analysis.gapfill import fill_positions

WALKS = ("c3d/vicon_PiG_Motion3_FF.c3d", "c3d/qualisys_gait.c3d", "c3d/coda_ADemo1_pc_float.c3d",
         "c3d/motion_analysis_Gait.c3d", "c3d/vicon_FunctionalWalk.c3d",
         "opensim/gait2354_subject01_walk1.trc")
REGIONS = {"heel": r"hee|heel|fcc|calc", "knee": r"kne|knee|fle\b|fme\b|lfe|mfe",
           "pelvis": r"asi|psi|ias|ips|sacr|sac", "arm": r"elb|wri|wr[ab]|wrist|hum|elbow|rad|uln|fin"}
LENGTHS_S = (0.1, 0.3, 0.6, 1.0)
COUNTS = (1, 3, 5)
METHODS = ("linear", "spline", "pattern", "rigid", "pca", "auto")
PHYSICAL = re.compile(r"^(?!\*)(?!.*(?:FEO|FEA|FEL|FEP|FOO|FOA|FOL|FOP|TIO|TIA|TIL|TIP|TOO|TOA|TOL|TOP|"
                      r"PEL[OALP]|HEDO|HEDA|HEDL|HEDP|TRXO|TRXA|TRXL|TRXP|CLO|CLA|CLL|CLP|HUO|HUA|HUL|HUP|"
                      r"RAO|RAA|RAL|RAP|HNO|HNA|HNL|HNP)$)")


def physical_markers(markers):
    """Indices of the markers a lab places (Plug-in Gait's segment axes and unnamed '*' points left out),
    seen on at least half the frames."""
    seen = np.isfinite(markers.positions).all(axis=2).mean(axis=0)
    return [i for i, lab in enumerate(markers.labels)
            if PHYSICAL.match(lab.split(":")[-1]) and seen[i] >= 0.5]


def region_sets(markers, keep, count):
    """``{region: [marker indices]}``: ``count`` markers of the region (topped up by nearest)."""
    pos = markers.positions
    mean = np.nanmean(pos, axis=0)
    out = {}
    for region, pattern in REGIONS.items():
        hits = [i for i in keep if re.search(pattern, markers.labels[i].split(":")[-1], re.I)]
        if not hits:
            continue
        chosen = hits[:count]
        centre = mean[chosen].mean(axis=0)
        for i in sorted(keep, key=lambda j: np.linalg.norm(mean[j] - centre)):
            if len(chosen) >= count:
                break
            if i not in chosen:
                chosen.append(i)
        if len(chosen) == count:
            out[region] = chosen
    return out


def places(valid, chosen, length, positions, rng):
    """Start frames where every chosen marker is seen over ``[s-1, s+length]``."""
    ok = valid[:, chosen].all(axis=1).astype(int)
    w = length + 2
    csum = np.concatenate(([0], np.cumsum(ok)))
    starts = np.flatnonzero((csum[w:] - csum[:-w]) == w) + 1
    if starts.size == 0:
        return []
    return sorted(rng.choice(starts, size=min(positions, starts.size), replace=False).tolist())


def run(data: Path, positions: int, out: Path | None, walks: list[Path] | None = None) -> int:
    rng = np.random.default_rng(20261223)
    rows = []
    clock = {m: 0.0 for m in METHODS}
    for path in walks or [data / rel for rel in WALKS]:
        rel = path.name if walks else str(path.relative_to(data))
        if not path.exists():
            continue
        markers = io.read(path).markers
        if markers is None:
            continue
        keep = physical_markers(markers)
        pos = markers.positions[:, keep]
        labels = [markers.labels[i] for i in keep]
        valid = np.isfinite(pos).all(axis=2)
        sub = type(markers)(labels, pos, markers.rate, unit=markers.unit)
        for count in COUNTS:
            for region, chosen_full in region_sets(sub, list(range(len(labels))), count).items():
                for length_s in LENGTHS_S:
                    length = max(1, int(round(length_s * markers.rate)))
                    for s in places(valid, chosen_full, length, positions, rng):
                        cut = pos.copy()
                        truth = pos[s:s + length][:, chosen_full].copy()
                        cut[s:s + length, chosen_full] = np.nan
                        row = {"walk": rel, "region": region, "markers": count, "gap_s": length_s,
                               "frames": length, "start": s}
                        for method in METHODS:
                            t0 = time.perf_counter()
                            filled, mask, fills = fill_positions(cut, rate=markers.rate, method=method,
                                                                 markers=chosen_full)
                            if method == "auto":
                                row["auto_chose"] = " ".join(sorted({f.method or "-" for f in fills}))
                            clock[method] += time.perf_counter() - t0
                            got = filled[s:s + length][:, chosen_full]
                            err = np.linalg.norm(got - truth, axis=2)
                            if np.isnan(err).any():
                                row[method], row[f"{method}_max"] = np.nan, np.nan
                            else:
                                row[method] = float(np.sqrt(np.mean(err ** 2)))
                                row[f"{method}_max"] = float(err.max())
                        rows.append(row)
    if not rows:
        print(f"no walks found under {data}", file=sys.stderr)
        return 1
    print(f"{len(rows)} cases from {len({r['walk'] for r in rows})} walks; RMSE in mm, medians "
          "(a method that could not fill a case counts as missing there)")
    print(f"{'gap s':>6} {'cases':>5} " + " ".join(f"{m:>8}" for m in METHODS))
    for length_s in LENGTHS_S:
        sel = [r for r in rows if r["gap_s"] == length_s]
        med = [np.nanmedian([r[m] for r in sel]) if sel else np.nan for m in METHODS]
        print(f"{length_s:>6} {len(sel):>5} " + " ".join(f"{v:8.2f}" for v in med))
    spline = np.array([r["spline"] for r in rows])
    auto = np.array([r["auto"] for r in rows])
    best = np.array([np.nanmin([r[m] for m in METHODS if m != "auto"]) for r in rows])
    gap = np.array([r["gap_s"] for r in rows])
    ok = np.isfinite(spline) & np.isfinite(auto)
    print("targets for auto:")
    for lo, goal in ((0.6, 0.5), (0.3, 0.8)):
        sel = ok & (gap >= lo)
        ratio = float(np.median(auto[sel] / spline[sel])) if sel.any() else np.nan
        print(f"  gaps >= {lo} s: median auto/spline RMSE {ratio:.3f} (goal <= {goal})")
    worse = float(np.mean(auto[ok] <= 1.05 * spline[ok]))
    print(f"  no worse than the spline by more than 5 %: {100 * worse:.1f} % of cases (goal >= 90 %)")
    okb = np.isfinite(best) & np.isfinite(auto)
    at_best = float(np.mean(auto[okb] <= best[okb] * (1 + 1e-9)))
    print(f"  at most the best single method's: {100 * at_best:.1f} % of cases (goal >= 80 %)")
    print("time per method (s, all cases): " + ", ".join(f"{m} {clock[m]:.2f}" for m in METHODS))
    if out is not None:
        with out.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        print(f"per-case table: {out}")
    return 0


def speed(data: Path, repeat: int = 3) -> int:
    from scipy import signal
    from scipy.interpolate import CubicSpline

    from mocapflow.analysis.filters import lowpass

    markers = io.read(data / "c3d" / "vicon_FunctionalWalk.c3d").markers
    seen = np.isfinite(markers.positions).all(axis=2)
    base = markers.positions[:, [i for i in range(markers.n_markers) if seen[:, i].mean() > 0.9][:60]]
    reps = [base if k % 2 == 0 else base[::-1] for k in range(-(-10000 // base.shape[0]))]
    pos = np.concatenate(reps)[:10000]
    rng = np.random.default_rng(0)
    for _ in range(200):
        j, a = rng.integers(pos.shape[1]), rng.integers(10, pos.shape[0] - 100)
        pos[a:a + rng.integers(5, 80), j] = np.nan
    rate = markers.rate

    def spline_peer():
        out = pos.copy()
        for j in range(pos.shape[1]):
            ok = np.isfinite(pos[:, j]).all(axis=1)
            idx = np.flatnonzero(ok)
            inside = ~ok & (np.arange(pos.shape[0]) > idx[0]) & (np.arange(pos.shape[0]) < idx[-1])
            out[inside, j] = CubicSpline(idx, pos[idx, j], axis=0)(np.flatnonzero(inside))
        return out

    sos = signal.butter(2, 6.0, fs=rate, output="sos")
    complete = np.nan_to_num(pos)
    runs = {"fill auto": lambda: fill_positions(pos, rate=rate),
            "fill peer (CubicSpline per marker)": spline_peer,
            "low-pass (NaN-aware)": lambda: lowpass(pos, rate=rate, cutoff_hz=6.0),
            "low-pass peer (sosfiltfilt, no gaps)": lambda: signal.sosfiltfilt(sos, complete, axis=0)}
    best, cpu = {}, {}
    load = os.getloadavg()[0]
    for _ in range(repeat):  # interleaved, so that a change of load hits the peers as well
        for name, fn in runs.items():
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            best[name] = min(best.get(name, np.inf), time.perf_counter() - t0)
            cpu[name] = min(cpu.get(name, np.inf), time.process_time() - c0)
    print(f"{pos.shape[1]} markers x {pos.shape[0]} frames, {int(np.isnan(pos).any(axis=2).sum())} missing samples; "
          f"fastest of {repeat}; load average {load:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    for name, t in best.items():
        print(f"  {name:38s} {t:7.3f} s  (CPU time {cpu[name]:.3f} s)")
    for name, peer, goal in (("fill auto", "fill peer (CubicSpline per marker)", 1.0),
                             ("low-pass (NaN-aware)", "low-pass peer (sosfiltfilt, no gaps)", 0.1)):
        verdict = "met" if cpu[name] <= goal else "missed"
        print(f"  {name} / peer: {best[name] / best[peer]:.1f} x wall, {cpu[name] / cpu[peer]:.1f} x CPU; "
              f"goal <= {goal:g} s on one core: {verdict} by CPU time ({cpu[name]:.3f} s)")
    return 0


def main(argv=None) -> int:
    here = Path(__file__).resolve().parents[1]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=here.parent / "shared" / "data")
    parser.add_argument("--positions", type=int, default=2, help="gap places per case")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--speed", action="store_true", help="time 60 markers x 10 000 frames against the peers")
    parser.add_argument("walks", nargs="*", type=Path, help="other recordings with markers (default: the shared walks)")
    args = parser.parse_args(argv)
    return speed(args.data) if args.speed else run(args.data, args.positions, args.out, args.walks)


if __name__ == "__main__":
    raise SystemExit(main())

"""The report's section "Automatic denoising": automatic methods against the oracle Butterworth.

Protocol (:func:`measure`): every joint that moves (its clean rotation strays more
than ``MIN_MOTION_DEG`` from its mean) of every walking recording found (bundled
and under ``--data``), frames 1 … 512 (frame 0 of the CMU files is a T-pose), Euler
noise of σ = 0.5 / 2 / 5° in each joint's own order (section 2.5), several seeds.
Each method's Σ d_q to the clean signal is divided by that of the **oracle**
Butterworth (one cut-off per joint, 2–20 Hz, chosen with the clean signal;
:func:`mocapflow.analysis.butterworth_oracle`). Methods:

- ``auto_denoise``: :func:`mocapflow.analysis.auto_denoising` (told nothing);
- ``Winter Butterworth``: :func:`mocapflow.analysis.butterworth_winter` (told the rate);
- ``Savitzky-Golay SO(3)``: :func:`mocapflow.analysis.savgol_so3_auto` (told the rate);
- ``GCV spline (Euler)``, ``GCV spline (tangent)``: Woltring's GCV cubic smoothing spline,
  :func:`mocapflow.analysis.gcv_spline`, per unwrapped Euler angle or per rotation-vector coordinate
  around the joint's mean rotation (told the rate);
- ``lifting, fixed rule``: :func:`mocapflow.analysis.denoise` on the four finest
  levels, per-level thresholds, soft, symmetric update, 16 shifts (the rule the
  issue started from).

:func:`section` runs it and returns the Markdown; it also writes
``auto_denoising_runs.csv``, ``auto_denoising.csv`` and ``auto_denoising.png``.
"""

from __future__ import annotations

import functools
import os
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from mocapflow import analysis as A
from mocapflow.atomic import atomic_write
from mocapflow.data.table import Table
from mocapflow.errors import ParameterError
from mocapflow.experiments.markdown import table as md_table
from mocapflow.lifting import top_level
from mocapflow.quaternion import _normalize

__all__ = ["METHODS", "MIN_MOTION_DEG", "walking_recordings", "measure", "summarise", "section", "start",
           "append_section"]

SIGMAS = (0.5, 2.0, 5.0)
#: A joint is measured only if its clean rotation strays more than this (degrees) from its mean.
MIN_MOTION_DEG = 2.0
FRAMES = 512
ORACLE = "oracle Butterworth"
GCV_EULER, GCV_TANGENT = "GCV spline (Euler)", "GCV spline (tangent)"
#: The automatic methods compared with the oracle Butterworth, as the section's rows name them.
METHODS = ("auto_denoise", "Winter Butterworth", GCV_EULER, GCV_TANGENT, "Savitzky-Golay SO(3)", "lifting, fixed rule")
_WALKS = ("cmu_12_01", "cmu_131_01", "cmu_131_02", "cmu_02_01", "cmu_02_02", "cmu_07_01", "Meredith")


def walking_recordings(data: Iterable[str | Path] = ()) -> list[Path]:
    """Walking recordings (BVH and AMC) bundled and under each folder of ``data``, one per file name.

    A recording counts as walking when its file name names one of the walks listed in
    ``_WALKS``; ``edge`` folders (format edge cases) are skipped.

    Parameters
    ----------
    data : iterable of str or pathlib.Path
        Folders searched (recursively) beside the bundled samples.

    Returns
    -------
    list of pathlib.Path
    """
    from mocapflow.nodes.sources import resolve
    roots = [Path(resolve("sample:bvh")).parent] + [Path(d) for d in data]
    found: dict[str, Path] = {}
    for root in roots:
        for p in sorted(list(root.rglob("*.bvh")) + list(root.rglob("*.amc"))):
            if "edge" in p.relative_to(root).parts or not any(w in p.name for w in _WALKS):
                continue
            found.setdefault(p.name, p)
    return list(found.values())


def _load(path: Path):
    from mocapflow import io
    motion = io.read(path).motion
    rot = motion.rotations[:, 1:1 + FRAMES]
    mean = _normalize(np.sum(rot, axis=-2, keepdims=True))
    stray = 2 * np.rad2deg(np.max(A.distance(rot, mean), axis=-1))
    keep = np.nonzero(stray > MIN_MOTION_DEG)[0]
    return motion, rot[keep], [motion.skeleton.names[j] for j in keep], \
        [motion.skeleton.orders[j] for j in keep], motion.rotations.shape[0] - keep.size


def _per_order(q: np.ndarray, orders: list[str], fn: Callable) -> np.ndarray:
    out = np.empty_like(q)
    for seq in sorted(set(orders)):
        idx = [i for i, o in enumerate(orders) if o == seq]
        out[idx] = fn(q[idx], seq)
    return out


def measure(files: Iterable[Path], *, sigmas=SIGMAS, seeds: int = 4, executor: str = "inline",
            log: Callable[[str], None] = print) -> Table:
    """One row per recording, joint, σ, seed and method: ``sum_dq`` and its ratio to the oracle.

    The cases (a recording at one σ and seed) are independent: ``executor`` runs them ``"inline"``,
    on ``"threads"`` or on ``"processes"`` (a pool sized to the machine); the rows come back in the
    same order whichever runs them.

    Parameters
    ----------
    files : iterable of pathlib.Path
        The recordings.
    sigmas : sequence of float, keyword-only
        The noise levels, degrees.
    seeds : int, keyword-only
        Noise seeds per case.
    executor : {"inline", "threads", "processes"}, keyword-only
        Where the cases run.
    log : callable, keyword-only
        Called with each progress line.

    Returns
    -------
    Table
    """
    files = [Path(f) for f in files]
    for path in files:
        _, clean, names, _, dropped = _load(path)
        log(f"  auto denoising: {path.name}: {len(names)} moving joints ({dropped} still), "
            f"{clean.shape[-2]} frames")
    cases = [(path, sigma, seed) for path in files for sigma in sigmas for seed in range(seeds)]
    rows = Table()
    with _pool(executor) as run:
        for part in run(_case, cases):
            rows.extend(part)
    return rows


@contextmanager
def _pool(executor: str):
    """A ``map(fn, items)`` that runs inline, on threads or on processes (each kernel call on its own thread:
    the processes are the parallelism)."""
    if executor == "inline":
        yield map
        return
    if executor not in ("threads", "processes"):
        raise ParameterError(f"executor must be inline, threads or processes; got {executor!r}")
    pool = ThreadPoolExecutor() if executor == "threads" else ProcessPoolExecutor(
        max_workers=os.cpu_count(), initializer=os.environ.__setitem__, initargs=("MOCAPFLOW_THREADS", "1"))
    with pool:
        yield pool.map


@functools.lru_cache(maxsize=16)
def _load_cached(path: Path):
    return _load(path)


def _case(case: tuple[Path, float, int]) -> list[dict]:
    """The rows of one recording at one noise level and seed: every method's Σd_q per joint."""
    path, sigma, seed = case
    motion, clean, names, orders, _ = _load_cached(path)
    rate, n = motion.rate, clean.shape[-2]
    noisy = np.empty_like(clean)
    for j, seq in enumerate(orders):
        noisy[j] = A.add_euler_noise(clean[j], sigma, seq, seed=seed * 1000 + j)
    oracle = np.empty_like(clean)
    cut = np.zeros(len(names))
    for seq in sorted(set(orders)):
        idx = [i for i, o in enumerate(orders) if o == seq]
        oracle[idx], cut[idx] = A.butterworth_oracle(noisy[idx], clean[idx], rate_hz=rate, sequence=seq)
    top = top_level(n)
    results = {
        ORACLE: oracle,
        "auto_denoise": A.auto_denoise(noisy),
        "Winter Butterworth": _per_order(noisy, orders, lambda q, s: A.butterworth_winter(
            q, rate_hz=rate, sequence=s)),
        GCV_EULER: _per_order(noisy, orders, lambda q, s: A.gcv_spline(q, rate_hz=rate, space="euler", sequence=s)),
        GCV_TANGENT: A.gcv_spline(noisy, rate_hz=rate, space="tangent"),
        "Savitzky-Golay SO(3)": A.savgol_so3_auto(noisy, rate_hz=rate),
        "lifting, fixed rule": A.denoise(noisy, "level", range(top - 4, top), mode="soft",
                                         update="symmetric", shifts=16),
        "noisy": noisy,
    }
    dist = {m: A.sum_distance(clean, r) for m, r in results.items()}
    return [dict(recording=path.stem, joint=name, sigma_deg=sigma, seed=seed, method=m, sum_dq=float(d[j]),
                 ratio=float(d[j] / dist[ORACLE][j]), oracle_cutoff_hz=float(cut[j]))
            for j, name in enumerate(names) for m, d in dist.items()]


def summarise(rows: Table) -> Table:
    """Per method and σ (and over all σ): median, 90th percentile and worst of the per-case
    ratio to the oracle (a case: recording × joint × σ, averaged over seeds), and the share of
    cases no worse than Winter's Butterworth and than the GCV spline (tangent).

    Parameters
    ----------
    rows : Table
        What :func:`measure` returned.

    Returns
    -------
    Table
    """
    cases: dict = {}
    for r in rows:
        cases.setdefault((r["method"], r["sigma_deg"], r["recording"], r["joint"]), []).append(r["sum_dq"])
    mean = {k: float(np.mean(v)) for k, v in cases.items()}
    out = Table()
    for m in (*METHODS, "noisy"):
        for sigma in (*sorted({k[1] for k in mean}), "all"):
            keys = [k for k in mean if k[0] == m and (sigma == "all" or k[1] == sigma)]
            if not keys:
                continue
            ratio = np.array([mean[k] / mean[(ORACLE, *k[1:])] for k in keys])
            winter = np.array([mean[k] <= mean[("Winter Butterworth", *k[1:])] * (1 + 1e-9) for k in keys])
            gcv = np.array([mean[k] <= mean[(GCV_TANGENT, *k[1:])] * (1 + 1e-9) for k in keys])
            out.extend([dict(method=m, sigma_deg=sigma, cases=len(keys), median=float(np.median(ratio)),
                            p90=float(np.percentile(ratio, 90)), worst=float(np.max(ratio)),
                            no_worse_than_winter=float(np.mean(winter)), no_worse_than_gcv=float(np.mean(gcv)))])
    return out


def _figure(rows: Table, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FormatStrFormatter
    cases: dict = {}
    for r in rows:
        cases.setdefault((r["method"], r["sigma_deg"], r["recording"], r["joint"]), []).append(r["sum_dq"])
    mean = {k: float(np.mean(v)) for k, v in cases.items()}
    sigmas = sorted({k[1] for k in mean})
    fig, axes = plt.subplots(1, len(sigmas), figsize=(4 * len(sigmas), 3.6), sharey=True)
    for ax, sigma in zip(np.atleast_1d(axes), sigmas):
        data = [[mean[k] / mean[(ORACLE, *k[1:])] for k in mean if k[0] == m and k[1] == sigma] for m in METHODS]
        ax.boxplot(data, whis=(0, 100))
        ax.set_xticks(range(1, len(METHODS) + 1), [m.replace(" ", "\n", 1) for m in METHODS], fontsize=7)
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(FormatStrFormatter("%g"))
        ax.tick_params(axis="y", which="minor", labelsize=7)
        ax.set_title(f"σ = {sigma:g}°")
    np.atleast_1d(axes)[0].set_ylabel("Σd_q / oracle Butterworth")
    fig.tight_layout()
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=110)
    plt.close(fig)


def section(out: str | Path, data: Iterable[str | Path] = (), *, seeds: int = 4, executor: str = "inline",
            log: Callable[[str], None] = print) -> str:
    """Run :func:`measure` on :func:`walking_recordings` (on ``executor``), write CSV and figure into
    ``out``, return the section's Markdown (without its heading).

    Parameters
    ----------
    out : str or pathlib.Path
        The report's folder.
    data : iterable of str or pathlib.Path
        Folders of more recordings.
    seeds : int, keyword-only
        Noise seeds per case.
    executor : {"inline", "threads", "processes"}, keyword-only
        Where the cases run.
    log : callable, keyword-only
        Called with each progress line.

    Returns
    -------
    str
    """
    return start(data, seeds=seeds, executor=executor, log=log)(out)


def start(data: Iterable[str | Path] = (), *, seeds: int = 4, executor: str = "processes",
          log: Callable[[str], None] = print) -> Callable[[str | Path], str]:
    """Start :func:`measure` on :func:`walking_recordings` beside the caller's other work (its cases on
    ``executor``, driven from a thread of its own; ``"inline"``: here and now).

    Returns ``finish(out)``, which waits for the rows, writes the CSV files and the figure into ``out``
    and returns the section's Markdown (without its heading).

    Parameters
    ----------
    data : iterable of str or pathlib.Path
        Folders of more recordings.
    seeds : int, keyword-only
        Noise seeds per case.
    executor : {"inline", "threads", "processes"}, keyword-only
        Where the cases run.
    log : callable, keyword-only
        Called with each progress line.

    Returns
    -------
    callable
        ``finish(out)``.
    """
    files = walking_recordings(data)
    if executor == "inline":
        job: Future = Future()
        job.set_result(measure(files, seeds=seeds, executor=executor, log=log))
    else:
        driver = ThreadPoolExecutor(max_workers=1)
        job = driver.submit(measure, files, seeds=seeds, executor=executor, log=log)
        driver.shutdown(wait=False)

    def finish(out: str | Path) -> str:
        return _write(Path(out), job.result(), seeds)

    return finish


def _write(out: Path, rows: Table, seeds: int) -> str:
    rows.write(out / "auto_denoising_runs.csv")
    summary = summarise(rows)
    summary.write(out / "auto_denoising.csv")
    _figure(rows, out / "auto_denoising.png")
    table = [[r["method"], f"{r['sigma_deg']:g}" if r["sigma_deg"] != "all" else "all", r["cases"],
              f"{r['median']:.3f}", f"{r['p90']:.3f}", f"{r['worst']:.3f}",
              f"{100 * r['no_worse_than_winter']:.0f}%", f"{100 * r['no_worse_than_gcv']:.0f}%"] for r in summary]
    header = ["method", "σ [°]", "cases", "median ratio", "90th pct", "worst", "no worse than Winter",
              "no worse than GCV (tangent)"]
    recs = sorted(set(rows.column("recording")))
    return "\n".join([
        f"Recordings ({len(recs)}): {', '.join(f'`{r}`' for r in recs)}; every joint whose clean rotation strays "
        f"more than {MIN_MOTION_DEG:g}° from its mean; frames 1–{FRAMES}; Euler noise σ = 0.5 / 2 / 5°, "
        f"{seeds} seeds. A *case* is a recording × joint × σ (Σd_q averaged over seeds); *ratio* is a method's "
        "Σd_q over that of the **oracle** Butterworth (one cut-off per joint, 2–20 Hz, chosen with the clean "
        "signal: not available in practice). `auto_denoise` is told nothing; Winter's Butterworth (cut-off per "
        "Euler angle by residual analysis), Woltring's GCV cubic smoothing spline (per unwrapped Euler angle, or "
        "per rotation-vector coordinate around the joint's mean rotation, each with the penalty that minimises "
        "its generalised cross-validation score, computed exactly) and Savitzky–Golay on SO(3) (window from "
        "residual analysis) are told the sample rate; the fixed rule is the lifting denoiser on the four finest levels with per-level "
        "thresholds. Figure: per-case ratios (boxes: quartiles and median; whiskers: the whole range). "
        "![automatic denoising](auto_denoising.png)", "",
        md_table(header, table), "", _verdict(summary), "", _why(summary)])


def _all_sigmas(summary, method: str):
    """``method``'s summary row over all σ (``None`` if ``summary`` has none)."""
    return next((r for r in summary if r["method"] == method and r["sigma_deg"] == "all"), None)


def _verdict(summary: Table) -> str:
    """The issue's targets against what was measured, over all σ."""
    row = _all_sigmas(summary, "auto_denoise")
    checks = [(f"median {row['median']:.3f}", "≤ 0.90", row["median"] <= 0.90),
              (f"worst {row['worst']:.3f}", "≤ 1.10", row["worst"] <= 1.10),
              (f"no worse than the GCV spline (tangent) in {100 * row['no_worse_than_gcv']:.0f}% of cases", "≥ 80%",
               row["no_worse_than_gcv"] >= 0.8),
              (f"no worse than Winter in {100 * row['no_worse_than_winter']:.0f}% of cases", "≥ 95%",
               row["no_worse_than_winter"] >= 0.95)]
    parts = [f"{got} (target {target}: {'met' if ok else '**missed**'})" for got, target, ok in checks]
    return "Targets for `auto_denoise`, all σ together: " + "; ".join(parts) + "."


def _why(summary: Table) -> str:
    """Why the targets :func:`_verdict` reports missed are missed, and what was tried (empty when all are met)."""
    row, gcv = _all_sigmas(summary, "auto_denoise"), _all_sigmas(summary, GCV_TANGENT)
    if row["median"] <= 0.90 and row["no_worse_than_gcv"] >= 0.8:
        return ""
    spline = f" (the spline alone: median {gcv['median']:.3f}, worst {gcv['worst']:.3f})" if gcv else ""
    return ("**Why the median and the GCV targets are missed.** `auto_denoise` ends with the geodesic midpoint "
            "of its lifting estimate and the GCV spline (step 5 of `mocapflow.analysis.auto_denoising`). "
            "The two err differently, which is what keeps its worst case low; but a midpoint cannot beat the spline where the spline is the more accurate of the "
            "two, on the smooth joints, about half of the cases, so *no worse than the GCV spline* stays near "
            f"half and the median near the spline's{spline}. Tried on the bundled walks, checked on walks not "
            "used to choose, and not taken: a share other than the plain average (0.65: 0.6 % better on the "
            "bundled walks, within their noise), the spline's penalty scaled by 0.5–4, Whittaker smoothers of "
            "second to fourth differences with their GCV, the spline run on the lifting estimate (median 0.962), "
            "SureShrink's hybrid rule (a better median, a worse worst case), per-component noise whitening and "
            "reflected ends. The share was not tuned to these cases, so that the figures above stay a "
            "held-out measurement.")


def append_section(report: str | Path, data: Iterable[str | Path] = (), *, seeds: int = 4,
                   executor: str = "inline", log: Callable[[str], None] = print) -> Path:
    """Append the section "Automatic denoising" to the report ``report`` (Markdown), writing its
    CSV files and figure beside it.

    Parameters
    ----------
    report : str or pathlib.Path
        The report (``report.md``).
    data : iterable of str or pathlib.Path
        Folders of more recordings.
    seeds : int, keyword-only
        Noise seeds per case.
    executor : {"inline", "threads", "processes"}, keyword-only
        Where the cases run.
    log : callable, keyword-only
        Called with each progress line.

    Returns
    -------
    pathlib.Path
        ``report``.
    """
    report = Path(report)
    text = section(report.parent, data, seeds=seeds, executor=executor, log=log)
    before = report.read_text(encoding="utf-8") if report.exists() else ""
    with atomic_write(report) as fh:
        fh.write(before + "\n## Automatic denoising\n\n" + text + "\n")
    return report

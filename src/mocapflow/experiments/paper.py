"""``mocapflow experiment paper``: the paper's section 2.5 on real recordings, and beyond.

Runs the graphs of :mod:`mocapflow.experiments.graphs` through the flow engine,
collects their result tables and writes, into one folder:

- ``report.md``: Tables 1 and 2 in the paper's layout with the paper's numbers
  beside ours, every method compared, rate–distortion (of one joint's lifting details, and of
  the whole motion: the ``.mfc`` codec beside the paper's drop-levels scheme and ACL's measured
  figures, :mod:`~mocapflow.experiments.codec_curve`), the best threshold per
  noise level, the protocol over every joint of every recording, and where
  Euler-angle filtering breaks;
- ``*.csv``: every row measured (one per seed, method and joint) and the
  aggregates shown in the report;
- ``*.png``: the figures (as the paper's Figures 3 and 5, and the curves);
- ``graphs/*.json``: the exact graphs run, for ``mocapflow run``.

Distances are reported as ``D_eq10`` (eq. 10, mean squared half-angle, rad²) and
``sum_dq`` (Σ d_q, rad), never one for the other.

Rows are picked out by the id of the node that measured them (``G.NOISY``,
``G.distance_id("hard")``, ...), found through :func:`~mocapflow.experiments.graphs.measuring_nodes`
of the graphs that ran; the ``method`` labels are only displayed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from mocapflow import analysis as A
from mocapflow.atomic import atomic_write
from mocapflow.data.table import Table
from mocapflow.errors import MocapflowError
from mocapflow.experiments import auto_denoising, codec_curve
from mocapflow.experiments import graphs as G
from mocapflow.experiments.markdown import table as md_table
from mocapflow.flow import Graph, run, save
from mocapflow.nodes.sources import resolve


__all__ = ["PAPER_TABLE1", "PAPER_TABLE2", "KNEE_100HZ", "Experiment", "run_paper"]

PAPER_TABLE1 = [(0.5, 0.5, "7,8", 1.6), (2.0, 2.0, "6,7,8", 5.6), (5.0, 2.0, "6,7,8", 13.3)]
"""The paper's Table 1: noise σ (deg), threshold angle (deg), denoised levels, distance (rad)."""
PAPER_TABLE2 = [("8", 0.006), ("7,8", 0.08), ("6,7,8", 1.3)]
"""The paper's Table 2: levels of removed details, distance (rad)."""

KNEE_100HZ = G.KneeData("sample:bvh/cmu_131_02_start_walk_stop.bvh", "LeftKnee", first=200, resample_hz=100.0,
                        label="CMU 131_02 start-walk-stop, resampled to 100 Hz")
"""The 100 Hz variant: a CMU walk long enough for 512 samples at 100 Hz (5.12 s of walking from
t = 2.00 s), resampled through ``QuaternionChannel.resample`` (squad)."""

SIGMAS = (0.5, 2.0, 5.0)


@dataclass
class Experiment:
    """Where the results go and how the graphs run."""

    out: Path
    seeds: int = 20
    executor: str = "threads"
    data: list[Path] | None = None
    log: Callable[[str], None] = print

    def run(self, graph: Graph, name: str) -> Table:
        """Run ``graph`` (saved first as ``graphs/<name>.json``) and return its table's rows.

        Parameters
        ----------
        graph : Graph
            The experiment's graph.
        name : str
            Its file name, without ``.json``.

        Returns
        -------
        Table
        """
        save(graph, self.out / "graphs" / f"{name}.json")
        t0 = time.perf_counter()
        result = run(graph, executor=self.executor)
        if result.status != "finished":
            raise MocapflowError(f"graph {name} {result.status}: " + "; ".join(str(f) for f in result.failures[:3]))
        table = result["table.result"]
        self.log(f"  {name}: {len(table)} rows in {time.perf_counter() - t0:.1f} s")
        return table


# ---------------------------------------------------------------- formatting
def _pm(mean: float, sd: float, digits: int = 3) -> str:
    return f"{_num(mean, digits)} ± {_num(sd, digits)}"


def _num(x: float, digits: int = 3) -> str:
    """A short number: fixed point between 0.01 and 1000, else ``digits`` significant digits."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{x:.{digits}f}" if 0.01 <= abs(x) < 1000 else f"{x:.{digits}g}"


def _by_node(rows: Iterable[dict], nodes: dict[str, str]) -> dict[str, dict]:
    """``rows`` by the id of the node that measured them (``nodes``: label -> id, from
    :func:`~mocapflow.experiments.graphs.measuring_nodes`), one row per node."""
    by: dict[str, dict] = {}
    for r in rows:
        if by.setdefault(nodes[r["method"]], r) is not r:
            raise MocapflowError(f"several rows measured by node {nodes[r['method']]!r}: the report expects one")
    return by


def _lifting_denoisers() -> set[str]:
    """The ids of the nodes that measure the lifting denoisers (the paper's method and our variants)."""
    return {G.distance_id(nid) for nid, ntype, *_ in G.DENOISERS if ntype == "mocapflow.denoise.lifting"}


# ---------------------------------------------------------------- the experiments
def _table1(exp: Experiment, data: G.KneeData, tag: str, figure: bool) -> tuple[Table, dict[str, str]]:
    """The rows of Table 1's graphs (one per noise level) and their measuring nodes (label -> id)."""
    rows, graphs = Table(), []
    for sigma, threshold, levels, _ in PAPER_TABLE1:
        fig = str(exp.out / "figure5a_denoising.png") if figure and sigma == 2.0 else ""
        g = G.denoising_graph(data, sweep=f"sigma_deg={sigma:g}; seed=0:{exp.seeds}", threshold_deg=threshold,
                              levels=levels, results="", figure=fig)
        rows.extend(exp.run(g, f"table1_{tag}_sigma{sigma:g}").with_columns(threshold_deg=threshold,
                                                                             levels=levels).rows)
        graphs.append(g)
    rows.write(exp.out / f"table1_{tag}_runs.csv")
    return rows, G.measuring_nodes(*graphs)


def _table1_report(rows: Table, nodes: dict[str, str], data: G.KneeData, seeds: int) -> tuple[str, Table]:
    stats = rows.group_stats(["sigma_deg", "threshold_deg", "levels", "method"], ["sum_dq", "D_eq10"])
    paper_rows, detail = [], []
    for sigma, threshold, levels, paper in PAPER_TABLE1:
        s = stats.where(sigma_deg=sigma)
        by = _by_node(s, nodes)
        noisy, hard = by[G.NOISY], by[G.distance_id("hard")]
        best = min((r for r in s if nodes[r["method"]] != G.NOISY), key=lambda r: r["sum_dq_mean"])
        paper_rows.append([f"{sigma:g}", f"{threshold:g}", levels.replace(",", ", "), f"{paper:g}",
                           _pm(noisy["sum_dq_mean"], noisy["sum_dq_sd"]), _pm(hard["sum_dq_mean"], hard["sum_dq_sd"]),
                           _pm(hard["D_eq10_mean"], hard["D_eq10_sd"]),
                           f"{best['method']}: {_num(best['sum_dq_mean'])}"])
        for r in sorted(s, key=lambda r: r["sum_dq_mean"]):
            detail.append([f"{sigma:g}", r["method"], _pm(r["sum_dq_mean"], r["sum_dq_sd"]),
                           _pm(r["D_eq10_mean"], r["D_eq10_sd"]),
                           f"{r['sum_dq_mean'] / noisy['sum_dq_mean']:.2f}"])
    text = [f"Data: {data.describe()}; noise seeds 0–{seeds - 1} ({seeds} runs per row); mean ± sd over seeds.",
            "",
            md_table(["Noise σ [°]", "Threshold [°]", "Denoised levels", "Paper: distance [rad]",
                       "Ours: sum_dq noisy [rad]", "Ours: sum_dq lifting hard [rad]",
                       "Ours: D_eq10 lifting hard [rad²]", "Best method here (sum_dq)"], paper_rows),
            "", "All methods (sorted by sum_dq; *ratio* = sum_dq / sum_dq of the noisy signal):", "",
            md_table(["σ [°]", "method", "sum_dq [rad]", "D_eq10 [rad²]", "ratio"], detail)]
    return "\n".join(text), stats


def _table2(exp: Experiment, data: G.KneeData, tag: str, figure: bool) -> tuple[Table, dict[str, str]]:
    """The rows of Table 2's graph and its measuring nodes (label -> id)."""
    g = G.compression_graph(data, results="", figure=str(exp.out / "figure5b_compression.png") if figure else "")
    rows = exp.run(g, f"table2_{tag}")
    rows.write(exp.out / f"table2_{tag}.csv")
    return rows, G.measuring_nodes(g)


def _table2_report(rows: Table, nodes: dict[str, str], data: G.KneeData) -> str:
    by = _by_node(rows, nodes)
    paper_rows = []
    for drop, paper in PAPER_TABLE2:
        q, same, budget = (by[nid] for nid in G.compression_measures(drop))
        paper_rows.append([drop.replace(",", ", "), f"{paper:g}", _num(q["sum_dq_exact"], 3),
                           _num(q["D_eq10_exact"], 3), _num(q["sum_dq"], 3), f"{q['kept_share']:.3f}",
                           f"{q['kept']}", f"{q['nbytes']}", f"{_num(budget['sum_dq'], 3)} ({budget['kept']})",
                           f"{_num(same['sum_dq'], 3)} ({same['kept']})"])
    return "\n".join([
        f"Data: {data.describe()}. Bytes: the encoded stream (rotation vectors quantised to 0.01°, a bit mask "
        "of kept details, zlib); *coded* distances are from that stream, *exact* ones before quantisation.", "",
        md_table(["Removed levels", "Paper: distance [rad]", "Ours: sum_dq exact [rad]", "Ours: D_eq10 exact [rad²]",
                   "Ours: sum_dq coded [rad]", "share kept", "scalars kept", "bytes",
                   "DWT Euler, same count: sum_dq (scalars)", "DWT Euler, same levels: sum_dq (scalars)"],
                  paper_rows)])


def _rate_distortion(exp: Experiment, data: G.KneeData) -> str:
    g = G.rate_distortion_graph(data, results="")
    rows = exp.run(g, "rate_distortion")
    nodes = G.measuring_nodes(g)
    rows.write(exp.out / "rate_distortion.csv")
    curves, xs, counts, kxs = {}, {}, {}, {}
    for method in dict.fromkeys(rows.column("method")):
        sel = sorted(rows.where(method=method), key=lambda r: r["keep"])
        counts[method] = [r["D_eq10"] for r in sel]
        kxs[method] = [r["kept"] for r in sel]
        if "nbytes" in rows.columns and sel[0].get("nbytes") is not None:
            curves[method] = [r["D_eq10"] for r in sel]
            xs[method] = [r["bytes_per_s"] for r in sel]
    A.plot_curves(xs, curves, exp.out / "rate_distortion.png", "bytes per second of motion",
                  "D_eq10 [rad²]", "Rate–distortion, k largest details kept", logx=True, logy=True)
    A.plot_curves(kxs, counts, exp.out / "coefficients_distortion.png", "scalar coefficients kept",
                  "D_eq10 [rad²]", "Distortion against coefficients kept", logx=True, logy=True)
    paper = [r for r in rows if nodes[r["method"]] == G.quality_id("paper")]
    sym, dwt = ({r["keep"]: r for r in rows if nodes[r["method"]] == nid}
                for nid in (G.quality_id("symmetric"), G.distance_id("dwt")))
    table = [[r["keep"], r["kept"], r["nbytes"], f"{r['bytes_per_s']:.0f}", _num(r["D_eq10"]),
              _num(sym[r["keep"]]["D_eq10"]), _num(dwt[r["keep"]]["D_eq10"])] for r in paper]
    return "\n".join([
        f"Data: {data.describe()}. ![rate-distortion](rate_distortion.png) "
        "![coefficients](coefficients_distortion.png)", "",
        md_table(["k details kept", "scalars kept", "bytes", "bytes/s", "D_eq10 lifting (paper update)",
                   "D_eq10 lifting (symmetric)", "D_eq10 DWT Euler (same scalars)"], table)])


def _threshold_sweep(exp: Experiment, data: G.KneeData) -> str:
    sweep = f"sigma_deg=0.5,2,5; threshold_deg=0.25,0.5,1,1.5,2,3,4,5,6,8,10; seed=0:{max(2, exp.seeds // 2)}"
    rows = exp.run(G.threshold_sweep_graph(data, sweep=sweep, results=""), "threshold_sweep")
    rows.write(exp.out / "threshold_sweep.csv")
    stats = rows.group_stats(["sigma_deg", "method", "threshold_deg"], ["sum_dq"])
    curves, xs, best = {}, {}, []
    for sigma in SIGMAS:
        for method in dict.fromkeys(stats.column("method")):
            sel = sorted(stats.where(sigma_deg=sigma, method=method), key=lambda r: r["threshold_deg"])
            curves[f"{method}, σ={sigma:g}°"] = [r["sum_dq_mean"] for r in sel]
            xs[f"{method}, σ={sigma:g}°"] = [r["threshold_deg"] for r in sel]
            b = min(sel, key=lambda r: r["sum_dq_mean"])
            best.append([f"{sigma:g}", method, f"{b['threshold_deg']:g}", _pm(b["sum_dq_mean"], b["sum_dq_sd"])])
    A.plot_curves(xs, curves, exp.out / "threshold_sweep.png", "threshold angle φ_t [deg]", "sum_dq [rad]",
                  "Denoising levels 6, 7, 8 against the threshold", logy=True)
    return "\n".join([f"Data: {data.describe()}; levels 6, 7, 8; mean over {max(2, exp.seeds // 2)} seeds. "
                      "![threshold sweep](threshold_sweep.png)", "",
                      md_table(["σ [°]", "method", "best threshold [°]", "sum_dq at best [rad]"], best)])


def _dataset_patterns(exp: Experiment) -> list[str]:
    """BVH recordings for the all-joints protocol: bundled ones, and every one under ``--data``."""
    patterns = {Path(p).name: p for p in sorted(Path(resolve("sample:bvh")).glob("*.bvh"))}
    for root in exp.data or []:
        for p in sorted(Path(root).rglob("*.bvh")):
            if "edge" not in p.relative_to(root).parts:
                patterns[p.name] = p
    return [str(p) for p in patterns.values()]


def _all_joints(exp: Experiment) -> tuple[str, Table, dict[str, str]]:
    """The report's text, the rows of every recording and noise level, and their measuring nodes."""
    files = _dataset_patterns(exp)
    rows, graphs = Table(), []
    for sigma in SIGMAS:
        for f in files:
            g = G.all_joints_graph(f, sigma_deg=sigma, seed=0, results="")
            rows.extend(exp.run(g, f"all_joints_{Path(f).stem}_sigma{sigma:g}").with_columns(sigma_deg=sigma).rows)
            graphs.append(g)
    rows.write(exp.out / "all_joints.csv")
    nodes = G.measuring_nodes(*graphs)
    noisy = {(r["sigma_deg"], r["recording"], r["joint"]): r["sum_dq"]
             for r in rows if nodes[r["method"]] == G.NOISY}
    summary = []
    for sigma in SIGMAS:
        sel = [r for r in rows if r["sigma_deg"] == sigma and nodes[r["method"]] != G.NOISY]
        methods = list(dict.fromkeys(r["method"] for r in sel))
        wins = {m: 0 for m in methods}
        by_joint: dict = {}
        for r in sel:
            by_joint.setdefault((r["recording"], r["joint"]), []).append(r)
        for group in by_joint.values():
            wins[min(group, key=lambda r: r["sum_dq"])["method"]] += 1
        for m in methods:
            ratios = [r["sum_dq"] / noisy[(sigma, r["recording"], r["joint"])] for r in sel if r["method"] == m]
            summary.append([f"{sigma:g}", m, f"{np.median(ratios):.2f}", f"{np.percentile(ratios, 90):.2f}",
                            f"{wins[m]} / {len(by_joint)}"])
    recs = sorted(set(rows.column("recording")))
    text = "\n".join([f"Recordings ({len(recs)}): {', '.join(f'`{r}`' for r in recs)}; every joint; up to 512 frames "
                      "from frame 1; one noise seed per σ; thresholds 2° on levels 6, 7, 8 (top levels of "
                      "shorter clips shift accordingly).", "",
                      md_table(["σ [°]", "method", "median sum_dq / noisy", "90th percentile", "joints won"],
                                summary)])
    return text, rows, nodes


def _gimbal_case(exp: Experiment, rows: Table, nodes: dict[str, str], files: list[str]) -> str:
    """Find the joint where Euler-angle filtering does worst against the tangent-space filter."""
    sigma = 0.5
    euler, tangent = G.distance_id("butter6"), G.distance_id("tangent6")
    by = {}
    for r in rows:
        if r["sigma_deg"] == sigma and nodes[r["method"]] in (euler, tangent):
            by.setdefault((r["recording"], r["joint"]), {})[nodes[r["method"]]] = r["sum_dq"]
    ratio = {k: v[euler] / v[tangent] for k, v in by.items() if len(v) == 2}
    (rec, joint), worst = max(ratio.items(), key=lambda kv: kv[1])
    from mocapflow import io
    path = next(f for f in files if Path(f).stem == rec)
    motion = io.read(path).motion
    j = motion.skeleton.index(joint)
    q = motion.rotations[j, 1:513]
    seq = motion.skeleton.orders[j]
    noisy = A.add_euler_noise(q, sigma, seq, seed=0)
    euler = A.butterworth_euler(noisy, 6.0, motion.rate, seq)
    tangent = A.tangent_lowpass(noisy, 6.0, motion.rate)
    angles = A.baselines.unwrapped_euler_deg(q, seq)
    t = np.arange(q.shape[0]) / motion.rate
    A.plot_curves(t, {"Butterworth 6 Hz on Euler angles": 2 * np.rad2deg(A.distance(q, euler)),
                      "tangent-space low-pass 6 Hz": 2 * np.rad2deg(A.distance(q, tangent))},
                  exp.out / "euler_breaks.png", "time [s]", "rotation error [deg]",
                  f"{rec} / {joint} ({seq}), noise σ = {sigma}°", logy=True)
    middle = np.abs(angles[:, 1]).max()
    swing = max(np.ptp(angles[:, 0]), np.ptp(angles[:, 2]))
    why = (f"Its middle Euler angle reaches {middle:.0f}°, near gimbal lock (±90°), where the first and third "
           "angles swing fast and far while the rotation itself barely moves; a low-pass on those angles cuts "
           "the swings and bends the rotation." if middle > 60 else
           f"Its first or third Euler angle sweeps {swing:.0f}° (wrapping past ±180° before unwrapping), so "
           "the angles are far from the small, smooth signals a low-pass filter assumes.")
    return (f"The worst case over all joints at σ = {sigma}°: `{rec}` joint `{joint}` (order {seq}): Butterworth "
            f"on Euler angles ends {worst:.1f}× farther from the clean signal (sum_dq) than the same filter in "
            f"the tangent space. {why} ![Euler filtering breaks](euler_breaks.png)")


def _figure3(exp: Experiment, data: G.KneeData) -> None:
    from mocapflow import io
    motion = io.read(resolve(data.path)).motion
    j = motion.skeleton.index(data.joint)
    q = motion.rotations[j, data.first:data.first + data.frames]
    A.plot_euler({"original": q}, motion.rate, motion.skeleton.orders[j], exp.out / "figure3_data.png",
                 title=f"{Path(data.path).name} / {data.joint}, frames {data.first}–{data.first + data.frames - 1}",
                 start_s=data.first / motion.rate)


def _measurements(data: list[Path]) -> Path | None:
    """Where ACL's figures are: ``docs/measurements.md`` beside the first ``--data`` folder that has one
    (the shared layout: ``shared/data`` and ``shared/docs``), else where the first would be."""
    found = [d.parent / "docs" / "measurements.md" for d in data]
    return next((p for p in found if p.is_file()), found[0] if found else None)


def run_paper(out: str | Path = "out/paper", data: list[str | Path] | None = None, seeds: int = 20,
              executor: str = "threads", auto_seeds: int = 4, log: Callable[[str], None] = print,
              measurements: str | Path | None = None) -> Path:
    """Run every experiment and write the report; returns the path of ``report.md``.

    ``seeds``: noise seeds per Table 1 row; ``auto_seeds``: per case of the automatic-denoising
    section, whose cases run on processes unless ``executor`` is ``"inline"``; ``measurements``:
    the ``measurements.md`` with ACL's figures (default: ``../docs/measurements.md`` of a ``data``
    folder; the section says so when there is none).

    Parameters
    ----------
    out : str or pathlib.Path
        The report's folder (made if needed): ``report.md``, its CSV tables, figures and graphs.
    data : list of str or pathlib.Path, optional
        Folders of more recordings (``--data``, e.g. ``../shared/data``) that the report's sections use
        beside the bundled samples; ``None``: the bundled samples only.
    seeds : int
        Noise seeds per Table 1 row.
    executor : str
        The executor the graphs run on (``"inline"``, ``"threads"``, ``"processes"``).
    auto_seeds : int
        Noise seeds per case of the automatic-denoising section.
    log : callable
        Called with each progress line.
    measurements : str or pathlib.Path, optional
        The ``measurements.md`` with ACL's figures.

    Returns
    -------
    pathlib.Path
        ``report.md``.
    """
    exp = Experiment(Path(out), seeds, executor, [Path(d) for d in data or []], log)
    exp.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    primary, variant = G.PAPER_KNEE, KNEE_100HZ
    log(f"Experiments of the paper, results in {exp.out}/")
    acl = _measurements(exp.data) if measurements is None else Path(measurements)
    beside = "inline" if exp.executor == "inline" else "processes"   # the two sections run beside the graphs
    codec_finish = codec_curve.start(resolve(primary.path), acl, beside)
    auto_finish = auto_denoising.start(exp.data, seeds=auto_seeds, executor=beside, log=log)
    _figure3(exp, primary)
    t1_rows, t1_nodes = _table1(exp, primary, "cmu12_120hz", figure=True)
    t1_text, t1_stats = _table1_report(t1_rows, t1_nodes, primary, seeds)
    t1_stats.write(exp.out / "table1_cmu12_120hz.csv")
    t1b_rows, t1b_nodes = _table1(exp, variant, "cmu131_100hz", figure=False)
    t1b_text, t1b_stats = _table1_report(t1b_rows, t1b_nodes, variant, seeds)
    t1b_stats.write(exp.out / "table1_cmu131_100hz.csv")
    t2_rows, t2_nodes = _table2(exp, primary, "cmu12_120hz", figure=True)
    t2_text = _table2_report(t2_rows, t2_nodes, primary)
    t2b_text = _table2_report(*_table2(exp, variant, "cmu131_100hz", figure=False), variant)
    rd_text = _rate_distortion(exp, primary)
    ts_text = _threshold_sweep(exp, primary)
    aj_text, aj_rows, aj_nodes = _all_joints(exp)
    gimbal_text = _gimbal_case(exp, aj_rows, aj_nodes, _dataset_patterns(exp))
    codec_text = codec_finish(exp.out, log)
    auto_text = auto_finish(exp.out)
    elapsed = time.perf_counter() - t0
    report = exp.out / "report.md"
    with atomic_write(report) as fh:
        fh.write(_report(dict(
            primary=primary, variant=variant, seeds=seeds, elapsed=elapsed, t1_text=t1_text, t1_stats=t1_stats,
            t1b_text=t1b_text, t1b_stats=t1b_stats, t1_nodes=t1_nodes, t1b_nodes=t1b_nodes, t2_text=t2_text,
            t2b_text=t2b_text, rd_text=rd_text, codec_text=codec_text, ts_text=ts_text, aj_text=aj_text,
            gimbal_text=gimbal_text,
            why_text=_why_text(t1_stats, t1_nodes, t2_rows, t2_nodes)))
            + "\n## Automatic denoising\n\n" + auto_text + "\n")
    log(f"Done in {elapsed:.0f} s. Report: {report}")
    return report


def _verdicts(stats: Table, nodes: dict[str, str]) -> list[str]:
    lines, lifting = [], _lifting_denoisers()
    for sigma, *_ in PAPER_TABLE1:
        s = sorted(stats.where(sigma_deg=sigma), key=lambda r: r["sum_dq_mean"])
        best = s[0]
        lift = next(r for r in s if nodes[r["method"]] in lifting)
        noisy = next(r for r in s if nodes[r["method"]] == G.NOISY)
        lines.append(f"- σ = {sigma:g}°: **{best['method']}** wins (sum_dq {_num(best['sum_dq_mean'])} rad, "
                     f"{best['sum_dq_mean'] / noisy['sum_dq_mean']:.2f}× the noisy signal); the best lifting "
                     f"variant is *{lift['method']}* ({lift['sum_dq_mean'] / noisy['sum_dq_mean']:.2f}×).")
    return lines


def _why_text(t1_stats: Table, t1_nodes: dict[str, str], t2_rows: Table, t2_nodes: dict[str, str]) -> str:
    """The comparison with the paper's numbers, computed from ours."""
    ratios, d_eq10, gains = [], [], []
    for sigma, _, _, paper in PAPER_TABLE1:
        by = _by_node(t1_stats.where(sigma_deg=sigma), t1_nodes)
        hard, noisy = by[G.distance_id("hard")], by[G.NOISY]
        ratios.append(hard["sum_dq_mean"] / paper)
        d_eq10.append(hard["D_eq10_mean"])
        gains.append(1 - hard["sum_dq_mean"] / noisy["sum_dq_mean"])
    t2 = _by_node(t2_rows, t2_nodes)
    exact = [t2[G.compression_measures(drop)[0]]["sum_dq_exact"] for drop, _ in PAPER_TABLE2]
    paper2 = [p for _, p in PAPER_TABLE2]
    return (
        "The paper's recording (a 26-year-old man's left knee, 100 Hz, its own capture system) is not public, so "
        "ours are other walks: the values cannot match, and nothing here was tuned to match them. "
        f"Its Table 1 distances (1.6, 5.6, 13.3 rad) are on the scale of our *sum_dq*: ours for the paper's method "
        f"are {min(ratios):.1f}–{max(ratios):.1f}× theirs at every σ, while eq. 10 as printed gives "
        f"{_num(min(d_eq10))}–{_num(max(d_eq10))} rad² here, which is why we report both. A constant factor near "
        "2.5 is what a milder noise model would give (noise on one Euler angle instead of three independent ones "
        "halves sum_dq); the paper does not say more. Its Table 2 distances grow "
        f"{paper2[1] / paper2[0]:.0f}× and {paper2[2] / paper2[1]:.0f}× per removed level; our exact sum_dq grows "
        f"{exact[1] / exact[0]:.1f}× and {exact[2] / exact[1]:.1f}× (from {_num(exact[0])} rad), so the finest "
        "level of our walk holds relatively more of the signal than theirs; the growth depends on how smooth the "
        "recording is at each scale. The paper's thresholds (0.5° and 2°) are below the rotation angle of most "
        "noise details (three noisy Euler angles give details of several times σ), so eq. 8 with those "
        f"thresholds keeps almost all of the noise: the paper's method removes at most {max(gains):.1%} of the "
        "noisy signal's sum_dq here. The threshold sweep below shows which thresholds do work.")


def _report(v: dict) -> str:
    primary, variant = v["primary"], v["variant"]
    return "\n".join([
        "# The SQUAD quaternion lifting scheme on real recordings", "",
        "Produced by `mocapflow experiment paper` in "
        f"{v['elapsed']:.0f} s. Every number below comes from the graphs in `graphs/` (run them with "
        "`mocapflow run graphs/NAME.json`); every row measured is in the CSV files beside this report.", "",
        "Distances follow the paper's eqs. 9 and 10 with the conventions of `lifting.md`: "
        "d_q(a, b) = arccos|Re(a b⁻¹)| is half the rotation angle between two orientations (radians); "
        "**D_eq10** = (1/N) Σ d_q² (rad²) is eq. 10 as printed; **sum_dq** = Σ d_q over the 512 samples (rad) "
        "is the plain sum, whose magnitude fits the paper's tables much better. We never present one as the "
        "other.", "",
        "## Data", "",
        f"- Primary (as in section 2.3, a left knee during walking, 512 samples): {primary.describe()}, "
        "120 Hz. Frame 0 of the CMU conversions is a T-pose, hence frames 1–512. "
        "![Figure 3: the test data](figure3_data.png)",
        f"- 100 Hz variant (the paper's rate): {variant.describe()}.",
        "- Noise: white Gaussian noise of σ degrees added to each Euler angle of the joint in its own BVH "
        "channel order (ZYX for both files), converted back to quaternions (section 2.5).", "",
        "## Table 1: noise reduction", "",
        v["t1_text"], "", "![Figure 5a: denoising at σ = 2°, seed 0](figure5a_denoising.png)", "",
        "### Which method wins", "", *_verdicts(v["t1_stats"], v["t1_nodes"]), "",
        "### The same on the 100 Hz variant", "", v["t1b_text"], "", *_verdicts(v["t1b_stats"], v["t1b_nodes"]), "",
        "## Table 2: compression", "", v["t2_text"], "",
        "![Figure 5b: decompression after removing levels 6, 7, 8](figure5b_compression.png)", "",
        "### The same on the 100 Hz variant", "", v["t2b_text"], "",
        "## Why our numbers differ from the paper's", "", v["why_text"], "",
        "## Beyond the paper", "",
        "### Rate–distortion", "", v["rd_text"], "",
        "### Rate–distortion of the whole motion: the codec, the paper's drop-levels scheme and ACL", "",
        v["codec_text"], "",
        "### The best threshold per noise level", "", v["ts_text"], "",
        "### Every joint of every recording", "", v["aj_text"], "",
        "### Where Euler-angle filtering breaks", "", v["gimbal_text"], "",
    ]) + "\n"

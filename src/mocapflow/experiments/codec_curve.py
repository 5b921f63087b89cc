"""The report's whole-motion rate–distortion: the ``.mfc`` codec, the paper's drop-levels scheme and ACL.

:func:`measure` codes every joint of the report's primary clip two ways and measures, after
decoding and forward kinematics, the largest world-space distance of any joint or end site on
any frame (as % of the skeleton height, :func:`~mocapflow.io.codec.skeleton_height`):

- the codec, :func:`mocapflow.io.codec.encode_motion`, on the whole file at tolerances of
  :data:`SHARES` of the height, and at :data:`ACL_SHARE` resampled to 30 Hz (``Motion.resample``),
  as ACL was measured elsewhere (``measurements.md``, read by :func:`acl_figures`);
- the paper's scheme, :func:`mocapflow.analysis.compression.compress` with Table 2's levels
  dropped (:data:`~mocapflow.experiments.graphs.DROPS`), rotation vectors quantised to 0.01°,
  lzma, and the root translation as float32 through lzma, on frames 1–512 (the samples of
  Tables 1 and 2: frame 0 of the CMU files is a T-pose, whose jump to frame 1 no dropped level
  could hold).

:func:`write` draws the figure, writes the rows as CSV and returns the report's Markdown;
:func:`start` measures on a process of its own while the report's other sections run.
"""

from __future__ import annotations

import lzma
import os
import re
import time
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Callable

import numpy as np

from mocapflow.analysis import compression as C
from mocapflow.atomic import atomic_write
from mocapflow.data.motion import Motion
from mocapflow.data.table import Table
from mocapflow.experiments.graphs import DROPS
from mocapflow.experiments.markdown import table as md_table

__all__ = ["SHARES", "ACL_SHARE", "CODEC", "DROP", "ACL", "acl_figures", "measure", "start", "write"]

ACL_SHARE = 0.0005
"""The bound ACL was measured at (0.05 % of the height)."""
SHARES = (0.0001, ACL_SHARE, 0.002, 0.01)
"""The codec's tolerances as shares of the skeleton height (0.01 % to 1 %)."""
CODEC = "codec (.mfc v2)"
"""The ``scheme`` of the codec's rows."""
DROP = "lifting, levels dropped (paper)"
"""The ``scheme`` of the rows of the paper's drop-levels scheme."""
ACL = "ACL (measured elsewhere, measurements.md)"
"""The ``scheme`` of ACL's rows (figures read, not measured here)."""
FIRST, FRAMES = 1, 512
WHOLE = "whole file"
_ACL_ROW = re.compile(r"^\| (\S+) \| \d+ \| \d+ \| ([\d.]+) \| [\d.]+ \| \d+ \| ([\d.]+) \|", re.M)


def acl_figures(path: str | Path | None) -> dict[str, tuple[float, float]] | None:
    """ACL's bytes per joint per second per clip, ``{file name: (own rate, 30 Hz)}``, from the table
    of ``measurements.md`` at ``path``; ``None`` when there is no such file.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        ``measurements.md`` (``../shared/docs/measurements.md``); ``None``: none.

    Returns
    -------
    dict of str to tuple of (float, float), or None
    """
    if path is None or not Path(path).is_file():
        return None
    return {m[1]: (float(m[2]), float(m[3])) for m in _ACL_ROW.finditer(Path(path).read_text(encoding="utf-8"))}


def _row(scheme: str, clip: str, motion: Motion, nbytes: int, error: float | None, height: float,
         share: float | None = None, seconds: float | None = None, dropped: str | None = None) -> dict:
    duration = motion.n_frames / motion.rate
    return {"scheme": scheme, "clip": clip, "levels_dropped": dropped, "rate_hz": round(motion.rate, 3),
            "frames": motion.n_frames, "joints": motion.n_joints, "tolerance_pct": None if share is None else 100 * share,
            "bytes": nbytes, "bytes_per_joint_s": nbytes / motion.n_joints / duration,
            "max_error_pct": None if error is None else 100 * error / height, "encode_s": seconds}


def _codec(motion: Motion, share: float, height: float, clip: str) -> dict:
    from mocapflow.io.codec import decode_motion, encode_motion, max_world_error

    t0 = time.process_time()
    data = encode_motion(motion, tolerance=share * height)
    seconds = time.process_time() - t0
    return _row(CODEC, clip, motion, len(data), max_world_error(motion, decode_motion(data)), height,
                share, seconds)


def _drop_levels(motion: Motion, levels: str, height: float, clip: str) -> dict:
    from mocapflow.io.codec import max_world_error

    t0 = time.process_time()
    data = C.encode(C.compress(motion.rotations, drop_levels=[int(v) for v in levels.split(",")]),
                    precision_deg=0.01, codec="lzma")
    trans = {j: t.astype(np.float32) for j, t in motion.translations.items()}
    nbytes = len(data) + sum(len(lzma.compress(t.tobytes(), preset=9)) for t in trans.values())
    seconds = time.process_time() - t0
    back = Motion(motion.skeleton, C.decompress(data), motion.rate,
                  translations={j: t.astype(np.float64) for j, t in trans.items()})
    return _row(DROP, clip, motion, nbytes, max_world_error(motion, back), height, None, seconds, levels)


def measure(path: str | Path, acl: dict[str, tuple[float, float]] | None) -> Table:
    """Rows of every scheme on the clip at ``path`` (see the module's docstring), ACL's from ``acl``
    (:func:`acl_figures`) when it has the clip.

    Parameters
    ----------
    path : str or pathlib.Path
        A motion file (BVH, ASF/AMC).
    acl : dict or None
        ACL's figures, from :func:`acl_figures`.

    Returns
    -------
    Table
        One row per scheme and setting: ``scheme``, ``clip``, ``rate_hz``, ``tolerance_pct``, ``bytes``,
        ``bytes_per_joint_s``, ``max_error_pct`` (of the skeleton height), ``encode_s``...
    """
    from mocapflow import io
    from mocapflow.io.codec import skeleton_height

    whole = io.read(path).motion
    height = skeleton_height(whole.skeleton)
    part = whole.slice_frames(FIRST, FIRST + FRAMES)
    rows = [_codec(whole, s, height, WHOLE) for s in SHARES]
    rows += [_drop_levels(part, levels, height, f"frames {FIRST}–{FIRST + part.n_frames - 1}") for levels in DROPS]
    at30 = whole.resample(30.0) if whole.rate > 31.0 else whole
    if at30 is not whole:
        rows.append(_codec(at30, ACL_SHARE, height, WHOLE))
    figures = (acl or {}).get(Path(path).name)
    for m, bjs in zip((whole, at30), figures or ()):
        row = _row(ACL, WHOLE, m, round(bjs * m.n_joints * m.n_frames / m.rate), None, height, ACL_SHARE)
        rows.append({**row, "bytes_per_joint_s": bjs})  # as measured; the bytes are derived from it
    return Table(rows)


def _curve(r: dict) -> str:
    """The figure's curve a row belongs to: a scheme on a clip at a rate."""
    return f"{r['scheme']}, {r['clip']}, {r['rate_hz']:g} Hz"


_STYLE = {CODEC: dict(color="C0", marker="o"), DROP: dict(color="C1", marker="s"),
          ACL: dict(color="C3", marker="*", ms=14, ls="none")}


def _figure(rows: Table, path: Path) -> None:
    """Bytes per joint per second against the max world error, log–log: one line per :func:`_curve`
    (ACL's points at the bound they were measured within; 30 Hz points hollow)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    curves: dict[str, list[dict]] = {}
    for r in rows:
        curves.setdefault(_curve(r), []).append(r)
    rate = rows.rows[0]["rate_hz"]
    fig, ax = plt.subplots(figsize=(7, 5))
    for label, rs in curves.items():
        style = {"ms": 6, **_STYLE[rs[0]["scheme"]]}
        if rs[0]["rate_hz"] != rate:
            style["mfc"] = "none"
        if len(rs) == 1:
            style["ls"] = "none"
        ax.plot([r["tolerance_pct"] if r["max_error_pct"] is None else r["max_error_pct"] for r in rs],
                [r["bytes_per_joint_s"] for r in rs], label=label + (" (at the bound)" if rs[0]["scheme"] == ACL
                                                                      else ""), **style)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("max world error of any joint or end site [% of skeleton height]")
    ax.set_ylabel("bytes per joint per second [B/(joint·s)]")
    ax.set_title("Whole motion: bytes against world error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), fontsize=8)
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)


def _cell(x, fmt: str) -> str:
    return "–" if x is None else format(x, fmt)


def start(path: str | Path, measurements: str | Path | None,
          executor: str = "processes") -> Callable[..., str]:
    """Start measuring the clip at ``path`` (ACL's figures from ``measurements``, when there) on a
    process of its own, so that it runs beside the report's other sections (``"inline"``: here and now).

    Parameters
    ----------
    path : str or pathlib.Path
        The clip, a motion file.
    measurements : str or pathlib.Path, optional
        ``measurements.md``, for ACL's figures.
    executor : {"processes", "inline"}
        ``"processes"``: a process of its own; ``"inline"``: measured here, now.

    Returns
    -------
    callable
        ``finish(out, log=print)``, which waits for the rows, writes them into ``out``
        (:func:`write`) and returns the Markdown.
    """
    acl = acl_figures(measurements)
    if executor == "inline":
        job: Future = Future()
        job.set_result(_measured(path, acl))
    else:
        pool = ProcessPoolExecutor(max_workers=1, initializer=os.environ.__setitem__,
                                   initargs=("MOCAPFLOW_THREADS", "1"))
        job = pool.submit(_measured, path, acl)
        pool.shutdown(wait=False)  # the job submitted still runs; the worker exits after it

    def finish(out: Path, log: Callable[[str], None] = print) -> str:
        t0 = time.perf_counter()
        rows, cpu = job.result()
        text = write(out, rows, Path(path).name, measurements, acl is not None)
        log(f"  codec rate-distortion: {len(rows)} rows, {cpu:.1f} s CPU ({executor}), "
            f"{time.perf_counter() - t0:.1f} s waited and written")
        return text

    return finish


def _measured(path: str | Path, acl: dict[str, tuple[float, float]] | None) -> tuple[Table, float]:
    """:func:`measure`'s rows and the CPU seconds they took."""
    t0 = time.process_time()
    rows = measure(path, acl)
    return rows, time.process_time() - t0


def write(out: Path, rows: Table, name: str, source: str | Path | None, found: bool) -> str:
    """Write ``codec_rate_distortion.csv`` and ``.png`` into ``out``; return the Markdown.

    Parameters
    ----------
    out : pathlib.Path
        The report's folder.
    rows : Table
        The rows of :func:`measure`.
    name : str
        The clip's file name, for the text.
    source : str or pathlib.Path, optional
        Where ACL's figures were looked for.
    found : bool
        Whether that file was there.

    Returns
    -------
    str
        The report section's Markdown.
    """
    rows.write(out / "codec_rate_distortion.csv")
    _figure(rows, out / "codec_rate_distortion.png")
    table = [[r["scheme"] + (f", drop {r['levels_dropped']}" if r["levels_dropped"] else ""), r["clip"],
              f"{r['rate_hz']:g}", _cell(r["tolerance_pct"], ".3g"),
              ("≈ " if r["scheme"] == ACL else "") + str(r["bytes"]), f"{r['bytes_per_joint_s']:.1f}",
              _cell(r["max_error_pct"], ".4f") if r["scheme"] != ACL else f"≤ {r['tolerance_pct']:.3g}",
              _cell(r["encode_s"], ".2f")] for r in rows]
    whole = next(r for r in rows if r["clip"] == WHOLE)
    return "\n".join([
        f"Data: every joint ({whole['joints']}) of `{name}` ({whole['frames']} frames at {whole['rate_hz']:g} Hz). "
        "The codec (`mocapflow.io.encode_motion`) codes the whole file, as ACL was measured, and the same resampled "
        "to 30 Hz (`Motion.resample`); the paper's scheme codes frames 1–512, Table 2's samples (frame 0 is a "
        "T-pose, whose jump to frame 1 no dropped level could hold), its rotation vectors quantised to 0.01° "
        "through lzma and the root translation as float32 through lzma. The error is the largest distance of "
        "any joint or end site, after decoding and forward kinematics, on any frame. "
        "![whole-motion rate-distortion](codec_rate_distortion.png)", "",
        md_table(["scheme", "clip", "Hz", "tolerance [% of height]", "bytes", "B/(joint·s)",
             "max world error [% of height]", "encode [s CPU]"], table), "",
        _findings(rows, source, found)])


def _findings(rows: Table, source: str | Path | None, found: bool) -> str:
    """What the rows show, in words computed from them."""
    rate = rows.rows[0]["rate_hz"]
    codec = sorted((r for r in rows if r["scheme"] == CODEC and r["rate_hz"] == rate),
                   key=lambda r: r["max_error_pct"])
    drops = [r for r in rows if r["scheme"] == DROP]
    within = all(r["max_error_pct"] <= r["tolerance_pct"] for r in rows if r["scheme"] == CODEC)
    coarse = codec[-1]
    text = [f"The codec's measured error {'stays within' if within else 'EXCEEDS'} its tolerance at every point, "
            f"and its bytes fall from {codec[0]['bytes_per_joint_s']:.0f} B/(joint·s) at "
            f"{codec[0]['tolerance_pct']:.3g} % to {coarse['bytes_per_joint_s']:.0f} at {coarse['tolerance_pct']:.3g} %."]
    if coarse["max_error_pct"] < 0.97 * coarse["tolerance_pct"]:
        text.append(f"At {coarse['tolerance_pct']:.3g} % its error stays at {coarse['max_error_pct']:.2f} %: there "
                    "the 0.5° bound on every local rotation (`MAX_ANGLE_STEP`), not the world tolerance, sets the "
                    "steps, and the curve flattens.")
    for d in drops:
        finer = [c for c in codec if c["max_error_pct"] <= d["max_error_pct"]]
        best = min(finer, key=lambda c: c["bytes_per_joint_s"]) if finer else None
        levels = str(d["levels_dropped"])
        text.append(f"The paper's scheme with level{'s' if ',' in levels else ''} {levels} dropped reaches a max error "
                    f"of {d['max_error_pct']:.2f} % in {d['bytes_per_joint_s']:.0f} B/(joint·s)"
                    + (f"; the codec stays within {best['max_error_pct']:.2f} % in {best['bytes_per_joint_s']:.0f} "
                       f"B/(joint·s), {d['bytes_per_joint_s'] / best['bytes_per_joint_s']:.1f}× fewer." if best else
                       "; no codec point here is as coarse."))
    text.append("The paper's scheme bounds nothing (its error is whatever the dropped details held), and its bytes "
                "leave out the skeleton that the codec's stream carries.")
    own = {r["rate_hz"]: r for r in rows if r["scheme"] == CODEC and r["tolerance_pct"] == 100 * ACL_SHARE}
    acl = {r["rate_hz"]: r for r in rows if r["scheme"] == ACL}
    if acl:
        ratios = {hz: a["bytes_per_joint_s"] / own[hz]["bytes_per_joint_s"] for hz, a in acl.items()}
        met = [f"{hz:g} Hz" for hz, x in ratios.items() if x >= 2.0]
        missed = [f"{hz:g} Hz" for hz, x in ratios.items() if x < 2.0]
        text.append("ACL was built and measured elsewhere on the whole file at the same bound (every end site an "
                    "ACL bone, its precision searched until its error was within 0.05 % of the height; its whole "
                    f"buffer without names, read from `{source}`; its bytes here are derived from its B/(joint·s)), "
                    "drawn at the bound since its exact error is not recorded: "
                    + "; ".join(f"at {hz:g} Hz ACL takes {acl[hz]['bytes_per_joint_s']:.1f} B/(joint·s), the codec "
                                f"{own[hz]['bytes_per_joint_s']:.1f} ({x:.2f}× smaller)" for hz, x in ratios.items())
                    + ". The target of issue 28 (2× smaller than ACL) is "
                    + (f"met on this clip at {' and '.join(met)}" if met else "not met on this clip")
                    + (f" and missed at {' and '.join(missed)}" if met and missed else "") + "; `benchmarks/"
                    "bench_codec.py` gives the ratio on every bench clip.")
    elif found:
        text.append(f"`{source}` has no ACL figures for this clip: the codec is drawn alone.")
    else:
        where = (f"looked for at `{source}`" if source is not None
                 else "looked for beside the `--data` folders, of which none was given")
        text.append(f"ACL's measurements (`measurements.md`, {where}) are not on this machine: the codec is "
                    "drawn without them.")
    return " ".join(text)

"""Detected gait events against the events stored in real C3D files: the figures of docs/gait-events.md.

For every C3D file under ``--data`` that mocapflow reads and that stores foot
strikes or foot offs (the EVENT group), this detects the events from the markers
(markers, up axis and sacrum as :func:`mocapflow_gait.detect_from_markers` chooses
them), with the refined method and with Zeni's plain coordinate method, and
pairs each stored event with the nearest detected event of the same kind and foot
(:func:`mocapflow_gait.evaluation.compare`). It writes to ``--out``:

- ``gait-events.csv``: one row per file, method and stored event (stored time,
  the force plate's contact or release time when a plate confirms the event,
  detected time, error in frames and ms; empty detected time when missed) and
  one per extra event;
- ``gait-events-results.md``: the tables of ``docs/gait-events.md`` (per file,
  then per event);
- ``gait-events.png`` (or ``--figure``): detected against stored events, and the errors.

Run from the repository (this regenerates ``docs/gait-events.png``)::

    .venv/bin/python plugins/mocapflow-gait/evaluate_events.py --data ../shared/data \
        --out /tmp/gait-events --figure docs/gait-events.png

Any list of C3D files (or folders of them) can be measured the same way (refined
method): ``evaluate_events.py FILES... --out DIR`` writes ``public-walks.md`` (one
row per file: rate, stored events, mean absolute error in frames and ms, share
within 2 frames, misses, extras; and the total) and ``public-walks.csv`` (one row
per stored or extra event) and ``public-walks.png`` (or ``--public-figure``: the errors
per file). ``--manifest public_walks.csv --root DIR`` takes the
public files of ``docs/gait-events.md`` ("Public walks") from ``DIR/<repo>/<path>``,
with their source and manufacturer in the table.
"""

from __future__ import annotations

import argparse
import csv
import io as _io
import re
import warnings
from pathlib import Path

import numpy as np

from mocapflow import io
from mocapflow.atomic import atomic_path, atomic_write
from mocapflow.errors import MocapflowError
from mocapflow_gait import detect_from_markers
from mocapflow_gait.detect import METHODS
from mocapflow_gait.evaluation import Comparison, compare, compare_file, foot_events, recordings_with_foot_events
from mocapflow_gait.markersets import resolve_roles

TOLERANCE_FRAMES = 3.0
MEAN_MS = 20.0
#: The "within" column of the public walks (issue 26: at least 95 % of events within 2 frames).
WITHIN_FRAMES = 2.0
#: The detector variants measured on the public walks: (method, timed by the force plates, autocorrelated);
#: the first is the detector as offered.
VARIANTS = {"refined + plates + autocorrelation": ("refined", True, True), "refined + plates": ("refined", True, False),
            "refined": ("refined", False, False), "zeni": ("zeni", False, False)}
OFFERED = next(iter(VARIANTS))
#: What the cross-validation chooses among: the plates' threshold (N, :data:`mocapflow_gait.detect.PLATE_THRESHOLD_N`;
#: None: a share of each plate's largest load), the autocorrelation's half-width (s,
#: :data:`mocapflow_gait.detect.TEMPLATE_HALF_S`; None: no autocorrelation) and whether a foot without plate
#: events of its own takes the other foot's delay (:data:`mocapflow_gait.detect.OTHER_FOOT_DELAY`).
CV_CHOICES = tuple((threshold, half, other) for threshold in (None, 10.0, 15.0, 20.0, 25.0)
                   for half, other in ((None, False), *((h, o) for h in (0.05, 0.1, 0.15) for o in (False, True))))
#: Vertical force (in the channel's unit, N for the files here) above which a plate is loaded.
PLATE_THRESHOLD = 20.0
#: A stored event is "on a plate" when a plate is loaded or unloaded this close to it (s).
PLATE_WINDOW_S = 0.03


def plate_contacts(recording) -> dict[str, np.ndarray]:
    """Times (s) at which a force plate's vertical force rises above (``"Foot Strike"``) or
    falls below (``"Foot Off"``) :data:`PLATE_THRESHOLD` over its resting value, from analog
    channels named ``Fz1``, ``PF1Fz``, ``FP1_FZ``... (none when the file has no such channel)."""
    out = {"Foot Strike": [], "Foot Off": []}
    a = recording.analogs
    for k, label in enumerate(a.labels if a is not None else []):
        if not re.fullmatch(r"FZ\d+|PF\d+FZ|FP\d+FZ", re.sub(r"[^A-Z0-9]", "", label.upper())):
            continue
        fz = a.values[:, k] - np.median(a.values[: max(10, len(a.values) // 50), k])
        loaded = np.abs(fz) > PLATE_THRESHOLD
        change = np.flatnonzero(np.diff(loaded.astype(np.int8)))
        for i in change:
            out["Foot Strike" if loaded[i + 1] else "Foot Off"].append(a.start + (i + 1) / a.rate)
    return {k: np.array(sorted(v)) for k, v in out.items()}


def _on_plate(plates: dict, label: str, t: float) -> float | None:
    near = plates[label][np.abs(plates[label] - t) <= PLATE_WINDOW_S] if plates[label].size else []
    return float(near[np.argmin(np.abs(near - t))]) if len(near) else None


def evaluate(data: Path) -> list[dict]:
    """One entry per C3D file with stored foot events: its roles, up axis, rate and a
    :class:`Comparison` per method (or the error that stopped detection)."""
    out = []
    for name, rec in recordings_with_foot_events(data).items():
        m, stored = rec.markers, foot_events(rec.events)
        entry = {"file": name, "rate": m.rate, "up": m.up_axis,
                 "up_source": rec.metadata.get("up_axis_source", ""), "stored": stored, "results": {},
                 "plates": plate_contacts(rec)}
        try:
            entry["roles"] = resolve_roles(m)
            for method in METHODS:
                entry["results"][method] = compare(detect_from_markers(m, method=method), stored, m.rate)
        except MocapflowError as exc:
            seen = (np.isfinite(m.positions).all(axis=2) & (m.positions != 0).any(axis=2)).any()
            entry["error"] = str(exc) if seen else "no marker has a sample: every marker is (0, 0, 0) or NaN " \
                                                   "in every frame"
        out.append(entry)
    return out


def _fmt(x: float | None, digits: int = 1) -> str:
    return "" if x is None or not np.isfinite(x) else f"{x:+.{digits}f}" if digits else f"{x:.0f}"


def markdown(entries: list[dict]) -> str:
    """The per-file summary table and the per-event table (refined method)."""
    lines = ["| file | rate (Hz) | up | markers (sacrum; heels; toes) | method | stored | found within "
             f"{TOLERANCE_FRAMES:g} frames | missed | extra | mean abs error (frames / ms) | largest (frames) "
             "| mean signed (ms) | target met |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in entries:
        if "error" in e:
            lines.append(f"| `{e['file']}` | {e['rate']:g} | {e['up']} | — | — | {len(e['stored'])} | 0 | "
                         f"{len(e['stored'])} | — | — | — | — | no: {e['error'][:120]} |")
            continue
        r = e["roles"]
        roles = f"{r['sacrum']}; {r['left_heel']}, {r['right_heel']}; {r['left_toe']}, {r['right_toe']}"
        for method, c in e["results"].items():
            s = c.summary(TOLERANCE_FRAMES)
            lines.append(f"| `{e['file']}` | {e['rate']:g} | {e['up']} ({e['up_source']}) | {roles} | {method} | "
                         f"{s['stored']} | {s['found']} | {s['missed']} | {s['extra']} | "
                         f"{s['mean_abs_frames']:.2f} / {s['mean_abs_ms']:.1f} | {s['max_abs_frames']:.1f} | "
                         f"{s['mean_signed_ms']:+.1f} | {'yes' if c.meets(TOLERANCE_FRAMES, MEAN_MS) else 'no'} |")
    lines += ["", "Against the force plates themselves (stored events that a plate confirms; error = detected − "
              "plate time):", "", "| method | events | mean abs error (ms) | largest (frames) |", "|---|---|---|---|"]
    for method in METHODS:
        frames, ms = [], []
        for e in entries:
            for m in e.get("results", {}).get(method, Comparison(1.0)).matches:
                plate = _on_plate(e["plates"], m.label, m.stored)
                if plate is not None and m.detected is not None:
                    frames.append((m.detected - plate) * e["rate"])
                    ms.append(1000 * (m.detected - plate))
        if frames:
            lines.append(f"| {method} | {len(frames)} | {np.mean(np.abs(ms)):.1f} | {np.max(np.abs(frames)):.2f} |")
    lines += ["", "Per stored event (refined method; zeni in brackets), errors = detected − stored; "
              f"force plate: a plate loaded or unloaded within {1000 * PLATE_WINDOW_S:.0f} ms of the stored event:",
              "", "| file | event | side | stored (s) | force plate (s) | detected (s) | error (frames) | error (ms) |",
              "|---|---|---|---|---|---|---|---|"]
    for e in entries:
        if "error" in e:
            continue
        ref, zen = e["results"]["refined"], e["results"]["zeni"]
        for a, b in zip(ref.matches, zen.matches):
            fa = None if a.error_s is None else a.error_s * e["rate"]
            fb = None if b.error_s is None else b.error_s * e["rate"]
            ma = None if a.error_s is None else 1000 * a.error_s
            mb = None if b.error_s is None else 1000 * b.error_s
            det = "missed" if a.detected is None else f"{a.detected:.3f}"
            plate = _on_plate(e["plates"], a.label, a.stored)
            lines.append(f"| `{e['file']}` | {a.label} | {a.side} | {a.stored:.3f} | "
                         f"{'' if plate is None else f'{plate:.3f}'} | {det} | "
                         f"{_fmt(fa)} ({_fmt(fb) or 'missed'}) | {_fmt(ma)} ({_fmt(mb) or 'missed'}) |")
        for x in ref.extra:
            lines.append(f"| `{e['file']}` | extra {x.label} | {x.context} | — | — | {x.time:.3f} | — | — |")
    return "\n".join(lines) + "\n"


def rows(entries: list[dict]) -> list[dict]:
    """Flat rows for the CSV file."""
    out = []
    for e in entries:
        for method, c in e.get("results", {}).items():
            for m in c.matches:
                plate = _on_plate(e["plates"], m.label, m.stored)
                out.append({"file": e["file"], "rate_hz": e["rate"], "method": method, "event": m.label,
                            "side": m.side, "stored_s": f"{m.stored:.4f}",
                            "plate_s": "" if plate is None else f"{plate:.4f}",
                            "detected_s": "" if m.detected is None else f"{m.detected:.4f}",
                            "error_frames": "" if m.error_s is None else f"{m.error_s * e['rate']:.2f}",
                            "error_ms": "" if m.error_s is None else f"{1000 * m.error_s:.1f}"})
            for x in c.extra:
                out.append({"file": e["file"], "rate_hz": e["rate"], "method": method, "event": "extra " + x.label,
                            "side": x.context, "stored_s": "", "plate_s": "", "detected_s": f"{x.time:.4f}",
                            "error_frames": "",
                            "error_ms": ""})
    return out


def figure(entries: list[dict], path: Path) -> None:
    """Top: per file, stored events (ticks) and detected ones (dots) on the trial's time line.
    Bottom: detected minus stored (ms) per stored event, both methods, with the ±3-frame band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    good = [e for e in entries if "error" not in e]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 6.4), gridspec_kw={"height_ratios": [1, 1.2]})
    lanes = [(k, s) for k in ("Foot Strike", "Foot Off") for s in ("Left", "Right")]
    colours = {"Left": "tab:red", "Right": "tab:green"}
    yticks, ylabels = [], []
    for n, e in enumerate(good):
        base = n * (len(lanes) + 1.5)
        t0 = e["stored"].times.min() - 0.3
        ref, zen = e["results"]["refined"], e["results"]["zeni"]
        for j, (kind, side) in enumerate(lanes):
            y = base + j

            def times(c: Comparison, which: str) -> list[float]:
                return [getattr(m, which) - t0 for m in c.matches
                        if m.label == kind and m.side == side and getattr(m, which) is not None]

            top.plot(times(ref, "stored"), [y] * len(times(ref, "stored")), "|", color="k", ms=11, mew=1.5)
            top.plot(times(zen, "detected"), [y] * len(times(zen, "detected")), "x", color="0.55", ms=4)
            top.plot(times(ref, "detected"), [y] * len(times(ref, "detected")), "o", color=colours[side], ms=4,
                     mfc="none" if kind == "Foot Off" else colours[side])
            yticks.append(y)
            ylabels.append(f"{kind.split()[1].lower()} {side[0]}")
        top.text(0.005, base - 0.8, f"{e['file']} ({e['rate']:g} Hz)", fontsize=7, va="bottom",
                 transform=top.get_yaxis_transform())
    top.set_yticks(yticks, ylabels, fontsize=6)
    top.set_ylim(len(good) * (len(lanes) + 1.5) - 1.2, -1.6)
    top.set_xlabel("time from 0.3 s before the first stored event (s)", fontsize=8)
    top.set_title("stored events (black ticks), detected: refined (dots: strikes, rings: offs), zeni (grey x)",
                  fontsize=9)
    x = 0
    ticks, labels = [], []
    for e in good:
        rate = e["rate"]
        ref, zen = e["results"]["refined"], e["results"]["zeni"]
        xs = np.arange(x, x + len(ref.matches))
        bottom.fill_between([x - 0.5, x + len(ref.matches) - 0.5], -1000 * TOLERANCE_FRAMES / rate,
                            1000 * TOLERANCE_FRAMES / rate, color="0.9", lw=0)
        for method, c, style in (("zeni", zen, dict(color="0.55", marker="x", ls="none")),
                                 ("refined", ref, dict(color="tab:blue", marker="o", ls="none", ms=4))):
            err = [np.nan if m.error_s is None else 1000 * m.error_s for m in c.matches]
            bottom.plot(xs, err, label=method if x == 0 else None, **style)
        ticks.append(x + (len(ref.matches) - 1) / 2)
        labels.append(f"{Path(e['file']).stem}\n{rate:g} Hz")
        x += len(ref.matches) + 2
    bottom.axhline(0, color="k", lw=0.6)
    bottom.set_xticks(ticks, labels, fontsize=7)
    bottom.set_ylabel("detected − stored (ms)")
    bottom.set_title(f"error per stored event (grey band: ±{TOLERANCE_FRAMES:g} frames of the file)", fontsize=9)
    bottom.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)


def public_entries(files: list[Path], manifest: Path | None = None, root: Path | None = None) -> list[dict]:
    """One entry per file, from ``files`` (C3D files or folders searched for them) and the rows of
    ``manifest`` (name, manufacturer, repo, commit, path, note) found under ``root/<repo>/<path>``:
    a :class:`Comparison` per variant of :data:`VARIANTS` (or the error that stopped detection)."""
    todo: list[tuple[Path, dict]] = []
    for f in files:
        found = sorted(p for p in f.rglob("*") if p.suffix.lower() == ".c3d") if f.is_dir() else [f]
        todo += [(p, {"name": p.name}) for p in found]
    if manifest is not None:
        with open(manifest, newline="", encoding="utf-8") as fh:
            todo += [((root or Path(".")) / row["repo"] / row["path"], row) for row in csv.DictReader(fh)]
    out = []
    for path, row in todo:
        entry = dict(row, file=path)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                rec = io.read(path)
            entry["variants"] = {v: compare_file(rec, method, plates, autocorrelate=auto)
                                 for v, (method, plates, auto) in VARIANTS.items()}
            entry["result"] = entry["variants"][OFFERED]
            entry["recording"] = rec
            entry.setdefault("manufacturer", rec.metadata.get("manufacturer", ""))
        except MocapflowError as exc:
            entry["error"] = str(exc).split(". Its markers")[0]
        out.append(entry)
    return out


def public_markdown(entries: list[dict]) -> str:
    """The "Public walks" table: one row per file, then all files together."""
    lines = ["| file | source | manufacturer | rate (Hz) | events | mean abs error (frames / ms) | "
             f"within {WITHIN_FRAMES:g} frames | missed | extra |", "|---|---|---|---|---|---|---|---|---|"]
    frames, ms, stored, within, missed, extra = [], [], 0, 0, 0, 0
    for e in entries:
        source = (f"[{e['repo']}](https://github.com/{e['repo']}/blob/{e['commit']}/"
                  f"{e['path'].replace(' ', '%20')}) @ `{e['commit'][:7]}`") if e.get("repo") else str(e["file"])
        head = f"| `{e['name']}` | {source} | {e.get('manufacturer', '')} |"
        if "error" in e:
            lines.append(f"{head} — | — | — | — | — | — |  ({e['error'][:100]})")
            continue
        c = e["result"]
        s = c.summary(WITHIN_FRAMES)
        err = c.errors_frames()
        frames += list(np.abs(err))
        ms += list(np.abs(err) * 1000 / c.rate)
        stored, within, missed, extra = stored + s["stored"], within + s["found"], missed + s["missed"], \
            extra + s["extra"]
        lines.append(f"{head} {c.rate:g} | {s['stored']} | {s['mean_abs_frames']:.2f} / {s['mean_abs_ms']:.1f} | "
                     f"{100 * s['found'] / s['stored']:.0f} % | {s['missed']} | {s['extra']} |")
    if stored:
        lines.append(f"| **all {sum('result' in e for e in entries)} files** | | | | **{stored}** | "
                     f"**{np.mean(frames):.2f} / {np.mean(ms):.1f}** | **{100 * within / stored:.0f} %** | "
                     f"**{missed}** | **{extra}** |")
    lines += ["", "All files together, per variant of the detector (mean over the events found; within: share of "
              "the stored events):", "",
              f"| variant | events | mean abs error (frames / ms) | within {WITHIN_FRAMES:g} frames | missed | extra "
              "| mean signed error, strikes / offs (frames) |", "|---|---|---|---|---|---|---|"]
    for v in VARIANTS:
        cs = [e["variants"][v] for e in entries if "variants" in e]
        if not cs:
            continue
        err = np.concatenate([c.errors_frames() for c in cs])
        ms_ = np.concatenate([1000 * c.errors_frames() / c.rate for c in cs])
        sums = [c.summary(WITHIN_FRAMES) for c in cs]
        n = sum(s["stored"] for s in sums)

        def signed(kind: str) -> float:
            return float(np.mean([m.error_s * c.rate for c in cs for m in c.matches
                                  if m.label == kind and m.detected is not None]))

        lines.append(f"| {v} | {n} | {np.mean(np.abs(err)):.2f} / {np.mean(np.abs(ms_)):.1f} | "
                     f"{100 * sum(s['found'] for s in sums) / n:.0f} % | {sum(s['missed'] for s in sums)} | "
                     f"{sum(s['extra'] for s in sums)} | {signed('Foot Strike'):+.2f} / {signed('Foot Off'):+.2f} |")
    return "\n".join(lines) + "\n"


def _pooled(comparisons: list[Comparison]) -> tuple[float, float]:
    """Mean absolute error (frames, over the events found) and share of stored events within
    :data:`WITHIN_FRAMES`, all comparisons together."""
    err = np.abs(np.concatenate([c.errors_frames() for c in comparisons] or [np.zeros(0)]))
    if not err.size:
        return float("inf"), 0.0
    return float(np.mean(err)), float((err <= WITHIN_FRAMES + 1e-9).sum() / sum(len(c.matches) for c in comparisons))


def _choice(choice: tuple) -> str:
    """A choice of :data:`CV_CHOICES` in words."""
    threshold, half, other = choice
    words = [f"{threshold:g} N" if threshold is not None else "a share of the load",
             f"half-width {half:g} s" if half is not None else "no autocorrelation"]
    return ", ".join(words + (["other foot's delay"] if half is not None and other else []))


def _with_choice(choice: tuple, recording) -> Comparison:
    """:func:`compare_file` of ``recording`` with the detector's constants set to ``choice``."""
    from mocapflow_gait import detect

    names = ("PLATE_THRESHOLD_N", "TEMPLATE_HALF_S", "OTHER_FOOT_DELAY")
    kept = [getattr(detect, n) for n in names]
    threshold, half, other = choice
    try:
        for n, v in zip(names, (threshold, half if half is not None else kept[1], other)):
            setattr(detect, n, v)
        return compare_file(recording, autocorrelate=half is not None)
    finally:
        for n, v in zip(names, kept):
            setattr(detect, n, v)


def cross_validated(entries: list[dict]) -> str:
    """The public walks' figures with the detector's constants chosen without the file (or the
    manufacturer) it is measured on: for each held-out file (manufacturer), the choice of
    :data:`CV_CHOICES` with the smallest mean error on the others times the held-out events."""
    from mocapflow_gait import detect

    good = [e for e in entries if "recording" in e]
    results = {choice: [_with_choice(choice, e["recording"]) for e in good] for choice in CV_CHOICES}
    offered = (detect.PLATE_THRESHOLD_N, detect.TEMPLATE_HALF_S, detect.OTHER_FOOT_DELAY)
    lines = ["| evaluation | mean abs error (frames) | within 2 frames | choices made |", "|---|---|---|---|"]
    m, w = _pooled(results[offered])
    lines.append(f"| in-sample ({_choice(offered)}, as offered) | {m:.2f} | {100 * w:.0f} % | — |")
    for name, key in (("leave one file out", lambda e: str(e["file"])),
                      ("leave one manufacturer out", lambda e: e.get("manufacturer", "").split(" ")[0].rstrip("?"))):
        groups = sorted({key(e) for e in good})
        if len(groups) < 2:
            lines.append(f"| {name} | — | — | one group only |")
            continue
        held, chosen = [], []
        for g in groups:
            train = [i for i, e in enumerate(good) if key(e) != g]
            best = min(CV_CHOICES, key=lambda c: _pooled([results[c][i] for i in train])[0])
            chosen.append(_choice(best))
            held += [results[best][i] for i, e in enumerate(good) if key(e) == g]
        m, w = _pooled(held)
        counts = "; ".join(f"{c} ×{chosen.count(c)}" for c in sorted(set(chosen)))
        lines.append(f"| {name} ({len(groups)} folds) | {m:.2f} | {100 * w:.0f} % | {counts} |")
    return "\n".join(lines) + "\n"


def public_rows(entries: list[dict]) -> list[dict]:
    """Flat rows (one per stored or extra event) of the public walks, for the CSV file."""
    out = []
    for e in entries:
        c = e.get("result")
        for m in c.matches if c else []:
            out.append({"file": e["name"], "rate_hz": c.rate, "event": m.label, "side": m.side,
                        "stored_s": f"{m.stored:.4f}", "detected_s": "" if m.detected is None else f"{m.detected:.4f}",
                        "error_frames": "" if m.error_s is None else f"{m.error_s * c.rate:.2f}"})
        for x in c.extra if c else []:
            out.append({"file": e["name"], "rate_hz": c.rate, "event": "extra " + x.label, "side": x.context,
                        "stored_s": "", "detected_s": f"{x.time:.4f}", "error_frames": ""})
    return out


def public_figure(entries: list[dict], path: Path) -> None:
    """Detected minus stored (frames) per stored event of each public walk: as offered (the plates and
    autocorrelation; dots: strikes, rings: offs), from the markers alone (grey x); the grey band is
    ±:data:`WITHIN_FRAMES`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    good = [e for e in entries if "variants" in e]
    fig, ax = plt.subplots(figsize=(11, 4.4))
    ax.axhspan(-WITHIN_FRAMES, WITHIN_FRAMES, color="0.9", lw=0)
    for y, e in enumerate(good):
        for variant, style in (("refined", dict(marker="x", color="0.55", ms=4)),
                               (OFFERED, dict(marker="o", ms=4))):
            c = e["variants"][variant]
            for kind, fill in (("Foot Strike", "tab:blue"), ("Foot Off", "none")):
                err = [m.error_s * c.rate for m in c.matches if m.label == kind and m.detected is not None]
                extra = {} if variant == "refined" else dict(color="tab:blue", mfc=fill)
                ax.plot([y] * len(err), err, ls="none", **{**style, **extra})
            if variant == OFFERED and c.missed:
                ax.annotate(f"{len(c.missed)} missed", (y, -5.6), ha="center", fontsize=6, color="tab:red")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xticks(range(len(good)), [f"{e['name']} ({e['result'].rate:g} Hz)" for e in good], rotation=60,
                  ha="right", fontsize=6.5)
    ax.set_ylim(-6, 9)
    ax.set_ylabel("detected − stored (frames)")
    ax.set_title(f"public walks: with the force plates and autocorrelation (dots: strikes, rings: offs), "
                 f"markers alone (grey x); band ±{WITHIN_FRAMES:g} frames", fontsize=8.5)
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)


def _write_csv(path: Path, rows_: list[dict], fields: list[str]) -> None:
    buf = _io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows_)
    with atomic_write(path) as fh:
        fh.write(buf.getvalue())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("files", nargs="*", type=Path, help="C3D files or folders: the public-walks table")
    parser.add_argument("--data", type=Path, help="folder searched for *.c3d files: the tables of issue 13")
    parser.add_argument("--manifest", type=Path, help="CSV of public files (name, manufacturer, repo, commit, "
                                                      "path, note), read from ROOT/<repo>/<path>")
    parser.add_argument("--root", type=Path, help="folder holding the manifest's files")
    parser.add_argument("--out", type=Path, required=True, help="folder for the CSV, the tables and the figure")
    parser.add_argument("--figure", type=Path, help="where the figure goes (default: OUT/gait-events.png)")
    parser.add_argument("--public-figure", type=Path,
                        help="where the public walks' figure goes (default: OUT/public-walks.png)")
    parser.add_argument("--cross-validate", action="store_true",
                        help="also the public walks' figures with the detector's constants (CV_CHOICES) chosen "
                             "by leave-one-file-out and leave-one-manufacturer-out (OUT/public-walks-cv.md)")
    args = parser.parse_args(argv)
    if not (args.data or args.files or args.manifest):
        parser.error("give --data, --manifest or FILES")
    args.out.mkdir(parents=True, exist_ok=True)
    if args.files or args.manifest:
        public = public_entries(args.files, args.manifest, args.root)
        table = public_markdown(public)
        with atomic_write(args.out / "public-walks.md") as fh:
            fh.write(table)
        _write_csv(args.out / "public-walks.csv", public_rows(public),
                   ["file", "rate_hz", "event", "side", "stored_s", "detected_s", "error_frames"])
        public_figure(public, args.public_figure or args.out / "public-walks.png")
        print(table)
        if args.cross_validate:
            cv = cross_validated(public)
            with atomic_write(args.out / "public-walks-cv.md") as fh:
                fh.write(cv)
            print(cv)
    if not args.data:
        return 0
    entries = evaluate(args.data)
    table = markdown(entries)
    with atomic_write(args.out / "gait-events-results.md") as fh:
        fh.write(table)
    _write_csv(args.out / "gait-events.csv", rows(entries),
               ["file", "rate_hz", "method", "event", "side", "stored_s", "plate_s", "detected_s", "error_frames",
                "error_ms"])
    figure(entries, args.figure or args.out / "gait-events.png")
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

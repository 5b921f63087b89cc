"""The gait report of a session: ``report.html``, ``report.pdf``, ``cycles.csv``, ``spatiotemporal.csv``.

:func:`write_report` draws each figure once (matplotlib, no pyplot: the Agg renderer for
PNG, the PDF one for the pages) as an A4 page of the PDF (``PdfPages``, no browser) and
puts the same figure, cropped to below the page's header, as a base64 PNG into a
self-contained HTML page (CSS inline, no network):

- the kinematic panel (Pelvis, Hip, Knee, Ankle x sagittal, frontal, transverse): mean
  +/- SD per side, left red and right green, the reference as a grey band, the mean
  foot off of each side as a vertical line; the kinetic panel when the session has kinetics;
- the spatiotemporal table (mean +/- SD per side);
- the Gait Profile Score and the Movement Analysis Profile (GVS bars) against a reference;
- the events of every trial on a timeline (strikes and offs per side, stored filled,
  detected hollow);
- the excluded cycles with their reasons, and every warning.

The CSVs are the session's ``cycles`` and ``spatiotemporal`` tables as they are. Every
file is written atomically.
"""

from __future__ import annotations

import base64
import html
import io
import textwrap
import warnings
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mocapflow.atomic import atomic_path, atomic_write
from mocapflow_gait.reference import GaitScores, Reference, cycle_curves, gait_scores, kept_cycles
from mocapflow_gait.variables import GPS_VARIABLES, KINEMATIC_PANEL, KINETIC_PANEL, TITLES

__all__ = ["write_report"]

SIDE_COLOURS = {"L": "#d62728", "R": "#2ca02c"}
SIDE_NAMES = {"L": "Left", "R": "Right"}
REFERENCE_COLOUR = "#b0b0b0"
A4 = (8.27, 11.69)
EVENTS_PER_PAGE = 10
"""Trial timelines per PDF page."""
HTML_DPI = 100
"""Pixels per inch of the HTML's figures (an A4-wide figure: 827 pixels, shown at that size; 120 would take
30 % longer to draw)."""
STYLE = {"axes.titlesize": 8.5, "axes.titlepad": 3, "axes.titley": 1.0, "xtick.labelsize": 7, "ytick.labelsize": 7,
         "xtick.major.size": 2, "ytick.major.size": 2}
"""matplotlib settings while the report is drawn: the sizes of every axes' text and ticks set once (setting
them per axes walks its ticks), titles at a fixed height (else placed by measuring the tick labels)."""

PARAMETERS = [
    ("cadence", "Cadence"), ("walking_speed", "Walking speed"), ("stride_length", "Stride length"),
    ("step_length", "Step length"), ("step_width", "Step width"), ("stride_time", "Stride time"),
    ("step_time", "Step time"), ("stance", "Stance"), ("swing", "Swing"), ("single_support", "Single support"),
    ("double_support", "Double support"), ("foot_off", "Foot off"),
]


def _title(variable: str) -> str:
    return TITLES.get(variable, variable)


def _figure(size: tuple[float, float]):
    """A figure (inches) laid out by fixed margins: a layout engine (constrained, tight) draws each page
    once more to measure it."""
    from matplotlib.figure import Figure

    return Figure(figsize=size)


def _margins(fig, left: float, right: float, top: float, bottom: float) -> dict:
    """Subplot margins (inches) as figure fractions of ``fig`` (a figure or a subfigure)."""
    w, h = fig.bbox.width / fig.dpi, fig.bbox.height / fig.dpi
    return {"left": left / w, "right": 1 - right / w, "top": 1 - top / h, "bottom": bottom / h}


def _foot_off(session) -> dict[str, float]:
    """Mean foot off (% cycle) per side, from the summary."""
    rows = session.summary[session.summary["parameter"] == "foot_off"]
    return {r.side: float(r.mean) for r in rows.itertuples() if np.isfinite(r.mean)}


def _stats(curves: dict, variable: str, side: str) -> tuple[np.ndarray, np.ndarray, int] | None:
    wide = curves.get(variable)
    if wide is None:
        return None
    rows = wide[wide.index.get_level_values("side") == side].to_numpy(float)
    if not len(rows) or np.isnan(rows).all():
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(rows, axis=0)
        sd = np.nanstd(rows, axis=0, ddof=1) if len(rows) > 1 else np.zeros(rows.shape[1])
    return mean, sd, len(rows)


def _compact(panel):
    """A panel whose one-cell rows (a joint's power) join the row above as a fourth column."""
    out = []
    for title, row in panel:
        cells = [v for v in row if v]
        if out and len(cells) == 1 and row[0]:
            prev_title, prev = out[-1]
            out[-1] = (prev_title.split()[0], [*prev, row[0]])
        else:
            out.append((title, list(row)))
    return out


def _has_panel(curves: dict, panel) -> bool:
    return any(v in curves for _, row in panel for v in row if v)


def _place_labels(fig, ax, left: float) -> None:
    """Axis labels at fixed distances from the axes (``left`` inches, 0.22 below): matplotlib would
    otherwise measure every tick label of the figure to place them, at each drawing."""
    from matplotlib.transforms import ScaledTranslation

    ax.yaxis.set_label_coords(0, 0.5, ax.transAxes + ScaledTranslation(-left, 0, fig.dpi_scale_trans))
    ax.xaxis.set_label_coords(0.5, 0, ax.transAxes + ScaledTranslation(0, -0.22, fig.dpi_scale_trans))


def _draw_panel(fig, panel, curves: dict, units: dict, reference: Reference | None, foot_off: dict) -> None:
    """One axis per variable of ``panel`` (rows x 3 columns); empty cells stay blank."""
    from matplotlib.ticker import MaxNLocator, NullLocator

    columns = max(len(row) for _, row in panel)
    axes = fig.subplots(len(panel), columns, squeeze=False, gridspec_kw={
        **_margins(fig, 0.75, 0.12, 0.25, 0.75), "wspace": 0.5 if columns > 3 else 0.3, "hspace": 0.3})
    x = np.arange(101)
    for r, (row_title, row) in enumerate(panel):
        for c in range(columns):
            ax = axes[r, c]
            variable = row[c] if c < len(row) else None
            if not variable:
                ax.set_axis_off()
                continue
            ax.set_title(_title(variable))
            ax.axhline(0, color="#777777", lw=0.5, zorder=0)
            if reference is not None and variable in reference.mean:
                m, s = reference.mean[variable], reference.sd[variable]
                ax.fill_between(x, m - s, m + s, color=REFERENCE_COLOUR, alpha=0.45, lw=0, zorder=1)
            drawn = False
            for side in ("L", "R"):
                got = _stats(curves, variable, side)
                if got is None:
                    continue
                mean, sd, _ = got
                colour = SIDE_COLOURS[side]
                ax.fill_between(x, mean - sd, mean + sd, color=colour, alpha=0.18, lw=0, zorder=2)
                ax.plot(x, mean, color=colour, lw=1.3, zorder=3)
                drawn = True
            for side, pct in foot_off.items():
                ax.axvline(pct, color=SIDE_COLOURS.get(side, "k"), lw=0.8, ls="--", zorder=2)
            if not drawn:
                ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center",
                        fontsize=8, color="#888888")
            ax.set_xlim(0, 100)
            ax.yaxis.set_major_locator(MaxNLocator(4))
            if c == 0:
                ax.set_ylabel(f"{row_title}\n{units.get(variable, '')}", fontsize=8)
            elif units.get(variable) and units[variable] != units.get(row[0]):
                ax.set_ylabel(units[variable], fontsize=7, color="#555555")
            _place_labels(fig, ax, 0.42)
            if r == len(panel) - 1 or not any(row2[c] for _, row2 in panel[r + 1:] if c < len(row2)):
                ax.set_xticks(range(0, 101, 20))
                ax.set_xlabel("% gait cycle", fontsize=7.5)
            else:  # % cycle ticks on the lowest axis of a column only: fewer ticks to make and draw
                ax.xaxis.set_major_locator(NullLocator())
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Line2D([], [], color=SIDE_COLOURS["L"], lw=1.5, label="Left (mean \u00b1 SD)"),
               Line2D([], [], color=SIDE_COLOURS["R"], lw=1.5, label="Right (mean \u00b1 SD)"),
               Line2D([], [], color="#555555", lw=0.8, ls="--", label="Foot off (mean)")]
    if reference is not None:
        handles.append(Patch(color=REFERENCE_COLOUR, alpha=0.6, label="Reference (mean \u00b1 SD)"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 0.0))


def _draw_scores(fig, scores: GaitScores) -> None:
    """The Movement Analysis Profile: GVS per GPS variable, left and right, then the GPS bars."""
    ax = fig.subplots(gridspec_kw=_margins(fig, 0.75, 0.3, 0.45, 1.15))
    profile = scores.map
    labels = [_title(v) for v in GPS_VARIABLES] + ["GPS"]
    x = np.arange(len(labels), dtype=float)
    x[-1] += 0.6
    width = 0.38
    for k, side in enumerate(("L", "R")):
        if side not in profile:
            continue
        values = profile[side].to_numpy(float)
        bars = ax.bar(x + (k - 0.5) * width, np.nan_to_num(values), width, color=SIDE_COLOURS[side],
                      label=SIDE_NAMES[side])
        for bar, value in zip(bars, values):
            if np.isfinite(value):
                ax.text(bar.get_x() + bar.get_width() / 2, bar.get_height(), f"{value:.1f}", ha="center",
                        va="bottom", fontsize=6.5)
    overall = profile.loc["GPS", "overall"]
    if np.isfinite(overall):
        ax.bar(x[-1] + 1.0, overall, width, color="#555555", label="Overall")
        ax.text(x[-1] + 1.0, overall, f"{overall:.1f}", ha="center", va="bottom", fontsize=6.5)
        x = np.append(x, x[-1] + 1.0)
        labels.append("Overall")
    ax.set_xticks(x, labels, rotation=35, ha="right", fontsize=7.5)
    ax.set_ylabel("deg", fontsize=8)
    ax.grid(True, axis="y", color="#eeeeee", lw=0.5)
    ax.set_axisbelow(True)
    ax.set_title("Movement Analysis Profile: Gait Variable Scores and Gait Profile Score", fontsize=9)
    ax.legend(fontsize=7.5, frameon=False, loc="upper left")


_TRIAL_ROWS = 2.6
"""Rows of the events figure per trial: left, right and the gap above them with the trial's name."""


def _draw_events(fig, session, trials: list[str]) -> None:
    """The events of ``trials`` on one axis: a row per trial and side (strikes down, foot offs up; stored
    events filled above the row's line, detected hollow below it), each trial's times counted from its
    first event, whose time is given beside its name. One axis for all (not one per trial): a tenth of
    the artists to draw."""
    from matplotlib.ticker import MaxNLocator
    from matplotlib.transforms import blended_transform_factory

    ax = fig.subplots(gridspec_kw=_margins(fig, 0.75, 0.15, 0.15, 0.7))
    events = session.events
    marks: dict[tuple, tuple[list, list]] = {}
    span = 0.0
    for k, trial in enumerate(trials):
        rows = events[events["trial"] == trial]
        start = float(rows["time_s"].min()) if len(rows) else 0.0
        span = max(span, float(rows["time_s"].max()) - start if len(rows) else 0.0)
        top = -_TRIAL_ROWS * k
        ax.text(0.0, top + 0.55, f"{trial}" + (f"  (from {start:.2f} s)" if len(rows) else "  (no events)"),
                transform=blended_transform_factory(ax.transAxes, ax.transData), fontsize=7.5, va="center")
        for y, side in enumerate(("L", "R")):
            for kind in ("strike", "off"):
                for origin, filled in (("stored", True), ("detected", False)):
                    t = rows.loc[(rows["side"] == side) & (rows["event"] == kind) & (rows["origin"] == origin),
                                 "time_s"].to_numpy(float) - start
                    xs, ys = marks.setdefault((side, kind, filled), ([], []))
                    xs.extend(t)
                    ys.extend([top - y + (0.17 if filled else -0.17)] * len(t))
    for (side, kind, filled), (xs, ys) in marks.items():
        colour = SIDE_COLOURS[side]
        ax.plot(xs, ys, ls="", ms=5, marker="v" if kind == "strike" else "^", mfc=colour if filled else "none",
                mec=colour, mew=0.9, zorder=3)
    for k in range(1, len(trials)):
        ax.axhline(-_TRIAL_ROWS * k + 0.95, color="#dddddd", lw=0.6)
    ax.set_yticks([-_TRIAL_ROWS * k - y for k in range(len(trials)) for y in (0, 1)],
                  [SIDE_NAMES[s] for _ in trials for s in ("L", "R")], fontsize=7)
    ax.set_ylim(-_TRIAL_ROWS * max(len(trials), 1) + 1.1, 0.95)
    ax.set_xlim(-0.1, span + 0.1)
    ax.xaxis.set_major_locator(MaxNLocator(10))
    ax.grid(True, axis="x", color="#eeeeee", lw=0.5)
    ax.set_xlabel("time from the trial's first event (s)", fontsize=7.5)
    _place_labels(fig, ax, 0.5)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], ls="", marker="v", color="#444444", label="strike"),
               Line2D([], [], ls="", marker="^", color="#444444", label="foot off"),
               Line2D([], [], ls="", marker="o", color="#444444", label="stored (file), above"),
               Line2D([], [], ls="", marker="o", markerfacecolor="none", color="#444444", label="detected, below")]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=7.5, frameon=False, bbox_to_anchor=(0.5, 0.0))


def _spatiotemporal_rows(session) -> list[tuple[str, str, str, str]]:
    """(parameter, unit, left, right) with ``mean +/- SD (n)`` cells."""
    summary = session.summary
    known = dict(PARAMETERS)
    order = [p for p, _ in PARAMETERS] + [p for p in dict.fromkeys(summary["parameter"]) if p not in known]
    out = []
    for parameter in order:
        rows = summary[summary["parameter"] == parameter]
        if rows.empty:
            continue
        cells = {}
        for r in rows.itertuples():
            if r.n and np.isfinite(r.mean):
                sd = f" \u00b1 {r.sd:.2f}" if np.isfinite(r.sd) else ""
                cells[r.side] = f"{r.mean:.2f}{sd} ({int(r.n)})"
        unit = str(rows["unit"].iloc[0])
        out.append((known.get(parameter, parameter), unit, cells.get("L", "\u2013"), cells.get("R", "\u2013")))
    return out


def _cycle_counts(cycles: pd.DataFrame) -> dict[str, int]:
    keys = cycles[["trial", "side", "cycle"]].drop_duplicates()
    return {side: int((keys["side"] == side).sum()) for side in ("L", "R")}


class _Content:
    """What both renderings show, computed once."""

    def __init__(self, session, reference: Reference | None) -> None:
        self.session = session
        self.reference = reference
        cycles = kept_cycles(session)
        self.curves = cycle_curves(cycles)
        self.units = {str(k): str(v) for k, v in cycles.groupby("variable", sort=False)["unit"].first().items()}
        self.counts = _cycle_counts(cycles)
        found = _cycle_counts(session.spatiotemporal)
        with_curves = set(cycles["trial"].unique())
        no_curves = [t for t in session.trials if t not in with_curves]
        self.foot_off = _foot_off(session)
        self.kinetics = _has_panel(self.curves, KINETIC_PANEL)
        self.scores = gait_scores(session, reference) if reference is not None else None
        self.spatiotemporal = _spatiotemporal_rows(session)
        self.excluded = session.excluded
        self.warnings = list(session.warnings) + (self.scores.notes if self.scores else [])
        body_mass = getattr(session, "body_mass", None)
        self.facts = [
            ("Trials", f"{len(session.trials)}: {', '.join(session.trials)}"),
            ("Cycles", f"left {found['L']}, right {found['R']}; with curves left {self.counts['L']}, right "
                       f"{self.counts['R']}; excluded {len(session.excluded)}"),
            *([("No curves in", ", ".join(no_curves))] if no_curves else []),
            ("Body mass", f"{body_mass:.1f} kg" if body_mass else "not given (kinetics not normalised)"),
            ("Reference", f"{_count(len(reference.trials), 'trial')}, "
                          f"{_count(max(reference.n_cycles.values()), 'cycle')}, both sides "
                          f"({', '.join(reference.trials[:6])}{'...' if len(reference.trials) > 6 else ''})"
             if reference is not None else "none"),
            ("Created", datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC") + f" by mocapflow-gait {_version()}"),
        ]

    def panel(self, fig, panel) -> None:
        _draw_panel(fig, panel, self.curves, self.units, self.reference, self.foot_off)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _version() -> str:
    from mocapflow_gait import __version__

    return __version__


def _png(page: "_Page") -> str:
    """The part of ``page`` the HTML shows, as base64 PNG."""
    buf = io.BytesIO()
    page.fig.savefig(buf, format="png", dpi=HTML_DPI, bbox_inches=page.crop)
    return base64.b64encode(buf.getvalue()).decode("ascii")


_CSS = """
body{font-family:"Helvetica Neue",Arial,sans-serif;color:#222;max-width:1080px;margin:24px auto;padding:0 20px}
h1{font-size:22px;margin:0 0 4px}h2{font-size:16px;border-bottom:2px solid #444;padding-bottom:3px;margin-top:30px}
table{border-collapse:collapse;font-size:13px;margin:8px 0}
th,td{border:1px solid #ccc;padding:4px 9px;text-align:left}th{background:#f0f0f0}
td.num{text-align:right;font-variant-numeric:tabular-nums}
table.facts td:first-child{font-weight:bold;background:#f7f7f7;width:120px}
img{max-width:100%;height:auto;display:block}
.L{color:#d62728;font-weight:bold}.R{color:#2ca02c;font-weight:bold}
ul.warnings li{margin:2px 0;font-size:13px}.muted{color:#777;font-size:13px}
@media print{h2{page-break-before:always}h2.first{page-break-before:avoid}}
"""


def _table(header: list[str], rows: list[list[str]], numeric_from: int = 1, cls: str = "") -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    num = ' class="num"'
    body = "".join("<tr>" + "".join(
        f"<td{num if i >= numeric_from else ''}>{html.escape(str(c))}</td>" for i, c in enumerate(row))
        + "</tr>" for row in rows)
    return f"<table class=\"{cls}\"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _excluded_rows(excluded: pd.DataFrame) -> list[list[str]]:
    return [[str(r.trial), SIDE_NAMES.get(r.side, str(r.side)) if isinstance(r.side, str) else "both",
             "whole trial" if pd.isna(r.cycle) else str(int(r.cycle)), str(r.reason)] for r in excluded.itertuples()]


def _html(content: _Content, images: dict[str, list[str]]) -> str:
    """The HTML page; ``images`` maps a section (kinematics, kinetics, scores, events) to its base64 PNGs."""
    parts = [f"<h1>Gait analysis report</h1><p class=\"muted\">Left <span class=\"L\">red</span>, right "
             f"<span class=\"R\">green</span>; bands mean \u00b1 SD over cycles"
             f"{'; grey: the reference' if content.reference is not None else ''}.</p>",
             _table(["", ""], [list(f) for f in content.facts], numeric_from=9, cls="facts").replace(
                 "<thead><tr><th></th><th></th></tr></thead>", "")]

    def img(part: str, alt: str) -> str:
        return "".join(f"<img alt=\"{html.escape(alt)}\" src=\"data:image/png;base64,{b64}\">"
                       for b64 in images.get(part, []))

    sections = [("Kinematics", lambda: img("kinematics", "kinematic panel"))]
    if content.kinetics:
        sections.append(("Kinetics", lambda: img("kinetics", "kinetic panel")))
    sections.append(("Spatiotemporal parameters", lambda: _table(
        ["Parameter", "Unit", "Left mean \u00b1 SD (n)", "Right mean \u00b1 SD (n)"],
        [list(r) for r in content.spatiotemporal], numeric_from=2)))
    if content.scores is not None:
        sections.append(("Gait Profile Score", lambda: img("scores", "Movement Analysis Profile")
                         + _scores_table(content.scores)))
    sections.append(("Events", lambda: img("events", "events") + _events_table(content)))
    sections.append(("Excluded cycles", lambda: _table(["Trial", "Side", "Cycle", "Reason"],
                                                       _excluded_rows(content.excluded), numeric_from=9)
                     if len(content.excluded) else "<p class=\"muted\">None: every cycle found is in the report.</p>"))
    sections.append(("Warnings", lambda: "<ul class=\"warnings\">" + "".join(
        f"<li>{html.escape(w)}</li>" for w in content.warnings) + "</ul>" if content.warnings
        else "<p class=\"muted\">None.</p>"))
    first = ' class="first"'
    for k, (title, body) in enumerate(sections):
        parts.append(f"<h2{first if k == 0 else ''}>{html.escape(title)}</h2>{body()}")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Gait analysis report</title>"
            f"<style>{_CSS}</style></head><body>{''.join(parts)}</body></html>\n")


def _scores_table(scores: GaitScores) -> str:
    rows = [[_title(v) if v != "GPS" else "GPS", *(f"{x:.2f}" if np.isfinite(x) else "\u2013" for x in row)]
            for v, row in zip(scores.map.index, scores.map.to_numpy(float))]
    note = (f"<p class=\"muted\">No reference for: {html.escape(', '.join(scores.left_out))} (no score).</p>"
            if scores.left_out else "")
    return _table(["Variable", "Left (deg)", "Right (deg)", "Overall (deg)"], rows) + note


def _events_table(content: _Content) -> str:
    counts = content.session.events.groupby(["trial", "origin"]).size().unstack(fill_value=0)
    rows = [[t, *(str(int(counts.loc[t, o])) if t in counts.index and o in counts else "0"
                  for o in ("stored", "detected"))] for t in content.session.trials]
    return _table(["Trial", "Stored events", "Detected events"], rows)


def _text_pages(title: str, lines: list[str]):
    """Pages of wrapped text lines (excluded cycles, warnings), as many as they need."""
    wrapped = [w for line in lines for w in (textwrap.wrap(line, 110, subsequent_indent="    ") or [""])]
    per_page = 62
    for start in range(0, max(len(wrapped), 1), per_page):
        fig = _figure(A4)
        fig.text(0.07, 0.95, title + (" (continued)" if start else ""), fontsize=13, weight="bold")
        fig.text(0.07, 0.92, "\n".join(wrapped[start:start + per_page]), fontsize=7.5, va="top", family="monospace")
        yield fig


def _pdf_table(ax, header, rows, widths=None) -> None:
    ax.set_axis_off()
    if not rows:
        ax.text(0, 0.5, "none", fontsize=8, color="#777777")
        return
    table = ax.table(cellText=rows, colLabels=header, loc="upper center", cellLoc="left", colWidths=widths)
    table.auto_set_font_size(False)
    table.set_fontsize(7.5)
    table.scale(1, 1.25)
    for (r, _), cell in table.get_celld().items():
        cell.set_edgecolor("#cccccc")
        if r == 0:
            cell.set_facecolor("#f0f0f0")
            cell.set_text_props(weight="bold")


def _header(fig, subtitle: str) -> None:
    fig.text(0.02, 1 - 0.12 / (fig.bbox.height / fig.dpi), f"Gait analysis report \u2014 {subtitle}", fontsize=12,
             weight="bold", ha="left", va="top")


@dataclass
class _Page:
    """One page of the PDF. ``part`` names the HTML section that shows it too (None: the PDF only) and
    ``crop`` the part it shows there (a Bbox in inches: the page below its header)."""

    fig: Any
    part: str | None = None
    crop: Any = None


def _page(height: float, head: float):
    """An A4-wide page ``height`` inches high: a header band ``head`` inches high and the body below it.
    Returns ``(figure, header, body, crop)``, ``crop`` the body in inches."""
    from matplotlib.transforms import Bbox

    fig = _figure((A4[0], height))
    top, body = fig.subfigures(2, 1, height_ratios=[head, height - head])
    return fig, top, body, Bbox([[0, 0], [A4[0], height - head]])


def _pages(content: _Content):
    """The report's pages, each figure drawn once: kinematics, kinetics, the spatiotemporal table with
    the scores, the events, the excluded cycles and warnings."""
    fig, head, body, crop = _page(A4[1], 1.15)
    _header(head, "kinematics")
    head.text(0.02, 0.62, "\n".join(textwrap.shorten(f"{k}: {v}", 150, placeholder=" ...")
                                    for k, v in content.facts[:-1]), fontsize=7, va="top")
    content.panel(body, KINEMATIC_PANEL)
    yield _Page(fig, "kinematics", crop)
    if content.kinetics:
        fig, head, body, crop = _page(A4[1], 0.45)
        _header(head, "kinetics")
        content.panel(body, _compact(KINETIC_PANEL))
        yield _Page(fig, "kinetics", crop)
    fig, head, body, _ = _page(A4[1], 0.45)
    _header(head, "spatiotemporal parameters" + (" and Gait Profile Score" if content.scores else ""))
    top, bottom = body.subfigures(2, 1, height_ratios=[1, 0.8])
    _pdf_table(top.subplots(), ["Parameter", "Unit", "Left mean \u00b1 SD (n)", "Right mean \u00b1 SD (n)"],
               [list(r) for r in content.spatiotemporal], widths=[0.25, 0.15, 0.3, 0.3])
    if content.scores is not None:
        from matplotlib.transforms import Bbox

        _draw_scores(bottom, content.scores)
        yield _Page(fig, "scores", Bbox([[0, 0], [A4[0], (A4[1] - 0.45) * 0.8 / 1.8]]))
    else:
        yield _Page(fig)
    trials = list(content.session.trials)
    for start in range(0, max(len(trials), 1), EVENTS_PER_PAGE):
        chunk = trials[start:start + EVENTS_PER_PAGE]
        fig, head, body, crop = _page(1.45 + 0.85 * max(len(chunk), 1), 0.45)
        _header(head, "events" + (" (continued)" if start else ""))
        _draw_events(body, content.session, chunk)
        yield _Page(fig, "events", crop)
    lines = ["Excluded cycles:"] + ([f"  {t} \u00b7 {s} \u00b7 cycle {c}: {r}" for t, s, c, r in
                                     _excluded_rows(content.excluded)] or ["  none"])
    lines += ["", "Warnings:"] + ([f"  {w}" for w in content.warnings] or ["  none"])
    if content.scores is not None and content.scores.left_out:
        lines += ["", f"No reference for (no score): {', '.join(content.scores.left_out)}"]
    yield from (_Page(fig) for fig in _text_pages("Excluded cycles and warnings", lines))


def _pdf(pages: list[_Page], path: Path) -> None:
    from matplotlib.backends.backend_pdf import PdfPages

    with atomic_path(path) as tmp, PdfPages(tmp, metadata={"Title": "Gait analysis report",
                                                           "Creator": f"mocapflow-gait {_version()}"}) as pdf:
        for page in pages:
            pdf.savefig(page.fig)


def _csv(frame: pd.DataFrame, path: Path) -> None:
    with atomic_write(path, newline="") as fh:
        frame.to_csv(fh, index=False)


def write_report(session, out_dir: str | Path, reference: Reference | None = None) -> dict[str, Path]:
    """Write the report of ``session`` into ``out_dir`` (created if needed).

    Parameters
    ----------
    session : GaitSession
        From :func:`mocapflow_gait.session.analyse`.
    out_dir : str or Path
        The folder to write into.
    reference : Reference, optional
        The normal band drawn grey and scored against (GPS, GVS, MAP).

    Returns
    -------
    dict
        ``{"html", "pdf", "cycles", "spatiotemporal"}`` -> the paths written.
    """
    import matplotlib

    content = _Content(session, reference)
    with matplotlib.rc_context(STYLE):
        pages = list(_pages(content))
        images: dict[str, list[str]] = {}
        for page in pages:
            if page.part:
                images.setdefault(page.part, []).append(_png(page))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"html": out / "report.html", "pdf": out / "report.pdf", "cycles": out / "cycles.csv",
             "spatiotemporal": out / "spatiotemporal.csv"}
    with atomic_write(paths["html"]) as fh:
        fh.write(_html(content, images))
    with matplotlib.rc_context(STYLE):
        _pdf(pages, paths["pdf"])
    _csv(session.cycles, paths["cycles"])
    _csv(session.spatiotemporal, paths["spatiotemporal"])
    return paths

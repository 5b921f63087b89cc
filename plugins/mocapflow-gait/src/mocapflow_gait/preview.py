"""The workbench's preview of a gait session: what the cycles view (``web/cycles.js``) draws, and no more.

Instead of the long ``cycles`` table (101 rows per trial, side, cycle and variable) the server sends,
per variable and side, the mean and SD over the kept cycles, one mean curve per trial, the
reference's mean and SD (when the session has a reference), each side's mean foot off (% cycle), and
the events of every trial (stored and detected) for the timeline. Values are rounded to
:data:`DECIMALS` decimals; NaN becomes ``null``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from mocapflow_gait.reference import cycle_curves, kept_cycles
from mocapflow_gait.variables import KINEMATIC_PANEL, KINETIC_PANEL, TITLES

__all__ = ["cycles_preview", "DECIMALS", "KIND"]

KIND = "gait.cycles"
"""The preview's ``kind``: what the workbench's cycles view draws."""
DECIMALS = 3
"""Decimals the preview's values are rounded to (deg, N.mm/kg, W/kg, %)."""
_DEFAULT = "KneeAngles.sagittal"


def _listed(values) -> list:
    return [round(float(v), DECIMALS) if math.isfinite(v) else None for v in np.asarray(values, float)]


def _order(variables: list[str]) -> list[str]:
    """The variables in the panels' order (kinematics, then kinetics), the others after, by name."""
    panel = [v for _, row in (*KINEMATIC_PANEL, *KINETIC_PANEL) for v in row if v]
    return [v for v in panel if v in variables] + sorted(v for v in variables if v not in panel)


def cycles_preview(session) -> dict:
    """The cycles view's data of ``session`` (a :class:`~mocapflow_gait.model.GaitSession`).

    Parameters
    ----------
    session : GaitSession
        An analysed session.

    Returns
    -------
    dict
        ``{"kind": "gait.cycles", "trials", "variables": [{"name", "title", "unit", "sides": {side:
        {"mean", "sd", "n", "trials": {trial: curve}}}, "reference": {"mean", "sd"} or None}], "default",
        "foot_off": {side: percent}, "events": [{"trial", "side", "event", "time_s", "origin"}],
        "excluded", "warnings"}``; curves have 101 values, 0 to 100 % of the cycle.
    """
    cycles = kept_cycles(session)
    units = cycles.groupby("variable", sort=False)["unit"].first().to_dict() if len(cycles) else {}
    curves = cycle_curves(cycles) if len(cycles) else {}
    reference = session.reference
    out = []
    for name in _order(list(curves)):
        wide = curves[name]
        sides = {}
        for side in ("L", "R"):
            rows = wide[wide.index.get_level_values("side") == side]
            values = rows.to_numpy(float)
            if not len(values) or np.isnan(values).all():
                continue
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                mean = np.nanmean(values, axis=0)
                sd = np.nanstd(values, axis=0, ddof=1) if len(values) > 1 else np.zeros(values.shape[1])
                trials = {str(t): _listed(np.nanmean(g.to_numpy(float), axis=0))
                          for t, g in rows.groupby(level="trial", sort=False)}
            sides[side] = {"mean": _listed(mean), "sd": _listed(sd), "n": int(len(values)), "trials": trials}
        ref = None
        if reference is not None and name in reference.mean:
            ref = {"mean": _listed(reference.mean[name]), "sd": _listed(reference.sd[name])}
        out.append({"name": name, "title": TITLES.get(name, name), "unit": str(units.get(name, "")),
                    "sides": sides, "reference": ref})
    summary = session.summary
    foot_off = {r.side: round(float(r.mean), 2) for r in summary[summary["parameter"] == "foot_off"].itertuples()
                if math.isfinite(r.mean)}
    events = [{"trial": str(r.trial), "side": r.side, "event": r.event, "time_s": round(float(r.time_s), 4),
               "origin": r.origin} for r in session.events.itertuples()]
    excluded = [{"trial": str(r.trial), "side": r.side, "cycle": None if r.cycle != r.cycle else int(r.cycle),
                 "reason": r.reason} for r in session.excluded.itertuples()]
    names = [v["name"] for v in out]
    return {"kind": KIND, "trials": list(session.trials), "variables": out,
            "default": _DEFAULT if _DEFAULT in names else (names[0] if names else None),
            "foot_off": foot_off, "events": events, "excluded": excluded, "warnings": list(session.warnings),
            "reference": None if reference is None else (reference.path or "session")}

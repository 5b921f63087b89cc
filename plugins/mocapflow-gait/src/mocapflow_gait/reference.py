"""A normal reference band and the Gait Profile Score against it (Baker et al. 2009, Gait Posture 30:265).

:class:`Reference` holds, per curve variable and percent of the gait cycle (0..100, 101
samples), the mean and SD over the cycles of a folder of control trials, the two sides
pooled as normal bands are (each side's curve in its own cycle). It is saved as JSON.

:func:`gait_scores` compares a session with it:

- the **Gait Variable Score** (GVS) of a cycle and variable is the RMS difference, over
  the 101 samples (NaN samples left out), between the cycle's curve and the reference
  mean; a side's GVS is the mean over its cycles;
- the **Gait Profile Score** (GPS) of a side is the RMS of its GVS over
  :data:`~mocapflow_gait.variables.GPS_VARIABLES`; the overall GPS is the RMS of the GVS of
  both sides with the pelvic variables counted once, from the left side (Baker's 15
  variables; from the right when the left has none);
- the **Movement Analysis Profile** (MAP) is the table of GVS per GPS variable and side
  with the GPS as its last row.

Variables: GVS are given for every variable both the session and the reference have;
the session's variables the reference lacks are listed in ``GaitScores.left_out``. A
reference lacking one of the GPS variables the session has is a :class:`ParameterError`
(a GPS over other variables would not compare with published values); a GPS variable
the session itself lacks leaves the GPS over the others, said in ``GaitScores.notes``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from mocapflow.atomic import atomic_write
from mocapflow.errors import FormatError, ParameterError
from mocapflow_gait.variables import GPS_VARIABLES

__all__ = ["Reference", "GaitScores", "gait_scores", "kept_cycles", "cycle_curves", "N_SAMPLES"]

N_SAMPLES = 101
"""Samples per normalised cycle (0, 1, ... 100 % of the cycle)."""

FORMAT_ID = "mocapflow-gait.reference"
FORMAT_VERSION = 1


def kept_cycles(session) -> pd.DataFrame:
    """The session's ``cycles`` rows without those its ``excluded`` table lists (a cycle, or a whole trial).

    Parameters
    ----------
    session : GaitSession
        An analysed session (:func:`mocapflow_gait.session.analyse`).

    Returns
    -------
    pandas.DataFrame
    """
    cycles = session.cycles
    excluded = getattr(session, "excluded", None)
    if excluded is None or excluded.empty:
        return cycles
    whole = set(excluded.loc[excluded["cycle"].isna(), "trial"])
    one = excluded.loc[excluded["cycle"].notna(), ["trial", "side", "cycle"]].astype({"cycle": int})
    keys = set(map(tuple, one.to_numpy().tolist()))
    drop = cycles["trial"].isin(whole)
    if keys:
        idx = pd.MultiIndex.from_frame(cycles[["trial", "side", "cycle"]].astype({"cycle": int}))
        drop |= idx.isin(list(keys))
    return cycles.loc[~drop]


def cycle_curves(cycles: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """Per variable, a frame of curves: one row per (trial, side, cycle), 101 columns (percent).

    Parameters
    ----------
    cycles : pandas.DataFrame
        Cycle rows (:func:`kept_cycles`).

    Returns
    -------
    dict of str to pandas.DataFrame
    """
    if cycles.empty:
        return {}
    values = cycles.set_index(["variable", "trial", "side", "cycle", "percent"])["value"]
    wide = values[~values.index.duplicated()].unstack("percent")  # all variables at once: 7x pivot_table's speed
    return {str(v): wide.xs(v, level="variable").reindex(columns=range(N_SAMPLES))
            for v in dict.fromkeys(cycles["variable"])}


@dataclass
class Reference:
    """A normal band: mean and SD (deg, or the variable's unit) per variable at each percent of the cycle.

    Attributes
    ----------
    mean, sd : dict of str to ndarray
        Per variable, 101 values (NaN where no cycle had a value; SD NaN below 2 cycles).
    n_cycles : dict of str to int
        Cycles (of both sides) behind each variable.
    units : dict of str to str
    trials : list of str
        The control trials it was built from (those with curves).
    path : str
        The file it was loaded from ("" when built here); errors name it.
    """

    mean: dict[str, np.ndarray]
    sd: dict[str, np.ndarray]
    n_cycles: dict[str, int]
    units: dict[str, str]
    trials: list[str] = field(default_factory=list)
    path: str = ""

    @property
    def variables(self) -> list[str]:
        """The variables it has a band for, in its order."""
        return list(self.mean)

    @classmethod
    def from_session(cls, session) -> "Reference":
        """Mean and SD (ddof 1) over all kept cycles of both sides, per variable and percent.

        Parameters
        ----------
        session : GaitSession
            An analysed session (:func:`mocapflow_gait.session.analyse`).

        Returns
        -------
        Reference
        """
        cycles = kept_cycles(session)
        if cycles.empty:
            raise ParameterError("the session has no gait cycles to build a reference from")
        units = cycles.groupby("variable", sort=False)["unit"].first().to_dict()
        mean, sd, n = {}, {}, {}
        for variable, wide in cycle_curves(cycles).items():
            values = wide.to_numpy(float)
            counts = np.sum(~np.isnan(values), axis=0)
            with np.errstate(invalid="ignore", divide="ignore"):
                total = np.nansum(values, axis=0)
                m = np.where(counts > 0, total / np.maximum(counts, 1), np.nan)
                sq = np.nansum((values - m) ** 2, axis=0)
                s = np.where(counts > 1, np.sqrt(sq / np.maximum(counts - 1, 1)), np.nan)
            mean[variable], sd[variable], n[variable] = m, s, int(len(values))
        trials = [str(t) for t in dict.fromkeys(cycles["trial"])]
        return cls(mean, sd, n, {k: str(v) for k, v in units.items()}, trials)

    def to_dict(self) -> dict:
        """The JSON document :meth:`save` writes (values rounded to 1e-6, NaN as null)."""

        def listed(a: np.ndarray) -> list:
            return [None if not np.isfinite(x) else round(float(x), 6) for x in a]

        return {"format": FORMAT_ID, "version": FORMAT_VERSION, "samples": N_SAMPLES, "trials": self.trials,
                "variables": {v: {"unit": self.units.get(v, ""), "n_cycles": self.n_cycles[v],
                                  "mean": listed(self.mean[v]), "sd": listed(self.sd[v])} for v in self.mean}}

    def save(self, path: str | Path) -> Path:
        """Write the reference as JSON (atomically); returns the path.

        Parameters
        ----------
        path : str or pathlib.Path
            The file to write (``.json``).

        Returns
        -------
        pathlib.Path
        """
        with atomic_write(path) as fh:
            json.dump(self.to_dict(), fh, indent=1)
            fh.write("\n")
        return Path(path)

    @classmethod
    def load(cls, path: str | Path) -> "Reference":
        """Read a reference written by :meth:`save`; a :class:`FormatError` names what is wrong.

        Parameters
        ----------
        path : str or pathlib.Path
            A file written by :meth:`save`.

        Returns
        -------
        Reference

        Raises
        ------
        FormatError
            If it is not one.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise ParameterError(f"{path}: no such reference file") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise FormatError(f"cannot read the reference: {exc}", str(path)) from None
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise FormatError(f"not JSON: {exc.msg}", str(path), line=exc.lineno) from None
        if not isinstance(doc, dict) or doc.get("format") != FORMAT_ID:
            raise FormatError(f"not a gait reference (no \"format\": \"{FORMAT_ID}\")", str(path))
        if doc.get("version") != FORMAT_VERSION:
            raise FormatError(f"reference version {doc.get('version')!r} is not {FORMAT_VERSION}", str(path))
        variables = doc.get("variables")
        if not isinstance(variables, dict) or not variables:
            raise FormatError("the reference has no variables", str(path))
        mean, sd, n, units = {}, {}, {}, {}
        for name, entry in variables.items():
            try:
                m = np.array([np.nan if x is None else x for x in entry["mean"]], float)
                s = np.array([np.nan if x is None else x for x in entry["sd"]], float)
                count = int(entry["n_cycles"])
            except (KeyError, TypeError, ValueError) as exc:
                raise FormatError(f"variable {name!r}: bad entry ({type(exc).__name__}: {exc})", str(path)) from None
            if m.shape != (N_SAMPLES,) or s.shape != (N_SAMPLES,):
                raise FormatError(f"variable {name!r}: mean and sd need {N_SAMPLES} values each, got "
                                  f"{m.size} and {s.size}", str(path))
            mean[name], sd[name], n[name], units[name] = m, s, count, str(entry.get("unit", ""))
        return cls(mean, sd, n, units, [str(t) for t in doc.get("trials", [])], str(path))


@dataclass
class GaitScores:
    """GVS, GPS and MAP of a session against a reference (deg, or the variables' unit).

    Attributes
    ----------
    gvs : DataFrame
        ``side, variable, gvs, n_cycles, unit``: every variable the session and the reference share.
    gps : DataFrame
        ``side ("L", "R", "overall"), gps, n_variables``.
    map : DataFrame
        The Movement Analysis Profile: index the GPS variables then ``"GPS"``, columns ``L``, ``R``, ``overall``
        (overall only on the GPS row).
    left_out : list of str
        Session variables the reference lacks (no GVS).
    notes : list of str
        One line each: what the GPS could not include.
    """

    gvs: pd.DataFrame
    gps: pd.DataFrame
    map: pd.DataFrame
    left_out: list[str]
    notes: list[str]


def _rms(values) -> float:
    values = [v for v in values if np.isfinite(v)]
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else math.nan


def gait_scores(session, reference: Reference) -> GaitScores:
    """Gait Variable Scores, Gait Profile Score and Movement Analysis Profile of ``session`` against ``reference``.

    Parameters
    ----------
    session : GaitSession
        An analysed session (:func:`mocapflow_gait.session.analyse`).
    reference : Reference
        The normal band.

    Returns
    -------
    GaitScores
    """
    cycles = kept_cycles(session)
    if cycles.empty:
        raise ParameterError("the session has no gait cycles to score")
    present = list(dict.fromkeys(cycles["variable"]))
    shared = [v for v in present if v in reference.mean]
    left_out = [v for v in present if v not in reference.mean]
    where = f"{reference.path}: " if reference.path else ""
    if not shared:
        raise ParameterError(f"{where}the reference has none of the session's variables (it has "
                             f"{', '.join(reference.variables[:4])}...)")
    lacking = [v for v in GPS_VARIABLES if v in present and v not in reference.mean]
    if lacking:
        raise ParameterError(f"{where}the reference lacks GPS variable(s) {', '.join(lacking)}: build it from trials "
                             f"with the same variables")
    units = cycles.groupby("variable", sort=False)["unit"].first().to_dict()
    rows = []
    for variable, wide in cycle_curves(cycles[cycles["variable"].isin(shared)]).items():
        diff = wide.to_numpy(float) - reference.mean[variable][None, :]
        with np.errstate(invalid="ignore"):
            per_cycle = np.sqrt(np.nanmean(diff ** 2, axis=1)) if diff.size else np.array([])
        sides = wide.index.get_level_values("side").to_numpy()
        for side in ("L", "R"):
            vals = per_cycle[(sides == side) & np.isfinite(per_cycle)]
            if vals.size:
                rows.append({"side": side, "variable": variable, "gvs": float(vals.mean()),
                             "n_cycles": int(vals.size), "unit": str(units.get(variable, ""))})
    gvs = pd.DataFrame(rows, columns=["side", "variable", "gvs", "n_cycles", "unit"])
    by = {(r.side, r.variable): r.gvs for r in gvs.itertuples()}
    notes, gps_rows, table = [], [], {}
    for side in ("L", "R"):
        have = [v for v in GPS_VARIABLES if (side, v) in by]
        if not have:
            continue
        missing = [v for v in GPS_VARIABLES if (side, v) not in by]
        if missing:
            notes.append(f"GPS {side} over {len(have)} of {len(GPS_VARIABLES)} variables (no {', '.join(missing)})")
        gps_rows.append({"side": side, "gps": _rms(by[side, v] for v in have), "n_variables": len(have)})
        table[side] = {v: by.get((side, v), math.nan) for v in GPS_VARIABLES}
    pelvis_side = "L" if any(("L", v) in by for v in GPS_VARIABLES if v.startswith("Pelvis")) else "R"
    overall = [by[s, v] for s in ("L", "R") for v in GPS_VARIABLES
               if (s, v) in by and (not v.startswith("Pelvis") or s == pelvis_side)]
    if overall:
        gps_rows.append({"side": "overall", "gps": _rms(overall), "n_variables": len(overall)})
    gps = pd.DataFrame(gps_rows, columns=["side", "gps", "n_variables"])
    profile = pd.DataFrame(table, index=list(GPS_VARIABLES)).reindex(columns=["L", "R"])
    profile["overall"] = math.nan
    profile.loc["GPS"] = {r.side: r.gps for r in gps.itertuples()}
    return GaitScores(gvs, gps, profile, left_out, notes)

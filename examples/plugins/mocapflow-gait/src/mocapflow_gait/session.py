"""A session of walking trials analysed together: events, cycles, normalised curves, parameters.

:func:`analyse` reads each trial (a C3D; or a TRC with the OpenSim IK MOT of the same
stem beside it, ``walk1.mot`` or ``walk1_ik.mot``), takes its foot events (stored in
the file, detected from the markers, or both), cuts cycles (:mod:`mocapflow_gait.cycles`),
normalises every curve of :mod:`mocapflow_gait.variables` the file has to 101 samples
per cycle (moments and powers divided by the body mass, from the C3D parameter
``PROCESSING:Bodymass`` or ``body_mass=``), and computes the spatiotemporal parameters
of each cycle (:mod:`mocapflow_gait.spatiotemporal`). A trial that cannot be analysed
(unreadable, no events, no heel or sacrum marker for a step) is listed in ``excluded``
with a one-line warning, and the others go on.
"""

from __future__ import annotations

import glob
import html
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from mocapflow import io
from mocapflow.errors import MocapflowError, ParameterError
from mocapflow_gait.cycles import PERCENT, find_cycles, missing_strikes, normalise
from mocapflow_gait.detect import (FOOT_OFF, FOOT_STRIKE, detect_from_forces, detect_from_markers,
                                  progression_direction)
from mocapflow_gait.evaluation import foot_events
from mocapflow_gait.markersets import resolve_roles, role_positions
from mocapflow_gait.spatiotemporal import PARAMETERS, UNITS, cycle_parameters, to_metres
from mocapflow_gait.variables import opensim_variable, pig_variable

__all__ = ["GaitSession", "analyse", "EVENT_SOURCES"]

EVENT_SOURCES = ("auto", "stored", "detected", "both")
_SIDE = {"Left": "L", "Right": "R"}
_KIND = {FOOT_STRIKE: "strike", FOOT_OFF: "off"}
_KINETIC_UNITS = {"Nmm": "N.mm/kg", "N.mm": "N.mm/kg", "Nm": "N.m/kg", "N.m": "N.m/kg", "W": "W/kg"}

_COLUMNS = {
    "events": ["trial", "side", "event", "time_s", "origin"],
    "cycles": ["trial", "side", "cycle", "variable", "percent", "value", "unit"],
    "spatiotemporal": ["trial", "side", "cycle", "parameter", "value", "unit"],
    "summary": ["side", "parameter", "mean", "sd", "n", "unit"],
    "excluded": ["trial", "side", "cycle", "reason"],
}


@dataclass
class GaitSession:
    """The tables of an analysed session (pandas DataFrames, columns as in the gait contract)."""

    trials: list[str]
    events: pd.DataFrame
    cycles: pd.DataFrame
    spatiotemporal: pd.DataFrame
    summary: pd.DataFrame
    excluded: pd.DataFrame
    warnings: list[str] = field(default_factory=list)
    body_mass: float | None = None

    def to_pandas(self) -> dict[str, pd.DataFrame]:
        """The tables by name: events, cycles, spatiotemporal, summary, excluded."""
        return {k: getattr(self, k) for k in _COLUMNS}

    def __repr__(self) -> str:
        n = self.spatiotemporal.groupby(["trial", "side", "cycle"]).ngroups if len(self.spatiotemporal) else 0
        return (f"GaitSession({len(self.trials)} trials, {n} cycles, {len(self.excluded)} excluded, "
                f"{len(self.warnings)} warnings)")

    def _repr_html_(self) -> str:
        rows = []
        for (side, par), g in self.summary.groupby(["side", "parameter"], sort=False):
            r = g.iloc[0]
            rows.append((par, side, f"{r['mean']:.3g} ± {r['sd']:.2g}", int(r["n"]), r["unit"]))
        body = "".join(f"<tr><td>{html.escape(p)}</td><td>{s}</td><td>{v}</td><td>{n}</td><td>{html.escape(u)}"
                       "</td></tr>" for p, s, v, n, u in sorted(rows, key=lambda r: (PARAMETERS.index(r[0]), r[1])))
        warn = "".join(f"<li>{html.escape(w)}</li>" for w in self.warnings)
        return (f"<div><b>{html.escape(repr(self))}</b>: {html.escape(', '.join(self.trials))}"
                "<table><tr><th>parameter</th><th>side</th><th>mean ± SD</th><th>n</th><th>unit</th></tr>"
                f"{body}</table>" + (f"<ul>{warn}</ul>" if warn else "") + "</div>")


def _paths(trials) -> list[Path]:
    if isinstance(trials, (str, Path)):
        p = Path(trials)
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.suffix.lower() in (".c3d", ".trc"))
        elif p.exists():
            found = [p]
        else:
            found = sorted(Path(q) for q in glob.glob(str(trials)))
    else:
        found = [Path(q) for q in trials]
    return found


def _mot_beside(trc: Path) -> Path | None:
    for name in (trc.stem + ".mot", trc.stem + "_ik.mot"):
        if (trc.parent / name).exists():
            return trc.parent / name
    return None


def _force_events(grf, markers, name: str):
    """Events from the force plates of an OpenSim GRF MOT, each plate given to the foot whose heel
    is nearest its centre of pressure during contact (so no naming convention is assumed)."""
    up = markers.up_axis
    if up is None:
        raise ParameterError(f"{name}: the markers do not say which axis is up; cannot read the force plates")
    roles = resolve_roles(markers)
    heels = {"Left": role_positions(markers, roles["left_heel"]), "Right": role_positions(markers, roles["right_heel"])}
    scale = to_metres(markers.unit)
    vertical = {}
    for ch_name, ch in grf.channels.items():
        if not ch_name.endswith(f"ground_force_v{up}"):
            continue
        prefix = ch_name[: -len(f"ground_force_v{up}")]
        cop = np.stack([grf.channels[f"{prefix}ground_force_p{a}"].values for a in "xyz"], axis=1)
        t = ch.times
        on = np.asarray(ch.values) > 20.0
        dist = {}
        for side, h in heels.items():
            hx = np.stack([np.interp(t[on], markers.times, h[:, k]) for k in range(3)], axis=1) * scale
            d = np.linalg.norm((hx - cop[on])[:, [i for i in range(3) if "xyz"[i] != up]], axis=1)
            dist[side] = float(np.nanmedian(d)) if d.size else np.inf
        side = min(dist, key=dist.get)
        if side in vertical or not np.isfinite(dist[side]):
            raise ParameterError(f"{name}: the force plates do not give one plate per foot")
        vertical[side] = (t, np.asarray(ch.values, dtype=float))
    if len(vertical) < 2:
        raise ParameterError(f"{name}: the GRF file has no vertical force (ground_force_v{up}) for both feet")
    t = next(iter(vertical.values()))[0]
    return detect_from_forces(t, {side: np.interp(t, tt, f) for side, (tt, f) in vertical.items()})


def _body_mass(path: Path, rec) -> float | None:
    """``PROCESSING:Bodymass`` (kg) of a C3D (mocapflow's own parameter reader), None when absent or
    not positive."""
    if rec.format != "c3d":
        return None
    from mocapflow.io.c3d_parameters import MAX_SECTION_BYTES, PROCESSORS, find, read_section

    with open(path, "rb") as fh:
        head = fh.read(1)
        base = (head[0] - 1) * 512 if head else 0
        fh.seek(base)
        sec = fh.read(MAX_SECTION_BYTES) if head and head[0] >= 1 else b""
    if len(sec) < 4 or sec[3] not in PROCESSORS:
        return None
    try:
        entry = find(read_section(sec, PROCESSORS[sec[3]], str(path), base, len(sec) < MAX_SECTION_BYTES),
                     "PROCESSING", "Bodymass")
    except MocapflowError:
        return None
    if entry is None or entry.type == -1 or not entry.count:
        return None
    mass = float(np.asarray(entry.values).ravel()[0])
    return mass if mass > 0 else None


def _has_cycle(events) -> bool:
    """Whether some side has a strike, a foot off and another strike, in that order."""
    for side in ("Left", "Right"):
        strikes = np.sort(events.select(FOOT_STRIKE, side).times)
        offs = events.select(FOOT_OFF, side).times
        if any(((offs > a) & (offs < b)).any() for a, b in zip(strikes[:-1], strikes[1:])):
            return True
    return False


def _rows(events, name: str, origin: str) -> list[dict]:
    return [dict(trial=name, side=_SIDE[e.context], event=_KIND[e.label], time_s=float(e.time), origin=origin)
            for e in events]


def _trial_events(rec, markers, source: str, name: str, warn: list, grf=None) -> tuple[list[dict], str | None]:
    """Event rows of one trial and the origin to cut cycles from (None: no usable events).

    ``"auto"`` takes the stored events when they hold a cycle, else detects (and keeps both).
    Detected events come from the force plates of ``grf`` (an OpenSim GRF MOT) when given,
    else from the markers.
    """
    stored = foot_events(rec.events) if rec.events is not None else foot_events([])
    rows = _rows(stored, name, "stored") if source != "detected" else []
    detect = source in ("detected", "both") or (source == "auto" and not _has_cycle(stored))
    if source == "auto" and len(stored) and detect:
        warn.append(f"{name}: the stored events ({len(stored)}) hold no complete cycle; detected events used")
    if detect:
        if markers is None:
            raise ParameterError(f"{name}: no markers to detect events from")
        found = _force_events(grf, markers, name) if grf is not None else detect_from_markers(markers)
        rows += _rows(found, name, "detected")
    use = "stored" if source in ("stored", "both") or (source == "auto" and not detect) else "detected"
    if not any(r["origin"] == use and r["event"] == "strike" for r in rows):
        return rows, None
    return rows, use


_PER_KG_BELOW = {"Nmm": 6000.0, "N.mm": 6000.0, "Nm": 6.0, "N.m": 6.0, "W": 10.0}
"""Largest value (in the channel's unit) of a walking trial's kinetics already divided by body mass.
Vicon Nexus writes Plug-in Gait moments and powers per kg (about 1.5 N.m/kg and 4 W/kg at the ankle)
although POINT:MOMENT_UNITS says "Nmm" and POWER_UNITS "W"; a body's own (a 20 kg child at 0.5 N.m/kg:
10 N.m, 20 W) are well above these."""


def _per_kg_already(values: np.ndarray, unit: str) -> bool:
    """Whether a kinetic channel in ``unit`` holds values already per kg of body mass."""
    limit = _PER_KG_BELOW.get(unit.strip())
    finite = values[np.isfinite(values)]
    return limit is not None and finite.size > 0 and float(np.abs(finite).max()) < limit


def _curves(rec, mot, mass: float | None, name: str, warn: list) -> list[tuple[str, str, np.ndarray, np.ndarray,
                                                                             str, float]]:
    """``(side, variable, times, values, unit, rate)`` of every curve the trial has."""
    out, no_mass = [], []
    for ch_name, ch in (rec.channels or {}).items():
        hit = pig_variable(ch_name)
        if hit is None:
            continue
        side, base, comps = hit
        v = np.asarray(ch.values, dtype=float)
        unit = ch.unit or ""
        if not base.endswith("Angles"):
            if _per_kg_already(v, unit):  # Nexus writes PiG kinetics per kg under the plain unit
                unit = _KINETIC_UNITS.get(unit, f"{unit}/kg")
            elif mass is None:
                no_mass.append(ch_name)
                continue
            else:
                v, unit = v / mass, _KINETIC_UNITS.get(unit, f"{unit}/kg")
        for k, plane in comps:
            out.append((side, f"{base}.{plane}", ch.times, v[:, k], unit, ch.rate))
    if no_mass:
        warn.append(f"{name}: no body mass (PROCESSING:Bodymass, or body_mass=): {len(no_mass)} kinetic "
                    f"channels left out ({', '.join(no_mass[:3])}...)")
    if mot is not None:
        for ch_name, ch in mot.channels.items():
            for side, var, sign in opensim_variable(ch_name):
                out.append((side, var, ch.times, sign * np.asarray(ch.values, float), ch.unit or "", ch.rate))
    return out


def _geometry(markers, name: str, warn: list) -> dict | None:
    """Heels, directions of walking and across it, metres per unit and the span where the sacrum
    is seen; None (and a warning) without the markers. On a treadmill (the sacrum travels less than
    half the leg) the direction is that of the heels' swing relative to the sacrum."""
    if markers is None or not markers.up_axis:
        warn.append(f"{name}: no markers{'' if markers is None else ' with a known up axis'}: "
                    "no spatial parameters")
        return None
    try:
        pos = {r: role_positions(markers, e) for r, e in resolve_roles(markers).items()}
        fwd = progression_direction(pos["sacrum"], markers.up_axis, markers.times)
    except ParameterError as exc:
        warn.append(f"{name}: no spatial parameters: {str(exc).splitlines()[0][:200]}")
        return None
    up = "xyz".index(markers.up_axis)
    seen = np.isfinite(pos["sacrum"]).all(axis=1)
    travel = float(np.ptp(pos["sacrum"][seen] @ fwd))
    treadmill = not travel >= 0.5 * np.nanmedian(pos["sacrum"][:, up] - pos["left_heel"][:, up])
    if treadmill:
        rel = np.concatenate([pos[h] - pos["sacrum"] for h in ("left_heel", "right_heel")])
        fwd = progression_direction(rel, markers.up_axis)
        warn.append(f"{name}: the sacrum travels {travel * to_metres(markers.unit):.2f} m, less than half the "
                    "leg: a treadmill trial, no stride length, step length or walking speed")
    return dict(times=markers.times, forward=fwd, lateral=np.cross(np.eye(3)[up], fwd),
                scale=to_metres(markers.unit), treadmill=treadmill,
                root_span=(float(markers.times[seen][0]), float(markers.times[seen][-1])),
                heel={"L": pos["left_heel"], "R": pos["right_heel"]})


def _analyse_trial(path: Path, source: str, body_mass: float | None, warn: list, registry) -> dict:
    name = path.stem
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rec = io.read(path, registry=registry)
        mot = grf = None
        if path.suffix.lower() == ".trc":
            mp = _mot_beside(path)
            mot = io.read(mp, registry=registry) if mp is not None else None
            gp = path.parent / f"{path.stem}_grf.mot"
            grf = io.read(gp, registry=registry) if gp.exists() else None
            if mp is None:
                warn.append(f"{name}: no OpenSim MOT ({path.stem}.mot or {path.stem}_ik.mot) beside the TRC: "
                            "no curves")
    markers = rec.markers
    ev_rows, use = _trial_events(rec, markers, source, name, warn, grf)
    if use is None:
        raise ParameterError(f"{name}: no foot strikes ({'stored or detected' if source != 'stored' else 'stored'})")
    ev = pd.DataFrame(ev_rows, columns=_COLUMNS["events"])
    used = ev[ev.origin == use]
    times = lambda side, kind: np.sort(used[(used.side == side) & (used.event == kind)].time_s.to_numpy())  # noqa: E731

    geo = _geometry(markers, name, warn)
    mass = body_mass if body_mass is not None else _body_mass(path, rec)
    curves = _curves(rec, mot, mass, name, warn)
    strides = [d for s in "LR" for d in np.diff(times(s, "strike"))]
    stride = float(np.median(strides)) if strides else float("nan")
    # where strikes are due: between the stored events; where the sacrum is seen for detected ones
    span = (float(used.time_s.min()), float(used.time_s.max()))
    if use == "detected" and geo is not None:
        span = (geo["root_span"][0] + 0.1 * stride, geo["root_span"][1] - 0.1 * stride)
    cyc_rows, st_rows, ex_rows = [], [], []
    for side, other in (("L", "R"), ("R", "L")):
        strikes = times(side, "strike")
        for t in missing_strikes(strikes, stride, *span):
            warn.append(f"{name}: side {side}: no strike near {t:.2f} s where the cadence "
                        f"({120 / stride:.0f} steps/min) predicts one")
        kept, excluded = find_cycles(strikes, times(side, "off"))
        ex_rows += [dict(trial=name, side=side, cycle=k, reason=r) for k, _, r in excluded]
        for k, cyc in kept:
            for s2, var, t, v, unit, rate in curves:
                if s2 == side:
                    cyc_rows.append(pd.DataFrame({"trial": name, "side": side, "cycle": k, "variable": var,
                                                  "percent": PERCENT, "value": normalise(t, v, cyc, rate),
                                                  "unit": unit}))
            g = {} if geo is None else dict(times=geo["times"], heel=geo["heel"][side],
                                            other_heel=geo["heel"][other], forward=geo["forward"],
                                            lateral=geo["lateral"], scale=geo["scale"])
            pars = cycle_parameters(cyc.start, cyc.end, cyc.foot_off, times(other, "strike"),
                                    times(other, "off"), **g)
            if geo is not None and geo["treadmill"]:
                pars.update(stride_length=np.nan, walking_speed=np.nan, step_length=np.nan)
            st_rows += [dict(trial=name, side=side, cycle=k, parameter=p, value=v, unit=UNITS[p])
                        for p, v in pars.items()]
    if not st_rows:
        warn.append(f"{name}: left out: no complete gait cycle on either side")
        ex_rows.append(dict(trial=name, side=None, cycle=np.nan, reason="no complete gait cycle on either side"))
    return dict(events=ev, cycles=cyc_rows, spatiotemporal=st_rows, excluded=ex_rows, mass=mass)


def analyse(trials, *, events: str = "auto", body_mass: float | None = None, registry=None) -> GaitSession:
    """Analyse a session of walking trials.

    Parameters
    ----------
    trials : str, Path or list
        A folder (its ``.c3d`` and ``.trc`` files), a glob, or a list of paths.
    events : {"auto", "stored", "detected", "both"}
        ``"auto"``: the file's stored foot events, detected ones (kept beside them) when the
        stored ones hold no cycle; ``"stored"`` or ``"detected"`` only those;
        ``"both"`` keeps both in ``events`` and cuts cycles from the stored ones.
    body_mass : float, optional
        kg, for the kinetics of files without ``PROCESSING:Bodymass``.
    registry : mocapflow.registry.Registry, optional
        The registry whose formats read the files (the default one when None).

    Raises
    ------
    ParameterError
        When ``events`` is unknown, the session is empty, or no trial is usable.
    """
    if events not in EVENT_SOURCES:
        raise ParameterError(f"events must be one of {list(EVENT_SOURCES)}; got {events!r}")
    if body_mass is not None and not body_mass > 0:
        raise ParameterError(f"body_mass must be positive (kg); got {body_mass!r}")
    paths = _paths(trials)
    if not paths:
        raise ParameterError(f"gait session: no trial (C3D or TRC) in {trials!r}")
    warn: list[str] = []
    parts, names, masses = [], [], []
    ex_rows: list[dict] = []
    for path in paths:
        names.append(path.stem)
        try:
            part = _analyse_trial(path, events, body_mass, warn, registry)
        except (MocapflowError, OSError) as exc:
            reason = str(exc).splitlines()[0].removeprefix(f"{path.stem}: ")[:300]
            warn.append(f"{path.stem}: left out: {reason}")
            ex_rows.append(dict(trial=path.stem, side=None, cycle=np.nan, reason=reason))
            continue
        parts.append(part)
        ex_rows += part["excluded"]
        if part["mass"] is not None:
            masses.append(part["mass"])
    if len(set(masses)) > 1:
        warn.append(f"gait session: the trials' body masses differ ({', '.join(f'{m:g}' for m in masses)} kg): "
                    "each trial's kinetics use its own; body_mass is the first")
    if not any(p["spatiotemporal"] for p in parts):
        raise ParameterError("gait session: no usable trial: " + "; ".join(warn))
    ev = pd.concat([p["events"] for p in parts], ignore_index=True)
    cyc = [df for p in parts for df in p["cycles"]]
    cycles = pd.concat(cyc, ignore_index=True) if cyc else pd.DataFrame(columns=_COLUMNS["cycles"])
    st = pd.DataFrame([r for p in parts for r in p["spatiotemporal"]], columns=_COLUMNS["spatiotemporal"])
    summary = (st.groupby(["side", "parameter"], sort=False)
               .agg(mean=("value", "mean"), sd=("value", "std"), n=("value", "count"), unit=("unit", "first"))
               .reset_index()[_COLUMNS["summary"]])
    return GaitSession(trials=names, events=ev.sort_values(["trial", "time_s"], kind="stable", ignore_index=True),
                       cycles=cycles, spatiotemporal=st, summary=summary,
                       excluded=pd.DataFrame(ex_rows, columns=_COLUMNS["excluded"]), warnings=warn,
                       body_mass=masses[0] if masses else body_mass)

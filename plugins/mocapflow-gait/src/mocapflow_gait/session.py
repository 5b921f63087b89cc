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
import re
import warnings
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
from mocapflow_gait.model import COLUMNS as _COLUMNS
from mocapflow_gait.model import GaitSession, GaitTrial
from mocapflow_gait.spatiotemporal import UNITS, cycle_parameters, to_metres
from mocapflow_gait.variables import opensim_variable, pig_variable

__all__ = ["analyse", "analyse_trial", "trial_paths", "trial_events", "trial_cycles", "trial_curves", "assemble",
           "left_out", "EVENT_SOURCES"]

EVENT_SOURCES = ("auto", "stored", "detected", "both")
"""The choices of ``events``: which foot events cycles are cut at (:func:`analyse`)."""
_SIDE = {"Left": "L", "Right": "R"}
_KIND = {FOOT_STRIKE: "strike", FOOT_OFF: "off"}
_KINETIC_UNITS = {"Nmm": "N.mm/kg", "N.mm": "N.mm/kg", "Nm": "N.m/kg", "N.m": "N.m/kg", "W": "W/kg"}

def trial_paths(trials) -> list[Path]:
    """The trial files of a folder (its ``.c3d`` and ``.trc`` files, sorted), a glob, a file or a list of paths.

    Parameters
    ----------
    trials : str, os.PathLike or sequence of them
        A folder, a glob, a file, or a list of files.

    Returns
    -------
    list of pathlib.Path
    """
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
    """``PROCESSING:Bodymass`` (kg) of a C3D (mocapflow's own parameter reader), None when absent, not
    positive or the file is not local."""
    if rec.format != "c3d":
        return None
    from mocapflow.io.c3d_parameters import MAX_SECTION_BYTES, PROCESSORS, find, read_section

    try:
        with open(path, "rb") as fh:
            head = fh.read(1)
            base = (head[0] - 1) * 512 if head else 0
            fh.seek(base)
            sec = fh.read(MAX_SECTION_BYTES) if head and head[0] >= 1 else b""
    except OSError:  # not a local file (a dataset's URL): no body mass from it
        return None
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

    ``"auto"`` takes the stored events when they hold a cycle, else detects (and keeps both);
    ``"both"`` detects always and cuts from the stored events when they hold a cycle.
    Detected events come from the force plates of ``grf`` (an OpenSim GRF MOT) when given,
    else from the markers, timed by the trial's own force plates where a foot loads or unloads one and
    the other events of that foot by its pattern there (:func:`~mocapflow_gait.detect_from_markers` with
    ``analogs``).
    """
    stored = foot_events(rec.events) if rec.events is not None else foot_events([])
    rows = _rows(stored, name, "stored") if source != "detected" else []
    detect = source in ("detected", "both") or (source == "auto" and not _has_cycle(stored))
    if source == "auto" and len(stored) and detect:
        warn.append(f"{name}: the stored events ({len(stored)}) hold no complete cycle; detected events used")
    if detect:
        if markers is None:
            raise ParameterError(f"{name}: no markers to detect events from")
        found = (_force_events(grf, markers, name) if grf is not None
                 else detect_from_markers(markers, analogs=getattr(rec, "analogs", None)))
        rows += _rows(found, name, "detected")
    use = "stored" if source == "stored" or (source in ("auto", "both") and _has_cycle(stored)) else "detected"
    if source == "both" and use == "detected":
        held = f"the stored events ({len(stored)}) hold no complete cycle" if len(stored) else "no stored foot events"
        warn.append(f"{name}: {held}; cycles cut from the detected ones")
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


def _one_line(reason: str, name: str, limit: int = 300) -> str:
    """``reason``'s first line without ``name``; a longer one than ``limit`` keeps what is missing and drops the
    lists of marker labels tried and present (:func:`mocapflow_gait.markersets.resolve_roles`)."""
    line = str(reason).splitlines()[0].removeprefix(f"{name}: ")
    if len(line) > limit:
        line = re.sub(r" \(tried .*?\)(?=; |\. Its markers|$)", "", line).split(". Its markers:")[0]
    return line if len(line) <= limit else line[:limit - 3] + "..."


def left_out(trial: GaitTrial, reason: str) -> GaitTrial:
    """``trial`` marked as left out for ``reason`` (one line, without the trial's name).

    Parameters
    ----------
    trial : GaitTrial
        The trial.
    reason : str
        Why.

    Returns
    -------
    GaitTrial
    """
    reason = _one_line(reason, trial.name)
    trial.failed = reason
    trial.warnings.append(f"{trial.name}: left out: {reason}")
    trial.excluded.append(dict(trial=trial.name, side=None, cycle=np.nan, reason=reason))
    trial.recording, trial.extra = None, {}
    return trial


def trial_events(rec, events: str = "auto", registry=None) -> GaitTrial:
    """The foot events of one trial (a recording read from a C3D, or a TRC with its OpenSim MOT beside it).

    Parameters
    ----------
    rec : mocapflow.data.recording.Recording
        The trial; its ``metadata["path"]`` names the file (and the trial: the file's stem).
    events : {"auto", "stored", "detected", "both"}
        Which events to keep and cut cycles from (as :func:`analyse`'s ``events``).
    registry : mocapflow.registry.Registry, optional
        The registry that reads a TRC's MOT and GRF files.

    Returns
    -------
    GaitTrial
        With ``events`` and ``use``; left out (``failed``) when it has no usable foot strikes.
    """
    if events not in EVENT_SOURCES:
        raise ParameterError(f"events must be one of {list(EVENT_SOURCES)}; got {events!r}")
    path = Path(str(rec.metadata.get("path", "") or rec.metadata.get("name", "trial")))
    trial = GaitTrial(path.stem, str(path), recording=rec)
    try:
        if path.suffix.lower() == ".trc":
            mp = _mot_beside(path)
            gp = path.parent / f"{path.stem}_grf.mot"
            trial.extra = {"mot": io.read(mp, registry=registry) if mp is not None else None,
                           "grf": io.read(gp, registry=registry) if gp.exists() else None}
            if mp is None:
                trial.warnings.append(f"{trial.name}: no OpenSim MOT ({path.stem}.mot or {path.stem}_ik.mot) "
                                      "beside the TRC: no curves")
        trial.events, trial.use = _trial_events(rec, rec.markers, events, trial.name, trial.warnings,
                                                trial.extra.get("grf"))
        if trial.extra.get("grf") is None and any(r["origin"] == "detected" for r in trial.events):
            trial.markers = resolve_roles(rec.markers)  # what detect_from_markers took
    except (MocapflowError, OSError) as exc:
        return left_out(trial, str(exc))
    if trial.use is None:
        return left_out(trial, f"no foot strikes ({'stored or detected' if events != 'stored' else 'stored'})")
    return trial


def _times(trial: GaitTrial, side: str, kind: str) -> np.ndarray:
    return np.sort([r["time_s"] for r in trial.events
                    if r["origin"] == trial.use and r["side"] == side and r["event"] == kind])


def _stride(trial: GaitTrial) -> float:
    strides = [d for s in "LR" for d in np.diff(_times(trial, s, "strike"))]
    return float(np.median(strides)) if strides else float("nan")


def trial_cycles(trial: GaitTrial) -> GaitTrial:
    """Cut a trial's gait cycles (strike to strike per side, with a foot off inside:
    :func:`mocapflow_gait.cycles.find_cycles`), listing the excluded ones and warning where the
    cadence predicts a strike the events lack. A trial already left out passes unchanged.

    Parameters
    ----------
    trial : GaitTrial
        The trial.

    Returns
    -------
    GaitTrial
    """
    if trial.failed or trial.stage != "events":
        return trial
    try:
        geo = _geometry(trial.recording.markers, trial.name, [])
    except (MocapflowError, OSError) as exc:
        return left_out(trial, str(exc))
    stride = _stride(trial)
    used = [r["time_s"] for r in trial.events if r["origin"] == trial.use]
    # where strikes are due: between the stored events; where the sacrum is seen for detected ones
    span = (min(used), max(used))
    if trial.use == "detected" and geo is not None:
        span = (geo["root_span"][0] + 0.1 * stride, geo["root_span"][1] - 0.1 * stride)
    for side in ("L", "R"):
        strikes = _times(trial, side, "strike")
        for t in missing_strikes(strikes, stride, *span):
            trial.warnings.append(f"{trial.name}: side {side}: no strike near {t:.2f} s where the cadence "
                                  f"({120 / stride:.0f} steps/min) predicts one")
        kept, excluded = find_cycles(strikes, _times(trial, side, "off"))
        trial.excluded += [dict(trial=trial.name, side=side, cycle=k, reason=r) for k, _, r in excluded]
        trial.cycles[side] = kept
    trial.stage = "cycles"
    return trial


def trial_curves(trial: GaitTrial, body_mass: float | None = None) -> GaitTrial:
    """Normalise every curve of a trial's cycles to 101 samples (kinetics per kg of ``body_mass``, else
    of the C3D's ``PROCESSING:Bodymass``) and compute each cycle's spatiotemporal parameters; the
    recording is let go. A trial without cycles yet gets them cut first; one left out passes unchanged.

    Parameters
    ----------
    trial : GaitTrial
        The trial.
    body_mass : float, optional
        The subject's mass in kg; ``None`` for the file's.

    Returns
    -------
    GaitTrial
    """
    if trial.stage == "events":
        trial = trial_cycles(trial)
    if trial.failed or trial.stage != "cycles":
        return trial
    rec, name = trial.recording, trial.name
    try:
        geo = _geometry(rec.markers, name, trial.warnings)
        mass = body_mass if body_mass is not None else _body_mass(Path(trial.path), rec)
        curves = _curves(rec, trial.extra.get("mot"), mass, name, trial.warnings)
    except (MocapflowError, OSError) as exc:
        return left_out(trial, str(exc))
    for side, other in (("L", "R"), ("R", "L")):
        for k, cyc in trial.cycles.get(side, []):
            for s2, var, t, v, unit, rate in curves:
                if s2 == side:
                    trial.curves.append(pd.DataFrame({"trial": name, "side": side, "cycle": k, "variable": var,
                                                      "percent": PERCENT, "value": normalise(t, v, cyc, rate),
                                                      "unit": unit}))
            g = {} if geo is None else dict(times=geo["times"], heel=geo["heel"][side],
                                            other_heel=geo["heel"][other], forward=geo["forward"],
                                            lateral=geo["lateral"], scale=geo["scale"])
            pars = cycle_parameters(cyc.start, cyc.end, cyc.foot_off, _times(trial, other, "strike"),
                                    _times(trial, other, "off"), **g)
            if geo is not None and geo["treadmill"]:
                pars.update(stride_length=np.nan, walking_speed=np.nan, step_length=np.nan)
            trial.spatiotemporal += [dict(trial=name, side=side, cycle=k, parameter=p, value=v, unit=UNITS[p])
                                     for p, v in pars.items()]
    if not trial.spatiotemporal:
        trial.warnings.append(f"{name}: left out: no complete gait cycle on either side")
        trial.excluded.append(dict(trial=name, side=None, cycle=np.nan, reason="no complete gait cycle on either side"))
    trial.body_mass, trial.recording, trial.extra, trial.stage = mass, None, {}, "curves"
    return trial


def assemble(trials: list[GaitTrial], body_mass: float | None = None, reference=None) -> GaitSession:
    """A session's tables from its trials (each through :func:`trial_curves`): the per side mean, SD and
    count of every spatiotemporal parameter in ``summary``.

    Parameters
    ----------
    trials : list of GaitTrial
        In the session's order; those left out are listed in ``excluded``.
    body_mass : float, optional
        kg, reported when no trial has its own.
    reference : mocapflow_gait.reference.Reference, optional
        Kept as the session's ``reference``.

    Raises
    ------
    ParameterError
        When no trial has a complete cycle (the message gives every trial's warnings).
    """
    trials = [t if t.failed else trial_curves(t, body_mass) for t in trials]
    warn = [w for t in trials for w in t.warnings]
    masses = [t.body_mass for t in trials if not t.failed and t.body_mass is not None]
    if len(set(masses)) > 1:
        warn.append(f"gait session: the trials' body masses differ ({', '.join(f'{m:g}' for m in masses)} kg): "
                    "each trial's kinetics use its own; body_mass is the first")
    if not any(t.spatiotemporal for t in trials):
        raise ParameterError("gait session: no usable trial: " + "; ".join(warn))
    parts = [t for t in trials if not t.failed]
    ev = pd.DataFrame([r for t in parts for r in t.events], columns=_COLUMNS["events"])
    cyc = [df for t in parts for df in t.curves]
    cycles = pd.concat(cyc, ignore_index=True) if cyc else pd.DataFrame(columns=_COLUMNS["cycles"])
    st = pd.DataFrame([r for t in parts for r in t.spatiotemporal], columns=_COLUMNS["spatiotemporal"])
    summary = (st.groupby(["side", "parameter"], sort=False)
               .agg(mean=("value", "mean"), sd=("value", "std"), n=("value", "count"), unit=("unit", "first"))
               .reset_index()[_COLUMNS["summary"]])
    return GaitSession(trials=[t.name for t in trials],
                       events=ev.sort_values(["trial", "time_s"], kind="stable", ignore_index=True),
                       cycles=cycles, spatiotemporal=st, summary=summary,
                       excluded=pd.DataFrame([r for t in trials for r in t.excluded], columns=_COLUMNS["excluded"]),
                       warnings=warn, body_mass=masses[0] if masses else body_mass, reference=reference)


def analyse(trials, *, events: str = "auto", body_mass: float | None = None, registry=None,
            executor: str | None = None, workers: int | None = None) -> GaitSession:
    """Analyse a session of walking trials.

    Parameters
    ----------
    trials : str, Path or list
        A folder (its ``.c3d`` and ``.trc`` files), a glob, or a list of paths.
    events : {"auto", "stored", "detected", "both"}
        ``"auto"``: the file's stored foot events, detected ones (kept beside them) when the
        stored ones hold no cycle; ``"stored"`` or ``"detected"`` only those;
        ``"both"`` keeps both in ``events`` and cuts cycles from the stored ones (from the detected
        ones, with a warning, where the stored ones hold no cycle).
    body_mass : float, optional
        kg, for the kinetics of files without ``PROCESSING:Bodymass``.
    registry : mocapflow.registry.Registry, optional
        The registry whose formats read the files (the default one when None).
    executor : {"threads", "processes", "dask"}, optional
        Analyse the trials as the session's nodes on this executor of mocapflow's
        (:func:`mocapflow_gait.session_nodes.run_trials`); None: one after the other here.
    workers : int, optional
        The executor's threads or processes (default: one per CPU).

    Returns
    -------
    GaitSession
        Its tables as pandas DataFrames.

    Raises
    ------
    ParameterError
        When ``events`` is unknown, the session is empty, or no trial is usable.
    """
    if events not in EVENT_SOURCES:
        raise ParameterError(f"events must be one of {list(EVENT_SOURCES)}; got {events!r}")
    if body_mass is not None and not body_mass > 0:
        raise ParameterError(f"body_mass must be positive (kg); got {body_mass!r}")
    paths = trial_paths(trials)
    if not paths:
        raise ParameterError(f"gait session: no trial (C3D or TRC) in {trials!r}")
    if executor is not None:
        from mocapflow_gait.session_nodes import run_trials

        return assemble(run_trials(paths, events, body_mass, executor, workers, registry), body_mass)
    return assemble([analyse_trial(path, events, body_mass, registry) for path in paths], body_mass)


def analyse_trial(path: Path, events: str = "auto", body_mass: float | None = None, registry=None) -> GaitTrial:
    """One trial read and analysed here: :func:`trial_events` then :func:`trial_curves`.

    Parameters
    ----------
    path : Path
        The trial's file (C3D; TRC with its OpenSim MOT beside it).
    events : {"auto", "stored", "detected", "both"}
        As :func:`analyse`'s.
    body_mass : float, optional
        kg, for a file without ``PROCESSING:Bodymass``.
    registry : mocapflow.registry.Registry, optional
        The registry whose formats read the files.

    Returns
    -------
    GaitTrial
        With its curves; left out (with the reason) when the file cannot be read or analysed.
    """
    with warnings.catch_warnings():  # the readers' quirks: what matters for the session is in its warnings
        warnings.simplefilter("ignore")
        try:
            rec = io.read(path, registry=registry)
        except (MocapflowError, OSError) as exc:
            return left_out(GaitTrial(path.stem, str(path)), str(exc))
        rec.metadata.setdefault("path", str(path))
        return trial_curves(trial_events(rec, events, registry), body_mass)

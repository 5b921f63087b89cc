"""Detected gait events against the events a lab stored in its files.

:func:`foot_events` reads the foot strikes and foot offs out of a recording's
events whatever the lab called them (Vicon: ``"Foot Strike"``/``"Foot Off"`` with
context ``"Left"``/``"Right"``; Qualisys: ``"LHS"``, ``"RTO"``... with no context; Motion
Analysis Cortex: no label and ``"LHS"``, ``"RTO"``... as the context; also ``"Heel Strike"``,
``"Toe Off"``, ``"Left Foot Strike"``, ``"IC"``...).
:func:`compare` pairs each stored event with the nearest detected event of the
same kind and foot (one to one, nearest pairs first, within ``window_s``) and
reports the errors in seconds and frames, the stored events with no partner
(missed) and the detected events with no partner between the first and last
stored event (extra). :func:`recordings_with_foot_events` finds the files to
compare against; :func:`compare_file` runs the marker detector on one file and
compares.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mocapflow import io
from mocapflow.data.events import Event, Events
from mocapflow.data.recording import Recording
from mocapflow.errors import FormatError, ParameterError
from mocapflow_gait.detect import FOOT_OFF, FOOT_STRIKE, GaitEvents, detect_from_markers

__all__ = ["foot_events", "compare", "compare_file", "recordings_with_foot_events", "Comparison", "Match"]

_KINDS = {FOOT_STRIKE: ("foot strike", "heel strike", "initial contact", "foot contact", "hs", "fs", "ic", "fc",
                        "strike", "contact"),
          FOOT_OFF: ("foot off", "toe off", "final contact", "to", "fo", "toeoff", "off")}
_SIDES = {"Left": ("left", "l"), "Right": ("right", "r")}


def _kind_side(label: str, context: str) -> tuple[str, str] | None:
    if not label.strip():  # Cortex: EVENT:LABELS empty, the whole name in EVENT:CONTEXTS
        label, context = context, ""
    words = re.sub(r"[_\-.]", " ", label.strip().lower())
    words = re.sub(r"\s+", " ", words).strip()
    side = next((s for s, names in _SIDES.items() if context.strip().lower() in names), None)
    for s, names in _SIDES.items():
        for n in names:
            if len(n) > 1 and words.startswith(n + " "):  # "left foot strike"
                side, words = s, words[len(n) + 1:]
            elif len(n) == 1 and re.fullmatch(n + r" ?(hs|fs|ic|fc|to|fo)", words):  # "LHS", "R TO"
                side, words = s, words[1:].strip()
    kind = next((k for k, names in _KINDS.items() if words in names), None)
    return (kind, side) if kind and side else None


def foot_events(events: Events) -> GaitEvents:
    """The foot strikes and foot offs among ``events``, relabelled ``"Foot Strike"``/``"Foot Off"``
    with context ``"Left"``/``"Right"``; other events (``"General"``, unknown labels) are left out.

    Parameters
    ----------
    events : Events
        Events as a file stores them (``"LHS"``, ``"Foot Off"`` with a side, ``"RTO"`` as context...).

    Returns
    -------
    GaitEvents

    Examples
    --------
    >>> from mocapflow.data.events import Event
    >>> [(e.label, e.context) for e in foot_events(Events([Event(1.0, "LHS"), Event(1.2, "Foot Off", "Right"),
    ...                                                    Event(1.4, "", "RTO"), Event(1.5, "Event")]))]
    [('Foot Strike', 'Left'), ('Foot Off', 'Right'), ('Foot Off', 'Right')]
    """
    out = []
    for e in events:
        ks = _kind_side(e.label, e.context)
        if ks:
            out.append(Event(e.time, ks[0], ks[1], 1 if ks[0] == FOOT_STRIKE else 2))
    return GaitEvents(out)


@dataclass(frozen=True)
class Match:
    """One stored event and its detected partner (``detected`` None when missed); times in s."""

    label: str
    side: str
    stored: float
    detected: float | None

    @property
    def error_s(self) -> float | None:
        """Detected minus stored time (s); None when missed."""
        return None if self.detected is None else self.detected - self.stored


@dataclass
class Comparison:
    """Detected against stored events of one trial sampled at ``rate`` Hz."""

    rate: float
    matches: list[Match] = field(default_factory=list)
    extra: list[Event] = field(default_factory=list)
    #: Stored events outside the frames the markers were recorded in (not compared: nothing to detect from).
    outside: list[Event] = field(default_factory=list)

    @property
    def missed(self) -> list[Match]:
        """The stored events no detected event matched."""
        return [m for m in self.matches if m.detected is None]

    def errors_frames(self) -> np.ndarray:
        """Signed errors of the matched events, in frames of ``rate``."""
        return np.array([m.error_s * self.rate for m in self.matches if m.detected is not None])

    def summary(self, tolerance_frames: float = 3.0) -> dict:
        """Counts and errors: stored, found (within ``tolerance_frames``), missed, extra,
        mean and largest absolute error (frames and ms), mean signed error (ms).

        Parameters
        ----------
        tolerance_frames : float
            The largest error (frames) of an event counted as found.

        Returns
        -------
        dict
            ``stored``, ``found``, ``missed``, ``extra`` (counts), ``mean_abs_frames``, ``max_abs_frames``,
            ``mean_abs_ms`` and ``mean_signed_ms`` (NaN without a match).
        """
        err = self.errors_frames()
        ms = 1000.0 * err / self.rate
        return {"stored": len(self.matches),
                "found": int((np.abs(err) <= tolerance_frames + 1e-9).sum()),
                "missed": len(self.missed), "extra": len(self.extra),
                "mean_abs_frames": float(np.mean(np.abs(err))) if err.size else float("nan"),
                "max_abs_frames": float(np.max(np.abs(err))) if err.size else float("nan"),
                "mean_abs_ms": float(np.mean(np.abs(ms))) if ms.size else float("nan"),
                "mean_signed_ms": float(np.mean(ms)) if ms.size else float("nan")}

    def meets(self, tolerance_frames: float = 3.0, mean_ms: float = 20.0) -> bool:
        """Every stored event found within ``tolerance_frames``, mean absolute error at most
        ``mean_ms``, and no extra event inside the stored span.

        Parameters
        ----------
        tolerance_frames : float
            The largest error (frames) of an event counted as found.
        mean_ms : float
            The largest mean absolute error (ms).

        Returns
        -------
        bool
        """
        s = self.summary(tolerance_frames)
        return s["found"] == s["stored"] and s["mean_abs_ms"] <= mean_ms and not s["extra"]


def recordings_with_foot_events(root: str | Path) -> dict[str, Recording]:
    """The C3D files under ``root`` that mocapflow reads and that store foot events beside markers,
    keyed by their path relative to ``root`` (``"c3d/vicon_PiG_Motion3_FF.c3d"``), in sorted order.
    Files that do not read are left out: they are the C3D reader's business, not an evaluation's.

    Parameters
    ----------
    root : str or pathlib.Path
        A folder, searched recursively (``../shared/data``).

    Returns
    -------
    dict of str to Recording
    """
    root = Path(root)
    out = {}
    for path in sorted(root.rglob("*")):
        if path.suffix.lower() != ".c3d":
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                rec = io.read(path)
        except FormatError:
            continue
        if len(foot_events(rec.events)) and rec.markers is not None:
            out[path.relative_to(root).as_posix()] = rec
    return out


def compare(detected: Events, stored: Events, rate: float, window_s: float = 0.25) -> Comparison:
    """Pair stored foot events with detected ones (module docstring).

    Parameters
    ----------
    detected, stored : Events
        Foot events (``stored`` may use any naming :func:`foot_events` knows).
    rate : float
        Frame rate (Hz) the errors in frames refer to.
    window_s : float
        Largest distance (s) at which a detected event can stand for a stored one.
    """
    det, ref = foot_events(detected), foot_events(stored)
    matches: list[Match] = []
    used: set[int] = set()
    for kind in (FOOT_STRIKE, FOOT_OFF):
        for side in ("Left", "Right"):
            r = [e for e in ref if e.label == kind and e.context == side]
            d = [(k, e) for k, e in enumerate(det) if e.label == kind and e.context == side]
            pairs = sorted((abs(a.time - b.time), i, k) for i, a in enumerate(r) for k, b in d
                           if abs(a.time - b.time) <= window_s)
            partner: dict[int, int] = {}
            for _, i, k in pairs:
                if i not in partner and k not in used:
                    partner[i] = k
                    used.add(k)
            matches += [Match(kind, side, a.time, det[partner[i]].time if i in partner else None)
                        for i, a in enumerate(r)]
    matches.sort(key=lambda m: m.stored)
    extra = []
    if len(ref):
        lo, hi = ref.times.min(), ref.times.max()
        extra = [e for k, e in enumerate(det) if k not in used and lo <= e.time <= hi]
    return Comparison(float(rate), matches, extra)


def compare_file(path: str | Path | Recording, method: str = "refined", plates: bool = True,
                 window_s: float = 0.25, autocorrelate: bool = True) -> Comparison:
    """Events detected from the markers of one C3D file (roles and up axis chosen from the file),
    timed by its force plates where a foot loads or unloads one, against the foot events it stores.
    Stored events before the first or after the last frame of the markers are set aside
    (``Comparison.outside``): a file cut after its events were set holds nothing to detect them from.

    Parameters
    ----------
    path : str, Path or Recording
        The file, or a recording already read.
    method : {"refined", "zeni"}
        The detector's method (:func:`mocapflow_gait.detect_from_markers`).
    plates : bool
        Whether events near a plate's loading or unloading take its time
        (:func:`mocapflow_gait.detect.snap_to_plates`).
    window_s : float
        Largest distance (s) between paired events (:func:`compare`).
    autocorrelate : bool
        With ``plates``: whether the events off the plates are timed by the trial's plate events
        (:func:`mocapflow_gait.detect_from_markers`).

    Raises
    ------
    ParameterError
        When the file stores no foot event or has no markers, or when detection fails
        (no marker for a role, unknown up axis, no travel).
    """
    if isinstance(path, Recording):
        rec = path
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rec = io.read(path)
    stored = foot_events(rec.events)
    if not len(stored) or rec.markers is None:
        raise ParameterError(f"{path}: {'no markers' if rec.markers is None else 'no stored foot event'} "
                             "to compare with")
    times = rec.markers.times
    inside = GaitEvents([e for e in stored if times[0] <= e.time <= times[-1]])
    found = detect_from_markers(rec.markers, method=method, analogs=rec.analogs if plates else None,
                                autocorrelate=autocorrelate)
    c = compare(found, inside, rec.markers.rate, window_s)
    c.outside = [e for e in stored if not times[0] <= e.time <= times[-1]]
    return c

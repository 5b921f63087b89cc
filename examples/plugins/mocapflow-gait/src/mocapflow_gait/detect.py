"""Gait event detection from kinematics, after Zeni et al. (2008).

Zeni J. A., Richards J. G., Higginson J. S. (2008). Two simple methods for
determining gait events during treadmill and overground walking using kinematic
data. *Gait & Posture* 27(4), 710–714. doi:10.1016/j.gaitpost.2007.07.007

The "coordinate" method: along the direction of progression, the heel's position
relative to the sacrum (here the pelvis/root) peaks at heel strike and the toe's
position relative to the sacrum reaches its minimum at toe off. Progression is
the horizontal direction of the root's overall displacement. An extremum counts
only if it stands out by ``prominence`` (a share of the signal's range: standing
still at the start or end of a trial gives shallow ones) and is at least
``min_interval_s`` from a larger one (scipy's ``find_peaks``).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import find_peaks

from mocapflow.data.events import Event, Events
from mocapflow.data.markers import Markers
from mocapflow.data.motion import Motion
from mocapflow.data.table import Table
from mocapflow.errors import ParameterError

__all__ = ["GaitEvents", "detect_from_motion", "detect_from_markers", "gait_parameters", "FOOT_STRIKE",
           "FOOT_OFF"]

FOOT_STRIKE, FOOT_OFF = "Foot Strike", "Foot Off"
_AXES = {"x": 0, "y": 1, "z": 2}


class GaitEvents(Events):
    """Foot strikes and foot offs (labels as in C3D: ``"Foot Strike"``, ``"Foot Off"``), context
    ``"Left"``/``"Right"``, times in seconds."""

    def to_table(self) -> Table:
        return Table({"time_s": e.time, "side": e.context, "event": e.label} for e in self)


def _progression(root: np.ndarray, up: int) -> np.ndarray:
    """Unit horizontal direction of the root's displacement over the trial."""
    d = root[-1] - root[0]
    d[up] = 0.0
    norm = np.linalg.norm(d)
    if not np.isfinite(norm) or norm < 1e-9:
        raise ParameterError("gait events: the root does not travel (treadmill or standing trial); "
                             "Zeni's coordinate method needs overground walking")
    return d / norm


def _detect(root, heels: dict, toes: dict, times: np.ndarray, rate: float, up: int,
            min_interval_s: float, prominence: float = 0.25) -> GaitEvents:
    direction = _progression(root, up)
    distance = max(1, int(round(min_interval_s * rate)))
    events = []
    for side in heels:
        heel = (heels[side] - root) @ direction
        toe = (toes[side] - root) @ direction
        for i in find_peaks(heel, distance=distance, prominence=prominence * np.ptp(heel))[0]:
            events.append(Event(float(times[i]), FOOT_STRIKE, side, 1))
        for i in find_peaks(-toe, distance=distance, prominence=prominence * np.ptp(toe))[0]:
            events.append(Event(float(times[i]), FOOT_OFF, side, 2))
    return GaitEvents(events)


def detect_from_motion(motion: Motion, left_heel: str = "LeftFoot", left_toe: str = "LeftToeBase",
                       right_heel: str = "RightFoot", right_toe: str = "RightToeBase", up: str = "y",
                       min_interval_s: float = 0.5) -> GaitEvents:
    """Events from a skeleton motion: joint world positions by forward kinematics.

    The ankle joint stands for the heel marker, the toe joint for the toe marker,
    the root for the sacrum. ``up`` is the vertical axis of the file (``"y"`` for BVH).
    """
    if up not in _AXES:
        raise ParameterError(f"up must be one of {list(_AXES)}, got {up!r}")
    pos = motion.world_positions()                       # (N, J, 3)
    idx = motion.skeleton.index
    root = pos[:, motion.skeleton.roots[0]]
    heels = {"Left": pos[:, idx(left_heel)], "Right": pos[:, idx(right_heel)]}
    toes = {"Left": pos[:, idx(left_toe)], "Right": pos[:, idx(right_toe)]}
    return _detect(root, heels, toes, motion.times, motion.rate, _AXES[up], min_interval_s)


def detect_from_markers(markers: Markers, sacrum: str, left_heel: str, left_toe: str, right_heel: str,
                        right_toe: str, up: str = "z", min_interval_s: float = 0.5) -> GaitEvents:
    """Events from markers (Plug-in Gait: LHEE, LTOE, RHEE, RTOE; ``up`` is usually ``"z"`` in
    C3D). A label ``"A+B"`` stands for the midpoint of markers A and B (``"LPSI+RPSI"`` for
    the sacrum). Frames with a missing marker are interpolated linearly."""
    if up not in _AXES:
        raise ParameterError(f"up must be one of {list(_AXES)}, got {up!r}")
    filled = markers.fill_gaps("linear")

    def p(label: str) -> np.ndarray:
        return np.mean([filled.positions[:, filled.index(part.strip())] for part in label.split("+")], axis=0)

    return _detect(p(sacrum), {"Left": p(left_heel), "Right": p(right_heel)},
                   {"Left": p(left_toe), "Right": p(right_toe)}, filled.times, filled.rate, _AXES[up],
                   min_interval_s)


def gait_parameters(events: Events) -> Table:
    """Per side: strides (strike to strike), mean stride time (s), cadence (steps/min,
    both feet, i.e. 120 / stride time) and stance share (strike to the next off, % of stride)."""
    rows = []
    for side in ("Left", "Right"):
        strikes = events.select(FOOT_STRIKE, side).times
        offs = events.select(FOOT_OFF, side).times
        strides = np.diff(strikes)
        stance = []
        for a, b in zip(strikes[:-1], strikes[1:]):
            after = offs[(offs > a) & (offs < b)]
            if after.size:
                stance.append(100.0 * (after[0] - a) / (b - a))
        mean = float(np.mean(strides)) if strides.size else float("nan")
        rows.append({"side": side, "strides": int(strides.size), "stride_time_s": mean,
                     "cadence_steps_per_min": 120.0 / mean if strides.size else float("nan"),
                     "stance_percent": float(np.mean(stance)) if stance else float("nan")})
    return Table(rows)

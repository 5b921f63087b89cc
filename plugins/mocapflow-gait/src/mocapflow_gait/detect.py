"""Gait events (foot strike, foot off) from kinematics, after Zeni et al. (2008).

Zeni J. A., Richards J. G., Higginson J. S. (2008). Two simple methods for
determining gait events during treadmill and overground walking using kinematic
data. *Gait & Posture* 27(4), 710-714. doi:10.1016/j.gaitpost.2007.07.007

Hreljac A., Marshall R. N. (2000). Algorithms to determine event times during
normal walking using kinematic data. *Journal of Biomechanics* 33(6), 783-786.
doi:10.1016/S0021-9290(00)00014-2

The *coordinate* method (``method="zeni"``): along the direction of progression
``d`` (a unit horizontal vector), the heel's position relative to the sacrum,
``h(t) = (heel(t) - sacrum(t)) . d``, peaks at foot strike and the toe's,
``o(t) = (toe(t) - sacrum(t)) . d``, reaches its minimum at foot off.

``method="refined"`` (the default) keeps Zeni's foot offs and his peaks of ``h``
as the step-by-step *windows* of the strikes, and times each strike at the heel's
largest vertical deceleration (the maximum of the second derivative of its height,
low-passed at :data:`STRIKE_CUTOFF_HZ`) in the :data:`STRIKE_WINDOW_S` after the
peak of ``h``, the heel-strike rule of Hreljac and Marshall. The heel is still
swinging forward of the body when ``h`` peaks: on the force-plate strikes of the
real Vicon trials Zeni's strike comes 50-70 ms early, the deceleration peak within
a frame of the plate (``docs/gait-events.md``).

Where the trial has force plates, :func:`snap_to_plates` gives a marker event the time a
plate is loaded (strike) or unloaded (off) close to it: the plate's time is the contact itself,
the vertical force crossing :data:`PLATE_THRESHOLD_N` (plates in newtons) or
:data:`PLATE_THRESHOLD_SHARE` of its largest load (plates in other units).
``detect_from_markers(markers, analogs=...)`` does that and, by default, also times the events
off the plates by the trial's own plates (*autocorrelation*, after the idea of Vicon Nexus's
"Autocorrelate Events"): the foot marker's forward and vertical velocity over :data:`TEMPLATE_HALF_S`
either side of each plate's event is the pattern of that contact, and every other strike (off)
of that foot takes the time, within :data:`PLATE_WINDOW_S` of its marker time, where its
heel's (toe's) velocities match the foot's patterns best (least squares). A foot with no plate
strike (off) of its own moves its marker strikes (offs) by the other foot's median delay from
marker to plate time (:data:`OTHER_FOOT_DELAY`); with none on either foot it keeps its marker
times. The offset between the kinematic cue and the contact is the trial's own; the constants
chosen on the public walks (the threshold, the half-width, the other foot's delay) are
cross-validated there (``docs/gait-events.md``).

Conventions
-----------
- ``d`` is the principal horizontal direction of the sacrum's path (the first
  right singular vector of its centred horizontal positions: a least-squares
  line), signed so that the sacrum moves along ``+d`` on average (the slope of a
  least-squares fit of its position along ``d`` against time). First and last
  samples play no special part, so gaps at the ends of a trial do not matter.
- Frames where the sacrum chosen from the file's labels is missing take another pelvis point of
  the file, moved by its median offset from the sacrum (a point fixed to the pelvis shifts the foot
  signals, not their extrema).
- Interior gaps up to :data:`MAX_GAP_S` are filled (cubic, per marker); frames
  where a marker is still missing split the trial into spans, and each span is
  searched on its own: nothing is extrapolated, and leading and trailing gaps
  are trimmed.
- An extremum counts when it is at least ``min_interval_s`` from a larger one and
  stands out by ``prominence`` (a share of the signal's 2-98 percentile range).
  Scipy's prominence of an extremum next to the end of a span looks only at the
  samples left there; here, an extremum whose one side falls without a larger
  sample to the end of its span, and whose other side does not, is judged on that
  other side alone, and counts only if at least :data:`EDGE_FRAMES` samples
  separate it from the end. So the strike just after a trial starts, or the foot
  off just before it stops, is found; a trend that runs into the end is no
  extremum at all.
- A refined strike whose window is cut by the end of a span before the heel's
  deceleration peaks is dropped: the strike lies after the data.
- The root must travel along ``d`` at least half the leg's length (the median
  height of the sacrum over the heels), or the trial is refused as a treadmill
  or standing trial, which the coordinate method needs a known direction for.
"""

from __future__ import annotations

import re
import warnings

import numpy as np

from mocapflow.data.analogs import Analogs
from mocapflow.data.axes import check_up_axis
from mocapflow.data.events import Event, Events
from mocapflow.data.markers import Markers
from mocapflow.data.motion import Motion
from mocapflow.data.table import Table
from mocapflow.errors import ParameterError
from mocapflow_gait.markersets import candidates, normalise_label, resolve_roles, role_positions

__all__ = ["GaitEvents", "detect_from_motion", "detect_from_markers", "detect_from_forces", "plate_vertical_forces",
           "snap_to_plates", "gait_parameters", "progression_direction", "FOOT_STRIKE", "FOOT_OFF", "METHODS"]

#: The labels of the events, as C3D files store them (``EVENT:LABELS``).
FOOT_STRIKE, FOOT_OFF = "Foot Strike", "Foot Off"
#: The marker-based detectors (``method=``): ``"refined"`` (the default) and ``"zeni"``, Zeni et al.'s
#: coordinate method; see the module docstring.
METHODS = ("refined", "zeni")
_AXES = {"x": 0, "y": 1, "z": 2}

#: Interior gaps up to this long (s) are filled before detection.
MAX_GAP_S = 0.1
#: Low-pass cut-off (Hz, 2nd-order Butterworth, zero lag) of the heel height before differentiating.
STRIKE_CUTOFF_HZ = 15.0
#: How long after Zeni's strike (s) the heel's deceleration peak is looked for.
STRIKE_WINDOW_S = 0.2
#: Samples that must separate an extremum judged on one side from the end of its span.
EDGE_FRAMES = 2
#: Spans shorter than this (s) are not searched.
MIN_SPAN_S = 0.2
#: A marker event takes the time a plate is loaded (strike) or unloaded (off) up to this long before it (s):
#: less than half the time between one foot's strike and the other's, so a plate's contact is one foot's.
PLATE_WINDOW_S = 0.1
#: ... or up to this long after it (s). A plate loaded later than that is a foot landing off the plate and
#: rolling onto it (on the public walks: the plates come 73 ms before to 39 ms after the marker events,
#: and one 93 ms after, a foot whose plate loads slowly after its heel is down).
PLATE_LATE_S = 0.05
#: Half-width (s) of the stretch of a foot marker's velocities that stands for a plate's contact (autocorrelation).
TEMPLATE_HALF_S = 0.15
#: Step (frames) of the autocorrelation's search for the best-matching time.
TEMPLATE_STEP_FRAMES = 0.1
#: Whether a foot with no plate strike (off) of its own moves its marker strikes (offs) by the other foot's
#: median delay from marker to plate time (autocorrelation): the two feet's cues lag their contacts alike,
#: while their velocities differ too much for one foot's patterns to time the other's.
OTHER_FOOT_DELAY = True
#: A plate whose channel is in newtons is loaded above this force (N) whoever walks, a fixed force as the
#: labs' software takes (chosen on the public walks and cross-validated, ``docs/gait-events.md``);
#: None: every plate by :data:`PLATE_THRESHOLD_SHARE`.
PLATE_THRESHOLD_N: float | None = 15.0
#: A plate in other units (volts before calibration, or none stated) is loaded above this share of its
#: largest load (about 20 N for a 70 kg walker).
PLATE_THRESHOLD_SHARE = 0.03
#: Units (lower case) of a plate channel in newtons.
_NEWTONS = ("n", "nt", "newton", "newtons")
#: A plate counts when its largest load is this many times the noise of its unloaded signal.
PLATE_MIN_SNR = 20.0
#: Analog labels of a plate's vertical force, upper case without separators: Fz1, Force.Fz1, PF1Fz, FP1_FZ, F1Z.
_FZ = re.compile(r"(FORCE)?FZ\d*|PF\d+FZ|FP\d+FZ|F\d+Z")
#: A Kistler plate's four vertical sensor channels (``FPBFz1``... ``FPAZ4``): prefix, then (F)Z1-4, the prefix
#: also naming the plate's horizontal pairs (``FPBFx1_2``, ``FPAFX12``); their sum is the vertical force.
_KISTLER_Z = re.compile(r"(.+?)F?Z([1-4])")
_KISTLER_X = re.compile(r"(.+?)F?X12")


class GaitEvents(Events):
    """Foot strikes and foot offs (labels as in C3D: ``"Foot Strike"``, ``"Foot Off"``), context
    ``"Left"``/``"Right"``, times in seconds."""

    def to_table(self) -> Table:
        """The events as a table: ``time_s`` (s), ``side`` (``Left``/``Right``) and ``event``, in time order."""
        return Table({"time_s": e.time, "side": e.context, "event": e.label} for e in self)


def progression_direction(root, up: str, times=None) -> np.ndarray:
    """The unit horizontal direction in which the root (sacrum, pelvis) travels.

    Parameters
    ----------
    root : array_like, shape (N, 3)
        Root positions, NaN where missing.
    up : {"x", "y", "z"}
        The vertical axis; the direction has no component along it.
    times : array_like, shape (N,), optional
        Sample times (s); the sample index when omitted.

    Returns
    -------
    numpy.ndarray, shape (3,)
        ``d``: the principal direction of the horizontal path (a least-squares
        line through it), signed so that the root's position along ``d`` grows
        with time in a least-squares sense.

    Raises
    ------
    ParameterError
        When fewer than two samples are finite or the path has no horizontal
        extent.

    Examples
    --------
    >>> t = np.linspace(0, 2, 5)
    >>> path = np.c_[-1.3 * t, 0.02 * np.sin(9 * t), 0.9 + 0.0 * t]
    >>> progression_direction(path, "z", t).round(2)
    array([-1.,  0.,  0.])
    """
    p = np.asarray(root, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ParameterError(f"root must have shape (N, 3); got {p.shape}")
    t = np.arange(len(p), dtype=np.float64) if times is None else np.asarray(times, dtype=np.float64)
    ok = np.isfinite(p).all(axis=1)
    if ok.sum() < 2:
        raise ParameterError("gait events: the root has fewer than two samples")
    h = p[ok].copy()
    h[:, _AXES[check_up_axis(up)]] = 0.0
    h -= h.mean(axis=0)
    _, s, vt = np.linalg.svd(h, full_matrices=False)
    if not s[0] > 0:
        raise ParameterError("gait events: the root does not travel (treadmill or standing trial); "
                             "Zeni's coordinate method needs overground walking")
    d = vt[0]
    tc = t[ok] - t[ok].mean()
    if float(tc @ (h @ d)) < 0:
        d = -d
    return d + 0.0  # no negative zeros


def _spans(ok: np.ndarray, min_len: int) -> list[tuple[int, int]]:
    """Half-open runs ``[a, b)`` of True at least ``min_len`` long."""
    edges = np.flatnonzero(np.diff(np.r_[0, ok.astype(np.int8), 0]))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2]) if b - a >= min_len]


def _lowpass(x: np.ndarray, rate: float, cutoff: float) -> np.ndarray:
    """Zero-lag 2nd-order Butterworth low-pass along axis 0 (unchanged when it cannot apply)."""
    from scipy.signal import butter, filtfilt  # on first use: scipy.signal takes seconds to import

    if cutoff >= 0.8 * rate / 2 or len(x) <= 9:
        return x
    b, a = butter(2, cutoff / (rate / 2))
    return filtfilt(b, a, x, axis=0)


def _subframe(y: np.ndarray, i: int) -> float:
    """Index of the extremum of the parabola through ``y[i-1:i+2]`` (``i`` at an end: ``i``)."""
    if 0 < i < len(y) - 1:
        den = y[i - 1] - 2 * y[i] + y[i + 1]
        if den != 0:
            return i + float(np.clip(0.5 * (y[i - 1] - y[i + 1]) / den, -0.5, 0.5))
    return float(i)


def _peaks(x: np.ndarray, min_prominence: float, distance: int) -> np.ndarray:
    """Maxima of ``x`` standing out by ``min_prominence``, one-sided next to the ends (module doc)."""
    from scipy.signal import find_peaks, peak_prominences

    peaks = find_peaks(x)[0]
    if not peaks.size:
        return peaks
    prom, left, right = peak_prominences(x, peaks)
    keep = []
    for k, p in enumerate(peaks):
        cut_left = left[k] == 0 and not (x[:p] > x[p]).any()
        cut_right = right[k] == len(x) - 1 and not (x[p + 1:] > x[p]).any()
        if cut_left != cut_right:
            if min(p, len(x) - 1 - p) < EDGE_FRAMES:
                continue
            prom[k] = x[p] - (x[right[k]] if cut_left else x[left[k]])
        if prom[k] >= min_prominence:
            keep.append(k)
    peaks, heights = peaks[keep], x[peaks[keep]]
    chosen: list[int] = []
    for k in np.argsort(-heights, kind="stable"):  # larger first, as find_peaks's distance rule
        if all(abs(peaks[k] - peaks[j]) >= distance for j in chosen):
            chosen.append(int(k))
    return np.sort(peaks[chosen])


def _range(x: np.ndarray) -> float:
    finite = x[np.isfinite(x)]
    return float(np.subtract(*np.percentile(finite, [98, 2]))) if finite.size else 0.0


def _strike(height: np.ndarray, start: int, rate: float) -> float | None:
    """Sub-frame index of the heel's largest vertical deceleration in the window after ``start``.

    None when the end of the data cuts the window before the deceleration peaks;
    ``start`` (Zeni's time) when a whole window holds no peak of the deceleration.
    """
    from scipy.signal import find_peaks

    acc = np.gradient(np.gradient(_lowpass(height, rate, STRIKE_CUTOFF_HZ)))
    stop = start + max(3, int(round(STRIKE_WINDOW_S * rate)))
    cut = stop > len(height)
    w = acc[start:min(stop, len(height))]
    inner = find_peaks(w)[0]
    if not inner.size:
        return None if cut else float(start)
    k = int(inner[np.argmax(w[inner])])
    if cut and k >= len(w) - EDGE_FRAMES:
        return None
    return start + _subframe(w, k)


def _detect(root: np.ndarray, heels: dict, toes: dict, times: np.ndarray, rate: float, up: int,
            min_interval_s: float, method: str = "refined", prominence: float = 0.25) -> GaitEvents:
    if method not in METHODS:
        raise ParameterError(f"method must be one of {list(METHODS)}; got {method!r}")
    direction = progression_direction(root, "xyz"[up], times)
    along = root @ direction
    leg = np.nanmedian(np.concatenate([root[:, up] - f[:, up] for f in heels.values()]))
    travel = _range(along)
    if not travel >= 0.5 * leg:
        raise ParameterError("gait events: the root does not travel (treadmill or standing trial: "
                             f"{travel:.3g} along the walk, less than half the leg's {leg:.3g}); "
                             "Zeni's coordinate method needs overground walking")
    distance = max(1, int(round(min_interval_s * rate)))
    min_len = max(3, int(round(MIN_SPAN_S * rate)))
    events = []
    for side in heels:
        heel = (heels[side] - root) @ direction
        toe = (toes[side] - root) @ direction
        for a, b in _spans(np.isfinite(heel), min_len):
            seg = heel[a:b]
            for i in _peaks(seg, prominence * _range(heel), distance):
                if method == "zeni":
                    t = a + _subframe(seg, int(i))
                else:
                    k = _strike(heels[side][a:b, up], int(i), rate)
                    if k is None:
                        continue
                    t = a + k
                events.append(Event(float(np.interp(t, np.arange(len(times)), times)), FOOT_STRIKE, side, 1))
        for a, b in _spans(np.isfinite(toe), min_len):
            seg = -toe[a:b]
            for i in _peaks(seg, prominence * _range(toe), distance):
                t = a + _subframe(seg, int(i))
                events.append(Event(float(np.interp(t, np.arange(len(times)), times)), FOOT_OFF, side, 2))
    return GaitEvents(events)


def _up(up: str, known: str | None, what: str) -> int:
    """The index of the vertical axis: ``up``, or for ``"auto"`` the data's own ``known`` axis."""
    if up == "auto":
        if known is None:
            raise ParameterError(f"gait events: the {what} do not say which axis is up ({what}.up_axis is "
                                 "None); pass up='x', 'y' or 'z' (mocapflow.data.axes.detect_up_axis can "
                                 "tell it from the data)")
        up = known
    if not isinstance(up, str) or up.strip().lower() not in _AXES:
        raise ParameterError(f"up must be 'auto' or one of {list(_AXES)}, got {up!r}")
    return _AXES[check_up_axis(up)]


def detect_from_motion(motion: Motion, left_heel: str = "LeftFoot", left_toe: str = "LeftToeBase",
                       right_heel: str = "RightFoot", right_toe: str = "RightToeBase", up: str = "auto",
                       min_interval_s: float = 0.5, method: str = "refined") -> GaitEvents:
    """Events from a skeleton motion: joint world positions by forward kinematics.

    The ankle joint stands for the heel marker, the toe joint for the toe marker,
    the root for the sacrum.

    Parameters
    ----------
    motion : Motion
        A skeleton motion of an overground walk.
    left_heel, left_toe, right_heel, right_toe : str
        Joint names (defaults: the CMU skeleton's ankle and toe joints).
    up : {"auto", "x", "y", "z"}
        The vertical axis; ``"auto"`` takes the motion's own (``motion.up_axis``), or ``"y"``
        (BVH's convention) when it is unknown.
    min_interval_s : float
        Shortest time (s) between two strikes (or two offs) of one foot.
    method : {"refined", "zeni"}
        See the module docstring.

    Returns
    -------
    GaitEvents

    Raises
    ------
    ParameterError
        An unknown joint, up axis or method, or a root that does not travel.
    """
    axis = _up(up, motion.up_axis or "y", "motion")
    pos = motion.world_positions()                       # (N, J, 3)
    idx = motion.skeleton.index
    root = pos[:, motion.skeleton.roots[0]]
    heels = {"Left": pos[:, idx(left_heel)], "Right": pos[:, idx(right_heel)]}
    toes = {"Left": pos[:, idx(left_toe)], "Right": pos[:, idx(right_toe)]}
    return _detect(root, heels, toes, motion.times, motion.rate, axis, min_interval_s, method)


def detect_from_markers(markers: Markers, sacrum: str | None = None, left_heel: str | None = None,
                        left_toe: str | None = None, right_heel: str | None = None,
                        right_toe: str | None = None, up: str = "auto", min_interval_s: float = 0.5,
                        method: str = "refined", analogs: Analogs | None = None,
                        autocorrelate: bool = True) -> GaitEvents:
    """Events from heel, toe and sacrum markers, timed by the force plates where ``analogs`` has them.

    Parameters
    ----------
    markers : Markers
        Positions in any unit, NaN (or exactly ``(0, 0, 0)``) where missing.
    sacrum, left_heel, left_toe, right_heel, right_toe : str, optional
        Marker labels; ``"A+B"`` is the midpoint of A and B (``"LPSI+RPSI"``). None
        or ``"auto"`` chooses from the file's labels by the alias tables of
        :mod:`mocapflow_gait.markersets` (``SACR``, else the midpoint of
        ``LPSI``/``RPSI``, else the pelvis markers; ``LHEE``, ``L.Heel``, ``L_FCC``...).
    up : {"auto", "x", "y", "z"}
        The vertical axis; ``"auto"`` takes the recording's own (``markers.up_axis``).
    min_interval_s : float
        Shortest time (s) between two strikes (or two offs) of one foot.
    method : {"refined", "zeni"}
        See the module docstring.
    analogs : Analogs, optional
        The recording's analog channels: events near a plate's loading (unloading) take its
        time (:func:`snap_to_plates`).
    autocorrelate : bool
        With ``analogs``: whether the events off the plates are timed by the patterns of the
        trial's plate events (module docstring). No plate event, no change.

    Returns
    -------
    GaitEvents

    Raises
    ------
    ParameterError
        When a role has no marker (naming the roles, the labels tried and the
        file's labels), when the up axis is unknown, or when the sacrum does not
        travel.
    """
    axis = _up(up, markers.up_axis, "markers")
    roles = resolve_roles(markers, sacrum=sacrum, left_heel=left_heel, left_toe=left_toe,
                          right_heel=right_heel, right_toe=right_toe)
    pos = {role: role_positions(markers, expr) for role, expr in roles.items()}
    if sacrum in (None, "", "auto"):
        pos["sacrum"] = _pelvis_filled(markers, pos["sacrum"], max(3, int(round(MIN_SPAN_S * markers.rate))))
    filled = Markers(list(pos), np.stack(list(pos.values()), axis=1), markers.rate,
                     start=markers.start).fill_gaps("cubic", max_gap=MAX_GAP_S)
    p = {role: filled.positions[:, k] for k, role in enumerate(pos)}
    heels, toes = {"Left": p["left_heel"], "Right": p["right_heel"]}, {"Left": p["left_toe"], "Right": p["right_toe"]}
    events = _detect(p["sacrum"], heels, toes, filled.times, filled.rate, axis, min_interval_s, method)
    if analogs is None:
        return events
    taken = _plate_times(events, analogs, PLATE_WINDOW_S, PLATE_LATE_S)
    if autocorrelate and taken:
        d = progression_direction(p["sacrum"], "xyz"[axis], filled.times)
        feet = {FOOT_STRIKE: heels, FOOT_OFF: toes}
        velocities = {(kind, side): _velocities(x, d, axis, filled.rate)
                      for kind, sides in feet.items() for side, x in sides.items()}
        return _autocorrelate(events, taken, velocities, filled.times, filled.rate)
    return GaitEvents([Event(taken.get(i, e.time), e.label, e.context, e.icon) for i, e in enumerate(events)])


def _pelvis_filled(markers: Markers, sacrum: np.ndarray, min_common: int) -> np.ndarray:
    """The sacrum's positions (shape (N, 3)) with the frames it misses taken from the file's other
    pelvis points (:func:`mocapflow_gait.markersets.candidates`, in order), each moved by its median
    offset from the sacrum over the frames both are seen (at least ``min_common``). Any point fixed to
    the pelvis serves Zeni's method, and a constant offset moves the foot signals, not their extrema:
    so a sacral marker lost before the feet are does not cut their last steps off."""
    x = sacrum.copy()
    labels = {normalise_label(label) for label in markers.labels}
    for expr in candidates("sacrum"):
        if np.isfinite(x).all():
            break
        if not all(normalise_label(part) in labels for part in expr.split("+")):
            continue
        y = role_positions(markers, expr)
        seen, other = np.isfinite(x).all(axis=1), np.isfinite(y).all(axis=1)
        hole = other & ~seen
        if hole.any() and (seen & other).sum() >= min_common:
            x[hole] = y[hole] + np.median(x[seen & other] - y[seen & other], axis=0)
    return x


def _velocities(x: np.ndarray, direction: np.ndarray, up: int, rate: float) -> np.ndarray:
    """A marker's forward (along ``direction``) and vertical velocity, shape (N, 2), each divided by its
    standard deviation over the trial (the two weigh alike in :func:`_autocorrelate`)."""
    v = np.stack([np.gradient(x @ direction), np.gradient(x[:, up])], axis=1) * rate
    sd = np.nanstd(v, axis=0)
    return v / np.where(sd > 0, sd, 1.0)


def _sample(v: np.ndarray, t0: float, rate: float, at: np.ndarray) -> np.ndarray:
    """``v`` (shape (N, C), sampled from ``t0`` at ``rate``) at the times ``at`` (any shape), linearly
    interpolated; NaN outside the samples. Returns shape ``at.shape + (C,)``."""
    x = (np.asarray(at) - t0) * rate
    i = np.floor(x).astype(np.int64)
    f = (x - i)[..., None]
    ok = (i >= 0) & (i + 1 < len(v))
    j = np.clip(i, 0, len(v) - 2)
    out = v[j] * (1 - f) + v[j + 1] * f
    out[~ok] = np.nan
    return out


def _autocorrelate(events: Events, taken: dict[int, float], velocities: dict, times: np.ndarray,
                   rate: float) -> GaitEvents:
    """Events off the plates timed by the trial's plate events (module docstring): ``taken`` maps an
    event's index to its plate time, ``velocities`` (kind, side) to :func:`_velocities` of the foot marker."""
    t0 = float(times[0])
    u = np.arange(-TEMPLATE_HALF_S, TEMPLATE_HALF_S + 0.5 / rate, 1.0 / rate)
    patterns: dict[tuple[str, str], list[np.ndarray]] = {}
    delays: dict[tuple[str, str], list[float]] = {}
    for i, t in taken.items():
        e = events[i]
        patterns.setdefault((e.label, e.context), []).append(_sample(velocities[e.label, e.context], t0, rate, t + u))
        delays.setdefault((e.label, e.context), []).append(t - e.time)
    shifts = np.arange(-PLATE_WINDOW_S, PLATE_WINDOW_S + 1e-9, TEMPLATE_STEP_FRAMES / rate)
    out = []
    for i, e in enumerate(events):
        found = patterns.get((e.label, e.context))
        other = delays.get((e.label, "Left" if e.context == "Right" else "Right"))
        time = taken.get(i, e.time)
        if i not in taken and not found and other and OTHER_FOOT_DELAY:
            time = e.time + float(np.median(other))
        if i not in taken and found:
            x = _sample(velocities[e.label, e.context], t0, rate, e.time + shifts[:, None] + u[None, :])
            with np.errstate(invalid="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN stretches: no match there
                cost = np.nanmean([np.nanmean((x - p) ** 2, axis=(1, 2)) for p in found], axis=0)
            if np.isfinite(cost).any():
                time = e.time + float(shifts[int(np.nanargmin(cost))])
        out.append(Event(time, e.label, e.context, e.icon))
    return GaitEvents(out)


def detect_from_forces(times, vertical: dict, threshold: float = 20.0, min_contact_s: float = 0.1) -> GaitEvents:
    """Events where each foot's vertical ground reaction force crosses ``threshold``.

    Parameters
    ----------
    times : array_like, shape (N,)
        Sample times (s).
    vertical : dict
        ``"Left"``/``"Right"`` -> vertical force (N), shape (N,), of the plate that foot stands on.
    threshold : float
        Force (N) above which the foot is on the plate.
    min_contact_s : float
        Contacts shorter than this (s) are noise and left out.

    Returns
    -------
    GaitEvents
        A strike where the force rises through ``threshold``, a foot off where it falls
        (linear interpolation between samples); a contact already under way at the first
        sample has no strike, one still under way at the last has no foot off.
    """
    t = np.asarray(times, dtype=np.float64)
    events = []
    for side, force in vertical.items():
        f = np.nan_to_num(np.asarray(force, dtype=np.float64)) - threshold
        on = f > 0
        edges = np.flatnonzero(np.diff(on.astype(np.int8)))
        cross = [(float(t[i] + (t[i + 1] - t[i]) * f[i] / (f[i] - f[i + 1])), bool(on[i + 1])) for i in edges]
        for k, (time, rising) in enumerate(cross):
            nxt = cross[k + 1][0] if k + 1 < len(cross) else np.inf  # a contact cut by an end is no noise
            prev = cross[k - 1][0] if k else -np.inf
            if rising and nxt - time >= min_contact_s:
                events.append(Event(time, FOOT_STRIKE, side, 1))
            elif not rising and time - prev >= min_contact_s:
                events.append(Event(time, FOOT_OFF, side, 2))
    return GaitEvents(sorted(events, key=lambda e: e.time))


def plate_vertical_forces(analogs: Analogs | None) -> dict[str, np.ndarray]:
    """The vertical force of each force plate among ``analogs``, offset and sign set so that a
    loaded plate is positive.

    Parameters
    ----------
    analogs : Analogs or None
        A recording's analog channels; plates are the channels labelled ``Fz1``, ``Force.Fz1``,
        ``PF1Fz``, ``FP1_FZ``, ``F1Z``... (any unit: N, or volts before calibration), and Kistler
        plates stored as their eight sensor channels (``FPBFx1_2``... ``FPBFz1``-``FPBFz4``), whose
        four vertical channels are summed (label ``"FPB (Z1+Z2+Z3+Z4)"``).

    Returns
    -------
    dict
        Label -> force, shape (N,), at ``analogs.rate``: the channel minus its median (a walkway
        plate is unloaded most of a trial), negated when its largest excursion is negative (plates
        whose z axis points down). Plates whose largest load is below :data:`PLATE_MIN_SNR` times
        the noise of the signal (its median absolute deviation) are left out: no one stepped on them.
    """
    return {label: f for label, (f, _) in _plates(analogs).items()}


def _plates(analogs: Analogs | None) -> dict[str, tuple[np.ndarray, str]]:
    """:func:`plate_vertical_forces`, each with its channel's unit (``""`` for a sum of sensors)."""
    out = {}
    names = [re.sub(r"[^A-Z0-9]", "", label.upper()) for label in (analogs.labels if analogs is not None else [])]
    kistler = {m.group(1) for m in map(_KISTLER_X.fullmatch, names) if m}
    sensors: dict[str, list[int]] = {}
    for k, name in enumerate(names):
        m = _KISTLER_Z.fullmatch(name)
        if m and m.group(1) in kistler:
            sensors.setdefault(m.group(1), []).append(k)
    channels = [(analogs.labels[k], [k]) for k, name in enumerate(names) if _FZ.fullmatch(name)] + \
        [(f"{prefix} (Z1+Z2+Z3+Z4)", ks) for prefix, ks in sensors.items() if len(ks) == 4]
    for label, ks in channels:
        unit = analogs.units[ks[0]] if len(ks) == 1 else ""
        f = np.asarray(analogs.values[:, ks], dtype=np.float64).sum(axis=1)
        f = f - np.nanmedian(f)
        if np.nanmax(f) < -np.nanmin(f):
            f = -f
        noise = 1.4826 * np.nanmedian(np.abs(f))
        if np.nanmax(f) > PLATE_MIN_SNR * max(noise, 1e-12):
            out[label] = f, unit
    return out


def _plate_threshold(force: np.ndarray, unit: str) -> float:
    """The vertical force above which a plate is loaded: :data:`PLATE_THRESHOLD_N` for a plate in
    newtons (``unit`` ``"N"``), else :data:`PLATE_THRESHOLD_SHARE` of the largest of ``force``."""
    if PLATE_THRESHOLD_N is not None and unit.strip().lower() in _NEWTONS:
        return float(PLATE_THRESHOLD_N)
    return PLATE_THRESHOLD_SHARE * float(np.nanmax(force))


def snap_to_plates(events: Events, analogs: Analogs | None, window_s: float = PLATE_WINDOW_S,
                   late_s: float = PLATE_LATE_S) -> GaitEvents:
    """Marker events timed by the force plates where a foot loads or unloads one.

    Each plate's contacts come from :func:`detect_from_forces` at :data:`PLATE_THRESHOLD_N` for a
    plate in newtons, else at :data:`PLATE_THRESHOLD_SHARE` of its largest load. A strike (an off)
    takes the time of the nearest loading (unloading) of any plate from ``window_s`` s before it to
    ``late_s`` s after it, each plate's event given to one marker event at most; the others keep
    their time. No plate needs to be assigned to a foot: one foot's strike and the other's are half
    a stride apart.

    Parameters
    ----------
    events : Events
        Foot strikes and offs (from the markers).
    analogs : Analogs or None
        The recording's analog channels (:func:`plate_vertical_forces`); None: ``events`` unchanged.
    window_s, late_s : float
        How long (s) before and after a marker event the plate's may come.
    """
    taken = _plate_times(events, analogs, window_s, late_s)
    return GaitEvents([Event(taken.get(i, e.time), e.label, e.context, e.icon) for i, e in enumerate(events)])


def _plate_times(events: Events, analogs: Analogs | None, window_s: float, late_s: float) -> dict[int, float]:
    """Index of each event of ``events`` that a plate times -> the plate's time (:func:`snap_to_plates`)."""
    plates = _plates(analogs)
    if not plates:
        return {}
    t = analogs.start + np.arange(len(analogs.values)) / analogs.rate
    found = [e for label, (f, unit) in plates.items()
             for e in detect_from_forces(t, {label: f}, _plate_threshold(f, unit))]
    pairs = sorted((abs(p.time - e.time), i, j) for i, e in enumerate(events) for j, p in enumerate(found)
                   if p.label == e.label and -window_s <= p.time - e.time <= late_s)
    taken: dict[int, float] = {}
    used: set[int] = set()
    for _, i, j in pairs:
        if i not in taken and j not in used:
            taken[i] = found[j].time
            used.add(j)
    return taken


def gait_parameters(events: Events) -> Table:
    """Per side: strides (strike to strike), mean stride time (s), cadence (steps/min,
    both feet, i.e. 120 / stride time) and stance share (strike to the next off, % of stride).

    Parameters
    ----------
    events : Events
        Foot strikes and foot offs of both sides.

    Returns
    -------
    Table
        Two rows, ``side`` ``"Left"`` and ``"Right"``: ``strides``, ``stride_time_s``,
        ``cadence_steps_per_min`` and ``stance_percent`` (NaN without a stride).
    """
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

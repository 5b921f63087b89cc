"""The vertical axis of a lab frame: naming it, detecting it from data, turning one lab frame into another.

Labs disagree on which axis points up: Vicon and most C3D files are Z-up, OpenSim
(TRC, MOT/STO), BVH and ASF/AMC are Y-up, BTS and some Qualisys set-ups are Y-up
too. The up axis is one of ``"x"``, ``"y"``, ``"z"`` (:data:`UP_AXES`), always the
positive direction of that axis.

Detection (:func:`detect_up_axis`) uses two facts about people who stand or walk:
per frame, the body spreads further along the vertical (feet to head, 1-2 m; feet
to pelvis for a lower-limb marker set) than across (shoulder width); and over the
trial the body's centre travels along the floor, not up. So the up axis is the
axis of largest median per-frame extent among the axes along which the centre
travels less than the body spreads. A walk or a run has a large per-frame extent
along the progression axis too (a stride), but there the centre travels metres.
Points that do not move over the trial (walkway or force-plate markers) and, in
Vicon's ``Subject:Marker`` labels, the markers of other subjects (a box being
lifted) do not count. No library detects a lab's vertical: this module is
written by hand; the turns are plain 3x3 matrices and quaternions.

Reorientation (:func:`reorientation`) is the proper rotation by 90 degrees about
``src x dst`` that takes the ``src`` axis onto the ``dst`` axis, the one OpenSim's
examples use to turn Vicon's Z-up files into its Y-up frame::

    y -> z :  (x, y, z) -> (x, -z, y)
    z -> y :  (x, y, z) -> (x, z, -y)

>>> reorientation("y", "z") @ [0.0, 1.0, 0.0]
array([0., 0., 1.])
>>> detect_up_axis([[[0, 0, 0], [0.3, 0.1, 1.7], [0.2, 0.4, 0.9]]])
'z'
"""

from __future__ import annotations

import warnings

import numpy as np

from mocapflow.errors import ParameterError

__all__ = ["UP_AXES", "UP_AXIS_SOURCES", "check_up_axis", "detect_up_axis", "contradicted", "reorientation",
           "reorientation_quaternion"]

#: The names of a lab frame's vertical axis.
UP_AXES = ("x", "y", "z")
#: Where a recording's ``metadata["up_axis"]`` came from: the file says it, the format's
#: convention, detection from the samples, a default for data with nothing to detect from, or
#: the user (``mocapflow.io.read(path, up_axis=...)``).
UP_AXIS_SOURCES = ("file", "convention", "data", "default", "user")


def check_up_axis(up) -> str:
    """``up`` as a lower-case axis name; :class:`ParameterError` unless it is x, y or z.

    Parameters
    ----------
    up : str
        ``"x"``, ``"y"`` or ``"z"``, either case.

    Returns
    -------
    str

    Raises
    ------
    ParameterError
        For anything else.

    Examples
    --------
    >>> check_up_axis("Z")
    'z'
    """
    name = str(up).strip().lower() if isinstance(up, str) else None
    if name not in UP_AXES:
        raise ParameterError(f"up axis must be one of {list(UP_AXES)}; got {up!r}")
    return name


def detect_up_axis(points, labels=None, default: str | None = None) -> str:
    """The vertical axis of a standing, walking or moving person.

    Parameters
    ----------
    points : array_like, shape (N, K, 3) or (K, 3)
        Marker or joint positions over N frames, NaN where missing.
    labels : sequence of str, length K, optional
        Marker labels. Where some carry a ``Subject:`` prefix (Vicon's), only the
        markers of the subject with the most markers count: objects such as a box
        or a walkway are subjects of their own and would widen the horizontal spread.
    default : str, optional
        Returned when nothing can be told (fewer than two moving points with finite
        samples in a frame, or no spread at all); without it that raises
        :class:`ParameterError`.

    Returns
    -------
    str
        ``"x"``, ``"y"`` or ``"z"``.
    """
    extent, travel, _ = _spread(points, labels)
    if not np.nanmax(extent) > 0:
        if default is not None:
            return check_up_axis(default)
        raise ParameterError("cannot detect the up axis: no frame has two distinct points")
    return UP_AXES[_vertical(extent, travel)]


def contradicted(points, up: str, labels=None, *, min_points: int = 6, ratio: float = 1.3) -> str | None:
    """The axis a person's markers clearly stand along, when it is not ``up``; else None.

    Clearly: at least ``min_points`` moving markers, and a per-frame spread along the
    detected axis of at least ``ratio`` times that along ``up`` (a few markers, or a
    crouching subject, decide nothing). For a file whose format's convention names an
    axis that its data deny (a TRC written in a Z-up lab).

    Parameters
    ----------
    points : array_like, shape (N, K, 3) or (K, 3)
        Marker positions per frame; NaN for a missing one.
    up : {"x", "y", "z"}
        The axis the file says is up.
    labels : sequence of str, optional
        The markers' labels: with them, only the markers of the most common ``Subject:`` prefix count.
    min_points : int, keyword-only
        Fewest moving markers that decide.
    ratio : float, keyword-only
        How many times the spread along ``up`` the spread along the other axis must be.

    Returns
    -------
    str or None
        ``"x"``, ``"y"`` or ``"z"``, or ``None`` when the data do not contradict ``up``.

    Raises
    ------
    ParameterError
        If ``points`` is not of those shapes.
    """
    up = check_up_axis(up)
    extent, travel, n = _spread(points, labels)
    if n < min_points or not np.nanmax(extent) > 0:
        return None
    seen = _vertical(extent, travel)
    a = UP_AXES.index(up)
    return UP_AXES[seen] if seen != a and extent[seen] >= ratio * extent[a] else None


def _spread(points, labels) -> tuple[np.ndarray, np.ndarray, int]:
    """Median per-frame extent (3,) of the moving points, the travel (3,) of their centre
    (5-95 percentile range) and how many points count."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 2:
        p = p[None]
    if p.ndim != 3 or p.shape[-1] != 3:
        raise ParameterError(f"points must have shape (N, K, 3); got {p.shape}")
    if labels is not None:
        p = p[:, _largest_subject(labels, p.shape[1])]
    p = p[:, _moving(p)]
    finite = np.isfinite(p).all(axis=-1)  # (N, K)
    frames = finite.sum(axis=1) >= 2
    if not frames.any():
        return np.zeros(3), np.zeros(3), 0
    q = np.where(finite[frames, :, None], p[frames], np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns inside a frame
        extent = np.nanmedian(np.nanmax(q, axis=1) - np.nanmin(q, axis=1), axis=0)
        centre = np.nanmedian(q, axis=1)  # (N', 3)
        travel = np.nanpercentile(centre, 95, axis=0) - np.nanpercentile(centre, 5, axis=0)
    return extent, travel, int(finite.any(axis=0).sum())


def _vertical(extent: np.ndarray, travel: np.ndarray) -> int:
    """The index of the axis of largest extent among those the centre travels less along."""
    still = extent > travel
    return int(np.argmax(np.where(still, extent, -np.inf) if still.any() else extent))


def _moving(p: np.ndarray) -> np.ndarray:
    """Indices of the points that move over the trial: a point whose range is under 1 % of the
    widest-ranging point's is a lab fixture (a walkway or force-plate marker), not the body.
    All points when fewer than two move (a static trial)."""
    if p.shape[0] == 0:
        return np.arange(p.shape[1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # points never seen
        span = np.nanmax(np.nanmax(p, axis=0) - np.nanmin(p, axis=0), axis=-1)  # (K,)
    span = np.where(np.isfinite(span), span, -1.0)
    keep = np.flatnonzero(span >= 0.01 * span.max()) if span.size and span.max() > 0 else np.arange(p.shape[1])
    return keep if keep.size >= 2 else np.arange(p.shape[1])


def _largest_subject(labels, k: int) -> np.ndarray:
    """Indices of the markers whose ``Subject:`` prefix is the most common (all when none has one)."""
    labels = [str(x) for x in labels]
    if len(labels) != k:
        raise ParameterError(f"labels must name the {k} points; got {len(labels)}")
    subjects = [lab.rsplit(":", 1)[0] if ":" in lab else None for lab in labels]
    named = [s for s in subjects if s is not None]
    if not named:
        return np.arange(k)
    top = max(dict.fromkeys(named), key=named.count)
    return np.array([i for i, s in enumerate(subjects) if s == top])


def reorientation(src: str, dst: str) -> np.ndarray:
    """The (3, 3) rotation matrix ``R`` taking lab frame ``src``-up to ``dst``-up (``p' = R @ p``).

    Parameters
    ----------
    src, dst : {"x", "y", "z"}
        The vertical axis before and after.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
    """
    a, b = UP_AXES.index(check_up_axis(src)), UP_AXES.index(check_up_axis(dst))
    if a == b:
        return np.eye(3)
    ea, eb = np.eye(3)[a], np.eye(3)[b]
    k = np.cross(ea, eb)  # unit: the axes are orthogonal
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + K + K @ K  # Rodrigues at 90 degrees


def reorientation_quaternion(src: str, dst: str) -> np.ndarray:
    """:func:`reorientation` as a unit quaternion ``[w, x, y, z]``, shape (4,).

    Parameters
    ----------
    src, dst : {"x", "y", "z"}
        The vertical axis before and after.

    Returns
    -------
    numpy.ndarray, shape (4,)
    """
    a, b = UP_AXES.index(check_up_axis(src)), UP_AXES.index(check_up_axis(dst))
    if a == b:
        return np.array([1.0, 0.0, 0.0, 0.0])
    k = np.cross(np.eye(3)[a], np.eye(3)[b])
    return np.concatenate([[np.sqrt(0.5)], np.sqrt(0.5) * k])

"""A synthetic overground walk with known foot contacts, for the plug-in's tests."""

from __future__ import annotations

import numpy as np

from mocapflow.data.markers import Markers


def _min_jerk(tau: np.ndarray) -> np.ndarray:
    return 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5


def synthetic_walk(rate: float = 100.0, duration: float = 4.5, heading_deg: float = 30.0, up: str = "z",
                   speed: float = 1200.0, stride_s: float = 1.1, stance: float = 0.62):
    """A straight overground walk in mm with Plug-in Gait labels, and its true foot contacts.

    The sacrum moves at ``speed`` (mm/s) along ``heading_deg`` in the horizontal plane,
    swaying sideways and bobbing. Each foot (heel and toe 180 mm apart, rigid) rests on
    the floor during stance and swings along a minimum-jerk path to its next landing,
    lifting by 80 mm (a half sine), so it lands with a downward speed and stops: the
    contact is where the heel decelerates. Left strikes at 0.3 s + k stride, right half a
    stride later. Returns ``(markers, strikes)``, ``strikes`` as ``{"Left": [...], "Right": [...]}`` (s).
    """
    t = np.arange(int(round(duration * rate))) / rate
    fwd = np.array([np.cos(np.radians(heading_deg)), np.sin(np.radians(heading_deg)), 0.0])
    side = np.array([-fwd[1], fwd[0], 0.0])
    vert = np.array([0.0, 0.0, 1.0])
    swing = (1 - stance) * stride_s
    sacrum_u = speed * t
    pts = {"SACR": sacrum_u[:, None] * fwd + (20 * np.sin(2 * np.pi * t / stride_s))[:, None] * side
           + (950 + 10 * np.sin(4 * np.pi * t / stride_s))[:, None] * vert}
    pts["LPSI"] = pts["SACR"] + 70 * side + 30 * vert
    pts["RPSI"] = pts["SACR"] - 70 * side + 30 * vert
    pts["LASI"] = pts["SACR"] + 120 * side + 170 * fwd
    pts["RASI"] = pts["SACR"] - 120 * side + 170 * fwd
    strikes = {}
    for name, offset, lateral in (("Left", 0.3, 100.0), ("Right", 0.3 + stride_s / 2, -100.0)):
        first = offset - stride_s * np.ceil(offset / stride_s + 1)
        contacts = first + stride_s * np.arange(int(duration / stride_s) + 4)
        strikes[name] = [float(c) for c in contacts if 0 < c < t[-1]]
        u = np.empty_like(t)
        z = np.zeros_like(t)
        for c in contacts:
            land = speed * c + 300.0  # the heel lands 300 mm ahead of the sacrum
            on = (t >= c) & (t < c + stride_s - swing)
            u[on] = land
            sw = (t >= c + stride_s - swing) & (t < c + stride_s)
            tau = (t[sw] - (c + stride_s - swing)) / swing
            u[sw] = land + speed * stride_s * _min_jerk(tau)
            z[sw] = 80 * np.sin(np.pi * tau)
        heel = u[:, None] * fwd + lateral * side + (60 + z)[:, None] * vert
        pts["LHEE" if name == "Left" else "RHEE"] = heel
        pts["LTOE" if name == "Left" else "RTOE"] = heel + 180 * fwd - 20 * vert
    labels = list(pts)
    pos = np.stack([pts[k] for k in labels], axis=1)
    if up == "y":  # the same walk in a Y-up lab frame: (x, y, z) -> (x, z, -y)
        pos = np.stack([pos[..., 0], pos[..., 2], -pos[..., 1]], axis=-1)
    return Markers(labels, pos, rate, unit="mm", up_axis=up), strikes

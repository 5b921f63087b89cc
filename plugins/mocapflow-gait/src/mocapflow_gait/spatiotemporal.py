"""Spatiotemporal parameters of one gait cycle, in SI units, with Vicon's definitions.

For a cycle of side S from strike ``s0`` to strike ``s1`` with foot off ``fo``, and
the other foot's off ``co`` and strike ``c`` inside it (``s0 < co < c < s1``):

- ``stride_time`` = ``s1 - s0`` (s); ``cadence`` = 120 / stride_time (steps/min);
- ``step_time`` = ``s1 - c`` (s): from the other foot's strike to this foot's;
- ``foot_off`` = ``stance`` = 100 (fo - s0) / T (% cycle), ``swing`` = 100 - stance;
- ``single_support`` = 100 (c - co) / T: the other foot in the air;
  ``double_support`` = 100 ((co - s0) + (fo - c)) / T;
- ``stride_length`` (m): the heel's travel along the direction of progression from
  ``s0`` to ``s1``; ``walking_speed`` = stride_length / stride_time (m/s);
- ``step_length`` (m): at ``s1``, this heel ahead of the other along the progression;
  ``step_width`` (m): at ``s1``, the horizontal distance between the heels across it.

Positions are converted to metres from the markers' unit. A parameter that needs an
event or a marker sample the trial lacks is NaN.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PARAMETERS", "UNITS", "cycle_parameters", "to_metres"]

UNITS = {"cadence": "steps/min", "walking_speed": "m/s", "stride_length": "m", "step_length": "m",
         "step_width": "m", "stride_time": "s", "step_time": "s", "stance": "%", "swing": "%",
         "single_support": "%", "double_support": "%", "foot_off": "% cycle"}
"""The unit of each spatiotemporal parameter (SI; phases in % of the cycle)."""
PARAMETERS = tuple(UNITS)
"""The spatiotemporal parameters of a cycle, in the report's order."""
_TO_M = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def to_metres(unit: str | None) -> float:
    """The factor from a marker unit (``"mm"``, ``"cm"``, ``"m"``; None: mm) to metres.

    Parameters
    ----------
    unit : str, optional
        The markers' unit; an unknown one counts as mm.

    Returns
    -------
    float
    """
    return _TO_M.get((unit or "mm").strip().lower(), 0.001)


def _first(times: np.ndarray, lo: float, hi: float) -> float:
    inside = times[(times > lo) & (times < hi)]
    return float(inside[0]) if inside.size else float("nan")


def _at(times: np.ndarray, pos: np.ndarray | None, t: float) -> np.ndarray:
    """Position (3,) at ``t`` by linear interpolation of finite samples, NaN when out of reach."""
    if pos is None or not np.isfinite(t):
        return np.full(3, np.nan)
    ok = np.isfinite(pos).all(axis=1)
    if ok.sum() < 2 or t < times[ok][0] or t > times[ok][-1]:
        return np.full(3, np.nan)
    return np.array([np.interp(t, times[ok], pos[ok, k]) for k in range(3)])


def cycle_parameters(start: float, end: float, foot_off: float, other_strikes, other_offs, *,
                     times=None, heel=None, other_heel=None, forward=None, lateral=None,
                     scale: float = 0.001) -> dict[str, float]:
    """The parameters of one cycle (module docstring), keyed as :data:`PARAMETERS`.

    Parameters
    ----------
    start, end, foot_off : float
        This side's strikes and foot off (s).
    other_strikes, other_offs : array_like
        The other foot's strikes and offs (s).
    times : array_like, shape (N,), optional
        Sample times (s) of ``heel`` and ``other_heel``.
    heel, other_heel : array_like, shape (N, 3), optional
        Heel positions in the file's unit, NaN where missing; without them the
        spatial parameters are NaN.
    forward, lateral : array_like, shape (3,)
        Unit horizontal directions of progression and across it.
    scale : float
        Metres per unit of the positions.
    """
    T = end - start
    so, sc = np.sort(np.asarray(other_offs, float)), np.sort(np.asarray(other_strikes, float))
    co = _first(so, start, end)
    c = _first(sc, co if np.isfinite(co) else start, end)
    out = {"cadence": 120.0 / T, "stride_time": T, "step_time": end - c,
           "stance": 100.0 * (foot_off - start) / T, "swing": 100.0 * (end - foot_off) / T,
           "single_support": 100.0 * (c - co) / T,
           "double_support": 100.0 * ((co - start) + (foot_off - c)) / T,
           "foot_off": 100.0 * (foot_off - start) / T}
    nan = float("nan")
    out.update(stride_length=nan, walking_speed=nan, step_length=nan, step_width=nan)
    if heel is not None and forward is not None:
        t = np.asarray(times, float)
        h0, h1 = _at(t, np.asarray(heel, float), start), _at(t, np.asarray(heel, float), end)
        o1 = _at(t, None if other_heel is None else np.asarray(other_heel, float), end)
        out["stride_length"] = float((h1 - h0) @ forward) * scale
        out["walking_speed"] = out["stride_length"] / T
        out["step_length"] = float((h1 - o1) @ forward) * scale
        out["step_width"] = abs(float((h1 - o1) @ lateral)) * scale
    return {k: float(out[k]) for k in PARAMETERS}

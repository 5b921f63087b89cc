"""Gait cycles from foot events, and curves normalised to 0-100 % of a cycle.

A cycle of one side runs from a foot strike to the next strike of that foot and
must hold a foot off of the same foot. :func:`find_cycles` keeps the cycles with a
foot off whose duration is within :data:`MAX_DURATION_DEVIATION` of the median
duration of the side's cycles and gives the others with the reason.
:func:`missing_strikes` lists the times at which the cadence predicts a strike that
the events do not have. :func:`normalise` samples a signal at :data:`N_SAMPLES`
evenly spaced instants of a cycle (linear interpolation in time); a gap longer than
:data:`MAX_GAP_FRAMES` frames stays NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Cycle", "find_cycles", "missing_strikes", "normalise", "N_SAMPLES", "MAX_GAP_FRAMES",
           "MAX_DURATION_DEVIATION", "PERCENT"]

#: Samples per normalised cycle (0, 1, ..., 100 %).
N_SAMPLES = 101
PERCENT = np.linspace(0.0, 100.0, N_SAMPLES)
"""The % of the cycle of each normalised sample: 0, 1, ... 100."""
#: Gaps up to this many frames are bridged by the linear interpolation; longer ones stay NaN.
MAX_GAP_FRAMES = 3
#: A cycle whose duration differs from the side's median by more than this share is excluded.
MAX_DURATION_DEVIATION = 0.30


@dataclass(frozen=True)
class Cycle:
    """One gait cycle: ``start`` and ``end`` strikes and the ``foot_off`` between (s)."""

    start: float
    end: float
    foot_off: float

    @property
    def duration(self) -> float:
        """Strike to next strike (s)."""
        return self.end - self.start


def find_cycles(strikes, offs) -> tuple[list[Cycle], list[tuple[int, float, str]]]:
    """Cycles of one side from its strike and foot-off times (s).

    Parameters
    ----------
    strikes, offs : sequence of float
        The side's foot strike and foot off times, seconds.

    Returns
    -------
    cycles : list of Cycle
        The kept cycles, in time order.
    excluded : list of (index, start_s, reason)
        The other strike-to-strike intervals: ``index`` counts all intervals from 0
        (so kept and excluded cycles share one numbering).
    """
    strikes = np.sort(np.asarray(strikes, dtype=float))
    offs = np.sort(np.asarray(offs, dtype=float))
    pairs = list(zip(strikes[:-1], strikes[1:]))
    if not pairs:
        return [], []
    median = float(np.median([b - a for a, b in pairs]))
    kept, excluded = [], []
    for k, (a, b) in enumerate(pairs):
        inside = offs[(offs > a) & (offs < b)]
        dev = (b - a) / median - 1.0
        if not inside.size:
            excluded.append((k, float(a), f"no foot off between the strikes at {a:.3f} s and {b:.3f} s"))
        elif abs(dev) > MAX_DURATION_DEVIATION:
            excluded.append((k, float(a), f"duration {b - a:.3f} s is {100 * dev:+.0f} % from the median "
                                          f"{median:.3f} s (limit {100 * MAX_DURATION_DEVIATION:.0f} %)"))
        else:
            kept.append((k, Cycle(float(a), float(b), float(inside[0]))))
    return kept, excluded


def missing_strikes(strikes, stride_s: float, first_s: float, last_s: float) -> list[float]:
    """Times (s) where a strike is due at a stride of ``stride_s`` but absent.

    Due are the strikes one stride after another (or before the first) that fall
    inside ``[first_s, last_s]``, the span of the trial's foot events of both sides,
    and any strike inside a gap longer than 1.5 strides.

    Parameters
    ----------
    strikes : sequence of float
        The side's strike times, seconds.
    stride_s : float
        The expected stride time, seconds.
    first_s, last_s : float
        The span of the trial's foot events, seconds.

    Returns
    -------
    list of float
    """
    s = np.sort(np.asarray(strikes, dtype=float))
    if not s.size or not stride_s > 0:
        return []
    due = []
    for a, b in zip(s[:-1], s[1:]):
        n = int(round((b - a) / stride_s))
        if (b - a) > 1.5 * stride_s:
            due += [a + k * (b - a) / n for k in range(1, n)]
    t = s[-1] + stride_s
    while t < last_s:
        due.append(t)
        t += stride_s
    t = s[0] - stride_s
    while t > first_s:
        due.append(t)
        t -= stride_s
    return sorted(float(x) for x in due)


def normalise(times, values, cycle: Cycle, rate: float) -> np.ndarray:
    """``values`` (shape (N,) at ``times`` s) at :data:`N_SAMPLES` instants from strike to strike.

    Linear interpolation in time between finite samples; where the instant falls in a
    run of more than :data:`MAX_GAP_FRAMES` missing samples (at ``rate`` Hz), or
    outside the signal, the result is NaN.

    Parameters
    ----------
    times : array_like, shape (N,)
        Sample times, seconds.
    values : array_like, shape (N,)
        The curve; NaN where missing.
    cycle : Cycle
        The cycle (its strike and next strike times).
    rate : float
        Sampling rate in Hz.

    Returns
    -------
    numpy.ndarray, shape (N_SAMPLES,)
    """
    t = np.asarray(times, dtype=float)
    v = np.asarray(values, dtype=float)
    grid = np.linspace(cycle.start, cycle.end, N_SAMPLES)
    ok = np.isfinite(v)
    if ok.sum() < 2:
        return np.full(N_SAMPLES, np.nan)
    out = np.interp(grid, t[ok], v[ok], left=np.nan, right=np.nan)
    tf = t[ok]
    # the finite samples around each instant; a hole wider than the gap limit stays a hole
    hi = np.clip(np.searchsorted(tf, grid, side="left"), 1, len(tf) - 1)
    span = tf[hi] - tf[hi - 1]
    out[span > (MAX_GAP_FRAMES + 1.5) / rate] = np.nan
    out[(grid < tf[0]) | (grid > tf[-1])] = np.nan
    return out

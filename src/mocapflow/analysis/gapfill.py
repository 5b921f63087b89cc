"""Gap filling of marker trajectories: linear, spline, pattern, rigid body, low-rank (PCA), and ``auto``.

:func:`fill_gaps` takes :class:`~mocapflow.data.Markers` and returns them filled, every filled
sample flagged (``Markers.filled``) and every gap listed (``Markers.fills``, ``fills_table()``);
:func:`fill_positions` does the same on a plain ``(N, M, 3)`` array (frames, markers, xyz; NaN
where missing) at ``rate`` Hz. A gap is
a run of missing frames ``[a, b)`` of one marker, anchored by the valid samples ``a-1`` and ``b``;
a gap at the start or end of the trial has one anchor, and only the methods that fill from other
markers fill it (``pattern``, ``rigid``, ``pca``, and so ``auto``), as Vicon Nexus fills edge gaps
with rigid and pattern fills: with one anchor, the correction that joins a fill to the data is
a constant instead of linear across the gap. Methods, per gap ``[a, b)`` of marker ``m``:

- ``linear``: the straight line between ``p(a-1)`` and ``p(b)``.
- ``spline``: a cubic spline through the valid samples of ``m`` around the gap (as many on
  each side as the gap is long, at least 4).
- ``pattern``: the donor marker's trajectory across the gap, ``p(t) = d(t) + o(t)``, the offset
  ``o = p - d`` linear between its values at ``a-1`` and ``b`` (Vicon Nexus's pattern fill).
  The donor is named, or the valid marker whose offset to ``m`` varies least.
- ``rigid``: three or more markers moving rigidly with ``m``; at each gap frame the cluster's
  least-squares rigid motion (Kabsch) from frame ``a-1`` carries ``p(a-1)``, the one from ``b``
  carries ``p(b)``, and the two are blended linearly across the gap. The cluster is given or
  found: the markers whose distance to ``m`` varies least (relative spread ≤ ``RIGID_SPREAD``).
- ``pca``: low-rank reconstruction from the other markers (Federolf 2013; Gløersen & Federolf
  2016, "PredictMissingMarkers"): positions relative to the predictors' centroid, standardised,
  principal components of the frames where ``m`` and its predictors are all seen (predictors
  weighted by their closeness to ``m``), the gap's coordinates from a least-squares fit of the
  first components to the predictors seen there; then, as for the pattern fill, the fit's
  residual at ``a-1`` and ``b`` is blended out across the gap so the fill joins the data.
- ``auto``: per gap, each applicable method is tried on test gaps: of the same length in the
  marker's own valid frames nearest the gap (up to ``AUTO_TRIALS``), and over the gap's own frames
  on the nearest markers seen there (up to ``AUTO_NEIGHBOURS``), a first round deciding when its
  best method is clear. A method's score is its mean log error ratio to each test's best (each at
  most ``AUTO_CAP``); of the methods within ``AUTO_MARGIN`` of the lowest score, the first in
  ``PREFERENCE`` fills the gap (``spline`` first on gaps up to ``SHORT_GAP_S``), and its error on
  the marker's own test gaps is the fill's estimate.

Every filled sample is flagged in the returned mask and every gap gets a :class:`Fill` record.
No library offers these fills on a NaN-gapped marker array (scipy interpolates one signal;
Kinetics Toolkit and pyomeca fill by interpolation only), hence this module; the linear
algebra is numpy's (SVD, least squares).

>>> import numpy as np
>>> t = np.arange(100) / 100.0
>>> m0 = np.stack([t, np.sin(2 * np.pi * t), 0 * t], axis=1)
>>> pos = np.stack([m0, m0 + 1, m0 + [0, 0, 2], m0 + [3, 0, 0]], axis=1)   # four markers of one body
>>> pos[40:60, 0] = np.nan
>>> out, mask, fills = fill_positions(pos, rate=100.0, method="rigid")
>>> float(np.abs(out[40:60, 0] - m0[40:60]).max()) < 1e-9, int(mask.sum()), fills[0].method
(True, 20, 'rigid')
"""

from __future__ import annotations

import functools
from typing import NamedTuple, Sequence

import numpy as np

from mocapflow.errors import ParameterError

__all__ = ["Fill", "fill_gaps", "fill_positions", "gaps_of", "METHODS", "RIGID_SPREAD", "AUTO_TRIALS"]

METHODS = ("linear", "spline", "pattern", "rigid", "pca", "auto")
"""The gap-filling methods."""

RIGID_SPREAD = 0.05
"""Largest relative spread (standard deviation / mean) of a marker's distance to the missing
one for it to count as moving rigidly with it."""

AUTO_TRIALS = 8
"""At most this many same-length test gaps ``auto`` cuts into the marker's own data per gap, the
nearest first (shorter ones, down by thirds, when the marker is not seen long enough for two)."""

AUTO_NEIGHBOURS = 4
"""At most this many of the nearest markers seen across a gap are cut over the gap's own frames as
``auto``'s test gaps there (the same phase of the movement)."""

AUTO_FIRST = (3, 1)
"""``auto``'s first round of tests: own test gaps, neighbours; the rest only when it is unclear."""

AUTO_CLEAR = 1.0
"""The first round decides when the second-best method's score is this much above the best's (a
mean log error ratio: e ≈ 2.7 times the error)."""

AUTO_CAP = 3.0
"""A test's log error ratio counts at most this much in a method's score (e³ ≈ 20 times the test's
best error): one test gap where a method fails, or where another is nearly exact, does not outweigh
the method's other tests (docs/gapfill.md)."""

AUTO_MARGIN = 0.1
"""``auto`` takes the preferred method among those whose score is within this of the best (a mean
log error ratio: about 10 %), the test gaps being few (docs/gapfill.md)."""

SHORT_GAP_S = 0.15
"""Gaps up to this long (s) prefer the spline, longer ones the low-rank fill (``PREFERENCE``)."""

PREFERENCE = ("pca", "rigid", "pattern", "spline", "linear")
"""The order in which ``auto`` prefers methods on long gaps (on short ones ``spline`` comes first)."""

PCA_VARIANCE = 0.995
"""Share of the variance kept by the principal components of a ``pca`` fill."""

PCA_PREDICTORS = 12
"""At most this many predictor markers (the closest seen) for a ``pca`` fill."""

PCA_KEEP = 0.01
"""A window of frames (a test gap, a gap's anchors) holding at most this share of a low-rank model's
training frames is not left out of it: the model would not change (a long trial's short gaps)."""


class Fill(NamedTuple):
    """One filled (or left) gap: marker index, frames ``[start, stop)``, the method used (``""`` if
    left unfilled), the estimated root-mean-square error (position units; NaN when unknown),
    the markers it was filled from, and why it was left (``""`` when filled)."""

    marker: int
    start: int
    stop: int
    method: str
    error: float
    donors: tuple[int, ...] = ()
    reason: str = ""


def gaps_of(valid: np.ndarray, edges: bool = False) -> list[tuple[int, int]]:
    """The gaps ``[start, stop)`` of a boolean validity column: the interior ones, and with
    ``edges`` the leading and trailing runs of False too (none in a column never valid).

    Parameters
    ----------
    valid : numpy.ndarray of bool, shape (N,)
        True where a frame holds a sample.
    edges : bool
        Also the gaps at the start and the end.

    Returns
    -------
    list of tuple of (int, int)
        Frame ranges, in order.

    Examples
    --------
    >>> gaps_of(np.array([False, True, False, False, True, False]))
    [(2, 4)]
    >>> gaps_of(np.array([False, True, False, False, True, False]), edges=True)
    [(0, 1), (2, 4), (5, 6)]
    """
    v = np.asarray(valid, dtype=np.int8)
    if not v.any():
        return []
    change = np.flatnonzero(np.diff(np.concatenate(([1], v, [1]))))
    runs = list(zip(change[0::2].tolist(), change[1::2].tolist()))
    return [(a, b) for a, b in runs if edges or (a > 0 and b < v.size)]


def _ends(a: int, b: int, n: int) -> tuple[int, ...]:
    """The anchors of gap ``[a, b)`` in ``n`` frames: the valid frames ``a-1`` and ``b`` that exist."""
    return tuple(f for f in (a - 1, b) if 0 <= f < n)


def _window(a: int, b: int, ends: tuple[int, ...]) -> tuple[int, int]:
    """The frames ``[lo, hi)`` a fill is computed over: the gap and its anchors."""
    return min(a, *ends), max(b - 1, *ends) + 1


# ------------------------------------------------------------------------------------- the methods
def _linear(pos: np.ndarray, m: int, a: int, b: int) -> np.ndarray:
    w = (np.arange(a, b) - (a - 1))[:, None] / (b - (a - 1))
    return pos[a - 1, m] * (1 - w) + pos[b, m] * w


def _spline(pos: np.ndarray, valid: np.ndarray, m: int, a: int, b: int) -> np.ndarray:
    k = max(4, b - a)
    before = np.flatnonzero(valid[max(0, a - 4 * k):a, m])[-k:] + max(0, a - 4 * k)
    after = np.flatnonzero(valid[b:b + 4 * k, m])[:k] + b
    idx = np.concatenate([before, after])
    if idx.size < 4:
        return _linear(pos, m, a, b)
    return _spline_weights(tuple((idx - a).tolist()), b - a) @ pos[idx, m]


@functools.lru_cache(maxsize=512)
def _spline_weights(knots: tuple[int, ...], length: int) -> np.ndarray:
    """``(length, len(knots))``: the cubic spline (scipy's ``CubicSpline``, not-a-knot) through samples
    at frames ``knots`` (relative to the gap's first frame) evaluated on the gap, as weights of those
    samples: the spline is linear in them, and test gaps share their pattern of knots."""
    from scipy.interpolate import CubicSpline  # on first use: 0.7 s to import, which every `mocapflow run` paid

    x = np.asarray(knots, dtype=np.float64)
    return CubicSpline(x, np.eye(x.size), axis=0)(np.arange(length))


def _blend_out(fit: np.ndarray, pos: np.ndarray, m: int, a: int, b: int, ends: tuple[int, ...]) -> np.ndarray:
    """``fit`` over the gap's window (:func:`_window`) corrected so that it meets marker ``m`` at the
    anchors ``ends``: linearly across the gap between two, by a constant from one; the gap's part."""
    lo, _ = _window(a, b, ends)
    at = [e - lo for e in ends]
    miss = pos[list(ends), m] - fit[at]  # (len(ends), 3)
    if len(ends) == 2:
        w = (np.arange(fit.shape[0]) - at[0])[:, None] / (at[1] - at[0])
        fit = fit + miss[0] * (1 - w) + miss[1] * w
    else:
        fit = fit + miss[0]
    return fit[a - lo:b - lo]


def _pattern(pos: np.ndarray, m: int, d: int, a: int, b: int, ends: tuple[int, ...]) -> np.ndarray:
    lo, hi = _window(a, b, ends)
    return _blend_out(pos[lo:hi, d], pos, m, a, b, ends)


def _centroid(x: np.ndarray) -> np.ndarray:
    """``x.mean(axis=-2)`` of ``(..., K, 3)`` positions, summed marker by marker as numpy sums that
    axis (the same value), 2 x faster than numpy's reduction there."""
    total = x[..., 0, :].copy()
    for k in range(1, x.shape[-2]):
        total += x[..., k, :]
    return total / x.shape[-2]


def _kabsch(ref: np.ndarray, cur: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotation ``R`` and centroids with ``cur ≈ (ref - ref_c) @ R.T + cur_c``; ``ref``, ``cur``
    ``(..., K, 3)``, broadcast against each other."""
    ref_c, cur_c = _centroid(ref)[..., None, :], _centroid(cur)[..., None, :]
    h = np.swapaxes(ref - ref_c, -1, -2) @ (cur - cur_c)
    u, _, vt = np.linalg.svd(h, full_matrices=False)  # square: the same factors, less work
    v_ut = np.swapaxes(vt, -1, -2) @ np.swapaxes(u, -1, -2)  # the rotation when it is one (det +1)
    vt[..., 2, :] *= np.sign(_det3(v_ut))[..., None]  # a reflection: flip the least singular direction
    return np.swapaxes(vt, -1, -2) @ np.swapaxes(u, -1, -2), ref_c, cur_c


def _det3(a: np.ndarray) -> np.ndarray:
    """The determinants of ``(..., 3, 3)`` matrices, elementwise (no LAPACK call per matrix)."""
    return (a[..., 0, 0] * (a[..., 1, 1] * a[..., 2, 2] - a[..., 1, 2] * a[..., 2, 1])
            - a[..., 0, 1] * (a[..., 1, 0] * a[..., 2, 2] - a[..., 1, 2] * a[..., 2, 0])
            + a[..., 0, 2] * (a[..., 1, 0] * a[..., 2, 1] - a[..., 1, 1] * a[..., 2, 0]))


def _rigid(pos: np.ndarray, m: int, cluster: Sequence[int], a: int, b: int, ends: tuple[int, ...]) -> np.ndarray:
    lo, hi = _window(a, b, ends)
    span = pos[a:b].take(cluster, axis=1)  # (n, K, 3): the gap's frames (the anchors need no fit)
    k = len(ends)
    refs = pos.take(ends, axis=0).take(cluster, axis=1)[:, None]  # (k, 1, K, 3): the cluster at the anchors
    rot, ref_c, cur_c = _kabsch(refs, span[None])  # broadcast: (k, n, 3, 3)
    p = pos[list(ends), m][:, None, None, :]  # (k, 1, 1, 3)
    out = ((p - ref_c) @ np.swapaxes(rot, -1, -2) + cur_c)[:, :, 0]  # (k, n, 3): carried from each
    if k == 2:
        w = (np.arange(a - lo, b - lo) / (hi - lo - 1))[:, None]
        return out[0] * (1 - w) + out[1] * w
    return out[0]


class _LowRank:
    """The ``pca`` model of one marker from one set of predictors: the sums over the training frames
    (target and predictors all seen) of the standardisable positions relative to the predictors'
    centroid, so that the model without any window of frames (a test gap, the gap's anchors) is a
    downdate of those sums and one small eigendecomposition, not a new pass over the trial."""

    def __init__(self, pos: np.ndarray, stat: "_Stat", m: int, predictors: Sequence[int]) -> None:
        self.pos, self.m, self.cols = pos, m, list(predictors) + [m]
        rows = np.flatnonzero(stat.valid[:, m] & stat.valid.take(predictors, axis=1).all(axis=1))
        self.frames = rows * stat.step  # the training frames, increasing
        x = stat.pos.take(self.cols, axis=1)  # (T, K+1, 3); take: 10 x faster than [rows, cols]
        if rows.size < x.shape[0]:
            x = x.take(rows, axis=0)
        x = self.rows = (x - _centroid(x[:, :-1])[:, None]).reshape(rows.size, -1)  # (T, 3(K+1))
        self.count, self.s1, self.s2 = x.shape[0], x.sum(axis=0), x.T @ x
        k = len(predictors)
        if self.count:
            d = x.reshape(x.shape[0], k + 1, 3)
            d = d[:, :-1] - d[:, -1:]
            d *= d
            dist = np.sqrt(np.mean(d[..., 0] + d[..., 1] + d[..., 2], axis=0))  # as np.sum(axis=2), 3 x faster
        else:
            dist = np.ones(k)
        w = np.repeat(np.exp(-(dist / max(float(dist.mean()), 1e-12)) ** 2 / 2), 3)
        self.weight = np.concatenate([w / max(float(w.max()), 1e-300), np.ones(3)])
        self.fits: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}  # by rows left out

    def components(self, x_out: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The mean and the standardising weights of the training rows without ``x_out``, and the
        ``(3K, 3)`` matrix that maps a frame's standardised predictors to its standardised target: the
        least-squares fit of the principal components that keep ``PCA_VARIANCE`` of the variance to the
        predictors (their pseudo-inverse, as ``lstsq`` cuts it off), then the components' target rows."""
        count = self.count - x_out.shape[0]
        mean = (self.s1 - x_out.sum(axis=0)) / count
        cov = (self.s2 - x_out.T @ x_out) / count - np.outer(mean, mean)
        std = np.sqrt(np.clip(np.diag(cov), 0, None))
        std[std < 1e-9] = 1.0
        scale = self.weight / std
        vals, vecs = np.linalg.eigh(cov * np.outer(scale, scale))
        vals, vecs = np.clip(vals[::-1], 0, None), vecs[:, ::-1]
        share = np.cumsum(vals) / max(float(vals.sum()), 1e-300)
        k = int(min(np.searchsorted(share, PCA_VARIANCE) + 1, len(self.cols) * 3 - 4))
        basis = vecs[:, :k]
        return mean, scale, np.linalg.pinv(basis[:-3], rtol=None).T @ basis[-3:].T

    def fill(self, a: int, b: int, ends: tuple[int, ...], lo: int, hi: int) -> np.ndarray | None:
        """The gap ``[a, b)`` (anchors ``ends``) filled by the model trained without frames ``[lo, hi)``."""
        i, j = np.searchsorted(self.frames, [lo, hi])
        if self.count - (j - i) < max(10, 2 * len(self.cols)):
            return None
        if j - i <= PCA_KEEP * self.count:  # too few frames to leave out to change the model
            i = j = 0
        if (i, j) not in self.fits:
            self.fits = {(0, 0): self.fits[(0, 0)]} if (0, 0) in self.fits else {}
            self.fits[(i, j)] = self.components(self.rows[i:j])
        mean, scale, predict = self.fits[(i, j)]
        first, last = _window(a, b, ends)
        x_gap = self.pos[first:last].take(self.cols, axis=1)
        centroid = _centroid(x_gap[:, :-1])
        z_known = (((x_gap - centroid[:, None]).reshape(last - first, -1) - mean) * scale)[:, :-3]
        fit = (z_known @ predict) / scale[-3:] + mean[-3:] + centroid
        return _blend_out(fit, self.pos, self.m, a, b, ends)


# ------------------------------------------------------------------------------------- choosing
STAT_FRAMES = 1000
"""Marker statistics (distance spreads, the low-rank models' sums) are taken over at most about this
many frames, evenly spaced: enough for a trial's covariances, and a long trial costs no more."""


class _Stat:
    """Every ``step``-th frame of the positions and their validity as given (before any test gap is
    cut): what marker statistics and the low-rank models are learnt from; and the distance
    statistics of the pairs of markers (:func:`_spread`), each pair's computed once (they are the
    same from either end)."""

    def __init__(self, pos: np.ndarray, valid: np.ndarray) -> None:
        self.step = max(1, -(-pos.shape[0] // STAT_FRAMES))
        self.pos, self.valid = pos[::self.step].copy(), valid[::self.step].copy()
        n_markers = pos.shape[1]
        self._pairs = np.full((3, n_markers, n_markers), np.nan)  # relative spread, offset spread, mean distance
        self._done = np.eye(n_markers, dtype=bool)

    def spread(self, m: int, others: np.ndarray) -> np.ndarray:
        """:func:`_spread` of marker ``m`` to ``others`` (``(3, K)``), from the pairs known so far."""
        need = others[~self._done[m, others]]
        if need.size:
            self._pairs[:, m, need] = self._pairs[:, need, m] = _spread(self, m, need)
            self._done[m, need] = self._done[need, m] = True
        return self._pairs[:, m, others]


def _spread(stat: _Stat, m: int, others: np.ndarray) -> np.ndarray:
    """Per marker of ``others`` over the frames where it and ``m`` are both seen (every
    ``stat.step``-th): the relative spread of its distance to ``m``, the spread of its offset to
    ``m`` and the mean distance (position units); ``inf`` where they are seen together on fewer
    than 3 frames."""
    pos, valid = stat.pos, stat.valid
    both = (valid[:, [m]] & valid[:, others]).astype(np.float64)  # (N, K)
    diff = np.nan_to_num(pos[:, others] - pos[:, [m]]) * both[..., None]
    count = both.sum(axis=0)
    c = np.maximum(count, 1.0)
    dist = np.sqrt(np.einsum("nkc,nkc->nk", diff, diff))
    mean = dist.sum(axis=0) / c
    rel = np.sqrt(np.maximum((dist ** 2).sum(axis=0) / c - mean ** 2, 0.0)) / np.maximum(mean, 1e-12)
    m1 = diff.sum(axis=0) / c[:, None]
    off = np.sqrt(np.maximum(np.einsum("nkc,nkc->k", diff, diff) / c - np.sum(m1 ** 2, axis=1), 0.0))
    return np.where(count < 3, np.inf, np.stack([rel, off, mean]))


class _Context:
    """What the methods of one marker's gaps share: the donors ranked for each method, and the
    low-rank models by predictor set."""

    def __init__(self, pos, valid, stat, m, donor, cluster):
        self.pos, self.valid, self.stat, self.m = pos, valid, stat, m
        self.donor, self.cluster = donor, cluster
        self.models: dict[tuple[int, ...], _LowRank] = {}
        self._orders: tuple[list[int], list[int], list[int]] | None = None

    def orders(self) -> tuple[list[int], list[int], list[int]]:
        """The other markers ranked for ``pattern`` (steadiest offset first), ``rigid`` (steadiest
        distance first, only those within RIGID_SPREAD) and ``pca`` (nearest first); computed once."""
        if self._orders is None:
            others = np.array([o for o in range(self.pos.shape[1]) if o != self.m], dtype=int)
            rel, off, near = self.stat.spread(self.m, others)
            keep = np.isfinite(near)
            others, rel, off, near = others[keep], rel[keep], off[keep], near[keep]
            by_rel = np.argsort(rel, kind="stable")
            self._orders = (others[np.argsort(off, kind="stable")].tolist(),
                            [int(others[i]) for i in by_rel if rel[i] <= RIGID_SPREAD],
                            others[np.argsort(near, kind="stable")].tolist())
        return self._orders

    def donors_for(self, method: str, a: int, b: int, ends: tuple[int, ...]) -> tuple[int, ...] | None:
        """The markers ``method`` fills gap ``[a, b)`` from (``()``: none needed), or None if it cannot:
        ``linear`` and ``spline`` need both anchors, the others markers seen over the whole window."""
        if method in ("linear", "spline"):
            return () if len(ends) == 2 else None
        seen = self.valid[slice(*_window(a, b, ends))].all(axis=0)
        if method == "pattern":
            if self.donor is not None:
                return (self.donor,) if seen[self.donor] else None
            pick = [o for o in self.orders()[0] if seen[o]][:1]
            return tuple(pick) or None
        if method == "rigid":
            if self.cluster is not None:
                return tuple(self.cluster) if seen[list(self.cluster)].all() else None
            pick = [o for o in self.orders()[1] if seen[o]][:4]
            return tuple(pick) if len(pick) >= 3 else None
        if method == "pca":
            pick = [o for o in self.orders()[2] if seen[o]][:PCA_PREDICTORS]
            return tuple(pick) if len(pick) >= 2 else None
        raise ParameterError(f"unknown gap-filling method {method!r}")

    def fill(self, method: str, a: int, b: int, ends: tuple[int, ...], donors: tuple[int, ...],
             exclude: tuple[int, int] | None = None):
        """Marker ``m`` over ``[a, b)`` from the anchors ``ends`` by ``method`` (``None`` if it cannot);
        ``exclude``: frames the low-rank model must not learn from (default the gap and its anchors)."""
        pos, m = self.pos, self.m
        if method == "linear":
            return _linear(pos, m, a, b)
        if method == "spline":
            return _spline(pos, self.valid, m, a, b)
        if method == "pattern":
            return _pattern(pos, m, donors[0], a, b, ends)
        if method == "rigid":
            return _rigid(pos, m, donors, a, b, ends)
        lo, hi = exclude or (a - 1, b + 1)
        return self.model(donors).fill(a, b, ends, lo, hi)

    def model(self, predictors: tuple[int, ...]) -> _LowRank:
        """The low-rank model of ``m`` from ``predictors``, learnt on first use from the data as given
        (a test gap is left out by a downdate)."""
        if predictors not in self.models:
            self.models[predictors] = _LowRank(self.pos, self.stat, self.m, predictors)
        return self.models[predictors]


def _trial_gaps(valid: np.ndarray, m: int, length: int, around: int, count: int) -> list[tuple[int, int]]:
    """Up to ``count`` test gaps ``[s, s+length)`` in marker ``m``'s valid frames (with a valid
    frame on each side), the nearest to frame ``around`` first, not overlapping each other."""
    window = length + 2
    reach = 4 * count * window  # look near the gap first: the whole trial only if that is too few
    lo = max(0, around - reach)
    near = _trial_gaps(valid[lo:around + reach], m, length, around - lo, count) if lo or around + reach < len(valid) \
        else []
    if len(near) == count and max(abs(s + lo - around) for s, _ in near) < reach - window - 1:
        return [(s + lo, e + lo) for s, e in near]  # what the whole trial gives: all nearer starts were seen
    col = valid[:, m]
    n = col.size
    if n < length + 2:
        return []
    # s is a start when col[s-1 : s+length+1] is all valid
    csum = np.concatenate(([0], np.cumsum(col)))
    full = (csum[window:] - csum[:-window]) == window  # full[i]: frames i..i+window-1 valid
    starts = np.flatnonzero(full) + 1
    if starts.size == 0:
        return []
    starts = starts[np.argsort(np.abs(starts - around), kind="stable")]
    free = np.ones(starts.size, bool)  # not overlapping a test gap picked
    picked: list[int] = []
    while len(picked) < count and free.any():
        s = int(starts[np.argmax(free)])  # the nearest start left
        picked.append(s)
        free &= np.abs(starts - s) >= window
    return [(s, s + length) for s in picked]


def _test_errors(ctx: _Context, candidates: dict, trials, ends: tuple[int, ...], a: int, b: int
                 ) -> list[dict[str, float]]:
    """Per test gap ``(s, e)`` of ``trials``: each candidate method's mean squared error there on
    marker ``ctx.m``, filled from the anchors that gap ``[a, b)`` has (``ends``: both sides, or
    the one an edge gap has), the test gap cut in place and put back (a method missing where it
    cannot fill)."""
    pos, valid, m = ctx.pos, ctx.valid, ctx.m
    out = []
    for s, e in trials:
        like = tuple(s - 1 if f < a else e for f in ends)
        window = slice(*_window(s, e, like))
        truth = pos[s:e, m].copy()
        pos[s:e, m], valid[s:e, m] = np.nan, False  # cut the test gap, in place ...
        errs = {}
        try:
            for method, donors in candidates.items():
                if donors and not valid[window, list(donors)].all():
                    continue
                got = ctx.fill(method, s, e, like, donors, exclude=(s - 1, e + 1))
                if got is not None:
                    d = got - truth
                    d *= d
                    errs[method] = float(np.mean(d[:, 0] + d[:, 1] + d[:, 2]))  # as np.sum(axis=1), faster
        finally:
            pos[s:e, m], valid[s:e, m] = truth, True  # ... and put back
        out.append(errs)
    return out


def _candidates(ctx: _Context, a: int, b: int, ends: tuple[int, ...]) -> dict[str, tuple[int, ...]]:
    """The methods ``auto`` may use on gap ``[a, b)``, with their donors (``linear`` only where the
    spline is no choice: it never fitted a walk's gap better, docs/gapfill.md; neither on an edge)."""
    out = {}
    for method in PREFERENCE:
        donors = ctx.donors_for(method, a, b, ends)
        if donors is not None:
            out[method] = donors
    if "spline" in out:
        out.pop("linear", None)
    return out


def _scores(tests: list[dict[str, float]], methods) -> dict[str, float]:
    """Each method's mean over ``tests`` of ``log(its error / the test's lowest error)``, each at most
    ``AUTO_CAP`` (0 for a method best on every test), over the tests where it could fill."""
    logs: dict[str, list[float]] = {k: [] for k in methods}
    for errs in tests:
        here = {k: v for k, v in errs.items() if k in logs}
        if not here:
            continue
        low = min(here.values())
        for k, v in here.items():
            logs[k].append(min(float(np.log((v + 1e-300) / (low + 1e-300))), AUTO_CAP))
    return {k: float(np.mean(v)) for k, v in logs.items() if v}


def _auto(ctx: _Context, a: int, b: int, ends: tuple[int, ...], short: bool, context
          ) -> tuple[str, np.ndarray, float, tuple[int, ...]] | None:
    """``(method, values, estimated error, donors)`` for gap ``[a, b)`` of ``ctx.m`` with anchors
    ``ends`` (one for a gap at the start or end of the trial: then its test gaps are filled from
    the same side), or None.

    The methods are tried on two kinds of test gaps: of the same length in the marker's own data
    nearest the gap (``AUTO_TRIALS``), and on the nearest markers seen across the gap, cut over the
    gap's own frames (``AUTO_NEIGHBOURS``; ``context(k)`` gives marker ``k``'s context). A first
    round of ``AUTO_FIRST`` decides when its best method is clear by ``AUTO_CLEAR``; otherwise all
    tests are made. Of the methods within ``AUTO_MARGIN`` of the best score (:func:`_scores`) the
    first in the preference fills the gap; its error on the marker's own test gaps is the estimate."""
    preference = ("spline",) + tuple(k for k in PREFERENCE if k != "spline") if short else PREFERENCE
    candidates = _candidates(ctx, a, b, ends)
    length = b - a
    own = _trial_gaps(ctx.valid, ctx.m, length, (a + b) // 2, AUTO_TRIALS)
    while len(own) < 2 and length > 1:  # a short marker: test on shorter gaps than the real one
        length = max(1, 2 * length // 3)
        own = _trial_gaps(ctx.valid, ctx.m, length, (a + b) // 2, AUTO_TRIALS)
    window = slice(*_window(a, b, ends))
    near = [k for k in ctx.orders()[2] if ctx.valid[window, k].all()][:AUTO_NEIGHBOURS]
    own_tests: list[dict[str, float]] = []
    near_tests: list[dict[str, float]] = []

    def more(n_own: int, n_near: int) -> dict[str, float]:
        own_tests.extend(_test_errors(ctx, candidates, own[len(own_tests):n_own], ends, a, b))
        for k in near[len(near_tests):n_near]:
            other = context(k)
            methods = {method: other.donors_for(method, a, b, ends) for method in candidates}
            methods = {method: d for method, d in methods.items() if d is not None}
            near_tests.extend(_test_errors(other, methods, [(a, b)], ends, a, b))
        return _scores(own_tests + near_tests, candidates)

    scores = more(*AUTO_FIRST)
    ranked = sorted(scores.values())
    if len(ranked) < 2 or ranked[1] - ranked[0] < AUTO_CLEAR:
        scores = more(AUTO_TRIALS, AUTO_NEIGHBOURS)
    low = min(scores.values(), default=np.inf)
    order = sorted(scores, key=lambda k: (scores[k] > low + AUTO_MARGIN, preference.index(k)))
    order += [k for k in preference if k in candidates and k not in scores]  # untested
    for method in order:
        got = ctx.fill(method, a, b, ends, candidates[method])
        if got is not None:
            own_errs = [t[method] for t in own_tests if method in t]
            error = float(np.sqrt(np.mean(own_errs))) if own_errs else np.nan
            return method, got, error, candidates[method]
    return None


# ------------------------------------------------------------------------------------- the function
def fill_gaps(markers, *, method: str = "auto", max_gap: float | None = None, only=None, donor=None,
              cluster=None, edges: bool = True):
    """Markers with their gaps filled, each filled sample flagged.

    Parameters
    ----------
    markers : Markers
    method, max_gap, edges
        As in :func:`fill_positions`.
    only : sequence of str or int, optional
        Fill only these markers (labels or indices; default all).
    donor : str or int, optional
        The donor marker of ``pattern``.
    cluster : sequence of str or int, optional
        The rigid cluster of ``rigid``.

    Returns
    -------
    Markers
        ``positions`` filled, ``filled`` (N, M) True where a sample was filled (added to any
        earlier flags), ``fills`` the :class:`Fill` records (``fills_table()`` as a table),
        residuals 0 where filled (C3D's mark of a computed sample).
    """
    pick = None if only is None else [markers.index(x) for x in only]
    out, mask, fills = fill_positions(markers.positions, rate=markers.rate, method=method, max_gap=max_gap,
                                      markers=pick, donor=None if donor is None else markers.index(donor),
                                      cluster=None if cluster is None else [markers.index(c) for c in cluster],
                                      edges=edges)
    return markers.with_filled(out, mask, fills)


def fill_positions(positions, *, rate: float, method: str = "auto", max_gap: float | None = None,
                   markers: Sequence[int] | None = None, donor: int | None = None,
                   cluster: Sequence[int] | None = None, edges: bool = True
                   ) -> tuple[np.ndarray, np.ndarray, list[Fill]]:
    """Fill the gaps of marker trajectories given as an array.

    Parameters
    ----------
    positions : array_like, shape (N, M, 3)
        NaN where a marker is missing.
    rate : float
        Hz (``max_gap`` is in seconds).
    method : {"auto", "linear", "spline", "pattern", "rigid", "pca"}
    max_gap : float, optional
        Gaps longer than this (s) stay NaN (listed with the reason); ``None``: no limit.
    markers : sequence of int, optional
        Fill only these markers (default all).
    donor : int, optional
        The donor marker of ``pattern`` (default: chosen per gap).
    cluster : sequence of int, optional
        The rigid cluster of ``rigid`` (at least 3 markers; default: found per gap). A cluster
        whose distances to the marker vary by more than ``RIGID_SPREAD`` is a ParameterError.
    edges : bool, default True
        Fill the gaps at the start and end of the trial too, from their one side: ``pattern``,
        ``rigid`` and ``pca`` can (``auto`` chooses among them, tested from the same side);
        ``linear`` and ``spline`` leave them, with the reason.

    Returns
    -------
    filled : ndarray, shape (N, M, 3)
    mask : ndarray of bool, shape (N, M)
        True where a sample was filled.
    fills : list of Fill
        One per gap of the markers asked for (interior, and at the edges with ``edges``), filled or not.
    """
    pos = np.array(positions, dtype=np.float64, order="C")  # frames outermost: a gap's window is one block
    if pos.ndim != 3 or pos.shape[2] != 3:
        raise ParameterError(f"positions must have shape (frames, markers, 3); got {pos.shape}")
    if method not in METHODS:
        raise ParameterError(f"method must be one of {list(METHODS)}; got {method!r}")
    rate = float(rate)
    if not np.isfinite(rate) or rate <= 0:
        raise ParameterError(f"rate must be a positive number of Hz; got {rate}")
    if max_gap is not None and (not np.isfinite(max_gap) or max_gap <= 0):
        raise ParameterError(f"max_gap must be a positive number of seconds or None (no limit); got {max_gap}")
    n, n_markers = pos.shape[:2]
    valid = np.isfinite(pos).all(axis=2)
    pos[~valid] = np.nan
    todo = range(n_markers) if markers is None else [int(i) for i in markers]
    for i in todo:
        if not 0 <= i < n_markers:
            raise ParameterError(f"marker index {i} out of range 0..{n_markers - 1}")
    for name, idx in (("donor", [] if donor is None else [donor]), ("cluster", list(cluster or []))):
        for i in idx:
            if not 0 <= int(i) < n_markers:
                raise ParameterError(f"{name} marker index {i} out of range 0..{n_markers - 1}")
    if cluster is not None and len(set(cluster)) < 3:
        raise ParameterError(f"a rigid cluster needs at least 3 markers; got {list(cluster)}")
    if method in ("pattern", "rigid", "pca") and n_markers < 2:
        raise ParameterError(f"method {method!r} fills from other markers; there is only one")
    out = pos.copy()
    mask = np.zeros((n, n_markers), dtype=bool)
    fills: list[Fill] = []
    stat = _Stat(pos, valid)
    contexts: dict[int, _Context] = {}  # a marker's donors and models, shared when it is a neighbour's test

    def context(k: int) -> _Context:
        if k not in contexts:
            contexts[k] = _Context(pos, valid, stat, k, None, None)
        return contexts[k]

    for m in todo:
        if not valid[:, m].any():
            if markers is not None:
                raise ParameterError(f"marker {m} has no valid sample to fill from")
            fills.append(Fill(m, 0, n, "", np.nan, (), "no valid sample"))
            continue
        gaps = gaps_of(valid[:, m], edges=edges)
        if not gaps:
            continue
        if cluster is not None:
            if m in cluster:
                raise ParameterError(f"marker {m} is in its own rigid cluster {list(cluster)}")
            rel = stat.spread(m, np.asarray(cluster, dtype=int))[0]
            if np.any(rel > RIGID_SPREAD):
                worst = int(np.asarray(cluster)[np.argmax(rel)])
                raise ParameterError(f"cluster {list(cluster)} is not rigid with marker {m}: the distance to "
                                     f"marker {worst} varies by {100 * float(rel.max()):.1f} % "
                                     f"(at most {100 * RIGID_SPREAD:.0f} %)")
        ctx = context(m) if donor is None and cluster is None else \
            _Context(pos, valid, stat, m, donor, [int(c) for c in cluster] if cluster is not None else None)
        for a, b in gaps:
            ends = _ends(a, b, n)
            if max_gap is not None and (b - a) / rate > max_gap + 1e-12:  # as long as the table says
                fills.append(Fill(m, a, b, "", np.nan, (), f"longer than max_gap ({max_gap:g} s)"))
                continue
            if method == "auto":
                chosen = _auto(ctx, a, b, ends, (b - a) / rate <= SHORT_GAP_S + 1e-12, context)
                if chosen is None:
                    fills.append(Fill(m, a, b, "", np.nan, (), "no method applies"))
                    continue
                used, values, error, donors = chosen
            else:
                donors = ctx.donors_for(method, a, b, ends)
                values = None if donors is None else ctx.fill(method, a, b, ends, donors)
                if values is None:
                    fills.append(Fill(m, a, b, "", np.nan, (), _why_not(method, len(ends) < 2)))
                    continue
                used, error = method, np.nan
            out[a:b, m] = values
            mask[a:b, m] = True
            fills.append(Fill(m, a, b, used, float(error), tuple(int(d) for d in donors)))
    return out, mask, fills


def _why_not(method: str, edge: bool) -> str:
    if edge and method in ("linear", "spline"):
        return f"at the start or end of the trial: {method} needs a sample on both sides"
    return {"pattern": "no donor marker seen across the gap",
            "rigid": f"no 3 markers seen across the gap and rigid with it (spread ≤ {100 * RIGID_SPREAD:.0f} %)",
            "pca": "too few predictor markers or frames seen with it"}.get(method, "cannot fill")

"""Cubic smoothing splines of equally spaced samples, the smoothing chosen per column by
generalised cross-validation (GCV), exactly and for many columns at once.

Written by hand because :func:`scipy.interpolate.make_smoothing_spline` has the spline but not a
usable search for it: its GCV evaluates the influence matrix's trace with Python loops at every
step of a scalar search, one column at a time (about 170 ms for 300 samples), and that search
(bounded Brent over ``(0, n)`` with an absolute tolerance of 1e-5) stops far from the minimum
when the penalty is small, as it is for marker data (1e-8 to 1e-6 s³ at 100 Hz). The objective and
the meaning of ``lam`` are scipy's: the natural cubic spline ``f`` minimising
``sum((y - f)**2) + lam * integral(f''**2 dt)``.

Reinsch form, with ``h`` the sample spacing, ``D`` the ``(n - 2, n)`` second-difference matrix and
``alpha = lam / h**3``: ``f = y - alpha D^T g`` with ``(T + alpha D D^T) g = D y``, where
``T = tridiag(1, 4, 1) / 6``, a pentadiagonal symmetric positive definite system (LAPACK
``pbtrf``/``pbtrs``). ``n - tr A = alpha * tr(M^-1 D D^T)`` with ``M = T + alpha D D^T`` needs only the
five central bands of ``M^-1``, which the recursion of Hutchinson & de Hoog (1985, Numer. Math.
47, 99-106) gives from the banded Cholesky factor in O(n); it does not depend on ``y``, so one pass
serves every column, and it runs over many ``alpha`` at once. Then
``GCV = n * ||D^T g||**2 / tr(M^-1 D D^T)**2`` (``alpha`` cancels), finite down to ``alpha = 0``.
Each column's ``alpha`` is taken from a log grid (``GRID_STEP`` decades) and refined by safeguarded
parabolic steps in ``log alpha``, all columns together. The solves for ``||D^T g||**2`` and the traces
run in the Rust kernel (``native/src/spline.rs``: a row's columns side by side, where LAPACK's
``pbtrs`` solves one column after another; 20 times faster on 93 columns of 4 096 samples) when it is
built, else in the numpy here, which gives the same values to 1e-9 (relative).

>>> rng = np.random.default_rng(0)
>>> t = np.arange(300) / 100.0
>>> clean = np.sin(2 * np.pi * t)
>>> f, lam = smooth(clean + rng.normal(0, 0.05, t.size), spacing=0.01)
>>> round(float(np.sqrt(np.mean((f - clean) ** 2))), 3), round(float(lam), 5)
(0.014, 0.00023)
"""

from __future__ import annotations

import numpy as np

from mocapflow import native
from mocapflow.errors import ParameterError

__all__ = ["smooth", "gcv", "ALPHA_RANGE", "GRID_STEP"]

ALPHA_RANGE = (1e-4, 1e10)
"""The search range of ``alpha = lam / h**3`` (dimensionless): from nearly interpolating (a cut-off
above Nyquist) to a window of about 300 samples (``alpha ** 0.25``); beyond it the system's
condition number (about ``48 * alpha``) leaves too few digits."""

GRID_STEP = 0.25
"""Decades between the grid values of ``alpha`` before refinement."""

_TOL = 1e-3
"""Refinement stops when each column's bracket in ``log10(alpha)`` is narrower (0.2 %)."""

_SETTLE = 0.1
"""A column whose parabola (over a bracket narrower than this, in decades) has its lowest point
within ``_TOL / 4`` of its best point is done."""

_GOLD = 0.3819660112501051


def smooth(y, *, spacing: float, lam=None) -> tuple[np.ndarray, np.ndarray]:
    """The cubic smoothing spline through each column of ``y`` at its samples.

    Parameters
    ----------
    y : array_like, shape (n, k) or (n,)
        Finite samples, ``n >= 5``, equally spaced.
    spacing : float
        Sample spacing ``h`` (s).
    lam : float or array_like of shape (k,), optional
        Penalty weight (s³), as :func:`scipy.interpolate.make_smoothing_spline` takes it;
        ``None`` chooses each column's by GCV.

    Returns
    -------
    f : ndarray, the shape of ``y``
        The spline's values at the samples.
    lam : ndarray, shape (k,) (shape () for 1-D ``y``)
        The penalty of each column (s³).
    """
    y, h, one = _check(y, spacing)
    k = y.shape[1]
    if lam is None:
        alpha = _choose(y)
    else:
        lam_in = np.asarray(lam, dtype=np.float64)
        if lam_in.shape not in ((), (k,)) or not (np.isfinite(lam_in).all() and (lam_in >= 0).all()):
            raise ParameterError(f"lam must be finite and >= 0, one value or one per column ({k}); got {lam}")
        alpha = np.broadcast_to(lam_in, (k,)) / h ** 3
    g = np.empty((y.shape[0] - 2, k))
    dy = _second_differences(y)
    for a in np.unique(alpha):                       # columns with the same penalty solved together
        cols = alpha == a
        g[:, cols] = _solve(_factor(np.array([a]), y.shape[0] - 2)[0], dy[:, cols])
    f = y - alpha * _second_differences_t(g)
    lam_out = alpha * h ** 3
    return (f[:, 0], lam_out[0]) if one else (f, lam_out)


def gcv(y, *, spacing: float, lam) -> np.ndarray:
    """The GCV score ``n * ||y - f||**2 / (n - tr A)**2`` of each column of ``y`` at each ``lam``.

    Parameters
    ----------
    y : array_like, shape (n, k) or (n,)
        Finite samples, ``n >= 5``, equally spaced.
    spacing : float
        Sample spacing ``h`` (s).
    lam : array_like, shape (p,)
        Penalty weights (s³), ``>= 0``.

    Returns
    -------
    ndarray, shape (p, k)
        In the units of ``y``, squared.
    """
    y, h, _ = _check(y, spacing)
    alpha = np.atleast_1d(np.asarray(lam, dtype=np.float64)) / h ** 3
    if alpha.ndim != 1 or not (np.isfinite(alpha).all() and (alpha >= 0).all()):
        raise ParameterError(f"lam must be a 1-D array of finite values >= 0; got {lam}")
    return _gcv_grid(_second_differences(y), alpha)


# ------------------------------------------------------------------------------------------ inside
def _check(y, spacing) -> tuple[np.ndarray, float, bool]:
    y = np.asarray(y, dtype=np.float64)
    one = y.ndim == 1
    if one:
        y = y[:, None]
    if y.ndim != 2 or y.shape[0] < 5:
        raise ParameterError(f"y must have shape (n, k) or (n,) with n >= 5; got {y.shape}")
    if not np.isfinite(y).all():
        raise ParameterError("y must be finite (split runs at NaN first)")
    h = float(spacing)
    if not np.isfinite(h) or h <= 0:
        raise ParameterError(f"spacing must be a positive number of seconds; got {spacing}")
    return y, h, one


def _second_differences(y: np.ndarray) -> np.ndarray:
    """``D y``, shape ``(n - 2, k)``."""
    return y[:-2] - 2 * y[1:-1] + y[2:]


def _second_differences_t(g: np.ndarray) -> np.ndarray:
    """``D^T g``, shape ``(n, k)``."""
    gp = np.pad(g, ((2, 2), (0, 0)))
    return gp[2:] - 2 * gp[1:-1] + gp[:-2]


def _factor(alpha: np.ndarray, m: int) -> np.ndarray:
    """The lower banded Cholesky factors of ``M = T + alpha D D^T``, shape ``(p, 3, m)``."""
    from scipy.linalg import lapack  # on first use: importing scipy.linalg (0.3 s) would slow every `mocapflow run`

    out = np.empty((alpha.size, 3, m))
    for j, a in enumerate(alpha):
        ab = np.empty((3, m))
        ab[0] = 2.0 / 3.0 + 6.0 * a
        ab[1] = 1.0 / 6.0 - 4.0 * a
        ab[2] = a
        c, info = lapack.dpbtrf(ab, lower=1, overwrite_ab=1)
        if info != 0:  # M is positive definite, but a huge given lam makes it singular in double precision
            raise ParameterError(f"the spline system is not positive definite at lam/h^3 = {a:g}")
        out[j] = c
    return out


def _solve(chol: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    from scipy.linalg import lapack

    x, _ = lapack.dpbtrs(chol, rhs, lower=1)
    return x


def _trace(chol: np.ndarray) -> np.ndarray:
    """``tr(M^-1 D D^T)`` for each factor of ``chol`` (``(p, 3, m)``): :func:`_trace_numpy`'s, by the kernel
    when it is built."""
    if native.kernel is not None:
        return native.kernel.spline_traces(chol, threads=native.threads())
    return _trace_numpy(chol)


def _residuals(chol: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """``||D^T g||**2`` of each column of ``dy`` (``(m, k)``) with ``M g = D y`` for each factor of ``chol``
    (``(p, 3, m)``): ``(p, k)``."""
    if native.kernel is not None:
        return native.kernel.spline_residuals(chol, np.ascontiguousarray(dy), threads=native.threads())
    out = np.empty((chol.shape[0], dy.shape[1]))
    for j in range(chol.shape[0]):
        r = _second_differences_t(_solve(chol[j], dy))
        out[j] = np.einsum("ij,ij->j", r, r)
    return out


def _residuals_each(chol: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """``||D^T g||**2`` of column ``c`` of ``dy`` (``(m, k)``) with factor ``c`` of ``chol`` (``(k, 3, m)``)."""
    if native.kernel is not None:
        return native.kernel.spline_residuals_each(chol, np.ascontiguousarray(dy), threads=native.threads())
    g = np.empty_like(dy)
    for c in range(dy.shape[1]):
        g[:, c] = _solve(chol[c], dy[:, c:c + 1])[:, 0]
    r = _second_differences_t(g)
    return np.einsum("ij,ij->j", r, r)


def _trace_numpy(chol: np.ndarray) -> np.ndarray:
    """``tr(M^-1 D D^T)`` for each factor of ``chol`` (``(p, 3, m)``), by the recursion of
    Hutchinson & de Hoog on ``M = L diag(d) L^T`` for the bands of ``B = M^-1``:
    ``B[i, i+2] = -l1 B[i+1, i+2] - l2 B[i+2, i+2]``,
    ``B[i, i+1] = -l1 B[i+1, i+1] - l2 B[i+1, i+2]``,
    ``B[i, i] = 1/d - l1 B[i, i+1] - l2 B[i, i+2]``, from the last row up."""
    na = -(chol[:, 1, :] / chol[:, 0, :]).T      # -L[i+1, i], (m, p); the last row's is padding
    nb = -(chol[:, 2, :] / chol[:, 0, :]).T      # -L[i+2, i]
    inv_d = chol[:, 0, :].T ** -2.0
    m = inv_d.shape[0]
    na[m - 1] = 0.0
    nb[m - 2:] = 0.0
    bands = np.zeros((3, m + 2, inv_d.shape[1]))   # B[i, i], B[i, i+1], B[i, i+2]; two rows of zeros below
    b0, b1, b2 = bands
    for i in range(m - 1, -1, -1):
        c1, c2 = na[i], nb[i]
        np.multiply(c1, b1[i + 1], out=b2[i])
        b2[i] += c2 * b0[i + 2]
        np.multiply(c1, b0[i + 1], out=b1[i])
        b1[i] += c2 * b1[i + 1]
        b0[i] = inv_d[i] + c1 * b1[i] + c2 * b2[i]
    return (6.0 * b0 - 8.0 * b1 + 2.0 * b2).sum(axis=0)


def _gcv_grid(dy: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """GCV at each ``alpha`` (``(p,)``) for every column of ``dy`` (``(m, k)``): ``(p, k)``."""
    chol = _factor(alpha, dy.shape[0])
    return (dy.shape[0] + 2) * _residuals(chol, dy) / _trace(chol)[:, None] ** 2


def _gcv_each(dy: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """GCV of each column of ``dy`` (``(m, k)``) at its own ``alpha`` (``(k,)``)."""
    chol = _factor(alpha, dy.shape[0])
    return (dy.shape[0] + 2) * _residuals_each(chol, dy) / _trace(chol) ** 2


def _choose(y: np.ndarray) -> np.ndarray:
    """Each column's GCV ``alpha``: the best of ``0`` and a log grid over ``ALPHA_RANGE``, then,
    inside the bracket of its grid neighbours, safeguarded parabolic steps in ``log10(alpha)``
    (golden-section steps where the parabola is no help), the columns still open together."""
    dy = _second_differences(y)
    lo, hi = np.log10(ALPHA_RANGE)
    x = np.linspace(lo, hi, int(round((hi - lo) / GRID_STEP)) + 1)
    score = _gcv_grid(dy, np.concatenate(([0.0], 10.0 ** x)))      # (1 + p, k)
    best = np.argmin(score, axis=0)
    alpha = np.where(best == 0, 0.0, 10.0 ** x[np.maximum(best - 1, 0)])
    inner = np.flatnonzero((best > 1) & (best < x.size))             # a grid point between two
    j = best[inner]
    a, b, e = x[j - 2], x[j - 1], x[j]
    fa, fb, fe = score[j - 1, inner], score[j, inner], score[j + 1, inner]
    while inner.size:
        num = (b - a) ** 2 * (fb - fe) - (b - e) ** 2 * (fb - fa)
        den = (b - a) * (fb - fe) - (b - e) * (fb - fa)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = b - 0.5 * num / den
        near = 0.25 * _TOL
        useless = ~np.isfinite(u) | (u <= a + near) | (u >= e - near)
        settled = ~useless & (np.abs(u - b) < near) & (e - a < _SETTLE)
        if settled.any():                    # the parabola's lowest point is the best point: done
            inner, a, b, e, fa, fb, fe, u, useless = (
                v[~settled] for v in (inner, a, b, e, fa, fb, fe, u, useless))
            if not inner.size:
                break
        gold = np.where(e - b > b - a, b + _GOLD * (e - b), b - _GOLD * (b - a))
        u = np.where(useless | (np.abs(u - b) < near), gold, u)
        fu = _gcv_each(dy[:, inner], 10.0 ** u)
        better, left = fu < fb, u < b
        # the new bracket keeps the lowest point found in the middle
        a, b, e, fa, fb, fe = (
            np.where(better, np.where(left, a, b), np.where(left, u, a)),
            np.where(better, u, b),
            np.where(better, np.where(left, b, e), np.where(left, e, u)),
            np.where(better, np.where(left, fa, fb), np.where(left, fu, fa)),
            np.where(better, fu, fb),
            np.where(better, np.where(left, fb, fe), np.where(left, fe, fu)),
        )
        alpha[inner] = 10.0 ** b
        keep = e - a >= _TOL
        inner, a, b, e, fa, fb, fe = (v[keep] for v in (inner, a, b, e, fa, fb, fe))
    return alpha

"""Automatic baselines that biomechanists use, and the oracle they are measured against.

- :func:`residual_cutoff` is Winter's residual analysis (Winter, *Biomechanics
  and Motor Control of Human Movement*, 4th ed., Wiley 2009, §3.4.4.3). For a
  signal ``x`` and zero-phase Butterworth low-passes ``x_f`` of cut-off ``f``,
  the residual ``R(f) = sqrt(mean((x − x_f)²))`` falls as ``f`` rises. Above
  the signal's band it holds only noise, and for white noise it falls on a
  straight line, reaching 0 at the Nyquist frequency. A line fitted to
  ``R(f)`` over that noise band (here ``f ∈ [0.4, 0.8] × f_Nyquist``, a rule
  for every rate) meets ``f = 0`` at ``a``, the estimated RMS of the noise.
  The cut-off is the lowest ``f`` with ``R(f) ≤ a``: below it the filter
  removes signal as well as noise. The cut-offs searched are
  ``f = 0.5, 1, 1.5 … Hz`` up to ``0.8 f_Nyquist``.
- :func:`butterworth_winter` filters each unwrapped Euler angle with its own
  cut-off from residual analysis (zero-phase, 2nd order per pass, as in
  :func:`mocapflow.analysis.baselines.butterworth_euler`).
- :func:`savgol_so3` is Savitzky–Golay filtering on SO(3) after Jongeneel &
  Saccon (IROS 2022): around each sample ``q_i``, the window's rotations are
  written in local coordinates ``v_j = log(q_i⁻¹ q_j)``, a polynomial of degree
  ``order`` is fitted to them by least squares (the classical Savitzky–Golay
  weights, :func:`scipy.signal.savgol_coeffs`), and its value at ``t_i``,
  ``ρ``, gives ``q'_i = q_i exp(ρ)``. Near the ends the window stays inside the
  signal and the fit is evaluated off-centre. No Euler axes, no gimbal lock.
- :func:`savgol_so3_auto` chooses the window by the same rule as Winter's: the
  residual-analysis cut-off of the joint's dominant tangent component (the one
  that varies most, in coordinates around the signal's mean rotation), turned
  into a half-width by Schafer's approximation of the Savitzky–Golay cut-off,
  ``f_c / f_Nyquist ≈ (p + 1) / (3.2 M − 4.6)`` (R. W. Schafer, "What is a
  Savitzky–Golay filter?", *IEEE Signal Processing Magazine* 28, 2011), with
  degree ``p = 2``.
- :func:`gcv_spline` is Woltring's automatic smoother (GCVSPL; the "Woltring filter" of Vicon
  Nexus): a cubic smoothing spline per coordinate whose penalty minimises the generalised
  cross-validation score (Craven & Wahba 1979; Woltring 1986), computed exactly for every column
  by :mod:`mocapflow.analysis.spline`. On rotations it runs on unwrapped Euler angles
  (``space="euler"``), on the rotation vector around the signal's mean rotation
  (``space="tangent"``, no Euler axes) or on the quaternion's four components, renormalised
  (``space="quaternion"``). *Where GCV under-smooths*: GCV picks the penalty that best predicts
  each left-out sample, so a signal that a smooth curve cannot follow gets almost none
  (``lam`` ≈ 1e-8 s³, the spline nearly interpolates). On the report's walks that is a joint
  whose *clean* rotation jumps: `cmu_131_01`'s right thumb turns 179° between two frames (its
  Euler angles sweep 520°, the middle one reaches 83°), and every smoother, the oracle
  Butterworth too, ends farther from the clean signal than the noisy data there. In Euler
  coordinates the same happens near gimbal lock, where the first and third angles swing fast while
  the rotation barely moves; the tangent space has no such swings, hence its default. Scipy's
  :func:`~scipy.interpolate.make_smoothing_spline` adds its own failure: its search for the
  penalty stops far from GCV's minimum when the penalty is small (see :mod:`~mocapflow.analysis.spline`).
- :func:`butterworth_oracle` is **not** an automatic method: it is the
  single-cut-off Euler-angle Butterworth whose cut-off (2–20 Hz, 0.5 Hz steps)
  brings each signal closest (Σ d_q) to the *clean* signal, an upper bound on
  what a tuned low-pass can do, against which the automatic methods are
  measured.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mocapflow.analysis.baselines import unwrapped_euler_deg
from mocapflow.analysis.distance import sum_distance
from mocapflow.errors import ParameterError
from mocapflow.lifting import check_signal
from mocapflow.quaternion import (_conj, _exp, _log, _mul, _normalize, _positive_w, from_euler,
                                  make_continuous)

__all__ = ["residual_cutoff", "butterworth_winter", "savgol_so3", "savgol_so3_auto", "savgol_half_width",
           "gcv_spline", "butterworth_oracle"]

GCV_SPACES = ("euler", "tangent", "quaternion")
"""The coordinates :func:`gcv_spline` smooths rotations in."""

_ORDER = 2
_FIT_BAND = (0.4, 0.8)  # fraction of the Nyquist frequency where residuals are fitted


def _check_rate(rate_hz) -> float:
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, (int, float, np.integer, np.floating)) \
            or not np.isfinite(rate_hz) or rate_hz <= 0:
        raise ParameterError(f"rate_hz must be a number > 0 (samples per second), got {rate_hz!r}")
    return float(rate_hz)


def _filtfilt(x: NDArray, cutoff_hz: float, rate_hz: float) -> NDArray:
    from scipy.signal import butter, sosfiltfilt  # on first use: importing scipy.signal takes seconds

    sos = butter(_ORDER, cutoff_hz, btype="low", fs=rate_hz, output="sos")
    return sosfiltfilt(sos, x, axis=-2)


def _min_length(order: int = _ORDER) -> int:
    return 3 * (2 * ((order + 1) // 2) + 1) + 1


def residual_cutoff(x: ArrayLike, *, rate_hz: float) -> NDArray[np.float64]:
    """Cut-off frequency of each column of ``x`` by Winter's residual analysis.

    Parameters
    ----------
    x : array_like, shape (..., N, C)
        Real signals, time on axis -2 (any unit).
    rate_hz : float, keyword-only
        Sample rate, Hz.

    Returns
    -------
    ndarray, shape (..., C)
        Cut-off frequency per signal, Hz.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> t = np.arange(600) / 120.0
    >>> x = np.c_[np.sin(2 * np.pi * 1.0 * t) * 20 + rng.normal(0, 0.5, 600)]
    >>> float(residual_cutoff(x, rate_hz=120.0)[0]) < 10
    True
    """
    rate = _check_rate(rate_hz)
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim < 2:
        raise ParameterError(f"x must have shape (..., N, C), got shape {arr.shape}")
    if arr.shape[-2] < _min_length():
        raise ParameterError(f"x needs at least {_min_length()} samples on axis -2, got {arr.shape[-2]}")
    nyq = rate / 2
    freqs = np.arange(0.5, _FIT_BAND[1] * nyq + 1e-9, 0.5)
    freqs = freqs[freqs < nyq]
    if freqs.size < 4:
        raise ParameterError(f"rate_hz {rate} is too low for residual analysis")
    res = np.stack([np.sqrt(np.mean((arr - _filtfilt(arr, f, rate)) ** 2, axis=-2)) for f in freqs], axis=-1)
    band = (freqs >= _FIT_BAND[0] * nyq) & (freqs <= _FIT_BAND[1] * nyq)
    if band.sum() < 2:
        band = freqs >= freqs[len(freqs) // 2]
    fb = freqs[band]
    # least-squares line through the residuals of the noise band; its intercept at f = 0
    slope = np.sum((fb - fb.mean()) * (res[..., band] - res[..., band].mean(-1, keepdims=True)), -1) \
        / np.sum((fb - fb.mean()) ** 2)
    intercept = res[..., band].mean(-1) - slope * fb.mean()
    below = res <= intercept[..., None]
    first = np.argmax(below, axis=-1)
    return np.where(below.any(-1), freqs[first], freqs[-1])


def butterworth_winter(q: ArrayLike, *, rate_hz: float, sequence: str) -> NDArray[np.float64]:
    """Zero-phase Butterworth of each unwrapped Euler angle, cut-off per angle by residual analysis.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternions, time on axis -2.
    rate_hz : float, keyword-only
        Sample rate, Hz.
    sequence : str, keyword-only
        Euler sequence of the data (scipy names, e.g. ``"ZXY"``).

    Returns
    -------
    ndarray, shape (..., N, 4)
        The filtered unit quaternions, hemisphere-continuous.

    Examples
    --------
    >>> from mocapflow import quaternion as Q, analysis as A
    >>> t = np.arange(480) / 120.0
    >>> clean = Q.from_euler(np.c_[0.6 * np.sin(2 * np.pi * t), 0.2 * np.cos(np.pi * t), 0 * t], "ZXY")
    >>> noisy = A.add_euler_noise(clean, 2.0, "ZXY", seed=1)
    >>> out = butterworth_winter(noisy, rate_hz=120.0, sequence="ZXY")
    >>> bool(A.sum_distance(clean, out) < 0.5 * A.sum_distance(clean, noisy))
    True
    """
    rate = _check_rate(rate_hz)
    angles = unwrapped_euler_deg(q, sequence)
    cut = residual_cutoff(angles, rate_hz=rate)                 # (..., 3)
    series = np.moveaxis(angles, -1, 0)[..., None]               # (3, ..., N, 1)
    filtered = np.empty_like(series)
    for f in np.unique(cut):  # the angles that chose this cut-off, filtered together
        mask = np.moveaxis(cut, -1, 0) == f                      # (3, ...)
        filtered[mask] = _filtfilt(series[mask], float(f), rate)
    out = np.moveaxis(filtered[..., 0], 0, -1)
    return make_continuous(from_euler(out, sequence, degrees=True))


def savgol_half_width(cutoff_hz: ArrayLike, *, rate_hz: float, order: int = 2) -> NDArray[np.int64]:
    """Half-width ``M`` of a Savitzky–Golay window with a cut-off near ``cutoff_hz`` (Schafer 2011).

    ``M = round(((p + 1) f_Nyquist / f_c + 4.6) / 3.2)``, at least ``⌈(p + 1)/2⌉``.

    Parameters
    ----------
    cutoff_hz : array_like
        Cut-off frequencies in Hz.
    rate_hz : float, keyword-only
        Sampling rate in Hz.
    order : int, keyword-only
        The polynomial order ``p``.

    Returns
    -------
    numpy.ndarray of int
        ``M`` for each cut-off.

    Examples
    --------
    >>> int(savgol_half_width(6.0, rate_hz=120.0))
    11
    """
    rate = _check_rate(rate_hz)
    fc = np.asarray(cutoff_hz, dtype=np.float64)
    if np.any(~np.isfinite(fc)) or np.any(fc <= 0):
        raise ParameterError(f"cutoff_hz must be > 0, got {cutoff_hz!r}")
    m = np.rint(((order + 1) * (rate / 2) / fc + 4.6) / 3.2).astype(np.int64)
    return np.maximum(m, (order + 2) // 2)


def savgol_so3(q: ArrayLike, *, window: int, order: int = 2) -> NDArray[np.float64]:
    """Savitzky–Golay filter on SO(3) (Jongeneel & Saccon 2022), one window for all signals.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternions, time on axis -2.
    window : int, keyword-only
        Window length in samples, odd, ``order < window ≤ N``.
    order : int, keyword-only
        Degree of the local polynomial, ``≥ 0``.

    Returns
    -------
    ndarray, shape (..., N, 4)
        The filtered unit quaternions, hemisphere-continuous.

    Examples
    --------
    >>> from mocapflow import quaternion as Q
    >>> t = np.linspace(0, 1, 50)
    >>> q = Q.from_euler(np.c_[t, t ** 2, 0 * t], "XYZ")   # a quadratic path: kept exactly
    >>> out = savgol_so3(q, window=9, order=2)
    >>> float(np.max(Q.angle(Q.multiply(Q.conjugate(q), out)))) < 1e-3
    True
    """
    arr = make_continuous(check_signal(q))
    n = arr.shape[-2]
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise ParameterError(f"order must be an integer ≥ 0, got {order!r}")
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window % 2 == 0 \
            or not order < window <= n:
        raise ParameterError(f"window must be an odd integer in ({order}, {n}] (order < window ≤ N), "
                             f"got {window!r}")
    w = int(window)
    start = np.clip(np.arange(n) - w // 2, 0, n - w)
    pos = np.arange(n) - start
    from scipy.signal import savgol_coeffs

    coeffs = np.stack([savgol_coeffs(w, order, pos=p, use="dot") for p in range(w)])  # (pos, w)
    idx = start[:, None] + np.arange(w)[None, :]                                          # (N, w)
    centre = arr[..., :, None, :]                                                          # (..., N, 1, 4)
    rel = _log(_positive_w(_mul(_conj(centre), arr[..., idx, :])))                         # (..., N, w, 3)
    rho = np.einsum("nw,...nwc->...nc", coeffs[pos], rel)
    return make_continuous(_normalize(_mul(arr, _exp(rho))))


def _mean_rotation(q: NDArray) -> NDArray:
    return _normalize(np.sum(q, axis=-2, keepdims=True))


def savgol_so3_auto(q: ArrayLike, *, rate_hz: float, order: int = 2) -> NDArray[np.float64]:
    """Savitzky–Golay on SO(3) with each signal's window chosen by residual analysis.

    See the module docstring for the rule.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternions, time on axis -2.
    rate_hz : float, keyword-only
        Sample rate, Hz.
    order : int, keyword-only
        Degree of the local polynomial.

    Returns
    -------
    ndarray, shape (..., N, 4)

    Examples
    --------
    >>> from mocapflow import quaternion as Q, analysis as A
    >>> t = np.arange(480) / 120.0
    >>> clean = Q.from_euler(np.c_[0.6 * np.sin(2 * np.pi * t), 0.2 * np.cos(np.pi * t), 0 * t], "ZXY")
    >>> noisy = A.add_euler_noise(clean, 2.0, "ZXY", seed=1)
    >>> bool(A.sum_distance(clean, savgol_so3_auto(noisy, rate_hz=120.0)) < 0.5 * A.sum_distance(clean, noisy))
    True
    """
    rate = _check_rate(rate_hz)
    arr = make_continuous(check_signal(q))
    n = arr.shape[-2]
    if n < _min_length():
        raise ParameterError(f"q needs at least {_min_length()} samples on axis -2, got {n}")
    tangent = _log(_positive_w(_mul(_conj(_mean_rotation(arr)), arr)))  # (..., N, 3)
    cut = residual_cutoff(tangent, rate_hz=rate)
    dominant = np.argmax(np.var(tangent, axis=-2), axis=-1)
    fc = np.take_along_axis(cut, dominant[..., None], axis=-1)[..., 0]
    half = savgol_half_width(fc, rate_hz=rate, order=order)
    windows = np.minimum(2 * half + 1, n if n % 2 else n - 1)
    flat, wflat = arr.reshape((-1, n, 4)), np.broadcast_to(windows, arr.shape[:-2]).reshape(-1)
    out = np.empty_like(flat)
    for w in np.unique(wflat):
        sel = wflat == w
        out[sel] = savgol_so3(flat[sel], window=int(w), order=min(order, int(w) - 1))
    return out.reshape(arr.shape)


def gcv_spline(q: ArrayLike, *, rate_hz: float, space: str = "tangent", sequence: str | None = None,
               return_lam: bool = False):
    """Woltring's GCV cubic smoothing spline on rotations, told only the sample rate.

    See the module docstring; each coordinate of each signal gets its own penalty.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternions, time on axis -2. NaN rows are gaps: each run of valid rows (5 or more)
        is smoothed on its own, shorter runs are kept as they are, gaps stay gaps.
    rate_hz : float, keyword-only
        Sample rate, Hz.
    space : {"tangent", "euler", "quaternion"}, keyword-only
        The coordinates smoothed: the rotation vector around each signal's mean rotation (rad),
        unwrapped Euler angles in ``sequence`` (rad), or the four quaternion components
        (hemisphere-continuous, renormalised after smoothing).
    sequence : str, keyword-only
        Euler sequence (scipy names), required for ``space="euler"``.
    return_lam : bool, keyword-only
        Also return the penalties chosen, shape ``(..., C)`` with C = 3 (4 for quaternions), in s³.

    Returns
    -------
    ndarray, shape (..., N, 4)
        The smoothed rotations (and the penalties when ``return_lam``).

    Examples
    --------
    >>> from mocapflow import quaternion as Q, analysis as A
    >>> t = np.arange(480) / 120.0
    >>> clean = Q.from_euler(np.c_[0.6 * np.sin(2 * np.pi * t), 0.2 * np.cos(np.pi * t), 0 * t], "ZXY")
    >>> noisy = A.add_euler_noise(clean, 2.0, "ZXY", seed=1)
    >>> bool(A.sum_distance(clean, gcv_spline(noisy, rate_hz=120.0)) < 0.5 * A.sum_distance(clean, noisy))
    True
    """
    from mocapflow.analysis.spline import smooth

    rate = _check_rate(rate_hz)
    if space not in GCV_SPACES:
        raise ParameterError(f"space must be one of {', '.join(GCV_SPACES)}; got {space!r}")
    if space == "euler" and sequence is None:
        raise ParameterError("space='euler' needs the Euler sequence of the angles (sequence='ZXY', ...)")
    raw = np.asarray(q, dtype=np.float64)
    if raw.ndim >= 2 and raw.shape[-1] == 4 and np.isnan(raw).any():
        return _gcv_runs(raw, rate, space, sequence, return_lam)
    arr = make_continuous(check_signal(q))
    n = arr.shape[-2]
    if n < 5:
        raise ParameterError(f"q needs at least 5 samples on axis -2, got {n}")
    if space == "euler":
        coords = np.deg2rad(unwrapped_euler_deg(arr, sequence))
    elif space == "tangent":
        mean = _mean_rotation(arr)
        coords = _log(_positive_w(_mul(_conj(mean), arr)))
    else:
        coords = arr
    c = coords.shape[-1]
    cols = np.moveaxis(coords, -2, 0).reshape(n, -1)          # (N, batch * C): every coordinate a column
    fitted, lam = smooth(cols, spacing=1.0 / rate)
    fitted = np.moveaxis(fitted.reshape((n,) + coords.shape[:-2] + (c,)), 0, -2)
    if space == "euler":
        out = from_euler(fitted, sequence)
    elif space == "tangent":
        out = _mul(mean, _exp(fitted))
    else:
        out = _normalize(fitted)
    return (out, lam.reshape(coords.shape[:-2] + (c,))) if return_lam else out


def _gcv_runs(arr: NDArray, rate: float, space: str, sequence: str | None, return_lam: bool):
    """:func:`gcv_spline` of a signal with NaN rows: each signal's runs of valid rows on their own
    (the penalty returned is the longest run's)."""
    from mocapflow.analysis.filters import valid_runs

    n = arr.shape[-2]
    flat = arr.reshape((-1, n, 4))
    out = flat.copy()
    lam = np.full((flat.shape[0], 4 if space == "quaternion" else 3), np.nan)
    for k, signal in enumerate(flat):
        longest = 0
        for a, b in valid_runs(signal.sum(axis=-1)):
            if b - a >= 5:
                out[k, a:b], run_lam = gcv_spline(signal[a:b], rate_hz=rate, space=space, sequence=sequence,
                                                  return_lam=True)
                if b - a > longest:
                    longest, lam[k] = b - a, run_lam
    out = out.reshape(arr.shape)
    return (out, lam.reshape(arr.shape[:-2] + lam.shape[-1:])) if return_lam else out


def butterworth_oracle(q: ArrayLike, clean: ArrayLike, *, rate_hz: float, sequence: str,
                       lo_hz: float = 2.0, hi_hz: float = 20.0, step_hz: float = 0.5
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """**Oracle** (not automatic): the Euler-angle Butterworth cut-off closest to the clean signal.

    One cut-off per signal (all its angles), from ``lo_hz`` to ``hi_hz`` (below
    Nyquist) in steps of ``step_hz``, minimising Σ d_q to ``clean``.

    Parameters
    ----------
    q, clean : array_like, shape (..., N, 4)
        The noisy and the clean unit quaternions.
    rate_hz : float, keyword-only
        Sample rate, Hz.
    sequence : str, keyword-only
        Euler sequence of the data.
    lo_hz, hi_hz, step_hz : float, keyword-only
        The cut-offs tried, Hz.

    Returns
    -------
    filtered : ndarray, shape (..., N, 4)
    cutoff_hz : ndarray, shape (...)
        The chosen cut-off per signal, Hz.

    Examples
    --------
    >>> from mocapflow import quaternion as Q, analysis as A
    >>> t = np.arange(480) / 120.0
    >>> clean = Q.from_euler(np.c_[0.6 * np.sin(2 * np.pi * t), 0.2 * np.cos(np.pi * t), 0 * t], "ZXY")
    >>> noisy = A.add_euler_noise(clean, 2.0, "ZXY", seed=1)
    >>> out, fc = butterworth_oracle(noisy, clean, rate_hz=120.0, sequence="ZXY")
    >>> bool(2.0 <= float(fc) <= 6.0)
    True
    """
    rate = _check_rate(rate_hz)
    ref = check_signal(clean)
    angles = unwrapped_euler_deg(q, sequence)
    if ref.shape != angles.shape[:-1] + (4,):
        raise ParameterError(f"clean must have the shape of q, got {ref.shape}")
    if not (0 < lo_hz <= hi_hz and step_hz > 0):
        raise ParameterError(f"need 0 < lo_hz ≤ hi_hz and step_hz > 0, got {lo_hz}, {hi_hz}, {step_hz}")
    freqs = np.arange(lo_hz, hi_hz + step_hz / 2, step_hz)
    freqs = freqs[freqs < rate / 2]
    best_score = np.full(angles.shape[:-2], np.inf)
    best = np.empty(angles.shape[:-1] + (4,))
    best_f = np.zeros(angles.shape[:-2])
    for f in freqs:
        out = make_continuous(from_euler(_filtfilt(angles, float(f), rate), sequence, degrees=True))
        score = sum_distance(ref, out)
        better = score < best_score
        best_score = np.where(better, score, best_score)
        best = np.where(better[..., None, None], out, best)
        best_f = np.where(better, f, best_f)
    return best, best_f

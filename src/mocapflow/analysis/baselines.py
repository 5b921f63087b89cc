"""What a researcher would do instead: classical filters and wavelets on Euler angles,
and a rotation-correct low-pass.

- :func:`dwt_euler_denoise` / :func:`dwt_euler_compress`: a PyWavelets DWT
  (``wavedec``/``waverec``, ``mode="symmetric"``) of each unwrapped Euler angle
  (degrees) separately. Paper level ``ℓ`` maps to the DWT detail ``cD_{J-ℓ}``
  (``J = ⌈log2 N⌉``), so level 8 of a 512-sample signal is ``cD_1``, the finest.
- :func:`butterworth_euler`: a zero-phase Butterworth low-pass
  (``scipy.signal.butter`` + ``sosfiltfilt``) on each unwrapped Euler angle; the
  forward–backward pass doubles the order (``order=2`` gives the usual
  "4th-order zero-lag" filter of biomechanics).
- :func:`tangent_lowpass`: a rotation-correct low-pass after Lee & Shin (2002):
  the signal is expressed in the tangent space around a running chordal mean
  ``m_i`` (window of one cut-off period), ``v_i = log(m_i⁻¹ q_i)`` is low-passed
  like the Euler angles, and ``q'_i = m_i exp(v'_i)``. It does not depend on a
  choice of Euler axes and does not break at gimbal lock or ±180° wraps.

Euler-angle methods unwrap each angle in time first (``numpy.unwrap``); they still
break where a Tait–Bryan sequence nears gimbal lock (middle angle ±90°), where the
first and third angles jump.
"""

from __future__ import annotations

from typing import Iterable, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mocapflow.errors import ParameterError
from mocapflow.lifting import check_signal, top_level
from mocapflow.quaternion import (_conj, _exp, _log, _mul, _normalize, _positive_w, from_euler,
                                  make_continuous, to_euler)

__all__ = ["EulerCompression", "dwt_euler_denoise", "dwt_euler_compress", "butterworth_euler",
           "tangent_lowpass", "unwrapped_euler_deg"]


class EulerCompression(NamedTuple):
    """Result of :func:`dwt_euler_compress`: the reconstruction ``(..., N, 4)`` and the
    number of scalar DWT coefficients kept and in all (over the 3 angles), per signal."""

    signal: NDArray[np.float64]
    kept: int
    total: int


def unwrapped_euler_deg(q: ArrayLike, sequence: str) -> NDArray[np.float64]:
    """Euler angles ``(..., N, 3)`` in degrees, each unwrapped along time.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternion signals, time on axis -2.
    sequence : str
        The Euler sequence (scipy names: upper case intrinsic).

    Returns
    -------
    numpy.ndarray, shape (..., N, 3)
    """
    return np.rad2deg(np.unwrap(to_euler(check_signal(q), sequence), axis=-2))


def _depths(n: int, levels: Iterable[int]) -> list[int]:
    top = top_level(n)
    levels = sorted(set(int(lv) for lv in levels))
    if not levels or min(levels) < 0 or max(levels) >= top:
        raise ParameterError(f"a signal of {n} samples has detail levels {top - 1} … 0; got {levels}")
    return [top - lv for lv in levels]


def _wavedec(angles: NDArray, wavelet: str, depth: int) -> list[NDArray]:
    import pywt  # PyWavelets, scipy.signal and scipy.ndimage are imported on first use: seconds at start-up

    try:
        w = pywt.Wavelet(wavelet)
    except ValueError as exc:
        raise ParameterError(f"unknown wavelet {wavelet!r}: {exc}") from None
    return pywt.wavedec(angles, w, mode="symmetric", level=depth, axis=-2)


def _waverec(coeffs: list[NDArray], wavelet: str, n: int) -> NDArray:
    import pywt

    return pywt.waverec(coeffs, wavelet, mode="symmetric", axis=-2)[..., :n, :]


def dwt_euler_denoise(q: ArrayLike, sequence: str, threshold_deg: float = 2.0,
                      levels: Iterable[int] = (6, 7, 8), wavelet: str = "db4",
                      mode: str = "hard") -> NDArray[np.float64]:
    """Threshold the DWT details (in degrees) of the named levels of each Euler angle.

    The same ``threshold_deg`` applies to coefficients of angles in degrees; with an
    orthogonal wavelet, white noise of σ degrees has coefficients of σ degrees.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternion signals, time on axis -2.
    sequence : str
        The Euler sequence (scipy names: upper case intrinsic).
    threshold_deg : float
        The threshold, degrees.
    levels : iterable of int
        The DWT levels thresholded (numbered as the lifting's: the finest is the highest).
    wavelet : str
        A PyWavelets wavelet name.
    mode : {"hard", "soft"}
        PyWavelets' thresholding mode.

    Returns
    -------
    numpy.ndarray, shape (..., N, 4)
    """
    import pywt

    arr = check_signal(q)
    if mode not in ("hard", "soft"):
        raise ParameterError(f"mode must be 'hard' or 'soft', got {mode!r}")
    if not np.isfinite(threshold_deg) or threshold_deg < 0:
        raise ParameterError(f"threshold_deg must be ≥ 0, got {threshold_deg!r}")
    n = arr.shape[-2]
    depths = _depths(n, levels)
    coeffs = _wavedec(unwrapped_euler_deg(arr, sequence), wavelet, max(depths))
    for k in depths:  # coeffs[-k] is cD_k
        coeffs[-k] = pywt.threshold(coeffs[-k], threshold_deg, mode=mode)
    return make_continuous(from_euler(_waverec(coeffs, wavelet, n), sequence, degrees=True))


def dwt_euler_compress(q: ArrayLike, sequence: str, drop_levels: Iterable[int] | None = (8,),
                       keep: int | None = None, wavelet: str = "db4",
                       depth: int | None = None, budget: int | None = None) -> EulerCompression:
    """Discard DWT details of each Euler angle: whole levels, and/or keep the ``keep``
    largest detail coefficients (by magnitude, over the 3 angles) per signal.

    ``budget``, instead of ``keep``, is the number of scalar coefficients to keep in
    all, the approximation's included (for a comparison at equal size). ``depth`` is
    the number of DWT levels (default: as many as pywt allows for the wavelet, at
    least the dropped levels).

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternion signals, time on axis -2.
    sequence : str
        The Euler sequence (scipy names: upper case intrinsic).
    drop_levels : iterable of int, optional
        The DWT levels whose details are all dropped.
    keep : int, optional
        Detail coefficients kept per signal, the largest.
    wavelet : str
        A PyWavelets wavelet name.
    depth : int, optional
        Number of DWT levels.
    budget : int, optional
        Scalar coefficients kept in all, instead of ``keep``.

    Returns
    -------
    EulerCompression
    """
    import pywt

    arr = check_signal(q)
    n = arr.shape[-2]
    drop_depths = _depths(n, drop_levels) if drop_levels else []
    max_depth = max(1, pywt.dwt_max_level(n, pywt.Wavelet(wavelet).dec_len)) if wavelet in pywt.wavelist() \
        else 1
    depth = max([depth or max_depth, *drop_depths])
    coeffs = _wavedec(unwrapped_euler_deg(arr, sequence), wavelet, depth)
    for k in drop_depths:
        coeffs[-k] = np.zeros_like(coeffs[-k])
    details = coeffs[1:]
    total = coeffs[0].shape[-2] * 3 + sum(c.shape[-2] * 3 for c in details)
    if budget is not None:
        if keep is not None:
            raise ParameterError("give keep or budget, not both")
        keep = max(0, int(budget) - coeffs[0].shape[-2] * 3)
    if keep is not None:
        if isinstance(keep, bool) or not isinstance(keep, (int, np.integer)) or keep < 0:
            raise ParameterError(f"keep must be an integer ≥ 0, got {keep!r}")
        flat = np.concatenate([c.reshape(c.shape[:-2] + (-1,)) for c in details], axis=-1)
        rank = np.argsort(np.argsort(-np.abs(flat), axis=-1, kind="stable"), axis=-1, kind="stable")
        flat = np.where((rank < keep) & (flat != 0), flat, 0.0)
        bounds = np.cumsum([0] + [c.shape[-2] * 3 for c in details])
        details = [flat[..., a:b].reshape(c.shape) for c, a, b in zip(details, bounds[:-1], bounds[1:])]
    kept_details = sum(np.count_nonzero(c, axis=(-2, -1)) for c in details)
    kept = coeffs[0].shape[-2] * 3 + int(np.max(kept_details))
    rec = _waverec([coeffs[0], *details], wavelet, n)
    return EulerCompression(make_continuous(from_euler(rec, sequence, degrees=True)), kept, total)


def _check_lowpass(cutoff_hz: float, rate_hz: float, order: int) -> None:
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ParameterError(f"rate_hz must be > 0, got {rate_hz!r}")
    if not (np.isfinite(cutoff_hz) and 0 < cutoff_hz < rate_hz / 2):
        raise ParameterError(f"cutoff_hz must be in (0, {rate_hz / 2}) (below Nyquist), got {cutoff_hz!r}")
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 1 <= order <= 8:
        raise ParameterError(f"order must be an integer from 1 to 8, got {order!r}")


def _lowpass(x: NDArray, cutoff_hz: float, rate_hz: float, order: int) -> NDArray:
    _check_lowpass(cutoff_hz, rate_hz, order)
    from scipy.signal import butter, sosfiltfilt

    sos = butter(order, cutoff_hz, btype="low", fs=rate_hz, output="sos")
    if x.shape[-2] <= 3 * (2 * len(sos) + 1):
        raise ParameterError(f"the signal ({x.shape[-2]} samples) is too short for a zero-phase "
                             f"filter of order {order}")
    return sosfiltfilt(sos, x, axis=-2)


def butterworth_euler(q: ArrayLike, cutoff_hz: float, rate_hz: float, sequence: str,
                      order: int = 2) -> NDArray[np.float64]:
    """Zero-phase Butterworth low-pass of each unwrapped Euler angle.

    Rows with a NaN (missing samples) stay NaN: each run of valid rows between them is unwrapped
    and filtered on its own, padded as ``sosfiltfilt`` pads (at most the run's length), as
    :func:`mocapflow.analysis.filters.lowpass` does; a signal without NaN must be long enough for
    the full padding.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternion signals, time on axis -2.
    cutoff_hz : float
        Cut-off frequency in Hz, below Nyquist.
    rate_hz : float
        Sampling rate in Hz.
    sequence : str
        The Euler sequence (scipy names: upper case intrinsic).
    order : int
        Order of the Butterworth filter of each pass (1 to 8).

    Returns
    -------
    numpy.ndarray, shape (..., N, 4)

    Raises
    ------
    ParameterError
        A rate, cut-off or order out of range, or a signal too short for the filter.
    """
    arr = np.asarray(q, dtype=np.float64)
    missing = np.isnan(arr).any(axis=-1) if arr.ndim >= 2 and arr.shape[-1] == 4 else None
    if missing is None or not missing.any():
        angles = unwrapped_euler_deg(q, sequence)
        return make_continuous(from_euler(_lowpass(angles, cutoff_hz, rate_hz, order), sequence, degrees=True))
    _check_lowpass(cutoff_hz, rate_hz, order)
    from mocapflow.analysis.filters import lowpass, valid_runs

    angles = np.full(arr.shape[:-1] + (3,), np.nan)
    for lead in np.ndindex(arr.shape[:-2]):
        for a, b in valid_runs(np.where(missing[lead], np.nan, 0.0)):
            angles[lead + (slice(a, b),)] = unwrapped_euler_deg(arr[lead + (slice(a, b),)], sequence)
    smooth = np.moveaxis(lowpass(np.moveaxis(angles, -2, 0), cutoff_hz=cutoff_hz, order=2 * order,
                                 correct=False, rate=rate_hz), 0, -2)
    out = np.full(arr.shape, np.nan)
    out[~missing] = from_euler(smooth[~missing], sequence, degrees=True)
    return make_continuous(out)


def tangent_lowpass(q: ArrayLike, cutoff_hz: float, rate_hz: float, order: int = 2) -> NDArray[np.float64]:
    """Rotation-correct zero-phase low-pass in the tangent space around a running mean.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternion signals, time on axis -2.
    cutoff_hz : float
        Cut-off frequency in Hz, below Nyquist.
    rate_hz : float
        Sampling rate in Hz.
    order : int
        Order of the Butterworth filter of each pass (1 to 8).

    Returns
    -------
    numpy.ndarray, shape (..., N, 4)

    Raises
    ------
    ParameterError
        A rate, cut-off or order out of range, or a signal too short for the filter.
    """
    arr = make_continuous(check_signal(q))
    from scipy.ndimage import uniform_filter1d

    window = max(1, int(round(rate_hz / cutoff_hz))) if cutoff_hz > 0 and rate_hz > 0 else 1
    mean = _normalize(uniform_filter1d(arr, size=window, axis=-2, mode="nearest"))
    v = _log(_positive_w(_mul(_conj(mean), arr)))
    return make_continuous(_mul(mean, _exp(_lowpass(v, cutoff_hz, rate_hz, order))))

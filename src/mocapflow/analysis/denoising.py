"""Denoising by thresholding the details of the SQUAD lifting scheme (paper eq. 8).

For a detail ``q_d = [a, b, c, d]`` (stored with ``a ≥ 0``) let
``v = arccos(a)/π``. With ``α = φ_t / 360`` for a threshold angle ``φ_t`` in degrees,
eq. 8 keeps the detail if ``α < v < 1 - α`` and sets it to the identity otherwise.
Since ``arccos(a)`` is half the detail's rotation angle ``φ``, this is a hard
threshold ``φ > φ_t``. ``v`` is computed as ``atan2(|(b, c, d)|, a)/π``, equal to
``arccos(a)/π`` for unit quaternions but accurate near the identity.

- ``mode="soft"`` also shrinks each kept detail's angle by ``φ_t``:
  ``q_d^{(1 - φ_t/φ)}``.
- ``threshold_deg="universal"`` picks one threshold from the data: the universal
  threshold of Donoho & Johnstone (1994), ``λ = σ̂ √(2 ln n)``, adapted to 3-D
  details. The noise scale per tangent component, ``σ̂``, is the median of the
  finest level's detail half-angles ``φ/2`` divided by 1.5382, the median of the
  χ distribution with 3 degrees of freedom; the angle threshold is ``2λ`` (in
  degrees). ``threshold_deg="level"`` does the same per level, from each level's
  own details.
- ``shifts > 1`` is translation-invariant denoising (cycle spinning, Coifman &
  Donoho 1995): the signal is denoised after dropping its first ``s`` samples for
  ``s = 0 … shifts-1``, and each sample's estimates are averaged (chordal mean).
"""

from __future__ import annotations

from typing import Iterable, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mocapflow.errors import ParameterError
from mocapflow.lifting import Decomposition, check_signal, forward, inverse, top_level
from mocapflow.quaternion import _normalize, _pow, _positive_w, identity

__all__ = ["MODES", "threshold_details", "universal_threshold_deg", "denoise", "detail_angles"]

#: The thresholding modes: ``"hard"`` keeps or zeroes a detail, ``"soft"`` also shrinks the kept ones.
MODES = ("hard", "soft")
_CHI3_MEDIAN = 1.5381722544550522  # median of the chi distribution, 3 degrees of freedom


def detail_angles(details: NDArray) -> NDArray[np.float64]:
    """Rotation angle ``φ = 2 atan2(|v|, w)`` of each detail quaternion, radians.

    Parameters
    ----------
    details : numpy.ndarray, shape (..., 4)
        Detail quaternions.

    Returns
    -------
    numpy.ndarray, shape (...)
    """
    return 2.0 * np.arctan2(np.linalg.norm(details[..., 1:], axis=-1), details[..., 0])


def universal_threshold_deg(decomposition: Decomposition, level: int | None = None) -> float:
    """Universal threshold angle (degrees) estimated from one level's details (default: the finest).

    See the module docstring for the formula. All batch signals pool their details.

    Parameters
    ----------
    decomposition : Decomposition
        What :func:`mocapflow.lifting.forward` returned.
    level : int, optional
        The level whose details estimate the noise; ``None`` for the finest.

    Returns
    -------
    float
    """
    dec = decomposition
    if not dec.details:
        raise ParameterError("the decomposition has no details to estimate a threshold from")
    level = max(dec.details) if level is None else level
    if level not in dec.details:
        raise ParameterError(f"level {level} is not in this decomposition; it has {dec.levels}")
    half = detail_angles(_positive_w(dec.details[level])) / 2.0
    sigma = float(np.median(half)) / _CHI3_MEDIAN
    return float(np.rad2deg(2.0 * sigma * np.sqrt(2.0 * np.log(max(dec.length, 2)))))


def _check_threshold(value: float, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not np.isfinite(value) or not 0 <= value < 180:
        raise ParameterError(f"{what} must be an angle in degrees in [0, 180), got {value!r}")
    return float(value)


def threshold_details(decomposition: Decomposition, threshold_deg: float | Mapping[int, float],
                      levels: Iterable[int], mode: str = "hard") -> Decomposition:
    """Apply eq. 8 (``mode="hard"``) or its soft variant to the details of ``levels``.

    ``threshold_deg`` is one angle for all levels or a mapping level → angle.

    Parameters
    ----------
    decomposition : Decomposition
        What :func:`mocapflow.lifting.forward` returned.
    threshold_deg : float or mapping of int to float
        The threshold angle in degrees, for every level or per level.
    levels : iterable of int
        The levels thresholded.
    mode : {"hard", "soft"}
        Hard: a detail whose angle is below the threshold becomes the identity; soft: the kept ones'
        angles also shrink by it.

    Returns
    -------
    Decomposition

    Raises
    ------
    ParameterError
        An unknown mode, a level not in the decomposition, or a level without a threshold.
    """
    if mode not in MODES:
        raise ParameterError(f"mode must be one of {MODES}, got {mode!r}")
    levels = list(levels)
    missing = sorted(set(levels) - set(decomposition.details))
    if missing:
        raise ParameterError(f"levels {missing} are not in this decomposition; it has {decomposition.levels}")
    per_level = (dict(threshold_deg) if isinstance(threshold_deg, Mapping)
                 else {lv: threshold_deg for lv in levels})
    new = {}
    for lv in levels:
        if lv not in per_level:
            raise ParameterError(f"no threshold given for level {lv}")
        phi_t = np.deg2rad(_check_threshold(per_level[lv], f"threshold for level {lv}"))
        alpha = phi_t / (2.0 * np.pi)   # = φ_t(deg) / 360
        d = decomposition.details[lv]
        v = np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), d[..., 0]) / np.pi
        keep = (alpha < v) & (v < 1.0 - alpha)
        out = np.where(keep[..., None], d, identity())
        if mode == "soft" and np.any(keep):
            phi = 2.0 * np.pi * v
            t = np.where(keep, 1.0 - phi_t / np.where(keep, phi, 1.0), 0.0)
            out = np.where(keep[..., None], _pow(d, t), identity())
        new[lv] = out
    return decomposition.with_details(new)


def _denoise_once(q: NDArray, threshold_deg, depths: list[int], mode: str, update: str) -> NDArray:
    n = q.shape[-2]
    top = top_level(n)
    levels = [top - k for k in depths]
    if min(levels) < 0:
        raise ParameterError(f"a signal of {n} samples has levels {top - 1} … 0; cannot denoise "
                             f"levels {sorted(levels)}")
    dec = forward(q, levels=max(depths), update=update)
    if threshold_deg == "universal":
        threshold: float | dict[int, float] = universal_threshold_deg(dec)
    elif threshold_deg == "level":
        threshold = {lv: universal_threshold_deg(dec, lv) for lv in levels}
    else:
        threshold = threshold_deg
    return inverse(threshold_details(dec, threshold, levels, mode))


def denoise(q: ArrayLike, threshold_deg: float | str = 2.0, levels: Iterable[int] = (6, 7, 8),
            mode: str = "hard", update: str = "paper", shifts: int = 1) -> NDArray[np.float64]:
    """Denoise an orientation signal by thresholding its lifting details.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternions, time on axis -2.
    threshold_deg : float or {"universal", "level"}
        Threshold angle ``φ_t`` in degrees (``α = φ_t/360`` in eq. 8), or a rule
        choosing it from the data (see the module docstring).
    levels : iterable of int
        Level numbers whose details are thresholded (for ``N = 512``, 8 is the finest).
    mode : {"hard", "soft"}
    update : {"paper", "symmetric"}
        The lifting update rule.
    shifts : int
        Number of shifts for cycle spinning (1: plain denoising).

    Returns
    -------
    ndarray, shape (..., N, 4)
        The denoised signal, hemisphere-continuous, aligned in sign with ``q``.
    """
    arr = check_signal(q)
    if mode not in MODES:
        raise ParameterError(f"mode must be one of {MODES}, got {mode!r}")
    if isinstance(threshold_deg, str):
        if threshold_deg not in ("universal", "level"):
            raise ParameterError(f"threshold_deg must be an angle in degrees, 'universal' or 'level', "
                                 f"got {threshold_deg!r}")
    else:
        _check_threshold(threshold_deg, "threshold_deg")
    levels = sorted(set(int(lv) for lv in levels))
    if not levels:
        raise ParameterError("levels must name at least one level to denoise")
    if isinstance(shifts, bool) or not isinstance(shifts, (int, np.integer)) or shifts < 1:
        raise ParameterError(f"shifts must be an integer ≥ 1, got {shifts!r}")
    n = arr.shape[-2]
    top = top_level(n)
    depths = [top - lv for lv in levels]
    if min(depths) < 1:
        raise ParameterError(f"a signal of {n} samples has detail levels {top - 1} … 0; got {levels}")
    if shifts >= n:
        raise ParameterError(f"shifts must be smaller than the signal length {n}, got {shifts}")
    reference = _denoise_once(arr, threshold_deg, depths, mode, update)
    if shifts == 1:
        return _align(reference, arr)
    total = reference.copy()
    for s in range(1, shifts):
        part = _denoise_once(arr[..., s:, :], threshold_deg, depths, mode, update)
        total[..., s:, :] += _align(part, reference[..., s:, :])
    return _align(_normalize(total), arr)


def _align(q: NDArray, ref: NDArray) -> NDArray:
    """``q`` with each sample's sign chosen on ``ref``'s hemisphere."""
    return np.where((np.einsum("...i,...i->...", q, ref) < 0)[..., None], -q, q)


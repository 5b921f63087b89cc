"""Distances between orientations and between orientation signals (paper eqs. 9, 10).

- ``d_q(a, b) = arccos(|Re(a b⁻¹)|) = arccos(|a·b|)``: half the rotation angle
  between ``a`` and ``b``, in radians, in ``[0, π/2]``. The absolute value makes
  ``q`` and ``-q`` distance 0 (eq. 9 omits it). It is computed as
  ``2 atan2(|a - b'|, |a + b'|)`` with ``b' = ±b`` on ``a``'s hemisphere, which keeps
  full precision near 0 where ``arccos`` of a number near 1 loses half the digits.
- ``D(A, B) = (1/N) Σ d_q(a_i, b_i)²`` (eq. 10), reported as ``D_eq10``.
- ``Σ d_q(a_i, b_i)``, reported as ``sum_dq``: the magnitudes of the paper's Tables
  1 and 2 fit this plain sum better than eq. 10. The two are never interchanged.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mocapflow.errors import ParameterError
from mocapflow.quaternion import _dot, check_unit

__all__ = ["distance", "signal_distance", "sum_distance"]


def distance(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """Sign-invariant distance ``d_q`` (eq. 9) between unit quaternions, radians, shape ``(...)``.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Unit quaternions; their leading shapes broadcast.

    Returns
    -------
    numpy.ndarray, shape (...)

    Examples
    --------
    >>> import numpy as np
    >>> from mocapflow import quaternion as Q
    >>> a = Q.from_euler([0, 0, 0], "XYZ"); b = Q.from_euler([0, 0, 1e-9], "XYZ")
    >>> float(distance(a, -b))  # half of the 1e-9 rad rotation
    5e-10
    """
    qa, qb = check_unit(a, "a"), check_unit(b, "b")
    try:
        sign = np.where(_dot(qa, qb) < 0, -1.0, 1.0)[..., None]
        qb = sign * qb
        return 2.0 * np.arctan2(np.linalg.norm(qa - qb, axis=-1), np.linalg.norm(qa + qb, axis=-1))
    except ValueError as exc:
        raise ParameterError(f"a and b must broadcast: shapes {qa.shape} and {qb.shape} ({exc})") from None


def _check_signals(a: ArrayLike, b: ArrayLike) -> tuple[NDArray, NDArray]:
    qa, qb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if qa.shape != qb.shape or qa.ndim < 2 or qa.shape[-1] != 4:
        raise ParameterError(f"signals must both have shape (..., N, 4) and match; got {qa.shape} and {qb.shape}")
    return qa, qb


def signal_distance(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """``D_eq10 = (1/N) Σ d_q(a_i, b_i)²`` over time (axis -2), radians², shape ``(...)``.

    Parameters
    ----------
    a, b : array_like, shape (..., N, 4)
        Unit quaternion signals, time on axis -2; their leading shapes broadcast.

    Returns
    -------
    numpy.ndarray, shape (...)
    """
    qa, qb = _check_signals(a, b)
    return np.mean(distance(qa, qb) ** 2, axis=-1)


def sum_distance(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """``sum_dq = Σ d_q(a_i, b_i)`` over time (axis -2), radians, shape ``(...)``.

    Parameters
    ----------
    a, b : array_like, shape (..., N, 4)
        Unit quaternion signals, time on axis -2; their leading shapes broadcast.

    Returns
    -------
    numpy.ndarray, shape (...)
    """
    qa, qb = _check_signals(a, b)
    return np.sum(distance(qa, qb), axis=-1)

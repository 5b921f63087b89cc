"""Euler-angle noise, as in section 2.5 of the paper.

White Gaussian noise of standard deviation ``σ`` (degrees) is added independently
to each Euler angle of each sample, in the Euler sequence of the data (for BVH,
its channel order), and the result is converted back to quaternions.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mocapflow.errors import ParameterError
from mocapflow.quaternion import from_euler, make_continuous, to_euler

__all__ = ["add_euler_noise"]


def add_euler_noise(q: ArrayLike, sigma_deg: float, sequence: str = "ZXY",
                    seed: int | np.random.Generator | None = None) -> NDArray[np.float64]:
    """Add white Gaussian noise of ``sigma_deg`` degrees to each Euler angle of ``q`` ``(..., N, 4)``.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternions.
    sigma_deg : float
        Standard deviation of the noise, degrees, ``≥ 0``.
    sequence : str
        Euler sequence (scipy names; ``"ZXY"`` is intrinsic Z, then X, then Y).
    seed : int or numpy Generator, optional
        Makes the noise repeatable.

    Returns
    -------
    ndarray, shape (..., N, 4)
        The noisy signal, hemisphere-continuous along axis -2.
    """
    if not np.isfinite(sigma_deg) or sigma_deg < 0:
        raise ParameterError(f"sigma_deg must be a finite number ≥ 0, got {sigma_deg!r}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    angles = to_euler(q, sequence, degrees=True)
    noisy = from_euler(angles + rng.normal(0.0, sigma_deg, size=angles.shape), sequence, degrees=True)
    return make_continuous(noisy) if noisy.ndim >= 2 else noisy

"""Helpers shared by the node modules: level lists in settings, motions rebuilt with new rotations."""

from __future__ import annotations

import numpy as np

from mocapflow.data.motion import Motion
from mocapflow.errors import ParameterError


def parse_levels(text: str, what: str = "levels") -> list[int]:
    """``"6,7,8"`` → ``[6, 7, 8]``; an empty text is an empty list."""
    try:
        return sorted({int(t) for t in str(text).replace(" ", "").split(",") if t})
    except ValueError:
        raise ParameterError(f"{what} must be comma-separated level numbers such as '6,7,8', got {text!r}") from None


def with_rotations(motion: Motion, rotations: np.ndarray, suffix: str = "") -> Motion:
    """``motion`` with new local rotations ``(J, N, 4)`` (same skeleton, timing, translations)."""
    return Motion(motion.skeleton, rotations, motion.rate, start=motion.start,
                  translations=motion.translations, name=f"{motion.name}{suffix}")


def per_order(motion: Motion, fn) -> np.ndarray:
    """Apply ``fn(rotations (K, N, 4), sequence) -> (K, N, 4)`` to the joints of each Euler order
    (files such as CMU's 3ds Max conversions mix orders) and reassemble ``(J, N, 4)``."""
    orders = motion.skeleton.orders
    out = np.empty_like(motion.rotations)
    for seq in sorted(set(orders)):
        idx = [j for j, o in enumerate(orders) if o == seq]
        out[idx] = fn(motion.rotations[idx], seq)
    return out

"""Helpers shared by the node modules: level lists in settings, motions rebuilt with new rotations."""

from __future__ import annotations

import numpy as np

from mocapflow.data.motion import Motion
from mocapflow.errors import ParameterError
from mocapflow.lifting import top_level


def parse_levels(text: str, what: str = "levels", frames: int | None = None) -> list[int]:
    """``"6,7,8"`` → ``[6, 7, 8]``; an empty text is an empty list.

    Negative numbers count from the finest level of a signal of ``frames`` samples:
    ``-1`` is level ``J-1`` (``J = ⌈log2 frames⌉``), ``-3,-2,-1`` the three finest, so
    one graph suits recordings of any length.
    """
    try:
        levels = {int(t) for t in str(text).replace(" ", "").split(",") if t}
    except ValueError:
        raise ParameterError(f"{what} must be comma-separated level numbers such as '6,7,8' or "
                             f"'-3,-2,-1' (the three finest), got {text!r}") from None
    if any(lv < 0 for lv in levels):
        if frames is None:
            raise ParameterError(f"{what}: relative levels {sorted(levels)} need the signal's length")
        levels = {lv + top_level(frames) if lv < 0 else lv for lv in levels}
    return sorted(levels)


def with_rotations(motion: Motion, rotations: np.ndarray, suffix: str = "") -> Motion:
    """``motion`` with new local rotations ``(J, N, 4)`` (same skeleton, timing, translations)."""
    return Motion(motion.skeleton, rotations, motion.rate, start=motion.start,
                  translations=motion.translations, name=f"{motion.name}{suffix}", up_axis=motion.up_axis)


def per_order(motion: Motion, fn) -> np.ndarray:
    """Apply ``fn(rotations (K, N, 4), sequence) -> (K, N, 4)`` to the joints of each Euler order
    (files such as CMU's 3ds Max conversions mix orders) and reassemble ``(J, N, 4)``."""
    orders = motion.skeleton.orders
    out = np.empty_like(motion.rotations)
    for seq in sorted(set(orders)):
        idx = [j for j, o in enumerate(orders) if o == seq]
        out[idx] = fn(motion.rotations[idx], seq)
    return out

"""The time axis of data sampled in frames at one rate: frame count, times and duration."""

from __future__ import annotations

import numpy as np

__all__ = ["Frames"]


class Frames:
    """Mixin for data with ``n_frames`` frames at ``rate`` Hz from ``start`` seconds.

    A subclass defines the ``n_frames`` property and the ``rate`` and ``start`` attributes.
    """

    n_frames: int
    rate: float
    start: float

    def __len__(self) -> int:
        return self.n_frames

    @property
    def times(self) -> np.ndarray:
        """Frame times in seconds, shape ``(n_frames,)``."""
        return self.start + np.arange(self.n_frames) / self.rate

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame (0 for one frame or none)."""
        return (self.n_frames - 1) / self.rate if self.n_frames else 0.0

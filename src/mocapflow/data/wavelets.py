"""Motions in the wavelet domain: a lifting decomposition of every joint, with the timing
and skeleton needed to turn it back into a :class:`~mocapflow.data.motion.Motion`.

:class:`LiftedMotion` wraps :class:`mocapflow.lifting.Decomposition` (joints on the
batch axis, shape ``(J, ..., 4)``), :class:`CompressedMotion` wraps
:class:`mocapflow.analysis.Compressed`. Both keep the source motion as a template
(skeleton, rate, start time, translations), which is shared, not copied.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mocapflow.analysis.compression import Compressed, decompress, encode
from mocapflow.data.motion import Motion
from mocapflow.data.registry import register_type
from mocapflow.lifting import Decomposition, inverse

__all__ = ["LiftedMotion", "CompressedMotion"]


def _with_rotations(template: Motion, rotations: np.ndarray, suffix: str) -> Motion:
    return Motion(template.skeleton, rotations, template.rate, start=template.start,
                  translations=template.translations, name=f"{template.name}{suffix}", up_axis=template.up_axis)


@register_type("mocapflow.LiftedMotion", "Every joint of a motion after the SQUAD lifting transform")
@dataclass(eq=False)
class LiftedMotion:
    """A decomposition with joints on the batch axis, and the motion it came from."""

    decomposition: Decomposition
    template: Motion

    def to_motion(self) -> Motion:
        """The inverse transform as a motion with the template's skeleton and timing."""
        return _with_rotations(self.template, inverse(self.decomposition), "")


@register_type("mocapflow.CompressedMotion", "A lifted motion with details discarded, and its size in bytes")
@dataclass(eq=False)
class CompressedMotion:
    """What :func:`mocapflow.analysis.compress` kept of each joint, and the motion it came from.

    ``precision_deg`` and ``codec`` are those used for :attr:`nbytes`.
    """

    compressed: Compressed
    template: Motion
    precision_deg: float = 0.01
    codec: str = "zlib"

    @property
    def nbytes(self) -> int:
        """Size of the encoded stream (:func:`mocapflow.analysis.encode`), bytes."""
        return len(encode(self.compressed, self.precision_deg, self.codec))

    def to_motion(self, quantised: bool = False) -> Motion:
        """Reconstruct; with ``quantised`` from the encoded bytes, as a receiver would.

        Parameters
        ----------
        quantised : bool
            Whether to decode the encoded bytes (what a receiver gets) rather than the kept coefficients.

        Returns
        -------
        Motion
        """
        source = encode(self.compressed, self.precision_deg, self.codec) if quantised else self.compressed
        return _with_rotations(self.template, decompress(source), "")

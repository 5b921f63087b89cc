"""Lifting nodes: the SQUAD transform forward and inverse, compression and decompression."""

from __future__ import annotations

from typing import Annotated, Literal, NamedTuple

import numpy as np

from mocapflow import lifting as L
from mocapflow.analysis import compress as compress_q
from mocapflow.data.motion import Motion
from mocapflow.data.params import Params, merged
from mocapflow.data.wavelets import CompressedMotion, LiftedMotion
from mocapflow.flow import Doc, Range, node
from mocapflow.nodes._common import parse_levels


@node("mocapflow.lifting.forward", category="lifting", title="Lifting forward")
def forward(motion: Annotated[Motion, Doc("the motion whose joint rotations to transform")],
            levels: Annotated[int, Range(0, 64), Doc("steps; 0 = as deep as possible")] = 0,
            update: Annotated[Literal["paper", "symmetric"],
                              Doc("the update step: the paper's, or symmetric in both neighbours")] = "paper"
            ) -> LiftedMotion:
    """SQUAD lifting transform of every joint (coarse signal + details per level)."""
    return LiftedMotion(L.forward(motion.rotations, levels=levels or None, update=update), motion)


@node("mocapflow.lifting.inverse", category="lifting", title="Lifting inverse")
def inverse(lifted: Annotated[LiftedMotion, Doc("a decomposition from Lifting forward")]) -> Motion:
    """Reconstruct the motion from its lifting decomposition."""
    return lifted.to_motion()


class CompressOutputs(NamedTuple):
    """Compress's outputs: the ``compressed`` motion, the encoded stream's size (``nbytes``)
    and the scalars kept per joint (``budget``).
    """
    compressed: CompressedMotion
    nbytes: int
    budget: int


@node("mocapflow.lifting.compress", category="lifting", title="Compress")
def compress(motion: Annotated[Motion, Doc("the motion to compress")],
             params: Annotated[Params | None, Doc("a sweep's entry; its keep overrides the setting")] = None,
             drop_levels: Annotated[str, Doc("levels whose details are all discarded, e.g. 7,8")] = "8",
             keep: Annotated[int, Range(0, None), Doc("keep at most this many details per joint; 0 = no limit")]
             = 0,
             precision_deg: Annotated[float, Range(1e-6, 10), Doc("quantisation step of the stored angles")]
             = 0.01,
             update: Annotated[Literal["paper", "symmetric"],
                               Doc("the update step: the paper's, or symmetric in both neighbours")] = "paper"
             ) -> CompressOutputs:
    """Discard lifting details (whole levels and/or all but the largest), and measure the bytes.

    ``nbytes`` is the size of the encoded stream of all joints (quantised rotation vectors,
    a bit mask of kept details, zlib). ``budget`` is the number of scalars kept per joint
    (3 per coarse sample and kept detail, the most over joints), for a baseline of equal
    size. A sweep's ``keep`` replaces the setting.
    """
    k = int(merged(params, keep=keep)["keep"])
    c = compress_q(motion.rotations, parse_levels(drop_levels, "drop_levels"), k or None, update=update)
    out = CompressedMotion(c, motion, precision_deg)
    budget = 3 * (c.decomposition.coarse.shape[-2] + int(np.max(c.n_kept)))
    return CompressOutputs(out, out.nbytes, budget)


@node("mocapflow.lifting.decompress", category="lifting", title="Decompress")
def decompress(compressed: Annotated[CompressedMotion, Doc("the output of Compress")],
               quantised: Annotated[bool, Doc("reconstruct from the encoded bytes, as a receiver would")] = True
               ) -> Motion:
    """Reconstruct a motion from what Compress kept."""
    return compressed.to_motion(quantised=quantised)

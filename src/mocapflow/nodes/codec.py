"""Codec nodes: a whole motion to bytes within a world-space tolerance, and back."""

from __future__ import annotations

from typing import Annotated, NamedTuple

from mocapflow.io.codec import decode_motion, encode_motion, read_header, reference_length
from mocapflow.data.motion import Motion
from mocapflow.errors import ParameterError
from mocapflow.flow import Doc, Range, node


class EncodeOutputs(NamedTuple):
    """Encode motion's outputs: the stream (``data``), its size in bytes (``nbytes``) and the
    largest world-space error of the decoded stream (``max_error``, skeleton length unit).
    """
    data: bytes
    nbytes: int
    max_error: float


@node("mocapflow.codec.encode", category="codec", title="Encode motion")
def encode(motion: Annotated[Motion, Doc("the motion to compress, whole")],
           tolerance: Annotated[float, Range(0, None), Doc("largest world-space error of any joint or end site, "
                                                           "skeleton length unit; 0 = use tolerance_share")] = 0.0,
           tolerance_share: Annotated[float, Range(0, 1), Doc("tolerance as a share of the skeleton height "
                                                              "(0.0005 = 0.05 %; of the joints' span for a "
                                                              "single joint)")] = 0.0005) -> EncodeOutputs:
    """Compress a whole motion (skeleton, rate, every track) into a stream whose decoded joints and end
    sites stay within the tolerance of the original on every frame (checked by the encoder).

    ``nbytes`` is the stream's size, ``max_error`` the largest error measured on the decoded stream.
    """
    tol = tolerance or tolerance_share * reference_length(motion)
    if tol <= 0:
        raise ParameterError("set a positive tolerance or tolerance_share")
    data = encode_motion(motion, tolerance=tol)
    return EncodeOutputs(data, len(data), float(read_header(data)["max_error"]))


@node("mocapflow.codec.decode", category="codec", title="Decode motion")
def decode(data: Annotated[bytes, Doc("a stream from Encode motion or mocapflow compress")]) -> Motion:
    """The motion stored in a stream written by *Encode motion* (or ``mocapflow compress``)."""
    return decode_motion(data)

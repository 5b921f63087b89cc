"""Conversion nodes: channels of a joint, Euler angles ↔ quaternions, continuity, resampling, lab frames."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np

from mocapflow.data.channel import QuaternionChannel, VectorChannel
from mocapflow.data.motion import Motion
from mocapflow.data.recording import Recording
from mocapflow.flow import Doc, Range, node
from mocapflow.nodes._common import with_rotations
from mocapflow.quaternion import make_continuous

#: The Euler sequences a setting may name: upper case intrinsic, lower case extrinsic.
SEQUENCES = ("ZXY", "ZYX", "XYZ", "XZY", "YXZ", "YZX", "zxy", "zyx", "xyz", "xzy", "yxz", "yzx")


def _timing(channel) -> dict:
    """The keyword arguments that give a new channel the same time axis."""
    return dict(rate=channel.rate, start=channel.start) if channel.uniform else dict(times=channel.times)


@node("mocapflow.convert.joint_channel", category="convert", title="Joint rotation channel")
def joint_channel(motion: Annotated[Motion, Doc("the motion to take the joint from")],
                  joint: Annotated[str, Doc("joint name; empty = the first joint")] = "") -> QuaternionChannel:
    """The local rotation of one joint as a quaternion channel (time-indexed, interpolating)."""
    return motion.channel(joint or 0)


@node("mocapflow.convert.to_euler", category="convert", title="Quaternions to Euler angles")
def to_euler(channel: Annotated[QuaternionChannel, Doc("unit quaternions (w, x, y, z)")],
             sequence: Annotated[str, Doc("scipy names: upper case intrinsic, lower case extrinsic")] = "ZXY"
             ) -> VectorChannel:
    """Euler angles in degrees (a 3-vector channel, one column per axis of ``sequence``)."""
    return VectorChannel(channel.euler(sequence, degrees=True), name=f"{channel.name} {sequence}", unit="deg",
                         **_timing(channel))


@node("mocapflow.convert.from_euler", category="convert", title="Euler angles to quaternions")
def from_euler(channel: Annotated[VectorChannel, Doc("Euler angles (deg), one column per axis of sequence")],
               sequence: Annotated[str, Doc("scipy names")] = "ZXY") -> QuaternionChannel:
    """Quaternions from Euler angles in degrees (columns in the axis order of ``sequence``)."""
    return QuaternionChannel.from_euler(channel.values, sequence, degrees=True, name=channel.name,
                                        **_timing(channel))


@node("mocapflow.convert.continuity", category="convert", title="Hemisphere continuity")
def continuity(motion: Annotated[Motion, Doc("the motion whose quaternions to make continuous")]) -> Motion:
    """Negate quaternions so that each is on the hemisphere of the one before (same rotations).

    The lifting nodes do this themselves; it matters for plotting components or for
    other tools' filters.
    """
    return with_rotations(motion, make_continuous(motion.rotations))


@node("mocapflow.convert.resample", category="convert", title="Resample motion")
def resample(motion: Annotated[Motion, Doc("the motion to resample")],
             rate_hz: Annotated[float, Range(0.1, 100_000), Doc("new frame rate (Hz)")] = 100.0,
             interpolation: Annotated[Literal["slerp", "squad", "nearest"],
                                      Doc("between rotation samples (translations: linear)")] = "squad") -> Motion:
    """Resample every joint's rotation channel (and translations, linearly) to ``rate_hz``.

    Goes through :meth:`QuaternionChannel.resample`, so samples between the originals
    are interpolated on the sphere; the span stays within the original frames.
    """
    rotations = np.stack([motion.channel(j).resample(rate_hz, interpolation).values
                          for j in range(motion.n_joints)])
    translations = {j: VectorChannel(v, rate=motion.rate, start=motion.start).resample(rate_hz, "linear").values
                    for j, v in motion.translations.items()}
    return Motion(motion.skeleton, rotations, rate_hz, start=motion.start, translations=translations,
                  name=motion.name, up_axis=motion.up_axis)


@node("mocapflow.convert.reorient", category="convert", title="Reorient lab frame")
def reorient(recording: Annotated[Recording, Doc("the recording to turn (motion and markers)")],
             up: Annotated[Literal["x", "y", "z"], Doc("the vertical axis of the new lab frame")] = "z"
             ) -> Recording:
    """The recording's motion and markers in a lab frame whose vertical axis is ``up`` (a 90° turn
    from the recording's own up axis; e.g. an OpenSim Y-up TRC into Vicon's Z-up frame)."""
    return recording.reoriented(up)

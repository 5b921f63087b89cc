"""Selection nodes: parts of a recording, joints, markers and time ranges."""

from __future__ import annotations

from typing import Annotated

import numpy as np

from mocapflow.data.markers import Markers
from mocapflow.data.motion import Motion
from mocapflow.data.recording import Recording
from mocapflow.data.skeleton import Skeleton
from mocapflow.errors import ParameterError
from mocapflow.flow import Doc, Range, node


def _names(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


@node("mocapflow.select.motion", category="select", title="Motion of recording")
def motion_of(recording: Annotated[Recording, Doc("a recording with a skeleton motion")]) -> Motion:
    """The skeleton motion of a recording (BVH, ASF/AMC); an error if it has none."""
    if recording.motion is None:
        raise ParameterError(f"{recording.metadata.get('path', 'the recording')} holds no skeleton motion")
    return recording.motion


@node("mocapflow.select.markers", category="select", title="Markers of recording")
def markers_of(recording: Annotated[Recording, Doc("a recording with markers")],
               labels: Annotated[str, Doc("comma-separated labels; empty keeps all")] = "") -> Markers:
    """The labelled 3-D markers of a recording (C3D, TRC), optionally only some labels."""
    markers = recording.markers
    if markers is None:
        raise ParameterError(f"{recording.metadata.get('path', 'the recording')} holds no markers")
    wanted = _names(labels)
    if not wanted:
        return markers
    idx = [markers.index(label) for label in wanted]
    return Markers([markers.labels[i] for i in idx], markers.positions[:, idx], markers.rate,
                   start=markers.start, unit=markers.unit,
                   residuals=None if markers.residuals is None else markers.residuals[:, idx],
                   descriptions=[markers.descriptions[i] for i in idx], up_axis=markers.up_axis)


@node("mocapflow.select.joints", category="select", title="Select joints")
def select_joints(motion: Annotated[Motion, Doc("the motion to take joints from")],
                  joints: Annotated[str, Doc("comma-separated joint names, e.g. LeftLeg; empty keeps all")]
                  = "") -> Motion:
    """Keep some joints' local rotations; each joint's parent becomes its nearest kept ancestor.

    World positions of a selection are meaningful only if it keeps every ancestor.
    """
    wanted = _names(joints)
    if not wanted:
        return motion
    sk = motion.skeleton
    idx = [sk.index(j) for j in wanted]
    if len(set(idx)) != len(idx):
        raise ParameterError(f"Select joints: a joint is named twice in {joints!r}")
    idx.sort()
    pos = {j: k for k, j in enumerate(idx)}

    def kept_parent(j: int) -> int:
        p = sk.parents[j]
        while p != -1 and p not in pos:
            p = sk.parents[p]
        return -1 if p == -1 else pos[p]

    sub = Skeleton([sk.names[i] for i in idx], [kept_parent(i) for i in idx], sk.offsets[idx],
                   [sk.orders[i] for i in idx], [sk.channels[i] for i in idx] if sk.channels else [],
                   unit=sk.unit)
    return Motion(sub, motion.rotations[idx], motion.rate, start=motion.start,
                  translations={pos[i]: v for i, v in motion.translations.items() if i in pos},
                  name=motion.name, up_axis=motion.up_axis)


@node("mocapflow.select.frames", category="select", title="Select frames")
def select_frames(motion: Annotated[Motion, Doc("the motion to cut")],
                  first: Annotated[int, Range(0, None), Doc("first frame (0-based)")] = 0,
                  count: Annotated[int, Range(0, None), Doc("number of frames; 0 = to the end")] = 0,
                  shorter: Annotated[bool, Doc("accept a motion that ends before first+count")] = False
                  ) -> Motion:
    """Frames ``first … first+count-1`` of a motion (the paper uses 512 frames of a walk)."""
    stop = None if count == 0 else first + count
    if shorter and stop is not None:
        stop = min(stop, motion.n_frames)
    if first >= motion.n_frames or (stop is not None and stop > motion.n_frames):
        raise ParameterError(f"Select frames: frames {first}…{(stop or motion.n_frames) - 1} are outside the "
                             f"{motion.n_frames} frames of {motion.name or 'the motion'}")
    return motion.slice_frames(first, stop)


@node("mocapflow.select.time", category="select", title="Select time range")
def select_time(motion: Annotated[Motion, Doc("the motion to cut")], start_s:
 Annotated[float, Doc("seconds")] = 0.0,
                end_s: Annotated[float, Doc("seconds; 0 = to the end")] = 0.0) -> Motion:
    """The frames whose times lie in ``[start_s, end_s]`` (seconds)."""
    t = motion.times
    hi = len(t) if end_s <= 0 else int(np.searchsorted(t, end_s + 1e-9, side="right"))
    lo = int(np.searchsorted(t, start_s - 1e-9, side="left"))
    if hi <= lo:
        raise ParameterError(f"Select time range: no frames between {start_s} s and {end_s} s "
                             f"(the motion spans {t[0]:.3f}–{t[-1]:.3f} s)")
    return motion.slice_frames(lo, hi)

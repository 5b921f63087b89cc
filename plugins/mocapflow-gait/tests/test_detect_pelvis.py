"""A sacral marker lost before the feet are: the other pelvis markers stand in for the frames it
misses (mocapflow_gait.detect, docs/gait-events.md, step 2), on a synthetic walk."""

from __future__ import annotations

import numpy as np
import pytest
from gait_synthetic import synthetic_walk

from mocapflow.data.markers import Markers
from mocapflow_gait.detect import detect_from_markers


def _without(markers: Markers, label: str, after_s: float) -> Markers:
    pos = markers.positions.copy()
    pos[markers.times > after_s, markers.labels.index(label)] = np.nan
    return Markers(markers.labels, pos, markers.rate, unit="mm", up_axis=markers.up_axis)


def test_the_pelvis_markers_fill_the_frames_the_sacrum_misses():
    markers, _ = synthetic_walk(duration=6.0)
    full = detect_from_markers(markers)
    cut = _without(markers, "SACR", 3.5)
    found = detect_from_markers(cut)
    assert len(found) == len(full) and max(e.time for e in full) > 4.5
    assert [e.time for e in found] == pytest.approx([e.time for e in full], abs=0.02)
    assert [(e.label, e.context) for e in found] == [(e.label, e.context) for e in full]
    # a sacrum named by the caller is taken as it is: the trial ends where it does
    named = detect_from_markers(cut, sacrum="SACR")
    assert max(e.time for e in named) < 3.6 < max(e.time for e in full)

"""The gait plug-in on its own: detection on a skeleton walk, the event file format, the nodes."""

from __future__ import annotations

import numpy as np
import pytest

from mocapflow import io, samples
from mocapflow.data.markers import Markers
from mocapflow.errors import FormatError, ParameterError
from mocapflow_gait import GaitEvents, detect_from_markers, detect_from_motion, gait_parameters
from mocapflow_gait import eventfile, nodes


@pytest.fixture(scope="module")
def walk():
    # frame 0 of the CMU conversions is a T-pose
    return io.read(samples.path("bvh/cmu_12_01_walk.bvh")).motion.slice_frames(1)


def test_events_alternate_and_gait_parameters_are_plausible(walk):
    ev = detect_from_motion(walk)
    strikes = ev.select("Foot Strike")
    assert len(strikes) >= 6
    sides = [e.context for e in strikes]
    assert all(a != b for a, b in zip(sides, sides[1:])), "heel strikes alternate left/right"
    offs = ev.select("Foot Off")
    for side in ("Left", "Right"):
        s, o = ev.select("Foot Strike", side).times, ev.select("Foot Off", side).times
        # every foot off falls between two strikes of the same foot (stance ends before the next strike)
        for t in o:
            if s[0] < t < s[-1]:
                k = np.searchsorted(s, t)
                assert s[k - 1] < t < s[k]
    params = {r["side"]: r for r in gait_parameters(ev)}
    for side in ("Left", "Right"):
        assert 1.0 < params[side]["stride_time_s"] < 1.6       # a slow walk, ~93 steps/min
        assert 55 < params[side]["stance_percent"] < 75        # stance is about 60% of a stride
    assert len(offs) >= 5


def test_markers_give_the_same_events_as_the_skeleton(walk):
    pos = walk.world_positions()
    names = ["Hips", "LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"]
    idx = [walk.skeleton.index(n) for n in names]
    markers = Markers(names, pos[:, idx], walk.rate, start=walk.start)
    a = detect_from_motion(walk)
    b = detect_from_markers(markers, *names, up="y")
    np.testing.assert_allclose(a.times, b.times)


def test_a_standing_trial_is_refused(walk):
    still = walk.slice_frames(0, 1)
    with pytest.raises(ParameterError, match="does not travel"):
        detect_from_motion(type(walk)(walk.skeleton, np.repeat(still.rotations, 50, axis=1), walk.rate))


def test_event_file_round_trip(tmp_path, walk):
    ev = detect_from_motion(walk)
    path = tmp_path / "walk.gaitevents"
    eventfile.write(ev, str(path))
    back = eventfile.read(str(path)).events
    assert isinstance(back, GaitEvents) and len(back) == len(ev)
    np.testing.assert_allclose(back.times, ev.times, atol=1e-6)
    assert [e.label for e in back] == [e.label for e in ev]


@pytest.mark.parametrize("text, line", [("time,side\n", 1), ("time_s,side,event\n0.1,Left\n", 2),
                                        ("time_s,side,event\nabc,Left,Foot Off\n", 2),
                                        ("time_s,side,event\n0.1,Up,Foot Off\n", 2)])
def test_bad_event_files(tmp_path, text, line):
    path = tmp_path / "bad.gaitevents"
    path.write_text(text)
    with pytest.raises(FormatError) as err:
        eventfile.read(str(path))
    assert err.value.line == line and "bad.gaitevents" in str(err.value)


def test_nodes_have_specs_and_run(walk):
    ev = nodes.detect_events(walk)
    assert nodes.detect_events.spec.id == "gait.detect_events"
    table = nodes.events_table(ev)
    assert table.columns == ["time_s", "side", "event"] and len(table) == len(ev)
    assert len(nodes.parameters(ev)) == 2


def test_the_skeleton_detector_takes_the_motions_up_axis(walk):
    assert walk.up_axis == "y"
    z_up = walk.reoriented("z")
    np.testing.assert_allclose(detect_from_motion(z_up).times, detect_from_motion(walk).times, atol=1e-9)
    np.testing.assert_allclose(detect_from_motion(z_up, up="z").times, detect_from_motion(walk).times, atol=1e-9)

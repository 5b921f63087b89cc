"""Marker gait events against the foot strikes and foot offs stored in real C3D files.

Every C3D under ``shared/data`` that mocapflow reads and that stores foot events is
checked against the target of issue 13: every stored event found within 3 frames,
mean absolute error at most 20 ms, no extra event between the first and the last
stored event. ``docs/gait-events.md`` has the figures and the two exceptions.
"""

from __future__ import annotations


import pytest

from mocapflow.errors import ParameterError
from mocapflow_gait import detect_from_markers
from mocapflow_gait.evaluation import compare, foot_events, recordings_with_foot_events
from mocapflow_gait.markersets import resolve_roles

#: Files that miss part of the target, with what they do meet and why.
#: qualisys_gait: its stored strikes come 2-4 frames (10-22 ms) before the heel's contact
#: (its deceleration), while the Vicon files' force-plate strikes agree with it within
#: about 2 frames; one strike is 4.3 frames (200 Hz) after the stored time.
EXCEPTIONS = {"c3d/qualisys_gait.c3d": {"tolerance_frames": 4.5}}
#: Files whose stored events cannot be compared: the markers hold nothing to detect from.
NO_MARKERS = {"edge/c3d/parameterOverflow.c3d": "no sample"}   # every marker is (0, 0, 0) in every frame
KNOWN = {"c3d/vicon_PiG_Motion3_FF.c3d", "c3d/vicon_FunctionalWalk.c3d", "c3d/qualisys_gait.c3d"}
#: c3d.org sample01 (six encodings, and TESTDPI, the same data): three right-foot events in the header's event
#: block (RIC, RHS, RTO at 50 Hz); the left foot's are not stored, so the detected ones count as extra.
RIGHT_FOOT_ONLY = {f"c3d/c3dorg_sample01/Eb015{k}.c3d" for k in ("pi", "pr", "vi", "vr", "si", "sr")} | \
    {"edge/c3d/sample08_TESTDPI_extra_blocks.c3d"}


@pytest.fixture(scope="module")
def recordings(shared_data):
    return recordings_with_foot_events(shared_data)


def test_the_real_files_with_stored_events_are_all_checked(recordings):
    assert KNOWN <= set(recordings)
    assert set(recordings) <= KNOWN | set(NO_MARKERS) | set(EXCEPTIONS) | RIGHT_FOOT_ONLY


@pytest.mark.parametrize("name", sorted(RIGHT_FOOT_ONLY))
def test_the_header_events_of_sample01_are_found(recordings, name):
    rec = recordings[name]
    stored = foot_events(rec.events)
    s = compare(detect_from_markers(rec.markers), stored, rec.markers.rate).summary(3.0)
    assert s["stored"] == s["found"] == 3 and s["max_abs_frames"] <= 3.0, s


@pytest.mark.parametrize("name", sorted(KNOWN))
def test_detected_events_match_the_stored_ones(recordings, name):
    rec = recordings[name]
    markers = rec.markers
    stored = foot_events(rec.events)
    found = detect_from_markers(markers)          # markers, up axis and sacrum chosen from the file
    c = compare(found, stored, markers.rate)
    tolerance = EXCEPTIONS.get(name, {}).get("tolerance_frames", 3.0)
    s = c.summary(tolerance)
    assert s["stored"] == len(stored) >= 7
    assert s["found"] == s["stored"], [(m.label, m.side, m.stored, m.error_s) for m in c.matches]
    assert s["mean_abs_ms"] <= 20.0 and s["extra"] == 0, s
    if name not in EXCEPTIONS:
        assert c.meets(3.0, 20.0)


@pytest.mark.parametrize("name", sorted(NO_MARKERS))
def test_files_whose_markers_hold_nothing_say_so(recordings, name):
    with pytest.raises(ParameterError, match=NO_MARKERS[name]):
        detect_from_markers(recordings[name].markers)


def test_the_vicon_sacrum_marker_seen_in_no_frame_gives_way_to_the_spines(recordings):
    # vicon_FunctionalWalk lists SACR but never saw it: the posterior spines stand in
    markers = recordings["c3d/vicon_FunctionalWalk.c3d"].markers
    assert "SACR" in markers.labels
    assert resolve_roles(markers)["sacrum"] == "LPSI+RPSI"


@pytest.mark.parametrize("name, mean_frames, within_2", [("c3d/vicon_FunctionalWalk.c3d", 0.65, 11),
                                                         ("c3d/vicon_PiG_Motion3_FF.c3d", 0.68, 11)])
def test_the_plates_and_their_patterns_bring_the_vicon_walks_closer(recordings, name, mean_frames, within_2):
    # as offered with the file's plates (timing, then autocorrelation): issue 13's target, and closer than
    # the markers alone (FunctionalWalk: 1.05 frames, 10 of 11 within 2; PiG_Motion3_FF: 0.89, 10 of 12)
    rec = recordings[name]
    c = compare(detect_from_markers(rec.markers, analogs=rec.analogs), foot_events(rec.events), rec.markers.rate)
    s = c.summary(2.0)
    assert c.meets(3.0, 20.0)
    assert s["mean_abs_frames"] == pytest.approx(mean_frames, abs=0.01) and s["found"] == within_2, s

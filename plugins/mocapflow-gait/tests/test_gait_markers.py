"""Marker gait events on synthetic walks: direction, end gaps, marker choice, errors, the up axis."""

from __future__ import annotations

import numpy as np
import pytest

from gait_synthetic import synthetic_walk
from mocapflow.data.events import Event, Events
from mocapflow.data.markers import Markers
from mocapflow.errors import ParameterError
from mocapflow_gait import detect_from_markers, nodes
from mocapflow_gait.detect import progression_direction
from mocapflow_gait.evaluation import compare, foot_events
from mocapflow_gait.markersets import candidates, normalise_label, resolve_roles


def _angle_deg(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def _relabel(markers: Markers, names: dict) -> Markers:
    return Markers([names.get(x, x) for x in markers.labels], markers.positions, markers.rate,
                   start=markers.start, up_axis=markers.up_axis)


def _drop(markers: Markers, *labels: str) -> Markers:
    keep = [i for i, x in enumerate(markers.labels) if x not in labels]
    return Markers([markers.labels[i] for i in keep], markers.positions[:, keep], markers.rate,
                   start=markers.start, up_axis=markers.up_axis)


def _times(ev, label, side):
    return ev.select(label, side).times


def test_the_direction_is_a_fit_of_the_whole_path_not_its_end_samples():
    t = np.arange(400) / 100.0
    heading = np.radians(30.0)
    fwd, side = np.array([np.cos(heading), np.sin(heading), 0]), np.array([-np.sin(heading), np.cos(heading), 0])
    path = (1200 * t)[:, None] * fwd + (40 * np.sin(2 * np.pi * t / 1.1))[:, None] * side + [0, 0, 950]
    path[:30] = np.nan          # gaps at both ends: first minus last sample would be NaN
    path[-45:] = np.nan
    path[-46] += 900 * side     # and a stray last sample a first-minus-last rule would follow 12 degrees off
    d = progression_direction(path, "z", t)
    assert _angle_deg(d, fwd) < 1.0 and abs(d[2]) == 0.0 and np.isclose(np.linalg.norm(d), 1.0)
    assert _angle_deg(progression_direction(path[::-1], "z", t), -fwd) < 1.0   # walking the other way
    y_up = path[:, [0, 2, 1]]
    assert _angle_deg(progression_direction(y_up, "y", t), fwd[[0, 2, 1]]) < 1.0


def test_a_root_with_one_sample_or_no_horizontal_extent_is_refused():
    with pytest.raises(ParameterError, match="fewer than two"):
        progression_direction(np.r_[[[0.0, 0, 0]], np.full((5, 3), np.nan)], "z")
    with pytest.raises(ParameterError, match="does not travel"):
        progression_direction(np.c_[np.zeros(10), np.zeros(10), np.linspace(0, 1, 10)], "z")


def test_strikes_are_timed_at_the_heel_contact_and_zeni_is_early():
    markers, truth = synthetic_walk()
    refined, zeni = detect_from_markers(markers), detect_from_markers(markers, method="zeni")
    for side in ("Left", "Right"):
        np.testing.assert_allclose(_times(refined, "Foot Strike", side), truth[side], atol=0.5 / markers.rate)
        early = np.asarray(truth[side]) - _times(zeni, "Foot Strike", side)
        assert np.all(early > 3 / markers.rate)      # Zeni's heel peak precedes the contact
        np.testing.assert_allclose(_times(refined, "Foot Off", side), _times(zeni, "Foot Off", side))
    assert len(refined.select("Foot Off")) == 8


def test_gaps_at_both_ends_are_trimmed_and_events_inside_are_unchanged():
    markers, truth = synthetic_walk()
    full = detect_from_markers(markers)
    pos = markers.positions.copy()
    col = {x: i for i, x in enumerate(markers.labels)}
    pos[:25, col["LPSI"]] = np.nan                  # the sacrum (from LPSI/RPSI) starts late
    pos[-40:, col["RHEE"]] = np.nan                 # the right heel leaves early
    pos[:12, col["LTOE"]] = pos[-8:, col["LTOE"]] = 0.0   # Vicon's zeros for a marker not seen
    pos[200:205, col["LHEE"]] = np.nan              # and an interior gap of 50 ms, filled
    gappy = Markers(markers.labels, pos, markers.rate, up_axis="z")
    gappy = _drop(gappy, "SACR")
    ev = detect_from_markers(gappy)
    # a strike needs Zeni's heel peak (~50 ms before it) inside the data, so events from 0.1 s
    # after the sacrum starts to 0.1 s before the right heel stops are kept
    kept = [e for e in full if 0.25 + 0.1 < e.time < markers.times[-40] - 0.1]
    for e in kept:
        same = _times(ev, e.label, e.context)
        assert same.size and np.abs(same - e.time).min() < 0.3 / markers.rate, e
    assert all(e.time > 0.25 for e in ev)          # nothing where the sacrum is missing
    assert _times(ev, "Foot Strike", "Right").max() < markers.times[-40]


@pytest.mark.parametrize("start_s", np.arange(0.0, 1.1, 0.05))
def test_no_event_appears_at_the_ends_of_a_cut_trial(start_s):
    # cut a walk at every phase of the stride: what is found must be a true event, and true
    # events well inside the trial must be found
    markers, truth = synthetic_walk(duration=6.0)
    full = detect_from_markers(markers)
    a = int(round(start_s * markers.rate))
    b = a + int(round(2.6 * markers.rate))
    cut = Markers(markers.labels, markers.positions[a:b], markers.rate, start=markers.times[a], up_axis="z")
    ev = detect_from_markers(cut)
    for e in ev:
        same = _times(full, e.label, e.context)
        assert np.abs(same - e.time).min() < 1.0 / markers.rate, (e, start_s)
    inside = [e for e in full if cut.times[0] + 0.25 < e.time < cut.times[-1] - 0.25]
    for e in inside:
        assert np.abs(_times(ev, e.label, e.context) - e.time).min() < 1.0 / markers.rate, (e, start_s)


@pytest.mark.parametrize("case, expected", [
    ("sacr", "SACR"),
    ("sacr_nan", "LPSI+RPSI"),
    ("sacr_zero", "LPSI+RPSI"),
    ("sacr_rarely_seen", "LPSI+RPSI"),
    ("one_psis_missing", "LASI+RASI+LPSI"),
    ("asis_only", "LASI+RASI"),
])
def test_the_sacrum_falls_back_on_what_the_file_has(case, expected):
    markers, truth = synthetic_walk()
    col = {x: i for i, x in enumerate(markers.labels)}
    pos = markers.positions.copy()
    if case == "sacr_nan":
        pos[:, col["SACR"]] = np.nan
    elif case == "sacr_zero":
        pos[:, col["SACR"]] = 0.0
    elif case == "sacr_rarely_seen":
        pos[100:, col["SACR"]] = np.nan
    m = Markers(markers.labels, pos, markers.rate, up_axis="z")
    if case == "one_psis_missing":
        m = _drop(m, "SACR", "RPSI")
    elif case == "asis_only":
        m = _drop(m, "SACR", "LPSI", "RPSI")
    assert resolve_roles(m)["sacrum"] == expected
    ev = detect_from_markers(m)
    for side in ("Left", "Right"):
        np.testing.assert_allclose(_times(ev, "Foot Strike", side), truth[side], atol=1.0 / m.rate)


@pytest.mark.parametrize("names, roles", [
    ({"SACR": "VSAC"}, {"sacrum": "VSAC"}),                                       # Helen Hayes
    ({"LPSI": "L.PSIS", "RPSI": "R.PSIS", "LHEE": "L.Heel", "LTOE": "L.Toe", "RHEE": "R.Heel", "RTOE": "R.Toe",
      "SACR": "S"}, {"sacrum": "L.PSIS+R.PSIS", "left_heel": "L.Heel", "right_toe": "R.Toe"}),   # CODA
    ({"LPSI": "L_IPS", "RPSI": "R_IPS", "LHEE": "L_FCC", "LTOE": "L_FM2", "RHEE": "R_FCC", "RTOE": "R_FM2",
      "SACR": "S"}, {"sacrum": "L_IPS+R_IPS", "left_heel": "L_FCC", "right_toe": "R_FM2"}),      # Qualisys
    ({"SACR": "sacrum", "LHEE": "l mall", "LTOE": "l met", "RHEE": "r mall", "RTOE": "r met"},
     {"sacrum": "sacrum", "left_heel": "l mall", "right_toe": "r met"}),                       # BTS
    ({x: f"Jane:{x.lower()}" for x in ("SACR", "LHEE", "LTOE", "RHEE", "RTOE")},
     {"sacrum": "Jane:sacr", "left_heel": "Jane:lhee"}),                                      # prefix, case
])
def test_other_marker_sets_are_recognised(names, roles):
    markers, truth = synthetic_walk()
    m = _relabel(markers, names)
    found = resolve_roles(m)
    assert {k: found[k] for k in roles} == roles
    ev = detect_from_markers(m)
    np.testing.assert_allclose(_times(ev, "Foot Strike", "Left"), truth["Left"], atol=1.0 / m.rate)


def test_a_file_without_heels_names_the_missing_roles_the_labels_tried_and_its_own():
    markers, _ = synthetic_walk()
    m = _drop(markers, "LHEE", "RHEE")
    with pytest.raises(ParameterError) as err:
        detect_from_markers(m)
    msg = str(err.value)
    assert "left heel (tried LHEE" in msg and "right heel (tried RHEE" in msg and "L_FCC" in msg
    assert "sacrum" not in msg.split("Its markers")[0] and "toe (" not in msg
    assert "Its markers: SACR, LPSI, RPSI, LASI, RASI, LTOE, RTOE" in msg


def test_named_markers_must_exist_and_have_samples():
    markers, _ = synthetic_walk()
    pos = markers.positions.copy()
    pos[:, markers.labels.index("LTOE")] = np.nan
    m = Markers(markers.labels, pos, markers.rate, up_axis="z")
    with pytest.raises(ParameterError, match=r"left heel: 'LHEX' is not in the file.*left toe: 'LTOE' has no sample"):
        detect_from_markers(m, left_heel="LHEX", left_toe="LTOE")
    ev = detect_from_markers(markers, sacrum="LPSI+RPSI", left_heel="LHEE", right_toe="rtoe")
    assert len(ev.select("Foot Strike")) == 8


def test_a_marker_present_but_never_seen_is_reported_as_such():
    markers, _ = synthetic_walk()
    pos = markers.positions.copy()
    for x in ("SACR", "LPSI", "RPSI", "LASI", "RASI"):
        pos[:, markers.labels.index(x)] = 0.0
    with pytest.raises(ParameterError, match=r"sacrum \(tried SACR.*SACR, LPSI\+RPSI.* are in the file but have "
                                             r"no sample"):
        detect_from_markers(Markers(markers.labels, pos, markers.rate, up_axis="z"))


def test_up_defaults_to_the_recordings_axis():
    z_up, truth = synthetic_walk()
    y_up, _ = synthetic_walk(up="y")
    a, b = detect_from_markers(z_up), detect_from_markers(y_up)
    np.testing.assert_allclose(a.times, b.times, atol=1e-9)
    np.testing.assert_allclose(detect_from_markers(y_up, up="y").times, b.times)
    unknown = Markers(y_up.labels, y_up.positions, y_up.rate)
    with pytest.raises(ParameterError, match=r"up_axis is None.*pass up="):
        detect_from_markers(unknown)
    with pytest.raises(ParameterError, match="up must be"):
        detect_from_markers(z_up, up="w")


def test_a_treadmill_walk_is_refused():
    markers, _ = synthetic_walk()
    col = markers.labels.index("SACR")
    drift = markers.positions[:, col] - markers.positions[:1, col]
    drift[:, 2] = 0.0
    still = Markers(markers.labels, markers.positions - drift[:, None], markers.rate, up_axis="z")
    with pytest.raises(ParameterError, match="does not travel"):
        detect_from_markers(still)


def test_the_marker_node_defaults_to_auto():
    markers, truth = synthetic_walk()
    spec = {s.name: s for s in nodes.detect_events_markers.spec.settings}
    assert spec["up"].default == "auto" and spec["sacrum"].default == "auto" and spec["method"].default == "refined"
    ev = nodes.detect_events_markers(markers)
    np.testing.assert_allclose(_times(ev, "Foot Strike", "Right"), truth["Right"], atol=1.0 / markers.rate)


def test_labels_normalise_and_candidates_cover_the_lab_sets():
    assert normalise_label("Subject 1:L.Heel") == normalise_label("l_heel") == "lheel"
    assert candidates("sacrum")[:1] == ["SACR"] and "LPSI+RPSI" in candidates("sacrum")
    assert candidates("sacrum").index("LPSI+RPSI") < candidates("sacrum").index("LASI+RASI+LPSI+RPSI")
    for label in ("LHEE", "L_FCC", "LANK", "LFT3"):
        assert label in candidates("left_heel")
    assert "R_FM1+R_FM5" in candidates("right_toe")


def test_stored_events_under_other_names_and_the_comparison():
    stored = Events([Event(1.00, "LHS"), Event(1.50, "RTO"), Event(2.10, "Left Foot Strike"),
                     Event(2.60, "Foot Off", "Right"), Event(3.0, "General")])
    ref = foot_events(stored)
    assert [(e.label, e.context) for e in ref] == [("Foot Strike", "Left"), ("Foot Off", "Right"),
                                                   ("Foot Strike", "Left"), ("Foot Off", "Right")]
    detected = Events([Event(1.02, "Foot Strike", "Left"), Event(2.09, "Foot Strike", "Left"),
                       Event(1.55, "Foot Strike", "Right"), Event(2.62, "Foot Off", "Right")])
    c = compare(detected, stored, rate=100.0)
    s = c.summary()
    assert s["stored"] == 4 and s["missed"] == 1 and s["found"] == 3 and s["extra"] == 1
    assert c.missed[0].stored == 1.50 and c.extra[0].time == 1.55
    np.testing.assert_allclose(sorted(c.errors_frames()), [-1.0, 2.0, 2.0])
    assert not c.meets()


def test_the_marker_node_given_a_recording_times_events_by_its_plates(shared_data):
    """Wired straight from Read file, the node takes the recording's plates (and the foot's pattern there),
    as ``detect_from_markers(markers, analogs=...)`` does; given the markers alone, it cannot."""
    from mocapflow import io

    rec = io.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    with_plates = nodes.detect_events_markers(rec)
    assert [(e.time, e.label, e.context) for e in with_plates] == \
        [(e.time, e.label, e.context) for e in detect_from_markers(rec.markers, analogs=rec.analogs)]
    alone = nodes.detect_events_markers(rec.markers)
    assert len(alone) == len(with_plates)
    moved = [abs(a.time - b.time) for a, b in zip(alone, with_plates)]
    assert 1e-6 < max(moved) < 2.0 / rec.rate  # the plates move events, by less than two frames on this walk

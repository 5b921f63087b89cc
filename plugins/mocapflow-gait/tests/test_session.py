"""A session of real walks analysed: events, cycles, normalised curves, spatiotemporal parameters."""

from __future__ import annotations

import numpy as np
import pytest
from gait_synthetic import synthetic_walk

from mocapflow import io
from mocapflow.data.recording import Recording
from mocapflow.errors import ParameterError
from mocapflow_gait import analyse
from mocapflow_gait.cycles import Cycle, find_cycles, normalise
from mocapflow_gait.variables import GPS_VARIABLES, KINEMATIC_PANEL, pig_variable

REPO_CORPUS = __import__("pathlib").Path(__file__).resolve().parents[3] / "tests" / "corpus" / "c3d_public"


def _value(session, trial, side, parameter):
    st = session.spatiotemporal
    return st[(st.trial == trial) & (st.side == side) & (st.parameter == parameter)].value.to_numpy()


@pytest.fixture(scope="module")
def pig(shared_data):
    return analyse([shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d"])


def test_pig_walk_cycles_have_101_samples_and_a_knee_flexion_peak_in_swing(pig):
    assert pig.trials == ["vicon_PiG_Motion3_FF"]
    assert set(pig.events.origin) == {"stored"} and len(pig.events) == 12
    c = pig.cycles
    assert list(c.columns) == ["trial", "side", "cycle", "variable", "percent", "value", "unit"]
    sizes = c.groupby(["trial", "side", "cycle", "variable"]).size()
    assert (sizes == 101).all() and len(sizes) > 0
    assert set(GPS_VARIABLES) <= set(c.variable)
    for side in "LR":
        knee = c[(c.side == side) & (c.variable == "KneeAngles.sagittal")]
        for _, cyc in knee.groupby("cycle"):
            peak = cyc.loc[cyc.value.idxmax()]
            assert 60 <= peak.percent <= 85 and 50 <= peak.value <= 75, (side, peak.percent, peak.value)
            assert cyc.unit.iloc[0] == "deg"


def test_pig_kinetics_are_per_kilogram_as_nexus_writes_them(pig, shared_data):
    """Nexus writes PiG moments and powers per kg under POINT units "Nmm" and "W": they are kept as they are
    (an ankle moment of 1.6 N.m/kg, a power of 3.6 W/kg), not divided by the 74 kg again."""
    assert pig.body_mass == pytest.approx(74.0)
    c = pig.cycles
    assert set(c[c.variable == "KneeMoment.sagittal"].unit) == {"N.mm/kg"}
    assert set(c[c.variable == "AnklePower.sagittal"].unit) == {"W/kg"}
    rec = io.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    ch = rec.channels["LAnklePower"]
    first = pig.events[(pig.events.side == "L") & (pig.events.event == "strike")].time_s.min()
    expected = np.interp(first, ch.times, ch.values[:, 2])
    row = c[(c.side == "L") & (c.variable == "AnklePower.sagittal") & (c.percent == 0)].iloc[0]
    assert row.value == pytest.approx(expected, abs=1e-9)
    ankle = c[c.variable == "AnkleMoment.sagittal"].value.abs().max()
    assert 1000 < ankle < 2500  # N.mm/kg: 1-2.5 N.m/kg, a walking ankle's


def test_a_body_scale_moment_is_divided_by_the_body_mass():
    from mocapflow_gait.session import _per_kg_already

    assert _per_kg_already(np.array([1650.0, -200.0]), "Nmm")          # PiG as Nexus writes it
    assert not _per_kg_already(np.array([120_000.0, np.nan]), "Nmm")   # 120 N.m: a body's own
    assert not _per_kg_already(np.array([150.0]), "W") and _per_kg_already(np.array([3.6]), "W")


def test_pig_walk_spatiotemporal_parameters(pig):
    st = pig.spatiotemporal
    assert list(st.columns) == ["trial", "side", "cycle", "parameter", "value", "unit"]
    # the ANALYSIS group of this file is empty (USED = 0): its values are checked against the events
    # and against the walk itself: 111 steps/min, 1.24 m/s, 1.34 m strides, stance 60-61 %
    for side in "LR":
        assert _value(pig, "vicon_PiG_Motion3_FF", side, "cadence").mean() == pytest.approx(111.4, abs=0.5)
        assert _value(pig, "vicon_PiG_Motion3_FF", side, "walking_speed").mean() == pytest.approx(1.24, abs=0.01)
        assert _value(pig, "vicon_PiG_Motion3_FF", side, "stride_length").mean() == pytest.approx(1.34, abs=0.01)
        stance = _value(pig, "vicon_PiG_Motion3_FF", side, "stance")
        swing = _value(pig, "vicon_PiG_Motion3_FF", side, "swing")
        assert np.allclose(stance + swing, 100) and (58 < stance).all() and (stance < 63).all()
        dbl = _value(pig, "vicon_PiG_Motion3_FF", side, "double_support")
        single = _value(pig, "vicon_PiG_Motion3_FF", side, "single_support")
        assert np.allclose(dbl + single, stance)
        assert (0.05 < _value(pig, "vicon_PiG_Motion3_FF", side, "step_width")).all()
    s = pig.summary
    assert list(s.columns) == ["side", "parameter", "mean", "sd", "n", "unit"]
    row = s[(s.side == "L") & (s.parameter == "cadence")].iloc[0]
    assert row.n == 2 and row.unit == "steps/min"
    assert "<table>" in pig._repr_html_() and "cadence" in pig._repr_html_()


def test_stored_stance_against_vicon_analysis_group():
    """btk_Analysis.c3d stores Vicon's ANALYSIS values (stance % per side) beside its events."""
    s = analyse([REPO_CORPUS / "btk_Analysis.c3d"])
    assert _value(s, "btk_Analysis", "L", "stance")[0] == pytest.approx(72.26255798339844, abs=1e-3)
    assert _value(s, "btk_Analysis", "R", "stance")[0] == pytest.approx(58.37328338623047, abs=1e-3)
    assert not any("no body mass" in w for w in s.warnings)  # its kinetics are per kg already


def test_synthetic_walk_known_parameters(tmp_path):
    markers, strikes = synthetic_walk(heading_deg=30.0)
    path = tmp_path / "synthetic.c3d"
    io.write(Recording(markers=markers), path)
    s = analyse([path], events="detected")
    for side in "LR":
        assert _value(s, "synthetic", side, "stride_length") == pytest.approx(1.32, abs=0.01)
        assert _value(s, "synthetic", side, "walking_speed") == pytest.approx(1.2, abs=0.01)
        assert _value(s, "synthetic", side, "cadence") == pytest.approx(120 / 1.1, abs=1.0)
        assert _value(s, "synthetic", side, "step_width") == pytest.approx(0.2, abs=0.005)
        assert _value(s, "synthetic", side, "step_length") == pytest.approx(0.66, abs=0.01)
        assert _value(s, "synthetic", side, "step_time") == pytest.approx(0.55, abs=0.02)


def test_bts_walk_warns_of_the_right_strike_its_heel_marker_loses(shared_data):
    s = analyse(shared_data / "edge" / "c3d" / "sample28_bts_dynamic_missing_params.c3d")
    assert set(s.events.origin) == {"detected"}
    missing = [w for w in s.warnings if "no strike near" in w]
    assert len(missing) == 1 and "side R" in missing[0] and "sample28_bts_dynamic_missing_params" in missing[0]
    assert "2.6" in missing[0]  # the right heel marker ends at 2.62 s, a stride after the strike at 1.72 s


def test_header_events_without_a_cycle_fall_back_to_detection(shared_data):
    s = analyse(sorted((shared_data / "c3d" / "c3dorg_sample01").glob("Eb015*.c3d")))
    assert len(s.trials) == 6
    assert all(any(t in w and "hold no complete cycle" in w for w in s.warnings) for t in s.trials)
    with pytest.raises(ParameterError, match="no usable trial"):  # "stored" means stored
        analyse([shared_data / "c3d" / "c3dorg_sample01" / "Eb015pi.c3d"], events="stored")


def test_both_keeps_stored_and_detected_and_cuts_cycles_from_the_stored(shared_data, pig):
    both = analyse([shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d"], events="both")
    assert both.events.origin.value_counts().to_dict() == {"stored": 12, "detected": 12}
    assert both.spatiotemporal.equals(pig.spatiotemporal)


def test_bad_file_is_listed_and_the_others_analysed(shared_data):
    s = analyse([REPO_CORPUS / "btk_MyCube.c3d", shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d"])
    assert s.trials == ["btk_MyCube", "vicon_PiG_Motion3_FF"]
    bad = s.excluded[s.excluded.trial == "btk_MyCube"]
    assert len(bad) == 1 and np.isnan(bad.cycle.iloc[0])
    assert any(w.startswith("btk_MyCube: left out:") for w in s.warnings)
    assert set(s.spatiotemporal.trial) == {"vicon_PiG_Motion3_FF"}
    with pytest.raises(ParameterError, match="no usable trial"):
        analyse([REPO_CORPUS / "btk_MyCube.c3d"])
    with pytest.raises(ParameterError, match="no trial"):
        analyse([])


def test_cycles_excluded_with_reasons():
    kept, excluded = find_cycles([0.0, 1.0, 2.0, 3.6, 4.6], [0.6, 2.9, 4.2])
    assert [k for k, _ in kept] == [0, 3]
    reasons = dict((k, r) for k, _, r in excluded)
    assert "no foot off" in reasons[1] and "+60 %" in reasons[2]


def test_normalise_keeps_long_gaps_as_gaps():
    t = np.arange(100) / 100.0
    v = t.copy()
    v[20:23] = np.nan   # 3 frames: bridged
    v[50:54] = np.nan   # 4 frames: stays a gap
    out = normalise(t, v, Cycle(0.0, 0.99, 0.6), 100.0)
    assert out.shape == (101,)
    pct = np.linspace(0, 0.99, 101)
    assert np.allclose(out[(pct > 0.195) & (pct < 0.235)], pct[(pct > 0.195) & (pct < 0.235)])
    assert np.isnan(out[(pct > 0.495) & (pct < 0.535)]).all()


def test_variable_names():
    assert pig_variable("LKneeAnglesV")[:2] == ("L", "KneeAngles")
    assert KINEMATIC_PANEL[2] == ("Knee", ["KneeAngles.sagittal", "KneeAngles.frontal", "KneeAngles.transverse"])
    assert len(GPS_VARIABLES) == 9


def test_opensim_treadmill_walk_events_from_its_force_plates(shared_data):
    s = analyse([shared_data / "opensim" / "gait2354_subject01_walk1.trc"])
    ev = s.events
    strikes = ev[ev.event == "strike"]
    # 20 N crossings of ground_force_vy (right heel's plate) and 1_ground_force_vy (left's)
    assert strikes[strikes.side == "R"].time_s.round(2).tolist() == [0.62, 1.85]
    assert strikes[strikes.side == "L"].time_s.round(2).tolist() == [1.25, 2.46]
    assert any("treadmill" in w for w in s.warnings)
    assert np.isnan(_value(s, "gait2354_subject01_walk1", "R", "walking_speed")).all()
    assert _value(s, "gait2354_subject01_walk1", "R", "cadence")[0] == pytest.approx(97.2, abs=0.1)
    assert _value(s, "gait2354_subject01_walk1", "R", "step_width")[0] == pytest.approx(0.147, abs=0.005)
    knee = s.cycles[(s.cycles.side == "R") & (s.cycles.variable == "KneeAngles.sagittal")]
    assert len(knee) == 101
    peak = knee.loc[knee.value.idxmax()]  # OpenSim's knee_angle_r is negative in flexion: sign turned
    assert 60 <= peak.percent <= 85 and 60 <= peak.value <= 75
    assert knee.value.isna().sum() == 21  # the IK MOT ends at 1.6 s, 0.25 s before the cycle does


def test_a_glob_of_trials_and_the_masses_they_state(shared_data):
    s = analyse(str(shared_data / "c3d" / "vicon_*.c3d"))
    assert s.trials == ["vicon_FunctionalWalk", "vicon_PiG_Motion3_FF"]
    assert s.body_mass == pytest.approx(60.0)
    assert any("body masses differ (60, 74 kg)" in w for w in s.warnings)
    with pytest.raises(ParameterError, match="events must be one of"):
        analyse(str(shared_data / "c3d" / "vicon_*.c3d"), events="plates")


@pytest.mark.parametrize("name", ["vicon_PiG_Motion3_FF", "vicon_FunctionalWalk", "qualisys_gait"])
def test_walking_speed_from_the_heels_matches_the_sacrum(shared_data, name):
    """An independent check: the sacrum's mean speed from the first strike to the last (1.236, 1.200,
    1.461 m/s) against the mean of the cycles' heel-based speeds (1.241, 1.204, 1.470 m/s)."""
    from mocapflow_gait.detect import progression_direction
    from mocapflow_gait.markersets import resolve_roles, role_positions

    path = shared_data / "c3d" / f"{name}.c3d"
    s = analyse([path])
    m = io.read(path).markers
    sacrum = role_positions(m, resolve_roles(m)["sacrum"])
    ok = np.isfinite(sacrum).all(axis=1)
    along = sacrum[ok] @ progression_direction(sacrum, m.up_axis, m.times)
    strikes = s.events[s.events.event == "strike"].time_s
    a, b = np.interp([strikes.min(), strikes.max()], m.times[ok], along)
    sacrum_speed = (b - a) / (strikes.max() - strikes.min()) / 1000.0
    speeds = s.spatiotemporal[s.spatiotemporal.parameter == "walking_speed"].value
    assert speeds.mean() == pytest.approx(sacrum_speed, abs=0.012)


def test_opensim_pelvis_signs_read_as_plug_in_gait_against_the_markers(shared_data):
    """Right pelvic rotation follows the right ASIS ahead of the left (r = 0.98), the tilt the
    anterior spines' drop against the sacrum (r = 0.76): positive anterior, as in Plug-in Gait."""
    from mocapflow_gait.variables import opensim_variable

    m = io.read(shared_data / "opensim" / "gait2354_subject01_walk1.trc").markers
    ik = io.read(shared_data / "opensim" / "gait2354_subject01_walk1_ik.mot").channels
    pos = {k: m.positions[:, m.labels.index(k)] for k in ("R.ASIS", "L.ASIS", "V.Sacral")}
    at = lambda x: np.interp(ik["pelvis_tilt"].times, m.times, x)  # noqa: E731
    ahead = at(pos["R.ASIS"][:, 0] - pos["L.ASIS"][:, 0])
    front = (pos["R.ASIS"] + pos["L.ASIS"]) / 2 - pos["V.Sacral"]
    anterior = at(np.degrees(np.arctan2(-front[:, 1], front[:, 0])))
    (_, _, sign_rot), = [r for r in opensim_variable("pelvis_rotation") if r[0] == "R"]
    (_, _, sign_tilt), = [r for r in opensim_variable("pelvis_tilt") if r[0] == "R"]
    assert np.corrcoef(sign_rot * ik["pelvis_rotation"].values, ahead)[0, 1] > 0.95
    assert np.corrcoef(sign_tilt * ik["pelvis_tilt"].values, anterior)[0, 1] > 0.7

"""The reference band, GVS/GPS/MAP, the report (HTML, PDF, CSVs) and ``mocapflow gait report``.

Scores are checked on constructed curves with known values; the report and the CLI on a
synthetic session with the contract's tables and on the shared C3D walks.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from mocapflow.errors import FormatError, ParameterError
from mocapflow_gait.reference import Reference, gait_scores
from mocapflow_gait.report import write_report
from mocapflow_gait.variables import GPS_VARIABLES, KINEMATIC_PANEL, KINETIC_PANEL

PERCENT = np.arange(101)
KINEMATIC = [v for _, row in KINEMATIC_PANEL for v in row]
KINETIC = [v for _, row in KINETIC_PANEL for v in row if v]


def base_curve(variable: str) -> np.ndarray:
    """A smooth curve per variable (deg), different for each."""
    k = (sum(map(ord, variable)) % 7) + 1
    return 10 * np.sin(2 * np.pi * PERCENT / 100 + k) + 3 * k


def make_session(offsets=None, variables=KINEMATIC + KINETIC, trials=("walk1", "walk2"), n_cycles=3,
                 noise=0.0, seed=0):
    """A GaitSession-like object: the contract's tables for ``trials`` x sides x ``n_cycles``.

    A cycle's curve is :func:`base_curve` plus ``offsets[(side, variable)]`` (default 0) plus noise.
    """
    rng = np.random.default_rng(seed)
    offsets = offsets or {}
    cycles, spatio, events = [], [], []
    for t, trial in enumerate(trials):
        for side in ("L", "R"):
            for c in range(n_cycles):
                for variable in variables:
                    unit = "deg" if "Angles" in variable else ("N.mm/kg" if "Moment" in variable else "W/kg")
                    value = base_curve(variable) + offsets.get((side, variable), 0.0) + noise * rng.standard_normal()
                    cycles.append(pd.DataFrame({"trial": trial, "side": side, "cycle": c, "variable": variable,
                                                "percent": PERCENT, "value": value, "unit": unit}))
                start = 0.5 + 1.1 * c + (0.55 if side == "R" else 0.0)
                for parameter, value, unit in (("cadence", 109.0 + c, "steps/min"), ("walking_speed", 1.2, "m/s"),
                                               ("stride_time", 1.1, "s"), ("foot_off", 60.0 + (side == "R"), "%")):
                    spatio.append({"trial": trial, "side": side, "cycle": c, "parameter": parameter,
                                   "value": value, "unit": unit})
                for event, time in (("strike", start), ("off", start + 0.66)):
                    for origin in ("stored", "detected"):
                        events.append({"trial": trial, "side": side, "event": event,
                                       "time_s": time + (0.01 if origin == "detected" else 0), "origin": origin})
    spatiotemporal = pd.DataFrame(spatio)
    summary = (spatiotemporal.groupby(["side", "parameter"], sort=False)
               .agg(mean=("value", "mean"), sd=("value", "std"), n=("value", "size"), unit=("unit", "first"))
               .reset_index())
    return SimpleNamespace(
        trials=list(trials), cycles=pd.concat(cycles, ignore_index=True), spatiotemporal=spatiotemporal,
        summary=summary, events=pd.DataFrame(events),
        excluded=pd.DataFrame({"trial": [trials[0]], "side": ["R"], "cycle": [float(n_cycles)],
                               "reason": ["no foot off between 3.80 s and 4.90 s"]}),
        warnings=[f"{trials[0]}: right strike missing near 4.95 s (cadence predicts one)"], body_mass=70.0)


# --- reference and scores ------------------------------------------------------------------------------


def test_reference_mean_and_sd_pool_both_sides():
    session = make_session(offsets={("L", "KneeAngles.sagittal"): 2.0, ("R", "KneeAngles.sagittal"): -2.0})
    ref = Reference.from_session(session)
    assert set(ref.variables) == set(KINEMATIC + KINETIC)
    assert ref.n_cycles["KneeAngles.sagittal"] == 12  # 2 trials x 2 sides x 3 cycles
    np.testing.assert_allclose(ref.mean["KneeAngles.sagittal"], base_curve("KneeAngles.sagittal"), atol=1e-12)
    # six cycles at +2, six at -2: SD with ddof 1 is 2 * sqrt(12/11)
    np.testing.assert_allclose(ref.sd["KneeAngles.sagittal"], 2 * math.sqrt(12 / 11), rtol=1e-12)
    assert ref.units["KneeAngles.sagittal"] == "deg"


def test_gvs_of_a_constant_offset_is_the_offset_and_gps_their_rms():
    ref = Reference.from_session(make_session())
    offsets = {("L", v): 5.0 for v in GPS_VARIABLES} | {("R", "KneeAngles.sagittal"): -3.0,
                                                       ("R", "HipAngles.sagittal"): 4.0}
    scores = gait_scores(make_session(offsets=offsets), ref)
    gvs = scores.gvs.set_index(["side", "variable"])["gvs"]
    assert gvs["L", "KneeAngles.sagittal"] == pytest.approx(5.0)
    assert gvs["R", "KneeAngles.sagittal"] == pytest.approx(3.0)
    assert gvs["R", "PelvisAngles.sagittal"] == pytest.approx(0.0, abs=1e-12)
    gps = scores.gps.set_index("side")["gps"]
    assert gps["L"] == pytest.approx(5.0)
    assert gps["R"] == pytest.approx(math.sqrt((9 + 16) / 9))
    # overall: Baker's 15 variables, pelvis from the left side
    assert gps["overall"] == pytest.approx(math.sqrt((9 * 25 + 9 + 16) / 15))
    assert scores.map.loc["GPS", "L"] == pytest.approx(5.0)
    assert scores.map.loc["GPS", "overall"] == pytest.approx(gps["overall"])
    assert list(scores.map.index) == GPS_VARIABLES + ["GPS"]
    assert scores.left_out == [] and scores.notes == []


def test_gvs_is_the_mean_over_cycles_of_each_cycles_rms():
    ref = Reference.from_session(make_session())
    # a sine of amplitude 4 deg over one cycle has RMS 4/sqrt(2) over the 101 samples (endpoints included)
    session = make_session()
    rows = session.cycles["variable"] == "HipAngles.frontal"
    bump = 4 * np.sin(2 * np.pi * session.cycles.loc[rows, "percent"].to_numpy() / 100)
    session.cycles.loc[rows, "value"] += bump
    expected = math.sqrt(np.mean((4 * np.sin(2 * np.pi * PERCENT / 100)) ** 2))
    gvs = gait_scores(session, ref).gvs.set_index(["side", "variable"])["gvs"]
    assert gvs["L", "HipAngles.frontal"] == pytest.approx(expected)
    assert expected == pytest.approx(4 / math.sqrt(2), rel=0.01)


def test_nan_samples_are_left_out_of_the_gvs():
    ref = Reference.from_session(make_session())
    session = make_session(offsets={("L", "KneeAngles.sagittal"): 5.0})
    gap = (session.cycles["variable"] == "KneeAngles.sagittal") & session.cycles["percent"].between(40, 60)
    session.cycles.loc[gap, "value"] = np.nan
    gvs = gait_scores(session, ref).gvs.set_index(["side", "variable"])["gvs"]
    assert gvs["L", "KneeAngles.sagittal"] == pytest.approx(5.0)


def test_reference_missing_a_gps_variable_is_a_one_line_error(tmp_path):
    ref = Reference.from_session(make_session(variables=[v for v in KINEMATIC if v != "KneeAngles.sagittal"]))
    with pytest.raises(ParameterError, match="lacks GPS variable.*KneeAngles.sagittal") as info:
        gait_scores(make_session(), ref)
    assert "\n" not in str(info.value)


def test_variables_the_reference_lacks_outside_the_gps_are_left_out_and_said():
    ref = Reference.from_session(make_session(variables=KINEMATIC))
    scores = gait_scores(make_session(), ref)
    assert set(scores.left_out) == set(KINETIC)
    assert set(scores.gvs["variable"]) == set(KINEMATIC)


def test_a_session_without_a_gps_variable_scores_the_others_and_notes_it():
    ref = Reference.from_session(make_session())
    scores = gait_scores(make_session(variables=[v for v in KINEMATIC if v != "FootProgressAngles.transverse"]), ref)
    assert scores.gps.set_index("side").loc["L", "n_variables"] == 8
    assert any("8 of 9" in n and "FootProgressAngles.transverse" in n for n in scores.notes)


def test_reference_json_round_trip(tmp_path):
    session = make_session(noise=1.0)
    gap = (session.cycles["variable"] == "AnkleAngles.frontal") & (session.cycles["percent"] == 50)
    session.cycles.loc[gap, "value"] = np.nan
    ref = Reference.from_session(session)
    path = ref.save(tmp_path / "ref.json")
    back = Reference.load(path)
    assert back.variables == ref.variables and back.trials == ["walk1", "walk2"]
    for v in ref.variables:
        np.testing.assert_allclose(back.mean[v], ref.mean[v], atol=1e-6)
        np.testing.assert_allclose(back.sd[v], ref.sd[v], atol=1e-6)
    assert np.isnan(back.mean["AnkleAngles.frontal"][50])
    assert back.n_cycles == ref.n_cycles and back.units == ref.units
    assert [p.name for p in tmp_path.iterdir()] == ["ref.json"]  # no temporary file left


@pytest.mark.parametrize("text, match", [
    ("{\"format\": \"mocapflow-gait.reference\",\n \"version\": 1,\n \"variables\": {", "line 3"),
    ("[1, 2]", "not a gait reference"),
    ("{\"format\": \"mocapflow-gait.reference\", \"version\": 7, \"variables\": {}}", "version 7"),
    ("{\"format\": \"mocapflow-gait.reference\", \"version\": 1, \"variables\": "
     "{\"KneeAngles.sagittal\": {\"n_cycles\": 3, \"mean\": [1, 2], \"sd\": [1, 2]}}}", "101 values"),
])
def test_a_bad_reference_file_is_a_format_error(tmp_path, text, match):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(FormatError, match=match) as info:
        Reference.load(path)
    assert str(path) in str(info.value)


# --- the report ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def synthetic_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    session = make_session(offsets={("L", "KneeAngles.sagittal"): 5.0}, noise=0.5)
    paths = write_report(session, out, reference=Reference.from_session(make_session(noise=0.5, seed=1)))
    return session, paths


def test_report_writes_the_four_files(synthetic_report):
    _, paths = synthetic_report
    assert set(paths) == {"html", "pdf", "cycles", "spatiotemporal"}
    assert sorted(p.name for p in paths["html"].parent.iterdir()) == [
        "cycles.csv", "report.html", "report.pdf", "spatiotemporal.csv"]


def test_html_is_self_contained(synthetic_report):
    _, paths = synthetic_report
    text = paths["html"].read_text()
    assert not re.search(r"https?://", text)
    assert not re.search(r"<(script|link|iframe)\b", text)
    images = re.findall(r"<img [^>]*src=\"([^\"]*)\"", text)
    assert len(images) == 4  # kinematics, kinetics, MAP, events
    assert all(src.startswith("data:image/png;base64,") for src in images)
    for heading in ("Kinematics", "Kinetics", "Spatiotemporal parameters", "Gait Profile Score", "Events",
                    "Excluded cycles", "Warnings"):
        assert f">{heading}</h2>" in text
    assert "no foot off between 3.80 s and 4.90 s" in text
    assert "right strike missing near 4.95 s" in text
    assert "110.00 \u00b1 0.89 (6)" in text  # cadence 109, 110, 111 per trial: mean 110, SD sqrt(0.8)


def test_pdf_is_a_pdf_with_the_panel_first(synthetic_report):
    _, paths = synthetic_report
    data = paths["pdf"].read_bytes()
    assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
    pages = re.findall(rb"/Type\s*/Page[^s]", data)
    assert len(pages) == 5  # kinematics, kinetics, table + GPS, events, excluded and warnings
    boxes = re.findall(rb"/MediaBox\s*\[\s*0\s+0\s+([\d.]+)\s+([\d.]+)\s*\]", data)
    assert (float(boxes[0][0]), float(boxes[0][1])) == pytest.approx((595.44, 841.68))  # A4 in points
    assert b"Gait analysis report" in data


def test_csvs_are_the_session_tables(synthetic_report):
    session, paths = synthetic_report
    cycles = pd.read_csv(paths["cycles"])
    assert list(cycles.columns) == ["trial", "side", "cycle", "variable", "percent", "value", "unit"]
    assert len(cycles) == len(session.cycles)
    np.testing.assert_allclose(cycles["value"], session.cycles["value"])
    spatio = pd.read_csv(paths["spatiotemporal"])
    assert list(spatio.columns) == ["trial", "side", "cycle", "parameter", "value", "unit"]
    assert len(spatio) == len(session.spatiotemporal)


def test_report_without_reference_or_kinetics(tmp_path):
    paths = write_report(make_session(variables=KINEMATIC), tmp_path)
    text = paths["html"].read_text()
    assert ">Kinetics</h2>" not in text and ">Gait Profile Score</h2>" not in text
    assert len(re.findall(r"<img ", text)) == 2
    assert len(re.findall(rb"/Type\s*/Page[^s]", paths["pdf"].read_bytes())) == 4


# --- the CLI ------------------------------------------------------------------------------------------


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "mocapflow", "gait", *map(str, args)], capture_output=True,
                          text=True, timeout=600)


def test_cli_errors_are_one_line_exit_2(tmp_path):
    missing = _cli("report", tmp_path / "nowhere", "--out", tmp_path / "out")
    assert missing.returncode == 2
    assert missing.stderr.count("\n") == 1 and "error" in missing.stderr and "nowhere" in missing.stderr
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    (tmp_path / "walks").mkdir()
    wrong = _cli("report", tmp_path / "walks", "--reference", bad, "--out", tmp_path / "out")
    assert wrong.returncode == 2 and wrong.stderr.count("\n") == 1 and "bad.json" in wrong.stderr
    assert not (tmp_path / "out").exists()
    usage = _cli("report")
    assert usage.returncode == 2 and "--out" in usage.stderr


def test_cli_report_on_the_shared_walks(shared_data, tmp_path):
    folder = shared_data / "c3d"
    walks = [folder / "vicon_PiG_Motion3_FF.c3d", *sorted((folder / "c3dorg_sample01").glob("Eb015*.c3d"))]
    ref = tmp_path / "ref.json"
    made = _cli("report", *walks, "--make-reference", ref, "--out", tmp_path / "control")
    assert made.returncode == 0, made.stderr
    reference = json.loads(ref.read_text())
    assert "KneeAngles.sagittal" in reference["variables"]
    done = _cli("report", *walks, "--reference", ref, "--executor", "processes", "--workers", "2",
                "--out", tmp_path / "report")
    assert done.returncode == 0, done.stderr
    assert "GPS" in done.stdout
    text = (tmp_path / "report" / "report.html").read_text()
    assert ">Gait Profile Score</h2>" in text and "vicon_PiG_Motion3_FF" in text
    cycles = pd.read_csv(tmp_path / "report" / "cycles.csv")
    assert {"vicon_PiG_Motion3_FF"} <= set(cycles["trial"])
    other = tmp_path / "other.json"
    reference["variables"] = {"Foo.sagittal": reference["variables"]["KneeAngles.sagittal"]}
    other.write_text(json.dumps(reference))
    wrong = _cli("report", walks[0], "--reference", other, "--out", tmp_path / "wrong")
    assert wrong.returncode == 2 and wrong.stderr.count("\n") == 1
    assert "other.json: the reference has none of the session's variables" in wrong.stderr
    assert not (tmp_path / "wrong").exists()


def test_plugin_commands_are_added_and_a_broken_one_is_skipped(monkeypatch, capsys):
    from importlib import metadata

    import mocapflow.cli as cli

    broken = metadata.EntryPoint("broken", "no_such_module_xyz", cli.COMMAND_GROUP)
    taken = metadata.EntryPoint("run", "mocapflow_gait.cli", cli.COMMAND_GROUP)
    gait = metadata.EntryPoint("gait", "mocapflow_gait.cli", cli.COMMAND_GROUP)
    monkeypatch.setattr(cli.metadata, "entry_points", lambda group: [broken, taken, gait] if group == cli.COMMAND_GROUP
                        else [])
    parser = cli.build_parser()
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2
    assert "'broken'" in err[0] and "failed to load" in err[0] and "ModuleNotFoundError" in err[0]
    assert "'run'" in err[1] and "the name is taken" in err[1]
    args = parser.parse_args(["gait", "report", "walks", "--out", "o"])
    assert args.func.__module__ == "mocapflow_gait.cli" and args.session == ["walks"]


def test_events_of_many_trials_take_several_pdf_pages(tmp_path):
    trials = [f"walk{k}" for k in range(12)]
    paths = write_report(make_session(variables=["KneeAngles.sagittal"], trials=trials, n_cycles=1), tmp_path)
    # kinematics, table, events 10 + 2 trials, excluded and warnings
    assert len(re.findall(rb"/Type\s*/Page[^s]", paths["pdf"].read_bytes())) == 5
    events = paths["html"].read_text().split(">Events</h2>")[1]
    assert all(f"<td>{t}</td>" in events for t in trials)
    assert events.split("<table")[0].count("<img ") == 2  # the same two pages in the HTML


def test_bad_trials_are_one_line_each_and_the_report_lists_them(shared_data, tmp_path):
    import html
    from pathlib import Path

    from mocapflow_gait import analyse

    corpus = Path(__file__).resolve().parents[3] / "tests" / "corpus" / "c3d_public"
    walks = [corpus / "btk_MyCube.c3d", shared_data / "edge" / "c3d" / "read_NOTworking2.c3d",
             shared_data / "edge" / "c3d" / "Empty.c3d", shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d"]
    session = analyse(walks)
    whole = session.excluded[session.excluded.cycle.isna()]
    reasons = dict(zip(whole.trial, whole.reason))
    assert reasons == {
        "btk_MyCube": "gait events: the file has no marker for sacrum; left heel; left toe; right heel; right toe",
        "read_NOTworking2": "gait events: the file has no marker for left heel; left toe; right heel; right toe",
        "Empty": f"{walks[2]}, byte 0: file is empty (0 bytes)"}
    assert all("\n" not in w for w in session.warnings)
    # a reference with other variables: the PiG walk's angles only, so its kinetics have no band and no score
    full = Reference.from_session(session)
    angles = [v for v in full.variables if "Angles" in v]
    reference = Reference({v: full.mean[v] for v in angles}, {v: full.sd[v] for v in angles},
                          {v: full.n_cycles[v] for v in angles}, {v: full.units[v] for v in angles}, full.trials)
    paths = write_report(session, tmp_path, reference=reference)
    page = paths["html"].read_text(encoding="utf-8")
    for trial, reason in reasons.items():
        assert f"<td>{trial}</td><td>both</td><td>whole trial</td><td>{html.escape(reason)}</td>" in page
        assert f"<li>{html.escape(f'{trial}: left out: {reason}')}</li>" in page
    left_out = page.split("No reference for: ")[1].split(" (no score)")[0].split(", ")
    assert "KneeMoment.sagittal" in left_out and not any("Angles" in v for v in left_out)
    assert set(pd.read_csv(paths["spatiotemporal"]).trial) == {"vicon_PiG_Motion3_FF"}
    # a trial without usable events (no stored ones, and stored asked for): left out, the other analysed
    stored = analyse([shared_data / "c3d" / "motion_analysis_Gait.c3d", walks[-1]], events="stored")
    assert list(stored.excluded.trial) == ["motion_analysis_Gait"] and stored.excluded.cycle.isna().all()
    assert list(stored.excluded.reason) == ["no foot strikes (stored)"]
    assert "motion_analysis_Gait: left out: no foot strikes (stored)" in stored.warnings
    assert set(stored.spatiotemporal.trial) == {"vicon_PiG_Motion3_FF"}

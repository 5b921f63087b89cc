"""The session analysis as nodes: examples/graphs/gait_report.json run by ``mocapflow run`` on the shared walks,
against :func:`mocapflow_gait.analyse` on the same files; the *Gait session* node's reference; the cycles
view's compact preview."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mocapflow.display.previews import preview
from mocapflow.errors import ParameterError
from mocapflow.flow import Graph, load, run
from mocapflow_gait import analyse
from mocapflow_gait.reference import Reference

REPO = Path(__file__).resolve().parents[3]
GRAPH = REPO / "examples" / "graphs" / "gait_report.json"
pytestmark = pytest.mark.shared_data


@pytest.fixture(scope="module")
def expected(shared_data):
    """``analyse`` on the walks the graph reads, with its node's events setting."""
    return analyse(sorted((shared_data / "c3d").glob("*.c3d")), events="both")


@pytest.fixture(scope="module")
def ran(shared_data, tmp_path_factory):
    """The example graph run by the CLI from an empty folder: ``(folder written, stdout)``."""
    cwd = tmp_path_factory.mktemp("run")
    out = cwd / "report"
    proc = subprocess.run([sys.executable, "-m", "mocapflow", "run", str(GRAPH),
                           "--set", f"walks.pattern={shared_data / 'c3d' / '*.c3d'}", "--set", f"report.folder={out}"],
                          cwd=cwd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out, proc.stdout + proc.stderr


def _cycles_per_side(spatiotemporal: pd.DataFrame) -> dict[str, int]:
    return spatiotemporal[["trial", "side", "cycle"]].drop_duplicates().side.value_counts().to_dict()


def test_the_example_graph_reads_the_shared_walks_and_writes_the_report(ran, expected):
    doc = json.loads(GRAPH.read_text())
    assert doc["nodes"]["walks"]["settings"]["pattern"] == "../shared/data/c3d/*.c3d"
    assert doc["plugins"] == {"mocapflow-gait": "0.1.0"}
    out, stdout = ran
    assert sorted(p.name for p in out.iterdir()) == ["cycles.csv", "report.html", "report.pdf", "spatiotemporal.csv"]
    assert "finished: 6 items (6 done, 0 failed" in stdout and "session collected 6 of 6 items" in stdout
    # a trial's warnings are the run's, on its item
    assert ("warning: session item 2: motion_analysis_Gait: no stored foot events; cycles cut from the "
            "detected ones") in stdout
    assert (out / "report.pdf").read_bytes()[:5] == b"%PDF-"
    page = (out / "report.html").read_text()
    n = _cycles_per_side(expected.spatiotemporal)
    assert n["L"] >= 8 and n["R"] >= 8  # 5 stored in 3 files a side, the others' detected
    assert f"<td>Cycles</td><td>left {n['L']}, right {n['R']}; with curves left 4, right 4; excluded 0" in page
    assert "<h2>Gait Profile Score" in page  # against the node's reference: the session's own


def test_the_graph_gives_what_analyse_gives_on_the_same_files(ran, expected):
    out, _ = ran
    st = pd.read_csv(out / "spatiotemporal.csv")
    assert _cycles_per_side(st) == _cycles_per_side(expected.spatiotemporal)
    cadence = st[st.parameter == "cadence"].groupby("side").value.mean()
    assert 110 < cadence["L"] < 125 and 110 < cadence["R"] < 125, cadence  # steps/min (118.9 and 118.4 measured)
    summary = expected.summary.set_index(["side", "parameter"])
    for side in "LR":
        assert cadence[side] == pytest.approx(summary.loc[(side, "cadence"), "mean"], rel=1e-12)
    pd.testing.assert_frame_equal(st, expected.spatiotemporal.reset_index(drop=True), check_dtype=False)
    cyc = pd.read_csv(out / "cycles.csv")
    assert len(cyc) == len(expected.cycles) and set(cyc.variable) == set(expected.cycles.variable)
    knee = cyc[(cyc.variable == "KneeAngles.sagittal") & (cyc.trial == "vicon_PiG_Motion3_FF")].value.to_numpy()
    want = expected.cycles[(expected.cycles.variable == "KneeAngles.sagittal")
                           & (expected.cycles.trial == "vicon_PiG_Motion3_FF")].value.to_numpy()
    np.testing.assert_allclose(knee, want, rtol=1e-12)


def _session_graph(shared_data, **settings) -> Graph:
    g = load(GRAPH)
    g.set("walks", pattern=str(shared_data / "c3d" / "vicon_*.c3d"))
    g.set("session", **settings)
    g.remove("report")
    return g


def test_the_session_node_takes_a_reference_file_and_names_it_in_the_preview(shared_data, expected, tmp_path):
    ref = Reference.from_session(expected)
    ref.save(tmp_path / "ref.json")
    res = run(_session_graph(shared_data, reference=str(tmp_path / "ref.json")), executor="inline")
    session = res.outputs["session.result"]
    assert session.trials == ["vicon_FunctionalWalk", "vicon_PiG_Motion3_FF"]
    assert session.reference.path == str(tmp_path / "ref.json")
    pv = preview(session)
    assert pv["kind"] == "gait.cycles" and pv["reference"] == str(tmp_path / "ref.json")
    knee = next(v for v in pv["variables"] if v["name"] == "KneeAngles.sagittal")
    np.testing.assert_allclose(np.array(knee["reference"]["mean"], float), ref.mean["KneeAngles.sagittal"], atol=1e-3)
    (tmp_path / "bad.json").write_text("{}")
    failed = run(_session_graph(shared_data, reference=str(tmp_path / "bad.json")), executor="inline")
    assert failed.status == "failed" and [f.node for f in failed.failures] == ["session"]
    assert "bad.json" in str(failed.failures[0]) and "not a gait reference" in str(failed.failures[0])


def test_the_cycles_preview_is_per_variable_and_side_not_the_long_table(expected):
    expected.reference = None
    pv = preview(expected)
    assert pv["default"] == "KneeAngles.sagittal" and pv["reference"] is None
    foot_off = expected.summary[expected.summary.parameter == "foot_off"].set_index("side")["mean"]
    assert pv["trials"] == expected.trials
    assert pv["foot_off"] == {s: pytest.approx(foot_off[s], abs=0.005) for s in "LR"}
    assert 58 < foot_off["L"] < 64 and 58 < foot_off["R"] < 64  # % cycle (61.3 and 60.8 measured)
    names = [v["name"] for v in pv["variables"]]
    assert names[:3] == ["PelvisAngles.sagittal", "PelvisAngles.frontal", "PelvisAngles.transverse"]
    assert set(names) == set(expected.cycles.variable)
    knee = pv["variables"][names.index("KneeAngles.sagittal")]
    assert knee["unit"] == "deg" and knee["reference"] is None
    c = expected.cycles
    for side in "LR":
        rows = c[(c.variable == "KneeAngles.sagittal") & (c.side == side)]
        wide = rows.pivot_table(index=["trial", "cycle"], columns="percent", values="value")
        got = knee["sides"][side]
        assert got["n"] == len(wide) == 4 and len(got["mean"]) == 101
        np.testing.assert_allclose(got["mean"], wide.mean().to_numpy(), atol=1e-3)
        np.testing.assert_allclose(got["sd"], wide.std().to_numpy(), atol=1e-3)
        assert sorted(got["trials"]) == ["vicon_FunctionalWalk", "vicon_PiG_Motion3_FF"]
        peak = int(np.nanargmax(got["mean"]))
        assert 65 <= peak <= 80 and 55 < got["mean"][peak] < 70  # knee flexion peaks in swing
    assert {(e["origin"]) for e in pv["events"]} == {"stored", "detected"}
    assert len(pv["events"]) == len(expected.events)
    assert len(json.dumps(pv)) < 0.1 * len(expected.cycles.to_json(orient="records"))


def test_trials_without_stored_events_are_left_out_and_listed_not_lost(shared_data):
    g = load(GRAPH)
    g.set("walks", pattern=str(shared_data / "c3d" / "*.c3d"))
    g.set("events", events="stored")
    g.remove("report")
    res = run(g, executor="threads", workers=2)
    assert res.status == "finished" and not res.failures
    session = res.outputs["session.result"]
    assert len(session.trials) == 6
    whole = session.excluded[session.excluded.cycle.isna()]
    assert sorted(whole.trial) == ["coda_ADemo1_pc_float", "coda_ADemo1_pc_integer", "motion_analysis_Gait"]
    assert set(whole.reason) == {"no foot strikes (stored)"}
    assert set(session.events.origin) == {"stored"} and set(session.spatiotemporal.trial) == {
        "qualisys_gait", "vicon_FunctionalWalk", "vicon_PiG_Motion3_FF"}
    logged = [e.data["message"] for e in res.events if e.kind == "log" and e.node == "session"]
    assert "motion_analysis_Gait: left out: no foot strikes (stored)" in logged


def test_a_trial_previews_its_stored_and_detected_events(shared_data):
    from mocapflow import io
    from mocapflow_gait.session import trial_curves, trial_events

    trial = trial_curves(trial_events(io.read(shared_data / "c3d" / "qualisys_gait.c3d"), "both"))
    pv = preview(trial)
    assert pv["kind"] == "gait.trial" and pv["trial"] == "qualisys_gait" and pv["stage"] == "curves"
    assert pv["cycles"] == {"L": 1, "R": 1} and trial.recording is None  # the recording let go
    origins = [e["origin"] for e in pv["events"]]
    assert origins.count("stored") == 7 and origins.count("detected") >= 6
    left_out = trial_events(io.read(shared_data / "c3d" / "motion_analysis_Gait.c3d"), "stored")
    assert preview(left_out)["failed"] == "no foot strikes (stored)"


def test_analyse_on_the_processes_executor_gives_the_same_session_and_lists_an_unreadable_file(shared_data,
                                                                                              expected):
    walks = [*sorted((shared_data / "c3d").glob("*.c3d")), shared_data / "edge" / "c3d" / "Empty.c3d"]
    session = analyse(walks, events="both", executor="processes", workers=2)
    assert session.trials == expected.trials + ["Empty"]
    for table in ("events", "cycles", "spatiotemporal", "summary"):
        pd.testing.assert_frame_equal(getattr(session, table), getattr(expected, table))
    whole = session.excluded[session.excluded.cycle.isna()]
    assert list(whole.trial) == ["Empty"]
    assert whole.reason.iloc[0] == f"{walks[-1]}, byte 0: file is empty (0 bytes)"  # the reader's, no class name
    assert session.warnings == expected.warnings[:-1] + [f"Empty: left out: {whole.reason.iloc[0]}",
                                                         expected.warnings[-1]]


def test_the_gait_trials_node_takes_a_session_s_trial_files_only(shared_data):
    from mocapflow_gait.session_nodes import trials

    opensim = shared_data / "opensim"
    found = [r.metadata["path"] for r in trials(f"{opensim};{shared_data / 'c3d' / 'vicon_*.c3d'}")]
    assert [Path(p).name for p in found] == ["gait2354_subject01_static.trc", "gait2354_subject01_walk1.trc",
                                             "vicon_FunctionalWalk.c3d", "vicon_PiG_Motion3_FF.c3d"]
    with pytest.raises(ParameterError, match="Gait trials: no trial"):
        trials(str(shared_data / "bvh"))

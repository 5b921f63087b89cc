"""Detected gait events on public walks: a regression guard on the figures of docs/gait-events.md.

The "Public walks" table of ``docs/gait-events.md`` measures the detector (refined method, events
timed by the force plates where a foot loads or unloads one, the others by the trial's plate
events: autocorrelation) on 33 public C3D files. The ones at hand here are guarded: the three
shared walks (``../shared/data``) and the four walks of ``tests/corpus`` (c3d.org sample02,
Vicon 370; sample03 ``gait-pig``, Vicon 370 with ankle markers for heels; sample00 ``Walk1``,
Motion Analysis Cortex; biomechZoo's ``HC039A17``, Vicon). Each file's mean absolute error may
not grow by more than 0.05 frame over the measured one, and its misses may not grow.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from mocapflow import io
from mocapflow_gait.detect import plate_vertical_forces, snap_to_plates
from mocapflow_gait.evaluation import compare_file, foot_events

HERE = Path(__file__).resolve().parent
CORPUS = HERE.parents[2] / "tests" / "corpus"

#: file -> (stored events, mean abs error in frames measured with the plates, missed), as in docs/gait-events.md.
MEASURED = {
    "corpus:c3d_public/c3dorg_sample02_pc_real.c3d": (4, 0.84, 0),
    "corpus:gait_walks/c3dorg_sample03_gait-pig.c3d": (9, 0.23, 2),
    "corpus:gait_walks/c3dorg_sample00_MAC_Walk1.c3d": (8, 1.30, 0),
    "corpus:gait_walks/biomechzoo_HC039A17.c3d": (8, 0.46, 0),
    "shared:c3d/vicon_PiG_Motion3_FF.c3d": (12, 0.68, 0),
    "shared:c3d/vicon_FunctionalWalk.c3d": (11, 0.65, 0),
    "shared:c3d/qualisys_gait.c3d": (7, 2.13, 0),
}


def _path(key: str, request) -> Path:
    where, name = key.split(":", 1)
    return (CORPUS if where == "corpus" else request.getfixturevalue("shared_data")) / name


@pytest.mark.parametrize("key", sorted(MEASURED))
def test_detected_events_stay_as_measured(key, request):
    stored, mean, missed = MEASURED[key]
    s = compare_file(_path(key, request)).summary(2.0)
    assert s["stored"] == stored
    assert s["mean_abs_frames"] <= mean + 0.05, s
    assert s["missed"] <= missed, s


def test_cortex_events_are_read_from_their_contexts():
    # Cortex leaves EVENT:LABELS empty and writes LHS, RTO... in EVENT:CONTEXTS
    rec = io.read(CORPUS / "gait_walks" / "c3dorg_sample00_MAC_Walk1.c3d")
    events = foot_events(rec.events)
    assert len(events) == 8
    first = events[0]
    assert (first.label, first.context) == ("Foot Strike", "Left") and first.time == pytest.approx(0.5667, abs=1e-3)


def test_plates_time_the_events_they_see(shared_data):
    # vicon_PiG_Motion3_FF: three plates, each loaded once; Nexus stored the plates' own times
    rec = io.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    assert sorted(plate_vertical_forces(rec.analogs)) == ["Fz1", "Fz2", "Fz3"]
    with_plates, without = compare_file(rec, autocorrelate=False), compare_file(rec, plates=False)
    moved = [(a, b) for a, b in zip(with_plates.matches, without.matches) if a.detected != b.detected]
    assert len(moved) == 6                      # three strikes and three offs on the plates
    err = {(a.label, round(a.stored, 2)): a.error_s * rec.markers.rate for a, _ in moved}
    strikes = [abs(e) for (label, _), e in err.items() if label == "Foot Strike"]
    assert max(strikes) < 0.2, err              # the plate times Nexus stored, at 15 N
    # the plates unload at 15 N 0.4-0.8 frames after Nexus's foot offs (stored at a higher force), and
    # Nexus stored the right foot off at 9.02 s 27 ms before the plate's
    assert [err["Foot Off", 8.51], err["Foot Off", 9.59]] == pytest.approx([0.44, 0.84], abs=0.05), err
    assert err["Foot Off", 9.02] == pytest.approx(2.7, abs=0.1)


def test_the_plate_events_time_the_others(request):
    # gait-pig (Vicon 370, ankle markers for heels): the lab's strikes are its plates' (1.036 s right,
    # 0.570 s left); the ankle decelerates 3 frames after the strikes off the plates, and the ankle's
    # velocities at the plate strikes find them within 0.6 frame
    rec = io.read(CORPUS / "gait_walks" / "c3dorg_sample03_gait-pig.c3d")
    auto, plates = compare_file(rec), compare_file(rec, autocorrelate=False)
    moved = {(a.label, a.side, round(a.stored, 2)): (a.error_s * 50, b.error_s * 50)
             for a, b in zip(auto.matches, plates.matches) if a.detected != b.detected}
    assert set(moved) == {("Foot Strike", "Left", 1.52), ("Foot Strike", "Right", 2.0), ("Foot Off", "Left", 2.12)}
    for key in [("Foot Strike", "Left", 1.52), ("Foot Strike", "Right", 2.0)]:
        assert moved[key][1] == pytest.approx(3.0, abs=0.1) and abs(moved[key][0]) < 0.6, moved
    assert auto.summary(2.0)["found"] == 7 and plates.summary(2.0)["found"] == 5


def test_kistler_sensor_channels_make_one_plate():
    # a Kistler plate stored as its eight channels (AnyBody's GaitUniMiami.c3d names them so): the
    # four vertical sensors add up to the plate's vertical force
    from mocapflow.data.analogs import Analogs

    n, load = 400, np.r_[np.zeros(150), np.full(100, 200.0), np.zeros(150)]
    labels = ["FPBFx1_2", "FPBFx3_4", "FPBFy1_4", "FPBFy2_3", "FPBFz1", "FPBFz2", "FPBFz3", "FPBFz4", "EMG1"]
    values = np.zeros((n, len(labels)))
    values[:, 4:8] = load[:, None]
    plates = plate_vertical_forces(Analogs(labels, values, 1000.0))
    assert list(plates) == ["FPB (Z1+Z2+Z3+Z4)"] and plates["FPB (Z1+Z2+Z3+Z4)"].max() == pytest.approx(800.0)


def test_no_plates_no_change(shared_data):
    rec = io.read(shared_data / "c3d" / "qualisys_gait.c3d")   # its plates hold no load in this file
    found = compare_file(rec, plates=False)
    assert plate_vertical_forces(rec.analogs) == {}
    assert [m.detected for m in compare_file(rec).matches] == [m.detected for m in found.matches]
    assert len(snap_to_plates(foot_events(rec.events), None)) == len(foot_events(rec.events))


def test_the_script_cross_validates_its_constant(tmp_path, monkeypatch):
    # the four walks of the corpus, one per fold: the constants each fold's other files choose,
    # and the figures they give
    monkeypatch.syspath_prepend(str(HERE.parent))
    import evaluate_events

    files = [CORPUS / "gait_walks", CORPUS / "c3d_public" / "c3dorg_sample02_pc_real.c3d"]
    assert evaluate_events.main([*map(str, files), "--out", str(tmp_path), "--cross-validate"]) == 0
    rows = (tmp_path / "public-walks-cv.md").read_text().splitlines()
    assert rows[2].startswith("| in-sample (15 N, half-width 0.15 s, other foot's delay, as offered) |")
    assert rows[3].startswith("| leave one file out (4 folds) |") and rows[4].startswith("| leave one manufacturer")
    sys.modules.pop("evaluate_events", None)


def test_the_script_measures_a_list_of_files(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(HERE.parent))
    import evaluate_events

    files = [CORPUS / "gait_walks", CORPUS / "c3d_public" / "c3dorg_sample02_pc_real.c3d"]
    assert evaluate_events.main([*map(str, files), "--out", str(tmp_path)]) == 0
    table = (tmp_path / "public-walks.md").read_text()
    assert "**all 4 files**" in table and "**29**" in table       # 8 + 9 + 8 + 4 stored events
    rows = (tmp_path / "public-walks.csv").read_text().splitlines()
    assert rows[0].startswith("file,rate_hz,event") and len(rows) == 1 + 29 + 3   # and 3 extra events
    sys.modules.pop("evaluate_events", None)

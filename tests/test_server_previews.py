"""Previews for the visualisers: each data type's shape, downsampling, NaN as null, JSON-safety."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mocapflow import io
from mocapflow.data.analogs import Analogs
from mocapflow.data.channel import QuaternionChannel, ScalarChannel, VectorChannel
from mocapflow.data.events import Event, Events
from mocapflow.data.markers import Markers
from mocapflow.data.table import Table
from mocapflow.flow import Failure
from mocapflow.display.previews import frames, preview, summary

SAMPLES = Path(str(resources.files("mocapflow.samples")))


def dumped(value, max_points: int = 2000) -> dict:
    """The preview, through strict JSON (no NaN allowed) and back."""
    return json.loads(json.dumps(preview(value, max_points), allow_nan=False))


@pytest.mark.parametrize("n, m", [(1, 10), (10, 10), (11, 10), (100_000, 2000), (5, 2)])
def test_frames_keep_first_and_last_and_stay_under_the_limit(n, m):
    idx = frames(n, m)
    assert idx[0] == 0 and idx[-1] == n - 1 and len(idx) <= max(m, 1) and np.all(np.diff(idx) > 0)


def test_motion_from_a_bvh_file():
    rec = io.read(SAMPLES / "bvh" / "cmu_12_01_walk.bvh")
    p = dumped(rec, 100)
    m = rec.motion
    assert p["kind"] == "motion" and p["frames"] == m.n_frames and len(p["t"]) == 100
    assert p["joints"] == m.skeleton.names and p["parents"] == m.skeleton.parents.tolist()
    joint = m.skeleton.names[1]
    idx = frames(m.n_frames, 100)
    np.testing.assert_allclose(np.array(p["euler_deg"][joint]), m.euler(joint, degrees=True)[idx])
    np.testing.assert_allclose(np.array(p["positions"]), m.world_positions()[idx])
    # the stored quaternions themselves at the preview frames, one (frames, 4) array per joint
    assert list(p["quat"]) == m.skeleton.names
    for i, name in enumerate(m.skeleton.names):
        q = np.array(p["quat"][name])
        assert q.shape == (len(idx), 4) == (len(p["euler_deg"][name]), 4)
        np.testing.assert_array_equal(q, m.rotations[i, idx])


def test_motion_quaternions_keep_the_stored_sign_and_nan_as_null():
    rec = io.read(SAMPLES / "bvh" / "cmu_12_01_walk.bvh")
    m = rec.motion
    m.rotations[0, 1:] *= -1       # stored on the other hemisphere from frame 1 on
    m.rotations[1, 3] = np.nan     # a gap
    p = dumped(m)
    hips = np.array(p["quat"][m.skeleton.names[0]])
    np.testing.assert_array_equal(hips, m.rotations[0])
    assert hips[0, 0] > 0 and hips[1, 0] < 0
    assert p["quat"][m.skeleton.names[1]][3] == [None, None, None, None]
    np.testing.assert_array_equal(np.array(p["quat"][m.skeleton.names[1]][4]), m.rotations[1, 4])


def test_channels():
    q = QuaternionChannel(np.tile([1.0, 0, 0, 0], (50, 1)), rate=10, name="knee")
    p = dumped(q)
    assert p["kind"] == "channels" and p["unit"] == "deg" and list(p["series"]) == ["knee.z", "knee.x", "knee.y"]
    assert p["t"][:2] == [0.0, 0.1] and p["series"]["knee.z"][0] == 0.0
    # its four quaternion components besides the Euler series, signs as stored, NaN as null
    values = QuaternionChannel.from_euler(np.linspace([0.0, 10, 5], [300.0, -40, 20], 101), "ZXY",
                                          degrees=True, rate=10, name="hip").values
    values[40:] *= -1
    values[7] = np.nan
    qc = QuaternionChannel(values, rate=10, name="hip")
    p = dumped(qc, max_points=11)
    idx = frames(101, 11)
    assert list(p["quat_series"]) == ["hip.w", "hip.x", "hip.y", "hip.z"] and list(p["series"]) == ["hip.z", "hip.x", "hip.y"]
    for k, axis in enumerate("wxyz"):
        assert len(p["quat_series"][f"hip.{axis}"]) == len(p["t"]) == len(p["series"]["hip.z"]) == 11
        np.testing.assert_array_equal(np.array(p["quat_series"][f"hip.{axis}"], dtype=float), values[idx, k])
    full = dumped(qc)
    assert all(full["quat_series"][f"hip.{axis}"][7] is None for axis in "wxyz")
    assert full["quat_series"]["hip.w"][39] > 0 > full["quat_series"]["hip.w"][40]
    values = np.arange(30.0)
    values[3] = np.nan
    s = dumped(ScalarChannel(values, rate=100, name="emg", unit="mV"), max_points=10)
    assert s["series"]["emg"][0] == 0.0 and len(s["t"]) == 10 and s["unit"] == "mV" and s["samples"] == 30
    full = dumped(ScalarChannel(values, rate=100), max_points=100)
    assert full["series"]["value"][3] is None
    v = dumped(VectorChannel(np.ones((4, 3)), times=[0, 1, 2.5, 3], name="pos"))
    assert sorted(v["series"]) == ["pos.x", "pos.y", "pos.z"] and v["t"] == [0, 1, 2.5, 3]
    assert "quat_series" not in v and "quat_series" not in s


def test_markers_and_analogs():
    pos = np.random.default_rng(0).normal(size=(20, 2, 3))
    pos[0, 1] = np.nan
    p = dumped(Markers(["A", "B"], pos, rate=50, unit="mm"), max_points=5)
    assert p["kind"] == "markers" and p["labels"] == ["A", "B"] and p["frames"] == 20 and len(p["positions"]) == 5
    assert p["positions"][0][1] == [None, None, None] and p["rate"] == 50
    assert dumped(Markers(["A", "B"], pos, rate=50, up_axis="x"))["up"] == "x"
    standing = np.zeros((3, 3, 3))
    standing[:, 1:, 1] = [0.9, 1.7]  # feet, pelvis and head along Y: detected when the markers do not say
    assert dumped(Markers(["feet", "pelvis", "head"], standing, rate=50))["up"] == "y"
    a = dumped(Analogs(["Fz", "Fx"], np.ones((1000, 2)), rate=1000, units=["N", "N"]), max_points=100)
    assert a["kind"] == "channels" and sorted(a["series"]) == ["Fx", "Fz"] and a["unit"] == "N" and len(a["t"]) == 100


def test_a_c3d_recording_previews_its_markers():
    p = dumped(io.read(SAMPLES / "c3d" / "c3dorg_Eb015pi.c3d"), 50)
    assert p["kind"] == "markers" and p["labels"] and len(p["positions"]) <= 50
    assert p["up"] == "z"  # POINT:Y_SCREEN +Z


def test_tables_text_and_summaries():
    t = Table([{"a": np.float64(1.5), "b": "x"}, {"a": float("nan"), "c": np.int64(3)}])
    assert dumped(t) == {"kind": "table", "columns": ["a", "b", "c"],
                         "rows": [{"a": 1.5, "b": "x", "c": None}, {"a": None, "b": None, "c": 3}]}
    events = Events([Event(1.5, "Foot Off", "Right"), Event(0.5, "Foot Strike", "Left")])
    assert dumped(events) == {"kind": "table", "columns": ["time_s", "side", "event"],
                              "rows": [{"time_s": 0.5, "side": "Left", "event": "Foot Strike"},
                                       {"time_s": 1.5, "side": "Right", "event": "Foot Off"}]}
    assert dumped(42) == {"kind": "text", "text": "42"}
    failure = Failure("n", 2, "ValueError: bad")
    assert dumped(failure) == {"kind": "text", "text": "node 'n' item 2: ValueError: bad"}
    assert dumped("x" * 20_000)["text"].startswith("'xxx") and len(dumped("x" * 20_000)["text"]) == 10_000
    assert summary(t, stream=False) == {"type": "mocapflow.Table", "summary": repr(t), "items": None}
    assert summary([1.0, 2.0], stream=True) == {"type": "builtins.float", "summary": "1.0", "items": 2}
    assert summary([], stream=True)["items"] == 0


def test_a_mot_recording_previews_its_channels_with_units(shared_data):
    rec = io.read(shared_data / "opensim" / "gait2354_subject01_walk1_ik.mot")
    p = dumped(rec, max_points=50)
    assert p["kind"] == "channels" and len(p["t"]) == 50 and p["samples"] == 73
    assert list(p["series"])[:3] == ["pelvis_tilt", "pelvis_list", "pelvis_rotation"]
    assert "knee_angle_r" in p["series"] and p["units"]["knee_angle_r"] == "deg"
    knee = np.asarray(rec.channels["knee_angle_r"].values)
    assert p["series"]["knee_angle_r"][0] == pytest.approx(knee[0]) and p["series"]["knee_angle_r"][-1] == pytest.approx(knee[-1])


def test_model_outputs_ride_along_with_the_markers(shared_data):
    rec = io.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    p = dumped(rec, max_points=40)
    assert p["kind"] == "markers" and p["labels"]
    ch = p["channels"]
    assert ch["kind"] == "channels" and len(ch["t"]) == len(p["t"])
    assert {"LKneeAngles.x", "LKneeAngles.y", "LKneeAngles.z"} <= set(ch["series"]) or any("KneeAngles" in k for k in ch["series"])
    assert not set(p["labels"]) & {k.rsplit(".", 1)[0] for k in ch["series"]}  # model outputs are not drawn as markers


def test_figure_files_preview_inline(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "f.png").write_bytes(b"\x89PNG\r\n\x1a\nfake")
    p = dumped(["f.png", "missing.png"])
    assert p["kind"] == "image" and p["mime"] == "image/png" and p["path"] == "f.png"
    assert dumped("f.png")["kind"] == "image"
    assert dumped(["missing.png"])["kind"] == "text"
    assert dumped(["f.png", 3])["kind"] == "text"  # not a list of paths


@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 3000), m=st.integers(2, 200), gaps=st.lists(st.integers(0, 2999), max_size=5))
def test_gaps_stay_gaps_when_downsampled(n, m, gaps):
    from mocapflow.display.previews import gapped
    values = np.arange(n, dtype=float)[:, None] * np.ones((1, 2))
    gaps = [g for g in gaps if g < n]
    values[gaps, 1] = np.nan
    idx = frames(n, m)
    out = gapped(values, idx)
    assert out.shape == (len(idx), 2)
    np.testing.assert_array_equal(out[:, 0], idx)  # complete columns as sampled
    starts = np.r_[0, idx[:-1] + 1]
    for k, (a, b) in enumerate(zip(starts, idx)):
        assert np.isnan(out[k, 1]) == any(a <= g <= b for g in gaps), (k, a, b, gaps)
    if n <= m:
        np.testing.assert_array_equal(np.isnan(out), np.isnan(values))


def test_a_short_marker_gap_survives_downsampling():
    pos = np.ones((10_000, 2, 3))
    pos[5_003, 0, 2] = np.nan  # one missing coordinate of one frame
    p = dumped(Markers(["A", "B"], pos, rate=100), max_points=100)
    missing = [k for k, f in enumerate(p["positions"]) if f[0] == [None, None, None]]
    assert len(missing) == 1 and all(f[1] == [1.0, 1.0, 1.0] for f in p["positions"])
    ch = dumped(VectorChannel(pos[:, 0], rate=100, name="v"), max_points=100)
    assert sum(x is None for x in ch["series"]["v.z"]) == 1 and None not in ch["series"]["v.x"]  # per component


def runs_as_mask(runs: list, n: int) -> np.ndarray:
    """The (n, M) mask that a preview's ``filled`` runs describe."""
    mask = np.zeros((n, len(runs)), dtype=bool)
    for j, marker_runs in enumerate(runs):
        for a, b in marker_runs:
            assert 0 <= a <= b < n
            mask[a:b + 1, j] = True
    return mask


@pytest.mark.shared_data
def test_filled_samples_ride_along_as_runs_per_marker(shared_data, tmp_path):
    from mocapflow.display.previews import frames as kept_frames
    from mocapflow.display.widget import timed_payload

    rec = io.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d")
    assert dumped(rec)["filled"] is None  # never filled: nothing to draw otherwise
    m = rec.markers
    j = m.index("LHEE")
    assert np.isfinite(m.positions[100:140, j]).all()
    cut = m.positions.copy()
    cut[100:140, j] = np.nan  # a 0.4 s heel gap
    gappy = Markers(m.labels, cut, m.rate, m.start, m.unit, residuals=m.residuals, up_axis=m.up_axis)
    filled = gappy.fill_gaps("auto")
    assert filled.filled[100:140, j].all()
    p = dumped(rec.replaced(markers=filled))  # 293 frames: all kept
    assert p["kind"] == "markers" and len(p["filled"]) == len(p["labels"]) == m.n_markers
    assert [100, 139] in p["filled"][p["labels"].index("LHEE")]
    np.testing.assert_array_equal(runs_as_mask(p["filled"], len(p["positions"])), filled.filled)
    # downsampled: a kept frame is filled if any frame it stands for is
    small = dumped(filled, max_points=50)
    idx = kept_frames(m.n_frames, 50)
    want = np.array([filled.filled[a:b + 1].any(axis=0) for a, b in zip(np.r_[0, idx[:-1] + 1], idx)])
    np.testing.assert_array_equal(runs_as_mask(small["filled"], len(idx)), want)
    heel = small["filled"][j]
    (a, b), = heel  # the kept frames that stand for frames 100 and 139 bound the run
    assert idx[a - 1] < 100 <= idx[a] and idx[b - 1] < 139 <= idx[b]
    # a C3D written after filling previews the same runs; the notebook widget sends them too
    io.write(rec.replaced(markers=filled), tmp_path / "filled.c3d")
    back = io.read(tmp_path / "filled.c3d")
    assert dumped(back)["filled"] == p["filled"]
    shown = timed_payload(filled, max_points=50)["previews"][0]
    assert shown["filled"] == small["filled"]

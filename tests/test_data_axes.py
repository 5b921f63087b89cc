"""The vertical axis: detection from data, reorientation of markers, motions and recordings."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mocapflow import io, samples
from mocapflow.data import Markers, Motion, Recording, Skeleton
from mocapflow.data.axes import (UP_AXES, check_up_axis, contradicted, detect_up_axis, reorientation,
                                 reorientation_quaternion)
from mocapflow.errors import ParameterError
from mocapflow.quaternion import rotate


def _walker(up: str, n: int = 200, rate: float = 100.0, seed: int = 0) -> np.ndarray:
    """Marker positions (n, 12, 3) of a person walking 4 m along the first horizontal axis, in a
    lab frame whose vertical is ``up``: feet at 0 m, pelvis at 0.9 m, head at 1.75 m."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    heights = np.array([0.05, 0.05, 0.1, 0.1, 0.5, 0.5, 0.9, 0.9, 1.4, 1.4, 1.75, 1.3])
    lateral = np.array([-0.1, 0.1, -0.1, 0.1, -0.1, 0.1, -0.15, 0.15, -0.2, 0.2, 0.0, 0.0])
    forward = 4.0 * t[:, None] / t[-1] + 0.35 * np.sin(2 * np.pi * t[:, None]) * (np.arange(12) < 6) * \
        np.where(np.arange(12) % 2, 1, -1)
    local = np.stack([forward, np.broadcast_to(lateral, (n, 12)), np.broadcast_to(heights, (n, 12))], axis=-1)
    local = local + rng.normal(0, 0.002, local.shape)
    return local @ reorientation("z", up).T


@pytest.mark.parametrize("up", UP_AXES)
def test_detect_up_axis_walking_person(up):
    assert detect_up_axis(_walker(up)) == up


def test_detect_up_axis_ignores_missing_markers():
    pos = _walker("y")
    pos[::2, :5] = np.nan
    pos[:20] = np.nan
    assert detect_up_axis(pos) == "y"


def test_detect_up_axis_nothing_to_tell():
    with pytest.raises(ParameterError, match="cannot detect"):
        detect_up_axis(np.full((5, 3, 3), np.nan))
    assert detect_up_axis(np.full((5, 3, 3), np.nan), default="z") == "z"
    with pytest.raises(ParameterError, match="shape"):
        detect_up_axis(np.zeros((1, 1, 5, 3)))


def test_check_up_axis():
    assert check_up_axis(" Y ") == "y"
    for bad in ("w", "", None, 1, "+z"):
        with pytest.raises(ParameterError, match="up axis"):
            check_up_axis(bad)


def test_reorientation_is_the_opensim_turn():
    assert np.array_equal(reorientation("y", "z") @ [1, 2, 3], [1, -3, 2])
    assert np.array_equal(reorientation("z", "y") @ [1, 2, 3], [1, 3, -2])
    assert np.array_equal(reorientation("x", "x"), np.eye(3))


@given(st.sampled_from(UP_AXES), st.sampled_from(UP_AXES))
def test_reorientation_proper_and_consistent(src, dst):
    R = reorientation(src, dst)
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    assert np.array_equal(R @ np.eye(3)[UP_AXES.index(src)], np.eye(3)[UP_AXES.index(dst)])
    assert np.allclose(reorientation(dst, src) @ R, np.eye(3))
    v = np.array([0.3, -1.2, 2.5])
    assert np.allclose(rotate(reorientation_quaternion(src, dst), v), R @ v, atol=1e-15)


def test_markers_reoriented_round_trip():
    pos = _walker("y", n=50)
    pos[3, 2] = np.nan
    mk = Markers([f"m{i}" for i in range(12)], pos, 100.0, unit="m", up_axis="y")
    z = mk.reoriented("z")
    assert z.up_axis == "z" and detect_up_axis(z.positions) == "z"
    assert np.allclose(z.positions[..., 2], pos[..., 1], equal_nan=True)
    assert np.allclose(z.positions[..., 1], -pos[..., 2], equal_nan=True)
    assert np.allclose(z.reoriented("y").positions, pos, equal_nan=True)
    assert z.fill_gaps("linear").up_axis == "z" and z.resample(50.0).up_axis == "z"
    with pytest.raises(ParameterError, match="unknown"):
        Markers(["a"], np.zeros((2, 1, 3)), 10.0).reoriented("z")
    with pytest.raises(ParameterError, match="up axis"):
        Markers(["a"], np.zeros((2, 1, 3)), 10.0, up_axis="up")


def test_motion_reoriented_moves_every_world_position():
    motion = io.read(samples.path("bvh/cmu_12_01_walk.bvh")).motion
    assert motion.up_axis == "y"
    z = motion.reoriented("z")
    R = reorientation("y", "z")
    assert z.up_axis == "z"
    assert np.allclose(z.world_positions(), motion.world_positions() @ R.T, atol=1e-9)
    assert np.allclose(z.end_site_positions(), motion.end_site_positions() @ R.T, atol=1e-9)
    non_roots = [i for i in range(motion.n_joints) if motion.skeleton.parents[i] >= 0]
    assert np.array_equal(z.rotations[non_roots], motion.rotations[non_roots])
    assert detect_up_axis(z.world_positions()) == "z"
    assert z.slice_frames(0, 10).up_axis == "z" and z.resample(60.0).up_axis == "z"


def test_motion_reoriented_root_without_translation():
    sk = Skeleton(["root", "leg"], [-1, 0], np.array([[0.0, 1.0, 0.0], [0.0, -0.5, 0.0]]))
    m = Motion(sk, np.tile([1.0, 0, 0, 0], (2, 3, 1)), 30.0, up_axis="y")
    assert np.allclose(m.reoriented("z").world_positions(), m.world_positions() @ reorientation("y", "z").T)


def test_recording_up_axis_and_reoriented(tmp_path):
    rec = io.read(samples.path("bvh/cmu_12_01_walk.bvh"))
    assert rec.up_axis == "y" and rec.metadata["up_axis_source"] == "convention"
    lazy = io.open(samples.path("bvh/cmu_12_01_walk.bvh"))
    assert lazy.up_axis == "y" and not lazy.loaded  # the header tells
    z = rec.reoriented("z")
    assert z.up_axis == "z" and z.motion.up_axis == "z" and z.metadata["reoriented_from"] == "y"
    hand = Recording(markers=Markers(["a"], np.zeros((2, 1, 3)), 10.0, up_axis="x"))
    assert hand.up_axis == "x"
    assert Recording().up_axis is None
    empty = Motion(Skeleton(["root"], [-1], np.zeros((1, 3))), np.zeros((1, 0, 4)), 30.0, up_axis="y")
    assert Recording(motion=empty).up_axis == "y"  # a motion of no frames still says its axis


def test_detect_up_axis_counts_the_largest_subject_only():
    person = _walker("z", n=60) * [1, 1, 0.6]  # a person seated (1 m tall) on a chair that rolls 4 m
    box = np.zeros((60, 4, 3))
    box[..., 1] = np.linspace(-1.4, 1.4, 4)  # a long box beside, 2.8 m wide, rolled along on a table
    box[..., 0] = np.linspace(0, 4, 60)[:, None]
    box[..., 2] = 0.8
    pos = np.concatenate([box, person], axis=1)
    labels = [f"box:c{i}" for i in range(4)] + [f"Subject:m{i}" for i in range(12)]
    assert detect_up_axis(pos) == "y"  # fooled by the box
    assert detect_up_axis(pos, labels) == "z"
    with pytest.raises(ParameterError, match="labels"):
        detect_up_axis(pos, labels[:3])


def test_nexus_csv_up_axis_detected(shared_data):
    rec = io.read(shared_data / "csv" / "vicon_nexus_markers.csv")  # a seated box lift, Vicon Z-up
    assert rec.up_axis == "z" and rec.metadata["up_axis_source"] == "data"
    assert rec.markers.up_axis == "z"


def test_detect_up_axis_ignores_lab_fixtures():
    pos = _walker("z")
    fixtures = np.broadcast_to([[0.9, -2.4, -0.4], [4.5, 2.6, -0.4]], (pos.shape[0], 2, 3))  # static walkway markers
    assert detect_up_axis(np.concatenate([fixtures, pos], axis=1)) == "z"
    with pytest.raises(ParameterError, match="distinct"):
        detect_up_axis(np.zeros((4, 5, 3)))  # a file whose points are all zero
    assert detect_up_axis(np.zeros((4, 5, 3)), default="y") == "y"


def test_read_with_the_users_up_axis(tmp_path):
    path = samples.path("opensim/pyomeca_markers.trc")  # a Vicon (Z-up) lab's markers written as a TRC
    with pytest.warns(io.FormatWarning, match="Y-up by convention, but these markers stand along Z"):
        rec = io.read(path)
    assert rec.up_axis == "y" and rec.metadata["up_axis_source"] == "convention"
    told = io.read(path, up_axis="z")
    assert (told.up_axis, told.metadata["up_axis_source"], told.markers.up_axis) == ("z", "user", "z")
    assert np.array_equal(told.markers.positions, rec.markers.positions, equal_nan=True)  # nothing rotated
    lazy = io.open(path, up_axis="Z")
    assert lazy.up_axis == "z" and not lazy.loaded and lazy.markers.up_axis == "z"
    with pytest.raises(ParameterError, match="up axis"):
        io.read(path, up_axis="down")


def test_contradicted_only_when_clear():
    pos = _walker("z")
    assert contradicted(pos, "y") == "z" and contradicted(pos, "z") is None
    assert contradicted(pos[:, :4], "y") is None  # four markers decide nothing
    crouch = pos * [1, 1, 0.2]  # as wide as tall: no clear vertical
    assert contradicted(crouch, "y") is None


@given(st.integers(0, 3), st.integers(0, 4), st.sampled_from([np.nan, 0.0, 1.0]))
def test_detection_never_fails_on_empty_or_degenerate_points(n, k, fill):
    pts = np.full((n, k, 3), fill)
    assert detect_up_axis(pts, default="z") in UP_AXES
    assert contradicted(pts, "y") is None

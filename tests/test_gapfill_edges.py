"""Gaps at the start and end of a trial: filled from their one side by the methods that fill from
other markers, flagged like every fill, left by linear and spline with the reason, max_gap kept."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from mocapflow import io
from mocapflow.analysis.gapfill import fill_positions, gaps_of
from mocapflow.io import FormatWarning

pytestmark = pytest.mark.shared_data

LOWER = ["LASI", "RASI", "LPSI", "RPSI", "LTHI", "LKNE", "LTIB", "LANK", "LHEE", "LTOE",
         "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE"]


@pytest.fixture(scope="module")
def pig(shared_data):
    """The Plug-in Gait walk's 16 lower-body markers (100 Hz, 293 frames, all seen throughout)."""
    m = io.read(shared_data / "c3d" / "vicon_PiG_Motion3_FF.c3d").markers
    pos = m.positions[:, [m.index(x) for x in LOWER]]
    assert np.isfinite(pos).all()
    return pos, m.rate


def cut_edges(pos):
    """LKNE missing its first 30 frames, RPSI its last 30 (0.3 s each)."""
    cut = pos.copy()
    cut[:30, LOWER.index("LKNE")] = np.nan
    cut[-30:, LOWER.index("RPSI")] = np.nan
    return cut


def rmse(a, b):
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1))))


@pytest.mark.parametrize("method, knee_mm, pelvis_mm", [("auto", 15.0, 6.0), ("pca", 15.0, 6.0),
                                                         ("pattern", 60.0, 10.0)])
def test_edge_gaps_are_filled_from_their_one_side_close_to_the_truth(pig, method, knee_mm, pelvis_mm):
    pos, rate = pig
    knee, pelvis = LOWER.index("LKNE"), LOWER.index("RPSI")
    out, mask, fills = fill_positions(cut_edges(pos), rate=rate, method=method)
    assert rmse(out[:30, knee], pos[:30, knee]) < knee_mm
    assert rmse(out[-30:, pelvis], pos[-30:, pelvis]) < pelvis_mm
    want = np.zeros(mask.shape, bool)
    want[:30, knee] = want[-30:, pelvis] = True
    assert np.array_equal(mask, want)  # flagged exactly, nothing else touched
    assert np.array_equal(out[~want], pos[~want])
    got = {(f.marker, f.start, f.stop): f for f in fills}
    assert set(got) == {(knee, 0, 30), (pelvis, len(pos) - 30, len(pos))}
    for f in got.values():
        assert f.method in ("pca", "rigid", "pattern") and f.reason == ""
        assert method != "auto" or np.isfinite(f.error)


@pytest.mark.parametrize("method", ["linear", "spline"])
def test_linear_and_spline_leave_edge_gaps_and_say_why(pig, method):
    pos, rate = pig
    cut = cut_edges(pos)
    out, mask, fills = fill_positions(cut, rate=rate, method=method)
    assert not mask.any() and np.array_equal(np.isnan(out), np.isnan(cut))
    assert len(fills) == 2 and all("needs a sample on both sides" in f.reason for f in fills)


def test_max_gap_and_edges_false_keep_edge_gaps(pig):
    pos, rate = pig
    cut = cut_edges(pos)
    out, mask, fills = fill_positions(cut, rate=rate, max_gap=0.2)
    assert not mask.any() and all(f.reason == "longer than max_gap (0.2 s)" for f in fills) and len(fills) == 2
    out, mask, fills = fill_positions(cut, rate=rate, edges=False)
    assert not mask.any() and fills == []


def test_the_bts_walk_gets_its_lost_markers_back_at_the_ends(shared_data):
    """The BTS walk (c3d.org sample 28) loses markers before its last frames and finds some late."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FormatWarning)  # its POINT parameters are missing (an edge case)
        m = io.read(shared_data / "edge" / "c3d" / "sample28_bts_dynamic_missing_params.c3d").markers
    seen = np.isfinite(m.positions).all(axis=2)
    out, mask, fills = fill_positions(m.positions, rate=m.rate, max_gap=0.5)
    edge = [f for f in fills if f.start == 0 or f.stop == m.n_frames]
    filled = [f for f in edge if f.method]
    assert len(filled) >= 10 and all(f.method in ("pca", "rigid", "pattern") for f in filled)
    for f in filled:
        assert mask[f.start:f.stop, f.marker].all() and np.isfinite(out[f.start:f.stop, f.marker]).all()
    for f in edge:  # and the ones left are longer than max_gap or have nothing to fill from
        assert f.method or f.reason
    assert np.array_equal(mask, ~seen & np.isfinite(out).all(axis=2))
    for j in range(m.n_markers):  # every gap listed once; a marker never seen (C7, shoulders) as one
        want = gaps_of(seen[:, j], edges=True) if seen[:, j].any() else [(0, m.n_frames)]
        assert [(f.start, f.stop) for f in fills if f.marker == j] == want


def test_the_fill_gaps_node_fills_the_ends_unless_told_not_to(pig):
    from mocapflow.data import Markers
    from mocapflow.nodes import conditioning

    pos, rate = pig
    markers = Markers(LOWER, cut_edges(pos), rate)
    both = conditioning.fill_gaps(markers, method="auto", max_gap_s=1.0).filled
    inner = conditioning.fill_gaps(markers, method="auto", max_gap_s=1.0, fill_ends=False).filled
    knee, psis = LOWER.index("LKNE"), LOWER.index("RPSI")
    assert both.filled[:30, knee].all() and both.filled[-30:, psis].all()
    assert np.isfinite(both.positions).all()
    assert not inner.filled.any() and np.isnan(inner.positions[:30, knee]).all()

"""The fills' values held fixed while the code gets faster: a real walk's gaps filled by every method
give what the straightforward code gave (pinned below: the method chosen, the sum of each gap's filled
coordinates, auto's estimated error), whatever the memory layout of the positions; the vectorised
pieces equal their plain loops (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mocapflow import io
from mocapflow.analysis import gapfill
from mocapflow.analysis.gapfill import fill_positions

nan = float("nan")

# (marker, start, stop, method, sum of the filled coordinates in mm, estimated error in mm), as the
# code before the speed-ups gave them (commit 3ee6a2a), for the gaps cut by `cut_walk`.
PINNED = {
    "auto": [
        (2, 176, 225, "pca", 78045.42053673876, 3.8489981839703162),
        (3, 426, 438, "pca", 46522.802113921905, 2.174161440257395),
        (7, 107, 159, "pca", 23243.5156598686, 13.150367872343939),
        (10, 180, 211, "pca", 37716.130774241356, nan),
        (13, 209, 241, "pattern", 28614.301181793213, 9.571375965679515),
        (16, 235, 257, "pca", 45667.11450922632, 2.47336134207205),
        (17, 96, 155, "pca", 59502.59538104288, nan),
        (19, 49, 97, "pca", 9981.111379604728, 4.3519357039423365),
        (20, 85, 91, "spline", 2303.521301173638, 1.023848340126496),
        (21, 1, 32, "pca", -9167.101981531152, nan),
        (21, 218, 265, "pca", 87202.03792046072, 3.075222960292366),
        (22, 236, 277, "pca", 79303.05905584198, 4.174614129976187),
        (23, 176, 191, "pca", 19812.59152666697, 5.992403299453872),
        (23, 305, 353, "pca", 133714.62603589604, 3.82003737916487),
    ],
    "spline": [
        (2, 176, 225, "spline", 78310.56396600575, nan),
        (3, 426, 438, "", None, nan),
        (7, 107, 159, "spline", 22916.366034145394, nan),
        (10, 180, 211, "spline", 37168.29252391721, nan),
        (13, 209, 241, "spline", 28645.71758089224, nan),
        (16, 235, 257, "spline", 45739.120006146484, nan),
        (17, 96, 155, "spline", 61201.82190198294, nan),
        (19, 49, 97, "spline", 10829.192829860767, nan),
        (20, 85, 91, "spline", 2303.521301173638, nan),
        (21, 1, 32, "spline", -7577.5012656387225, nan),
        (21, 218, 265, "spline", 87490.728209494, nan),
        (22, 236, 277, "spline", 79997.17194420917, nan),
        (23, 176, 191, "spline", 19932.29807216473, nan),
        (23, 305, 353, "spline", 131727.45901046833, nan),
    ],
    "rigid": [
        (2, 176, 225, "rigid", 78224.51103827494, nan),
        (3, 426, 438, "rigid", 46567.49158939947, nan),
        (7, 107, 159, "rigid", 21936.709163454063, nan),
        (10, 180, 211, "rigid", 37636.21403245358, nan),
        (13, 209, 241, "rigid", 28652.067294896522, nan),
        (16, 235, 257, "rigid", 45701.38450859462, nan),
        (17, 96, 155, "rigid", 59463.21696046145, nan),
        (19, 49, 97, "rigid", 9726.756919914278, nan),
        (20, 85, 91, "rigid", 2303.8184488238358, nan),
        (21, 1, 32, "rigid", -9138.106762935267, nan),
        (21, 218, 265, "rigid", 86395.82929620924, nan),
        (22, 236, 277, "rigid", 79323.69452837177, nan),
        (23, 176, 191, "rigid", 19985.807950341987, nan),
        (23, 305, 353, "rigid", 133536.7998394905, nan),
    ],
    "pca": [
        (2, 176, 225, "pca", 78045.42053673876, nan),
        (3, 426, 438, "pca", 46522.802113921905, nan),
        (7, 107, 159, "pca", 23243.5156598686, nan),
        (10, 180, 211, "pca", 37716.130774241356, nan),
        (13, 209, 241, "pca", 28560.77080109506, nan),
        (16, 235, 257, "pca", 45667.11450922632, nan),
        (17, 96, 155, "pca", 59502.59538104288, nan),
        (19, 49, 97, "pca", 9981.111379604728, nan),
        (20, 85, 91, "pca", 2315.658015350845, nan),
        (21, 1, 32, "pca", -9167.101981531152, nan),
        (21, 218, 265, "pca", 87202.03792046072, nan),
        (22, 236, 277, "pca", 79303.05905584198, nan),
        (23, 176, 191, "pca", 19812.59152666697, nan),
        (23, 305, 353, "pca", 133714.62603589604, nan),
    ],
}


@pytest.fixture(scope="module")
def walk(shared_data):
    """FunctionalWalk's first 24 markers seen throughout (120 Hz, 438 frames), 15 gaps cut (one at the
    end), in the layout ezc3d gives (markers outermost: not C-contiguous)."""
    m = io.read(shared_data / "c3d" / "vicon_FunctionalWalk.c3d").markers
    seen = np.isfinite(m.positions).all(axis=2)
    pos = m.positions[:, [i for i in range(m.n_markers) if seen[:, i].all()][:24]]
    rng = np.random.default_rng(7)
    cut = pos.copy()
    for _ in range(14):
        j, a = rng.integers(pos.shape[1]), rng.integers(0, pos.shape[0] - 60)
        cut[a:a + rng.integers(3, 60), j] = np.nan
    cut[-12:, 3] = np.nan
    cut = np.ascontiguousarray(cut.transpose(1, 0, 2)).transpose(1, 0, 2)  # as ezc3d lays points out
    assert not cut.flags.c_contiguous
    return cut, m.rate


@pytest.mark.shared_data
@pytest.mark.parametrize("method", sorted(PINNED))
def test_a_walks_fills_are_the_pinned_ones(walk, method):
    cut, rate = walk
    out, mask, fills = fill_positions(cut, rate=rate, method=method)
    assert [(f.marker, f.start, f.stop, f.method) for f in fills] == [row[:4] for row in PINNED[method]]
    for f, (_, a, b, _, total, error) in zip(fills, PINNED[method]):
        if total is None:
            assert np.isnan(out[a:b, f.marker]).all() and not mask[a:b, f.marker].any()
        else:
            assert float(out[a:b, f.marker].sum()) == pytest.approx(total, abs=1e-6)
            assert mask[a:b, f.marker].all()
        assert f.error == pytest.approx(error, rel=1e-9, nan_ok=True)


@pytest.mark.shared_data
def test_the_layout_of_the_positions_does_not_change_the_fill(walk):
    cut, rate = walk
    strided = fill_positions(cut, rate=rate)
    contiguous = fill_positions(np.ascontiguousarray(cut), rate=rate)
    assert np.array_equal(strided[0], contiguous[0], equal_nan=True)
    assert np.array_equal(strided[1], contiguous[1])
    assert [f._replace(error=0.0) for f in strided[2]] == [f._replace(error=0.0) for f in contiguous[2]]
    assert np.array_equal([f.error for f in strided[2]], [f.error for f in contiguous[2]], equal_nan=True)


def _kabsch_plain(ref, cur):
    """Kabsch one pair at a time (the textbook form): ``R = V diag(1, 1, d) Uᵀ``, d the sign of det(V Uᵀ)."""
    rc, cc = ref.mean(axis=0), cur.mean(axis=0)
    u, _, vt = np.linalg.svd((ref - rc).T @ (cur - cc))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    return vt.T @ np.diag([1.0, 1.0, d]) @ u.T, rc, cc


clusters = hnp.arrays(np.float64, st.tuples(st.integers(2, 6), st.integers(3, 5), st.just(3)),
                      elements=st.floats(-500, 500, allow_nan=False, width=32))


@given(clusters, st.integers(0, 2 ** 32 - 1))
def test_the_batched_kabsch_is_the_plain_one(ref_frames, seed):
    """Each anchor's cluster against each frame's (broadcast), as the plain fit of each pair."""
    rng = np.random.default_rng(seed)
    n, k, _ = ref_frames.shape
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    cur = ref_frames @ q.T + rng.normal(size=(n, 1, 3)) * 100 + rng.normal(size=ref_frames.shape)
    refs = ref_frames[[0, -1]][:, None]  # (2, 1, K, 3)
    rot, ref_c, cur_c = gapfill._kabsch(refs, cur[None])
    assert rot.shape == (2, n, 3, 3)
    for i in range(2):
        for t in range(n):
            want, rc, cc = _kabsch_plain(ref_frames[[0, -1][i]], cur[t])
            if np.linalg.svd((ref_frames[[0, -1][i]] - rc).T @ (cur[t] - cc), compute_uv=False)[1] < 1e-6:
                continue  # a degenerate cluster: the rotation is not unique
            np.testing.assert_allclose(rot[i, t], want, atol=1e-9)
            np.testing.assert_allclose(cur_c[0, t, 0], cc, atol=1e-9)
        np.testing.assert_allclose(ref_c[i, 0, 0], ref_frames[[0, -1][i]].mean(axis=0), atol=1e-9)


def _trial_gaps_plain(valid, m, length, around, count):
    """The test gaps by the plain rule: starts with a valid frame before and after, nearest first,
    each kept unless it overlaps one kept (with its two anchors)."""
    col = valid[:, m]
    starts = [s for s in range(1, col.size - length) if col[s - 1:s + length + 1].all()]
    starts.sort(key=lambda s: abs(s - around))
    picked = []
    for s in starts:
        if all(abs(s - q) >= length + 2 for q in picked):
            picked.append(s)
        if len(picked) == count:
            break
    return [(s, s + length) for s in picked]


@given(hnp.arrays(bool, st.integers(5, 400), elements=st.booleans()).map(lambda v: v | np.roll(v, 1)),
       st.integers(1, 40), st.floats(0, 1), st.integers(1, 8))
def test_the_test_gaps_are_those_of_the_plain_rule(col, length, where, count):
    valid = col[:, None]
    around = int(where * (col.size - 1))
    assert gapfill._trial_gaps(valid, 0, length, around, count) == _trial_gaps_plain(valid, 0, length, around, count)

"""The SQUAD lifting scheme: conventions of lifting.md, exact reconstruction, levels, storage."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mocapflow import lifting as L
from mocapflow import quaternion as Q
from mocapflow.analysis import distance
from mocapflow.errors import FormatError, ParameterError


# ---------------------------------------------------------------- an independent reference
def _pos(q):
    return -q if q[0] < 0 else q


def _extend_ref(e):
    """[e_{-1}, e_0..e_{m-1}, e_m, e_{m+1}] written out per lifting.md, step 3."""
    m = len(e)
    if m == 1:
        return [e[0]] * 4
    inv = Q.inverse
    before = _pos(Q.multiply(Q.multiply(e[0], inv(e[1])), e[0]))
    em = _pos(Q.multiply(Q.multiply(e[m - 1], inv(e[m - 2])), e[m - 1]))
    em1 = _pos(Q.multiply(Q.multiply(em, inv(e[m - 1])), em))
    return [before, *e, em, em1]


def _control_ref(prev, cur, nxt):
    inv = Q.inverse(cur)
    t = Q.log(_pos(Q.multiply(inv, nxt))) + Q.log(_pos(Q.multiply(inv, prev)))
    return Q.multiply(cur, Q.exp(-t / 4))


def forward_step_ref(x, update="paper"):
    """One step with the general formulas (powers, slerp with log/exp), one sample at a time."""
    e, o = list(x[0::2]), list(x[1::2])
    ext = _extend_ref(e)                          # ext[k + 1] = e_k
    s = [_control_ref(ext[k], ext[k + 1], ext[k + 2]) for k in range(len(e) + 1)]
    d = []
    for k in range(len(o)):
        p = Q.squad(ext[k + 1], ext[k + 2], s[k], s[k + 1], 0.5)
        d.append(_pos(Q.multiply(o[k], Q.inverse(p))))
    coarse = []
    for k in range(len(e)):
        if update == "paper":
            f = Q.power(d[k], 0.5) if k < len(d) else Q.identity()
        else:
            right = Q.power(d[k], 0.25) if k < len(d) else Q.identity()
            left = Q.power(d[k - 1], 0.25) if 0 < k <= len(d) else Q.identity()
            f = Q.multiply(right, left)
        coarse.append(Q.multiply(f, e[k]))
    return np.array(coarse), np.array(d).reshape(-1, 4)


def smooth_signal(n, seed=0, batch=()):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, n)
    freqs = rng.uniform(0.5, 3, size=batch + (1, 3))
    phase = rng.uniform(0, 2 * np.pi, size=batch + (1, 3))
    amp = rng.uniform(0.2, 1.5, size=batch + (1, 3))
    angles = amp * np.sin(2 * np.pi * freqs * t[:, None] + phase)
    return Q.from_euler(angles, "ZXY")


def rough_signal(n, seed=0, batch=()):
    return Q.normalize(np.random.default_rng(seed).normal(size=batch + (n, 4)))


def max_rotation_error(a, b):
    """Largest rotation angle between corresponding samples, radians."""
    return float(np.max(2 * distance(a, b))) if np.size(a) else 0.0


# ---------------------------------------------------------------- conventions
@pytest.mark.parametrize("n", [2, 3, 4, 5, 6, 7, 8, 9, 16, 33])
@pytest.mark.parametrize("update", ["paper", "symmetric"])
def test_step_matches_the_general_formulas(n, update):
    x = Q.make_continuous(smooth_signal(n, seed=n) if n % 2 else rough_signal(n, seed=n))
    coarse, detail = L.forward_step(x, update=update)
    ref_coarse, ref_detail = forward_step_ref(x, update=update)
    assert coarse.shape == (-(-n // 2), 4) and detail.shape == (n // 2, 4)
    np.testing.assert_allclose(detail, ref_detail, atol=1e-12)
    np.testing.assert_allclose(coarse, ref_coarse, atol=1e-12)
    assert np.all(detail[:, 0] >= 0)


def test_odd_length_last_even_passes_unchanged_with_paper_update():
    x = Q.make_continuous(rough_signal(7, seed=3))
    coarse, _ = L.forward_step(x)
    np.testing.assert_array_equal(coarse[-1], x[-1])


def test_single_even_extends_by_itself():
    x = Q.make_continuous(rough_signal(2, seed=4))
    coarse, detail = L.forward_step(x)
    # the prediction of the only odd is the only even: d = o e⁻¹
    np.testing.assert_allclose(detail[0], Q.canonicalize(Q.multiply(x[1], Q.inverse(x[0]))), atol=1e-15)


def test_uniform_rotation_has_identity_details_at_every_level():
    # q(t) = exp(t ω) c rotates at a constant rate: squad predicts it exactly and the
    # geodesic extension continues it, so every detail is the identity, except at the
    # last step (2 samples, a single even, which predicts by holding)
    n = 300
    t = np.linspace(0, 1, n)[:, None]
    q = Q.multiply(Q.exp(t * np.array([0.5, -0.3, 0.6])), Q.from_euler([0.3, 0.2, 0.1], "XYZ"))
    dec = L.forward(q)
    assert dec.levels[-1] == 0
    for level in dec.levels[:-1]:
        d = dec.details[level]
        np.testing.assert_allclose(d, Q.identity(d.shape[:-1]), atol=1e-13, err_msg=f"level {level}")
    assert np.max(np.abs(dec.details[0][..., 1:])) > 0.1


def test_level_numbering_of_512_samples():
    dec = L.forward(smooth_signal(512))
    assert dec.top_level == 9
    assert dec.levels == [8, 7, 6, 5, 4, 3, 2, 1, 0]
    assert [dec.details[lv].shape[0] for lv in (8, 7, 6)] == [256, 128, 64]
    assert dec.coarse.shape == (1, 4)
    partial = L.forward(smooth_signal(512), levels=3)
    assert partial.levels == [8, 7, 6] and partial.coarse.shape == (64, 4)
    for lv in (8, 7, 6):
        np.testing.assert_array_equal(partial.details[lv], dec.details[lv])


def test_level_numbering_of_other_lengths():
    dec = L.forward(smooth_signal(600))   # J = 10
    assert dec.levels[0] == 9 and dec.details[9].shape[0] == 300 and dec.details[8].shape[0] == 150
    assert L.forward(smooth_signal(1)).levels == []
    assert L.max_levels(1100) == 11 and L.top_level(1100) == 11


def test_batch_axes_are_independent():
    q = smooth_signal(77, seed=9, batch=(2, 3))
    dec = L.forward(q, update="symmetric")
    for i in range(2):
        for j in range(3):
            single = L.forward(q[i, j], update="symmetric")
            for lv in dec.levels:
                np.testing.assert_allclose(dec.details[lv][i, j], single.details[lv], atol=1e-15)


def test_sign_flips_do_not_change_the_details():
    q = smooth_signal(128, seed=2)
    flipped = q.copy()
    flipped[::3] *= -1
    a, b = L.forward(q), L.forward(flipped)
    for lv in a.levels:
        np.testing.assert_allclose(a.details[lv], b.details[lv], atol=1e-15)


def test_fixture_signals_match_smoothness_expectations():
    # smooth signals have small fine details, rough ones do not
    assert np.max(np.abs(L.forward(smooth_signal(512)).details[8][:, 1:])) < 1e-3
    assert np.max(np.abs(L.forward(rough_signal(512)).details[8][:, 1:])) > 0.5


# ---------------------------------------------------------------- exact reconstruction
signals = st.tuples(st.integers(1, 1100), st.integers(0, 2 ** 16), st.sampled_from(["smooth", "rough"]),
                    st.sampled_from([(), (2,), (2, 3)]), st.booleans(), st.sampled_from(["paper", "symmetric"]))


@given(signals, st.data())
def test_round_trip_any_length_depth_batch_and_flips(sig, data):
    n, seed, kind, batch, flip, update = sig
    q = (smooth_signal if kind == "smooth" else rough_signal)(n, seed=seed, batch=batch)
    if flip:
        q = q * np.where(np.random.default_rng(seed).random(q.shape[:-1] + (1,)) < 0.3, -1.0, 1.0)
    levels = data.draw(st.one_of(st.none(), st.integers(0, L.max_levels(n))))
    dec = L.forward(q, levels=levels, update=update)
    assert len(dec.levels) == (L.max_levels(n) if levels is None else levels)
    rec = L.inverse(dec)
    assert rec.shape == q.shape
    assert max_rotation_error(rec, q) <= 1e-12


def test_every_length_up_to_1100_round_trips():
    # all lengths, all depths for a few; full depth for every length (batched by length)
    for n in range(1, 1101):
        q = rough_signal(n, seed=n)
        assert max_rotation_error(L.inverse(L.forward(q)), q) <= 1e-12, n
    for n in (5, 64, 127, 1000):
        q = smooth_signal(n, seed=n)
        for levels in range(L.max_levels(n) + 1):
            assert max_rotation_error(L.inverse(L.forward(q, levels)), q) <= 1e-12, (n, levels)


def test_inverse_step_undoes_forward_step():
    x = Q.make_continuous(rough_signal(11, seed=1))
    c, d = L.forward_step(x, "symmetric")
    assert max_rotation_error(L.inverse_step(c, d, "symmetric"), x) <= 1e-12


def test_real_size_batch_round_trip():
    q = smooth_signal(4096, seed=5, batch=(31,))
    assert max_rotation_error(L.inverse(L.forward(q)), q) <= 1e-12


# ---------------------------------------------------------------- storage
def test_npz_round_trip_is_lossless(tmp_path):
    dec = L.forward(rough_signal(301, seed=7, batch=(2,)), levels=5, update="symmetric")
    path = tmp_path / "dec.npz"
    dec.save(path)
    back = L.Decomposition.load(path)
    assert back.length == 301 and back.update == "symmetric" and back.levels == dec.levels
    np.testing.assert_array_equal(back.coarse, dec.coarse)
    for lv in dec.levels:
        np.testing.assert_array_equal(back.details[lv], dec.details[lv])
    np.testing.assert_array_equal(L.inverse(back), L.inverse(dec))
    assert [p.name for p in tmp_path.iterdir()] == ["dec.npz"]  # no temporary left behind


def test_loading_garbage_is_a_format_error(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(FormatError, match="bad.npz"):
        L.Decomposition.load(bad)
    other = tmp_path / "other.npz"
    np.savez(other, coarse=np.zeros((1, 4)), meta=np.array('{"format": "something"}'))
    with pytest.raises(FormatError, match="not a mocapflow"):
        L.Decomposition.load(other)


def test_zeroed_sets_identity_and_checks_levels():
    dec = L.forward(smooth_signal(64))
    z = dec.zeroed([5, 4])
    np.testing.assert_array_equal(z.details[5], Q.identity((32,)))
    np.testing.assert_array_equal(z.details[3], dec.details[3])
    with pytest.raises(ParameterError, match=r"levels \[9\]"):
        dec.zeroed([9])


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("levels, match", [(10, "from 0 to 9"), (-1, "from 0 to 9"), (2.5, "integer"),
                                           (True, "integer")])
def test_bad_levels(levels, match):
    with pytest.raises(ParameterError, match=match):
        L.forward(smooth_signal(512), levels=levels)


def test_bad_signals():
    with pytest.raises(ParameterError, match=r"\(\.\.\., N, 4\)"):
        L.forward(np.zeros(4))
    with pytest.raises(ParameterError, match=r"\(\.\.\., N, 4\)"):
        L.forward(np.zeros((5, 3)))
    with pytest.raises(ParameterError, match="at least one sample"):
        L.forward(np.zeros((0, 4)))
    q = smooth_signal(10)
    q[6] = np.nan
    with pytest.raises(ParameterError, match="sample 6 is NaN"):
        L.forward(q)
    with pytest.raises(ParameterError, match="update must be one of"):
        L.forward(smooth_signal(10), update="cdf")
    with pytest.raises(ParameterError, match="Decomposition"):
        L.inverse(np.zeros((3, 4)))


def test_inconsistent_decomposition_is_refused():
    dec = L.forward(smooth_signal(16))
    broken = L.Decomposition(coarse=dec.coarse, details={**dec.details, 3: dec.details[3][:2]},
                             length=16)
    with pytest.raises(ParameterError, match="level 3"):
        L.inverse(broken)

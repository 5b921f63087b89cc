"""The native (Rust) lifting kernel against the numpy reference in mocapflow.lifting.

Agreement to 1e-12 on rough and smooth signals of every length 1…1100, several batch
shapes and memory layouts, partial depths and both update rules; exact round trips;
the GIL is released while the kernel runs; bad input still raises ParameterError.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mocapflow import lifting as L
from mocapflow import quaternion as Q
from mocapflow.analysis import distance
from mocapflow.errors import ParameterError

from mocapflow import _native  # noqa: E402  (fails loudly when the extension is not built)

TOL = 1e-12
UPDATES = ["paper", "symmetric"]
SAMPLE = Path(L.__file__).parent / "samples" / "bvh" / "cmu_12_01_walk.bvh"


def smooth_signal(n, seed=0, batch=()):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, n)
    freqs = rng.uniform(0.5, 3, size=batch + (1, 3))
    phase = rng.uniform(0, 2 * np.pi, size=batch + (1, 3))
    amp = rng.uniform(0.2, 1.5, size=batch + (1, 3))
    return Q.from_euler(amp * np.sin(2 * np.pi * freqs * t[:, None] + phase), "ZXY")


def rough_signal(n, seed=0, batch=()):
    return Q.normalize(np.random.default_rng(seed).normal(size=batch + (n, 4)))


def max_diff(a: L.Decomposition, b: L.Decomposition) -> float:
    assert a.levels == b.levels and a.length == b.length and a.update == b.update
    assert a.coarse.shape == b.coarse.shape
    worst = float(np.max(np.abs(a.coarse - b.coarse), initial=0.0))
    for level in a.levels:
        assert a.details[level].shape == b.details[level].shape
        worst = max(worst, float(np.max(np.abs(a.details[level] - b.details[level]), initial=0.0)))
    return worst


def assert_agree(q, levels=None, update="paper"):
    nat = L.forward(q, levels, update, backend="native")
    ref = L.forward(q, levels, update, backend="numpy")
    assert max_diff(nat, ref) <= TOL
    back_nat = L.inverse(nat, backend="native")
    back_ref = L.inverse(ref, backend="numpy")
    assert back_nat.shape == back_ref.shape == np.shape(q)
    assert np.max(np.abs(back_nat - back_ref), initial=0.0) <= TOL
    # the kernel inverts the reference's decomposition too
    assert np.max(np.abs(L.inverse(ref, backend="native") - back_ref), initial=0.0) <= TOL
    return nat, back_nat


def rotation_error(a, b) -> float:
    return float(np.max(2 * distance(a, b))) if np.size(a) else 0.0


# ---------------------------------------------------------------- agreement
def _grouped_reference_forward(signals: dict, update: str) -> dict:
    """The numpy reference, full depth, for many lengths at once.

    Signals of different lengths cannot share an array, but after one step the lengths
    2k-1 and 2k both have k samples, and so on: each round stacks the signals whose
    current lengths agree and runs the reference step once for all of them (about
    2 x 1100 numpy steps for the lengths 1…1100 instead of 11 x 1100)."""
    state = {n: [Q.make_continuous(q), {}, L.top_level(n)] for n, q in signals.items()}
    while True:
        groups: dict[int, list[int]] = {}
        for n, (x, _, _) in state.items():
            if x.shape[-2] > 1:
                groups.setdefault(x.shape[-2], []).append(n)
        if not groups:
            break
        for ns in groups.values():
            coarse, detail = L._forward_step(np.concatenate([state[n][0] for n in ns]), update)
            for i, n in enumerate(ns):
                b = len(signals[n])
                state[n][2] -= 1
                state[n][0] = coarse[i * b:(i + 1) * b]
                state[n][1][state[n][2]] = detail[i * b:(i + 1) * b]
    return {n: L.Decomposition(coarse=x, details=d, length=n, update=update)
            for n, (x, d, _) in state.items()}


def _grouped_reference_inverse(decs: dict) -> dict:
    """The numpy reference inverse for many decompositions, stacking equal steps."""
    state = {n: [dec.coarse, sorted(dec.details)] for n, dec in decs.items()}
    while True:
        groups: dict[tuple, list[int]] = {}
        for n, (x, todo) in state.items():
            if todo:
                groups.setdefault((x.shape[-2], decs[n].details[todo[0]].shape[-2]), []).append(n)
        if not groups:
            break
        for ns in groups.values():
            d = np.concatenate([decs[n].details[state[n][1][0]] for n in ns])
            x = L._inverse_step(np.concatenate([state[n][0] for n in ns]), Q.canonicalize(d),
                                decs[ns[0]].update)
            for i, n in enumerate(ns):
                b = len(decs[n].coarse)
                state[n][0] = x[i * b:(i + 1) * b]
                state[n][1] = state[n][1][1:]
    return {n: Q.make_continuous(x) for n, (x, _) in state.items()}


def test_grouped_reference_is_the_reference():
    signals = {n: np.stack([rough_signal(n, seed=n), smooth_signal(n, seed=n)]) for n in (1, 2, 3, 9, 100)}
    for update in UPDATES:
        decs = _grouped_reference_forward(signals, update)
        backs = _grouped_reference_inverse(decs)
        for n, q in signals.items():
            ref = L.forward(q, update=update, backend="numpy")
            assert max_diff(decs[n], ref) == 0.0
            assert np.array_equal(backs[n], L.inverse(ref, backend="numpy"))


@pytest.mark.parametrize("update", UPDATES)
def test_every_length_1_to_1100(update):
    """Full depth, every length 1…1100: a rough and a smooth signal per length."""
    signals = {n: np.stack([rough_signal(n, seed=n), smooth_signal(n, seed=n)]) for n in range(1, 1101)}
    refs = _grouped_reference_forward(signals, update)
    ref_backs = _grouped_reference_inverse(refs)
    for n, q in signals.items():
        nat = L.forward(q, update=update, backend="native")
        diff = max_diff(nat, refs[n])
        assert diff <= TOL, f"n={n}: forward differs by {diff:.3g}"
        back = L.inverse(nat, backend="native")
        diff = float(np.max(np.abs(back - ref_backs[n])))
        assert diff <= TOL, f"n={n}: inverse differs by {diff:.3g}"
        diff = float(np.max(np.abs(L.inverse(refs[n], backend="native") - ref_backs[n])))
        assert diff <= TOL, f"n={n}: inverse of the reference decomposition differs by {diff:.3g}"
        assert rotation_error(back, q) <= TOL, f"n={n}: round trip"


@pytest.mark.parametrize("update", UPDATES)
@pytest.mark.parametrize("n", [2, 3, 5, 64, 129, 130, 257, 1000, 1025])
def test_partial_depths(n, update):
    q = rough_signal(n, seed=3, batch=(3,))
    for levels in sorted({0, 1, min(2, L.max_levels(n)), L.max_levels(n) - 1, L.max_levels(n)}):
        nat, back = assert_agree(q, levels, update)
        assert nat.levels == L.forward(q, levels, update, backend="numpy").levels
        assert rotation_error(back, q) <= TOL


@pytest.mark.parametrize("update", UPDATES)
@pytest.mark.parametrize("batch", [(), (1,), (4,), (2, 3), (2, 1, 2)])
def test_batch_shapes(batch, update):
    for n in (1, 2, 7, 100, 513):
        q = np.concatenate([rough_signal(n, seed=1, batch=batch), smooth_signal(n, seed=2, batch=batch)], axis=0) \
            if batch else rough_signal(n, seed=1)
        nat, back = assert_agree(q, None, update)
        assert nat.batch_shape == q.shape[:-2]


def test_empty_batch():
    q = np.zeros((0, 10, 4))
    dec = L.forward(q, backend="native")
    assert dec.coarse.shape == (0, 1, 4) and L.inverse(dec, backend="native").shape == (0, 10, 4)


@pytest.mark.parametrize("update", UPDATES)
def test_non_contiguous_input(update):
    base = rough_signal(401, seed=5, batch=(6,))
    strided = base[::2, ::2]                                   # (3, 201, 4), strided views
    fortran = np.asfortranarray(rough_signal(150, seed=6, batch=(2, 3)))
    swapped = np.swapaxes(rough_signal(7, seed=7, batch=(90,)), 0, 1)  # (7, 90, 4): time not outermost
    for q in (strided, fortran, swapped):
        assert not q.flags.c_contiguous
        assert_agree(q, None, update)
        assert_agree(q, 2, update)
    listed = rough_signal(33, seed=8).tolist()                 # not an array at all
    assert max_diff(L.forward(listed, backend="native"), L.forward(listed, backend="numpy")) <= TOL


def test_hemisphere_flips_in_input():
    q = smooth_signal(300, seed=9, batch=(2,))
    flips = np.where(np.random.default_rng(0).random((2, 300, 1)) < 0.5, -1.0, 1.0)
    assert_agree(q * flips)
    assert_agree(q * flips, update="symmetric")


def test_not_quite_unit_input():
    """Norms within the accepted tolerance: both paths normalise the same way."""
    q = rough_signal(257, seed=10, batch=(2,))
    q = q * (1 + 5e-7 * np.random.default_rng(1).uniform(-1, 1, q.shape[:-1] + (1,)))
    assert_agree(q)
    assert_agree(q, update="symmetric")


def test_edited_details():
    """Zeroed and thresholded details (what denoising and compression feed the inverse)."""
    q = smooth_signal(512, seed=11, batch=(3,))
    for update in UPDATES:
        dec = L.forward(q, update=update)
        for edited in (dec.zeroed([8]), dec.zeroed([6, 7, 8]),
                       dec.with_details({7: -dec.details[7]})):  # w < 0 details: taken with w >= 0
            ref = L.inverse(edited, backend="numpy")
            assert np.max(np.abs(L.inverse(edited, backend="native") - ref)) <= TOL


@pytest.mark.parametrize("update", UPDATES)
def test_real_recording(update):
    if not SAMPLE.exists():
        pytest.skip(f"{SAMPLE} is not there")
    from mocapflow import io
    q = io.read(SAMPLE).motion.rotations                       # (31 joints, N, 4)
    nat, back = assert_agree(q, None, update)
    assert rotation_error(back, q) <= TOL
    assert_agree(q[:, :300], 3, update)


def test_synthetic_mocap_batch():
    """A clip-like batch (2 clips x 31 joints x 4096 frames), as the benchmark uses."""
    rng = np.random.default_rng(0)
    t = np.linspace(0, 30, 4096)[None, None, :, None]
    angles = rng.uniform(0.2, 1.0, (2, 31, 1, 3)) * np.sin(2 * np.pi * rng.uniform(0.3, 2, (2, 31, 1, 3)) * t)
    q = Q.from_euler(angles, "ZXY")
    nat, back = assert_agree(q)
    assert rotation_error(back, q) <= TOL


@pytest.mark.parametrize("update", UPDATES)
@pytest.mark.parametrize("n", [2047, 2048, 2049, 4097, 6001, 20_000])
def test_long_signals_stream_through_the_steps(n, update):
    """Beyond the kernel's window (about 2k samples) all steps run together over several
    rounds; the results must not change, at full and partial depth."""
    q = np.concatenate([smooth_signal(n, seed=n, batch=(2,)), rough_signal(n, seed=n, batch=(1,))])
    for levels in (None, 1, 3):
        nat, back = assert_agree(q, levels, update)
        assert rotation_error(back, q) <= TOL


def test_simd_builds_give_the_same_bits():
    """The baseline, AVX2 and AVX-512 builds of the kernel agree bit for bit."""
    import hashlib
    import subprocess
    script = (
        "import hashlib, numpy as np; from mocapflow import _native, quaternion as Q\n"
        "q = np.ascontiguousarray(Q.normalize(np.random.default_rng(0).normal(size=(3, 5000, 4))))\n"
        "p = _native.forward(q, 13, True, 1, 1e-6); b = _native.inverse(p, 13, True, 1, 1e-6)\n"
        "print(_native.simd_level(), hashlib.sha256(p.tobytes() + b.tobytes()).hexdigest())\n")
    seen = {}
    for cap in ("sse2", "avx2", "avx512"):
        env = dict(os.environ, MOCAPFLOW_SIMD=cap)
        level, digest = subprocess.run([sys.executable, "-c", script], env=env, check=True,
                                       capture_output=True, text=True).stdout.split()
        seen[level] = digest
    assert "sse2" in seen and len(set(seen.values())) == 1, seen
    assert hashlib.sha256(b"").hexdigest() not in seen.values()


def test_a_bad_sample_far_into_a_long_signal_is_found():
    q = smooth_signal(10_000, seed=20, batch=(3,))
    bad = q.copy()
    bad[2, 9_000] *= 1.01
    with pytest.raises(ParameterError, match=r"\(2, 9000\)"):
        L.forward(bad)
    dec = L.forward(q)
    dec.details[13][1, 4_000, 0] = np.nan                       # the finest level, deep inside
    with pytest.raises(ParameterError, match=r"details\[13\]"):
        L.inverse(dec)
    assert _native.forward(np.ascontiguousarray(bad), 3, False, 0, 1e-6) is None
    assert _native.forward(np.ascontiguousarray(bad), 3, False, 0) is not None   # tol = inf: NaN only


def test_round_trip_long_signal():
    q = rough_signal(100_003, seed=12)
    for update in UPDATES:
        assert rotation_error(L.inverse(L.forward(q, update=update)), q) <= TOL


def test_default_backend_is_native():
    q = rough_signal(64, seed=13)
    assert max_diff(L.forward(q), L.forward(q, backend="native")) == 0.0
    assert "native" in L.BACKENDS and "numpy" in L.BACKENDS and "auto" in L.BACKENDS


def test_thread_counts_give_identical_results(monkeypatch):
    q = rough_signal(1000, seed=14, batch=(17,))
    results = []
    for threads in ("1", "2", "0", "3", "2"):
        monkeypatch.setenv("MOCAPFLOW_THREADS", threads)
        dec = L.forward(q, update="symmetric")
        results.append((dec, L.inverse(dec)))
    for dec, back in results[1:]:
        assert max_diff(dec, results[0][0]) == 0.0
        assert np.array_equal(back, results[0][1])


# ---------------------------------------------------------------- the GIL
def test_kernel_releases_the_gil(monkeypatch):
    """A Python thread keeps counting while the kernel (one thread) works on a big batch.

    With the GIL held, the counter would advance only at the edges of the call (at most
    a few switch intervals of 0.1 ms, a tiny fraction of the call); released, it runs for most of the call."""
    monkeypatch.setenv("MOCAPFLOW_THREADS", "1")
    q = np.ascontiguousarray(rough_signal(1 << 16, seed=15, batch=(8,)))
    flat = q.reshape(-1, 1 << 16, 4)
    count = [0]
    stop = threading.Event()

    def counter():
        while not stop.is_set():
            count[0] += 1

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    thread = threading.Thread(target=counter, daemon=True)
    try:
        thread.start()
        time.sleep(0.05)
        c0, t0 = count[0], time.perf_counter()
        time.sleep(0.05)
        rate = (count[0] - c0) / (time.perf_counter() - t0)  # increments per second, GIL free
        c1, t1 = count[0], time.perf_counter()
        packed = _native.forward(flat, L.max_levels(1 << 16), False, 1)
        _native.inverse(packed, L.max_levels(1 << 16), False, 1)
        during, elapsed = count[0] - c1, time.perf_counter() - t1
    finally:
        stop.set()
        thread.join()
        sys.setswitchinterval(old)
    assert elapsed > 0.02, "the batch is too small to tell"
    assert during > 0.1 * rate * elapsed, (during, rate * elapsed)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("backend", ["auto", "native", "numpy"])
def test_bad_input_raises(backend):
    good = rough_signal(16, seed=16)
    bad_norm = good.copy()
    bad_norm[3] *= 2
    with_nan = good.copy()
    with_nan[5, 1] = np.nan
    for q in (bad_norm, with_nan, good[:, :3], np.zeros((0, 4)), good[0]):
        with pytest.raises(ParameterError):
            L.forward(q, backend=backend)
    for levels in (-1, 5, 1.5, True):
        with pytest.raises(ParameterError):
            L.forward(good, levels=levels, backend=backend)
    with pytest.raises(ParameterError):
        L.forward(good, update="cdf", backend=backend)
    dec = L.forward(good, backend=backend)
    with pytest.raises(ParameterError):
        L.inverse(dec.with_details({3: with_nan[:8]}), backend=backend)
    from dataclasses import replace
    with pytest.raises(ParameterError):
        L.inverse(replace(dec, length=17), backend=backend)
    with pytest.raises(ParameterError):
        L.inverse(replace(dec, details={3: dec.details[3][:5]}), backend=backend)
    with pytest.raises(ParameterError):
        L.inverse(replace(dec, update="cdf"), backend=backend)
    with pytest.raises(ParameterError):
        L.inverse(good, backend=backend)


def test_bad_value_written_into_a_kernel_decomposition():
    """The inverse's one-pass check of the kernel's packed array still names the level."""
    dec = L.forward(rough_signal(64, seed=17, batch=(2,)))
    dec.details[4][1, 3, 2] = np.nan                           # a view into the packed array
    with pytest.raises(ParameterError, match=r"details\[4\]"):
        L.inverse(dec)
    dec = L.forward(rough_signal(64, seed=17, batch=(2,)))
    dec.coarse[0, 0] *= 2
    with pytest.raises(ParameterError, match="coarse"):
        L.inverse(dec)


def test_copies_of_a_kernel_decomposition_are_independent():
    """A pickled or deep-copied decomposition owns its arrays: edits to it are what its
    inverse sees, and the original is untouched."""
    import copy
    import pickle
    q = smooth_signal(300, seed=25, batch=(2,))
    dec = L.forward(q)
    for other in (pickle.loads(pickle.dumps(dec)), copy.deepcopy(dec)):
        assert other._packed is None
        other.details[8][...] = [1.0, 0.0, 0.0, 0.0]        # zero the finest level in place
        assert np.max(np.abs(L.inverse(other) - L.inverse(other, backend="numpy"))) <= TOL
        assert rotation_error(L.inverse(other), q) > 1e-6
    assert rotation_error(L.inverse(dec), q) <= TOL
    assert copy.copy(dec)._packed is None
    assert len(pickle.dumps(dec)) < 1.3 * q.nbytes            # the data once, not twice


def test_bad_backend_and_threads(monkeypatch):
    q = rough_signal(8)
    with pytest.raises(ParameterError):
        L.forward(q, backend="rust")
    with pytest.raises(ParameterError):
        L.inverse(L.forward(q), backend="fortran")
    monkeypatch.setenv("MOCAPFLOW_THREADS", "many")
    with pytest.raises(ParameterError):
        L.forward(q)


def test_kernel_checks_its_own_arguments():
    with pytest.raises(ValueError):
        _native.forward(np.zeros((2, 8, 3)), 1)
    with pytest.raises(ValueError):
        _native.forward(np.zeros((2, 8, 4)), 4)            # 8 samples allow 3 steps
    with pytest.raises((ValueError, TypeError)):
        _native.inverse(np.zeros((8, 4)), 1)
    with pytest.raises((ValueError, TypeError)):
        _native.forward(np.zeros((2, 8, 4), dtype=np.float32), 1)


# ---------------------------------------------------------------- interpolation between samples
@pytest.mark.parametrize("n", [1, 2, 3, 7, 128, 129, 300, 5000])
def test_control_points_agree(n):
    for q in (smooth_signal(n, seed=n, batch=(2,)), rough_signal(n, seed=n + 1, batch=(3, 2))):
        q = Q.make_continuous(q)
        nat = Q.control_points(q, backend="native")
        ref = Q.control_points(q, backend="numpy")
        assert nat.shape == ref.shape == q.shape
        assert np.max(np.abs(nat - ref)) <= TOL


@pytest.mark.parametrize("controls", [False, True])
def test_interpolate_agrees(controls):
    rng = np.random.default_rng(21)
    for values in (Q.make_continuous(smooth_signal(500, seed=22)), Q.make_continuous(rough_signal(500, seed=23))):
        s = Q.control_points(values, backend="numpy") if controls else None
        i = rng.integers(0, 499, 4000)
        t = np.concatenate([rng.uniform(0, 1, 3996), [0.0, 1.0, 1e-12, 1 - 1e-12]])
        nat = Q.interpolate(values, i, t, s, backend="native")
        ref = Q.interpolate(values, i, t, s, backend="numpy")
        assert nat.shape == (4000, 4)
        assert np.max(np.abs(nat - ref)) <= TOL
        assert rotation_error(Q.interpolate(values, i[:50], np.zeros(50), s), values[i[:50]]) <= TOL
        assert rotation_error(Q.interpolate(values, i[:50], np.ones(50), s), values[i[:50] + 1]) <= TOL


def test_interpolate_half_turn_neighbours():
    """Neighbours 180° apart (w = 0 relative rotation) and antipodal copies (shorter arc)."""
    a = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [-1.0, 0, 0, 0]])
    t = np.array([0.25, 0.5, 0.75])
    for i in ([0, 0, 0], [1, 1, 1]):
        i = np.array(i)
        assert np.max(np.abs(Q.interpolate(a, i, t, backend="native")
                             - Q.interpolate(a, i, t, backend="numpy"))) <= TOL


@pytest.mark.parametrize("backend", ["native", "numpy"])
def test_interpolate_bad_input(backend):
    v = smooth_signal(10, seed=24)
    with pytest.raises(ParameterError):
        Q.interpolate(v, np.array([9]), np.array([0.5]), backend=backend)      # no sample 10
    with pytest.raises(ParameterError):
        Q.interpolate(v, np.array([-1]), np.array([0.5]), backend=backend)
    with pytest.raises(ParameterError):
        Q.interpolate(v, np.array([0, 1]), np.array([0.5]), backend=backend)   # lengths differ
    with pytest.raises(ParameterError):
        Q.interpolate(v, np.array([0.5]), np.array([0.5]), backend=backend)    # not an index
    bad = v.copy()
    bad[4] *= 1.1
    with pytest.raises(ParameterError, match="sample 4 "):
        Q.interpolate(bad, np.array([1, 3]), np.array([0.5, 0.5]), backend=backend)
    assert Q.interpolate(bad, np.array([1]), np.array([0.5]), backend=backend).shape == (1, 4)  # 4 unused
    with pytest.raises(ParameterError, match="sample 4"):
        Q.control_points(bad, backend=backend)


@given(st.integers(2, 400), st.integers(0, 2 ** 16), st.sampled_from(["smooth", "rough"]),
       st.booleans(), st.integers(1, 300))
def test_interpolation_agrees_for_any_signal(n, seed, kind, squad, m):
    """Property: kernel and numpy agree on slerp/squad between the samples of any signal,
    at any fractions (ends included), and on its control points."""
    values = (smooth_signal if kind == "smooth" else rough_signal)(n, seed=seed)
    rng = np.random.default_rng(seed)
    i = rng.integers(0, n - 1, m)
    t = np.where(rng.random(m) < 0.1, rng.integers(0, 2, m).astype(float), rng.uniform(0, 1, m))
    s_nat, s_ref = Q.control_points(values, backend="native"), Q.control_points(values, backend="numpy")
    assert np.max(np.abs(s_nat - s_ref)) <= TOL
    s = s_ref if squad else None
    diff = Q.interpolate(values, i, t, s, backend="native") - Q.interpolate(values, i, t, s, backend="numpy")
    assert np.max(np.abs(diff)) <= TOL


@given(st.lists(st.floats(allow_nan=False, width=64), max_size=200),
       st.lists(st.sampled_from([" ", "\t", "\n", "\r\n", "  "]), min_size=1, max_size=5))
def test_parse_numbers_gives_back_the_numbers_written(values, gaps):
    text = "".join(f"{gaps[i % len(gaps)]}{v!r}" for i, v in enumerate(values)) + gaps[0]
    got = _native.parse_numbers(text)
    assert got.dtype == np.float64 and np.array_equal(got, np.array(values, dtype=np.float64))


def test_parse_numbers_gives_none_at_a_glued_or_bad_token():
    assert _native.parse_numbers("1 0.0-7.5 3") is None and _native.parse_numbers("1 2 x") is None
    assert _native.parse_numbers("").shape == (0,)

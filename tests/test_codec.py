"""The error-bounded motion codec: round trips within tolerance, the stream format, corrupt streams."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from mocapflow import io as mio, samples
from mocapflow.io.codec import decode_motion, encode_motion
from mocapflow.io import codec_format as cf
from mocapflow.io.codec import (MAX_ANGLE_STEP, _strides, error_bound_report, max_world_error, read_header,
                                      skeleton_height)
from mocapflow.data.motion import Motion
from mocapflow.data.skeleton import EndSite, Skeleton
from mocapflow.errors import FormatError, ParameterError
from mocapflow.io.bvh import read_bvh, write_bvh


def _motion(name: str) -> Motion:
    return mio.read(str(samples.path(name))).motion


@pytest.fixture(scope="module")
def walk():
    m = _motion("bvh/cmu_12_01_walk.bvh")
    tol = 0.0005 * skeleton_height(m.skeleton)
    return m, tol, encode_motion(m, tolerance=tol)


def _check_skeleton(a: Skeleton, b: Skeleton, tol: float) -> None:
    """``b`` is ``a`` stored: the same joints, orders, channels and end sites, every offset on the decimal
    grid of at most tol / 1000 (within half of it of the original, exactly the original when it is on it)."""
    assert b.names == a.names and np.array_equal(b.parents, a.parents) and b.unit == a.unit
    assert b.orders == a.orders and b.channels == a.channels
    assert [(s.parent, s.name) for s in b.end_sites] == [(s.parent, s.name) for s in a.end_sites]
    e = int(np.floor(np.log10(tol / 1000)))
    for x, y in ((a.offsets, b.offsets), ([s.offset for s in a.end_sites], [s.offset for s in b.end_sites])):
        for u, v in zip(np.asarray(x, float).reshape(-1), np.asarray(y, float).reshape(-1)):
            assert abs(u - v) <= 0.5 * 10.0 ** e * (1 + 1e-6)
            if float(f"{round(u * 10.0 ** -e)}e{e}") == u:   # on the grid: kept exactly
                assert v == u


def _check_round_trip(m: Motion, tol: float, data: bytes) -> Motion:
    d = decode_motion(data)
    err = max_world_error(m, d)
    assert err <= tol
    h = read_header(data)
    # the tolerance to 7 digits, rounded down (the bound the stream was coded for); the error to 3, rounded up
    assert tol * (1 - 1e-6) <= h["tolerance"] <= tol and err <= h["max_error"] <= min(err * 1.01, h["tolerance"])
    _check_skeleton(m.skeleton, d.skeleton, tol)
    assert (d.rate, d.start, d.n_frames, d.up_axis, d.name) == (m.rate, m.start, m.n_frames, m.up_axis, m.name)
    assert sorted(d.translations) == sorted(m.translations)
    return d


def test_walk_round_trip_within_tolerance(walk):
    m, tol, data = walk
    d = _check_round_trip(m, tol, data)
    assert data[:4] == b"MFMC" and data[4] == cf.VERSION
    raw = m.n_frames * (16 * m.n_joints + 12)
    assert len(data) < raw / 8  # far smaller than float32 quaternions
    # the bound holds on every frame of every joint and end site, and it is used (not a loose worst case)
    pa, pb = m.world_positions(), d.world_positions()
    assert np.linalg.norm(pa - pb, axis=-1).max() <= tol
    assert np.linalg.norm(m.end_site_positions() - d.end_site_positions(), axis=-1).max() <= tol
    assert max_world_error(m, d) > 0.5 * tol


def test_walk_beside_acl(walk):
    """CMU 12_01 against ACL's buffers measured at the same bound (../shared/docs/measurements.md: 263.7
    B/joint·s at 120 Hz, 82.4 at 30 Hz over 131 frames): more than 2.7 x smaller at 120 Hz, 2 x at 30 Hz."""
    m, tol, data = walk
    assert 263.7 * 31 * m.n_frames / m.rate / len(data) > 2.7
    m30 = m.resample(30.0)
    d30 = encode_motion(m30, tolerance=tol)
    assert m30.n_frames == 131 and max_world_error(m30, decode_motion(d30)) <= tol
    assert 82.4 * 31 * 131 / 30.0 / len(d30) > 2.0


def test_compensation_levers_are_bones(walk):
    """Compensated joints are coded towards their world rotation: the hips' lever is its longest bone
    (to the lower back), not the distance to the head, and the local rotations stay within 0.5°."""
    from mocapflow.analysis.distance import distance
    from mocapflow.io.codec import _compensation

    m, tol, data = walk
    comp, lever, limit = _compensation(m, np.asarray(m.rotations), dict(m.translations), tol)
    names = m.skeleton.names
    hips, upleg, toe = names.index("Hips"), names.index("LeftUpLeg"), names.index("LeftToeBase")
    assert not comp[hips] and comp[upleg] and comp[names.index("LowerBack")]
    head = m.end_site_positions()[:, [s.parent for s in m.skeleton.end_sites].index(names.index("Head"))]
    reach = np.linalg.norm(head - m.world_positions()[:, hips], axis=-1).max()
    assert lever[hips] < 0.15 * skeleton_height(m.skeleton) < 0.5 * reach
    assert np.all(limit <= MAX_ANGLE_STEP) and limit[upleg] == MAX_ANGLE_STEP / 2 and lever[toe] > 0
    back = decode_motion(data)
    assert np.nanmax(2 * distance(m.rotations, back.rotations)) <= MAX_ANGLE_STEP


def test_report(walk):
    m, tol, data = walk
    r = error_bound_report(m, data)
    assert r["tolerance"] == pytest.approx(tol, rel=1e-6) and 0 < r["p99"] <= r["max"] <= r["tolerance"] <= tol


@pytest.mark.parametrize("name,share", [("amc/cmu_02_01.amc", 0.0005), ("bvh/cmu_131_02_start_walk_stop.bvh", 0.002)])
def test_bundled_round_trip(name, share):
    m = _motion(name)
    tol = share * skeleton_height(m.skeleton)
    _check_round_trip(m, tol, encode_motion(m, tolerance=tol))


@pytest.mark.parametrize("name", ["bvh/cmu_131_01_start_walk_stop.bvh", "edge/bvh/mocapbank_tabs_zxy_30fps.bvh",
                                  "edge/bvh/pybvh_mixed_rotation_orders.bvh", "edge/bvh/pybvh_rotation_first_root.bvh",
                                  "edge/bvh/pybvh_full_precision_frame_time.bvh"])
def test_shared_round_trip(shared_data, name):
    m = mio.read(str(shared_data / name)).motion.slice_frames(0, 300)
    tol = 0.0005 * skeleton_height(m.skeleton)
    _check_round_trip(m, tol, encode_motion(m, tolerance=tol))


def test_decoded_motion_writes_a_bvh_that_reads_back(walk, tmp_path):
    m, tol, data = walk
    path = tmp_path / "walk.bvh"
    write_bvh(decode_motion(data), path)
    back = read_bvh(path).motion
    assert back.skeleton.names == m.skeleton.names and back.n_frames == m.n_frames
    assert back.rate == pytest.approx(m.rate)
    assert max_world_error(m, back) <= tol * (1 + 1e-6)


def test_offsets_are_kept_on_a_decimal_grid(walk):
    """A BVH's offsets (a few decimals) come back exactly; an ASF's (direction times length, 12-17 digits)
    on the decimal grid of tol / 1000 (1e-5 here), which the header writes in at most 4 bytes, not 9."""
    m, tol, data = walk
    assert np.array_equal(decode_motion(data).skeleton.offsets, m.skeleton.offsets)
    amc = _motion("amc/cmu_02_01.amc")
    tol = 0.0005 * skeleton_height(amc.skeleton)
    stored = decode_motion(encode_motion(amc.slice_frames(0, 20), tolerance=tol)).skeleton
    assert not np.array_equal(stored.offsets, amc.skeleton.offsets)
    assert np.abs(stored.offsets - amc.skeleton.offsets).max() <= 0.5e-5 * (1 + 1e-6) < tol / 2000
    assert max(len(cf._real_bytes(float(v))) for v in stored.offsets.reshape(-1)) <= 4
    assert max(len(cf._real_bytes(float(v))) for v in amc.skeleton.offsets.reshape(-1)) == 9


def test_amc_decoded_writes_bvh(tmp_path):
    m = _motion("amc/cmu_02_01.amc")
    tol = 0.001 * skeleton_height(m.skeleton)
    path = tmp_path / "amc.bvh"
    write_bvh(decode_motion(encode_motion(m, tolerance=tol)), path)
    assert max_world_error(m, read_bvh(path).motion) <= tol * (1 + 1e-6)


def test_looser_tolerance_gives_fewer_bytes(walk):
    m, tol = walk[0].slice_frames(100, 250), walk[1]
    tight, loose = encode_motion(m, tolerance=tol), encode_motion(m, tolerance=10 * tol)
    assert len(loose) < 0.85 * len(tight)  # 0.81: at 10 x the tolerance the 0.5° local bound sets most steps
    assert max_world_error(m, decode_motion(loose)) <= 10 * tol


def test_worst_case_split_alone_is_within_tolerance(walk):
    m, tol, data = walk
    plain = encode_motion(m, tolerance=tol, search=False)
    err = max_world_error(m, decode_motion(plain))
    assert err <= tol and len(plain) > len(data)


def test_strides_cover_every_sample_once():
    for n in range(1, 70):
        idx = [0] + [i for s in _strides(n) for i in range(s // 2, n, s)]
        assert sorted(idx) == list(range(n))


@given(st.integers(0, 2 ** 32 - 1), st.floats(1e-4, 1e-2), st.floats(0.0, 2.0))
@settings(max_examples=40, deadline=None)
def test_error_feedback_never_moves_a_point_farther(seed, step, aim_share):
    """The error feedback keeps the nearest grid point where it leaves the points within the aim, else
    takes a neighbour (each component rounded down or up, own error within the joint's limit) that
    brings them nearer; never one that leaves them farther."""
    from mocapflow.data.channel import _rotate
    from mocapflow.io.codec import _exp, _feedback, _kids, _log, _mul, _conj, _positive_w
    from mocapflow.quaternion import from_rotvec

    rng = np.random.default_rng(seed)
    f, offset = 50, np.array([0.0, 10.0, 2.0])
    sk = Skeleton(["a"], [-1], np.zeros((1, 3)), end_sites=[EndSite(0, tuple(offset), "tip")])
    q = from_rotvec(rng.normal(0, 1, (1, f, 3)))                    # the rotation to code
    p = _mul(from_rotvec(rng.normal(0, 3 * step, (1, f, 3))), q)   # its prediction, a few steps off
    points = np.concatenate([np.zeros((1, f, 3)), _rotate(q, offset)[:, :, :]])
    groups = [(np.array([0]), np.array([-1]), np.array([False]))]
    kids = _kids(sk, groups, [], points)[0]
    r = 2.0 * _log(_positive_w(_mul(q, _conj(p)))) / step
    tol = step * 10.0
    aim, limit = aim_share * tol, np.array([step * 1.2])
    k = _feedback(r, np.full((1, 1, 1), step), limit, p, np.broadcast_to([1.0, 0, 0, 0], (1, f, 4)),
                  np.zeros((1, f, 3)), kids, np.zeros((0, f, 3)), slice(None), aim)

    def err(v):
        return np.linalg.norm(_rotate(_mul(_exp(v * step / 2.0), p), offset) - points[1:], axis=-1)[0]

    near = np.rint(r)
    changed = np.any(k != near, axis=-1)[0]
    assert np.all(np.abs(k - r) < 1.0)                              # a corner of the residual's cell
    assert np.all(err(k) <= err(near) + 1e-12)
    assert not changed[err(near) <= aim].any()
    own = np.linalg.norm(k - r, axis=-1)[0] * step
    assert np.all(own[changed] * 1.05 <= limit[0])


# ---------------------------------------------------------------- random motions
def _chain_skeleton(parents: list[int], offsets, sites: bool) -> Skeleton:
    j = len(parents)
    leaves = [i for i in range(j) if i not in parents[1:] or all(p != i for p in parents)]
    end_sites = [EndSite(i, (0.0, 1.0, 0.5), f"e{i}") for i in leaves] if sites else []
    return Skeleton([f"j{i}" for i in range(j)], parents, offsets, orders=["ZXY"] * j, end_sites=end_sites)


@st.composite
def motions(draw):
    j = draw(st.integers(1, 6))
    parents = [-1] + [draw(st.integers(-1, i - 1)) for i in range(1, j)]  # -1: several roots
    offsets = np.array(draw(st.lists(st.lists(st.floats(-20, 20), min_size=3, max_size=3), min_size=j, max_size=j)))
    n = draw(st.integers(0, 40))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    smooth = draw(st.booleans())
    if smooth:  # a random walk of rotation vectors: mocap-like
        v = np.cumsum(rng.normal(0, 0.05, (j, n, 3)), axis=1) + rng.normal(0, 1, (j, 1, 3))
    else:       # anything, including 180-degree flips between frames
        v = rng.normal(0, 2, (j, n, 3))
    from mocapflow.quaternion import from_rotvec

    rot = from_rotvec(v) if n else np.zeros((j, 0, 4))
    if draw(st.booleans()) and n:
        rot = -rot  # the other hemisphere: the same rotations
    trans = {0: np.cumsum(rng.normal(0, 1, (n, 3)), axis=0) * draw(st.sampled_from([0.0, 1.0, 100.0]))}
    if draw(st.booleans()):
        trans = {}  # a root that stays at its offset
    if j > 1 and draw(st.booleans()):
        trans[j - 1] = rng.normal(0, 1, (n, 3))
    sk = _chain_skeleton(parents, offsets, draw(st.booleans()))
    return Motion(sk, rot, draw(st.sampled_from([24.0, 30.0, 120.0, 59.94])), start=draw(st.floats(-5, 5)),
                  translations=trans, name="random")


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(m=motions(), share=st.sampled_from([1e-5, 1e-3, 0.05]))
def test_random_motions_round_trip_within_tolerance(m, share):
    height = skeleton_height(m.skeleton)
    tol = share * max(height, 1.0)
    data = encode_motion(m, tolerance=tol)
    d = decode_motion(data)
    assert max_world_error(m, d) <= tol
    assert d.n_frames == m.n_frames
    _check_skeleton(m.skeleton, d.skeleton, tol)
    # a joint whose rotation moves no point still stays within the angle cap
    if m.n_frames:
        from mocapflow.analysis.distance import distance

        assert np.max(2 * distance(m.rotations, d.rotations)) <= MAX_ANGLE_STEP * 1.0001


def test_gaps_come_back_as_gaps():
    m = _motion("bvh/cmu_12_01_walk.bvh").slice_frames(0, 100)
    m.rotations[3, 10:20] = np.nan
    m.rotations[0, 0] = np.nan
    m.translations[0][50:55] = np.nan
    tol = 0.001 * skeleton_height(m.skeleton)
    d = decode_motion(encode_motion(m, tolerance=tol))
    assert np.array_equal(np.isnan(d.rotations), np.isnan(m.rotations))
    assert np.array_equal(np.isnan(d.translations[0]), np.isnan(m.translations[0]))
    assert max_world_error(m, d) <= tol


def test_static_and_empty_motions():
    m = _motion("bvh/cmu_12_01_walk.bvh")
    still = Motion(m.skeleton, np.repeat(m.rotations[:, 5:6], 30, axis=1), m.rate,
                   translations={0: np.repeat(m.translations[0][5:6], 30, axis=0)})
    data = encode_motion(still, tolerance=0.01)
    assert max_world_error(still, decode_motion(data)) <= 0.01
    assert len(data) < 1500  # the skeleton is most of it
    empty = m.slice_frames(0, 0)
    d = decode_motion(encode_motion(empty, tolerance=0.01))
    assert d.n_frames == 0 and d.skeleton == m.skeleton


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), float("inf"), True, "1", None])
def test_bad_tolerance(walk, bad):
    with pytest.raises(ParameterError, match="tolerance"):
        encode_motion(walk[0], tolerance=bad)


def test_bad_motion():
    m = _motion("bvh/cmu_12_01_walk.bvh").slice_frames(0, 10)
    with pytest.raises(ParameterError, match="Motion"):
        encode_motion(m.rotations, tolerance=1.0)
    m.rotations[2, 3] *= 2.0
    with pytest.raises(ParameterError, match="unit"):
        encode_motion(m, tolerance=1.0)


# ---------------------------------------------------------------- stream format and corruption
@given(st.lists(st.integers(-2 ** 62 + 1, 2 ** 62 - 1), max_size=300))
@settings(max_examples=60, deadline=None)
def test_varints_round_trip(values):
    v = np.array(values, dtype=np.int64)
    assert np.array_equal(cf.varint_zigzag(cf.zigzag_varint(v), len(values)), v)


@given(st.integers(0, 5), st.integers(0, 40), st.integers(0, 2 ** 32 - 1), st.floats(0, 1))
@settings(max_examples=60, deadline=None)
def test_value_streams_round_trip(tracks, n, seed, zeros):
    rng = np.random.default_rng(seed)
    v = rng.integers(-300, 300, (tracks, 3, n)) * (rng.random((tracks, 1, n)) > zeros)
    assert np.array_equal(cf.decode_values(cf.encode_values(v), tracks, n), v)


def test_prefix_layout(walk):
    m, _, data = walk
    magic, version, crc = struct.unpack_from("<4sBI", data)
    assert (magic, version) == (b"MFMC", 3) and crc == zlib.crc32(data[9:])
    header = read_header(data)
    assert header["codec"] == "mocapflow-motion" and header["n_frames"] == 524 and header["version"] == 3
    assert header["skeleton"]["names"][0] == "Hips" and header["height"] == skeleton_height(m.skeleton)


def test_binary_header_is_compact(walk):
    """The binary header (names, offsets, channels, steps) costs well under version 1's DEFLATE JSON."""
    import json
    import lzma

    m, tol, data = walk
    header, values = cf.unpack(data, lambda h: (len(h["skeleton"]["names"]) + len(h["translations"]),
                                                h["n_frames"]))
    binary = len(lzma.compress(cf.header_bytes(header), format=lzma.FORMAT_RAW, filters=cf._FILTERS_V2))
    text = len(zlib.compress(json.dumps(header).encode(), 9))
    assert binary < 0.65 * text


@pytest.mark.parametrize("name,acl", [("edge/bvh/pybvh_full_precision_frame_time.bvh", 242),
                                      ("edge/bvh/pybvh_rotation_first_root.bvh", 259)])
def test_short_clips_are_no_larger_than_acl(shared_data, name, acl):
    """The 3- and 4-frame fixtures take fewer bytes than ACL's measured buffers (../shared/docs/measurements.md:
    967.0 B/joint·s x 2 joints x 3/24 s, 517.2 x 4 x 4/25 s) at the same 0.05 % bound."""
    clip = mio.read(str(shared_data / name)).motion
    tol = 0.0005 * skeleton_height(clip.skeleton)
    data = encode_motion(clip, tolerance=tol)
    assert len(data) <= acl and max_world_error(clip, decode_motion(data)) <= tol


@pytest.mark.parametrize("value", [0.0, 2.40183, -1.59283, 120.00048000192001, 1e-300, 5e-324, 1.7976931348623157e308,
                                   0.1 + 0.2, -0.0, 1e22, 123456789012345678.0])
def test_header_reals_are_exact(value):
    r = cf._Reader(cf._real_bytes(value))
    back = r.real()
    assert back == value and str(back) == str(value) and r.pos == len(r.data)


@pytest.fixture(scope="module")
def small():
    m = _motion("bvh/cmu_12_01_walk.bvh").slice_frames(0, 40)
    return m, encode_motion(m, tolerance=0.05)


def test_every_truncation_is_a_format_error(small):
    data = small[1]
    for cut in range(len(data)):
        with pytest.raises(FormatError):
            decode_motion(data[:cut])
    with pytest.raises(FormatError, match="trailing"):
        decode_motion(data + b"\0")


def test_every_bit_flip_is_a_format_error(small):
    data = bytearray(small[1])
    for i in range(len(data)):
        for bit in (0, 7):
            bad = bytearray(data)
            bad[i] ^= 1 << bit
            with pytest.raises(FormatError):
                decode_motion(bytes(bad))


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_fuzzed_streams_never_crash_nor_decode_silently(small, data):
    m, stream = small
    buf = bytearray(stream)
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(buf) - 1))
        buf[i] = data.draw(st.integers(0, 255))
    if data.draw(st.booleans()):
        buf = buf[:data.draw(st.integers(0, len(buf)))]
    if bytes(buf) == stream:
        assert max_world_error(m, decode_motion(bytes(buf))) <= 0.05
        return
    with pytest.raises(FormatError):
        decode_motion(bytes(buf))


def _repack(stream: bytes, edit) -> bytes:
    """A stream whose header was edited and whose checksum was recomputed (a forged, 'valid' stream)."""
    header, values = cf.unpack(stream, lambda h: (len(h["skeleton"]["names"]) + len(h["translations"]),
                                                  h["n_frames"]))
    edit(header)
    return cf.pack(header, values)


@pytest.mark.parametrize("edit", [
    lambda h: h.update(n_frames=h["n_frames"] + 1),
    lambda h: h.update(n_frames=10 ** 12),
    lambda h: h.update(translations=[0, 0]),
    lambda h: h.update(translations=[]),
    lambda h: h["steps"].update(rotation=h["steps"]["rotation"][:-1]),
    lambda h: h["skeleton"]["parents"].__setitem__(3, 3),
    lambda h: h["skeleton"]["parents"].__setitem__(3, -2),
    lambda h: h["skeleton"]["end_sites"][0].__setitem__(0, 40),
    lambda h: h.update(gaps={"rotation": [[0, 30, 99]]}),
    lambda h: h.update(rate=0.0),     # (a negative rate is a frame time in version 3)
    lambda h: h.update(rate=float("inf")),
])
def test_forged_headers_are_format_errors(small, edit):
    with pytest.raises(FormatError):
        decode_motion(_repack(small[1], edit))


def _forge2(header: bytes, raw: bytes, version: int = cf.VERSION) -> bytes:
    """A version-2 or -3 stream of the given binary header and integer stream bytes, checksummed as the
    encoder does."""
    import lzma

    body = lzma.compress(header + raw, format=lzma.FORMAT_RAW, filters=cf._FILTERS_V2)
    return struct.pack("<4sBI", b"MFMC", version, zlib.crc32(body)) + body


def test_forged_binary_headers_are_format_errors(small):
    """Bytes the binary header cannot hold: an order or up-axis code out of range, a channel code, a name that
    is not UTF-8, a cut real, a header that ends early, counts beyond the header, a body that does not end."""
    import lzma

    header, values = cf.unpack(small[1], lambda h: (len(h["skeleton"]["names"]) + len(h["translations"]),
                                                    h["n_frames"]))
    hb, raw = cf.header_bytes(header), cf.encode_values(values)
    assert decode_motion(_forge2(hb, raw)).n_frames == 40
    name = len(cf._text(header["name"]))
    at = name + len(cf._rate_bytes(header["rate"])) + len(cf._real_bytes(header["start"]))
    cases = {"up axis code": hb[:at] + b"\x07" + hb[at + 1:],
             "ends early": hb[:-3],
             "not UTF-8": cf._uvarint(2) + b"\xff\xfe" + hb[name:],
             "real number": hb[:name] + b"\x3f" + hb[name + 1:],
             "longer than 64 bits": b"\xff" * 11 + hb}
    for why, bad in cases.items():
        with pytest.raises(FormatError, match=why) as info:
            decode_motion(_forge2(bad, b"" if why == "ends early" else raw))
        assert info.value.offset == cf.PREFIX.size
    with pytest.raises(FormatError):
        decode_motion(_forge2(hb, raw[:-2]))
    body = lzma.compress(hb + raw, format=lzma.FORMAT_RAW, filters=cf._FILTERS_V2)[:-4]
    with pytest.raises(FormatError, match="does not end|corrupt"):
        decode_motion(struct.pack("<4sBI", b"MFMC", cf.VERSION, zlib.crc32(body)) + body)


def test_version_1_streams_still_decode(small):
    """A stream of format version 1 (DEFLATE JSON header, separate payload) reads as before."""
    import json

    m, stream = small
    header, values = cf.unpack(stream, lambda h: (len(h["skeleton"]["names"]) + len(h["translations"]),
                                                  h["n_frames"]))
    header.pop("version")
    header["height"] = skeleton_height(m.skeleton)
    old = _forge(json.dumps(header).encode(), cf.encode_values(values))
    h = read_header(old)
    assert h["version"] == 1 and h["height"] == header["height"]
    back, new = decode_motion(old), decode_motion(stream)
    assert np.array_equal(back.rotations, new.rotations) and max_world_error(m, back) <= 0.05


def test_version_2_streams_still_decode(small):
    """A stream of format version 2 (every name and channel as text) reads as the version-3 one does."""
    m, stream = small
    header, values = cf.unpack(stream, lambda h: (len(h["skeleton"]["names"]) + len(h["translations"]),
                                                  h["n_frames"]))
    header.pop("version")
    v2, v3 = cf.header_bytes(header, 2), cf.header_bytes(header, 3)
    assert len(v3) < len(v2) - 150  # 31 well-known names, standard channels
    old = _forge2(v2, cf.encode_values(values), 2)
    assert read_header(old)["version"] == 2 and read_header(old)["skeleton"] == header["skeleton"]
    back, new = decode_motion(old), decode_motion(stream)
    assert np.array_equal(back.rotations, new.rotations) and back.skeleton.channels == new.skeleton.channels


def test_the_name_table_is_fixed():
    """The well-known names are part of the format: appended to, never changed (a digest of the table)."""
    import hashlib

    from mocapflow.io.codec_names import INDEX, NAMES

    assert len(NAMES) == len(set(NAMES)) == len(INDEX) and NAMES[0] == "Hips"
    assert hashlib.sha256("\n".join(NAMES).encode()).hexdigest()[:16] == "2c9b3fd8033cc93f"


@given(st.lists(st.text(alphabet="ab:Hips\u00e9", max_size=12), min_size=1, max_size=8, unique=True),
       st.booleans())
@settings(max_examples=60, deadline=None)
def test_names_round_trip_in_a_version_3_header(names, standard):
    """Any joint and end-site names (namespaces, table names, empty, non-ASCII) come back from a version-3
    header; a namespace is written once for a run of names that share it."""
    j = len(names)
    sk = {"names": names, "parents": [-1] + list(range(j - 1)), "offsets": [[0.0, 1.0, 0.0]] * j,
          "orders": ["ZXY"] * j, "channels": [["Zrotation", "Xrotation", "Yrotation"] if standard else ["Xrotation"]] * j,
          "end_sites": [[j - 1, [0.0, 0.5, 0.0], names[0]]], "unit": ""}
    h = {"codec": cf.CODEC_NAME, "grid": cf.GRID, "name": "x", "rate": 30.0, "start": 0.0, "up_axis": None,
         "n_frames": 0, "tolerance": 0.1, "max_error": 0.0, "skeleton": sk, "translations": [],
         "steps": {"rotation": [0] * j, "translation": []}, "gaps": {"rotation": [], "translation": []}}
    back, size = cf.parse_header(cf.header_bytes(h))
    assert back["skeleton"] == sk and size == len(cf.header_bytes(h))


@given(st.floats(min_value=1e-300, max_value=1e300, allow_nan=False, allow_infinity=False))
@settings(max_examples=200, deadline=None)
def test_a_version_3_rate_is_exact(rate):
    """The rate comes back bit for bit, whether written as itself or as its (shorter) frame time."""
    r = cf._Reader(cf._rate_bytes(rate))
    v = r.real()
    assert (1.0 / -v if v < 0 else v) == rate and r.pos == len(r.data)
    assert len(cf._rate_bytes(rate)) <= len(cf._real_bytes(rate))


def test_a_frame_time_is_shorter_than_its_rate():
    assert len(cf._rate_bytes(1 / 0.0083333)) == 4 < len(cf._real_bytes(1 / 0.0083333)) == 9
    assert len(cf._rate_bytes(120.0)) == 2


@given(st.floats(min_value=1e-290, max_value=1e300, allow_nan=False, allow_infinity=False))
@settings(max_examples=200, deadline=None)
def test_the_recorded_tolerance_is_at_most_a_millionth_tighter(tol):
    """The tolerance a stream is coded for: the one asked for, or it rounded down to 7 significant digits."""
    from mocapflow.io.codec import _recorded_tolerance

    t = _recorded_tolerance(tol)
    assert tol * (1 - 1e-6) <= t <= tol and float(f"{t:.7g}") == t
    assert t == tol or len(cf._real_bytes(t)) <= 5 or not 1e-9 < tol < 1e9   # short decimals: exponents -16..14


def test_mixamo_names_cost_two_bytes_each():
    """``mixamorig:LeftHandIndex1`` is the namespace (once) and a table index: 2 bytes, not 25."""
    names = ["mixamorig:Hips", "mixamorig:Spine", "mixamorig:LeftHandIndex1", "Other:Hips", "plain"]
    coder = cf._Names()
    sizes = [len(coder.write(n)) for n in names]
    assert sizes == [1 + 10 + 1, 2, 2, 1 + 6 + 1, 1 + 1 + 5]
    writer = cf._Names()
    r = cf._Reader(b"".join(writer.write(n) for n in names))
    reader = cf._Names()
    assert [reader.read(r) for _ in names] == names and r.pos == len(r.data)


def test_a_name_code_outside_the_table_is_a_format_error(small):
    header, values = cf.unpack(small[1], lambda h: (len(h["skeleton"]["names"]) + len(h["translations"]),
                                                    h["n_frames"]))
    hb = cf.header_bytes(header)
    at = len(cf._text(header["name"])) + len(cf._rate_bytes(header["rate"])) + len(cf._real_bytes(header["start"])) + 1 \
        + len(cf._uvarint(header["n_frames"])) + sum(len(cf._real_bytes(header[k])) for k in ("tolerance", "max_error")) \
        + len(cf._text(header["skeleton"]["unit"])) + len(cf._uvarint(31))
    assert hb[at:at + 2] == cf._Names().write("Hips") == b"\x00\x01"   # the first joint: namespace kept, index 0
    bad = hb[:at + 1] + cf._uvarint(2 * 5000 + 1) + hb[at + 2:]
    with pytest.raises(FormatError, match="not in the table"):
        decode_motion(_forge2(bad, cf.encode_values(values)))


def _forged_text(stream: bytes, edit) -> bytes:
    """A version-1 stream whose header JSON was edited (NaN allowed, as a forger would write it), CRC recomputed."""
    import json

    header, values = cf.unpack(stream, lambda h: (len(h["skeleton"]["names"]) + len(h["translations"]),
                                                  h["n_frames"]))
    header.pop("version")
    header["height"] = 25.0
    edit(header)
    return _forge(json.dumps(header).encode(), cf.encode_values(values))


@pytest.mark.parametrize("edit,field", [
    (lambda h: h.update(rate=0), "rate"),
    (lambda h: h.update(rate=1e-310), "rate"),
    (lambda h: h.update(start=float("inf")), "start"),
    (lambda h: h["skeleton"]["offsets"][3].__setitem__(1, float("nan")), r"skeleton.offsets\[3\]\[1\]"),
    (lambda h: h["skeleton"]["end_sites"][0].__setitem__(1, [0.0, float("nan"), 1.0]), "end_sites"),
    (lambda h: h["skeleton"]["end_sites"][0].__setitem__(0, 9999), r"end_sites\[0\] parent joint"),
    (lambda h: h["steps"]["rotation"].__setitem__(0, 10 ** 6), r"steps.rotation\[0\]"),
    (lambda h: h["steps"]["rotation"].__setitem__(0, 2.5), r"steps.rotation\[0\]"),
    (lambda h: h.update(tolerance=0), "tolerance"),
    (lambda h: h.update(max_error=float("nan")), "max_error"),
    (lambda h: h.update(up_axis="w"), "up_axis"),
    (lambda h: h.update(n_frames=True), "n_frames"),
    (lambda h: h.update(gaps={"rotation": [[0.5, 1, 2]]}), "gaps"),
    (lambda h: h["skeleton"]["orders"].__setitem__(1, [0]), r"skeleton.orders\[1\]"),  # found by a header fuzz
])
def test_forged_header_fields_are_located_format_errors(walk, tmp_path, capsys, edit, field):
    """Every field the decoder trusts is checked in one place (codec_format.check_header), named, at byte 17
    of a version-1 stream, for the header alone, for the decoder and for ``mocapflow info`` (one line, exit 2)."""
    from mocapflow.cli import main
    from mocapflow.io.mfc import read_mfc_header

    bad = _forged_text(walk[2], edit)
    for call in (read_header, decode_motion):
        with pytest.raises(FormatError, match=field) as info:
            call(bad)
        assert info.value.offset == cf.PREFIX_V1.size
    path = tmp_path / "forged.mfc"
    path.write_bytes(bad)
    with pytest.raises(FormatError, match="forged.mfc"):
        read_mfc_header(path)
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "forged.mfc" in err[0] and "byte 17" in err[0]


def test_the_walk_header_passes_the_check(walk):
    h = read_header(walk[2])
    cf.check_header(h)
    assert h["rate"] == pytest.approx(120, rel=1e-5) and len(h["skeleton"]["end_sites"]) == 7


def test_not_a_stream():
    for junk in (b"", b"MFMC", b"HIERARCHY\nROOT x", bytes(64)):
        with pytest.raises(FormatError):
            decode_motion(junk)
    with pytest.raises(FormatError, match="bytes"):
        decode_motion("MFMC")


def test_other_version_is_refused(small):
    bad = bytearray(small[1])
    bad[4] = 4
    with pytest.raises(FormatError, match="version 4"):
        decode_motion(bytes(bad))


# ---------------------------------------------------------------- file format, nodes
def test_mfc_file_reads_as_a_recording(walk, tmp_path):
    from mocapflow.io import mfc

    m, tol, data = walk
    path = tmp_path / "walk.mfc"
    path.write_bytes(data)
    meta = mfc.read_mfc_header(path)
    assert meta["format"] == "mfc" and meta["n_frames"] == 524 and meta["tolerance"] == pytest.approx(tol, rel=1e-6)
    assert meta["nbytes"] == len(data) and meta["joints"][0] == "Hips"
    rec = mfc.read_mfc(path)
    assert max_world_error(m, rec.motion) <= tol
    assert [f.name for f in mfc.FORMATS] == ["mfc"] and mfc.FORMATS[0].sniff(data[:4096])
    assert "Tolerance:" in mfc.header_lines(meta)[1]
    path.write_bytes(data[:-1])
    with pytest.raises(FormatError, match="walk.mfc"):
        mfc.read_mfc(path)


def test_nodes(small):
    from mocapflow.nodes.codec import decode, encode

    m, data = small
    out = encode(m, tolerance=0.05)
    assert out.data == data and out.nbytes == len(data) and out.max_error <= 0.05
    share = encode(m, tolerance_share=0.002)
    assert read_header(share.data)["tolerance"] == pytest.approx(0.002 * skeleton_height(m.skeleton))
    assert max_world_error(m, decode(out.data)) <= 0.05
    with pytest.raises(ParameterError):
        encode(m, tolerance=0.0, tolerance_share=0.0)
    assert encode.spec.title == "Encode motion" and decode.spec.title == "Decode motion"


def test_nodes_in_a_graph():
    from mocapflow.flow import Graph, run
    from mocapflow.nodes.sources import synthetic_knee

    g = Graph()
    g.add("mocapflow.synthetic.knee", "knee", {"frames": 64})
    g.add("mocapflow.codec.encode", "enc", {"tolerance": 0.01})
    g.add("mocapflow.codec.decode", "dec")
    g.add("mocapflow.sink.collect", "keep")
    for a, b in [("knee.out", "enc.motion"), ("enc.data", "dec.data"), ("dec.out", "keep.value")]:
        g.connect(a, b)
    result = run(g, executor="inline")
    assert result.status == "finished", result.failures
    back, original = result["keep.result"][0], synthetic_knee(frames=64)
    assert back.n_frames == 64 and max_world_error(original, back) <= 0.01
    from mocapflow.analysis.distance import distance

    assert np.max(2 * distance(original.rotations, back.rotations)) <= MAX_ANGLE_STEP


def _forge(header_text: bytes, raw: bytes) -> bytes:
    """A stream of the given header text and raw integer stream, framed and checksummed as the encoder does."""
    import lzma

    comp = zlib.compressobj(9, zlib.DEFLATED, -15)
    hbytes = comp.compress(header_text) + comp.flush()
    payload = lzma.compress(raw, format=lzma.FORMAT_RAW, filters=cf._FILTERS)
    crc = zlib.crc32(payload, zlib.crc32(hbytes))
    return struct.pack("<4sBIII", b"MFMC", 1, len(hbytes), len(payload), crc) + hbytes + payload


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_forged_bodies_with_a_valid_checksum_never_crash(small, data):
    """Past the checksum (a forged stream): any header text or integer stream gives a FormatError or a
    motion of the announced shape, never another exception."""
    import json

    stream = small[1]
    header, values = cf.unpack(stream, lambda h: (len(h["skeleton"]["names"]) + len(h["translations"]),
                                                  h["n_frames"]))
    text = bytearray(json.dumps(header).encode())
    raw = bytearray(cf.encode_values(values))
    target = data.draw(st.sampled_from(["header", "raw", "both"]))
    for buf in ([text] if target == "header" else [raw] if target == "raw" else [text, raw]):
        for _ in range(data.draw(st.integers(1, 3))):
            i = data.draw(st.integers(0, len(buf) - 1))
            buf[i] = data.draw(st.integers(0, 255))
        if data.draw(st.booleans()):
            del buf[data.draw(st.integers(0, len(buf) - 1)):]
    try:
        d = decode_motion(_forge(bytes(text), bytes(raw)))
    except FormatError:
        return
    h = read_header(_forge(bytes(text), bytes(raw)))
    assert d.n_frames == h["n_frames"] and d.n_joints == len(h["skeleton"]["names"])


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_forged_binary_bodies_never_crash(small, data):
    """The same for versions 2 and 3: any binary header and integer stream behind a valid checksum."""
    header, values = cf.unpack(small[1], lambda h: (len(h["skeleton"]["names"]) + len(h["translations"]),
                                                    h["n_frames"]))
    version = data.draw(st.sampled_from([2, 3]))
    hb, raw = bytearray(cf.header_bytes(header, version)), bytearray(cf.encode_values(values))
    target = data.draw(st.sampled_from(["header", "raw", "both"]))
    for buf in ([hb] if target == "header" else [raw] if target == "raw" else [hb, raw]):
        for _ in range(data.draw(st.integers(1, 3))):
            i = data.draw(st.integers(0, len(buf) - 1))
            buf[i] = data.draw(st.integers(0, 255))
        if data.draw(st.booleans()):
            del buf[data.draw(st.integers(0, len(buf) - 1)):]
    stream = _forge2(bytes(hb), bytes(raw), version)
    try:
        d = decode_motion(stream)
    except FormatError:
        return
    h = read_header(stream)
    assert d.n_frames == h["n_frames"] and d.n_joints == len(h["skeleton"]["names"])

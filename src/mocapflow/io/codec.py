"""A motion codec with a guaranteed world-space error bound.

:func:`encode_motion` turns a whole :class:`~mocapflow.data.Motion` (skeleton, rate,
names, channel layout, every joint's rotation and translation track) into bytes;
:func:`decode_motion` gives the motion back. Every joint position and every end site of
the decoded motion, in world space after forward kinematics, lies within ``tolerance``
(the skeleton's length unit) of the original on every frame. The encoder checks this
on the decoded bytes before it returns and tightens its steps where needed.

Method (``docs/codec.md`` has the details and the measurements)

1. **Closed-loop SQUAD prediction.** Each track is coded coarse to fine as the
   predict step of the SQUAD lifting scheme (:func:`mocapflow.lifting.predict`) *without
   update*, run on the already *reconstructed* samples: the first sample is coded on its
   own, then at each level the samples half-way between known ones are predicted by squad
   from the four nearest known samples and only the residual rotation ``d = q p⁻¹`` is
   quantised (its rotation vector ``2 log d``, each component to a multiple of the
   joint's step ``Δ``). Since the prediction uses what the decoder will have, each
   sample's error is its own quantisation error alone, ``≤ √3 Δ / 2`` radians, at every
   level: no error accumulates through the levels. Translation tracks are coded the same
   way with the 4-point cubic predictor ``(-1, 9, 9, -1)/16``.
2. **Compensation down the hierarchy, budgets from the bones.** Within a level the joints
   are coded parents first, and a moving joint is coded towards the local rotation that
   gives back its *world* rotation under its parent's reconstruction (``R̂_parent⁻¹ R_j``),
   so a parent's error is not carried down the chain: a rotation error ``e`` at joint ``j``
   moves a point below it by at most ``e`` times the bones from ``j`` to the first
   compensated joint on the way (``lever_j``, the largest such sum over the clip); a
   translation error moves the subtree by itself. The decoder is unchanged (it decodes local
   rotations). The tolerance is split so that the sum along every chain stays within it:
   joint ``j`` gets ``tol · w_j / max_P Σ w``, the maximum over the points below it of the
   weights along their chains (weight 1, or 1/100 for a track that never moves, whose
   residuals are zero at any step). A compensated joint's local rotation error holds its
   parent's world error, so both keep within half of :data:`MAX_ANGLE_STEP`.
   **Error feedback** (:func:`_feedback`): where the nearest grid point would leave a point the
   joint places (a child joint or end site) beyond 0.6 of the tolerance, the joint takes the
   cheapest neighbouring grid point (each component rounded down or up, its own error within its
   limit) that brings the point back within it, so part of the error its ancestors made is undone
   (measured 5-8 % smaller streams at 0.05 % of the height; at 10 times that, where the 0.5° bound
   sets most steps, 2-6 % larger).
3. **Use the slack, then prove it.** That split is a worst case (all errors aligned);
   the encoder then scales every step up by a common factor as long as forward kinematics
   of the reconstruction stays within the tolerance on every frame (a bisection on the
   factor), then each track's step by the slack left at the points it moves (a limb whose
   points are well within the tolerance while another's are at it), so the bound is met
   by measurement, not by the worst case. The stream written is decoded again and
   checked; if it failed (it does not in practice), the steps are tightened and it retries.
4. **Residuals the points do not need.** On the four finest levels, greedily from the
   leaves up, a track keeps its prediction alone (its residual is coded as zero) at every
   frame where all points still stay within the tolerance without it, and the joint's own
   rotation error within its limit (5-20 % smaller streams at 120 Hz, 2-3 % at 30 Hz). The finer
   levels are then predicted from other samples; where that puts a point beyond the tolerance,
   one level fewer is zeroed.
5. **The skeleton** is stored with every offset on the decimal grid of ``tol / 1000`` (a BVH's
   offsets exactly, an ASF's rounded: 3-4 bytes each instead of 9); the errors are measured against
   the original skeleton.
6. **Entropy coding**: :mod:`mocapflow.io.codec_format` (a binary header with the skeleton,
   a significance map, zig-zag varints of the non-zero samples, all through one LZMA2
   stream, CRC-32).

Steps are powers ``2^(-k/16)`` so the header stores small integers ``k``. Missing samples
(NaN rotations or translations) are listed in the header as runs and come back as NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mocapflow.io import codec_format as fmt
from mocapflow.data.motion import Motion
from mocapflow.data.skeleton import EndSite, Skeleton
from mocapflow.errors import ParameterError
from mocapflow.lifting import predict
from mocapflow.quaternion import _conj, _exp, _log, _mul, _positive_w

__all__ = ["encode_motion", "decode_motion", "read_header", "skeleton_height", "reference_length",
           "error_bound_report", "max_world_error", "CODEC_NAME", "MAX_ANGLE_STEP", "MAX_TRACK_SAMPLES"]

#: The ``codec`` field of a decoded motion's metadata (see :mod:`mocapflow.io.codec_format`).
CODEC_NAME = fmt.CODEC_NAME
MAX_ANGLE_STEP = math.radians(0.5)
"""Largest local rotation error of any joint (rad): the only bound for a joint whose rotation moves no
point (a leaf without end site), and a cap on every other's."""
#: Tracks x frames one stream may hold (:data:`mocapflow.io.codec_format.MAX_TRACK_SAMPLES`).
MAX_TRACK_SAMPLES = fmt.MAX_TRACK_SAMPLES
_GRID = fmt.GRID          # steps are 2^(-k/_GRID)
_STATIC_WEIGHT = 0.01
_SAFETY = 1.0 - 1e-9
_AIM = 0.6  # share of the tolerance the feedback aims at (measured at 30 Hz: 0.5 and 0.8 give 1 % larger streams)
_ZERO_LEVELS = 4  # measured: 1 level gains 7-9 %, 2 levels 1-10 % more, 3 and 4 levels 0.5-1.5 % more, 5 nothing more


# ---------------------------------------------------------------- geometry of the budget
def skeleton_height(skeleton: Skeleton) -> float:
    """The size of a skeleton: the largest side of its rest pose's bounding box, joints and end sites.

    For a person standing or in a T-pose this is the height (or the arm span, about the same).

    Parameters
    ----------
    skeleton : Skeleton
        Its rest pose (the offsets, end sites included).

    Returns
    -------
    float
        In the skeleton's length unit; 0 for a single joint without end sites.
    """
    rest = skeleton.rest_positions()
    pts = [rest] + [rest[[s.parent]] + np.asarray(s.offset, float)[None] for s in skeleton.end_sites]
    pts = np.concatenate(pts)
    return float(np.max(np.ptp(pts, axis=0))) if len(pts) else 0.0


def reference_length(motion: Motion) -> float:
    """The length a ``tolerance_share`` is a share of: :func:`skeleton_height`, or for a skeleton
    without extent (one joint, no end site) the largest side of the box its joints sweep over the
    clip, or 1 when nothing moves at all.

    Parameters
    ----------
    motion : Motion
        The clip (its skeleton, and its world positions when the skeleton has no extent).

    Returns
    -------
    float
        Positive, in the skeleton's length unit.
    """
    height = skeleton_height(motion.skeleton)
    if height > 0:
        return height
    pos = motion.world_positions().reshape(-1, 3) if motion.n_frames else np.zeros((0, 3))
    pos = pos[np.isfinite(pos).all(axis=1)]
    span = float(np.max(np.ptp(pos, axis=0))) if len(pos) else 0.0
    return span if span > 0 else 1.0


def _points(motion: Motion) -> tuple[NDArray, NDArray]:
    """World positions of joints (N, J, 3) and end sites (N, E, 3): one forward kinematics
    (:meth:`Motion.world_transforms`) for both."""
    rot, pos = motion.world_transforms()
    sites = motion.skeleton.end_sites
    ends = np.empty((motion.n_frames, len(sites), 3))
    for k, s in enumerate(sites):
        ends[:, k] = pos[:, s.parent] + _rotate(rot[:, s.parent], np.asarray(s.offset, float))
    return pos, ends


def max_world_error(a: Motion, b: Motion | tuple[NDArray, NDArray]) -> float:
    """Largest distance over frames between the joints and end sites of ``a`` and ``b`` (length unit).

    Samples missing (NaN) in both are skipped; NaN in one only counts as infinite error.

    Parameters
    ----------
    a : Motion
        The reference, e.g. the original clip.
    b : Motion or tuple of (ndarray, ndarray)
        A motion on the same skeleton and frames as ``a`` (e.g. decoded), or its world points as a
        previous ``_points`` call gives them: joint positions (N, J, 3) and end sites (N, E, 3).

    Returns
    -------
    float
        The largest distance, in the skeleton's length unit; ``math.inf`` where one has a gap the other has not.
    """
    pa, ea = _points(a)
    pb, eb = b if isinstance(b, tuple) else _points(b)
    worst = 0.0
    for x, y in ((pa, pb), (ea, eb)):
        if x.size == 0:
            continue
        d = np.linalg.norm(x - y, axis=-1)
        both = np.isnan(x).any(-1) & np.isnan(y).any(-1)
        d = np.where(both, 0.0, d)
        if np.isnan(d).any():
            return math.inf
        worst = max(worst, float(d.max()))
    return worst


def _chains(sk: Skeleton, moving_t: list[int]):
    """For every point (joints, then end sites): the rotation joints above it and the translation joints."""
    tset = set(moving_t)
    out = []
    for i in range(len(sk)):
        rot, tr = [], [i] if i in tset else []
        p = int(sk.parents[i])
        while p >= 0:
            rot.append(p)
            if p in tset:
                tr.append(p)
            p = int(sk.parents[p])
        out.append((rot, tr))
    for s in sk.end_sites:
        rot, tr = out[s.parent]
        out.append(([s.parent] + rot, tr))
    return out


def _compensation(motion: Motion, rot: NDArray, trans: dict[int, NDArray], tol: float
                  ) -> tuple[NDArray, NDArray, NDArray]:
    """Which joints are coded towards their world rotation, their lever arms and local error limits.

    A joint is *compensated* (``_reconstruct``; its world rotation error is then its own) when it has
    a parent, its track moves, and a quarter degree of it could move a point below it (its bones
    down to the farthest) beyond ``tol``: for the others (fingers, a leaf) the parent's error costs
    less than coding it. A rotation error ``e`` of joint ``k`` moves a point below it by at most ``e``
    times the bones from ``k`` down to the first compensated joint on the way to the point (or to the
    point): ``lever_k`` is the largest such sum (a translation track's longest sample for its bone).
    A compensated joint's local rotation error is its own plus its parent's world error, so the
    compensated joints and the joints that move points keep theirs within half of
    :data:`MAX_ANGLE_STEP`.

    Returns
    -------
    compensated : (J,) bool
    lever : (J,) float
        Length unit.
    limit : (J,) float
        Largest rotation error of each joint's own coding (rad).
    """
    sk = motion.skeleton
    j = len(sk)
    parents = np.asarray(sk.parents, dtype=np.intp)
    bone = np.linalg.norm(np.asarray(sk.offsets, float), axis=-1)
    for t, v in trans.items():
        bone[t] = float(np.linalg.norm(v, axis=-1).max(initial=0.0))
    points = [(int(parents[i]), bone[i]) for i in range(j)]
    points += [(s.parent, float(np.linalg.norm(s.offset))) for s in sk.end_sites]
    reach = np.zeros(j)
    for a, run in points:
        while a >= 0:
            reach[a] = max(reach[a], run)
            run += bone[a]
            a = int(parents[a])
    comp = (parents >= 0) & (reach * MAX_ANGLE_STEP / 2.0 > tol) \
        & np.array([not _static(rot[i], True) for i in range(j)])
    lever = np.zeros(j)
    for a, run in points:
        while a >= 0:
            lever[a] = max(lever[a], run)
            run = bone[a] if comp[a] else run + bone[a]
            a = int(parents[a])
    half = lever > 0
    half[parents[comp]] = True
    limit = np.where(half | comp, MAX_ANGLE_STEP / 2.0, MAX_ANGLE_STEP)
    return comp, lever, limit


def _stored_skeleton(sk: Skeleton, tol: float) -> Skeleton:
    """The skeleton a stream stores: every offset (joints and end sites) on the decimal grid ``10^e``,
    the largest power of ten not above ``tol / 1000``.

    An offset already on the grid (a BVH's, written with a few decimals, usually is) is kept exactly;
    one that is not (an ASF's direction times length, 17 digits) is rounded, by at most ``tol / 2000``
    per coordinate, and then takes 3-4 bytes instead of 9. The encoder codes against the rounded
    skeleton and measures the world error of every point against the original.
    """
    e = math.floor(math.log10(tol / 1000.0))
    if abs(e) > 300:                              # no such grid in float64: the offsets as they are
        return sk

    def snap(x: float) -> float:
        m = round(x / 10.0 ** e) if e >= 0 else round(x * 10.0 ** -e)
        y = float(f"{m}e{e}")
        return y if abs(m) < 2 ** 53 and abs(y - x) <= 10.0 ** e else x

    def snapped(v) -> list[float]:
        return [snap(float(x)) for x in v]

    offsets = np.array([snapped(o) for o in np.asarray(sk.offsets, float)]).reshape(-1, 3)
    sites = [EndSite(s.parent, tuple(snapped(s.offset)), s.name) for s in sk.end_sites]
    return Skeleton(list(sk.names), sk.parents, offsets, orders=list(sk.orders), channels=list(sk.channels),
                    end_sites=sites, unit=sk.unit)


def _static(track: NDArray, rotation: bool) -> bool:
    """True when a (filled) track is the same on every frame."""
    if track.shape[0] < 2:
        return True
    if rotation:
        return bool(np.all(np.abs(np.abs(np.einsum("ni,i->n", track, track[0])) - 1.0) < 1e-15))
    return bool(np.all(track == track[0]))


def _budgets(motion: Motion, rot: NDArray, trans: dict[int, NDArray], tol: float, lever: NDArray,
             weights: tuple[NDArray, NDArray] | None = None, limit: NDArray | float = MAX_ANGLE_STEP
             ) -> tuple[NDArray, dict[int, float]]:
    """Worst-case step sizes: rotation steps (J,) in radians and translation steps per joint (length).

    ``weights`` (rotation (J,), translation (T,)) replace the default ones (1 for a moving
    track, 1/100 for a static one).
    """
    sk = motion.skeleton
    tj = sorted(trans)
    if weights is None:
        w_rot = np.array([_STATIC_WEIGHT if _static(rot[i], True) else 1.0 for i in range(len(sk))])
        w_tr = {t: _STATIC_WEIGHT if _static(trans[t], False) else 1.0 for t in tj}
    else:
        w_rot = np.array(weights[0], dtype=np.float64)
        w_tr = {t: float(w) for t, w in zip(tj, weights[1])}
    w_rot[lever <= 0] = 0.0
    share_r = np.zeros(len(sk))
    share_t = {t: 0.0 for t in tj}
    for rot_c, tr_c in _chains(sk, tj):
        total = float(w_rot[rot_c].sum()) + sum(w_tr[t] for t in tr_c)
        for a in rot_c:
            share_r[a] = max(share_r[a], total)
        for t in tr_c:
            share_t[t] = max(share_t[t], total)
    with np.errstate(divide="ignore", invalid="ignore"):
        b = np.where(share_r > 0, tol * w_rot / np.where(share_r > 0, share_r, 1.0), 0.0)
        angle = np.where(lever > 0, b / np.where(lever > 0, lever, 1.0), MAX_ANGLE_STEP)
    angle = np.minimum(angle, limit)
    rsteps = 2.0 * angle / math.sqrt(3.0)
    tsteps = {t: 2.0 * tol * w_tr[t] / max(share_t[t], w_tr[t]) / math.sqrt(3.0) for t in tj}
    return rsteps, tsteps


def _grid(step) -> NDArray[np.int64]:
    """The exponent ``k`` of the largest grid step ``2^(-k/16)`` not above ``step``."""
    k = np.ceil(-_GRID * np.log2(np.asarray(step, dtype=np.float64)) - 1e-9)
    return np.clip(k, *fmt.STEP_EXPONENTS).astype(np.int64)


def _step(k) -> NDArray[np.float64]:
    return np.exp2(-np.asarray(k, dtype=np.float64) / _GRID)


# ---------------------------------------------------------------- the closed-loop predictive coder
def _strides(n: int) -> list[int]:
    """Coarse-to-fine strides: at stride ``s`` the samples ``s/2, 3s/2 …`` are coded."""
    s = 1
    while s < n:
        s *= 2
    out = []
    while s > 1:
        if s // 2 < n:
            out.append(s)
        s //= 2
    return out


def _cubic(e: NDArray, count: int) -> NDArray:
    """4-point cubic predictions of the points half-way between ``e`` (..., m, 3), linear extension."""
    m = e.shape[-2]
    if m == 1:
        return np.repeat(e, count, axis=-2)
    before = 2 * e[..., :1, :] - e[..., 1:2, :]
    after1 = 2 * e[..., -1:, :] - e[..., -2:-1, :]
    after2 = 2 * after1 - e[..., -1:, :]
    x = np.concatenate([before, e, after1, after2], axis=-2)
    return (9.0 * (x[..., 1:count + 1, :] + x[..., 2:count + 2, :])
            - x[..., 0:count, :] - x[..., 3:count + 3, :]) / 16.0


def _decode_rotations(levels: list[NDArray], steps: NDArray, n: int, j: int) -> NDArray:
    rec = np.empty((j, n, 4))
    if n == 0:
        return rec
    st = steps[:, None, None]
    rec[:, :1] = _exp(levels[0] * st / 2.0)
    for s, k in zip(_strides(n), levels[1:]):
        h = s // 2
        p = predict(rec[:, 0::s], k.shape[1])
        rec[:, h::s] = _mul(_exp(k * st / 2.0), p)
    return rec


def _decode_vectors(levels: list[NDArray], steps: NDArray, n: int, count: int) -> NDArray:
    rec = np.empty((count, n, 3))
    if n == 0:
        return rec
    st = steps[:, None, None]
    rec[:, :1] = levels[0] * st
    for s, k in zip(_strides(n), levels[1:]):
        h = s // 2
        rec[:, h::s] = _cubic(rec[:, 0::s], k.shape[1]) + k * st
    return rec


def _level_sizes(n: int) -> list[int]:
    return ([1] if n else []) + [len(range(s // 2, n, s)) for s in _strides(n)]


def _flatten(levels: list[NDArray], tracks: int, n: int) -> NDArray:
    """Track-major layout (tracks, 3, n): for each track and component, its values coarse to fine."""
    if not levels or not tracks:
        return np.zeros((tracks, 3, n), dtype=np.int64)
    return np.concatenate(levels, axis=1).transpose(0, 2, 1).astype(np.int64)


def _unflatten(values: NDArray, n: int) -> list[NDArray]:
    sizes = _level_sizes(n)
    a = values.transpose(0, 2, 1).astype(np.float64)
    bounds = np.cumsum([0] + sizes)
    return [a[:, lo:hi] for lo, hi in zip(bounds[:-1], bounds[1:])]


# ---------------------------------------------------------------- gaps
def _runs(mask: NDArray) -> list[list[int]]:
    """``[start, length]`` of each run of True in a 1-D mask."""
    m = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    return [[int(a), int(b - a)] for a, b in zip(edges[0::2], edges[1::2])]


def _fill(track: NDArray, identity_value: NDArray) -> NDArray:
    """NaN rows replaced by the last valid row (the next one at the start; ``identity_value`` if none)."""
    bad = np.isnan(track).any(axis=-1)
    if not bad.any():
        return track
    good = np.flatnonzero(~bad)
    if good.size == 0:
        return np.broadcast_to(identity_value, track.shape).copy()
    idx = np.maximum.accumulate(np.where(bad, 0, np.arange(len(track))))
    idx = np.where(np.arange(len(track)) < good[0], good[0], idx)
    return track[idx]


# ---------------------------------------------------------------- stream
def _skeleton_dict(sk: Skeleton) -> dict:
    return {"names": list(sk.names), "parents": [int(p) for p in sk.parents],
            "offsets": np.asarray(sk.offsets, float).tolist(), "orders": list(sk.orders),
            "channels": [list(c) for c in sk.channels],
            "end_sites": [[int(s.parent), [float(v) for v in s.offset], s.name] for s in sk.end_sites],
            "unit": sk.unit}


def _skeleton_from(d: dict) -> Skeleton:
    return Skeleton(d["names"], d["parents"], np.asarray(d["offsets"], dtype=np.float64).reshape(-1, 3),
                    orders=d["orders"], channels=[tuple(c) for c in d["channels"]],
                    end_sites=[EndSite(int(p), tuple(float(v) for v in off), str(name))
                               for p, off, name in d["end_sites"]], unit=str(d["unit"]))


def _stream_shape(h: dict) -> tuple[int, int]:
    """(tracks, frames) of the integer stream a header (checked by ``fmt.check_header``) announces."""
    return len(h["skeleton"]["names"]) + len(h["translations"]), h["n_frames"]


@dataclass(frozen=True)
class _Plan:
    """What an encoding attempt needs: the filled tracks, the steps as grid exponents, the original
    world rotations (J, N, 4) of the filled tracks and the joints by depth (for each depth: the
    joints, their parents, which of them are compensated), and for the error feedback
    (:func:`_feedback`) the points each depth's rotations place (:class:`_Kids`) and each
    joint's limit on its own rotation error (rad)."""

    rot: NDArray
    trans: dict[int, NDArray]
    krot: NDArray
    ktr: NDArray
    world: NDArray
    groups: list[tuple[NDArray, NDArray, NDArray]]
    kids: list["_Kids"]
    limit: NDArray
    offsets: NDArray
    aim: float


@dataclass(frozen=True)
class _Kids:
    """The points (child joints and end sites) that the rotations of one depth's joints place.

    ``joint``: the index within the depth's joints of each point's parent (sorted, ``starts`` the
    first point of each joint that has one, ``owners`` those joints); ``offset`` (P, 3) the fixed
    offset; ``track``: the translation track (row of the stacked tracks) that replaces it, or -1;
    ``target`` (P, N, 3): the original world position of each point (length unit).
    """

    joint: NDArray
    starts: NDArray
    owners: NDArray
    offset: NDArray
    track: NDArray
    target: NDArray


def _kids(sk: Skeleton, groups, tj: list[int], points: NDArray) -> list[_Kids]:
    """The :class:`_Kids` of every depth; ``points`` (J + E, N, 3) are the original world positions."""
    parents = np.asarray(sk.parents, dtype=np.intp)
    offsets = np.asarray(sk.offsets, dtype=np.float64)
    row = {t: i for i, t in enumerate(tj)}
    out = []
    for grp, _, _ in groups:
        where = {int(g): a for a, g in enumerate(grp)}
        pairs = [(where[int(parents[c])], c, offsets[c], row.get(c, -1)) for c in range(len(sk))
                 if int(parents[c]) in where]
        pairs += [(where[s.parent], len(sk) + e, np.asarray(s.offset, float), -1)
                  for e, s in enumerate(sk.end_sites) if s.parent in where]
        pairs.sort(key=lambda x: x[0])
        joint = np.array([x[0] for x in pairs], dtype=np.intp)
        first = np.flatnonzero(np.r_[True, joint[1:] != joint[:-1]]) if joint.size else joint
        out.append(_Kids(joint, first, joint[first], np.array([x[2] for x in pairs]).reshape(-1, 3),
                         np.array([x[3] for x in pairs], dtype=np.intp),
                         points[[x[1] for x in pairs]] if pairs else np.zeros((0,) + points.shape[1:])))
    return out


def _rotate(q: NDArray, v: NDArray) -> NDArray:
    """Vectors ``v`` (..., 3) rotated by unit quaternions ``q`` (..., 4), broadcast; the same arithmetic as
    :func:`mocapflow.data.channel._rotate` with the cross products written out (``numpy.cross`` moves
    axes on every call: a third of the encoder's time on small batches)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return np.stack([vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz),
                     vz + w * tz + (x * ty - y * tx)], axis=-1)


_CORNERS = np.array([[(c >> 2) & 1, (c >> 1) & 1, c & 1] for c in range(8)], dtype=np.float64)


def _feedback(r: NDArray, step: NDArray, limit: NDArray, p: NDArray, parent_world: NDArray,
              parent_pos: NDArray, kids: _Kids, tr_hat: NDArray, frames, aim: float) -> NDArray:
    """Quantised values (G, F, 3) of one depth's rotations, chosen against the errors of the points
    they place (error feedback).

    Where the nearest grid point leaves a point placed by the joint (``kids``) farther than
    ``aim`` from its original position, the 8 grid points around the residual (each
    component rounded down or up) whose own rotation error stays within the joint's ``limit``
    with a 5 % margin, and the nearest one, are tried: the cheapest (``Σ log2(1 + 2|v|)``, about the
    bits of its zig-zag values; measured 0.6 % smaller streams than ``Σ |v|``) that brings
    every such point within ``aim`` is kept, else the one that brings them nearest, so no point
    ends farther than with the nearest grid point. The error the joint's ancestors already made is
    then partly undone instead of added to. Joints that place no point keep the nearest grid point.

    Parameters
    ----------
    r : (G, F, 3) residual rotation vectors in steps; ``step`` (G, 1, 1) rad; ``limit`` (G,) rad
    p : (G, F, 4) predictions; ``parent_world`` (G, F, 4) the parents' reconstructed world rotations
        (identity for a root), ``parent_pos`` (G, F, 3) the joints' reconstructed world positions
    kids : the points of this depth; ``tr_hat`` (T, F, 3) the coded translations at ``frames``
    aim : float, length unit
    """
    k = np.rint(r)
    if kids.joint.size == 0:
        return k
    g = kids.joint
    nf = r.shape[1]
    off = np.broadcast_to(kids.offset[:, None, :], (g.size, nf, 3)).copy()
    moved = kids.track >= 0
    if moved.any():
        off[moved] = tr_hat[kids.track[moved]]
    target = kids.target[:, frames]

    def errors(kk, sel_g, sel_f, sel_p):
        """Distances of the points ``sel_p`` at frames ``sel_f`` for values ``kk`` (..., E, 3) of ``sel_g``."""
        coded = _mul(_exp(kk * step[sel_g, 0][..., :] / 2.0), p[sel_g, sel_f])
        world = _mul(parent_world[sel_g, sel_f], coded)
        pos = parent_pos[sel_g, sel_f] + _rotate(world, off[sel_p, sel_f])
        return np.linalg.norm(pos - target[sel_p, sel_f], axis=-1)

    pf = np.broadcast_to(np.arange(nf), (g.size, nf))
    pg = np.broadcast_to(g[:, None], (g.size, nf))
    pp = np.broadcast_to(np.arange(g.size)[:, None], (g.size, nf))
    err = errors(k[pg, pf], pg, pf, pp)                                           # (P, F)
    score = np.maximum.reduceat(err, kids.starts, axis=0)                         # (owners, F)
    oi, fi = np.nonzero(score > aim)
    if oi.size == 0:
        return k
    counts = np.diff(np.r_[kids.starts, g.size])[oi]
    entry = np.repeat(np.arange(oi.size), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    q = kids.starts[oi][entry] + np.arange(entry.size) - first                   # the pairs of each entry
    jg, jf = kids.owners[oi], fi
    rr = r[jg, jf]                                                                # (E, 3)
    cand = np.floor(rr)[None] + _CORNERS[:, None, :]                              # (8, E, 3)
    own = np.linalg.norm(cand - rr[None], axis=-1) * step[jg, 0, 0][None]
    e8 = errors(cand[:, entry], g[q], jf[entry], q)                               # (8, Q)
    sc = np.maximum.reduceat(e8, np.cumsum(counts) - counts, axis=1)              # (8, E)
    nearest = np.all(cand == np.rint(rr)[None], axis=-1)                         # (8, E): the first choice
    sc = np.where((own * 1.05 <= limit[jg][None]) | nearest, sc, np.inf)
    cost = np.log2(1.0 + 2.0 * np.abs(cand)).sum(axis=-1) + own / step[jg, 0, 0][None]  # fewer bits, then nearer
    choice = np.where(sc <= aim, cost, np.inf)
    best = np.where(np.isfinite(choice.min(axis=0)), np.argmin(choice, axis=0), np.argmin(sc, axis=0))
    k[jg, jf] = cand[best, np.arange(oi.size)]
    return k


def _reconstruct(plan: _Plan, n: int, zero=None, zero_levels: int = 1
                 ) -> tuple[list[NDArray], list[NDArray], NDArray, dict[int, NDArray]]:
    """Code every track level by level: the quantised values (rotation, translation) and the reconstruction.

    Within a level the translations are coded first, then the joints parents first, and a
    compensated joint is coded towards the local rotation that gives back its *world* rotation
    under its parent's reconstruction, ``R̂_parent⁻¹ R_j``: the parent's error is compensated, so
    errors do not accumulate down the chains and a joint's error moves its points by its own bones
    only. Each joint's values are chosen by :func:`_feedback` against the errors of the points it
    places (the joints and translations coded before it are what the decoder will have).

    ``zero(frames, predicted rotations (J, k, 4), predicted translations (T, k, 3), coded
    rotations, coded translations, rotation values (J, k, 3), residuals in steps (J, k, 3))
    -> (rotation values (J, k, 3), mask (T, k))``, called on the ``zero_levels`` finest levels,
    gives the rotation values with those of the tracks that may keep their prediction alone set
    to zero, and the translation samples that may: their residuals are coded as zero (the
    decoder's ``exp(0) p`` is ``p`` exactly, so nothing changes for it).
    """
    tj = sorted(plan.trans)
    j = plan.rot.shape[0]
    tr = np.stack([plan.trans[t] for t in tj]) if tj else np.empty((0, n, 3))
    sr = _step(plan.krot)[:, None, None]
    stt = _step(plan.ktr)[:, None, None]
    rec_r, rec_t = np.empty_like(plan.rot), np.empty_like(tr)
    lv_r, lv_t = [], []
    track = np.full(j, -1, dtype=np.intp)
    track[tj] = np.arange(len(tj))
    ident = np.array([1.0, 0.0, 0.0, 0.0])

    def code(frames, p, coded_t):
        """Rotation values at ``frames`` (prediction ``p``, or None for the first sample), parents first."""
        count = len(range(n)[frames])
        k = np.empty((j, count, 3))
        res = np.empty((j, count, 3))
        world = np.zeros((j, count, 4))
        pos = np.zeros((j, count, 3))
        pp = np.broadcast_to(ident, (j, count, 4)) if p is None else p
        for d, (grp, par, comp) in enumerate(plan.groups):
            target = plan.rot[grp, frames].copy()
            if comp.any():
                target[comp] = _mul(_conj(world[par[comp]]), plan.world[grp[comp], frames])
            r = res[grp] = 2.0 * _log(_positive_w(_mul(target, _conj(pp[grp])))) / sr[grp]
            root = par < 0
            off = np.repeat(plan.offsets[grp][:, None], count, axis=1)
            moved = track[grp] >= 0
            off[moved] = coded_t[track[grp][moved]]
            pw = np.where(root[:, None, None], ident, world[par])
            pos[grp] = np.where(root[:, None, None], off, pos[par] + _rotate(pw, off))
            k[grp] = _feedback(r, sr[grp], plan.limit[grp], pp[grp], pw, pos[grp], plan.kids[d], coded_t,
                               frames, plan.aim)
            coded = _mul(_exp(k[grp] * sr[grp] / 2.0), pp[grp])
            world[grp[root]] = coded[root]
            world[grp[~root]] = _mul(world[par[~root]], coded[~root])
        # the reconstruction in one batch, as the decoder computes it
        return k, _exp(k * sr / 2.0) if p is None else _mul(_exp(k * sr / 2.0), p), res

    if n:
        kt = np.rint(tr[:, :1] / stt)
        lv_t.append(kt)
        rec_t[:, :1] = kt * stt
        k, rec_r[:, :1], _ = code(slice(0, 1), None, rec_t[:, :1])
        lv_r.append(k)
    strides = _strides(n)
    for li, s in enumerate(strides):
        h = s // 2
        count = len(range(h, n, s))
        pt = _cubic(rec_t[:, 0::s], count) if tj else np.empty((0, count, 3))
        kt = np.rint((tr[:, h::s] - pt) / stt)
        coded_t = pt + kt * stt
        p = predict(rec_r[:, 0::s], count)
        k, coded_r, res = code(slice(h, None, s), p, coded_t)
        if zero is not None and li >= len(strides) - zero_levels:
            k, mask_t = zero(np.arange(h, n, s), p, pt, coded_r, coded_t, k, res)
            coded_r = _mul(_exp(k * sr / 2.0), p)
            kt[mask_t] = 0.0
            coded_t[mask_t] = pt[mask_t]
        lv_r.append(k)
        lv_t.append(kt)
        rec_r[:, h::s] = coded_r
        rec_t[:, h::s] = coded_t
    return lv_r, lv_t, rec_r, {t: rec_t[i] for i, t in enumerate(tj)}


def _restore_gaps(motion_rot: NDArray, trans: dict[int, NDArray], gaps: dict) -> None:
    for jnt, start, length in gaps.get("rotation", []):
        motion_rot[jnt, start:start + length] = np.nan
    for jnt, start, length in gaps.get("translation", []):
        trans[jnt][start:start + length] = np.nan


def _affected(sk: Skeleton, tj: list[int]) -> tuple[list[NDArray], list[NDArray]]:
    """Indices of the points (joints, then end sites) each rotation track and each translation track moves."""
    j = len(sk)
    below = [{i} for i in range(j)]                       # each joint's subtree, itself included
    for i in range(j - 1, -1, -1):
        p = int(sk.parents[i])
        if p >= 0:
            below[p] |= below[i]
    sites = [[j + k for k, s in enumerate(sk.end_sites) if s.parent in below[i]] for i in range(j)]
    rot = [np.array(sorted(below[i] - {i}) + sites[i], dtype=np.intp) for i in range(j)]
    tr = [np.array(sorted(below[t]) + sites[t], dtype=np.intp) for t in tj]
    return rot, tr


def _point_errors(a: Motion, b: tuple[NDArray, NDArray]) -> NDArray:
    """Largest error over frames of each point (joints, then end sites), (J + E,); NaN in one only is inf."""
    pa, ea = _points(a)
    x = np.concatenate([pa, ea], axis=1)
    y = np.concatenate(b, axis=1)
    d = np.linalg.norm(x - y, axis=-1)
    both = np.isnan(x).any(-1) & np.isnan(y).any(-1)
    d = np.where(both, 0.0, np.where(np.isnan(d), np.inf, d))
    return d.max(axis=0) if d.shape[0] else np.zeros(d.shape[1])


def _check_tolerance(tolerance) -> float:
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float, np.floating, np.integer)):
        raise ParameterError(f"tolerance must be a positive number (length unit of the skeleton); got {tolerance!r}")
    tol = float(tolerance)
    if not math.isfinite(tol) or tol <= 0:
        raise ParameterError(f"tolerance must be a positive finite length; got {tolerance!r}")
    return tol


def encode_motion(motion: Motion, *, tolerance: float, search: bool = True) -> bytes:
    """Compress a motion so that every joint and end site stays within ``tolerance`` in world space.

    Parameters
    ----------
    motion : Motion
        Any skeleton, rate and channel layout; NaN samples are allowed (kept as gaps).
    tolerance : float
        Largest distance allowed between a decoded and an original joint position or end
        site, on any frame, after forward kinematics, in the skeleton's length unit
        (``skeleton_height(motion.skeleton) * 0.0005`` is 0.05 % of the skeleton's size).
    search : bool, default True
        Scale the worst-case steps up while the measured error allows and drop the residuals
        the points do not need (smaller streams, slower encoding); ``False`` keeps the
        worst-case split.

    Returns
    -------
    bytes
        A stream in the layout of :mod:`mocapflow.io.codec_format`; its header records
        the tolerance and the largest error measured on the decoded stream.

    Raises
    ------
    ParameterError
        For a tolerance that is not a positive length, or one too small for float64 to keep.
    """
    if not isinstance(motion, Motion):
        raise ParameterError(f"encode_motion expects a Motion; got {type(motion).__name__}")
    tol = _recorded_tolerance(_check_tolerance(tolerance))
    sk = _stored_skeleton(motion.skeleton, tol)    # what the decoder will have; the targets keep the original
    n, j = motion.n_frames, motion.n_joints
    if (j + len(motion.translations)) * n > MAX_TRACK_SAMPLES:
        raise ParameterError(f"{j} joints x {n} frames is more than one stream holds ({MAX_TRACK_SAMPLES} track "
                             "samples): compress the motion in parts (Motion.slice_frames)")
    rot = np.array(motion.rotations, dtype=np.float64)
    if np.isinf(rot).any():
        raise ParameterError("rotations must be finite or NaN (a gap); found an infinite value")
    norms = np.linalg.norm(rot, axis=-1)
    ok = np.isfinite(norms)
    if np.any(np.abs(norms[ok] - 1.0) > 1e-6):
        raise ParameterError("rotations must be unit quaternions")
    gaps: dict[str, list] = {"rotation": [], "translation": []}
    ident = np.array([1.0, 0.0, 0.0, 0.0])
    for i in range(j):
        bad = ~ok[i]
        if bad.any():
            gaps["rotation"] += [[i] + r for r in _runs(bad)]
            rot[i] = _fill(rot[i], ident)
    rot /= np.linalg.norm(rot, axis=-1, keepdims=True)
    trans = {}
    for t, v in sorted(motion.translations.items()):
        v = np.array(v, dtype=np.float64)
        if np.isinf(v).any():
            raise ParameterError(f"translation of joint {sk.names[t]!r} has an infinite value")
        bad = np.isnan(v).any(axis=-1)
        if bad.any():
            gaps["translation"] += [[t] + r for r in _runs(bad)]
            v = _fill(v, np.asarray(sk.offsets[t], float))
        trans[t] = v
    pos, ends = _points(motion)
    comp, lever, limit = _compensation(motion, rot, trans, tol)
    rsteps, tsteps = _budgets(motion, rot, trans, tol, lever, limit=limit)
    tj = sorted(trans)
    base_r = rsteps
    base_t = np.array([tsteps[t] for t in tj], dtype=np.float64)
    target = tol * _SAFETY

    cap = 2.0 * limit / math.sqrt(3.0)
    aim = _AIM * tol
    affected_r, affected_t = _affected(sk, tj)
    filled = Motion(motion.skeleton, rot, motion.rate, translations=trans)
    world = filled.world_transforms()[0].transpose(1, 0, 2)
    parents = np.asarray(sk.parents, dtype=np.intp)
    depth = np.zeros(j, dtype=np.intp)
    for i in range(j):
        depth[i] = depth[parents[i]] + 1 if parents[i] >= 0 else 0
    groups = [(g, parents[g], comp[g]) for g in (np.flatnonzero(depth == d) for d in range(int(depth.max(initial=0)) + 1))]
    kids = _kids(sk, groups, tj, np.concatenate(_points(filled), axis=1).transpose(1, 0, 2))
    offsets = np.asarray(sk.offsets, dtype=np.float64)

    gap_frames = np.zeros(n, dtype=bool)
    for key in ("rotation", "translation"):
        for _, start, length in gaps[key]:
            gap_frames[start:start + length] = True

    def zero_where_within(frames, p, pt, coded_r, coded_t, k, res):
        """Greedy, leaves first: a track keeps its prediction alone at the frames where every point
        stays within the tolerance (and the joint's own rotation error within its limit) without its
        residual (the protocol of ``_reconstruct``'s ``zero``)."""
        y = np.concatenate([pos[frames], ends[frames]], axis=1)
        cur_r, cur_t = coded_r.copy(), coded_t.copy()
        k = k.copy()
        mask_t = np.zeros(coded_t.shape[:2], dtype=bool)
        ok_frames = ~gap_frames[frames]

        def within(sub, r, t):
            pose = Motion(sk, r, motion.rate, translations={tr_j: t[i] for i, tr_j in enumerate(tj)})
            x = np.concatenate(_points(pose), axis=1)
            return np.linalg.norm(x - y[sub], axis=-1).max(axis=1, initial=0.0) <= target

        step = rstep_now[0]
        for jnt in range(len(sk) - 1, -1, -1):
            if not affected_r[jnt].size:
                continue
            # keeping the prediction, the joint's own rotation error is |r| step (exp does not stretch)
            sub = np.flatnonzero(ok_frames & np.any(k[jnt] != 0, axis=-1)
                                 & (np.linalg.norm(res[jnt], axis=-1) * step[jnt] <= limit[jnt]))
            if sub.size:
                trial = cur_r[:, sub].copy()
                trial[jnt] = p[jnt, sub]
                good = sub[within(sub, trial, cur_t[:, sub])]
                cur_r[jnt, good] = p[jnt, good]
                k[jnt, good] = 0.0
        for i in range(len(tj)):
            sub = np.flatnonzero(ok_frames & np.any(cur_t[i] != pt[i], axis=-1))
            if sub.size:
                trial = cur_t[:, sub].copy()
                trial[i] = pt[i, sub]
                good = sub[within(sub, cur_r[:, sub], trial)]
                cur_t[i, good] = pt[i, good]
                mask_t[i, good] = True
        return k, mask_t

    rstep_now = [None]

    def attempt(r_steps: NDArray, t_steps: NDArray, zero: int = 0):
        plan = _Plan(rot, trans, _grid(np.minimum(r_steps, cap)), _grid(t_steps), world, groups, kids, limit,
                     offsets, aim)
        rstep_now[0] = _step(plan.krot)
        levels = _reconstruct(plan, n, zero_where_within if zero else None, zero)
        rec_r, rec_t = levels[2], levels[3]
        _restore_gaps(rec_r, rec_t, gaps)
        decoded = Motion(sk, rec_r, motion.rate, start=motion.start, translations=rec_t)
        per_point = _point_errors(decoded, (pos, ends))
        return (plan, levels[:2]), per_point, float(per_point.max(initial=0.0))

    scale = 1.0
    packed = None
    plan, per_point, err = attempt(base_r, base_t)
    tries = 0
    while err > target:  # the worst-case split failed (rounding near float precision): tighten
        tries += 1
        if tries > 40:
            raise ParameterError(f"cannot meet tolerance {tol:g}: float64 rounding of these values exceeds it")
        scale /= 2.0
        plan, per_point, err = attempt(base_r * scale, base_t * scale)
    if search and n > 1:
        # 1. one factor for every step, by bisection
        lo, hi = scale, scale * 16.0   # the worst case is about 3 times too cautious on real clips
        best = (plan, per_point, err, base_r * scale, base_t * scale)
        for _ in range(12):
            mid = math.sqrt(lo * hi)
            p_mid, pp_mid, e_mid = attempt(base_r * mid, base_t * mid)
            if e_mid <= target:
                lo, best = mid, (p_mid, pp_mid, e_mid, base_r * mid, base_t * mid)
            else:
                hi = mid
            if hi / lo < 1.05:  # about the grid's 2^(1/16)
                break
        # 2. each track by the slack of the points it moves: a limb whose points are well within the
        # tolerance while another limb's are at it gets larger steps
        alpha = 0.5
        for _ in range(6):
            plan, per_point, err, cur_r, cur_t = best
            ratio = target / np.maximum(per_point, target * 1e-6)
            slack_r = np.array([ratio[a].min() if a.size else 1.0 for a in affected_r])
            slack_t = np.array([ratio[a].min() if a.size else 1.0 for a in affected_t])
            if max(slack_r.max(initial=1.0), slack_t.max(initial=1.0)) < 1.02:
                break
            new_r, new_t = cur_r * slack_r ** alpha, cur_t * slack_t ** alpha
            p_new, pp_new, e_new = attempt(new_r, new_t)
            if e_new <= target:
                best = (p_new, pp_new, e_new, new_r, new_t)
            else:
                alpha /= 2.0
                if alpha < 0.06:
                    break
        # 3. on the finest levels, tracks whose residual the points do not need are coded as zero
        # (kept when the stream is smaller; measured: smaller steps first do not pay); the finer levels
        # are then predicted from other samples, and where that puts a point beyond the tolerance, one
        # level fewer is zeroed
        for levels in range(_ZERO_LEVELS, 0, -1):
            z_plan, z_pp, z_err = attempt(best[3], best[4], zero=levels)
            if z_err <= target:
                break
        packed = _pack(motion, sk, best[0], gaps, tol, best[2])
        if z_err <= target:
            z_packed = _pack(motion, sk, z_plan, gaps, tol, z_err)
            if len(z_packed) < len(packed):
                best, packed = (z_plan, z_pp, z_err), z_packed
        plan, err = best[0], best[2]
    while True:
        data = packed if packed is not None else _pack(motion, sk, plan, gaps, tol, err)
        packed = None
        real = max_world_error(decode_motion(data), (pos, ends))
        if real <= target:
            return data if real == err else _pack(motion, sk, plan, gaps, tol, real)
        tries += 1
        if tries > 40:  # pragma: no cover - the decoder repeats the encoder's arithmetic exactly
            raise ParameterError(f"cannot meet tolerance {tol:g} after {tries} attempts")
        plan, _, err = attempt(_step(plan[0].krot + _GRID // 4), _step(plan[0].ktr + _GRID // 4))


def _pack(motion: Motion, sk: Skeleton, coded: tuple[_Plan, tuple[list, list]], gaps: dict, tol: float,
          err: float) -> bytes:
    n = motion.n_frames
    plan, (lv_r, lv_t) = coded
    values = np.concatenate([_flatten(lv_r, len(sk), n), _flatten(lv_t, len(plan.trans), n)])
    header = {
        "codec": CODEC_NAME, "name": motion.name, "rate": motion.rate, "start": motion.start,
        "up_axis": motion.up_axis, "n_frames": n, "tolerance": tol, "max_error": _rounded_up(err, tol),
        "skeleton": _skeleton_dict(sk),
        "translations": sorted(plan.trans), "grid": _GRID,
        "steps": {"rotation": plan.krot.tolist(), "translation": plan.ktr.tolist()},
        "gaps": gaps,
    }
    return fmt.pack(header, values)


def _recorded_tolerance(tol: float) -> float:
    """The tolerance a stream is coded for and records: ``tol``, or when its shortest decimal has more
    than 7 significant digits (0.0005 times a height: 0.012630515000000002), ``tol`` rounded down to 7
    (0.01263051; 4 bytes in the header, not 9). At most 1e-6 of it tighter."""
    digits = f"{tol:.7g}"
    if float(digits) == tol:
        return tol
    e = math.floor(math.log10(tol)) - 6
    if e < -300:
        return tol
    down = float(f"{math.floor(tol / 10.0 ** e)}e{e}")
    while down > tol:
        down = float(f"{round(down / 10.0 ** e) - 1}e{e}")
    return down if down > 0 else tol


def _rounded_up(err: float, tol: float) -> float:
    """``err`` rounded up to 3 significant digits (3 bytes in the header, not 9), but not above ``tol``."""
    if err <= 0.0 or not math.isfinite(err):
        return err
    e = math.floor(math.log10(err)) - 2
    if e < -300:
        return err
    up = float(f"{math.ceil(err / 10.0 ** e)}e{e}")
    while up < err:
        up = float(f"{round(up / 10.0 ** e) + 1}e{e}")
    return min(up, tol)


def read_header(data) -> dict:
    """The header of a compressed motion (skeleton, rate, frames, tolerance, measured error), checked.

    Parameters
    ----------
    data : bytes, bytearray or memoryview
        A whole stream, as :func:`encode_motion` returns it (the checksum covers every byte).

    Returns
    -------
    dict
        The fields of :func:`mocapflow.io.codec_format.check_header`, plus ``version`` (the stream's
        format version) and ``height`` (its skeleton's :func:`skeleton_height`, length unit).

    Raises
    ------
    FormatError
        For anything that is not an intact stream (bad magic or version, truncated, checksum mismatch,
        a header field out of range), at its byte offset.
    """
    h = fmt.read_header(data)
    if "height" not in h:
        h["height"] = skeleton_height(_skeleton_from(h["skeleton"]))
    return h


def decode_motion(data) -> Motion:
    """The motion stored by :func:`encode_motion` (within its tolerance of the original).

    Parameters
    ----------
    data : bytes, bytearray or memoryview
        A whole stream, as :func:`encode_motion` returns it.

    Returns
    -------
    Motion
        The skeleton, rate, start, name, up axis and tracks of the stream; its gaps back as NaN.

    Raises
    ------
    FormatError
        For bytes that are not an intact stream of this codec (bad magic or version,
        truncated, checksum mismatch, inconsistent header or payload).
    """
    h, values = fmt.unpack(data, _stream_shape)      # every header field checked there (fmt.check_header)
    sk = _skeleton_from(h["skeleton"])
    n, j, tj = h["n_frames"], len(sk), h["translations"]
    rot = _decode_rotations(_unflatten(values[:j], n), _step(h["steps"]["rotation"]), n, j)
    tr = _decode_vectors(_unflatten(values[j:], n), _step(h["steps"]["translation"]), n, len(tj))
    trans = {t: tr[i] for i, t in enumerate(tj)}
    _restore_gaps(rot, trans, h.get("gaps", {}))
    return Motion(sk, rot, float(h["rate"]), start=float(h["start"]), translations=trans,
                  name=str(h.get("name", "")), up_axis=h.get("up_axis"))


def error_bound_report(original: Motion, data: bytes) -> dict:
    """Measured quality of a stream against its original: ``max``, ``p99`` world error, ``tolerance``.

    The errors are per (frame, point) distances over joints and end sites (length unit).

    Parameters
    ----------
    original : Motion
        The motion that was encoded.
    data : bytes
        Its stream, from :func:`encode_motion`.

    Returns
    -------
    dict of str to float
        ``max`` and ``p99`` (99th percentile) of the distances over the frames and points where both
        have a sample, and the ``tolerance`` the stream records, all in the skeleton's length unit.

    Raises
    ------
    FormatError
        For ``data`` that is not an intact stream (:func:`decode_motion`).
    """
    dec = decode_motion(data)
    pa, ea = _points(original)
    pb, eb = _points(dec)
    d = np.concatenate([np.linalg.norm(pa - pb, axis=-1).reshape(-1), np.linalg.norm(ea - eb, axis=-1).reshape(-1)])
    d = d[np.isfinite(d)]
    h = read_header(data)
    return {"max": float(d.max()) if d.size else 0.0, "p99": float(np.percentile(d, 99)) if d.size else 0.0,
            "tolerance": float(h["tolerance"])}

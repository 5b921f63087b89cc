"""Vectorised quaternion algebra on ``(..., 4)`` float64 arrays, scalar first.

Conventions
-----------
A quaternion is ``q = [w, x, y, z] = w + x i + y j + z k`` (``[1, 0, 0, 0]`` is the
identity). Every function broadcasts over leading axes; time, where it matters,
is axis ``-2``. The Hamilton product is used throughout, and a unit quaternion
``q = [cos θ, sin θ n]`` rotates by the angle ``2θ`` about the unit axis ``n``.

- ``log(q) = θ n`` (a 3-vector, ``θ = atan2(|v|, w) ∈ [0, π]``) and
  ``exp(v) = [cos |v|, sin |v| v/|v|]``; ``q^t = exp(t log q)``.
- ``slerp(a, b, t) = a (a* b)^t``, on the shorter arc (``b`` is negated where
  ``a·b < 0``).
- ``squad(q0, q1, s0, s1, t) = slerp(slerp(q0, q1, t), slerp(s0, s1, t), 2t(1-t))``
  with key frames ``q0, q1`` and their control points ``s0, s1`` (Shoemake 1987).
- Control points ``s_i = q_i exp(-(log(q_i⁻¹ q_{i+1}) + log(q_i⁻¹ q_{i-1})) / 4)``,
  each relative quaternion taken with ``w ≥ 0`` before its log.
- Euler angles, matrices and rotation vectors convert through
  :class:`scipy.spatial.transform.Rotation` (scalar first, scipy's sequence names:
  upper case intrinsic ``"ZXY"``, lower case extrinsic ``"yxz"``).

Functions that need unit quaternions check their input and raise
:class:`~mocapflow.errors.ParameterError` naming the first offending sample (NaN or
norm off by more than ``UNIT_TOLERANCE``); :func:`normalize`, :func:`multiply`,
:func:`conjugate`, :func:`inverse` and :func:`make_continuous` accept any
quaternion. The underscore kernels (``_mul``, ``_log``...) skip the checks; the
transform layer calls them after checking its input once.

The algebra is written here rather than taken from numpy-quaternion or
quaternionic because the transform needs plain ``(..., 4)`` float arrays with time
on axis ``-2``, checked inputs, and ``log``/``exp`` that stay accurate to 1e-12 next
to the identity and to 180° rotations; scipy's ``Rotation`` has no ``log``,
``power``, ``slerp`` on arrays or ``squad``.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mocapflow import native
from mocapflow.errors import ParameterError

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

__all__ = [
    "UNIT_TOLERANCE", "identity", "multiply", "conjugate", "inverse", "normalize",
    "canonicalize", "dot", "exp", "log", "power", "angle", "slerp", "squad",
    "control_points", "interpolate", "make_continuous", "rotate", "from_euler", "to_euler",
    "from_matrix", "to_matrix", "from_rotvec", "to_rotvec", "check_unit",
]

UNIT_TOLERANCE = 1e-6
"""Largest ``| |q| - 1 |`` accepted as a unit quaternion."""

Quat = NDArray[np.float64]


# ---------------------------------------------------------------- input checks
def _as_array(q: ArrayLike, name: str, last: int = 4) -> Quat:
    try:
        arr = np.asarray(q, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be a numeric array, got {type(q).__name__}: {exc}") from None
    if arr.ndim == 0 or arr.shape[-1] != last:
        raise ParameterError(f"{name} must have shape (..., {last}), got shape {arr.shape}")
    return arr


def _sample(index: tuple[int, ...]) -> str:
    return "sample " + (str(index[0]) if len(index) == 1 else str(tuple(int(i) for i in index)))


def check_unit(q: ArrayLike, name: str = "q") -> Quat:
    """Return ``q`` as a float64 ``(..., 4)`` array; raise if any sample is NaN or not unit.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions ``[w, x, y, z]``.
    name : str
        The argument's name in the message.

    Returns
    -------
    numpy.ndarray, shape (..., 4)

    Raises
    ------
    ParameterError
        Naming the first offending sample (its index over the leading axes).
    """
    arr = _as_array(q, name)
    norm = np.sqrt(np.einsum("...i,...i->...", arr, arr))
    bad = ~(np.abs(norm - 1.0) <= UNIT_TOLERANCE)  # also catches NaN
    if np.any(bad):
        idx = np.unravel_index(int(np.argmax(bad)), bad.shape) if bad.ndim else ()
        what = "NaN" if np.isnan(norm[idx]) else f"not unit (norm {float(norm[idx]):.9g})"
        raise ParameterError(f"{name} must hold unit quaternions [w, x, y, z]; {_sample(idx)} is {what}")
    return arr


# ---------------------------------------------------------------- unchecked kernels
def _mul(a: Quat, b: Quat) -> Quat:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], axis=-1)


def _conj(q: Quat) -> Quat:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def _dot(a: Quat, b: Quat) -> NDArray[np.float64]:
    return np.einsum("...i,...i->...", a, b)


def _positive_w(q: Quat) -> Quat:
    return np.where(q[..., :1] < 0, -q, q)


def _exp(v: NDArray[np.float64]) -> Quat:
    theta = np.sqrt(np.einsum("...i,...i->...", v, v))
    # np.sinc(x) = sin(πx)/(πx): sin(θ)/θ, exact at θ = 0 and accurate near it.
    scale = np.sinc(theta / np.pi)
    return np.concatenate([np.cos(theta)[..., None], scale[..., None] * v], axis=-1)


def _log(q: Quat) -> NDArray[np.float64]:
    v = q[..., 1:]
    s = np.sqrt(np.einsum("...i,...i->...", v, v))
    theta = np.arctan2(s, q[..., 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(s > 0, theta / np.where(s > 0, s, 1.0), 0.0)
    out = scale[..., None] * v
    # log(-1) has no axis; return θ = π about x, as numpy-quaternion does.
    pole = (s == 0) & (q[..., 0] < 0)
    if np.any(pole):
        out[pole] = [np.pi, 0.0, 0.0]
    return out


def _pow(q: Quat, t: ArrayLike) -> Quat:
    return _exp(np.asarray(t, dtype=np.float64)[..., None] * _log(q))


def _normalize(q: Quat) -> Quat:
    return q / np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]


def _half_slerp(a: Quat, b: Quat) -> Quat:
    """``slerp(a, b, ½)`` on the shorter arc: the normalised sum ``(a ± b)/|a ± b|``."""
    sign = np.where(_dot(a, b) < 0, -1.0, 1.0)[..., None]
    return _normalize(a + sign * b)


def _slerp(a: Quat, b: Quat, t: ArrayLike) -> Quat:
    b = np.where((_dot(a, b) < 0)[..., None], -b, b)
    return _mul(a, _pow(_positive_w(_mul(_conj(a), b)), t))


def _squad(q0: Quat, q1: Quat, s0: Quat, s1: Quat, t: ArrayLike) -> Quat:
    t = np.asarray(t, dtype=np.float64)
    return _slerp(_slerp(q0, q1, t), _slerp(s0, s1, t), 2.0 * t * (1.0 - t))


def _control(prev: Quat, cur: Quat, nxt: Quat) -> Quat:
    inv = _conj(cur)
    tangent = _log(_positive_w(_mul(inv, nxt))) + _log(_positive_w(_mul(inv, prev)))
    return _mul(cur, _exp(-0.25 * tangent))


def _geodesic_extrapolate(edge: Quat, inner: Quat) -> Quat:
    """The sample one step beyond ``edge`` on the geodesic through ``inner`` and ``edge``:
    ``edge inner⁻¹ edge``, made ``w ≥ 0``."""
    return _positive_w(_mul(_mul(edge, _conj(inner)), edge))


# ---------------------------------------------------------------- public algebra
def identity(shape: int | tuple[int, ...] = ()) -> Quat:
    """Identity quaternions ``[1, 0, 0, 0]`` of shape ``shape + (4,)``.

    Parameters
    ----------
    shape : int or tuple of int
        The leading shape; ``()`` for one quaternion.

    Returns
    -------
    numpy.ndarray
        Of shape ``shape + (4,)``.
    """
    shape = (shape,) if isinstance(shape, int) else tuple(shape)
    out = np.zeros(shape + (4,))
    out[..., 0] = 1.0
    return out


def multiply(a: ArrayLike, b: ArrayLike) -> Quat:
    """Hamilton product ``a b`` (broadcasting); any quaternions, unit or not.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Quaternions ``[w, x, y, z]``; their leading shapes broadcast.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
    """
    return _mul(_as_array(a, "a"), _as_array(b, "b"))


def conjugate(q: ArrayLike) -> Quat:
    """``q* = [w, -x, -y, -z]``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions ``[w, x, y, z]``.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
    """
    return _conj(_as_array(q, "q"))


def inverse(q: ArrayLike) -> Quat:
    """``q⁻¹ = q* / |q|²``; equals the conjugate for unit quaternions.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions ``[w, x, y, z]``.

    Returns
    -------
    numpy.ndarray, shape (..., 4)

    Raises
    ------
    ParameterError
        If a sample has zero norm or is NaN.
    """
    arr = _as_array(q, "q")
    n2 = _dot(arr, arr)
    bad = ~(n2 > 0)
    if np.any(bad):
        idx = np.unravel_index(int(np.argmax(bad)), bad.shape) if bad.ndim else ()
        raise ParameterError(f"q has no inverse: {_sample(idx)} is zero or NaN")
    return _conj(arr) / n2[..., None]


def normalize(q: ArrayLike) -> Quat:
    """``q / |q|``: the unit quaternion of each sample.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions ``[w, x, y, z]``.

    Returns
    -------
    numpy.ndarray, shape (..., 4)

    Raises
    ------
    ParameterError
        If a sample has zero norm or is NaN.
    """
    arr = _as_array(q, "q")
    norm = np.sqrt(_dot(arr, arr))
    bad = ~(norm > 0) | ~np.isfinite(norm)
    if np.any(bad):
        idx = np.unravel_index(int(np.argmax(bad)), bad.shape) if bad.ndim else ()
        raise ParameterError(f"cannot normalise q: {_sample(idx)} is zero, infinite or NaN")
    return arr / norm[..., None]


def canonicalize(q: ArrayLike) -> Quat:
    """The same rotations with ``w ≥ 0`` (``q`` and ``-q`` are one rotation).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions ``[w, x, y, z]``.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
    """
    return _positive_w(_as_array(q, "q"))


def dot(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """Four-dimensional dot product ``a·b``, shape ``(...)``.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Quaternions; their leading shapes broadcast.

    Returns
    -------
    numpy.ndarray, shape (...)
    """
    return _dot(_as_array(a, "a"), _as_array(b, "b"))


def exp(v: ArrayLike) -> Quat:
    """``exp(v) = [cos |v|, sin(|v|) v/|v|]`` for 3-vectors ``v`` of shape ``(..., 3)``.

    Accurate to rounding near ``v = 0`` (uses ``sin θ / θ`` directly).

    Parameters
    ----------
    v : array_like, shape (..., 3)
        Pure-quaternion parts (half a rotation vector for a rotation).

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        Unit quaternions.
    """
    arr = _as_array(v, "v", last=3)
    if not np.all(np.isfinite(arr)):
        idx = np.unravel_index(int(np.argmax(~np.isfinite(arr).all(axis=-1))), arr.shape[:-1])
        raise ParameterError(f"v must be finite; {_sample(idx)} is not")
    return _exp(arr)


def log(q: ArrayLike) -> NDArray[np.float64]:
    """``log(q) = θ n`` (shape ``(..., 3)``) for unit ``q = [cos θ, sin θ n]``, ``θ ∈ [0, π]``.

    ``θ = atan2(|v|, w)`` keeps full precision near the identity and near 180°
    rotations. ``log(-1)`` has no axis and returns ``[π, 0, 0]``; take ``w ≥ 0``
    first when only the rotation matters.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``[w, x, y, z]``.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    return _log(check_unit(q))


def power(q: ArrayLike, t: ArrayLike) -> Quat:
    """``q^t = exp(t log q)`` for unit ``q``; ``t`` broadcasts against ``q[..., 0]``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``[w, x, y, z]``.
    t : array_like
        Exponents, broadcast against ``q[..., 0]``.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
    """
    return _pow(check_unit(q), t)


def angle(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation angle of unit ``q`` in radians, in ``[0, π]``: ``2 atan2(|v|, |w|)``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``[w, x, y, z]``.

    Returns
    -------
    numpy.ndarray, shape (...)
        Radians.
    """
    arr = check_unit(q)
    return 2.0 * np.arctan2(np.sqrt(np.einsum("...i,...i->...", arr[..., 1:], arr[..., 1:])),
                            np.abs(arr[..., 0]))


def slerp(a: ArrayLike, b: ArrayLike, t: ArrayLike) -> Quat:
    """Spherical linear interpolation ``a (a* b)^t`` on the shorter arc (eq. 6).

    ``t`` broadcasts against ``a[..., 0]``; ``t`` outside ``[0, 1]`` extrapolates
    along the same great circle.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Unit quaternions: the start (``t = 0``) and the end (``t = 1``).
    t : array_like
        Interpolation parameters, broadcast against ``a[..., 0]``.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
    """
    return _slerp(check_unit(a, "a"), check_unit(b, "b"), t)


def squad(q0: ArrayLike, q1: ArrayLike, s0: ArrayLike, s1: ArrayLike, t: ArrayLike) -> Quat:
    """Spherical quadrangle interpolation between key frames ``q0``, ``q1`` with control
    points ``s0``, ``s1`` (eq. 5): ``slerp(slerp(q0, q1, t), slerp(s0, s1, t), 2t(1-t))``.

    Parameters
    ----------
    q0, q1 : array_like, shape (..., 4)
        Unit key frames at ``t = 0`` and ``t = 1``.
    s0, s1 : array_like, shape (..., 4)
        Their control points (:func:`control_points`).
    t : array_like
        Interpolation parameters in ``[0, 1]``, broadcast against ``q0[..., 0]``.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
    """
    return _squad(check_unit(q0, "q0"), check_unit(q1, "q1"), check_unit(s0, "s0"),
                  check_unit(s1, "s1"), t)


def control_points(q: ArrayLike, backend: str = "auto") -> Quat:
    """Squad control points of a signal ``q`` of shape ``(..., N, 4)`` along axis ``-2`` (eq. 7).

    Interior samples use their two neighbours. Beyond each end the signal is
    extended by geodesic extrapolation (``q_{-1} = q_0 q_1⁻¹ q_0``), which makes
    the control point of an end sample the sample itself. ``N = 1`` returns ``q``.
    ``backend`` as in :mod:`mocapflow.native`.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternion signals, time along axis ``-2``.
    backend : {"auto", "native", "numpy"}
        Which implementation runs (:mod:`mocapflow.native`).

    Returns
    -------
    numpy.ndarray, shape (..., N, 4)
    """
    arr = _as_array(q, "q")
    if arr.ndim < 2:
        raise ParameterError(f"q must have shape (..., N, 4), got shape {arr.shape}")
    if native.use_native(backend) and arr.shape[-2] >= 2:
        flat = np.ascontiguousarray(arr.reshape((-1,) + arr.shape[-2:]))
        out = native.kernel.control_points(flat, native.threads(), UNIT_TOLERANCE)
        if out is not None:
            return out.reshape(arr.shape)
    arr = check_unit(arr)  # names the sample the kernel refused
    if arr.shape[-2] < 2:
        return arr.copy()
    first = _geodesic_extrapolate(arr[..., :1, :], arr[..., 1:2, :])
    last = _geodesic_extrapolate(arr[..., -1:, :], arr[..., -2:-1, :])
    ext = np.concatenate([first, arr, last], axis=-2)
    return _control(ext[..., :-2, :], ext[..., 1:-1, :], ext[..., 2:, :])


def interpolate(values: ArrayLike, index: ArrayLike, t: ArrayLike, controls: ArrayLike | None = None,
                backend: str = "auto") -> Quat:
    """Between samples of a signal: ``slerp(values[i], values[i+1], t)`` for each pair of
    ``index`` and ``t`` (``(M,)``), or, given the signal's ``controls`` (its
    :func:`control_points`), ``squad(values[i], values[i+1], controls[i], controls[i+1], t)``.

    ``values`` is ``(N, 4)``, every ``index`` in ``0 … N-2``; returns ``(M, 4)``.
    ``backend`` as in :mod:`mocapflow.native`.

    Parameters
    ----------
    values : array_like, shape (N, 4)
        The signal's unit quaternions.
    index : array_like of int, shape (M,)
        For each output, the sample it starts from, in ``0 … N-2``.
    t : array_like, shape (M,)
        For each output, the parameter between ``values[index]`` and ``values[index + 1]``.
    controls : array_like, shape (N, 4), optional
        The signal's squad control points; ``None`` interpolates by slerp.
    backend : {"auto", "native", "numpy"}
        Which implementation runs (:mod:`mocapflow.native`).

    Returns
    -------
    numpy.ndarray, shape (M, 4)
    """
    v = _as_array(values, "values")
    c = None if controls is None else _as_array(controls, "controls")
    i = np.asarray(index)
    tt = np.asarray(t, dtype=np.float64)
    n = v.shape[0] if v.ndim == 2 else 0
    if v.ndim != 2 or (c is not None and c.shape != v.shape):
        raise ParameterError(f"values (and controls) must have shape (N, 4), got {v.shape}"
                             + ("" if c is None else f" and {c.shape}"))
    if i.ndim != 1 or tt.shape != i.shape or not np.issubdtype(i.dtype, np.integer):
        raise ParameterError(f"index must be integers of shape (M,) and t the same shape, got "
                             f"{i.shape} {i.dtype} and {tt.shape}")
    if i.size and (i.min() < 0 or i.max() > n - 2):
        raise ParameterError(f"index must lie in 0…{n - 2} for {n} samples, got {i.min()}…{i.max()}")
    if native.use_native(backend):
        out = native.kernel.interpolate(np.ascontiguousarray(v), np.ascontiguousarray(i, dtype=np.int64),
                                        np.ascontiguousarray(tt),
                                        None if c is None else np.ascontiguousarray(c), UNIT_TOLERANCE)
        if out is not None:
            return out
    used = np.zeros((n, 1), dtype=bool)
    used[i] = used[i + 1] = True
    check_unit(np.where(used, v, identity()), "values")  # the samples used must be unit
    if c is None:
        return _slerp(v[i], v[i + 1], tt)
    check_unit(np.where(used, c, identity()), "controls")
    return _squad(v[i], v[i + 1], c[i], c[i + 1], tt)


def make_continuous(q: ArrayLike) -> Quat:
    """Hemisphere continuity along time (axis ``-2``).

    Each sample is negated where its dot product with the previous, already fixed,
    sample is negative; the first sample is kept. The rotations are unchanged.
    A NaN sample is kept and does not flip the samples after it.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Quaternion signals, time along axis ``-2``.

    Returns
    -------
    numpy.ndarray, shape (..., N, 4)
    """
    arr = _as_array(q, "q")
    if arr.ndim < 2 or arr.shape[-2] < 2:
        return arr.copy()
    d = _dot(arr[..., 1:, :], arr[..., :-1, :])
    flips = np.where(d < 0, -1.0, 1.0)
    signs = np.concatenate([np.ones(arr.shape[:-2] + (1,)), np.cumprod(flips, axis=-1)], axis=-1)
    return arr * signs[..., None]


def rotate(q: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """Rotate 3-vectors ``v`` (``(..., 3)``) by unit quaternions ``q``: ``q v q*``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``[w, x, y, z]``.
    v : array_like, shape (..., 3)
        Vectors; the leading shapes broadcast.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    qa = check_unit(q)
    va = _as_array(v, "v", last=3)
    u = qa[..., 1:]
    t = 2.0 * np.cross(u, va)
    return va + qa[..., :1] * t + np.cross(u, t)


# ---------------------------------------------------------------- conversions via scipy
def _check_sequence(seq: str) -> str:
    if (not isinstance(seq, str) or len(seq) != 3 or not (seq.isupper() or seq.islower())
            or set(seq.lower()) - set("xyz") or seq[0] == seq[1] or seq[1] == seq[2]):
        raise ParameterError(
            f"Euler sequence must be three axes from x, y, z, no axis twice in a row, all upper "
            f"case (intrinsic, e.g. 'ZXY') or all lower case (extrinsic, e.g. 'yxz'); got {seq!r}")
    return seq


def _scipy_rotation() -> type[Rotation]:
    """scipy's ``Rotation``, imported on first use (``scipy.spatial`` takes most of a second to import)."""
    from scipy.spatial.transform import Rotation

    return Rotation


def _to_rotation(q: Quat) -> Rotation:
    return _scipy_rotation().from_quat(q.reshape(-1, 4), scalar_first=True)


def _from_rotation(r: Rotation, shape: tuple[int, ...]) -> Quat:
    return r.as_quat(scalar_first=True).reshape(shape + (4,))


def from_euler(angles: ArrayLike, seq: str, degrees: bool = False) -> Quat:
    """Quaternions from Euler angles ``(..., 3)`` in sequence ``seq`` (scipy names).

    ``angles[..., k]`` is the angle about axis ``seq[k]``. A BVH channel order
    ``Zrotation Xrotation Yrotation`` is the intrinsic sequence ``"ZXY"``. Computed
    as the product of the three elementary rotations (intrinsic ``q_1 q_2 q_3``,
    extrinsic ``q_3 q_2 q_1``), which equals scipy's ``Rotation.from_euler`` and is
    several times faster on long arrays.

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        Angles about ``seq[0]``, ``seq[1]``, ``seq[2]``.
    seq : str
        Three axes, upper case for intrinsic (``"ZXY"``), lower case for extrinsic (``"zxy"``).
    degrees : bool
        Whether ``angles`` are in degrees (else radians).

    Returns
    -------
    numpy.ndarray, shape (..., 4)
    """
    seq = _check_sequence(seq)
    arr = _as_array(angles, "angles", last=3)
    if not np.all(np.isfinite(arr)):
        idx = np.unravel_index(int(np.argmax(~np.isfinite(arr).all(axis=-1))), arr.shape[:-1])
        raise ParameterError(f"Euler angles must be finite; {_sample(idx)} is not")
    half = (np.deg2rad(arr) if degrees else arr) / 2.0
    factors = []
    for k, axis in enumerate(seq.lower()):
        q = np.zeros(arr.shape[:-1] + (4,))
        q[..., 0] = np.cos(half[..., k])
        q[..., 1 + "xyz".index(axis)] = np.sin(half[..., k])
        factors.append(q)
    if seq.islower():
        factors.reverse()
    return _mul(_mul(factors[0], factors[1]), factors[2])


def to_euler(q: ArrayLike, seq: str, degrees: bool = False) -> NDArray[np.float64]:
    """Euler angles ``(..., 3)`` of unit quaternions in sequence ``seq`` (scipy names).

    Angles are in ``(-π, π]`` (the middle one in ``[-π/2, π/2]`` for Tait-Bryan
    sequences, ``[0, π]`` for proper Euler ones). At gimbal lock the third angle is
    set to 0, as scipy does; its warning is silenced here.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``[w, x, y, z]``.
    seq : str
        Three axes, upper case for intrinsic (``"ZXY"``), lower case for extrinsic (``"zxy"``).
    degrees : bool
        Whether to return degrees (else radians).

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    seq = _check_sequence(seq)
    arr = check_unit(q)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*[Gg]imbal lock.*")
        out = _to_rotation(arr).as_euler(seq, degrees=degrees)
    return out.reshape(arr.shape[:-1] + (3,))


def from_matrix(m: ArrayLike) -> Quat:
    """Quaternions (``w ≥ 0``) from rotation matrices ``(..., 3, 3)``.

    Parameters
    ----------
    m : array_like, shape (..., 3, 3)
        Rotation matrices.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
    """
    arr = np.asarray(m, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-2:] != (3, 3):
        raise ParameterError(f"m must have shape (..., 3, 3), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError("rotation matrices must be finite")
    r = _scipy_rotation().from_matrix(arr.reshape(-1, 3, 3))
    return _positive_w(_from_rotation(r, arr.shape[:-2]))


def to_matrix(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``[w, x, y, z]``.

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
    """
    arr = check_unit(q)
    return _to_rotation(arr).as_matrix().reshape(arr.shape[:-1] + (3, 3))


def from_rotvec(v: ArrayLike, degrees: bool = False) -> Quat:
    """Quaternions from rotation vectors ``(..., 3)`` (axis × angle): ``exp(v / 2)``.

    Parameters
    ----------
    v : array_like, shape (..., 3)
        Rotation vectors: the axis scaled by the angle.
    degrees : bool
        Whether the angles are in degrees (else radians).

    Returns
    -------
    numpy.ndarray, shape (..., 4)
    """
    arr = _as_array(v, "v", last=3)
    return exp(np.deg2rad(arr) / 2.0 if degrees else arr / 2.0)


def to_rotvec(q: ArrayLike, degrees: bool = False) -> NDArray[np.float64]:
    """Rotation vectors ``(..., 3)`` of unit quaternions, angle in ``[0, π]``: ``2 log(q)`` with ``w ≥ 0``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``[w, x, y, z]``.
    degrees : bool
        Whether to return the angles in degrees (else radians).

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    out = 2.0 * _log(_positive_w(check_unit(q)))
    return np.rad2deg(out) if degrees else out

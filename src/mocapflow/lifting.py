"""The SQUAD quaternion lifting scheme: a multiresolution transform of orientations.

Conventions follow ``docs/lifting.md`` of the project's shared documents exactly:

- Input ``q`` of shape ``(..., N, 4)``, scalar first, time on axis ``-2``, any
  ``N ≥ 1``; leading axes are transformed independently. It is first made
  hemisphere-continuous.
- One forward step splits ``x`` into evens ``e_k = x_{2k}`` (``m = ⌈n/2⌉``) and odds
  ``o_k = x_{2k+1}``; predicts ``p_k = squad(e_k, e_{k+1}, s_k, s_{k+1}, ½)`` with
  ``s_k`` the control point of ``e_k`` among the evens; stores the detail
  ``d_k = o_k p_k⁻¹`` with ``w ≥ 0``; updates ``e'_k = d_k^{½} e_k`` (the last even
  passes unchanged when ``n`` is odd).
- Beyond the ends the evens are extended geodesically:
  ``e_{-1} = e_0 e_1⁻¹ e_0``, ``e_m = e_{m-1} e_{m-2}⁻¹ e_{m-1}``,
  ``e_{m+1} = e_m e_{m-1}⁻¹ e_m`` (each ``w ≥ 0``); a single even is its own extension.
- A signal of length ``n`` sits at level ``J = ⌈log2 n⌉``; the first step yields the
  details of level ``J-1`` (the finest), the next of ``J-2``, and so on.
- ``update="symmetric"`` (an option beyond the paper) uses both neighbouring
  details, ``e'_k = d_k^{¼} d_{k-1}^{¼} e_k``, the quaternion form of CDF 5/3.

At ``t = ½`` every slerp is a normalised sum and ``d^{½} = (1 + d)/|1 + d|`` for
``w ≥ 0``, so prediction and update need no trigonometry; only the control
points use ``log``/``exp``. The results equal the general formulas to rounding.

PyWavelets cannot host this transform (no lifting, no quaternions, no odd-length
rule of our own), hence this module.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mocapflow.atomic import atomic_write
from mocapflow.errors import FormatError, ParameterError
from mocapflow.quaternion import (UNIT_TOLERANCE, _conj, _control, _geodesic_extrapolate, _half_slerp,
                                  _mul, _normalize, _positive_w, check_unit, identity, make_continuous)

from mocapflow.native import BACKENDS, kernel as _native, threads as _threads, use_native as _use_native

__all__ = ["UPDATES", "Decomposition", "forward", "inverse", "forward_step", "inverse_step",
           "max_levels", "top_level", "predict", "check_signal", "BACKENDS"]

UPDATES = ("paper", "symmetric")
"""The update rules offered: the paper's one-sided ``"paper"`` (default) and ``"symmetric"``."""

_NPZ_FORMAT = "mocapflow-lifting"
_NPZ_VERSION = 1


def top_level(n: int) -> int:
    """Resolution level ``J = ⌈log2 n⌉`` of a signal of ``n`` samples (0 for ``n = 1``).

    Parameters
    ----------
    n : int
        Number of samples, ``n ≥ 1``.

    Returns
    -------
    int
    """
    return 0 if n <= 1 else math.ceil(math.log2(n))


def max_levels(n: int) -> int:
    """How many forward steps a signal of ``n`` samples allows (until one sample is left).

    Parameters
    ----------
    n : int
        Number of samples, ``n ≥ 1``.

    Returns
    -------
    int
    """
    steps = 0
    while n > 1:
        n = (n + 1) // 2
        steps += 1
    return steps


# ---------------------------------------------------------------- one step
def _sqrt_positive(d: NDArray) -> NDArray:
    """``d^{½}`` for ``w ≥ 0``: ``(1 + d)/|1 + d|``."""
    return _normalize(d + identity())


def _extend(e: NDArray) -> NDArray:
    """``[e_{-1}, e_0 … e_{m-1}, e_m, e_{m+1}]`` by geodesic extrapolation, shape ``(..., m+3, 4)``."""
    if e.shape[-2] == 1:
        return np.concatenate([e, e, e, e], axis=-2)
    before = _geodesic_extrapolate(e[..., :1, :], e[..., 1:2, :])
    after1 = _geodesic_extrapolate(e[..., -1:, :], e[..., -2:-1, :])
    after2 = _geodesic_extrapolate(after1, e[..., -1:, :])
    return np.concatenate([before, e, after1, after2], axis=-2)


def predict(evens: NDArray, count: int) -> NDArray:
    """Squad predictions ``p_0 … p_{count-1}`` of the odds lying between the evens.

    ``p_k = squad(e_k, e_{k+1}, s_k, s_{k+1}, ½)``; ``count`` is ``m`` or ``m - 1``.

    Parameters
    ----------
    evens : numpy.ndarray, shape (..., m, 4)
        The even samples (unit quaternions, hemisphere-continuous).
    count : int
        How many odds to predict: ``m`` (the last one past the last even, by the signal's geodesic
        extension) or ``m - 1``.

    Returns
    -------
    numpy.ndarray, shape (..., count, 4)
    """
    ext = _extend(evens)
    m = evens.shape[-2]
    # control points s_0 … s_m from the extended evens' neighbours
    s = _control(ext[..., 0:m + 1, :], ext[..., 1:m + 2, :], ext[..., 2:m + 3, :])
    keys = _half_slerp(ext[..., 1:count + 1, :], ext[..., 2:count + 2, :])
    ctrl = _half_slerp(s[..., :count, :], s[..., 1:count + 1, :])
    return _half_slerp(keys, ctrl)  # 2t(1-t) = ½ at t = ½


def _update_factors(d: NDArray, m: int, update: str) -> NDArray:
    """The left factor applied to each of the ``m`` evens by the update, shape ``(..., m, 4)``."""
    pad = identity(d.shape[:-2] + (m - d.shape[-2],))
    if update == "paper":
        return np.concatenate([_sqrt_positive(d), pad], axis=-2)
    quarter = _sqrt_positive(_sqrt_positive(d))  # d^{¼}
    right = np.concatenate([quarter, pad], axis=-2)                        # d_k^{¼}
    left = np.concatenate([identity(d.shape[:-2] + (1,)), quarter], axis=-2)[..., :m, :]  # d_{k-1}^{¼}
    return _mul(right, left)


def _check_update(update: str) -> str:
    if update not in UPDATES:
        raise ParameterError(f"update must be one of {UPDATES}, got {update!r}")
    return update


def forward_step(x: ArrayLike, update: str = "paper") -> tuple[NDArray, NDArray]:
    """One lifting step on ``x`` ``(..., n, 4)``, ``n ≥ 2``: returns ``(coarse, detail)``.

    ``coarse`` has ``⌈n/2⌉`` samples, ``detail`` ``⌊n/2⌋`` (``w ≥ 0``). ``x`` should be
    hemisphere-continuous (:func:`forward` makes it so).

    Parameters
    ----------
    x : array_like, shape (..., n, 4)
        Unit quaternions, time on axis -2.
    update : {"paper", "symmetric"}
        The update rule (as in :func:`forward`).

    Returns
    -------
    coarse : numpy.ndarray, shape (..., ⌈n/2⌉, 4)
    detail : numpy.ndarray, shape (..., ⌊n/2⌋, 4)
    """
    arr = check_unit(x)
    _check_update(update)
    if arr.ndim < 2 or arr.shape[-2] < 2:
        raise ParameterError(f"a lifting step needs at least 2 samples on axis -2, got shape {arr.shape}")
    return _forward_step(arr, update)


def _forward_step(x: NDArray, update: str) -> tuple[NDArray, NDArray]:
    e, o = x[..., 0::2, :], x[..., 1::2, :]
    p = predict(e, o.shape[-2])
    d = _positive_w(_mul(o, _conj(p)))
    coarse = _mul(_update_factors(d, e.shape[-2], update), e)
    return coarse, d


def inverse_step(coarse: ArrayLike, detail: ArrayLike, update: str = "paper") -> NDArray:
    """Undo one lifting step: ``(..., m, 4)`` coarse and ``(..., m or m-1, 4)`` details → ``x``.

    Parameters
    ----------
    coarse : array_like, shape (..., m, 4)
        The coarse samples of a step.
    detail : array_like, shape (..., m or m-1, 4)
        Its details.
    update : {"paper", "symmetric"}
        The update rule the step was made with.

    Returns
    -------
    numpy.ndarray, shape (..., 2m or 2m-1, 4)
    """
    c = check_unit(coarse, "coarse")
    d = check_unit(detail, "detail")
    _check_update(update)
    m, k = c.shape[-2], d.shape[-2]
    if k not in (m, m - 1) or c.shape[:-2] != d.shape[:-2]:
        raise ParameterError(f"detail of shape {d.shape} does not fit coarse of shape {c.shape}: "
                             "expected as many or one fewer samples and the same leading axes")
    return _inverse_step(c, _positive_w(d), update)


def _inverse_step(c: NDArray, d: NDArray, update: str) -> NDArray:
    m, k = c.shape[-2], d.shape[-2]
    e = _mul(_conj(_update_factors(d, m, update)), c)
    o = _mul(d, predict(e, k))
    x = np.empty(c.shape[:-2] + (m + k, 4))
    x[..., 0::2, :] = e
    x[..., 1::2, :] = o
    return x


# ---------------------------------------------------------------- the decomposition
@dataclass(frozen=True, eq=False)
class Decomposition:
    """A signal after ``L`` lifting steps.

    Attributes
    ----------
    coarse : ndarray, shape (..., m_L, 4)
        The coarse approximation left after the last step.
    details : dict[int, ndarray]
        Details per level number (``J-1`` the finest … ``J-L``), each ``(..., k, 4)``, ``w ≥ 0``.
    length : int
        The original number of samples ``N``.
    update : str
        The update rule used (``"paper"`` or ``"symmetric"``).
    """

    coarse: NDArray[np.float64]
    details: dict[int, NDArray[np.float64]] = field(default_factory=dict)
    length: int = 1
    update: str = "paper"
    # the kernel's packed array (B, N, 4) this decomposition views, with the views it
    # handed out: (packed, coarse, ((level, details), ...)); set by the kernel's forward
    _packed: tuple | None = field(default=None, init=False, repr=False)

    def __getstate__(self) -> dict:
        # copies (pickle, copy, deepcopy) hold their own arrays, not views of the kernel's
        return {**self.__dict__, "_packed": None}

    @property
    def top_level(self) -> int:
        """``J = ⌈log2 N⌉``, the level of the original signal."""
        return top_level(self.length)

    @property
    def levels(self) -> list[int]:
        """Level numbers that hold details, finest first."""
        return sorted(self.details, reverse=True)

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The leading batch axes of the decomposed signals (the coarse signal's shape without ``(M, 4)``)."""
        return self.coarse.shape[:-2]

    @property
    def n_details(self) -> int:
        """Number of detail quaternions per batch signal."""
        return sum(d.shape[-2] for d in self.details.values())

    def with_details(self, details: dict[int, NDArray]) -> "Decomposition":
        """A copy with some levels' details replaced (shapes must match).

        Parameters
        ----------
        details : dict of int to array_like
            Level -> its new details, each of the shape of the level's details.

        Returns
        -------
        Decomposition

        Raises
        ------
        ParameterError
            If a level is not in the decomposition or a shape differs.
        """
        new = dict(self.details)
        for level, arr in details.items():
            if level not in new or np.shape(arr) != new[level].shape:
                raise ParameterError(f"level {level} details must have shape "
                                     f"{new.get(level, np.empty(0)).shape}, got {np.shape(arr)}")
            new[level] = np.asarray(arr, dtype=np.float64)
        return replace(self, details=new)

    def zeroed(self, levels: "list[int] | tuple[int, ...]") -> "Decomposition":
        """A copy with the details of ``levels`` set to the identity ``[1, 0, 0, 0]``.

        Parameters
        ----------
        levels : list of int
            Levels of the decomposition (:attr:`levels`).

        Returns
        -------
        Decomposition

        Raises
        ------
        ParameterError
            If a level is not in the decomposition.
        """
        unknown = sorted(set(levels) - set(self.details))
        if unknown:
            raise ParameterError(f"levels {unknown} are not in this decomposition; it has {self.levels}")
        return self.with_details({lv: identity(self.details[lv].shape[:-1]) for lv in levels})

    def save(self, path: str | os.PathLike) -> None:
        """Write to ``.npz`` losslessly (float64 arrays plus a JSON header), atomically.

        Parameters
        ----------
        path : str or os.PathLike
            The file to write (``.npz``).
        """
        meta = {"format": _NPZ_FORMAT, "version": _NPZ_VERSION, "length": self.length,
                "update": self.update, "levels": self.levels}
        arrays = {f"detail_{lv}": d for lv, d in self.details.items()}
        with atomic_write(path, "wb") as fh:
            np.savez(fh, coarse=self.coarse, meta=np.array(json.dumps(meta)), **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Decomposition":
        """Read a decomposition written by :meth:`save`; :class:`FormatError` if it is not one.

        Parameters
        ----------
        path : str or os.PathLike
            A file written by :meth:`save`.

        Returns
        -------
        Decomposition

        Raises
        ------
        FormatError
            If the file is not one, or cannot be read.
        """
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                if meta.get("format") != _NPZ_FORMAT:
                    raise FormatError("not a mocapflow lifting decomposition", str(path))
                if meta.get("version") != _NPZ_VERSION:
                    raise FormatError(f"unsupported decomposition version {meta.get('version')!r}", str(path))
                details = {int(lv): z[f"detail_{lv}"] for lv in meta["levels"]}
                return cls(coarse=z["coarse"], details=details, length=int(meta["length"]),
                           update=str(meta["update"]))
        except FormatError:
            raise
        except (OSError, ValueError, KeyError, json.JSONDecodeError) as exc:
            raise FormatError(f"cannot read decomposition: {exc}", str(path)) from None


def _check_shape(q: ArrayLike) -> NDArray:
    """``q`` as a float64 array of shape ``(..., N, 4)``, ``N ≥ 1`` (its norms are checked
    by the kernel as it reads them, or by :func:`check_unit` on the numpy path)."""
    try:
        arr = np.asarray(q, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"q must be an array of quaternions: {exc}") from None
    if arr.ndim < 2 or arr.shape[-1] != 4:
        raise ParameterError(f"q must have shape (..., N, 4) with time on axis -2, got shape {np.shape(q)}")
    if arr.shape[-2] < 1:
        raise ParameterError("q must hold at least one sample")
    return arr


def check_signal(q: ArrayLike) -> NDArray:
    """``q`` as a float64 ``(..., N, 4)`` array of unit quaternions, ``N ≥ 1``, or
    :class:`ParameterError` naming what is wrong.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        The signal.

    Returns
    -------
    numpy.ndarray, shape (..., N, 4)
    """
    return check_unit(_check_shape(q))


def forward(q: ArrayLike, levels: int | None = None, update: str = "paper",
            backend: str = "auto") -> Decomposition:
    """Forward SQUAD lifting transform.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternions, time on axis -2, ``N ≥ 1``.
    levels : int, optional
        Number of steps; ``None`` goes as deep as the length allows
        (``max_levels(N) = ⌈log2 N⌉``, leaving one coarse sample).
    update : {"paper", "symmetric"}
        The update rule.
    backend : {"auto", "native", "numpy"}
        Implementation (see :mod:`mocapflow.native`); the results agree to 1e-12.

    Returns
    -------
    Decomposition

    Examples
    --------
    >>> import numpy as np
    >>> from mocapflow import quaternion as Q, lifting as L
    >>> q = Q.from_euler(np.c_[np.linspace(0, 1, 512), np.zeros((512, 2))], "ZXY")
    >>> dec = L.forward(q)
    >>> dec.levels[:3], dec.details[8].shape
    ([8, 7, 6], (256, 4))
    >>> bool(np.allclose(np.abs(np.sum(L.inverse(dec) * q, axis=-1)), 1))
    True
    """
    arr = _check_shape(q)
    _check_update(update)
    n = arr.shape[-2]
    deepest = max_levels(n)
    if levels is None:
        levels = deepest
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or not 0 <= levels <= deepest:
        raise ParameterError(f"levels must be an integer from 0 to {deepest} for a signal of {n} samples "
                             f"(or None for all), got {levels!r}")
    if _use_native(backend):
        return _forward_native(arr, int(levels), update)
    x = make_continuous(check_unit(arr))
    details: dict[int, NDArray] = {}
    level = top_level(n)
    for _ in range(int(levels)):
        x, d = _forward_step(x, update)
        level -= 1
        details[level] = d
    return Decomposition(coarse=x, details=details, length=n, update=update)


def inverse(decomposition: Decomposition, backend: str = "auto") -> NDArray[np.float64]:
    """Inverse transform: the signal ``(..., N, 4)``, hemisphere-continuous.

    Exact up to the sign of each quaternion (≤ 1e-12 rad in float64). ``backend`` as
    in :func:`forward`.

    Parameters
    ----------
    decomposition : Decomposition
        What :func:`forward` returned (or a modified copy).
    backend : {"auto", "native", "numpy"}
        Implementation (see :mod:`mocapflow.native`).

    Returns
    -------
    numpy.ndarray, shape (..., N, 4)
    """
    if not isinstance(decomposition, Decomposition):
        raise ParameterError(f"expected a Decomposition, got {type(decomposition).__name__}")
    dec = decomposition
    _check_update(dec.update)
    if _use_native(backend):
        return _inverse_native(dec)
    x = check_unit(dec.coarse, "coarse")
    for level in sorted(dec.details):
        d = check_unit(dec.details[level], f"details[{level}]")
        m, k = x.shape[-2], d.shape[-2]
        if k not in (m, m - 1) or x.shape[:-2] != d.shape[:-2]:
            raise ParameterError(f"details of level {level} (shape {d.shape}) do not fit the coarse "
                                 f"signal of shape {x.shape}")
        x = _inverse_step(x, _positive_w(d), dec.update)
    if x.shape[-2] != dec.length:
        raise ParameterError(f"decomposition reconstructs {x.shape[-2]} samples but records length "
                             f"{dec.length}")
    return make_continuous(x)


# ---------------------------------------------------------------- the native kernel
def _lengths(n: int, levels: int) -> list[int]:
    """Coarse lengths ``n_0 = N, n_1 … n_L`` after each step."""
    out = [n]
    for _ in range(levels):
        out.append((out[-1] + 1) // 2)
    return out


def _forward_native(arr: NDArray, levels: int, update: str) -> Decomposition:
    """:func:`forward` through the kernel, which also checks the norms. It returns the
    packed layout ``[coarse | details of the deepest step | … | finest details]`` per
    signal; the decomposition's arrays are views into it (no copy)."""
    n, batch = arr.shape[-2], arr.shape[:-2]
    flat = np.ascontiguousarray(arr.reshape((-1, n, 4)))
    packed = _native.forward(flat, levels, update == "symmetric", _threads(), UNIT_TOLERANCE)
    if packed is None:  # some sample is not unit: name it
        check_unit(arr)
        raise ParameterError(f"q must hold unit quaternions [w, x, y, z] (norm within {UNIT_TOLERANCE})")
    view = packed.reshape(batch + (n, 4))
    lens = _lengths(n, levels)
    top = top_level(n)
    details = {top - 1 - i: view[..., lens[i + 1]:lens[i], :] for i in range(levels)}
    dec = Decomposition(coarse=view[..., :lens[-1], :], details=details, length=n, update=update)
    object.__setattr__(dec, "_packed", (packed, dec.coarse, tuple(details.items())))
    return dec


def _inverse_native(dec: Decomposition) -> NDArray[np.float64]:
    """:func:`inverse` through the kernel, with the checks of the reference path: shapes
    here, norms in the kernel (and, when one fails, :func:`_check_parts` names it)."""
    flat = _kernel_layout(dec)
    if flat is None:
        parts = [_as_part(dec.coarse, "coarse")] + [_as_part(dec.details[lv], f"details[{lv}]")
                                                     for lv in sorted(dec.details)]
        batch, n = parts[0].shape[:-2], parts[0].shape[-2]
        for level, d in zip(sorted(dec.details), parts[1:]):
            k = d.shape[-2]
            if k not in (n, n - 1) or d.shape[:-2] != batch:
                raise ParameterError(f"details of level {level} (shape {d.shape}) do not fit the coarse "
                                     f"signal of shape {batch + (n, 4)}")
            if k == 0:  # a step from one sample to one: not a layout the kernel produces
                return inverse(dec, backend="numpy")
            n += k
        if n != dec.length:
            raise ParameterError(f"decomposition reconstructs {n} samples but records length {dec.length}")
        # edited or loaded: gather the parts into the kernel's layout
        flat = np.concatenate(parts, axis=-2).reshape((-1, n, 4))
    out = _native.inverse(flat, len(dec.details), dec.update == "symmetric", _threads(), UNIT_TOLERANCE)
    if out is None:
        _check_parts(dec)
        raise ParameterError(f"decomposition must hold unit quaternions (norm within {UNIT_TOLERANCE})")
    return out.reshape(dec.coarse.shape[:-2] + (dec.length, 4))


def _kernel_layout(dec: Decomposition) -> NDArray | None:
    """The kernel's packed array ``(B, N, 4)`` when ``dec`` still holds exactly the views
    :func:`_forward_native` made of it (their values may have been edited in place: the
    kernel checks them), else ``None``."""
    if dec._packed is None:
        return None
    packed, coarse, details = dec._packed
    if dec.coarse is not coarse or coarse.base is not packed or len(dec.details) != len(details):
        return None
    if any(dec.details.get(level) is not d for level, d in details):
        return None
    return packed


def _as_part(x: ArrayLike, name: str) -> NDArray:
    """A decomposition's array as float64 ``(..., n, 4)``."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-1] != 4:
        raise ParameterError(f"{name} must have shape (..., n, 4), got shape {arr.shape}")
    return arr


def _check_parts(dec: Decomposition) -> None:
    """Raise :class:`ParameterError` naming the first quaternion of ``dec`` that is not unit."""
    check_unit(dec.coarse, "coarse")
    for level in sorted(dec.details):
        check_unit(dec.details[level], f"details[{level}]")

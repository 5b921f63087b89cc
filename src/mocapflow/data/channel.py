"""Channels: values sampled over time, with interpolation and extrapolation.

A :class:`Channel` holds ``values`` of shape ``(N, *component_shape)`` (time on
axis 0, which is axis -2 for the ``(N, 4)`` quaternion and ``(N, 3)`` vector
channels) sampled either uniformly (``rate`` in Hz and ``start`` in seconds) or
at explicit, strictly increasing ``times`` (seconds).

Missing samples are NaN. Interpolation never invents values inside a gap: a
time whose bracketing samples include a NaN gives NaN, unless
:meth:`Channel.fill_gaps` was asked for first.

Interpolation methods (``at(t, interpolation=...)``)
    ``nearest``, ``linear``, ``cubic`` (scipy ``CubicSpline``, not-a-knot) for
    every channel; ``slerp`` and ``squad`` for :class:`QuaternionChannel`
    (whose default is ``slerp``).
Extrapolation methods (``at(t, extrapolation=...)``)
    ``hold`` (first/last value), ``linear`` (continue the first/last segment;
    for quaternions the first/last relative rotation, as a geodesic),
    ``periodic`` (period ``N / rate``, or ``times[-1] - times[0]`` for explicit
    times), ``nan`` and ``error`` (:class:`~mocapflow.errors.ParameterError`).
"""

from __future__ import annotations

import numpy as np

from mocapflow.data.checks import flag, float_array, rate_hz
from mocapflow.data.registry import register_type
from mocapflow.errors import ParameterError

__all__ = ["Channel", "ScalarChannel", "VectorChannel", "QuaternionChannel",
           "INTERPOLATIONS", "EXTRAPOLATIONS"]

#: The ``interpolation`` values :meth:`Channel.at` takes (quaternion channels add ``slerp`` and ``squad``).
INTERPOLATIONS = ("nearest", "linear", "cubic")
#: The ``extrapolation`` values :meth:`Channel.at` takes outside the sampled times.
EXTRAPOLATIONS = ("hold", "linear", "periodic", "nan", "error")


def _q():
    from mocapflow import quaternion  # imported late: the algebra layer may load after data

    return quaternion


@register_type("mocapflow.Channel", "Values sampled over time (uniform or explicit times), with a unit")
class Channel:
    """Values over time.

    Parameters
    ----------
    values : array_like, shape (N, ...)
        Samples; time on axis 0. NaN marks a missing sample.
    rate : float, optional
        Sampling rate in Hz, for uniform sampling (give ``rate`` or ``times``).
    start : float, default 0
        Time of the first sample in seconds (uniform sampling).
    times : array_like, shape (N,), optional
        Explicit, strictly increasing sample times in seconds.
    name : str, optional
    unit : str, optional
        Unit of the values (``"mm"``, ``"rad"``, ``"N"`` ...).
    """

    interpolations = INTERPOLATIONS
    default_interpolation = "linear"
    component_shape: tuple[int, ...] | None = None

    def __init__(self, values, rate: float | None = None, start: float = 0.0, times=None,
                 name: str = "", unit: str = "") -> None:
        values = float_array(values, name="channel values")
        if values.ndim == 0:
            raise ParameterError("channel values must have a time axis (shape (N, ...)); got a scalar")
        if self.component_shape is not None and values.shape[1:] != self.component_shape:
            raise ParameterError(f"{type(self).__name__} values must have shape (N, "
                                 f"{', '.join(map(str, self.component_shape))}); got {values.shape}")
        self.values = values
        self.name = str(name)
        self.unit = str(unit)
        if (rate is None) == (times is None):
            raise ParameterError("give exactly one of rate (uniform sampling, Hz) or times (seconds)")
        if rate is not None:
            rate = rate_hz(rate)
            self._rate: float | None = rate
            self._start = float(start)
            self._times = None
        else:
            times = float_array(times, name="times")
            if times.shape != (values.shape[0],):
                raise ParameterError(f"times must have shape ({values.shape[0]},) to match the values; "
                                     f"got {times.shape}")
            if times.size and not np.all(np.isfinite(times)):
                raise ParameterError("times must be finite")
            if times.size > 1 and np.any(np.diff(times) <= 0):
                raise ParameterError("times must be strictly increasing")
            self._rate = None
            self._times = times
            self._start = float(times[0]) if times.size else 0.0

    # ------------------------------------------------------------------ time axis
    @property
    def uniform(self) -> bool:
        """True when sampled at a constant rate."""
        return self._rate is not None

    @property
    def rate(self) -> float | None:
        """Sampling rate in Hz, or ``None`` for explicit times."""
        return self._rate

    @property
    def start(self) -> float:
        """Time of the first sample (s)."""
        return self._start

    @property
    def times(self) -> np.ndarray:
        """Sample times in seconds, shape (N,)."""
        if self._times is not None:
            return self._times
        return self._start + np.arange(len(self)) / self._rate

    @property
    def end(self) -> float:
        """Time of the last sample (s)."""
        if len(self) == 0:
            return self._start
        return float(self.times[-1])

    @property
    def duration(self) -> float:
        """``end - start`` in seconds."""
        return self.end - self.start

    def __len__(self) -> int:
        return int(self.values.shape[0])

    @property
    def shape(self) -> tuple[int, ...]:
        """The shape of :attr:`values`: ``(N, ...)``, samples first."""
        return self.values.shape

    def __repr__(self) -> str:
        when = f"rate={self._rate:g} Hz, start={self._start:g} s" if self.uniform else "explicit times"
        return (f"{type(self).__name__}(name={self.name!r}, shape={self.values.shape}, {when}, "
                f"unit={self.unit!r})")

    def _repr_html_(self) -> str:
        """The notebook display: a summary and a small time plot (:func:`mocapflow.display.html`)."""
        from mocapflow.display import html

        return html(self)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return (self.name == other.name and self.unit == other.unit and self.uniform == other.uniform
                and self.values.shape == other.values.shape
                and np.array_equal(self.values, other.values, equal_nan=True)
                and np.array_equal(self.times, other.times))

    __hash__ = None  # type: ignore[assignment]

    def _like(self, values, rate=None, start=0.0, times=None) -> "Channel":
        """A new channel of the same type, name and unit."""
        return type(self)(values, rate=rate, start=start, times=times, name=self.name, unit=self.unit)

    # ------------------------------------------------------------------ filters (mocapflow.analysis.filters)
    @property
    def samples(self) -> np.ndarray:
        """The values, time on axis 0: what the filters of :mod:`mocapflow.analysis.filters` filter."""
        return self.values

    def with_samples(self, samples, rate: float | None = None) -> "Channel":
        """The same channel (name, unit, start) with new samples, at ``rate`` Hz if given (uniform only).

        Parameters
        ----------
        samples : array_like
            The new values, ``(N, ...)`` with this channel's sample shape.
        rate : float, optional
            Their rate in Hz; ``None`` keeps this channel's rate.

        Returns
        -------
        Channel
            Of this channel's type.

        Raises
        ------
        ParameterError
            If this channel has explicit times (not a rate).
        """
        if not self.uniform:
            raise ParameterError(f"channel {self.name!r} has explicit times; resample it to a rate first "
                                 "(channel.resample(rate))")
        return self._like(samples, rate=self._rate if rate is None else rate, start=self._start)

    # ------------------------------------------------------------------ interop
    def _components(self) -> list[str]:
        """The names of the value components: ``x y z`` for vectors, ``w x y z`` for quaternions."""
        return {(): [], (3,): ["x", "y", "z"], (4,): ["w", "x", "y", "z"]}.get(
            self.values.shape[1:], [str(i) for i in range(int(np.prod(self.values.shape[1:])))])

    def to_pandas(self):
        """The samples as a :class:`pandas.DataFrame` indexed by ``time`` (s), NaN kept.

        One column named after the channel (``"value"`` when unnamed) for a scalar channel, else
        ``"<name>.x" ".y" ".z"`` (``.w`` first for a quaternion). ``attrs``: ``unit``, ``rate`` (Hz,
        ``None`` for explicit times) and ``units`` (column to unit). Needs pandas
        (``pip install "mocapflow[interop]"``).
        """
        from mocapflow.display.optional import require

        pd = require("pandas", f"{type(self).__name__}.to_pandas")
        name = self.name or "value"
        parts = self._components()
        columns = [f"{name}.{p}" for p in parts] if parts else [name]
        frame = pd.DataFrame(self.values.reshape(len(self), -1).copy(), columns=columns,
                             index=pd.Index(self.times, name="time"))
        frame.attrs.update(unit=self.unit, rate=self.rate, units={c: self.unit for c in columns})
        return frame

    def to_xarray(self):
        """The samples as an :class:`xarray.DataArray` with dims ``("time",)`` (scalar) or
        ``("time", "component")`` (``x y z``, or ``w x y z`` for a quaternion); ``time`` in seconds,
        NaN kept, ``attrs`` ``unit`` and (uniform sampling) ``rate`` (Hz). Needs xarray."""
        from mocapflow.display.optional import require

        xr = require("xarray", f"{type(self).__name__}.to_xarray")
        parts = self._components()
        dims = ("time", "component") if parts else ("time",)
        coords = {"time": self.times, **({"component": parts} if parts else {})}
        attrs = {"unit": self.unit, **({"rate": self.rate} if self.uniform else {})}
        return xr.DataArray(self.values.reshape(len(self), *([len(parts)] if parts else [])).copy(), dims=dims,
                            coords=coords, attrs=attrs, name=self.name or None)

    def copy(self) -> "Channel":
        """A channel of the same kind with copies of the values (and the times of an explicit-time channel)."""
        if self.uniform:
            return self._like(self.values.copy(), rate=self._rate, start=self._start)
        return self._like(self.values.copy(), times=self._times.copy())

    @property
    def nan_fraction(self) -> float:
        """Share of samples (rows) with any NaN component."""
        if len(self) == 0:
            return 0.0
        bad = np.isnan(self.values.reshape(len(self), -1)).any(axis=1)
        return float(bad.mean())

    # ------------------------------------------------------------------ evaluation
    def _positions(self, t: np.ndarray) -> np.ndarray:
        """Fractional sample positions of times ``t`` (may lie outside [0, N-1])."""
        if self.uniform:
            return (t - self._start) * self._rate
        times = self._times
        n = times.size
        if n == 1:
            return np.zeros_like(t)
        i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, n - 2)
        return i + (t - times[i]) / (times[i + 1] - times[i])

    def _period(self) -> float:
        if self.uniform:
            return len(self) / self._rate
        return float(self._times[-1] - self._times[0])

    def at(self, t, interpolation: str | None = None, extrapolation: str = "hold") -> np.ndarray:
        """Values at times ``t`` (seconds).

        Parameters
        ----------
        t : float or array_like, shape (M,)
        interpolation : {'nearest', 'linear', 'cubic'} (+ 'slerp', 'squad' for quaternions)
        extrapolation : {'hold', 'linear', 'periodic', 'nan', 'error'}

        Returns
        -------
        ndarray, shape (M, ...) (or the component shape for a scalar ``t``)
        """
        interpolation = interpolation or self.default_interpolation
        if interpolation not in self.interpolations:
            raise ParameterError(f"interpolation must be one of {list(self.interpolations)} for "
                                 f"{type(self).__name__}; got {interpolation!r}")
        if extrapolation not in EXTRAPOLATIONS:
            raise ParameterError(f"extrapolation must be one of {list(EXTRAPOLATIONS)}; got {extrapolation!r}")
        scalar = np.ndim(t) == 0
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if t.ndim != 1:
            raise ParameterError(f"times must be a scalar or a 1-D array; got shape {t.shape}")
        n = len(self)
        if n == 0:
            raise ParameterError("cannot evaluate an empty channel")
        if np.isnan(t).any():
            raise ParameterError("evaluation times must not be NaN")
        t0, t1 = self.start, self.end
        outside = (t < t0) | (t > t1)
        if extrapolation == "error" and outside.any():
            bad = t[outside]
            raise ParameterError(f"times {bad.min():g}..{bad.max():g} s lie outside the channel's "
                                 f"[{t0:g}, {t1:g}] s and extrapolation='error'")
        if extrapolation == "periodic":
            period = self._period()
            if period <= 0:
                tt = np.full_like(t, t0)
            else:
                tt = t0 + np.mod(t - t0, period)
            if self.uniform:
                pos = (tt - t0) * self._rate  # may fall in (N-1, N): wrap segment to the first sample
            else:
                pos = self._positions(np.minimum(tt, t1))
            out = self._evaluate_periodic(pos, interpolation)
        else:
            pos = self._positions(t)
            pos_in = np.clip(pos, 0.0, n - 1.0)
            out = self._evaluate(pos_in, interpolation)
            if outside.any():
                if extrapolation == "nan":
                    out[outside] = np.nan
                elif extrapolation == "linear" and n > 1:
                    lo = t < t0
                    hi = t > t1
                    if lo.any():
                        out[lo] = self._extrapolate(0, 1, pos[lo])
                    if hi.any():
                        out[hi] = self._extrapolate(n - 2, n - 1, pos[hi] - (n - 2))
        return out[0] if scalar else out

    __call__ = at

    def _evaluate_periodic(self, pos: np.ndarray, interpolation: str) -> np.ndarray:
        n = len(self)
        if not self.uniform or n == 1:
            return self._evaluate(np.clip(pos, 0.0, n - 1.0), interpolation)
        # treat the sequence as cyclic: append the first sample one period later
        ext = self._like(np.concatenate([self.values, self.values[:1]]), rate=self._rate, start=self._start)
        return ext._evaluate(np.clip(pos, 0.0, float(n)), interpolation)

    def _extrapolate(self, i: int, j: int, f: np.ndarray) -> np.ndarray:
        a, b = self.values[i], self.values[j]
        f = f.reshape((-1,) + (1,) * (self.values.ndim - 1))
        return a + f * (b - a)

    def _gap_mask(self, pos: np.ndarray) -> np.ndarray:
        """True where the samples bracketing ``pos`` include a NaN (per time)."""
        n = len(self)
        bad = np.isnan(self.values.reshape(n, -1)).any(axis=1)
        if not bad.any():
            return np.zeros(pos.shape, bool)
        i = np.floor(pos).astype(np.intp)
        i = np.clip(i, 0, n - 1)
        j = np.clip(np.ceil(pos).astype(np.intp), 0, n - 1)
        return bad[i] | bad[j]

    def _evaluate(self, pos: np.ndarray, interpolation: str) -> np.ndarray:
        n = len(self)
        v = self.values
        if interpolation == "nearest" or n == 1:
            return v[np.clip(np.floor(pos + 0.5).astype(np.intp), 0, n - 1)].copy()
        i = np.clip(np.floor(pos).astype(np.intp), 0, n - 2)
        fr = pos - i
        f = fr.reshape((-1,) + (1,) * (v.ndim - 1))
        if interpolation == "linear":
            a, b = v[i], v[i + 1]
            with np.errstate(invalid="ignore"):
                out = a + f * (b - a)
        elif interpolation == "cubic":
            out = self._cubic(pos)
        else:
            out = self._evaluate_special(pos, i, f, interpolation)
        out[self._gap_mask(pos)] = np.nan
        at_a = fr == 0
        at_b = fr == 1
        out[at_a] = v[i[at_a]]
        out[at_b] = v[i[at_b] + 1]
        return out

    def _evaluate_special(self, pos, i, f, interpolation):  # pragma: no cover - subclasses
        raise ParameterError(f"interpolation {interpolation!r} is not available for {type(self).__name__}")

    def _cubic(self, pos: np.ndarray) -> np.ndarray:
        """Not-a-knot cubic spline through the valid samples, in time (not in index)."""
        from scipy.interpolate import CubicSpline

        n = len(self)
        v = self.values.reshape(n, -1)
        good = ~np.isnan(v).any(axis=1)
        times = self.times
        i = np.clip(np.floor(pos).astype(np.intp), 0, n - 2)
        t = times[i] + (pos - i) * (times[i + 1] - times[i])
        out = np.full((pos.size, v.shape[1]), np.nan)
        if good.sum() == 2:
            gt, gv = times[good], v[good]
            out = gv[0] + ((t - gt[0]) / (gt[1] - gt[0]))[:, None] * (gv[1] - gv[0])
        elif good.sum() > 2:
            out = CubicSpline(times[good], v[good], axis=0)(t)
        return out.reshape((pos.size,) + self.values.shape[1:])

    # ------------------------------------------------------------------ new channels
    def resample(self, rate: float, interpolation: str | None = None, start: float | None = None,
                 end: float | None = None) -> "Channel":
        """A uniform channel at ``rate`` Hz over ``[start, end]`` (defaults: this channel's span).

        Parameters
        ----------
        rate : float
            The new rate in Hz, positive.
        interpolation : str, optional
            One of the type's :attr:`interpolations` (``"nearest"``, ``"linear"``, ``"cubic"``; quaternions
            ``"slerp"``, ``"squad"`` too); ``None`` for its :attr:`default_interpolation`.
        start, end : float, optional
            The span in seconds; times outside the samples are NaN.

        Returns
        -------
        Channel

        Raises
        ------
        ParameterError
            If ``rate`` is not positive or ``end`` precedes ``start``.
        """
        rate = float(rate)
        if not np.isfinite(rate) or rate <= 0:
            raise ParameterError(f"rate must be a positive number of Hz; got {rate}")
        t0 = self.start if start is None else float(start)
        t1 = self.end if end is None else float(end)
        if t1 < t0:
            raise ParameterError(f"end ({t1} s) must not precede start ({t0} s)")
        n = int(np.floor((t1 - t0) * rate + 1e-9)) + 1
        t = t0 + np.arange(n) / rate
        if end is None and start is None:
            t = np.clip(t, self.start, self.end)  # rounding must not push the last time past the end
        values = self.at(t, interpolation=interpolation, extrapolation="nan")
        return self._like(values, rate=rate, start=t0)

    def slice(self, t0: float | None = None, t1: float | None = None) -> "Channel":
        """The samples with ``t0 <= time <= t1`` (seconds), as a new channel.

        Parameters
        ----------
        t0, t1 : float, optional
            The first and last times kept, in seconds; ``None`` for this channel's start or end.

        Returns
        -------
        Channel

        Raises
        ------
        ParameterError
            If ``t1`` precedes ``t0``.
        """
        times = self.times
        lo = 0 if t0 is None else int(np.searchsorted(times, t0 - 1e-9 / (self._rate or 1.0), side="left"))
        hi = len(self) if t1 is None else int(np.searchsorted(times, t1 + 1e-9 / (self._rate or 1.0),
                                                               side="right"))
        if t0 is not None and t1 is not None and t1 < t0:
            raise ParameterError(f"slice end ({t1} s) must not precede its start ({t0} s)")
        return self[lo:hi]

    def __getitem__(self, index) -> "Channel":
        """Frames by index or slice (a new channel; views of the values where possible)."""
        if isinstance(index, slice):
            start, stop, step = index.indices(len(self))
            if step <= 0:
                raise ParameterError("a channel slice must have a positive step")
            values = self.values[start:stop:step]
            if self.uniform:
                return self._like(values, rate=self._rate / step, start=self._start + start / self._rate)
            return self._like(values, times=self._times[start:stop:step])
        raise ParameterError("index a channel with a slice of frames; use .values for raw arrays")

    def fill_gaps(self, method: str | None = None, max_gap: float | None = None) -> "Channel":
        """Fill interior NaN gaps by interpolating over the valid samples.

        Leading and trailing NaN stay NaN (no extrapolation). ``max_gap`` (s) leaves
        longer gaps untouched.

        Parameters
        ----------
        method : str, optional
            One of the type's :attr:`interpolations`; ``None`` for its :attr:`default_interpolation`.
        max_gap : float, optional
            Longest gap filled, in seconds; ``None`` fills every interior gap.

        Returns
        -------
        Channel

        Raises
        ------
        ParameterError
            If ``method`` is not one of them.
        """
        method = method or self.default_interpolation
        if method not in self.interpolations:
            raise ParameterError(f"gap-filling method must be one of {list(self.interpolations)}; "
                                 f"got {method!r}")
        n = len(self)
        bad = np.isnan(self.values.reshape(n, -1)).any(axis=1)
        good_idx = np.flatnonzero(~bad)
        if not bad.any() or good_idx.size < 2:
            return self.copy()
        fill = bad.copy()
        fill[:good_idx[0]] = False
        fill[good_idx[-1] + 1:] = False
        if max_gap is not None:
            runs = _runs(fill)
            times = self.times
            for a, b in runs:
                before, after = times[a - 1], times[b]
                if after - before > max_gap + 1e-12:
                    fill[a:b] = False
        if not fill.any():
            return self.copy()
        # a channel of the valid samples only, evaluated at the times of the gaps
        times = self.times
        compact = self._like(self.values[good_idx], times=times[good_idx])
        new = self.values.copy()
        new[fill] = compact.at(times[fill], interpolation=method)
        if self.uniform:
            return self._like(new, rate=self._rate, start=self._start)
        return self._like(new, times=self._times.copy())

    def gaps(self) -> list[tuple[float, float]]:
        """Intervals ``(t_first_missing, t_last_missing)`` of consecutive NaN samples (s)."""
        n = len(self)
        bad = np.isnan(self.values.reshape(n, -1)).any(axis=1)
        times = self.times
        return [(float(times[a]), float(times[b - 1])) for a, b in _runs(bad)]


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index ranges of True runs."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


@register_type("mocapflow.ScalarChannel", "One number per sample (an angle, a force, an EMG value...)")
class ScalarChannel(Channel):
    """A channel of one value per sample, ``values`` shape (N,)."""

    component_shape = ()


@register_type("mocapflow.VectorChannel", "A 3-D vector per sample (a position or a translation)")
class VectorChannel(Channel):
    """A channel of 3-D vectors, ``values`` shape (N, 3)."""

    component_shape = (3,)


@register_type("mocapflow.QuaternionChannel", "A unit quaternion [w, x, y, z] per sample (a rotation)")
class QuaternionChannel(Channel):
    """A channel of unit quaternions ``[w, x, y, z]``, ``values`` shape (N, 4).

    Interpolation ``slerp`` (default; along the shorter arc between neighbours),
    ``squad`` (C1, through :func:`mocapflow.quaternion.control_points` on a
    hemisphere-continuous copy), ``nearest``; ``linear`` and ``cubic`` interpolate
    the components and renormalise. Extrapolation ``linear`` continues the first or
    last relative rotation: ``q(f) = a (a^-1 b)^f``.
    """

    component_shape = (4,)
    interpolations = ("nearest", "linear", "cubic", "slerp", "squad")
    default_interpolation = "slerp"

    @property
    def samples(self) -> np.ndarray:
        """Refused: rotations are not filtered component by component."""
        raise ParameterError("a QuaternionChannel is not filtered component by component: smooth rotations "
                             "with mocapflow.analysis.tangent_lowpass or auto_denoise")

    def _evaluate(self, pos, interpolation):
        out = super()._evaluate(pos, interpolation)
        if interpolation in ("linear", "cubic"):
            norm = np.linalg.norm(out, axis=-1, keepdims=True)
            with np.errstate(invalid="ignore", divide="ignore"):
                out = out / norm
        return out

    def _continuous(self) -> np.ndarray:
        v = self.values
        good = ~np.isnan(v).any(axis=1)
        out = v.copy()
        if good.sum() > 1:
            out[good] = _q().make_continuous(v[good])
        return out

    def _evaluate_special(self, pos, i, f, interpolation):
        Q = _q()
        if np.isnan(self.values).any():  # gaps: each run of samples on its own
            continuous = self._continuous()
            v = _nan_to_identity(continuous)
            s = _nan_to_identity(_control_points_nan(continuous)) if interpolation == "squad" else None
        else:
            v = Q.make_continuous(self.values)
            s = Q.control_points(v) if interpolation == "squad" else None
        return Q.interpolate(v, i, f[:, 0], controls=s)

    def _extrapolate(self, i, j, f):
        Q = _q()
        v = self._continuous()
        a, b = v[i], v[j]
        if np.isnan(a).any() or np.isnan(b).any():
            return np.full((f.size, 4), np.nan)
        rel = Q.multiply(Q.inverse(a), b)
        return Q.multiply(np.broadcast_to(a, (f.size, 4)), Q.power(np.broadcast_to(rel, (f.size, 4)), f.reshape(-1)))

    def euler(self, seq: str = "ZXY", degrees: bool = False) -> np.ndarray:
        """Euler angles ``(N, 3)`` in ``seq`` (scipy names: upper case intrinsic).

        Parameters
        ----------
        seq : str
            Three axes, upper case for intrinsic (``"ZXY"``), lower case for extrinsic.
        degrees : bool
            Whether to return degrees (else radians).

        Returns
        -------
        numpy.ndarray, shape (N, 3)
        """
        return _euler_nan(self.values, seq, flag(degrees, name="degrees"))

    @classmethod
    def from_euler(cls, angles, seq: str, degrees: bool = False, **kwargs) -> "QuaternionChannel":
        """Build from Euler angles ``(N, 3)`` in ``seq``; NaN rows stay NaN.

        Parameters
        ----------
        angles : array_like, shape (N, 3)
            Angles about ``seq[0]``, ``seq[1]``, ``seq[2]``.
        seq : str
            Three axes, upper case for intrinsic (``"ZXY"``), lower case for extrinsic.
        degrees : bool
            Whether ``angles`` are in degrees (else radians).
        **kwargs
            The channel's other arguments (``rate`` or ``times``, ``start``, ``name``, ...).

        Returns
        -------
        QuaternionChannel
        """
        angles = float_array(angles, name="angles")
        degrees = flag(degrees, name="degrees")
        q = np.full(angles.shape[:-1] + (4,), np.nan)
        good = ~np.isnan(angles).any(axis=-1)
        if good.any():
            q[good] = _q().from_euler(angles[good], seq, degrees=degrees)
        return cls(q, **kwargs)


def _nan_to_identity(v: np.ndarray) -> np.ndarray:
    bad = np.isnan(v).any(axis=-1)
    if bad.any():
        v = v.copy()
        v[bad] = (1.0, 0.0, 0.0, 0.0)
    return v


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4); NaN propagates."""
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + q[..., :1] * t + np.cross(u, t)


def _control_points_nan(v: np.ndarray) -> np.ndarray:
    """SQUAD control points, computed per NaN-free run of samples."""
    Q = _q()
    bad = np.isnan(v).any(axis=1)
    s = np.full_like(v, np.nan)
    for a, b in _runs(~bad):
        if b - a == 1:
            s[a] = v[a]
        else:
            s[a:b] = Q.control_points(v[a:b])
    return s


def _euler_nan(q: np.ndarray, seq: str, degrees: bool) -> np.ndarray:
    out = np.full(q.shape[:-1] + (3,), np.nan)
    good = ~np.isnan(q).any(axis=-1)
    if good.any():
        out[good] = _q().to_euler(q[good], seq, degrees=degrees)
    return out

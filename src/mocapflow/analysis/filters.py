"""Zero-lag filters for any sampled signal, NaN-aware: markers, channels, analogs or plain arrays.

Every function takes either a plain array with ``rate=`` (time on axis 0, any trailing shape)
or a *sampled* object: one with a ``rate`` (Hz), ``samples`` (the array, time on axis 0) and
``with_samples(samples)`` (the same object with new samples), which
:class:`~mocapflow.data.Markers`, :class:`~mocapflow.data.ScalarChannel`,
:class:`~mocapflow.data.VectorChannel` and :class:`~mocapflow.data.Analogs` are. The result is
of the input's kind: an array for an array, markers for markers.

Missing samples are NaN. Each column (a marker's x, an analog channel) is cut into its
contiguous runs of finite samples and each run is filtered on its own, padded as
:func:`scipy.signal.sosfiltfilt` pads (odd extension, at most the run's length), so a gap
stays a gap and never smears into its neighbours. Columns with the same runs are filtered
in one call (the low-pass stacks all runs of similar length into one call). The filtering
itself is scipy's; what is written here is the run bookkeeping that scipy's filters lack
(they spread a NaN over the whole signal).

Functions: :func:`lowpass` (Butterworth, forward and backward), :func:`smooth_spline`
(Woltring's generalised cross-validation cubic smoothing spline, the exact GCV minimum
for many columns at once, :mod:`mocapflow.analysis.spline`), :func:`moving_average`,
:func:`remove_offset` (force-plate zeroing) and :func:`resample` (anti-aliased, e.g.
analogs to the marker rate).

>>> import numpy as np
>>> t = np.arange(200) / 100.0
>>> x = np.sin(2 * np.pi * t) + 0.1 * np.sin(2 * np.pi * 40 * t)
>>> x[50:60] = np.nan
>>> y = lowpass(x, rate=100.0, cutoff_hz=6.0)
>>> bool(np.isnan(y[50:60]).all()), bool(np.isfinite(y[:50]).all())
(True, True)
>>> float(np.abs(y[100:150] - np.sin(2 * np.pi * t[100:150])).max()) < 0.01
True
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from mocapflow.analysis import spline
from mocapflow.errors import ParameterError

__all__ = ["lowpass", "smooth_spline", "moving_average", "remove_offset", "resample", "valid_runs"]


# ---------------------------------------------------------------------------------------- inputs
def _unpack(x: Any, rate: float | None) -> tuple[np.ndarray, float, Callable[[np.ndarray], Any]]:
    """``(samples, rate, rebuild)`` of an array or a sampled object."""
    if hasattr(x, "with_samples"):
        if rate is not None:
            raise ParameterError(f"rate is given by the {type(x).__name__} itself; do not pass rate=")
        samples, rate = x.samples, x.rate
        rebuild = x.with_samples
    else:
        samples = np.asarray(x, dtype=np.float64)
        rebuild = _identity
    if rate is None:
        raise ParameterError("give rate= (Hz) with a plain array, or pass markers, a channel or analogs")
    rate = float(rate)
    if not np.isfinite(rate) or rate <= 0:
        raise ParameterError(f"rate must be a positive number of Hz; got {rate}")
    samples = np.asarray(samples, dtype=np.float64)
    if samples.ndim == 0:
        raise ParameterError("samples need a time axis (axis 0); got a scalar")
    if np.isinf(samples).any():
        raise ParameterError("samples must be finite or NaN (missing); got infinite values")
    return samples, rate, rebuild


def _identity(a: np.ndarray) -> np.ndarray:
    return a


def valid_runs(column: np.ndarray) -> list[tuple[int, int]]:
    """The ``[start, stop)`` index ranges of the contiguous finite samples of a 1-D array.

    Parameters
    ----------
    column : numpy.ndarray, shape (N,)
        Samples, NaN (or infinite) where missing.

    Returns
    -------
    list of tuple of (int, int)
        In order; empty if no sample is finite.

    Examples
    --------
    >>> valid_runs(np.array([np.nan, 1, 2, np.nan, 3]))
    [(1, 3), (4, 5)]
    """
    ok = np.isfinite(column).astype(np.int8)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], ok, [0]))))
    return list(zip(edges[0::2].tolist(), edges[1::2].tolist()))


def _by_runs(samples: np.ndarray, fn: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """``fn`` applied to each run of finite samples of each column (``(n, k)`` blocks of the columns
    that share the run); NaN elsewhere."""
    n = samples.shape[0]
    flat = samples.reshape(n, -1)
    out = np.full_like(flat, np.nan)
    groups: dict[tuple[int, int], list[int]] = {}
    for c in range(flat.shape[1]):
        for run in valid_runs(flat[:, c]):
            groups.setdefault(run, []).append(c)
    for (a, b), cols in groups.items():
        out[a:b, cols] = fn(flat[a:b, cols])
    return out.reshape(samples.shape)


def _check_cutoff(cutoff_hz: float, rate: float) -> float:
    cutoff_hz = float(cutoff_hz)
    if not np.isfinite(cutoff_hz) or cutoff_hz <= 0:
        raise ParameterError(f"cutoff_hz must be a positive number of Hz; got {cutoff_hz}")
    if cutoff_hz >= rate / 2:
        raise ParameterError(f"cutoff_hz ({cutoff_hz:g} Hz) must be below the Nyquist frequency "
                             f"({rate / 2:g} Hz at {rate:g} Hz)")
    return cutoff_hz


# ---------------------------------------------------------------------------------------- filters
def lowpass(x, *, cutoff_hz: float, order: int = 4, correct: bool = True, rate: float | None = None):
    """Zero-lag Butterworth low-pass, each run of valid samples on its own.

    Parameters
    ----------
    x : array_like, shape (N, ...), or markers, a channel or analogs
        Time on axis 0; NaN where missing.
    cutoff_hz : float
        Cut-off in Hz, below Nyquist.
    order : int, default 4
        Order of the combined filter (even: each of the two passes has ``order // 2``).
    correct : bool, default True
        Design each pass at ``cutoff_hz / C`` with ``C = (2**0.5 - 1) ** (1 / order)``
        (Winter 2009, section 3.4.4.4) so that the two passes together are at -3 dB at
        ``cutoff_hz``; ``False`` designs at ``cutoff_hz`` itself, as ``scipy.signal.butter``
        with ``sosfiltfilt`` does (then -6 dB there).
    rate : float, optional
        Hz, for a plain array.

    Returns
    -------
    Same kind as ``x``: filtered samples, NaN where ``x`` is NaN.

    >>> y = lowpass(np.ones((30, 2)), rate=100.0, cutoff_hz=10.0)
    >>> bool(np.allclose(y, 1.0))
    True
    """
    samples, rate, rebuild = _unpack(x, rate)
    cutoff_hz = _check_cutoff(cutoff_hz, rate)
    order = int(order)
    if order < 2 or order % 2:
        raise ParameterError(f"order must be an even number >= 2 (forward and backward passes); got {order}")
    passes = order // 2
    design = cutoff_hz / (2 ** 0.5 - 1) ** (1 / order) if correct else cutoff_hz
    if design >= rate / 2:
        raise ParameterError(f"cutoff_hz ({cutoff_hz:g} Hz) corrected for two passes ({design:.3g} Hz) must "
                             f"be below the Nyquist frequency ({rate / 2:g} Hz); lower it or pass correct=False")
    from scipy import signal  # scipy's modules on first use: 1.5 s to import, which every `mocapflow run` paid

    sos = signal.butter(passes, design, btype="low", fs=rate, output="sos")
    return rebuild(_sosfiltfilt_runs(sos, samples))


def _sosfiltfilt_runs(sos: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """``scipy.signal.sosfiltfilt`` of each run of finite samples of each column on its own, padded as
    it pads (odd extension by ``3 * taps`` samples, at most the run's length - 1); NaN elsewhere.

    Not one call per run: runs of about the same padded length (within a factor ``2 ** (1 / 8)``) are
    laid side by side, one per row from column 0, each with its own initial state, and filtered
    forward in one ``sosfilt`` call (a causal filter: what lies past a row's end cannot change it);
    each row's output, reversed into the start of a row, is filtered backward in one call too. Each
    run gets exactly ``sosfiltfilt``'s arithmetic; the runs are copied in and out by one slice each.
    """
    from scipy import signal

    n = samples.shape[0]
    # column c is samples[:, key[c]]: indexed in place, not reshaped (which copies samples laid out
    # markers first, as ezc3d gives them: 15 ms for 60 markers x 10 000 frames)
    key = list(np.ndindex(samples.shape[1:]))  # [()] for one column
    out = np.full((n, len(key)), np.nan)
    ok = np.zeros((len(key), n + 2), np.int8)
    ok[:, 1:-1] = np.moveaxis(np.isfinite(samples), 0, -1).reshape(len(key), n)
    edge = np.diff(ok, axis=1)
    col, start = np.nonzero(edge == 1)  # runs ordered by column, then time
    stop = np.nonzero(edge == -1)[1]
    if start.size == 0:
        return out.reshape(samples.shape)
    length = stop - start
    taps = 2 * len(sos) + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum())
    pad = np.minimum(3 * taps, length - 1)
    total = length + 2 * pad
    zi0 = signal.sosfilt_zi(sos)[:, None, :]  # (sections, 1, 2)
    bucket = np.floor(8 * np.log2(total)).astype(int)
    for k in np.unique(bucket):
        sel = np.flatnonzero(bucket == k)
        c, a, ln, p, tot = col[sel], start[sel], length[sel], pad[sel], total[sel]
        rows = np.arange(sel.size)
        x = np.zeros((sel.size, int(tot.max())))
        for i, (ci, ai, li, pi) in enumerate(zip(c.tolist(), a.tolist(), ln.tolist(), p.tolist())):
            x[i, pi:pi + li] = samples[(slice(ai, ai + li),) + key[ci]]
        # the odd extension at both ends (at most 3 * taps samples each), as scipy's odd_ext
        q = np.arange(int(p.max()) + 1)[None, :]
        has = q < p[:, None]
        rr, qq = np.nonzero(has)
        last = (p + ln - 1)[:, None]  # the run's last sample in its row
        left = 2 * x[rows, p][:, None] - x[rows[:, None], np.minimum(2 * p[:, None] - q, last)]
        right = 2 * x[rows, last[:, 0]][:, None] - x[rows[:, None], np.maximum(last - 1 - q, p[:, None])]
        x[rr, qq] = left[has]
        x[rr, (p + ln)[rr] + qq] = right[has]
        y, _ = signal.sosfilt(sos, x, axis=1, zi=zi0 * x[:, :1])
        back = np.zeros_like(y)
        for i, t in enumerate(tot.tolist()):
            back[i, :t] = y[i, t - 1::-1]
        z, _ = signal.sosfilt(sos, back, axis=1, zi=zi0 * back[:, :1])  # row i's sample j at tot - 1 - j
        for i, (ci, ai, li, pi) in enumerate(zip(c.tolist(), a.tolist(), ln.tolist(), p.tolist())):
            out[ai:ai + li, ci] = z[i, pi:pi + li][::-1]
    return out.reshape(samples.shape)


def smooth_spline(x, *, lam: float | None = None, rate: float | None = None):
    """Cubic smoothing spline, its smoothing chosen by generalised cross-validation (Woltring's GCVSPL).

    Parameters
    ----------
    x : array_like, shape (N, ...), or markers, a channel or analogs
    lam : float, optional
        The penalty weight (s³) of ``sum((y - f)**2) + lam * integral(f''**2 dt)``, as
        :func:`scipy.interpolate.make_smoothing_spline` takes it; ``None`` chooses it per column
        and run by GCV (:func:`mocapflow.analysis.spline.smooth`: the exact minimum, 0 for data
        already smooth).
    rate : float, optional
        Hz, for a plain array.

    Runs shorter than 5 samples are returned as they are (no spline to fit).

    >>> t = np.arange(100) / 100.0
    >>> y = smooth_spline(np.column_stack([t, t ** 2]), rate=100.0)
    >>> bool(np.allclose(y[:, 0], t, atol=1e-6))
    True
    """
    samples, rate, rebuild = _unpack(x, rate)
    if lam is not None and (not np.isfinite(lam) or lam < 0):
        raise ParameterError(f"lam must be a non-negative number or None (GCV); got {lam}")

    def run(block: np.ndarray) -> np.ndarray:
        if block.shape[0] < 5:
            return block
        return spline.smooth(block, spacing=1.0 / rate, lam=lam)[0]

    return rebuild(_by_runs(samples, run))


def moving_average(x, *, window_s: float, rate: float | None = None):
    """Centred moving average over ``window_s`` seconds (an odd number of samples, at least 1),
    each run on its own, its ends averaged over the samples there are (edges held).

    Parameters
    ----------
    x : array_like, shape (N, ...), or markers, a channel or analogs
        Time on axis 0; NaN where missing.
    window_s : float
        Window length in seconds (rounded to an odd number of samples).
    rate : float, optional
        Hz, for a plain array.

    Returns
    -------
    Same kind as ``x``: averaged samples, NaN where ``x`` is NaN.

    Raises
    ------
    ParameterError
        A window that is not a positive number of seconds, or a missing or bad rate.

    Examples
    --------
    >>> moving_average(np.array([0.0, 0, 3, 0, 0]), rate=1.0, window_s=3.0)
    array([0., 1., 1., 1., 0.])
    """
    samples, rate, rebuild = _unpack(x, rate)
    window_s = float(window_s)
    if not np.isfinite(window_s) or window_s <= 0:
        raise ParameterError(f"window_s must be a positive number of seconds; got {window_s}")
    size = max(1, int(round(window_s * rate)) // 2 * 2 + 1)
    from scipy.ndimage import uniform_filter1d

    def run(block: np.ndarray) -> np.ndarray:
        if size == 1:
            return block
        return uniform_filter1d(block, size=min(size, 2 * (block.shape[0] // 2) + 1), axis=0, mode="nearest")

    return rebuild(_by_runs(samples, run))


def remove_offset(x, *, baseline_s: float | None = None, rate: float | None = None):
    """Each column minus its offset: the mean of its first ``baseline_s`` seconds (a force plate
    unloaded at the start) or, when ``None``, its median over the whole signal.

    Parameters
    ----------
    x : array_like, shape (N, ...), or markers, a channel or analogs
        Time on axis 0; NaN where missing.
    baseline_s : float, optional
        Seconds at the start whose mean is the offset; ``None``: the median of the whole signal.
    rate : float, optional
        Hz, for a plain array.

    Returns
    -------
    Same kind as ``x``: the samples minus each column's offset.

    Raises
    ------
    ParameterError
        A baseline that is not a positive number of seconds, a column without a valid sample in it, or a
        missing or bad rate.

    Examples
    --------
    >>> remove_offset(np.array([[2.0], [2.0], [5.0]]), rate=1.0, baseline_s=1.0).ravel()
    array([0., 0., 3.])
    """
    samples, rate, rebuild = _unpack(x, rate)
    n = samples.shape[0]
    if baseline_s is None:
        head = samples
    else:
        baseline_s = float(baseline_s)
        if not np.isfinite(baseline_s) or baseline_s <= 0:
            raise ParameterError(f"baseline_s must be a positive number of seconds or None; got {baseline_s}")
        head = samples[:max(1, min(n, int(round(baseline_s * rate))))]
    if n == 0:
        return rebuild(samples.copy())
    with np.errstate(all="ignore"):
        offset = np.nanmean(head, axis=0) if baseline_s is not None else np.nanmedian(head, axis=0)
    if np.isnan(offset).any() and np.isfinite(samples).any(axis=0).all():
        raise ParameterError(f"no valid sample in the first {baseline_s:g} s of some column to take "
                             "the offset from")
    return rebuild(samples - np.nan_to_num(offset, nan=0.0))


def resample(x, *, to_rate: float, rate: float | None = None):
    """The signal at ``to_rate`` Hz over the same span: low-passed below the new Nyquist frequency
    first when the rate goes down (no aliasing), then linearly interpolated at the new sample
    times; gaps stay gaps (a new sample between two valid ones is valid).

    Parameters
    ----------
    x : array_like, shape (N, ...), or markers, a channel or analogs
        Time on axis 0; NaN where missing.
    to_rate : float
        The new rate in Hz.
    rate : float, optional
        Hz, for a plain array.

    Returns
    -------
    Same kind as ``x``
        Samples of shape ``(floor(duration * to_rate) + 1, ...)`` (for a sampled object,
        ``x.with_samples(..., rate=to_rate)``).

    Raises
    ------
    ParameterError
        A new rate that is not a positive number of Hz, or a missing or bad rate.

    Examples
    --------
    >>> resample(np.array([0.0, 1.0, np.nan, 3.0]), rate=1.0, to_rate=2.0)
    array([0. , 0.5, 1. , nan, nan, nan, 3. ])
    """
    if hasattr(x, "with_samples"):
        samples, rate, _ = _unpack(x, rate)
        rebuild = lambda a: x.with_samples(a, rate=float(to_rate))  # noqa: E731
    else:
        samples, rate, rebuild = _unpack(x, rate)
    to_rate = float(to_rate)
    if not np.isfinite(to_rate) or to_rate <= 0:
        raise ParameterError(f"to_rate must be a positive number of Hz; got {to_rate}")
    n = samples.shape[0]
    if n == 0:
        return rebuild(samples.copy())
    source = lowpass(samples, rate=rate, cutoff_hz=0.4 * to_rate) if to_rate < rate and n > 1 else samples
    duration = (n - 1) / rate
    m = int(np.floor(duration * to_rate + 1e-9)) + 1
    t_new = np.arange(m) / to_rate
    pos = np.clip(t_new * rate, 0, n - 1)
    lo = np.floor(pos).astype(int)
    hi = np.minimum(lo + 1, n - 1)
    w = (pos - lo).reshape((-1,) + (1,) * (samples.ndim - 1))
    flat_lo, flat_hi = source[lo], source[hi]
    out = flat_lo * (1 - w) + flat_hi * w
    exact = np.isclose(w, 0.0).reshape(-1)
    out[exact] = flat_lo[exact]
    return rebuild(out)

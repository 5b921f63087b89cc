"""Conditioning nodes: gap filling and filters for markers, channels, analogs and whole recordings.

Thin wrappers over :mod:`mocapflow.analysis.gapfill` and :mod:`mocapflow.analysis.filters`. A filter
node takes markers, a scalar or vector channel, analogs, or a recording (then its markers, analogs or
both, as ``part`` says) and gives back the same kind: its pins are typed with the union of those kinds
(:data:`Signal`), which every filter node and *Write recording* accept.
"""

from __future__ import annotations

from typing import Annotated, Literal, NamedTuple

from mocapflow.analysis import filters as F
from mocapflow.data.analogs import Analogs
from mocapflow.data.channel import ScalarChannel, VectorChannel
from mocapflow.data.markers import Markers
from mocapflow.data.recording import Recording
from mocapflow.data.table import Table
from mocapflow.errors import ParameterError
from mocapflow.flow import Doc, Range, node

Signal = Markers | VectorChannel | ScalarChannel | Analogs | Recording
"""What a filter node takes."""

Part = Literal["markers", "analogs", "markers and analogs"]


def _apply(signal, part: str, fn, what: str):
    """``fn`` on ``signal``, or on the ``part`` of a recording (the recording returned with it replaced)."""
    if not isinstance(signal, Recording):
        return fn(signal)
    names = ("markers", "analogs") if part == "markers and analogs" else (part,)
    new = {}
    for name in names:
        value = getattr(signal, name)
        if value is not None:
            new[name] = fn(value)
    if not new:
        raise ParameterError(f"{what}: {signal.metadata.get('path', 'the recording')} holds no {part}")
    return signal.replaced(**new)


@node("mocapflow.condition.lowpass", category="condition", title="Low-pass (Butterworth)")
def lowpass(signal: Annotated[Signal, Doc("markers, a channel, analogs or a recording")],
            cutoff_hz: Annotated[float, Range(0.001, None), Doc("-3 dB frequency of the two passes (Hz)")] = 6.0,
            order: Annotated[int, Range(2, 8), Doc("of the combined zero-lag filter (even)")] = 4,
            part: Annotated[Part, Doc("for a recording: what to filter")] = "markers") -> Signal:
    """Zero-lag Butterworth low-pass of markers, channels or analogs, each stretch between gaps on its
    own (gaps stay gaps); the cut-off corrected for the two passes."""
    return _apply(signal, part, lambda x: F.lowpass(x, cutoff_hz=cutoff_hz, order=order), "Low-pass")


@node("mocapflow.condition.spline", category="condition", title="Smoothing spline (GCV)")
def smooth_spline(signal: Annotated[Signal, Doc("markers, a channel, analogs or a recording")],
                  lam: Annotated[float, Range(0.0, 1e6),
                                 Doc("roughness penalty (s³) of sum((y - f)²) + lam ∫ f''² dt; "
                                     "0: chosen by GCV")] = 0.0,
                  part: Annotated[Part, Doc("for a recording: what to smooth")] = "markers") -> Signal:
    """Woltring's cross-validated cubic smoothing spline: the smoothing chosen from the data by
    generalised cross-validation, per coordinate and stretch between gaps, or the penalty ``lam``
    given (s³, as ``scipy.interpolate.make_smoothing_spline`` takes it; 0 would interpolate, so it
    means GCV here)."""
    return _apply(signal, part, lambda x: F.smooth_spline(x, lam=lam if lam > 0 else None), "Smoothing spline")


@node("mocapflow.condition.moving_average", category="condition", title="Moving average")
def moving_average(signal: Annotated[Signal, Doc("markers, a channel, analogs or a recording")],
                   window_s: Annotated[float, Range(0.0001, None), Doc("window length (s)")] = 0.05,
                   part: Annotated[Part, Doc("for a recording: what to average")] = "markers") -> Signal:
    """Centred moving average over a window, gaps left as gaps."""
    return _apply(signal, part, lambda x: F.moving_average(x, window_s=window_s), "Moving average")


@node("mocapflow.condition.remove_offset", category="condition", title="Remove offset")
def remove_offset(signal: Annotated[Signal, Doc("markers, a channel, analogs or a recording")],
                  baseline_s: Annotated[float, Range(0.0, None),
                                        Doc("offset = mean of the first seconds (unloaded plate); 0: median")] = 0.0,
                  part: Annotated[Part, Doc("for a recording: what to zero")] = "analogs") -> Signal:
    """Subtract each channel's offset (force-plate zeroing): the mean of its first ``baseline_s``
    seconds, or its median over the whole signal."""
    base = baseline_s if baseline_s > 0 else None
    return _apply(signal, part, lambda x: F.remove_offset(x, baseline_s=base), "Remove offset")


@node("mocapflow.condition.resample", category="condition", title="Resample")
def resample(signal: Annotated[Signal, Doc("markers, a channel, analogs or a recording")],
             rate_hz: Annotated[float, Range(0.0, None),
                                Doc("new rate (Hz); 0: a recording's marker rate")] = 0.0,
             part: Annotated[Part, Doc("for a recording: what to resample")] = "analogs") -> Signal:
    """Resample to a new rate over the same span, low-passed first when the rate goes down
    (e.g. force plates at 1000 Hz to the markers' 100 Hz); gaps stay gaps."""
    to = rate_hz
    if to <= 0:  # a recording's marker rate; another signal's own rate (no change)
        markers = signal.markers if isinstance(signal, Recording) else signal
        if getattr(markers, "rate", None) is None:
            raise ParameterError("Resample: set rate_hz (0 means the marker rate of a recording with markers)")
        to = markers.rate
    return _apply(signal, part, lambda x: F.resample(x, to_rate=to), "Resample")


class Filled(NamedTuple):
    """Fill gaps's outputs: the ``filled`` markers (or recording) and the ``gaps`` table, one row per gap."""
    filled: Markers | Recording
    gaps: Table


@node("mocapflow.condition.fill_gaps", category="condition", title="Fill gaps")
def fill_gaps(markers: Annotated[Markers | Recording, Doc("markers, or a recording whose markers to fill")],
              method: Annotated[Literal["auto", "linear", "spline", "pattern", "rigid", "pca"],
                                Doc("auto: per gap, the method that did best on test gaps cut near it")] = "auto",
              max_gap_s: Annotated[float, Range(0.001, None), Doc("longer gaps stay gaps (s)")] = 1.0,
              donor: Annotated[str, Doc("pattern: the donor marker's label (empty: chosen per gap)")] = "",
              cluster: Annotated[str, Doc("rigid: comma-separated labels of 3+ markers (empty: found)")] = "",
              fill_ends: Annotated[bool, Doc("fill the gaps at the trial's start and end from their one side")] = True
              ) -> Filled:
    """Fill marker gaps as Nexus does (spline, pattern, rigid body) or from all markers (low-rank,
    Gløersen & Federolf 2016), each filled sample flagged (written to C3D with residual 0, listed
    beside a TRC); gaps at the start or end of the trial from their one side (pattern, rigid, pca);
    ``gaps`` lists every gap with its frames, method and estimated error, and why one was left."""
    target = markers.markers if isinstance(markers, Recording) else markers
    if target is None:
        raise ParameterError(f"Fill gaps: {markers.metadata.get('path', 'the recording')} holds no markers")
    names = [t.strip() for t in cluster.split(",") if t.strip()]
    out = target.fill_gaps(method, max_gap_s, donor=donor.strip() or None, cluster=names or None, edges=fill_ends)
    table = Table(out.fills_table().rows[len(target.fills):])  # this node's gaps only
    return Filled(markers.replaced(markers=out) if isinstance(markers, Recording) else out, table)
